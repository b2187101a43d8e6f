"""Which part of each element sees a source: lit fraction and lit centroid by Embree rays.

For a source direction `d` (unit, body frame, from the spacecraft towards the source) an
element takes part only if it faces the source (`d . n > 0`, strict). Each element carries
`samples` points, the centroids of equal-area sub-triangles; from each point a ray goes
towards the source, and the element's lit fraction is the share of its rays that leave the
spacecraft unblocked, its lit centroid the mean of those rays' points.

The Embree scene is built once per surface; only directions change. Coordinates are
recentred in float64 before the conversion to float32, so a spacecraft placed far from
the origin keeps millimetre accuracy.

Moving parts (hinged groups, `disturb.articulation`) get a scene each, built once as
meshed; `posed` moves the elements, and a ray is tested against a part turned by `R`
about `p` by turning the ray the other way, `x' = R^T (x - p) + p`, `d' = R^T d`: the
occlusion of the moved geometry without rebuilding any scene.
"""

from __future__ import annotations

import copy
import os
import threading
from collections.abc import Sequence
from functools import cache, cached_property
from typing import TYPE_CHECKING

import numpy as np

from .errors import DisturbError

if TYPE_CHECKING:
    from concurrent.futures import ThreadPoolExecutor

    from threadpoolctl import ThreadpoolController

# Ray origins sit this far (times the mesh diagonal) off their element, along its normal:
# measured free of self-hits on boxes and spheres; below 1e-7 rays hit their own element.
ORIGIN_OFFSET = 1e-5
# Rays per Embree call: large enough to amortise the call, small enough to share cores evenly.
CHUNK = 65_536


@cache
def _thread_pools() -> ThreadpoolController:
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def single_threaded_blas():
    """Context in which numpy's BLAS runs on one thread.

    Embree's worker threads take every core; OpenBLAS threads left spinning after a matrix
    product take them back. Measured on 2 cores: the 192 Earth-element directions of one
    CubeSat attitude took 60-80 ms with BLAS threaded, 29 ms without (raw Embree: 20 ms).
    """
    return _thread_pools().limit(limits=1, user_api="blas")


class Lit:
    """Visibility of every element from a batch of source directions.

    Attributes
    ----------
    cos : (m, n) float64
        `d . n` for each direction and element (negative on the far side).
    fraction : (m, n) float64
        Lit fraction in [0, 1]: 0 where the element faces away or is fully hidden.
    partial : tuple of two (k,) int arrays
        (direction, element) of the partly lit elements, the only ones whose lit
        centroid differs from their centroid.
    partial_centroid : (k, 3) float64
        Their lit centroids, body frame, m.
    centroids : (n, 3) float64
        Element centroids, body frame, m.
    free : (r,) bool or None
        With `lit(..., keep_free=True)`: whether each sample ray reached the source, direction
        after direction, front-facing element after element (the rays of `Visibility.rays`),
        for the bounce tracing that goes on from them; else None.
    """

    def __init__(self, cos, fraction, partial, partial_centroid, centroids, free=None) -> None:
        self.cos, self.fraction = cos, fraction
        self.partial, self.partial_centroid, self.centroids = partial, partial_centroid, centroids
        self.free = free

    @classmethod
    def from_arrays(cls, cos: np.ndarray, fraction: np.ndarray, centroid: np.ndarray, centroids: np.ndarray) -> "Lit":
        """A `Lit` from dense (m, n) cos and fraction and (m, n, 3) lit centroids."""
        partial = np.nonzero((cos > 0.0) & (fraction > 0.0) & (fraction < 1.0))
        return cls(cos, fraction, partial, centroid[partial], centroids)

    @cached_property
    def centroid(self) -> np.ndarray:
        """(m, n, 3) centroid of the lit part of each element (its centroid where fully lit or unlit)."""
        out = np.empty(self.cos.shape + (3,))
        out[:] = self.centroids
        out[self.partial] = self.partial_centroid
        return out

    def rows(self, index: np.ndarray) -> "Lit":
        """The visibility of the directions `index` (int array) only."""
        index = np.asarray(index)
        where = np.full(len(self.cos), -1)
        where[index] = np.arange(len(index))
        keep = where[self.partial[0]] >= 0
        partial = (where[self.partial[0][keep]], self.partial[1][keep])
        order = np.lexsort((partial[1], partial[0]))  # partial entries in row order, as `lit` gives them
        return Lit(self.cos[index], self.fraction[index], (partial[0][order], partial[1][order]),
                   self.partial_centroid[keep][order], self.centroids)

    def projected_area(self, areas: np.ndarray) -> np.ndarray:
        """(m,) area of the surface seen from each direction, m^2 (hidden parts excluded)."""
        return np.einsum("mn,mn,n->m", self.fraction, np.clip(self.cos, 0.0, None), areas)


_HIT_SCENES = threading.Lock()


def _scene(triangles: np.ndarray):
    """An Embree scene of triangles (k, 3, 3) already recentred."""
    from embreex import rtcore_scene  # deferred: the parser of `disturb --help` needs no ray tracer
    from embreex.mesh_construction import TriangleMesh

    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene=scene, vertices=triangles.astype(np.float32))
    return scene


def sample_weights(samples: int) -> np.ndarray:
    """Barycentric coordinates (samples, 3) of the centroids of k^2 equal-area sub-triangles."""
    k = int(round(np.sqrt(samples)))
    if k < 1 or k * k != samples:
        raise DisturbError(f"visibility.samples = {samples} must be a square number (1, 4, 9, 16, 25, ...)")
    points = []
    for i in range(k):
        for j in range(k - i):
            points.append((i + 1 / 3, j + 1 / 3))
            if i + j < k - 1:
                points.append((i + 2 / 3, j + 2 / 3))
    uv = np.array(points) / k
    return np.column_stack([1.0 - uv.sum(axis=1), uv[:, 0], uv[:, 1]])


class Visibility:
    """Occlusion queries against one spacecraft surface.

    Parameters
    ----------
    triangles : (n, 3, 3) float64
        Elements whose lit fraction is wanted, body frame, m.
    normals : (n, 3) float64
        Their outward unit normals.
    blockers : (k, 3, 3) float64, optional
        Triangles that cast shadows; default `triangles`. A two-sided sheet appears twice
        among the elements (once per face) but once here.
    samples : int
        Rays per element, a square number.
    threads : int, optional
        Threads calling Embree; default all cores.
    parts : sequence of (k,) bool arrays, optional
        Blockers of each moving part: each gets a scene of its own, the rest share one.
    """

    def __init__(
        self,
        triangles: np.ndarray,
        normals: np.ndarray,
        blockers: np.ndarray | None = None,
        samples: int = 16,
        threads: int | None = None,
        parts: Sequence[np.ndarray] = (),
    ) -> None:
        blockers = triangles if blockers is None else blockers
        flat = blockers.reshape(-1, 3)
        self.origin = 0.5 * (flat.min(axis=0) + flat.max(axis=0))
        scale = float(np.linalg.norm(flat.max(axis=0) - flat.min(axis=0)))
        self.normals = np.ascontiguousarray(normals, dtype=float)
        self.samples = samples
        self.threads = threads or os.cpu_count() or 1
        rigid = np.ones(len(blockers), bool)
        for part in parts:
            rigid &= ~part
        self._scene = _scene(blockers[rigid] - self.origin) if rigid.any() else None
        # Blocker index of each scene's triangles, for closest hits: the rigid scene's, then each part's.
        self._blocker_index = [np.flatnonzero(rigid), *(np.flatnonzero(part) for part in parts)]
        # (scene, origin) of each moving part, in its own (meshed) coordinates.
        self._parts = []
        # The triangles of each scene (float32, its coordinates), for `hit_scene`'s scenes, made on first use and
        # shared with the posed copies: the rigid scene's (if any), then each part's.
        self._scene_triangles = [(blockers[rigid] - self.origin).astype(np.float32)] if rigid.any() else []
        self._hit_scenes: list = []
        for part in parts:
            part_flat = blockers[part].reshape(-1, 3)
            origin = 0.5 * (part_flat.min(axis=0) + part_flat.max(axis=0))
            self._parts.append((_scene(blockers[part] - origin), origin))
            self._scene_triangles.append((blockers[part] - origin).astype(np.float32))
        self._placed = None  # this pose's scene for `hit_scene`
        self._poses: list[tuple[np.ndarray, np.ndarray] | None] = [None] * len(self._parts)
        self._triangles = np.ascontiguousarray(triangles, dtype=float)
        self._centroids = self._triangles.mean(axis=1)
        self._offset = ORIGIN_OFFSET * scale
        self._sample_sets: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._unposed: tuple[Visibility, np.ndarray] | None = None  # (as meshed, moved elements) of a posed copy
        # The pool of Embree calls, made on the first query of more than one chunk (and shared with posed copies).
        self._pools: list[ThreadPoolExecutor] = []
        sample_weights(samples)  # a bad count fails here, not at the first query

    @property
    def _pool(self) -> ThreadPoolExecutor | None:
        """The thread pool of Embree calls (None for one thread), made on first use."""
        if self.threads == 1:
            return None
        if not self._pools:
            from concurrent.futures import ThreadPoolExecutor

            self._pools.append(ThreadPoolExecutor(self.threads))
        return self._pools[0]

    def _map(self, work, tasks) -> list:
        """`work` of each task, on the pool (BLAS single-threaded meanwhile) when there are several."""
        if len(tasks) > 1 and self._pool:
            with single_threaded_blas():
                return list(self._pool.map(work, tasks))
        return [work(task) for task in tasks]

    def posed(self, surface, moved: np.ndarray, poses: Sequence[tuple[np.ndarray, np.ndarray] | None]) -> "Visibility":
        """The same scenes with the elements where `surface` (a `geometry.Surface`) has them
        and each moving part turned.

        `moved` indexes the elements that differ from this object's; `poses` holds, per
        part, `(R, t)`: the rotation (3, 3) and translation (3,), `x -> R x + t`, that carry
        the part from as meshed to where it is, or None where it is as meshed.
        """
        out = copy.copy(self)
        out._triangles = np.ascontiguousarray(surface.triangles, dtype=float)
        out._centroids = surface.centroids
        out.normals = np.ascontiguousarray(surface.normals, dtype=float)
        out._poses = list(poses)
        out._sample_sets = {}
        out._unposed = (self, moved)
        out._placed = None
        return out

    def _run(self, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """Embree's occlusion result over every scene: -1 where the ray is free, else 0."""
        hit = self._scene.run(origins, directions, query="OCCLUDED") if self._scene else np.full(len(origins), -1, np.int32)
        # In float32 (the precision of the origins already) the turned rays cost 4x less than in float64.
        for scene, o, d in self._part_rays(origins, directions):
            np.maximum(hit, scene.run(o, d, query="OCCLUDED"), out=hit)
        return hit

    @property
    def offset(self) -> float:
        """Distance of ray origins off their element along its normal, m."""
        return self._offset

    def _part_rays(self, origins: np.ndarray, directions: np.ndarray):
        """Each moving part's scene and the rays carried into its meshed coordinates (`_run`)."""
        for (scene, origin), pose in zip(self._parts, self._poses):
            if pose is None:
                yield scene, origins + (self.origin - origin).astype(np.float32), directions
            else:
                # Row vectors: (x - t) @ R is R^T (x - t), the ray carried back to the part as meshed.
                rotation, shift = pose
                r32 = rotation.astype(np.float32)
                yield scene, origins @ r32 + ((self.origin - shift) @ rotation - origin).astype(np.float32), directions @ r32

    @cached_property
    def hit_blockers(self) -> np.ndarray:
        """(h,) int64: the blocker triangle of each hit id of `hit_scene`'s (each scene's triangles in turn)."""
        return np.concatenate(self._blocker_index if self._scene is not None else self._blocker_index[1:])

    def hit_scene(self):
        """(`closest_hits.Scene` of every blocker where it is, (I,) int64 first hit id of each of its instances, or
        None for the rigid blockers' scene alone) for closest hits from compiled code (`closest_compiled.closest`,
        TPMC): the rigid scene, and each moving part's placed by its pose (only the top-level scene is new for a new
        pose)."""
        with _HIT_SCENES:  # made once, whichever thread asks first
            return self._hit_scene()

    def _hit_scene(self):
        if self._placed is None:
            from .closest_hits import Scene

            if not self._hit_scenes:  # shared with the posed copies
                self._hit_scenes.extend(Scene.triangles(t) for t in self._scene_triangles)
            if not self._parts:
                self._placed = self._hit_scenes[0], None
            else:
                placed = [(self._hit_scenes[0], np.eye(3), np.zeros(3))] if self._scene is not None else []
                for rotation, shift in self._placements():
                    placed.append((self._hit_scenes[len(placed)], rotation, shift))
                first = np.cumsum([0] + [len(t) for t in self._scene_triangles[:-1]]).astype(np.int64)
                self._placed = Scene.instances(placed), first
        return self._placed

    @property
    def moving_parts(self) -> int:
        """How many moving parts the scenes hold (each in its own scene, placed by its pose)."""
        return len(self._parts)

    def hit_triangles(self) -> np.ndarray:
        """(h, 3, 3) float64: each triangle of `hit_scene`'s by hit id, where it is, scene coordinates (the float32
        corners Embree holds, each moving part placed by its pose as `hit_scene` places it)."""
        rigid = [self._scene_triangles[0]] if self._scene is not None else []
        out = [t.astype(float) for t in rigid]
        for corners, (rotation, shift) in zip(self._scene_triangles[len(rigid):], self._placements()):
            out.append(corners @ rotation.T + shift)
        return np.concatenate(out)

    def _placements(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per moving part, (R (3, 3), s (3,)) that carry its scene's own coordinates y to the scene's, `R y + s`: with
        the pose x -> R x + t and the part's origin o, `s = R o + t - scene origin`."""
        out = []
        for (_, origin), pose in zip(self._parts, self._poses):
            rotation, shift = pose if pose is not None else (np.eye(3), np.zeros(3))
            out.append((rotation, rotation @ origin + shift - self.origin))
        return out

    def _samples(self, samples: int) -> tuple[np.ndarray, np.ndarray]:
        """Barycentric weights (s, 3) and float32 ray origins (n, s, 3) of `samples` rays per element."""
        if samples not in self._sample_sets:
            weights = sample_weights(samples)
            if self._unposed is None:
                origins = self._origins(weights, slice(None))
            else:  # only the moved elements' rays start elsewhere
                base, moved = self._unposed
                origins = base._samples(samples)[1].copy()
                origins[moved] = self._origins(weights, moved)
            self._sample_sets[samples] = weights, origins
        return self._sample_sets[samples]

    def _origins(self, weights: np.ndarray, elements) -> np.ndarray:
        """float32 ray origins (k, s, 3) of `elements`, recentred, at barycentric `weights` (s, 3)."""
        points = np.matmul(weights, self._triangles[elements] - self.origin)  # (s, 3) @ (k, 3, 3): ~20x einsum's speed
        return (points + self._offset * self.normals[elements][:, None, :]).astype(np.float32)

    def __len__(self) -> int:
        return len(self.normals)

    def occluded(self, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """Raw Embree occlusion query: True where the ray hits any blocker.

        `origins` and `directions` are contiguous (r, 3) float32 arrays in the scene's
        recentred coordinates (subtract `origin`).
        """
        bounds = range(0, len(origins), CHUNK)
        run = lambda a: self._run(origins[a : a + CHUNK], directions[a : a + CHUNK])
        parts = self._map(run, bounds)
        return np.concatenate(parts) != -1 if parts else np.zeros(0, bool)

    def rays(self, direction: np.ndarray, samples: int | None = None,
             front: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rays `lit` casts for one direction: front-facing element indices (`front` if given,
        e.g. a `Lit`'s), origins, directions."""
        front = np.flatnonzero(self.normals @ direction > 0.0) if front is None else front
        return (front, *self._ray_arrays(front, direction.astype(np.float32), samples or self.samples))

    def _ray_arrays(self, elements: np.ndarray, direction: np.ndarray, samples: int) -> tuple[np.ndarray, np.ndarray]:
        """Ray origins and directions of `elements`; `direction` (3,) for all, or (rays, 3) one per ray."""
        origins = self._samples(samples)[1][elements].reshape(-1, 3)
        if direction.ndim == 2:
            return origins, direction
        directions = np.empty_like(origins)
        # Three column fills: much faster than broadcasting a (3,) row into (r, 3).
        for k in range(3):
            directions[:, k] = direction[k]
        return origins, directions

    def _lit_chunk(self, rows: np.ndarray, elements: np.ndarray, directions: np.ndarray, samples: int, keep_free: bool,
                   let_go=None):
        """Free-ray counts of some (direction, front-facing element) pairs, the lit centroids of
        the partly lit ones among them, and with `keep_free` whether each ray is free (else None)
        (runs in a worker thread)."""
        # Embree's results, -1 for rays that reach the source, 0 for blocked ones; as float32
        # the free-ray count is a BLAS product, several times faster than count_nonzero.
        if let_go is None:
            free = self._embree(rows, elements, directions, samples)
        else:  # rays only for the elements `let_go` cannot free whole
            free = np.full((len(elements), samples), -1.0, np.float32)
            some = np.flatnonzero(~let_go(elements, directions[rows], samples))
            if len(some):
                free[some] = self._embree(rows[some], elements[some], directions, samples)
        count = (free @ np.full(samples, -1.0, np.float32)).astype(np.int64)
        partial = np.flatnonzero((count > 0) & (count < samples))
        # The sum of the free sample points is (free @ weights) applied to the vertices:
        # no (f, samples, 3) gather of sample points.
        vertex_weights = (free[partial] @ -self._samples(samples)[0]) / count[partial, None]
        centroid = np.einsum("fv,fvk->fk", vertex_weights, self._triangles[elements[partial]])
        return count, partial, centroid, (free.ravel() != 0.0) if keep_free else None

    def _embree(self, rows: np.ndarray, elements: np.ndarray, directions: np.ndarray, samples: int) -> np.ndarray:
        """(k, samples) float32 Embree occlusion results (-1 free, 0 blocked) of the rays of (direction `rows`, element
        `elements`) pairs."""
        if rows[0] == rows[-1]:
            d = directions[rows[0]]
        else:  # one per ray: each direction repeated over the rays of its run of elements
            start = np.flatnonzero(np.diff(rows, prepend=-1))
            d = np.repeat(directions[rows[start]], samples * np.diff(start, append=len(rows)), axis=0)
        origins, dirs = self._ray_arrays(elements, d, samples)
        return self._run(origins, dirs).reshape(len(elements), samples).astype(np.float32)

    def sample_origins(self, samples: int) -> np.ndarray:
        """(n, samples, 3) float32: where each element's `samples` rays start, recentred (subtract `origin`), off
        the element by `offset`."""
        return self._samples(samples)[1]

    def lit(self, directions: np.ndarray, samples: int | None = None, keep_free: bool = False, let_go=None) -> Lit:
        """Lit fraction and lit centroid of every element for each source direction.

        Parameters
        ----------
        directions : (m, 3) or (3,) array
            Unit vectors from the spacecraft towards the source, body frame.
        samples : int, optional
            Rays per element for this query (a square number); default `self.samples`.
            Extended sources (the Earth cap's many directions) need fewer per direction.
        keep_free : bool
            Keep each sample ray's result (`Lit.free`): the bounce tracing starts from these
            rays and need not cast them again.
        let_go : callable, optional
            `f(elements, directions, samples)`: which elements (k,), each lit from its direction (k, 3), have
            rays that nothing can block (`raytrace.LitFilter`, from `Tracer.lit_filter`: the box in front of the
            element's face). Those are lit whole without a ray; the lit fractions are the same.

        Notes
        -----
        The (direction, front-facing element) pairs of all directions are cut into chunks
        of about `CHUNK` rays, a chunk spanning directions where each has few elements
        (the Earth cap's many directions on a small mesh), and handed to the thread pool at
        once, so ray set-up, Embree and the per-element sums all run on every core
        without a barrier between directions.
        """
        directions = np.atleast_2d(np.asarray(directions, dtype=float))
        norms = np.linalg.norm(directions, axis=1)
        if not np.all(np.isfinite(norms)) or np.any(norms == 0):
            raise DisturbError("source direction must be a finite, non-zero vector")
        directions = directions / norms[:, None]
        m, n = len(directions), len(self)
        cos = directions @ self.normals.T
        fraction = np.zeros((m, n))
        samples = samples or self.samples
        self._samples(samples)  # built once, before the worker threads need it
        step = max(1, CHUNK // samples)
        rows, cols = np.nonzero(cos > 0.0)  # by direction, then element
        d32 = directions.astype(np.float32)
        tasks = [(rows[a : a + step], cols[a : a + step]) for a in range(0, len(rows), step)]
        work = lambda task: self._lit_chunk(task[0], task[1], d32, samples, keep_free, let_go)
        results = self._map(work, tasks)
        counts, partial_rows, partial_cols, centroids = [], [np.zeros(0, int)], [np.zeros(0, int)], [np.zeros((0, 3))]
        for (r, c), (count, partial, centroid, _) in zip(tasks, results):
            counts.append(count)
            partial_rows.append(r[partial])
            partial_cols.append(c[partial])
            centroids.append(centroid)
        if counts:
            fraction[rows, cols] = np.concatenate(counts) / samples
        partial = (np.concatenate(partial_rows), np.concatenate(partial_cols))
        free = np.concatenate([f for *_, f in results] or [np.zeros(0, bool)]) if keep_free else None
        return Lit(cos, fraction, partial, np.concatenate(centroids), self._centroids, free)
