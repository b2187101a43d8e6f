"""Small test geometries for the reflection models, built straight into a `Tracer` (no mesh file)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from disturb.materials import Material, MaterialArrays
from disturb.raytrace import Tracer
from disturb.visibility import Visibility


@dataclass
class Scene:
    tracer: Tracer
    triangles: np.ndarray
    normals: np.ndarray
    areas: np.ndarray
    centroids: np.ndarray

    def material(self, **kw) -> MaterialArrays:
        return MaterialArrays.from_materials([Material(**kw)], np.zeros(len(self.normals), int))


def quad(corner, a, b, normal) -> list[np.ndarray]:
    """Two triangles of the parallelogram corner + [0, 1] a + [0, 1] b, wound so their normal is along `normal`."""
    p0, a, b = (np.asarray(x, float) for x in (corner, a, b))
    out = []
    for tri in (np.array([p0, p0 + a, p0 + a + b]), np.array([p0, p0 + a + b, p0 + b])):
        out.append(tri if np.cross(tri[1] - tri[0], tri[2] - tri[0]) @ normal > 0 else tri[[0, 2, 1]])
    return out


def scene(triangles: np.ndarray, two_sided: bool = False, samples: int = 16, closed: bool = False) -> Scene:
    """Elements of `triangles` (and of their reversed copies if `two_sided`), each triangle once as a blocker; `closed`
    marks them a closed part (no molecule meets a triangle's rear first)."""
    triangles = np.asarray(triangles, float)
    k = len(triangles)
    exposed = np.concatenate([triangles, triangles[:, ::-1]]) if two_sided else triangles
    cross = np.cross(exposed[:, 1] - exposed[:, 0], exposed[:, 2] - exposed[:, 0])
    areas = 0.5 * np.linalg.norm(cross, axis=1)
    normals = cross / (2.0 * areas[:, None])
    vis = Visibility(exposed, normals, blockers=triangles, samples=samples, threads=2)
    blocker_of = np.r_[np.arange(k), np.arange(k)] if two_sided else np.arange(k)
    back = np.r_[np.zeros(k, bool), np.ones(k, bool)] if two_sided else np.zeros(k, bool)
    return Scene(Tracer(vis, exposed, normals, blocker_of, back, np.full(len(exposed), closed)), exposed, normals, areas,
                 exposed.mean(axis=1))


def dihedral(side: float = 1.0, height: float = 1.0) -> Scene:
    """A 90-degree dihedral of two equal mirrors (each side x height) along z, open towards +x."""
    h = np.sqrt(0.5)
    first = quad([0, 0, 0], [side * h, -side * h, 0], [0, 0, height], [h, h, 0])
    second = quad([0, 0, 0], [side * h, side * h, 0], [0, 0, height], [h, -h, 0])
    return scene(np.array(first + second))


def plate(incidence: float) -> Scene:
    """A two-sided 1 x 1 m plate whose front normal makes angle `incidence` (rad) with +x, tilted about z."""
    n = np.array([np.cos(incidence), np.sin(incidence), 0.0])
    t = np.array([-np.sin(incidence), np.cos(incidence), 0.0])
    return scene(np.array(quad(-0.5 * t - [0, 0, 0.5], t, [0, 0, 1.0], n)), two_sided=True)
