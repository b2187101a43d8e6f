"""Lookup tables: an attitude sweep evaluated into a labelled xarray Dataset; writers, readers, interpolation.

A table holds, for every attitude of a `Sweep` (and every value of optional environment
axes), each enabled model's force and torque, the coefficients, the projected areas and the
body-frame source directions. Layout:

- Dimensions: the environment axes first (named by their dotted configuration key, e.g.
  "environment.altitude_km"), then the sweep axes ("aoa", "aos" | "direction" |
  "euler1".."euler3" | "attitude"), then "axis" (x, y, z) for vectors.
- `force_<model>` (N) and `torque_<model>` (N m, about the centre of mass), body frame, at
  the configured environment.
- `force_<model>_norm`, `torque_<model>_norm`: the same divided by the model's scale, so a
  simulator multiplies by the current value: aero by the dynamic pressure `q = rho v^2 / 2`
  (m^2, m^3); srp, albedo and earth_ir by the solar pressure at the spacecraft
  `p_s = S / c` (m^2, m^3; the SRP at 1 AU is `norm * solar_pressure_1au`); the gravity-
  gradient torque by `3 mu / R^3` (kg m^2). A surface emitting at a fixed wall temperature
  (`reemission = "temperature"`) adds a part that does not scale with `p_s`: its
  normalised SRP is exact at the configured Sun distance only.
- Coefficients as `evaluate` names them (CD, CL, Cmx, Cmy, Cmz, CR, ...), `reference_area`,
  `projected_area_flow`, `projected_area_sun` (m^2), `flow_B`, `sun_B`, `nadir_B`.
- Environment scalars (`dynamic_pressure`, `solar_pressure`, `solar_pressure_1au`,
  `density`, `speed`, `temperature`, `speed_ratio`, `gravity_gradient_scale`) and
  `center_of_mass`.
- Attributes: conventions (the `attitude` module's), mesh SHA-256, the full validated
  configuration as JSON, the tool version, the creation time.

Writers by extension (`disturb.table_files`): `.nc` CF-1.10 NetCDF (h5netcdf; dotted
axis names stored with "_", string labels as auxiliary coordinates), `.csv` one row per
attitude (and environment point), one column per value with its units in the header, its
metadata in the sidecar `OUT.csv.json` that lets `open_table` rebuild the Dataset exactly,
`.xml` Basilisk's radiation-pressure lookup (`srp_values` with
`sHatBValues`/`forceBValues`/`torqueBValues`, read by Basilisk's `parseSRPLookup.py`): the
Sun direction, and the SRP force and torque at 1 AU, the torque about the body-frame origin
(Basilisk's point B), not the centre of mass; repeated directions written once.
Every file is written to a temporary file in the same folder and then renamed.

Execution: attitudes are evaluated in chunks, each chunk one `evaluate` call (all its
directions cast through the one Embree scene). Locally the chunks run in turn, each using
every core; with a dask.distributed client they run as tasks, the mesh files shipped once
per worker (`Client.scatter(..., broadcast=True)`) and the Spacecraft built once per worker
process. Finished chunks are kept in `OUT.partial/` so an interrupted sweep resumes.
"""

from __future__ import annotations

import fcntl
import hashlib
import itertools
import json
import logging
import os
import signal
import tempfile
import threading
import xml.etree.ElementTree as ET
import zipfile
from concurrent.futures import ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import xarray as xr
from scipy.interpolate import RegularGridInterpolator
from scipy.sparse.linalg import spsolve

from . import __version__, articulation, attitude, table_files
from .analysis import BATCH_ELEMENTS, Cases, coefficient_values, enabled_models, evaluate
from .attitude import Sweep
from .config import Config, apply_overrides, from_dict
from .environment import SPEED_OF_LIGHT, Environment, from_config, gas_surface_report
from .errors import DisturbError
from .files import atomic_path, check_writable
from .models import tpmc
from .raytrace import TraceSettings
from .spacecraft import Spacecraft, build_spacecraft
from .vectors import unit

FORMATS = {".nc": "NetCDF", ".csv": "CSV (with its PATH.json sidecar)", ".xml": "Basilisk SRP lookup XML"}
# "deg" in tables written before the UDUNITS spelling "degree".
ANGLE_UNITS = ("degree", "deg")
AXIS = ("x", "y", "z")
# The environment scalar each model's loads are divided by in the `*_norm` variables.
NORMALISERS = {
    "aero": "dynamic_pressure",
    "srp": "solar_pressure",
    "albedo": "solar_pressure",
    "earth_ir": "solar_pressure",
    "gravity_gradient": "gravity_gradient_scale",
}
# Units of force / scale and torque / scale.
NORM_UNITS = {"dynamic_pressure": ("m2", "m3"), "solar_pressure": ("m2", "m3"), "gravity_gradient_scale": ("kg m", "kg m2")}
SCALAR_UNITS = {
    "dynamic_pressure": ("Pa", "q = rho v^2 / 2"),
    "solar_pressure": ("Pa", "p_s = S / c at the spacecraft's Sun distance, no eclipse"),
    "solar_pressure_1au": ("Pa", "p_s = S0 / c at 1 AU"),
    "density": ("kg m-3", "free-stream density"),
    "speed": ("m s-1", "speed relative to the atmosphere"),
    "temperature": ("K", "free-stream kinetic temperature"),
    "speed_ratio": ("1", "molecular speed ratio s = v / sqrt(2 k T / m)"),
    "gravity_gradient_scale": ("s-2", "3 mu / R^3"),
}
# The environment scale whose zero leaves a coefficient undefined, by its first two letters.
COEFFICIENT_SCALES = {"CD": "dynamic_pressure", "CL": "dynamic_pressure", "Cm": "dynamic_pressure", "CR": "solar_pressure"}
CONVENTIONS = (
    "Forces in N and torques in N m about the centre of mass, body frame (the mesh frame in metres). "
    "*_norm variables are divided by the variable named in their normalised_by attribute. "
    "flow_B: unit velocity relative to the atmosphere; sun_B: unit direction to the Sun; nadir_B: unit nadir; "
    "all body frame. Angles in degrees."
)
ATTITUDE_CONVENTIONS = (
    "The reference frame has +x along the velocity relative to the atmosphere, +z towards nadir and +y completing "
    "the right-handed set. An attitude is the direction-cosine matrix C that maps reference-frame components to "
    "body-frame components (v_B = C v_R, Basilisk's [BN]): the flow source direction in the body frame is C e_x and "
    "the nadir C e_z. Angles of attack and sideslip give C e_x = (cos aoa cos aos, sin aos, sin aoa cos aos). "
    "Quaternions (scalar first) and Euler angles (the stated sequence) are the rotation carrying the reference axes "
    "onto the body axes; C is its transpose."
)


@dataclass(frozen=True)
class Source:
    """Where a chunk's spacecraft comes from.

    Locally `files` is None and the configuration's own paths are used. For a cluster the
    mesh (and the OBJ's material libraries) travel as bytes, `files` maps each relative
    path to its content, and a worker writes them once to a folder named by `digest`.
    """

    digest: str
    files: dict[str, bytes] | None = None


# Chunks evaluated at once locally (each already casts its rays on every core).
LOCAL_CHUNKS = 2
# In OUT.partial/: held locked (and naming its process) while a sweep writes OUT.
LOCK_FILE = "lock"
# Spacecraft built in this process, by configuration key: a worker builds each once.
_SPACECRAFT: dict[str, Spacecraft] = {}
_LOCK = threading.Lock()
_CACHED = 4


def mesh_files(config: Config) -> dict[str, bytes]:
    """The mesh file and, for OBJ, the material libraries it names, by path relative to the mesh's folder."""
    path = config.mesh_path
    if not path.is_file():
        raise DisturbError(f"{config.where('spacecraft.mesh')}: mesh file {path} not found")
    files = {path.name: path.read_bytes()}
    if path.suffix.lower() == ".obj":
        for line in files[path.name].decode("utf-8", "replace").splitlines():
            if line.startswith("mtllib"):
                for name in line.split()[1:]:
                    lib = path.parent / name
                    if lib.is_file() and not Path(name).is_absolute() and ".." not in Path(name).parts:
                        files[name] = lib.read_bytes()
    return files


def files_digest(files: dict[str, bytes]) -> str:
    """SHA-256 over the names and contents of `files` (the key of a shipped mesh)."""
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    return h.hexdigest()


def _spacecraft_key(data: dict, digest: str) -> str:
    relevant = {k: data[k] for k in ("spacecraft", "materials", "groups", "visibility")}
    relevant["spacecraft"] = {**relevant["spacecraft"], "mesh": digest}
    # A hinge angle axis moves parts of one spacecraft rather than making new ones.
    relevant["groups"] = articulation.geometry_key(relevant["groups"])
    return hashlib.sha256(json.dumps(relevant, sort_keys=True).encode()).hexdigest()


def _materialise(source: Source, data: dict, path: Path | None) -> Config:
    """The configuration for a chunk: as given locally, or pointing at the shipped mesh files."""
    if source.files is None:
        return Config(data, path)
    folder = Path(tempfile.gettempdir()) / f"disturb-mesh-{source.digest[:16]}"
    for name, content in source.files.items():
        target = folder / name
        if not target.is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(target) as tmp:
                tmp.write_bytes(content)
    mesh = Path(data["spacecraft"]["mesh"]).name
    return Config({**data, "spacecraft": {**data["spacecraft"], "mesh": mesh}}, folder / "config.toml")


def cached_spacecraft(config: Config, digest: str) -> Spacecraft:
    """The Spacecraft of `config`, built once per process for each mesh and geometry settings."""
    key = _spacecraft_key(config.data, digest)
    with _LOCK:
        if key not in _SPACECRAFT:
            sc = build_spacecraft(config)
            sc.visibility  # build the Embree scene now, under the lock
            while len(_SPACECRAFT) >= _CACHED:
                _SPACECRAFT.pop(next(iter(_SPACECRAFT)))
            _SPACECRAFT[key] = sc
        return _SPACECRAFT[key]


def run_chunk(source: Source, data: dict, path: str | None, flow: np.ndarray, sun: np.ndarray, nadir: np.ndarray) -> dict[str, np.ndarray]:
    """Evaluate one chunk of attitudes: the task a local loop or a Dask worker runs.

    Returns per-attitude arrays: `force_<model>`, `torque_<model>` (m, 3),
    `projected_area_<source>` and `hinge_angle_<group>` (m,); the coefficients are made from
    them for the whole table.
    """
    config = _materialise(source, data, Path(path) if path else None)
    sc = articulation.with_angles(cached_spacecraft(config, source.digest), config)
    env = from_config(config)
    result = evaluate(sc, env, Cases(flow, sun, nadir), enabled_models(config), config["models"]["gas_surface"],
                      tracing=TraceSettings.from_config(config))
    out: dict[str, np.ndarray] = {}
    for name, loads in result.by_model.items():
        out[f"force_{name}"] = loads.force
        out[f"torque_{name}"] = loads.torque
    for name, area in result.projected_area.items():
        out[f"projected_area_{name}"] = area
    # TPMC: standard errors of the loads as `<variable>_se` (of the coefficients: `_add_coefficients`), molecules per attitude.
    out.update({("tpmc_molecules" if k == "molecules" else f"{k}_se"): v for k, v in result.standard_error.items()
                if k[:2] not in COEFFICIENT_SCALES})
    for name, angles in result.hinge_angles.items():
        out[f"hinge_angle_{name}"] = angles
    return out


def environment_scalars(env: Environment) -> dict[str, float]:
    """The scales a simulator multiplies the normalised loads by, and the free stream."""
    s = env.stream
    return {
        "dynamic_pressure": s.dynamic_pressure,
        "solar_pressure": env.sunlight_flux / SPEED_OF_LIGHT,
        "solar_pressure_1au": env.solar_flux_1au / SPEED_OF_LIGHT,
        "density": s.density,
        "speed": s.speed,
        "temperature": s.temperature,
        "speed_ratio": float(s.speed_ratio),
        "gravity_gradient_scale": 3.0 * env.mu / env.radius**3,
    }


def default_chunk(elements: int) -> int:
    """Attitudes per chunk: one `evaluate` batch of a large mesh, at most 512 for a small one."""
    return int(np.clip(BATCH_ELEMENTS // max(elements, 1), 16, 512))


def check_output(path: str | Path, models: list[str], fixed_sun: bool, axes: dict | None = None) -> Path:
    """Fail before a sweep that could not be written to `path`."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        supported = ", ".join(f"{k} ({v})" for k, v in FORMATS.items())
        raise DisturbError(f"{path}: unknown table format {path.suffix or '(no extension)'!r}; supported: {supported}")
    check_writable(path)
    if suffix == ".xml":
        if "srp" not in models:
            raise DisturbError(f"{path}: a Basilisk SRP lookup needs models.srp = true")
        if fixed_sun:
            raise DisturbError(f"{path}: a Basilisk SRP lookup needs the Sun to follow the sweep (drop --sun and environment.sun)")
        if axes:
            raise DisturbError(f"{path}: a Basilisk SRP lookup holds one environment (drop the environment axes)")
    return path


def build_table(
    config: Config,
    sweep: Sweep,
    sun: np.ndarray | None = None,
    axes: dict[str, list] | None = None,
    chunk: int | None = None,
    client=None,
    partial: str | Path | None = None,
    progress: bool = False,
    description: str = "",
    out: str | Path | None = None,
) -> xr.Dataset:
    """Evaluate every attitude of `sweep` into a lookup table.

    Parameters
    ----------
    config : Config
        The validated configuration (its mesh, models and environment).
    sweep : Sweep
        The attitudes.
    sun : (3,) array, optional
        A fixed Sun direction, body frame. Default `environment.sun`, else the Sun is the
        sweep's source direction (sun_B = flow_B): one sweep drives aero and radiation.
    axes : dict, optional
        Environment axes: dotted configuration key -> list of values (e.g.
        {"environment.altitude_km": [300, 400]}); every combination is evaluated.
    chunk : int, optional
        Attitudes per task; default `default_chunk`.
    client : dask.distributed.Client, optional
        Run the chunks on this cluster; default: locally, in this process.
    partial : path, optional
        Folder for finished chunks, reused by a re-run of the same configuration and sweep,
        and locked while this sweep runs (a second sweep onto it is an error). A damaged
        chunk file in it is computed again.
    progress : bool
        Show a progress bar on stderr.
    description : str
        How the sweep was asked for (stored in the attributes).
    out : path, optional
        Write the table there (`write_table`) before the lock is released, then remove `partial`.
    """
    axes = {k: list(v) for k, v in (axes or {}).items()}
    for key, values in axes.items():
        if not values:
            raise DisturbError(f"environment axis {key}: no values")
        if key in sweep.dims or key == "axis":
            raise DisturbError(f"environment axis {key}: clashes with a sweep axis")
        if key.startswith("models."):
            raise DisturbError(f"environment axis {key}: the models cannot vary within one table")
        articulation.check_axis(config, key)
    jobs = [
        from_dict(apply_overrides(config.data, [f"{k}={_toml(v)}" for k, v in zip(axes, combo)]), config.path)
        for combo in itertools.product(*axes.values())
    ]
    models = enabled_models(config)
    if not models:
        raise DisturbError("no model is enabled: set at least one of models.aero, models.srp, ...")

    dcm = sweep.flat_dcm
    # Contiguous, as a cluster receives them: numpy's reductions may round a strided view
    # differently in the last bit, and local and cluster tables must agree exactly.
    flow = np.ascontiguousarray(attitude.flow_direction(dcm))
    nadir = np.ascontiguousarray(attitude.nadir_direction(dcm))
    if sun is None and config["environment"]["sun"] is not None:
        sun = config["environment"]["sun"]
    fixed_sun = sun is not None
    sun_b = np.broadcast_to(unit(sun, "the Sun direction"), flow.shape).copy() if fixed_sun else flow.copy()

    files = mesh_files(config)
    digest = files_digest(files)
    # On a cluster the workers cast the rays: here only the geometry is needed (CoM, length).
    sc = cached_spacecraft(config, digest) if client is None else build_spacecraft(config)
    chunk = chunk or default_chunk(len(sc))
    if chunk < 1:
        raise DisturbError(f"--chunk {chunk}: expected a positive number of attitudes")
    m = len(dcm)
    tasks = [(j, a) for j in range(len(jobs)) for a in range(0, m, chunk)]
    rows = lambda a: min(chunk, m - a)

    key = hashlib.sha256(json.dumps([__version__, digest, chunk, [j.data for j in jobs]], sort_keys=True).encode())
    for array in (flow, sun_b, nadir):
        key.update(np.ascontiguousarray(array).tobytes())
    store = _ChunkStore(Path(partial), key.hexdigest()) if partial else None
    try:
        results: dict[tuple[int, int], dict[str, np.ndarray]] = {}
        damaged = 0
        for t in tasks:
            if store and store.has(t):
                loaded = store.load(t, rows(t[1]))
                if loaded is None:
                    damaged += 1
                else:
                    results[t] = loaded
        done = len(results)

        def finish(task: tuple[int, int], chunk_out: dict[str, np.ndarray]) -> None:
            results[task] = chunk_out
            if store:
                store.save(task, chunk_out)
            bar.advance(rows(task[1]))

        todo = [t for t in tasks if t not in results]
        with _progress(progress, m * len(jobs), sum(rows(a) for _, a in results)) as bar:
            if done:
                bar.note(f"resuming: {done} of {len(tasks)} chunks already in {partial}")
            if damaged:
                bar.note(f"{damaged} damaged chunk files in {partial} are computed again")
            if client is None:
                source = Source(digest)
                run = lambda j, a: run_chunk(source, jobs[j].data, _str(jobs[j].path), flow[a : a + chunk], sun_b[a : a + chunk], nadir[a : a + chunk])
                _run_locally(run, todo, finish)
            else:
                _run_on_cluster(client, Source(digest, files), jobs, todo, chunk, flow, sun_b, nadir, finish)

        envs = [from_config(j) for j in jobs]
        table = _assemble(sweep, axes, envs, tasks, results, m, flow, sun_b, nadir, sc)
        table.attrs.update(_attributes(config, sweep, models, fixed_sun, sun_b, files, digest, description, sc))
        if out is not None:
            write_table(table, out)
            if store:
                store.discard()
        return table
    finally:
        if store:
            store.close()


def partial_folder(out: str | Path) -> Path:
    """Where the finished chunks of a sweep writing `out` are kept: `OUT.partial/`."""
    out = Path(out)
    return out.with_name(out.name + ".partial")


def sweep_to_file(
    config: Config, sweep: Sweep, out: str | Path, sun: np.ndarray | None = None, axes: dict | None = None,
    resume: bool = True, **kwargs,
) -> xr.Dataset:
    """`build_table` and `write_table` in one: chunks kept in `OUT.partial/` until the file is written.

    Re-running after an interruption with the same configuration and sweep reuses the
    finished chunks; the folder is removed once `out` is written. Other keyword arguments
    go to `build_table`.
    """
    fixed_sun = sun is not None or config["environment"]["sun"] is not None
    out = check_output(out, enabled_models(config), fixed_sun, axes)
    folder = partial_folder(out) if resume else None
    return build_table(config, sweep, sun=sun, axes=axes, partial=folder, out=out, **kwargs)


def _run_locally(run: Callable, todo: list[tuple[int, int]], finish: Callable) -> None:
    """Chunks in `LOCAL_CHUNKS` threads: one chunk's element arithmetic (numpy, without the
    GIL) overlaps another's Embree rays; each chunk's numbers do not depend on the others."""
    if LOCAL_CHUNKS == 1 or len(todo) == 1:
        for task in todo:
            finish(task, run(*task))
        return
    pool = ThreadPoolExecutor(LOCAL_CHUNKS)
    try:
        futures = {pool.submit(run, *task): task for task in todo}
        for future in as_completed(futures):
            finish(futures[future], future.result())
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_on_cluster(client, source: Source, jobs: list[Config], todo, chunk: int, flow, sun, nadir, finish) -> None:
    from distributed import as_completed

    # The mesh bytes go to every worker once; tasks refer to them by this future.
    shipped = client.scatter(source, broadcast=True)
    futures = {}
    for j, a in todo:
        b = a + chunk
        future = client.submit(run_chunk, shipped, jobs[j].data, None, flow[a:b], sun[a:b], nadir[a:b], pure=False)
        futures[future] = (j, a)
    try:
        for future in as_completed(futures):
            finish(futures[future], future.result())
    finally:
        client.cancel(list(futures))


def _assemble(sweep, axes, envs, tasks, results, m, flow, sun, nadir, sc) -> xr.Dataset:
    env_dims = tuple(axes)
    env_shape = tuple(len(v) for v in axes.values())
    names = [n for n in results[tasks[0]] if n.startswith(("force_", "torque_", "projected_area_", "drag_", "lift_", "tpmc_", "hinge_angle_"))]
    data_vars: dict[str, xr.Variable] = {}
    for name in names:
        trailing = results[tasks[0]][name].shape[1:]
        array = np.empty((len(envs), m) + trailing)
        for j, a in tasks:
            part = results[(j, a)][name]
            array[j, a : a + len(part)] = part
        array = array.reshape(env_shape + sweep.shape + trailing)
        dims = env_dims + sweep.dims + (("axis",) if trailing else ())
        data_vars[name] = xr.Variable(dims, array, _variable_attrs(name))

    scalars = {k: np.array([environment_scalars(e)[k] for e in envs]).reshape(env_shape) for k in SCALAR_UNITS}
    for name, values in scalars.items():
        units, meaning = SCALAR_UNITS[name]
        data_vars[name] = xr.Variable(env_dims, values, {"units": units, "long_name": meaning})
    for model, scale in NORMALISERS.items():
        if f"force_{model}" not in data_vars:
            continue
        factor = scalars[scale].reshape(env_shape + (1,) * (len(sweep.dims) + 1))
        for kind in ("force", "torque"):
            raw = data_vars[f"{kind}_{model}"]
            attrs = _variable_attrs(f"{kind}_{model}_norm", model, scale)
            with np.errstate(divide="ignore", invalid="ignore"):
                data_vars[f"{kind}_{model}_norm"] = xr.Variable(raw.dims, raw.values / factor, attrs)

    _add_coefficients(data_vars, scalars, env_shape, sweep, flow, sun, sc)
    vec = sweep.dims + ("axis",)
    for name, values, meaning in (("flow_B", flow, "velocity relative to the atmosphere"),
                                  ("sun_B", sun, "direction to the Sun"), ("nadir_B", nadir, "nadir")):
        data_vars[name] = xr.Variable(vec, values.reshape(sweep.shape + (3,)), {"units": "1", "long_name": f"unit {meaning}, body frame"})
    data_vars["center_of_mass"] = xr.Variable(("axis",), np.asarray(sc.center_of_mass, float), {"units": "m", "long_name": "centre of mass, body frame"})

    coords: dict[str, xr.Variable] = {"axis": xr.Variable(("axis",), list(AXIS))}
    for key, values in axes.items():
        coords[key] = xr.Variable((key,), np.asarray(values, dtype=float), {"long_name": f"configuration value {key}"})
    for name, (dims, values) in sweep.coords.items():
        coords[name] = xr.Variable(dims, values, _coord_attrs(name, sweep))
    for dim in sweep.dims:
        if dim not in coords:
            coords[dim] = xr.Variable((dim,), np.arange(sweep.shape[sweep.dims.index(dim)]), {"long_name": f"{dim} index"})
    return xr.Dataset(data_vars, coords)


def table_reference_area(sc: Spacecraft, projected: dict[str, np.ndarray]) -> tuple[float, str]:
    """One reference area for every attitude of a table, so its coefficients interpolate.

    The configured `spacecraft.reference_area`, else the largest projected area along the
    flow over the table's attitudes (towards the Sun without aero). NaN without either model.
    """
    if sc.reference_area:
        return float(sc.reference_area), "spacecraft.reference_area"
    for key in ("flow", "sun"):
        if key in projected:
            return float(np.max(projected[key])), f"largest projected area along the {key} over the table's attitudes"
    return float("nan"), "none"


def _add_coefficients(data_vars: dict, scalars: dict, env_shape: tuple, sweep: Sweep, flow, sun, sc: Spacecraft) -> None:
    """The coefficients of the whole table with its one reference area (`table_reference_area`)."""
    projected = {k[15:]: data_vars[k].values for k in data_vars if k.startswith("projected_area_")}
    area, source = table_reference_area(sc, projected)
    if not np.isfinite(area):
        return
    dims = tuple(data_vars[next(k for k in data_vars if k.startswith("force_"))].dims)
    lead = (1,) * len(sweep.dims)
    loads = {m: _Loads(data_vars[f"force_{m}"].values, data_vars[f"torque_{m}"].values)
             for m in ("aero", "srp") if f"force_{m}" in data_vars}
    shape = sweep.shape + (3,)
    scale = lambda name: scalars[name].reshape(env_shape + lead)
    values = coefficient_values(loads, flow.reshape(shape), sun.reshape(shape), scale("dynamic_pressure"),
                                scale("solar_pressure"), area, sc.length)
    if "drag_aero_se" in data_vars:  # TPMC
        errors = {k: data_vars[f"{k}_aero_se"].values for k in ("drag", "lift", "torque")}
        errors = {f"{k}_aero": v for k, v in errors.items()}
        values.update({f"{k}_se": v for k, v in
                       tpmc.coefficient_errors(errors, scale("dynamic_pressure") * area, sc.length).items()})
    for name, v in values.items():
        attrs = _variable_attrs(name)
        attrs["undefined_where"] = f"{COEFFICIENT_SCALES[name[:2]]} = 0"
        data_vars[name] = xr.Variable(dims[:-1], v, attrs)
    data_vars["reference_area"] = xr.Variable((), area, {**_variable_attrs("reference_area"), "source": source})


@dataclass
class _Loads:
    force: np.ndarray
    torque: np.ndarray


def _variable_attrs(name: str, model: str | None = None, scale: str | None = None) -> dict[str, str]:
    if name.endswith("_norm"):
        kind = name.split("_")[0]
        units = NORM_UNITS[scale][kind == "torque"]
        return {"units": units, "normalised_by": scale, "model": model,
                "long_name": f"{model} {kind} / {scale}, body frame" + (", about the centre of mass" if kind == "torque" else "")}
    if name.startswith("force_"):
        return {"units": "N", "model": name[6:], "long_name": f"{name[6:]} force, body frame"}
    if name.startswith("torque_"):
        return {"units": "N m", "model": name[7:], "long_name": f"{name[7:]} torque about the centre of mass, body frame"}
    if name.startswith("projected_area_"):
        return {"units": "m2", "long_name": f"area seen from the {name[15:]} direction, hidden parts excluded"}
    if name == "reference_area":
        return {"units": "m2", "long_name": "reference area of the coefficients"}
    if name.startswith(("drag_", "lift_")):
        return {"units": "N", "model": name[5:], "long_name": f"{name[5:]} {name[:4]} force"}
    if name.endswith("_se"):
        base = _variable_attrs(name[:-3])
        return {**base, "long_name": f"standard error of the {base['long_name']} (TPMC)"}
    if name == "tpmc_molecules":
        return {"units": "1", "long_name": "test molecules traced per attitude (TPMC)"}
    if name.startswith("hinge_angle_"):
        return {"units": "deg", "long_name": f"angle of the hinge of group {name[12:]}, right hand about its axis, 0 = as meshed"}
    return {"units": "1", "long_name": f"coefficient {name}"}


def _coord_attrs(name: str, sweep: Sweep) -> dict[str, str]:
    if name in ("aoa", "aos"):
        what = "angle of attack" if name == "aoa" else "angle of sideslip"
        return {"units": "degree", "long_name": f"{what}: flow_B = (cos aoa cos aos, sin aos, sin aoa cos aos)"}
    if name.startswith("euler"):
        k = int(name[-1])
        return {"units": "degree", "long_name": f"Euler angle {k} about axis {sweep.attrs['euler_sequence'][k - 1]} of the sequence {sweep.attrs['euler_sequence']}"}
    if name.startswith("q"):
        return {"units": "1", "long_name": f"attitude quaternion component {name[1]} (scalar first, reference to body)"}
    return {}


def _attributes(config, sweep, models, fixed_sun, sun, files, digest, description, sc) -> dict[str, str | float]:
    mesh = config.mesh_path
    attrs: dict[str, str | float] = {
        "title": "disturb lookup table",
        "tool": f"disturb {__version__}",
        "created": (created := datetime.now(timezone.utc).isoformat(timespec="seconds")),
        "history": f"{created} made by disturb {__version__} sweep",
        "mesh_file": mesh.name,
        "mesh_sha256": hashlib.sha256(files[mesh.name]).hexdigest(),
        "mesh_files_sha256": digest,
        "config_file": str(config.path.resolve()) if config.path else "",
        "config_json": json.dumps(config.data, sort_keys=True),
        "models": ",".join(models),
        "gas_surface": config["models"]["gas_surface"],
        "aero_method": config["models"]["aero_method"],
        "radiation_bounces": config["radiation"]["bounces"],
        **({"gas_surface_json": json.dumps(gas_surface_report(config, from_config(config), sc.materials))} if "aero" in models else {}),
        "sweep_kind": sweep.kind,
        "sweep_dims": json.dumps(list(sweep.dims)),
        "sweep": description,
        "sun": f"fixed, body frame: {sun[0].tolist()}" if fixed_sun else "the sweep's source direction (sun_B = flow_B)",
        "frame": "body frame: the mesh frame after unit scaling, m",
        "reference_length": float(sc.length),
        "attitude_conventions": ATTITUDE_CONVENTIONS,
        "conventions": CONVENTIONS,
        "warnings": "\n".join(sc.warnings + _eclipse_warning(config)),
    }
    attrs.update({k: str(v) for k, v in sweep.attrs.items()})
    return attrs


# --- writers and readers ------------------------------------------------------------


def _eclipse_warning(config: Config) -> list[str]:
    eclipse = config["environment"].get("eclipse", "none")
    if eclipse == "none":
        return []
    return [f"environment.eclipse = {eclipse!r} is in the table (Sun hidden by the Earth for some attitudes); "
            "tables for simulators are usually made in full Sun (\"none\"), the simulator applying its shadow factor"]


def write_table(table: xr.Dataset, path: str | Path) -> Path:
    """Write `table` atomically, the format chosen by the extension (.nc, .csv, .xml)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        check_output(path, [], False)
    if suffix == ".csv":  # with its sidecar PATH.json
        with atomic_path(table_files.sidecar(path)) as meta, atomic_path(path) as tmp:
            table_files.write_csv(table, tmp, [d for d in table.dims if d != "axis"], meta)
        return path
    writer = {".nc": table_files.write_netcdf, ".xml": _write_basilisk}[suffix]
    with atomic_path(path) as tmp:
        writer(table, tmp)
    return path


def open_table(path: str | Path) -> xr.Dataset:
    """Read a table written by `write_table` (a Basilisk XML gives `sHat_B`, `forceB`, `torqueB` per index)."""
    path = Path(path)
    if not path.is_file():
        raise DisturbError(f"{path}: table not found")
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        check_output(path, [], False)
    try:
        if suffix == ".nc":
            table = table_files.read_netcdf(path)
        elif suffix == ".csv":
            table = table_files.read_csv(path)
        else:
            table = table_files.read_basilisk(path)
    except DisturbError:
        raise
    except (OSError, RuntimeError, ValueError, KeyError, TypeError, ET.ParseError, json.JSONDecodeError) as exc:
        # HDF5 reports a damaged file as RuntimeError or OSError, with its own message.
        raise DisturbError(f"{path}: not a readable {FORMATS[suffix]} table ({type(exc).__name__}: {exc})") from None
    check_complete(table, path)
    return table


def check_complete(table: xr.Dataset, path: str | Path = "table") -> None:
    """Refuse a table with a missing or non-finite value, naming the variable and where it is.

    A coefficient or normalised load may be undefined where its scale is zero (aero in a
    vacuum); nothing else may be.
    """
    for name, var in table.data_vars.items():
        if not np.issubdtype(var.dtype, np.floating):
            continue
        bad = ~np.isfinite(var.values)
        scale = var.attrs.get("normalised_by") or var.attrs.get("undefined_where", " ").split(" ")[0]
        if bad.any() and scale in table:
            zero = (table[scale] == 0).broadcast_like(var).transpose(*var.dims).values
            bad &= ~zero
        if bad.any():
            first = np.argwhere(bad)[0]
            where = ", ".join(f"{d} = {table[d].values[i]:g}" if d in table.coords and table[d].dtype.kind == "f" else f"{d} {i}"
                              for d, i in zip(var.dims, first) if d != "axis")
            raise DisturbError(f"{path}: {name} has {int(bad.sum()):,} missing or non-finite values, the first at {where or 'its only entry'}: "
                               "the table is incomplete or damaged; make it again with disturb sweep")


def _write_basilisk(table: xr.Dataset, path: Path) -> None:
    """Basilisk's radiationPressure lookup: sHat_B, force_B (N) and torque_B (N m about point B) at 1 AU."""
    if "force_srp_norm" not in table:
        raise DisturbError(f"{path}: a Basilisk SRP lookup needs models.srp = true")
    extra = [d for d in table.dims if d not in json.loads(table.attrs["sweep_dims"]) and d != "axis" and table.sizes[d] > 1]
    if extra:
        raise DisturbError(f"{path}: a Basilisk SRP lookup holds one environment (the table varies along {', '.join(extra)})")
    p1 = float(np.ravel(table["solar_pressure_1au"].values)[0])
    force = table["force_srp_norm"].values.reshape(-1, 3) * p1
    # Basilisk applies the torque about the body-frame origin B: T_B = T_cm + r_cm x F.
    com = table["center_of_mass"].values
    torque = (table["torque_srp_norm"].values.reshape(-1, 3) + np.cross(com, table["force_srp_norm"].values.reshape(-1, 3))) * p1
    s_hat = table["sun_B"].values.reshape(-1, 3)
    if len(s_hat) > 1 and np.ptp(s_hat, axis=0).max() < 1e-12:
        raise DisturbError(f"{path}: every row has the same Sun direction; a Basilisk SRP lookup needs the Sun to follow the sweep")
    about = {
        "tool": table.attrs.get("tool", ""),
        "mesh": f"{table.attrs.get('mesh_file', '')} sha256 {table.attrs.get('mesh_sha256', '')}",
        "sweep": table.attrs.get("sweep", ""),
        "centre of mass": f"{com.tolist()} m, body frame (torques are about B, the body-frame origin)",
        "units": "sHat_B unit vector to the Sun, body frame; force_B N; torque_B N m",
        "reference distance": f"1 au (solar pressure {p1:.6g} Pa); Basilisk scales by the inverse square distance",
    }
    found = table_files.write_basilisk(s_hat, force, torque, path, about)
    table.attrs["warnings"] = "\n".join(filter(None, [table.attrs.get("warnings", ""), *found]))


# --- interpolation -------------------------------------------------------------------


class Interpolator:
    """Every variable of a table as a function of some of its axes, set up once.

    Parameters
    ----------
    table : Dataset
        A table from `build_table` or `open_table` over a grid (aoa/aos, sphere, Euler).
    axes : sequence of str
        The axes to interpolate along (e.g. ["aoa", "aos"]); the others stay dimensions.
    method : "linear" or "cubic"
        Tensor-product linear or cubic-spline interpolation (scipy RegularGridInterpolator).

    Angle axes whose grid closes on itself over 360 degrees wrap around (aoa = 190 is
    aoa = -170, and the interpolation near +-180 uses the points on both sides); other
    axes must be queried inside their range. All variables are interpolated by one
    interpolator over their stacked values, so a call costs about the same for one
    variable or all of them: build it once for the many lookups of a simulation.

    Examples
    --------
    >>> at = Interpolator(table, ["aoa", "aos"])
    >>> at(aoa=12.5, aos=3.0)["force_aero"]          # (3,) N, body frame
    """

    def __init__(self, table: xr.Dataset, axes, method: str = "linear") -> None:
        axes = list(axes)
        if method not in ("linear", "cubic"):
            raise DisturbError(f"interpolation method {method!r}: expected linear or cubic")
        scattered = [d for d in ("direction", "attitude") if d in table.dims]
        if scattered:
            raise DisturbError(f"the table's attitudes are a scattered set (axis {scattered[0]!r}); interpolation needs a grid (aoa/aos, --sphere or --euler)")
        if not axes:
            raise DisturbError("give the attitude to look up, e.g. aoa and aos")
        for name in axes:
            if name not in table.dims or name == "axis":
                names = [d for d in table.dims if d != "axis"]
                raise DisturbError(f"the table has no axis {name!r} (axes: {', '.join(names)})")
        self.axes, self.method = axes, method
        self.grids = {name: np.asarray(table[name].values, dtype=float) for name in axes}
        self.periods = {name: _period(x) if table[name].attrs.get("units") in ANGLE_UNITS else None for name, x in self.grids.items()}
        for name, x in self.grids.items():
            if method == "cubic" and 1 < len(x) < 4 and self.periods[name] is None:
                raise DisturbError(f"cubic interpolation needs at least 4 points along {name} (the table has {len(x)})")
        # Variables over every queried axis, stacked along one trailing axis.
        self.kept: dict[str, xr.DataArray] = {}
        self.layout: list[tuple[str, tuple[str, ...], tuple[int, ...], slice]] = []
        blocks, width = [], 0
        for var_name, var in table.data_vars.items():
            if not set(axes) <= set(var.dims) or not np.issubdtype(var.dtype, np.floating):
                self.kept[var_name] = var
                continue
            rest = tuple(d for d in var.dims if d not in axes)
            values = var.transpose(*axes, *rest).values
            shape = values.shape[len(axes):]
            blocks.append(values.reshape(values.shape[: len(axes)] + (-1,)))
            self.layout.append((var_name, rest, shape, slice(width, width + blocks[-1].shape[-1])))
            width += blocks[-1].shape[-1]
        values = np.concatenate(blocks, axis=-1) if blocks else np.zeros(tuple(len(x) for x in self.grids.values()) + (0,))
        grid_x, self._use = [], []
        for k, name in enumerate(axes):
            x, period = self.grids[name], self.periods[name]
            if len(x) == 1:
                values = np.take(values, 0, axis=len(grid_x))
                continue
            if period:
                x, values = _wrap(x, values, period, len(grid_x))
            grid_x.append(x)
            self._use.append(k)
        self._values = values
        # Cubic splines solve for their coefficients; scipy's default solver is iterative with
        # an absolute tolerance, which returned 0 for variables of 1e-8 (SRP torques). A
        # direct solve is exact whatever the magnitude.
        solver = {"solver": spsolve} if method == "cubic" else {}
        self._rgi = RegularGridInterpolator(grid_x, values, method=method, bounds_error=False, fill_value=None, **solver) if grid_x else None

    def __call__(self, **at) -> dict[str, np.ndarray]:
        """Each interpolated variable at the coordinates `at` (numbers or 1-D arrays of one length).

        Returns arrays of shape (points..., remaining dimensions...), e.g. (3,) for one
        point's force.
        """
        queries, points = self._points(at)
        flat = self._rgi(points[:, self._use]) if self._rgi else np.broadcast_to(self._values, (len(points),) + self._values.shape)
        lead = queries[0].shape
        return {name: flat[:, cols].reshape(lead + shape) for name, _, shape, cols in self.layout}

    def _points(self, at: dict) -> tuple[list[np.ndarray], np.ndarray]:
        if set(at) != set(self.axes):
            raise DisturbError(f"give a value for each of {', '.join(self.axes)} (got {', '.join(at) or 'none'})")
        queries = np.broadcast_arrays(*[np.asarray(at[name], dtype=float) for name in self.axes])
        if queries[0].ndim > 1:
            raise DisturbError("interpolate: give each coordinate as a number or a 1-D array")
        points = []
        for name, q in zip(self.axes, queries):
            x, period = self.grids[name], self.periods[name]
            if period is None and len(x) > 1 and not np.all((q >= x[0] - 1e-9) & (q <= x[-1] + 1e-9)):
                raise DisturbError(f"{name} = {q.ravel().tolist()} is outside the table's range [{x[0]:g}, {x[-1]:g}]")
            if len(x) == 1 and not np.allclose(q, x[0]):
                raise DisturbError(f"{name} = {q.ravel().tolist()}: the table has the single value {x[0]:g}")
            points.append(x[0] + np.mod(q - x[0], period) if period else np.clip(q, x[0], x[-1]))
        return queries, np.stack([p.ravel() for p in points], axis=-1)


def interpolate(table: xr.Dataset, aoa=None, aos=None, method: str = "linear", **at) -> xr.Dataset:
    """Every variable of `table` at the given sweep coordinates, interpolated (see `Interpolator`).

    Parameters
    ----------
    table : Dataset
        A table from `build_table` or `open_table` over a grid (aoa/aos, sphere, Euler).
    aoa, aos : float or array, optional
        Angles in degrees (shorthand for `at["aoa"]`, `at["aos"]`).
    method : "linear" or "cubic"
        Tensor-product linear or cubic-spline interpolation.
    **at
        Other axes by name (Euler angles, environment axes: pass `**{"environment.altitude_km": 350}`).
        Axes not given are kept as dimensions of the result.

    Returns
    -------
    Dataset
        Along a "point" dimension when the coordinates are arrays, with the table's
        attributes and each variable's units.
    """
    if aoa is not None:
        at["aoa"] = aoa
    if aos is not None:
        at["aos"] = aos
    interpolator = Interpolator(table, list(at), method)
    values = interpolator(**at)
    queries = np.broadcast_arrays(*[np.asarray(at[name], dtype=float) for name in interpolator.axes])
    point = ("point",) * queries[0].ndim
    out = dict(interpolator.kept)
    for name, rest, _, _ in interpolator.layout:
        out[name] = xr.Variable(point + rest, values[name], table[name].attrs)
    coords = {k: v for k, v in table.coords.items() if not set(v.dims) & set(at)}
    for name, q in zip(interpolator.axes, queries):
        coords[name] = xr.Variable(point, q, table[name].attrs)
    ds = xr.Dataset({name: out[name] for name in table.data_vars}, coords)
    ds.attrs.update(table.attrs)
    return ds


def lookup(table: xr.Dataset, method: str = "linear", **at) -> dict:
    """Interpolated loads at one attitude as a JSON-ready dict.

    Keys: "at" (the coordinates), "by_model" ({model: {"force", "torque", "force_norm",
    "torque_norm"}}), "coefficients", "projected_area", "reference_area", "units"
    ({"<model> <key>": units}).
    """
    point = interpolate(table, method=method, **at)
    left = [d for d in point.dims if d not in ("axis",)]
    if left:
        flags = [f"--{d} VALUE" if d in ("aoa", "aos") else f"--at {d}=VALUE" for d in left]
        raise DisturbError(f"the table also varies along {', '.join(left)}: give {', '.join(flags)}")
    out: dict = {"at": {k: float(v) for k, v in at.items()}, "by_model": {}, "coefficients": {}, "projected_area": {}, "units": {}}
    for name, var in point.data_vars.items():
        # NaN (aero normalised by a zero dynamic pressure) is null in JSON.
        value = np.where(np.isfinite(var.values), var.values, None).tolist() if np.issubdtype(var.dtype, np.floating) else var.values.tolist()
        model = var.attrs.get("model")
        if model and name.startswith(("force_", "torque_")):
            key = name.split("_")[0] + ("_norm" if name.endswith("_norm") else "")
            out["by_model"].setdefault(model, {})[key] = value
            out["units"][f"{model} {key}"] = var.attrs.get("units", "")
        elif name.startswith("projected_area_"):
            out["projected_area"][name[15:]] = value
        elif name == "reference_area":
            out["reference_area"] = value
        elif var.attrs.get("long_name", "").startswith("coefficient"):
            out["coefficients"][name] = value
    return out


@contextmanager
def dask_client(address: str | None):
    """A dask.distributed Client for `address` ("local" starts a LocalCluster), or None."""
    if not address:
        yield None
        return
    from distributed import Client, LocalCluster

    if address == "local":
        # The worker processes inherit an ignored SIGINT: Ctrl-C is the client's to handle,
        # and workers dying of it would fill the terminal with the scheduler's complaints.
        main_thread = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main_thread else None
        try:
            cluster = LocalCluster(threads_per_worker=1, dashboard_address=None)
        finally:
            if main_thread:
                signal.signal(signal.SIGINT, previous)
        client = Client(cluster)
        interrupted = False
        try:
            yield client
        except KeyboardInterrupt:
            # The command ends the processes: a graceful close would only print their shutdown.
            interrupted = True
            logging.disable(logging.CRITICAL)
            raise
        finally:
            if not interrupted:
                client.close()
                cluster.close()
        return
    try:
        client = Client(address, timeout="20s")
    except (OSError, TimeoutError) as exc:
        raise DisturbError(f"--dask {address}: cannot connect to a Dask scheduler ({exc})") from None
    with client:
        yield client


def _period(x: np.ndarray) -> float | None:
    """360 when the uniform grid `x` covers a full turn (with or without its repeated end point)."""
    if len(x) < 3:
        return None
    step = np.diff(x)
    if not np.allclose(step, step[0], rtol=1e-9, atol=1e-9):
        return None
    span = x[-1] - x[0]
    return 360.0 if abs(span + step[0] - 360.0) < 1e-6 or abs(span - 360.0) < 1e-6 else None


def _wrap(x: np.ndarray, values: np.ndarray, period: float, axis: int, pad: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Extend a periodic grid by `pad` points on each side (enough for cubic splines)."""
    if abs(x[-1] - x[0] - period) < 1e-6:  # the end point repeats the first
        x, values = x[:-1], np.take(values, np.arange(len(x) - 1), axis=axis)
    n = len(x)
    index = np.arange(-pad, n + pad)
    xs = x[index % n] + period * np.floor_divide(index, n)
    return xs, np.take(values, index % n, axis=axis)


# --- helpers -------------------------------------------------------------------------


class _ChunkStore:
    """Finished chunks of a sweep in a folder, valid for one configuration and sweep (`key`).

    The store holds an exclusive lock on the folder while it is open: a second sweep onto
    the same output (another configuration, say) would otherwise mix its chunks into this one's.
    """

    def __init__(self, folder: Path, key: str) -> None:
        self.folder = folder
        folder.mkdir(parents=True, exist_ok=True)
        self._lock = open(folder / LOCK_FILE, "a+")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.seek(0)
            holder = self._lock.read().strip() or "unknown"
            self._lock.close()
            out = folder.with_name(folder.name.removesuffix(".partial"))
            raise DisturbError(f"{out}: another sweep (process {holder}) is writing this table; wait for it to finish "
                               "or choose another --out") from None
        self._lock.seek(0)
        self._lock.truncate()
        self._lock.write(str(os.getpid()))
        self._lock.flush()
        stamp = folder / "key"
        if not stamp.is_file() or stamp.read_text() != key:
            _remove_chunks(folder)
        stamp.write_text(key)

    def close(self) -> None:
        self._lock.close()

    def _path(self, task: tuple[int, int]) -> Path:
        return self.folder / f"chunk-{task[0]:05d}-{task[1]:09d}.npz"

    def has(self, task: tuple[int, int]) -> bool:
        return self._path(task).is_file()

    def load(self, task: tuple[int, int], rows: int) -> dict[str, np.ndarray] | None:
        """The chunk's arrays, or None (and the file removed) if it is damaged or not `rows` long."""
        try:
            with np.load(self._path(task)) as f:
                out = {k: f[k] for k in f.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError):
            out = None
        if out is None or not out or any(len(v) != rows for v in out.values()):
            self._path(task).unlink(missing_ok=True)
            return None
        return out

    def save(self, task: tuple[int, int], out: dict[str, np.ndarray]) -> None:
        with atomic_path(self._path(task)) as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, **out)

    def discard(self) -> None:
        """Remove the chunks and the folder (only the files a store writes), then unlock."""
        _remove_chunks(self.folder)
        (self.folder / "key").unlink(missing_ok=True)
        (self.folder / LOCK_FILE).unlink(missing_ok=True)
        self.close()
        try:
            self.folder.rmdir()
        except OSError:
            pass


def _remove_chunks(folder: Path) -> None:
    """Chunk files and the temporary files of chunks whose writing was cut off."""
    for old in [*folder.glob("chunk-*.npz"), *folder.glob(".chunk-*.npz")]:
        old.unlink(missing_ok=True)


class _Bar:
    def __init__(self, progress, task) -> None:
        self.progress, self.task = progress, task

    def advance(self, n: int) -> None:
        if self.progress is not None:
            self.progress.advance(self.task, n)

    def note(self, text: str) -> None:
        if self.progress is not None:
            self.progress.console.print(text)


@contextmanager
def _progress(show: bool, total: int, completed: int) -> Iterator[_Bar]:
    if not show:
        yield _Bar(None, None)
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn
    from rich.text import Text

    class Rate(ProgressColumn):
        def render(self, task) -> Text:
            return Text(f"{task.speed:,.1f} att/s" if task.speed else "- att/s")

    columns = (TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TextColumn("attitudes"), Rate(),
               TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn())
    console = Console(stderr=True)
    # A log file or pipe gets no bar (only its last frame would land there).
    with Progress(*columns, console=console, disable=not console.is_terminal) as progress:
        yield _Bar(progress, progress.add_task("sweep", total=total, completed=completed))


def _toml(value) -> str:
    if isinstance(value, str):
        return value
    return json.dumps(value)


def _str(path: Path | None) -> str | None:
    return str(path) if path else None
