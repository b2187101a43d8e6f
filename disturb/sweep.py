"""Attitude sweeps into lookup tables: chunks, local and Dask runners.

`build_table` evaluates every attitude of a `Sweep` (and every value of optional environment
axes) and assembles the table (`disturb.tables`); `sweep_to_file` also writes it.

Execution: attitudes are evaluated in chunks, each chunk one `evaluate` call (all its
directions cast through the one Embree scene). Locally the chunks run in turn, each using
every core; with a dask.distributed client they run as tasks, the mesh files shipped once
per worker (`Client.scatter(..., broadcast=True)`) and the Spacecraft built once per worker
process (its copy of the shipped `Source` keeps it). Finished chunks are kept in `OUT.partial/`
(`chunk_store.ChunkStore`) so an interrupted sweep resumes.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import signal
import tempfile
import threading
from concurrent.futures import ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import xarray as xr

from . import __version__, articulation, attitude, hinge_config, tables
from .progress import sweep_bar
from .raytrace import TraceSettings
from .analysis import BATCH_ELEMENTS, Cases, enabled_models, evaluate
from .attitude import Sweep
from .chunk_store import ChunkStore
from .config import Config, apply_overrides, from_dict
from .environment import from_config
from .errors import DisturbError
from .files import atomic_path
from .lru_cache import LruCache
from .spacecraft import Spacecraft, build_spacecraft
from .vectors import unit


# TPMC attitudes per chunk: each takes 0.1-1 s (CubeSat, 0.5 % standard error), the panel method's a
# millisecond; 512 of them in one task would leave every worker but one idle.
TPMC_CHUNK = 4


@dataclass(frozen=True)
class Source:
    """Where a chunk's spacecraft comes from, and the spacecraft built from it.

    Locally `files` is None and the configuration's own paths are used. For a cluster the
    mesh (and the OBJ's material libraries) travel as bytes, `files` maps each relative
    path to its content, and a worker writes them once to a folder named by `digest`.
    `built` holds the spacecraft made from it where it is (`spacecraft`): a sweep's own
    source locally, a worker's copy of the scattered one on a cluster, so each is built
    once there and goes when the sweep lets its source go; it does not travel.
    """

    digest: str
    files: dict[str, bytes] | None = None
    built: LruCache = field(default_factory=lambda: LruCache(SPACECRAFT_KEPT), compare=False, repr=False)

    def __reduce__(self):
        return Source, (self.digest, self.files)

    def spacecraft(self, config: Config, built: Spacecraft | None = None) -> Spacecraft:
        """The Spacecraft of `config` (whose mesh this source is), built here once per geometry
        settings; `built`, that spacecraft made already (a bare mesh's, for its header), is kept instead."""
        key = _spacecraft_key(config.data, self.digest)
        with _LOCK:
            sc = self.built.get(key)
            if sc is None:
                sc = built or build_spacecraft(config)
                sc.visibility  # build the Embree scene now, under the lock
                self.built.put(key, sc)
            return sc


# Chunks evaluated at once locally (each already casts its rays on every core).
LOCAL_CHUNKS = 2

# Geometry settings (`_spacecraft_key`) whose spacecraft a source keeps built: a table axis of a
# material or a group setting makes one per value.
SPACECRAFT_KEPT = 4
# Held while a source builds a spacecraft: the chunks run in threads.
_LOCK = threading.Lock()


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
    relevant["groups"] = hinge_config.geometry_key(relevant["groups"])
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


def run_chunk(source: Source, data: dict, path: str | None, flow: np.ndarray, sun: np.ndarray, nadir: np.ndarray) -> dict[str, np.ndarray]:
    """Evaluate one chunk of attitudes: the task a local loop or a Dask worker runs.

    Returns per-attitude arrays: `force_<model>`, `torque_<model>` (m, 3),
    `projected_area_<source>` and `hinge_angle_<group>` (m,); the coefficients are made from
    them for the whole table.
    """
    config = _materialise(source, data, Path(path) if path else None)
    sc = articulation.with_angles(source.spacecraft(config), config)
    env = from_config(config)
    result = evaluate(sc, env, Cases(flow, sun, nadir), enabled_models(config), config["models"]["gas_surface"],
                      tracing=TraceSettings.from_config(config))
    out: dict[str, np.ndarray] = {}
    for name, loads in result.by_model.items():
        out[f"force_{name}"] = loads.force
        out[f"torque_{name}"] = loads.torque
    for name, area in result.projected_area.items():
        out[f"projected_area_{name}"] = area
    # TPMC: standard errors of the loads as `<variable>_se` (of the coefficients: `tables`), molecules per attitude.
    out.update({("tpmc_molecules" if k == "molecules" else f"{k}_se"): v for k, v in result.standard_error.items()
                if k[:2] not in tables.COEFFICIENT_SCALES})
    for name, angles in result.hinge_angles.items():
        out[f"hinge_angle_{name}"] = angles
    return out


def default_chunk(elements: int, molecules: bool = False) -> int:
    """Attitudes per chunk: one `evaluate` batch of a large mesh, at most 512 for a small one; with TPMC
    (`molecules`) `TPMC_CHUNK`, so that a table's attitudes spread over the workers."""
    if molecules:
        return TPMC_CHUNK
    return int(np.clip(BATCH_ELEMENTS // max(elements, 1), 16, 512))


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
    spacecraft: Spacecraft | None = None,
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
    spacecraft : Spacecraft, optional
        The spacecraft of `config`, when the caller built it already (the command line does,
        for a bare mesh's header): it is not built again.
    """
    axes = {k: list(v) for k, v in (axes or {}).items()}
    check_axes(axes, sweep.dims)
    for key in axes:
        hinge_config.check_axis(config, key)
    jobs = [
        from_dict(apply_overrides(config.data, [f"{k}={axis_setting(v)}" for k, v in zip(axes, combo)]), config.path)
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
    source = Source(digest) if client is None else Source(digest, files)
    # On a cluster the workers cast the rays: here only the geometry is needed (CoM, length).
    sc = source.spacecraft(config, spacecraft) if client is None else spacecraft or build_spacecraft(config)
    chunk = chunk or default_chunk(len(sc), config["models"]["aero_method"] == "tpmc" and "aero" in models)
    if chunk < 1:
        raise DisturbError(f"--chunk {chunk}: expected a positive number of attitudes")
    m = len(dcm)
    tasks = [(j, a) for j in range(len(jobs)) for a in range(0, m, chunk)]
    rows = lambda a: min(chunk, m - a)

    key = hashlib.sha256(json.dumps([__version__, digest, chunk, [j.data for j in jobs]], sort_keys=True).encode())
    for array in (flow, sun_b, nadir):
        key.update(np.ascontiguousarray(array).tobytes())
    store = ChunkStore(Path(partial), key.hexdigest()) if partial else None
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
        with sweep_bar(progress, m * len(jobs), sum(rows(a) for _, a in results)) as bar:
            if done:
                bar.note(f"resuming: {done} of {len(tasks)} chunks already in {partial}")
            if damaged:
                bar.note(f"{damaged} damaged chunk files in {partial} are computed again")
            if client is None:
                run = lambda j, a: run_chunk(source, jobs[j].data, _str(jobs[j].path), flow[a : a + chunk], sun_b[a : a + chunk], nadir[a : a + chunk])
                _run_locally(run, todo, finish)
            else:
                _run_on_cluster(client, source, jobs, todo, chunk, flow, sun_b, nadir, finish)

        envs = [from_config(j) for j in jobs]
        table = tables.assemble(sweep, axes, envs, tasks, results, m, flow, sun_b, nadir, sc)
        table.attrs.update(tables.attributes(config, sweep, models, fixed_sun, sun_b, files, digest, description, sc))
        if out is not None:
            tables.write_table(table, out)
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
    out = tables.check_output(out, enabled_models(config), fixed_sun, axes)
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


def check_axes(axes: dict[str, list], dims: tuple[str, ...]) -> None:
    """Raise DisturbError for configuration axes no table can have: without values, with a value twice (no lookup
    could interpolate along it), named as a sweep axis, or over a model switch (which would change the table's
    variables)."""
    for key, values in axes.items():
        if not values:
            raise DisturbError(f"environment axis {key}: no values")
        repeated = sorted({v for v in values if values.count(v) > 1})
        if repeated:
            raise DisturbError(f"environment axis {key}: the value {repeated[0]:g} is given more than once (a table's "
                               "axis holds distinct values)")
        if key in dims or key == "axis":
            raise DisturbError(f"environment axis {key}: clashes with a sweep axis")
        if key.startswith("models."):
            raise DisturbError(f"environment axis {key}: the models cannot vary within one table")


def axis_setting(value) -> str:
    """An axis value as a `--set` value: a whole number as an integer, so that it suits a whole-number key
    (`radiation.bounces=1,2,3`: 1.0 was refused) as well as a number one."""
    if isinstance(value, str):
        return value
    if isinstance(value, float) and value.is_integer() and abs(value) < 2**53:
        return str(int(value))
    return json.dumps(value)


def _str(path: Path | None) -> str | None:
    return str(path) if path else None
