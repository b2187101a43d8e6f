"""`disturb run` without --json: the readable table carries the JSON's numbers."""

from __future__ import annotations

import json

import numpy as np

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
