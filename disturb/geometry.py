"""Spacecraft surface: loading a mesh, units, named groups, element arrays, refinement.

Frame: the body frame is the mesh's own frame after scaling to metres. An element is one
flat triangle with an outward unit normal (counter-clockwise winding seen from outside).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from . import mesh_files
from .attitude import fibonacci_directions, flow_direction
from .cli_choices import MESH_SUFFIXES, MESH_UNITS
from .errors import DisturbError
from .mesh_topology import consistent_winding, components, inside, is_watertight, is_winding_consistent, merge_vertices, signed_volume
from .visibility import Visibility

# Metres per unit of each of `MESH_UNITS`.
UNITS = dict(zip(MESH_UNITS, (1.0, 0.01, 0.001, 0.0254)))

# Refining past this many elements is almost always a `max_edge` given in the wrong unit.
MAX_REFINED_ELEMENTS = 3_000_000
# Open pieces of one group tried for closed unions (pairwise: a CAD body of thousands of
# loose pieces is left as it is).
MAX_MERGED_PIECES = 64
# Directions from which `sheet_parts` looks at the back of each open part.
SHEET_DIRECTIONS = 32


@dataclass
class Surface:
    """Triangles of a spacecraft surface with a group per triangle.

    Attributes
    ----------
    triangles : (n, 3, 3) float64
        Vertex coordinates of each element, body frame, m.
    group : (n,) int
        Index into `group_names` for each element.
    group_names : list of str
        Group names in file order: OBJ objects, STL solids, glTF nodes.
    group_materials : dict
        Material name the file gives a group (OBJ `usemtl`), where it gives one.
    """

    triangles: np.ndarray
    group: np.ndarray
    group_names: list[str]
    group_materials: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.triangles)

    @cached_property
    def _cross(self) -> np.ndarray:
        t = self.triangles
        return np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])

    @cached_property
    def areas(self) -> np.ndarray:
        """(n,) element areas, m^2."""
        return 0.5 * np.linalg.norm(self._cross, axis=1)

    @cached_property
    def normals(self) -> np.ndarray:
        """(n, 3) outward unit normals, body frame."""
        return self._cross / (2.0 * self.areas[:, None])

    @cached_property
    def centroids(self) -> np.ndarray:
        """(n, 3) element centroids, body frame, m."""
        return self.triangles.mean(axis=1)

    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned bounding box, m."""
        flat = self.triangles.reshape(-1, 3)
        return np.array([flat.min(axis=0), flat.max(axis=0)])

    @cached_property
    def scale(self) -> float:
        """Length of the bounding-box diagonal, m."""
        return float(np.linalg.norm(self.bounds[1] - self.bounds[0]))

    def group_mask(self, name: str) -> np.ndarray:
        return self.group == self.group_names.index(name)

    def subset(self, mask: np.ndarray) -> "Surface":
        """The elements where `mask` is true, keeping the group table."""
        return Surface(self.triangles[mask], self.group[mask], self.group_names, self.group_materials, self.warnings)

    @property
    def present_groups(self) -> np.ndarray:
        """Indices of the groups that have elements, ascending."""
        # Not np.unique: without return_index it imports numpy.ma (~40 ms of the start-up).
        return np.flatnonzero(np.bincount(self.group, minlength=len(self.group_names)))

    @cached_property
    def parts(self) -> list[np.ndarray]:
        """Element indices of the edge-connected parts of each group, in group order.

        Parts are taken within a group because panels hinged on a bus share its edges: over the
        whole mesh the bus would not look closed. Faces are connected through edges that no
        third face uses (`mesh_topology`).
        """
        parts = []
        for g in self.present_groups:
            members = np.flatnonzero(self.group == g)
            parts += [members[c] for c in components(merge_vertices(self.triangles[members])[0])]
        return parts

    @cached_property
    def closed_parts(self) -> list[np.ndarray]:
        """Element indices of each connected part of a group that encloses a volume.

        Edges shared by three faces (a panel hinged on a bus edge, in one CAD body) do not
        connect faces, which cuts a closed bus into open pieces: open pieces of a group that
        share vertices and together are watertight are taken as one closed part.
        """
        closed, pieces = [], []
        for part in self.parts:
            (closed if _watertight(self.triangles[part]) else pieces).append(part)
        for g in self.present_groups:
            group = [p for p in pieces if self.group[p[0]] == g]
            if 1 < len(group) <= MAX_MERGED_PIECES:
                closed += _watertight_unions(self, group)
        return closed

    @cached_property
    def closed_mask(self) -> np.ndarray:
        """(n,) True for elements of a closed part."""
        mask = np.zeros(len(self), bool)
        for part in self.closed_parts:
            mask[part] = True
        return mask

    @cached_property
    def sheets(self) -> tuple[np.ndarray, list[np.ndarray]]:
        """`sheet_parts` of this surface, computed once."""
        return sheet_parts(self)


def _watertight(triangles: np.ndarray) -> bool:
    return is_watertight(merge_vertices(triangles)[0])


def _watertight_unions(surface: Surface, pieces: list[np.ndarray]) -> list[np.ndarray]:
    """Pairs of touching open `pieces` that together enclose a volume.

    Touching means sharing a vertex as `merge_vertices` shares them, the rule the watertight
    test applies: two open pieces whose union is watertight always share one.
    """
    faces = merge_vertices(surface.triangles[np.concatenate(pieces)])[0]
    ends = np.cumsum([len(p) for p in pieces])[:-1]
    left = [(p, set(f.ravel().tolist())) for p, f in zip(pieces, np.split(faces, ends))]
    found = []
    merged = True
    while merged:
        merged = False
        for i, j in itertools.combinations(range(len(left)), 2):
            (a, va), (b, vb) = left[i], left[j]
            if not va.isdisjoint(vb) and _watertight(surface.triangles[np.concatenate([a, b])]):
                found.append(np.concatenate([a, b]))
                del left[j], left[i]
                merged = True
                break
    return found


def load_surface(path: str | Path, units: str = "m") -> Surface:
    """Load a mesh file (STL, OBJ, PLY, glTF, OFF) into a `Surface` in metres.

    Groups: OBJ objects (`o`), the solids of an ASCII STL, the nodes of a glTF scene.
    Closed parts whose normals point inwards are turned outwards; open parts are kept
    as they are (their winding defines their front face).

    Raises
    ------
    DisturbError
        Missing or unreadable file, no triangles, non-finite vertices, unknown units.
    """
    path = Path(path)
    if units not in UNITS:
        raise DisturbError(f"units = {units!r} is not one of {', '.join(UNITS)}")
    if not path.is_file():
        raise DisturbError(f"{path}: mesh file not found")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise DisturbError(f"{path}: not a mesh file (expected one of {' '.join(MESH_SUFFIXES)})")
    if path.suffix.lower() in mesh_files.SUFFIXES:
        try:
            groups = mesh_files.read_groups(path)
        except (OSError, mesh_files.MeshFileError) as exc:
            raise DisturbError(f"{path}: cannot read as a mesh ({type(exc).__name__}: {exc})") from None
    else:
        groups = _trimesh_groups(path)
    parts = [tri for _, tri, _ in groups]
    names = [name for name, _, _ in groups]
    materials = {name: material for name, _, material in groups if material}
    if not parts:
        raise DisturbError(f"{path}: the mesh has no triangles")

    triangles = np.concatenate(parts) * UNITS[units]
    group = np.concatenate([np.full(len(p), i) for i, p in enumerate(parts)])
    if not np.isfinite(triangles).all():
        raise DisturbError(f"{path}: the mesh has non-finite (NaN or infinite) vertex coordinates")
    surface = Surface(triangles, group, _unique(names), materials)
    keep = surface.areas > 1e-14 * surface.scale**2
    if not keep.any():
        raise DisturbError(f"{path}: every triangle of the mesh has zero area")
    twins = _duplicates(surface)
    if twins.any():
        surface.warnings.append(f"{path}: {int(twins.sum()):,} faces repeat another face exactly and are removed "
                                "(each would double the force on its area)")
        keep &= ~twins
    if not keep.all():
        surface = surface.subset(keep)
    return orient_outwards(surface)


def _trimesh_groups(path: Path) -> list[tuple[str, np.ndarray, str | None]]:
    """(name, triangles, material) of each geometry trimesh reads from a file (PLY, glTF, OFF; any format in tests).

    The scene lists OBJ geometry in reverse file order and STL solids in file order; the
    loader sorts the nodes by the order their geometry was added, latest first.
    """
    import trimesh  # deferred: trimesh pulls in scipy and networkx (~1 s), only for the formats mesh_files does not read

    try:
        scene = trimesh.load_scene(path, split_objects=True, group_material=False, process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise DisturbError(f"{path}: cannot read as a mesh ({type(exc).__name__}: {exc})") from None
    groups = []
    nodes = list(scene.graph.nodes_geometry)
    order = {name: i for i, name in enumerate(scene.geometry)}
    nodes.sort(key=lambda node: -order[scene.graph[node][1]])
    for node in nodes:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry[geom_name]
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        tri = trimesh.transform_points(np.asarray(geom.vertices, float), transform)[geom.faces]
        name = str(geom_name if node == geom_name or node in ("", None) else node)
        material = getattr(getattr(geom.visual, "material", None), "name", None)
        groups.append((name, tri, str(material) if material else None))
    return groups


def file_bounds(path: str | Path) -> np.ndarray:
    """(2, 3) bounding box of a mesh file's triangles in its own units; NaN where it cannot be read."""
    path = Path(path)
    try:
        if path.suffix.lower() in mesh_files.SUFFIXES:
            flat = np.concatenate([tri.reshape(-1, 3) for _, tri, _ in mesh_files.read_groups(path)])
            return np.array([flat.min(axis=0), flat.max(axis=0)])
        import trimesh  # deferred, as in _trimesh_groups

        bounds = np.asarray(trimesh.load_scene(path, process=False).bounds, dtype=float)
    except Exception:  # any unreadable file: load_surface names the problem
        return np.full((2, 3), np.nan)
    return bounds if bounds.shape == (2, 3) else np.full((2, 3), np.nan)


def _duplicates(surface: Surface) -> np.ndarray:
    """(n,) True for every face with the same vertices, in the same turning order, as an earlier one.

    A face and its reverse (a sheet modelled as two faces back to back) are not duplicates.
    """
    faces = merge_vertices(surface.triangles)[0]
    # Rotate each face so its smallest vertex comes first: same cyclic order, same key.
    first = np.argmin(faces, axis=1)
    key = np.take_along_axis(faces, (first[:, None] + np.arange(3)) % 3, axis=1)
    _, index = np.unique(key, axis=0, return_index=True)
    twins = np.ones(len(faces), bool)
    twins[index] = False
    return twins


def _unique(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for name in names:
        n = seen.get(name, 0)
        out.append(name if n == 0 else f"{name}_{n}")
        seen[name] = n + 1
    return out


def orient_outwards(surface: Surface) -> Surface:
    """Flip the winding of closed parts that enclose a negative volume.

    A closed part with inconsistent winding (some faces in, some out) is rewound first.
    """
    triangles = surface.triangles.copy()
    for part in surface.parts:
        faces, vertices = merge_vertices(surface.triangles[part])
        if not is_watertight(faces):
            continue
        if not is_winding_consistent(faces):
            # The repaired faces take the shared vertices' coordinates (those of their first corner).
            faces = np.where(consistent_winding(faces)[:, None], faces[:, ::-1], faces)
            triangles[part] = vertices[faces]
        if signed_volume(vertices[faces]) < 0:
            triangles[part] = triangles[part][:, ::-1]
    out = Surface(triangles, surface.group, surface.group_names, surface.group_materials, surface.warnings)
    out.__dict__["parts"] = surface.parts  # turning faces keeps their edges: the same parts
    return out


def sheet_parts(surface: Surface) -> tuple[np.ndarray, list[np.ndarray]]:
    """Which open parts (edge-connected, per group) are single sheets, seen from behind.

    A part qualifies when it is not closed and the back faces of (by area) 99 % of it are
    seen from outside (one ray from each element's centroid) from at least one of
    SHEET_DIRECTIONS near-uniform directions. The second test keeps out an open part that
    still wraps a volume (a bus welded to its panels is not watertight): its inner faces
    are hidden from everywhere. Parts are classified one by one, so a CAD export with a
    closed bus and open panels in one body gets its panels recognised.

    Returns
    -------
    sheet : (n,) bool
        True for the elements of sheet parts.
    wrapping : list of (k,) int arrays
        Element indices of the open parts that are not sheets.
    """
    closed = surface.closed_mask
    sheet = np.zeros(len(surface), bool)
    members = np.flatnonzero(~closed)
    if not len(members):
        return sheet, []
    vis = Visibility(surface.triangles[members][:, ::-1], -surface.normals[members], blockers=surface.triangles, samples=1)
    d = flow_direction(fibonacci_directions(SHEET_DIRECTIONS).dcm)
    seen = np.zeros(len(surface), bool)
    seen[members] = (vis.lit(d).fraction > 0.0).any(axis=0)
    wrapping = []
    for part in surface.parts:
        if closed[part].all():
            continue
        area = surface.areas[part]
        if area[seen[part]].sum() >= 0.99 * area.sum():
            sheet[part] = True
        else:
            wrapping.append(part)
    return sheet, wrapping


def sheet_groups(surface: Surface) -> list[str]:
    """Names of the groups that are single sheets: no closed part, and every part a sheet (`sheet_parts`)."""
    sheet, _ = surface.sheets
    return [name for g, name in enumerate(surface.group_names)
            if (surface.group == g).any() and sheet[surface.group == g].all()]


def default_max_edge(surface: Surface) -> float:
    """Refinement edge length used when `visibility.max_edge = "auto"`: 1/25 of the diagonal.

    Chosen by `scripts/convergence_visibility.py`: with 16 samples per element the L-shape
    floor's lit fraction is within 0.9 % of the analytic value when the shadow edge runs
    along the element edges (the worst case: every element errs the same way) and within
    0.4 % for an oblique edge, over source elevations of 30-75 degrees.
    """
    return surface.scale / 25.0


def refine(surface: Surface, max_edge: float) -> tuple[Surface, np.ndarray]:
    """Split elements until no edge is longer than `max_edge` (m).

    Each split cuts a triangle into four similar ones, so the surface is unchanged.

    Returns
    -------
    surface : Surface
        The refined surface; groups carried over.
    parent : (m,) int
        For each new element, the index of the element it came from.
    """
    if not max_edge > 0:
        raise DisturbError(f"visibility.max_edge = {max_edge} must be a positive length in metres")
    edges = np.linalg.norm(surface.triangles - np.roll(surface.triangles, 1, axis=1), axis=2).max(axis=1)
    levels = np.ceil(np.log2(np.maximum(edges / max_edge, 1.0))).astype(int)
    expected = int(np.sum(4.0 ** levels))
    if expected > MAX_REFINED_ELEMENTS:
        raise DisturbError(
            f"visibility.max_edge = {max_edge:g} m would make {expected:,} elements "
            f"(limit {MAX_REFINED_ELEMENTS:,}); use a larger max_edge or check the mesh units"
        )
    triangles, parent = surface.triangles, np.arange(len(surface))
    for _ in range(int(levels.max(initial=0))):
        edges = np.linalg.norm(triangles - np.roll(triangles, 1, axis=1), axis=2).max(axis=1)
        split = edges > max_edge
        if not split.any():
            break
        a, b, c = (triangles[split, i] for i in range(3))
        ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
        children = np.stack(
            [np.stack(t, axis=1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))], axis=1
        ).reshape(-1, 3, 3)
        triangles = np.concatenate([triangles[~split], children])
        parent = np.concatenate([parent[~split], np.repeat(parent[split], 4)])
    order = np.argsort(parent, kind="stable")
    triangles, parent = triangles[order], parent[order]
    refined = Surface(triangles, surface.group[parent], surface.group_names, surface.group_materials)
    return refined, parent


def buried(surface: Surface, bodies: list[np.ndarray]) -> np.ndarray:
    """(n,) True for elements whose outer side lies inside one of the closed `bodies`.

    Two boxes that touch share a patch of faces pointing into each other; those faces
    see neither flow nor Sun, but a model would still give them lee-side thermal forces.
    An element is buried when a point just off its outer side is inside a closed body.

    Parameters
    ----------
    surface : Surface
        The elements to test.
    bodies : list of (k, 3, 3) arrays
        Triangles of each closed part, outward normals.
    """
    probe = surface.centroids + 1e-4 * surface.scale * surface.normals
    out = np.zeros(len(surface), bool)
    for tri in bodies:
        out |= inside(tri, probe)
    return out
