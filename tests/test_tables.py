"""Lookup tables: exact at the grid points, interpolation against closed forms, writers, Dask.

Meshes are small (the 3U CubeSat refined to 272 elements, 4 rays each; a unit cube; the
icosphere) so the whole file runs in seconds.
"""

from __future__ import annotations

import hashlib
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import trimesh
import xarray as xr

from disturb import attitude, interpolation, sweep as sweeps, tables
from disturb.analysis import Cases, enabled_models, evaluate
from disturb.config import load_config
from disturb.environment import from_config
from disturb.errors import DisturbError
from disturb.spacecraft import build_spacecraft


CUBESAT = """
center_of_mass = [0.0, 0.0, -0.02]
inertia = [[0.05, 0.0, 0.0], [0.0, 0.06, 0.0], [0.0, 0.0, 0.01]]
[materials.cell]
specular = 0.1
diffuse = 0.2
[groups.panel_px]
material = "cell"
two_sided = true
[groups.panel_mx]
material = "cell"
two_sided = true
[groups.panel_py]
material = "cell"
two_sided = true
[groups.panel_my]
material = "cell"
two_sided = true
[models]
aero = true
srp = true
gravity_gradient = true
[visibility]
samples = 4
max_edge = 0.1
"""

AERO_ONLY = """
[models]
aero = true
srp = false
[visibility]
samples = 1
max_edge = 0
"""


@pytest.fixture
def cubesat(write_config):
    return load_config(write_config(CUBESAT, mesh="cubesat-3u.obj"))


@pytest.fixture
def cube(write_config, tmp_path):
    """A unit cube centred on the origin: projected area |dx| + |dy| + |dz| m^2."""
    path = tmp_path / "cube.stl"
    trimesh.creation.box(extents=(1.0, 1.0, 1.0)).export(path)
    return load_config(write_config(AERO_ONLY, mesh=path))


def close(a, b, rtol=1e-12, atol=1e-300):
    """|a - b| <= rtol * max|b| + atol over each variable's components (zero components included)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.all(np.abs(a - b) <= rtol * np.max(np.abs(b)) + atol)


# --- sweeps -------------------------------------------------------------------------


def test_ranges_include_stop_on_grid_only():
    assert attitude.parse_range("-10:10:5", "--aoa").tolist() == [-10, -5, 0, 5, 10]
    assert attitude.parse_range("0:9:5", "--aoa").tolist() == [0, 5]
    assert np.allclose(attitude.parse_range("0:0.3:0.1", "--aoa"), [0, 0.1, 0.2, 0.3])
    assert attitude.parse_range("7", "--aos").tolist() == [7]
    for bad, why in (("10:0:5", "below START"), ("0:10:0", "positive"), ("0:10:-1", "positive"), ("a:b:c", "START:STOP:STEP")):
        with pytest.raises(DisturbError, match=why) as err:
            attitude.parse_range(bad, "--aoa")
        assert "--aoa" in str(err.value)


def test_sphere_grid_covers_every_direction():
    sweep = attitude.sphere_grid(5)
    assert sweep.shape == (72, 37) and len(sweep) == 2664
    d = attitude.flow_direction(sweep.flat_dcm)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-15)
    # Every direction of a dense random set is within half a grid diagonal of a grid point.
    probe = np.random.default_rng(0).normal(size=(5000, 3))
    probe /= np.linalg.norm(probe, axis=1, keepdims=True)
    nearest = np.degrees(np.arccos(np.clip((probe @ d.T).max(axis=1), -1, 1)))
    assert nearest.max() < 5.0 / np.sqrt(2) + 1e-9
    with pytest.raises(DisturbError, match="divide 180"):
        attitude.sphere_grid(7)


def test_fibonacci_directions_are_near_uniform():
    n = 500
    d = attitude.flow_direction(attitude.fibonacci_directions(n).flat_dcm)
    # The centroid of a uniform set vanishes; the spiral's is of order 1/n.
    assert np.linalg.norm(d.mean(axis=0)) < 1.0 / n
    # Each point's nearest neighbour sits near the mean spacing sqrt(4 pi / n).
    cos = d @ d.T
    np.fill_diagonal(cos, -1)
    spacing = np.arccos(cos.max(axis=1))
    mean = np.sqrt(4 * np.pi / n)
    assert 0.7 * mean < spacing.min() and spacing.max() < 1.3 * mean


def test_euler_grid_follows_the_sequence():
    sweep = attitude.parse_euler_grid("ZYX:0:90:30,0,0")
    assert sweep.shape == (4, 1, 1)
    yaw = np.radians([0, 30, 60, 90])
    # A yaw psi about z puts the reference x axis at (cos psi, -sin psi, 0) in body axes.
    expected = np.column_stack([np.cos(yaw), -np.sin(yaw), np.zeros(4)])
    assert np.allclose(attitude.flow_direction(sweep.flat_dcm), expected, atol=1e-15)


def test_quaternion_csv_header_comments_and_bad_rows(tmp_path):
    good = tmp_path / "q.csv"
    good.write_text("w,x,y,z\n# identity, then 90 deg about y\n1,0,0,0\n\n0.7071067811865476,0,0.7071067811865476,0\n")
    sweep = attitude.read_quaternions(good)
    assert sweep.shape == (2,)
    # 90 degrees about y carries the reference x axis to body -z... seen from the body: C e_x = (0, 0, 1).
    assert np.allclose(attitude.flow_direction(sweep.flat_dcm)[1], [0, 0, 1], atol=1e-12)
    bad = tmp_path / "bad.csv"
    bad.write_text("1,0,0,0\n0.5,0.5,0.5,0.4\n")
    with pytest.raises(DisturbError, match=r"bad.csv:2: .*norm 0\.95"):
        attitude.read_quaternions(bad)
    short = tmp_path / "short.csv"
    short.write_text("1,0,0\n")
    with pytest.raises(DisturbError, match="short.csv:1"):
        attitude.read_quaternions(short)


# --- exactness ----------------------------------------------------------------------


def single(config, dcm, sun=None):
    """`evaluate` of one attitude, as `disturb run` does it."""
    sc = build_spacecraft(config)
    flow = attitude.flow_direction(dcm)
    cases = Cases(flow[None], (flow if sun is None else sun)[None], attitude.nadir_direction(dcm)[None])
    return evaluate(sc, from_config(config), cases, enabled_models(config), config["models"]["gas_surface"])


def test_every_grid_point_equals_a_single_evaluation(cubesat):
    sweep = attitude.angle_grid(attitude.parse_range("-180:180:45", "--aoa"), attitude.parse_range("-90:90:45", "--aos"))
    table = sweeps.build_table(cubesat, sweep, chunk=7)  # chunks that split the grid's rows
    assert set(table.data_vars) >= {"force_aero", "torque_srp", "torque_gravity_gradient", "CD", "CR", "projected_area_sun"}
    for i, a in enumerate(table.aoa.values):
        for j, b in enumerate(table.aos.values):
            r = single(cubesat, attitude.from_angles(a, b))
            point = table.isel(aoa=i, aos=j)
            for model, loads in r.by_model.items():
                assert close(point[f"force_{model}"], loads.force[0]), (model, a, b)
                # A torque that vanishes by symmetry is rounding noise whose digits depend on the
                # batch (BLAS sums in another order): floor it at 1e-12 of |F| times the 1 m size.
                floor = 1e-12 * np.linalg.norm(loads.force[0]) * 1.0
                assert close(point[f"torque_{model}"], loads.torque[0], atol=floor), (model, a, b)
            # Coefficients that vanish by symmetry (CL at grazing) differ by summation order
            # only: compare each family relative to its largest member.
            families = [["CD", "CL"], ["Cmx", "Cmy", "Cmz"], ["CR"]]
            assert sorted(sum(families, [])) == sorted(r.coefficients)
            force_scale = max(abs(r.coefficients["CD"][0]), abs(r.coefficients["CL"][0]))
            # The table refers every coefficient to one area, a single run to its projected area.
            ratio = float(table["reference_area"]) / r.reference_area[0]
            for names in families:
                got = [float(point[k]) * ratio for k in names]
                floor = 1e-12 * force_scale if names[0] == "Cmx" else 1e-300  # as for the torques
                assert close(got, [r.coefficients[k][0] for k in names], atol=floor), (names, a, b)
            for k, v in r.projected_area.items():
                assert close(point[f"projected_area_{k}"], v[0]), (k, a, b)


def test_normalised_loads_are_independent_of_density(write_config):
    """Free-molecular force is q times a function of the speed ratio, which density leaves alone."""
    path = write_config(CUBESAT + "[environment]\ntemperature = 900.0\nmolar_mass = 16.0\nspeed = 7600.0\ndensity = 1e-12\n",
                        mesh="cubesat-3u.obj")
    config = load_config(path)
    sweep = attitude.angle_grid([0.0, 30.0, 60.0], [0.0, 20.0])
    table = sweeps.build_table(config, sweep, axes={"environment.density": [1e-12, 4e-12]})
    assert table.force_aero.dims == ("environment.density", "aoa", "aos", "axis")
    raw = table.force_aero.values
    assert close(raw[1], 4.0 * raw[0])
    assert close(table.force_aero_norm.values[1], table.force_aero_norm.values[0])
    assert close(table.force_aero_norm * table.dynamic_pressure, table.force_aero)
    assert table.force_aero_norm.attrs["units"] == "m2" and table.torque_aero_norm.attrs["units"] == "m3"


def test_srp_scales_with_inverse_square_distance(write_config):
    near = load_config(write_config(CUBESAT, mesh="cubesat-3u.obj"))
    far = load_config(write_config(CUBESAT, mesh="cubesat-3u.obj"), ["environment.sun_distance_au=2"])
    sweep = attitude.sphere_grid(60)
    t1, t2 = sweeps.build_table(near, sweep), sweeps.build_table(far, sweep)
    assert close(t2.force_srp, t1.force_srp / 4.0) and close(t2.torque_srp, t1.torque_srp / 4.0)
    assert close(t2.force_srp_norm, t1.force_srp_norm)


# --- interpolation ------------------------------------------------------------------


def cube_area(aoa, aos):
    a, b = np.radians(aoa), np.radians(aos)
    return np.abs(np.cos(a) * np.cos(b)) + np.abs(np.sin(b)) + np.abs(np.sin(a) * np.cos(b))


def test_cube_projected_area_at_grid_points_and_mid_points(cube):
    h = 15.0
    sweep = attitude.angle_grid(attitude.parse_range("-180:165:15", "--aoa"), attitude.parse_range("-90:90:15", "--aos"))
    table = sweeps.build_table(cube, sweep)
    a, b = np.meshgrid(table.aoa, table.aos, indexing="ij")
    assert close(table.projected_area_flow, cube_area(a, b))
    # Mid-points of every cell, the last aoa cell [165, 180] closing through the wrap-around.
    ma, mb = np.meshgrid(np.arange(-172.5, 180, h), np.arange(-82.5, 90, h), indexing="ij")
    got = interpolation.interpolate(table, ma.ravel(), mb.ravel()).projected_area_flow.values
    # The kinks of |.| lie on grid lines (multiples of 90 deg), so inside each cell the
    # linear error is at most h^2/8 (max|f_aa| + max|f_bb|) <= h^2/8 (sqrt2 + sqrt3).
    bound = np.radians(h) ** 2 / 8 * (np.sqrt(2) + np.sqrt(3))
    error = np.abs(got - cube_area(ma, mb).ravel())
    assert error.max() < bound
    assert error.max() > bound / 20  # the interpolation does not just return the truth


def periodic_table(step):
    """A synthetic table f = cos(aoa) cos(aos) + 0.5 sin(2 aoa) sin(aos) over aoa [-180, 180), aos [-90, 90]."""
    aoa = np.arange(-180.0, 180.0, step)
    aos = np.arange(-90.0, 90.0 + step / 2, step)
    a, b = np.meshgrid(np.radians(aoa), np.radians(aos), indexing="ij")
    f = np.cos(a) * np.cos(b) + 0.5 * np.sin(2 * a) * np.sin(b)
    coords = {"aoa": ("aoa", aoa, {"units": "deg"}), "aos": ("aos", aos, {"units": "deg"})}
    return xr.Dataset({"f": (("aoa", "aos"), f)}, coords), lambda x, y: np.cos(np.radians(x)) * np.cos(np.radians(y)) + 0.5 * np.sin(np.radians(2 * x)) * np.sin(np.radians(y))


@pytest.mark.parametrize("method, order, constant", [("linear", 2, 1 / 8 * 3.0), ("cubic", 4, 5 / 384 * 9.0)])
def test_interpolation_error_matches_its_order(method, order, constant):
    """Linear: h^2/8 max|f''|; cubic spline: 5 h^4/384 max|f''''| (per axis, summed)."""
    errors = []
    for step in (15.0, 7.5):
        table, f = periodic_table(step)
        a = np.random.default_rng(1).uniform(-180, 180, 400)
        b = np.random.default_rng(2).uniform(-90, 90, 400)
        errors.append(np.abs(interpolation.interpolate(table, a, b, method=method).f.values - f(a, b)).max())
        # f'' <= 1 + 0.5 * 4 = 3 along aoa, f'''' <= 1 + 0.5 * 16 = 9: the bounds above.
        assert errors[-1] < 2 * constant * np.radians(step) ** order
    assert errors[1] < errors[0] / 2 ** order * 1.6  # halving the step divides the error by 2^order


def test_wrap_around_at_180(cube):
    table, f = periodic_table(10.0)
    h = np.radians(10.0)
    for method, bound in (("linear", h**2 / 8 * 3.0), ("cubic", 5 * h**4 / 384 * 9.0)):
        at = lambda x, y: float(interpolation.interpolate(table, x, y, method=method).f)
        assert at(185.0, 12.0) == pytest.approx(at(-175.0, 12.0), abs=1e-15)
        assert at(-540.0 + 3.0, 12.0) == pytest.approx(at(183.0, 12.0), abs=1e-14)
        # Across the seam (between 170 and -180 = 180) within the same bound as anywhere else.
        for x in (172.0, 177.0, -178.0):
            assert abs(at(x, 12.0) - f(x, 12.0)) < bound, (method, x)
    # A grid that repeats its end point (-180 and 180) wraps the same way.
    sweep = attitude.angle_grid(attitude.parse_range("-180:180:30", "--aoa"), attitude.parse_range("0:30:10", "--aos"))
    cube_table = sweeps.build_table(cube, sweep)
    left = interpolation.interpolate(cube_table, -170.0, 10.0, method="cubic").projected_area_flow
    right = interpolation.interpolate(cube_table, 190.0, 10.0, method="cubic").projected_area_flow
    assert float(left) == pytest.approx(float(right), abs=1e-14)
    with pytest.raises(DisturbError, match="outside the table's range"):
        interpolation.interpolate(cube_table, 10.0, 45.0)
    # Many points: the message names the wrong ones' extremes and count, not the thousand values.
    aos = np.concatenate([np.linspace(0.0, 30.0, 600), np.linspace(31.0, 45.0, 400)])
    with pytest.raises(DisturbError, match=r"^aos = 31..45 \(400 of the 1000 values\) is outside the table's range \[0, 30\]$"):
        interpolation.interpolate(cube_table, np.zeros(1000), aos)


def test_sphere_interpolates_to_a_constant(write_config):
    config = load_config(write_config(AERO_ONLY, mesh="sphere.obj"))
    table = sweeps.build_table(config, attitude.sphere_grid(30))
    area = table.projected_area_flow.values
    # The icosphere's outline changes a little with direction; the table is near-constant...
    assert np.ptp(area) / area.mean() < 0.01
    assert area.mean() == pytest.approx(np.pi * 0.5**2, rel=0.02)
    a = np.random.default_rng(3).uniform(-180, 180, 200)
    b = np.random.default_rng(4).uniform(-90, 90, 200)
    for method in ("linear", "cubic"):
        got = interpolation.interpolate(table, a, b, method=method)
        # ...and so is any interpolation of it, within the spread of the grid values.
        for name in ("projected_area_flow", "CD"):
            v = table[name].values
            assert np.all(np.abs(got[name].values - v.mean()) <= np.ptp(v) + 1e-12), (method, name)


def test_scattered_tables_are_not_interpolated(cube):
    table = sweeps.build_table(cube, attitude.fibonacci_directions(20))
    with pytest.raises(DisturbError, match="scattered"):
        interpolation.interpolate(table, 0.0, 0.0)


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_interpolator_equals_one_interpolator_per_variable(cubesat, method):
    """`Interpolator` interpolates all variables stacked in one scipy interpolator; each
    variable equals its own RegularGridInterpolator on the table's values to 1e-12 (aoa
    from -180 to 150 closes the turn: the reference wraps by hand; the unit vectors normalised
    again), one point at a time as well (linear: its own corner sum, not scipy's), grid points,
    the ends of the turn and of aos included; and a call without every axis is an error naming them."""
    from scipy.interpolate import RegularGridInterpolator
    from scipy.sparse.linalg import spsolve

    aoa, aos = np.arange(-180.0, 180.0, 30.0), np.arange(-60.0, 61.0, 30.0)
    table = sweeps.build_table(cubesat, attitude.angle_grid(aoa, aos))
    at = interpolation.Interpolator(table, ["aoa", "aos"], method)
    a = np.r_[np.random.default_rng(5).uniform(-180, 180, 50), -180.0, 180.0, 179.999, 150.0, 30.0]
    b = np.r_[np.random.default_rng(6).uniform(-60, 60, 50), -60.0, 60.0, 0.0, 30.0, -59.999]
    got = at(aoa=a, aos=b)
    alone = [at(aoa=x, aos=y) for x, y in zip(a, b)]
    wrapped = np.concatenate([aoa[-3:] - 360.0, aoa, aoa[:3] + 360.0])
    names = [n for n, v in table.data_vars.items() if {"aoa", "aos"} <= set(v.dims)]
    assert {"force_aero", "torque_srp", "CD", "CR", "projected_area_flow"} <= set(names) == set(got)
    for name in names:
        values = table[name].transpose("aoa", "aos", ...).values
        values = np.concatenate([values[-3:], values, values[:3]])
        # A direct spline solve: scipy's default iterative one misses variables of 1e-8 (SRP torques).
        solver = {"solver": spsolve} if method == "cubic" else {}
        want = RegularGridInterpolator((wrapped, aos), values, method=method, **solver)(np.column_stack([a, b]))
        if name in ("flow_B", "sun_B", "nadir_B"):  # directions: unit again after interpolating
            want = want / np.linalg.norm(want, axis=-1, keepdims=True)
        scale = np.abs(values).max()
        np.testing.assert_allclose(got[name], want, rtol=0, atol=1e-12 * scale + 1e-300, err_msg=name)
        np.testing.assert_allclose(np.array([one[name] for one in alone]), want, rtol=0, atol=1e-12 * scale + 1e-300,
                                   err_msg=name)
    assert at(aoa=10.0, aos=5.0)["force_aero"].shape == (3,)
    with pytest.raises(DisturbError, match="give a value for each of aoa, aos"):
        at(aoa=10.0)



def test_a_step_of_numbers_is_the_same_lookup_as_arrays(cubesat):
    """`Interpolator` called with one number per axis (a simulation's step, checked in plain floats) gives every
    variable equal to the bit to the same point given as arrays: across the aoa wrap and at both ends of it, at the
    ends of aos, with unit vectors normalised again, standard errors, undefined values beside the point, over an
    altitude axis (loads per dynamic pressure, logarithms), linear and cubic; a number outside the table is the same
    error."""
    aoa, aos = np.arange(-180.0, 180.0, 30.0), np.arange(-60.0, 61.0, 30.0)
    grid = interpolation.Interpolator(sweeps.build_table(cubesat, attitude.angle_grid(aoa, aos)), ["aoa", "aos"])
    noisy = interpolation.Interpolator(_noisy_table(np.random.default_rng(3), 3), ["aoa", "aos", interpolation.ALTITUDE])
    se = np.array([[1.0, 2.0, np.nan], [3.0, 4.0, np.nan]])
    dims = ("aoa", "aos")
    unknown = interpolation.Interpolator(xr.Dataset(
        {"y": (dims, 10.0 * se), "y_se": (dims, se, {"statistic": "standard_error"})},
        coords={"aoa": ("aoa", [0.0, 10.0]), "aos": ("aos", [0.0, 5.0, 10.0])}), list(dims))
    rng = np.random.default_rng(11)
    cases = [(grid, {"aoa": a, "aos": b}) for a, b in zip(
        np.r_[rng.uniform(-180, 180, 20), -180.0, 180.0, 179.999, 165.0, 400.0, -0.0, 30],
        np.r_[rng.uniform(-60, 60, 20), -60.0, 60.0, 0.0, 1e-10, 60.0 + 1e-10, -59.0, -60])]
    cases += [(noisy, {"aoa": a, "aos": b, interpolation.ALTITUDE: h}) for a, b, h in zip(
        rng.uniform(-180, 180, 10), rng.uniform(-20, 40, 10), rng.uniform(200, 500, 10))]
    cases += [(unknown, {"aoa": a, "aos": b}) for a, b in [(5.0, 2.0), (5.0, 7.5), (10.0, 5.0), (3.0, 0.0)]]
    # Over an altitude axis: the aerodynamic loads per dynamic pressure, it and the density as logarithms.
    alt = np.array([200.0, 300.0, 400.0, 500.0])
    q = 1e-2 * np.exp(-(alt - 200.0) / 60.0)
    force = np.cos(np.radians(aoa))[:, None, None] * q[None, :, None] * np.array([1.0, 0.2, -0.1])
    dims = ("aoa", interpolation.ALTITUDE)
    flown = xr.Dataset({"force_aero": ((*dims, "axis"), force, {"model": "aero"}), "dynamic_pressure": (dims[1:], q),
                        "density": (dims[1:], 2.0 * q / 7.7e3**2)},
                       coords={"aoa": ("aoa", aoa, {"units": "degree"}), dims[1]: (dims[1], alt)})
    for method in ("linear", "cubic"):
        at = interpolation.Interpolator(flown, list(dims), method)
        assert at._per_q == {"force_aero"} and at._log == {"dynamic_pressure", "density"}
        cases += [(at, {"aoa": a, dims[1]: h}) for a, h in zip(rng.uniform(-180, 180, 6), rng.uniform(200, 500, 6))]
    cases += [(interpolation.Interpolator(sweeps.build_table(cubesat, attitude.angle_grid(aoa, aos)), ["aoa", "aos"],
                                          "cubic"), {"aoa": 17.5, "aos": -33.0})]
    for at, point in cases:
        numbers, arrays = at(**point), at(**{k: np.asarray(v, float) for k, v in point.items()})
        assert isinstance(point["aoa"], (float, int)) and numbers.keys() == arrays.keys()
        for name in arrays:
            assert numbers[name].shape == arrays[name].shape, name
            np.testing.assert_array_equal(numbers[name], arrays[name], err_msg=f"{name} at {point}")
    assert np.isnan(unknown(aoa=5.0, aos=7.5)["y"]) and not np.isnan(unknown(aoa=5.0, aos=2.0)["y_se"])
    for bad in (61.0, float("nan")):
        with pytest.raises(DisturbError) as numbers:
            grid(aoa=0.0, aos=bad)
        with pytest.raises(DisturbError) as arrays:
            grid(aoa=np.array(0.0), aos=np.array(bad))
        assert str(numbers.value) == str(arrays.value) and "aos" in str(numbers.value)

def _noisy_table(rng, draws: int) -> xr.Dataset:
    """A table over a closed aoa turn, aos and altitude: `y` (..., draw) is `draws` noisy copies of a smooth field whose
    errors are independent between attitudes and the same along the altitude axis (as TPMC's: each attitude's
    molecules are seeded by its flow direction), `y_se` their standard error, which varies a hundredfold."""
    aoa, aos, alt = np.arange(-180.0, 180.0, 30.0), np.array([-20.0, 0.0, 20.0, 40.0]), np.array([200.0, 300.0, 400.0, 500.0])
    sigma = 1.0 + 99.0 * rng.random((len(aoa), len(aos)))[:, :, None] * np.array([1.3, 1.0, 0.7, 0.4])  # (aoa, aos, alt)
    unit = rng.normal(size=(len(aoa), len(aos), 1, draws))  # one draw an attitude, all along the altitude
    mean = np.cos(np.radians(aoa))[:, None, None] + 0.01 * aos[:, None] + 0.001 * alt
    dims = ("aoa", "aos", "environment.altitude_km")
    return xr.Dataset({"y": ((*dims, "draw"), (mean + np.zeros_like(sigma))[..., None] + sigma[..., None] * unit),
                       "y_se": (dims, sigma, {"statistic": "standard_error"})},
                      coords={"aoa": ("aoa", aoa, {"units": "degree"}), "aos": ("aos", aos, {"units": "degree"}),
                              "environment.altitude_km": ("environment.altitude_km", alt)})


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_interpolated_standard_errors_are_those_of_the_interpolated_value(method):
    """The standard error `Interpolator` gives between grid points is the spread of the interpolated value over many
    noisy tables (20,000 draws: within 3 %), for both methods, across the aoa wrap and between altitudes; at grid
    points it is the table's. Interpolating the errors like the values was sqrt(2) too much midway between two
    attitudes of equal error, and a cubic spline's negative weights took far-away large errors too little."""
    draws = 20_000
    table = _noisy_table(np.random.default_rng(3), draws)
    at = interpolation.Interpolator(table, ["aoa", "aos", "environment.altitude_km"], method)
    rng = np.random.default_rng(4)
    a, b, h = rng.uniform(-180, 180, 40), rng.uniform(-20, 40, 40), rng.uniform(200, 500, 40)
    a[:2], b[:2], h[:2] = [165.0, -165.0], [10.0, 30.0], [350.0, 450.0]  # across the wrap
    got = at(aoa=a, aos=b, **{"environment.altitude_km": h})
    spread = got["y"].std(axis=-1)
    np.testing.assert_allclose(got["y_se"], spread, rtol=0.03)
    grid = at(aoa=[-150.0, 90.0], aos=[0.0, 40.0], **{"environment.altitude_km": [400.0, 500.0]})["y_se"]
    np.testing.assert_allclose(grid, [table.y_se.sel(aoa=-150, aos=0, **{"environment.altitude_km": 400}),
                                      table.y_se.sel(aoa=90, aos=40, **{"environment.altitude_km": 500})], rtol=1e-12)


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_attitudes_that_share_a_flow_share_their_errors(method):
    """At aos = +-90 every aoa has the same body-frame flow, so the same molecules (and -180, 180 are one attitude):
    their errors are one. Near those rows the interpolated value's spread over 20,000 noisy tables (one draw per
    flow) is still the standard error `Interpolator` gives, within 3 %; counting them independent gave 0.71 of it."""
    from disturb.raytrace import keyed

    rng = np.random.default_rng(7)
    aoa, aos, draws = np.arange(-180.0, 181.0, 30.0), np.array([-90.0, -45.0, 0.0, 45.0, 90.0]), 20_000
    dcm = attitude.from_angles(*[g.ravel() for g in np.meshgrid(aoa, aos, indexing="ij")])
    flow = attitude.flow_direction(dcm).reshape(len(aoa), len(aos), 3)
    _, group = np.unique(keyed(flow.reshape(-1, 3)), axis=0, return_inverse=True)
    sigma = (1.0 + 9.0 * rng.random(group.max() + 1))[group.ravel()].reshape(len(aoa), len(aos))
    unit = rng.normal(size=(group.max() + 1, draws))[group.ravel()].reshape(len(aoa), len(aos), draws)
    mean = np.cos(np.radians(aoa))[:, None] * np.cos(np.radians(aos))
    coords = {"aoa": ("aoa", aoa, {"units": "degree"}), "aos": ("aos", aos, {"units": "degree"})}
    table = xr.Dataset({"y": (("aoa", "aos", "draw"), mean[..., None] + sigma[..., None] * unit),
                        "y_se": (("aoa", "aos"), sigma, {"statistic": "standard_error"}),
                        "flow_B": (("aoa", "aos", "axis"), flow)}, coords=coords)
    at = interpolation.Interpolator(table, ["aoa", "aos"], method)
    a = np.array([15.0, 100.0, -170.0, 175.0, 40.0, -65.0])
    b = np.array([90.0, 85.0, -88.0, 60.0, 10.0, -89.0])
    got = at(aoa=a, aos=b)
    np.testing.assert_allclose(got["y_se"], got["y"].std(axis=-1), rtol=0.03)
    assert got["y_se"][0] == pytest.approx(sigma[0, -1], rel=1e-12)  # on the aos = 90 row: one flow, one error


def test_unknown_values_and_errors_stay_where_they_are():
    """A coefficient and its standard error are NaN where no gas flows (the top points of an altitude axis). A
    linear lookup between two points below is the closed form of those: the value their weighted mean (at the last
    gas-filled grid point it was NaN, its cell's far corner of weight 0 times NaN), the error sqrt(sum w^2 se^2) (a
    NaN anywhere made every lookup NaN); one that touches a NaN point is NaN."""
    aoa, alt = np.array([0.0, 10.0, 20.0]), np.array([1500.0, 1800.0, 2100.0, 2400.0])
    se = np.array([[1.0, 2.0, np.nan, np.nan], [3.0, 4.0, np.nan, np.nan], [5.0, 6.0, np.nan, np.nan]])
    dims = ("aoa", "environment.altitude_km")
    table = xr.Dataset({"y": (dims, 10.0 * se), "y_se": (dims, se, {"statistic": "standard_error"})},
                       coords={"aoa": ("aoa", aoa, {"units": "degree"}), dims[1]: (dims[1], alt)})
    at = interpolation.Interpolator(table, list(dims), "linear")
    got = at(aoa=[5.0, 15.0, 5.0, 10.0], **{dims[1]: [1600.0, 1800.0, 1900.0, 1800.0]})
    # Along the altitude (the same molecules) the errors add, across aoa (independent) in squares.
    near = lambda a, b: (2 * a + b) / 3  # a third of the way from 1500 to 1800 km
    np.testing.assert_allclose(got["y_se"][[0, 1, 3]], [np.hypot(near(1, 2), near(3, 4)) / 2, np.hypot(4, 6) / 2, 4.0],
                               rtol=1e-12)
    np.testing.assert_allclose(got["y"][[0, 1, 3]], [5 * (near(1, 2) + near(3, 4)), 50.0, 40.0], rtol=1e-12)
    assert np.isnan(got["y_se"][2]) and np.isnan(got["y"][2])
    for k, (a, h) in enumerate(zip([5.0, 15.0, 5.0, 10.0], [1600.0, 1800.0, 1900.0, 1800.0])):  # one point a call
        alone = at(aoa=a, **{dims[1]: h})
        np.testing.assert_allclose([alone["y"], alone["y_se"]], [got["y"][k], got["y_se"][k]], rtol=1e-12)


# --- writers and readers ------------------------------------------------------------


@pytest.fixture
def out_dir(tmp_path):
    """An empty folder for outputs (the configuration sits in tmp_path)."""
    (tmp_path / "out").mkdir()
    return tmp_path / "out"


@pytest.fixture
def small_table(cubesat):
    sweep = attitude.angle_grid(attitude.parse_range("-180:180:60", "--aoa"), attitude.parse_range("-90:90:45", "--aos"))
    return sweeps.build_table(cubesat, sweep, description="--aoa -180:180:60 --aos -90:90:45")


def test_netcdf_carries_units_conventions_and_provenance(small_table, cubesat, out_dir):
    path = tables.write_table(small_table, out_dir / "t.nc")
    with xr.open_dataset(path, engine="h5netcdf", mask_and_scale=False) as ds:
        assert ds.attrs["Conventions"] == "CF-1.10"
        assert ds.force_aero.dims == ("aoa", "aos", "axis")
        assert ds.force_aero.attrs["units"] == "N" and ds.torque_srp.attrs["units"] == "N m"
        assert ds.force_srp_norm.attrs["normalised_by"] == "solar_pressure"
        assert ds.aoa.attrs["units"] == "degree" and "cos aoa cos aos" in ds.aoa.attrs["long_name"]
        assert ds.density.attrs["standard_name"] == "air_density" and ds.density.attrs["units"] == "kg m-3"
        assert ds.temperature.attrs["standard_name"] == "air_temperature"
        # CF coordinate variables are numeric: the x, y, z labels are an auxiliary coordinate.
        assert ds.axis.dtype.kind == "i" and list(ds.axis_label.values) == ["x", "y", "z"]
        assert all("_FillValue" not in ds[c].attrs for c in ds.coords)
        assert "v_B = C v_R" in ds.attrs["attitude_conventions"] and '"""' not in ds.attrs["attitude_conventions"]
        assert "`" not in ds.attrs["attitude_conventions"] and "- " not in ds.attrs["attitude_conventions"]
        assert ds.attrs["mesh_sha256"] == hashlib.sha256(cubesat.mesh_path.read_bytes()).hexdigest()
        assert json.loads(ds.attrs["config_json"])["visibility"]["samples"] == 4
        assert ds.attrs["tool"].startswith("disturb ") and ds.attrs["created"] and ds.attrs["history"]
    xr.testing.assert_identical(tables.open_table(path), small_table)
    assert list(out_dir.iterdir()) == [path]  # no temporary file left


def test_units_are_udunits_spellings(small_table):
    """Every `units` of a table parses with UDUNITS-2 (when its command-line tool is installed)."""
    import shutil
    import subprocess

    if not shutil.which("udunits2"):
        pytest.skip("udunits2 not installed (apt-get install udunits-bin)")
    units = {v.attrs["units"] for v in small_table.variables.values() if "units" in v.attrs}
    assert {"N", "N m", "m2", "m3", "kg m-3", "m s-1", "degree", "1", "Pa", "K", "s-2"} <= units
    for unit in units:
        run = subprocess.run(["udunits2", "-H", unit, "-W", ""], capture_output=True, text=True, input="")
        assert "Don't recognize" not in run.stdout + run.stderr, unit


def test_environment_axis_has_no_dot_in_the_netcdf_name(cube, tmp_path):
    table = sweeps.build_table(cube, attitude.sphere_grid(90), axes={"environment.altitude_km": [300.0, 500.0]})
    path = tables.write_table(table, tmp_path / "e.nc")
    with xr.open_dataset(path, engine="h5netcdf") as raw:
        assert not any("." in d for d in raw.dims) and raw.environment_altitude_km.attrs["config_key"] == "environment.altitude_km"
    xr.testing.assert_identical(tables.open_table(path), table)


@pytest.mark.parametrize("axes, message", [({"environment.altitude_km": [300.0, 300.0]}, "300 is given more than once"),
                                           ({"environment.altitude_km": []}, "no values"),
                                           ({"aoa": [0.0, 10.0]}, "clashes with a sweep axis"),
                                           ({"models.srp": [0.0, 1.0]}, "the models cannot vary")])
def test_axes_no_table_can_have_are_refused_by_the_api(cube, axes, message):
    """`build_table`'s own checks, as the command line's: a repeated value made a table no lookup could use."""
    with pytest.raises(DisturbError, match=message):
        sweeps.build_table(cube, attitude.angle_grid(np.array([0.0]), np.array([0.0])), axes=axes)


def test_netcdf_passes_the_ioos_cf_checker(small_table, tmp_path):
    """compliance-checker's CF-1.10 suite finds no error (it runs offline with its own standard-name table)."""
    pytest.importorskip("compliance_checker")
    from compliance_checker.runner import CheckSuite, ComplianceChecker

    path = tables.write_table(small_table, tmp_path / "t.nc")
    CheckSuite.load_all_available_checkers()
    ok, errors = ComplianceChecker.run_checker(str(path), ["cf:1.10"], 0, "normal", output_filename=str(tmp_path / "report.txt"),
                                              output_format="text")
    assert ok and not errors, (tmp_path / "report.txt").read_text()


def test_csv_reads_with_plain_pandas_and_round_trips(small_table, tmp_path):
    """`pandas.read_csv(path)` with no options: one row per attitude, numeric columns named with units;
    the sidecar PATH.json lets `open_table` rebuild the table exactly."""
    pd = pytest.importorskip("pandas")
    path = tables.write_table(small_table, tmp_path / "t.csv")
    frame = pd.read_csv(path)
    assert frame.shape[0] == small_table.sizes["aoa"] * small_table.sizes["aos"]
    assert list(frame.columns[:3]) == ["aoa [degree]", "aos [degree]", "force_aero_x [N]"]
    assert all(dtype == float for dtype in frame.dtypes)
    row = frame[(frame["aoa [degree]"] == 60.0) & (frame["aos [degree]"] == -45.0)]
    assert row["torque_srp_z [N m]"].item() == small_table.torque_srp.sel(aoa=60.0, aos=-45.0, axis="z").item()
    assert (tmp_path / "t.csv.json").is_file()
    xr.testing.assert_identical(tables.open_table(path), small_table)


def test_csv_round_trips_scattered_and_environment_axes(cube, tmp_path):
    table = sweeps.build_table(cube, attitude.fibonacci_directions(7), axes={"environment.altitude_km": [300.0, 500.0]})
    back = tables.open_table(tables.write_table(table, tmp_path / "f.csv"))
    xr.testing.assert_identical(back, table)


def test_csv_without_its_sidecar_or_with_reordered_rows_is_refused(small_table, tmp_path):
    path = tables.write_table(small_table, tmp_path / "t.csv")
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], lines[2], lines[1], *lines[3:]]) + "\n")
    with pytest.raises(DisturbError, match="rows reordered"):
        tables.open_table(path)
    (tmp_path / "t.csv.json").unlink()
    with pytest.raises(DisturbError, match=r"t\.csv\.json is missing"):
        tables.open_table(path)


def _basilisk_values(path):
    """The three lookups as Basilisk's parseSRPLookup.py builds them: arrays sized by the number of
    children of each group, each child's `index` attribute placing its value_1..3."""
    root = ET.parse(path).getroot()
    out = []
    for group in ("sHatBValues", "forceBValues", "torqueBValues"):
        children = list(root.find(group))
        values = np.zeros((len(children), 3))
        for node in children:
            for value in node:
                values[int(node.attrib["index"]), int(value.tag[-1]) - 1] = float(value.text)
        out.append(values)
    return out


def test_basilisk_xml_parses_back_to_the_srp_at_1au(write_config, tmp_path):
    # At 2 AU the table's own SRP is a quarter of what Basilisk is given (1 AU values).
    config = load_config(write_config(CUBESAT, mesh="cubesat-3u.obj"), ["environment.sun_distance_au=2"])
    table = sweeps.build_table(config, attitude.sphere_grid(45))
    path = tables.write_table(table, tmp_path / "srp.xml")
    assert ET.parse(path).getroot().tag == "srp_values"
    s_hat, force, torque = _basilisk_values(path)
    # 8 aoa x 5 aos, less the 2 x 7 repeats of the poles (aos = +-90 is one direction for every aoa).
    assert len(s_hat) == 8 * 3 + 2
    s_all = table.sun_B.values.reshape(-1, 3)
    nearest = np.argmax(s_all @ s_hat.T, axis=0)  # the table row of each entry
    assert np.abs(s_all[nearest] - s_hat).max() == 0.0
    assert np.min(1.0 - np.triu(s_hat @ s_hat.T, 1)[np.triu_indices(len(s_hat), 1)]) > 1e-6  # no entry repeated
    f_1au = 4.0 * table.force_srp.values.reshape(-1, 3)[nearest]
    assert close(force, f_1au, 1e-14)
    # Basilisk's torque is about the body origin B: T_cm + r_cm x F.
    t_b = 4.0 * (table.torque_srp.values.reshape(-1, 3) + np.cross(table.center_of_mass.values, table.force_srp.values.reshape(-1, 3)))
    assert close(torque, t_b[nearest], 1e-14)
    back = tables.open_table(path)
    assert np.array_equal(back.forceB.values, force) and np.array_equal(back.sHat_B.values, s_hat)
    assert not table.attrs["warnings"]  # the whole sphere: no coverage warning


def test_basilisk_xml_comment_and_repeats_at_180(cubesat, tmp_path):
    """aoa = -180 and 180 are one direction: written once. The leading comment names tool, mesh, CoM, units, distance."""
    sweep = attitude.angle_grid(attitude.parse_range("-180:180:90", "--aoa"), attitude.parse_range("-45:45:45", "--aos"))
    table = sweeps.build_table(cubesat, sweep)
    path = tables.write_table(table, tmp_path / "srp.xml")
    s_hat, _, _ = _basilisk_values(path)
    assert len(s_hat) == 4 * 3
    text = path.read_text()
    comment = text[text.index("<!--"):text.index("-->")]
    for needle in ("tool: disturb", f"sha256 {table.attrs['mesh_sha256']}", "centre of mass: [", "force_B N", "torque_B N m", "1 au"):
        assert needle in comment, needle
    assert "cover part of the sphere" in table.attrs["warnings"]  # |aos| <= 45: the poles are 45 deg from every entry


def test_writers_refuse_what_they_cannot_hold(cube, small_table, out_dir):
    with pytest.raises(DisturbError, match=r"unknown table format '\.h5'.*\.nc.*\.csv.*\.xml"):
        tables.write_table(small_table, out_dir / "t.h5")
    aero_only = sweeps.build_table(cube, attitude.sphere_grid(90))
    with pytest.raises(DisturbError, match="models.srp"):
        tables.write_table(aero_only, out_dir / "t.xml")
    assert list(out_dir.iterdir()) == []


# --- execution ----------------------------------------------------------------------


def test_dask_local_cluster_gives_identical_numbers(cubesat, monkeypatch):
    distributed = pytest.importorskip("distributed")
    sweep = attitude.sphere_grid(45)
    local = sweeps.build_table(cubesat, sweep, chunk=9)
    builds = []
    build = sweeps.build_spacecraft
    monkeypatch.setattr(sweeps, "build_spacecraft", lambda config: builds.append(1) or build(config))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = sweeps.build_table(cubesat, sweep, chunk=9, client=client)
    for name in local.data_vars:
        assert np.array_equal(local[name].values, remote[name].values, equal_nan=True), name
    # 5 tasks, one worker: the client's geometry plus one build on the worker, not one per task.
    assert len(builds) == 2


def test_interrupted_sweep_leaves_no_output_and_resumes(cubesat, out_dir, monkeypatch):
    sweep = attitude.angle_grid(attitude.parse_range("-180:180:30", "--aoa"), [0.0, 45.0])
    out = out_dir / "t.nc"
    run = sweeps.run_chunk
    calls, finished = [], []

    def flaky(*args):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        out = run(*args)
        finished.append(1)
        return out

    monkeypatch.setattr(sweeps, "run_chunk", flaky)
    with pytest.raises(KeyboardInterrupt):
        sweeps.sweep_to_file(cubesat, sweep, out, chunk=5)
    assert not out.exists()
    partial = sweeps.partial_folder(out)
    kept = len(list(partial.glob("chunk-*.npz")))
    # Chunks run two at a time: those that finished before the interrupt was seen are kept.
    assert 1 <= kept <= len(finished) < 6
    assert sorted(p.name for p in out_dir.iterdir()) == [partial.name]  # no temporary files

    calls.clear()
    monkeypatch.setattr(sweeps, "run_chunk", lambda *args: calls.append(1) or run(*args))
    resumed = sweeps.sweep_to_file(cubesat, sweep, out, chunk=5)
    assert len(calls) == 6 - kept  # 26 attitudes in 6 chunks
    assert not partial.exists() and out.exists()
    fresh = sweeps.build_table(cubesat, sweep, chunk=5)
    xr.testing.assert_equal(resumed, fresh)

    # A different sweep in the same place does not reuse the old chunks.
    sweeps.partial_folder(out).mkdir()
    (partial / "key").write_text("another sweep")
    (partial / "chunk-00000-000000000.npz").write_bytes(b"stale")
    calls.clear()
    sweeps.sweep_to_file(cubesat, sweep, out, chunk=5)
    assert len(calls) == 6
