"""Test-particle Monte Carlo (TPMC) free-molecular aerodynamics, with molecules that re-hit the spacecraft.

The panel method (`aero.surface_loads`) gives each element the flux of the undisturbed
free stream and lets every re-emitted molecule leave (seed 3.6.4). Here test molecules are
followed through the Embree scene until they leave:

- **Seeding** through a control box, the spacecraft's bounding box: a molecule of velocity
  `v` from the drifting Maxwellian `f` (drift `U = V u`, most probable thermal speed
  `c_m = sqrt(2 R T_i / M)`) crosses the box inwards at the rate `n f(v) sum_k |v_k| A_k`
  (`A_k` the area of the box faces normal to axis k; every line meets a box at most once
  inwards). Velocities are drawn from `f(v) sum_k |v_k| A_k` exactly, at any speed ratio,
  by rejection from the proposal `(|U| + |c|) f` (a mixture of `f` and the speed-weighted
  isotropic Maxwellian, `c = v - U`), accepted with probability
  `sum_k |v_k| A_k / ((|U| + |c|) sqrt(sum_k A_k^2))` (<= 1 by Cauchy-Schwarz). The entry
  face is axis k with probability `|v_k| A_k / sum`, the point uniform on it. Seeding only an
  upstream plane would miss the thermal flux on lee and side faces (Parham & Barba 2014).
- **Mass flow** through the box: `mdot = rho sum_k A_k E|v_k|`,
  `E|v_k| = c_m [exp(-s_k^2)/sqrt(pi) + s_k erf(s_k)]`, `s_k = U_k / c_m`.
- **Tracing**: each molecule goes to its closest hit, deposits `m (v_in - v_out)` on the
  element hit, leaves with a velocity from the scattering kernel and is traced again until
  it misses. `N` molecules each stand for `mdot / N` of mass flow: the force is
  `mdot * mean(sum over hits of (v_in - v_out))`, the moment likewise with the hit points.
- **Kernels**, in units of `beta_w = sqrt(2 R T_w / M)` at the element's wall temperature:
  - "maxwell": a fraction `sigma_t` (the material's) re-emitted diffusely at `T_w`
    (normal speed `sqrt(-ln U1)`, tangential components normal with variance 1/2), the rest
    specularly. Its mean momentum transfer is Schaaf and Chambre's (3.164)-(3.165) with
    `sigma_n = sigma_t`;
  - "cll": Cercignani-Lampis-Lord, sampled as Lord (1991) with the normal energy
    accommodation `alpha_n` (the material's `alpha_n`, as in the CLL gas-surface model) and `alpha_t = sigma_t (2 - sigma_t)`:
    `r = sqrt(-alpha_n ln U1)`, `w = u_n sqrt(1 - alpha_n)`, `u_n' = sqrt(r^2 + w^2 + 2 r w cos(2 pi U2))`;
    along the incident tangent `sqrt(1 - alpha_t) u_t + r_t cos(2 pi U4)`, across it
    `r_t sin(2 pi U4)`, `r_t = sqrt(-alpha_t ln U3)`;
  - "specular": `v_out = v_in - 2 (v_in . n) n`.
- **Importance of entry points**: each box face is cut into `CELLS x CELLS` cells; a pilot run
  of `PILOT` molecules (traced, then left out of the estimate) measures the momentum the
  molecules entering each cell exchange, and the entry cell is then drawn with probability
  `q ~ sqrt(E[|dv|^2 | cell])` (floored), the molecule weighing `(1/CELLS^2) / q`. Weighted
  sums stay unbiased; far fewer molecules are spent on lines that miss the spacecraft (on
  the CubeSat with deployed panels, 83 % of uniformly seeded molecules miss).
- **Standard errors** from the per-molecule variance (molecules are independent): the
  covariance of the mean of `(dv, r x dv)` per molecule times `mdot^2`, so any linear
  function (a torque about the centre of mass, the drag) gets its own standard error, and the
  lift `|F x u|` one by linearisation.

Molecules run in batches of `BATCH`, each with its own generator seeded by
`(seed, flow direction, batch)` (`raytrace.direction_seed`), on a pool of threads (numpy
and Embree release the GIL): the numbers depend only on the seed, the flow direction and the
molecule count, not on the threads nor on which other attitudes share the call, so a table
point equals `disturb run` at that attitude. With a standard-error target the batches run in
rounds of `ROUND` and stop after the first round that reaches it.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cache

import numpy as np

from ..loads import ElementLoads
from ..materials import MaterialArrays
from ..progress import bar
from ..raytrace import TraceSettings, Tracer, direction_seed, tangent_frames
from ..vectors import unit
from ..constants import UNIVERSAL_GAS_CONSTANT
from .aero import FreeStream
from .gas_surface import SQRT_PI

KERNELS = ("maxwell", "cll", "specular")
# Molecules per batch: one Embree call each (below visibility.CHUNK), temporaries that stay in cache.
BATCH = 16_384
# Batches per round when aiming at a standard error: the stopping point does not depend on the threads.
ROUND = 4
# A molecule still on the spacecraft after this many interactions (a closed cavity) is dropped, with its load so far.
MAX_INTERACTIONS = 200
# Cells per side of each control-box face for the importance of entry points, and the molecules of the pilot
# run that sets it (traced, then left out of the estimate).
CELLS = 16
PILOT = 16_384


@dataclass
class TpmcLoads:
    """Loads of one attitude.

    Attributes
    ----------
    force, moment : (3,)
        Force (N) and its moment about the body origin (N m), body frame.
    covariance : (6, 6)
        Covariance of the estimate of (force, moment).
    elements : ElementLoads
        Per-element force and moment about the body origin, (n, 3).
    molecules : int
        Test molecules traced.
    segments : int
        Ray segments traced (closest-hit queries), the pilot's included.
    interactions : int
        Molecule-surface interactions.
    """

    force: np.ndarray
    moment: np.ndarray
    covariance: np.ndarray
    elements: ElementLoads
    molecules: int
    segments: int
    interactions: int

    def standard_errors(self, flow: np.ndarray, center_of_mass: np.ndarray) -> dict[str, np.ndarray]:
        """Standard errors of the force (3,), the torque about `center_of_mass` (3,), the drag `F . u` and the lift `|F x u|`."""
        u = np.asarray(flow, float)
        c = self.covariance
        # T = M - r_cg x F is linear in (F, M): its covariance is L C L^T.
        lin = np.hstack([-_skew(center_of_mass), np.eye(3)])
        lift = np.cross(self.force, u)
        norm = np.linalg.norm(lift)
        a = np.cross(u, lift / norm) if norm > 0 else np.zeros(3)
        se = lambda v, cov: float(np.sqrt(max(v @ cov @ v, 0.0)))
        return {
            "force": np.sqrt(np.clip(np.diag(c)[:3], 0.0, None)),
            "torque": np.sqrt(np.clip(np.diag(lin @ c @ lin.T), 0.0, None)),
            "drag": se(u, c[:3, :3]),
            "lift": se(a, c[:3, :3]),
        }


def _skew(r: np.ndarray) -> np.ndarray:
    x, y, z = r
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


class ControlBox:
    """The box molecules enter through: the scene's bounding box, a little enlarged, scene coordinates.

    Parameters
    ----------
    lo, hi : (3,)
        Corners, m.
    """

    def __init__(self, lo: np.ndarray, hi: np.ndarray) -> None:
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        size = self.hi - self.lo
        self.areas = np.array([size[1] * size[2], size[0] * size[2], size[0] * size[1]])

    def importance(self, sum_square: np.ndarray, entries: np.ndarray) -> np.ndarray:
        """Cell probabilities (6, CELLS^2) per face from a pilot's per-cell sums of `|dv|^2` and entries.

        `q_c ~ sqrt(E[|dv|^2 | c])` (the variance-minimising choice for one quantity), smoothed by
        one prior molecule at the overall mean and floored at a tenth of the mean so that no cell
        where a molecule could matter is left out.
        """
        prior = sum_square.sum() / max(entries.sum(), 1)
        rms = np.sqrt((sum_square + prior) / (entries + 1.0)).reshape(6, -1)
        q = np.maximum(rms, 0.1 * np.sqrt(prior))
        return q / q.sum(axis=1, keepdims=True)

    def volume_rate(self, drift: np.ndarray, cm: float) -> float:
        """Inward volume flow `sum_k A_k E|v_k|` of the drifting Maxwellian, m^3/s (times density: mass flow)."""
        from ..special import erf

        s = np.asarray(drift, float) / cm
        return float(self.areas @ (cm * (np.exp(-(s**2)) / SQRT_PI + s * erf(s))))

    def sample(self, count: int, drift: np.ndarray, cm: float, rng: np.random.Generator, importance: np.ndarray | None = None):
        """Entry points (count, 3), velocities (count, 3), weights (count,) and entry cells (count,) of
        molecules crossing the box inwards.

        Each face is cut into CELLS x CELLS cells (index `face * CELLS^2 + cell`, face `2 axis + side`,
        side 1 on the `hi` face). The entry point is uniform on the face, or, with `importance`
        (`importance()`), in a cell drawn with those probabilities and uniform in it, the molecule
        then weighing `(1 / CELLS^2) / q_cell` so that weighted sums stay unbiased.

        Rejection from the proposal `f(c) sum_k A_k (|U_k| + |c_k|)` (module notes): a mixture of
        `f` (weight `sum_k A_k |U_k|`) and, per axis k, `f` with `|c_k|`-weighted k component
        (weight `A_k E|c_k| = A_k c_m / sqrt(pi)`; `c_k = +-c_m sqrt(-ln U)`), accepted with
        probability `sum_k A_k |v_k| / sum_k A_k (|U_k| + |c_k|)`, near 1 at every speed ratio.
        """
        a = self.areas
        weights = np.r_[a @ np.abs(drift), a * cm / SQRT_PI]
        edges = np.cumsum(weights)[:-1] / weights.sum()
        parts, todo, acceptance = [], count, 0.8
        while todo > 0:
            k = int(todo / acceptance * 1.05) + 64
            # float32 normals: twice as fast to draw, and their 1e-7 resolution is far below the statistics.
            c = rng.standard_normal((3, k), dtype=np.float32) * np.float32(cm / np.sqrt(2.0))
            pick = rng.random(k)
            for axis in range(3):
                rows = np.flatnonzero((pick > edges[axis]) & (pick <= (edges[axis + 1] if axis < 2 else 1.0)))
                c[axis, rows] = np.copysign(cm * np.sqrt(-np.log(1.0 - rng.random(len(rows)))), c[axis, rows])
            v = c + drift[:, None]
            flux = np.abs(v) * a[:, None]
            ac = np.abs(c)
            # Written out: (3,) @ (3, k) takes numpy's slow strided path, several times slower.
            bound = a @ np.abs(drift) + a[0] * ac[0] + a[1] * ac[1] + a[2] * ac[2]
            accept = np.flatnonzero(rng.random(k) * bound < flux[0] + flux[1] + flux[2])[:todo]
            acceptance = max(len(accept) / k, 0.05)
            parts.append((v[:, accept], flux[:, accept]))
            todo -= len(accept)
        v = np.concatenate([p[0] for p in parts], axis=1)
        flux = np.concatenate([p[1] for p in parts], axis=1)
        pick = rng.random(count) * (flux[0] + flux[1] + flux[2])
        axis = (pick > flux[0]).astype(np.int64) + (pick > flux[0] + flux[1])
        rows = np.arange(count)
        side = (v[axis, rows] < 0.0).astype(np.int64)  # moving down axis k: in through the hi face
        face = 2 * axis + side
        unit = rng.random((count, 3))  # position on the face, in units of its size
        weight = np.ones(count)
        cell = (np.minimum((unit * CELLS).astype(np.int64), CELLS - 1))
        other = np.array([[1, 2], [0, 2], [0, 1]])[axis]  # the face's two in-plane axes
        cell = cell[rows, other[:, 0]] * CELLS + cell[rows, other[:, 1]]
        if importance is not None:
            cdf = np.cumsum(importance, axis=1)
            for f in range(6):
                here = np.flatnonzero(face == f)
                c = np.minimum(np.searchsorted(cdf[f], rng.random(len(here)) * cdf[f, -1]), CELLS**2 - 1)
                cell[here] = c
                weight[here] = 1.0 / (CELLS**2 * importance[f, c])
            i, j = np.divmod(cell, CELLS)
            unit[rows, other[:, 0]] = (i + unit[rows, other[:, 0]]) / CELLS
            unit[rows, other[:, 1]] = (j + unit[rows, other[:, 1]]) / CELLS
        points = self.lo + unit * (self.hi - self.lo)
        points[rows, axis] = np.where(side == 1, self.hi[axis], self.lo[axis])
        return points, np.ascontiguousarray(v.T), weight, face * CELLS**2 + cell


def scatter(kernel: str, v: np.ndarray, n: np.ndarray, beta: np.ndarray, sigma_t: np.ndarray, alpha_n: np.ndarray,
            rng: np.random.Generator) -> np.ndarray:
    """Velocities (r, 3) leaving faces of unit normal `n` (r, 3, facing the molecule) hit at `v` (r, 3).

    `beta` (r,) is `sqrt(2 R T_w / M)` of each face, `sigma_t` and `alpha_n` its accommodation (module notes).
    """
    vn = np.einsum("rk,rk->r", v, n)
    if kernel == "specular":
        return v - 2.0 * vn[:, None] * n
    r = len(v)
    if kernel == "maxwell":
        out = v - 2.0 * vn[:, None] * n
        diffuse = np.flatnonzero(rng.random(r) < sigma_t)
        nd, b = n[diffuse], beta[diffuse]
        # An isotropic Gaussian projected on the tangent plane is the 2-D tangential Maxwellian
        # (variance 1/2 per component): no tangent frame needed.
        g = rng.standard_normal((len(diffuse), 3)) * np.sqrt(0.5)
        normal = np.sqrt(-np.log(1.0 - rng.random(len(diffuse)))) - np.einsum("rk,rk->r", g, nd)
        out[diffuse] = b[:, None] * (g + normal[:, None] * nd)
        return out
    # CLL (Lord 1991), in units of beta.
    tangential = v - vn[:, None] * n
    ut = np.linalg.norm(tangential, axis=1)
    t1 = np.divide(tangential, ut[:, None], out=tangent_frames(n)[0], where=ut[:, None] > 0)
    t2 = np.cross(n, t1)
    un, ut = -vn / beta, ut / beta
    alpha_t = sigma_t * (2.0 - sigma_t)
    u = 1.0 - rng.random((r, 4))  # in (0, 1]: logs stay finite
    rn, theta = np.sqrt(-alpha_n * np.log(u[:, 0])), 2.0 * np.pi * u[:, 1]
    w = un * np.sqrt(1.0 - alpha_n)
    un_out = np.sqrt(rn**2 + w**2 + 2.0 * rn * w * np.cos(theta))
    rt, phi = np.sqrt(-alpha_t * np.log(u[:, 2])), 2.0 * np.pi * u[:, 3]
    along = np.sqrt(1.0 - alpha_t) * ut + rt * np.cos(phi)
    across = rt * np.sin(phi)
    return beta[:, None] * (un_out[:, None] * n + along[:, None] * t1 + across[:, None] * t2)


@dataclass
class Evaluation:
    """TPMC aerodynamics of m attitudes.

    Attributes
    ----------
    elements : ElementLoads
        Per-element force and moment about the body origin, (m, n, 3).
    standard_error : dict
        "force_aero", "torque_aero" (about the centre of mass) (m, 3), N and N m; "drag_aero",
        "lift_aero" (m,), N; "molecules" (m,), the test molecules traced.
    runs : list of TpmcLoads
        Each attitude's run.
    """

    elements: ElementLoads
    standard_error: dict[str, np.ndarray]
    runs: list[TpmcLoads]


def evaluate(tracer: Tracer, material: MaterialArrays, flows: np.ndarray, stream: FreeStream, settings: TraceSettings,
             center_of_mass: np.ndarray) -> Evaluation:
    """TPMC loads and standard errors of each attitude (flow directions `flows`, (m, 3), unit, body frame:
    the velocity relative to the gas, as in `aero`)."""
    u = -unit(flows, "flow direction")
    runs = []
    with bar("TPMC", len(u), unit="attitudes", quiet=not settings.progress) as advance:
        for flow in u:
            runs.append(_attitude(tracer, material, flow, stream, settings))
            advance(1)
    se = [r.standard_errors(flow, center_of_mass) for r, flow in zip(runs, u)]
    elements = ElementLoads(np.stack([r.elements.force for r in runs]), np.stack([r.elements.moment for r in runs]))
    errors = {f"{k}_aero": np.array([e[k] for e in se]) for k in ("force", "torque", "drag", "lift")}
    errors["molecules"] = np.array([r.molecules for r in runs])
    return Evaluation(elements, errors, runs)


def coefficient_errors(standard_error: dict[str, np.ndarray], q_area: np.ndarray, length: float) -> dict[str, np.ndarray]:
    """Standard errors of CD, CL and Cmx, Cmy, Cmz from those of `evaluate` ((...,) and (..., 3) arrays), with
    `q A_ref` (broadcast against (...)) and the reference length; NaN where `q A_ref` is 0 (a vacuum)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        out = {"CD": standard_error["drag_aero"] / q_area, "CL": standard_error["lift_aero"] / q_area}
        for k, axis in enumerate("xyz"):
            out[f"Cm{axis}"] = standard_error["torque_aero"][..., k] / (q_area * length)
    return out


def _attitude(tracer, material, u, stream, settings) -> TpmcLoads:
    n = len(material.specular)
    box = _control_box(tracer)
    cm = np.sqrt(2.0 * UNIVERSAL_GAS_CONSTANT * stream.temperature / stream.molar_mass)
    drift = stream.speed * u
    mdot = stream.density * box.volume_rate(drift, cm)
    if mdot == 0.0:  # a vacuum: no molecules, no load
        zero = np.zeros((n, 3))
        return TpmcLoads(np.zeros(3), np.zeros(3), np.zeros((6, 6)), ElementLoads(zero, zero.copy()), 0, 0, 0)
    beta = np.sqrt(2.0 * UNIVERSAL_GAS_CONSTANT * material.wall_temperature / stream.molar_mass)
    target = settings.molecules or settings.max_molecules
    sizes = [BATCH] * (target // BATCH) + ([target % BATCH] if target % BATCH else [])
    total = np.zeros((n, 6))
    s1, s2 = np.zeros(6), np.zeros((6, 6))
    # The pilot: where entering molecules carry momentum, for the importance of entry cells.
    pilot = _batch(tracer, material, box, drift, cm, beta, PILOT, settings.kernel, np.random.default_rng([*direction_seed(settings.seed, u), 2**32]))
    importance = box.importance(pilot[6], pilot[7])
    segments, interactions = pilot[4], pilot[5]
    molecules = 0
    run = lambda b: _batch(tracer, material, box, drift, cm, beta, sizes[b], settings.kernel,
                           np.random.default_rng([*direction_seed(settings.seed, u), b]), importance)
    for first in range(0, len(sizes), ROUND):
        for part in _pool(tracer.visibility.threads).map(run, range(first, min(first + ROUND, len(sizes)))):
            total += part[0]
            s1 += part[1]
            s2 += part[2]
            molecules += part[3]
            segments += part[4]
            interactions += part[5]
        mean = s1 / molecules
        covariance = (s2 / molecules - np.outer(mean, mean)) * (mdot**2 / max(molecules - 1, 1))
        drag, drag_se = mdot * mean[:3] @ u, np.sqrt(max(u @ covariance[:3, :3] @ u, 0.0))
        if settings.molecules is None and molecules >= 2 * BATCH and drag_se <= settings.standard_error * abs(drag):
            break
    scale = mdot / molecules
    force = total[:, :3] * scale
    return TpmcLoads(mdot * mean[:3], mdot * mean[3:], covariance, ElementLoads(force, total[:, 3:] * scale),
                     molecules, segments, interactions)


def _batch(tracer: Tracer, material: MaterialArrays, box: ControlBox, drift, cm, beta, count, kernel, rng, importance=None):
    """Trace `count` molecules: per-element sums (n, 6) of the weighted (dv, r x dv), the per-molecule
    first and second moments of the weighted (dv, r x dv), the counts of molecules, segments and
    interactions, and per entry cell the sum of `|dv|^2` and the entries (for `ControlBox.importance`)."""
    n = len(material.specular)
    pos, vel, weight, cell = box.sample(count, drift, cm, rng, importance)
    per_molecule = np.zeros((count, 6))
    per_element = np.zeros((n, 6))
    alive = np.arange(count)
    segments = interactions = 0
    for _ in range(MAX_INTERACTIONS):
        if not len(alive):
            break
        speed = np.sqrt(np.einsum("rk,rk->r", vel, vel))
        hits = tracer.trace(pos, vel / speed[:, None])
        segments += len(alive)
        interactions += len(hits.ray)
        e = hits.element
        v_in = vel[hits.ray]
        v_out = scatter(kernel, v_in, hits.normal, beta[e], material.sigma_t[e], material.alpha_n[e], rng)
        dv = (v_in - v_out) * weight[alive[hits.ray], None]
        load = np.hstack([dv, np.cross(hits.point + tracer.origin, dv)])
        per_molecule[alive[hits.ray]] += load
        # One bincount over (element, component) pairs instead of six.
        per_element += np.bincount((e[:, None] * 6 + np.arange(6)).ravel(), load.ravel(), 6 * n).reshape(n, 6)
        alive = alive[hits.ray]
        pos = hits.point + tracer.offset * hits.normal
        vel = v_out
    cells = 6 * CELLS**2
    dv2 = np.einsum("rk,rk->r", per_molecule[:, :3], per_molecule[:, :3]) / weight**2  # unweighted |dv|^2
    return (per_element, per_molecule.sum(axis=0), per_molecule.T @ per_molecule, count, segments, interactions,
            np.bincount(cell, dv2, cells), np.bincount(cell, minlength=cells).astype(float))


def _control_box(tracer: Tracer) -> ControlBox:
    # Enlarged so that entry points lie off every face of the mesh.
    margin = 1e-3 * np.linalg.norm(tracer.hi - tracer.lo)
    return ControlBox(tracer.lo - margin, tracer.hi + margin)


@cache
def _pool(threads: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(threads, thread_name_prefix="tpmc")
