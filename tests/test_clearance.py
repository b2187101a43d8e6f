"""The boxes in front of faces (`clearance`) that let TPMC's molecules leave without asking Embree: the slab test
against exact arithmetic, the boxes of closed forms, and the molecules' numbers the same bit for bit as when every
ray is traced, with Embree finding nothing on any ray the boxes let go."""

from __future__ import annotations

import inspect
import time
from fractions import Fraction

import numpy as np
import pytest
import trimesh
from numba import njit

from disturb import articulation, clearance
from disturb.analysis import Cases, evaluate
from disturb.config import load_config
from disturb.environment import from_config
from disturb.models import molecules
from disturb.raytrace import CLEAR, TraceSettings
from disturb.spacecraft import build_spacecraft

from .conftest import CONFIGS
from .scenes import quad, scene


def exact_misses(box, o, d) -> bool:
    """Whether the ray o + t d, t >= 0, misses the box (low, high corners), in exact rational arithmetic."""
    near, far = Fraction(0), None
    for a in range(3):
        lo, hi, oa, da = (Fraction(float(x)) for x in (box[a], box[3 + a], o[a], d[a]))
        if da == 0:
            if oa < lo or oa > hi:
                return True
            continue
        t1, t2 = sorted(((lo - oa) / da, (hi - oa) / da))
        near, far = max(near, t1), t2 if far is None else min(far, t2)
    return far is not None and near > far


def test_the_slab_test_is_exact_arithmetics(rng=np.random.default_rng(5)):
    """Random boxes and rays, a third with a zero direction component (the division-free path), origins inside and
    outside, and empty boxes: `misses` answers as exact arithmetic does on every one, and both answers occur."""
    n = 3000
    lo = rng.uniform(-1, 1, (n, 3))
    boxes = np.c_[lo, lo + rng.uniform(0.01, 1, (n, 3))]
    o, d = rng.uniform(-2, 2, (n, 3)), rng.normal(size=(n, 3))
    inside = boxes[:, :3] + rng.random((n, 3)) * (boxes[:, 3:] - boxes[:, :3])
    d[::2] = (inside - o)[::2]  # half aimed at a point of the box
    boxes[::50, :3], boxes[::50, 3:] = np.inf, -np.inf
    d[::3, rng.integers(0, 3)] = 0.0
    d[1::7, :2] = 0.0
    got = np.array([compiled_misses(boxes, i, *o[i], *d[i]) for i in range(n)])
    want = np.array([b[0] > b[3] or exact_misses(b, oi, di) for b, oi, di in zip(boxes, o, d)])
    assert np.array_equal(got, want)
    assert 0.2 < got.mean() < 0.9


@njit
def compiled_misses(boxes, plane, ox, oy, oz, dx, dy, dz):
    """`clearance.misses`, inlined in a compiled caller as `molecules.trace` and `closest_compiled.run` inline it."""
    return clearance.misses(boxes, plane, ox, oy, oz, dx, dy, dz)


def box_of(tracer, normal, point):
    """The box `tracer.clearance` keeps in front of the plane of unit `normal` through `point`."""
    b = tracer.blocker_of_hit
    levels = np.r_[tracer.planes[b], -tracer.planes[b]]
    normals = np.r_[tracer.normals[b], -tracer.normals[b]]
    match = np.flatnonzero(np.all(np.abs(normals - normal) < 1e-9, axis=1) & (np.abs(levels - np.dot(normal, point)) < 1e-9))
    assert len(match)
    return tracer.clearance.boxes[tracer.clearance.plane[match[0]]]


def test_nothing_lies_in_front_of_a_cubes_faces_and_all_of_it_behind():
    """A closed unit cube: in front of each face nothing (an empty box), behind it the whole cube (padded by the
    rays' offset)."""
    cube = scene(trimesh.creation.box(extents=[1.0, 1.0, 1.0]).triangles, closed=True)
    tracer, pad = cube.tracer, cube.tracer.offset
    centre = cube.tracer.visibility.hit_triangles().reshape(-1, 3).mean(axis=0)
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            point = centre + 0.5 * n
            front, behind = box_of(tracer, n, point), box_of(tracer, -n, point)
            assert front[0] > front[3]
            assert np.allclose(behind, np.r_[centre - 0.5 - pad, centre + 0.5 + pad], atol=1e-6)


def test_in_front_of_a_plate_is_the_plate_facing_it():
    """Two parallel 1 x 1 m plates at z = 0 and z = 1, the upper shifted by 0.5 in x: in front of the lower plate's
    upper face the upper plate's own box, padded; in front of its lower face nothing."""
    lower = quad([0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1])
    upper = quad([0.5, 0, 1], [1, 0, 0], [0, 1, 0], [0, 0, -1])
    sc = scene(np.array(lower + upper), two_sided=True)
    tracer, pad = sc.tracer, sc.tracer.offset
    origin = tracer.origin
    up = box_of(tracer, np.array([0.0, 0.0, 1.0]), np.zeros(3) - origin)
    assert np.allclose(up, np.r_[np.array([0.5, 0, 1]) - origin - pad, np.array([1.5, 1, 1]) - origin + pad], atol=1e-6)
    down = box_of(tracer, np.array([0.0, 0.0, -1.0]), np.zeros(3) - origin)
    assert down[0] > down[3]


def test_a_spent_budget_boxes_the_rest_by_the_whole_scene(monkeypatch):
    """With no budget left every plane is boxed by the whole scene, padded: no ray leaves without Embree."""
    monkeypatch.setattr(clearance, "WORK", 0)
    sc = scene(trimesh.creation.box(extents=[1.0, 2.0, 3.0]).triangles, closed=True)
    boxes = sc.tracer.clearance.boxes
    corners = sc.tracer.visibility.hit_triangles().reshape(-1, 3)
    whole = np.r_[corners.min(axis=0) - sc.tracer.offset, corners.max(axis=0) + sc.tracer.offset]
    assert np.allclose(boxes, whole[None], atol=1e-12)


def noted_rays(run):
    """(`run()`, every ray of its molecules as noted by `molecules.trace` (origin, direction float32) and whether
    Embree was asked for it): `molecules.run_round` called with room for each stream's rays, shared by the threads
    of a round, read stream by stream once its lead thread has added them up."""
    rays, real = [], molecules.run_round
    names = list(inspect.signature(real.py_func).parameters)
    rooms = {}

    def noting(*args):
        given = dict(zip(names, args))
        sizes, meta = given["sizes"], given["meta"]
        room = rooms.setdefault((given["root"].tobytes(), given["key"]),
                                np.empty((len(sizes), 12 * int(sizes.max()), 7), np.float32))
        out = real(*args, room)
        if given["lead"]:
            while not given["done"].all():  # streams the lead stopped waiting for (`tpmc.SPINS`) end on their threads
                time.sleep(0)
            assert np.all(meta[: len(sizes), 2] <= room.shape[1])
            rays.extend(room[i, : meta[i, 2]] for i in range(len(sizes)))
        return out

    molecules.run_round = noting
    try:
        out = run()
    finally:
        molecules.run_round = real
    rays = np.concatenate(rays)
    return out, rays[:, :3].copy(), rays[:, 3:6].copy(), rays[:, 6] > 0


FLOWS = np.array([[1.0, 0.0, 0.0], [0.8, 0.6, 0.0], [0.6, 0.0, 0.8], [0.0, 1.0, 0.0], [0.3, -0.4, 0.866]])


@pytest.mark.parametrize("name", ["cubesat-3u.toml", "box-wing-tracking.toml", "l-shape.toml"])
def test_molecules_are_the_same_as_with_every_ray_traced_and_embree_meets_nothing_they_skip(monkeypatch, name):
    """On the CubeSat (deployed panels), the box-wing whose arrays track the Sun (posed moving parts) and the
    L-shape, at five attitudes: TPMC's loads, standard errors and per-element loads equal bit for bit those with
    every ray traced (`WORK = 0`); Embree, asked for every ray the boxes let go, meets nothing on any of them; and
    on the CubeSat most rays are let go (its ram face sees only the panel below it, its top nothing)."""
    config = load_config(CONFIGS / name)
    env = from_config(config)
    flows = FLOWS / np.linalg.norm(FLOWS, axis=1)[:, None]
    cases = Cases(flows, np.roll(flows, 1, axis=0), np.tile([0.0, 0.0, 1.0], (len(flows), 1)))
    settings = TraceSettings(aero_method="tpmc", molecules=20_000)

    def both():
        sc = build_spacecraft(config)
        return evaluate(sc, env, cases, ["aero"], keep_elements=True, tracing=settings)

    skipping, o, d, asked = noted_rays(both)
    assert not asked.all()
    config_sc = build_spacecraft(config)
    if config_sc.articulation is None:  # the rays of one scene: ask Embree for those let go
        assert np.all(config_sc.tracer.hits(o[~asked], d[~asked]) < 0)
    monkeypatch.setattr(clearance, "WORK", 0)
    traced, _, _, every = noted_rays(both)
    assert every.all() and len(every) == len(asked)
    for key in ("aero",):
        assert np.array_equal(skipping.by_model[key].force, traced.by_model[key].force)
        assert np.array_equal(skipping.by_model[key].torque, traced.by_model[key].torque)
        assert np.array_equal(skipping.elements[key].force, traced.elements[key].force)
    for key, value in skipping.standard_error.items():
        assert np.array_equal(value, traced.standard_error[key])
    if name == "cubesat-3u.toml":
        assert asked.mean() < 0.25


def test_a_posed_part_has_the_boxes_of_where_it_is():
    """The box-wing's Sun-tracking arrays turned: each pose's boxes hold its blockers where they are, so that Embree
    on that pose's scene meets nothing along any ray its boxes let go (rays leaving random points of the faces)."""
    sc = build_spacecraft(load_config(CONFIGS / "box-wing-tracking.toml"))
    suns = np.array([[1.0, 0.0, 0.0], [0.0, 0.6, 0.8], [-0.5, 0.5, 0.7071]])
    suns /= np.linalg.norm(suns, axis=1)[:, None]
    angles = sc.articulation.angles(Cases(np.tile([1.0, 0.0, 0.0], (3, 1)), suns, np.tile([0.0, 0.0, 1.0], (3, 1))))
    assert len(np.unique(np.round(angles, 6), axis=0)) == 3
    rng = np.random.default_rng(2)
    for pose in angles:
        tracer = articulation.posed(sc, pose).tracer
        table = tracer.sides[0]
        k = rng.integers(0, len(table), 4000)
        r1, r2 = rng.random((2, len(k)))
        flip = r1 + r2 > 1
        r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
        n = table[k, :3]
        p = table[k, 3:6] + r1[:, None] * table[k, 6:9] + r2[:, None] * table[k, 9:12] + tracer.offset * n
        d = rng.normal(size=(len(k), 3))
        d *= np.sign(np.einsum("ij,ij->i", d, n))[:, None]  # away from the face
        o32, d32 = p.astype(np.float32), d.astype(np.float32)
        let_go = np.array([compiled_misses(tracer.clearance.boxes, int(table[i, CLEAR]), *o, *v)
                           for i, o, v in zip(k, o32.astype(float), d32.astype(float))])
        assert let_go.any() and not let_go.all()
        assert np.all(tracer.hits(o32[let_go], d32[let_go]) < 0)


@pytest.mark.parametrize("name", ["cubesat-3u.toml", "box-wing-tracking.toml"])
def test_bounced_light_is_the_same_as_with_every_ray_traced(monkeypatch, name):
    """SRP, albedo and Earth IR with 3 bounces (2 diffuse rays a reflection) on the CubeSat and on the box-wing whose
    arrays track the Sun (each pose its own boxes), at five attitudes: the loads and the per-element loads equal bit
    for bit those with every reflected ray traced (`WORK = 0`)."""
    config = load_config(CONFIGS / name, ["environment.earth_elements=12"])
    env = from_config(config)
    flows = FLOWS / np.linalg.norm(FLOWS, axis=1)[:, None]
    cases = Cases(flows, np.roll(flows, 2, axis=0), -np.roll(flows, 1, axis=0))
    settings = TraceSettings(bounces=3, diffuse_rays=2, earth_bounces=True)
    run = lambda: evaluate(build_spacecraft(config), env, cases, ["srp", "albedo", "earth_ir"], keep_elements=True,
                           tracing=settings)
    skipping = run()
    monkeypatch.setattr(clearance, "WORK", 0)
    traced = run()
    for key in ("srp", "albedo", "earth_ir"):
        assert np.array_equal(skipping.by_model[key].force, traced.by_model[key].force)
        assert np.array_equal(skipping.by_model[key].torque, traced.by_model[key].torque)
        assert np.array_equal(skipping.elements[key].force, traced.elements[key].force)
    assert skipping.by_model["srp"].force.any()


def test_a_pose_builds_its_boxes_only_for_enough_attitudes():
    """A pose of moving parts is its own tracer (an orbit step each): it builds boxes only when its first call has an
    attitude per `PAYBACK` triangles (the box-wing's 2,056 triangles: 3 attitudes), else traces every ray, and keeps
    that decision; a mesh without moving parts builds them for one attitude."""
    from disturb import raytrace
    from disturb.models import tpmc

    config = load_config(CONFIGS / "box-wing-tracking.toml")
    sc, env = build_spacecraft(config), from_config(config)
    settings = TraceSettings(aero_method="tpmc", molecules=4096)
    flows = FLOWS[:3] / np.linalg.norm(FLOWS[:3], axis=1)[:, None]
    assert 2 * raytrace.PAYBACK < len(sc.tracer.blocker_of_hit) <= 3 * raytrace.PAYBACK
    for angle, count, built in ((10.0, 2, False), (20.0, 3, True)):
        tracer = articulation.posed(sc, [angle]).tracer
        run = tpmc.evaluate(tracer, sc.material, flows[:count], env.stream, settings, sc.center_of_mass)
        assert ("clearance" in tracer.__dict__) == built
        assert (min(r.traced / r.segments for r in run.runs) < 1.0) == built
        # The first call decides for the tracer's life (its tables agree with it): a later, larger call keeps it.
        tpmc.evaluate(tracer, sc.material, flows, env.stream, settings, sc.center_of_mass)
        assert ("clearance" in tracer.__dict__) == built
    rigid = build_spacecraft(load_config(CONFIGS / "cubesat-3u.toml"))
    (run,) = tpmc.evaluate(rigid.tracer, rigid.material, flows[:1], env.stream, settings, rigid.center_of_mass).runs
    assert "clearance" in rigid.tracer.__dict__ and run.traced < run.segments


@pytest.mark.parametrize("name, angles", [("cubesat-3u.toml", None), ("l-shape.toml", None), ("sphere.toml", None),
                                          ("box-wing-tracking.toml", [37.0])])
def test_lit_fractions_with_the_elements_the_boxes_free_are_embrees(monkeypatch, name, angles):
    """`Visibility.lit` with `Tracer.lit_filter` (the elements whose every ray misses the box in front of their face
    lit whole, without a ray) against every ray traced, at 16 directions (random and the axes), 16 and 4 rays an
    element: the same lit fractions, partly lit elements, lit centroids and ray results, bit for bit, on the CubeSat,
    the L-shape (the partial shadow of the closed forms), the sphere and a pose of the box-wing's Sun-tracking
    arrays; and Embree is asked for fewer rays: none on the convex sphere, under a fifth of them on the CubeSat."""
    sc = build_spacecraft(load_config(CONFIGS / name))
    if angles is not None:
        sc = articulation.posed(sc, angles)
    vis = sc.visibility
    rng = np.random.default_rng(8)
    d = np.r_[rng.normal(size=(10, 3)), np.eye(3), -np.eye(3)]
    d /= np.linalg.norm(d, axis=1)[:, None]
    let_go = sc.tracer.lit_filter(len(sc.tracer.blocker_of_hit))  # enough uses that a pose has its boxes
    assert let_go is not None
    asked = []
    real = type(vis)._run
    monkeypatch.setattr(type(vis), "_run", lambda self, o, dd: (asked.append(len(o)), real(self, o, dd))[1])
    for samples in (16, 4):
        every = vis.lit(d, samples=samples, keep_free=True)
        traced = sum(asked)
        asked.clear()
        freed = vis.lit(d, samples=samples, keep_free=True, let_go=let_go)
        assert np.array_equal(freed.fraction, every.fraction) and np.array_equal(freed.free, every.free)
        assert all(np.array_equal(a, b) for a, b in zip(freed.partial, every.partial))
        assert np.array_equal(freed.partial_centroid, every.partial_centroid)
        assert 0.0 < every.fraction.mean() < 1.0
        if name == "sphere.toml":
            assert sum(asked) == 0
        if name == "cubesat-3u.toml":
            assert sum(asked) < 0.2 * traced
        asked.clear()


def test_tpmc_and_bounced_srp_see_the_areas_of_every_ray_traced(monkeypatch):
    """On the CubeSat at five attitudes, the projected areas of a TPMC run with bounced SRP (lit with the boxes) equal
    those with every ray traced, bit for bit: along the flow the panel method's too (along the Sun the bounces light
    the keyed direction, `raytrace.keyed`); and a run that traces nothing makes no tracer (no boxes, no compiled
    loops)."""
    from disturb import raytrace

    config = load_config(CONFIGS / "cubesat-3u.toml")
    env = from_config(config)
    flows = FLOWS / np.linalg.norm(FLOWS, axis=1)[:, None]
    cases = Cases(flows, np.roll(flows, 1, axis=0), np.tile([0.0, 0.0, 1.0], (len(flows), 1)))
    panel_sc = build_spacecraft(config)
    panel = evaluate(panel_sc, env, cases, ["aero", "srp"])
    assert "_tracer" not in panel_sc.__dict__
    settings = TraceSettings(aero_method="tpmc", molecules=2000, bounces=2, diffuse_rays=1)
    traced = lambda: evaluate(build_spacecraft(config), env, cases, ["aero", "srp"], tracing=settings)
    boxed = traced()
    monkeypatch.setattr(raytrace.Tracer, "lit_filter", lambda self, uses: None)
    every = traced()
    assert np.array_equal(boxed.projected_area["flow"], panel.projected_area["flow"])
    for key in ("flow", "sun"):
        assert np.array_equal(boxed.projected_area[key], every.projected_area[key]), key
    assert np.array_equal(boxed.by_model["srp"].force, every.by_model["srp"].force)


def test_a_big_panel_evaluation_lets_the_boxes_light_whole_elements_with_the_same_loads(monkeypatch):
    """Evaluations that trace nothing use the boxes only once the spacecraft's lit rays reach `LIT_BOXES_FROM` (they
    then pay for numba and the boxes): on the CubeSat at five attitudes, aero, SRP, albedo and Earth IR with the
    threshold at one ray (boxes used, a tracer made) equal bit for bit those with the default (no tracer made: too few
    rays); with the threshold between one call's rays and two calls', the second call uses them."""
    from disturb import spacecraft

    config = load_config(CONFIGS / "cubesat-3u.toml", ["environment.earth_elements=12"])
    env = from_config(config)
    flows = FLOWS / np.linalg.norm(FLOWS, axis=1)[:, None]
    cases = Cases(flows, np.roll(flows, 2, axis=0), -np.roll(flows, 1, axis=0))
    models = ["aero", "srp", "albedo", "earth_ir"]
    small = build_spacecraft(config)
    plain = evaluate(small, env, cases, models, keep_elements=True)
    assert "_tracer" not in small.__dict__
    monkeypatch.setattr(spacecraft, "LIT_BOXES_FROM", 1)
    big = build_spacecraft(config)
    boxed = evaluate(big, env, cases, models, keep_elements=True)
    assert "_tracer" in big.__dict__
    for key in models:
        assert np.array_equal(boxed.by_model[key].force, plain.by_model[key].force), key
        assert np.array_equal(boxed.by_model[key].torque, plain.by_model[key].torque), key
        assert np.array_equal(boxed.elements[key].force, plain.elements[key].force), key
    for key in ("flow", "sun"):
        assert np.array_equal(boxed.lit_fraction[key], plain.lit_fraction[key])
        assert np.array_equal(boxed.projected_area[key], plain.projected_area[key])
    monkeypatch.setattr(spacecraft, "LIT_BOXES_FROM", 7 * len(small) * small.samples // 2)  # 5 directions a call
    later = build_spacecraft(config)
    evaluate(later, env, cases, ["aero"])
    assert "_tracer" not in later.__dict__
    again = evaluate(later, env, cases, ["aero"], keep_elements=True)
    assert "_tracer" in later.__dict__
    assert np.array_equal(again.elements["aero"].force, plain.elements["aero"].force)
