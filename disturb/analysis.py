"""One evaluation path for every command: spacecraft + environment + attitudes -> loads.

`evaluate` takes a batch of attitudes (flow, Sun and nadir directions in body frame),
casts the visibility rays for all of them through the one Embree scene, runs each enabled
model vectorised over elements and returns per-model totals, coefficients and projected
areas for every attitude of the batch. Given one environment per attitude (an orbit), it
evaluates each group of attitudes that share an environment as one batch; on a spacecraft
with hinges (`disturb.articulation`), each group of attitudes that share the hinge angles
is one batch on the moved geometry.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import nullcontext
from dataclasses import dataclass, field

import numpy as np

from .config import Config
from .environment import Environment, Environments
from .errors import DisturbError
from .loads import ElementLoads, Loads, SurfaceLoads, total, zero
from .models import aero, radiation
from .models.gas_surface import gas_surface_model
from .raytrace import TraceSettings, keyed
from .spacecraft import Spacecraft
from .vectors import cross
from .visibility import CHUNK, single_threaded_blas

MODELS = ("aero", "srp", "albedo", "earth_ir", "gravity_gradient")
# Element-direction pairs per batch: bounds the (m, n, 3) lit-centroid arrays to ~100 MB.
BATCH_ELEMENTS = 4_000_000
# Projected areas below this fraction of the surface are round-off of an edge-on view.
EDGE_ON = 1e-9


@dataclass
class Cases:
    """Attitudes to evaluate, as body-frame unit directions, each (m, 3).

    Attributes
    ----------
    flow : velocity relative to the atmosphere (the aerodynamic source direction).
    sun : from the spacecraft towards the Sun.
    nadir : towards the Earth's centre.
    time : (m,) s since the orbit epoch, where the cases are the steps of an orbit (hinge laws).
    """

    flow: np.ndarray
    sun: np.ndarray
    nadir: np.ndarray
    time: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.flow)

    def __getitem__(self, s: slice) -> "Cases":
        return Cases(self.flow[s], self.sun[s], self.nadir[s], None if self.time is None else self.time[s])


@dataclass
class Result:
    """Loads for a batch of m attitudes.

    Attributes
    ----------
    by_model : dict of Loads
        Each enabled model's force and torque about the centre of mass, batched (m, ...).
    reference_area : (m,) float
        Area of the coefficients, m^2 (configured, else projected area along the flow,
        else along the Sun; NaN where there is none, e.g. a plate edge-on).
    reference_length : float
        Length of the moment coefficients, m.
    projected_area : dict of (m,) float
        Projected area along the flow ("flow") and the Sun ("sun"), hidden parts excluded.
    coefficients : dict of (m,) float
        CD, CL (3.169, 3.176) and moment coefficients Cmx, Cmy, Cmz of the aerodynamic
        loads; CR (4.33) of the SRP loads.
    cases : Cases
        The attitudes.
    elements : dict of ElementLoads
        Per-element loads of each surface model, batched (m, n, 3); only when
        `evaluate(..., keep_elements=True)`.
    lit_fraction : dict of (m, n) float
        Lit fraction of every element towards the flow ("flow") and the Sun ("sun"), with `keep_elements`.
    reference_area_source : str
        Where `reference_area` comes from (see `reference_area`).
    standard_error : dict of (m,) or (m, 3) float
        Monte Carlo standard errors (TPMC aerodynamics): "force_aero", "torque_aero" and
        "CD", "CL", "Cmx", "Cmy", "Cmz"; with "molecules", the test molecules per attitude.
    hinge_angles : dict of (m,) float
        Angle of each hinge (by its group's name) in each case, degrees; empty without hinges.
    """

    by_model: dict[str, Loads]
    reference_area: np.ndarray
    reference_length: float
    projected_area: dict[str, np.ndarray]
    coefficients: dict[str, np.ndarray]
    cases: Cases
    warnings: list[str] = field(default_factory=list)
    elements: dict[str, ElementLoads] = field(default_factory=dict)
    lit_fraction: dict[str, np.ndarray] = field(default_factory=dict)
    reference_area_source: str = "spacecraft.reference_area"
    standard_error: dict[str, np.ndarray] = field(default_factory=dict)
    hinge_angles: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def total(self) -> Loads:
        loads = list(self.by_model.values())
        out = loads[0]
        for extra in loads[1:]:
            out = out + extra
        return out

    def to_dict(self, i: int = 0) -> dict:
        """The JSON contract of `disturb run --json` for attitude `i`."""
        t = self.total
        return {
            "force": t.force[i].tolist(),
            "torque": t.torque[i].tolist(),
            "by_model": {k: {"force": v.force[i].tolist(), "torque": v.torque[i].tolist()} for k, v in self.by_model.items()},
            # Undefined coefficients (aero in a vacuum: q = 0) are null, not NaN, in JSON.
            "coefficients": {k: float(v[i]) if np.isfinite(v[i]) else None for k, v in self.coefficients.items()},
            "reference_area": float(self.reference_area[i]) if np.isfinite(self.reference_area[i]) else None,
            "reference_area_source": self.reference_area_source,
            "reference_length": self.reference_length,
            "projected_area": {k: float(v[i]) for k, v in self.projected_area.items()},
            "by_panel": t.by_panel((i,)),
            "directions": {"flow": self.cases.flow[i].tolist(), "sun": self.cases.sun[i].tolist(), "nadir": self.cases.nadir[i].tolist()},
            **_standard_error_dict(self.standard_error, i),
            **({"hinge_angles": {k: float(v[i]) for k, v in self.hinge_angles.items()}} if self.hinge_angles else {}),
        }


def reference_area(sc: Spacecraft, projected: dict[str, np.ndarray], m: int) -> tuple[np.ndarray, str]:
    """The (m,) reference area of the coefficients and where it comes from.

    The configured `spacecraft.reference_area`, else the projected area along the flow, else
    towards the Sun. A projected area of round-off size (a plate edge-on: 1e-17 m^2) is no
    area: it is NaN there, so the coefficients are undefined (NaN, null in JSON) instead of 1e15.
    """
    if sc.reference_area:
        return np.full(m, float(sc.reference_area)), "spacecraft.reference_area"
    for key, source in (("flow", "projected area along the flow"), ("sun", "projected area towards the Sun")):
        if key in projected:
            area = projected[key]
            return np.where(area > EDGE_ON * sc.surface.areas.sum(), area, np.nan), source
    return np.full(m, np.nan), "none (no aero or SRP model)"


def coefficient_values(by_model: dict, flow: np.ndarray, sun: np.ndarray, q, p_s, area, length: float) -> dict[str, np.ndarray]:
    """CD, CL (3.169, 3.176), Cmx, Cmy, Cmz of the aero loads and CR (4.33) of the SRP loads.

    Parameters
    ----------
    by_model : dict
        Model name -> object with `force` and `torque` arrays (..., 3); "aero" and "srp" are used.
    flow, sun : (..., 3)
        Unit source directions (the flow moves along -flow, photons along -sun).
    q, p_s, area : broadcast against (...)
        Dynamic pressure (Pa), solar pressure (Pa), reference area (m^2).
    length : float
        Reference length of the moment coefficients, m.

    NaN where a scale is zero (aero in a vacuum) or the reference area is undefined.
    """
    out: dict[str, np.ndarray] = {}
    with np.errstate(divide="ignore", invalid="ignore"):
        if "aero" in by_model:
            f, t, u = by_model["aero"].force, by_model["aero"].torque, -np.asarray(flow)
            scale = np.asarray(q * area, dtype=float)
            out["CD"] = np.einsum("...k,...k->...", f, u) / scale
            out["CL"] = np.linalg.norm(cross(f, u), axis=-1) / scale
            for k, axis in enumerate("xyz"):
                out[f"Cm{axis}"] = t[..., k] / (scale * length)
        if "srp" in by_model:
            out["CR"] = np.einsum("...k,...k->...", by_model["srp"].force, -np.asarray(sun)) / np.asarray(p_s * area, dtype=float)
    return out


def enabled_models(config: Config) -> list[str]:
    return [m for m in MODELS if config["models"][m]]


def evaluate(
    sc: Spacecraft,
    env: Environment | Sequence[Environment],
    cases: Cases,
    models: list[str],
    gas_surface: str = "schaaf-chambre",
    keep_elements: bool = False,
    progress: Callable[[int], None] | None = None,
    tracing: TraceSettings | None = None,
) -> Result:
    """Loads of every model in `models` for each attitude in `cases`.

    `env` is one environment for every attitude, or one per attitude (`Environments`, or a
    sequence of them: the steps of an orbit); either way the attitudes are one batch, their
    rays cast together, each case with its own free stream, solar pressure and radius. With
    `keep_elements`, the per-element loads and lit fractions are kept too (memory grows as
    attitudes x elements: meant for viewing, not for large sweeps). `progress`, if given, is
    called with the number of attitudes finished after each batch. `tracing` selects multiple
    reflections (SRP bounces, TPMC aerodynamics); default: the single-bounce panel models.
    """
    if not models:
        raise DisturbError("no model is enabled: set at least one of models.aero, models.srp, ...")
    envs = Environments.of(env, len(cases))
    tracing = tracing or TraceSettings()
    # Panel models on at most one chunk of rays run on this thread alone: no BLAS limit,
    # whose set-up (threadpoolctl's library scan) costs more than such an evaluation's rays.
    alone = tracing.aero_method == "panel" and tracing.bounces == 1 and not {"albedo", "earth_ir"} & set(models) \
        and len(cases) * len(sc) <= CHUNK // sc.samples
    with nullcontext() if alone else single_threaded_blas():
        if sc.articulation is not None:
            return _evaluate_per_pose(sc, envs, cases, models, gas_surface, keep_elements, progress, tracing)
        return _evaluate_batches(sc, envs, cases, models, gas_surface, keep_elements, progress, tracing)


def _evaluate_batches(sc, envs: Environments, cases: Cases, models, gas_surface, keep_elements, progress, tracing) -> Result:
    batch = max(1, BATCH_ELEMENTS // max(len(sc), 1))
    parts = []
    for a in range(0, len(cases), batch):
        rows = slice(a, a + batch)
        # One batch of every case (an attitude, a small sweep) keeps its cases and environments as they are: taking
        # the environments again rebuilt their arrays, 30-60 us.
        whole = batch >= len(cases)
        sub = (cases, envs) if whole else (cases[rows], envs.take(np.arange(len(cases))[rows]))
        parts.append(_evaluate(sc, sub[1], sub[0], models, gas_surface, keep_elements, tracing))
        if progress:
            progress(len(cases[rows]))
    by_model = {m: _concat([p[0][m] for p in parts]) for m in models}
    area = {k: np.concatenate([p[1][k] for p in parts]) for k in parts[0][1]}
    elements = {
        k: ElementLoads(np.concatenate([p[2][k].force for p in parts]), np.concatenate([p[2][k].moment for p in parts]))
        for k in parts[0][2]
    }
    lit_fraction = {k: np.concatenate([p[3][k] for p in parts]) for k in parts[0][3]}
    standard_error = {k: np.concatenate([p[4][k] for p in parts]) for k in parts[0][4]}

    ref, ref_source = reference_area(sc, area, len(cases))
    # (4.33) with the sunlight pressure of (4.4)-(4.5), eclipse not applied: in the
    # penumbra CR carries the visible share of the Sun, in the umbra it is ~0.
    p_s = envs.unobstructed_solar_pressure
    coefficients = coefficient_values(by_model, cases.flow, cases.sun, envs.dynamic_pressure, p_s, ref, sc.length)
    if "force_aero" in standard_error:
        from .models import tpmc

        standard_error.update(tpmc.coefficient_errors(standard_error, envs.dynamic_pressure * ref, sc.length))
    return Result(by_model, ref, sc.length, area, coefficients, cases, list(sc.warnings), elements, lit_fraction, ref_source,
                  standard_error)


def _evaluate_per_pose(sc, envs: Environments, cases: Cases, models, gas_surface, keep, progress, tracing) -> Result:
    """`evaluate` of a spacecraft with hinges: each set of cases sharing the hinge angles is
    evaluated on the geometry moved to them (`articulation.posed`)."""
    from . import articulation

    angles = sc.articulation.angles(cases)
    poses, inverse = np.unique(angles, axis=0, return_inverse=True)
    index = [np.flatnonzero(inverse.ravel() == k) for k in range(len(poses))]
    results = [evaluate(articulation.posed(sc, pose), envs.take(idx), cases[idx], models, gas_surface, keep, progress, tracing)
               for pose, idx in zip(poses, index)]
    result = _merge(results, index, cases)
    result.hinge_angles = {name: angles[:, k] for k, name in enumerate(sc.articulation.names)}
    return result


def _merge(results: list[Result], index: list[np.ndarray], cases: Cases) -> Result:
    """One `Result` of `cases` from results of the subsets `index` of them."""
    if len(results) == 1:
        results[0].cases = cases
        return results[0]
    order = np.argsort(np.concatenate(index))
    join = lambda arrays: np.concatenate(arrays)[order]
    first = results[0]
    by_model = {
        m: Loads(*(join([getattr(r.by_model[m], f) for r in results]) for f in ("force", "torque", "panel_force", "panel_torque")), first.by_model[m].groups)
        for m in first.by_model
    }
    pick = lambda name: {k: join([getattr(r, name)[k] for r in results]) for k in getattr(first, name)}
    elements = {k: ElementLoads(join([r.elements[k].force for r in results]), join([r.elements[k].moment for r in results])) for k in first.elements}
    ref = join([r.reference_area for r in results])
    return Result(by_model, ref, first.reference_length, pick("projected_area"),
                  pick("coefficients"), cases, first.warnings, elements, pick("lit_fraction"), first.reference_area_source,
                  pick("standard_error"))


def _evaluate(sc: Spacecraft, envs: Environments, cases: Cases, models: list[str], gas_surface: str, keep: bool,
              tracing: TraceSettings):
    s, vis = sc.surface, sc.visibility
    standard_error: dict[str, np.ndarray] = {}
    by_model: dict[str, Loads] = {}
    area: dict[str, np.ndarray] = {}
    elements: dict[str, ElementLoads] = {}
    fractions: dict[str, np.ndarray] = {}

    def add(name: str, loads: SurfaceLoads, extra: ElementLoads | None = None) -> None:
        """Store a model's loads: its surface loads plus, if given, per-element loads (m, n, 3) traced beyond them."""
        by_model[name] = sc.total(loads)
        if extra is not None:
            by_model[name] = by_model[name] + total(extra, sc.group_sums, sc.center_of_mass)
        if keep:
            kept = loads.elements(s.normals, s.centroids)
            elements[name] = kept if extra is None else kept + extra

    # The default Sun direction is the flow's: the SRP reuses the flow's rays rather than cast them
    # again, and the bounce tracing starts from the Sun rays' results (`keep_free`).
    same = "aero" in models and np.array_equal(cases.sun, cases.flow)
    bounced = "srp" in models and tracing.bounces > 1
    # Bounced light draws by its direction to 12 decimals (`raytrace.keyed`) and runs on it, and so does the flow
    # whose rays are the Sun's: the single-bounce models keep the directions as given.
    sun_dir = keyed(cases.sun) if bounced else cases.sun
    flow_dir = sun_dir if same else cases.flow
    # The elements whose rays miss the box in front of their face lit without a ray, where molecules or bounces are
    # traced or the rays are many (`Spacecraft.lit_filter`): the same lit fractions, 2-2.5x faster on the bundled meshes.
    let_go = lambda directions, traced: sc.lit_filter(len(directions), vis.samples, traced)
    if "aero" in models:
        lit = vis.lit(flow_dir, keep_free=same and bounced,
                      let_go=let_go(flow_dir, tracing.aero_method == "tpmc" or (same and bounced)))
        area["flow"] = lit.projected_area(s.areas)
        if keep:
            fractions["flow"] = lit.fraction
        model = gas_surface_model(gas_surface)
        # One gas-surface evaluation per distinct free stream, over all the cases that see it.
        parts = []
        for k, stream in enumerate(envs.streams):
            rows = np.flatnonzero(envs.stream_index == k)
            if tracing.aero_method == "tpmc":
                from .models import tpmc  # test molecules (numba) only when asked for

                traced = tpmc.evaluate(sc.tracer, sc.material, flow_dir[rows], stream, tracing, sc.center_of_mass, gas_surface)
                parts.append((rows, total(traced.elements, sc.group_sums, sc.center_of_mass), traced.elements))
                for name, v in traced.standard_error.items():
                    standard_error.setdefault(name, np.zeros((len(cases),) + v.shape[1:], v.dtype))[rows] = v
                continue
            sub = lit if len(envs.streams) == 1 else lit.rows(rows)
            loads = aero.surface_loads(s.areas, s.centroids, sc.material, sub, flow_dir[rows], stream, model, sc.threads)
            parts.append((rows, sc.total(loads), loads.elements(s.normals, s.centroids) if keep else None))
        by_model["aero"] = _scatter([(rows, total) for rows, total, _ in parts], len(cases))
        if keep:
            elements["aero"] = _scatter_elements([(rows, kept) for rows, _, kept in parts], len(cases))
    if "srp" in models:
        sun = lit if same else vis.lit(sun_dir, keep_free=bounced, let_go=let_go(sun_dir, bounced))
        area["sun"] = sun.projected_area(s.areas)
        if keep:
            fractions["sun"] = sun.fraction
        pressure = envs.eclipsed_solar_pressure * envs.visible_sun(cases.nadir, cases.sun)
        primary = radiation.surface_loads(s.areas, s.centroids, sc.material, sun, sun_dir, pressure)
        if bounced:
            from .models import bounces

            pressure = np.broadcast_to(pressure, (len(cases),))
            add("srp", primary, bounces.secondary_loads(sc.tracer, s.normals, s.areas, sc.material, sun_dir, pressure, tracing,
                                                        lit=sun)[0])
        else:
            add("srp", primary)
    if "albedo" in models or "earth_ir" in models:
        from .models import earth

        # The Earth cap's geometry depends on the radius: one pass per distinct altitude.
        parts = []
        for _, rows in envs.groups("altitude", "earth_elements"):
            parts.append((rows, earth.loads(sc, envs.take(rows), cases.nadir[rows], cases.sun[rows], models, keep, tracing)))
        for name in parts[0][1]:
            by_model[name] = _scatter([(rows, out[name][0]) for rows, out in parts], len(cases))
            if keep:
                elements[name] = _scatter_elements([(rows, out[name][1]) for rows, out in parts], len(cases))
    if "gravity_gradient" in models:
        if sc.inertia is None:
            raise DisturbError("models.gravity_gradient needs the inertia: set spacecraft.inertia")
        from .models.gravity import gravity_gradient_torque

        # A body torque: no force, and no share per panel.
        gg = zero(s.group_names, (len(cases),))
        gg.torque = gravity_gradient_torque(-cases.nadir, envs.radius, sc.inertia, envs[0].mu)
        by_model["gravity_gradient"] = gg
    return by_model, area, elements, fractions, standard_error


def _standard_error_dict(standard_error: dict[str, np.ndarray], i: int) -> dict:
    """The JSON `"standard_error"` (and `"molecules"`) of attitude `i`, when there are Monte Carlo results."""
    if not standard_error:
        return {}
    finite = lambda x: float(x) if np.isfinite(x) else None  # a vacuum's undefined coefficients: null
    value = lambda v: [finite(x) for x in v[i]] if v.ndim > 1 else finite(v[i])
    return {
        "aero_method": "tpmc",
        "molecules": int(standard_error["molecules"][i]),
        "standard_error": {k: value(v) for k, v in standard_error.items() if k != "molecules"},
    }


def _scatter(parts: list[tuple[np.ndarray, Loads]], m: int) -> Loads:
    """The loads of m cases from the loads of the row subsets in `parts`."""
    if len(parts) == 1 and len(parts[0][0]) == m:
        return parts[0][1]
    first = parts[0][1]
    out = Loads(*(np.zeros((m,) + getattr(first, f).shape[1:]) for f in ("force", "torque", "panel_force", "panel_torque")), first.groups)
    for rows, loads in parts:
        for f in ("force", "torque", "panel_force", "panel_torque"):
            getattr(out, f)[rows] = getattr(loads, f)
    return out


def _scatter_elements(parts: list[tuple[np.ndarray, ElementLoads]], m: int) -> ElementLoads:
    if len(parts) == 1 and len(parts[0][0]) == m:
        return parts[0][1]
    force = np.zeros((m,) + parts[0][1].force.shape[1:])
    moment = np.zeros_like(force)
    for rows, kept in parts:
        force[rows], moment[rows] = kept.force, kept.moment
    return ElementLoads(force, moment)


def _concat(parts: list[Loads]) -> Loads:
    if len(parts) == 1:
        return parts[0]
    return Loads(
        np.concatenate([p.force for p in parts]),
        np.concatenate([p.torque for p in parts]),
        np.concatenate([p.panel_force for p in parts]),
        np.concatenate([p.panel_torque for p in parts]),
        parts[0].groups,
    )
