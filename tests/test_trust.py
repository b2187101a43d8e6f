"""Numbers users can trust on every path: cross-path equalities, silent-error regressions,
interruption and concurrency of sweeps.

Each test here failed before the fix it guards: cubic lookups returned 0 for small
variables, two sweeps on one output mixed their chunks, an edge-on plate had CD = 1e15,
duplicate faces doubled the force, incomplete tables were looked up without complaint.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import shutil
import time

import numpy as np
import pytest
import trimesh

from disturb import interpolation, sweep as sweeps, table_files, tables
from disturb.analysis import Cases, evaluate
from disturb.chunk_store import ChunkStore
from disturb.cli import main
from disturb.config import load_config
from disturb.environment import from_config
from disturb.spacecraft import build_spacecraft

from .conftest import CONFIGS

CUBESAT = CONFIGS / "cubesat-3u.toml"
FAST = ["--set", "visibility.samples=4", "--set", "visibility.max_edge=0"]


def cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


@pytest.fixture(scope="module")
def table_nc(tmp_path_factory):
    """The issue's reproduction: the CubeSat over aoa -180..180 (periodic) x aos -60..60, aero + SRP."""
    out = tmp_path_factory.mktemp("trust") / "t.nc"
    assert main(["sweep", str(CUBESAT), "--aoa", "-180:180:30", "--aos", "-60:60:30", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_interpolation_reproduces_every_variable_at_the_grid_points(table_nc, method):
    """To 1e-9 of each variable's largest value, whatever its magnitude (SRP torques are 1e-8 N m:
    scipy's iterative spline solve returned 0 for them)."""
    table = tables.open_table(table_nc)
    at = interpolation.Interpolator(table, ["aoa", "aos"], method)
    aoa, aos = np.meshgrid(table["aoa"].values, table["aos"].values, indexing="ij")
    got = at(aoa=aoa.ravel(), aos=aos.ravel())
    assert "torque_srp" in got and np.abs(table["torque_srp"].values).max() < 1e-6
    for name, values in got.items():
        expected = table[name].transpose("aoa", "aos", ...).values.reshape(values.shape)
        scale = np.abs(expected).max()
        np.testing.assert_allclose(values, expected, rtol=0, atol=1e-9 * scale, err_msg=name)


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_interpolated_directions_are_unit_vectors(table_nc, method):
    """`flow_B` and `sun_B` between grid points are unit vectors (a chord of the 30-degree grid is cos 15 degrees =
    0.966 long midway); on the aos = 0 line, midway between two aoa points, the flow is the exact one."""
    table = tables.open_table(table_nc)
    at = interpolation.Interpolator(table, ["aoa", "aos"], method)
    rng = np.random.default_rng(4)
    got = at(aoa=rng.uniform(-180, 180, 50), aos=rng.uniform(-60, 60, 50))
    for name in ("flow_B", "sun_B"):
        np.testing.assert_allclose(np.linalg.norm(got[name], axis=-1), 1.0, rtol=0, atol=1e-12)
    if method == "linear":
        flow = at(aoa=15.0, aos=0.0)["flow_B"]
        np.testing.assert_allclose(flow, [np.cos(np.radians(15.0)), 0.0, np.sin(np.radians(15.0))], rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_lookup_at_a_grid_point_equals_the_table_and_run(table_nc, method, capsys):
    rc, out, err = cli(capsys, "lookup", table_nc, "--aoa", 30, "--aos", 30, "--method", method, "--json")
    assert rc == 0, err
    looked = json.loads(out)
    rc, out, err = cli(capsys, "run", CUBESAT, "--aoa", 30, "--aos", 30, "--json")
    run = json.loads(out)
    for model in ("aero", "srp"):
        for key in ("force", "torque"):
            expected = np.array(run["by_model"][model][key])
            np.testing.assert_allclose(looked["by_model"][model][key], expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    # The table's coefficients use one reference area for every attitude; `run` uses the
    # projected area there: the products are the same force.
    table = tables.open_table(table_nc)
    area = float(table["reference_area"])
    assert looked["reference_area"] == pytest.approx(area) and table["reference_area"].attrs["source"].startswith("largest")
    assert area == pytest.approx(float(table["projected_area_flow"].max()))
    for name in ("CD", "CL", "CR"):
        assert looked["coefficients"][name] * area == pytest.approx(run["coefficients"][name] * run["reference_area"], rel=1e-9)


def test_table_points_equal_run_with_environment_axes(tmp_path, capsys):
    out = tmp_path / "env.nc"
    rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "0:60:30", "--aos", "0", "--axis", "environment.altitude_km=300,500",
                     "--out", out, "--quiet", *FAST)
    assert rc == 0, err
    table = tables.open_table(out)
    for h in (300.0, 500.0):
        rc, text, _ = cli(capsys, "run", CUBESAT, "--aoa", 60, "--aos", 0, "--set", f"environment.altitude_km={h}", *FAST, "--json")
        run = json.loads(text)
        point = table.sel({"environment.altitude_km": h, "aoa": 60.0, "aos": 0.0})
        for model in ("aero", "srp"):
            np.testing.assert_allclose(point[f"force_{model}"].values, run["by_model"][model]["force"], rtol=1e-12)


def test_an_altitude_axis_beside_another_axis_kept(tmp_path, capsys):
    """A TPMC table over the altitude and the Sun's distance: interpolating along the altitude with the other axis
    kept gives, at each of its values, what giving it does (the dynamic pressure, over both axes, was reshaped
    for one: a traceback); `lookup` without it is a one-line error naming it, and `--at` a bad value names --at."""
    out = tmp_path / "two.nc"
    rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "0:30:30", "--aos", "0", "--axis", "environment.altitude_km=300,400",
                     "--axis", "environment.sun_distance_au=0.98,1.02", "--out", out, "--quiet", *FAST,
                     "--set", "models.aero_method=tpmc", "--set", "tpmc.molecules=2000")
    assert rc == 0, err
    table = tables.open_table(out)
    height = {interpolation.ALTITUDE: 350.0}
    kept = interpolation.interpolate(table, aoa=10.0, aos=0.0, **height)
    for k, au in enumerate(table["environment.sun_distance_au"].values):
        one = interpolation.interpolate(table, aoa=10.0, aos=0.0, **height, **{"environment.sun_distance_au": float(au)})
        for name in ("force_aero", "force_aero_se", "CD", "force_srp", "dynamic_pressure"):
            np.testing.assert_allclose(kept[name].isel({"environment.sun_distance_au": k}).values, one[name].values,
                                       rtol=1e-12, atol=0, err_msg=(name, au))
    rc, text, err = cli(capsys, "lookup", out, "--aoa", 10, "--aos", 0, "--at", "environment.altitude_km=350")
    assert rc == 2 and err.count("\n") == 1 and "varies along environment.sun_distance_au" in err, err
    rc, text, err = cli(capsys, "lookup", out, "--aoa", 10, "--aos", 0, "--at", "environment.altitude_km=high")
    assert rc == 2 and err.startswith("disturb: error: --at 'environment.altitude_km=high'"), err


def test_lookup_along_an_altitude_axis_follows_the_exponential_atmosphere(tmp_path, capsys):
    """`lookup --at environment.altitude_km=H` (it raised a traceback: the free stream's variables have the altitude
    axis only): at a grid point `run`'s loads to 1e-9; between points of a 50 km grid the aerodynamic loads, as loads
    per dynamic pressure times the dynamic pressure interpolated as its logarithm, within 2 % (linear) and 0.5 %
    (cubic) of `run`, where interpolating the loads themselves is 11 % off at 325 km. Along an explicit density, to
    which the loads are proportional, the plain interpolation is exact: 1e-9."""
    out = tmp_path / "alt.nc"
    heights = [300, 350, 400, 450, 500]
    rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "0", "--aos", "0", "--axis",
                     "environment.altitude_km=" + ",".join(map(str, heights)), "--out", out, "--quiet", *FAST)
    assert rc == 0, err
    table = tables.open_table(out)
    for h, tolerance in ((400, {"linear": 1e-9, "cubic": 1e-9}), (325, {"linear": 0.02, "cubic": 0.005}),
                         (425, {"linear": 0.02, "cubic": 0.005})):
        rc, text, err = cli(capsys, "run", CUBESAT, "--aoa", 0, "--aos", 0, "--set", f"environment.altitude_km={h}", *FAST, "--json")
        run = json.loads(text)["by_model"]
        for method, rel in tolerance.items():
            rc, text, err = cli(capsys, "lookup", out, "--aoa", 0, "--aos", 0, "--at", f"environment.altitude_km={h}",
                                "--method", method, "--json")
            assert rc == 0, err
            looked = json.loads(text)["by_model"]
            for model in ("aero", "srp"):
                for key in ("force", "torque"):
                    expected = np.array(run[model][key])
                    np.testing.assert_allclose(looked[model][key], expected, rtol=0, atol=rel * np.abs(expected).max(),
                                               err_msg=(h, method, model, key))
    naive = np.interp(325.0, heights, table["force_aero"].values[:, 0, 0, 0])
    rc, text, err = cli(capsys, "run", CUBESAT, "--aoa", 0, "--aos", 0, "--set", "environment.altitude_km=325", *FAST, "--json")
    assert abs(naive / json.loads(text)["by_model"]["aero"]["force"][0] - 1.0) > 0.05
    # Along an explicit density the loads are proportional to it: plain linear interpolation, exact.
    # The density is given by the axis alone (the configuration was checked without it: "missing density").
    out, stream = tmp_path / "rho.nc", ["--set", "environment.temperature=1000.0", "--set", "environment.molar_mass=16.0"]
    rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "0", "--aos", "0", "--axis", "environment.density=1e-12,3e-12",
                     "--out", out, "--quiet", *FAST, *stream)
    assert rc == 0, err
    rc, text, err = cli(capsys, "lookup", out, "--aoa", 0, "--aos", 0, "--at", "environment.density=2e-12", "--json")
    assert rc == 0, err
    rc, run, _ = cli(capsys, "run", CUBESAT, "--aoa", 0, "--aos", 0, "--set", "environment.density=2e-12", *FAST, *stream,
                     "--json")
    np.testing.assert_allclose(json.loads(text)["by_model"]["aero"]["force"], json.loads(run)["by_model"]["aero"]["force"],
                               rtol=1e-9)


def test_lookup_up_to_the_vacuum_equals_run_at_every_gas_filled_grid_point(tmp_path, capsys):
    """An altitude axis that ends above the atmosphere's top (2,000 km: no gas, the aero coefficients and their
    standard errors undefined) with TPMC beside every model: a linear `lookup` at each grid point gives `run`'s
    coefficients and TPMC standard errors there, to 1e-9, the last gas-filled point included (its cell's far corner,
    of weight 0, made it null), and null where there is no gas; between two gas-filled points, defined."""
    flags = [*FAST, "--set", "models.aero_method=tpmc", "--set", "tpmc.molecules=2000", "--set", "models.albedo=true",
             "--set", "models.earth_ir=true", "--set", "models.gravity_gradient=true"]
    out = tmp_path / "top.nc"
    rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "0:30:30", "--aos", "0", "--axis",
                     "environment.altitude_km=1500,1800,2100", "--out", out, "--quiet", *flags)
    assert rc == 0, err
    for h, gas in ((1500, True), (1800, True), (2100, False), (1650, True)):
        rc, text, err = cli(capsys, "lookup", out, "--aoa", 30, "--aos", 0, "--at", f"environment.altitude_km={h}", "--json")
        assert rc == 0, err
        looked = json.loads(text)
        assert (looked["coefficients"]["CD"] is not None) == gas and (looked["standard_error"]["CD"] is not None) == gas
        if h == 1650:
            continue
        rc, text, err = cli(capsys, "run", CUBESAT, "--aoa", 30, "--aos", 0, "--set", f"environment.altitude_km={h}",
                            *flags, "--json")
        run = json.loads(text)
        for name in ("CD", "CL", "Cmy", "CR"):
            want, got = run["coefficients"][name], looked["coefficients"][name]
            assert (want is None and got is None) or got == pytest.approx(want, rel=1e-9), (h, name)
        for name in ("CD", "drag_aero"):
            want, got = run["standard_error"][name], looked["standard_error"][name]
            assert (want is None and got is None) or got == pytest.approx(want, rel=1e-9), (h, name)


def test_lookup_below_the_atmospheres_top_interpolates_per_dynamic_pressure(tmp_path, capsys):
    """An altitude axis whose last point has no gas (2,100 km): between the gas-filled points the loads are still
    interpolated per dynamic pressure (the zero turned that off for the whole table: the linear drag at 1,650 km was
    54 % off, the cubic one 4 times, and the cubic coefficients null everywhere). Linear within 6 % of `run` (4.7 %
    measured), cubic within 0.2 % (0.03 %), the cubic CD within 1e-3; in the cell towards the vacuum the drag falls
    linearly to 0 (of its sign, below the last gas-filled point's) and the coefficients are null; at the last
    gas-filled point and the first without gas every model's loads (SRP, albedo, Earth IR and gravity gradient beside
    the aero) are `run`'s to 1e-9, linear and cubic. The same axis given in descending order gives the same lookups;
    cubic with 3 gas-filled points is a one-line error."""
    heights = [900, 1200, 1500, 1800, 2100]
    flags = [*FAST, "--set", "models.albedo=true", "--set", "models.earth_ir=true", "--set", "models.gravity_gradient=true"]
    files = {}
    for order, values in (("up", heights), ("down", heights[::-1])):
        files[order] = tmp_path / f"{order}.nc"
        rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "30", "--aos", "0", "--axis",
                         f"environment.altitude_km={','.join(map(str, values))}", "--out", files[order], "--quiet", *flags)
        assert rc == 0, err

    def looked(h, method, order="up"):
        rc, text, err = cli(capsys, "lookup", files[order], "--aoa", 30, "--aos", 0, "--at", f"environment.altitude_km={h}",
                            "--method", method, "--json")
        assert rc == 0, err
        return json.loads(text)

    runs = {}
    for h in (1650, 1800, 2100):
        rc, text, err = cli(capsys, "run", CUBESAT, "--aoa", 30, "--aos", 0, "--set", f"environment.altitude_km={h}", *flags,
                            "--json")
        assert rc == 0, err
        runs[h] = json.loads(text)
    for h in (1800, 2100):
        assert set(runs[h]["by_model"]) == {"aero", "srp", "albedo", "earth_ir", "gravity_gradient"}
        for method in ("linear", "cubic"):
            grid = looked(h, method)
            for model, loads in runs[h]["by_model"].items():
                for key in ("force", "torque"):
                    expected = np.array(loads[key])
                    np.testing.assert_allclose(grid["by_model"][model][key], expected, rtol=0,
                                               atol=1e-9 * np.abs(expected).max(), err_msg=(h, method, model, key))
    run = runs[1650]
    drag = lambda d: -d["by_model"]["aero"]["force"][0]  # the flow along +x
    for method, tolerance in (("linear", 0.06), ("cubic", 0.002)):
        assert drag(looked(1650, method)) == pytest.approx(drag(run), rel=tolerance), method
    assert looked(1650, "cubic")["coefficients"]["CD"] == pytest.approx(run["coefficients"]["CD"], rel=1e-3)
    last = drag(looked(1800, "linear"))
    for method in ("linear", "cubic"):
        top = looked(2000, method)
        assert drag(top) == pytest.approx(last / 3, rel=1e-9) and top["coefficients"]["CD"] is None, method
    for h in (1000, 1650, 1800, 2000):
        for method in ("linear", "cubic"):
            np.testing.assert_allclose(looked(h, method, "down")["by_model"]["aero"]["force"],
                                       looked(h, method)["by_model"]["aero"]["force"], rtol=1e-12, atol=0)
    # Points below and above the last gas-filled one in one call: each as alone.
    at = interpolation.Interpolator(tables.open_table(files["up"]), ["aoa", "aos", interpolation.ALTITUDE], "cubic")
    heights = np.array([2000.0, 1000.0, 1800.0, 2100.0, 1650.0])
    together = at(aoa=np.full(5, 30.0), aos=np.zeros(5), **{interpolation.ALTITUDE: heights})
    for i, h in enumerate(heights):
        alone = at(aoa=30.0, aos=0.0, **{interpolation.ALTITUDE: h})
        for name in ("force_aero", "CD", "force_srp"):
            np.testing.assert_array_equal(together[name][i], alone[name], err_msg=(h, name))
    short = tmp_path / "short.nc"
    rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "30", "--aos", "0", "--axis", "environment.altitude_km=1200,1500,1800,2100",
                     "--out", short, "--quiet", *flags)
    assert rc == 0, err
    rc, _, err = cli(capsys, "lookup", short, "--aoa", 30, "--aos", 0, "--at", "environment.altitude_km=1650", "--method", "cubic")
    assert rc == 2 and err.count("\n") == 1 and "4 points along environment.altitude_km with gas" in err


def test_lookup_along_an_altitude_axis_with_tpmc_and_every_model(tmp_path, capsys):
    """TPMC aerodynamics beside SRP, albedo, Earth IR and the gravity gradient over an altitude axis: at a grid point
    `lookup` (linear and cubic) gives every model's loads and TPMC's standard errors of `run` there, to 1e-9; between
    points the drag is `run`'s within 3 combined standard errors (the run draws its own molecules), and its standard
    error, interpolated per dynamic pressure, is the run's within 20 %."""
    flags = [*FAST, "--set", "models.aero_method=tpmc", "--set", "tpmc.molecules=4000", "--set", "models.albedo=true",
             "--set", "models.earth_ir=true", "--set", "models.gravity_gradient=true"]
    out = tmp_path / "alt.nc"
    rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "0", "--aos", "0", "--axis", "environment.altitude_km=300,350,400,450,500",
                     "--out", out, "--quiet", *flags)
    assert rc == 0, err
    for h in (400, 325):
        rc, text, err = cli(capsys, "run", CUBESAT, "--aoa", 0, "--aos", 0, "--set", f"environment.altitude_km={h}", *flags, "--json")
        assert rc == 0, err
        run = json.loads(text)
        assert set(run["by_model"]) == {"aero", "srp", "albedo", "earth_ir", "gravity_gradient"}
        for method in ("linear", "cubic"):
            rc, text, err = cli(capsys, "lookup", out, "--aoa", 0, "--aos", 0, "--at", f"environment.altitude_km={h}",
                                "--method", method, "--json")
            assert rc == 0, err
            looked = json.loads(text)
            if h == 400:
                for model, loads in run["by_model"].items():
                    for key in ("force", "torque"):
                        expected = np.array(loads[key])
                        np.testing.assert_allclose(looked["by_model"][model][key], expected, rtol=0,
                                                   atol=1e-9 * np.abs(expected).max(), err_msg=(method, model, key))
                for key in ("force_aero", "torque_aero", "drag_aero", "lift_aero"):
                    np.testing.assert_allclose(looked["standard_error"][key], run["standard_error"][key], rtol=1e-9,
                                               err_msg=(method, key))
            else:
                drag = lambda d: -d["by_model"]["aero"]["force"][0]  # the flow along +x
                se_run, se_looked = run["standard_error"]["drag_aero"], looked["standard_error"]["drag_aero"]
                assert abs(drag(looked) - drag(run)) < 3 * np.hypot(se_run, se_looked), method
                assert se_looked == pytest.approx(se_run, rel=0.2), method


def test_tracking_arrays_table_point_equals_run_with_tpmc_and_bounced_light(tmp_path, capsys):
    """The Sun-tracking box-wing with TPMC and 3-bounce SRP: a sweep's five attitudes share one pose (the Sun fixed in
    the body frame), which builds the boxes in front of its faces (`Tracer.clearance_for`), where `run`'s one attitude
    on that pose traces every ray; the table point, `lookup` there (linear and cubic) and `run` agree to 1e-9, the
    TPMC standard errors too."""
    # Meshed as configured (2,056 triangles: a pose's boxes pay for 3 attitudes), not `FAST`'s coarse 40.
    flags = ["--set", "visibility.samples=4", "--set", "models.aero_method=tpmc", "--set", "tpmc.molecules=4000",
             "--set", "radiation.bounces=3", "--set", "radiation.diffuse_rays=2", "--sun", "0.3,-0.8,0.5"]
    tracking = CONFIGS / "box-wing-tracking.toml"
    out = tmp_path / "tracking.nc"
    rc, _, err = cli(capsys, "sweep", tracking, "--aoa", "0:60:15", "--aos", "0", "--out", out, "--quiet", *flags)
    assert rc == 0, err
    table = tables.open_table(out)
    rc, text, err = cli(capsys, "run", tracking, "--aoa", 30, "--aos", 0, *flags, "--json")
    assert rc == 0, err
    run = json.loads(text)
    point = table.sel({"aoa": 30.0, "aos": 0.0})
    for model in ("aero", "srp"):
        expected = np.array(run["by_model"][model]["force"])
        np.testing.assert_allclose(point[f"force_{model}"].values, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    for method in ("linear", "cubic"):
        rc, text, err = cli(capsys, "lookup", out, "--aoa", 30, "--aos", 0, "--method", method, "--json")
        assert rc == 0, err
        looked = json.loads(text)
        for model in ("aero", "srp"):
            for key in ("force", "torque"):
                expected = np.array(run["by_model"][model][key])
                np.testing.assert_allclose(looked["by_model"][model][key], expected, rtol=0,
                                           atol=1e-9 * np.abs(expected).max(), err_msg=(method, model, key))
        np.testing.assert_allclose(looked["standard_error"]["drag_aero"], run["standard_error"]["drag_aero"], rtol=1e-9)


@pytest.mark.parametrize("suffix", [".nc", ".csv"])
def test_lookup_between_tpmc_attitudes_gives_the_interpolated_values_standard_error(tmp_path, capsys, suffix):
    """A TPMC table written to a file and read back: `lookup` a quarter of the way between two attitudes (independent
    molecules) gives the standard error of the interpolated value, sqrt(w0^2 se0^2 + w1^2 se1^2) of the grid points'
    errors, not the errors interpolated like the loads (NetCDF and CSV alike: the variables keep their statistic)."""
    out = tmp_path / f"t{suffix}"
    rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "0:40:40", "--aos", "0", "--out", out, "--quiet", *FAST,
                     "--set", "models.aero_method=tpmc", "--set", "tpmc.molecules=4000")
    assert rc == 0, err
    se = {}
    for aoa in (0, 10, 40):
        rc, text, err = cli(capsys, "lookup", out, "--aoa", aoa, "--aos", 0, "--json")
        assert rc == 0, err
        se[aoa] = json.loads(text)["standard_error"]
    for key in ("drag_aero", "CD", "force_aero", "torque_aero"):
        want = np.hypot(0.75 * np.array(se[0][key]), 0.25 * np.array(se[40][key]))
        np.testing.assert_allclose(se[10][key], want, rtol=1e-12, err_msg=key)
        assert np.all(np.array(se[10][key]) < 0.75 * np.array(se[0][key]) + 0.25 * np.array(se[40][key])), key


@pytest.mark.parametrize("extra", [[], ["radiation.bounces=2", "radiation.diffuse_rays=2", "models.aero_method=tpmc",
                                         "tpmc.molecules=4000"]], ids=["panel", "tpmc-bounces"])
def test_orbit_step_equals_evaluate_with_that_steps_environment_and_attitude(tmp_path, capsys, extra):
    """A lit step of a corotating seed-atmosphere orbit, evaluated alone through the API with the
    step's altitude, speed, Sun distance and body-frame directions: the same loads to 1e-12, with the
    panel models and with TPMC and bounced SRP (and the same TPMC standard errors)."""
    out = tmp_path / "o.nc"
    sets = [a for kv in extra for a in ("--set", kv)]
    rc, _, err = cli(capsys, "orbit", CUBESAT, "--duration", 600, "--step", 60, "--set", "orbit.i_deg=51.6", *FAST, *sets,
                     "--out", out)
    assert rc == 0, err
    ds = table_files.read_netcdf(out)
    lit = np.flatnonzero(ds["sunlit_fraction"].values == 1.0)
    assert len(lit)
    k = int(lit[len(lit) // 2])
    step = {name: ds[name].values[k].tolist() for name in ("altitude", "speed", "sun_distance", "flow_body", "sun_body", "nadir_body")}
    models = list(ds["model"].values[:-1])
    force, torque = ds["force"].values[:, k], ds["torque"].values[:, k]
    config = load_config(CUBESAT, [*(FAST[1::2]), *extra, f"environment.altitude_km={step['altitude'] / 1000.0!r}",
                                   f"environment.speed={step['speed']!r}", f"environment.sun_distance_au={step['sun_distance']!r}"])
    sc = build_spacecraft(config)
    cases = Cases(*(np.array([step[name]]) for name in ("flow_body", "sun_body", "nadir_body")))
    from disturb.raytrace import TraceSettings

    alone = evaluate(sc, from_config(config), cases, models, tracing=TraceSettings.from_config(config))
    for i, m in enumerate(models):
        np.testing.assert_allclose(force[i], alone.by_model[m].force[0], rtol=1e-12, atol=1e-30)
        np.testing.assert_allclose(torque[i], alone.by_model[m].torque[0], rtol=1e-12, atol=1e-30)
    if extra:
        np.testing.assert_allclose(ds["torque_aero_se"].values[k], alone.standard_error["torque_aero"][0], rtol=1e-12)


@pytest.mark.parametrize("models, tracing", [(["aero"], {"aero_method": "tpmc", "molecules": 8192}),
                                             (["srp", "albedo"], {"bounces": 2, "diffuse_rays": 4})], ids=["tpmc", "bounces"])
def test_random_tracing_is_the_same_for_an_attitude_off_in_its_last_bits(models, tracing):
    """The CubeSat along +x, where faces lie along the flow and the Sun: the same direction off by 1e-17 (an orbit
    step's rotations against `disturb run`'s) gives the same test molecules and bounced rays, to 1e-12. It flipped
    which faces count as lit or drifted towards, and with them the draws: 0.1 % on the torque's y, 200 % on x."""
    from disturb.raytrace import TraceSettings

    config = load_config(CUBESAT, [])
    sc, env = build_spacecraft(config), from_config(config)
    loads = []
    for tilt in ([0.0, 0.0], [1e-17, -3e-17], [-1e-17, 2e-17]):
        x = np.array([[1.0, *tilt]]) / np.linalg.norm([1.0, *tilt])
        cases = Cases(x, x, np.array([[0.0, 0.0, 1.0]]))
        result = evaluate(sc, env, cases, models, tracing=TraceSettings(**tracing))
        loads.append(np.concatenate([result.by_model[m].torque[0] for m in models]))
    for other in loads[1:]:
        np.testing.assert_allclose(other, loads[0], rtol=1e-12, atol=1e-12 * np.abs(loads[0]).max())


def plate(path):
    """A single 1 m x 1 m plate in the x-y plane (normal +z), one group."""
    trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]], process=False).export(path)
    return path


@pytest.mark.parametrize("attitude", [["--aoa", "0"], ["--euler", "ZYX:0,0,0"], ["--quat", "1,0,0,0"]])
def test_edge_on_plate_has_undefined_coefficients_by_every_attitude_flag(tmp_path, capsys, attitude):
    """Seen edge-on (flow along +x, in its plane) the plate has no projected area: the coefficients
    are null, not 1e15 (which --aoa, --euler and --quat gave differently by round-off)."""
    mesh = plate(tmp_path / "plate.stl")
    rc, out, err = cli(capsys, "run", mesh, *attitude, "--com", "0.5,0.5,0", "--json")
    assert rc == 0, err
    data = json.loads(out)
    assert data["reference_area"] is None
    assert all(v is None for v in data["coefficients"].values()), data["coefficients"]
    assert np.all(np.isfinite(data["force"]))
    rc, out, err = cli(capsys, "run", mesh, *attitude, "--com", "0.5,0.5,0")
    assert "reference area undefined" in out


def test_edge_on_attitudes_in_a_table_have_finite_coefficients(tmp_path, capsys):
    mesh = plate(tmp_path / "plate.stl")
    out = tmp_path / "p.nc"
    rc, _, err = cli(capsys, "sweep", mesh, "--aoa", "0:90:15", "--aos", "0", "--com", "0.5,0.5,0", "--out", out, "--quiet")
    assert rc == 0, err
    table = tables.open_table(out)
    assert float(table["reference_area"]) == pytest.approx(1.0, rel=1e-9)  # the plate face-on
    assert np.all(np.isfinite(table["CD"].values))
    # Two-sided plate, diffuse, at 90 deg (face-on): CD from the force and the fixed area.
    cd = table["CD"].sel(aoa=90.0, aos=0.0).item()
    force = table["force_aero"].sel(aoa=90.0, aos=0.0).values
    q = float(table["dynamic_pressure"])
    assert cd == pytest.approx(-force[2] / (q * 1.0), rel=1e-12)


def test_duplicate_faces_are_removed_with_a_warning(tmp_path, capsys):
    box = trimesh.creation.box()
    single, double = tmp_path / "box.stl", tmp_path / "twice.stl"
    box.export(single)
    trimesh.Trimesh(box.vertices, np.vstack([box.faces, box.faces]), process=False).export(double)
    rc, one, _ = cli(capsys, "run", single, "--aoa", 20, "--aos", 10, "--json")
    rc, two, err = cli(capsys, "run", double, "--aoa", 20, "--aos", 10, "--json")
    assert rc == 0
    assert "12 faces repeat another face exactly and are removed" in err
    one, two = json.loads(one), json.loads(two)
    np.testing.assert_allclose(two["force"], one["force"], rtol=1e-12)
    assert two["reference_area"] == pytest.approx(one["reference_area"], rel=1e-12)


def test_mesh_inertia_with_a_configured_centre_of_mass_is_warned_about(capsys):
    rc, _, err = cli(capsys, "run", CUBESAT, "--set", "models.gravity_gradient=true", *FAST)
    assert rc == 0
    assert "the gravity gradient uses the mesh's inertia" in err
    rc, _, err = cli(capsys, "run", CUBESAT, "--set", "models.gravity_gradient=true", "--set", "spacecraft.inertia=[[1,0,0],[0,2,0],[0,0,3]]", *FAST)
    assert "mesh's inertia" not in err


# --- damaged and incomplete tables -------------------------------------------------------


@pytest.fixture(scope="module")
def table_csv(tmp_path_factory):
    out = tmp_path_factory.mktemp("csv") / "t.csv"
    assert main(["sweep", str(CUBESAT), "--aoa", "-90:90:30", "--aos", "0:20:10", "--out", str(out), "--quiet", *FAST]) == 0
    return out


def test_csv_cut_at_a_line_is_refused_naming_the_variable_and_attitude(table_csv, tmp_path, capsys):
    lines = table_csv.read_text().splitlines(keepends=True)
    cut = tmp_path / "cut.csv"
    cut.write_text("".join(lines[: len(lines) // 2]))
    shutil.copy(table_files.sidecar(table_csv), table_files.sidecar(cut))
    rc, _, err = cli(capsys, "lookup", cut, "--aoa", 0, "--aos", 10)
    assert rc == 2
    assert err.count("\n") == 1 and "missing or non-finite values, the first at" in err and "incomplete" in err


def test_csv_with_a_nan_is_refused(table_csv, tmp_path, capsys):
    text = table_csv.read_text().splitlines(keepends=True)
    column = text[0].split(",").index("torque_srp_y [N m]")
    cells = text[1].rstrip("\n").split(",")  # the first attitude: aoa -90, aos 0
    cells[column] = "nan"
    text[1] = ",".join(cells) + "\n"
    bad = tmp_path / "nan.csv"
    bad.write_text("".join(text))
    shutil.copy(table_files.sidecar(table_csv), table_files.sidecar(bad))
    with pytest.raises(Exception, match="torque_srp has 1 missing or non-finite values, the first at aoa = -90"):
        tables.open_table(bad)


def test_damaged_netcdf_is_one_line_error(table_nc, tmp_path, capsys):
    data = bytearray(table_nc.read_bytes())
    for offset, length in ((0, 8), (len(data) // 2, 4000)):
        damaged = tmp_path / f"damaged-{offset}.nc"
        copy = bytearray(data)
        copy[offset : offset + length] = os.urandom(length)
        damaged.write_bytes(bytes(copy))
        rc, out, err = cli(capsys, "lookup", damaged, "--aoa", 30, "--aos", 30)
        assert rc == 2, out
        assert err.startswith("disturb: error: ") and err.count("\n") == 1 and "Traceback" not in err


# --- concurrency, interruption, resume -----------------------------------------------------


def test_second_sweep_on_the_same_output_is_refused_while_the_first_runs(tmp_path, capsys):
    out = tmp_path / "r.nc"
    holder = ChunkStore(sweeps.partial_folder(out), "another configuration")
    try:
        rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "0:30:10", "--out", out, "--quiet", *FAST)
    finally:
        holder.close()
    assert rc == 2
    assert f"another sweep (process {os.getpid()}) is writing this table" in err
    assert not out.exists()
    rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "0:30:10", "--out", out, "--quiet", *FAST)
    assert rc == 0, err


SWEEP = [sys.executable, "-m", "disturb.cli", "sweep", str(CUBESAT), "--aoa", "-180:180:5", "--aos", "-30:30:10",
         "--chunk", "8", "--quiet", *FAST]


def test_killed_sweeps_resume_to_the_identical_table(tmp_path):
    """SIGKILL at three moments, then resume: the same numbers as one uninterrupted sweep, no
    temporary or partial files left."""
    clean = tmp_path / "clean.nc"
    subprocess.run([*SWEEP, "--out", str(clean), "--no-resume"], check=True, capture_output=True)
    out = tmp_path / "r.nc"
    rng = np.random.default_rng(7)
    for _ in range(3):
        proc = subprocess.Popen([*SWEEP, "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(1.5 + rng.uniform(0.0, 1.0))
        proc.kill()
        proc.wait()
    done = subprocess.run([*SWEEP, "--out", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    a, b = tables.open_table(clean), tables.open_table(out)
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clean.nc", "r.nc"]


def test_damaged_chunk_is_computed_again(tmp_path):
    out = tmp_path / "r.nc"
    proc = subprocess.Popen([*SWEEP, "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    folder = sweeps.partial_folder(out)
    deadline = time.time() + 60
    while time.time() < deadline and len(list(folder.glob("chunk-*.npz"))) < 2:
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    chunks = sorted(folder.glob("chunk-*.npz"))
    assert chunks
    chunks[0].write_bytes(chunks[0].read_bytes()[:100])  # a chunk cut short by the kill
    done = subprocess.run([*SWEEP, "--out", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert not folder.exists()
    clean = tmp_path / "clean.nc"
    subprocess.run([*SWEEP, "--out", str(clean), "--no-resume"], check=True, capture_output=True)
    np.testing.assert_array_equal(tables.open_table(out)["force_aero"].values, tables.open_table(clean)["force_aero"].values)


def test_stale_temporary_files_of_a_killed_writer_are_removed(tmp_path, capsys):
    out = tmp_path / "t.nc"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".t.{dead.pid}-0123456789ab.nc"
    stale.write_bytes(b"half a file")
    rc, _, err = cli(capsys, "sweep", CUBESAT, "--aoa", "0:30:10", "--out", out, "--quiet", *FAST)
    assert rc == 0, err
    assert not stale.exists() and out.exists()


@pytest.mark.parametrize("dask", [False, True], ids=["local", "dask-local"])
def test_repeated_ctrl_c_prints_only_interrupted(tmp_path, dask):
    """Three SIGINTs 50 ms apart: one line, exit 130, no traceback from threads or Dask workers. The sweep is ten
    thousand attitudes (the last --aoa counts), so that it is still running when they come on a fast machine."""
    argv = [*SWEEP, "--aoa", "-180:180:0.25", "--out", str(tmp_path / "i.nc"), *(["--dask", "local"] if dask else [])]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Once the sweep runs (its chunk folder is there; with Dask, once the workers have started too).
    folder = sweeps.partial_folder(tmp_path / "i.nc")
    deadline = time.time() + 60
    while time.time() < deadline and not folder.exists():
        time.sleep(0.05)
    time.sleep(3.0 if dask else 0.5)
    for _ in range(3):
        proc.send_signal(signal.SIGINT)
        time.sleep(0.05)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["disturb: interrupted"], err


def test_a_ctrl_c_swallowed_on_its_way_still_ends_the_command(capsys, monkeypatch):
    """Ctrl-C's KeyboardInterrupt raised inside a callback whose exceptions Python swallows (as distributed's gc
    callback did under CI load, the sweep then running on to exit 0): the command still ends as interrupted, 130 and
    one line, and the swallowed exception is not reported, nor the error a later callback then raises (distributed's
    gc callback, cut off between its halves, failed its own assertion: "Exception ignored in ... GCDiagnosis")."""
    import gc

    from disturb import cli as cli_module
    from disturb.commands import info

    class Collected:
        def __del__(self):  # an exception here is "ignored" by Python, as in a gc callback
            cli_module._interrupt(signal.SIGINT, None)

    class Broken:
        def __del__(self):  # what the interrupted callback leaves behind: its next call fails on its own
            raise AssertionError("self._cur_start is None")

    def command(args):
        Collected()
        gc.collect()
        Broken()
        gc.collect()
        return 0

    monkeypatch.setattr(info, "command", command)
    assert main(["info", str(CUBESAT)]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["disturb: interrupted"], err


def test_an_error_in_a_callback_without_a_ctrl_c_is_reported_as_python_does(capsys, monkeypatch):
    """The hook that hides what a Ctrl-C leaves behind hides nothing before one: an error in a callback is reported
    ("Exception ignored in ...") and the command ends as it would."""
    import gc

    from disturb.commands import info

    class Broken:
        def __del__(self):
            raise AssertionError("a real bug")

    def command(args):
        Broken()
        gc.collect()
        return 0

    monkeypatch.setattr(info, "command", command)
    assert main(["info", str(CUBESAT)]) == 0
    err = capsys.readouterr().err
    assert "Exception ignored" in err and "a real bug" in err, err


def test_a_ctrl_c_turned_into_another_error_still_ends_the_command(capsys, monkeypatch):
    """Ctrl-C landing inside library code that raises an error of its own while unwinding (zipfile's close, cut off
    inside `np.savez` as a chunk was saved, raised ValueError and CI saw its traceback): 130 and one line."""
    from disturb import cli as cli_module
    from disturb.commands import info

    def command(args):
        try:
            cli_module._interrupt(signal.SIGINT, None)
        except KeyboardInterrupt:  # what zipfile's close does when the interrupt cuts off its writing handle
            raise ValueError("Can't close the ZIP file while there is an open writing handle on it.")

    monkeypatch.setattr(info, "command", command)
    assert main(["info", str(CUBESAT)]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["disturb: interrupted"], err


@pytest.mark.parametrize("extra", [[], ["environment.composition={O = 0.7, N2 = 0.3}"],
                                   ["environment.composition={O = 0.2, N2 = 0.5, He = 0.3, basis = \"number\"}"],
                                   ["environment.accommodation=goodman", "models.gas_surface=dria"]])
def test_a_validated_configuration_validates_to_itself(extra):
    """Sweeps validate `config.data` again (once per axis value, and in each chunk): that must give
    the same configuration back, for every bundled configuration (a composition did not: sweeps failed)."""
    from disturb.config import from_dict, load_config

    for path in sorted(CONFIGS.glob("*.toml")):
        config = load_config(path, extra)
        assert from_dict(config.data, config.path).data == config.data, path.name
