"""Loading meshes into surfaces: groups, units, orientation, refinement, two-sided sheets."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from disturb.config import load_config
from disturb.geometry import Surface, load_surface, orient_outwards, refine, sheet_groups
from disturb.spacecraft import build_spacecraft

from .conftest import MESHES


def test_obj_groups_and_materials_preserved():
    s = load_surface(MESHES / "box-wing.obj")
    assert s.group_names == ["bus", "boom", "array", "boom2", "array2"]
    assert [int((s.group == g).sum()) for g in range(5)] == [12, 12, 2, 12, 2]
    assert s.group_materials["array"] == "array"
    # Areas per group are the modelled ones: 1 x 1 x 1.2 m bus, 1 x 2 m array.
    assert s.areas[s.group_mask("bus")].sum() == pytest.approx(2 * (1.0 + 1.2 + 1.2), rel=1e-12)
    assert s.areas[s.group_mask("array")].sum() == pytest.approx(2.0, rel=1e-12)


def test_ascii_stl_with_several_solids_gives_groups():
    s = load_surface(MESHES / "two-solids.stl")
    assert sorted(s.group_names) == ["bus", "panel"]
    assert s.areas[s.group_mask("bus")].sum() == pytest.approx(0.06, rel=1e-9)
    assert s.areas[s.group_mask("panel")].sum() == pytest.approx(0.02, rel=1e-9)


def test_millimetre_units_scale_to_metres():
    mm = load_surface(MESHES / "cubesat-3u-mm.stl", units="mm")
    m = load_surface(MESHES / "cubesat-3u.obj")
    np.testing.assert_allclose(mm.bounds, m.bounds, atol=1e-12)
    assert mm.areas.sum() == pytest.approx(m.areas.sum(), rel=1e-12)


@pytest.mark.parametrize("suffix", [".ply", ".glb", ".off"])
def test_other_formats_load(tmp_path, suffix):
    mesh = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    path = tmp_path / f"box{suffix}"
    mesh.export(path)
    s = load_surface(path)
    assert s.areas.sum() == pytest.approx(22.0, rel=1e-6)
    assert s.closed_mask.all()


def test_inward_normals_of_closed_part_are_turned_out():
    sphere = trimesh.creation.icosphere(2)
    inward = Surface(sphere.triangles[:, ::-1].copy(), np.zeros(len(sphere.faces), int), ["s"])
    fixed = orient_outwards(inward)
    outward = np.einsum("ij,ij->i", fixed.normals, fixed.centroids)
    assert np.all(outward > 0)


def test_refine_keeps_surface_and_bounds_edges():
    s = load_surface(MESHES / "box-wing.obj")
    fine, parent = refine(s, 0.1)
    edges = np.linalg.norm(fine.triangles - np.roll(fine.triangles, 1, axis=1), axis=2)
    assert edges.max() <= 0.1
    assert fine.areas.sum() == pytest.approx(s.areas.sum(), rel=1e-12)
    # Every child keeps its parent's normal and group, and the area per parent is conserved.
    np.testing.assert_allclose(fine.normals, s.normals[parent], atol=1e-12)
    np.testing.assert_array_equal(fine.group, s.group[parent])
    np.testing.assert_allclose(np.bincount(parent, fine.areas), s.areas, rtol=1e-12)


def test_two_sided_sheet_exposes_both_faces(write_config):
    path = write_config(
        """
[materials.cell]
specular = 0.1
diffuse = 0.1
[materials.cfrp]
specular = 0.0
diffuse = 0.2
[groups.back]
material = "cell"
two_sided = true
back_material = "cfrp"
[visibility]
max_edge = 0
""",
        mesh="plates.obj",
    )
    sc = build_spacecraft(load_config(path))
    back = sc.surface.group_mask("back")
    fronts, backs = back & ~sc.back, back & sc.back
    assert fronts.sum() == backs.sum() == 2
    np.testing.assert_allclose(sc.surface.normals[backs], -sc.surface.normals[fronts])
    assert np.all(sc.material.diffuse[fronts] == 0.1) and np.all(sc.material.diffuse[backs] == 0.2)
    # The scene holds each sheet once; the `front` plate, a sheet with no setting, is two-sided by default.
    assert len(sc.blockers) == 4
    assert (sc.surface.group_mask("front") & sc.back).sum() == 2 and not sc.warnings
    one_sided = build_spacecraft(load_config(path, ["groups.front.two_sided=false"]))
    assert not (one_sided.surface.group_mask("front") & one_sided.back).any()
    # From below, the back face of the two-sided sheet is lit (the other plate is above it).
    lit = sc.visibility.lit(np.array([0.0, 0.0, -1.0]))
    assert np.all(lit.fraction[0, backs] == 1.0) and np.all(lit.fraction[0, fronts] == 0.0)


def test_face_selection_makes_a_group(write_config):
    path = write_config(
        """
[groups.top]
normal = [0, 0, 1]
within_deg = 20.0
""",
        mesh="sphere.obj",
    )
    sc = build_spacecraft(load_config(path))
    top = sc.surface.group_mask("top")
    assert top.any()
    assert np.all(sc.surface.normals[top, 2] >= np.cos(np.radians(20.0)) - 1e-12)


def test_touching_faces_of_two_bodies_are_not_exposed(write_config):
    """The L-shape's floor and wall touch over a 1 m x 0.1 m patch: the two faces there
    (floor's -x face, lower part of the wall's +x face) point into the other body and are dropped."""
    sc = build_spacecraft(load_config(write_config("[visibility]\nmax_edge = 0.01\n", mesh="l-shape.obj")))
    full = load_surface(MESHES / "l-shape.obj").areas.sum()
    assert full - sc.surface.areas.sum() == pytest.approx(0.2, rel=0.01)
    assert any("touching bodies" in w for w in sc.warnings)


def test_sheet_groups_are_open_and_seen_from_behind(tmp_path):
    """The CubeSat's four panels are single sheets, its bus is closed; the same CubeSat welded
    into one open STL solid wraps the bus's inside, hidden from every direction, so it is not
    a sheet; an open box (no lid) is, since its inside is seen through the opening."""
    assert sheet_groups(load_surface(MESHES / "cubesat-3u.obj")) == ["panel_px", "panel_mx", "panel_py", "panel_my"]
    assert sheet_groups(load_surface(MESHES / "cubesat-3u-mm.stl", "mm")) == []
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    lidless = box.submesh([np.flatnonzero(box.face_normals[:, 2] < 0.5)], append=True)
    lidless.export(tmp_path / "cup.stl")
    surface = load_surface(tmp_path / "cup.stl")
    assert not surface.closed_mask.any() and sheet_groups(surface) == surface.group_names


def test_a_built_in_material_named_in_a_group_needs_no_table(write_config, capsys):
    """A group (and its back faces) may name a built-in material (`disturb init` lists them "ready to give to a group
    by name") without copying it into [materials]: its values are the library's; a table of that name overrides it."""
    from disturb.materials import LIBRARY

    text = '[groups.back]\nmaterial = "mli"\ntwo_sided = true\nback_material = "black-paint"\n[visibility]\nmax_edge = 0\n'
    path = write_config(text, mesh="plates.obj")
    sc = build_spacecraft(load_config(path))
    back = sc.surface.group_mask("back")
    for mask, name in ((back & ~sc.back, "mli"), (back & sc.back, "black-paint")):
        for key in ("specular", "diffuse", "absorbed", "emissivity"):
            assert np.all(getattr(sc.material, key)[mask] == getattr(LIBRARY[name], key)), (name, key)
    from disturb.cli import main

    assert main(["info", str(path)]) == 0
    assert "front mli (built-in), back black-paint (built-in)" in capsys.readouterr().out
    own_path = write_config(text + "[materials.mli]\nspecular = 0.0\ndiffuse = 0.5\n", mesh="plates.obj", name="own.toml")
    own = build_spacecraft(load_config(own_path))
    assert np.all(own.material.diffuse[back & ~own.back] == 0.5)
    assert main(["info", str(own_path)]) == 0
    assert "front mli, back black-paint (built-in)" in capsys.readouterr().out


def test_a_warning_names_the_largest_places_and_counts_the_rest():
    """Open parts that wrap a volume are named where they are, the largest first, at most `PLACES` of them (LRO's
    bus had 24, a line of 1,800 characters), then how many more and their elements."""
    from disturb.spacecraft import PLACES, places

    centroids = np.arange(30.0).repeat(3).reshape(30, 3)
    parts = [np.arange(0, 4), np.array([4]), np.arange(5, 8), np.arange(8, 10), np.array([10]), np.array([11]),
             np.arange(12, 18), np.array([18])]
    text = places(parts, centroids)
    assert PLACES == 5 and text.count(" around ") == 5
    assert text.startswith("6 elements around [14.5, 14.5, 14.5] m; 4 elements around [1.5, 1.5, 1.5] m; 3 elements")
    assert text.endswith("; and 3 more parts of 3 elements")
    assert places(parts[:2], centroids) == "4 elements around [1.5, 1.5, 1.5] m; 1 element around [4, 4, 4] m"
