"""Mesh topology in numpy equals trimesh's: shared vertices, watertightness, face-adjacency parts,
winding repair, signed volume, the inside test, and the mass properties of closed parts."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from disturb.geometry import Surface, buried, default_max_edge, load_surface, orient_outwards, refine
from disturb.mass import mass_properties
from disturb.mesh_files import read_groups
from disturb.mesh_topology import (components, consistent_winding, inside, is_watertight, is_winding_consistent,
                                   merge_vertices, signed_volume)

from .conftest import MESHES


def _soups() -> dict[str, np.ndarray]:
    """Triangle soups (k, 3, 3): every group of the repository's meshes and shapes that exercise each rule."""
    soups = {f"{p.name}:{name}": tri for p in sorted(MESHES.iterdir()) if p.suffix in (".obj", ".stl")
             for name, tri, _ in read_groups(p)}
    rng = np.random.default_rng(7)
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    turn = trimesh.transformations.random_rotation_matrix(rng.random(3))
    soups["icosphere"] = trimesh.creation.icosphere(3, 0.7).triangles + [0.3, -0.2, 5.0]
    soups["capsule"] = trimesh.creation.capsule(height=2.0, radius=0.5, count=[12, 12]).apply_transform(turn).triangles
    soups["torus"] = trimesh.creation.torus(1.0, 0.3).triangles
    inward = box.triangles[:, ::-1]
    soups["inward box"] = inward
    mixed = box.triangles.copy()
    mixed[[1, 4, 7]] = mixed[[1, 4, 7], ::-1]
    soups["box, three faces turned"] = mixed
    soups["open box"] = box.triangles[2:]
    soups["two boxes"] = np.concatenate([box.triangles, box.triangles + [3.0, 0.0, 0.0]])
    # A sheet hinged on a box edge: that edge has three faces, which cuts the adjacency there.
    edge = box.vertices[box.edges_unique[0]]
    soups["box with a fin"] = np.concatenate([box.triangles, [[edge[0], edge[1], edge[0] + [0.0, 0.0, 0.0] + 2 * (edge[1] - edge[0])[::-1]]]])
    sheet = trimesh.creation.box().triangles[:2]
    soups["sheet back to back"] = np.concatenate([sheet, sheet[:, ::-1]])
    soups["near-shared vertices"] = box.triangles + rng.uniform(-2e-10, 2e-10, box.triangles.shape)
    return soups


SOUPS = _soups()


def _trimesh(tri: np.ndarray) -> trimesh.Trimesh:
    """What the loader built before: faces in order, vertices merged by trimesh."""
    mesh = trimesh.Trimesh(tri.reshape(-1, 3), np.arange(3 * len(tri)).reshape(-1, 3), process=False)
    mesh.merge_vertices()
    return mesh


@pytest.mark.parametrize("name", list(SOUPS))
def test_topology_equals_trimesh(name):
    tri = SOUPS[name]
    mesh = _trimesh(tri)
    faces, vertices = merge_vertices(tri)
    assert np.array_equal(faces, mesh.faces) and np.array_equal(vertices, mesh.vertices)
    assert is_watertight(faces) == mesh.is_watertight
    assert is_winding_consistent(faces) == mesh.is_winding_consistent
    theirs = trimesh.graph.connected_components(mesh.face_adjacency, nodes=np.arange(len(faces)), min_len=1)
    assert sorted(map(tuple, components(faces))) == sorted(tuple(sorted(c)) for c in theirs)
    # Exactly trimesh's sum: the sign of a back-to-back sheet's zero volume depends on it.
    assert signed_volume(vertices[faces]) == mesh.volume


@pytest.mark.parametrize("name", [n for n in SOUPS if is_watertight(merge_vertices(SOUPS[n])[0])])
def test_winding_repair_and_mass_properties_equal_trimesh(name):
    """Closed parts: the repaired, outward part is trimesh's fix_winding then invert (exactly); its volume,
    centre of mass and inertia (`mass.mass_properties`, divergence theorem) match trimesh's to 1e-12."""
    mesh = _trimesh(SOUPS[name])
    faces, vertices = merge_vertices(SOUPS[name])
    if not is_winding_consistent(faces):
        trimesh.repair.fix_winding(mesh)
        faces = np.where(consistent_winding(faces)[:, None], faces[:, ::-1], faces)
        assert is_winding_consistent(faces)
    ours = vertices[faces] if signed_volume(vertices[faces]) >= 0 else vertices[faces][:, ::-1]
    theirs = mesh.triangles if mesh.volume >= 0 else mesh.triangles[:, ::-1]
    assert np.array_equal(ours, theirs)
    if abs(mesh.volume) < 1e-9 * mesh.scale**3:
        return  # a sheet back to back: no volume to weigh
    outward = _trimesh(theirs)
    volume = signed_volume(ours)
    assert volume == pytest.approx(outward.volume, rel=1e-12) and volume > 0
    com, inertia = mass_properties(ours, mass=outward.volume, closed=True)
    assert np.allclose(com, outward.center_mass, rtol=0, atol=1e-12 * outward.scale)
    assert np.allclose(inertia, outward.moment_inertia, rtol=0, atol=1e-12 * np.abs(outward.moment_inertia).max())


def test_components_split_where_three_faces_share_an_edge():
    faces = merge_vertices(SOUPS["box with a fin"])[0]
    parts = components(faces)
    assert len(parts) >= 2 and not is_watertight(faces)
    assert len(components(merge_vertices(SOUPS["two boxes"])[0])) == 2


@pytest.mark.parametrize("name", ["icosphere", "capsule", "torus", "cubesat-3u.obj:bus"])
def test_inside_equals_trimesh_contains(name):
    tri = SOUPS[name]
    mesh = _trimesh(tri)
    lo, hi = mesh.bounds
    points = np.random.default_rng(3).uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), (4000, 3))
    ours = inside(tri, points)
    assert np.array_equal(ours, mesh.contains(points))
    assert 0 < ours.sum() < len(points)


def test_orient_outwards_and_closed_parts_as_before():
    """The loader's steps on each bundled mesh: outward closed parts and the closed mask are what
    the trimesh path gave (fix_winding, then invert where the volume is negative)."""
    for path in sorted(MESHES.glob("*.obj")) + sorted(MESHES.glob("*.stl")):
        surface = load_surface(path, "mm" if "mm" in path.name else "m")
        scrambled = surface.triangles.copy()
        scrambled[::3] = scrambled[::3, ::-1]
        raw = Surface(scrambled, surface.group, surface.group_names)
        expected = scrambled.copy()
        for part in raw.parts:
            mesh = _trimesh(scrambled[part])
            if mesh.is_watertight:
                if not mesh.is_winding_consistent:
                    trimesh.repair.fix_winding(mesh)
                    expected[part] = mesh.vertices[mesh.faces]
                if mesh.volume < 0:
                    expected[part] = expected[part][:, ::-1]
        assert np.array_equal(orient_outwards(raw).triangles, expected), path.name
        assert np.array_equal(orient_outwards(raw).closed_mask, surface.closed_mask)


def test_buried_faces_of_touching_boxes():
    """Two unit cubes sharing a face: exactly the two touching faces' elements are buried."""
    box = trimesh.creation.box().triangles
    tri = np.concatenate([box, box + [1.0, 0.0, 0.0]])
    surface = Surface(tri, np.repeat([0, 1], 12), ["a", "b"])
    out = buried(surface, [box, box + [1.0, 0.0, 0.0]])
    centroids_x = surface.centroids[:, 0]
    assert np.array_equal(out, np.isclose(centroids_x, 0.5))
    assert out.sum() == 4


@pytest.mark.parametrize("mesh", ["l-shape.obj", "box-wing.obj"])
def test_buried_elements_as_trimesh_found_them(mesh):
    """Refined elements of touching boxes, probes just off each: the same ones buried as with trimesh's
    `contains`, including elements straddling the edge of the face they touch (probe on the other box's
    surface: outside)."""
    surface = load_surface(MESHES / mesh)
    refined, _ = refine(surface, default_max_edge(surface))
    bodies = [surface.triangles[part] for part in surface.closed_parts]
    probe = refined.centroids + 1e-4 * refined.scale * refined.normals
    expected = np.zeros(len(refined), bool)
    for tri in bodies:
        expected |= _trimesh(tri).contains(probe)
    assert np.array_equal(buried(refined, bodies), expected) and expected.any()


@pytest.mark.parametrize("bare", [False, True])
def test_a_build_finds_parts_and_sheets_once(monkeypatch, bare):
    """Building a spacecraft splits each group into parts once and runs the sheet visibility pass
    once, also for a bare mesh, whose default configuration classifies the sheets first."""
    from disturb import geometry
    from disturb.bare_mesh import default_config_for_mesh
    from disturb.config import load_config
    from disturb.spacecraft import build_spacecraft

    from .conftest import CONFIGS

    calls = {"components": 0, "sheet_parts": 0}

    def counted(name):
        real = getattr(geometry, name)

        def call(*args, **kwargs):
            calls[name] += 1
            return real(*args, **kwargs)
        return call

    for name in calls:
        monkeypatch.setattr(geometry, name, counted(name))
    config = default_config_for_mesh(MESHES / "box-wing.obj", "m") if bare else load_config(CONFIGS / "box-wing.toml")
    build_spacecraft(config)
    assert calls == {"components": 5, "sheet_parts": 1}  # box-wing: five groups
