"""Compiled per-ray bookkeeping of the radiation bounces (`bounces`), between Embree queries.

Numba (`nogil`, cached on disk) loops once over each level's rays where numpy needed a
dozen passes (gathers by hit triangle, float64 copies, masks, concatenations, one
bincount per load component). Rays of several sources travel together; `source[i]` says
whose ray `i` is, so its loads go to `acc[source]` and its power to `budget[source]`.

- `first_reflections`: the lit sample rays (those Embree found free towards the source)
  weighed and reflected;
- `settle`: the closest hits of a level's rays: deposits, absorption, reflections.

Both write the specular reflections straight into the next level's rays and the diffuse
ones into a list of emissions, which `diffuse_copies` turns into `k` rays each in the hit
face's frame, from Lambertian components drawn beforehand by numpy (the draws and their
trigonometry of `raytrace.cosine_directions`, so the rays are the same). The next level
holds the specular rays, then each source's diffuse copies (copy by copy, emissions in
order), the order the numpy version had for one source.

Arithmetic follows the numpy expressions it replaces operation by operation (float32
where the rays are float32, float64 elsewhere), so the results agree with them to
rounding; only sums change order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..progress import note_first_compile

note_first_compile(__file__, "radiation-bounce")

# Columns of a source's budget: ISOTHERMAL is the part of ABSORBED taken after a reflection by isothermal elements.
INCIDENT, ABSORBED, ESCAPED, CUT, ISOTHERMAL = range(5)


@njit(cache=True, nogil=True)
def first_reflections(elements, element_source, free, origins, directions, scale, samples, k, min_power, last,
                      normals, areas, specular, diffuse, absorbed, blocker_of, triangle_normals, budget,
                      out_origin, out_direction, out_weight, out_primary, out_source,
                      d_origin, d_blocker, d_side, d_weight, d_primary, d_source, counts):
    """Weigh the free sample rays and emit their reflections; returns the specular rays and diffuse emissions written.

    Element `j` of `elements`, lit by source `element_source[j]`, owns rays
    `j samples ... (j + 1) samples - 1` of `origins` (float32, already off the surface) and
    `free`. A ray carries `scale[s] cos(eta) dA / samples`; its specular part leaves along the
    mirror direction, its diffuse part as `k` rays of `1/k` of it each (one emission here,
    copied by `diffuse_copies`). With `last` everything reflected escapes. `counts[s]`
    gets the number of source `s`'s diffuse emissions.
    """
    ns = 0
    nd = 0
    counts[:] = 0
    for j in range(len(elements)):
        e = elements[j]
        s = element_source[j]
        d0, d1, d2 = directions[s, 0], directions[s, 1], directions[s, 2]
        n0, n1, n2 = normals[e, 0], normals[e, 1], normals[e, 2]
        w0 = scale[s] * (n0 * d0 + n1 * d1 + n2 * d2) * areas[e] / samples
        spec, diff = specular[e], diffuse[e]
        floor = min_power * w0
        ws = w0 * spec
        wd = w0 * (diff / k)
        # Mirror of v = -d about n: v - 2 (v . n) n.
        vn = -d0 * n0 + -d1 * n1 + -d2 * n2
        r0, r1, r2 = np.float32(-d0 - 2.0 * vn * n0), np.float32(-d1 - 2.0 * vn * n1), np.float32(-d2 - 2.0 * vn * n2)
        b = blocker_of[e]
        side = np.float32(1.0 if n0 * triangle_normals[b, 0] + n1 * triangle_normals[b, 1] + n2 * triangle_normals[b, 2] > 0.0 else -1.0)
        lit = 0
        for i in range(j * samples, (j + 1) * samples):
            if not free[i]:
                continue
            lit += 1
            if last:
                continue
            if ws > floor:
                out_origin[ns, 0], out_origin[ns, 1], out_origin[ns, 2] = origins[i, 0], origins[i, 1], origins[i, 2]
                out_direction[ns, 0], out_direction[ns, 1], out_direction[ns, 2] = r0, r1, r2
                out_weight[ns] = ws
                out_primary[ns] = w0
                out_source[ns] = s
                ns += 1
            if wd > floor:
                d_origin[nd, 0], d_origin[nd, 1], d_origin[nd, 2] = origins[i, 0], origins[i, 1], origins[i, 2]
                d_blocker[nd] = b
                d_side[nd] = side  # -1 on back copies
                d_weight[nd] = wd
                d_primary[nd] = w0
                d_source[nd] = s
                counts[s] += 1
                nd += 1
        # Per element, not per ray: fewer terms in the budget's sums.
        budget[s, INCIDENT] += lit * w0
        budget[s, ABSORBED] += lit * (w0 * absorbed[e])
        if last:
            budget[s, ESCAPED] += lit * (w0 * (spec + diff))
            continue
        cut = (0.0 if ws > floor else ws) + (0.0 if wd > floor else k * wd)
        budget[s, ESCAPED] += lit * cut
        budget[s, CUT] += lit * cut
    return ns, nd


@njit(cache=True, nogil=True)
def settle(lo, hit, distance, origins, directions, weight, primary, source, last, min_power, offset, origin,
           triangle_normals, front, rear, specular, diffuse, absorbed, isothermal, recoil, bins, acc, budget,
           out_origin, out_direction, out_weight, out_primary, out_source,
           d_origin, d_blocker, d_side, d_weight, d_primary, d_source, counts, ns, nd):
    """Deposit rays `lo, lo + 1, ...` on the elements their closest hits `hit` (-1: a miss) belong to,
    appending what they reflect after the `ns` specular rays and `nd` diffuse emissions already
    written (`counts` per source); returns the new `ns, nd`. Called chunk after chunk, in order.

    At a hit on triangle `b`, from the front (`v . n_b < 0`) the load goes to `front[b]`,
    from the back to `rear[b]` (-1: a buried face, the ray ends). The force
    `w (1 - e) v - w [2 e c + recoil] n` (the `bounces` module's law) and its moment about the body
    origin go to `acc[source, bins[element]]`; `alpha w` is absorbed (`isothermal w` by the isothermal body:
    the element's absorptance if it is isothermal, else 0). Unless `last`, the
    specular part `e w` and the diffuse part `delta w` leave from the hit point lifted by
    `offset` along the facing normal, if above `min_power` of the ray's primary; the rest
    escapes (`budget`).
    """
    part = np.zeros_like(budget)  # this chunk's sums, then added: fewer terms in each sum
    for h in range(len(hit)):
        i = lo + h
        b = hit[h]
        w = weight[i]
        s = source[i]
        if b < 0:
            part[s, ESCAPED] += w
            continue
        v0, v1, v2 = np.float64(directions[i, 0]), np.float64(directions[i, 1]), np.float64(directions[i, 2])
        n0, n1, n2 = triangle_normals[b, 0], triangle_normals[b, 1], triangle_normals[b, 2]
        if v0 * n0 + v1 * n1 + v2 * n2 < 0.0:
            e, side = front[b], np.float32(1.0)
        else:
            e, side = rear[b], np.float32(-1.0)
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
        g = bins[e]
        acc[s, g, 0] += f0
        acc[s, g, 1] += f1
        acc[s, g, 2] += f2
        acc[s, g, 3] += x1 * f2 - x2 * f1
        acc[s, g, 4] += x2 * f0 - x0 * f2
        acc[s, g, 5] += x0 * f1 - x1 * f0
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
            out_origin[ns, 0], out_origin[ns, 1], out_origin[ns, 2] = q0, q1, q2
            out_direction[ns, 0] = np.float32(v0 - 2.0 * vn * n0)
            out_direction[ns, 1] = np.float32(v1 - 2.0 * vn * n1)
            out_direction[ns, 2] = np.float32(v2 - 2.0 * vn * n2)
            out_weight[ns] = ws
            out_primary[ns] = primary[i]
            out_source[ns] = s
            ns += 1
        else:
            part[s, ESCAPED] += ws
            part[s, CUT] += ws
        if wd > floor:
            d_origin[nd, 0], d_origin[nd, 1], d_origin[nd, 2] = q0, q1, q2
            d_blocker[nd] = b
            d_side[nd] = side
            d_weight[nd] = wd
            d_primary[nd] = primary[i]
            d_source[nd] = s
            counts[s] += 1
            nd += 1
        else:
            part[s, ESCAPED] += wd
            part[s, CUT] += wd
    budget += part
    return ns, nd


@njit(cache=True, nogil=True)
def diffuse_places(k, counts, d_source):
    """(nd,) where copy 0 of each diffuse emission goes among the diffuse rays: source `s`'s block
    starts after those of the sources before it (`counts` emissions each, `k` copies) and holds
    its emissions in order, copy after copy (copy `c` of the `r`-th at `c counts[s] + r`)."""
    first = np.empty(len(counts), np.int64)
    a = 0
    for s in range(len(counts)):
        first[s] = a
        a += k * counts[s]
    place = np.empty(len(d_source), np.int64)
    for j in range(len(d_source)):
        s = d_source[j]
        place[j] = first[s]
        first[s] += 1
    return place


@njit(cache=True, nogil=True)
def diffuse_copies(lo, hi, ns, k, counts, place, d_origin, d_blocker, d_side, d_weight, d_primary, d_source, x, y, z,
                   frames, out_origin, out_direction, out_weight, out_primary, out_source):
    """Write the `k` rays of diffuse emissions `lo:hi` after the `ns` specular rays (`diffuse_places`).

    Each leaves along `x t1 + y t2 + z (side n)` of its hit triangle's frame (`frames`
    (triangles, 3, 3) float32: tangent, tangent, normal), with the Lambertian components at
    its place among the diffuse rays. Disjoint ranges write disjoint rays: threads may share the work.
    """
    # Copy after copy: each pass reads and writes its arrays in order.
    for c in range(k):
        for j in range(lo, hi):
            s = d_source[j]
            u = place[j] + c * counts[s]
            o = ns + u
            b = d_blocker[j]
            side = d_side[j]
            xu, yu, zu = x[u], y[u], z[u]
            for m in range(3):
                out_direction[o, m] = xu * frames[b, 0, m] + yu * frames[b, 1, m] + zu * (frames[b, 2, m] * side)
                out_origin[o, m] = d_origin[j, m]
            out_weight[o] = d_weight[j]
            out_primary[o] = d_primary[j]
            out_source[o] = s
