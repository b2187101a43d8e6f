"""`disturb run` without --json: the readable table carries the JSON's numbers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from disturb.cli import main

from .conftest import CONFIGS


def test_table_rows_equal_the_json_to_the_printed_digits(capsys):
    """Box-wing with gravity gradient (the longest model name): every force and torque row
    equals the JSON value to 5 significant digits, the gravity gradient has a torque row only,
    and the numbers of every row start in the same column."""
    args = [str(CONFIGS / "box-wing.toml"), "--aoa", "20", "--aos", "10"]
    assert main(["run", *args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert main(["run", *args]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {}
    for line in lines:
        label, _, rest = line.partition("  ")
        for unit in (" N m", " N"):
            if line.endswith(unit) and label.strip():
                rows[label.strip()] = (line, [float(x) for x in rest.split()[:3]])
                break
    expected = {f"{m} {k}": v[k] for m, v in out["by_model"].items() for k in ("force", "torque")}
    expected.update({"total force": out["force"], "total torque": out["torque"]})
    del expected["gravity_gradient force"]
    assert set(rows) == set(expected)
    # Components below 1e-12 of the largest force (torque) component are printed as 0 (round-off).
    scale = {kind: max(np.abs(v).max() for k, v in expected.items() if k.endswith(kind)) for kind in ("force", "torque")}
    for label, (line, values) in rows.items():
        floor = 1e-12 * scale[label.split()[-1]]
        np.testing.assert_allclose(values, expected[label], rtol=1e-4, atol=floor, err_msg=label)
        assert all(v == 0.0 or abs(v) >= floor for v in values), label
    starts = {line.index(next(t for t in line.split() if t[0] in "+-")) for line, _ in rows.values()}
    assert len(starts) == 1


def test_round_off_prints_as_zero_units_everywhere_and_no_mach_in_vacuum(capsys):
    """GEO (a vacuum): no Mach or speed ratio; by-panel rows carry N and N m; a symmetric case's
    1e-20 torque components print as exact zeros while the JSON keeps them; JSON has a units block."""
    args = [str(CONFIGS / "cubesat-3u.toml"), "--set", "environment.altitude_km=35786"]
    assert main(["run", *args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["units"]["force"] == "N" and out["units"]["torque"] == "N m" and out["units"]["environment.density"] == "kg m-3"
    assert main(["run", *args]) == 0
    text = capsys.readouterr().out
    flow = next(l for l in text.splitlines() if l.startswith("flow"))
    assert "vacuum" in flow and "Mach" not in flow and " s " not in flow
    panels = text.split("by panel")[1].splitlines()[1:]
    assert panels and all(" N  T " in l and l.endswith(" N m") for l in panels)
    torque = np.array(out["torque"])
    tiny = (torque != 0) & (np.abs(torque) < 1e-12 * np.abs(torque).max())
    row = next(l for l in text.splitlines() if l.startswith("total torque"))
    printed = np.array([float(x) for x in row.split()[2:5]])
    assert tiny.any(), torque  # the case has round-off to hide
    assert np.all(printed[tiny] == 0.0)
    np.testing.assert_allclose(printed[~tiny], torque[~tiny], rtol=1e-4)


def test_round_off_coefficients_and_lookup_rows_print_as_zero(capsys, tmp_path):
    """At aoa 30 the CubeSat is symmetric about its xz plane: with its centre of mass 1e-14 m off that plane, Cmx and
    Cmz are 1e-13 of Cmy (round-off's size, on any machine: the symmetric sums alone come out 0 on some CPUs and
    1e-18 on others), and print as 0 in `run`'s text, and so do `lookup`'s round-off components (forces, torques,
    normalised loads and the coefficients of a table at that attitude), the JSON keeping them; the other numbers
    print as they are."""
    args = [str(CONFIGS / "cubesat-3u.toml"), "--aoa", "30", "--set", "visibility.samples=4", "--set", "visibility.max_edge=0",
            "--set", "spacecraft.center_of_mass=[0.0, 1e-14, -0.02]"]
    assert main(["run", *args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    moments = {k: v for k, v in out["coefficients"].items() if k.startswith("Cm")}
    tiny = {k for k, v in moments.items() if v != 0 and abs(v) < 1e-12 * max(map(abs, moments.values()))}
    assert tiny, moments  # the case has round-off to hide
    assert main(["run", *args]) == 0
    row = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("coefficients")).split()
    printed = {row[i]: float(row[i + 1]) for i in range(1, len(row) - 1, 2) if row[i] in out["coefficients"]}
    assert all(printed[k] == 0.0 for k in tiny) and printed["Cmy"] == pytest.approx(moments["Cmy"], rel=1e-4)
    table = tmp_path / "t.nc"
    assert main(["sweep", *args[:1], "--aoa", "30", "--aos", "0", "--out", str(table), "--quiet", *args[3:]]) == 0
    capsys.readouterr()
    assert main(["lookup", str(table), "--aoa", "30", "--aos", "0", "--json"]) == 0
    looked = json.loads(capsys.readouterr().out)
    assert main(["lookup", str(table), "--aoa", "30", "--aos", "0"]) == 0
    lines = {l[:22].strip(): l[22:].split() for l in capsys.readouterr().out.splitlines()[1:]}
    hidden = 0
    for key in ("force", "torque", "force_norm", "torque_norm"):
        scale = max(abs(x) for m in looked["by_model"].values() for x in m[key])
        for model, loads in looked["by_model"].items():
            printed = np.array([float(x) for x in lines[f"{model} {key}"][:3]])
            small = np.abs(loads[key]) < 1e-12 * scale
            hidden += int(np.count_nonzero(np.array(loads[key])[small]))
            assert np.all(printed[small] == 0.0) and np.allclose(printed[~small], np.array(loads[key])[~small], rtol=1e-6)
    assert hidden > 0
    coefficients = lines["coefficients"]
    assert all(float(coefficients[coefficients.index(k) + 1]) == 0.0 for k in tiny)


def test_an_eclipse_is_reported_beside_the_srp_it_removes(capsys):
    """With the conical eclipse model and the Sun behind the Earth (along nadir, +z body at aoa 0) the SRP is 0, and
    the JSON's solar pressure and visible share of the disc say so, as does a "sunlight" line; with the Sun away from
    the Earth (zenith) the whole disc is visible and the solar pressure is S / c. Without an eclipse model, no line."""
    base = [str(CONFIGS / "box-wing.toml"), "--aoa", "0", "--set", "environment.eclipse=conical"]
    for sun, visible in (("0,0,1", 0.0), ("0,0,-1", 1.0)):
        assert main(["run", *base, "--sun", sun, "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        env = out["environment"]
        assert env["visible_sun"] == visible and env["eclipse"] == "conical"
        assert env["solar_pressure"] == (0.0 if visible == 0 else 1361.0 / 299_792_458.0)
        assert (np.abs(out["by_model"]["srp"]["force"]).max() > 0) == (visible == 1)
        assert main(["run", *base, "--sun", sun]) == 0
        line = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("sunlight"))
        assert ("in the Earth's shadow" in line) == (visible == 0) and f"{visible:g} of the solar disc visible" in line
    assert main(["run", str(CONFIGS / "box-wing.toml"), "--aoa", "0"]) == 0
    assert not any(l.startswith("sunlight") for l in capsys.readouterr().out.splitlines())
