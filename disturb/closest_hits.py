"""Closest-hit queries on Embree scenes from compiled code, one ray at a time.

TPMC follows each molecule from hit to hit: where it goes next depends on where it met the
spacecraft. Through `embreex` every query is a Python call on an array of rays, so the
molecules waited in slots between calls, and the Python between those calls, the slot
bookkeeping and embreex's own per-ray copies cost more than Embree itself. Here numba's
compiled loops call Embree's `rtcIntersect1` directly (the library embreex ships, loaded once
for the JIT through llvmlite), so a molecule runs from its entry to its end in one loop.

The scenes are built with the same library and the same settings as embreex's (robust mode,
float32 triangles), from the blockers `Visibility` holds: the rigid part's scene, and one per
moving part, instanced in a scene of the pose (a pose is a new instance transform, never a new
BVH). A hit's id is the instance's first row in `Visibility.hit_blockers` plus Embree's
primitive id.

Embree's `RTCRayHit` is read and written through a float32 array of `RAY_HIT` words (aligned,
as Embree asks, by numba's allocator): the ray's origin, near distance, direction, time, far
distance, mask, id and flags; then the hit's normal, barycentrics, primitive, geometry and
instance ids (Embree 4's `rtcore_ray.h`).
"""

from __future__ import annotations

import ctypes
import importlib.metadata
from functools import cache

import numpy as np

from .errors import DisturbError

RAY_HIT = 32  # float32 words of a ray-hit buffer: Embree 4's 84 bytes, rounded up
_PRIM, _GEOM, _INST = 17, 18, 19  # uint32 words of the hit's primitive, geometry and instance ids
INVALID = 0xFFFFFFFF  # Embree's RTC_INVALID_GEOMETRY_ID

# Embree 4's enums (rtcore_common.h, rtcore_geometry.h, rtcore_scene.h).
_TRIANGLE, _INSTANCE = 0, 121
_INDEX, _VERTEX = 0, 1
_UINT3, _FLOAT3, _FLOAT3X4_COLUMN_MAJOR = 0x5003, 0x9003, 0x9234
_ROBUST = 1 << 2


def _library_path() -> str:
    """Path of the Embree 4 library installed with embreex: its wheel's `embreex.libs/libembree4-*.so.4` (Linux),
    `embreex/.dylibs/libembree4.4.dylib` (macOS) or `embreex.libs/embree4.dll` (Windows), as the 4.4 wheels list them."""
    try:
        files = importlib.metadata.files("embreex") or []
    except importlib.metadata.PackageNotFoundError:
        files = []
    for f in files:
        if is_embree_library(f.name):
            return str(f.locate())
    raise DisturbError("TPMC needs the Embree library installed with embreex, and found none among embreex's files: "
                       "reinstall it (pip install --force-reinstall embreex)")


def is_embree_library(name: str) -> bool:
    """Whether a file name of embreex's is Embree's own library (not embreex's modules, nor tbb)."""
    name = name.lower()
    return "embree4" in name and any(s in name for s in (".so", ".dylib", ".dll"))


@cache
def library() -> ctypes.CDLL:
    """Embree's C API (ctypes, to build scenes), loaded for numba's JIT too (`rtcIntersect1`)."""
    import embreex.rtcore_scene  # noqa: F401  embreex's loader first: Embree and its own libraries (tbb) already in
    from llvmlite import binding  # the process, which is where a Windows wheel's DLL folder is set up

    path = _library_path()
    binding.load_library_permanently(path)
    lib = ctypes.CDLL(path)
    p = ctypes.c_void_p
    signatures = {
        "rtcNewDevice": (p, [ctypes.c_char_p]), "rtcGetDeviceError": (ctypes.c_int, [p]),
        "rtcNewScene": (p, [p]), "rtcSetSceneFlags": (None, [p, ctypes.c_int]),
        "rtcCommitScene": (None, [p]), "rtcReleaseScene": (None, [p]),
        "rtcNewGeometry": (p, [p, ctypes.c_int]), "rtcCommitGeometry": (None, [p]), "rtcReleaseGeometry": (None, [p]),
        "rtcAttachGeometry": (ctypes.c_uint, [p, p]),
        "rtcSetNewGeometryBuffer": (p, [p, ctypes.c_int, ctypes.c_uint, ctypes.c_int, ctypes.c_size_t, ctypes.c_size_t]),
        "rtcSetGeometryInstancedScene": (None, [p, p]),
        "rtcSetGeometryTransform": (None, [p, ctypes.c_uint, ctypes.c_int, p]),
    }
    for name, (restype, argtypes) in signatures.items():
        f = getattr(lib, name)
        f.restype, f.argtypes = restype, argtypes
    return lib


@cache
def _device() -> int:
    lib = library()
    return lib.rtcNewDevice(None)


def _check(what: str) -> None:
    code = library().rtcGetDeviceError(_device())
    if code:
        raise RuntimeError(f"Embree error {code} while {what}")


class Scene:
    """An Embree scene for `closest`: handle `handle` (an integer, for compiled code).

    Made by `triangles` (a mesh's) or `instances` (scenes placed by rigid transforms); it keeps
    the scenes it instances alive.
    """

    def __init__(self, handle: int, keep: tuple = ()) -> None:
        self.handle = handle
        self._keep = keep

    @classmethod
    def triangles(cls, triangles: np.ndarray) -> "Scene":
        """The scene of triangles (k, 3, 3), float32 coordinates (as embreex builds it: robust mode)."""
        lib = library()
        corners = np.ascontiguousarray(triangles, np.float32).reshape(-1, 3)
        k = len(corners) // 3
        scene = lib.rtcNewScene(_device())
        lib.rtcSetSceneFlags(scene, _ROBUST)
        geometry = lib.rtcNewGeometry(_device(), _TRIANGLE)
        # Embree's own buffers (padded as it needs for its SIMD loads), filled from ours.
        ctypes.memmove(lib.rtcSetNewGeometryBuffer(geometry, _VERTEX, 0, _FLOAT3, 12, 3 * k), corners.ctypes.data,
                       corners.nbytes)
        index = np.arange(3 * k, dtype=np.uint32)
        ctypes.memmove(lib.rtcSetNewGeometryBuffer(geometry, _INDEX, 0, _UINT3, 12, k), index.ctypes.data, index.nbytes)
        lib.rtcCommitGeometry(geometry)
        lib.rtcAttachGeometry(scene, geometry)
        lib.rtcReleaseGeometry(geometry)
        lib.rtcCommitScene(scene)
        _check("building a scene")
        return cls(scene)

    @classmethod
    def instances(cls, placed: list[tuple["Scene", np.ndarray, np.ndarray]]) -> "Scene":
        """The scene of `placed` (scene, R (3, 3), t (3,)): each scene's points x at `R x + t`; instance i's hits
        carry its index (`INST`)."""
        lib = library()
        scene = lib.rtcNewScene(_device())
        lib.rtcSetSceneFlags(scene, _ROBUST)
        for inner, rotation, shift in placed:
            geometry = lib.rtcNewGeometry(_device(), _INSTANCE)
            lib.rtcSetGeometryInstancedScene(geometry, inner.handle)
            xfm = np.ascontiguousarray(np.column_stack([rotation, shift]).T, np.float32)  # columns of [R | t]
            lib.rtcSetGeometryTransform(geometry, 0, _FLOAT3X4_COLUMN_MAJOR, xfm.ctypes.data)
            lib.rtcCommitGeometry(geometry)
            lib.rtcAttachGeometry(scene, geometry)
            lib.rtcReleaseGeometry(geometry)
        lib.rtcCommitScene(scene)
        _check("placing the moving parts")
        return cls(scene, tuple(p[0] for p in placed))

    def __del__(self) -> None:
        if self.handle:
            library().rtcReleaseScene(self.handle)
            self.handle = 0


def hits(scene: Scene, first: np.ndarray | None, origins: np.ndarray, directions: np.ndarray,
         distances: bool = False, boxes: np.ndarray | None = None, planes: np.ndarray | None = None):
    """Closest hits of float32 rays: (r,) int32 hit ids (`first` (I,) int64: each instance's first id; None, a
    scene of one mesh), -1 a miss; with `distances`, also Embree's (r,) float32 distance along each ray (in lengths of
    its direction; inf for a miss). With `boxes` (`clearance.Clearance.boxes`) and `planes` (r,) int (the box of
    the face each ray leaves, away from it), a ray that misses its box is a miss without asking Embree."""
    from . import closest_compiled

    out = np.empty(len(origins), np.int32)
    far = np.empty(len(origins) if distances else 0, np.float32)
    if planes is None:
        boxes, planes = np.empty((0, 6)), np.empty(0, np.int32)
    closest_compiled.run(scene.handle, first, np.ascontiguousarray(origins, np.float32),
                         np.ascontiguousarray(directions, np.float32), out, far, boxes, planes)
    return (out, far) if distances else out
