"""Test-particle Monte Carlo (TPMC) free-molecular aerodynamics, with molecules that re-hit the spacecraft.

The panel method (`aero.surface_loads`) gives each element the flux of the undisturbed
free stream and lets every re-emitted molecule leave (seed 3.6.4). Here test molecules are
followed through the Embree scene until they leave:

- **Seeding where molecules first meet the spacecraft.** Of the molecules of the drifting
  Maxwellian `f` (drift `U = V u`, most probable thermal speed `c_m = sqrt(2 R T_i / M)`) that
  cross a control surface enclosing the spacecraft (a box, a sphere), those that meet the
  spacecraft meet it first on one of its outer faces, along a line that nothing else blocks.
  They are drawn there, which samples the same process exactly at any speed ratio and spends
  nothing on lines that miss:
  - a face (`Tracer.sides`: each exposed element's face, and the rear of each one-sided triangle
    of an open part) with probability `A Gamma(a) / sum`, the face's inward number flux per unit
    density and thermal speed, `Gamma(a) = exp(-a^2)/(2 sqrt(pi)) + a (1 + erf a)/2`,
    `a = -U . n / c_m` the drift towards the face (Schaaf & Chambre's flux on a plate): drawn as
    a group of faces of one normal by the group's flux, then a face of it by area (`FaceGroups`);
  - a point uniform on it;
  - the velocity of the molecules crossing it: towards the face `x c_m` with density
    `x exp(-(x - a)^2)` (`molecules._inflow`, exact at any `a`), along it the drift's part
    plus the 2-D thermal Maxwellian;
  - one backward ray, from the point along `-v`: if it meets anything the line is blocked
    (those molecules meet that other face first, where they are drawn too) and the molecule
    counts with nothing exchanged.
  Seeding only an upstream plane would miss the thermal flux on lee and side faces (Parham &
  Barba 2014); this seeding has it, face by face.
- **Mass flow** onto those faces: `mdot = rho c_m sum A Gamma(a)`, each molecule standing for
  `mdot / N` of it, the blocked ones included.
- **Tracing**: each molecule goes to its closest hit, deposits `m (v_in - v_out)` on the
  element hit, leaves with a velocity from the scattering kernel and is traced again until
  it misses. `N` molecules each stand for `mdot / N` of mass flow: the force is
  `mdot * mean(sum over hits of (v_in - v_out))`, the moment likewise with the hit points.
- **Kernels**: each gas-surface model of `gas_surface` has its scattering kernel, the one whose
  mean momentum transfer its panel formula is (exactly, or in the limit that formula takes);
  `tpmc.kernel = "auto"` uses the kernel of `models.gas_surface`, or names one. In units of
  `beta_w = sqrt(2 R T_w / M_j)` at the element's wall temperature, for a molecule of species j:
  - "schaaf-chambre": the normal part re-emitted diffusely at `T_w` (normal speed `sqrt(-ln U)`)
    with probability `sigma_n`, else reversed; independently the tangential part drawn from
    the wall Maxwellian (variance 1/2 per component) with probability `sigma_t`, else kept.
    Its mean is (3.164)-(3.165) for any `sigma_n`, `sigma_t`;
  - "maxwell": specular with probability `gas_specular`, else diffuse at `T_w`: (3.164)-(3.165)
    with `sigma_n = sigma_t = 1 - gas_specular`;
  - "cll": Cercignani-Lampis-Lord, sampled as Lord (1991) with the normal energy
    accommodation `alpha_n` and `alpha_t = sigma_t (2 - sigma_t)`:
    `r = sqrt(-alpha_n ln U1)`, `w = u_n sqrt(1 - alpha_n)`, `u_n' = sqrt(r^2 + w^2 + 2 r w cos(2 pi U2))`;
    along the incident tangent `sqrt(1 - alpha_t) u_t + r_t cos(2 pi U4)`, across it
    `r_t sin(2 pi U4)`, `r_t = sqrt(-alpha_t ln U3)`. The panel CLL is Walker's fit to it,
    exact at `alpha_n = sigma_t = 1` only;
  - "sentman", "dria": diffuse at a temperature accommodated per molecule,
    `2 R T_r / M = alpha beta_w^2 + (1 - alpha) kappa |v_in|^2` with `kappa` 2/3 (Sentman, Moe)
    or 1/2 (Doornbos: the re-emitted energy flux is then exactly `(1 - alpha) E_in + alpha 2 k T_w`
    per molecule). The panel formulas put the stream speed `V` for `|v_in|`: the same at
    `alpha = 1`, and in the cold-gas limit;
  - "cook": one re-emission speed `sqrt((1 - alpha) |v_in|^2 + (3/2) alpha beta_w^2)`, cosine-law
    directions (mean normal velocity 2/3 of it): Cook's hyperthermal formula in the cold-gas limit;
  - "newton": the normal momentum is lost, the tangential kept (`v_out = v_in - (v_in . n) n`):
    Newton's `C_p = 2 cos^2` in the cold-gas limit;
  - "specular": `v_out = v_in - 2 (v_in . n) n`.
  The energy accommodation from the environment (`environment.accommodation`) goes where the
  kernel's model reads it, as for the panel method (`mixture.accommodated`).
- **Species**: a mixture's species j meets the faces at the mass flow `rho_j c_j sum A Gamma(a_j)` of
  its own thermal speed `c_j`, on faces drawn by its own fluxes; each molecule is of species j with
  probability `mdot_j / mdot`, so every molecule still stands for `mdot / N` and the estimate is the
  mass-weighted sum over species.
- **Standard errors** from the per-molecule variance (molecules are independent): the
  covariance of the mean of `(dv, r x dv)` per molecule times `mdot^2`, so any linear
  function (a torque about the centre of mass, the drag) gets its own standard error, and the
  lift `|F x u|` one by linearisation.

The per-molecule work (seeding, kernels, hit bookkeeping) is compiled (`molecules`, numba,
imported only when molecules run), and so are the closest-hit queries: the compiled loop calls
Embree itself (`closest_compiled`), so each molecule runs from its entry to its end in one
loop, with nothing between its rays. Embree names the hit triangle only, which the loop maps to
elements, the distance coming from the triangle's plane (`Tracer.hits`).
Each interaction is recorded with its element, and the records are added to the per-element
loads stream after stream (`molecules.fold_round`). Molecules run in rounds of `ROUND`, made of streams
of `STREAM`, each with its own generator: the attitude's, seeded by `(seed, flow direction)`
(`raytrace.direction_seed`), keyed with the stream's number (`draws.keyed_state`). The threads of a
round take its streams one at a time from a shared counter (`atomics`; the compiled loops and Embree
release the GIL), so a thread that starts late or runs slow takes fewer, and the calling thread adds
them up in order: the numbers depend only on the seed, the flow direction (to 12
decimals, `raytrace.keyed`: the molecules run on it too) and the molecule count, not on the threads nor on which other
attitudes share the call, so a table point and an orbit step equal `disturb run` at that attitude. With a
standard-error target the rounds stop after the first that reaches it. A call with at least
`ATTITUDES_PER_THREAD` attitudes per thread runs whole attitudes on each thread instead (the same
numbers): no thread then waits for a round's last stream (11 % faster on 8 CubeSat attitudes).
"""

from __future__ import annotations

import threading
import weakref
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass
from functools import cache

import numpy as np

from ..constants import UNIVERSAL_GAS_CONSTANT
from ..errors import DisturbError
from ..loads import ElementLoads
from ..lru_cache import LruCache
from ..materials import MaterialArrays
from ..progress import bar
from ..raytrace import TraceSettings, Tracer, keyed
from ..vectors import unit
from .aero import FreeStream
from .gas_surface import MODELS
from .mixture import accommodated

# Each scattering kernel and the material columns it reads (`molecules._scatter`'s p0, p1); the
# kernels of the gas-surface models carry their names. Append only: the compiled kernels number them so.
KERNEL_PARAMETERS = {
    "specular": (),
    "schaaf-chambre": ("sigma_n", "sigma_t"),
    "maxwell": ("gas_specular",),
    "cll": ("alpha_n", "sigma_t"),
    "sentman": ("accommodation",),
    "dria": ("accommodation",),
    "cook": ("accommodation",),
    "newton": (),
}
# The number the compiled kernels know each kernel by.
KERNEL_ID = {name: i for i, name in enumerate(KERNEL_PARAMETERS)}
# Molecules a round: the standard error is checked after each. On the CubeSat 8,192 molecules give 0.26-0.48 % of
# the drag (aoa 0-90 degrees).
ROUND = 8192
# Molecules a stream, each with its own generator: the piece of a round a thread takes at a time. Small enough that
# the threads end a round within a stream's time of each other (40 us on the CubeSat), large enough that taking one
# costs nothing (a generator keyed, an atomic add, the moments of its molecules).
STREAM = 256
STREAMS = -(-ROUND // STREAM)  # a round's
# A molecule still on the spacecraft after this many interactions (a closed cavity) is dropped, with its load so far.
# Each thread's interaction records have room for as many a molecule of the round: untouched, the rows cost no memory
# (1-1.3 are used a molecule on the CubeSat).
MAX_INTERACTIONS = 200
# How long the calling thread waits for a stream another thread of its round has taken, spinning (`molecules.fold_round`):
# about a millisecond, many streams' time (a sleeping thread took 30-40 us to wake on a 2-core VM); past it, it waits
# for the threads instead (a machine with fewer cores free than threads).
SPINS = 1 << 20
# Attitudes per thread from which `evaluate` runs whole attitudes on each thread rather than each attitude's
# streams on all (fewer, and the last attitudes would leave threads idle).
ATTITUDES_PER_THREAD = 2


def kernel_name(kernel: str, gas_surface: str) -> str:
    """The scattering kernel `tpmc.kernel = kernel` selects with `models.gas_surface = gas_surface`."""
    name = gas_surface if kernel == "auto" else kernel
    if name not in KERNEL_PARAMETERS:
        raise DisturbError(f"models.gas_surface = {name!r} has no TPMC scattering kernel: set tpmc.kernel to one of "
                           f"{', '.join(KERNEL_PARAMETERS)}, or models.aero_method = \"panel\"")
    return name


def scatter(kernel: str, v: np.ndarray, n: np.ndarray, beta: np.ndarray, params: np.ndarray, state: np.ndarray) -> np.ndarray:
    """Velocities (r, 3) leaving faces of unit normal `n` (r, 3, facing the molecule) hit at `v` (r, 3), the kernel
    of the molecules themselves; `beta` (r,) is `sqrt(2 R T_w / M)`, `params` (r, 2) the kernel's material
    parameters (`KERNEL_PARAMETERS`, unused columns 0)."""
    from . import molecules

    f = lambda x: np.ascontiguousarray(x, float)
    return molecules.scatter_many(KERNEL_ID[kernel], f(v), f(n), f(beta), f(params), state)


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
        The molecules' rays: each molecule's backward ray, and one after each interaction.
    interactions : int
        Molecule-surface interactions.
    traced : int
        The rays Embree was asked for (closest-hit queries): the others missed the box of what lies in front of the
        face they leave (`Tracer.clearance`).
    """

    force: np.ndarray
    moment: np.ndarray
    covariance: np.ndarray
    elements: ElementLoads
    molecules: int
    segments: int
    interactions: int
    traced: int


@dataclass
class Entries:
    """Molecules on their way to the face they first meet (`Inflow.sample`).

    Attributes
    ----------
    pos, vel : (r, 3) float64
        The point on the face (scene coordinates) and the velocity.
    origins, directions : (r, 3) float32
        Their backward rays as Embree takes them: from the point, off the face, along `-vel`.
    side : (r,) int
        The face (a row of `Tracer.sides`).
    species : (r,) int
        Species of each molecule.
    """

    pos: np.ndarray
    vel: np.ndarray
    origins: np.ndarray
    directions: np.ndarray
    side: np.ndarray
    species: np.ndarray


@dataclass(frozen=True)
class FaceGroups:
    """The faces molecules can meet first (`Tracer.sides`) in groups of one outward normal, whose flux per area is
    one at any attitude: an attitude's inflow tables are over the groups (6 on the CubeSat's 3,136 faces and on the
    refined box-wing's 86,008, whose per-face tables cost 0.2 and 5 ms an attitude), and within a group a face is
    drawn by area from a table made once per mesh.

    Attributes
    ----------
    normals : (G, 3)
        Each group's outward unit normal (its first face's; the others' agree to 1e-12).
    areas : (G,)
        Each group's area.
    start : (G + 1,) int64
        Group g's faces are rows `start[g]` to `start[g + 1]` of `members`.
    members : (S, 3)
        Per row, the group's alias table by area (`molecules.group_tables`: the chance to keep the row, the row drawn
        otherwise) and the row's face (a row of `Tracer.sides`).
    """

    normals: np.ndarray
    areas: np.ndarray
    start: np.ndarray
    members: np.ndarray

    @classmethod
    def of(cls, sides: tuple[np.ndarray, np.ndarray]) -> "FaceGroups":
        """The groups of `sides` (`Tracer.sides`): faces whose normals agree to 12 decimals."""
        from . import molecules as compiled

        table, areas = sides
        _, first, group = np.unique(np.round(table[:, :3], 12) + 0.0, axis=0, return_index=True, return_inverse=True)
        group = group.ravel()
        order = np.argsort(group, kind="stable")
        start = np.searchsorted(group[order], np.arange(len(first) + 1)).astype(np.int64)
        members = np.zeros((len(order), 3))
        members[:, 2] = order
        compiled.group_tables(np.ascontiguousarray(areas[order]), start, members)
        return cls(np.ascontiguousarray(table[first, :3]), np.bincount(group, areas, len(first)), start, members)


_GROUPS: "weakref.WeakKeyDictionary[Tracer, FaceGroups]" = weakref.WeakKeyDictionary()


def face_groups(tracer: Tracer) -> FaceGroups:
    """The `FaceGroups` of `tracer`'s faces, made once per tracer (a mesh, or a pose of its moving parts)."""
    groups = _GROUPS.get(tracer)
    if groups is None:
        groups = _GROUPS[tracer] = FaceGroups.of(tracer.sides)
    return groups


@dataclass
class Inflow:
    """The molecules of one free stream meeting the spacecraft at one attitude (module notes).

    Attributes
    ----------
    drift : (3,)
        The stream velocity, m/s, scene axes (the body's).
    species : (J, 2)
        Per species the most probable thermal speed and the cumulative chance of the species by mass flow
        (`molecules.trace`).
    tables : (J, G, 4)
        Per species and group of faces the alias table of the groups' fluxes, the drift `a` towards each and the
        chance of a speed below it (`molecules.side_tables`).
    mass_flow : float
        Onto the faces, kg/s: what the molecules stand for.
    groups : FaceGroups
        The faces' groups the tables are over.
    """

    drift: np.ndarray
    species: np.ndarray
    tables: np.ndarray
    mass_flow: float
    groups: FaceGroups

    @classmethod
    def of(cls, groups: FaceGroups, drift: np.ndarray, cm: np.ndarray, density: np.ndarray) -> "Inflow":
        """The faces' `groups` (`face_groups`), the stream velocity `drift` (3,), each species' most probable thermal
        speed `cm` (J,) and density `density` (J,), kg/m^3."""
        from . import molecules as compiled

        drift = np.ascontiguousarray(drift, float)
        tables, species = np.empty((len(cm), len(groups.areas), 4)), np.empty((len(cm), 2))
        total = compiled.side_tables(groups.normals, groups.areas, drift, np.ascontiguousarray(cm, float),
                                     np.ascontiguousarray(density, float), tables, species)
        return cls(drift, species, tables, total, groups)

    def sample(self, count: int, tracer: Tracer, state: np.ndarray) -> Entries:
        """`count` molecules (module notes) meeting the faces of `tracer` (those this inflow was made for), drawn with
        the generator `state` (`draws.generator_state`, advanced)."""
        from . import molecules as compiled

        pos, vel = np.empty((count, 3)), np.empty((count, 3))
        o32, d32 = np.empty((count, 3), np.float32), np.empty((count, 3), np.float32)
        side, species = np.empty(count, np.int64), np.empty(count, np.int64)
        compiled.seed(tracer.offset, self.drift, self.species, tracer.sides[0], self.tables, self.groups.start,
                      self.groups.members, state, pos, vel, o32, d32, side, species)
        return Entries(pos, vel, o32, d32, side, species)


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
             center_of_mass: np.ndarray, gas_surface: str = "schaaf-chambre") -> Evaluation:
    """TPMC loads and standard errors of each attitude (flow directions `flows`, (m, 3), unit, body frame:
    the velocity relative to the gas, as in `aero`), with the kernel `settings.kernel` selects given the
    gas-surface model `gas_surface`."""
    from . import molecules as compiled

    # Keyed (`raytrace.keyed`): on a face along the flow the sign of the drift picks `_inflow`'s draws.
    flows = np.ascontiguousarray(flows, float)
    u = np.empty(flows.shape)
    if flows.ndim != 2 or flows.shape[1] != 3 or not compiled.stream_directions(flows, u):
        u = keyed(-unit(flows, "flow direction"))  # names the row that is not a direction
    tracer.clearance_for(len(u))  # before anything reads the faces' table, which holds the boxes' rows
    gas = _Gas.of(material, stream, kernel_name(settings.kernel, gas_surface))
    threads = tracer.visibility.threads
    # Each attitude's per-element loads are added up in its rows of these: no copies per attitude.
    elements = ElementLoads(np.zeros((len(u), len(gas.elements), 3)), np.zeros((len(u), len(gas.elements), 3)))
    at = lambda i, threads: _attitude(tracer, gas, u[i], stream, settings, ElementLoads(elements.force[i], elements.moment[i]),
                                      threads)
    runs = []
    with bar("TPMC", len(u), unit="attitudes", quiet=not settings.progress) as advance:
        if threads > 1 and len(u) >= ATTITUDES_PER_THREAD * threads:
            # Whole attitudes on each thread, their streams in turn: no thread waits at a round's end, and one
            # attitude's serial work (its inflow tables, the standard errors) overlaps the others'.
            work = _pool(threads).map(lambda i: at(i, 1), range(len(u)))
        else:
            work = (at(i, threads) for i in range(len(u)))
        for run in work:
            runs.append(run)
            advance(1)
    center = np.ascontiguousarray(center_of_mass, float)
    se = np.array([compiled.standard_errors(r.covariance, r.force, flow, center) for r, flow in zip(runs, u)])
    errors = {"force_aero": se[:, :3], "torque_aero": se[:, 3:6], "drag_aero": se[:, 6], "lift_aero": se[:, 7],
              "molecules": np.array([r.molecules for r in runs])}
    return Evaluation(elements, errors, runs)


def coefficient_errors(standard_error: dict[str, np.ndarray], q_area: np.ndarray, length: float) -> dict[str, np.ndarray]:
    """Standard errors of CD, CL and Cmx, Cmy, Cmz from those of `evaluate` ((...,) and (..., 3) arrays), with
    `q A_ref` (broadcast against (...)) and the reference length; NaN where `q A_ref` is 0 (a vacuum)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        out = {"CD": standard_error["drag_aero"] / q_area, "CL": standard_error["lift_aero"] / q_area}
        for k, axis in enumerate("xyz"):
            out[f"Cm{axis}"] = standard_error["torque_aero"][..., k] / (q_area * length)
    return out


@dataclass
class _Gas:
    """What the molecules of one free stream need that does not depend on the attitude.

    `kernel` is the kernel's number, `elements` (n, 2 + J) per element its two accommodated material
    parameters and `sqrt(2 R T_w / M_j)` per species (one row a hit: `molecules.trace`), `cm` (J,)
    each species' most probable thermal speed, `fractions` (J,) its mass fraction.
    """

    kernel: int
    elements: np.ndarray
    cm: np.ndarray
    fractions: np.ndarray

    @classmethod
    def of(cls, material: MaterialArrays, stream: FreeStream, kernel: str) -> "_Gas":
        model = MODELS.get(kernel)
        # The environment's accommodation where the kernel's gas-surface model reads it, as in the panel method.
        used = material if model is None else accommodated(model, stream, material)
        molar_mass = np.asarray(stream.species_molar_mass, float)
        cm = np.sqrt(2.0 * UNIVERSAL_GAS_CONSTANT * stream.temperature / molar_mass)
        # The table depends on the stream only through its accommodation, where the model reads it, and its species:
        # kept per material otherwise (1-1.5 ms a call on the 86k-element box-wing, a call an orbit step).
        key = (id(material), kernel, molar_mass.tobytes()) if used is material else None
        with _TABLES_LOCK:
            kept = _TABLES.get(key) if key else None
        if kept is not None:
            return cls(KERNEL_ID[kernel], kept[1], cm, stream.mass_fractions)
        elements = np.zeros((len(material.wall_temperature), 2 + len(cm)))
        # Column by column: numpy's copies over rows of 2 or 3 cost 10 ns a row.
        for k, column in enumerate(KERNEL_PARAMETERS[kernel]):
            elements[:, k] = getattr(used, column)
        for j, m in enumerate(molar_mass):
            elements[:, 2 + j] = np.sqrt(2.0 * UNIVERSAL_GAS_CONSTANT * material.wall_temperature / m)
        if key:  # shared by the calls that find it (not made read-only: numba would compile `trace` apart for that)
            with _TABLES_LOCK:
                _TABLES.put(key, (material, elements))  # the material kept with it: its id is not reused while kept
        return cls(KERNEL_ID[kernel], elements, cm, stream.mass_fractions)

    def inflow(self, tracer: Tracer, drift: np.ndarray, density: float) -> Inflow:
        """The molecules meeting the spacecraft in a stream of velocity `drift` (3,) and density `density`."""
        return Inflow.of(face_groups(tracer), drift, self.cm, density * self.fractions)


# `_Gas.of`'s per-element tables by (material, kernel, species' molar masses), for materials whose table does not
# depend on the stream (a few: a sweep's spacecraft, its poses).
_TABLES, _TABLES_LOCK = LruCache(8), threading.Lock()


def _attitude(tracer: Tracer, gas: _Gas, u: np.ndarray, stream: FreeStream, settings: TraceSettings, out: ElementLoads,
              threads: int = 1) -> TpmcLoads:
    """One attitude's run, each round's streams on this thread and `threads - 1` of the pool's (the numbers are the
    same), its per-element loads added to `out` ((n, 3) each, zero)."""
    from . import molecules as compiled
    from .draws import direction_state

    inflow = gas.inflow(tracer, stream.speed * u, stream.density)
    mdot = inflow.mass_flow
    if mdot == 0.0:  # a vacuum: no molecules, no load
        return TpmcLoads(np.zeros(3), np.zeros(3), np.zeros((6, 6)), out, 0, 0, 0, 0)
    target = settings.molecules or settings.max_molecules
    s1, s2 = np.zeros(6), np.zeros((6, 6))
    root = direction_state(settings.seed, u)
    molecules = segments = interactions = traced = 0
    while molecules < target:
        count = min(ROUND, target - molecules)
        done = _round(tracer, gas, inflow, root, molecules // STREAM, count, out, s1, s2, threads)
        molecules += count
        interactions += done[0]
        segments += done[1]
        traced += done[2]
        if settings.molecules is None and molecules >= ROUND and compiled.drag_converged(
                s1, s2, molecules, u, settings.standard_error):
            break
    loads, covariance = compiled.closing(s1, s2, molecules, mdot, out.force, out.moment)
    return TpmcLoads(loads[:3], loads[3:], covariance, out, molecules, segments, interactions, traced)


def _round(tracer: Tracer, gas: _Gas, inflow: Inflow, root: np.ndarray, key: int, count: int, out: ElementLoads,
           s1: np.ndarray, s2: np.ndarray, threads: int = 1) -> tuple[int, int, int]:
    """Trace a round of `count` molecules of `inflow` (`molecules.run_round`: streams `key` on of the attitude's
    generator `root`) on this thread and `threads - 1` of the pool's, and add them to the per-element loads `out` and
    the moments `s1` (6,), `s2` (6, 6). Returns the counts of interactions, segments and rays traced."""
    from . import molecules as compiled

    sizes = _sizes(count)
    parts = min(threads, len(sizes))
    rows = _rows(parts)
    rows.counter[0] = 0
    rows.totals[:] = 0
    done = rows.done[: len(sizes)]
    done[:] = 0
    scene, first = tracer.visibility.hit_scene()
    args = (scene.handle, first, tracer.hit_table, tracer.clearance_for(1).boxes, tracer.origin, tracer.offset,
            gas.kernel, gas.elements, MAX_INTERACTIONS, inflow.drift, inflow.species, tracer.sides[0], inflow.tables,
            inflow.groups.start, inflow.groups.members, root, key, sizes, STREAM, rows.counter, done, rows.meta,
            rows.firsts, rows.seconds, rows.records, rows.sums)
    fold = (out.force, out.moment, s1, s2, rows.totals)
    lead, share = _room(parts)
    helpers = [_pool(threads - 1).submit(compiled.run_round, *args, lead + (part - 1) * share, lead + part * share,
                                         False, 0, *fold) for part in range(1, parts)]
    try:
        added = compiled.run_round(*args, 0, lead, True, SPINS, *fold)
    finally:
        # Every stream done (a machine short of cores may have kept one waiting) before anything else, an interrupt
        # included: a thread still running would take streams of this thread's next round with this round's inputs.
        wait(helpers)
    for helper in helpers:  # and no error
        helper.result()
    if added < len(sizes):
        compiled.fold_round(out.force, out.moment, rows.records, rows.meta, done, rows.firsts, rows.seconds, s1, s2,
                            rows.totals, added, len(sizes), 0)
    return int(rows.totals[0]), int(rows.totals[1]), int(rows.totals[2])


def _room(parts: int) -> tuple[int, int]:
    """Rows of the records for the calling thread of a round in `parts` parts, and for each other: the caller's hold a
    whole round (`MAX_INTERACTIONS` a molecule), so it can take every stream; each other's twice its share of the
    streams (the whole round on 2 threads), and it takes no stream its rows might not hold (`molecules.run_round`).
    Untouched rows cost no memory, and the address space stays about three rounds' (90 MB each) at any thread count."""
    return MAX_INTERACTIONS * ROUND, MAX_INTERACTIONS * STREAM * -(-2 * STREAMS // parts) if parts > 1 else 0


@cache
def _sizes(count: int) -> np.ndarray:
    """The molecules of each stream of a round of `count`: `STREAM`s, the last what is left."""
    sizes = np.full(-(-count // STREAM), STREAM, np.int64)
    sizes[-1] = count - STREAM * (len(sizes) - 1)
    return sizes


@dataclass
class _Rows:
    """A calling thread's arrays for its rounds (`molecules.run_round`), kept from round to round: new sums cost 6 %
    of a round, and new room for the records (`_room`: to be never grown) a 2 MB page zeroed (transparent huge pages)
    per part for the few rows used. `counter` hands out the streams (the only array the threads change together),
    `totals` the round's counts of records, segments and rays traced."""

    counter: np.ndarray
    totals: np.ndarray
    done: np.ndarray
    meta: np.ndarray
    firsts: np.ndarray
    seconds: np.ndarray
    records: np.ndarray
    sums: np.ndarray


def _rows(parts: int) -> _Rows:
    """This thread's `_Rows` for rounds of `ROUND` molecules in `parts` parts."""
    lead, share = _room(parts)
    rows = lead + (parts - 1) * share
    have = getattr(_local, "rows", None)
    if have is None or len(have.records) < rows:
        have = _Rows(np.zeros(1, np.int64), np.zeros(3, np.int64), np.zeros(STREAMS, np.int64),
                     np.zeros((STREAMS, 4), np.int64), np.zeros((STREAMS, 6)), np.zeros((STREAMS, 6, 6)),
                     np.empty((rows, 7)), np.empty((6, STREAM * STREAMS)))
        _local.rows = have
    return have


_local = threading.local()


@cache
def _pool(threads: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(threads, thread_name_prefix="tpmc")
