"""`disturb sweep` and `disturb lookup` from the command line: agreement with `disturb run`, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from disturb import tables
from disturb.cli import main

from .conftest import MESHES
from .test_tables import CUBESAT, close


@pytest.fixture
def config(write_config):
    return write_config(CUBESAT, mesh="cubesat-3u.obj")


@pytest.fixture
def out_dir(tmp_path):
    (tmp_path / "out").mkdir()
    return tmp_path / "out"


def cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


def run_json(capsys, config, *attitude_flags) -> dict:
    rc, out, err = cli(capsys, "run", config, *attitude_flags, "--json")
    assert rc == 0, err
    return json.loads(out)


def assert_same_loads(looked_up: dict, run: dict, rtol=1e-12):
    """Equal to `rtol`; a torque or moment coefficient that vanishes by symmetry is rounding
    noise whose digits depend on the batch (BLAS sums in another order), so it is floored at
    `rtol` of the force (times the 1 m size) or of the force coefficients."""
    for model, loads in run["by_model"].items():
        assert close(looked_up["by_model"][model]["force"], loads["force"], rtol), model
        floor = rtol * np.linalg.norm(loads["force"]) * 1.0
        assert close(looked_up["by_model"][model]["torque"], loads["torque"], rtol, floor), model
    coefficients = run["coefficients"]
    force_scale = max(abs(coefficients.get("CD", 0.0)), abs(coefficients.get("CL", 0.0)))
    for names in (["CD", "CL"], ["Cmx", "Cmy", "Cmz"], ["CR"]):
        names = [k for k in names if k in coefficients]
        floor = rtol * force_scale if names and names[0] == "Cmx" else 1e-300
        # A table refers its coefficients to one area for all attitudes, `run` to the projected area.
        got = [looked_up["coefficients"][k] * looked_up["reference_area"] / run["reference_area"] for k in names]
        assert close(got, [coefficients[k] for k in names], rtol, floor), names


def test_sweep_grid_points_equal_disturb_run(config, out_dir, capsys):
    table = out_dir / "t.nc"
    rc, out, err = cli(capsys, "sweep", config, "--aoa", "-30:30:15", "--aos", "-10:10:10", "--out", table, "--quiet")
    assert rc == 0, err
    assert out.startswith(f"wrote {table}: 15 attitudes")
    for aoa, aos in ((-30, -10), (15, 0), (30, 10)):
        rc, out, err = cli(capsys, "lookup", table, "--aoa", aoa, "--aos", aos, "--json")
        assert rc == 0, err
        assert_same_loads(json.loads(out), run_json(capsys, config, "--aoa", aoa, "--aos", aos))
    # The coefficients' reference area is the table's one, and both outputs say which it is.
    looked = json.loads(out)
    assert looked["reference_area_source"] == "largest projected area along the flow over the table's attitudes"
    rc, out, err = cli(capsys, "lookup", table, "--aoa", 0, "--aos", 0)
    row = next(line for line in out.splitlines() if line.startswith("coefficients"))
    assert row.endswith(f"(reference area {looked['reference_area']:.6g} m^2, {looked['reference_area_source']})")


def test_lookup_mid_point_is_the_linear_mean(config, out_dir, capsys):
    table = out_dir / "t.csv"
    assert cli(capsys, "sweep", config, "--aoa", "0:30:15", "--out", table, "--quiet")[0] == 0
    look = lambda aoa: json.loads(cli(capsys, "lookup", table, "--aoa", aoa, "--aos", 0, "--json")[1])
    mid, left, right = look(7.5), look(0), look(15)
    for model in mid["by_model"]:
        for key in ("force", "torque", "force_norm"):
            expected = 0.5 * (np.array(left["by_model"][model][key]) + np.array(right["by_model"][model][key]))
            assert close(mid["by_model"][model][key], expected, 1e-14)


def test_quaternion_and_euler_sweeps_equal_disturb_run(config, out_dir, tmp_path, capsys):
    quats = tmp_path / "q.csv"
    q = np.array([[1, 0, 0, 0], [0.9, 0.1, -0.3, 0.2], [0.2, 0.7, 0.1, -0.5]])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    quats.write_text("w,x,y,z\n" + "\n".join(",".join(repr(float(x)) for x in row) for row in q) + "\n")
    assert cli(capsys, "sweep", config, "--quat-csv", quats, "--out", out_dir / "q.nc", "--quiet")[0] == 0
    table = tables.open_table(out_dir / "q.nc")
    for i, row in enumerate(q):
        run = run_json(capsys, config, "--quat", ",".join(repr(float(x)) for x in row))
        for model, loads in run["by_model"].items():
            assert close(table[f"force_{model}"].values[i], loads["force"]), model
            assert close(table[f"torque_{model}"].values[i], loads["torque"]), model

    assert cli(capsys, "sweep", config, "--euler", "ZYX:-90:90:90,30,-45:45:45", "--out", out_dir / "e.nc", "--quiet")[0] == 0
    rc, out, err = cli(capsys, "lookup", out_dir / "e.nc", "--at", "euler1=90", "--at", "euler2=30", "--at", "euler3=-45", "--json")
    assert rc == 0, err
    assert_same_loads(json.loads(out), run_json(capsys, config, "--euler", "ZYX:90,30,-45"))


def test_lookup_takes_single_value_axes_as_given_and_prints_a_total(config, out_dir, capsys):
    """An Euler grid along euler1 only: `--at euler1=V` is enough; the total is the sum of the models."""
    table = out_dir / "e.csv"
    rc, out, err = cli(capsys, "sweep", config, "--euler", "ZYX:0:90:45,30,-45", "--out", table, "--quiet")
    assert rc == 0, err
    assert f"wrote {table}.json" in out
    rc, out, err = cli(capsys, "lookup", table, "--at", "euler1=45", "--json")
    assert rc == 0, err
    looked = json.loads(out)
    assert looked["at"] == {"euler1": 45.0, "euler2": 30.0, "euler3": -45.0}
    run = run_json(capsys, config, "--euler", "ZYX:45,30,-45")
    assert_same_loads(looked, run)
    assert close(looked["total"]["force"], run["force"], 1e-12) and close(looked["total"]["torque"], run["torque"], 1e-12, 1e-12 * np.linalg.norm(run["force"]))
    rc, out, err = cli(capsys, "lookup", table, "--at", "euler1=45")
    line = next(l for l in out.splitlines() if l.startswith("total force"))
    assert close([float(x) for x in line.split()[2:5]], run["force"], 1e-6) and line.endswith(" N")
    # One column of values, however long a label ("gravity_gradient torque_norm" ran into its numbers).
    rows = out.splitlines()[1:]
    starts = {len(l) - len(l[l.index("  "):].lstrip()) for l in rows}
    assert len(starts) == 1 and all(l[:min(starts)].rstrip() == l[:l.index("  ")] for l in rows), out


def test_sweep_writes_basilisk_xml_and_fixed_sun(config, out_dir, capsys):
    rc, out, err = cli(capsys, "sweep", config, "--sphere", 90, "--out", out_dir / "srp.xml", "--quiet")
    assert rc == 0, err
    xml = tables.open_table(out_dir / "srp.xml")
    assert xml.sHat_B.shape == (4 + 2, 3)  # 4 aoa x 3 aos: the poles aos = +-90 once each
    rc, out, err = cli(capsys, "sweep", config, "--aoa", "0:90:45", "--sun", "0,0,-2", "--out", out_dir / "sun.nc", "--quiet")
    assert rc == 0, err
    table = tables.open_table(out_dir / "sun.nc")
    assert np.array_equal(table.sun_B.values[..., :], np.broadcast_to([0.0, 0.0, -1.0], table.sun_B.shape))
    run = run_json(capsys, config, "--aoa", 45, "--sun", "0,0,-1")
    assert close(table.force_srp.sel(aoa=45.0, aos=0.0), run["by_model"]["srp"]["force"])


@pytest.mark.parametrize("argv, message", [
    (["--aoa", "10:0:5"], "--aoa '10:0:5': STOP 0 is below START 10"),
    (["--aoa", "0:10:0"], "--aoa '0:10:0': STEP must be positive"),
    (["--aos", "0:x:5"], "--aos '0:x:5': expected START:STOP:STEP"),
    (["--sphere", "7"], "--sphere 7: the step (degrees) must divide 180"),
    (["--aoa", "0", "--sphere", "10"], "give one sweep"),
    (["--euler", "ZYX:0:90:30,0"], "--euler 'ZYX:0:90:30,0': expected SEQ:R1,R2,R3"),
    (["--euler", "ZYQ:0,0,0"], "Euler sequence 'ZYQ'"),
    (["--aoa", "0", "--axis", "environment.altitude_km=low"], "--axis 'environment.altitude_km=low'"),
    (["--aoa", "0", "--chunk", "0"], "--chunk 0"),
    (["--aoa", "0", "--axis", "environment.altitude_km=400,400,500"], "the value 400 is given more than once"),
    (["--aoa", "0", "--axis", "models.srp=0,1"], "the models cannot vary within one table"),
    (["--aoa", "0", "--axis", "environment.altitude_km=400", "--axis", "environment.altitude_km=500"], "given twice"),
])
def test_bad_sweeps_are_one_line_errors(config, out_dir, capsys, argv, message):
    rc, out, err = cli(capsys, "sweep", config, *argv, "--out", out_dir / "t.nc", "--quiet")
    assert rc == 2 and out == ""
    assert err.startswith("disturb: error: ") and err.count("\n") == 1 and message in err, err
    assert list(out_dir.iterdir()) == []


def test_an_axis_over_a_whole_number_key_equals_run_at_its_points(config, out_dir, capsys):
    """`--axis radiation.bounces=1,2,3` (a whole-number key; the axis' values were passed as 1.0 and refused): the
    table's point at 2 bounces is `run`'s with 2, and differs from 1 bounce's."""
    table = out_dir / "b.nc"
    flags = ["--set", "visibility.samples=4"]
    rc, _, err = cli(capsys, "sweep", config, "--aoa", "0", "--aos", "0", "--axis", "radiation.bounces=1,2,3", "--out", table,
                     "--quiet", *flags)
    assert rc == 0, err
    srp = {}
    for bounces in (1, 2):
        rc, out, err = cli(capsys, "lookup", table, "--aoa", 0, "--aos", 0, "--at", f"radiation.bounces={bounces}", "--json")
        assert rc == 0, err
        srp[bounces] = json.loads(out)["by_model"]["srp"]["force"]
    run = run_json(capsys, config, "--aoa", 0, "--aos", 0, "--set", "radiation.bounces=2", *flags)
    assert srp[2] == run["by_model"]["srp"]["force"] and srp[1] != srp[2]


def test_bad_outputs_and_quaternions_are_one_line_errors(config, write_config, out_dir, tmp_path, capsys):
    quats = tmp_path / "q.csv"
    quats.write_text("w,x,y,z\n1,0,0,0\n0.5,0.5,0.5,0.6\n")
    aero_only = write_config(CUBESAT.replace("srp = true", "srp = false"), mesh="cubesat-3u.obj", name="aero.toml")
    for argv, message in (
        ([config, "--quat-csv", quats, "--out", out_dir / "t.nc"], f"{quats}:3: quaternion '0.5,0.5,0.5,0.6' has norm 1.0535"),
        ([config, "--aoa", "0", "--out", out_dir / "t.hdf"], "unknown table format '.hdf'; supported: .nc"),
        ([config, "--aoa", "0", "--out", out_dir / "missing" / "t.nc"], "does not exist"),
        ([aero_only, "--sphere", "90", "--out", out_dir / "t.xml"], "needs models.srp = true"),
        ([config, "--sphere", "90", "--sun", "1,0,0", "--out", out_dir / "t.xml"], "needs the Sun to follow the sweep"),
    ):
        rc, out, err = cli(capsys, "sweep", *argv, "--quiet")
        assert rc == 2 and err.startswith("disturb: error: ") and err.count("\n") == 1 and message in err, err
    assert list(out_dir.iterdir()) == []


def test_bad_lookups_are_one_line_errors(config, out_dir, capsys):
    table = out_dir / "t.nc"
    assert cli(capsys, "sweep", config, "--aoa", "-180:180:90", "--aos", "-30:30:30", "--out", table, "--quiet")[0] == 0
    for argv, message in (
        ([table, "--aoa", 0, "--aos", 45], "aos = [45.0] is outside the table's range [-30, 30]"),
        ([table, "--aoa", 0, "--aos", 0, "--at", "euler1=3"], "the table has no axis 'euler1'"),
        ([table, "--aoa", 0], "the table also varies along aos: give --aos VALUE"),
        ([out_dir / "none.nc", "--aoa", 0], "table not found"),
    ):
        rc, out, err = cli(capsys, "lookup", *argv)
        assert rc == 2 and err.startswith("disturb: error: ") and err.count("\n") == 1 and message in err, err
    # aoa wraps around: 270 is -90.
    a = json.loads(cli(capsys, "lookup", table, "--aoa", 270, "--aos", 10, "--json")[1])
    b = json.loads(cli(capsys, "lookup", table, "--aoa", -90, "--aos", 10, "--json")[1])
    assert a["by_model"] == b["by_model"]


@pytest.mark.parametrize("command", [["sweep", "--aoa", "0:90:45", "--out", "{out}/t.nc"],
                                     ["orbit", "--duration", "60", "--step", "30", "--out", "{out}/o.nc"]], ids=lambda c: c[0])
def test_bare_mesh_is_built_once(command, out_dir, capsys, monkeypatch):
    """`disturb sweep MESH` and `disturb orbit MESH` build the spacecraft of a bare mesh once (for the
    header of defaults and the loads alike) and read the whole mesh once: for its sheets
    (`bare_mesh.default_config_for_mesh`), whose Surface the configuration carries to the spacecraft."""
    from disturb import bare_mesh, spacecraft
    from disturb.spacecraft import Spacecraft

    builds, reads = [], []
    init = Spacecraft.__init__
    monkeypatch.setattr(Spacecraft, "__init__", lambda self, *a, **k: builds.append(1) or init(self, *a, **k))
    for module in (bare_mesh, spacecraft):
        load = module.load_surface
        monkeypatch.setattr(module, "load_surface", lambda *a, _load=load, **k: reads.append(1) or _load(*a, **k))
    argv = [command[0], MESHES / "cubesat-3u.obj", *(a.format(out=out_dir) for a in command[1:]), "--quiet"]
    rc, _, err = cli(capsys, *argv)
    assert rc == 0, err
    assert "a bare mesh, run with these defaults" in err
    assert (len(builds), len(reads)) == (1, 1)
