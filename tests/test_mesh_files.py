"""The numpy STL/OBJ reader gives what trimesh's loader gave: the same groups, names, materials and
triangles, to exact equality, on every mesh of the repository and on synthetic edge cases."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from disturb.errors import DisturbError
from disturb.geometry import _trimesh_groups, load_surface
from disturb.mesh_files import MeshFileError, read_groups, unique_name

from .conftest import MESHES, ROOT

TETRA = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
QUAD_BOX = """v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8
"""
# name -> OBJ text; each is read by both readers and compared.
OBJS = {
    "quads": QUAD_BOX,
    "mixed": TETRA + "v 1 1 1\nf 1 2 3 5\nf 1 3 4\nf 2 4 3 5 1\n",
    "pentagons": TETRA + "v 1 1 1\nf 1 2 3 4 5\nf 5 4 3 2 1\n",
    "hexagon": TETRA + "v 1 1 1\nv 2 2 2\nf 1 2 3 4 5 6\n",
    "negative": TETRA + "f -4 -3 -2\nf -4 -2 -1\nf -4 -3 -2 -1\n",
    "v_vt": TETRA + "vt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/2\n",
    "v_vn": TETRA + "vn 0 0 1\nvn 1 0 0\nf 1//1 2//1 3//1\nf 1//2 3//2 4//2\n",
    "v_vt_vn": TETRA + "vt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/2/1\n",
    "quads_vt_vn": QUAD_BOX.replace("f 1 4 3 2", "vt 0 0\nvn 0 0 1\nf 1/1/1 4/1/1 3/1/1 2/1/1")
    .replace("f 5 6 7 8", "f 5/1/1 6/1/1 7/1/1 8/1/1"),
    "objects": TETRA + "f 1 2 3\no a\nf 1 3 4\no b\nf 1 2 4\ng ignored\nf 2 3 4\no a\nf 4 3 2\n",
    "unnamed_objects": TETRA + "f 1 2 3\no \nf 1 3 4\no\nf 1 2 4\no geometry_1\nf 2 3 4\n",
    "groups_only": TETRA + "g one\nf 1 2 3\ng two\nf 1 3 4\n",
    "materials": "mtllib edge.mtl\n" + TETRA + "o a\nusemtl red\nf 1 2 3\nusemtl blue\nf 1 3 4\no b\nusemtl nowhere\nf 1 2 4\n",
    "no_mtl_file": "mtllib missing.mtl\n" + TETRA + "o a\nusemtl red\nf 1 2 3\n",
    "colours_crlf": "v 0 0 0 1 0 0\r\nv 1 0 0 0 1 0\r\nv 0 1 0 0 0 1\r\nv 0 0 1 1 1 1\r\n# comment\r\nf 1 2 3\r\nf 1 3 4\r\n",
    "exponents": "v 1e-3 0 0\nv 1.5E+2 0 0\nv 0 -2.5e-1 0\nv 0 0 .7\ns off\nf 1 2 3\nf 1 3 4\n",
    "points_only": TETRA,
}


def _same(ours, theirs) -> None:
    assert [(n, m) for n, _, m in ours] == [(n, m) for n, _, m in theirs]
    for (_, a, _), (_, b, _) in zip(ours, theirs):
        assert a.dtype == np.float64 and a.shape == b.shape and np.array_equal(a, b)


def _repository_meshes(tmp_path: Path) -> list[Path]:
    """Every STL/OBJ in the repository, those scripts/make_meshes.py writes, and what trimesh exports."""
    made = tmp_path / "made"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "make_meshes.py"), "--no-check", "--out", str(made)],
                   check=True, capture_output=True)
    box, sphere = trimesh.creation.box(extents=(1.0, 2.0, 3.0)), trimesh.creation.icosphere(2)
    box.export(tmp_path / "box.stl")
    (tmp_path / "box-ascii.stl").write_text(trimesh.exchange.stl.export_stl_ascii(box))
    sphere.export(tmp_path / "sphere.obj")
    trimesh.creation.capsule(height=2.0, radius=0.5, count=[8, 8]).export(tmp_path / "capsule.obj")
    files = [p for folder in (MESHES, made, ROOT / "tests", tmp_path) for p in sorted(folder.iterdir())
             if p.suffix.lower() in (".stl", ".obj")]
    assert len(files) >= 16
    return files


def test_repository_meshes_read_as_trimesh_read_them(tmp_path):
    for path in _repository_meshes(tmp_path):
        _same(read_groups(path), _trimesh_groups(path))


@pytest.mark.parametrize("name", list(OBJS))
def test_obj_edge_cases_read_as_trimesh_read_them(tmp_path, name):
    (tmp_path / "edge.mtl").write_text("newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n")
    path = tmp_path / f"{name}.obj"
    path.write_bytes(OBJS[name].encode())
    ours = read_groups(path)
    _same(ours, _trimesh_groups(path))
    assert (ours == []) == (name == "points_only")


def test_quads_split_as_trimesh_splits_them(tmp_path):
    """A group of quads only: every (0, 1, 2) first, then every (2, 3, 0); mixed sizes stay face by face."""
    path = tmp_path / "q.obj"
    path.write_text(QUAD_BOX)
    (_, tri, _), = read_groups(path)
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    assert np.array_equal(tri[0], v[[0, 3, 2]]) and np.array_equal(tri[6], v[[2, 1, 0]])


def test_negative_indices_count_back_from_the_last_vertex_read(tmp_path):
    """Two objects, each its vertices then faces with -1, -2, -3: the same mesh as with positive
    indices (trimesh would count back from the file's last vertex for both)."""
    relative = "o a\n" + TETRA + "f -4 -3 -2\nf -4 -2 -1\no b\n" + TETRA.replace("v 0", "v 5") + "f -4 -3 -2\n"
    absolute = "o a\n" + TETRA + "f 1 2 3\nf 1 3 4\no b\n" + TETRA.replace("v 0", "v 5") + "f 5 6 7\n"
    (tmp_path / "rel.obj").write_text(relative)
    (tmp_path / "abs.obj").write_text(absolute)
    _same(read_groups(tmp_path / "rel.obj"), read_groups(tmp_path / "abs.obj"))
    _same(read_groups(tmp_path / "abs.obj"), _trimesh_groups(tmp_path / "abs.obj"))


def test_stl_names_and_order(tmp_path):
    """ASCII solids: reverse file order, `geometry_N` for no name, `_N` for repeats; binary: the file name."""
    box = trimesh.exchange.stl.export_stl_ascii(trimesh.creation.box())
    solid = lambda name: box.replace("solid ", f"solid {name}", 1)
    text = solid("Bus") + box + solid("geometry_1") + solid("a_2") + solid("a_2") + solid("world").upper()
    (tmp_path / "many.stl").write_text(text)
    ours = read_groups(tmp_path / "many.stl")
    assert [n for n, _, _ in ours] == ["WORLD", "a_3", "a_2", "geometry_2", "geometry_1", "Bus"]
    _same(ours, _trimesh_groups(tmp_path / "many.stl"))
    (tmp_path / "one.stl").write_text(box)
    _same(read_groups(tmp_path / "one.stl"), _trimesh_groups(tmp_path / "one.stl"))
    assert read_groups(tmp_path / "one.stl")[0][0] == "geometry_1"


def test_unique_name_follows_trimesh():
    for start, taken in [("a", set()), ("a", {"a"}), ("a_2", {"a_2"}), ("", set()), ("", {"geometry_1"}),
                         ("x_y", {"x_y"}), ("b_1_0", {"b_1_0"})]:
        assert unique_name(start, taken) == trimesh.util.unique_name(start, taken)


@pytest.mark.parametrize("text, error", [
    (TETRA + "f 1 2 9\n", "vertex the file does not have"),
    (TETRA + "f 0 1 2\n", "count from 1"),
    (TETRA + "f 1 a 2\n", "vertex indices"),
    ("v 0 0 x\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "numbers"),
])
def test_malformed_obj_is_one_error(tmp_path, text, error):
    path = tmp_path / "bad.obj"
    path.write_text(text)
    with pytest.raises(MeshFileError, match=error):
        read_groups(path)
    with pytest.raises(DisturbError, match="cannot read as a mesh"):
        load_surface(path)


def test_truncated_and_empty_stl_have_no_triangles(tmp_path):
    for name, data in [("empty.stl", b""), ("cut.stl", (MESHES / "cubesat-3u-mm.stl").read_bytes()[:300]),
                       ("zero.stl", bytes(84))]:
        (tmp_path / name).write_bytes(data)
        assert read_groups(tmp_path / name) == [] == _trimesh_groups(tmp_path / name)
        with pytest.raises(DisturbError, match="no triangles"):
            load_surface(tmp_path / name)


def test_other_formats_still_load_through_trimesh(tmp_path):
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    box.export(tmp_path / "box.ply")
    surface = load_surface(tmp_path / "box.ply")
    assert len(surface) == 12 and surface.closed_mask.all()
