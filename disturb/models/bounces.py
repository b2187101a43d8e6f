"""Radiation pressure of reflected light that meets the spacecraft again (multiple bounces).

The single-bounce model (`radiation.surface_loads`, seed 4.23-4.25) lets every reflected
photon leave. Here the light each lit sample point reflects is traced on with Embree
closest-hit queries and its momentum is deposited where it lands:

- a primary sample ray (one of `samples` equal-area points of a front-facing element,
  the same rays that give the lit fraction) that reaches the Sun carries momentum flux
  `w0 = p cos(eta) dA / samples` (N) along `s = -d`;
- its specular part `e w0` leaves along the mirror direction `r = v - 2 (v . n) n` as one
  ray; its diffuse part `delta w0` leaves as `diffuse_rays` Lambertian (cosine-weighted)
  rays of `delta w0 / diffuse_rays` each (after the first reflection, one ray per diffuse
  reflection, so the ray count grows linearly with the bounces, not geometrically);
- a ray of weight `w` that arrives along `v` on an element with facing normal `n`
  (`c = -v . n`) deposits the single-bounce law with `p cos(eta) dA` replaced by `w`:
  `dF = w (1 - e) v - w [2 e c + (2/3)(delta + nu alpha)] n` at the hit point (`bounce_kernels.settle`);
  its reflections are traced on in turn;
- a ray stops when it misses (its momentum leaves), after `bounces` interactions (what the
  last one reflects leaves), or when it carries less than `min_power` of its primary ray.

The single-bounce loads already contain each reflection's recoil; the traced rays add what
they deposit where they land, so `bounces = 1` is today's model and the loads here are
added to it. Bookkeeping per attitude (`Budget`): every unit of incident power ends
absorbed (alpha of every interaction) or escaped (rays that miss, the reflections of the
last interaction, rays cut by `min_power`); the two sum to the incident power.

The same tracing serves every radiation source with a direction and a pressure: the Sun
(`secondary_loads`) and each element of the Earth cap for albedo and infrared
(`models.earth`, through `binned_loads`, which sums by group for its cache). Sources
travel together in batches, a source's lit elements in blocks whose size the settings set
(`FIRST_RAYS`: the memory stays bounded), each block with its own random draws seeded by its
source's direction and its place. The per-ray work between Embree queries runs in compiled
kernels (`bounce_kernels`, numba), imported only when bounces are traced.

The isothermal body (`radiation`) balances all the power it absorbs: what reflected light
leaves on its elements raises its emission as the primary light does (`-(2/3) eps dA / sum(eps dA)`
of the absorbed momentum flux along each element's normal, at its centroid), added here.
"""

from __future__ import annotations

import threading
from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np

from ..errors import DisturbError
from ..loads import ElementLoads
from ..materials import MaterialArrays
from ..raytrace import CLEAR, HIT_FRONT_BOX, HIT_REAR_BOX, TraceSettings, Tracer, direction_seed
from ..vectors import unit
from ..visibility import CHUNK, Lit, single_threaded_blas
from .radiation import diffuse_recoil, isothermal_absorptance, isothermal_emission

# Rays of the first reflections traced together, at most (44 bytes each; the next level's room twice as many): a
# source's lit elements travel in blocks of as many elements as keep within it, several sources' blocks together.
FIRST_RAYS = 4_000_000
# Lit elements a part of the first reflections' work on the pool (a few ms).
ELEMENTS = 2048
# The ray buffers of the call that ended last, kept for the next up to this size: their pages stay mapped (what a call
# wrote stays resident, 44 bytes a ray, 150 MB for a direction on the 86k-element box-wing), where touching fresh ones
# cost 0.3-2 s a GB on a shared VM, 10-15 % of such a direction.
KEEP_BYTES = 1 << 30
# Rays of one level of a block, at most (2.8 GB of buffers): where each hit reflects both a specular and a diffuse ray
# and few leave (a deep cavity of mirrors) the rays double each level unless `min_power` cuts them.
MAX_LEVEL_RAYS = 64_000_000
_KEPT: list[list[tuple[np.ndarray, ...]]] = []
_KEPT_LOCK = threading.Lock()


@dataclass
class Budget:
    """Power of one attitude's light, as momentum flux (N; times c for watts).

    Attributes
    ----------
    incident : float
        Carried by the primary rays that reach the spacecraft.
    absorbed : float
        Absorbed at every interaction.
    escaped : float
        Left the spacecraft: missed rays, reflections of the last interaction, rays under `min_power`.
    cut : float
        The part of `escaped` stopped by `min_power`.
    isothermal : float
        The part of `absorbed` taken after a reflection by the isothermal body (its emission grows by it).
    occlusion_rays, closest_rays : int
        Rays cast here: towards the source from the sample points (none when a `Lit` gave
        their results), and traced after reflections.
    """

    incident: float = 0.0
    absorbed: float = 0.0
    escaped: float = 0.0
    cut: float = 0.0
    isothermal: float = 0.0
    occlusion_rays: int = 0
    closest_rays: int = 0


def secondary_loads(tracer: Tracer, normals: np.ndarray, areas: np.ndarray, material: MaterialArrays,
                    directions: np.ndarray, pressure: np.ndarray, settings: TraceSettings,
                    samples: int | None = None, lit: Lit | None = None) -> tuple[ElementLoads, list[Budget]]:
    """What reflected light deposits on the elements, for m source directions.

    Parameters
    ----------
    tracer : Tracer
        The spacecraft's closest-hit queries (and, through it, its sample rays).
    normals, areas : (n, 3), (n,)
        Exposed elements.
    material : MaterialArrays
        Their optical properties.
    directions : (m, 3)
        Unit vectors towards the source (the Sun, an Earth element), body frame.
    pressure : (m,)
        Radiation pressure of each source at the spacecraft, Pa (0: nothing traced).
    settings : TraceSettings
        `bounces` (> 1 to trace anything), `diffuse_rays`, `min_power`, `radiation_seed`.
    samples : int, optional
        Sample rays per element (default the visibility's; the Earth sources use `earth_samples`).
    lit : Lit, optional
        The single-bounce model's visibility of `directions` with `samples` rays, taken with
        `keep_free`: its rays are the primary rays, not cast again.

    Returns
    -------
    ElementLoads (m, n, 3) to add to the single-bounce loads, and each source's `Budget`.
    """
    acc, budgets = binned_loads(tracer, normals, areas, material, directions, pressure, settings, samples, lit=lit)
    return ElementLoads(acc[:, :, :3], acc[:, :, 3:]), budgets


def binned_loads(tracer: Tracer, normals: np.ndarray, areas: np.ndarray, material: MaterialArrays,
                 directions: np.ndarray, pressure: np.ndarray, settings: TraceSettings, samples: int | None = None,
                 bins: np.ndarray | None = None, count: int | None = None,
                 lit: Lit | None = None) -> tuple[np.ndarray, list[Budget]]:
    """`secondary_loads` summed by bin: (m, count, 6) force and moment about the body origin of the
    elements of each bin (`bins` (n,) in [0, count), e.g. their group; default one bin per element)."""
    from . import bounce_kernels as kernels  # numba: compiled only where bounces are traced
    from concurrent.futures import ThreadPoolExecutor

    vis = tracer.visibility
    samples = samples or vis.samples
    directions = unit(directions, "source direction")
    pressure = np.broadcast_to(np.asarray(pressure, float), (len(directions),))
    if bins is None:
        bins, count = np.arange(len(normals)), len(normals)
    if lit is not None:  # direction i's front-facing elements are lit's pairs bounds[i]:bounds[i + 1]
        rows, cols = np.nonzero(lit.cos > 0.0)
        bounds = np.searchsorted(rows, np.arange(len(directions) + 1))
    acc = np.zeros((len(directions), count, 6))
    budget = np.zeros((len(directions), 5))
    rays = np.zeros((len(directions), 2), np.int64)  # occlusion, closest hit
    # One BLAS limit around all (the Embree calls on the pool's threads each set it too).
    with single_threaded_blas(), ThreadPoolExecutor(vis.threads) if vis.threads > 1 else nullcontext() as pool:
        with _KEPT_LOCK:
            kept = _KEPT.pop() if _KEPT else [_rays(0), _rays(0)]
        tracer.clearance_for(len(directions))
        scene = _Scene(tracer, normals, areas, material, settings, samples, np.ascontiguousarray(bins, np.int64), pool,
                       kept)
        # Each block of a source's elements is traced on its own, with a generator of its own: the numbers depend on
        # the settings (their size), not on the sources traced together nor on the threads.
        rays_each = samples * (1 + settings.diffuse_rays)
        block = max(1, FIRST_RAYS // rays_each)
        batch: list[tuple[int, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]] = []
        size = 0
        for i in np.flatnonzero(pressure > 0.0):
            if lit is None:
                free = None
                front, origins, dirs = vis.rays(directions[i], samples)
            else:
                a, b = bounds[i], bounds[i + 1]
                free = lit.free[a * samples : b * samples]
                front, origins, dirs = vis.rays(directions[i], samples, cols[a:b])
            for j, first in enumerate(range(0, len(front), block)):
                more = min(block, len(front) - first) * rays_each
                if batch and size + more > FIRST_RAYS:
                    scene.trace(kernels, batch, directions, pressure, acc, budget, rays)
                    batch, size = [], 0
                rows = slice(first * samples, (first + block) * samples)
                batch.append((i, j, front[first : first + block], origins[rows], dirs[rows],
                              None if free is None else free[rows]))
                size += more
        if batch:
            scene.trace(kernels, batch, directions, pressure, acc, budget, rays)
    if sum(a.nbytes for level in scene.rays for a in level) <= KEEP_BYTES:
        with _KEPT_LOCK:
            _KEPT[:] = [scene.rays]
    _add_isothermal_emission(acc, budget[:, kernels.ISOTHERMAL], tracer, normals, areas, material, bins, count)
    return acc, [Budget(*b[:3], cut=b[3], isothermal=b[4], occlusion_rays=int(o), closest_rays=int(h))
                 for b, (o, h) in zip(budget.tolist(), rays)]


def _add_isothermal_emission(acc: np.ndarray, absorbed: np.ndarray, tracer: Tracer, normals: np.ndarray, areas: np.ndarray,
                             material: MaterialArrays, bins: np.ndarray, count: int) -> None:
    """Add to `acc` (m, count, 6) the isothermal body's emission of the momentum flux `absorbed` (m,) it took from
    reflected light: along each element's normal at its centroid (`radiation.isothermal_emission`), summed by bin."""
    share = isothermal_emission(material, areas)
    if share is None or not absorbed.any():
        return
    force = share[:, None] * normals  # per unit absorbed flux, (n, 3)
    per_bin = np.zeros((count, 6))
    np.add.at(per_bin, bins, np.hstack([force, np.cross(tracer.centroids, force)]))
    acc += absorbed[:, None, None] * per_bin


class _Scene:
    """The arrays the kernels read, gathered once per call; the level loop of a batch of sources;
    the ray buffers `rays`, kept from batch to batch and call to call (their pages stay mapped)."""

    def __init__(self, tracer, normals, areas, material, settings, samples, bins, pool, rays):
        f64 = lambda x: np.ascontiguousarray(x, np.float64)
        self.tracer, self.settings, self.samples, self.bins = tracer, settings, samples, bins
        self.each = pool.map if pool else map  # parts of the work (first reflections, Embree's calls), on every thread
        self.normals, self.areas = f64(normals), f64(areas)
        self.specular, self.diffuse, self.absorbed = f64(material.specular), f64(material.diffuse), f64(material.absorbed)
        self.recoil = f64(diffuse_recoil(material))
        self.isothermal = f64(isothermal_absorptance(material))
        self.triangle_normals = f64(tracer.normals)
        self.blocker_of = np.ascontiguousarray(tracer.blocker_of, np.int64)
        self.blocker_of_hit = tracer.blocker_of_hit
        self.front, self.rear = np.ascontiguousarray(tracer.front, np.int64), np.ascontiguousarray(tracer.rear, np.int64)
        self.frames = tracer.frames
        self.origin = f64(tracer.origin)
        # The box in front of each face a ray leaves (`Tracer.clearance_for`, decided by `binned_loads`): each element's
        # (its row of `sides`), each hit triangle's front and back (its row of `hit_table`).
        self.boxes = tracer.clearance_for(1).boxes
        self.element_plane = tracer.sides[0][: len(tracer.blocker_of), CLEAR].astype(np.int32)
        self.front_plane, self.rear_plane = (tracer.hit_table[:, k].astype(np.int32)
                                             for k in (HIT_FRONT_BOX, HIT_REAR_BOX))
        self.rays = rays  # this level's, the next level's

    def trace(self, kernels, batch, directions, pressure, acc, budget, rays) -> None:
        """Trace the blocks of `batch` ((source, block, front elements, sample origins, directions, free rays or
        None: not cast yet) each) to the end, adding their loads, power and ray counts to the sources' rows."""
        from ..closest_hits import hits
        from .draws import generator_state  # numba, as `kernels`

        vis, st = self.tracer.visibility, self.settings
        scene = vis.hit_scene()
        index = np.array([b[0] for b in batch])
        join = lambda k: np.concatenate([b[k] for b in batch]) if len(batch) > 1 else batch[0][k]
        elements, origins = join(2), join(3)
        kept = batch[0][5] is not None
        free = join(5) if kept else ~vis.occluded(origins, join(4))
        element_source = np.repeat(np.arange(len(batch)), [len(b[2]) for b in batch])
        if not kept:
            np.add.at(rays[:, 0], index, [len(b[3]) for b in batch])
        sub_budget = np.zeros((len(batch), budget.shape[1]))
        k = st.diffuse_rays
        states = np.array([generator_state([*direction_seed(st.radiation_seed, directions[i]), j]) for i, j, *_ in batch])
        lit = (elements, element_source, free, directions[index], pressure[index], self.samples, k, st.min_power,
               st.bounces == 1, self.normals, self.areas, self.specular, self.diffuse)
        places = np.empty(len(elements) + 1, np.int64)
        kernels.first_places(*lit, places)
        n = int(places[-1])
        out = self._room(n)

        def first(a: int) -> np.ndarray:
            part = np.zeros_like(sub_budget)
            kernels.first_reflections(a, min(a + ELEMENTS, len(elements)), places, *lit[:3], origins, *lit[3:],
                                      self.absorbed, self.blocker_of, self.triangle_normals, self.frames,
                                      self.element_plane, states, part, *out)
            return part

        # In parts of a fixed size, whatever the threads, and their power added in order: the same sums.
        for part in self.each(first, range(0, len(elements), ELEMENTS)):
            sub_budget += part
        traced = np.zeros(len(batch), np.int64)
        for level in range(2, st.bounces + 1):
            self.rays.reverse()  # what was written is now this level's
            origin, direction, weight, primary, source, plane = (a[:n] for a in self.rays[0])
            if 2 * n > MAX_LEVEL_RAYS:
                raise DisturbError(f"radiation.bounces = {st.bounces}: the light reflected {level - 1} times would need up to "
                                   f"{2 * n:,} rays (at most {MAX_LEVEL_RAYS:,}): raise radiation.min_power (now "
                                   f"{st.min_power:g}), or lower radiation.bounces or radiation.diffuse_rays")
            out = self._room(2 * n)  # after the first reflection, one ray per diffuse reflection
            # Embree runs ahead on the pool's threads while this one settles the chunks it has done, in order.
            starts = range(0, n, CHUNK)
            run = lambda a: hits(*scene, origin[a : a + CHUNK], direction[a : a + CHUNK], distances=True, boxes=self.boxes,
                                 planes=plane[a : a + CHUNK])
            done = self.each(run, starts)
            n = 0
            for a, (hit, distance) in zip(starts, done):
                n = kernels.settle(a, hit, distance, origin, direction, weight, primary, source, level == st.bounces,
                                   st.min_power, vis.offset, self.origin, self.blocker_of_hit, self.triangle_normals,
                                   self.front, self.rear, self.front_plane, self.rear_plane,
                                   self.specular, self.diffuse, self.absorbed, self.isothermal, self.recoil, self.bins,
                                   self.frames, states, acc, index, sub_budget, traced, *out, n)
        np.add.at(budget, index, sub_budget)  # a source's blocks in order
        np.add.at(rays[:, 1], index, traced)

    def _room(self, n: int) -> tuple[np.ndarray, ...]:
        """The next level's ray buffer, grown to hold `n` rays."""
        if len(self.rays[1][0]) < n:
            self.rays[1] = _rays(n)
        return self.rays[1]


def _rays(n: int) -> tuple[np.ndarray, ...]:
    """Room for n rays: origin, direction (scene coordinates, float32), weight, primary's weight, source and the box
    of the face each leaves (`Tracer.clearance`) (int32: the rays are written and read at memory's speed)."""
    return (np.empty((n, 3), np.float32), np.empty((n, 3), np.float32), np.empty(n), np.empty(n), np.empty(n, np.int32),
            np.empty(n, np.int32))
