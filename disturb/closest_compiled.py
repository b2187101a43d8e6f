"""The compiled side of `closest_hits`: `closest`, one ray's closest hit, for numba's loops to inline.

Importing this loads Embree for the JIT (`closest_hits.library`): numba resolves `rtcIntersect1`
by name when it compiles or loads a cached loop that calls it. numba's cache of a module that
inlines `closest` (`models.molecules`) tracks that module's file only: after a change here (or in
`clearance`), touch it.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from .clearance import misses
from .closest_hits import _GEOM, _INST, _PRIM, INVALID, RAY_HIT, library

library()


@intrinsic
def _intersect1(typingctx, scene, buffer):
    """`rtcIntersect1(scene, buffer, NULL)`: Embree's closest hit of the ray in `buffer` (float32 array, `RAY_HIT`)."""

    def codegen(context, builder, signature, args):
        byte = ir.IntType(8).as_pointer()
        function = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [byte, byte, byte]),
                                                  "rtcIntersect1")
        data = context.make_array(signature.args[1])(context, builder, args[1]).data
        builder.call(function, [builder.inttoptr(args[0], byte), builder.bitcast(data, byte), ir.Constant(byte, None)])
        return context.get_dummy_value()

    return types.void(scene, buffer), codegen


@njit(cache=True, nogil=True, inline="always")
def ray_buffer():
    """A ray-hit buffer for `closest`: (RAY_HIT,) float32 and its uint32 view (numba aligns arrays to 32 bytes;
    Embree asks 16)."""
    words = np.zeros(RAY_HIT, np.float32)
    return words, words.view(np.uint32)


@njit(cache=True, nogil=True, inline="always")
def closest(scene, words, ids, first, ox, oy, oz, dx, dy, dz):
    """The closest hit of the ray from (ox, oy, oz) along (dx, dy, dz) (float32, as Embree takes them) in `scene`
    (a handle): its id (`first[instance] + primitive` for a scene of instances, else the primitive's), -1 a miss.
    `words`, `ids`: a `ray_buffer`."""
    words[0], words[1], words[2], words[3] = ox, oy, oz, 0.0
    words[4], words[5], words[6], words[7] = dx, dy, dz, 0.0
    words[8] = np.inf
    ids[9], ids[10], ids[11] = INVALID, 0, 0  # mask, id, flags
    ids[_PRIM], ids[_GEOM], ids[_INST] = INVALID, INVALID, INVALID
    _intersect1(scene, words)
    if ids[_GEOM] == INVALID:
        return -1
    if first is None:  # one scene, no instances (numba compiles the callers apart for None)
        return np.int64(ids[_PRIM])
    return np.int64(ids[_PRIM]) + first[ids[_INST]]


@njit(cache=True, nogil=True)
def run(scene, first, origins, directions, out, far, boxes, planes):
    """`closest` of each ray (r, 3) into `out` (r,), and where `far` has rows Embree's distance (inf for a miss);
    where `boxes` has rows, a ray that misses its box `planes[i]` of them (`Tracer.clearance`: it leaves that face,
    away from it) is a miss without asking Embree."""
    words, ids = ray_buffer()
    for i in range(len(origins)):
        if len(boxes) and misses(boxes, planes[i], np.float64(origins[i, 0]), np.float64(origins[i, 1]),
                                  np.float64(origins[i, 2]), np.float64(directions[i, 0]),
                                  np.float64(directions[i, 1]), np.float64(directions[i, 2])):
            out[i] = -1
            if len(far):
                far[i] = np.inf
            continue
        out[i] = closest(scene, words, ids, first, origins[i, 0], origins[i, 1], origins[i, 2], directions[i, 0],
                         directions[i, 1], directions[i, 2])
        if len(far):
            far[i] = words[8]  # tfar: the hit's distance, left at inf by a miss
