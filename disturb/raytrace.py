"""Closest-hit ray tracing on the spacecraft's Embree scene, for light and molecules that bounce.

`Visibility` answers "is this ray blocked?" (occlusion). Multiple reflections need more:
which element a ray meets first, where, and from which side. `Tracer` asks the same Embree
scene (built once per mesh, coordinates recentred in float64 before the float32
conversion) for closest hits and maps each hit triangle and side to the exposed element
that carries the load: the front copy of a triangle, or the back copy of a two-sided
sheet. A ray that meets the unexposed back of a one-sided sheet interacts with the sheet
all the same (light and gas see the sheet, whatever the configuration exposes) and its
load goes to the sheet's front element; only a hit on a face buried against another part
(no exposed copy at all) ends the ray without a load.

The settings of both reflection models (`TraceSettings`) live here too, read once from the
configuration's `[radiation]`, `[tpmc]` and `models.aero_method` keys.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .visibility import Visibility



@dataclass(frozen=True)
class TraceSettings:
    """How far the loads are traced beyond the panel method.

    Attributes
    ----------
    bounces : int
        Surface interactions followed per photon; 1 is the single-bounce panel model.
    diffuse_rays : int
        Cosine-weighted rays that carry a primary diffuse reflection on (bounces > 1).
    min_power : float
        A reflected ray carrying less than this fraction of its primary ray's power is not
        traced on (counted as escaped).
    radiation_seed : int
        Seed of the diffuse-ray directions.
    earth_bounces : bool
        Trace albedo and Earth-infrared light on too (with `bounces > 1`), not only the Sun's.
    aero_method : str
        "panel" (closed-form per element, no re-hits) or "tpmc" (test-particle Monte Carlo).
    molecules : int or None
        Test molecules per attitude; None: until `standard_error` is reached.
    standard_error : float
        Target standard error of the drag, relative to the drag.
    max_molecules : int
        Cap on the molecules per attitude when aiming at `standard_error`.
    kernel : str
        Scattering kernel of the test molecules: "auto" (that of the gas-surface model the
        evaluation uses) or a name of `tpmc.KERNEL_PARAMETERS`.
    seed : int
        Seed of the test molecules (same seed, same attitudes: same numbers).
    progress : bool
        Show a progress bar on stderr while test molecules run.
    """

    bounces: int = 1
    diffuse_rays: int = 4
    min_power: float = 1e-3
    radiation_seed: int = 0
    earth_bounces: bool = True
    aero_method: str = "panel"
    molecules: int | None = None
    standard_error: float = 0.005
    max_molecules: int = 20_000_000
    kernel: str = "auto"
    seed: int = 0
    progress: bool = False

    @classmethod
    def from_config(cls, config, progress: bool = False) -> "TraceSettings":
        """The settings of a validated `Config`."""
        r, t = config["radiation"], config["tpmc"]
        return cls(r["bounces"], r["diffuse_rays"], r["min_power"], r["seed"], r["earth_bounces"], config["models"]["aero_method"],
                   t["molecules"], t["standard_error"], t["max_molecules"], t["kernel"], t["seed"], progress)


def tangent_frames(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (r, 3) completing each unit normal (r, 3) to a right-handed frame."""
    # Cross with the axis least aligned with n: never near-parallel, so never ill-conditioned.
    axis = np.zeros_like(normals)
    axis[np.arange(len(normals)), np.argmin(np.abs(normals), axis=1)] = 1.0
    t1 = np.cross(normals, axis)
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(normals, t1)


def direction_seed(seed: int, direction: np.ndarray) -> list[int]:
    """Entropy for the random draws of one source direction: `seed` and the direction itself.

    Keyed to the direction (`keyed`), not to its place in a batch, so a table point,
    `disturb run` and an orbit step at the same attitude draw the same molecules and rays.
    """
    return [int(seed), *np.frombuffer(keyed(direction).tobytes(), np.uint32).tolist()]


def keyed(directions: np.ndarray) -> np.ndarray:
    """Directions (..., 3) rounded to 12 decimals, the key of their random draws (`direction_seed`).

    The random tracing (test molecules, bounced light) runs on these, not only seeds by them: one
    attitude computed two ways (an orbit step, `disturb run`) differs in the last bits, and where a
    face lies along the direction that flips a sign (the face lit or not, a drift towards it or
    away), so the number of draws taken, and every draw after. Not renormalised, so that rounding
    again changes nothing: the length is 1 within 1e-12.
    """
    return np.round(np.asarray(directions, float), 12) + 0.0  # + 0.0: -0.0 and 0.0 alike


# Columns of a row of `Tracer.sides`: outward unit normal, a vertex, the two edges from it, the element, the box in
# front of the face (`Tracer.clearance`). `models.molecules` compiles them in: after a change, touch it.
NORMAL, VERTEX, EDGE1, EDGE2, ELEMENT, CLEAR, SIDE_COLUMNS = 0, 3, 6, 9, 12, 13, 14
# Columns of a row of `Tracer.hit_table`: the blocker's unit normal, its plane's level, its front and rear elements,
# the boxes in front of its front and of its back. Compiled in as `sides`' columns are.
HIT_NORMAL, HIT_LEVEL, HIT_FRONT, HIT_REAR, HIT_FRONT_BOX, HIT_REAR_BOX = 0, 3, 4, 5, 6, 7
# Triangles whose boxes (`Tracer.clearance`) one attitude or direction pays for: building them costs 0.7-1 us a
# triangle (more with thousands of planes), and they save TPMC 0.3-1.4 ms an attitude of 8,192 molecules and the
# bounces a quarter of a direction. A pose of moving parts builds them only for a first call of enough uses.
PAYBACK = 1000
_DECIDING = threading.Lock()


class Tracer:
    """Closest-hit queries on a spacecraft's Embree scene.

    Parameters
    ----------
    visibility : Visibility
        The scenes (their blockers are the mesh triangles, each once; moving parts posed).
    triangles, normals : (n, 3, 3), (n, 3)
        The exposed elements where they are (posed), body frame.
    blocker_of : (n,) int
        For each exposed element, the blocker triangle it is a copy of.
    back : (n,) bool
        True for the back-face copies of two-sided sheets.
    closed : (n,) bool, optional
        True for the elements of closed parts (default none): the rear of a one-sided triangle
        faces the outside only on an open part.

    Attributes
    ----------
    normals : (k, 3)
        Unit normal of each blocker triangle (its front element's), where it is.
    centroids : (n, 3)
        Centroids of the exposed elements where they are, body frame.
    lo, hi : (3,)
        Bounding box of the exposed elements, scene coordinates.
    front, rear : (k,) int
        Exposed element that takes the load of a hit on each blocker's front and back (-1: buried).
    planes : (k,)
        `normals . x` of the points x on each blocker's plane (scene coordinates; 0 for a buried one).
    blocker_of_hit : (h,) int64
        The blocker triangle of each hit index `hits` returns.
    frames : (k, 3, 3) float32
        Each blocker's two unit tangents and its unit normal (`normals`): the frame its Lambertian
        reflections are drawn in (`bounce_kernels`).
    """

    def __init__(self, visibility: Visibility, triangles: np.ndarray, normals: np.ndarray, blocker_of: np.ndarray,
                 back: np.ndarray, closed: np.ndarray | None = None) -> None:
        self.visibility = visibility
        self.origin = visibility.origin
        self.centroids = triangles.mean(axis=1)
        self._elements = (triangles, normals, back, np.zeros(len(back), bool) if closed is None else closed)
        self.offset = visibility.offset
        k = int(blocker_of.max()) + 1 if len(blocker_of) else 0
        # Each blocker's normal from its exposed copies (a back copy's normal reversed): right
        # for posed parts too, whose blockers the scene holds as meshed.
        self.normals = np.zeros((k, 3))
        self.normals[blocker_of] = np.where(back[:, None], -normals, normals)
        flat = triangles.reshape(-1, 3) - self.origin
        self.planes = np.zeros(k)
        self.planes[blocker_of] = np.einsum("ij,ij->i", self.normals[blocker_of], flat[::3])
        self.lo, self.hi = flat.min(axis=0), flat.max(axis=0)
        # A triangle with no exposed copy (buried) has no normal and is never hit for a load: any frame does.
        t1, t2 = tangent_frames(np.where(np.any(self.normals, axis=1)[:, None], self.normals, [0.0, 0.0, 1.0]))
        # (triangle, vector, component): a hit triangle's frame in one cache line, float32 as the rays.
        self.frames = np.ascontiguousarray(np.stack([t1, t2, self.normals], axis=1), np.float32)
        self.blocker_of = blocker_of
        side = np.full((k, 2), -1, int)  # exposed element of each triangle: [front, back]
        side[blocker_of, back.astype(int)] = np.arange(len(blocker_of))
        # An unexposed side takes the other side's element (module notes).
        self.front = np.where(side[:, 0] >= 0, side[:, 0], side[:, 1])
        self.rear = np.where(side[:, 1] >= 0, side[:, 1], side[:, 0])
        self.blocker_of_hit = np.ascontiguousarray(visibility.hit_blockers, np.int64)
        self._cleared: bool | None = None  # whether the rays are tested against `clearance` (`clearance_for`)

    @cached_property
    def sides(self) -> tuple[np.ndarray, np.ndarray]:
        """The faces molecules can meet first, from outside: (S, 14) rows of the outward unit normal, a vertex and the
        two edges from it (scene coordinates), the exposed element that takes the load and the row of
        `clearance.boxes` in front of the face; and their areas (S,). Every exposed element's own face, and the rear
        of each one-sided triangle of an open part (its front element takes that load, as for a hit,
        `front`/`rear`); the rear of a closed part's face is inside it."""
        table, areas = self._faces
        return np.ascontiguousarray(np.column_stack([table, self._planes()[2 * len(self.blocker_of_hit):]])), areas

    @cached_property
    def _faces(self) -> tuple[np.ndarray, np.ndarray]:
        """`sides` but its last column."""
        triangles, normals, back, closed = self._elements
        single = np.ones(len(self.normals), bool)
        single[self.blocker_of[back]] = False  # the triangles with a back copy have it as an element
        rear = np.flatnonzero(~back & ~closed & single[self.blocker_of])
        elements = np.r_[np.arange(len(normals)), rear]
        corners = np.concatenate([triangles, triangles[rear][:, ::-1]]) - self.origin
        table = np.column_stack([np.concatenate([normals, -normals[rear]]), corners[:, 0], corners[:, 1] - corners[:, 0],
                                 corners[:, 2] - corners[:, 0], elements])
        areas = 0.5 * np.linalg.norm(np.cross(table[:, 6:9], table[:, 9:12]), axis=1)
        return table, areas

    @cached_property
    def hit_table(self) -> np.ndarray:
        """(h, 8) per hit index of `hits`: the blocker's unit normal (3), its `planes` value, its front and rear
        elements (`front`, `rear`), and the rows of `clearance.boxes` in front of its front and of its back
        (64-byte rows: one cache line a hit)."""
        b = self.blocker_of_hit
        out = np.zeros((len(b), 8))
        out[:, HIT_NORMAL : HIT_NORMAL + 3], out[:, HIT_LEVEL] = self.normals[b], self.planes[b]
        out[:, HIT_FRONT], out[:, HIT_REAR] = self.front[b], self.rear[b]
        planes = self._planes()
        out[:, HIT_FRONT_BOX], out[:, HIT_REAR_BOX] = planes[: len(b)], planes[len(b) : 2 * len(b)]
        return out

    def clearance_for(self, uses: int):
        """The boxes the rays of TPMC and of the bounces are tested against: `clearance`, or none (every ray traced)
        where building them would cost more than they save. Decided at the first call, with the `uses` (attitudes,
        Sun directions) it has: a mesh without moving parts always has them (built once); a pose of moving parts
        (each its own tracer, each orbit step its own pose) when `uses * PAYBACK` reaches its triangles. The numbers
        are the same either way."""
        with _DECIDING:  # once for all the threads that use this tracer, so that every table agrees with it
            if self._cleared is None:
                self._cleared = not self.visibility.moving_parts or uses * PAYBACK >= len(self.blocker_of_hit)
        return self.clearance if self._cleared else self._no_boxes

    def lit_filter(self, uses: int) -> "LitFilter | None":
        """For `Visibility.lit(..., let_go=)`: what lights whole the elements whose every ray misses the box in front
        of their face (nothing can block them), so that Embree is not asked for their rays; None where
        `clearance_for(uses)` has no boxes. The lit fractions are Embree's either way."""
        return self._lit_filter if len(self.clearance_for(uses).boxes) else None

    @cached_property
    def _lit_filter(self) -> "LitFilter":
        planes = self.sides[0][: len(self._elements[1]), CLEAR]  # the first rows: the exposed elements' own faces
        return LitFilter(self.clearance.boxes, np.ascontiguousarray(planes, np.int64), self.visibility)

    @cached_property
    def _no_boxes(self):
        """A `clearance.Clearance` of no boxes, every plane row 0 (never read: no ray is tested)."""
        from .clearance import Clearance

        return Clearance(np.empty((0, 6)), np.zeros(2 * len(self.blocker_of_hit) + len(self._faces[0]), np.int64))

    def _planes(self) -> np.ndarray:
        """The rows of the boxes `clearance_for` chose; a table asked before any call builds them (a use per triangle
        pays for them)."""
        return self.clearance_for(len(self.blocker_of_hit)).plane

    @cached_property
    def clearance(self):
        """The `clearance.Clearance` of what lies in front of each hit triangle's front and back and of each face of
        `sides` (in that order in its `plane`), among every triangle Embree holds where it is. A face of `sides` is an
        element's, or a one-sided triangle's rear: the plane of its triangle's front or back."""
        from .clearance import Clearance

        b = self.blocker_of_hit
        cleared = Clearance.of(self.visibility.hit_triangles(), np.concatenate([self.normals[b], -self.normals[b]]),
                               np.concatenate([self.planes[b], -self.planes[b]]), self.offset)
        hit_of = np.empty(len(self.normals), np.int64)
        hit_of[b] = np.arange(len(b))
        back = self._elements[2]
        rear = self._faces[0][len(back):, ELEMENT].astype(np.int64)  # the one-sided triangles' rear faces
        side = np.r_[hit_of[self.blocker_of] + len(b) * back, hit_of[self.blocker_of[rear]] + len(b)]
        return Clearance(cleared.boxes, np.r_[cleared.plane, cleared.plane[side]])

    def hits(self, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """Closest hits of float32 rays (`Visibility.hit_scene`, what TPMC's compiled loop asks): (r,) int32 hit id,
        -1 for a miss; the blocker is `blocker_of_hit[hit]`, and the distance to it along a ray from p in direction
        d is `(planes[blocker] - normals[blocker] . p) / (normals[blocker] . d)` lengths of d (float64, and closer
        than Embree's float32 distances)."""
        from .closest_hits import hits

        return hits(*self.visibility.hit_scene(), origins, directions)


class LitFilter:
    """Which elements' `Visibility.lit` rays nothing can block (`Tracer.lit_filter`): those whose every ray misses the
    box `boxes[plane]` in front of the element's face (`clearance`, `planes` (n,) its row per element).

    An element's rays start in the box of its sample origins (made once per rays an element): they all miss a box
    when the ray from that box's centre misses the box grown by its half extents (their Minkowski sum). Such an
    element is lit whole without a ray; Embree is asked for the others' (testing their rays one by one let go a few
    more but saved nothing, measured).
    """

    def __init__(self, boxes: np.ndarray, planes: np.ndarray, visibility: Visibility) -> None:
        self.boxes, self.planes, self.visibility = boxes, planes, visibility
        self._reaches: dict[int, np.ndarray] = {}

    def __call__(self, elements: np.ndarray, directions: np.ndarray, samples: int) -> np.ndarray:
        """(k,) bool: whether every one of the `samples` rays of each of `elements` (k,) towards `directions` (k, 3)
        misses its box."""
        from .clearance import let_go

        reach = self._reaches.get(samples)
        if reach is None:  # made by the first thread that asks: the same numbers in any
            origins = self.visibility.sample_origins(samples)
            reach = self._reaches[samples] = np.ascontiguousarray(
                np.concatenate([origins.min(axis=1), origins.max(axis=1)], axis=1), float)
        out = np.empty(len(elements), bool)
        let_go(self.boxes, self.planes, np.ascontiguousarray(elements, np.int64), reach,
               np.ascontiguousarray(directions, np.float32), out)
        return out
