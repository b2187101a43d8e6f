"""TPMC aerodynamics (`models.aero_method = "tpmc"`): closed forms within standard errors, kernels, seeds, the CLI."""

from __future__ import annotations

import inspect
import json

import numpy as np
import pytest
import trimesh
from scipy.special import erf

from disturb import tables
from disturb.analysis import Cases, evaluate
from disturb.cli import main
from disturb.config import load_config
from disturb.environment import from_config
from disturb.models import aero, draws, gas_surface, tpmc
from disturb.constants import UNIVERSAL_GAS_CONSTANT
from disturb.models.aero import FreeStream
from disturb.raytrace import TraceSettings
from disturb.spacecraft import build_spacecraft

from .conftest import CONFIGS
from .test_closest_hits import embreex_closest
from .scenes import dihedral, plate, quad, scene
from .test_gas_surface import maxwellian_moments

MOLAR_MASS, TEMPERATURE = 16.0, 1000.0
CM = np.sqrt(2.0 * UNIVERSAL_GAS_CONSTANT * TEMPERATURE / MOLAR_MASS)
X = np.array([[1.0, 0.0, 0.0]])


def stream(s: float, temperature: float = TEMPERATURE) -> FreeStream:
    return FreeStream(1e-12, temperature, MOLAR_MASS, s * np.sqrt(2.0 * UNIVERSAL_GAS_CONSTANT * temperature / MOLAR_MASS))


def run(sc, material, flow, st, **settings):
    """One attitude: (force, standard errors) of `tpmc.evaluate`."""
    out = tpmc.evaluate(sc.tracer, material, flow, st, TraceSettings(aero_method="tpmc", **settings), np.zeros(3))
    return out.runs[0].force, {k.removesuffix("_aero"): v[0] for k, v in out.standard_error.items()}


def sphere_cd(s: float, sn: float = 1.0, st: float = 1.0, t: float = 1.0) -> float:
    """(3.201)."""
    return ((2 - sn + st) / (2 * s**3) * ((4 * s**4 + 4 * s**2 - 1) * erf(s) / (2 * s) + (2 * s**2 + 1) * np.exp(-s**2) / np.sqrt(np.pi))
            + (2 / 3) * (sn / s) * np.sqrt(np.pi) * t)


@pytest.fixture(scope="module")
def sphere():
    return scene(trimesh.creation.icosphere(subdivisions=4, radius=1.0).triangles)


@pytest.mark.parametrize("kernel", ["maxwell", "cll"])
@pytest.mark.parametrize("s", [2.0, 8.0])
def test_sphere_with_diffuse_reemission_is_3_201(sphere, s, kernel):
    """Full accommodation at T_w = T_i (Maxwell diffuse, or CLL with alpha_n = sigma_t = 1): C_D of (3.201) within 3 SE."""
    material = sphere.material(sigma_n=1.0, sigma_t=1.0, alpha_n=1.0, wall_temperature=TEMPERATURE)
    st = stream(s)
    force, se = run(sphere, material, X, st, molecules=200_000, kernel=kernel)
    qa = st.dynamic_pressure * np.pi
    cd, cd_se = -force[0] / qa, se["drag"] / qa
    assert 0.001 < cd_se / cd < 0.005
    assert abs(cd - sphere_cd(s)) < 3 * cd_se
    # A convex body: no molecule comes back, so TPMC is the panel method on the same facets.
    lit = sphere.tracer.visibility.lit(X)
    panel = aero.surface_loads(sphere.areas, sphere.centroids, material, lit, X, st, gas_surface.SchaafChambre())
    assert abs(cd - (-panel.elements(sphere.normals, sphere.centroids).force.sum(axis=(0, 1))[0] / qa)) < 3 * cd_se


def test_a_closed_sphere_meets_molecules_outside_only_and_is_its_facets_panel_value(sphere):
    """Marked closed, no molecule is drawn on the rear of a face (inside): each meets the sphere once and leaves
    (2 segments, 1 interaction a molecule), the drag is the panel method's on the same facets within 3 SE, and the
    SE is over 3 times smaller than the open sphere's on as many molecules (half of those drawn inside, blocked)."""
    closed = scene(sphere.triangles, closed=True)
    material = closed.material(sigma_n=1.0, sigma_t=1.0, wall_temperature=TEMPERATURE)
    st = stream(8.0)
    out = tpmc.evaluate(closed.tracer, material, X, st, TraceSettings(aero_method="tpmc", molecules=100_000), np.zeros(3))
    r = out.runs[0]
    assert (r.segments, r.interactions) == (2 * r.molecules, r.molecules)
    lit = closed.tracer.visibility.lit(X)
    panel = aero.surface_loads(closed.areas, closed.centroids, material, lit, X, st, gas_surface.SchaafChambre())
    drag_se = out.standard_error["drag_aero"][0]
    assert abs(r.force[0] - panel.elements(closed.normals, closed.centroids).force.sum(axis=(0, 1))[0]) < 3 * drag_se
    assert drag_se < 1e-3 * abs(r.force[0])
    opened = run(sphere, material, X, st, molecules=100_000)[1]["drag"]
    assert opened > 3 * drag_se


@pytest.mark.parametrize("s", [2.0, 8.0])
def test_an_open_spheres_molecules_drawn_inside_are_all_blocked_and_those_outside_never(sphere, s):
    """Not marked closed, the sphere's rears are faces too, with half the flux: every molecule drawn on one (inside)
    has its backward line blocked by the sphere, every one drawn outside a free line (convex), so the open
    sphere's estimate is the closed one's plus molecules that exchange nothing (no float32 crack lets one through)."""
    material = sphere.material(wall_temperature=TEMPERATURE)
    st = stream(s)
    gas = tpmc._Gas.of(material, st, "maxwell")
    drawn = gas.inflow(sphere.tracer, st.speed * -X[0], st.density).sample(100_000, sphere.tracer, draws.generator_state(3))
    inside = drawn.side >= len(sphere.normals)
    assert abs(inside.mean() - 0.5) < 0.01
    blocked = sphere.tracer.hits(drawn.origins, drawn.directions) >= 0
    np.testing.assert_array_equal(blocked, inside)


@pytest.mark.parametrize("incidence_deg", [0.0, 30.0, 60.0, 85.0])
def test_flat_plate_is_schaaf_chambre(incidence_deg):
    """A two-sided plate, sigma = 1, s = 3: both force components equal (3.164)-(3.165) on its two faces within 3 SE."""
    sc = plate(np.radians(incidence_deg))
    material = sc.material(sigma_n=1.0, sigma_t=1.0, wall_temperature=300.0)
    st = stream(3.0)
    force, se = run(sc, material, X, st, molecules=150_000)
    u = -X[0]
    t = np.sqrt(300.0 / TEMPERATURE)
    expected = np.zeros(3)
    for n in sc.normals[[0, 2]]:  # front and back faces, 1 m^2 each
        p_n, p_u = gas_surface.schaaf_chambre(np.array([X[0] @ n]), 3.0, t, 1.0, 1.0)
        expected += st.dynamic_pressure * (p_n[0] * n + p_u[0] * u)
    assert np.all(np.abs(force - expected) < 3 * se["force"] + 1e-3 * np.abs(expected).max())
    assert se["force"][0] < 0.01 * abs(expected[0])


@pytest.mark.parametrize("kernel, settings", [("specular", {}), ("cll", {"sigma_t": 0.0, "alpha_n": 0.0})])
def test_specular_hyperthermal_dihedral_retro_reflects(kernel, settings):
    """s = 2000, specular walls (or CLL with no accommodation): a molecule turns back after two reflections, twice the
    panel method's load, F = 2 rho V^2 A_proj, but for those the thermal spread takes past an edge of the second
    mirror after the first. Mirrors of side L and height H along the edge, a thermal part of variance 1/(2 s^2) of
    V^2 per component: past the far side (the second mirror is met at rho tan(45 deg + delta) ~ rho (1 + 2 delta)
    from the edge) a fraction 1/(s sqrt(pi)); past the top and bottom (a drift of rms rho/s along the edge over the
    path, rho uniform) sqrt(2/pi) L / (2 s H). Those interact once and exchange half the momentum."""
    side, height, s = 1.0, 0.5, 2000.0
    sc = dihedral(side=side, height=height)
    material = sc.material(sigma_n=0.0, **({"sigma_t": 0.0} | settings))
    st = stream(s, temperature=1e-4)
    out = tpmc.evaluate(sc.tracer, material, X, st, TraceSettings(aero_method="tpmc", molecules=50_000, kernel=kernel),
                        np.zeros(3))
    force, drag_se, result = out.runs[0].force, out.standard_error["drag_aero"][0], out.runs[0]
    once = 1.0 / (s * np.sqrt(np.pi)) + np.sqrt(2.0 / np.pi) * side / (2.0 * s * height)  # 6.8e-4
    single = 2 * result.molecules - result.interactions  # every molecule meets a mirror: none is blocked
    assert abs(single - once * result.molecules) < 4 * np.sqrt(once * result.molecules)
    expected = 2.0 * st.density * st.speed**2 * 2.0 * side * height * np.cos(np.pi / 4) * (1.0 - once / 2)
    assert drag_se < 1e-4 * expected  # so that the deficit (3.4e-4) is seen
    assert abs(-force[0] - expected) < 3 * drag_se
    lit = sc.tracer.visibility.lit(X)
    panel = aero.surface_loads(sc.areas, sc.centroids, material, lit, X, st, gas_surface.SchaafChambre())
    assert -force[0] / -panel.elements(sc.normals, sc.centroids).force.sum(axis=(0, 1))[0] == pytest.approx(2.0, rel=3e-3)


def test_standard_error_shrinks_as_one_over_sqrt_n_and_seeds_repeat(sphere):
    material = sphere.material(wall_temperature=TEMPERATURE)
    st = stream(8.0)
    few = run(sphere, material, X, st, molecules=50_000)
    many = run(sphere, material, X, st, molecules=200_000)
    assert few[1]["drag"] / many[1]["drag"] == pytest.approx(2.0, rel=0.1)
    again = run(sphere, material, X, st, molecules=50_000)
    other = run(sphere, material, X, st, molecules=50_000, seed=1)
    assert np.array_equal(few[0], again[0])
    assert not np.array_equal(few[0], other[0])
    assert abs(few[0][0] - other[0][0]) < 5 * few[1]["drag"]


def test_one_molecule_has_an_unknown_standard_error_not_zero(sphere):
    """The spread of one molecule's impulse is not known: its standard errors are NaN (they were 0, an exact-looking
    result); two molecules give a finite, positive one."""
    material = sphere.material(wall_temperature=TEMPERATURE)
    _, one = run(sphere, material, X, stream(8.0), molecules=1)
    _, two = run(sphere, material, X, stream(8.0), molecules=2)
    assert np.isnan(one["drag"]) and np.all(np.isnan(one["force"]))
    assert 0.0 < two["drag"] < np.inf


def test_standard_error_target_is_met(sphere):
    material = sphere.material(wall_temperature=TEMPERATURE)
    force, se = run(sphere, material, X, stream(8.0), standard_error=0.004)
    assert se["drag"] <= 0.004 * abs(force[0])
    assert se["molecules"] < 10 * tpmc.ROUND


def test_standard_errors_are_the_linearised_spreads_of_torque_drag_and_lift():
    """`molecules.standard_errors` of a random covariance of (F, M about the origin): the torque about r,
    `M - r x F`, has the spread of that linear map (its matrix written out here), the drag that of `F . u`, and the
    lift `|F x u|` that of its gradient by central differences (to 1e-7); the force's are the diagonal's roots."""
    from disturb.models import molecules

    rng = np.random.default_rng(11)
    a = rng.normal(size=(6, 6))
    covariance, force, r = a @ a.T, rng.normal(size=3), rng.normal(size=3)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    se = molecules.standard_errors(covariance, force, u, r)
    cross = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])  # cross @ F = r x F
    rows = np.vstack([np.c_[np.eye(3), np.zeros((3, 3))], np.c_[-cross, np.eye(3)], np.r_[u, np.zeros(3)]])
    np.testing.assert_allclose(se[:7], np.sqrt(np.diag(rows @ covariance @ rows.T)), rtol=1e-12)
    lift = lambda f: np.linalg.norm(np.cross(f, u))
    h = 1e-6
    gradient = np.array([(lift(force + h * e) - lift(force - h * e)) / (2 * h) for e in np.eye(3)])
    assert se[7] == pytest.approx(np.sqrt(gradient @ covariance[:3, :3] @ gradient), rel=1e-7)


def test_an_attitudes_closing_is_the_mean_and_covariance_of_its_molecules():
    """`molecules.closing` of the moments of 1,000 random molecules' sums: the loads are `mdot` times their mean, the
    covariance `mdot^2` times their sample covariance over the count (numpy's, to 1e-12), the per-element sums
    scaled by `mdot / N`; one molecule has an unknown (NaN) covariance. The moments of a stream's columns (from 300
    on) are those of the columns alone."""
    from disturb.models import molecules

    rng = np.random.default_rng(12)
    sums = rng.normal(size=(6, 1300)) + np.arange(6)[:, None]
    first, second = np.empty(6), np.empty((6, 6))
    molecules.moments(sums, 300, 1000, first, second)
    sums = sums[:, 300:]
    force, moment = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    scaled = force * (2.5 / 1000), moment * (2.5 / 1000)
    loads, covariance = molecules.closing(first, second, 1000, 2.5, force, moment)
    np.testing.assert_allclose(loads, 2.5 * sums.mean(axis=1), rtol=1e-12)
    np.testing.assert_allclose(covariance, 2.5**2 * np.cov(sums) / 1000, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(force, scaled[0], rtol=1e-15)
    np.testing.assert_allclose(moment, scaled[1], rtol=1e-15)
    assert np.all(np.isnan(molecules.closing(first, second, 1, 2.5, force, moment)[1]))


def test_cll_sampling_moments():
    """Lord's sampling: mean outgoing normal energy alpha_n + (1 - alpha_n) u_n^2, mean tangential velocity sqrt(1 - alpha_t) u_t (units of beta)."""
    r = 400_000
    n = np.tile([0.0, 0.0, 1.0], (r, 1))
    v = np.tile([1.5, 0.0, -2.0], (r, 1))
    alpha_n, sigma_t = np.full(r, 0.4), np.full(r, 0.3)
    out = tpmc.scatter("cll", v, n, np.ones(r), np.column_stack([alpha_n, sigma_t]), draws.generator_state(3))
    assert np.all(out[:, 2] > 0)
    assert np.mean(out[:, 2] ** 2) == pytest.approx(0.4 + 0.6 * 4.0, rel=5e-3)
    alpha_t = 0.3 * 1.7
    assert np.mean(out[:, 0]) == pytest.approx(np.sqrt(1 - alpha_t) * 1.5, rel=5e-3)
    assert abs(np.mean(out[:, 1])) < 5e-3


def flux_moments(a: float) -> tuple[float, float]:
    """Closed forms of the molecules crossing a face, drift `a` towards it in thermal speeds: `Gamma(a)` (the number
    flux per unit density and thermal speed) and the mean speed towards the face in thermal speeds,
    `E[x] = [a e^-a^2 / 2 + (a^2 + 1/2) (sqrt(pi)/2) (1 + erf a)] / (sqrt(pi) Gamma(a))` (density `x e^-(x - a)^2`)."""
    gamma = np.exp(-a * a) / (2 * np.sqrt(np.pi)) + a * (1 + erf(a)) / 2
    mean = (a * np.exp(-a * a) / 2 + (a * a + 0.5) * np.sqrt(np.pi) / 2 * (1 + erf(a))) / (np.sqrt(np.pi) * gamma)
    return gamma, mean


@pytest.mark.parametrize("s, incidence_deg", [(0.0, 0.0), (0.7, 30.0), (3.0, 60.0), (8.0, 10.0)])
def test_molecules_meet_a_plate_with_its_flux_and_velocities(s, incidence_deg):
    """A two-sided 1 m^2 plate, the stream at `incidence` from its front normal: the mass flow onto it is
    `rho c_m (Gamma(a) + Gamma(-a))`, `a = s cos(incidence)`, to 1e-12; the molecules meet the front with the chance
    `Gamma(a) / (Gamma(a) + Gamma(-a))`, move towards each face at the flux-weighted mean speed `E[x] c_m`, along
    it at the drift's tangential part, and land uniformly (mean point the centre), each within 4 standard errors."""
    sc = plate(0.0)  # front normal +x
    inc = np.radians(incidence_deg)
    drift = -s * CM * np.array([np.cos(inc), np.sin(inc), 0.0])  # towards the front face
    rho = 1e-12
    inflow = tpmc.Inflow.of(tpmc.face_groups(sc.tracer), drift, np.array([CM]), np.array([rho]))
    a = s * np.cos(inc)
    (front_flux, front_speed), (back_flux, back_speed) = flux_moments(a), flux_moments(-a)
    assert inflow.mass_flow == pytest.approx(rho * CM * (front_flux + back_flux), rel=1e-12)
    n = 200_000
    drawn = inflow.sample(n, sc.tracer, draws.generator_state(5))
    normal = sc.tracer.sides[0][drawn.side, :3]
    front = normal[:, 0] > 0
    share = front_flux / (front_flux + back_flux)
    assert abs(front.mean() - share) <= 4 * np.sqrt(share * (1 - share) / n) + 1.0 / n
    for on, speed in ((front, front_speed), (~front, back_speed)):
        if on.sum() < 1000:
            continue
        towards = -np.einsum("ij,ij->i", drawn.vel[on], normal[on]) / CM
        assert abs(towards.mean() - speed) < 4 * towards.std() / np.sqrt(on.sum())
        tangential = drawn.vel[on, 1] / CM
        assert abs(tangential.mean() - drift[1] / CM) < 4 * tangential.std() / np.sqrt(on.sum())
        assert tangential.var() == pytest.approx(0.5, rel=0.03)
        centre = drawn.pos[on, 1:] + sc.tracer.origin[1:]
        assert np.all(np.abs(centre.mean(axis=0)) < 4 * centre.std(axis=0) / np.sqrt(on.sum()))
    # The backward rays leave each face towards where the molecule came from.
    assert np.all(np.einsum("ij,ij->i", drawn.directions.astype(float), normal) > 0)


@pytest.mark.parametrize("a", [-1.5, -0.3, 0.0, 0.4, 1.5, 6.9])
def test_speeds_towards_a_face_have_the_inflow_distribution(a):
    """The speeds towards a face, in thermal speeds, follow the whole inflow density `x e^-(x - a)^2` (x > 0), not only
    its mean: Kolmogorov-Smirnov against the closed-form distribution `F(x) = [(e^-a^2 - e^-(x-a)^2) / 2 +
    a sqrt(pi)/2 (erf(x - a) + erf a)] / sqrt(pi) Gamma(a)`, p > 1e-3, 100,000 molecules on the plate's front face
    (`a` its drift towards it; the back's, `-a`, as many more)."""
    from scipy.stats import kstest

    sc = plate(0.0)  # front normal +x
    drift = -a * CM * np.array([1.0, 0.0, 0.0])
    inflow = tpmc.Inflow.of(tpmc.face_groups(sc.tracer), drift, np.array([CM]), np.array([1e-12]))
    gamma = flux_moments(a)[0]
    share = gamma / (gamma + flux_moments(-a)[0])
    drawn = inflow.sample(int(100_000 / share), sc.tracer, draws.generator_state(21))
    normal = sc.tracer.sides[0][drawn.side, :3]
    front = normal[:, 0] > 0
    x = -np.einsum("ij,ij->i", drawn.vel[front], normal[front]) / CM
    cdf = lambda x: ((np.exp(-a * a) - np.exp(-(x - a) ** 2)) / 2 + a * np.sqrt(np.pi) / 2 * (erf(x - a) + erf(a))) \
        / (np.sqrt(np.pi) * gamma)
    assert x.min() > 0 and kstest(x, cdf).pvalue > 1e-3


@pytest.mark.parametrize("a", [-20.0, -8.0, -3.0, 0.0, 2.5])
def test_a_faces_inflow_is_the_plate_flux_also_deep_in_the_lee(a):
    """The faces' inward flux `A c Gamma(a)` the molecules are drawn by (`molecules.side_tables`) against the
    drifting Maxwellian's flux by quadrature, to 1e-10: `Gamma` takes `1 + erf a` as `erfc(-a)`, which keeps its
    digits on lee faces (a < -6, where `1 + erf a` rounds to 0)."""
    from disturb.models import molecules

    out, species = np.empty((1, 1, 4)), np.empty((1, 2))
    flow = molecules.side_tables(np.array([[0.0, 0.0, 1.0]]), np.array([2.0]), np.array([0.0, 0.0, -3.0 * a]),
                                 np.array([3.0]), np.array([1.0]), out, species)  # unit density: the volume flow
    assert out[0, 0, 2] == pytest.approx(a, rel=1e-15)
    np.testing.assert_allclose(flow, 2.0 * 3.0 * maxwellian_moments(a)[0], rtol=1e-10, atol=0.0)
    # The same flux as the panel method's (Schaaf-Chambre's shear at s = 1, sigma_t = 1 is 2 Gamma), compiled apart.
    panel = gas_surface.schaaf_chambre(np.array([a]), 1.0, 1.0, 1.0, 1.0)[1][0] / 2.0
    np.testing.assert_allclose(flow, 2.0 * 3.0 * panel, rtol=1e-13, atol=0.0)


@pytest.mark.parametrize("geometry", ["cubesat", "sphere"])
def test_faces_are_drawn_by_their_flux_through_their_normals_groups(geometry, cubesat, sphere):
    """Each face is drawn with probability `A Gamma(a) / sum` when drawn as a group of one normal by the group's flux
    and a face of it by area (`FaceGroups`): a chi-square over the faces (those expected 20 times or more, the rest
    pooled) of 300,000 draws, p > 1e-4; the groups' faces share their normal to 1e-12: 6 groups on the CubeSat's
    3,136 faces; on the open sphere's 10,240 (fronts and rears), 5,120 of 2, since an icosphere is centrally
    symmetric: each face's rear has the normal of the opposite face's front."""
    from scipy.stats import chi2

    sc = cubesat[1] if geometry == "cubesat" else sphere
    groups = tpmc.face_groups(sc.tracer)
    table, areas = sc.tracer.sides
    face = groups.members[:, 2].astype(int)
    group = np.repeat(np.arange(len(groups.areas)), np.diff(groups.start))
    assert (len(groups.areas), len(areas)) == ((6, 3136) if geometry == "cubesat" else (5120, 10240))
    assert np.abs(table[face, :3] - groups.normals[group]).max() < 1e-12
    np.testing.assert_allclose(groups.areas, np.bincount(group, areas[face]), rtol=1e-12)
    drift = np.array([5000.0, 2000.0, -1000.0])
    inflow = tpmc.Inflow.of(groups, drift, np.array([CM]), np.array([1e-12]))
    a = -(table[:, :3] @ drift) / CM
    flux = areas * (np.exp(-a * a) / (2 * np.sqrt(np.pi)) + 0.5 * a * (1 + erf(a)))
    expected = 300_000 * flux / flux.sum()
    counts = np.bincount(inflow.sample(300_000, sc.tracer, draws.generator_state(11)).side, minlength=len(areas))
    big = expected >= 20
    observed, wanted = np.r_[counts[big], counts[~big].sum()], np.r_[expected[big], expected[~big].sum()]
    statistic = np.sum((observed - wanted) ** 2 / wanted)
    assert chi2.sf(statistic, len(observed) - 1) > 1e-4


def test_a_plate_in_the_shadow_of_a_larger_one_gets_nothing():
    """Two parallel plates along the flow, hyperthermal (s = 30), the front one larger: no line reaches the rear plate's
    front face (the molecules drawn there are blocked), so it takes no load within 1e-3 of the total, and the total
    is the front plate's Schaaf-Chambre drag at normal incidence within 3 standard errors."""
    big = quad([0.0, -1.0, -1.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0], [1.0, 0.0, 0.0])
    small = quad([-1.0, -0.5, -0.5], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    sc = scene(np.array(big + small), two_sided=True)
    material = sc.material(sigma_n=1.0, sigma_t=1.0, wall_temperature=TEMPERATURE)
    st = stream(30.0)
    out = tpmc.evaluate(sc.tracer, material, X, st, TraceSettings(aero_method="tpmc", molecules=40_000), np.zeros(3))
    run, = out.runs
    behind = np.isin(np.arange(len(sc.normals)) % 4, [2, 3])  # the small plate's two faces
    assert np.abs(run.elements.force[behind]).max() < 1e-3 * np.abs(run.force).max()
    u, t = -X[0], 1.0
    expected = np.zeros(3)
    for n in sc.normals[[0, 4]]:  # the large plate's front and back, 4 m^2 each
        p_n, p_u = gas_surface.schaaf_chambre(np.array([X[0] @ n]), 30.0, t, 1.0, 1.0)
        expected += 4.0 * st.dynamic_pressure * (p_n[0] * n + p_u[0] * u)
    se = np.sqrt(np.diag(run.covariance)[:3])
    assert np.all(np.abs(run.force - expected) < 3 * se + 1e-9 * np.abs(expected).max())


@pytest.fixture(scope="module")
def cubesat():
    config = load_config(CONFIGS / "cubesat-3u.toml")
    return config, build_spacecraft(config)


def test_cubesat_differs_from_the_panel_method_where_parts_see_each_other(cubesat):
    """Flow along +x: the edge-on panel in the bus's wake gets less thermal flux than the panel method gives it,
    and the panel ahead of the ram face is pushed down by molecules the ram face re-emits; less drag overall.
    The element loads sum to the totals."""
    config, sc = cubesat
    env = from_config(config)
    cases = Cases(X, X, np.array([[0.0, 0.0, 1.0]]))
    panel = evaluate(sc, env, cases, ["aero"])
    traced = evaluate(sc, env, cases, ["aero"], keep_elements=True, tracing=TraceSettings(aero_method="tpmc", molecules=200_000))
    se = traced.standard_error
    d_cd = traced.coefficients["CD"][0] - panel.coefficients["CD"][0]
    assert d_cd < -3 * se["CD"][0]
    groups = traced.by_model["aero"].groups
    px, mx = groups.index("panel_px"), groups.index("panel_mx")
    assert traced.by_model["aero"].panel_force[0, px, 2] < -10 * abs(panel.by_model["aero"].panel_force[0, px, 2])
    assert traced.by_model["aero"].panel_force[0, mx, 0] > 0.8 * panel.by_model["aero"].panel_force[0, mx, 0]  # drag along -x: less
    assert np.allclose(traced.elements["aero"].force.sum(axis=1), traced.by_model["aero"].force, rtol=1e-12)


def test_run_json_and_sweep_table_carry_standard_errors(tmp_path, capsys):
    config = CONFIGS / "cubesat-3u.toml"
    flags = ["--set", "models.aero_method=tpmc", "--set", "tpmc.molecules=20000", "--set", "models.srp=false"]
    outs = []
    for _ in range(2):
        assert main(["run", str(config), "--json", *flags]) == 0
        outs.append(json.loads(capsys.readouterr().out))
    assert outs[0]["force"] == outs[1]["force"]  # same seed, same numbers
    assert outs[0]["aero_method"] == "tpmc" and outs[0]["molecules"] == 20000
    assert "torque_aero N m" in outs[0]["units"]["standard_error"]
    assert set(outs[0]["standard_error"]) >= {"force_aero", "torque_aero", "CD", "CL", "Cmy"}
    assert 0 < outs[0]["standard_error"]["CD"] < 0.1 * outs[0]["coefficients"]["CD"]
    assert main(["run", str(config), *flags]) == 0
    assert "(TPMC, 20,000 test molecules, kernel schaaf-chambre; CD " in capsys.readouterr().out
    assert outs[0]["tpmc_kernel"] == "schaaf-chambre"  # "auto": the kernel of models.gas_surface
    table = tmp_path / "t.nc"
    assert main(["sweep", str(config), "--aoa", "0:10:10", "--out", str(table), "--quiet", *flags]) == 0
    capsys.readouterr()
    t = tables.open_table(table)
    assert t.attrs["aero_method"] == "tpmc"
    assert np.all(t.tpmc_molecules.values == 20000)
    assert t.CD_se.shape == t.CD.shape and np.all(t.CD_se.values > 0)
    assert t.force_aero_se.attrs["units"] == "N"
    assert t.force_aero.sel(aoa=0.0, aos=0.0).values == pytest.approx(outs[0]["by_model"]["aero"]["force"], rel=1e-12)
    assert t.drag_aero_se.sel(aoa=0.0, aos=0.0) == pytest.approx(outs[0]["standard_error"]["drag_aero"], rel=1e-12)
    # The table's coefficients use its one reference area; their standard errors with it.
    assert np.allclose(t.CD_se * t.dynamic_pressure * t.reference_area, t.drag_aero_se, rtol=1e-12)


def test_dask_sweep_gives_the_local_table_with_attitudes_spread_over_workers(tmp_path, capsys, monkeypatch):
    """`disturb sweep --dask local` gives the local sweep's table bit for bit; TPMC tables go in chunks of
    `sweep.TPMC_CHUNK` attitudes, so a two-worker cluster runs them on both workers."""
    distributed = pytest.importorskip("distributed")
    from disturb import attitude, sweep

    config = CONFIGS / "cubesat-3u.toml"
    flags = ["--aoa", "0:30:60", "--aos", "0:45:45", "--quiet", "--set", "models.aero_method=tpmc",
             "--set", "tpmc.molecules=20000", "--set", "models.srp=false"]
    paths = [tmp_path / "local.nc", tmp_path / "dask.nc"]
    assert main(["sweep", str(config), "--out", str(paths[0]), *flags]) == 0
    assert main(["sweep", str(config), "--out", str(paths[1]), "--dask", "local", *flags]) == 0
    capsys.readouterr()
    local, remote = (tables.open_table(p) for p in paths)
    assert set(local.data_vars) == set(remote.data_vars) and "CD_se" in local.data_vars
    for name in local.data_vars:
        assert np.array_equal(local[name].values, remote[name].values, equal_nan=True), name

    # Each task notes its worker in a file: the task function reaches the workers as a (cloudpickled) copy.
    log = tmp_path / "workers"
    log.mkdir()
    run = sweep.run_chunk

    def noted(*args):
        (log / f"{args[3][0] @ [1.0, 2.0, 3.0]:.12f}").write_text(distributed.get_worker().address)
        return run(*args)

    monkeypatch.setattr(sweep, "run_chunk", noted)
    cfg = load_config(config, ["models.aero_method=tpmc", "tpmc.molecules=2000", "models.srp=false"])
    grid = attitude.angle_grid(np.arange(0.0, 90.0, 10.0), [0.0, 20.0])
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        sweep.build_table(cfg, grid, client=client)
    workers = [p.read_text() for p in log.iterdir()]
    assert len(workers) == -(-18 // sweep.TPMC_CHUNK) and len(set(workers)) == 2


def _plane_distances(tracer, origins: np.ndarray, directions: np.ndarray, hit: np.ndarray) -> np.ndarray:
    """Distances along the rays to the plane of each hit triangle, from its row of `hit_table` (what TPMC reads)."""
    rows = tracer.hit_table[hit]
    return (rows[:, 3] - np.einsum("ij,ij->i", rows[:, :3], origins)) / np.einsum("ij,ij->i", rows[:, :3], directions)


@pytest.mark.parametrize("angles", [None, [35.0]])
def test_hits_and_plane_distances_are_embrees_closest_hits(angles):
    """`Tracer.hits` names Embree's closest blocker and its `hit_table` row gives its distance, on the CubeSat and on the
    box-wing with its array turned (several scenes): Embree's float32 distances within 2e-6 of the span."""
    from disturb import articulation

    config = load_config(CONFIGS / ("cubesat-3u.toml" if angles is None else "box-wing.toml"),
                         [] if angles is None else ['groups.array.hinge = {axis = [0, 1, 0], point = [0, 0, 0]}'])
    sc = build_spacecraft(config)
    if angles is not None:
        sc = articulation.posed(sc, angles)
    tracer = sc.tracer
    rng = np.random.default_rng(5)
    span = np.linalg.norm(tracer.hi - tracer.lo)
    origins = (tracer.lo + rng.random((20_000, 3)) * (tracer.hi - tracer.lo)) * 1.5
    directions = rng.normal(size=(20_000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    o32, d32 = origins.astype(np.float32), directions.astype(np.float32)
    hit = tracer.hits(o32, d32)
    blocker, distance = embreex_closest(tracer.visibility, o32, d32)
    found = hit >= 0
    assert 1000 < found.sum() < len(found)
    assert np.array_equal(np.where(found, tracer.blocker_of_hit[np.maximum(hit, 0)], -1), blocker)
    exposed = found & (tracer.front[np.where(found, blocker, 0)] >= 0)
    t = _plane_distances(tracer, o32[exposed].astype(float), d32[exposed].astype(float), hit[exposed])
    assert np.max(np.abs(t - distance[exposed])) < 2e-6 * span
    # The table's elements are the blocker's: a hit from the front takes its front element, else its rear one.
    rows = tracer.hit_table[hit[exposed]]
    assert np.array_equal(rows[:, 4], tracer.front[blocker[exposed]])
    assert np.array_equal(rows[:, 5], tracer.rear[blocker[exposed]])
    assert np.array_equal(rows[:, :3], tracer.normals[blocker[exposed]])


@pytest.mark.parametrize("most", [1, 2, 200])
def test_records_have_room_for_every_interaction(monkeypatch, most):
    """A batch's interaction records have room for `MAX_INTERACTIONS` a molecule and are never grown (`molecules.trace`
    writes without bounds checks): the specular dihedral lit along its bisector, where every molecule meets both
    walls, with at most 1, 2 or 200 interactions a molecule. With 2 or more nearly every molecule makes 2 (a few near
    the edges miss the second wall; at 2 the records are nearly full) and the force is the retro-reflection's; with 1
    each stops after its first. Either way the per-element loads (the records) and the molecules' own sums are two
    accumulations of the same deposits."""
    monkeypatch.setattr(tpmc, "MAX_INTERACTIONS", most)
    sc = dihedral(side=1.0, height=0.5)
    hyper = stream(2000.0, temperature=1e-4)
    out = tpmc.evaluate(sc.tracer, sc.material(sigma_n=0.0, sigma_t=0.0), X, hyper,
                        TraceSettings(aero_method="tpmc", molecules=20_000, kernel="specular"), np.zeros(3)).runs[0]
    assert 0.999 * min(most, 2) * out.molecules < out.interactions <= min(most, 2) * out.molecules
    if most >= 2:
        assert -out.force[0] == pytest.approx(2.0 * hyper.density * hyper.speed**2 * np.sqrt(2.0) * 0.5, rel=3e-3)
    if most > 2:  # each molecule then leaves: a backward ray, then one ray after each interaction
        assert out.segments == out.interactions + out.molecules
    assert np.allclose(out.elements.force.sum(axis=0), out.force, rtol=0, atol=1e-12 * np.abs(out.force).max())
    assert np.allclose(out.elements.moment.sum(axis=0), out.moment, rtol=0, atol=1e-12 * np.abs(out.moment).max())


def test_attitudes_run_on_their_own_threads_equal_each_alone(cubesat):
    """Several attitudes in one call run whole on each thread (`ATTITUDES_PER_THREAD`), one attitude's batches run on
    every thread, or on one: the numbers are the same bit for bit (they depend on the seed, the flow and the molecules
    only)."""
    _, sc = cubesat
    assert sc.tracer.visibility.threads > 1
    env = from_config(load_config(CONFIGS / "cubesat-3u.toml"))
    d = np.array([[1.0, 0.0, 0.0], [0.8, 0.6, 0.0], [0.6, 0.0, 0.8], [0.0, 1.0, 0.0], [0.3, -0.4, 0.866]])
    flows = d / np.linalg.norm(d, axis=1)[:, None]
    settings = TraceSettings(aero_method="tpmc", standard_error=0.02)
    assert len(flows) >= tpmc.ATTITUDES_PER_THREAD * sc.tracer.visibility.threads
    together = tpmc.evaluate(sc.tracer, sc.material, flows, env.stream, settings, sc.center_of_mass)
    for flow, run in zip(flows, together.runs):
        (alone,) = tpmc.evaluate(sc.tracer, sc.material, flow[None], env.stream, settings, sc.center_of_mass).runs
        assert run.molecules == alone.molecules and run.segments == alone.segments
        assert np.array_equal(run.force, alone.force) and np.array_equal(run.covariance, alone.covariance)
        assert np.array_equal(run.elements.force, alone.elements.force)
    # And on one thread (the batches in turn on the calling thread).
    single = build_spacecraft(load_config(CONFIGS / "cubesat-3u.toml", ["visibility.threads=1"]))
    (one,) = tpmc.evaluate(single.tracer, single.material, flows[-1:], env.stream, settings, single.center_of_mass).runs
    assert np.array_equal(one.force, together.runs[-1].force) and np.array_equal(one.elements.moment, together.runs[-1].elements.moment)


def test_the_molecules_flow_directions_are_the_keyed_units_to_the_bit(sphere):
    """`molecules.stream_directions` (compiled, what `evaluate` runs on and seeds by) against
    `raytrace.keyed(-vectors.unit(...))`: the same bits on random, tiny, huge and axis directions, the zeros' signs
    included; a zero, infinite or NaN row is refused there and named by `evaluate`."""
    from disturb.models import molecules
    from disturb.errors import DisturbError
    from disturb.raytrace import keyed
    from disturb.vectors import unit

    rng = np.random.default_rng(4)
    flows = np.r_[rng.normal(size=(5000, 3)), rng.normal(size=(50, 3)) * 1e-150, rng.normal(size=(50, 3)) * 1e150,
                  np.eye(3), -np.eye(3), [[0.6, 0.0, -0.8]]]
    out = np.empty_like(flows)
    assert molecules.stream_directions(flows, out)
    expected = keyed(-unit(flows, "flow"))
    assert np.array_equal(out, expected) and np.array_equal(np.signbit(out), np.signbit(expected))
    st = stream(4.0)
    for bad in ([0.0, 0.0, 0.0], [np.nan, 0.0, 1.0], [np.inf, 0.0, 0.0]):
        assert not molecules.stream_directions(np.array([bad]), np.empty((1, 3)))
        with pytest.raises(DisturbError, match=r"^flow direction must be finite, non-zero 3-vectors$"):
            run(sphere, sphere.material, np.array([[1.0, 0.0, 0.0], bad]), st, molecules=100)


def test_an_attitudes_numbers_do_not_depend_on_who_runs_its_streams(sphere, monkeypatch):
    """A round's streams are taken from a shared counter by as many threads as the tracer has (`molecules.run_round`),
    and added up in stream order: one attitude on 1, 2, 3 and 5 threads, on 3 whose helpers start late (so that
    this thread takes every stream), on 3 that add up the streams still running only after the threads end (no
    spinning), and on 3 whose other threads have room for one stream's records only, gives the same loads, covariance and per-element loads to the bit; each
    molecule count (two rounds and a part, a stream's part) the same counts of molecules."""
    import time as clock

    material = sphere.material(wall_temperature=TEMPERATURE)
    st = stream(4.0)

    def once(threads, molecules=2 * tpmc.ROUND + 3 * tpmc.STREAM + 17):
        monkeypatch.setattr(sphere.tracer.visibility, "threads", threads)
        out = tpmc.evaluate(sphere.tracer, material, X, st, TraceSettings(aero_method="tpmc", molecules=molecules),
                            np.zeros(3))
        run = out.runs[0]
        assert run.molecules == molecules
        return run.force, run.moment, run.covariance, out.elements.force, out.elements.moment

    alone = once(1)
    for threads in (2, 3, 5):
        assert all(np.array_equal(a, b) for a, b in zip(once(threads), alone)), threads

    class Late:
        """A pool whose threads start each task 20 ms late."""

        def __init__(self, pool):
            self.pool = pool

        def submit(self, f, *args):
            return self.pool.submit(lambda: (clock.sleep(0.02), f(*args))[1])

    pool = tpmc._pool
    monkeypatch.setattr(tpmc, "_pool", lambda n: Late(pool(n)))
    assert all(np.array_equal(a, b) for a, b in zip(once(3), alone))
    monkeypatch.setattr(tpmc, "_pool", pool)
    monkeypatch.setattr(tpmc, "SPINS", 0)  # no waiting: the streams still running are added after the threads end
    assert all(np.array_equal(a, b) for a, b in zip(once(3), alone))
    room = tpmc._room  # the other threads' rows hold one stream: each takes one at most, this thread the rest
    monkeypatch.setattr(tpmc, "_room", lambda parts: (room(parts)[0], tpmc.MAX_INTERACTIONS * tpmc.STREAM))
    assert all(np.array_equal(a, b) for a, b in zip(once(3), alone))
    small = once(1, 100)
    monkeypatch.setattr(tpmc, "_pool", pool)
    assert all(np.array_equal(a, b) for a, b in zip(once(2, 100), small))


def test_an_interrupted_round_leaves_nothing_running_into_the_next(sphere, monkeypatch):
    """An interrupt in the calling thread while the other threads still run its round (here before this thread even
    starts, so they run it all, and late): the next call's numbers are those of a call alone, to the bit (a thread
    left running would take streams of the next round with the interrupted round's inputs; without the wait this
    fails)."""
    import time as clock

    from disturb.models import molecules

    material = sphere.material(wall_temperature=TEMPERATURE)
    st = stream(4.0)
    monkeypatch.setattr(sphere.tracer.visibility, "threads", 3)
    call = lambda seed=0: tpmc.evaluate(sphere.tracer, material, X, st,
                                        TraceSettings(aero_method="tpmc", molecules=20_000, seed=seed), np.zeros(3)).runs[0]
    alone = call()
    real = molecules.run_round
    lead = list(inspect.signature(real.py_func).parameters).index("lead")

    def interrupted(*args):
        if args[lead]:  # the calling thread's call
            raise KeyboardInterrupt
        clock.sleep(0.002)  # the other threads start late: inside the next call's first round, were it not waited for
        return real(*args)

    monkeypatch.setattr(molecules, "run_round", interrupted)
    with pytest.raises(KeyboardInterrupt):
        call(seed=1)  # other molecules than the next call's
    monkeypatch.setattr(molecules, "run_round", real)
    again = call()
    for name in ("force", "moment", "covariance"):
        assert np.array_equal(getattr(again, name), getattr(alone, name))
    assert np.array_equal(again.elements.force, alone.elements.force)
