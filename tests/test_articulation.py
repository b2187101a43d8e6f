"""Hinged parts: moved geometry against a mesh moved beforehand, Sun tracking, the bus's shadow
on a turned array by polygon clipping, moving mass properties, every command, bad input."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from disturb import articulation, attitude_laws, orbit_budget, sweep as sweeps
from disturb.analysis import Cases, evaluate
from disturb.attitude import angle_grid
from disturb.cli import main
from disturb.config import load_config
from disturb.environment import from_config
from disturb.spacecraft import build_spacecraft

from .conftest import CONFIGS, MESHES
from .test_radiation import P_S, clip, plate_force, polygon_area_centroid

BOX_WING = (CONFIGS / "box-wing.toml").read_text()


def rotated_box_wing(tmp_path, axis, point, deg, group="array"):
    """box-wing.obj with `group`'s vertices turned by `deg` about `axis` through `point` (scipy)."""
    turn = Rotation.from_rotvec(np.radians(deg) * np.asarray(axis, float) / np.linalg.norm(axis))
    lines, current = [], None
    for line in (MESHES / "box-wing.obj").read_text().splitlines():
        if line.startswith("o "):
            current = line.split()[1]
        if line.startswith("v ") and current == group:
            v = turn.apply(np.array([float(x) for x in line.split()[1:4]]) - point) + point
            line = "v " + " ".join(repr(float(x)) for x in v)
        lines.append(line)
    (tmp_path / "turned.obj").write_text("\n".join(lines) + "\n")
    shutil.copy(MESHES / "box-wing.mtl", tmp_path / "box-wing.mtl")
    return tmp_path / "turned.obj"


def box_wing_config(tmp_path, mesh, extra="", name="config.toml", base=BOX_WING):
    """box-wing.toml (or `base`) on `mesh`, refined to a fixed edge (the auto edge follows the bounding box)."""
    text = base.replace('"../meshes/box-wing.obj"', f'"{mesh.as_posix()}"')
    text = text.replace("[spacecraft]", "[spacecraft]\nreference_length = 3.0") + "\n[visibility]\nmax_edge = 0.1\n" + extra
    (tmp_path / name).write_text(text)
    return load_config(tmp_path / name)


def unit(v):
    v = np.atleast_2d(np.asarray(v, float))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


CASES = Cases(unit([[1.0, 0, 0], [0.8, 0.6, 0], [0.6, -0.5, 0.62]]), unit([[0.3, -1, 0.2], [1, 0.2, 0.1], [0.6, 0.7, 0.3]]),
              np.tile([0.0, 0.0, 1.0], (3, 1)))


@pytest.mark.parametrize("axis, point, deg", [
    ([0, 1, 0], [0.3, 0.0, 0.2], 30.0),
    ([0, 1, 0.3], [0.1, 1.0, -0.1], -50.0),
    ([1, 0.2, 0], [0.0, 2.0, 0.5], 120.0),
])
def test_hinged_run_equals_the_mesh_turned_beforehand(tmp_path, axis, point, deg):
    """Aero and SRP per panel, with the bus partly shading the turned array, to 1e-12."""
    turned = box_wing_config(tmp_path, rotated_box_wing(tmp_path, axis, point, deg), name="turned.toml")
    hinge = f"\n[groups.array.hinge]\naxis = {axis}\npoint = {point}\nangle = {deg}\n"
    hinged = box_wing_config(tmp_path, MESHES / "box-wing.obj", hinge, name="hinged.toml")
    want = evaluate(build_spacecraft(turned), from_config(turned), CASES, ["aero", "srp"], keep_elements=True)
    got = evaluate(build_spacecraft(hinged), from_config(hinged), CASES, ["aero", "srp"])
    lit = want.lit_fraction["sun"]
    assert ((lit > 0) & (lit < 1)).sum() > 50  # partial shadows on the way
    for m in ("aero", "srp"):
        for key in ("panel_force", "panel_torque"):
            a, b = getattr(want.by_model[m], key), getattr(got.by_model[m], key)
            assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()
    np.testing.assert_array_equal(got.hinge_angles["array"], deg)


def test_masses_that_follow_the_parts_equal_the_turned_mesh(tmp_path):
    """spacecraft.com_follows_parts: centre of mass and inertia of the turned mesh, to 1e-12."""
    axis, point, deg = [0.2, 1.0, 0.0], [0.1, 1.0, 0.0], 70.0
    # Mass properties from the mesh, the array 20 kg of the 500.
    base = BOX_WING.replace("center_of_mass = [0.0, 0.0, 0.0]\n", "").replace(
        "inertia = [[420.0, 0.0, 0.0], [0.0, 180.0, 0.0], [0.0, 0.0, 480.0]]\n", "")
    base = base.replace('back_material = "cfrp"\n', 'back_material = "cfrp"\nmass = 20.0\n', 1)
    turned = build_spacecraft(box_wing_config(tmp_path, rotated_box_wing(tmp_path, axis, point, deg), name="turned.toml", base=base))
    hinge = f"\n[groups.array.hinge]\naxis = {axis}\npoint = {point}\nangle = {deg}\n"
    cfg = box_wing_config(tmp_path, MESHES / "box-wing.obj", hinge, name="hinged.toml", base=base)
    fixed = build_spacecraft(cfg)
    cfg.data["spacecraft"]["com_follows_parts"] = True
    moving = build_spacecraft(cfg)
    posed = articulation.posed(moving, (deg,))
    np.testing.assert_allclose(posed.center_of_mass, turned.center_of_mass, rtol=0, atol=1e-12)
    np.testing.assert_allclose(posed.inertia, turned.inertia, rtol=0, atol=1e-12 * np.abs(turned.inertia).max())
    assert np.linalg.norm(posed.center_of_mass - fixed.center_of_mass) > 1e-3  # it moved; held fixed by default
    np.testing.assert_array_equal(articulation.posed(fixed, (deg,)).center_of_mass, fixed.center_of_mass)


def plate_config(tmp_path, hinge):
    """One 1 x 2 m one-sided plate at x = 0 facing +x (y 1..3, z -0.5..0.5), e = 0.3, delta = 0.3."""
    (tmp_path / "plate.obj").write_text(
        "o array\nv 0 1 -0.5\nv 0 3 -0.5\nv 0 3 0.5\nv 0 1 0.5\nf 1 2 3\nf 1 3 4\n")
    (tmp_path / "plate.toml").write_text(
        '[spacecraft]\nmesh = "plate.obj"\ncenter_of_mass = [0.0, 0.0, 0.0]\ninertia = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]\n'
        '[materials.cell]\nspecular = 0.3\ndiffuse = 0.3\n[groups.array]\nmaterial = "cell"\n'
        '[models]\naero = false\n[visibility]\nmax_edge = 0\n' + hinge)
    return load_config(tmp_path / "plate.toml")


def test_sun_tracking_puts_the_normal_on_the_suns_projection(tmp_path):
    """Normal = the Sun projected on the plane normal to the axis; SRP = the flat-plate value with
    cos = |s_perp|; the Sun along the axis leaves the array at `angle`."""
    axis = unit([0.0, 1.0, 0.2])[0]
    cfg = plate_config(tmp_path, f"[groups.array.hinge]\naxis = {axis.tolist()}\npoint = [0.0, 0.0, 0.0]\ntrack = \"sun\"\n"
                                 "normal = [1.0, 0.0, 0.0]\nangle = 12.0\n")
    sc = build_spacecraft(cfg)
    sun = np.vstack([unit(np.random.default_rng(5).normal(size=(12, 3))), axis])
    result = evaluate(sc, from_config(cfg), Cases(sun, sun, np.tile([0, 0, 1.0], (len(sun), 1))), ["srp"])
    angles = result.hinge_angles["array"]
    assert angles[-1] == 12.0
    for s, phi, force in zip(sun[:-1], angles[:-1], result.by_model["srp"].force[:-1]):
        n = articulation.posed(sc, (phi,)).surface.normals[0]
        s_perp = s - (s @ axis) * axis
        np.testing.assert_allclose(n, s_perp / np.linalg.norm(s_perp), atol=1e-12)
        c = np.linalg.norm(s_perp)
        want = -P_S * 2.0 * c * (0.7 * s + (0.6 * c + 0.2) * n)  # (1 - e) s + (2 e c + 2 delta / 3) n
        np.testing.assert_allclose(force, want, rtol=1e-12, atol=1e-12 * np.linalg.norm(want))
        np.testing.assert_allclose(force, plate_force(s, n, 2.0, 0.3, 0.3), rtol=1e-12)


def test_tracking_limits_take_the_nearer_limit():
    hinge = articulation.Hinge("a", ("a",), np.array([0.0, 0.0, 1.0]), np.zeros(3), 0.0, "sun", (-30.0, 30.0), np.array([1.0, 0, 0]))
    sun = np.array([[np.cos(t), np.sin(t), 0.3] for t in np.radians([20.0, 80.0, -100.0, 170.0, -170.0])])
    np.testing.assert_allclose(articulation.tracking_angle(hinge, sun), [20.0, 30.0, -30.0, 30.0, -30.0], atol=1e-12)
    wide = articulation.Hinge("a", ("a",), hinge.axis, hinge.point, 0.0, "sun", (0.0, 270.0), hinge.normal)
    np.testing.assert_allclose(articulation.tracking_angle(wide, sun), [20.0, 80.0, 260.0, 170.0, 190.0], atol=1e-12)


def cube_above_plane(n, half=0.5):
    """Vertices of the cube [-half, half]^3 cut by the plane n . x = 0, on its n side."""
    corners = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (-half, half)])
    side = corners @ n
    points = list(corners[side >= 0])
    for i in range(8):
        for j in range(i + 1, 8):
            if np.count_nonzero(corners[i] != corners[j]) == 1 and side[i] * side[j] < 0:
                t = side[i] / (side[i] - side[j])
                points.append(corners[i] + t * (corners[j] - corners[i]))
    return np.array(points)


def test_bus_shades_a_turned_array_by_polygon_clipping(tmp_path):
    """A 1 m cube bus and a 2 x 1 m array meshed in z = 0 (x 0.75..2.75, facing +z), turned 25 deg
    about x through the origin. Exact: the part of the cube on the Sun's side of the array's
    plane, projected along the light onto the plane, clipped by the array's rectangle
    (Sutherland-Hodgman in the plane's coordinates); the lit area and centroid give the array's
    force and torque. The tool (0.125 m elements, 16 rays) is within 1e-3, as for a fixed array."""
    box = [[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    text = "o bus\n" + "".join(f"v {x} {y} {z}\n" for x, y, z in box) + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces)
    text += "o array\nv 0.75 -0.5 0\nv 2.75 -0.5 0\nv 2.75 0.5 0\nv 0.75 0.5 0\nf 9 10 11\nf 9 11 12\n"
    (tmp_path / "bus-array.obj").write_text(text)
    (tmp_path / "c.toml").write_text(
        '[spacecraft]\nmesh = "bus-array.obj"\ncenter_of_mass = [0.0, 0.0, 0.0]\ninertia = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]\n'
        '[materials.cell]\nspecular = 0.3\ndiffuse = 0.3\n[materials.bus]\nspecular = 0.2\ndiffuse = 0.3\n'
        '[groups.bus]\nmaterial = "bus"\n[groups.array]\nmaterial = "cell"\n'
        '[groups.array.hinge]\naxis = [1.0, 0.0, 0.0]\npoint = [0.0, 0.0, 0.0]\nangle = 25.0\n'
        '[models]\naero = false\n[visibility]\nmax_edge = 0.125\n')
    cfg = load_config(tmp_path / "c.toml")
    turn = Rotation.from_euler("x", 25.0, degrees=True).as_matrix()
    u, v, n = turn[:, 0], turn[:, 1], turn[:, 2]
    sun = unit([-1.0, 0.3, 0.7])[0] @ turn.T  # the fixed-array test's light, turned with the array
    above = cube_above_plane(n)
    onto = above - ((above @ n) / (sun @ n))[:, None] * sun
    shadow = np.column_stack([onto @ u, onto @ v])
    shade = clip(shadow[ConvexHull(shadow).vertices], 0.75, 2.75, -0.5, 0.5)
    shade_area, shade_centre = polygon_area_centroid(shade)
    assert 0.1 < shade_area / 2.0 < 0.4
    lit_area = 2.0 - shade_area
    c2 = (2.0 * np.array([1.75, 0.0]) - shade_area * shade_centre) / lit_area
    want_force = plate_force(sun, n, lit_area, 0.3, 0.3)
    want_torque = np.cross(c2[0] * u + c2[1] * v, want_force)

    r = evaluate(build_spacecraft(cfg), from_config(cfg), Cases(sun[None], sun[None], np.array([[0, 0, 1.0]])), ["srp"])
    loads = r.by_model["srp"]
    g = loads.groups.index("array")
    rel = lambda got, want: np.linalg.norm(got - want) / np.linalg.norm(want)
    assert rel(loads.panel_force[0, g], want_force) < 1e-3
    assert rel(loads.panel_torque[0, g], want_torque) < 1e-3


TRACKING = CONFIGS / "box-wing-tracking.toml"


def test_sweep_hinge_axis_equals_runs_at_each_angle(tmp_path):
    cfg = load_config(TRACKING, ["groups.array.hinge.track=none"])
    sweep = angle_grid(np.array([0.0, 40.0]), np.array([0.0, 20.0]))
    table = sweeps.build_table(cfg, sweep, axes={"groups.array.hinge.angle": [0.0, 45.0, 90.0]})
    for k, angle in enumerate((0.0, 45.0, 90.0)):
        one = load_config(TRACKING, ["groups.array.hinge.track=none", f"groups.array.hinge.angle={angle}"])
        r = evaluate(build_spacecraft(one), from_config(one), Cases(*(np.asarray(table[v].values.reshape(-1, 3))
                                                                        for v in ("flow_B", "sun_B", "nadir_B"))), ["aero", "srp", "gravity_gradient"])
        got = table["torque_srp"].values[k].reshape(-1, 3)
        np.testing.assert_allclose(got, r.by_model["srp"].torque, rtol=1e-12, atol=1e-12 * np.abs(got).max())
        np.testing.assert_array_equal(table["hinge_angle_array"].values[k], angle)
    tracked = sweeps.build_table(load_config(TRACKING), sweep)
    sc = build_spacecraft(load_config(TRACKING))
    np.testing.assert_allclose(tracked["hinge_angle_array"].values.ravel(),
                               articulation.tracking_angle(sc.articulation.hinges[0], tracked["sun_B"].values.reshape(-1, 3)))


def test_orbit_tracks_every_step_and_reads_an_angle_law(tmp_path):
    cfg = load_config(TRACKING)
    sc = build_spacecraft(cfg)
    epoch, times = orbit_budget.parse_epoch("2026-06-21T00:00:00"), np.linspace(0.0, 600.0, 5)
    ds = orbit_budget.simulate(cfg, sc, attitude_laws.law("lvlh"), epoch, times)
    want = articulation.tracking_angle(sc.articulation.hinges[0], ds["sun_body"].values)
    np.testing.assert_allclose(ds["hinge_angle_array"].values, want)
    assert np.ptp(want) > 1.0 and ds["hinge_angle_array"].attrs["units"] == "deg"
    (tmp_path / "law.csv").write_text("t,angle\n0,10\n300,40\n600,-20\n")
    shutil.copy(TRACKING, tmp_path / "t.toml")
    law_cfg = load_config(tmp_path / "t.toml", [f'spacecraft.mesh="{(MESHES / "box-wing.obj").as_posix()}"',
                                                "groups.array.hinge.track=none", 'groups.array.hinge.law="law.csv"'])
    ds = orbit_budget.simulate(law_cfg, build_spacecraft(law_cfg), attitude_laws.law("lvlh"), epoch, times)
    np.testing.assert_allclose(ds["hinge_angle_array"].values, [10.0, 25.0, 40.0, 10.0, -20.0])


def test_run_info_and_view_show_the_hinges(capsys, tmp_path):
    assert main(["run", str(TRACKING), "--sun", "0.5,0,0.8", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["hinge_angles"]["array"] == pytest.approx(-np.degrees(np.arctan2(0.8, 0.5)), abs=1e-9)
    assert "held fixed" in out["hinges"]["mass_properties"]
    assert main(["run", str(TRACKING), "--set", "groups.array.hinge.track=none", "--set", "groups.array.hinge.angle=30"]) == 0
    assert "array 30 deg" in capsys.readouterr().out
    assert main(["info", str(TRACKING)]) == 0
    assert "array+array2: tracks the Sun" in capsys.readouterr().out
    rrd = tmp_path / "v.rrd"
    assert main(["view", str(TRACKING), "--aoa", "0:60:30", "--rrd", str(rrd)]) == 0
    assert rrd.stat().st_size > 0


@pytest.mark.parametrize("sets, message", [
    (["groups.array.hinge.axis=[0,0,0]"], "groups.array.hinge.axis = [0.0, 0.0, 0.0]: a hinge axis needs a non-zero length"),
    (["groups.array2.hinge.follow=\"nosuch\""], "groups.array2.hinge.follow = 'nosuch': no group of that name has a hinge"),
    (["groups.array.hinge.limits=[40,-40]"], "groups.array.hinge.limits = [40, -40]: expected [min, max] with min < max"),
    (["groups.nosuch.hinge.angle=30"], "groups.nosuch: no mesh group 'nosuch'"),
    (["groups.array.hinge.point=[1,2]"], "groups.array.hinge.point = [1, 2]: expected 3 numbers"),
    (["groups.array.hinge.track=\"moon\""], "groups.array.hinge.track = 'moon': expected one of"),
    (["groups.boom.hinge.angle=30"], "groups.boom.hinge.axis: missing"),
    (['groups.array.hinge.parent="nosuch"'], "groups.array.hinge.parent = 'nosuch': no group of that name has a hinge of its own"),
    (['groups.boom.hinge.axis=[1,0,0]', 'groups.boom.hinge.point=[0,0.5,0]', 'groups.boom.hinge.parent="array"',
      'groups.array.hinge.parent="boom"'], "a loop of parents"),
    (['groups.array.hinge.parent="array"'], "groups.array.hinge.parent = 'array': a loop of parents (array -> array)"),
    (['groups.array2.hinge.parent="array"'], "groups.array2.hinge: follow = 'array' takes no other key (got parent)"),
])
def test_bad_hinges_are_one_line_errors(capsys, sets, message):
    code = main(["run", str(TRACKING), *[a for s in sets for a in ("--set", s)]])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err


def test_a_tracking_angle_axis_is_a_one_line_error(capsys, tmp_path):
    code = main(["sweep", str(TRACKING), "--aoa", "0:10:10", "--axis", "groups.array.hinge.angle=0:90:15", "--out", str(tmp_path / "t.nc")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "the hinge tracks" in err[0]


def chain_turned_box_wing(tmp_path, turns):
    """box-wing.obj with each (groups, axis, point, degrees) of `turns` applied in order to those groups' vertices."""
    lines, current = [], None
    for line in (MESHES / "box-wing.obj").read_text().splitlines():
        if line.startswith("o "):
            current = line.split()[1]
        if line.startswith("v "):
            v = np.array([float(x) for x in line.split()[1:4]])
            for groups, axis, point, deg in turns:
                if current in groups:
                    turn = Rotation.from_rotvec(np.radians(deg) * np.asarray(axis, float) / np.linalg.norm(axis))
                    v = turn.apply(v - point) + point
            line = "v " + " ".join(repr(float(x)) for x in v)
        lines.append(line)
    (tmp_path / "turned.obj").write_text("\n".join(lines) + "\n")
    shutil.copy(MESHES / "box-wing.mtl", tmp_path / "box-wing.mtl")
    return tmp_path / "turned.obj"


# A boom turned about its own line, and the array on it flipped about an axis across the boom, through its middle
# (as meshed). (A boom tilted at its root would push into the bus: elements against another part are found as meshed.)
BOOM = ([0.0, 1.0, 0.0], [0.0, 0.0, 0.0])
ARRAY = ([1.0, 0.0, 0.0], [0.0, 2.0, 0.0])
CHAIN = (f"\n[groups.boom.hinge]\naxis = {BOOM[0]}\npoint = {BOOM[1]}\nangle = 20.0\n"
         f"\n[groups.array.hinge]\nparent = \"boom\"\naxis = {ARRAY[0]}\npoint = {ARRAY[1]}\nangle = 40.0\n")


def test_chained_hinges_equal_the_mesh_turned_beforehand(tmp_path):
    """The array turned 40 deg about its axis across the boom, then boom and array 20 deg about the boom line: aero and
    SRP of the moving panels to 1e-12, of the whole to 1e-6 (the fixed boom2's SRP differs by 5e-7: a ray that grazes
    it, cast in float32 from scene coordinates whose origin, the middle of the bounding box, moved with the parts),
    and with the masses following the parts the centre of mass and inertia of that mesh."""
    mesh = chain_turned_box_wing(tmp_path, [(("array",), *ARRAY, 40.0), (("boom", "array"), *BOOM, 20.0)])
    turned = box_wing_config(tmp_path, mesh, name="turned.toml")
    chained = box_wing_config(tmp_path, MESHES / "box-wing.obj", CHAIN, name="chained.toml")
    want = evaluate(build_spacecraft(turned), from_config(turned), CASES, ["aero", "srp"], keep_elements=True)
    got = evaluate(build_spacecraft(chained), from_config(chained), CASES, ["aero", "srp"])
    lit = want.lit_fraction["sun"]
    assert ((lit > 0) & (lit < 1)).sum() > 20  # the bus shades the turned array partly
    moving = [want.by_model["aero"].groups.index(g) for g in ("boom", "array")]
    for m in ("aero", "srp"):
        for key in ("panel_force", "panel_torque"):
            a, b = getattr(want.by_model[m], key), getattr(got.by_model[m], key)
            assert np.abs(a - b)[:, moving].max() <= 1e-12 * np.abs(a).max()
            assert np.abs(a - b).max() <= 1e-6 * np.abs(a).max()
    # Mass properties from the mesh: the boom 5 kg, the array 20 kg of the 500, moving with the parts.
    base = BOX_WING.replace("center_of_mass = [0.0, 0.0, 0.0]\n", "").replace(
        "inertia = [[420.0, 0.0, 0.0], [0.0, 180.0, 0.0], [0.0, 0.0, 480.0]]\n", "")
    base = base.replace('back_material = "cfrp"\n', 'back_material = "cfrp"\nmass = 20.0\n', 1) + '\n[groups.boom]\nmass = 5.0\n'
    turned = build_spacecraft(box_wing_config(tmp_path, mesh, name="turned_m.toml", base=base))
    cfg = box_wing_config(tmp_path, MESHES / "box-wing.obj", CHAIN, name="chained_m.toml", base=base)
    cfg.data["spacecraft"]["com_follows_parts"] = True
    posed = articulation.posed(build_spacecraft(cfg), (20.0, 40.0))
    np.testing.assert_allclose(posed.center_of_mass, turned.center_of_mass, rtol=0, atol=1e-12)
    np.testing.assert_allclose(posed.inertia, turned.inertia, rtol=0, atol=1e-12 * np.abs(turned.inertia).max())


def test_a_tracking_array_on_a_turned_boom_tracks_about_the_turned_axis(tmp_path):
    """A boom tilted 20 deg about x at its root, the array on it tracking the Sun about the boom line: the array's
    normal lands on the Sun's projection on the plane normal to the boom line as the boom turned it."""
    tilt, line = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]
    hinge = (f"\n[groups.boom.hinge]\naxis = {tilt}\npoint = [0.0, 0.5, 0.0]\nangle = 20.0\n"
             f"\n[groups.array.hinge]\nparent = \"boom\"\naxis = {line}\npoint = [0.0, 0.0, 0.0]\ntrack = \"sun\"\n")
    cfg = box_wing_config(tmp_path, MESHES / "box-wing.obj", hinge, name="tracking.toml")
    sc = build_spacecraft(cfg)
    sun = unit(np.random.default_rng(3).normal(size=(8, 3)))
    result = evaluate(sc, from_config(cfg), Cases(sun, sun, np.tile([0, 0, 1.0], (len(sun), 1))), ["srp"])
    np.testing.assert_array_equal(result.hinge_angles["boom"], 20.0)
    axis = Rotation.from_rotvec(np.radians(20.0) * np.array(tilt)).apply(line)  # the boom line, turned
    array = np.flatnonzero(sc.surface.group == sc.surface.group_names.index("array"))
    for s, phi in zip(sun, result.hinge_angles["array"]):
        posed = articulation.posed(sc, (20.0, phi))
        front = array[~sc.back[array]]
        n = posed.surface.normals[front]
        s_perp = s - (s @ axis) * axis
        np.testing.assert_allclose(n, np.tile(s_perp / np.linalg.norm(s_perp), (len(n), 1)), atol=1e-12)


def test_orbit_and_view_carry_a_tracking_array_on_a_turned_boom(tmp_path):
    """Through `orbit`, the chained array's angle each step is the tracking angle of the Sun in the boom's turned
    frame (the boom tilted 20 deg about x: the Sun carried back by R^T); `view` draws the chain."""
    tilt = np.array([1.0, 0.0, 0.0])
    hinge = ("\n[groups.boom.hinge]\naxis = [1.0, 0.0, 0.0]\npoint = [0.0, 0.5, 0.0]\nangle = 20.0\n"
             "\n[groups.array.hinge]\nparent = \"boom\"\naxis = [0.0, 1.0, 0.0]\npoint = [0.0, 0.0, 0.0]\ntrack = \"sun\"\n")
    cfg = box_wing_config(tmp_path, MESHES / "box-wing.obj", hinge, name="chain.toml")
    sc = build_spacecraft(cfg)
    epoch, times = orbit_budget.parse_epoch("2026-06-21T00:00:00"), np.linspace(0.0, 600.0, 5)
    ds = orbit_budget.simulate(cfg, sc, attitude_laws.law("lvlh"), epoch, times)
    turn = Rotation.from_rotvec(np.radians(20.0) * tilt).as_matrix()
    array = next(h for h in sc.articulation.hinges if h.name == "array")
    want = articulation.tracking_angle(array, ds["sun_body"].values @ turn)  # rows: R^T sun
    np.testing.assert_allclose(ds["hinge_angle_array"].values, want, atol=1e-9)
    np.testing.assert_array_equal(ds["hinge_angle_boom"].values, 20.0)
    assert np.ptp(want) > 1.0
    rrd = tmp_path / "v.rrd"
    assert main(["view", str(tmp_path / "chain.toml"), "--aoa", "0:60:30", "--rrd", str(rrd), "--quiet"]) == 0
    assert rrd.stat().st_size > 0
