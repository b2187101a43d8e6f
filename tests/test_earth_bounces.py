"""Albedo and Earth infrared with multiple reflections (`radiation.bounces` on the Earth cap's sources)."""

from __future__ import annotations

import numpy as np
import pytest

from disturb.analysis import Cases, evaluate
from disturb.config import load_config
from disturb.constants import EARTH_EQUATORIAL_RADIUS
from disturb.environment import from_config
from disturb.models import bounces, earth
from disturb.raytrace import TraceSettings
from disturb.spacecraft import build_spacecraft

from .conftest import CONFIGS
from .scenes import quad
from .test_startup import imported

EARTH = ["albedo", "earth_ir"]
# Nadir and Sun directions (body frame) that light the CubeSat's panels and bus from the cap.
NADIR = np.array([[-0.3, 0.2, -1.0], [0.6, -0.1, -0.8]]) / np.linalg.norm([[-0.3, 0.2, -1.0], [0.6, -0.1, -0.8]], axis=1)[:, None]
SUN = np.array([[1.0, 0.4, 0.7], [-0.2, 0.9, 0.5]]) / np.linalg.norm([[1.0, 0.4, 0.7], [-0.2, 0.9, 0.5]], axis=1)[:, None]
CASES = Cases(SUN, SUN, NADIR)


@pytest.fixture(scope="module")
def cubesat():
    config = load_config(CONFIGS / "cubesat-3u.toml", ["models.albedo=true", "models.earth_ir=true", "environment.earth_elements=48"])
    return build_spacecraft(config), from_config(config)


def write_mesh(tmp_path, triangles: np.ndarray, material: str, earth_elements: int = 192):
    """An OBJ of `triangles` (one open part) and a configuration with one material, Earth models only."""
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in triangles.reshape(-1, 3)]
    lines += [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(len(triangles))]
    (tmp_path / "part.obj").write_text("o part\n" + "\n".join(lines) + "\n")
    (tmp_path / "part.toml").write_text(
        f'[spacecraft]\nmesh = "part.obj"\ncenter_of_mass = [0.0, 0.0, 0.0]\nmass = 1.0\n\n[materials.default]\n{material}\n\n'
        f"[environment]\naltitude_km = 500.0\nearth_elements = {earth_elements}\n\n"
        "[models]\naero = false\nsrp = true\nalbedo = true\nearth_ir = true\n\n[visibility]\nmax_edge = 0\nthreads = 2\n")
    config = load_config(tmp_path / "part.toml")
    return build_spacecraft(config), from_config(config)


def test_one_bounce_is_todays_albedo_and_infrared_bit_for_bit(cubesat):
    sc, env = cubesat
    for keep in (False, True):
        default = evaluate(sc, env, CASES, EARTH, keep_elements=keep)
        one = evaluate(sc, env, CASES, EARTH, keep_elements=keep, tracing=TraceSettings(bounces=1, diffuse_rays=7, min_power=0.0))
        for m in EARTH:
            assert np.array_equal(default.by_model[m].force, one.by_model[m].force)
            assert np.array_equal(default.by_model[m].torque, one.by_model[m].torque)
            if keep:
                assert np.array_equal(default.elements[m].force, one.elements[m].force)


@pytest.mark.parametrize("min_power", [0.0, 0.05])
def test_albedo_sources_energy_bookkeeping(cubesat, min_power):
    """Per Earth element: incident = its pressure times the area its sample rays see lit (the
    single-bounce model's rays, to 1e-12), and absorbed + escaped = incident to 1e-9."""
    sc, env = cubesat
    s = sc.surface
    r = float(env.radius) / EARTH_EQUATORIAL_RADIUS
    terminator = np.array([[1.0, 0.0, -0.3]]) / np.hypot(1.0, 0.3)  # the Sun at right angles to the nadir
    src = earth.sources(NADIR[:1], terminator, r, env.earth_elements)
    pressure = earth.source_pressures(src, env, ["albedo"])["albedo"][0]
    lit = pressure > 0
    assert 0 < lit.sum() < len(pressure)  # the terminator crosses the cap: some sources dark
    settings = TraceSettings(bounces=3, diffuse_rays=2, min_power=min_power)
    acc, budgets = bounces.binned_loads(sc.tracer, s.normals, s.areas, sc.material, src.direction[0], pressure, settings,
                                        sc.earth_samples, s.group, len(s.group_names))
    seen = sc.visibility.lit(src.direction[0], samples=sc.earth_samples).projected_area(s.areas)
    incident = np.array([b.incident for b in budgets])
    assert np.allclose(incident, pressure * seen, rtol=1e-12, atol=0)
    for b in np.array(budgets)[lit]:
        assert b.absorbed + b.escaped == pytest.approx(b.incident, rel=1e-9)
        assert (b.cut > 0) == (min_power > 0) or b.closest_rays == 0
    assert all(b.incident == 0 and b.closest_rays == 0 for b in np.array(budgets)[~lit])  # dark sources cast nothing
    assert np.abs(acc[lit]).sum() > 0 and not acc[~lit].any()


@pytest.mark.parametrize("n, factor", [(1, 1.0), (2, 2.0), (3, 2.0)])
def test_mirror_dihedral_along_a_cap_source(tmp_path, n, factor):
    """Two perfect mirrors at 90 degrees with their bisector along one Earth element: that source alone
    pushes sqrt(2) p A with one bounce and 2 sqrt(2) p A from two on, p its albedo pressure."""
    nadir, sun = NADIR[:1], SUN[:1]
    r = (EARTH_EQUATORIAL_RADIUS + 500e3) / EARTH_EQUATORIAL_RADIUS
    src = earth.sources(nadir, sun, r, 192)
    j = int(np.argmax(src.sunlit[0]))
    d = src.direction[0, j]
    # The dihedral of tests/scenes.dihedral (open towards +x, edge along z) turned so +x goes to d.
    e2 = np.cross(d, [0.0, 0.0, 1.0] if abs(d[2]) < 0.9 else [1.0, 0.0, 0.0])
    e2 /= np.linalg.norm(e2)
    rotation = np.column_stack([d, e2, np.cross(d, e2)])
    h, side, height = np.sqrt(0.5), 1.0, 0.5
    mirrors = quad([0, 0, 0], [side * h, -side * h, 0], [0, 0, height], [h, h, 0]) + \
        quad([0, 0, 0], [side * h, side * h, 0], [0, 0, height], [h, -h, 0])
    sc, env = write_mesh(tmp_path, np.array(mirrors) @ rotation.T, "specular = 1.0\ndiffuse = 0.0\nabsorbed = 0.0")
    p = earth.source_pressures(src, env, ["albedo"])["albedo"][0, j]
    unit = earth.unit_cap_loads(sc, src.direction[:, [j]], nadir, r, np.ones((1, 1), bool), TraceSettings(bounces=n))
    force = p * unit[0, 0, 0].sum(axis=0)
    # Traced rays are float32 (Embree's): along an oblique source their directions, and the
    # momentum they carry, are good to float32's 6e-8 (the axis-aligned SRP dihedral: 1e-9).
    assert force == pytest.approx(-factor * np.sqrt(2.0) * side * height * p * d, rel=1e-7, abs=1e-12 * p)


def test_convex_box_never_sees_its_own_light(tmp_path):
    """On a convex body no reflected ray meets the body again: 3 bounces equal 1, to 1e-12."""
    faces = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.eye(3)[axis] * sign
            a, b = np.eye(3)[(axis + 1) % 3], np.eye(3)[(axis + 2) % 3]
            faces += quad(0.5 * n - 0.5 * a - 0.5 * b, a, b, n)
    sc, env = write_mesh(tmp_path, np.array(faces) * [0.3, 0.4, 1.0], "specular = 0.4\ndiffuse = 0.4\nabsorbed = 0.2")
    one = evaluate(sc, env, CASES, EARTH + ["srp"])
    three = evaluate(sc, env, CASES, EARTH + ["srp"], tracing=TraceSettings(bounces=3, min_power=0.0))
    for m in EARTH + ["srp"]:
        scale = np.abs(one.by_model[m].force).max()
        assert scale > 0
        assert np.abs(three.by_model[m].force - one.by_model[m].force).max() <= 1e-12 * scale
        assert np.abs(three.by_model[m].torque - one.by_model[m].torque).max() <= 1e-12 * scale


def test_bounced_earth_light_in_the_element_loads(cubesat):
    """With bounces the per-element albedo and infrared (for viewing) include the deposits and sum to
    the cached totals; the bounced light changes the CubeSat's loads by a small but non-zero share."""
    sc, env = cubesat
    settings = TraceSettings(bounces=3, diffuse_rays=2)
    one = evaluate(sc, env, CASES, EARTH)
    three = evaluate(sc, env, CASES, EARTH, tracing=settings)
    kept = evaluate(sc, env, CASES, EARTH, tracing=settings, keep_elements=True)
    for m in EARTH:
        total = three.by_model[m].force
        assert np.allclose(kept.elements[m].force.sum(axis=1), total, rtol=1e-12, atol=0)
        assert np.allclose(kept.by_model[m].torque, three.by_model[m].torque, rtol=1e-10, atol=1e-22)
        change = np.linalg.norm(total - one.by_model[m].force, axis=1) / np.linalg.norm(one.by_model[m].force, axis=1)
        assert np.all((1e-4 < change) & (change < 0.1))


def test_default_run_does_not_import_numba():
    """Numba (the bounce kernels) loads only when bounces are traced."""
    code = ("import contextlib, io\nfrom disturb.cli import main\n"
            f"with contextlib.redirect_stdout(io.StringIO()):\n    assert main(['run', {str(CONFIGS / 'cubesat-3u.toml')!r}]) == 0")
    assert imported(code, ["numba"]) == []
    assert imported("from disturb.models import bounce_kernels", ["numba"]) == ["numba"]  # the check can fail


def test_earth_bounces_false_traces_the_sun_only(cubesat):
    """`radiation.earth_bounces = false`: albedo and IR are the single-bounce models bit for bit,
    while the Sun's light is still traced (SRP differs from its single bounce)."""
    sc, env = cubesat
    models = ["srp", *EARTH]
    one = evaluate(sc, env, CASES, models)
    sun_only = evaluate(sc, env, CASES, models, tracing=TraceSettings(bounces=3, earth_bounces=False))
    every = evaluate(sc, env, CASES, models, tracing=TraceSettings(bounces=3))
    for m in EARTH:
        assert np.array_equal(sun_only.by_model[m].force, one.by_model[m].force)
        assert not np.allclose(every.by_model[m].force, one.by_model[m].force, rtol=1e-6, atol=0)
    assert np.array_equal(sun_only.by_model["srp"].force, every.by_model["srp"].force)
    assert not np.allclose(sun_only.by_model["srp"].force, one.by_model["srp"].force, rtol=1e-6, atol=0)


def test_isothermal_emission_of_bounced_earth_light_is_in_the_cached_and_element_loads():
    """An isothermal CubeSat: what bounced albedo and infrared leave on it raises its emission, in the cached
    per-group totals and in the per-element loads alike (they agree to rounding), and by a non-zero amount. The
    panels' backs emit less than their fronts (emissivity 0.3 against 0.85): a body of one emissivity, closed or
    of two-sided sheets, emits no net force."""
    materials = [f'materials.{m}.reemission="isothermal"' for m in ("aluminium", "solar_cell", "cfrp")]
    materials.append("materials.cfrp.emissivity=0.3")
    config = load_config(CONFIGS / "cubesat-3u.toml", ["models.albedo=true", "models.earth_ir=true",
                                                       "environment.earth_elements=48", *materials])
    sc, env = build_spacecraft(config), from_config(config)
    settings = TraceSettings(bounces=3, diffuse_rays=2)
    cached = evaluate(sc, env, CASES, EARTH, tracing=settings)
    kept = evaluate(sc, env, CASES, EARTH, tracing=settings, keep_elements=True)
    plain = build_spacecraft(load_config(CONFIGS / "cubesat-3u.toml", ["models.albedo=true", "models.earth_ir=true",
                                                                       "environment.earth_elements=48", materials[-1]]))
    for m in EARTH:
        assert np.allclose(kept.elements[m].force.sum(axis=1), cached.by_model[m].force, rtol=1e-12, atol=0)
        assert np.allclose(kept.by_model[m].torque, cached.by_model[m].torque, rtol=1e-10, atol=1e-22)
    # The emission of the bounced light alone: (isothermal - none) with bounces, less the same without.
    emission = {}
    for tracing in (None, settings):
        iso = evaluate(sc, env, CASES, EARTH, tracing=tracing).by_model["albedo"].force
        emission[tracing is None] = iso - evaluate(plain, env, CASES, EARTH, tracing=tracing).by_model["albedo"].force
    assert np.all(np.linalg.norm(emission[True], axis=1) > 1e-3 * np.linalg.norm(cached.by_model["albedo"].force, axis=1))
    bounced = np.linalg.norm(emission[False] - emission[True], axis=1) / np.linalg.norm(emission[True], axis=1)
    assert np.all(bounced > 1e-4)
