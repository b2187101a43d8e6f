"""SRP with multiple reflections (`models.bounces`): closed forms, bookkeeping, the single-bounce limit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from disturb.analysis import Cases, evaluate
from disturb.config import load_config
from disturb.environment import from_config
from disturb.materials import Material, MaterialArrays
from disturb.models import bounces, radiation
from disturb.models.radiation import diffuse_recoil, isothermal_absorptance
from disturb.raytrace import TraceSettings
from disturb.spacecraft import build_spacecraft
from disturb.visibility import sample_weights

from .conftest import CONFIGS
from .scenes import dihedral, quad, scene

BISECTOR = np.array([[1.0, 0.0, 0.0]])


@pytest.fixture(scope="module")
def cubesat():
    config = load_config(CONFIGS / "cubesat-3u.toml")
    return config, build_spacecraft(config)


def oblique_cases(n: int = 3) -> Cases:
    """Sun directions that light the panels partly behind the bus (partly lit elements)."""
    d = np.array([[1.0, 0.4, 0.7], [0.3, -0.8, 0.5], [-0.6, 0.2, 0.9]])[:n]
    d /= np.linalg.norm(d, axis=1)[:, None]
    return Cases(d, d, np.tile([0.0, 0.0, 1.0], (n, 1)))


def test_ray_law_on_the_primary_rays_is_the_single_bounce_model(cubesat):
    """`bounce_kernels.settle` applied to the lit sample rays gives the seed's (4.23)-(4.25) on every
    element, force and moment: to 2e-7, the rounding of the float32 rays it reads (4e-8 a component)."""
    from disturb.models import bounce_kernels as kernels

    _, sc = cubesat
    s, vis, tracer = sc.surface, sc.visibility, sc.tracer
    d = oblique_cases().sun[0]
    lit = vis.lit(d[None])
    assert len(lit.partial[0]) > 0  # partly lit elements, whose force acts at the lit centroid
    today = radiation.surface_loads(s.areas, s.centroids, sc.material, lit, d[None], 1.0).elements(s.normals, s.centroids)
    front, origins, dirs = vis.rays(d)
    free = ~vis.occluded(origins, dirs)
    element = np.repeat(front, vis.samples)[free]
    points = np.einsum("sv,nvk->nsk", sample_weights(vis.samples), s.triangles[front]).reshape(-1, 3)[free]
    w0 = (s.normals[element] @ d) * s.areas[element] / vis.samples
    # Each ray arrives along -d on its sample point from 1 m towards the Sun (a closest hit at distance 1).
    start = np.ascontiguousarray(points - vis.origin + d, np.float32)
    r = len(w0)
    acc, budget = np.zeros((1, len(s), 6)), np.zeros((1, 5))
    f64 = lambda x: np.ascontiguousarray(x, np.float64)
    nothing = lambda dtype, *shape: np.zeros((0, *shape), dtype)
    out = (nothing(np.float32, 3), nothing(np.float32, 3), nothing(float), nothing(float), nothing(np.int64),
           nothing(np.int32))
    planes = np.zeros(len(tracer.normals), np.int32)  # no ray is written (`last`): any box
    kernels.settle(0, np.ascontiguousarray(tracer.blocker_of[element], np.int32), np.ones(r, np.float32), start,
                   np.ascontiguousarray(np.broadcast_to(-d, (r, 3)), np.float32), w0, w0, np.zeros(r, np.int32), True, 0.0,
                   vis.offset, f64(vis.origin), np.arange(len(tracer.normals)), f64(tracer.normals), np.ascontiguousarray(tracer.front, np.int64),
                   np.ascontiguousarray(tracer.rear, np.int64), planes, planes, f64(sc.material.specular),
                   f64(sc.material.diffuse),
                   f64(sc.material.absorbed), f64(isothermal_absorptance(sc.material)), f64(diffuse_recoil(sc.material)),
                   np.arange(len(s)), nothing(np.float32, 3, 3), np.zeros((1, 4), np.uint64), acc, np.zeros(1, np.int64),
                   budget, np.zeros(1, np.int64), *out, 0)
    scale = np.abs(today.force).max()
    assert np.abs(acc[0, :, :3] - today.force[0]).max() < 2e-7 * scale
    assert np.abs(acc[0, :, 3:] - today.moment[0]).max() < 2e-7 * scale * s.scale
    assert budget[0, kernels.ABSORBED] == pytest.approx(np.sum(w0 * sc.material.absorbed[element]), rel=1e-12)


def test_one_bounce_is_todays_model_bit_for_bit(cubesat):
    config, sc = cubesat
    env, cases = from_config(config), oblique_cases()
    default = evaluate(sc, env, cases, ["srp"])
    one = evaluate(sc, env, cases, ["srp"], tracing=TraceSettings(bounces=1, diffuse_rays=7))
    assert np.array_equal(default.by_model["srp"].force, one.by_model["srp"].force)
    assert np.array_equal(default.by_model["srp"].torque, one.by_model["srp"].torque)


@pytest.mark.parametrize("n, factor", [(1, 1.0), (2, 2.0), (3, 2.0)])
def test_mirror_dihedral_retro_reflects_after_two_bounces(n, factor):
    """Two perfect mirrors at 90 degrees lit along the bisector: sqrt(2) p A with one bounce, 2 sqrt(2) p A from two on."""
    sc = dihedral(side=1.0, height=0.5)
    material = sc.material(specular=1.0, diffuse=0.0, absorbed=0.0)
    lit = sc.tracer.visibility.lit(BISECTOR)
    primary = radiation.surface_loads(sc.areas, sc.centroids, material, lit, BISECTOR, 1.0)
    extra, budget = bounces.secondary_loads(sc.tracer, sc.normals, sc.areas, material, BISECTOR, np.ones(1), TraceSettings(bounces=n))
    force = primary.elements(sc.normals, sc.centroids).force.sum(axis=(0, 1)) + extra.force.sum(axis=(0, 1))
    area = 0.5  # each mirror
    assert force == pytest.approx([-factor * np.sqrt(2.0) * area, 0.0, 0.0], rel=1e-9, abs=1e-12)
    assert budget[0].incident == pytest.approx(np.sqrt(2.0) * area, rel=1e-12)


def test_half_absorbing_dihedral_absorbs_three_quarters():
    """Mirrors absorbing half: the first hit absorbs I/2, the second I/4, and I/4 leaves; absorbed + escaped = incident."""
    sc = dihedral()
    material = sc.material(specular=0.5, diffuse=0.0, absorbed=0.5)
    _, (budget,) = bounces.secondary_loads(sc.tracer, sc.normals, sc.areas, material, BISECTOR, np.ones(1), TraceSettings(bounces=4))
    assert budget.absorbed == pytest.approx(0.75 * budget.incident, rel=1e-12)
    assert budget.escaped == pytest.approx(0.25 * budget.incident, rel=1e-12)


def perpendicular_view_factor(w: float, h: float) -> float:
    """View factor from a w x 1 rectangle to an h x 1 rectangle at 90 degrees to it along their common edge of
    length 1 (Hottel; Howell's catalogue of configuration factors, C-14)."""
    r = np.hypot(w, h)
    log = np.log((1 + w * w) * (1 + h * h) / (1 + r * r) * (w * w * (1 + r * r) / ((1 + w * w) * r * r)) ** (w * w)
                 * (h * h * (1 + r * r) / ((1 + h * h) * r * r)) ** (h * h))
    return (w * np.arctan(1 / w) + h * np.arctan(1 / h) - r * np.arctan(1 / r) + log / 4) / (np.pi * w)


def test_lambertian_plate_sends_its_view_factor_to_a_black_plate_beside_it():
    """A white Lambertian square lit along its normal beside a black square at 90 degrees (unlit: the light runs along
    it): what the black one absorbs is the incident power times the view factor between them, 0.20004 (Hottel),
    within 4 standard errors of the Monte Carlo fraction (binomial, about 0.4 %); the escaped rest closes the budget.
    A uniform instead of a cosine-weighted re-emission sends 0.222 there (25 standard errors off, checked): this
    tests the diffuse rays' law."""
    cells = 10
    white, black = [], []
    step = 1.0 / cells
    for i in range(cells):
        for j in range(cells):
            white += quad([i * step, j * step, 0], [step, 0, 0], [0, step, 0], [0, 0, 1])
            black += quad([i * step, 0, j * step], [step, 0, 0], [0, 0, step], [0, 1, 0])
    sc = scene(np.array(white + black))
    material = MaterialArrays.from_materials([Material(specular=0.0, diffuse=1.0, absorbed=0.0),
                                              Material(specular=0.0, diffuse=0.0, absorbed=1.0)],
                                             np.repeat([0, 1], len(white)))
    rays = 64
    _, (budget,) = bounces.secondary_loads(sc.tracer, sc.normals, sc.areas, material, np.array([[0.0, 0.0, 1.0]]),
                                           np.ones(1), TraceSettings(bounces=2, diffuse_rays=rays))
    f = perpendicular_view_factor(1.0, 1.0)
    assert f == pytest.approx(0.20004, abs=1e-5)
    assert budget.incident == pytest.approx(1.0, rel=1e-12)
    se = np.sqrt(f * (1 - f) / (len(white) * sc.tracer.visibility.samples * rays))
    assert abs(budget.absorbed / budget.incident - f) < 4 * se
    assert budget.absorbed + budget.escaped == pytest.approx(budget.incident, rel=1e-12)


@pytest.mark.parametrize("n, taken", [(1, 0.5), (2, 0.75), (4, 0.75)])
def test_isothermal_body_emits_what_bounced_light_leaves_on_it(n, taken):
    """Half-absorbing mirrors that form the isothermal body, lit along the bisector: the first hit absorbs I/2, the
    second I/4 more; the body emits all it absorbs, 2/3 of that momentum flux along each face's normal at its centre:
    with the faces' normals (h, +-h, 0) and centres (h/2, -+h/2, 1/2) (h = sqrt(1/2)), force -(2/3) Q h x and moment
    about the origin -(Q/3) h y, where Q = taken I and I = sqrt(2) p A (A = 1 m^2 a face)."""
    sc = dihedral()
    optics = dict(specular=0.5, diffuse=0.0, absorbed=0.5, emissivity=0.8)
    lit = sc.tracer.visibility.lit(BISECTOR)
    loads, budgets = {}, {}
    for kind in ("none", "isothermal"):
        material = sc.material(reemission=kind, **optics)
        primary = radiation.surface_loads(sc.areas, sc.centroids, material, lit, BISECTOR, 1.0).elements(sc.normals, sc.centroids)
        extra, (budgets[kind],) = bounces.secondary_loads(sc.tracer, sc.normals, sc.areas, material, BISECTOR, np.ones(1),
                                                          TraceSettings(bounces=n))
        loads[kind] = (primary.force.sum(axis=(0, 1)) + extra.force.sum(axis=(0, 1)),
                       primary.moment.sum(axis=(0, 1)) + extra.moment.sum(axis=(0, 1)))
    h, incident = np.sqrt(0.5), budgets["none"].incident
    assert incident == pytest.approx(np.sqrt(2.0), rel=1e-12)
    assert budgets["isothermal"].isothermal == pytest.approx((taken - 0.5) * incident, rel=1e-12, abs=1e-15)
    q = taken * incident
    assert loads["isothermal"][0] - loads["none"][0] == pytest.approx([-(2.0 / 3.0) * q * h, 0.0, 0.0], rel=1e-9, abs=1e-12)
    assert loads["isothermal"][1] - loads["none"][1] == pytest.approx([0.0, -q * h / 3.0, 0.0], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("min_power", [0.0, 0.05])
def test_energy_bookkeeping_closes_on_the_cubesat(cubesat, min_power):
    """Absorbed + escaped = incident to 1e-9 with specular and diffuse bounces, with and without the power cut-off."""
    config, sc = cubesat
    s = sc.surface
    cases = oblique_cases()
    settings = TraceSettings(bounces=3, diffuse_rays=4, min_power=min_power)
    extra, budgets = bounces.secondary_loads(sc.tracer, s.normals, s.areas, sc.material, cases.sun, np.ones(3), settings)
    for b in budgets:
        assert b.absorbed + b.escaped == pytest.approx(b.incident, rel=1e-9)
        assert (b.cut > 0) == (min_power > 0)
    assert np.abs(extra.force).sum() > 0  # light reflected by the panels lands on the bus, and back


def test_bounced_light_shows_in_the_element_loads(cubesat):
    """With bounces the per-element loads carry the secondary deposits and still sum to the totals."""
    config, sc = cubesat
    env, cases = from_config(config), oblique_cases(1)
    one = evaluate(sc, env, cases, ["srp"], keep_elements=True)
    three = evaluate(sc, env, cases, ["srp"], keep_elements=True, tracing=TraceSettings(bounces=3))
    el = three.elements["srp"]
    assert np.allclose(el.force.sum(axis=1), three.by_model["srp"].force, rtol=1e-12, atol=0)
    torque = el.moment.sum(axis=1) - np.cross(sc.center_of_mass, el.force.sum(axis=1))
    assert np.allclose(torque, three.by_model["srp"].torque, rtol=1e-10, atol=1e-22)
    changed = np.linalg.norm(el.force - one.elements["srp"].force, axis=-1)[0] > 0
    # Secondary light lands also on elements the Sun does not see directly.
    assert (changed & (one.lit_fraction["sun"][0] == 0)).any()
    difference = np.linalg.norm(three.by_model["srp"].force - one.by_model["srp"].force) / np.linalg.norm(one.by_model["srp"].force)
    assert 1e-4 < difference < 0.1


def test_hinged_array_reflects_as_the_mesh_turned_beforehand(tmp_path):
    """With the array turned by a hinge, the closest hits go through its posed scene: the light bounced
    between bus and array (and TPMC's drag) equal those of the mesh turned beforehand."""
    from .test_articulation import CASES, MESHES, box_wing_config, rotated_box_wing

    axis, point, deg = [0, 1, 0], [0.3, 0.0, 0.2], 30.0
    turned = box_wing_config(tmp_path, rotated_box_wing(tmp_path, axis, point, deg), name="turned.toml")
    hinged = box_wing_config(tmp_path, MESHES / "box-wing.obj", f"\n[groups.array.hinge]\naxis = {axis}\npoint = {point}\nangle = {deg}\n",
                             name="hinged.toml")
    bounced = TraceSettings(bounces=3)
    secondary = []
    for config in (turned, hinged):
        sc, env = build_spacecraft(config), from_config(config)
        one, three = (evaluate(sc, env, CASES, ["srp"], tracing=t).by_model["srp"].force for t in (None, bounced))
        secondary.append(three - one)
    assert np.abs(secondary[0]).max() > 1e-3 * np.abs(one).max()  # the bus and array see each other
    assert np.abs(secondary[1] - secondary[0]).max() < 0.02 * np.abs(secondary[0]).max()
    tpmc_settings = TraceSettings(aero_method="tpmc", molecules=40_000)
    runs = [evaluate(build_spacecraft(c), from_config(c), CASES[:1], ["aero"], tracing=tpmc_settings) for c in (turned, hinged)]
    drag = [-(r.by_model["aero"].force[0] @ CASES.flow[0]) for r in runs]
    se = [r.standard_error["drag_aero"][0] for r in runs]
    assert abs(drag[1] - drag[0]) < 4 * np.hypot(*se)


def test_tracing_from_the_kept_sample_rays_is_bit_for_bit_the_tracing_that_casts_them(cubesat):
    """`lit(..., keep_free=True)` keeps the results of the rays `Visibility.rays` casts; traced on from them
    (Sun and Earth sample counts) the loads and budgets equal those of casting them again, exactly."""
    _, sc = cubesat
    s, vis = sc.surface, sc.visibility
    d = oblique_cases().sun
    settings = TraceSettings(bounces=3, diffuse_rays=3)
    for samples in (vis.samples, sc.earth_samples):
        lit = vis.lit(d, samples=samples, keep_free=True)
        for i in range(len(d)):
            front, origins, dirs = vis.rays(d[i], samples)
            a, b = np.searchsorted(np.nonzero(lit.cos > 0.0)[0], [i, i + 1])
            assert np.array_equal(lit.free[a * samples : b * samples], ~vis.occluded(origins, dirs))
        cast = bounces.secondary_loads(sc.tracer, s.normals, s.areas, sc.material, d, np.ones(len(d)), settings, samples)
        kept = bounces.secondary_loads(sc.tracer, s.normals, s.areas, sc.material, d, np.ones(len(d)), settings, samples, lit=lit)
        assert np.abs(cast[0].force).max() > 0.0
        assert np.array_equal(cast[0].force, kept[0].force) and np.array_equal(cast[0].moment, kept[0].moment)
        # The same power; only the sample rays are not cast again.
        assert [replace(b, occlusion_rays=0) for b in cast[1]] == kept[1]
        assert sum(b.occlusion_rays for b in cast[1]) == samples * np.count_nonzero(lit.cos > 0.0)


def test_rays_depend_on_neither_the_threads_nor_the_parts_nor_the_other_sources(monkeypatch):
    """The first reflections run in parts on every thread, each lit element drawing from a generator of its own, and
    the later ones in order: one, two or three threads, parts of 2,048 or 64 elements, a direction traced alone or
    with others give the same loads, bit for bit, and the same budgets (to the order of their sums' terms)."""
    d = oblique_cases().sun
    settings = TraceSettings(bounces=3, diffuse_rays=4)
    runs = {}
    for threads, part in ((1, 2048), (2, 64), (3, 64)):
        sc = build_spacecraft(load_config(CONFIGS / "cubesat-3u.toml", [f"visibility.threads={threads}"]))
        s = sc.surface
        monkeypatch.setattr(bounces, "ELEMENTS", part)
        runs[threads, part] = bounces.secondary_loads(sc.tracer, s.normals, s.areas, sc.material, d, np.ones(len(d)), settings)
    assert len(np.flatnonzero(s.normals @ d[0] > 0)) > 2 * 64  # several parts
    (loads, budgets), others = runs[1, 2048], list(runs.values())[1:]
    assert np.abs(loads.force).max() > 0.0
    for other, other_budgets in others:
        assert np.array_equal(loads.force, other.force) and np.array_equal(loads.moment, other.moment)
        for a, b in zip(budgets, other_budgets):
            assert a.closest_rays == b.closest_rays
            assert a.absorbed == pytest.approx(b.absorbed, rel=1e-13) and a.escaped == pytest.approx(b.escaped, rel=1e-13)
    alone, _ = bounces.secondary_loads(sc.tracer, s.normals, s.areas, sc.material, d[1:2], np.ones(1), settings)
    assert np.array_equal(alone.force[0], loads.force[1]) and np.array_equal(alone.moment[0], loads.moment[1])


def test_a_source_in_blocks_keeps_its_memory_bounded_and_its_numbers_thread_free(monkeypatch):
    """A source's lit elements travel in blocks of at most `FIRST_RAYS` first-reflection rays, each with a generator of
    its own: in blocks of 19 elements (20,000 rays) the loads still do not depend on the threads (bit for bit), the power
    closes (absorbed + escaped = incident to 1e-12), the ray buffers stay within a block's size, and the loads equal
    those traced in one block within the Monte Carlo noise (5 % of the bounced light, 64 diffuse rays)."""
    d = oblique_cases().sun[:1]
    settings = TraceSettings(bounces=3, diffuse_rays=64)
    whole, runs, default = None, [], bounces.FIRST_RAYS
    for threads, first in ((1, default), (1, 20_000), (2, 20_000)):
        sc = build_spacecraft(load_config(CONFIGS / "cubesat-3u.toml", [f"visibility.threads={threads}"]))
        s = sc.surface
        monkeypatch.setattr(bounces, "FIRST_RAYS", first)
        monkeypatch.setattr(bounces, "_KEPT", [])
        loads, (budget,) = bounces.secondary_loads(sc.tracer, s.normals, s.areas, sc.material, d, np.ones(1), settings)
        assert budget.absorbed + budget.escaped == pytest.approx(budget.incident, rel=1e-12)
        kept = bounces._KEPT[0]
        if first < default:
            assert len(kept[0][0]) + len(kept[1][0]) <= 3 * first  # a block's first rays, the next level's twice
            runs.append(loads)
        else:
            whole = loads
    assert np.array_equal(runs[0].force, runs[1].force) and np.array_equal(runs[0].moment, runs[1].moment)
    total = lambda x: x.force.sum(axis=(0, 1))
    assert np.linalg.norm(total(runs[0]) - total(whole)) < 0.05 * np.linalg.norm(total(whole))


def test_rays_that_multiply_level_after_level_stop_with_a_clear_error(monkeypatch):
    """Half-specular, half-diffuse plates facing each other across a narrow slot, `min_power = 0`: each hit reflects two
    rays and most hit again, so the rays multiply level after level; past `MAX_LEVEL_RAYS` the tracing stops with an
    error naming the settings to change, not a memory error. With the default `min_power` the same slot runs."""
    from disturb.errors import DisturbError

    slot = np.array(quad([0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]) + quad([0, 0, 0.05], [1, 0, 0], [0, 1, 0], [0, 0, -1]))
    sc = scene(slot, two_sided=True)
    material = sc.material(specular=0.5, diffuse=0.5, absorbed=0.0)
    sun = np.array([[1.0, 0.0, 0.1]]) / np.linalg.norm([1.0, 0.0, 0.1])  # into the slot, onto half the lower plate
    monkeypatch.setattr(bounces, "MAX_LEVEL_RAYS", 20_000)
    with pytest.raises(DisturbError, match=r"radiation.bounces = 30: the light reflected \d+ times would need up to .* raise "
                                           r"radiation.min_power \(now 0\)"):
        bounces.secondary_loads(sc.tracer, sc.normals, sc.areas, material, sun, np.ones(1),
                                TraceSettings(bounces=30, min_power=0.0))
    _, (budget,) = bounces.secondary_loads(sc.tracer, sc.normals, sc.areas, material, sun, np.ones(1),
                                           TraceSettings(bounces=30, diffuse_rays=1, min_power=0.05))
    assert budget.absorbed + budget.escaped == pytest.approx(budget.incident, rel=1e-12)
