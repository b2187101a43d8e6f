"""Solar radiation pressure against the seed's closed forms (seed 001, ch. 4) and an exact shadow."""

import json
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from disturb.analysis import Cases, evaluate
from disturb.cli import main
from disturb.constants import SPEED_OF_LIGHT, STEFAN_BOLTZMANN
from disturb.environment import Environment
from disturb.geometry import Surface, refine
from disturb.materials import Material, MaterialArrays
from disturb.models.aero import FreeStream
from disturb.spacecraft import Spacecraft

FLUX = 1361.0
P_S = FLUX / SPEED_OF_LIGHT
SIGMA = STEFAN_BOLTZMANN
NADIR = np.array([[0.0, 0.0, 1.0]])


def craft(triangles, materials, group=None, names=("body",), samples=1, com=(0.0, 0.0, 0.0), reference_area=None):
    """A spacecraft straight from triangles: every element exposed, casting shadows."""
    triangles = np.asarray(triangles, dtype=float)
    group = np.zeros(len(triangles), int) if group is None else np.asarray(group)
    materials = materials if isinstance(materials, list) else [materials]
    return Spacecraft(
        Surface(triangles, group, list(names)), MaterialArrays.from_materials(materials, group),
        np.zeros(len(triangles), bool), triangles, np.asarray(com, float), 1.0,
        reference_area=reference_area, samples=samples,
    )


def environment(**kw) -> Environment:
    return Environment(400e3, FreeStream(1e-12, 1000.0, 16.0, 7600.0), FLUX, FLUX, **kw)


def srp(sc, sun, nadir=None, env=None):
    sun = np.atleast_2d(np.asarray(sun, float))
    sun = sun / np.linalg.norm(sun, axis=1, keepdims=True)
    nadir = np.broadcast_to(NADIR, sun.shape) if nadir is None else np.atleast_2d(nadir)
    return evaluate(sc, env or environment(), Cases(sun, sun, nadir), ["srp"])


def unit_vectors(n, seed=3):
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def sphere(subdivisions):
    m = trimesh.creation.icosphere(subdivisions, 1.0)
    return m.vertices[m.faces]


def square(normal, size=1.0, center=(0.0, 0.0, 0.0)):
    """Two triangles of a `size` x `size` square facing `normal`."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    c = [size / 2 * (sa * a + sb * b) + np.asarray(center) for sa, sb in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    return np.array([[c[0], c[1], c[2]], [c[0], c[2], c[3]]])


# --------------------------------------------------------------------------- sphere (4.37)

# Table 4.1 (specular, diffuse, black for nu = 0 and nu = 1) and a mixed surface.
SPHERE_CASES = [
    (1.0, 0.0, 0.0, "none"), (0.0, 1.0, 0.0, "none"), (0.0, 0.0, 1.0, "none"),
    (1.0, 0.0, 0.0, "insulated"), (0.0, 1.0, 0.0, "insulated"), (0.0, 0.0, 1.0, "insulated"),
    (0.25, 0.35, 0.4, "none"), (0.25, 0.35, 0.4, "insulated"),
]


def sphere_cr_error(subdivisions, specular, diffuse, absorbed, reemission, directions):
    sc = craft(sphere(subdivisions), Material(specular, diffuse, absorbed, reemission=reemission))
    result = srp(sc, directions)
    nu = 1.0 if reemission == "insulated" else 0.0
    exact = 1.0 + 4.0 / 9.0 * (diffuse + nu * absorbed)  # (4.37)
    return np.abs(result.coefficients["CR"] / exact - 1.0).max()


@pytest.mark.parametrize("specular,diffuse,absorbed,reemission", SPHERE_CASES)
def test_sphere_cr_matches_4_37_within_0_1_percent(specular, diffuse, absorbed, reemission):
    """C_R of an icosphere (5,120 elements) within 0.1 % of (4.37) over 20 Sun directions.

    The polyhedral area: A_r is the tool's default reference, the projected area of the
    polyhedron along the Sun (not pi R^2), so faceting enters only through the cos^2 and
    cos^3 moments of (4.34), not through the area deficit of the inscribed polyhedron.
    """
    assert sphere_cr_error(4, specular, diffuse, absorbed, reemission, unit_vectors(20)) < 1e-3


def test_sphere_cr_error_shrinks_under_refinement():
    """Mixed surface, nu = 1: the worst error over 20 directions falls at each icosphere level."""
    errors = [sphere_cr_error(k, 0.25, 0.35, 0.4, "insulated", unit_vectors(20)) for k in (1, 2, 3, 4)]
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 0.1 * errors[0]


def test_sphere_isothermal_row_of_table_4_1():
    """Isothermal body (4.31): the emission sums to zero on a sphere, C_R = 1 + (4/9) delta (4.41)."""
    for specular, diffuse, absorbed in ((0.0, 0.0, 1.0), (0.25, 0.35, 0.4)):
        sc = craft(sphere(4), Material(specular, diffuse, absorbed, reemission="isothermal"))
        cr = srp(sc, unit_vectors(10)).coefficients["CR"]
        np.testing.assert_allclose(cr, 1.0 + 4.0 / 9.0 * diffuse, rtol=1e-3)


def test_sphere_force_is_along_the_light_and_torque_free():
    """(4.42): f = C_R p_s A_r s; about the centre the torque vanishes (to 1e-3 of p_s A R)."""
    sc = craft(sphere(4), Material(0.25, 0.35, 0.4))
    d = unit_vectors(5)
    r = srp(sc, d)
    f = r.by_model["srp"].force
    expected = (r.coefficients["CR"] * P_S * r.projected_area["sun"])[:, None] * -d
    np.testing.assert_allclose(f, expected, atol=1e-3 * P_S * np.pi)
    assert np.abs(r.by_model["srp"].torque).max() < 1e-3 * P_S * np.pi


# --------------------------------------------------------------------------- flat plate


@pytest.mark.parametrize("material,factor", [
    (Material(0.0, 0.0, 1.0), 1.0),          # black: absorbs the momentum
    (Material(1.0, 0.0, 0.0), 2.0),          # mirror: reverses it
    (Material(0.0, 1.0, 0.0), 5.0 / 3.0),    # Lambertian: 1 + 2/3
])
def test_flat_plate_at_normal_incidence(material, factor):
    """|F| = 1, 2, 5/3 times p_s A along the light for black, specular, diffuse (to 1e-12)."""
    sc = craft(square([0, 0, 1], 2.0), material)
    r = srp(sc, [0, 0, 1])
    np.testing.assert_allclose(r.by_model["srp"].force[0], [0, 0, -factor * P_S * 4.0], rtol=1e-12, atol=1e-20)
    assert r.coefficients["CR"][0] == pytest.approx(factor, rel=1e-12)


def test_known_wall_temperature_emits_from_every_element():
    """(4.27): with the Sun behind a plate the force is -(2/3) eps sigma T^4 / c A n, at its centre."""
    mat = Material(0.1, 0.2, 0.7, emissivity=0.8, wall_temperature=350.0, reemission="temperature")
    sc = craft(square([0, 0, 1], 2.0, center=(1.0, 0.0, 0.0)), mat)
    r = srp(sc, [0.3, 0, -1])  # lights the back, which is not exposed
    emission = -(2.0 / 3.0) * 0.8 * SIGMA * 350.0**4 / SPEED_OF_LIGHT * 4.0
    np.testing.assert_allclose(r.by_model["srp"].force[0], [0, 0, emission], rtol=1e-12, atol=1e-22)
    # Force at (1, 0, 0): torque r x F = (0, -F_z, 0).
    np.testing.assert_allclose(r.by_model["srp"].torque[0], [0, -emission, 0], rtol=1e-12, atol=1e-22)


def test_isothermal_sheet_shares_absorbed_power_between_faces():
    """A sunlit two-faced sheet at one temperature (4.17): the faces emit in proportion to
    their emissivity, so the net emission is -(2/3) alpha p_s A (eps_f - eps_b)/(eps_f + eps_b) n."""
    front = square([0, 0, 1], 1.0)
    triangles = np.concatenate([front, front[:, ::-1]])
    mats = [Material(0.1, 0.2, 0.7, emissivity=0.9, reemission="isothermal"),
            Material(0.1, 0.2, 0.7, emissivity=0.3, reemission="isothermal")]
    sc = craft(triangles, mats, group=[0, 0, 1, 1], names=("front", "back"))
    sc.blockers = front
    r = srp(sc, [0, 0, 1])
    lit_part = -P_S * (1.0 - 0.1 + 2 * 0.1 + (2.0 / 3.0) * 0.2)  # (4.24)-(4.25) at eta = 0
    emission = -(2.0 / 3.0) * 0.7 * P_S * (0.9 - 0.3) / (0.9 + 0.3)
    assert r.by_model["srp"].force[0, 2] == pytest.approx(lit_part + emission, rel=1e-12)


# --------------------------------------------------------------------------- cylinder (4.53), (4.75)


def tube(radius, length, facets):
    """Side of a cylinder along z, centred on the origin, outward normals."""
    a = 2 * np.pi * np.arange(facets) / facets
    ring = np.stack([radius * np.cos(a), radius * np.sin(a), np.zeros(facets)], axis=1)
    lo, hi = ring - [0, 0, length / 2], ring + [0, 0, length / 2]
    lo1, hi1 = np.roll(lo, -1, axis=0), np.roll(hi, -1, axis=0)
    return np.concatenate([np.stack([lo, lo1, hi1], 1), np.stack([lo, hi1, hi], 1)])


@pytest.mark.parametrize("reemission", ["none", "insulated"])
@pytest.mark.parametrize("alpha_deg", [0.0, 35.0, 70.0])
def test_cylinder_side_cr_and_torque(alpha_deg, reemission):
    """C_R (4.53) with A_r = 2RL and torque (4.75) about the centre, 512 facets, to 1e-4."""
    R, L, e, delta, absorbed = 0.4, 1.5, 0.2, 0.5, 0.3
    nu = 1.0 if reemission == "insulated" else 0.0
    sc = craft(tube(R, L, 512), Material(e, delta, absorbed, reemission=reemission), reference_area=2 * R * L)
    a = np.radians(alpha_deg)
    r = srp(sc, [np.cos(a), 0.0, np.sin(a)])  # s = -(cos a i + sin a k), as in 4.4
    gamma, rho = e + delta, e / (e + delta)
    cr = (4 / 3) * gamma * rho * np.cos(a) ** 3 + np.pi / 6 * (gamma * (1 - rho) + nu * (1 - gamma)) * np.cos(a) ** 2 + (1 - gamma * rho) * np.cos(a)
    assert r.coefficients["CR"][0] == pytest.approx(cr, rel=1e-4)
    torque_y = P_S * R**2 * L * np.pi / 2 * (1 - e) * np.cos(a) * np.sin(a)  # (4.75)
    np.testing.assert_allclose(r.by_model["srp"].torque[0], [0.0, torque_y, 0.0], atol=1e-4 * P_S * R**2 * L)


# --------------------------------------------------------------------------- truncated cone (4.96)-(4.103)


def cone_side(rb, rt, length, facets):
    """Side of a truncated cone on +x: base radius rb at x = 0, top radius rt at x = length."""
    a = 2 * np.pi * np.arange(facets) / facets
    base = np.stack([np.zeros(facets), rb * np.sin(a), rb * np.cos(a)], axis=1)
    top = np.stack([np.full(facets, length), rt * np.sin(a), rt * np.cos(a)], axis=1)
    base1, top1 = np.roll(base, -1, axis=0), np.roll(top, -1, axis=0)
    tri = np.concatenate([np.stack([base, base1, top1], 1), np.stack([base, top1, top], 1)])
    centre_out = tri.mean(axis=1) * [0, 1, 1]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    flip = np.einsum("ij,ij->i", normal, centre_out) < 0
    tri[flip] = tri[flip][:, ::-1]
    return tri


def cone_closed_form(alpha, e, delta, rb, rt, length, exitance):
    """Seed (4.88), (4.96), (4.97), (4.103): force and y torque about the base centre, per p_s = 1.

    `exitance` = epsilon sigma T^4 / p_s (the emission term of 4.96; it gives no z force or torque).
    """
    d = np.hypot(length, rb - rt)
    cb, sb = length / d, (rb - rt) / d
    beta = np.arcsin(sb)
    h = 0.5 * d * (rb + rt)  # (4.92)
    q1 = length * (rb + 2 * rt) / (3 * (rb + rt))  # (4.80)
    q2 = 2 / 3 * (rb**2 + rb * rt + rt**2) / (rb + rt)  # (4.81)
    f0 = np.pi if alpha <= beta else (0.0 if alpha >= np.pi - beta else np.arccos(-np.tan(beta) / np.tan(alpha)))  # (4.88)
    ca, sa = np.cos(alpha), np.sin(alpha)
    fx = (-2 * h * f0 * sb * (2 * e * ca**2 * sb**2 + 2 / 3 * delta * ca * sb + (1 - e) * ca**2 + e * sa**2 * cb**2)
          - 2 * h * cb * sa * np.sin(f0) * (4 * e * ca * sb**2 + 2 / 3 * delta * sb + (1 - e) * ca)
          - h * e * sb * sa**2 * cb**2 * np.sin(2 * f0)
          - 4 * np.pi / 3 * exitance * h * sb)
    fz = (-2 * h * f0 * sa * (2 * e * ca * cb**2 * sb + 1 / 3 * delta * cb**2 + (1 - e) * ca * sb)
          - h * cb * np.sin(f0) * (4 * e * ca**2 * sb**2 + 3 * e * sa**2 * cb**2 + 4 / 3 * delta * ca * sb + (1 - e) * 2 * sa**2)
          - h * sa * cb**2 * np.sin(2 * f0) * (2 * e * ca * sb + 1 / 3 * delta)
          - h * e * sa**2 * cb**3 * np.sin(3 * f0) / 3)
    ty = (-2 * h * e * (q2 * sb - q1 * cb) * (2 * ca * sb * sa * cb * (f0 + np.sin(2 * f0) / 2) + 2 * ca**2 * sb**2 * np.sin(f0)
                                            + sa**2 * cb**2 * (1.5 * np.sin(f0) + np.sin(3 * f0) / 6))
          - h * (q2 * (1 - e) * ca + 2 / 3 * delta * (q2 * sb - q1 * cb)) * (2 * ca * sb * np.sin(f0) + sa * cb * (f0 + np.sin(2 * f0) / 2))
          + q1 * h * (1 - e) * 2 * sa * (ca * sb * f0 + sa * cb * np.sin(f0)))
    return np.array([fx, 0.0, fz]), np.array([0.0, ty, 0.0])


@pytest.mark.parametrize("alpha_deg", [0.0, 15.0, 60.0, 100.0, 150.0, 170.0])
def test_truncated_cone_force_and_torque(alpha_deg):
    """The seed's cone (Rb 0.6, Rt 0.2, L 1, its Fig. 4.9; T_w = 300 K, eps = 1 as in Fig. 4.10):
    force (4.96)-(4.97) and torque (4.103) about the base centre, 720 facets, to 1e-4 of p_s h.

    Frame as the seed's Fig. 4.7: axis x from the base, s = -(cos a i + sin a k) (4.76). The
    seed's (4.85) prints cos(eta) with a spurious minus sign; (4.88) and the integrals use
    cos(eta) = cos a sin b + sin a cos b cos phi, as here.
    """
    rb, rt, length, e, delta = 0.6, 0.2, 1.0, 0.3, 0.5
    mat = Material(e, delta, 1 - e - delta, emissivity=1.0, wall_temperature=300.0, reemission="temperature")
    sc = craft(cone_side(rb, rt, length, 720), mat)
    a = np.radians(alpha_deg)
    r = srp(sc, [np.cos(a), 0.0, np.sin(a)])
    force, torque = cone_closed_form(a, e, delta, rb, rt, length, SIGMA * 300.0**4 / FLUX)
    scale = P_S * 0.5 * np.hypot(length, rb - rt) * (rb + rt)
    np.testing.assert_allclose(r.by_model["srp"].force[0], P_S * force, atol=1e-4 * scale)
    np.testing.assert_allclose(r.by_model["srp"].torque[0], P_S * torque, atol=1e-4 * scale)


# --------------------------------------------------------------------------- partial shadowing


def clip(polygon, x0, x1, y0, y1):
    """Sutherland-Hodgman: the part of a convex polygon (k, 2) inside the rectangle."""
    def cut(points, inside, cross):
        out = []
        for a, b in zip(np.roll(points, 1, axis=0), points):
            if inside(b):
                if not inside(a):
                    out.append(cross(a, b))
                out.append(b)
            elif inside(a):
                out.append(cross(a, b))
        return np.array(out)
    at_x = lambda c: (lambda a, b: a + (b - a) * (c - a[0]) / (b[0] - a[0]))
    at_y = lambda c: (lambda a, b: a + (b - a) * (c - a[1]) / (b[1] - a[1]))
    p = np.asarray(polygon, float)
    p = cut(p, lambda q: q[0] >= x0, at_x(x0))
    p = cut(p, lambda q: q[0] <= x1, at_x(x1))
    p = cut(p, lambda q: q[1] >= y0, at_y(y0))
    return cut(p, lambda q: q[1] <= y1, at_y(y1))


def polygon_area_centroid(p):
    x, y = p[:, 0], p[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    c = x * yn - xn * y
    area = c.sum() / 2
    return area, np.array([((x + xn) * c).sum(), ((y + yn) * c).sum()]) / (6 * area)


def plate_force(direction, normal, area, e, delta):
    """(4.23)-(4.25) on a uniformly lit flat area."""
    c = direction @ normal
    return P_S * area * ((1 - e) * c * -direction - c * (2 * e * c + 2 / 3 * delta) * normal)


def test_partial_shadow_of_the_bus_on_the_array_matches_polygon_clipping():
    """A 1 m cube bus (turned 30 deg about z, centre of mass at its centre) and a 2 x 1 m array
    in the plane z = 0 (x from 0.75 to 2.75, facing +z), drawn as 4 triangles. The Sun at
    (-1, 0.3, 0.7) puts the shadow of the bus's upper half on part of the array.

    Exact: the shadow outline is the convex hull of the upper half-cube projected along the
    light onto z = 0, clipped by the array (Sutherland-Hodgman); the lit part's area and
    centroid give the array's force and torque; every bus face facing the Sun is fully lit.
    The tool (array refined to 0.125 m edges, 16 rays per element) is within 1e-3 of it.

    Whole-element shadow flags (one ray from each drawn triangle's centroid, lit or not, the
    barycentre rule of ADBSat) on the same drawing are 25 % off in the array force and 13 %
    in its torque here: the test asserts they are more than 20 times worse.
    """
    spin = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    box = trimesh.creation.box((1.0, 1.0, 1.0))
    bus = (box.vertices @ spin.T)[box.faces]
    xs, ys = np.linspace(0.75, 2.75, 3), np.array([-0.5, 0.5])
    array = []
    for i in range(2):
        a, b, c, d = ([xs[i], ys[0], 0], [xs[i + 1], ys[0], 0], [xs[i + 1], ys[1], 0], [xs[i], ys[1], 0])
        array += [[a, b, c], [a, c, d]]
    array = np.array(array, float)
    sun = np.array([-1.0, 0.3, 0.7])
    sun /= np.linalg.norm(sun)
    e, delta = 0.3, 0.3
    mats = [Material(0.2, 0.3, 0.5), Material(e, delta, 1 - e - delta)]

    # Exact array load.
    upper = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (0.0, 0.5)]) @ spin.T
    shadow = upper[:, :2] - (upper[:, 2] / sun[2])[:, None] * sun[:2]
    shade = clip(shadow[ConvexHull(shadow).vertices], 0.75, 2.75, -0.5, 0.5)
    shade_area, shade_centre = polygon_area_centroid(shade)
    lit_area = 2.0 - shade_area
    lit_centre = np.r_[(2.0 * np.array([1.75, 0.0]) - shade_area * shade_centre) / lit_area, 0.0]
    assert 0.1 < shade_area / 2.0 < 0.4  # a real partial shadow
    array_force = plate_force(sun, np.array([0, 0, 1.0]), lit_area, e, delta)
    array_torque = np.cross(lit_centre, array_force)
    # Exact bus load: faces towards the Sun, fully lit.
    n = np.cross(bus[:, 1] - bus[:, 0], bus[:, 2] - bus[:, 0])
    area = np.linalg.norm(n, axis=1) / 2
    n /= 2 * area[:, None]
    facing = n @ sun > 0
    bus_f = np.array([plate_force(sun, n[k], area[k], 0.2, 0.3) for k in np.flatnonzero(facing)])
    bus_force = bus_f.sum(axis=0)
    bus_torque = np.cross(bus[facing].mean(axis=1), bus_f).sum(axis=0)

    def run(array_triangles, samples):
        tri = np.concatenate([bus, array_triangles])
        group = np.r_[np.zeros(len(bus), int), np.ones(len(array_triangles), int)]
        return srp(craft(tri, mats, group, ("bus", "array"), samples=samples), sun).by_model["srp"]

    refined = refine(Surface(array, np.zeros(len(array), int), ["array"]), 0.125)[0].triangles
    loads = run(refined, 16)
    rel = lambda got, want: np.linalg.norm(got - want) / np.linalg.norm(want)
    f_err, t_err = rel(loads.panel_force[0, 1], array_force), rel(loads.panel_torque[0, 1], array_torque)
    assert f_err < 1e-3 and t_err < 1e-3
    assert rel(loads.force[0], array_force + bus_force) < 1e-3
    assert rel(loads.torque[0], array_torque + bus_torque) < 1e-3

    flags = run(array, 1)
    flag_f, flag_t = rel(flags.panel_force[0, 1], array_force), rel(flags.panel_torque[0, 1], array_torque)
    assert flag_f > 20 * f_err and flag_t > 20 * t_err and flag_t > 0.05


# --------------------------------------------------------------------------- wiring and eclipse


def test_srp_reuses_the_flow_rays_when_the_sun_is_the_flow(monkeypatch):
    """With aero and srp and the Sun along the flow, the rays are cast once, not twice."""
    sc = craft(sphere(2), Material(0.25, 0.35, 0.4))
    calls = []
    lit = sc.visibility.lit
    monkeypatch.setattr(sc.visibility, "lit", lambda d, **kw: calls.append(len(d)) or lit(d, **kw))
    d = unit_vectors(3)
    r = evaluate(sc, environment(), Cases(d, d, np.broadcast_to(NADIR, d.shape)), ["aero", "srp"])
    assert calls == [3]
    np.testing.assert_allclose(r.projected_area["sun"], r.projected_area["flow"])


@pytest.mark.parametrize("model", ["cylindrical", "conical"])
def test_eclipse_setting_darkens_srp_behind_the_earth(model):
    """environment.eclipse: Sun behind the Earth (along nadir) gives no SRP and C_R = 0; the Sun
    at the zenith gives the full load."""
    sc = craft(sphere(2), Material(0.25, 0.35, 0.4))
    sun = np.array([[0, 0, 1.0], [0, 0, -1.0]])
    r = evaluate(sc, environment(eclipse=model), Cases(sun, sun, np.broadcast_to(NADIR, sun.shape)), ["srp"])
    full = srp(sc, sun[1])
    assert np.all(r.by_model["srp"].force[0] == 0.0) and r.coefficients["CR"][0] == 0.0
    # Components that vanish by symmetry differ by summation order only: tolerance relative to |F|.
    expected = full.by_model["srp"].force[0]
    np.testing.assert_allclose(r.by_model["srp"].force[1], expected, rtol=1e-12, atol=1e-12 * np.linalg.norm(expected))


def test_orbit_shadow_scales_srp_force_and_cr():
    """from_config(shadow=f): the force scales by f; C_R uses the unshadowed p_s (4.4), so it scales too."""
    sc = craft(sphere(2), Material(0.25, 0.35, 0.4))
    half = Environment(400e3, FreeStream(1e-12, 1000.0, 16.0, 7600.0), 0.5 * FLUX, FLUX, shadow=0.5)
    a, b = srp(sc, [1, 0, 0]), srp(sc, [1, 0, 0], env=half)
    np.testing.assert_allclose(b.by_model["srp"].force, 0.5 * a.by_model["srp"].force, rtol=1e-12)
    assert b.coefficients["CR"][0] == pytest.approx(0.5 * a.coefficients["CR"][0], rel=1e-12)


# --------------------------------------------------------------------------- command line

CONFIG = "configs/cubesat-3u.toml"


def run_cli(capsys, *args):
    code = main(["run", CONFIG, *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_run_reports_srp_albedo_infrared_and_cr(capsys):
    """`disturb run` with [models] albedo/earth_ir on: by_model has all three, CR is the SRP force
    along the light over p_s A_r, and the SRP force points away from the --sun direction."""
    code, out, _ = run_cli(capsys, "--json", "--sun", "0,0.6,-0.8", "--set", "models.albedo=true", "--set", "models.earth_ir=true")
    assert code == 0
    data = json.loads(out)
    assert {"aero", "srp", "albedo", "earth_ir"} <= set(data["by_model"])
    f = np.array(data["by_model"]["srp"]["force"])
    s = -np.array([0, 0.6, -0.8])
    p_s = data["environment"]["solar_pressure"]
    assert data["coefficients"]["CR"] == pytest.approx(f @ s / (p_s * data["reference_area"]), rel=1e-9)
    assert f @ s > 0
    # The Earth pushes away from itself: along the zenith, -z in the default attitude.
    assert data["by_model"]["albedo"]["force"][2] < 0 and data["by_model"]["earth_ir"]["force"][2] < 0


def test_default_config_runs():
    """configs/cubesat-3u.toml enables srp: `disturb run` prints a table and exits 0."""
    done = subprocess.run([sys.executable, "-m", "disturb.cli", "run", CONFIG], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "srp force" in done.stdout and "CR" in done.stdout


@pytest.mark.parametrize("args,message", [
    (["--sun", "0,0,0"], "--sun"),
    (["--set", "materials.aluminium.diffuse=0.6"], "must sum to 1"),
    (["--set", "materials.aluminium.wall_temperature=-20"], "wall_temperature"),
    (["--set", "environment.eclipse=penumbral"], "environment.eclipse"),
    (["--set", "environment.albedo=1.5"], "environment.albedo"),
])
def test_bad_radiation_input_is_one_line_exit_2(capsys, args, message):
    code, _, err = run_cli(capsys, *args)
    assert code == 2
    assert err.count("\n") == 1 and message in err and "Traceback" not in err
