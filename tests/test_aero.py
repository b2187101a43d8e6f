"""Free-molecular aerodynamics against the closed forms of Carrara 2013, ch. 3 (docs/theory.md, Free-molecular aerodynamics).

Every body is a mesh run through the same path as `disturb run`: `Visibility.lit` for the lit
fraction and lit centroid, `aero.surface_loads(...).elements` per element, `loads.total` for the sums.
Faceted spheres and cylinders have less surface than the smooth bodies they approximate; they
are compared with the smooth body of the *same surface area* (radius `R_eff`), which removes the
faceting's area deficit, and the error must shrink as the mesh is refined.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.special import erf, i0e, i1e

from disturb import loads
from disturb.analysis import Cases, evaluate
from disturb.cli import main
from disturb.config import load_config
from disturb.config import from_dict
from disturb.constants import AVOGADRO, UNIVERSAL_GAS_CONSTANT
from disturb.environment import flow_regime, from_config
from disturb.geometry import Surface
from disturb.materials import Material, MaterialArrays
from disturb.models import aero
from disturb.models import gas_surface as gs
from disturb.spacecraft import build_spacecraft
from disturb.visibility import Visibility

ROOT = Path(__file__).resolve().parents[1]
SQRT_PI = np.sqrt(np.pi)


# --- closed forms (seed 001) ---------------------------------------------------------------

def sphere_cd(s, sn, st, t):
    """(3.201), A_r = pi R^2."""
    return (2 - sn + st) / (2 * s**3) * (
        (4 * s**4 + 4 * s**2 - 1) * erf(s) / (2 * s) + (2 * s**2 + 1) * np.exp(-(s**2)) / SQRT_PI
    ) + (2 / 3) * (sn / s) * SQRT_PI * t


def cylinder_cd(s, sn, st, t, a):
    """(3.240), side only, A_r = 2 R L; i0e/i1e carry the factor exp(-s_a)."""
    c2 = np.cos(a) ** 2
    sa = s**2 * c2 / 2
    i0, i1 = i0e(sa), i1e(sa)
    return SQRT_PI / s * (
        st * i0
        + (2 - sn - st) * (c2 / 2) * (i0 - i1)
        + ((2 - sn) / 2 + s**2 * st) * c2 * (i0 + i1)
        + (2 - sn - st) * (2 / 3) * sa * c2 * (2 * i0 + 2 * i1 + i1 / (2 * sa))
    ) + sn * (np.pi * SQRT_PI / (4 * s)) * t * c2


def plate_pressures(c, s, sn, st, t):
    """Two-sided plate per unit q: normal (3.315) along the windward normal, shear (3.317) along u."""
    sc = s * c
    e = np.exp(-(sc**2))
    a = 2 - sn - st
    p_kp = -(2 / s**2) * (a / SQRT_PI * sc * e + (sn / 2) * SQRT_PI * t * sc + (a * sc**2 + 1 - sn / 2) * erf(sc))
    p_up = 2 * st / (s * SQRT_PI) * (e + SQRT_PI * sc * erf(sc))
    return p_kp, p_up


def adbsat_sentman(delta, s, alpha, wall_temperature, temperature):
    """ADBSat's coeff_sentman (cp along -n, ctau along the tangent), written from its formula."""
    cd, sd = np.cos(delta), np.sin(delta)
    e, f = np.exp(-(s**2) * cd**2), 1 + erf(s * cd)
    t_incident = 2 / 3 * s**2 * temperature
    ratio = np.sqrt(2 / 3 * (1 + alpha * (wall_temperature / t_incident - 1)))
    cp = (cd**2 + 1 / (2 * s**2)) * f + cd / (SQRT_PI * s) * e + 0.5 * ratio * (SQRT_PI * cd * f + e / s)
    ctau = sd * cd * f + sd / (s * SQRT_PI) * e
    return cp, ctau


# --- helpers -------------------------------------------------------------------------------

def stream(s, temperature=1000.0, molar_mass=16.0, density=1e-11):
    """A free stream with speed ratio exactly `s`."""
    return aero.FreeStream(density, temperature, molar_mass, s * np.sqrt(2 * UNIVERSAL_GAS_CONSTANT / molar_mass * temperature))


def material(n, sn=1.0, st=1.0, wall_temperature=300.0, accommodation=1.0):
    m = Material(sigma_n=sn, sigma_t=st, wall_temperature=wall_temperature, accommodation=accommodation)
    return MaterialArrays.from_materials([m], np.zeros(n, int))


def aero_loads(triangles, direction, fs, mat, model=gs.SchaafChambre(), blockers=None):
    """Element loads and totals about the origin for one or many directions (m, 3)."""
    surface = Surface(triangles, np.zeros(len(triangles), int), ["body"])
    lit = Visibility(triangles, surface.normals, blockers, samples=1, threads=1).lit(direction)
    el = aero.surface_loads(surface.areas, surface.centroids, mat, lit, np.atleast_2d(direction), fs, model).elements(
        surface.normals, surface.centroids)
    sums = loads.GroupSums.of(surface.normals, surface.centroids, surface.group, ["body"])
    return surface, el, loads.total(el, sums, np.zeros(3))


def icosphere(subdivisions, radius=1.0):
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return m.vertices[m.faces]


def tube(segments, radius=1.0, length=2.0):
    """Open circular tube along z (no end caps), outward normals, one strip per segment."""
    th = 2 * np.pi * np.arange(segments + 1) / segments
    ring = np.column_stack([radius * np.cos(th), radius * np.sin(th)])
    lo = np.column_stack([ring, np.full(segments + 1, -length / 2)])
    hi = np.column_stack([ring, np.full(segments + 1, length / 2)])
    a, b, c, d = lo[:-1], lo[1:], hi[1:], hi[:-1]
    return np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def square(z, normal_up=True, size=1.0):
    """A size x size square in the plane z, centred on the z axis, normal +z or -z."""
    h = size / 2
    p = np.array([[-h, -h, z], [h, -h, z], [h, h, z], [-h, h, z]])
    tri = np.array([[p[0], p[1], p[2]], [p[0], p[2], p[3]]])
    return tri if normal_up else tri[:, ::-1]


def flow(alpha_deg, beta_deg=0.0):
    """d(alpha, beta) = (cos a cos b, sin b, sin a cos b) (docs/theory.md, Frames and conventions)."""
    a, b = np.radians(alpha_deg), np.radians(beta_deg)
    return np.column_stack([np.cos(a) * np.cos(b), np.sin(b) * np.ones_like(a), np.sin(a) * np.cos(b)])


# --- sphere (3.201) --------------------------------------------------------------------------

SPHERE_CASES = [  # s, sigma_n, sigma_t, sqrt(T_w/T_i), value of (3.201)
    (2.0, 1.0, 1.0, 1.0, 3.0596450),
    (7.5, 1.0, 1.0, np.sqrt(0.3), 2.1216920),
    (5.0, 0.6, 0.8, 0.5, 2.3580182),
]


@pytest.mark.parametrize(("s", "sn", "st", "t", "value"), SPHERE_CASES)
def test_sphere_drag_matches_3_201_and_converges(s, sn, st, t, value):
    exact = sphere_cd(s, sn, st, t)
    assert exact == pytest.approx(value, abs=5e-8)
    fs = stream(s)
    # Flow along +x and an oblique direction: a sphere's drag does not depend on it.
    d = np.array([[1.0, 0.0, 0.0], [0.3, -0.5, 0.81]])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    errors, plain = [], []
    for sub in (2, 3, 4, 5):
        tri = icosphere(sub)
        surface, _, total = aero_loads(tri, d, fs, material(len(tri), sn, st, t**2 * fs.temperature))
        drag = np.einsum("mk,mk->m", total.force, -d) / fs.dynamic_pressure
        area = surface.areas.sum()
        # Smooth sphere of the same area: A_r = pi R_eff^2 = area / 4.
        errors.append(np.abs(drag / (area / 4) / exact - 1).max())
        plain.append(np.abs(drag / np.pi / exact - 1).max())
    assert np.all(np.diff(errors) < 0) and np.all(np.diff(plain) < 0), (errors, plain)
    assert plain[-1] < 1e-3  # 20,480 facets, A_r = pi R^2: within 0.1 %
    assert errors[-1] < 1e-5  # same-area sphere


def test_sphere_torque_about_centre_vanishes():
    # The icosphere is symmetric in the planes y = 0 and z = 0, which hold the flow +x.
    tri = icosphere(4)
    fs = stream(5.0)
    _, _, total = aero_loads(tri, np.array([[1.0, 0, 0]]), fs, material(len(tri), 0.6, 0.8, 250.0))
    scale = np.linalg.norm(total.force) * 1.0
    assert np.linalg.norm(total.torque) < 1e-12 * scale


# --- cylinder (3.240) ------------------------------------------------------------------------

@pytest.mark.parametrize(
    ("s", "sn", "st", "t", "alpha", "value"),
    [(4.0, 1.0, 1.0, 1.0, 0.0, 2.4410259), (8.0, 0.6, 0.8, 0.3, 1.0, 1.0231511)],
)
def test_cylinder_side_drag_matches_3_240_and_converges(s, sn, st, t, alpha, value):
    exact = cylinder_cd(s, sn, st, t, alpha)
    assert exact == pytest.approx(value, abs=5e-8)
    fs = stream(s)
    radius, length = 1.0, 2.0
    # Axis z; the flow makes the angle alpha with the axis's normal plane.
    d = np.array([[np.cos(alpha), 0.0, np.sin(alpha)]])
    errors, plain = [], []
    for segments in (8, 16, 32, 64):
        tri = tube(segments, radius, length)
        surface, _, total = aero_loads(tri, d, fs, material(len(tri), sn, st, t**2 * fs.temperature))
        drag = float(total.force[0] @ -d[0]) / fs.dynamic_pressure
        r_eff = surface.areas.sum() / (2 * np.pi * length)  # smooth tube of the same area
        errors.append(abs(drag / (2 * r_eff * length) / exact - 1))
        plain.append(abs(drag / (2 * radius * length) / exact - 1))
    assert np.all(np.diff(errors) < 0) and np.all(np.diff(plain) < 0), (errors, plain)
    assert plain[-1] < 2e-3  # 64 segments, A_r = 2 R L: within 0.2 % (the polygon's area deficit)
    # Around the axis the facets are the midpoint rule of a smooth periodic integrand, which
    # converges exponentially once the area is matched.
    assert errors[-1] < 1e-12


# --- two-sided plate (3.315)-(3.324) ---------------------------------------------------------

def test_two_sided_plate_force_matches_3_315_3_317_over_incidence():
    s, sn, st, t = 4.0, 0.5, 0.7, 0.5  # Fig. 3.26: T_w/T_i = 0.25
    fs = stream(s)
    front = square(0.0)
    both = np.concatenate([front, front[:, ::-1]])  # the sheet's front and back faces
    incidence = np.radians(np.linspace(0.0, 90.0, 19))  # angle between flow and plate: 90 deg - eta
    d = np.column_stack([np.cos(incidence), np.zeros_like(incidence), np.sin(incidence)])
    _, _, total = aero_loads(both, d, fs, material(4, sn, st, t**2 * fs.temperature), blockers=front)
    p_kp, p_up = plate_pressures(np.sin(incidence), s, sn, st, t)
    expected = fs.dynamic_pressure * (p_kp[:, None] * np.array([0.0, 0.0, 1.0]) + p_up[:, None] * -d)
    scale = fs.dynamic_pressure * np.abs(p_kp).max()
    np.testing.assert_allclose(total.force, expected, rtol=0, atol=1e-12 * scale)


def test_parallel_plates_torque_matches_3_324():
    # Two faces of area 1 m^2 a distance l apart, normals opposite: about the midpoint the
    # torque is q l sigma_t cos(eta) dA (n x u), n the windward normal (3.324).
    s, sn, st, t, l = 6.0, 0.8, 0.6, 0.4, 0.3
    fs = stream(s)
    tri = np.concatenate([square(l / 2, True), square(-l / 2, False)])
    eta = np.radians(np.linspace(5.0, 85.0, 9))  # angle between the flow's source and +z
    d = np.column_stack([np.sin(eta), np.zeros_like(eta), np.cos(eta)])
    _, _, total = aero_loads(tri, d, fs, material(4, sn, st, t**2 * fs.temperature))
    n = np.array([0.0, 0.0, 1.0])
    expected = fs.dynamic_pressure * l * st * np.cos(eta)[:, None] * np.cross(n, -d)
    np.testing.assert_allclose(total.torque, expected, rtol=1e-12, atol=1e-14 * np.abs(expected).max())
    # Force: the two faces together are the two-sided plate (3.319).
    p_kp, p_up = plate_pressures(np.cos(eta), s, sn, st, t)
    np.testing.assert_allclose(total.force, fs.dynamic_pressure * (p_kp[:, None] * n + p_up[:, None] * -d),
                               rtol=1e-12, atol=1e-14 * fs.dynamic_pressure)


# --- box (3.325)-(3.326) ---------------------------------------------------------------------

def box_mesh(extents):
    m = trimesh.creation.box(extents=extents)
    return m.vertices[m.faces]


@pytest.mark.parametrize(("alpha", "beta"), [(0.0, 0.0), (30.0, 0.0), (-50.0, 20.0), (120.0, -75.0)])
def test_box_is_the_six_face_sum_3_325(alpha, beta):
    s, sn, st, t = 4.0, 0.5, 0.5, 0.5  # Fig. 3.30: a 1 x 1.5 x 2 m box, T_w/T_i = 0.25
    extents = np.array([1.0, 1.5, 2.0])
    fs = stream(s)
    d = flow(alpha, beta)
    tri = box_mesh(extents)
    _, _, total = aero_loads(tri, d, fs, material(len(tri), sn, st, t**2 * fs.temperature))
    expected = np.zeros(3)
    for k in range(3):
        e = np.eye(3)[k]
        p_kp, p_up = plate_pressures(d[0] @ e, s, sn, st, t)  # cos(eta_k) = d . e_k (3.326)
        expected += (p_kp * e + p_up * -d[0]) * np.prod(np.delete(extents, k))
    expected *= fs.dynamic_pressure
    np.testing.assert_allclose(total.force[0], expected, rtol=0, atol=1e-12 * np.linalg.norm(expected))
    # (3.324) per pair of faces: q sigma_t l_k A_k cos(eta_k) e_k x u, and l_k A_k is the volume
    # for every k, so the torque sums to q sigma_t V d x u = 0 about the centre at any attitude.
    assert np.linalg.norm(total.torque[0]) < 1e-12 * np.linalg.norm(expected) * np.linalg.norm(extents)


# --- Sentman ----------------------------------------------------------------------------------

def test_sentman_with_full_accommodation_is_schaaf_chambre_diffuse():
    c = np.linspace(-1.0, 1.0, 41)
    mat = material(len(c), 1.0, 1.0, wall_temperature=400.0, accommodation=1.0)
    for s in (0.5, 3.0, 9.0):
        sen = gs.Sentman().pressures(c, s, 16.0, 900.0, mat)
        sc = gs.SchaafChambre().pressures(c, s, 16.0, 900.0, mat)
        np.testing.assert_allclose(sen, sc, rtol=1e-14, atol=0)


@pytest.mark.parametrize("alpha", [0.0, 0.5, 0.93, 1.0])
def test_sentman_matches_adbsat_formula(alpha):
    delta = np.radians(np.linspace(0.0, 180.0, 37))  # angle between the source and the normal
    tw, temperature = 300.0, 1100.0
    fs = stream(7.0, temperature)
    tri = square(0.0)[:1]
    n = np.array([0.0, 0.0, 1.0])
    d = np.column_stack([np.sin(delta), np.zeros_like(delta), np.cos(delta)])
    _, el, _ = aero_loads(tri, d, fs, material(1, wall_temperature=tw, accommodation=alpha), gs.Sentman())
    force = el.force[:, 0] / (fs.dynamic_pressure * 0.5)  # per unit q and area (the triangle is 0.5 m^2)
    cp, ctau = adbsat_sentman(delta, fs.speed_ratio, alpha, tw, temperature)
    tangent = np.column_stack([-np.ones_like(delta), np.zeros_like(delta), np.zeros_like(delta)])  # u along the plate
    np.testing.assert_allclose(-force @ n, cp, rtol=1e-12, atol=1e-14 * cp.max())
    np.testing.assert_allclose(np.einsum("mk,mk->m", force, tangent), ctau, rtol=1e-12, atol=1e-14 * cp.max())


# --- shadowing: the L-shape --------------------------------------------------------------------

def spacecraft_config(mesh: Path, **environment) -> dict:
    return {
        "spacecraft": {"mesh": str(mesh), "center_of_mass": [0.0, 0.0, 0.0]},
        "materials": {"m": {"sigma_n": 0.8, "sigma_t": 0.9, "wall_temperature": 300.0}},
        "environment": {"density": 1e-11, "temperature": 1000.0, "molar_mass": 16.0, "speed": 7600.0, **environment},
        "models": {"aero": True, "srp": False},
    }


# At 45 deg the shadow edge (x = 0.5) lies on element edges of the refined floor, so the lit
# area is exact; at 35 deg (x = 0.714) it cuts a row of elements, whose lit fraction is sampled
# (256 rays per element here: lit area within 0.07 %).
@pytest.mark.parametrize(("alpha_deg", "samples", "tol"), [(45.0, 16, 1e-12), (35.0, 256, 1e-3)])
def test_l_shape_floor_force_is_the_lit_area_result(alpha_deg, samples, tol):
    raw = spacecraft_config(ROOT / "meshes" / "l-shape.obj")
    raw["groups"] = {"floor": {"material": "m"}, "wall": {"material": "m"}}
    raw["visibility"] = {"samples": samples}
    config = from_dict(raw)
    sc, env = build_spacecraft(config), from_config(config)
    a = np.radians(alpha_deg)
    d = np.array([[-np.cos(a), 0.0, np.sin(a)]])  # flow from -x over the wall at elevation alpha
    result = evaluate(sc, env, Cases(d, d, -d), ["aero"])
    floor = sc.surface.group_names.index("floor")
    force = result.by_model["aero"].panel_force[0, floor]
    torque = result.by_model["aero"].panel_torque[0, floor]

    mat = material(1, 0.8, 0.9, 300.0)
    q, s, u = env.stream.dynamic_pressure, env.stream.speed_ratio, -d[0]

    def face(c, n, area, point):
        p_n, p_u = gs.schaaf_chambre(np.array([c]), s, np.sqrt(300.0 / 1000.0), mat.sigma_n, mat.sigma_t)
        f = q * area * (p_n[0] * np.asarray(n, float) + p_u[0] * u)
        return f, np.cross(point, f)

    shaded = min(0.5 / np.tan(a), 1.0)  # the wall (0.5 m above the floor) hides x < shaded
    faces = [
        face(np.sin(a), [0, 0, 1], 1.0 - shaded, [(shaded + 1) / 2, 0.5, 0.0]),  # top: lit part only
        face(-np.cos(a), [1, 0, 0], 0.1, [1.0, 0.5, -0.05]),  # lee side keeps the thermal terms
        face(-np.sin(a), [0, 0, -1], 1.0, [0.5, 0.5, -0.1]),
        face(0.0, [0, 1, 0], 0.1, [0.5, 1.0, -0.05]),
        face(0.0, [0, -1, 0], 0.1, [0.5, 0.0, -0.05]),
    ]  # the -x face against the wall faces the flow but is hidden: no force
    expected_force = sum(f for f, _ in faces)
    expected_torque = sum(t for _, t in faces)
    np.testing.assert_allclose(force, expected_force, rtol=0, atol=tol * np.linalg.norm(expected_force))
    np.testing.assert_allclose(torque, expected_torque, rtol=0, atol=tol * np.linalg.norm(expected_torque))


# --- disturb run -------------------------------------------------------------------------------

def run(capsys, *args):
    code = main(["run", str(ROOT / "configs" / "cubesat-3u.toml"), *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_run_json_contract_and_panel_sum(capsys):
    code, out, err = run(capsys, "--aoa", "10", "--aos", "0", "--json", "--set", "models.srp=false")
    assert code == 0, err
    data = json.loads(out)
    for key in ("force", "torque", "by_model", "coefficients", "reference_area", "by_panel", "flow"):
        assert key in data
    assert set(data["by_model"]["aero"]) == {"force", "torque"}
    assert {"CD", "CL"} <= set(data["coefficients"])
    panels = np.array([p["force"] for p in data["by_panel"].values()])
    force = np.array(data["force"])
    np.testing.assert_allclose(panels.sum(axis=0), force, rtol=0, atol=1e-12 * np.linalg.norm(force))
    torques = np.array([p["torque"] for p in data["by_panel"].values()])
    np.testing.assert_allclose(torques.sum(axis=0), data["torque"], rtol=0, atol=1e-12 * np.linalg.norm(data["torque"]))
    # Drag opposes the velocity d = (cos 10 deg, 0, sin 10 deg): CD > 0, force . d < 0.
    assert data["coefficients"]["CD"] > 0 and force @ flow(10.0)[0] < 0
    # At 400 km the mean free path is kilometres: free-molecular, no warning.
    assert data["flow"]["regime"] == "free-molecular" and data["flow"]["knudsen"] > 1e3
    assert "warning" not in err


def test_run_table_prints_regime_and_warns_outside_free_molecular(capsys):
    code, out, err = run(capsys, "--set", "models.srp=false", "--set", "environment.altitude_km=80")
    assert code == 0, err
    assert "flow" in out and "continuum" in out
    assert "warning" in err and "Kn" in err


def test_run_flow_of_explicit_stream_uses_mean_free_path_45(capsys):
    rho, m = 3e-8, 20.0
    code, out, err = run(capsys, "--json", "--set", "models.srp=false", "--set", f"environment.density={rho}",
                         "--set", "environment.temperature=900", "--set", f"environment.molar_mass={m}")
    assert code == 0, err
    data = json.loads(out)
    # (45): lambda = m / (sqrt(2) pi sigma^2 rho N_a), m in kg/mol, sigma = 3.65e-10 m: 1.9 m here.
    lam = (m / 1000) / (np.sqrt(2) * np.pi * 3.65e-10**2 * rho * AVOGADRO)
    assert data["flow"]["knudsen"] == pytest.approx(lam / data["reference_length"], rel=1e-12)
    assert data["flow"]["regime"] == "transition" and "Kn" in err


@pytest.mark.parametrize(
    ("setting", "words"),
    [
        ("environment.altitude_km=-1", ["environment.altitude_km", "-1", "out of range"]),
        ("environment.atmosphere=nrlmsis", ["environment.f107", "environment.ap"]),
        ("materials.aluminium.sigma_n=1.2", ["materials.aluminium.sigma_n", "1.2", "[0, 1]"]),
        ("materials.cfrp.sigma_t=-0.1", ["materials.cfrp.sigma_t", "out of range"]),
        ("environment.speed=0", ["environment.speed", "out of range"]),
        ("environment.density=0", ["environment.density", "out of range"]),
    ],
)
def test_run_bad_input_is_one_line_exit_2(capsys, setting, words):
    extra = ["--set", "environment.temperature=900", "--set", "environment.molar_mass=16"] if "density" in setting else []
    code, out, err = run(capsys, "--json", "--set", setting, *extra)
    assert code == 2 and out == ""
    assert err.startswith("disturb: error:") and err.count("\n") == 1, err
    for w in words:
        assert w in err, (w, err)


def test_above_the_atmosphere_models_is_a_vacuum(capsys):
    """At GEO (above the models' 2,000 km top) the density is 0: no aero force, aero
    coefficients and Knudsen number null in strict JSON, regime "vacuum", and the SRP the
    same as at 400 km (no eclipse) to 1e-12. Just below the top the density is tiny."""
    from disturb.environment import free_stream

    def strict(text):
        return json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))

    code, out, err = run(capsys, "--aoa", "30", "--aos", "10", "--json", "--set", "environment.altitude_km=35786")
    assert code == 0, err
    geo = strict(out)
    code, out, _ = run(capsys, "--aoa", "30", "--aos", "10", "--json")
    leo = strict(out)
    assert geo["by_model"]["aero"]["force"] == [0.0, 0.0, 0.0] and geo["by_model"]["aero"]["torque"] == [0.0, 0.0, 0.0]
    assert geo["coefficients"]["CD"] is None and geo["coefficients"]["CR"] == pytest.approx(leo["coefficients"]["CR"], rel=1e-12)
    np.testing.assert_allclose(geo["by_model"]["srp"]["force"], leo["by_model"]["srp"]["force"], rtol=1e-12, atol=1e-20)
    assert geo["flow"]["regime"] == "vacuum" and geo["flow"]["knudsen"] is None
    config = load_config(ROOT / "configs" / "cubesat-3u.toml")
    assert 0.0 < free_stream(config["environment"], 1_999_000.0).density < 1e-13
    assert free_stream(config["environment"], 2_001_000.0).density == 0.0


def test_flow_regime_of_an_explicit_stream_equals_the_atmosphere_models():
    # The explicit-stream path (mean free path (45), sqrt(gamma R T)) and the atmosphere
    # module's flow_parameters give the same numbers for the same gas.
    mesh = ROOT / "meshes" / "sphere.obj"
    model = from_config(from_dict({"spacecraft": {"mesh": str(mesh)}, "environment": {"altitude_km": 250.0, "speed": 7700.0}}))
    state = model.state
    explicit = from_config(from_dict(spacecraft_config(mesh, density=float(state.density), temperature=float(state.temperature),
                                                       molar_mass=float(state.molar_mass), speed=7700.0)))
    a, b = flow_regime(model, 1.3), flow_regime(explicit, 1.3)
    assert explicit.state is None and a.regime == b.regime == "free-molecular"
    for key in ("knudsen", "mach", "speed_ratio", "mean_free_path"):
        assert getattr(b, key) == pytest.approx(getattr(a, key), rel=1e-12), key


def test_force_is_continuous_at_grazing_incidence():
    """Panels edge-on to the flow and partly behind the bus: tilting the flow by +-1e-9 rad
    (c changes sign on the panels) changes force and torque by no more than the tilt does."""

    config = load_config(ROOT / "configs" / "cubesat-3u.toml", ["models.srp=false"])
    sc, env = build_spacecraft(config), from_config(config)
    loads = []
    for tilt in (-1e-9, 0.0, 1e-9):
        d = np.array([np.cos(0.3), np.sin(0.3), tilt])
        d /= np.linalg.norm(d)
        r = evaluate(sc, env, Cases(d[None], d[None], np.array([[0.0, 0.0, 1.0]])), ["aero"])
        loads.append(np.r_[r.by_model["aero"].force[0], r.by_model["aero"].torque[0]])
    loads = np.array(loads)
    scale = np.abs(loads[1, :3]).max(), np.abs(loads[1, 3:]).max()
    assert np.abs(loads[:, :3] - loads[1, :3]).max() < 1e-6 * scale[0]
    assert np.abs(loads[:, 3:] - loads[1, 3:]).max() < 1e-6 * scale[1]


def test_aero_blocks_use_the_configured_thread_count():
    """`visibility.threads = 1` runs the element blocks in the calling thread (no pool), with the
    same numbers as every core: the blocks are independent."""
    from disturb.analysis import Cases, evaluate
    from disturb.config import load_config
    from disturb.environment import from_config
    from disturb.models import aero
    from disturb.spacecraft import build_spacecraft

    from .conftest import CONFIGS

    assert aero._pool(1) is None and aero._pool(2) is not None
    flow = np.array([[np.cos(0.3), 0.2, np.sin(0.3)]]) / np.linalg.norm([np.cos(0.3), 0.2, np.sin(0.3)])
    out = {}
    for threads in (1, 2):
        config = load_config(CONFIGS / "box-wing.toml", [f"visibility.threads={threads}", "models.srp=false"])
        sc = build_spacecraft(config)
        assert sc.threads == threads
        out[threads] = evaluate(sc, from_config(config), Cases(flow, flow, np.array([[0.0, 0.0, 1.0]])), ["aero"]).by_model["aero"]
    np.testing.assert_array_equal(out[1].force, out[2].force)
