"""Gas-surface models (DRIA, CLL, Newton, Cook, Maxwell), mixtures and accommodation against closed forms.

Every flat-plate formula below is written from its source (PHYSICS.md section 7, ADBSat's
coeff_*.m, Walker, Mehta & Koller 2014) in the literature's convention, drag `C_D` along the
flow and lift `C_L` perpendicular to it away from the normal's side, independently of the
package's `(p_n, p_u)` form.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import erf

from disturb.constants import AVOGADRO, UNIVERSAL_GAS_CONSTANT
from disturb.materials import Material, MaterialArrays
from disturb.models import aero
from disturb.models import gas_surface as gs
from disturb.models.accommodation import Accommodation, goodman, langmuir
from disturb.models.mixture import Pressures, from_number_densities, mean_molar_mass
from disturb.visibility import Lit

from .test_aero import aero_loads, icosphere, sphere_cd

SQRT_PI = np.sqrt(np.pi)
R = UNIVERSAL_GAS_CONSTANT
T_I = 1000.0


def stream(s, molar_mass=16.0, composition=(), **kw):
    """A free stream whose mean molecule (`molar_mass`) has speed ratio exactly `s`."""
    speed = s * np.sqrt(2 * R / molar_mass * T_I)
    return aero.FreeStream(1e-11, T_I, molar_mass, speed, composition, **kw)


def material(n=1, **kw):
    return MaterialArrays.from_materials([Material(**kw)], np.zeros(n, int))


# --- flat-plate formulas of the sources, (C_D, C_L) per unit plate area and q ----------------

def dria(g, s, alpha, tw, m=16.0):
    """Doornbos 2012 / ADBSat coeff_DRIA, PHYSICS.md section 7."""
    ell = np.sqrt(1 - g**2)
    v = s * np.sqrt(2 * R / m * T_I)
    p, gg, z = np.exp(-(g**2) * s**2) / s, 1 / (2 * s**2), 1 + erf(g * s)
    vr = np.sqrt(0.5 * (1 + alpha * (4 * R / m * tw / v**2 - 1)))
    return (p / SQRT_PI + g * (1 + gg) * z + 0.5 * g * vr * (g * SQRT_PI * z + p),
            ell * gg * z + 0.5 * ell * vr * (g * SQRT_PI * z + p))


def cll(g, s, alpha_n, sigma_t, tw, fit):
    """Walker, Mehta & Koller 2014 closed form as in ADBSat's coeff_CLL (C_p, C_tau -> C_D, C_L)."""
    ell, x = np.sqrt(1 - g**2), s * g
    g1 = (x * np.exp(-(x**2)) + SQRT_PI / 2 * (1 + 2 * x**2) * (1 + erf(x))) / SQRT_PI
    g2 = (np.exp(-(x**2)) + SQRT_PI * x * (1 + erf(x))) / SQRT_PI
    r = tw / T_I
    if alpha_n < 1:
        b, gm, e, z = fit
        cp = ((1 + np.sqrt(1 - alpha_n)) * g1 + 0.5 * np.exp(-b * (1 - alpha_n) ** gm) * r**e * (z / s) * np.sqrt(r) * SQRT_PI * g2) / s**2
    else:  # Schaaf-Chambre sigma_n = alpha_n = 1
        cp = ((x / SQRT_PI + 0.5 * np.sqrt(r)) * np.exp(-(x**2)) + (0.5 + x**2 + 0.5 * np.sqrt(r) * SQRT_PI * x) * (1 + erf(x))) / s**2
    ctau = sigma_t * ell * g2 / s
    return cp * g + ctau * ell, cp * ell - ctau * g


def newton(g):
    """ADBSat coeff_newton: C_p = 2 cos^2, no shear, nothing on the lee side."""
    cp = np.where(g > 0, 2 * g**2, 0.0)
    return cp * g, cp * np.sqrt(1 - g**2)


def cook(g, s, alpha, tw, m=16.0):
    """Koppenwallner 2008 / ADBSat coeff_cook, T_k = V^2 / (3 R_j)."""
    v = s * np.sqrt(2 * R / m * T_I)
    root = np.sqrt(1 + alpha * (tw / (v**2 / (3 * R / m)) - 1))
    front = g > 0
    return np.where(front, 2 * (1 + 2 / 3 * root * g) * g, 0.0), np.where(front, 4 / 3 * root * np.sqrt(1 - g**2) * g, 0.0)


def maxwell_two_sided(delta, s, specular, tw):
    """ADBSat coeff_maxwell: both faces of a plate, diffuse fraction 1 - f, theta = pi/2 - delta."""
    f, th = specular, np.pi / 2 - delta
    cd = (2 * (1 - f * np.cos(2 * th)) / (SQRT_PI * s) * np.exp(-(s**2) * np.sin(th) ** 2)
          + np.sin(th) / s**2 * (1 + 2 * s**2 + f * (1 - 2 * s**2 * np.cos(2 * th))) * erf(s * np.sin(th))
          + (1 - f) / s * SQRT_PI * np.sin(th) ** 2 * np.sqrt(tw / T_I))
    cl = (4 * f / (SQRT_PI * s) * np.sin(th) * np.cos(th) * np.exp(-(s**2) * np.sin(th) ** 2)
          + np.cos(th) / s**2 * (1 + f * (1 + 4 * s**2 * np.sin(th) ** 2)) * erf(s * np.sin(th))
          + (1 - f) / s * SQRT_PI * np.sin(th) * np.cos(th) * np.sqrt(tw / T_I))
    return cd, cl


# --- a refined two-sided plate through the mesh path -------------------------------------

def plate(n=6):
    """A unit square in z = 0 of 2 n^2 triangles, normal +z, and its back face."""
    x = np.linspace(-0.5, 0.5, n + 1)
    p = lambda i, j: [x[i], x[j], 0.0]  # noqa: E731
    tri = np.array([t for i in range(n) for j in range(n)
                    for t in ([p(i, j), p(i + 1, j), p(i + 1, j + 1)], [p(i, j), p(i + 1, j + 1), p(i, j + 1)])])
    return tri, np.concatenate([tri, tri[:, ::-1]])


DELTA = np.radians([3.0, 20.0, 45.0, 70.0, 87.0])  # angle between the flow's source and +z
D = np.column_stack([np.sin(DELTA), np.zeros_like(DELTA), np.cos(DELTA)])


def plate_force(coefficients, fs, model, mat_kw):
    """Mesh force per unit q on the two-sided plate, and the expected one from `coefficients(g)`."""
    front, both = plate()
    _, _, total = aero_loads(both, D, fs, material(len(both), **mat_kw), model, blockers=front)
    got = total.force / fs.dynamic_pressure
    u, n = -D, np.array([0.0, 0.0, 1.0])
    expected = np.zeros_like(got)
    for normal in (n, -n):
        g = D @ normal
        ell = np.sqrt(1 - g**2)
        lift = -(normal + g[:, None] * u) / ell[:, None]
        c_d, c_l = coefficients(g)
        expected += c_d[:, None] * u + c_l[:, None] * lift
    return got, expected


@pytest.mark.parametrize("s", [1.5, 6.0, 14.0])
@pytest.mark.parametrize("alpha", [0.0, 0.6, 1.0])
def test_dria_plate_matches_doornbos(s, alpha):
    tw = 400.0
    got, expected = plate_force(lambda g: dria(g, s, alpha, tw), stream(s), gs.DRIA(), dict(accommodation=alpha, wall_temperature=tw))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


@pytest.mark.parametrize("s", [1.5, 6.0, 14.0])
@pytest.mark.parametrize(("alpha_n", "sigma_t", "molar_mass", "fit"), [
    (0.5, 0.8, 16.0, (5.85, 0.20, 0.48, 31.0)),     # O
    (0.93, 1.0, 28.0134, (6.6, 0.22, 0.48, 35.0)),  # N2
    (0.97, 0.9, 4.002602, (6.2, 0.38, 3.3, 0.74)),   # He, band (0.95, 1]
    (0.3, 0.9, 1.00794, (0.095, 0.465, 2.9, 0.92)),  # H, band (0, 0.5]
    (1.0, 0.7, 16.0, None),                          # alpha_n = 1: Schaaf-Chambre's normal part
])
def test_cll_plate_matches_walker(s, alpha_n, sigma_t, molar_mass, fit):
    tw = 300.0
    got, expected = plate_force(lambda g: cll(g, s, alpha_n, sigma_t, tw, fit), stream(s, molar_mass), gs.CLL(),
                                dict(alpha_n=alpha_n, sigma_t=sigma_t, wall_temperature=tw))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


@pytest.mark.parametrize("s", [1.5, 6.0, 14.0])
def test_newton_and_cook_plates_match_adbsat(s):
    got, expected = plate_force(newton, stream(s), gs.Newton(), {})
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    for alpha in (0.0, 0.7, 1.0):
        got, expected = plate_force(lambda g: cook(g, s, alpha, 300.0), stream(s), gs.Cook(), dict(accommodation=alpha))
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("s", [1.5, 6.0, 14.0])
@pytest.mark.parametrize("specular", [0.0, 0.35, 1.0])
def test_maxwell_two_sided_plate_matches_adbsat(s, specular):
    front, both = plate()
    tw = 500.0
    _, _, total = aero_loads(both, D, stream(s), material(len(both), gas_specular=specular, wall_temperature=tw),
                             gs.Maxwell(), blockers=front)
    f = total.force / stream(s).dynamic_pressure
    u = -D
    lift = np.column_stack([-np.cos(DELTA), np.zeros_like(DELTA), np.sin(DELTA)])  # perpendicular to u, in the x-z plane
    cd, cl = maxwell_two_sided(DELTA, s, specular, tw)
    np.testing.assert_allclose(np.einsum("mk,mk->m", f, u), cd, rtol=0, atol=1e-10 * cd.max())
    np.testing.assert_allclose(np.abs(np.einsum("mk,mk->m", f, lift)), cl, rtol=0, atol=1e-10 * cd.max())


def test_dria_hyperthermal_sticking_limit():
    """s -> inf, alpha = 1, T_w -> 0: no re-emission, C_D = 2 cos(delta), C_L = 0 (PHYSICS.md 7)."""
    c = np.cos(DELTA)
    p_n, p_u = gs.DRIA().pressures(c, 1e4, 16.0, T_I, material(accommodation=1.0, wall_temperature=1e-9))
    np.testing.assert_allclose(p_u - c * p_n, 2 * c, rtol=1e-7)  # drag along u
    np.testing.assert_allclose(p_n * np.sin(DELTA), 0.0, atol=1e-7)  # lift = -p_n sin(delta)
    p_n, p_u = gs.Cook().pressures(c, 1e4, 16.0, T_I, material(accommodation=1.0, wall_temperature=1e-9))
    np.testing.assert_allclose(p_u - c * p_n, 2 * c, rtol=1e-6)


def test_dria_cold_wall_hand_value():
    """alpha = 1, T_w = 0 kills DRIA's re-emission: at s = 1, delta = 60 deg (gamma = 1/2)
    P = e^(-1/4) = 0.7788008, G = 1/2, Z = 1 + erf(1/2) = 1.5204999, so
    C_D = P/sqrt(pi) + gamma (1 + G) Z = 0.4393913 + 1.1403749 = 1.5797662 and
    C_L = sin(60) G Z = 0.8660254 x 0.5 x 1.5204999 = 0.6583958."""
    g, ell = 0.5, np.sqrt(0.75)
    p_n, p_u = gs.DRIA().pressures(np.array([g]), 1.0, 16.0, T_I, material(accommodation=1.0, wall_temperature=0.0))
    assert float((p_u - g * p_n)[0]) == pytest.approx(1.5797662, abs=1e-7)
    assert float(-p_n[0] * ell) == pytest.approx(0.6583958, abs=1e-7)


def test_cll_at_full_normal_accommodation_is_schaaf_chambre_normal_part():
    c = np.linspace(-1.0, 1.0, 81)
    for s, sigma_t, tw in ((0.7, 0.3, 200.0), (4.0, 0.9, 300.0), (11.0, 1.0, 900.0)):
        mat = material(len(c), alpha_n=1.0, sigma_n=1.0, sigma_t=sigma_t, wall_temperature=tw)
        cll_n, cll_u = gs.CLL().pressures(c, s, 16.0, T_I, mat)
        sc_n, sc_u = gs.SchaafChambre().pressures(c, s, 16.0, T_I, mat)
        # Normal pressure C_p = -p_n + c p_u and shear p_u: identical, sigma_t included.
        np.testing.assert_allclose(c * cll_u - cll_n, c * sc_u - sc_n, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(cll_u, sc_u, rtol=1e-13, atol=1e-15)


def test_dria_and_sentman_differ_only_in_reemission_speed():
    c = np.linspace(-1.0, 1.0, 41)
    s, alpha, tw = 7.0, 0.8, 300.0
    mat = material(len(c), accommodation=alpha, wall_temperature=tw)
    d_n, d_u = gs.DRIA().pressures(c, s, 16.0, T_I, mat)
    s_n, s_u = gs.Sentman().pressures(c, s, 16.0, T_I, mat)
    np.testing.assert_allclose(d_u, s_u, rtol=1e-14)  # same diffuse shear
    # Normal re-emission term: (sqrt(pi)/2) (v_r / v) (c sqrt(pi) Z + P), P = exp(-c^2 s^2)/s.
    v = s * np.sqrt(2 * R / 16.0 * T_I)
    tk = v**2 / (3 * R / 16.0)
    ratio_sentman = np.sqrt(2 / 3 * (1 + alpha * (tw / tk - 1)))
    ratio_dria = np.sqrt(0.5 * (1 + alpha * (4 * R / 16.0 * tw / v**2 - 1)))
    term = 0.5 * (c * SQRT_PI * (1 + erf(c * s)) + np.exp(-(c**2) * s**2) / s)
    np.testing.assert_allclose(s_n - d_n, -(ratio_sentman - ratio_dria) * term, rtol=1e-12, atol=1e-15)


def maxwellian_moments(x):
    """(I1, I2): the incident number and normal-momentum fluxes `int_0^inf w^k exp(-(w - x)^2) dw / sqrt(pi)` of a
    drifting Maxwellian, by quadrature of their positive integrands (exp(-x^2) taken out): no cancellation at any x."""
    j = [quad(lambda w: w**k * np.exp(w * (2.0 * x - w)), 0.0, np.inf, epsabs=0.0, epsrel=1e-13)[0] for k in (1, 2)]
    return np.exp(-x * x) * j[0] / SQRT_PI, np.exp(-x * x) * j[1] / SQRT_PI


@pytest.mark.parametrize("x", [-20.0, -12.0, -8.0, -6.5, -5.0, -3.0, -1.0, 0.0, 0.7, 3.0])
def test_schaaf_chambre_is_the_momentum_balance_to_1e_10_also_deep_in_the_lee(x):
    """(3.164)-(3.165) against the incident Maxwellian's fluxes (quadrature): p_u = 2 sigma_t I1 / s and
    p_n = -[2 (2 - sigma_n) I2 + sigma_n sqrt(pi) t I1 - 2 sigma_t x I1] / s^2, x = s c. Computed with `1 + erf(x)`
    the lee loads lost their digits below x = -5 (2e-4 off there) and past x = -6, where it rounds to 0, came out
    20-130 times too large (at 1e-22 of the ram pressure, but per-element outputs show them)."""
    s, t, sn, st = 7.0, 0.6, 0.8, 0.9
    i1, i2 = maxwellian_moments(x)
    p_n, p_u = gs.schaaf_chambre(np.array([x / s]), s, t, sn, st)
    np.testing.assert_allclose(p_u[0], 2.0 * st * i1 / s, rtol=1e-10, atol=0.0)
    np.testing.assert_allclose(p_n[0], -(2.0 * (2.0 - sn) * i2 + sn * SQRT_PI * t * i1 - 2.0 * st * x * i1) / s**2, rtol=1e-10, atol=0.0)


# --- partial shadow: every model keeps the lee-side rule ------------------------------------

@pytest.mark.parametrize("name", list(gs.MODELS))
def test_hidden_part_gets_the_lee_side_value(name):
    model = gs.MODELS[name]
    fs = stream(5.0)
    mat = material(3, accommodation=0.9, alpha_n=0.8, sigma_t=0.9, gas_specular=0.2)
    centroids = np.zeros((3, 3))
    cos = np.array([[0.3, 0.01, -0.4]])
    fraction = np.array([[0.25, 0.6, 0.0]])
    lit = Lit.from_arrays(cos, fraction, np.zeros((1, 3, 3)), centroids)
    d = np.array([[np.sqrt(1 - 0.09), 0.0, 0.3]])
    loads = aero.surface_loads(np.ones(3), centroids, mat, lit, d, fs, model)
    p_n, p_u = model.pressures(cos[0], fs.speed_ratio, 16.0, T_I, mat)
    h_n, h_u = model.pressures(-cos[0], fs.speed_ratio, 16.0, T_I, mat)
    f = np.where(cos[0] > 0, fraction[0], 1.0)
    q = fs.dynamic_pressure
    np.testing.assert_allclose(loads.a[0], q * (f * p_n + (1 - f) * h_n), rtol=1e-14)
    np.testing.assert_allclose(loads.b[0], q * (f * p_u + (1 - f) * h_u), rtol=1e-14, atol=1e-30)


# --- sphere drag per model against an independent quadrature of the plate formula ----------

def sphere_quadrature(cd_plate):
    """C_D of a sphere, A_r = pi R^2: the band at cos = g has area 2 pi R^2 dg, so C_D = 2 int_-1^1 C_D,plate(g) dg."""
    return 2 * quad(lambda g: float(cd_plate(np.array(g))[0]), -1, 1, points=[0.0], epsabs=1e-13, epsrel=1e-13)[0]


SPHERE = {  # model, material, plate C_D(g) at s = 5, T_w = 300 K, m = 16
    "dria": (gs.DRIA(), dict(accommodation=0.7, wall_temperature=300.0), lambda g: dria(g, 5.0, 0.7, 300.0)),
    "cll": (gs.CLL(), dict(alpha_n=0.6, sigma_t=0.9, wall_temperature=300.0),
            lambda g: cll(g, 5.0, 0.6, 0.9, 300.0, (5.85, 0.20, 0.48, 31.0))),
    "newton": (gs.Newton(), {}, newton),
    "cook": (gs.Cook(), dict(accommodation=0.8, wall_temperature=300.0), lambda g: cook(g, 5.0, 0.8, 300.0)),
}


@pytest.mark.parametrize("name", list(SPHERE))
def test_sphere_drag_per_model_matches_quadrature(name):
    model, mat_kw, plate_cd = SPHERE[name]
    exact = sphere_quadrature(plate_cd)
    if name == "newton":
        # Newtonian impact theory: C_D = 1 for a sphere (Anderson, Hypersonic and High-Temperature
        # Gas Dynamics, 2nd ed., AIAA 2006, ch. 3: the Newtonian sphere).
        assert exact == pytest.approx(1.0, abs=1e-12)
    fs = stream(5.0)
    d = np.array([[1.0, 0.0, 0.0], [0.3, -0.5, 0.81]])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tri = icosphere(5)
    surface, _, total = aero_loads(tri, d, fs, material(len(tri), **mat_kw), model)
    drag = np.einsum("mk,mk->m", total.force, -d) / fs.dynamic_pressure / (surface.areas.sum() / 4)
    # Smooth integrands converge like the plain SC sphere (1e-5 at 20,480 facets); the kink at
    # grazing incidence of the hyperthermal models costs a little more.
    np.testing.assert_allclose(drag, exact, rtol=1e-4 if name == "cook" else 1e-5)


def test_dria_sphere_with_full_accommodation_is_3_201():
    """DRIA at alpha = 1 is diffuse re-emission at T_w: the seed's sphere (3.201), sigma_n = sigma_t = 1."""
    s, tw = 7.5, 300.0
    exact = sphere_quadrature(lambda g: dria(g, s, 1.0, tw))
    assert exact == pytest.approx(sphere_cd(s, 1.0, 1.0, np.sqrt(tw / T_I)), rel=1e-11)


# --- mixtures ------------------------------------------------------------------------------

def flow_directions(count):
    """`count` directions spread over the sphere (a Fibonacci lattice)."""
    k = np.arange(count) + 0.5
    z, phi = 1 - 2 * k / count, np.pi * (1 + 5**0.5) * k
    return np.column_stack([np.sqrt(1 - z**2) * np.cos(phi), np.sqrt(1 - z**2) * np.sin(phi), z])


MIX_MODELS = ["dria", "cll", "maxwell", "cook", "newton", "schaaf-chambre", "sentman"]


@pytest.mark.parametrize("name", MIX_MODELS)
@pytest.mark.parametrize("count", [2, 16])  # 2,560 element-directions: summed directly; 20,480: from the table
def test_two_species_mixture_is_the_mass_weighted_sum(name, count):
    model = gs.MODELS[name]
    tri = icosphere(3)
    d = flow_directions(count)
    mat = material(len(tri), accommodation=0.85, alpha_n=0.7, sigma_t=0.9, sigma_n=0.8, gas_specular=0.3)
    v = 7600.0
    run = lambda comp: aero_loads(tri, d, aero.FreeStream(1e-11, T_I, mean_molar_mass(comp), v, comp), mat, model)[2].force  # noqa: E731
    mix = run((("O", 0.7), ("N2", 0.3)))
    expected = 0.7 * run((("O", 1.0),)) + 0.3 * run((("N2", 1.0),))
    np.testing.assert_allclose(mix, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


def test_nine_species_table_matches_direct_sum():
    """The interpolated table of a nine-species mixture against the per-species sum, every cosine."""
    names = ["N2", "O2", "O", "He", "H", "Ar", "N", "anomalous_O"]
    comp = from_number_densities(dict(zip(names, [2e14, 1e13, 8e14, 6e12, 1e11, 2e11, 5e12, 1e9])))
    fs = aero.FreeStream(1e-11, 800.0, mean_molar_mass(comp), 7700.0, comp)
    c = np.linspace(-1.0, 1.0, 20_001)[None, :]
    mat = material(c.shape[1], accommodation=0.9, wall_temperature=350.0)
    for model in gs.MODELS.values():
        table = Pressures(model, fs, mat)
        assert table._table is not None
        got = table(c, slice(None))
        m = fs.species_molar_mass
        s = fs.speed / np.sqrt(2 * R / m * fs.temperature)
        direct = [sum(w * model.pressures(c, s_j, m_j, fs.temperature, mat)[k] for w, s_j, m_j in zip(fs.mass_fractions, s, m))
                  for k in (0, 1)]
        for g, e in zip(got, direct):
            np.testing.assert_allclose(g, e, rtol=0, atol=1e-11 * np.abs(e).max())


# --- accommodation --------------------------------------------------------------------------

def test_goodman_hand_value():
    # mu = 16/65 = 0.246154; alpha = 3.6 x 0.246154 / 1.246154^2 = 0.570645.
    assert float(goodman(16.0, 65.0, 3.6)) == pytest.approx(0.570645, abs=1e-6)
    # ADBSat's K_s = 2.4 on the same gas: 2/3 of it.
    assert float(goodman(16.0, 65.0, 2.4)) == pytest.approx(0.380430, abs=1e-6)


def test_langmuir_hand_value():
    # n_O = 1e15 /m^3 at 1000 K: P_O = n k T = 1.380635e-5 Pa = 1.035562e-7 Torr; K P = 0.149121,
    # theta = K P / (1 + K P) = 0.129770; alpha = theta + (1 - theta) 0.570645 = 0.626362.
    alpha = langmuir(1e15, 1000.0, goodman(16.0, 65.0, 3.6), 1.44e6)
    assert float(alpha) == pytest.approx(0.626362, abs=2e-6)
    assert float(langmuir(0.0, 1000.0, 0.4, 1.44e6)) == 0.4  # clean surface without oxygen


def test_accommodation_reaches_the_models():
    # Pure O, n_O = rho / m_O; DRIA with Langmuir equals DRIA with that alpha as a fixed value.
    comp = (("O", 1.0),)
    rho = 1e15 * 15.9994 / (1000.0 * AVOGADRO)
    fs = aero.FreeStream(rho, T_I, 15.9994, 7600.0, comp, Accommodation("langmuir"))
    assert fs.oxygen_density == pytest.approx(1e15, rel=1e-12)
    alpha = float(langmuir(1e15, T_I, goodman(15.9994, 65.0, 3.6), 1.44e6))
    c = np.linspace(-1, 1, 11)[None, :]
    mat = material(c.shape[1], accommodation=0.1)
    got = Pressures(gs.DRIA(), fs, mat)(c, slice(None))
    fixed = Pressures(gs.DRIA(), aero.FreeStream(rho, T_I, 15.9994, 7600.0, comp), material(c.shape[1], accommodation=alpha))(c, slice(None))
    np.testing.assert_allclose(got, fixed, rtol=1e-14)
    # CLL takes alpha_n = 2 alpha - sigma_t (2 - sigma_t); Maxwell the diffuse fraction alpha.
    m = gs.CLL().accommodate(material(1, sigma_t=0.9), np.array([0.8]))
    assert float(m.alpha_n[0]) == pytest.approx(2 * 0.8 - 0.9 * 1.1, abs=1e-15)
    assert float(gs.Maxwell().accommodate(material(1), np.array([0.8])).gas_specular[0]) == pytest.approx(0.2, abs=1e-15)
