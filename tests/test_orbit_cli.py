"""`disturb orbit`: loads and accumulated momentum over an orbit, against closed forms.

One small spacecraft: a convex box (no shadows, 12 elements, 1 ray each) whose centre of
mass is off its centre, so the aerodynamic torque is not zero, with a full inertia matrix.
Circular orbit, air not co-rotating, fixed free stream: in LVLH the body sees the same
flow, nadir and orbit radius at every step, so every torque is constant in body axes.
"""

import csv
import json

import numpy as np
import pytest
import trimesh
import xarray as xr

from disturb import table_files
from disturb.cli import main
from disturb.constants import EARTH_EQUATORIAL_RADIUS, EARTH_FLATTENING, EARTH_GM
from disturb.orbit import Elements, period, propagate

INERTIA = np.array([[2.0, -0.1, 0.05], [-0.1, 3.0, 0.2], [0.05, 0.2, 4.0]])
RADIUS = EARTH_EQUATORIAL_RADIUS + 400e3
PERIOD = float(period(RADIUS))
STEPS = 200  # uniform steps over exactly one orbit: the trapezoid is exact for once-per-orbit terms
ELEMENTS = dict(i_deg=51.6, raan_deg=30.0, nu_deg=10.0)

CONFIG = f"""
mass = 6.0
center_of_mass = [0.05, -0.03, 0.02]
inertia = {INERTIA.tolist()}
[environment]
altitude_km = 400.0
density = 3e-12
temperature = 1000.0
molar_mass = 16.0
[models]
aero = true
srp = false
gravity_gradient = true
[visibility]
max_edge = 0
samples = 1
[orbit]
i_deg = {ELEMENTS['i_deg']}
raan_deg = {ELEMENTS['raan_deg']}
nu_deg = {ELEMENTS['nu_deg']}
corotating = false
"""


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """Config, and one LVLH run over one orbit written to NetCDF, CSV and PNG."""
    folder = tmp_path_factory.mktemp("orbit")
    mesh = folder / "box.stl"
    trimesh.creation.box(extents=(0.5, 0.25, 0.125)).export(mesh)
    config = folder / "config.toml"
    config.write_text(f'[spacecraft]\nmesh = "{mesh.as_posix()}"\n' + CONFIG)
    out = {k: folder / f"lvlh.{k}" for k in ("nc", "csv", "png")}
    args = ["orbit", str(config), "--epoch", "2026-03-20T00:00:00", "--duration", "1orbit",
            "--step", repr(PERIOD / STEPS), "--attitude", "lvlh", "--out", str(out["nc"]), "--out", str(out["csv"]),
            "--plot", str(out["png"]), "--json"]
    return config, out, args


@pytest.fixture(scope="module")
def lvlh(setup):
    config, out, args = setup
    assert main(args) == 0
    return table_files.read_netcdf(out["nc"])


def orbit_normal():
    el = Elements.circular(400e3, *np.radians([ELEMENTS["i_deg"], ELEMENTS["raan_deg"], ELEMENTS["nu_deg"]]))
    r, v = propagate(el, [0.0])
    h = np.cross(r[0], v[0])
    return h / np.linalg.norm(h)


def test_constant_body_torque_accumulates_as_torque_times_time(lvlh):
    """LVLH, constant body torque: H_B(t) = T t at every step, to 1e-9 relative."""
    torque = lvlh["torque"].sel(model="total").values
    assert np.ptp(torque, axis=0).max() <= 1e-12 * np.abs(torque).max()
    t = lvlh["time"].values
    h_body = lvlh["momentum_body"].sel(model="total").values
    expected = np.outer(t, torque[0])
    assert np.abs(h_body - expected).max() <= 1e-9 * np.linalg.norm(expected[-1])
    assert t[-1] == pytest.approx(PERIOD, rel=1e-12) and len(t) == STEPS + 1


def test_inertial_momentum_secular_along_the_normal_cyclic_in_the_plane(lvlh, setup, capsys):
    """Body y is minus the orbit normal: H_I(P) = -T_y P h to 1e-9; the in-plane torque T_p turns once
    per orbit, its momentum a circle of radius T_p/n: cyclic amplitude (T_p/n) sqrt(1 - h_k^2) per ECI axis."""
    torque = lvlh["torque"].sel(model="total").values[0]
    h = orbit_normal()
    h_inertial = lvlh["momentum_inertial"].sel(model="total").values
    secular = -torque[1] * PERIOD * h
    assert np.linalg.norm(h_inertial[-1] - secular) <= 1e-9 * np.linalg.norm(torque) * PERIOD

    _, _, args = setup
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)["models"]["total"]["inertial"]
    radius = np.hypot(torque[0], torque[2]) * PERIOD / (2.0 * np.pi)
    np.testing.assert_allclose(summary["cyclic_amplitude"], radius * np.sqrt(1.0 - h**2), rtol=1e-3)
    np.testing.assert_allclose(summary["secular_momentum_per_orbit"], secular, rtol=0, atol=1e-9 * np.abs(secular).max())
    np.testing.assert_allclose(summary["momentum_one_orbit"], secular, rtol=0, atol=1e-9 * np.abs(secular).max())


def test_lvlh_without_offset_equals_disturb_run_at_zero_angles(lvlh, setup, capsys):
    """Every step's aero force, aero torque and gravity-gradient torque equal `disturb run --aoa 0 --aos 0`, to 1e-12."""
    config, _, _ = setup
    assert main(["run", str(config), "--aoa", "0", "--aos", "0", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)["by_model"]
    for model, quantity in (("aero", "force"), ("aero", "torque"), ("gravity_gradient", "torque")):
        expected = np.array(run[model][quantity])
        got = lvlh[quantity].sel(model=model).values
        assert np.linalg.norm(got - expected, axis=1).max() <= 1e-12 * np.linalg.norm(expected), (model, quantity)


def test_gravity_gradient_in_lvlh_is_constant_and_matches_2_18(lvlh):
    """Nadir = body +z at radius R: T = (3 mu/R^3) z x (J z) = (3 mu/R^3)(-J_yz, J_xz, 0) at every step, to 1e-12."""
    expected = 3.0 * EARTH_GM / RADIUS**3 * np.array([-INERTIA[1, 2], INERTIA[0, 2], 0.0])
    got = lvlh["torque"].sel(model="gravity_gradient").values
    assert np.linalg.norm(got - expected, axis=1).max() <= 1e-12 * np.linalg.norm(expected)


def test_outputs_carry_units_and_agree(lvlh, setup):
    """NetCDF variables have units; the CSV holds the same numbers; the plot is a PNG."""
    _, out, _ = setup
    assert lvlh["torque"].attrs["units"] == "N m" and lvlh["momentum_inertial"].attrs["units"] == "N m s"
    assert lvlh.attrs["epoch"] == "2026-03-20T00:00:00"
    with out["csv"].open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == STEPS + 1
    column = np.array([float(r["momentum_body_total_y [N m s]"]) for r in rows])
    np.testing.assert_array_equal(column, lvlh["momentum_body"].sel(model="total", axis="y").values)
    assert out["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out["nc"].parent.glob(".*.tmp"))  # the atomic writes left no temporary file


def test_netcdf_is_cf_with_time_since_the_epoch(lvlh, setup):
    """Plain xarray decodes `time` into UTC datetimes epoch + t (to 1 ms); CF attributes; no fill value on coordinates."""
    _, out, _ = setup
    raw = xr.load_dataset(out["nc"])
    assert raw.attrs["Conventions"] == "CF-1.10" and raw.attrs["history"]
    assert raw["time"].attrs["standard_name"] == "time" and raw["time"].attrs["axis"] == "T"
    elapsed = (raw["time"].values - np.datetime64("2026-03-20T00:00:00")) / np.timedelta64(1, "s")
    np.testing.assert_allclose(elapsed, lvlh["time"].values, rtol=0, atol=1e-3)
    assert raw["density"].attrs["standard_name"] == "air_density" and raw["density"].attrs["units"] == "kg m-3"
    assert raw["temperature"].attrs["standard_name"] == "air_temperature"
    assert {raw[k].attrs["units"] for k in ("velocity", "speed", "solar_flux", "sun_distance")} == {"m s-1", "W m-2", "au"}
    assert "shadow" not in raw and raw["sunlit_fraction"].attrs["units"] == "1"
    assert list(raw["model_label"].values) == list(lvlh["model"].values)
    with xr.open_dataset(out["nc"], engine="h5netcdf", decode_times=False, mask_and_scale=False) as plain:
        assert all("_FillValue" not in plain[c].attrs for c in plain.coords)


def test_orbit_netcdf_passes_the_ioos_cf_checker(lvlh, setup, tmp_path):
    """No CF-1.10 error; its only warnings recommend the model and axis dimensions left of time."""
    pytest.importorskip("compliance_checker")
    from compliance_checker.runner import CheckSuite, ComplianceChecker

    _, out, _ = setup
    CheckSuite.load_all_available_checkers()
    report = tmp_path / "report.txt"
    ok, errors = ComplianceChecker.run_checker(str(out["nc"]), ["cf:1.10"], 0, "lenient", output_filename=str(report),
                                              output_format="text")
    assert ok and not errors, report.read_text()


def test_orbit_csv_reads_with_plain_pandas_and_back(lvlh, setup):
    """`pandas.read_csv(path)` with no options: one row per step, numeric columns with units; the sidecar rebuilds the data."""
    pd = pytest.importorskip("pandas")
    _, out, _ = setup
    frame = pd.read_csv(out["csv"])
    assert frame.shape[0] == STEPS + 1 and frame["time [s]"].dtype == float
    np.testing.assert_array_equal(frame["torque_total_x [N m]"], lvlh["torque"].sel(model="total", axis="x").values)
    back = table_files.read_csv(out["csv"])
    for name in ("torque", "momentum_inertial", "quaternion", "sunlit_fraction"):
        np.testing.assert_array_equal(back[name].values, lvlh[name].values)


def test_orbit_plot_log_panel_clips_round_off(lvlh, tmp_path):
    """The |T| panel spans LOG_FLOOR of the peak to twice the peak, whatever round-off lies below."""
    from disturb import orbit_budget

    peak = np.linalg.norm(lvlh["torque"].values, axis=-1).max()
    noisy = lvlh.copy(deep=True)
    noisy["torque"].loc[{"model": "gravity_gradient"}] = 1e-24  # round-off where a torque vanishes by symmetry
    bottom, top = orbit_budget.plot(noisy, tmp_path / "p.png").axes[0].get_ylim()
    assert bottom == pytest.approx(orbit_budget.LOG_FLOOR * peak, rel=1e-12) and top == pytest.approx(2 * peak, rel=1e-12)


def test_orbit_plot_log_panel_ends_below_the_smallest_torque(lvlh, tmp_path):
    """Where every torque drawn is above LOG_FLOOR of the peak, the |T| panel goes down to half the smallest one
    (zeros, left out, aside), not to the floor: no empty decades under the curves."""
    from disturb import orbit_budget

    kept = lvlh.copy(deep=True)
    small = 1e-3 * kept["torque"].sel(model="aero").values  # a torque a thousandth of the aerodynamic one ...
    small[:3] = 0.0  # ... and zero at some steps (as SRP in the Earth's shadow)
    kept["torque"].loc[{"model": "gravity_gradient"}] = small
    magnitudes = np.linalg.norm(kept["torque"].values, axis=-1)
    smallest, peak = magnitudes[magnitudes > 0].min(), magnitudes.max()
    assert smallest > 10 * orbit_budget.LOG_FLOOR * peak
    bottom, top = orbit_budget.plot(kept, tmp_path / "p.png").axes[0].get_ylim()
    assert bottom == pytest.approx(0.5 * smallest, rel=1e-12) and top == pytest.approx(2 * peak, rel=1e-12)


def test_orbit_plot_leaves_out_a_torque_that_is_zero(lvlh, tmp_path):
    """A torque that is 0 at some steps (SRP in the Earth's shadow) is left out of the log panel there (no line down
    to the bottom at the last nonzero sample), and drawn as it is everywhere else."""
    from disturb import orbit_budget

    shadowed = lvlh.copy(deep=True)
    dark = np.arange(shadowed.sizes["time"]) % 3 == 0
    shadowed["torque"].loc[{"model": "gravity_gradient", "time": shadowed["time"][dark]}] = 0.0
    gg = np.linalg.norm(shadowed["torque"].sel(model="gravity_gradient").values, axis=-1)
    assert np.all(gg[~dark] > 0)
    axes = orbit_budget.plot(shadowed, tmp_path / "p.png").axes[0]
    y = np.asarray(next(l for l in axes.lines if l.get_label() == "gravity_gradient").get_ydata(), float)
    assert np.all(np.isnan(y[dark])) and np.array_equal(y[~dark], gg[~dark])


def test_orbit_plot_bands_the_tpmc_standard_errors(lvlh, tmp_path):
    """With TPMC's standard errors (`*_aero_se`) each component of the total torque and of both momenta is drawn
    with a band of ±1 SE about it, and the legends say so; without them there is no band."""
    from matplotlib.collections import PolyCollection

    from disturb import orbit_budget

    names = ("torque", "momentum_inertial", "momentum_body")
    fig = orbit_budget.plot(lvlh, tmp_path / "plain.png")
    assert not [c for ax in fig.axes[1:4] for c in ax.collections if c.get_alpha() == 0.25]
    noisy = lvlh.copy(deep=True)
    for k, name in enumerate(names):
        noisy[f"{name}_aero_se"] = (("time", "axis"), (0.1 + 0.05 * k) * np.abs(noisy[name].sel(model="total").values) + 1e-9)
    fig = orbit_budget.plot(noisy, tmp_path / "p.png")
    for ax, name in zip(fig.axes[1:4], names):
        values, se = noisy[name].sel(model="total").values, noisy[f"{name}_aero_se"].values
        bands = [c for c in ax.collections if isinstance(c, PolyCollection) and c.get_alpha() == 0.25][:3]
        band = "± 1 SE (TPMC)" if name == "torque" else "± SE, upper bound (TPMC)"
        assert len(bands) == 3 and band in [t.get_text() for t in ax.get_legend().get_texts()]
        for k, band in enumerate(bands):
            y = band.get_paths()[0].vertices[:, 1]
            for edge in (values[:, k] + se[:, k], values[:, k] - se[:, k]):
                assert np.all(np.min(np.abs(y[None, :] - edge[:, None]), axis=1) <= 1e-12 * np.abs(edge).max()), (name, k)


def test_sun_pointing_puts_the_axis_on_the_sun(setup, tmp_path):
    config, _, _ = setup
    nc = tmp_path / "sun.nc"
    args = ["orbit", str(config), "--duration", "3000", "--step", "100", "--attitude", "sun-pointing",
            "--sun-axis", "0,1,1", "--align-to", "orbit-normal", "--out", str(nc)]
    assert main(args) == 0
    sun = table_files.read_netcdf(nc)["sun_body"].values
    assert np.abs(sun - [0.0, np.sqrt(0.5), np.sqrt(0.5)]).max() < 1e-12


def test_attitude_csv_of_the_output_quaternions_reproduces_lvlh(lvlh, setup, tmp_path, capsys):
    """The output quaternion (ECI -> body) fed back as `--attitude FILE.csv` gives the same torques, to 1e-9."""
    config, _, args = setup
    table = tmp_path / "attitude.csv"
    q = lvlh["quaternion"].values
    table.write_text("t,qw,qx,qy,qz\n" + "".join(
        ",".join(repr(float(x)) for x in (t, *row)) + "\n" for t, row in zip(lvlh["time"].values, q)))
    nc = tmp_path / "table.nc"
    replay = [a if a != "lvlh" else str(table) for a in args[: args.index("--out")]] + ["--out", str(nc)]
    assert main(replay) == 0
    capsys.readouterr()
    got, expected = table_files.read_netcdf(nc)["torque"].values, lvlh["torque"].values
    assert np.abs(got - expected).max() <= 1e-9 * np.abs(expected).max()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--set", "orbit.e=1.0"], "orbit.e = 1: expected 0 <= e < 1"),
        (["--set", "orbit.e=1.5"], "orbit.e = 1.5: expected 0 <= e < 1"),
        (["--set", "orbit.e=0.2"], "perigee -955.6 km below the Earth's surface"),
        (["--set", "orbit.a_km=7000", "--set", "orbit.altitude_km=400"], "give altitude_km or a_km, not both"),
        (["--attitude", "spin"], "--attitude 'spin': expected lvlh, inertial, sun-pointing or a .csv file"),
        (["--epoch", "2026-13-45T00:00:00"], "--epoch '2026-13-45T00:00:00': expected an ISO 8601"),
        (["--duration", "3 weeks"], "--duration '3 weeks': expected seconds"),
        (["--step", "0"], "--step 0: expected a time step > 0 s"),
        (["--out", "budget.h5"], "--out budget.h5: expected a .nc or .csv file"),
        (["--attitude", "inertial", "--sun-axis", "1,0,0"], "apply to sun-pointing only"),
    ],
)
def test_bad_input_is_a_one_line_error(setup, capsys, extra, message):
    config, _, _ = setup
    assert main(["orbit", str(config), "--duration", "600", "--step", "60", *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("disturb: error: ") and err.count("\n") == 1, err
    assert message in err


def test_malformed_attitude_csv_is_a_one_line_error(setup, tmp_path, capsys):
    config, _, _ = setup
    table = tmp_path / "bad.csv"
    table.write_text("t,qw,qx,qy,qz\n0,1,0,0,0\n60,1,0,0\n")
    assert main(["orbit", str(config), "--duration", "60", "--step", "60", "--attitude", str(table)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{table}:3: expected 5 finite numbers" in err


def test_eccentric_orbit_has_one_environment_per_step(setup):
    """e = 0.02, seed atmosphere: each step's density is the model's at that altitude, altitude spans
    perigee to apogee, and the one batched `evaluate` equals evaluating each step alone (to 1e-14)."""
    from disturb import atmosphere, attitude_laws, orbit_budget
    from disturb.analysis import evaluate
    from disturb.config import load_config
    from disturb.spacecraft import build_spacecraft

    config, _, _ = setup
    text = config.read_text().replace("density = 3e-12\ntemperature = 1000.0\nmolar_mass = 16.0\n", "")
    eccentric = config.with_name("eccentric.toml")
    eccentric.write_text(text + "e = 0.02\naltitude_km = 500.0\n")
    cfg = load_config(eccentric)
    sc = build_spacecraft(cfg)
    el = orbit_budget.orbit_elements(cfg)
    times = np.linspace(0.0, float(period(el.a)), 41)
    steps = orbit_budget.orbit_steps(cfg, attitude_laws.Lvlh(), np.datetime64("2026-03-20T00:00:00", "ns"), times)
    heights = np.array([e.altitude for e in steps.envs])
    # 41 samples come within 1 km of perigee and apogee (137.6 km apart from the mean).
    assert heights.min() == pytest.approx(el.a * (1 - el.e) - EARTH_EQUATORIAL_RADIUS, abs=1e3)
    assert heights.max() == pytest.approx(el.a * (1 + el.e) - EARTH_EQUATORIAL_RADIUS, abs=1e3)
    np.testing.assert_allclose([e.stream.density for e in steps.envs], atmosphere.atmosphere(heights).density, rtol=1e-14)
    batched = evaluate(sc, steps.envs, steps.cases, ["aero", "gravity_gradient"])
    for k in range(len(times)):
        alone = evaluate(sc, steps.envs[k], steps.cases[k : k + 1], ["aero", "gravity_gradient"])
        for m in ("aero", "gravity_gradient"):
            np.testing.assert_allclose(batched.by_model[m].torque[k], alone.by_model[m].torque[0], rtol=1e-14, atol=0)
        np.testing.assert_allclose(batched.coefficients["CD"][k], alone.coefficients["CD"][0], rtol=1e-14)


def test_orbit_recording_has_colours_on_a_time_timeline(setup, tmp_path, capsys):
    """--rrd: the mesh once, then the element colours at every step, stamped with the orbit time."""
    import rerun as rr

    from disturb import viz

    config, _, _ = setup
    rrd = tmp_path / "orbit.rrd"
    assert main(["orbit", str(config), "--duration", "600", "--step", "60", "--rrd", str(rrd)]) == 0
    assert f"rerun {rrd}" in capsys.readouterr().err
    rows = [c.to_record_batch() for c in rr.chunk.RrdReader(rrd).stream().to_chunks()
            if c.entity_path == "/" + viz.MESH and not c.is_static]
    times = sorted(t for b in rows for t in b.column("time").to_pylist())
    colours = [v for b in rows for v in b.column("Mesh3D:vertex_colors").to_pylist()]
    assert len(times) == len(colours) == 11  # 0, 60, ..., 600 s
    assert [t.total_seconds() if hasattr(t, "total_seconds") else t / 1e9 for t in times] == [60.0 * k for k in range(11)]


def test_orbit_recording_holds_the_accumulated_momentum(setup, tmp_path, capsys):
    """The recording's momentum series equal the NetCDF's H_I and H_B of the total, x y z and magnitude, at each step."""
    import rerun as rr

    from disturb import viz

    config, _, _ = setup
    rrd, nc = tmp_path / "orbit.rrd", tmp_path / "orbit.nc"
    assert main(["orbit", str(config), "--duration", "600", "--step", "60", "--rrd", str(rrd), "--out", str(nc)]) == 0
    ds = table_files.read_netcdf(nc)
    chunks = [c for c in rr.chunk.RrdReader(rrd).stream().to_chunks() if not c.is_static]
    for frame in ("inertial", "body"):
        rows = [c.to_record_batch() for c in chunks if c.entity_path == f"/{viz.MOMENTUM}/{frame}"]
        steps = [s for b in rows for s in b.column("step").to_pylist()]
        values = np.array([v for b in rows for v in b.column("Scalars:scalars").to_pylist()])[np.argsort(steps)]
        h = ds[f"momentum_{frame}"].sel(model="total").values
        np.testing.assert_allclose(values[:, :3], h, rtol=1e-6, atol=1e-6 * np.abs(h).max())
        np.testing.assert_allclose(values[:, 3], np.linalg.norm(h, axis=1), rtol=1e-6, atol=1e-6 * np.abs(h).max())


def test_nrlmsis_orbit_steps_use_geodetic_coordinates(setup):
    """A 97 deg, 400 km orbit with NRLMSIS: each step's density equals a direct pymsis call at the
    step's geodetic height and latitude (WGS84) to 1e-12. Fed the height over the sphere and the
    geocentric latitude, as before, the density was up to 1.42x too high near the poles."""
    import pymsis

    from disturb import attitude_laws, orbit_budget
    from disturb.config import load_config
    from disturb.frames import earth_rotation_angle

    config, _, _ = setup
    text = config.read_text().replace("density = 3e-12\ntemperature = 1000.0\nmolar_mass = 16.0\n",
                                      'atmosphere = "nrlmsis"\nf107 = 150.0\nf107a = 150.0\nap = 15.0\n')
    text = text.replace(f"i_deg = {ELEMENTS['i_deg']}", "i_deg = 97.0")
    polar = config.with_name("polar.toml")
    polar.write_text(text)
    cfg = load_config(polar)
    epoch = np.datetime64("2026-03-20T00:00:00", "ns")
    times = np.linspace(0.0, PERIOD, 25)
    steps = orbit_budget.orbit_steps(cfg, attitude_laws.Lvlh(), epoch, times)

    # Geodetic coordinates by a fixed-point iteration of their definition, independent of
    # the closed form in the code: r = (N + h) cos(lat) in the equator plane, (N (1 - e^2) + h) sin(lat) on the axis.
    f = EARTH_FLATTENING
    e2 = f * (2.0 - f)
    p, z = np.hypot(steps.r[:, 0], steps.r[:, 1]), steps.r[:, 2]
    lat = np.arctan2(z, p * (1.0 - e2))
    for _ in range(50):
        n = EARTH_EQUATORIAL_RADIUS / np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
        h = p / np.cos(lat) - n
        lat = np.arctan2(z, p * (1.0 - e2 * n / (n + h)))
    lon = np.degrees(np.arctan2(steps.r[:, 1], steps.r[:, 0]) - earth_rotation_angle(steps.stamps))
    direct = pymsis.calculate(steps.stamps, (lon + 180.0) % 360.0 - 180.0, np.degrees(lat), h / 1000.0,
                              np.full(len(times), 150.0), np.full(len(times), 150.0), np.full((len(times), 7), 15.0))
    got = np.array([e.stream.density for e in steps.envs])
    np.testing.assert_allclose(got, np.asarray(direct)[:, 0], rtol=1e-9)
    # The poles are where the sphere and the ellipsoid differ by 21 km: the old inputs were far off there.
    assert np.degrees(np.abs(lat)).max() > 80.0


def test_tpmc_orbit_carries_the_noise_of_each_step_and_of_the_momentum(setup, tmp_path, capsys):
    """TPMC in LVLH: the body sees one flow, so every step draws the same molecules (the same torque, to 1e-12) with
    `disturb run`'s standard errors; their errors are then fully correlated and the momentum's SE grows as SE t."""
    config, _, _ = setup
    out = tmp_path / "tpmc.nc"
    extra = ["--set", "models.aero_method=tpmc", "--set", "tpmc.molecules=8192", "--set", "models.gravity_gradient=false"]
    assert main(["orbit", str(config), "--epoch", "2026-03-20T00:00:00", "--duration", "600", "--step", "60",
                 "--attitude", "lvlh", "--out", str(out), "--json", *extra]) == 0
    summary = json.loads(capsys.readouterr().out)
    ds = table_files.read_netcdf(out)
    assert ds.attrs["aero_method"] == "tpmc" and "seed 0" in ds.attrs["tpmc"] and "8192 molecules" in ds.attrs["tpmc"]
    assert np.all(ds["tpmc_molecules"].values == 8192)
    assert main(["run", str(config), "--aoa", "0", "--aos", "0", "--json", *extra]) == 0
    run = json.loads(capsys.readouterr().out)
    torque = ds["torque"].sel(model="aero").values
    np.testing.assert_allclose(torque, np.broadcast_to(run["by_model"]["aero"]["torque"], torque.shape), rtol=1e-12)
    se = ds["torque_aero_se"].values
    np.testing.assert_allclose(se, np.broadcast_to(run["standard_error"]["torque_aero"], se.shape), rtol=1e-12)
    np.testing.assert_allclose(ds["force_aero_se"].values[0], run["standard_error"]["force_aero"], rtol=1e-12)
    t = ds["time"].values
    np.testing.assert_allclose(ds["momentum_body_aero_se"].values, np.outer(t, se[0]), rtol=1e-9, atol=1e-30)
    np.testing.assert_allclose(summary["tpmc"]["momentum_body_se_bound"], se[0] * t[-1], rtol=1e-9)


def test_momentum_standard_error_is_the_trapezoid_variance_with_correlated_keys():
    """Against the variance w^T C w of the trapezoid weights w at each step, C the steps' covariance: se_i se_j
    for steps of one key (full correlation), 0 between keys; uneven steps, 3 components, to 1e-12."""
    from disturb.orbit_budget import momentum_standard_error

    rng = np.random.default_rng(5)
    m = 40
    times = np.cumsum(rng.uniform(1.0, 10.0, m)) - 1.0
    se = rng.uniform(0.5, 2.0, (m, 3))
    keys = rng.integers(0, 6, m).tolist()
    same = np.equal.outer(keys, keys)
    got = momentum_standard_error(times, se, keys)
    for n in range(m):
        w = np.zeros(m)
        for i in range(n):  # H(t_n) = sum of (t_{i+1} - t_i) (x_i + x_{i+1}) / 2
            w[i] += (times[i + 1] - times[i]) / 2
            w[i + 1] += (times[i + 1] - times[i]) / 2
        for k in range(3):
            c = np.outer(se[:, k], se[:, k]) * same
            assert got[n, k] == pytest.approx(np.sqrt(w @ c @ w), rel=1e-12, abs=1e-300)
    # One key: the errors add up (the trapezoid of se); all keys distinct: their squares do.
    np.testing.assert_allclose(momentum_standard_error(times, se, [0] * m)[-1],
                               np.sum((se[1:] + se[:-1]) / 2 * np.diff(times)[:, None], axis=0), rtol=1e-12)
