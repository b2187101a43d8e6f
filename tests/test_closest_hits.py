"""Closest hits from compiled code (`closest_hits`, `closest_compiled`: what TPMC's molecules ask) against embreex's."""

from __future__ import annotations

import importlib.metadata

import numpy as np
import pytest

from disturb import articulation, closest_hits
from disturb.config import load_config
from disturb.errors import DisturbError
from disturb.spacecraft import build_spacecraft

from .conftest import CONFIGS


def embreex_closest(vis, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The reference: embreex's closest hits in each of `vis`'s own scenes (the rigid one; each moving part's, the rays
    carried into its coordinates), the nearest kept: blocker index (-1 a miss) and distance (inf a miss)."""
    blocker = np.full(len(origins), -1, np.int64)
    tfar = np.full(len(origins), np.inf, np.float32)
    scenes = ([(vis._scene, origins, directions)] if vis._scene else []) + list(vis._part_rays(origins, directions))
    for (scene, o, d), index in zip(scenes, vis._blocker_index if vis._scene else vis._blocker_index[1:]):
        out = scene.run(o, d, output=1)
        better = (out["primID"] >= 0) & (out["tfar"] < tfar)  # rotations keep lengths: the scenes' distances compare
        blocker[better] = index[out["primID"][better]]
        tfar[better] = out["tfar"][better]
    return blocker, tfar


def _rays(tracer, count: int, seed: int):
    rng = np.random.default_rng(seed)
    origins = (tracer.lo + rng.random((count, 3)) * (tracer.hi - tracer.lo)) * 1.3
    return origins.astype(np.float32), rng.normal(size=(count, 3)).astype(np.float32)


def test_each_pose_of_a_moving_part_is_an_instance_of_one_scene():
    """The tracking array at three poses (turned, as meshed, turned back): every hit names embreex's closest blocker
    (its own scenes, the rays carried into each part's coordinates), with Embree's distances too, and the part's triangles are built once, each pose only placing them (one BVH per mesh)."""
    config = load_config(CONFIGS / "box-wing-tracking.toml")
    sc = build_spacecraft(config)
    hinges = len(sc.articulation.elements)
    inner = None
    for angle in (40.0, 0.0, -75.0):
        posed = articulation.posed(sc, [angle] * hinges)
        tracer = posed.tracer
        o, d = _rays(tracer, 20_000, int(angle) + 100)
        hit = tracer.hits(o, d)
        blocker, distance = embreex_closest(posed.visibility, o, d)
        assert 2000 < (blocker >= 0).sum() < len(blocker)
        assert np.array_equal(np.where(hit >= 0, tracer.blocker_of_hit[np.maximum(hit, 0)], -1), blocker)
        # With Embree's distances (what the bounces ask): the same hits, and the distances to 1e-6 of the span (an
        # instance's transform, in Embree, rounds otherwise than the rays carried into the part in float32).
        again, far = closest_hits.hits(*posed.visibility.hit_scene(), o, d, distances=True)
        assert np.array_equal(again, hit) and np.array_equal(np.isinf(far), blocker < 0)
        span = np.linalg.norm(tracer.hi - tracer.lo)
        found = blocker >= 0
        assert np.max(np.abs(far[found] - distance[found])) < 1e-6 * span
        scene, first = posed.visibility.hit_scene()
        assert len(first) == 2 and first[0] == 0  # the rigid scene's ids, then the array's
        shared = posed.visibility._hit_scenes
        assert inner is None or all(a is b for a, b in zip(shared, inner))
        inner = list(shared)


def test_a_scene_of_one_mesh_answers_its_primitive_ids():
    """With no moving part the hit ids are the mesh's triangles themselves (no instance table)."""
    sc = build_spacecraft(load_config(CONFIGS / "cubesat-3u.toml"))
    scene, first = sc.visibility.hit_scene()
    assert first is None
    o, d = _rays(sc.tracer, 20_000, 3)
    hit = closest_hits.hits(scene, None, o, d)
    assert np.array_equal(hit, sc.visibility._scene.run(o, d))
    assert np.array_equal(sc.tracer.blocker_of_hit, np.arange(len(sc.blockers)))


# The compiled files of embreex 4.4.0.post1's wheels (their RECORD), as pip downloaded them for each platform.
WHEEL_FILES = {
    "linux x86_64": ["embreex/rtcore.cpython-311-x86_64-linux-gnu.so", "embreex.libs/libembree4-4aef3270.so.4",
                     "embreex.libs/libtbb-dcf63f8c.so.12"],
    "macos": ["embreex/rtcore.cpython-311-darwin.so", "embreex/.dylibs/libembree4.4.dylib",
              "embreex/.dylibs/libtbb.12.11.dylib"],
    "windows": ["embreex/rtcore.cp311-win_amd64.pyd", "embreex.libs/embree4.dll", "embreex.libs/tbb12.dll",
                "embreex.libs/msvcp140-a4c2229bdc2a2a630acdc095b4d86008.dll"],
}


@pytest.mark.parametrize("platform", WHEEL_FILES)
def test_embrees_library_is_found_in_each_platforms_wheel(platform):
    """Exactly one of each wheel's files is taken for Embree's library: itself, not embreex's modules nor tbb."""
    found = [f for f in WHEEL_FILES[platform] if closest_hits.is_embree_library(f.rsplit("/", 1)[-1])]
    assert len(found) == 1 and "embree4" in found[0]


def test_no_embree_library_is_a_one_line_error(monkeypatch):
    monkeypatch.setattr(importlib.metadata, "files", lambda name: [])
    with pytest.raises(DisturbError, match="Embree library installed with embreex"):
        closest_hits._library_path()
