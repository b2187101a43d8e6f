"""Summing per-element forces into force and torque about the centre of mass.

Every model returns `ElementLoads`: per element a force and its moment about the body
origin. Carrying the moment rather than one point of application lets a model put parts
of an element's force at different points (the lit centroid for the incident flux, the
element centroid for thermal emission) and still sum exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .vectors import cross


@dataclass
class ElementLoads:
    """Per-element loads, body frame.

    Attributes
    ----------
    force : (..., n, 3)
        Force on each element, N.
    moment : (..., n, 3)
        Moment of that force about the body-frame origin, N m.
    """

    force: np.ndarray
    moment: np.ndarray

    def __add__(self, other: "ElementLoads") -> "ElementLoads":
        return ElementLoads(self.force + other.force, self.moment + other.moment)


@dataclass
class Loads:
    """Force and torque about the centre of mass, in total and per group.

    Attributes
    ----------
    force : (..., 3)
        N, body frame.
    torque : (..., 3)
        N m, about the centre of mass, body frame.
    panel_force, panel_torque : (..., g, 3)
        The same per group, in the order of `groups`.
    groups : list of str
        Group names.
    """

    force: np.ndarray
    torque: np.ndarray
    panel_force: np.ndarray
    panel_torque: np.ndarray
    groups: list[str]

    def __add__(self, other: "Loads") -> "Loads":
        return Loads(
            self.force + other.force,
            self.torque + other.torque,
            self.panel_force + other.panel_force,
            self.panel_torque + other.panel_torque,
            self.groups,
        )

    def by_panel(self, index: tuple = ()) -> dict[str, dict[str, list[float]]]:
        """{group: {"force": [...], "torque": [...]}} for one case of a batch."""
        return {
            name: {"force": self.panel_force[index][g].tolist(), "torque": self.panel_torque[index][g].tolist()}
            for g, name in enumerate(self.groups)
        }


def total(loads: ElementLoads, sums: "GroupSums", center_of_mass: np.ndarray) -> Loads:
    """Sum element loads into totals about `center_of_mass` (body frame, m), per group of `sums` (the surface's
    `GroupSums`: its one-hot matrix, made once).

    The torque about the centre of mass is `sum(moment) - r_cg x sum(force)`, the same as
    summing `(r_e - r_cg) x dF` (3.167, 4.32) over elements.
    """
    # (g, n) @ (..., n, 3): BLAS, about 4x faster than the equivalent einsum.
    panel_force = np.matmul(sums.one_hot.T, loads.force)
    panel_moment = np.matmul(sums.one_hot.T, loads.moment)
    panel_torque = panel_moment - cross(np.asarray(center_of_mass, float), panel_force)
    return Loads(panel_force.sum(axis=-2), panel_torque.sum(axis=-2), panel_force, panel_torque, list(sums.groups))


@dataclass
class SurfaceLoads:
    """Per-element loads of the form `dF = a n + b v`, for m cases and n elements.

    Both surface models have this form: aerodynamics with `v = u` (the flow direction),
    radiation with `v = s` (the photons' direction). Keeping the two scalars per element
    rather than the (m, n, 3) forces and moments lets the totals be matrix products over
    per-element constants (`n`, `c x n`, `c`), which is what makes the physics cheap next
    to the rays.

    Attributes
    ----------
    a, b : (m, n)
        Force components along the element normal and along `v`, N.
    v : (m, 3)
        The case's direction (unit, body frame).
    index : tuple of two (k,) int arrays
        (case, element) pairs where part of the force acts away from the element centroid.
    lever : (k, 3)
        The offset of that part's point from the centroid, m.
    a_lever, b_lever : (k,)
        That part's components along `n` and `v`, N: the moment about the body origin gains
        `lever x (a_lever n + b_lever v)` over `c x (a n + b v)`.
    """

    a: np.ndarray
    b: np.ndarray
    v: np.ndarray
    index: tuple[np.ndarray, np.ndarray]
    lever: np.ndarray
    a_lever: np.ndarray
    b_lever: np.ndarray

    def elements(self, normals: np.ndarray, centroids: np.ndarray) -> ElementLoads:
        """The per-element forces and moments, (m, n, 3)."""
        force = self.a[..., None] * normals + self.b[..., None] * self.v[:, None, :]
        moment = np.cross(centroids, force)
        rows, cols = self.index
        if len(rows):
            moment[rows, cols] += np.cross(self.lever, self._lever_force(normals))
        return ElementLoads(force, moment)

    def _lever_force(self, normals: np.ndarray) -> np.ndarray:
        rows, cols = self.index
        return self.a_lever[:, None] * normals[cols] + self.b_lever[:, None] * self.v[rows]


@dataclass
class GroupSums:
    """Per-element constants that turn `SurfaceLoads` into per-group sums, built once per surface.

    Attributes
    ----------
    one_hot : (n, g)
        1 where element i belongs to group g.
    normal, moment_arm, centroid : (n, 3 g)
        `1_g n`, `1_g (c x n)` and `1_g c` per element, laid out group by group.
    normals : (n, 3)
        Element normals (for the lever corrections).
    group : (n,) int
        Group of each element.
    groups : list of str
    """

    one_hot: np.ndarray
    normal: np.ndarray
    moment_arm: np.ndarray
    centroid: np.ndarray
    normals: np.ndarray
    group: np.ndarray
    groups: list[str]

    @classmethod
    def of(cls, normals: np.ndarray, centroids: np.ndarray, group: np.ndarray, groups: list[str]) -> "GroupSums":
        n, g = len(group), len(groups)
        one_hot = np.zeros((n, g))
        one_hot[np.arange(n), group] = 1.0
        per_group = lambda x: (one_hot[:, :, None] * x[:, None, :]).reshape(n, 3 * g)
        return cls(one_hot, per_group(normals), per_group(np.cross(centroids, normals)), per_group(centroids), normals, group, list(groups))


def total_surface(loads: SurfaceLoads, sums: GroupSums, center_of_mass: np.ndarray) -> Loads:
    """`total` of `SurfaceLoads` without building per-element arrays.

    Per group g: `F_g = a @ (1_g n) + (b @ 1_g) v` and, about the body origin,
    `M_g = a @ (1_g c x n) + (b @ 1_g c) x v` plus the lever corrections.
    """
    m, g = len(loads.a), len(sums.groups)
    b_sum = loads.b @ sums.one_hot
    panel_force = (loads.a @ sums.normal).reshape(m, g, 3) + b_sum[:, :, None] * loads.v[:, None, :]
    panel_moment = (loads.a @ sums.moment_arm).reshape(m, g, 3)
    panel_moment += cross((loads.b @ sums.centroid).reshape(m, g, 3), loads.v[:, None, :])
    rows, cols = loads.index
    if len(rows):
        np.add.at(panel_moment, (rows, sums.group[cols]), np.cross(loads.lever, loads._lever_force(sums.normals)))
    panel_torque = panel_moment - cross(np.asarray(center_of_mass, float), panel_force)
    return Loads(panel_force.sum(axis=-2), panel_torque.sum(axis=-2), panel_force, panel_torque, sums.groups)


def zero(groups: list[str], batch: tuple[int, ...] = ()) -> Loads:
    """Loads of a disabled model: zero everywhere."""
    g = len(groups)
    return Loads(np.zeros(batch + (3,)), np.zeros(batch + (3,)), np.zeros(batch + (g, 3)), np.zeros(batch + (g, 3)), list(groups))
