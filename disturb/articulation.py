"""Moving parts: groups turned about hinges, fixed or tracking the Sun or the flow.

A `[groups.NAME.hinge]` turns the group's elements by `R(a, phi)` about the unit axis `a`
through the point `p` (body frame): `x -> p + R (x - p)`, normals `n -> R n`, with `phi`
right-handed about `a` and 0 as meshed (docs/theory.md, "Articulated parts"). The angle
of each case is

- fixed: `angle`;
- `track = "sun"`: the one-axis tracking of a solar-array drive, the `phi` that brings the
  reference normal `n0` closest to the Sun, i.e. onto the Sun's projection on the plane
  normal to `a`: `phi* = atan2(a . (n0p x sp), n0p . sp)` with `n0p`, `sp` the projections
  of `n0` and the Sun direction `s`; `"flow"` / `"anti-flow"` turn `n0` towards / away from
  the flow's source direction the same way. Within `limits = [lo, hi]` the nearest limit
  is taken when `phi*` lies outside (the cosine falls off with the angular distance).
  With the target along the axis the angle is `angle`;
- `law = "FILE.csv"`: t (s since the orbit epoch), angle (degrees), linear in time.

Groups with `follow = "OTHER"` turn with OTHER's hinge. A hinge with `parent = "OTHER"` is carried
by OTHER's part (a chain): its axis, point and reference normal are given as meshed and move with
that part, so its part moves by `x -> M_parent(p + R (x - p))`, `M_parent` the parent's motion at its
angle (itself carried by its own parent, if any); a tracking angle is found in the parent's turned
frame. Motions compose as rotations and translations `x -> R x + t`. Cases that share every hinge angle
are evaluated together on one moved geometry (`posed`): the moved elements' triangles,
normals, centroids and per-group sums are recomputed, the Embree scenes are not (a moving
part's scene is built once as meshed and its rays are turned instead, `visibility`).

Centre of mass and inertia are held fixed (as configured or from the mesh at the meshed
angles) unless `spacecraft.com_follows_parts = true`: then each hinged group's mass
(`groups.NAME.mass`, a uniform solid or thin shell as in `spacecraft`) moves with it and
the whole is recombined by the parallel-axis theorem for each case.

The hinges are read from the configuration and checked by `disturb.hinge_config`.
"""

from __future__ import annotations

import copy
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .config import Config, table_key
from .errors import DisturbError
from .geometry import Surface
from .loads import GroupSums
from .lru_cache import LruCache

# Posed spacecraft kept per base spacecraft: enough for a sweep's hinge axis.
POSES_KEPT = 16
# Sweeps evaluate chunks in threads that share a spacecraft and its poses.
_LOCK = threading.Lock()


@dataclass(frozen=True)
class Hinge:
    """One hinge and the groups it turns.

    Attributes
    ----------
    name : str
        The `[groups.NAME]` table that defines it.
    groups : tuple of str
        Mesh groups it turns (its own and its followers').
    axis, point : (3,) float64
        Unit axis and a point on it, body frame (m).
    angle : float
        Degrees: the angle, or with `track` the angle when the target lies along the axis.
    track : str or None
        "sun", "flow", "anti-flow", or None (fixed, or `law`).
    limits : (lo, hi) degrees or None
    normal : (3,) float64 or None
        Unit reference normal turned by `track`, as meshed.
    law : ((k,) s, (k,) degrees) or None
        Angle against time since the orbit epoch.
    parent : str or None
        The hinge whose part carries this one (`Articulation.hinges` lists it earlier).
    """

    name: str
    groups: tuple[str, ...]
    axis: np.ndarray
    point: np.ndarray
    angle: float = 0.0
    track: str | None = None
    limits: tuple[float, float] | None = None
    normal: np.ndarray | None = None
    law: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    parent: str | None = None

    def describe(self) -> str:
        """How the angle is chosen, in words."""
        where = f"axis [{', '.join(f'{x:.4g}' for x in self.axis)}] through [{', '.join(f'{x:.4g}' for x in self.point)}] m"
        if self.track:
            limits = f" within [{self.limits[0]:g}, {self.limits[1]:g}] deg" if self.limits else ""
            how = f"tracks the {'Sun' if self.track == 'sun' else 'flow'}{' (away)' if self.track == 'anti-flow' else ''}{limits}"
        elif self.law is not None:
            how = f"angle from a time law ({len(self.law[0])} points)"
        else:
            how = f"fixed at {self.angle:g} deg"
        carried = f" (as meshed; carried by {self.parent}'s part)" if self.parent else ""
        return f"{'+'.join(self.groups)}: {how}, {where}{carried}"


@dataclass
class Articulation:
    """The hinges of a spacecraft and what moving its parts needs.

    Attributes
    ----------
    hinges : list of Hinge
    elements : list of (n,) bool
        Exposed elements each hinge turns.
    blockers : list of (k,) bool
        Shadow-casting triangles each hinge turns.
    parts_mass : list of (mass, centroid (3,), inertia about it (3, 3)) or None
        Each hinge's mass properties as meshed, with `com_follows_parts`; else None.
    rest_mass : (mass, first moment (3,), second moment about the origin (3, 3)) or None
        What stays put: the whole minus the hinged parts.
    poses : LruCache
        Posed spacecraft by angles, the last `POSES_KEPT`, shared by copies (`with_angles`).
    """

    hinges: list[Hinge]
    elements: list[np.ndarray]
    blockers: list[np.ndarray]
    parts_mass: list | None = None
    rest_mass: tuple | None = None
    poses: LruCache = field(default_factory=lambda: LruCache(POSES_KEPT), repr=False)

    @property
    def names(self) -> list[str]:
        return [h.name for h in self.hinges]

    @property
    def mass_note(self) -> str:
        """Whether the centre of mass and inertia follow the parts, in words."""
        if self.parts_mass is not None:
            return "follow the parts (spacecraft.com_follows_parts)"
        return "held fixed at the meshed angles (spacecraft.com_follows_parts = false)"

    @property
    def parents(self) -> list[int | None]:
        """Index in `hinges` of each hinge's parent (None: carried by the body)."""
        index = {h.name: k for k, h in enumerate(self.hinges)}
        return [None if h.parent is None else index[h.parent] for h in self.hinges]

    def angles(self, cases) -> np.ndarray:
        """(m, h) angle of each hinge for each case, degrees."""
        m = len(cases)
        out = np.empty((m, len(self.hinges)))
        parents = self.parents
        for k, h in enumerate(self.hinges):
            if h.track:
                target = {"sun": cases.sun, "flow": cases.flow, "anti-flow": -np.asarray(cases.flow)}[h.track]
                if parents[k] is not None:  # the target in the parent part's meshed frame: R^T target
                    turn = self._rotations(parents[k], out)
                    target = np.einsum("mji,mj->mi", turn, np.atleast_2d(np.asarray(target, float)))
                out[:, k] = tracking_angle(h, target)
            elif h.law is not None:
                time = getattr(cases, "time", None)
                if time is None:
                    raise DisturbError(f"{table_key('groups', h.name)}.hinge.law: an angle against time needs `disturb orbit`; "
                                       "give `angle` for run, sweep and view")
                out[:, k] = np.interp(time, *h.law)
            else:
                out[:, k] = h.angle
        return out

    def poses_of(self, angles: Sequence[float]) -> list[tuple[np.ndarray, np.ndarray] | None]:
        """Motion `(R, t)`, `x -> R x + t`, of each hinge's part at `angles` (degrees), its parents' included; None
        where the part stays as meshed (its angle and its parents' are 0)."""
        out: list[tuple[np.ndarray, np.ndarray] | None] = []
        for h, a, parent in zip(self.hinges, angles, self.parents):
            own = None
            if a != 0.0:
                r = rotation(h.axis, np.radians(a))
                own = (r, h.point - r @ h.point)
            carrier = None if parent is None else out[parent]
            if carrier is not None:
                own = carrier if own is None else (carrier[0] @ own[0], carrier[0] @ own[1] + carrier[1])
            out.append(own)
        return out

    def _rotations(self, k: int, angles: np.ndarray) -> np.ndarray:
        """(m, 3, 3) rotation of hinge k's part at each case's `angles` (m, h) (its parents' included: only theirs need
        be set yet)."""
        r = np.broadcast_to(np.eye(3), (len(angles), 3, 3))
        while k is not None:
            r = rotation(self.hinges[k].axis, np.radians(angles[:, k])) @ r
            k = self.parents[k]
        return r

    def moved(self, triangles: np.ndarray, masks: list[np.ndarray], angles: Sequence[float]) -> np.ndarray:
        """`triangles` (n, 3, 3) with each hinge's `masks` rows moved to `angles` (degrees)."""
        out = triangles.copy()
        for mask, pose in zip(masks, self.poses_of(angles)):
            if pose is not None:
                r, t = pose
                rows = np.flatnonzero(mask)
                # One (3k, 3) @ (3, 3) product: much faster than k stacked 3 x 3 ones.
                out[rows] = (triangles[rows].reshape(-1, 3) @ r.T + t).reshape(-1, 3, 3)
        return out

    def mass_at(self, angles: Sequence[float]) -> tuple[np.ndarray, np.ndarray] | None:
        """Centre of mass and inertia about it with the hinged masses moved; None if held fixed."""
        if self.parts_mass is None:
            return None
        total, first, second = self.rest_mass
        for (m, c, j), pose in zip(self.parts_mass, self.poses_of(angles)):
            if pose is not None:
                r, t = pose
                c, j = r @ c + t, r @ j @ r.T
            total, first, second = total + m, first + m * c, second + j + parallel_axis(m, c)
        com = first / total
        return com, second - parallel_axis(total, com)


def rotation(axis: np.ndarray, angle) -> np.ndarray:
    """Rotation matrix (3, 3) by `angle` radians, right hand about the unit `axis` (Rodrigues); (..., 3, 3) for an
    array of angles."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    angle = np.asarray(angle, float)[..., None, None]
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def tracking_angle(hinge: Hinge, target: np.ndarray) -> np.ndarray:
    """(m,) angle, degrees, bringing the reference normal closest to each target direction (m, 3)."""
    a = hinge.axis
    target = np.atleast_2d(np.asarray(target, float))
    sp = target - np.outer(target @ a, a)
    n0 = hinge.normal - (hinge.normal @ a) * a
    n0 = n0 / np.linalg.norm(n0)
    best = np.degrees(np.arctan2(np.cross(n0, sp) @ a, sp @ n0))
    along = np.linalg.norm(sp, axis=1) <= 1e-12 * np.linalg.norm(target, axis=1)
    best = np.where(along, hinge.angle, best)
    if hinge.limits is None:
        return best
    lo, hi = hinge.limits
    inside = lo + np.mod(best - lo, 360.0)
    nearer = np.where(np.cos(np.radians(lo - best)) >= np.cos(np.radians(hi - best)), lo, hi)
    return np.where(along, np.clip(hinge.angle, lo, hi), np.where(inside <= hi, inside, nearer))


def parallel_axis(mass: float, c: np.ndarray) -> np.ndarray:
    """Parallel-axis term m (|c|^2 I - c c^T)."""
    return mass * (np.dot(c, c) * np.eye(3) - np.outer(c, c))


def with_angles(sc, config: Config):
    """`sc` (built for another fixed `angle` of some hinges) with the angles of `config`.

    The copy shares the Embree scenes and the posed geometry already made.
    """
    art = sc.articulation
    if art is None:
        return sc
    hinges = [replace(h, angle=config["groups"][h.name]["hinge"]["angle"]) for h in art.hinges]
    if all(a.angle == b.angle for a, b in zip(hinges, art.hinges)):
        return sc
    out = copy.copy(sc)
    out.articulation = replace(art, hinges=hinges)
    out.articulation.poses = art.poses
    return out


def posed(sc, angles: Sequence[float]):
    """The spacecraft with its hinges at `angles` (degrees): a rigid copy on the moved geometry."""
    art = sc.articulation
    key = tuple(float(a) for a in angles)
    with _LOCK:
        pose = art.poses.get(key)
        if pose is None:
            pose = _posed(sc, art, key)
            art.poses.put(key, pose)
        return pose


def _posed(sc, art: Articulation, key: tuple[float, ...]):
    s = sc.surface
    moved = np.flatnonzero(np.any([m for m, a in zip(art.elements, key) if a != 0.0], axis=0)) if any(key) else np.zeros(0, int)
    surface = _moved_surface(s, art.moved(s.triangles, art.elements, key), moved)
    out = copy.copy(sc)
    out.surface = surface
    out.blockers = art.moved(sc.blockers, art.blockers, key)
    out.__dict__["visibility"] = sc.visibility.posed(surface, moved, art.poses_of(key))
    out.__dict__["group_sums"] = _moved_sums(sc.group_sums, surface, moved)
    out.earth_cache = LruCache(sc.earth_cache.size)  # the posed geometry casts its own rays
    out.articulation = None
    out.reference_length = sc.length  # coefficients keep the meshed reference
    moved_mass = art.mass_at(key)
    if moved_mass is not None:
        out.center_of_mass, out.inertia = moved_mass
    return out


def _moved_surface(surface: Surface, triangles: np.ndarray, moved: np.ndarray) -> Surface:
    """`surface` with its elements at `triangles`, normals and centroids made anew for the `moved`
    rows only; the areas are the same (a rotation keeps them)."""
    out = Surface(triangles, surface.group, surface.group_names, surface.group_materials)
    part = Surface(triangles[moved], surface.group[moved], surface.group_names)
    out.__dict__["areas"] = surface.areas
    for name in ("normals", "centroids"):
        out.__dict__[name] = _replace_rows(getattr(surface, name), moved, getattr(part, name))
    return out


def _moved_sums(sums: GroupSums, surface: Surface, moved: np.ndarray) -> GroupSums:
    """`sums` with the rows of the `moved` elements of `surface` made anew.

    A row of `GroupSums` holds its element's vector in its group's block of 3 columns and
    zeros elsewhere; an element keeps its group, so only that block changes.
    """
    n, g = len(surface), len(sums.groups)
    normals, centroids = surface.normals[moved], surface.centroids[moved]

    def block(array: np.ndarray, values: np.ndarray) -> np.ndarray:
        out = array.copy()
        out.reshape(n, g, 3)[moved, sums.group[moved]] = values
        return out

    return GroupSums(sums.one_hot, block(sums.normal, normals), block(sums.moment_arm, np.cross(centroids, normals)),
                     block(sums.centroid, centroids), surface.normals, sums.group, sums.groups)


def _replace_rows(array: np.ndarray, rows: np.ndarray, values: np.ndarray) -> np.ndarray:
    out = array.copy()
    out[rows] = values
    return out


def report(sc, angles: dict[str, np.ndarray], i: int = 0) -> dict:
    """The hinges of case `i` for `disturb run --json`: angle, how chosen, mass model."""
    art = sc.articulation
    key = [float(angles[h.name][i]) for h in art.hinges]
    moved = art.mass_at(key)
    return {
        "angles_deg": {h.name: a for h, a in zip(art.hinges, key)},
        "how": {h.name: h.describe() for h in art.hinges},
        "mass_properties": art.mass_note,
        "center_of_mass": (moved[0] if moved is not None else sc.center_of_mass).tolist(),
    }
