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

import re
import warnings
from pathlib import Path

import numpy as np

# Formats this module reads; the loader takes any other through trimesh.
SUFFIXES = (".stl", ".obj")
# Binary STL: an 80-byte header, a uint32 triangle count, then 50 bytes per triangle.
_STL_RECORD = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])
_STL_HEADER = 84
# Lines that open trimesh's block of faces in an OBJ file.
DIRECTIVES = ("usemtl ", "o ", "f ", "g ", "s ")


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


def _floats(tokens: list, what: str) -> np.ndarray:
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
    text = _decode(data).replace("\r\n", "\n").replace("\\\n", "").strip()
    lines = text.split("\n")
    # Line kinds from the first characters, vectorised: files run to millions of lines.
    head = np.array([line[:7] for line in lines], dtype="U7")
    is_v = np.strings.startswith(head, "v ")
    f_at = np.flatnonzero(np.strings.startswith(head, "f ") | np.strings.startswith(head, "f\t"))
    last_face = int(f_at[np.strings.startswith(head[f_at], "f ")].max(initial=-1))
    f_at = f_at[f_at <= last_face]
    if not is_v.any() or not len(f_at):
        return []
    v_at = np.flatnonzero(is_v)
    v = _vertices("\n".join([lines[i][2:] for i in v_at.tolist()]), len(v_at))
    # Directives count from the first directive line to the last face (trimesh's face block).
    start = int(np.flatnonzero(np.logical_or.reduce([np.strings.startswith(head, d) for d in DIRECTIVES]))[0])
    o_at = np.flatnonzero(np.strings.startswith(head, "o "))
    objects = [(i, lines[i][2:].strip()) for i in o_at if start <= i <= last_face]
    objects = [(i, name) for i, name in objects if name or not _blank_until_split(lines, i + 1, last_face)]
    m_at = np.flatnonzero(np.strings.startswith(head, "usemtl "))
    if text.count("usemtl ") > len(m_at):  # `usemtl` inside a line also counts for trimesh
        m_at = [i for i, line in enumerate(lines) if "usemtl " in line and not line.startswith("o ")]
    usemtl = [(i, lines[i][lines[i].index("usemtl ") + 6 :].strip()) for i in m_at if start <= i <= last_face]
    keys = [None] + [name for _, name in objects]
    key = np.searchsorted([i for i, _ in objects], f_at)
    mtl = np.searchsorted([i for i, _ in usemtl], f_at) - 1

    faces = [lines[i][1:] for i in f_at.tolist()]
    corners = "\n".join(faces)
    size = _token_counts(corners, len(faces))
    # The vertex index is each corner's first number: drop what follows a slash.
    index = _numbers(re.sub(r"/\S*", "", corners) if "/" in corners else corners, np.int64, "f lines: vertex indices")
    if len(index) != size.sum():
        raise MeshFileError("f lines: expected vertex indices")
    if (index == 0).any():
        raise MeshFileError("f lines: vertex indices count from 1 (or back from -1)")
    # Negative indices count back from the vertices read before their face line.
    before = np.repeat(np.searchsorted(v_at, f_at), size)
    index = np.where(index > 0, index - 1, before + index)
    first_corner = np.cumsum(size) - size

    materials = _mtl_names(text + "\n", path.parent)
    textures = int(np.strings.startswith(head, "vt ").sum())
    # Face rows of each object, objects in order of their first face (two `o` of one name are one object).
    ids = {name: n for n, name in enumerate(dict.fromkeys(keys))}
    names = list(ids)
    key = np.array([ids[k] for k in keys])[key]
    by_key = np.argsort(key, kind="stable")
    groups = sorted(((names[key[r[0]]], r) for r in np.split(by_key, np.flatnonzero(np.diff(key[by_key])) + 1)),
                    key=lambda item: item[1][0])
    # Numbers on each face line, `/` counted as a space: a group's quads are alike when these agree.
    slots = _token_counts(corners.replace("/", " "), len(faces)) if "/" in corners else size
    named: list[tuple[str, np.ndarray, str | None]] = []
    taken: set[str] = set()
    # trimesh names the groups from the last one back: that order decides `_N` suffixes.
    for group, rows in reversed(groups):
        name = unique_name(path.name if group is None else group, taken)
        taken.add(name)
        last = usemtl[mtl[rows[-1]]][1] if mtl[rows[-1]] >= 0 else None
        rows = rows[size[rows] >= 3]
        if not len(rows):
            continue
        alike = bool((size[rows] == 4).all() and (slots[rows] == slots[rows[0]]).all())
        triangles = index[_triangles(first_corner[rows], size[rows], alike)]
        if triangles.max() >= len(v) or triangles.min() < 0:
            raise MeshFileError(f"group {name!r}: a face refers to a vertex the file does not have ({len(v)} vertices)")
        textured = textures and _textured([faces[r] for r in rows], textures)
        material = last if last in materials else "material_0" if textured else None
        named.append((name, v[triangles], material))
    return named[::-1]


def _numbers(text: str, dtype, what: str) -> np.ndarray:
    """The whitespace-separated numbers of `text`, all of them or an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy warns where it stops before the end
        try:
            return np.fromstring(text, dtype=dtype, sep=" ") if text.strip() else np.zeros(0, dtype)
        except (ValueError, DeprecationWarning):
            raise MeshFileError(f"{what}: expected numbers") from None


def _token_counts(text: str, lines: int) -> np.ndarray:
    """(lines,) number of whitespace-separated tokens on each line of `text`."""
    b = np.frombuffer(text.encode(), np.uint8)
    space = np.isin(b, np.frombuffer(b" \t\n\v\f\r", np.uint8))
    starts = ~space & np.r_[True, space[:-1]]
    return np.bincount(np.cumsum(b == 10)[starts], minlength=lines)


def _vertices(rows: str, count: int) -> np.ndarray:
    """(n, 3) coordinates from the text after each `v ` (one line each): its first three numbers
    (colours or w after them are dropped)."""
    flat = _numbers(rows, float, "v")
    counts = _token_counts(rows, count)
    if counts.min() < 3:
        raise MeshFileError("every v line needs three coordinates")
    if (counts == 3).all():
        return flat.reshape(-1, 3)
    return flat[(np.cumsum(counts) - counts)[:, None] + np.arange(3)]


def _triangles(first: np.ndarray, size: np.ndarray, alike: bool) -> np.ndarray:
    """(m, 3) corner positions of the triangles of faces with corners `first` to `first + size`.

    Fans from the first corner, quads as (0, 1, 2), (2, 3, 0); `alike` quads (trimesh's
    vectorised path) give every first triangle, then every second one.
    """
    if alike:
        return np.concatenate([first[:, None] + [0, 1, 2], first[:, None] + [2, 3, 0]])
    count = size - 2
    face = np.repeat(np.arange(len(size)), count)
    k = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count) + 1
    s = first[face]
    triangles = np.stack([s, s + k, s + k + 1], axis=1)
    second = (size[face] == 4) & (k == 2)
    triangles[second] = np.stack([s[second] + 2, s[second] + 3, s[second]], axis=1)
    return triangles


def _textured(faces: list[str], textures: int) -> bool:
    """Every corner gives a texture index trimesh can use (`v/vt...`, within the `vt` lines)."""
    if not textures:
        return False
    try:
        uv = [int(t.split("/")[1]) for face in faces for t in face.split()]
    except (IndexError, ValueError):
        return False
    return all(-textures <= (k - 1 if k > 0 else k) < textures for k in uv)


def _blank_until_split(lines: list[str], start: int, last_face: int) -> bool:
    """Only blank lines from `start` to the next `o` or `usemtl`: trimesh then drops an unnamed `o`
    (it splits the text there and strips the piece to "o", no longer an object line)."""
    for line in lines[start : last_face + 1]:
        if line.startswith("o ") or "usemtl " in line:
            return True
        if line.strip():
            return False
    return True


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
