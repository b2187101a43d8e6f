"""What a ray leaving a face can meet: per plane of the spacecraft's triangles, the box of everything in front of it.

A ray that leaves a face (from `offset` in front of it, away from it) stays in front of the face's plane, where only
the triangles with a corner in front of the plane lie. Each side of a triangle gets the box of those (`Clearance`):
a ray that misses the box misses everything, and TPMC's molecules then leave without asking Embree
(`models.molecules.trace`), as bounced light does (`closest_hits.hits` with boxes, `models.bounces`), and so do the
lit-fraction rays of the evaluations that trace, an element's at once (`let_go`, `raytrace.LitFilter`); a face with
nothing in front of it (on the convex hull: a box's sides, the outer faces of a convex part) has an empty box, and
nothing leaving it is traced. The answer is Embree's: the box holds
each triangle with a corner more than `offset / 2` in front, and is padded by `offset` beyond float32 rounding.

The boxes cost a pass over clusters of triangles per distinct plane (the CubeSat's 2,624 triangles lie on 12, the
refined box-wing's 69,664 on 27): the planes of the most faces first, up to `WORK` clusters and triangles looked at,
the rest boxed by the whole scene (every ray leaving them traced). Once per mesh, and per pose of its moving parts
where the pose's uses pay for them (`raytrace.Tracer.clearance_for`): 2-3 ms on the CubeSat and the Sun-tracking
box-wing, 55-75 ms on the latter refined to 86k elements and on LRO.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

WORK = 4_000_000  # triangles and clusters looked at for the boxes, all planes together: 15-50 ms
CLUSTER = 32  # triangles a cluster (`_boxes`)


@dataclass(frozen=True)
class Clearance:
    """The boxes of what lies in front of planes of a scene's triangles.

    Attributes
    ----------
    boxes : (P, 6)
        Per distinct plane, the box (low corner, high corner; scene coordinates) of the triangles in front of it,
        padded; empty (low above high) where there are none.
    plane : (q,) int64
        The row of `boxes` of each plane asked.
    """

    boxes: np.ndarray
    plane: np.ndarray

    @classmethod
    def of(cls, triangles: np.ndarray, normals: np.ndarray, levels: np.ndarray, offset: float) -> "Clearance":
        """Of the planes of unit normal `normals` (q, 3) and level `levels` (q,) (`n . x` on the plane; a zero
        normal: boxed by the whole scene) among the triangles (h, 3, 3), scene coordinates, for rays that leave
        faces `offset` in front of them."""
        triangles = np.ascontiguousarray(triangles, float)
        lo, hi = _bounds(triangles)
        scale = max(float(np.abs(np.r_[lo, hi]).max()), offset)
        # Planes that agree to 1e-7 (level in units of the scene's reach) share a box: a face's triangles; the
        # tolerance below is half the offset, 50 times that. The four rounded numbers (each within 2^25 of 0) are
        # packed exactly in a complex number two by two: numpy's unique of rows took 0.16 s on 210k planes.
        q = np.rint(np.c_[normals, levels / scale] * 1e7) + 2.0**25
        keys = (q[:, 0] * 2.0**26 + q[:, 1]) + 1j * (q[:, 2] * 2.0**26 + q[:, 3])
        _, first, plane = np.unique(keys, return_index=True, return_inverse=True)
        plane = plane.astype(np.int64)
        boxes = np.tile(np.r_[lo - offset, hi + offset], (len(first), 1))
        # The planes asked most first, as many as `WORK` allows.
        order = np.argsort(-np.bincount(plane, minlength=len(first)), kind="stable")
        order = order[np.any(normals[first[order]], axis=1)]
        if len(order) and len(triangles) and WORK > 0:
            rows = first[order]
            out = np.empty((len(order), 6))
            done = _boxes(np.ascontiguousarray(normals[rows]), np.ascontiguousarray(levels[rows]), triangles, lo, hi,
                          0.5 * offset, offset, WORK, out)
            boxes[order[:done]] = out[:done]
        return cls(boxes, plane)


@njit(cache=True, nogil=True)
def _boxes(normals, levels, triangles, lo, hi, tolerance, pad, work, out):
    """Into `out` (P, 6), per plane in turn (unit normal, level `n . x`), the box of the triangles (h, 3, 3) (within
    the corners `lo`, `hi` (3,): `_bounds`) with a corner more than `tolerance` in front of it, padded by `pad` (inf,
    then -inf where there are none), until `work` triangles and clusters have been looked at; returns the planes done.

    The triangles go in clusters of `CLUSTER` in the order of their centroids along a Morton curve: a cluster whose
    box lies wholly behind a plane is passed over, one wholly in front is taken whole."""
    count = len(triangles)
    order = _morton_order(triangles, lo, hi)
    clusters = (count + CLUSTER - 1) // CLUSTER
    sorted_ = np.empty((count, 3, 3))
    for i in range(count):
        sorted_[i] = triangles[order[i]]
    box = np.empty((clusters, 6))
    for c in range(clusters):
        corners = sorted_[c * CLUSTER : min((c + 1) * CLUSTER, count)].reshape(-1, 3)
        for a in range(3):
            box[c, a], box[c, 3 + a] = corners[:, a].min(), corners[:, a].max()
    done = 0
    for p in range(len(normals)):
        if done > 0 and work <= 0:
            break
        n0, n1, n2, d = normals[p, 0], normals[p, 1], normals[p, 2], levels[p] + tolerance
        lx = ly = lz = np.inf
        hx = hy = hz = -np.inf
        for c in range(clusters):
            # The box's highest and lowest corners above the plane.
            mid = n0 * (box[c, 0] + box[c, 3]) + n1 * (box[c, 1] + box[c, 4]) + n2 * (box[c, 2] + box[c, 5])
            half = abs(n0) * (box[c, 3] - box[c, 0]) + abs(n1) * (box[c, 4] - box[c, 1]) + abs(n2) * (box[c, 5] - box[c, 2])
            work -= 1
            if 0.5 * (mid + half) <= d:
                continue
            if 0.5 * (mid - half) > d:
                lx, ly, lz = min(lx, box[c, 0]), min(ly, box[c, 1]), min(lz, box[c, 2])
                hx, hy, hz = max(hx, box[c, 3]), max(hy, box[c, 4]), max(hz, box[c, 5])
                continue
            for t in range(c * CLUSTER, min((c + 1) * CLUSTER, count)):
                work -= 1
                front = False
                for k in range(3):
                    front |= n0 * sorted_[t, k, 0] + n1 * sorted_[t, k, 1] + n2 * sorted_[t, k, 2] > d
                if front:
                    for k in range(3):
                        x, y, z = sorted_[t, k, 0], sorted_[t, k, 1], sorted_[t, k, 2]
                        lx, ly, lz, hx, hy, hz = min(lx, x), min(ly, y), min(lz, z), max(hx, x), max(hy, y), max(hz, z)
        out[p, 0], out[p, 1], out[p, 2], out[p, 3], out[p, 4], out[p, 5] = lx - pad, ly - pad, lz - pad, hx + pad, hy + pad, hz + pad
        done += 1
    return done


@njit(cache=True, nogil=True)
def _bounds(triangles):
    """The low and high corners (3,) of the triangles (h, 3, 3), zeros for none: numpy's reductions along the rows of
    (3h, 3) took 18 ms on 70k triangles."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for t in range(len(triangles)):
        for k in range(3):
            for a in range(3):
                lo[a], hi[a] = min(lo[a], triangles[t, k, a]), max(hi[a], triangles[t, k, a])
    if len(triangles) == 0:
        lo[:], hi[:] = 0.0, 0.0
    return lo, hi


@njit(cache=True, nogil=True)
def _morton_order(triangles, lo, hi):
    """The order of the triangles (h, 3, 3), within the corners `lo`, `hi` (3,), along a Morton curve of their
    centroids (10 bits an axis)."""
    codes = np.empty(len(triangles), np.int64)
    for i in range(len(triangles)):
        code = 0
        for a in range(3):
            c = (triangles[i, 0, a] + triangles[i, 1, a] + triangles[i, 2, a]) / 3.0
            code |= _spread(min(int((c - lo[a]) / max(hi[a] - lo[a], 1e-300) * 1023.0), 1023)) << a
        codes[i] = code
    return np.argsort(codes)


@njit(cache=True, nogil=True, inline="always")
def _spread(q):
    """The 10 bits of `q` two zero bits apart (bit k to bit 3k): a Morton code's interleaving by masks."""
    q = (q | (q << 16)) & 0x030000FF
    q = (q | (q << 8)) & 0x0300F00F
    q = (q | (q << 4)) & 0x030C30C3
    return (q | (q << 2)) & 0x09249249


@njit(cache=True, nogil=True, inline="always")
def misses(boxes, plane, ox, oy, oz, dx, dy, dz):
    """Whether the ray from (ox, oy, oz) along (dx, dy, dz) misses box `plane` of `boxes` (`Clearance.boxes`), so that
    it meets nothing: the slab test, on t >= 0."""
    lo_x, lo_y, lo_z = boxes[plane, 0], boxes[plane, 1], boxes[plane, 2]
    hi_x, hi_y, hi_z = boxes[plane, 3], boxes[plane, 4], boxes[plane, 5]
    if lo_x > hi_x:
        return True
    product = dx * dy * dz
    if product == 0.0:  # along a box face: the slab test of each axis apart
        return _misses_along(lo_x, lo_y, lo_z, hi_x, hi_y, hi_z, ox, oy, oz, dx, dy, dz)
    # The three inverse components from one division: a ray's test took 6 (10-15 ns).
    r = 1.0 / product
    ix, iy, iz = dy * dz * r, dx * dz * r, dx * dy * r
    t1, t2 = (lo_x - ox) * ix, (hi_x - ox) * ix
    near, far = max(0.0, min(t1, t2)), max(t1, t2)
    t1, t2 = (lo_y - oy) * iy, (hi_y - oy) * iy
    near, far = max(near, min(t1, t2)), min(far, max(t1, t2))
    t1, t2 = (lo_z - oz) * iz, (hi_z - oz) * iz
    near, far = max(near, min(t1, t2)), min(far, max(t1, t2))
    return near > far


@njit(cache=True, nogil=True)
def let_go(boxes, planes, elements, reach, directions, out):
    """Fill `out` (k,) bool with whether every ray leaving each of `elements` (k,) along its direction (`directions`
    (k, 3) float32) from anywhere in its box of origins `reach[element]` ((n, 6): low corner, high corner) misses
    the box `planes[element]` of `boxes`: the ray from that box's centre misses the box grown by its half
    extents."""
    grown = np.empty((1, 6))
    for i in range(len(elements)):
        e = elements[i]
        box = boxes[planes[e]]
        if box[0] > box[3]:  # nothing in front of the face
            out[i] = True
            continue
        cx, cy, cz = 0.5 * (reach[e, 0] + reach[e, 3]), 0.5 * (reach[e, 1] + reach[e, 4]), 0.5 * (reach[e, 2] + reach[e, 5])
        # Half extents rounded up a little: the grown box then holds the Minkowski sum whatever the rounding.
        hx = 0.5 * (reach[e, 3] - reach[e, 0]) * (1.0 + 1e-12)
        hy = 0.5 * (reach[e, 4] - reach[e, 1]) * (1.0 + 1e-12)
        hz = 0.5 * (reach[e, 5] - reach[e, 2]) * (1.0 + 1e-12)
        grown[0, 0], grown[0, 1], grown[0, 2] = box[0] - hx, box[1] - hy, box[2] - hz
        grown[0, 3], grown[0, 4], grown[0, 5] = box[3] + hx, box[4] + hy, box[5] + hz
        out[i] = misses(grown, 0, cx, cy, cz, np.float64(directions[i, 0]), np.float64(directions[i, 1]),
                        np.float64(directions[i, 2]))


@njit(cache=True, nogil=True)
def _misses_along(lo_x, lo_y, lo_z, hi_x, hi_y, hi_z, ox, oy, oz, dx, dy, dz):
    """`misses` for a ray with a zero component."""
    near, far = 0.0, np.inf
    for o, d, lo, hi in ((ox, dx, lo_x, hi_x), (oy, dy, lo_y, hi_y), (oz, dz, lo_z, hi_z)):
        if d == 0.0:
            if o < lo or o > hi:
                return True
        else:
            t1, t2 = (lo - o) / d, (hi - o) / d
            near, far = max(near, min(t1, t2)), min(far, max(t1, t2))
    return near > far
