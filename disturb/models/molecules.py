"""The per-molecule work of the test-particle Monte Carlo (`tpmc`), compiled with numba.

Imported by `tpmc` only when molecules run, so the panel method never loads numba. Three
compiled loops over the molecules of one batch, between which `tpmc` asks Embree for the
closest hits:

- `seed`: entry points, velocities, weights and species of molecules crossing the control
  box inwards (the drifting Maxwellian's inward flux, importance of entry cells; `tpmc` notes);
- `interact`: for each ray that hit, the exposed element and its facing normal, the hit
  point, the velocity drawn from the scattering kernel, the momentum `w m (v_in - v_out)`
  and its moment added to the molecule's and the element's sums, and the rays that go on;
- `moments`: the per-molecule first and second moments and the per-entry-cell sums the
  standard errors and the importance of entry cells are made of.

Random numbers come from one xoshiro256+ generator per batch (state seeded by `tpmc` from
the seed, the flow direction and the batch), so a batch's numbers do not depend on which
thread runs it. The kernel ids are `tpmc.KERNEL_ID`, the positions in `tpmc.KERNEL_PARAMETERS` (numba's cache
tracks this file only: that order is append-only).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..progress import note_first_compile
from .tpmc import KERNEL_ID as _ID

note_first_compile(__file__, "TPMC")

SPECULAR, SCHAAF_CHAMBRE, MAXWELL, CLL = _ID["specular"], _ID["schaaf-chambre"], _ID["maxwell"], _ID["cll"]
SENTMAN, DRIA, COOK, NEWTON = _ID["sentman"], _ID["dria"], _ID["cook"], _ID["newton"]
# Re-emission temperature of the diffuse models per unit incident kinetic energy: `2 R T_r / M` takes
# `kappa |v_in|^2` of it unaccommodated (Sentman/Moe's sqrt(2/3), Doornbos's sqrt(1/2); `gas_surface`).
KAPPA_SENTMAN, KAPPA_DRIA = 2.0 / 3.0, 0.5
TWO_PI = 2.0 * np.pi
SQRT_HALF = np.sqrt(0.5)
_U1, _U3, _U8, _U11, _U17 = np.uint64(1), np.uint64(3), np.uint64(8), np.uint64(11), np.uint64(17)
_U19, _U45, _U255, _U52 = np.uint64(19), np.uint64(45), np.uint64(255), np.uint64((1 << 52) - 1)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2^-53


def _ziggurat(density, inverse, layers: int, r: float, area: float, bits: int):
    """Marsaglia and Tsang's (2000) ziggurat of a decreasing density on `bits`-bit integers, as numpy builds
    it: per layer the integer bound `k` under which a draw is accepted at once, the width `w` and the density
    `f` (`density(x)`, and `inverse(y)` its inverse; `r` the base layer's edge, `area` each layer's area)."""
    scale = 2.0**bits
    k, w, f = np.zeros(layers, np.uint64), np.zeros(layers), np.zeros(layers)
    d = t = r
    q = area / density(d)
    k[0], k[1] = np.uint64((d / q) * scale), 0
    w[0], w[-1] = q / scale, d / scale
    f[0], f[-1] = 1.0, density(d)
    for i in range(layers - 2, 0, -1):
        d = inverse(area / d + density(d))
        k[i + 1] = np.uint64((d / t) * scale)
        t = d
        f[i], w[i] = density(d), d / scale
    return k, w, f, r


# Normals and exponentials by the ziggurat (numpy's constants): a tenth of Box-Muller's cost (two
# logarithms and a sine per pair), a third of a logarithm's.
_ZIG_K, _ZIG_W, _ZIG_F, _ZIG_R = _ziggurat(lambda x: np.exp(-0.5 * x * x), lambda y: np.sqrt(-2.0 * np.log(y)), 256,
                                           3.6541528853610088, 4.92867323399e-3, 52)
_EXP_K, _EXP_W, _EXP_F, _EXP_R = _ziggurat(lambda x: np.exp(-x), lambda y: -np.log(y), 256, 7.69711747013104972,
                                           0.0039496598225815571993, 53)


# The generator's state travels as a tuple of four uint64, returned with each draw: an array passed to
# every draw cost numba a reference count (atomic) per call, 20 ns of a normal's 25.
@njit(cache=True, nogil=True, inline="always")
def _next(s):
    """Next 64 bits of the xoshiro256+ state `s` (a tuple of 4 uint64), and the state after."""
    s0, s1, s2, s3 = s
    result = s0 + s3
    t = s1 << _U17
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = (s3 << _U45) | (s3 >> _U19)
    return result, (s0, s1, s2, s3)


@njit(cache=True, nogil=True, inline="always")
def _uniform(s):
    """Uniform in [0, 1) (53 high bits: xoshiro256+'s low bits are its weak ones), and the state after."""
    bits, s = _next(s)
    return (bits >> _U11) * _TO_UNIT, s


@njit(cache=True, nogil=True, inline="always")
def _load(state):
    """The tuple state of the generator stored in `state` (4,) uint64 (`tpmc.generator_state`)."""
    return state[0], state[1], state[2], state[3]


@njit(cache=True, nogil=True, inline="always")
def _store(state, s):
    """Store the tuple state `s` back in `state` (4,), so that the caller's generator goes on from it."""
    state[0], state[1], state[2], state[3] = s


# Each ziggurat draw has a fast path, inlined (no loop: inlining loops made compiling take minutes), and a
# slow one for the draws outside the boxes (1-1.5 % of them), a call; both draw a box by the same inlined helper.
@njit(cache=True, nogil=True, inline="always")
def _exponential_box(s):
    """A ziggurat layer, the draw in its box, whether it lies inside the box (then it is the draw), the state."""
    bits, s = _next(s)
    bits >>= _U3
    layer = bits & _U255
    bits >>= _U8
    return layer, bits * _EXP_W[layer], bits < _EXP_K[layer], s


@njit(cache=True, nogil=True, inline="always")
def _exponential(s):
    """A standard exponential (ziggurat, as numpy's), and the state after."""
    layer, x, inside, s = _exponential_box(s)
    if inside:
        return x, s
    return _exponential_rest(s, layer, x)


@njit(cache=True, nogil=True)
def _exponential_rest(s, layer, x):
    """`_exponential` outside the boxes: the tail, the wedge test, and draws again."""
    while True:
        u, s = _uniform(s)
        if layer == 0:  # the tail: memoryless
            return _EXP_R - np.log(1.0 - u), s
        if (_EXP_F[layer - 1] - _EXP_F[layer]) * u + _EXP_F[layer] < np.exp(-x):
            return x, s
        layer, x, inside, s = _exponential_box(s)
        if inside:
            return x, s


@njit(cache=True, nogil=True, inline="always")
def _normal_box(s):
    """A ziggurat layer, the signed draw in its box and its sign, whether it lies inside the box, the state."""
    bits, s = _next(s)
    layer = bits & _U255
    bits >>= _U8
    negative = (bits & _U1) != 0
    size = (bits >> _U1) & _U52
    x = size * _ZIG_W[layer]
    return layer, -x if negative else x, negative, size < _ZIG_K[layer], s


@njit(cache=True, nogil=True, inline="always")
def _normal(s):
    """A standard normal (ziggurat, as numpy's), and the state after."""
    layer, x, negative, inside, s = _normal_box(s)
    if inside:
        return x, s
    return _normal_rest(s, layer, x, negative)


@njit(cache=True, nogil=True)
def _normal_rest(s, layer, x, negative):
    """`_normal` outside the boxes: the tail beyond r (Marsaglia 1964), the wedge test, and draws again."""
    while True:
        if layer == 0:
            while True:
                u, s = _uniform(s)
                xx = -np.log(1.0 - u) / _ZIG_R
                u, s = _uniform(s)
                if -2.0 * np.log(1.0 - u) > xx * xx:
                    return (-(_ZIG_R + xx) if negative else _ZIG_R + xx), s
        u, s = _uniform(s)
        if (_ZIG_F[layer - 1] - _ZIG_F[layer]) * u + _ZIG_F[layer] < np.exp(-0.5 * x * x):
            return x, s
        layer, x, negative, inside, s = _normal_box(s)
        if inside:
            return x, s


@njit(cache=True, nogil=True, inline="always")
def _frame(nx, ny, nz):
    """A unit tangent (x, y, z) and its partner completing the unit normal n to a right-handed frame
    (Duff et al. 2017: branch-free, never ill-conditioned)."""
    sign = 1.0 if nz >= 0.0 else -1.0
    a = -1.0 / (sign + nz)
    b = nx * ny * a
    return 1.0 + sign * nx * nx * a, sign * b, -sign * nx, b, sign + ny * ny * a, -ny


@njit(cache=True, nogil=True)
def _diffuse(c, nx, ny, nz, s):
    """A velocity re-emitted diffusely (flux-weighted half-Maxwellian) of most probable speed `c` about normal n,
    and the generator state after."""
    g0, s = _normal(s)
    g1, s = _normal(s)
    g2, s = _normal(s)
    g0, g1, g2 = g0 * SQRT_HALF, g1 * SQRT_HALF, g2 * SQRT_HALF
    e, s = _exponential(s)
    # An isotropic Gaussian projected on the tangent plane is the 2-D tangential Maxwellian (variance 1/2 each).
    normal = np.sqrt(e) - (g0 * nx + g1 * ny + g2 * nz)
    return c * (g0 + normal * nx), c * (g1 + normal * ny), c * (g2 + normal * nz), s


@njit(cache=True, nogil=True)
def _scatter(kernel, vx, vy, vz, nx, ny, nz, beta, p0, p1, s):
    """Velocity leaving a face of unit normal n (towards the molecule) hit at v, and the generator state after;
    `beta = sqrt(2 R T_w / M)`, `p0`, `p1` the kernel's material parameters (`tpmc.KERNEL_PARAMETERS`)."""
    vn = vx * nx + vy * ny + vz * nz
    if kernel == MAXWELL:
        u, s = _uniform(s)
        if u >= p0:  # p0: gas_specular
            return _diffuse(beta, nx, ny, nz, s)
    if kernel == SPECULAR or kernel == MAXWELL:
        return vx - 2.0 * vn * nx, vy - 2.0 * vn * ny, vz - 2.0 * vn * nz, s
    if kernel == NEWTON:  # the normal momentum is lost, the tangential kept
        return vx - vn * nx, vy - vn * ny, vz - vn * nz, s
    if kernel == SCHAAF_CHAMBRE:  # p0 sigma_n, p1 sigma_t: normal and tangential parts accommodate independently
        u, s = _uniform(s)
        if u < p1:
            # An isotropic Gaussian projected on the tangent plane: the 2-D tangential Maxwellian (variance 1/2 each).
            gx, s = _normal(s)
            gy, s = _normal(s)
            gz, s = _normal(s)
            gx, gy, gz = beta * SQRT_HALF * gx, beta * SQRT_HALF * gy, beta * SQRT_HALF * gz
            gn = gx * nx + gy * ny + gz * nz
            tx, ty, tz = gx - gn * nx, gy - gn * ny, gz - gn * nz
        else:
            tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        u, s = _uniform(s)
        un = -vn
        if u < p0:
            e, s = _exponential(s)
            un = beta * np.sqrt(e)
        return tx + un * nx, ty + un * ny, tz + un * nz, s
    v2 = vx * vx + vy * vy + vz * vz
    if kernel == SENTMAN or kernel == DRIA:  # p0: energy accommodation alpha, per molecule
        kappa = KAPPA_SENTMAN if kernel == SENTMAN else KAPPA_DRIA
        return _diffuse(np.sqrt(p0 * beta * beta + (1.0 - p0) * kappa * v2), nx, ny, nz, s)
    if kernel == COOK:  # p0 alpha: one re-emission speed, cosine-law directions
        speed = np.sqrt((1.0 - p0) * v2 + 1.5 * p0 * beta * beta)
        ax, ay, az, bx, by, bz = _frame(nx, ny, nz)
        u, s = _uniform(s)
        phi, s = _uniform(s)
        phi *= TWO_PI
        sin, cos = np.sqrt(u), np.sqrt(1.0 - u)
        ca, cb = sin * np.cos(phi), sin * np.sin(phi)
        return (speed * (ca * ax + cb * bx + cos * nx), speed * (ca * ay + cb * by + cos * ny),
                speed * (ca * az + cb * bz + cos * nz), s)
    # CLL (Lord 1991), p0 alpha_n, p1 sigma_t, in units of beta.
    tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
    ut = np.sqrt(tx * tx + ty * ty + tz * tz)
    if ut > 0.0:
        ax, ay, az = tx / ut, ty / ut, tz / ut
        bx, by, bz = ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax
    else:  # normal incidence: any tangent (the tangential draw is isotropic)
        ax, ay, az, bx, by, bz = _frame(nx, ny, nz)
    un, ut = -vn / beta, ut / beta
    alpha_t = p1 * (2.0 - p1)
    e, s = _exponential(s)
    theta, s = _uniform(s)
    rn, theta = np.sqrt(p0 * e), TWO_PI * theta
    w = un * np.sqrt(1.0 - p0)
    un_out = np.sqrt(rn * rn + w * w + 2.0 * rn * w * np.cos(theta))
    e, s = _exponential(s)
    phi, s = _uniform(s)
    rt, phi = np.sqrt(alpha_t * e), TWO_PI * phi
    along = np.sqrt(1.0 - alpha_t) * ut + rt * np.cos(phi)
    across = rt * np.sin(phi)
    return (beta * (un_out * nx + along * ax + across * bx), beta * (un_out * ny + along * ay + across * by),
            beta * (un_out * nz + along * az + across * bz), s)


@njit(cache=True, nogil=True)
def scatter_many(kernel, v, n, beta, params, state):
    """`_scatter` of each row: velocities (r, 3) leaving normals n (r, 3) hit at v (r, 3), `beta` (r,), `params` (r, 2)."""
    out = np.empty_like(v)
    s = _load(state)
    for i in range(len(v)):
        out[i, 0], out[i, 1], out[i, 2], s = _scatter(kernel, v[i, 0], v[i, 1], v[i, 2], n[i, 0], n[i, 1], n[i, 2],
                                                      beta[i], params[i, 0], params[i, 1], s)
    _store(state, s)
    return out


@njit(cache=True, nogil=True, inline="always")
def _pick(cdf, u):
    """First index whose cumulative value exceeds `u` (binary search; the last if none)."""
    lo, hi = 0, len(cdf) - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if cdf[mid] > u:
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit(cache=True, nogil=True)
def _alias(q, prob, alias):
    """Walker's alias table (Vose's construction) of the probabilities `q` (k,) (normalised here): a draw is
    cell `c = floor(k U)`, kept if the fraction `k U - c < prob[c]`, else `alias[c]`; one uniform, no search."""
    k = len(q)
    scaled = q * (k / q.sum())
    small, large = np.empty(k, np.int64), np.empty(k, np.int64)
    ns = nl = 0
    for i in range(k):
        if scaled[i] < 1.0:
            small[ns] = i
            ns += 1
        else:
            large[nl] = i
            nl += 1
    while ns > 0 and nl > 0:
        ns -= 1
        a, b = small[ns], large[nl - 1]
        prob[a], alias[a] = scaled[a], b
        scaled[b] += scaled[a] - 1.0
        if scaled[b] < 1.0:
            nl -= 1
            small[ns] = b
            ns += 1
    for i in range(nl):  # what is left is 1 up to rounding
        prob[large[i]], alias[large[i]] = 1.0, large[i]
    for i in range(ns):
        prob[small[i]], alias[small[i]] = 1.0, small[i]


@njit(cache=True, nogil=True)
def seed(drift, cm, species_cdf, proposal_cdf, lo, hi, areas, cells, importance, state, pos, vel, o32, d32, weight, cell,
         species):
    """Fill the molecules' entry points `pos`, velocities `vel` (r, 3) (and their float32 copies for Embree: the
    point and the unit direction), weights, entry cells and species (r,) (`tpmc.ControlBox.sample`).

    `drift` (J, 3) and `cm` (J,) per species; `species_cdf` (J,) cumulative by mass flow; `proposal_cdf`
    (J, 4) cumulative weights of the rejection proposal's four parts; `importance` (6, cells^2) cell
    probabilities per face (each face's summing to 1), drawn by alias tables, or an empty (0, 0) array for
    uniform entry points.
    """
    a0, a1, a2 = areas[0], areas[1], areas[2]
    per_face = cells * cells
    prob, alias = np.empty((6, per_face)), np.empty((6, per_face), np.int64)
    if importance.shape[0]:
        for face in range(6):
            _alias(importance[face], prob[face], alias[face])
    one_species = len(cm) == 1
    s = _load(state)
    for i in range(len(weight)):
        j = 0
        if not one_species:
            u, s = _uniform(s)
            j = _pick(species_cdf, u)
        ux, uy, uz, c = drift[j, 0], drift[j, 1], drift[j, 2], cm[j]
        base = a0 * abs(ux) + a1 * abs(uy) + a2 * abs(uz)
        while True:
            scale = c * SQRT_HALF
            c0, s = _normal(s)
            c1, s = _normal(s)
            c2, s = _normal(s)
            c0, c1, c2 = c0 * scale, c1 * scale, c2 * scale
            # Four parts: a linear search, and no row view (numba counts references to views, atomically).
            u, s = _uniform(s)
            part = 0
            while part < 3 and proposal_cdf[j, part] <= u:
                part += 1
            if part > 0:  # the |c_k|-weighted k component
                e, s = _exponential(s)
                size = c * np.sqrt(e)
                if part == 1:
                    c0 = size if c0 >= 0.0 else -size
                elif part == 2:
                    c1 = size if c1 >= 0.0 else -size
                else:
                    c2 = size if c2 >= 0.0 else -size
            v0, v1, v2 = c0 + ux, c1 + uy, c2 + uz
            f0, f1, f2 = a0 * abs(v0), a1 * abs(v1), a2 * abs(v2)
            bound = base + a0 * abs(c0) + a1 * abs(c1) + a2 * abs(c2)
            # Accepted, u is uniform on [0, f0 + f1 + f2): it picks the entry axis too.
            u, s = _uniform(s)
            u *= bound
            if u < f0 + f1 + f2:
                break
        axis = 0 if u < f0 else (1 if u < f0 + f1 else 2)
        va = v0 if axis == 0 else (v1 if axis == 1 else v2)
        side = 1 if va < 0.0 else 0  # moving down the axis: in through the hi face
        face = 2 * axis + side
        first, second = (1, 2) if axis == 0 else ((0, 2) if axis == 1 else (0, 1))
        x1, s = _uniform(s)
        x2, s = _uniform(s)
        if importance.shape[0]:
            x, s = _uniform(s)
            x *= per_face
            k = min(int(x), per_face - 1)
            if x - k >= prob[face, k]:
                k = alias[face, k]
            weight[i] = 1.0 / (per_face * importance[face, k])
            row, col = k // cells, k % cells
            x1, x2 = (row + x1) / cells, (col + x2) / cells
        else:
            weight[i] = 1.0
            row, col = min(int(x1 * cells), cells - 1), min(int(x2 * cells), cells - 1)
        cell[i] = face * per_face + row * cells + col
        species[i] = j
        pos[i, first] = lo[first] + x1 * (hi[first] - lo[first])
        pos[i, second] = lo[second] + x2 * (hi[second] - lo[second])
        pos[i, axis] = hi[axis] if side == 1 else lo[axis]
        vel[i, 0], vel[i, 1], vel[i, 2] = v0, v1, v2
        speed = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        for k in range(3):
            o32[i, k] = pos[i, k]
            d32[i, k] = vel[i, k] / speed
    _store(state, s)


@njit(cache=True, nogil=True)
def interact(rays, hit, blocker_of_hit, distance, molecule, pos, vel, o32, d32, species, weight, normals, front, rear,
             origin, offset, kernel, params, beta, state, per_molecule, per_element):
    """One interaction of each of the first `rays` rays: Embree's `hit` (-1: a miss; the blocker is
    `blocker_of_hit[hit]`, `raytrace.Tracer.closest`) and `distance`;
    `molecule`, `pos`, `vel`, `o32`, `d32` the rays' molecule, scene-coordinate origin, velocity and Embree
    copies, compacted in place to the rays that go on. Returns (rays that go on, interactions).

    A hit from a triangle's front goes to its front element, else to its rear one (`Tracer`); a hit on a
    buried face (no element) ends the molecule without a load. `params` (n, 2) and `beta` (J, n) per
    element (and species); the moment is about the body origin (`origin` + scene point).
    """
    kept = hits = 0
    s = _load(state)
    for i in range(rays):
        h = hit[i]
        if h < 0:
            continue
        b = blocker_of_hit[h]
        vx, vy, vz = vel[i, 0], vel[i, 1], vel[i, 2]
        speed = np.sqrt(vx * vx + vy * vy + vz * vz)
        dx, dy, dz = vx / speed, vy / speed, vz / speed
        nx, ny, nz = normals[b, 0], normals[b, 1], normals[b, 2]
        if dx * nx + dy * ny + dz * nz < 0.0:
            e = front[b]
        else:
            e = rear[b]
            nx, ny, nz = -nx, -ny, -nz
        if e < 0:
            continue
        t = distance[i]
        px, py, pz = pos[i, 0] + t * dx, pos[i, 1] + t * dy, pos[i, 2] + t * dz
        m = molecule[i]
        ox, oy, oz, s = _scatter(kernel, vx, vy, vz, nx, ny, nz, beta[species[m], e], params[e, 0], params[e, 1], s)
        w = weight[m]
        fx, fy, fz = (vx - ox) * w, (vy - oy) * w, (vz - oz) * w
        rx, ry, rz = px + origin[0], py + origin[1], pz + origin[2]
        mx, my, mz = ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx
        per_molecule[m, 0] += fx
        per_molecule[m, 1] += fy
        per_molecule[m, 2] += fz
        per_molecule[m, 3] += mx
        per_molecule[m, 4] += my
        per_molecule[m, 5] += mz
        per_element[e, 0] += fx
        per_element[e, 1] += fy
        per_element[e, 2] += fz
        per_element[e, 3] += mx
        per_element[e, 4] += my
        per_element[e, 5] += mz
        hits += 1
        out = np.sqrt(ox * ox + oy * oy + oz * oz)
        if out == 0.0:  # Newton's kernel at normal incidence: the molecule stops on the face
            continue
        pos[kept, 0], pos[kept, 1], pos[kept, 2] = px + offset * nx, py + offset * ny, pz + offset * nz
        vel[kept, 0], vel[kept, 1], vel[kept, 2] = ox, oy, oz
        molecule[kept] = m
        for k in range(3):
            o32[kept, k] = pos[kept, k]
        d32[kept, 0], d32[kept, 1], d32[kept, 2] = ox / out, oy / out, oz / out
        kept += 1
    _store(state, s)
    return kept, hits


@njit(cache=True, nogil=True)
def moments(per_molecule, weight, cell, cells):
    """Sum (6,) and sum of outer products (6, 6) of the molecules' weighted (dv, r x dv), and per entry cell
    (`cells` of them) the sum of the unweighted `|dv|^2` and the entries."""
    first, second = np.zeros(6), np.zeros((6, 6))
    square, entries = np.zeros(cells), np.zeros(cells)
    for i in range(len(weight)):
        entries[cell[i]] += 1.0
        x0, x1, x2 = per_molecule[i, 0], per_molecule[i, 1], per_molecule[i, 2]  # no row view (see `seed`)
        if x0 == 0.0 and x1 == 0.0 and x2 == 0.0:  # a miss (most molecules): nothing to add
            continue
        for a in range(6):
            first[a] += per_molecule[i, a]
            for b in range(a, 6):
                second[a, b] += per_molecule[i, a] * per_molecule[i, b]
        square[cell[i]] += (x0 * x0 + x1 * x1 + x2 * x2) / (weight[i] * weight[i])
    for a in range(6):
        for b in range(a):
            second[a, b] = second[b, a]
    return first, second, square, entries
