"""The per-molecule work of the test-particle Monte Carlo (`tpmc`), compiled with numba.

Imported by `tpmc` only when molecules run, so the panel method never loads numba. A batch's
molecules live in a fixed number of slots (a row each: position, velocity, what it has
exchanged so far; the side it first meets, species, interactions), and `tpmc` alternates
Embree's closest hits of the slots' rays with one compiled pass, `advance`:

- a new molecule is drawn where it first meets the spacecraft (`_refill`: a side by its
  inward flux, a point on it, the velocity of the molecules crossing it; `tpmc` notes) and
  its first ray is the backward one: if it meets anything the line is blocked and the
  molecule ends with nothing, else the molecule meets its side;
- at each interaction (that side, or the element a later ray hits, with its facing normal
  and the hit point) the velocity is drawn from the scattering kernel, and the momentum
  `m (v_in - v_out)` and its moment are added to the molecule's sums and recorded with the
  element (`fold` adds a batch's records to the per-element loads, batch after batch); the
  molecules that go on are compacted;
- a molecule that ends leaves its sums in a row of the batch's (the standard errors are
  made of their moments), and its slot takes a new molecule.

Refilling keeps every Embree call full until the batch's last molecules, and the slots few
enough that their rows stay in the core's cache: with a whole batch of 16,384 molecules in
flight at once (2.5 MB of rows), the interactions cost 94 ns a molecule against 63-75 with
2,048-4,096 in flight. `seed` fills slots with new molecules alone (`tpmc.Inflow.sample`).

Random numbers come from one generator per batch (`draws`; `tpmc` seeds an attitude's from
the seed and the flow direction, and jumps it on per batch), so a batch's numbers do not
depend on which thread runs it. The kernel ids are `tpmc.KERNEL_ID`, the positions in `tpmc.KERNEL_PARAMETERS` (numba's cache
tracks this file only: that order is append-only, and after a change of the constants taken from `gas_surface`, touch
this file).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..progress import note_first_compile
from .draws import alias_table, exponential, load_state, normal, store_state, uniform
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
    """The thermal velocity along a face of unit normal n of a Maxwellian of most probable speed `c` (an isotropic
    Gaussian of variance c^2/2 per component, projected on the face: the 2-D Maxwellian), and the generator state."""
    gx, s = normal(s)
    gy, s = normal(s)
    gz, s = normal(s)
    gx, gy, gz = c * SQRT_HALF * gx, c * SQRT_HALF * gy, c * SQRT_HALF * gz
    gn = gx * nx + gy * ny + gz * nz
    return gx - gn * nx, gy - gn * ny, gz - gn * nz, s


@njit(cache=True, nogil=True)
def _diffuse(c, nx, ny, nz, s):
    """A velocity re-emitted diffusely (flux-weighted half-Maxwellian) of most probable speed `c` about normal n,
    and the generator state after: the 2-D Maxwellian along the face, the normal speed `c sqrt(-ln U)`."""
    tx, ty, tz, s = _tangential(c, nx, ny, nz, s)
    e, s = exponential(s)
    un = c * np.sqrt(e)
    return tx + un * nx, ty + un * ny, tz + un * nz, s


# Inlined in `advance`: a call cost about 15 ns of an interaction's 60-140 (the whole batch 9-11 % faster, measured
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


# Columns of a face's row (`raytrace.Tracer.sides`): outward unit normal, a vertex, the two edges from it, the element.
NORMAL, VERTEX, EDGE1, EDGE2, ELEMENT, SIDE_COLUMNS = 0, 3, 6, 9, 12, 13


@njit(cache=True, nogil=True)
def side_tables(normals, areas, drift, cm, out):
    """Per species j and face k of unit outward normal `normals[k]` ((K, 3) or wider, the normal first) and area
    `areas[k]` (K,): the drift towards the face in thermal speeds `a = -U . n / c_j` (`drift` U (3,), `cm` c_j (J,))
    and the face's inward volume flow `A c_j Gamma(a)`, `Gamma(a) = exp(-a^2)/(2 sqrt(pi)) + a (1 + erf a)/2`
    (Schaaf & Chambre's plate flux per unit density: `gas_surface._plate_flux`, here compiled, where numpy's calls
    would cost 0.3 ms an attitude). Fills `out` (J, K, 3) with the faces' alias table (the chance
    to keep the face, the face drawn otherwise) and `a`, side by side so that a draw reads one cache line; returns
    each species' volume flow onto all faces (J,), m^3/s. `tpmc` passes the groups of faces of one normal
    (`tpmc.FaceGroups`): their flux per area is one."""
    count = len(areas)
    flux, a = np.empty(count), np.empty(count)
    prob, alias = np.empty(count), np.empty(count, np.int64)
    total = np.zeros(len(cm))
    for j in range(len(cm)):
        for k in range(count):
            x = -(drift[0] * normals[k, 0] + drift[1] * normals[k, 1] + drift[2] * normals[k, 2]) / cm[j]
            a[k] = x
            flux[k] = areas[k] * cm[j] * (np.exp(-x * x) / (2.0 * SQRT_PI) + 0.5 * x * math.erfc(-x))  # erfc(-x) = 1 + erf x
            total[j] += flux[k]
        if total[j] > 0.0:  # else no flow (every face's underflows): `tpmc` draws nothing from the table
            alias_table(flux, prob, alias)
        for k in range(count):
            out[j, k, 0], out[j, k, 1], out[j, k, 2] = prob[k], alias[k], a[k]
    return total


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


# Columns of a molecule slot's float64 row: position (scene coordinates), velocity, the unit normal and the element of
# the side it first meets (kept from the seeding: read from the side's row again after Embree's call, a cache miss on a
# large mesh, 8 % of a batch on the 86k-element box-wing), the (dv, r x dv) it has exchanged so far; and of its
# integer row: that side, species, interactions so far (0: still entering).
POS, VEL, FACE, LOAD, FLOATS = 0, 3, 6, 10, 16
SIDE, SPECIES, HITS, INTS = 0, 1, 2, 3


@njit(cache=True, nogil=True, inline="always")
def _place(i, px, py, pz, vx, vy, vz, slot, o32, d32):
    """Put a molecule at (px, py, pz) moving at (vx, vy, vz) in slot i, and its ray in Embree's float32 arrays: the
    velocity is the ray's direction (Embree needs no unit vector, nor the plane distance of `advance`; a square root
    and a division a ray)."""
    slot[i, POS], slot[i, POS + 1], slot[i, POS + 2] = px, py, pz
    slot[i, VEL], slot[i, VEL + 1], slot[i, VEL + 2] = vx, vy, vz
    o32[i, 0], o32[i, 1], o32[i, 2] = px, py, pz
    d32[i, 0], d32[i, 1], d32[i, 2] = vx, vy, vz


@njit(cache=True, nogil=True, inline="always")
def _inflow(a, s):
    """The speed `x > 0` towards a face, in units of the thermal speed, of the molecules that cross it: density
    `x exp(-(x - a)^2)` (`a` the drift towards the face in those units), and the generator state after. For `a >= 0`
    by rejection from `(a + |z|) exp(-z^2)` (`z = x - a`: a normal with chance `a sqrt(pi) / (a sqrt(pi) + 1)`, else a
    Rayleigh of either sign), accepted with `x / (a + |z|)`; for `a < 0` a Rayleigh accepted with `exp(2 a x)`."""
    if a >= 0.0:
        mix = a * SQRT_PI / (a * SQRT_PI + 1.0)
        while True:
            u, s = uniform(s)
            if u < mix:
                z, s = normal(s)
                z *= SQRT_HALF
            else:
                e, s = exponential(s)
                z = np.sqrt(e) if u < 0.5 * (1.0 + mix) else -np.sqrt(e)
            x = a + z
            u, s = uniform(s)
            if x > 0.0 and u * (a + abs(z)) < x:
                return x, s
    while True:
        e, s = exponential(s)
        x = np.sqrt(e)
        e, s = exponential(s)
        if e > -2.0 * a * x:
            return x, s


@njit(cache=True, nogil=True, inline="always")
def _face(species_table, tables, start, members, s):
    """A molecule's species by mass flow, a group of faces of one normal by its flux and a face of it by area
    (`_refill`'s arguments): (species, group, face, the generator state after). Two alias draws, no search."""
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


@njit(cache=True, nogil=True)
def _refill(begin, stop, slot, tags, o32, d32, offset, drift, species_table, sides, tables, start, members, s):
    """Put in slots begin to stop molecules on their way to the side of the spacecraft they first meet (`tpmc` notes):
    a side drawn by its inward flux (its group's, then by area), a point uniform on it, the velocity of the molecules
    crossing it; the ray cast is the backward one, from the point towards where the molecule came from. Returns the
    generator state after. One
    call a refill, the molecules' work in its loop: an array passed to a call per molecule costs numba an atomic
    reference count each. Each molecule's face is drawn while the one before is placed: on the 86k-element
    box-wing the faces' rows (11 MB) miss the caches, and the seeding then took 15 % less time (2 % on the CubeSat).

    `drift` (3,) the stream velocity, `species_table` (J, 2) per species the most probable thermal speed and the
    cumulative chance of the species by mass flow, `sides` (S, SIDE_COLUMNS), `tables` (J, G, 3) over the groups of
    faces of one normal (`side_tables`), `start` (G + 1,) and `members` (S, 3) their faces (`tpmc.FaceGroups`).
    """
    if begin >= stop:
        return s
    jn, gn, kn, s = _face(species_table, tables, start, members, s)
    for i in range(begin, stop):
        j, g, k = jn, gn, kn
        a = tables[j, g, 2]
        nx, ny, nz = sides[k, NORMAL], sides[k, NORMAL + 1], sides[k, NORMAL + 2]
        if i + 1 < stop:  # the next molecule's face now: its random reads (cache misses) overlap this one's work
            jn, gn, kn, s = _face(species_table, tables, start, members, s)
        r1, s = uniform(s)
        r2, s = uniform(s)
        if r1 + r2 > 1.0:
            r1, r2 = 1.0 - r1, 1.0 - r2
        px = sides[k, VERTEX] + r1 * sides[k, EDGE1] + r2 * sides[k, EDGE2]
        py = sides[k, VERTEX + 1] + r1 * sides[k, EDGE1 + 1] + r2 * sides[k, EDGE2 + 1]
        pz = sides[k, VERTEX + 2] + r1 * sides[k, EDGE1 + 2] + r2 * sides[k, EDGE2 + 2]
        c = species_table[j, 0]
        speed, s = _inflow(a, s)
        tx, ty, tz, s = _tangential(c, nx, ny, nz, s)
        un = drift[0] * nx + drift[1] * ny + drift[2] * nz
        vx = drift[0] + tx - (un + c * speed) * nx
        vy = drift[1] + ty - (un + c * speed) * ny
        vz = drift[2] + tz - (un + c * speed) * nz
        slot[i, POS], slot[i, POS + 1], slot[i, POS + 2] = px, py, pz
        slot[i, VEL], slot[i, VEL + 1], slot[i, VEL + 2] = vx, vy, vz
        slot[i, FACE], slot[i, FACE + 1], slot[i, FACE + 2], slot[i, FACE + 3] = nx, ny, nz, sides[k, ELEMENT]
        o32[i, 0], o32[i, 1], o32[i, 2] = px + offset * nx, py + offset * ny, pz + offset * nz
        d32[i, 0], d32[i, 1], d32[i, 2] = -vx, -vy, -vz
        for b in range(LOAD, FLOATS):
            slot[i, b] = 0.0
        tags[i, SIDE], tags[i, SPECIES], tags[i, HITS] = k, j, 0
    return s


@njit(cache=True, nogil=True)
def seed(offset, drift, species_table, sides, tables, start, members, state, slot, tags, o32, d32):
    """Fill every row of the slots `slot` (r, FLOATS), `tags` (r, INTS) and the backward rays `o32`, `d32` (r, 3) with
    a molecule on its way to the spacecraft (`_refill`'s arguments), from the generator `state` (4,) (advanced)."""
    store_state(state, _refill(0, len(slot), slot, tags, o32, d32, offset, drift, species_table, sides, tables, start,
                               members, load_state(state)))


@njit(cache=True, nogil=True, inline="always")
def _finish(slot, tags, i, sums, ended):
    """Copy the sums of the molecule of slot i to row `ended` of `sums` (`advance`); returns the rows filled."""
    if tags[i, HITS] == 0:  # blocked on its way: it exchanged nothing
        return ended
    for a in range(6):
        sums[ended, a] = slot[i, LOAD + a]
    return ended + 1


@njit(cache=True, nogil=True)
def moments(sums):
    """The first (6,) and second (6, 6) moments (sums over rows) of the molecules' sums (r, 6). One pass with the 27
    sums as scalars: 20 ns a molecule, against 25-30 for loops over arrays or BLAS's product, and about 50 added
    to arrays in `advance` as each molecule ended."""
    f0 = f1 = f2 = f3 = f4 = f5 = 0.0
    s00 = s01 = s02 = s03 = s04 = s05 = s11 = s12 = s13 = s14 = s15 = 0.0
    s22 = s23 = s24 = s25 = s33 = s34 = s35 = s44 = s45 = s55 = 0.0
    for i in range(len(sums)):
        x0, x1, x2, x3, x4, x5 = sums[i, 0], sums[i, 1], sums[i, 2], sums[i, 3], sums[i, 4], sums[i, 5]
        f0 += x0
        f1 += x1
        f2 += x2
        f3 += x3
        f4 += x4
        f5 += x5
        s00 += x0 * x0
        s01 += x0 * x1
        s02 += x0 * x2
        s03 += x0 * x3
        s04 += x0 * x4
        s05 += x0 * x5
        s11 += x1 * x1
        s12 += x1 * x2
        s13 += x1 * x3
        s14 += x1 * x4
        s15 += x1 * x5
        s22 += x2 * x2
        s23 += x2 * x3
        s24 += x2 * x4
        s25 += x2 * x5
        s33 += x3 * x3
        s34 += x3 * x4
        s35 += x3 * x5
        s44 += x4 * x4
        s45 += x4 * x5
        s55 += x5 * x5
    first = np.array([f0, f1, f2, f3, f4, f5])
    second = np.array([[s00, s01, s02, s03, s04, s05], [s01, s11, s12, s13, s14, s15], [s02, s12, s22, s23, s24, s25],
                       [s03, s13, s23, s33, s34, s35], [s04, s14, s24, s34, s44, s45], [s05, s15, s25, s35, s45, s55]])
    return first, second


@njit(cache=True, nogil=True)
def advance(rays, hit, hit_table, slot, tags, o32, d32, origin, offset, kernel, element_table, max_hits, state, pending,
            drift, species_table, sides, tables, start, members, records, used, sums, ended):
    """One interaction of each of the first `rays` molecules of the slots, then new molecules in the freed slots.

    `hit` is Embree's answer for the rays `o32`, `d32` of the first `rays` slots (-1 a miss), the row of
    `hit_table` that holds the hit triangle's unit normal, plane and elements (`raytrace.Tracer.hit_table`).
    A molecule still entering (no interaction yet) traced its backward ray: if that ray met anything the line is
    blocked and the molecule ends with nothing; else it meets its side where it was drawn. A molecule in flight
    that hits a triangle from its front goes to its front element, else to its rear one (`Tracer`). At an
    interaction the velocity leaves by the kernel (`element_table` (n, 2 + J): the kernel's two parameters and
    `sqrt(2 R T_w / M_j)` per species), and the momentum `v_in - v_out` and its moment about the body origin
    (`origin` + scene point) go to the molecule's sums and, with the element, to the rows of `records` (k, 7) from
    `used` on (element, the 6 loads; at most `rays` rows: the caller keeps that room). A molecule ends on a miss, on
    a buried face (no element), when it stops (Newton's kernel at normal incidence) or after `max_hits`
    interactions: its sums go into the rows of `sums` (k, 6) from `ended` on (not those of a blocked one, which are
    zero; `moments` adds them up). The molecules that go on are compacted to the front and up to `pending` new ones
    (`_refill`'s arguments) fill the slots after them. Returns (rays to trace, interactions, molecules seeded, rows of
    `sums` filled).
    """
    kept = hits = 0
    s = load_state(state)
    for i in range(rays):
        h = hit[i]
        going = False
        meets = False
        vx, vy, vz = slot[i, VEL], slot[i, VEL + 1], slot[i, VEL + 2]
        if tags[i, HITS] == 0:
            if h < 0:  # the line is free: the molecule meets its side at the point drawn
                nx, ny, nz = slot[i, FACE], slot[i, FACE + 1], slot[i, FACE + 2]
                e = int(slot[i, FACE + 3])
                px, py, pz = slot[i, POS], slot[i, POS + 1], slot[i, POS + 2]
                meets = True
        elif h >= 0:
            dx, dy, dz = np.float64(d32[i, 0]), np.float64(d32[i, 1]), np.float64(d32[i, 2])  # the ray Embree traced, m/s
            # One row a hit: on a large mesh each of the triangle's arrays cost a cache miss.
            nx, ny, nz = hit_table[h, 0], hit_table[h, 1], hit_table[h, 2]
            dn = dx * nx + dy * ny + dz * nz
            px, py, pz = slot[i, POS], slot[i, POS + 1], slot[i, POS + 2]
            # To the blocker's plane; nowhere if the float64 ray runs along it (Embree's float32 one grazed it).
            t = (hit_table[h, 3] - px * nx - py * ny - pz * nz) / dn if dn != 0.0 else 0.0
            if dn < 0.0:
                e = int(hit_table[h, 4])
            else:
                e = int(hit_table[h, 5])
                nx, ny, nz = -nx, -ny, -nz
            px, py, pz = px + t * dx, py + t * dy, pz + t * dz
            meets = e >= 0
        if meets:
            ox, oy, oz, s = _scatter(kernel, vx, vy, vz, nx, ny, nz, element_table[e, 2 + tags[i, SPECIES]],
                                     element_table[e, 0], element_table[e, 1], s)
            fx, fy, fz = vx - ox, vy - oy, vz - oz
            rx, ry, rz = px + origin[0], py + origin[1], pz + origin[2]
            mx, my, mz = ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx
            slot[i, LOAD] += fx
            slot[i, LOAD + 1] += fy
            slot[i, LOAD + 2] += fz
            slot[i, LOAD + 3] += mx
            slot[i, LOAD + 4] += my
            slot[i, LOAD + 5] += mz
            row = used + hits
            records[row, 0], records[row, 1], records[row, 2], records[row, 3] = e, fx, fy, fz
            records[row, 4], records[row, 5], records[row, 6] = mx, my, mz
            hits += 1
            tags[i, HITS] += 1
            if (ox != 0.0 or oy != 0.0 or oz != 0.0) and tags[i, HITS] < max_hits:
                going = True
                if kept != i:  # element by element: a row view costs numba an atomic reference count
                    for a in range(LOAD, FLOATS):
                        slot[kept, a] = slot[i, a]
                    for a in range(INTS):
                        tags[kept, a] = tags[i, a]
                _place(kept, px + offset * nx, py + offset * ny, pz + offset * nz, ox, oy, oz, slot, o32, d32)
                kept += 1
        if not going:
            ended = _finish(slot, tags, i, sums, ended)
    seeded = min(len(slot) - kept, pending)
    s = _refill(kept, kept + seeded, slot, tags, o32, d32, offset, drift, species_table, sides, tables, start, members, s)
    store_state(state, s)
    return kept + seeded, hits, seeded, ended


@njit(cache=True, nogil=True)
def fold(force, moment, records):
    """Add the loads of `records` (k, 7: element, then the 6 loads; `advance`) to the per-element `force` and `moment`
    (n, 3), in order."""
    for k in range(len(records)):
        e = int(records[k, 0])
        for a in range(3):
            force[e, a] += records[k, 1 + a]
            moment[e, a] += records[k, 4 + a]
