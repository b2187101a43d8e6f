"""The per-molecule work of the test-particle Monte Carlo (`tpmc`), compiled with numba.

Imported by `tpmc` only when molecules run, so the panel method never loads numba. A batch's
molecules live in a fixed number of slots (a row each: position, velocity, what it has
exchanged so far, weight; entry cell, species, interactions), and `tpmc` alternates Embree's
closest hits of the slots' rays with one compiled pass, `advance`:

- for each ray that hit, the exposed element and its facing normal, the hit point, the
  velocity drawn from the scattering kernel, the momentum `w m (v_in - v_out)` and its moment
  added to the molecule's sums and recorded with the element (`fold` adds a batch's records
  to the per-element loads, batch after batch); the molecules that go on are compacted;
- a molecule that ends adds its sums to the batch's first and second moments and to its entry
  cell's (the standard errors and the importance of entry cells are made of them);
- the freed slots take new molecules crossing the control box inwards (`_refill`: the drifting
  Maxwellian's inward flux, importance of entry cells; `tpmc` notes).

Refilling keeps every Embree call full until the batch's last molecules, and the slots few
enough that their rows stay in the core's cache: with a whole batch of 16,384 molecules in
flight at once (2.5 MB of rows), the interactions cost 94 ns a molecule against 63-75 with
2,048-4,096 in flight. `seed` fills slots with entering molecules alone (`tpmc.ControlBox.sample`).

Random numbers come from one generator per batch (`draws`; state seeded by `tpmc` from
the seed, the flow direction and the batch), so a batch's numbers do not depend on which
thread runs it. The kernel ids are `tpmc.KERNEL_ID`, the positions in `tpmc.KERNEL_PARAMETERS` (numba's cache
tracks this file only: that order is append-only).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..progress import note_first_compile
from .draws import alias_table, exponential, load_state, normal, store_state, uniform
from .tpmc import KERNEL_ID as _ID

note_first_compile(__file__, "TPMC")

SPECULAR, SCHAAF_CHAMBRE, MAXWELL, CLL = _ID["specular"], _ID["schaaf-chambre"], _ID["maxwell"], _ID["cll"]
SENTMAN, DRIA, COOK, NEWTON = _ID["sentman"], _ID["dria"], _ID["cook"], _ID["newton"]
# Re-emission temperature of the diffuse models per unit incident kinetic energy: `2 R T_r / M` takes
# `kappa |v_in|^2` of it unaccommodated (Sentman/Moe's sqrt(2/3), Doornbos's sqrt(1/2); `gas_surface`).
KAPPA_SENTMAN, KAPPA_DRIA = 2.0 / 3.0, 0.5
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


@njit(cache=True, nogil=True)
def _diffuse(c, nx, ny, nz, s):
    """A velocity re-emitted diffusely (flux-weighted half-Maxwellian) of most probable speed `c` about normal n,
    and the generator state after."""
    g0, s = normal(s)
    g1, s = normal(s)
    g2, s = normal(s)
    g0, g1, g2 = g0 * SQRT_HALF, g1 * SQRT_HALF, g2 * SQRT_HALF
    e, s = exponential(s)
    # An isotropic Gaussian projected on the tangent plane is the 2-D tangential Maxwellian (variance 1/2 each).
    un = np.sqrt(e) - (g0 * nx + g1 * ny + g2 * nz)
    return c * (g0 + un * nx), c * (g1 + un * ny), c * (g2 + un * nz), s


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
            # An isotropic Gaussian projected on the tangent plane: the 2-D tangential Maxwellian (variance 1/2 each).
            gx, s = normal(s)
            gy, s = normal(s)
            gz, s = normal(s)
            gx, gy, gz = beta * SQRT_HALF * gx, beta * SQRT_HALF * gy, beta * SQRT_HALF * gz
            gn = gx * nx + gy * ny + gz * nz
            tx, ty, tz = gx - gn * nx, gy - gn * ny, gz - gn * nz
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
def entry_tables(importance, cells):
    """The entry cells' alias table, (6, cells^2, 3) per face and cell: the chance to keep the cell, the cell drawn
    otherwise, and the weight of a molecule entering it, side by side so that a draw reads one cache line (it had
    three arrays, and a table of the cells' corners, that the ray tracing between refills pushed out of the cache).
    `importance` (6, cells^2) the cell probabilities (each face's summing to 1), or an empty (0, 0) array for
    uniform entry points (then the table is empty)."""
    per_face = cells * cells
    faces = 6 if importance.shape[0] else 0
    table = np.empty((faces, per_face, 3))
    prob, alias = np.empty(per_face), np.empty(per_face, np.int64)
    for face in range(faces):
        alias_table(importance[face], prob, alias)
        for k in range(per_face):
            table[face, k, 0], table[face, k, 1] = prob[k], alias[k]
            table[face, k, 2] = 1.0 / (per_face * importance[face, k])
    return table


# Columns of a molecule slot's float64 row: position (scene coordinates), velocity, the weighted (dv, r x dv)
# it has exchanged so far, its weight; and of its integer row: entry cell, species, interactions so far.
POS, VEL, LOAD, WEIGHT, FLOATS = 0, 3, 6, 12, 13
CELL, SPECIES, HITS, INTS = 0, 1, 2, 3


@njit(cache=True, nogil=True, inline="always")
def _place(i, px, py, pz, vx, vy, vz, slot, o32, d32):
    """Put a molecule at (px, py, pz) moving at (vx, vy, vz) in slot i, and its ray in Embree's float32 arrays: the
    velocity is the ray's direction (Embree needs no unit vector, nor the plane distance of `advance`; a square root
    and a division a ray, 7 % of the seeding)."""
    slot[i, POS], slot[i, POS + 1], slot[i, POS + 2] = px, py, pz
    slot[i, VEL], slot[i, VEL + 1], slot[i, VEL + 2] = vx, vy, vz
    o32[i, 0], o32[i, 1], o32[i, 2] = px, py, pz
    d32[i, 0], d32[i, 1], d32[i, 2] = vx, vy, vz


@njit(cache=True, nogil=True, inline="always")
def _velocity(ux, uy, uz, c, p0, p1, p2, a0, a1, a2, s):
    """A velocity crossing the box inwards, drawn from `f(v) sum_k |v_k| A_k` by rejection (`tpmc` notes): drift
    (ux, uy, uz), most probable thermal speed `c`, the proposal's cumulative weights `p0`, `p1`, `p2` (of its first
    three parts), face areas `a0`, `a1`, `a2` per axis. Returns the velocity, the entry axis and the generator state.
    Inlined in `_refill`'s loop (a call cost 10 ns of its 45)."""
    base = a0 * abs(ux) + a1 * abs(uy) + a2 * abs(uz)
    scale = c * SQRT_HALF
    while True:
        c0, s = normal(s)
        c1, s = normal(s)
        c2, s = normal(s)
        c0, c1, c2 = c0 * scale, c1 * scale, c2 * scale
        u, s = uniform(s)
        if u >= p0:  # the |c_k|-weighted k component
            e, s = exponential(s)
            size = c * np.sqrt(e)
            if u < p1:
                c0 = size if c0 >= 0.0 else -size
            elif u < p2:
                c1 = size if c1 >= 0.0 else -size
            else:
                c2 = size if c2 >= 0.0 else -size
        v0, v1, v2 = c0 + ux, c1 + uy, c2 + uz
        f0, f1, f2 = a0 * abs(v0), a1 * abs(v1), a2 * abs(v2)
        bound = base + a0 * abs(c0) + a1 * abs(c1) + a2 * abs(c2)
        # Accepted, u is uniform on [0, f0 + f1 + f2): it picks the entry axis too.
        u, s = uniform(s)
        u *= bound
        if u < f0 + f1 + f2:
            return v0, v1, v2, 0 if u < f0 else (1 if u < f0 + f1 else 2), s


@njit(cache=True, nogil=True)
def _refill(start, stop, slot, tags, o32, d32, box, species_table, cells, table, s):
    """Put in slots start to stop molecules crossing the control box inwards (`tpmc.ControlBox.sample`), nothing
    exchanged yet, their rays in `o32`, `d32`; return the generator state after. One call a refill, the molecules'
    work in its loop: an array passed to a call per molecule costs numba an atomic reference count each.

    `box` (3, 3) the box's low and high corners and its face areas per axis; `species_table` (J, 8) per species
    the drift (3), the most probable thermal speed, the cumulative chance of the species by mass flow and the
    cumulative weights of the rejection proposal's first three parts; `cells` per face side (a power of 2: a cell's
    row and column by shift and mask, where an integer division costs about as much as a velocity) and the table
    of `entry_tables`.
    """
    per_face, width, shift = cells * cells, 1.0 / cells, 0
    while (1 << shift) < cells:
        shift += 1
    for i in range(start, stop):
        j = 0
        if len(species_table) > 1:
            u, s = uniform(s)
            while j < len(species_table) - 1 and species_table[j, 4] <= u:
                j += 1
        v0, v1, v2, axis, s = _velocity(species_table[j, 0], species_table[j, 1], species_table[j, 2], species_table[j, 3],
                                        species_table[j, 5], species_table[j, 6], species_table[j, 7], box[2, 0], box[2, 1],
                                        box[2, 2], s)
        va = v0 if axis == 0 else (v1 if axis == 1 else v2)
        side = 1 if va < 0.0 else 0  # moving down the axis: in through the hi face
        face = 2 * axis + side
        first, second = (1, 2) if axis == 0 else ((0, 2) if axis == 1 else (0, 1))
        x1, s = uniform(s)
        x2, s = uniform(s)
        if table.shape[0]:
            x, s = uniform(s)
            x *= per_face
            k = min(int(x), per_face - 1)
            other = int(table[face, k, 1])
            k = other if x - k >= table[face, k, 0] else k  # a select, not a branch the draw mispredicts
            weight = table[face, k, 2]
            x1, x2 = ((k >> shift) + x1) * width, ((k & (cells - 1)) + x2) * width
        else:
            weight = 1.0
            k = min(int(x1 * cells), cells - 1) * cells + min(int(x2 * cells), cells - 1)
        q1 = box[0, first] + x1 * (box[1, first] - box[0, first])
        q2 = box[0, second] + x2 * (box[1, second] - box[0, second])
        qa = box[side, axis]
        px = qa if axis == 0 else q1
        py = qa if axis == 1 else (q1 if axis == 0 else q2)
        pz = qa if axis == 2 else q2
        _place(i, px, py, pz, v0, v1, v2, slot, o32, d32)
        for a in range(LOAD, WEIGHT):
            slot[i, a] = 0.0
        slot[i, WEIGHT] = weight
        tags[i, CELL], tags[i, SPECIES], tags[i, HITS] = face * per_face + k, j, 0
    return s


@njit(cache=True, nogil=True)
def seed(box, species_table, cells, table, state, slot, tags, o32, d32):
    """Fill every row of the slots `slot` (r, FLOATS), `tags` (r, INTS) and the rays `o32`, `d32` (r, 3) with a
    molecule entering the box (`_refill`'s arguments), from the generator `state` (4,) (advanced)."""
    store_state(state, _refill(0, len(slot), slot, tags, o32, d32, box, species_table, cells, table,
                          load_state(state)))


@njit(cache=True, nogil=True, inline="always")
def _finish(slot, tags, i, first, second, per_cell):
    """Add the molecule of slot i to the moments and to its entry cell's sums (`advance`)."""
    c = tags[i, CELL]
    per_cell[1, c] += 1.0
    x0, x1, x2 = slot[i, LOAD], slot[i, LOAD + 1], slot[i, LOAD + 2]
    if x0 == 0.0 and x1 == 0.0 and x2 == 0.0:  # a miss (most molecules): nothing to add
        return
    for a in range(6):
        first[a] += slot[i, LOAD + a]
        for b in range(a, 6):
            second[a, b] += slot[i, LOAD + a] * slot[i, LOAD + b]
    w = slot[i, WEIGHT]
    per_cell[0, c] += (x0 * x0 + x1 * x1 + x2 * x2) / (w * w)


@njit(cache=True, nogil=True)
def advance(rays, hit, hit_table, slot, tags, o32, d32, origin, offset, kernel, element_table, max_hits, state, pending,
            box, species_table, cells, table, records, used, first, second, per_cell):
    """One interaction of each of the first `rays` molecules of the slots, then new molecules in the freed slots.

    `hit` is Embree's answer for the rays `o32`, `d32` of the first `rays` slots (-1 a miss), the row of
    `hit_table` that holds the hit triangle's unit normal, plane and elements (`raytrace.Tracer.hit_table`). A hit
    from a triangle's front goes to its front element, else to its rear one (`Tracer`): the velocity leaves by the
    kernel (`element_table` (n, 2 + J): the kernel's two parameters and `sqrt(2 R T_w / M_j)` per species), and
    the momentum `w (v_in - v_out)` and its moment about the body origin (`origin` + scene point) go to the
    molecule's sums and, with the element, to the rows of `records` (k, 7) from `used` on (element, the 6 loads;
    at most `rays` rows: the caller keeps that room). A molecule ends on a miss, on a buried face (no element),
    when it stops (Newton's kernel at normal incidence) or after `max_hits` interactions: its sums go into `first`
    (6,) and the upper triangle of `second` (6, 6), and, per entry cell, the unweighted `|dv|^2` and the entry into
    `per_cell` (2, cells). The molecules that go on are compacted to the front and up to `pending` new ones
    (`_refill`'s arguments) fill the slots after them. Returns (rays to trace, interactions, molecules seeded).
    """
    kept = hits = 0
    s = load_state(state)
    for i in range(rays):
        h = hit[i]
        going = False
        if h >= 0:
            vx, vy, vz = slot[i, VEL], slot[i, VEL + 1], slot[i, VEL + 2]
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
            if e >= 0:
                px, py, pz = px + t * dx, py + t * dy, pz + t * dz
                ox, oy, oz, s = _scatter(kernel, vx, vy, vz, nx, ny, nz, element_table[e, 2 + tags[i, SPECIES]],
                                         element_table[e, 0], element_table[e, 1], s)
                w = slot[i, WEIGHT]
                fx, fy, fz = (vx - ox) * w, (vy - oy) * w, (vz - oz) * w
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
            _finish(slot, tags, i, first, second, per_cell)
    seeded = min(len(slot) - kept, pending)
    s = _refill(kept, kept + seeded, slot, tags, o32, d32, box, species_table, cells, table, s)
    store_state(state, s)
    return kept + seeded, hits, seeded


@njit(cache=True, nogil=True)
def fold(per_element, records):
    """Add the loads of `records` (k, 7: element, then the 6 loads; `advance`) to `per_element` (n, 6), in order."""
    for k in range(len(records)):
        e = int(records[k, 0])
        for a in range(6):
            per_element[e, a] += records[k, 1 + a]
