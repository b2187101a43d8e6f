"""Reading STL and Wavefront OBJ files into named groups of triangles, with numpy alone.

The command line reads these two formats without trimesh, whose import (scipy, networkx)
costs more than a whole `disturb run`. The groups, their names and the order of the
triangles are those the loader gave when it went through `trimesh.load_scene(path,
split_objects=True, group_material=False, process=False)` (trimesh 4-5), so configurations
and `disturb init` keep naming the same groups and every load sums in the same order:

- binary STL: one group named after the file;
- ASCII STL: one group per `solid NAME ... endsolid`, in reverse file order; an unnamed
  solid is `geometry_N`, a repeated name gets `_N` (trimesh's `unique_name`);
- OBJ: one group per `o NAME`, in order of first appearance (faces before any `o` form a
  group named after the file); `g` lines do not split groups; a group's material is the
  last `usemtl` before its last run of faces, when the first `mtllib` file defines it,
  else `material_0` when all its faces give texture coordinates (trimesh's default material).
  Polygons are fanned from their first vertex, quads split into (0, 1, 2) and (2, 3, 0); a
  group whose face lines are all alike (as many numbers, `/` counted as a space) and are
  quads lists every first triangle before the second ones, as trimesh does; otherwise each
  face's triangles stay together.
  Face indices count from 1; negative ones count back from the last vertex read so far
  (the OBJ specification; trimesh counts back from the file's last vertex, which agrees
  when every face follows every vertex).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

# Formats this module reads; the loader takes any other through trimesh.
SUFFIXES = (".stl", ".obj")
# Binary STL: an 80-byte header, a uint32 triangle count, then 50 bytes per triangle.
_STL_RECORD = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])
_STL_HEADER = 84


class MeshFileError(ValueError):
    """A file of a supported format whose content cannot be read as triangles."""


def read_groups(path: Path) -> list[tuple[str, np.ndarray, str | None]]:
    """The groups of an STL or OBJ file: (name, triangles (k, 3, 3) float64, material or None).

    Names may repeat only where trimesh's would (the loader makes them unique); groups
    without triangles are left out.

    Raises
    ------
    MeshFileError
        Malformed numbers, face indices out of range, vertex counts that do not make triangles.
    """
    data = path.read_bytes()
    if path.suffix.lower() == ".stl":
        return _stl(data, path.name)
    return _obj(data, path)


def unique_name(start: str, taken) -> str:
    """`start`, or the first of `start_N` (N counting on from a trailing `_N`) not in `taken`;
    an empty `start` becomes `geometry_N` (trimesh.util.unique_name)."""
    if start and start not in taken:
        return start
    increment, formatter = 0, "geometry_{}"
    if start:
        formatter = start + "_{}"
        if "_" in start:
            head, tail = start.rsplit("_", 1)
            try:
                increment, formatter = int(tail), head + "_{}"
            except ValueError:
                pass
    for i in range(increment + 1, 2 + increment + len(taken)):
        if formatter.format(i) not in taken:
            return formatter.format(i)
    raise AssertionError("unreachable: more candidates than taken names")


def _decode(data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _floats(tokens: list[str], what: str) -> np.ndarray:
    try:
        return np.array(tokens, dtype=float)
    except ValueError:
        raise MeshFileError(f"{what}: expected numbers") from None


def _stl(data: bytes, file_name: str) -> list[tuple[str, np.ndarray, str | None]]:
    if len(data) >= _STL_HEADER:
        count = int(np.frombuffer(data, "<u4", 1, 80)[0])
        if len(data) - _STL_HEADER == count * _STL_RECORD.itemsize:
            records = np.frombuffer(data, _STL_RECORD, count, _STL_HEADER)
            return [(file_name, records["vertices"].astype(float), None)] if count else []
    mixed = _decode(data).strip()
    text = mixed.lower()
    solids: dict[str, np.ndarray] = {}
    position = 0
    while True:
        start, end = text.find("solid", position), text.find("endsolid", position)
        position = end + len("endsolid")
        if start < 0 or end < 0:
            break
        if start > end:
            raise MeshFileError("`endsolid` precedes `solid`")
        solid = text[start:end]
        # The first line of each piece after "vertex" holds its three coordinates.
        values = _floats([t for piece in solid.split("vertex")[1:] for t in piece[: piece.find("\n")].split()],
                         "vertex")
        if len(values) < 3:
            continue
        if len(values) % 9:
            raise MeshFileError(f"{len(values)} vertex coordinates do not make whole triangles")
        newline = solid.find("\n")
        name = mixed[start : start + newline][6:].strip() if newline >= 0 else ""
        solids[unique_name(name, solids)] = values.reshape(-1, 3, 3)
    # A scene of several solids lists them in reverse file order.
    return [(name, tri, None) for name, tri in reversed(solids.items())]


def _obj(data: bytes, path: Path) -> list[tuple[str, np.ndarray, str | None]]:
    text = _decode(data).replace("\r\n", "\n").replace("\\\n", "")
    lines = text.strip().split("\n")
    materials = _mtl_names(text, path.parent)
    vertices: list[list[str]] = []
    textures = 0
    # Per group (object name or None): polygons (vertex index lists), material, texture indices of every corner.
    groups: dict[str | None, list] = {}
    obj = material = None
    started = False
    last_face = max((i for i, line in enumerate(lines) if line.startswith("f ")), default=-1)
    for i, line in enumerate(lines):
        if line.startswith("v "):
            vertices.append(line.split()[1:4])
            continue
        textures += line.startswith("vt ")
        started = started or line.startswith(("usemtl ", "o ", "f ", "g ", "s "))
        if not started or i > last_face:
            continue
        if line.startswith("o "):
            if line[2:].strip() or not _blank_until_split(lines, i + 1, last_face):
                obj = line[2:].strip()
        elif "usemtl " in line:
            material = line[line.index("usemtl ") + 6 :].strip()
        elif line[:1] == "f" and line[1:2].isspace():
            group = groups.setdefault(obj, [[], None, [], set()])
            face, uv = _face(line[1:].split(), len(vertices))
            group[0].append(face)
            group[1] = material
            group[2].append(uv)
            group[3].add(len(line[1:].replace("/", " ").split()))
    if not vertices:
        return []
    v = _floats(vertices, "v")
    if v.ndim != 2 or v.shape[1] != 3:
        raise MeshFileError("every v line needs three coordinates")
    named: list[tuple[str, np.ndarray, str | None]] = []
    taken: set[str] = set()
    # trimesh names the groups from the last one back: that order decides `_N` suffixes.
    for key, (faces, mtl, uvs, columns) in reversed(groups.items()):
        name = unique_name(path.name if key is None else key, taken)
        taken.add(name)
        corners = _triangulate(faces, len(columns) == 1)
        if corners.size and (corners.max() >= len(v) or corners.min() < 0):
            raise MeshFileError(f"group {name!r}: a face refers to a vertex the file does not have ({len(v)} vertices)")
        if len(corners):
            textured = textures and all(uv is not None and all(-textures <= k < textures for k in uv) for uv in uvs)
            named.append((name, v[corners], mtl if mtl in materials else "material_0" if textured else None))
    return named[::-1]


def _blank_until_split(lines: list[str], start: int, last_face: int) -> bool:
    """Only blank lines from `start` to the next `o` or `usemtl`: trimesh then drops an unnamed `o`
    (it splits the text there and strips the piece to "o", no longer an object line)."""
    for line in lines[start : last_face + 1]:
        if line.startswith("o ") or "usemtl " in line:
            return True
        if line.strip():
            return False
    return True


def _face(tokens: list[str], count: int) -> tuple[list[int], list[int] | None]:
    """0-based vertex indices of one `f` line (`count` vertices read so far), and its texture
    indices as trimesh indexes them (None unless every corner gives one)."""
    fields = [t.split("/") for t in tokens]
    try:
        index = [int(f[0]) for f in fields]
    except ValueError:
        raise MeshFileError(f"f {' '.join(tokens)}: expected vertex indices") from None
    if 0 in index:
        raise MeshFileError(f"f {' '.join(tokens)}: vertex indices count from 1 (or back from -1)")
    try:
        uv = [k - 1 if k > 0 else k for k in (int(f[1]) for f in fields)]
    except (IndexError, ValueError):
        uv = None
    return [k - 1 if k > 0 else count + k for k in index], uv


def _triangulate(faces: list[list[int]], alike: bool) -> np.ndarray:
    """Corner indices (m, 3) of a group's faces: fans, quads split; `alike` lines of quads first halves first."""
    faces = [f for f in faces if len(f) >= 3]
    if alike and faces and len(faces[0]) == 4:
        quads = np.array(faces)
        return np.concatenate([quads[:, [0, 1, 2]], quads[:, [2, 3, 0]]])
    triangles = []
    for f in faces:
        if len(f) == 4:
            triangles += [[f[0], f[1], f[2]], [f[2], f[3], f[0]]]
        else:
            triangles += [[f[0], f[k], f[k + 1]] for k in range(1, len(f) - 1)]
    return np.array(triangles, dtype=np.int64).reshape(-1, 3)


def _mtl_names(text: str, folder: Path) -> set[str]:
    """Material names of the first `mtllib` file, looked up inside the OBJ's folder; none if unreadable."""
    at = text.find("mtllib")
    if at < 0:
        return set()
    name = text[at + 6 : text.find("\n", at)].strip()
    root = folder.resolve()
    for candidate in (name, name.lstrip("/"), Path(name).name):
        try:
            mtl = (root / candidate).resolve()
            if mtl.is_relative_to(root) and mtl.is_file():
                lines = _decode(mtl.read_bytes()).strip().splitlines()
                return {" ".join(line.split()[1:]) for line in lines
                        if len(line.split()) > 1 and line.split()[0].lower() == "newmtl"}
        except OSError:
            continue
    return set()
