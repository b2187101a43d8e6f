"""Earth albedo and infrared (seed 001, ch. 5): view-factor identity, 2-D quadrature of (5.9), limits."""

import numpy as np
import pytest
import trimesh
from scipy import integrate

from disturb.analysis import Cases, evaluate
from disturb.constants import EARTH_EQUATORIAL_RADIUS, SPEED_OF_LIGHT
from disturb.environment import Environment
from disturb.geometry import Surface
from disturb.materials import Material, MaterialArrays
from disturb.models import earth
from disturb.models.aero import FreeStream
from disturb.spacecraft import Spacecraft

FLUX = 1361.0
ALBEDO = 0.34
S_E = (1 - ALBEDO) * FLUX / 4  # (5.18)
MIXED = Material(0.2, 0.5, 0.3)


def craft(triangles, material=MIXED):
    triangles = np.asarray(triangles, dtype=float)
    n = len(triangles)
    return Spacecraft(Surface(triangles, np.zeros(n, int), ["body"]), MaterialArrays.from_materials([material], np.zeros(n, int)),
                      np.zeros(n, bool), triangles, np.zeros(3), 1.0, samples=1)


def environment(altitude=400e3, elements=192, **kw):
    return Environment(altitude, FreeStream(1e-12, 1000.0, 16.0, 7600.0), FLUX, FLUX, earth_elements=elements, albedo=ALBEDO, **kw)


def loads(sc, env, nadir, sun, models=("albedo", "earth_ir")):
    nadir, sun = np.atleast_2d(nadir).astype(float), np.atleast_2d(sun).astype(float)
    r = evaluate(sc, env, Cases(sun, sun, nadir), list(models))
    return {m: r.by_model[m] for m in models}


def square(normal, size=1.0):
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    c = [size / 2 * (sa * a + sb * b) for sa, sb in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    return np.array([[c[0], c[1], c[2]], [c[0], c[2], c[3]]])


NADIR = np.array([0.3, -0.4, 0.866])
NADIR = NADIR / np.linalg.norm(NADIR)


# --------------------------------------------------------------------------- infrared


@pytest.mark.parametrize("altitude", [400e3, 35786e3])
def test_infrared_on_a_sphere_is_the_view_factor_identity(altitude):
    """A sphere under a uniform Earth: F = C_R pi R^2 S_E (R_T/r)^2 / c along the zenith
    (C_R = 1 + 4/9 delta, 4.37), within 0.1 % (0.5 % is asked) for every number of Earth
    elements from 3 to 768.

    The cells have equal solid angle and sit at the mid-value of cos(psi), so the irradiance
    vector of a uniform cap (linear in cos psi) is integrated exactly at any count: what is
    left is the icosphere's own faceting (~1e-4). The polyhedral area: the icosphere is
    scaled to the area 4 pi R^2, so by Cauchy's formula its mean projected area is pi R^2
    (unscaled, the inscribed polyhedron's area deficit alone would be 0.5 %)."""
    m = trimesh.creation.icosphere(3, 1.0)
    sc = craft(m.vertices[m.faces] * np.sqrt(4 * np.pi / m.area))
    r = EARTH_EQUATORIAL_RADIUS + altitude
    expected = (1 + 4 / 9 * 0.5) * np.pi * S_E * (EARTH_EQUATORIAL_RADIUS / r) ** 2 / SPEED_OF_LIGHT * -NADIR
    for elements in (3, 12, 48, 192, 768):
        f = loads(sc, environment(altitude, elements), NADIR, [1.0, 0, 0], ["earth_ir"])["earth_ir"].force[0]
        assert np.linalg.norm(f - expected) < 1e-3 * np.linalg.norm(expected), elements


def plate_infrared(r, e, delta, area):
    """Nadir-facing plate under a uniform Earth, |F| along the zenith: the cap moments
    int cos(psi) dOmega = pi / r^2 and int cos^2(psi) dOmega = (2 pi / 3)(1 - cos^3 psi_max)."""
    cos_max = np.sqrt(1 - 1 / r**2)
    return S_E / (np.pi * SPEED_OF_LIGHT) * area * ((1 + e) * 2 * np.pi / 3 * (1 - cos_max**3) + 2 / 3 * delta * np.pi / r**2)


def test_infrared_on_a_nadir_plate_converges_to_its_closed_form():
    """The plate's cos^2 moment is not exact on the grid: the error falls with the element count
    and is below 0.5 % at the default 192 elements (400 km)."""
    sc = craft(square(NADIR, 2.0))
    exact = plate_infrared((EARTH_EQUATORIAL_RADIUS + 400e3) / EARTH_EQUATORIAL_RADIUS, 0.2, 0.5, 4.0) * -NADIR
    errors = []
    for elements in (12, 48, 192, 768):
        f = loads(sc, environment(elements=elements), NADIR, [1.0, 0, 0], ["earth_ir"])["earth_ir"].force[0]
        errors.append(np.linalg.norm(f - exact) / np.linalg.norm(exact))
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert errors[2] < 5e-3


def test_elements_facing_away_from_the_earth_get_nothing():
    """A zenith-facing plate sees no Earth element (5.21): albedo and infrared are exactly 0."""
    out = loads(craft(square(-NADIR)), environment(), NADIR, -NADIR)
    assert not out["albedo"].force.any() and not out["earth_ir"].force.any()


# --------------------------------------------------------------------------- albedo


def albedo_quadrature(r, theta_a, e, delta, area):
    """Force on a nadir-facing plate (normal -x^a) in the albedo frame by 2-D quadrature of
    (5.9) over the lit visible cap: theta up to acos(1/r) (5.13), phi within +-phi_max (5.16)."""
    p_s = FLUX / SPEED_OF_LIGHT
    n = np.array([-1.0, 0.0, 0.0])

    def force(phi, theta, k):
        cos_beta = np.sin(theta_a) * np.sin(theta) * np.cos(phi) + np.cos(theta_a) * np.cos(theta)  # (5.4)
        root = np.sqrt(r * r - 2 * r * np.cos(theta) + 1)
        dp = p_s * ALBEDO / np.pi * cos_beta * (r * np.cos(theta) - 1) * np.sin(theta) / root**3  # (5.9)
        s = np.array([r - np.cos(theta), -np.sin(theta) * np.cos(phi), -np.sin(theta) * np.sin(phi)]) / root  # (5.10)-(5.12)
        c = -n @ s
        return dp * area * ((1 - e) * c * s - c * (2 * e * c + 2 / 3 * delta) * n)[k]

    def phi_max(theta):
        if np.sin(theta_a) * np.sin(theta) < 1e-15:
            return np.pi
        return np.arccos(np.clip(-1 / (np.tan(theta) * np.tan(theta_a)), -1.0, 1.0))  # (5.16)

    theta_max = np.arccos(1 / r)
    return np.array([
        integrate.dblquad(force, 0.0, theta_max, lambda t: -phi_max(t), phi_max, args=(k,), epsabs=1e-16, epsrel=1e-8)[0]
        for k in range(2)
    ])


@pytest.mark.parametrize("theta_a_deg,tolerance", [(0.0, 5e-3), (80.0, 1e-2)])
def test_albedo_on_a_nadir_plate_matches_2d_quadrature(theta_a_deg, tolerance):
    """Sun at the sub-satellite zenith (theta_a = 0): within 0.5 % at the default 192 elements,
    and the error falls from 12 to 48 to 192. Sun at 80 deg (the terminator crosses the cap,
    the seed's case b, 5.14-5.16): within 1 %."""
    r = (EARTH_EQUATORIAL_RADIUS + 400e3) / EARTH_EQUATORIAL_RADIUS
    t = np.radians(theta_a_deg)
    ref_a = albedo_quadrature(r, t, 0.2, 0.5, 4.0)
    # Albedo frame in body axes: x^a = -nadir; put the Sun at theta_a from x^a towards a y^a.
    y_a = np.cross(NADIR, [0.0, 0.0, 1.0])
    y_a /= np.linalg.norm(y_a)
    sun = np.cos(t) * -NADIR + np.sin(t) * y_a
    ref = ref_a[0] * -NADIR + ref_a[1] * y_a
    sc = craft(square(NADIR, 2.0))
    errors = []
    for elements in (12, 48, 192):
        f = loads(sc, environment(elements=elements), NADIR, sun, ["albedo"])["albedo"].force[0]
        errors.append(np.linalg.norm(f - ref) / np.linalg.norm(ref))
    assert errors[-1] < tolerance
    if theta_a_deg == 0.0:
        assert errors[0] > errors[1] > errors[2], errors


def test_no_albedo_when_the_visible_cap_is_unlit():
    """Sun behind the Earth (along nadir, the seed's case d): albedo exactly 0, infrared not."""
    out = loads(craft(square(NADIR)), environment(), NADIR, NADIR)
    assert not out["albedo"].force.any() and not out["albedo"].torque.any()
    assert np.linalg.norm(out["earth_ir"].force) > 0


def test_grid_albedo_irradiance_matches_the_seed_integral():
    """The grid's zenith albedo irradiance, sum of max(cos beta_s, 0) cos(psi) dOmega over the
    elements, equals the seed's integral of cos(beta_s) cos(delta_s) cos(psi) dA_T / rho_s^2
    over the cap (5.3)-(5.8), Sun at the zenith, by 1-D quadrature: to 2e-4 with 768 elements."""
    r = (EARTH_EQUATORIAL_RADIUS + 400e3) / EARTH_EQUATORIAL_RADIUS
    src = earth.sources(NADIR[None], -NADIR[None], r, 768)
    zenith_share = np.einsum("mek,k->me", src.direction, NADIR)  # cos(psi)
    grid = (src.sunlit * zenith_share).sum() * src.solid_angle

    def integrand(theta):  # cos(beta) = cos(theta), times cos(delta) cos(psi) dA / rho^2 over phi
        root = np.sqrt(r * r - 2 * r * np.cos(theta) + 1)
        return 2 * np.pi * np.cos(theta) * (r * np.cos(theta) - 1) * (r - np.cos(theta)) * np.sin(theta) / root**4

    exact = integrate.quad(integrand, 0.0, np.arccos(1 / r), epsrel=1e-12)[0]
    assert grid == pytest.approx(exact, rel=2e-4)


# --------------------------------------------------------------------------- batching


def test_batches_and_chunks_give_the_same_loads(monkeypatch):
    """Several cases at once, with visibility chunks that split cases, equal one case at a time."""
    box = trimesh.creation.box((1.0, 0.6, 0.3))
    sc = craft(box.vertices[box.faces])
    rng = np.random.default_rng(5)
    nadir = rng.normal(size=(4, 3))
    nadir /= np.linalg.norm(nadir, axis=1, keepdims=True)
    sun = rng.normal(size=(4, 3))
    sun /= np.linalg.norm(sun, axis=1, keepdims=True)
    env = environment(elements=48)
    alone = [loads(sc, env, nadir[i], sun[i]) for i in range(4)]
    sc.earth_cache.clear()  # the batch casts its own rays
    monkeypatch.setattr(earth, "PAIRS", 7 * len(sc))  # 7 directions per chunk: chunks split cases
    monkeypatch.setattr(earth, "UNIT_VALUES", 3 * 48 * 6)  # 3 cases per block: blocks split the batch
    batch = loads(sc, env, nadir, sun)
    for model in ("albedo", "earth_ir"):
        got = batch[model]
        want_f = np.concatenate([a[model].force for a in alone])
        want_t = np.concatenate([a[model].torque for a in alone])
        np.testing.assert_allclose(got.force, want_f, rtol=1e-12, atol=1e-22)
        np.testing.assert_allclose(got.torque, want_t, rtol=1e-12, atol=1e-22)


def test_an_earth_pointing_spacecraft_casts_the_cap_rays_once(monkeypatch):
    """Same nadir and altitude, the Sun elsewhere (the steps of an LVLH circular orbit): the
    second evaluation reuses the first's unit loads, casts no ray, and equals a spacecraft
    without the cache to 1e-12; another nadir casts again."""
    box = trimesh.creation.box((1.0, 0.6, 0.3))
    sc, fresh = craft(box.vertices[box.faces]), craft(box.vertices[box.faces])
    env = environment(elements=48)
    loads(sc, env, NADIR, -NADIR)  # Sun at the zenith
    calls = []
    lit = sc.visibility.lit
    monkeypatch.setattr(sc.visibility, "lit", lambda *a, **k: calls.append(1) or lit(*a, **k))
    sun = np.array([0.6, 0.8, 0.0])
    cached = loads(sc, env, NADIR + 1e-15, sun)
    assert not calls
    want = loads(fresh, env, NADIR, sun)
    for model in ("albedo", "earth_ir"):
        np.testing.assert_allclose(cached[model].force, want[model].force, rtol=1e-12, atol=1e-22)
        np.testing.assert_allclose(cached[model].torque, want[model].torque, rtol=1e-12, atol=1e-22)
    loads(sc, env, -NADIR, sun)
    assert calls
