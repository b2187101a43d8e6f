"""The per-molecule work of the test-particle Monte Carlo (`tpmc`), compiled with numba.

Imported by `tpmc` only when molecules run, so the panel method never loads numba. `trace`
follows a stream's molecules one after the other, each from its entry to its end, calling
Embree for each of its rays (`closest_compiled`); `run_round` hands a round's streams to the
threads that run it, and its lead thread adds them up in order (`fold_round`):

- a new molecule is drawn where it first meets the spacecraft (`_face`, `_enter`: a side by its
  inward flux, a point on it, the velocity of the molecules crossing it; `tpmc` notes) and
  its first ray is the backward one: if it meets anything the line is blocked and the
  molecule ends with nothing, else the molecule meets its side;
- at each interaction (that side, or the element a later ray hits, with its facing normal
  and the hit point) the velocity is drawn from the scattering kernel, and the momentum
  `m (v_in - v_out)` and its moment are added to the molecule's sums and recorded with the
  element (`fold` adds a stream's records to the per-element loads, stream after stream);
- a molecule that ends leaves its sums in a column of the round's (the standard errors are
  made of their moments).

A molecule's state lives in registers from its entry to its end. Before, the molecules waited
in slots between Python calls of embreex on a slot's rays: the slots' bookkeeping and the Python
between calls (a tenth of the time) cost more than this loop's calls of Embree (whole
`tpmc.evaluate` calls on the CubeSat, 7-8 % more time a segment, paired runs). `seed` draws molecules alone, as `trace` does (`tpmc.Inflow.sample`).

Random numbers come from one generator per stream (`draws`; `tpmc` seeds an attitude's root from
the seed and the flow direction, and each stream's is keyed from it with the stream's number), so
a stream's numbers do not depend on which thread runs it. The kernel ids are `tpmc.KERNEL_ID`, the positions in `tpmc.KERNEL_PARAMETERS` (numba's cache
tracks this file only: that order is append-only, and after a change of the constants taken from `gas_surface`, or of
`draws` or `closest_compiled`, touch this file).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..atomics import fetch_add, load, store
from ..clearance import misses
from ..closest_compiled import closest, ray_buffer
from ..progress import note_first_compile
from ..raytrace import (CLEAR, EDGE1, EDGE2, ELEMENT, HIT_FRONT, HIT_FRONT_BOX, HIT_LEVEL, HIT_NORMAL, HIT_REAR,
                        HIT_REAR_BOX, NORMAL, VERTEX)
from .draws import alias_table, exponential, keyed_state, load_state, normal, store_state, uniform
from .gas_surface import DRIA as _DRIA, SQRT_PI, Sentman as _Sentman
from .tpmc import KERNEL_ID as _ID

note_first_compile(__file__, "TPMC")

SPECULAR, SCHAAF_CHAMBRE, MAXWELL, CLL = _ID["specular"], _ID["schaaf-chambre"], _ID["maxwell"], _ID["cll"]
SENTMAN, DRIA, COOK, NEWTON = _ID["sentman"], _ID["dria"], _ID["cook"], _ID["newton"]
# Re-emission temperature of the diffuse models per unit incident kinetic energy: `2 R T_r / M` takes
# `kappa |v_in|^2` of it unaccommodated (Sentman/Moe's sqrt(2/3), Doornbos's sqrt(1/2)), the models' own.
KAPPA_SENTMAN, KAPPA_DRIA = _Sentman.kappa, _DRIA.kappa
TWO_PI = 2.0 * np.pi
SQRT_HALF = np.sqrt(0.5)


@njit(cache=True, nogil=True, inline="always")
def _frame(nx, ny, nz):
    """A unit tangent (x, y, z) and its partner completing the unit normal n to a right-handed frame
    (Duff et al. 2017: branch-free, never ill-conditioned)."""
    sign = 1.0 if nz >= 0.0 else -1.0
    a = -1.0 / (sign + nz)
    b = nx * ny * a
    return 1.0 + sign * nx * nx * a, sign * b, -sign * nx, b, sign + ny * ny * a, -ny


@njit(cache=True, nogil=True, inline="always")
def _tangential(c, nx, ny, nz, s):
    """The thermal velocity along a face of unit normal n of a Maxwellian of most probable speed `c` (the 2-D
    Maxwellian: a Gaussian of variance c^2/2 along each of two tangents), and the generator state. Two normals in a
    tangent frame: three projected on the face cost 4-6 ns more a draw (a molecule draws two)."""
    ax, ay, az, bx, by, bz = _frame(nx, ny, nz)
    g, s = normal(s)
    h, s = normal(s)
    g, h = c * SQRT_HALF * g, c * SQRT_HALF * h
    return g * ax + h * bx, g * ay + h * by, g * az + h * bz, s


@njit(cache=True, nogil=True)
def _diffuse(c, nx, ny, nz, s):
    """A velocity re-emitted diffusely (flux-weighted half-Maxwellian) of most probable speed `c` about normal n,
    and the generator state after: the 2-D Maxwellian along the face, the normal speed `c sqrt(-ln U)`."""
    tx, ty, tz, s = _tangential(c, nx, ny, nz, s)
    e, s = exponential(s)
    un = c * np.sqrt(e)
    return tx + un * nx, ty + un * ny, tz + un * nz, s


# Inlined in `trace`: a call cost about 15 ns of an interaction's 60-140 (the molecules 9-11 % faster, measured
# in alternating runs), most of a specular reflection's.
@njit(cache=True, nogil=True, inline="always")
def _scatter(kernel, vx, vy, vz, nx, ny, nz, beta, p0, p1, s):
    """Velocity leaving a face of unit normal n (towards the molecule) hit at v, and the generator state after;
    `beta = sqrt(2 R T_w / M)`, `p0`, `p1` the kernel's material parameters (`tpmc.KERNEL_PARAMETERS`)."""
    vn = vx * nx + vy * ny + vz * nz
    if kernel == MAXWELL:
        u, s = uniform(s)
        if u >= p0:  # p0: gas_specular
            return _diffuse(beta, nx, ny, nz, s)
    if kernel == SPECULAR or kernel == MAXWELL:
        return vx - 2.0 * vn * nx, vy - 2.0 * vn * ny, vz - 2.0 * vn * nz, s
    if kernel == NEWTON:  # the normal momentum is lost, the tangential kept
        return vx - vn * nx, vy - vn * ny, vz - vn * nz, s
    if kernel == SCHAAF_CHAMBRE:  # p0 sigma_n, p1 sigma_t: normal and tangential parts accommodate independently
        u, s = uniform(s)
        if u < p1:
            tx, ty, tz, s = _tangential(beta, nx, ny, nz, s)
        else:
            tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
        u, s = uniform(s)
        un = -vn
        if u < p0:
            e, s = exponential(s)
            un = beta * np.sqrt(e)
        return tx + un * nx, ty + un * ny, tz + un * nz, s
    v2 = vx * vx + vy * vy + vz * vz
    if kernel == SENTMAN or kernel == DRIA:  # p0: energy accommodation alpha, per molecule
        kappa = KAPPA_SENTMAN if kernel == SENTMAN else KAPPA_DRIA
        return _diffuse(np.sqrt(p0 * beta * beta + (1.0 - p0) * kappa * v2), nx, ny, nz, s)
    if kernel == COOK:  # p0 alpha: one re-emission speed, cosine-law directions
        speed = np.sqrt((1.0 - p0) * v2 + 1.5 * p0 * beta * beta)
        ax, ay, az, bx, by, bz = _frame(nx, ny, nz)
        u, s = uniform(s)
        phi, s = uniform(s)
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
    e, s = exponential(s)
    theta, s = uniform(s)
    rn, theta = np.sqrt(p0 * e), TWO_PI * theta
    w = un * np.sqrt(1.0 - p0)
    un_out = np.sqrt(rn * rn + w * w + 2.0 * rn * w * np.cos(theta))
    e, s = exponential(s)
    phi, s = uniform(s)
    rt, phi = np.sqrt(alpha_t * e), TWO_PI * phi
    along = np.sqrt(1.0 - alpha_t) * ut + rt * np.cos(phi)
    across = rt * np.sin(phi)
    return (beta * (un_out * nx + along * ax + across * bx), beta * (un_out * ny + along * ay + across * by),
            beta * (un_out * nz + along * az + across * bz), s)


@njit(cache=True, nogil=True)
def scatter_many(kernel, v, n, beta, params, state):
    """`_scatter` of each row: velocities (r, 3) leaving normals n (r, 3) hit at v (r, 3), `beta` (r,), `params` (r, 2)."""
    out = np.empty_like(v)
    s = load_state(state)
    for i in range(len(v)):
        out[i, 0], out[i, 1], out[i, 2], s = _scatter(kernel, v[i, 0], v[i, 1], v[i, 2], n[i, 0], n[i, 1], n[i, 2],
                                                      beta[i], params[i, 0], params[i, 1], s)
    store_state(state, s)
    return out




@njit(cache=True, nogil=True)
def stream_directions(flows, out):
    """Fill `out` (m, 3) with the keyed unit drifts of the flow directions `flows` (m, 3): `raytrace.keyed(-unit)`, to
    the bit (the same products, sums and rounding), in one call where numpy's seven cost 40 us an attitude. False if
    a row is zero, infinite or NaN (`tpmc.evaluate` then names it)."""
    for i in range(len(flows)):
        x, y, z = flows[i, 0], flows[i, 1], flows[i, 2]
        norm = np.sqrt(x * x + y * y + z * z)
        if not (norm > 0.0 and norm < np.inf):
            return False
        for k in range(3):
            out[i, k] = np.round(-flows[i, k] / norm, 12) + 0.0  # + 0.0: -0.0 and 0.0 alike
    return True


@njit(cache=True, nogil=True)
def side_tables(normals, areas, drift, cm, density, out, species):
    """Per species j and face k of unit outward normal `normals[k]` ((K, 3) or wider, the normal first) and area
    `areas[k]` (K,): the drift towards the face in thermal speeds `a = -U . n / c_j` (`drift` U (3,), `cm` c_j (J,))
    and the face's inward volume flow `A c_j Gamma(a)`, `Gamma(a) = exp(-a^2)/(2 sqrt(pi)) + a (1 + erf a)/2`
    (Schaaf & Chambre's plate flux per unit density: `gas_surface._plate_flux`, here compiled, where numpy's calls
    would cost 0.3 ms an attitude). Fills `out` (J, K, 4) with the faces' alias table (the chance
    to keep the face, the face drawn otherwise), `a` and the chance `_inflow` takes a speed below `a`, side by side so
    that a draw reads one cache line, and `species` (J, 2) with c_j and the cumulative chance of species 0 to j by
    mass flow (`density` (J,) each species' kg/m^3; 1 for every species in a vacuum); returns the mass flow onto all
    faces, kg/s. `tpmc` passes the groups of faces of one normal (`tpmc.FaceGroups`): their flux per area is one."""
    count = len(areas)
    flux, a = np.empty(count), np.empty(count)
    prob, alias = np.empty(count), np.empty(count, np.int64)
    mass = np.zeros(len(cm))
    for j in range(len(cm)):
        total = 0.0
        for k in range(count):
            x = -(drift[0] * normals[k, 0] + drift[1] * normals[k, 1] + drift[2] * normals[k, 2]) / cm[j]
            a[k] = x
            flux[k] = areas[k] * cm[j] * (np.exp(-x * x) / (2.0 * SQRT_PI) + 0.5 * x * math.erfc(-x))  # erfc(-x) = 1 + erf x
            total += flux[k]
        if total > 0.0:  # else no flow (every face's underflows): `tpmc` draws nothing from the table
            alias_table(flux, prob, alias)
        for k in range(count):
            out[j, k, 0], out[j, k, 1], out[j, k, 2], out[j, k, 3] = prob[k], alias[k], a[k], _below(a[k])
        mass[j] = density[j] * total
    whole = below = 0.0
    for j in range(len(cm)):  # in order: the sum rounds as `tpmc` summed before
        whole += mass[j]
    for j in range(len(cm)):
        below += mass[j]
        species[j, 0], species[j, 1] = cm[j], below / whole if whole > 0.0 else 1.0
    return whole


@njit(cache=True, nogil=True)
def _below(a):
    """For a drift `a >= 0` towards a face, the chance that a molecule crossing it is slower than `a` (`_inflow`):
    `M_L / sqrt(pi) Gamma(a)`, `M_L = a (sqrt(pi)/2) erf a - (1 - exp(-a^2)) / 2` the mass of `x exp(-(x - a)^2)` on
    `0 < x < a` (about `a^2 / 2` for small `a`, kept from rounding below 0); 0 for `a < 0`."""
    if a <= 0.0:
        return 0.0
    below = a * 0.5 * SQRT_PI * math.erf(a) + 0.5 * math.expm1(-a * a)
    above = a * 0.5 * SQRT_PI + 0.5
    return max(below, 0.0) / (max(below, 0.0) + above)


@njit(cache=True, nogil=True)
def group_tables(areas, start, members):
    """Within each group g of faces (rows `start[g]` to `start[g + 1]` of `areas` (S,), each face's area) the alias
    table of the faces by area: fills `members` (S, 3) columns 0 and 1 with the chance to keep a row and the row
    drawn otherwise (column 2, the row's face, is the caller's). A group of no area keeps every row."""
    for g in range(len(start) - 1):
        lo, hi = start[g], start[g + 1]
        prob, alias = np.ones(hi - lo), np.arange(hi - lo)
        if areas[lo:hi].sum() > 0.0:
            alias_table(areas[lo:hi], prob, alias)
        for c in range(hi - lo):
            members[lo + c, 0], members[lo + c, 1] = prob[c], lo + alias[c]


@njit(cache=True, nogil=True, inline="always")
def _inflow(a, below, s):
    """The speed `x > 0` towards a face, in units of the thermal speed, of the molecules that cross it: density
    `x exp(-(x - a)^2)` (`a` the drift towards the face in those units), and the generator state after.

    For `a >= 0`, in `z = x - a`, the density is `(a + z) exp(-z^2)`: above `a` (the chance `1 - below`, `_below`)
    exactly, a half-normal of weight `a sqrt(pi)/2` or a half-Rayleigh of weight 1/2 (one uniform picks the side and
    the part); below it by rejection from the same mixture mirrored, accepted with `(a - |z|) / (a + |z|)`. At `a = 0`
    (a face along the stream) that is one Rayleigh draw, where a rejection over both sides wasted half its draws. For
    `a < 0` a Rayleigh accepted with `exp(2 a x)`."""
    if a >= 0.0:
        mix = a * SQRT_PI / (a * SQRT_PI + 1.0)
        u, s = uniform(s)
        if u >= below:
            if (u - below) < mix * (1.0 - below):
                z, s = normal(s)
                return a + abs(z) * SQRT_HALF, s
            e, s = exponential(s)
            return a + np.sqrt(e), s
        while True:
            u, s = uniform(s)
            if u < mix:
                z, s = normal(s)
                t = abs(z) * SQRT_HALF
            else:
                e, s = exponential(s)
                t = np.sqrt(e)
            u, s = uniform(s)
            if t < a and u * (a + t) < a - t:
                return a - t, s
    while True:
        e, s = exponential(s)
        x = np.sqrt(e)
        e, s = exponential(s)
        if e > -2.0 * a * x:
            return x, s


@njit(cache=True, nogil=True, inline="always")
def _face(species_table, tables, start, members, s):
    """A molecule's species by mass flow, a group of faces of one normal by its flux and a face of it by area
    (`trace`'s arguments): (species, group, face, the generator state after). Two alias draws, no search."""
    j = 0
    if len(species_table) > 1:
        u, s = uniform(s)
        while j < len(species_table) - 1 and species_table[j, 1] <= u:
            j += 1
    x, s = uniform(s)
    x *= tables.shape[1]
    g = min(int(x), tables.shape[1] - 1)
    g = int(tables[j, g, 1]) if x - g >= tables[j, g, 0] else g  # a select, not a branch the draw mispredicts
    n = start[g + 1] - start[g]
    x, s = uniform(s)
    x *= n
    c = min(int(x), n - 1)
    row = start[g] + c
    row = int(members[row, 1]) if x - c >= members[row, 0] else row
    return j, g, int(members[row, 2]), s


@njit(cache=True, nogil=True, inline="always")
def _enter(j, g, k, ux, uy, uz, species_table, sides, tables, s):
    """A molecule of species j on its way to face k (of group g): a point uniform on the face, the velocity of the
    molecules crossing it (`_face`'s and `trace`'s arguments, the drift (ux, uy, uz)). Returns the point (3), the velocity (3), the face's
    outward normal (3) and the generator state after."""
    a, below = tables[j, g, 2], tables[j, g, 3]
    nx, ny, nz = sides[k, NORMAL], sides[k, NORMAL + 1], sides[k, NORMAL + 2]
    r1, s = uniform(s)
    r2, s = uniform(s)
    if r1 + r2 > 1.0:
        r1, r2 = 1.0 - r1, 1.0 - r2
    px = sides[k, VERTEX] + r1 * sides[k, EDGE1] + r2 * sides[k, EDGE2]
    py = sides[k, VERTEX + 1] + r1 * sides[k, EDGE1 + 1] + r2 * sides[k, EDGE2 + 1]
    pz = sides[k, VERTEX + 2] + r1 * sides[k, EDGE1 + 2] + r2 * sides[k, EDGE2 + 2]
    c = species_table[j, 0]
    speed, s = _inflow(a, below, s)
    tx, ty, tz, s = _tangential(c, nx, ny, nz, s)
    un = ux * nx + uy * ny + uz * nz + c * speed
    return px, py, pz, ux + tx - un * nx, uy + ty - un * ny, uz + tz - un * nz, nx, ny, nz, s


@njit(cache=True, nogil=True)
def seed(offset, drift, species_table, sides, tables, start, members, state, pos, vel, o32, d32, side, species):
    """Molecules on their way to the spacecraft (`trace`'s arguments), as `trace` draws them: into each row of the
    points `pos` and velocities `vel` (r, 3), their backward rays `o32`, `d32` (r, 3) float32, their faces `side` and
    species `species` (r,), from the generator `state` (4,) (advanced)."""
    s = load_state(state)
    for i in range(len(pos)):
        j, g, k, s = _face(species_table, tables, start, members, s)
        px, py, pz, vx, vy, vz, nx, ny, nz, s = _enter(j, g, k, drift[0], drift[1], drift[2], species_table, sides,
                                                       tables, s)
        pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], vel[i, 1], vel[i, 2] = px, py, pz, vx, vy, vz
        o32[i, 0], o32[i, 1], o32[i, 2] = px + offset * nx, py + offset * ny, pz + offset * nz
        d32[i, 0], d32[i, 1], d32[i, 2] = -vx, -vy, -vz
        side[i], species[i] = k, j
    store_state(state, s)


@njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def moments(sums, column, count, first, second):
    """The first (6,) and second (6, 6) moments (sums over molecules) of `count` molecules' sums, the columns of
    `sums` (6, k) from `column` on, into `first` and `second`. Four passes over the columns, each with at most nine
    sums that stay in registers and that the compiler may reorder into vector lanes: 9 us for 4,096 molecules, against
    40 for one pass with all 27 sums (they spill) and 16 for a pass a sum."""
    x0, x1, x2, x3, x4, x5 = sums[0], sums[1], sums[2], sums[3], sums[4], sums[5]
    f0 = f1 = f2 = f3 = f4 = f5 = 0.0
    for i in range(column, column + count):
        f0 += x0[i]
        f1 += x1[i]
        f2 += x2[i]
        f3 += x3[i]
        f4 += x4[i]
        f5 += x5[i]
    s00 = s01 = s02 = s03 = s04 = s05 = 0.0
    for i in range(column, column + count):
        s00 += x0[i] * x0[i]
        s01 += x0[i] * x1[i]
        s02 += x0[i] * x2[i]
        s03 += x0[i] * x3[i]
        s04 += x0[i] * x4[i]
        s05 += x0[i] * x5[i]
    s11 = s12 = s13 = s14 = s15 = s22 = s23 = s24 = s25 = 0.0
    for i in range(column, column + count):
        s11 += x1[i] * x1[i]
        s12 += x1[i] * x2[i]
        s13 += x1[i] * x3[i]
        s14 += x1[i] * x4[i]
        s15 += x1[i] * x5[i]
        s22 += x2[i] * x2[i]
        s23 += x2[i] * x3[i]
        s24 += x2[i] * x4[i]
        s25 += x2[i] * x5[i]
    s33 = s34 = s35 = s44 = s45 = s55 = 0.0
    for i in range(column, column + count):
        s33 += x3[i] * x3[i]
        s34 += x3[i] * x4[i]
        s35 += x3[i] * x5[i]
        s44 += x4[i] * x4[i]
        s45 += x4[i] * x5[i]
        s55 += x5[i] * x5[i]
    first[0], first[1], first[2], first[3], first[4], first[5] = f0, f1, f2, f3, f4, f5
    row = ((s00, s01, s02, s03, s04, s05), (s01, s11, s12, s13, s14, s15), (s02, s12, s22, s23, s24, s25),
           (s03, s13, s23, s33, s34, s35), (s04, s14, s24, s34, s44, s45), (s05, s15, s25, s35, s45, s55))
    for a in range(6):
        second[a, 0], second[a, 1], second[a, 2], second[a, 3], second[a, 4], second[a, 5] = row[a]


@njit(cache=True, nogil=True)
def closing(first, second, count, mass_flow, force, moment):
    """An attitude's loads from the first (6,) and second (6, 6) moments of its `count` molecules' sums (`moments`,
    added over its streams), each molecule standing for `mass_flow / count`: the force and its moment about the body
    origin (6,), and the covariance of that estimate (6, 6), the molecules' own spread times `mass_flow^2 / (count -
    1)` (NaN for one molecule: no spread to estimate); the per-element sums `force` and `moment` (n, 3) are scaled
    in place to N and N m. Compiled: a dozen numpy calls on these small arrays cost 20-40 us an attitude."""
    w = mass_flow / count
    loads = first / count * mass_flow
    covariance = np.full((6, 6), np.nan)
    if count > 1:
        scale = mass_flow * mass_flow / (count - 1.0)
        for a in range(6):
            for b in range(6):
                covariance[a, b] = (second[a, b] / count - first[a] / count * (first[b] / count)) * scale
    # As flat arrays: indexed by element and axis the loop took 15 us on the CubeSat's 3,136 elements, flat 3.
    flat_force, flat_moment = force.reshape(force.size), moment.reshape(moment.size)
    for i in range(flat_force.size):
        flat_force[i] *= w
        flat_moment[i] *= w
    return loads, covariance


@njit(cache=True, nogil=True)
def standard_errors(covariance, force, flow, center):
    """The standard errors (8,) of the force (3), the torque about `center` (3), the drag `F . u` and the lift
    `|F x u|` of an estimate of (force, moment about the body origin) of `covariance` (6, 6), `force` (3,) and flow
    direction `flow` u (3,). Each a linear function of (F, M), a row v: its variance is v C v^T (the torque
    M - r x F; the lift by linearisation, its gradient u x w with w = (F x u) / |F x u|)."""
    ux, uy, uz = flow[0], flow[1], flow[2]
    rx, ry, rz = center[0], center[1], center[2]
    fx, fy, fz = force[0], force[1], force[2]
    wx, wy, wz = fy * uz - fz * uy, fz * ux - fx * uz, fx * uy - fy * ux
    norm = np.sqrt(wx * wx + wy * wy + wz * wz)
    if norm > 0.0:
        wx, wy, wz = wx / norm, wy / norm, wz / norm
    else:
        wx = wy = wz = 0.0
    rows = np.zeros((8, 6))
    for k in range(3):
        rows[k, k] = rows[3 + k, 3 + k] = 1.0
    rows[3, 1], rows[3, 2], rows[4, 0], rows[4, 2], rows[5, 0], rows[5, 1] = rz, -ry, -rz, rx, ry, -rx
    rows[6, 0], rows[6, 1], rows[6, 2] = ux, uy, uz
    rows[7, 0], rows[7, 1], rows[7, 2] = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
    out = np.empty(8)
    for k in range(8):
        v = 0.0
        for a in range(6):
            for b in range(6):
                v += rows[k, a] * covariance[a, b] * rows[k, b]
        out[k] = np.sqrt(v) if not v < 0.0 else 0.0  # rounding below 0 is 0; NaN stays
    return out


@njit(cache=True, nogil=True, inline="always")
def _hit(scene, words, ids, first, boxes, plane, ox, oy, oz, dx, dy, dz, rays, replay, stream, segment):
    """The closest hit of a ray leaving a face (`closest_compiled.closest`), and 1 if Embree was asked: a miss (-1, 0)
    without asking where the ray misses the face's box `plane` of `boxes` (`clearance`). Noted in `rays[stream]`
    (origin, direction, 1 if asked) while it has room; with `replay`, `replay[stream, segment]` is taken for Embree's
    hit (`trace`). numba compiles `trace` apart for `rays` and `replay` None: its molecules then do neither (noting,
    even not done, made a molecule 40 % slower)."""
    clear = len(boxes) > 0 and misses(boxes, plane, ox, oy, oz, dx, dy, dz)
    if rays is not None:
        if segment < rays.shape[1]:
            rays[stream, segment, 0], rays[stream, segment, 1], rays[stream, segment, 2] = ox, oy, oz
            rays[stream, segment, 3], rays[stream, segment, 4], rays[stream, segment, 5] = dx, dy, dz
            rays[stream, segment, 6] = 0.0 if clear else 1.0
    if clear:
        return np.int64(-1), 0
    if replay is not None:
        return np.int64(replay[stream, segment]), 1
    return closest(scene, words, ids, first, ox, oy, oz, dx, dy, dz), 1


# Products and sums fused where they meet (`contract`): 2-4 ns of a molecule's 150, alternating runs; each step rounds
# once instead of twice, and the numbers stay the same run to run.
@njit(cache=True, nogil=True, fastmath={"contract"})
def trace(scene, first, hit_table, boxes, origin, offset, kernel, element_table, max_hits, count, s, drift,
          species_table, sides, tables, start, members, records, used, sums, column, rays, replay, stream, words, ids):
    """Trace `count` molecules, one after the other, from where each first meets the spacecraft until it leaves.

    A molecule is drawn (`_face`, `_enter`: a face by its inward flux, a point on it, the velocity of the molecules
    crossing it) and its backward ray cast, from the point towards where it came from: if that ray meets anything
    the line is blocked and the molecule ends with nothing, else it meets its face. At each interaction the
    velocity leaves by the kernel (`element_table` (n, 2 + J): the kernel's two parameters and `sqrt(2 R T_w / M_j)`
    per species), the momentum `v_in - v_out` and its moment about the body origin (`origin` + scene point) go to
    the molecule's sums and, with the element, to a row of `records` (element, the 6 loads; from row `used` on, room
    for `max_hits` rows a molecule), and
    the molecule goes on from the point along its new velocity: Embree's closest hit (`scene`, `first`: a
    `Visibility.hit_scene`) names the triangle, its row of `hit_table` (`Tracer.hit_table`) its unit normal, plane,
    elements and boxes; from the front it meets the front element, else the rear one. A ray that misses the box of
    `boxes` (`Tracer.clearance`) in front of the face it leaves meets nothing, and Embree is not asked for it (the
    backward ray included: then nothing blocks the line). A molecule ends on a miss, on a
    buried face (no element), when it stops (Newton's kernel at normal incidence) or after `max_hits`
    interactions; its sums go into the next column of `sums` (6, k) from `column` on (not those of a blocked one,
    which are zero; `moments` adds them up).

    `s` the generator's state (a tuple, `draws`), `drift` (3,) the stream velocity, `species_table` (J, 2) per species the
    most probable thermal speed and the cumulative chance of the species by mass flow, `sides` (S, `raytrace.SIDE_COLUMNS`)
    the faces, `tables` (J, G, 4) over their groups of one normal (`side_tables`), `start` (G + 1,) and `members`
    (S, 3) the groups' faces (`tpmc.FaceGroups`). For measurements (`scripts/bench_reflections.py`): every ray
    is noted in `rays[stream]` (streams, k, 7) float32 (origin, direction, 1 if Embree was asked) while it has room,
    and with `replay` (streams, k) (the hit ids of those rays, in order) the molecules take those hits and Embree is
    not called. `words`, `ids`: the ray-hit buffer (`closest_compiled.ray_buffer`). Returns (the row of `records`
    after the last filled, the columns of `sums` filled, the molecules' rays (segments), those Embree was asked).
    """
    # The drift as scalars and `records` never grown: an array used in the loop that numba cannot prove the same all
    # along (a reassigned one, one passed to an inlined function there) took a reference count per molecule or
    # interaction, atomic, on an array the threads share: 11 % of a molecule's time on one thread (perf).
    ux, uy, uz = drift[0], drift[1], drift[2]
    ended = segments = traced = 0
    # Each molecule's face is drawn before the molecule before it is traced: its random reads (cache misses on a
    # large mesh) then overlap that molecule's work.
    jn, gn, kn, s = _face(species_table, tables, start, members, s)
    for m in range(count):
        j, g, k = jn, gn, kn
        if m + 1 < count:
            jn, gn, kn, s = _face(species_table, tables, start, members, s)
        px, py, pz, vx, vy, vz, nx, ny, nz, s = _enter(j, g, k, ux, uy, uz, species_table, sides, tables, s)
        plane = int(sides[k, CLEAR])
        h, asked = _hit(scene, words, ids, first, boxes, plane, px + offset * nx, py + offset * ny, pz + offset * nz,
                        -vx, -vy, -vz, rays, replay, stream, segments)
        segments += 1
        traced += asked
        if h >= 0:  # blocked on its way
            continue
        e = int(sides[k, ELEMENT])
        f0 = f1 = f2 = f3 = f4 = f5 = 0.0
        hits = 0
        while True:
            ox, oy, oz, s = _scatter(kernel, vx, vy, vz, nx, ny, nz, element_table[e, 2 + j], element_table[e, 0],
                                     element_table[e, 1], s)
            fx, fy, fz = vx - ox, vy - oy, vz - oz
            rx, ry, rz = px + origin[0], py + origin[1], pz + origin[2]
            mx, my, mz = ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx
            f0 += fx
            f1 += fy
            f2 += fz
            f3 += mx
            f4 += my
            f5 += mz
            records[used, 0], records[used, 1], records[used, 2], records[used, 3] = e, fx, fy, fz
            records[used, 4], records[used, 5], records[used, 6] = mx, my, mz
            used += 1
            hits += 1
            if (ox == 0.0 and oy == 0.0 and oz == 0.0) or hits >= max_hits:
                break
            # The ray Embree traces (float32), m/s: the point moves along it, in float64.
            dx, dy, dz = np.float64(np.float32(ox)), np.float64(np.float32(oy)), np.float64(np.float32(oz))
            h, asked = _hit(scene, words, ids, first, boxes, plane, px + offset * nx, py + offset * ny, pz + offset * nz,
                            dx, dy, dz, rays, replay, stream, segments)
            segments += 1
            traced += asked
            if h < 0:
                break
            # One row a hit: on a large mesh each of the triangle's arrays cost a cache miss.
            nx, ny, nz = hit_table[h, HIT_NORMAL], hit_table[h, HIT_NORMAL + 1], hit_table[h, HIT_NORMAL + 2]
            dn = dx * nx + dy * ny + dz * nz
            # To the blocker's plane; nowhere if the float64 ray runs along it (Embree's float32 one grazed it).
            t = (hit_table[h, HIT_LEVEL] - px * nx - py * ny - pz * nz) / dn if dn != 0.0 else 0.0
            if dn < 0.0:
                e, plane = int(hit_table[h, HIT_FRONT]), int(hit_table[h, HIT_FRONT_BOX])
            else:
                e, plane = int(hit_table[h, HIT_REAR]), int(hit_table[h, HIT_REAR_BOX])
                nx, ny, nz = -nx, -ny, -nz
            px, py, pz = px + t * dx, py + t * dy, pz + t * dz
            vx, vy, vz = ox, oy, oz
            if e < 0:
                break
        c = column + ended
        sums[0, c], sums[1, c], sums[2, c], sums[3, c], sums[4, c], sums[5, c] = f0, f1, f2, f3, f4, f5
        ended += 1
    return used, ended, segments, traced


@njit(cache=True, nogil=True)
def run_round(scene, first, hit_table, boxes, origin, offset, kernel, element_table, max_hits, drift, species_table,
              sides, tables, start, members, root, key, sizes, width, counter, done, meta, firsts, seconds, records,
              sums, rows_from, rows_to, lead, spins, force, moment, total_first, total_second, totals, rays=None,
              replay=None):
    """Trace a round's streams of molecules (`trace`'s arguments up to `members`), taking them one at a time from
    `counter` ((1,) int64, zero at the round's start, shared by the threads that run the round) until none is left;
    returns the first stream not yet added (`fold_round`) for the `lead` thread, 0 for the others.

    Stream i is `sizes[i]` molecules (at most `width`) drawn with the generator `draws.keyed_state(root, key + i)`
    (`root` (4,) uint64, the attitude's): its numbers depend on the attitude and i only, not on the thread that takes
    it. Its molecules' sums go to columns `i width` on of `sums` (6, k), its records to this thread's rows
    `rows_from` to `rows_to` of `records` (k, 7), after those of its streams before; its moments to `firsts[i]` (6,),
    `seconds[i]` (6, 6); `meta[i]` (4,) int64 its first record's row, its records, segments and rays traced; then
    `done[i]` is set, after all of them (atomically, `atomics`). A thread other than the lead takes no stream its rows
    might not hold (`max_hits` records a molecule): the lead's hold the whole round, so every stream is taken. The lead
    adds them up in order (`fold_round` into `force`, `moment`, `total_first`, `total_second`, `totals`): after each
    of its streams those done so far, and once no stream is left the rest, waiting for those still running up to
    `spins` times a stream. `rays`, `replay`: `trace`'s, per stream."""
    used, added = rows_from, 0
    n = len(sizes)
    words, ids = ray_buffer()
    while lead or used + max_hits * width <= rows_to:
        i = fetch_add(counter, 0, 1)
        if i >= n:
            break
        s = keyed_state(root[0], root[1], root[2], root[3], key + i)
        column = i * width
        end, ended, segments, traced = trace(scene, first, hit_table, boxes, origin, offset, kernel, element_table,
                                             max_hits, sizes[i], s, drift, species_table, sides, tables, start, members,
                                             records, used, sums, column, rays, replay, i, words, ids)
        moments(sums, column, ended, firsts[i], seconds[i])
        meta[i, 0], meta[i, 1], meta[i, 2], meta[i, 3] = used, end - used, segments, traced
        used = end
        store(done, i, np.int64(1))
        if lead:  # the streams done so far, in order, while the others still run: the round's tail is then short
            added = fold_round(force, moment, records, meta, done, firsts, seconds, total_first, total_second, totals,
                               added, n, 0)
    if not lead:
        return 0
    return fold_round(force, moment, records, meta, done, firsts, seconds, total_first, total_second, totals, added,
                      n, spins)


@njit(cache=True, nogil=True)
def fold_round(force, moment, records, meta, done, firsts, seconds, total_first, total_second, totals, begin, n,
               spins):
    """Add streams `begin` to n of a round (`run_round`) to the attitude's sums, in order (so the sums do not depend on
    which thread ran which stream): each stream's records to the per-element `force` and `moment` (n, 3), its moments
    to `total_first` (6,), `total_second` (6, 6), its counts of records, segments and rays traced to `totals` (3,).
    A stream not yet done is waited for, spinning up to `spins` times; returns the first stream not added (n when all
    are)."""
    for i in range(begin, n):
        waited = 0
        while load(done, i) == 0:
            waited += 1
            if waited > spins:
                return i
        fold(force, moment, records[meta[i, 0]:meta[i, 0] + meta[i, 1]], firsts[i], seconds[i], total_first,
             total_second)
        for k in range(3):
            totals[k] += meta[i, 1 + k]
    return n


@njit(cache=True, nogil=True)
def fold(force, moment, records, first, second, total_first, total_second):
    """Add a stream (`trace`'s) to its attitude's sums: the loads of its `records` (k, 7: element, then the 6 loads) to
    the per-element `force` and `moment` (n, 3), in order, and its moments `first` (6,), `second` (6, 6) to
    `total_first`, `total_second`."""
    for k in range(len(records)):
        e = int(records[k, 0])
        for a in range(3):
            force[e, a] += records[k, 1 + a]
            moment[e, a] += records[k, 4 + a]
    for a in range(6):
        total_first[a] += first[a]
        for b in range(6):
            total_second[a, b] += second[a, b]


@njit(cache=True, nogil=True)
def drag_converged(first, second, count, flow, target):
    """Whether the relative standard error of the drag `F . u` of `count` molecules' moments `first` (6,), `second`
    (6, 6) (`trace`'s, added up), the flow direction `flow` u (3,), is at most `target`: that of the mean of the
    molecules' drag impulses, `(var / (count - 1)) <= (target mean)^2`."""
    mean = (first[0] * flow[0] + first[1] * flow[1] + first[2] * flow[2]) / count
    spread = 0.0
    for a in range(3):
        for b in range(3):
            spread += flow[a] * second[a, b] * flow[b]
    spread = max(spread / count - mean * mean, 0.0)
    return spread / (count - 1) <= (target * mean) ** 2
