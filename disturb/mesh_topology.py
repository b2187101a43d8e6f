"""Topology of a triangle soup in numpy: shared vertices, closed parts, winding, signed volume, inside.

Definitions are those of trimesh (4-5), which the loader used before, so a mesh splits into
the same parts and counts as closed exactly when it did:

- vertices are shared when their coordinates agree to 1e-8 (rounded to 8 decimals);
- two faces are adjacent when they share an edge that no third face uses;
- a set of faces is watertight when every edge is used by exactly two faces; its winding
  is consistent when each edge used twice is traversed once in each direction;
- the signed volume is the divergence-theorem sum over the faces (positive for outward
  normals), summed as trimesh sums it so a sheet modelled as two faces back to back (volume
  zero but for rounding) turns the same way.
"""

from __future__ import annotations

import numpy as np

# Vertices closer than this (per coordinate, after rounding) are one vertex: trimesh's tol.merge.
MERGE_DIGITS = 8
# Default direction of trimesh's inside test: no axis, no simple diagonal, so rays rarely graze edges.
_RAY = np.array([0.4395064455, 0.617598629942, 0.652231566745])
_RAY_AGAIN = np.array([-0.5773502691896258, 0.2113248654051871, 0.7886751345948129])


def merge_vertices(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shared vertices of triangles (n, 3, 3): (faces (n, 3) int, vertices (m, 3)).

    Vertices are numbered in order of first appearance and keep the coordinates of that
    first corner.
    """
    corners = triangles.reshape(-1, 3)
    keys = np.round(corners * 10**MERGE_DIGITS).astype(np.int64)
    # A stable sort of the rows puts each vertex's first corner first in its run.
    order = np.lexsort(keys.T[::-1])
    ranked = keys[order]
    new = np.r_[True, np.any(ranked[1:] != ranked[:-1], axis=1)]
    first = order[new]
    label = np.empty(len(corners), np.int64)
    label[order] = np.cumsum(new) - 1
    # Number the vertices by first appearance, as trimesh does.
    rank = np.empty(len(first), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[label].reshape(-1, 3), corners[np.sort(first)]


def _edges(faces: np.ndarray) -> np.ndarray:
    """(3n, 2) directed edges, face by face: (a, b), (b, c), (c, a)."""
    return faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)


def _edge_uses(edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each directed edge (`_edges`), the index of its undirected edge and how many edges share that one."""
    edges = np.sort(edges, axis=1)
    _, index, counts = np.unique(edges[:, 0] * (int(edges.max(initial=0)) + 1) + edges[:, 1], return_inverse=True,
                                 return_counts=True)
    return index, counts[index]


def is_watertight(faces: np.ndarray) -> bool:
    """Every edge used by exactly two faces (and at least one face)."""
    return len(faces) > 0 and bool((_edge_uses(_edges(faces))[1] == 2).all())


def _twice(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two uses (directed-edge indices) of each edge used exactly twice, and whether both
    traverse it in the same direction (one of the faces is wound the other way)."""
    edges = _edges(faces)
    index, uses = _edge_uses(edges)
    shared = np.flatnonzero(uses == 2)
    order = shared[np.argsort(index[shared], kind="stable")]
    first, second = order[0::2], order[1::2]
    return first, second, edges[first, 0] == edges[second, 0]


def _pairs(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Adjacent faces: (f, g, same) for each edge used by exactly two different faces (`_twice`)."""
    first, second, same = _twice(faces)
    f, g = first // 3, second // 3
    keep = f != g
    return f[keep], g[keep], same[keep]


def is_winding_consistent(faces: np.ndarray) -> bool:
    """At least one face, and every edge used twice traversed once in each direction."""
    return len(faces) > 0 and not _twice(faces)[2].any()


def _labels(count: int, f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Connected-component label of each of `count` nodes joined by edges (f, g): the smallest node of each."""
    label = np.arange(count)
    while True:
        a, b = label[f], label[g]
        hook = a != b
        if not hook.any():
            return label
        np.minimum.at(label, np.maximum(a, b)[hook], np.minimum(a, b)[hook])
        while True:  # pointer jumping: every node points at its root again
            jumped = label[label]
            if np.array_equal(jumped, label):
                break
            label = jumped


def components(faces: np.ndarray) -> list[np.ndarray]:
    """Face indices of each face-adjacency component, ordered by their first face."""
    f, g, _ = _pairs(faces)
    label = _labels(len(faces), f, g)
    order = np.argsort(label, kind="stable")
    starts = np.flatnonzero(np.r_[True, label[order][1:] != label[order][:-1]])
    return np.split(order, starts[1:])


def consistent_winding(faces: np.ndarray) -> np.ndarray:
    """(n,) True for the faces to reverse so that adjacent faces traverse shared edges oppositely.

    Each component keeps the winding of its first face; for a closed orientable part the
    result is one of its two consistent orientations (the signed volume picks between them).
    """
    f, g, same = _pairs(faces)
    u, v, s = np.r_[f, g], np.r_[g, f], np.r_[same, same]
    flip = np.full(len(faces), -1, np.int8)
    label = _labels(len(faces), f, g)
    flip[label == np.arange(len(faces))] = 0  # each component's first face
    while True:  # breadth first, one level of faces at a time
        step = (flip[u] >= 0) & (flip[v] < 0)
        if not step.any():
            return flip > 0
        targets, first = np.unique(v[step], return_index=True)
        flip[targets] = flip[u[step][first]] ^ s[step][first]


def signed_volume(triangles: np.ndarray) -> float:
    """Volume enclosed by triangles (n, 3, 3): positive for outward normals (divergence theorem).

    V = sum over faces of (x-component of the face's edge cross product) times the sum of
    its three vertices' x, over 6, recentred on the middle of a sample of the vertices;
    the operations are trimesh's (`triangles.mass_properties`), in its order.
    """
    crosses = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 1])
    sample = triangles[:: len(triangles) // 10 + 1].reshape(-1, 3)
    x = triangles[:, :, 0] - (sample.min(axis=0)[0] + sample.max(axis=0)[0]) / 2.0
    return float((crosses[:, 0] * (x[:, 0] + x[:, 1] + x[:, 2])).sum() / 6.0)


def inside(triangles: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(p,) True for points strictly inside the closed surface of triangles (k, 3, 3).

    Counts the crossings of a ray from each point (Embree, float32 after recentring): odd is
    inside. Rays the other way must agree; where they do not and both cross something (a ray
    through an edge or a vertex), a third direction decides. A point that either ray finds
    on the surface (within 1e-6 of the diagonal) is outside, as trimesh's test found such
    points (an element straddling the edge of a face it touches stays exposed).
    """
    flat = triangles.reshape(-1, 3)
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    out = np.zeros(len(points), bool)
    box = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
    if not len(box):
        return out
    from .visibility import _scene  # Embree: deferred with the ray tracer itself

    centre = 0.5 * (lo + hi)
    scene = _scene(triangles - centre)
    step = 1e-6 * max(float(np.linalg.norm(hi - lo)), 1e-300)
    p = points[box] - centre
    (forward, near_f), (backward, near_b) = (_crossings(scene, p, d, step) for d in (_RAY, -_RAY))
    agree = forward % 2 == backward % 2
    out[box[agree]] = forward[agree] % 2 == 1
    broken = ~agree & (forward > 0) & (backward > 0)
    out[box[broken]] = _crossings(scene, p[broken], _RAY_AGAIN, step)[0] % 2 == 1
    out[box[(near_f < step) | (near_b < step)]] = False
    return out


def _crossings(scene, points: np.ndarray, direction: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Surfaces a ray from each point along `direction` crosses (closest hits, each ray moved `step`
    past its hit), and the distance to the first (inf for none)."""
    count = np.zeros(len(points), np.int64)
    first = np.full(len(points), np.inf)
    origin = points.astype(np.float32)
    d = np.tile(direction.astype(np.float32), (len(points), 1))
    live = np.arange(len(points))
    while len(live):
        hit = scene.run(origin[live], d[live], output=1)
        ok = hit["primID"] >= 0
        live, tfar = live[ok], hit["tfar"][ok]
        first[live[count[live] == 0]] = tfar[count[live] == 0]
        count[live] += 1
        origin[live] += (tfar[:, None] + np.float32(step)) * d[live]
    return count, first
