"""Mass properties of a spacecraft from its surface triangles.

A closed part is a uniform solid: its volume integrals are sums over the signed
tetrahedra that each triangle forms with a reference point, so outward normals give
positive volumes and inward ones cancel out of the result. An open part is a uniform thin
shell (constant mass per area). Parts with their own masses combine by the parallel-axis
theorem. The inertia matrix is the seed's (2.11), ``J = int (r.r I - r r^T) dm``, about
the centre of mass, in the mesh's (body) axes; off-diagonal entries are minus the products
of inertia.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DisturbError


def _part_moments(tri: NDArray[np.float64], closed: bool, label: str) -> tuple[NDArray, NDArray]:
    """Centroid (3,) and covariance ``int (x-c)(x-c)^T dmeasure / measure`` (3, 3) of one part."""
    # Recentring on the mean vertex keeps the sums well conditioned far from the origin.
    ref = tri.reshape(-1, 3).mean(axis=0)
    p = tri - ref
    a, b, c = p[:, 0], p[:, 1], p[:, 2]
    s = a + b + c
    outer = np.einsum("nki,nkj->nij", p, p) + np.einsum("ni,nj->nij", s, s)
    if closed:
        # Tetrahedron (ref, a, b, c): uniform barycentric moments give centroid s/4 and
        # second moment (sum v v^T + s s^T)/20.
        w = np.einsum("ni,ni->n", a, np.cross(b, c)) / 6.0
        first, second = s / 4.0, outer / 20.0
    else:
        # Triangle: centroid s/3, second moment (sum v v^T + s s^T)/12.
        w = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=-1)
        first, second = s / 3.0, outer / 12.0
    measure = w.sum()
    scale = np.abs(w).sum()
    if scale == 0.0 or abs(measure) <= 1e-12 * scale:
        what = "encloses no volume (is it really closed?)" if closed else "has no area"
        raise DisturbError(f"triangles: part {label} {what}")
    centroid = np.einsum("n,ni->i", w, first) / measure
    covariance = np.einsum("n,nij->ij", w, second) / measure - np.outer(centroid, centroid)
    return ref + centroid, covariance


def mass_properties(
    triangles: ArrayLike,
    mass: float | None,
    closed: bool | Mapping[Hashable, bool],
    groups: ArrayLike | None = None,
    group_masses: Mapping[Hashable, float] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centre of mass and inertia matrix of uniform solids and thin shells.

    Parameters
    ----------
    triangles : array_like, shape (n, 3, 3), m
        Triangle vertices in body axes (triangle, vertex, xyz). For a closed part the
        triangles must form a closed surface; their winding may be all outward or all inward.
    mass : float or None, kg
        Total mass. Required without ``group_masses``; with them it may be None, or must
        equal their sum (to 1e-9 relative).
    closed : bool or mapping of group label -> bool
        True: the part is a uniform solid bounded by its triangles. False: a uniform thin
        shell of constant mass per area. A mapping gives the flag per group.
    groups : array_like, shape (n,), optional
        Group label of each triangle (e.g. the OBJ object or STL solid it came from).
    group_masses : mapping of group label -> float, optional, kg
        Mass of each group; every group needs one. Each group is its own uniform part.

    Returns
    -------
    com : ndarray, shape (3,), m
        Centre of mass in body axes.
    inertia : ndarray, shape (3, 3), kg m^2
        Inertia matrix (2.11) about ``com``, in body axes.

    Raises
    ------
    ValueError
        On malformed triangles, a non-positive mass, missing or inconsistent group data, or
        a part with zero volume (closed) or zero area (open).
    """
    tri = np.asarray(triangles, dtype=float)
    if tri.ndim != 3 or tri.shape[1:] != (3, 3) or tri.shape[0] == 0:
        raise DisturbError(f"triangles: expected shape (n, 3, 3) with n >= 1, got {tri.shape}")
    if not np.all(np.isfinite(tri)):
        raise DisturbError("triangles: expected finite vertex coordinates")

    if group_masses is None:
        if groups is not None:
            raise DisturbError("group_masses: expected a mass per group when groups is given")
        if isinstance(closed, Mapping):
            raise DisturbError("closed: expected a bool when no groups are given")
        parts = [(tri, bool(closed), mass, "(whole mesh)")]
    else:
        if groups is None:
            raise DisturbError("groups: expected a group label per triangle when group_masses is given")
        labels = np.asarray(groups)
        if labels.shape != (tri.shape[0],):
            raise DisturbError(f"groups: expected shape ({tri.shape[0]},), one label per triangle, got {labels.shape}")
        present = list(np.unique(labels, return_index=True)[0])  # plain np.unique imports numpy.ma (~40 ms)
        for name in group_masses:
            if name not in present:
                raise DisturbError(f"group_masses: group {name!r} has no triangles")
        parts = []
        for name in present:
            if name not in group_masses:
                raise DisturbError(f"group_masses: no mass for group {name!r}")
            if isinstance(closed, Mapping):
                if name not in closed:
                    raise DisturbError(f"closed: no flag for group {name!r}")
                flag = bool(closed[name])
            else:
                flag = bool(closed)
            parts.append((tri[labels == name], flag, group_masses[name], repr(name)))
        total = float(sum(group_masses.values()))
        if mass is not None and not np.isclose(mass, total, rtol=1e-9, atol=0.0):
            raise DisturbError(f"mass: expected the sum of group_masses ({total} kg), got {mass}")

    masses, centroids, own = [], [], []
    for part, flag, m, label in parts:
        if m is None or not np.isfinite(m) or m <= 0.0:
            raise DisturbError(f"mass: expected a finite mass > 0 kg for part {label}, got {m}")
        centroid, cov = _part_moments(part, flag, label)
        masses.append(float(m))
        centroids.append(centroid)
        own.append(m * (np.trace(cov) * np.eye(3) - cov))
    masses_a = np.array(masses)
    centroids_a = np.array(centroids)
    com = masses_a @ centroids_a / masses_a.sum()
    d = centroids_a - com
    # Parallel-axis theorem: J = sum J_k + m_k (|d_k|^2 I - d_k d_k^T).
    shift = masses_a @ np.einsum("ki,ki->k", d, d) * np.eye(3) - np.einsum("k,ki,kj->ij", masses_a, d, d)
    inertia = np.sum(own, axis=0) + shift
    return com, 0.5 * (inertia + inertia.T)


def principal_axes(inertia: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Principal moments and axes of an inertia matrix.

    Parameters
    ----------
    inertia : array_like, shape (3, 3), kg m^2
        Symmetric inertia matrix (2.11) in body axes.

    Returns
    -------
    moments : ndarray, shape (3,), kg m^2
        Principal moments, ascending.
    axes : ndarray, shape (3, 3)
        Unit principal axes in body axes as columns (``axes[:, k]`` belongs to
        ``moments[k]``), right-handed (det = +1), so that
        ``inertia = axes @ diag(moments) @ axes.T``.

    Raises
    ------
    ValueError
        If the matrix is not symmetric, or its moments are negative or violate the triangle
        inequality ``I_1 + I_2 >= I_3`` that every physical body satisfies.
    """
    j = np.asarray(inertia, dtype=float)
    if j.shape != (3, 3) or not np.all(np.isfinite(j)):
        raise DisturbError(f"inertia: expected a finite 3x3 matrix in kg m^2, got shape {j.shape}")
    tol = 1e-9 * np.abs(j).max()
    if not np.allclose(j, j.T, rtol=0.0, atol=tol):
        raise DisturbError("inertia: expected a symmetric matrix")
    moments, axes = np.linalg.eigh(0.5 * (j + j.T))
    if moments[0] < -tol or moments[0] + moments[1] < moments[2] - tol:
        raise DisturbError(f"inertia: principal moments {moments} are not those of a physical body")
    if np.linalg.det(axes) < 0.0:
        axes[:, 2] = -axes[:, 2]
    return moments, axes
