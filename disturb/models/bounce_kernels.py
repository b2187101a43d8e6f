"""Compiled per-ray bookkeeping of the radiation bounces (`bounces`), between Embree queries.

Numba (`nogil`, cached on disk) loops once over each level's rays where numpy needed a
dozen passes (gathers by hit triangle, float64 copies, masks, concatenations, one
bincount per load component). Rays of several sources travel together, each source's lit
elements in one or more blocks (`bounces.FIRST_RAYS`) with a generator each: `source[i]` says
whose block ray `i` is, so its loads go to `acc[row[source]]` (the source's row) and its power
to `budget[source]`; here a "source" is such a block.

- `first_reflections`: the lit sample rays (those Embree found free towards the source)
  weighed and reflected;
- `settle`: the closest hits of a level's rays: deposits, absorption, reflections.

Both write each reflection's rays straight into the next level's rays, in the order of the
rays they reflect: the specular ray, then the diffuse ones, each along a Lambertian direction
in the hit face's frame drawn by `draws`' generator (xoshiro256+). The draws never depend on
the sources a source travels with, nor on the threads: `first_reflections` runs in parts of
the lit elements on every thread, each element drawing from a generator of its own keyed from
its source's (`states` (sources, 4) uint64) and its index; `settle` runs in order on one
thread, while Embree runs ahead on the others, drawing from each source's generator
(advanced).

Arithmetic is float32 where the rays are float32 (what Embree takes), float64 elsewhere.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..progress import note_first_compile
from .draws import keyed_state, next_bits

note_first_compile(__file__, "radiation-bounce")

# Columns of a source's budget: ISOTHERMAL is the part of ABSORBED taken after a reflection by isothermal elements.
INCIDENT, ABSORBED, ESCAPED, CUT, ISOTHERMAL = range(5)


_U16, _U40, _LOW24, _TO_UNIT24 = np.uint64(16), np.uint64(40), np.uint64((1 << 24) - 1), 2.0**-24


@njit(cache=True, nogil=True, inline="always")
def _lambertian(g):
    """A cosine-weighted direction (x, y, z) about +z, and the generator state `g` after: a uniform point of the unit
    disk lifted to the hemisphere (Malley's method: its density is cos(theta) / pi), the point drawn by rejection
    from its square (4/pi draws on average; no trigonometry), each draw's two coordinates 24 bits of one 64-bit word
    (above xoshiro256+'s weak low bits; float32 rays resolve no finer), through int64 (a uint64's conversion to a
    float takes a branch on x86-64)."""
    while True:
        bits, g = next_bits(g)
        x = np.int64(bits >> _U40) * (2.0 * _TO_UNIT24) - 1.0
        y = np.int64((bits >> _U16) & _LOW24) * (2.0 * _TO_UNIT24) - 1.0
        r2 = x * x + y * y
        if r2 < 1.0:
            return x, y, np.sqrt(1.0 - r2), g


@njit(cache=True, nogil=True, inline="always")
def _diffuse_ray(g, frames, b, side, q0, q1, q2, w, w0, s, plane, out_origin, out_direction, out_weight, out_primary,
                 out_source, out_plane, n):
    """Write ray `n`: from (q0, q1, q2) along a Lambertian direction about triangle `b`'s normal on `side` (+-1)
    (`frames` (triangles, 3, 3) float32: tangent, tangent, normal), of weight `w`, primary's weight `w0`, source `s`,
    leaving the face of `plane` (its box in `Tracer.clearance`); returns the generator state `g` after."""
    x, y, z, g = _lambertian(g)
    z *= side
    for m in range(3):
        out_direction[n, m] = np.float32(x * frames[b, 0, m] + y * frames[b, 1, m] + z * frames[b, 2, m])
    out_origin[n, 0], out_origin[n, 1], out_origin[n, 2] = q0, q1, q2
    out_weight[n] = w
    out_primary[n] = w0
    out_source[n] = s
    out_plane[n] = plane
    return g


@njit(cache=True, nogil=True, inline="always")
def _weights(j, elements, element_source, directions, scale, samples, k, min_power, normals, areas, specular, diffuse):
    """Element `j`'s lit sample ray: its element, source, weight `w0`, specular and per-ray diffuse weights, and the
    floor under which a reflection is not traced on."""
    e = elements[j]
    s = element_source[j]
    w0 = scale[s] * (normals[e, 0] * directions[s, 0] + normals[e, 1] * directions[s, 1]
                     + normals[e, 2] * directions[s, 2]) * areas[e] / samples
    return e, s, w0, w0 * specular[e], w0 * (diffuse[e] / k), min_power * w0


@njit(cache=True, nogil=True)
def first_places(elements, element_source, free, directions, scale, samples, k, min_power, last, normals, areas,
                 specular, diffuse, places):
    """Where each element's reflected rays start among the next level's (`places` (elements + 1,): the last, the
    rays in all), for `first_reflections` to write parts of the elements apart."""
    n = 0
    for j in range(len(elements)):
        places[j] = n
        if last:
            continue
        _, _, _, ws, wd, floor = _weights(j, elements, element_source, directions, scale, samples, k, min_power,
                                          normals, areas, specular, diffuse)
        lit = 0
        for i in range(j * samples, (j + 1) * samples):
            lit += free[i]
        n += lit * ((1 if ws > floor else 0) + (k if wd > floor else 0))
    places[len(elements)] = n


@njit(cache=True, nogil=True)
def first_reflections(lo, hi, places, elements, element_source, free, origins, directions, scale, samples, k,
                      min_power, last, normals, areas, specular, diffuse, absorbed, blocker_of, triangle_normals,
                      frames, element_plane, states, budget, out_origin, out_direction, out_weight, out_primary,
                      out_source, out_plane):
    """Weigh the free sample rays of elements `lo:hi` and write their reflections' rays from `places` on; adds
    their power to `budget`. Disjoint ranges write disjoint rays: threads may share the work.

    Element `j` of `elements`, lit by source `element_source[j]`, owns rays
    `j samples ... (j + 1) samples - 1` of `origins` (float32, already off the surface) and
    `free`. A ray carries `scale[s] cos(eta) dA / samples`; its specular part leaves along the
    mirror direction, its diffuse part as `k` Lambertian rays of `1/k` of it each, drawn from a generator of the
    element's own (`draws.keyed_state` of the source's `states[s]` and the element): the rays do not depend on how
    the elements are shared; each leaves the face of `element_plane[e]`. With `last` everything reflected escapes.
    """
    for j in range(lo, hi):
        e, s, w0, ws, wd, floor = _weights(j, elements, element_source, directions, scale, samples, k, min_power,
                                           normals, areas, specular, diffuse)
        d0, d1, d2 = directions[s, 0], directions[s, 1], directions[s, 2]
        n0, n1, n2 = normals[e, 0], normals[e, 1], normals[e, 2]
        # Mirror of v = -d about n: v - 2 (v . n) n.
        vn = -d0 * n0 + -d1 * n1 + -d2 * n2
        r0, r1, r2 = np.float32(-d0 - 2.0 * vn * n0), np.float32(-d1 - 2.0 * vn * n1), np.float32(-d2 - 2.0 * vn * n2)
        b = blocker_of[e]
        side = 1.0 if n0 * triangle_normals[b, 0] + n1 * triangle_normals[b, 1] + n2 * triangle_normals[b, 2] > 0.0 else -1.0
        g = keyed_state(states[s, 0], states[s, 1], states[s, 2], states[s, 3], e)
        plane = element_plane[e]
        n = places[j]
        lit = 0
        for i in range(j * samples, (j + 1) * samples):
            if not free[i]:
                continue
            lit += 1
            if last:
                continue
            q0, q1, q2 = origins[i, 0], origins[i, 1], origins[i, 2]
            if ws > floor:
                out_origin[n, 0], out_origin[n, 1], out_origin[n, 2] = q0, q1, q2
                out_direction[n, 0], out_direction[n, 1], out_direction[n, 2] = r0, r1, r2
                out_weight[n] = ws
                out_primary[n] = w0
                out_source[n] = s
                out_plane[n] = plane
                n += 1
            if wd > floor:
                for _ in range(k):
                    g = _diffuse_ray(g, frames, b, side, q0, q1, q2, wd, w0, s, plane, out_origin, out_direction,
                                     out_weight, out_primary, out_source, out_plane, n)
                    n += 1
        # Per element, not per ray: fewer terms in the budget's sums.
        budget[s, INCIDENT] += lit * w0
        budget[s, ABSORBED] += lit * (w0 * absorbed[e])
        if last:
            budget[s, ESCAPED] += lit * (w0 * (specular[e] + diffuse[e]))
            continue
        cut = (0.0 if ws > floor else ws) + (0.0 if wd > floor else k * wd)
        budget[s, ESCAPED] += lit * cut
        budget[s, CUT] += lit * cut


@njit(cache=True, nogil=True)
def settle(lo, hit, distance, origins, directions, weight, primary, source, last, min_power, offset, origin,
           blocker_of_hit, triangle_normals, front, rear, front_plane, rear_plane, specular, diffuse, absorbed,
           isothermal, recoil, bins, frames, states, acc, row, budget, traced, out_origin, out_direction, out_weight,
           out_primary, out_source, out_plane, n):
    """Deposit rays `lo, lo + 1, ...` on the elements their closest hits `hit` (-1: a miss; else the blocker
    `blocker_of_hit[hit]`, `closest_hits.hits`' ids) belong to,
    writing the rays they reflect after the `n` already written; returns the rays written. Called chunk
    after chunk, in order.

    At a hit on triangle `b`, from the front (`v . n_b < 0`) the load goes to `front[b]`,
    from the back to `rear[b]` (-1: a buried face, the ray ends). The force
    `w (1 - e) v - w [2 e c + recoil] n` (the `bounces` module's law) and its moment about the body
    origin go to `acc[row[source], bins[element]]`; `alpha w` is absorbed (`isothermal w` by the isothermal body:
    the element's absorptance if it is isothermal, else 0). Unless `last`, the
    specular part `e w` and the diffuse part `delta w` leave from the hit point lifted by
    `offset` along the facing normal, if above `min_power` of the ray's primary, leaving the face of
    `front_plane[hit]` or `rear_plane[hit]` (boxes of `Tracer.clearance`); the rest escapes (`budget`).
    `traced[source]` counts the rays.
    """
    part = np.zeros_like(budget)  # this chunk's sums, then added: fewer terms in each sum
    for h in range(len(hit)):
        i = lo + h
        w = weight[i]
        s = source[i]
        traced[s] += 1
        if hit[h] < 0:
            part[s, ESCAPED] += w
            continue
        b = blocker_of_hit[hit[h]]
        v0, v1, v2 = np.float64(directions[i, 0]), np.float64(directions[i, 1]), np.float64(directions[i, 2])
        n0, n1, n2 = triangle_normals[b, 0], triangle_normals[b, 1], triangle_normals[b, 2]
        if v0 * n0 + v1 * n1 + v2 * n2 < 0.0:
            e, side, plane = front[b], 1.0, front_plane[hit[h]]
        else:
            e, side, plane = rear[b], -1.0, rear_plane[hit[h]]
            n0, n1, n2 = -n0, -n1, -n2
        if e < 0:
            part[s, ESCAPED] += w
            continue
        t = np.float64(distance[h])
        p0 = np.float64(origins[i, 0]) + t * v0
        p1 = np.float64(origins[i, 1]) + t * v1
        p2 = np.float64(origins[i, 2]) + t * v2
        vn = v0 * n0 + v1 * n1 + v2 * n2
        spec, diff = specular[e], diffuse[e]
        along = w * (1.0 - spec)
        normal = w * (2.0 * spec * -vn + recoil[e])
        f0, f1, f2 = along * v0 - normal * n0, along * v1 - normal * n1, along * v2 - normal * n2
        x0, x1, x2 = p0 + origin[0], p1 + origin[1], p2 + origin[2]
        r, g = row[s], bins[e]
        acc[r, g, 0] += f0
        acc[r, g, 1] += f1
        acc[r, g, 2] += f2
        acc[r, g, 3] += x1 * f2 - x2 * f1
        acc[r, g, 4] += x2 * f0 - x0 * f2
        acc[r, g, 5] += x0 * f1 - x1 * f0
        part[s, ABSORBED] += w * absorbed[e]
        part[s, ISOTHERMAL] += w * isothermal[e]
        if last:
            part[s, ESCAPED] += w * (spec + diff)
            continue
        floor = min_power * primary[i]
        ws = w * spec
        wd = w * diff
        q0, q1, q2 = np.float32(p0 + offset * n0), np.float32(p1 + offset * n1), np.float32(p2 + offset * n2)
        if ws > floor:
            out_origin[n, 0], out_origin[n, 1], out_origin[n, 2] = q0, q1, q2
            out_direction[n, 0] = np.float32(v0 - 2.0 * vn * n0)
            out_direction[n, 1] = np.float32(v1 - 2.0 * vn * n1)
            out_direction[n, 2] = np.float32(v2 - 2.0 * vn * n2)
            out_weight[n] = ws
            out_primary[n] = primary[i]
            out_source[n] = s
            out_plane[n] = plane
            n += 1
        else:
            part[s, ESCAPED] += ws
            part[s, CUT] += ws
        if wd > floor:
            state = _diffuse_ray((states[s, 0], states[s, 1], states[s, 2], states[s, 3]), frames, b, side, q0, q1, q2,
                                 wd, primary[i], s, plane, out_origin, out_direction, out_weight, out_primary,
                                 out_source, out_plane, n)
            states[s, 0], states[s, 1], states[s, 2], states[s, 3] = state
            n += 1
        else:
            part[s, ESCAPED] += wd
            part[s, CUT] += wd
    budget += part
    return n
