"""Seeing the loads: Rerun recordings of a sweep or orbit.

The mesh never moves: it is drawn once in body frame, and each step of a sweep or orbit
sends only the element colours, the arrows (flow, Sun, force, torque) and the scalars.
Rerun colours meshes per vertex, so the elements are unwelded (three vertices each)
to give every element its own colour.

The element colours (`color=`) are those of `disturb.element_colors`.
"""

from __future__ import annotations

import datetime
import os
import shutil
import sys
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .analysis import Result
from .element_colors import BACKSIDE, CMAP, Coloring, color_bar_image, coloring, one_sided_backs
from .errors import DisturbError
from .files import atomic_path
from .spacecraft import Spacecraft

# Entity paths of a recording (tests and blueprints rely on them).
MESH = "body/mesh"
MESH_BACK = "body/unexposed"
ARROWS = {"force": "body/force", "torque": "body/torque", "flow": "body/flow", "sun": "body/sun", "nadir": "body/nadir"}
ARROW_COLORS = {"force": (230, 80, 30), "torque": (200, 40, 200), "flow": (80, 160, 255), "sun": (255, 200, 40), "nadir": (120, 120, 120)}
REFERENCE = "body/reference"
SERIES = "series"
PANEL_TABLE = "panels/table"
PANEL_BARS = "panels/force"
SCALE = "colors/scale"
SCALE_MAX = "colors/max"
COLOR_BAR = "colors/bar"  # an image: the colour map with its numbers and units
MOMENTUM = f"{SERIES}/momentum"
# The Sun arrow is moved sideways by this fraction of its length when it would hide the flow's.
SAME_SOURCE = 0.999
SOURCE_OFFSET = 0.12


def attitude_matrices(result: Result) -> np.ndarray:
    """DCMs (m, 3, 3) reference -> body rebuilt from the flow (+x) and nadir (+z) of each case.

    Nadir is made orthogonal to the flow first (they are not quite orthogonal when the
    atmosphere co-rotates).
    """
    x = result.cases.flow / np.linalg.norm(result.cases.flow, axis=-1, keepdims=True)
    z = result.cases.nadir - np.einsum("mk,mk->m", result.cases.nadir, x)[:, None] * x
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    return np.stack([x, np.cross(z, x), z], axis=-1)


def _moved_triangles(sc: Spacecraft, result: Result):
    """Triangles (n, 3, 3) of step i, as a function of i, where hinges move them; else None."""
    art = sc.articulation
    if art is None or not result.hinge_angles:
        return None
    angles = np.column_stack([result.hinge_angles[name] for name in art.names])
    return lambda i: art.moved(sc.surface.triangles, art.elements, angles[i])


def record(
    sc: Spacecraft,
    result: Result,
    path: str | Path | None = None,
    *,
    spawn: bool = False,
    color: str = "pressure",
    steps: Mapping[str, np.ndarray] | None = None,
    times: np.ndarray | None = None,
    attitudes: np.ndarray | None = None,
    cmap: str = CMAP,
    name: str = "disturb",
    series: Mapping[str, np.ndarray] | None = None,
    progress=None,
) -> Path | None:
    """Write a Rerun recording of `result` to `path` (.rrd, atomically) or stream it to a viewer.

    Parameters
    ----------
    sc, result
        The spacecraft and `evaluate(sc, ..., keep_elements=True)` over m attitudes.
    path : .rrd file, or None with `spawn=True` (start a viewer and stream to it).
    color : the element quantity (module docstring).
    steps : labels of each step, e.g. {"aoa": (m,) degrees, "aos": ...}, logged as scalar series.
    times : (m,) s since the start, for an orbit: adds a "time" timeline beside "step".
    attitudes : (m, 3, 3) reference -> body DCMs; default rebuilt from the flow and nadir.
    series : more series per step, name -> (m, 3) in N m s, logged under `MOMENTUM`/name with
        x, y, z and magnitude (an orbit's accumulated momentum).
    progress : called with 1 after each step is logged.

    Everything is in body frame, where the mesh sits still; the reference frame (+x velocity,
    +z nadir) turns with the attitude as the transform of `REFERENCE`.
    """
    import rerun as rr

    m = len(result.cases)
    col = coloring(sc, result, color)
    rgba = col.colors(cmap)
    steps = {k: np.broadcast_to(np.asarray(v, float), (m,)) for k, v in (steps or {}).items()}
    dcm = attitude_matrices(result) if attitudes is None else np.asarray(attitudes, float)
    steps |= {f"hinge_{name}_deg": angles for name, angles in result.hinge_angles.items()}

    series = {k: np.asarray(v, float) for k, v in (series or {}).items()}
    # Chunks cut by size only: the default also cuts every 0.2 s of logging, so the file's chunks, its size and its
    # compression depended on how fast the machine logged (a 20-step recording came out smaller than a 10-step one).
    defaults = rr.ChunkBatcherConfig.DEFAULT()
    batcher = rr.ChunkBatcherConfig(flush_tick=datetime.timedelta(days=1), flush_num_bytes=defaults.flush_num_bytes,
                                    flush_num_rows=defaults.flush_num_rows)
    rec = rr.RecordingStream(name, batcher_config=batcher)
    rec.set_log_time_enabled(False)  # wall-clock time of logging is noise here
    blueprint = _blueprint(result, bool(series))

    def log() -> None:
        _log_static(rec, sc, result, col, cmap, series)
        _log_steps(rec, sc, result, rgba, col, steps, times, dcm, series, progress)
        rec.flush()
        rec.disconnect()

    if spawn:
        rec.spawn(default_blueprint=blueprint)
        log()
        return None
    if path is None:
        raise DisturbError("record: give a path to write or spawn=True")
    with atomic_path(path) as tmp:
        tmp.touch()  # an unwritable place fails here as an OSError, not deep inside Rerun
        rec.save(tmp, default_blueprint=blueprint)
        log()
    return Path(path)


def check_viewer() -> None:
    """Fail at once, with what to do instead, where `--spawn` could not start a Rerun viewer.

    Without a display the viewer dies and the SDK waits ~17 s before a gRPC traceback.
    """
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise DisturbError("--spawn needs a display for the Rerun viewer (DISPLAY and WAYLAND_DISPLAY are unset): "
                           "write a recording with --rrd FILE.rrd and open it where there is a screen")
    if shutil.which("rerun") is None:
        raise DisturbError("--spawn: the `rerun` viewer is not on PATH; write a recording with --rrd FILE.rrd instead")


def _blueprint(result: Result, momentum: bool = False):
    import rerun.blueprint as rrb

    tabs = [rrb.TimeSeriesView(origin=f"{SERIES}/force", name="force (N)"), rrb.TimeSeriesView(origin=f"{SERIES}/torque", name="torque (N m)")]
    if momentum:
        tabs.append(rrb.TimeSeriesView(origin=MOMENTUM, name="momentum (N m s)"))
    if result.coefficients:
        tabs.append(rrb.TimeSeriesView(origin=f"{SERIES}/coefficients", name="coefficients"))
    tabs.append(rrb.TimeSeriesView(origin=f"{SERIES}/attitude", name="attitude"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="body", name="loads (body frame)"),
            rrb.Vertical(
                rrb.Spatial2DView(origin=COLOR_BAR, name="colour scale"),
                rrb.Tabs(*tabs),
                rrb.Tabs(
                    rrb.TextDocumentView(origin=PANEL_TABLE, name="per panel"),
                    rrb.BarChartView(origin=PANEL_BARS, name="|F| per panel (N)"),
                    rrb.TextDocumentView(origin=SCALE, name="colour legend"),
                ),
                row_shares=[1, 3, 3],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def _log_static(rec, sc: Spacecraft, result: Result, col: Coloring, cmap: str, series: dict) -> None:
    import rerun as rr

    s = sc.surface
    rec.log("body", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    # No colours in the static mesh: a static component would hide the per-step ones.
    rec.log(MESH, rr.Mesh3D(
        vertex_positions=s.triangles.reshape(-1, 3).astype(np.float32),
        vertex_normals=np.repeat(s.normals, 3, axis=0).astype(np.float32),
        face_rendering="Front",  # the two faces of a two-sided sheet coincide: draw the one facing the eye
    ), static=True)
    backs = one_sided_backs(sc)
    if len(backs):
        rec.log(MESH_BACK, rr.Mesh3D(vertex_positions=backs.reshape(-1, 3).astype(np.float32),
                                     albedo_factor=BACKSIDE, face_rendering="Front"), static=True)
    length = 0.5 * s.scale
    axes = np.eye(3) * length
    rec.log(f"{REFERENCE}/axes", rr.Arrows3D(vectors=axes, labels=["+x velocity", "+y", "+z nadir"],
                                              colors=[[200, 60, 60], [60, 200, 60], [60, 60, 200]], show_labels=True), static=True)
    for key, rgb in ARROW_COLORS.items():
        rec.log(ARROWS[key], rr.Arrows3D.from_fields(colors=[rgb], show_labels=True), static=True)
    rec.log(SCALE, rr.TextDocument(col.describe(cmap), media_type="text/markdown"), static=True)
    rec.log(COLOR_BAR, rr.Image(color_bar_image(col, cmap)), static=True)
    for name in series:
        rec.log(f"{MOMENTUM}/{name}", rr.SeriesLines(names=[f"{name} {a}" for a in ("x", "y", "z", "magnitude")]), static=True)
    for kind in ("force", "torque"):
        for model in [*result.by_model, "total"]:
            axes_names = ["x", "y", "z", "magnitude"]
            rec.log(f"{SERIES}/{kind}/{model}", rr.SeriesLines(names=[f"{model} {a}" for a in axes_names]), static=True)


def _log_steps(rec, sc: Spacecraft, result: Result, rgba: np.ndarray, col: Coloring, steps: dict, times, dcm: np.ndarray,
               series: dict, progress) -> None:
    import rerun as rr

    s = sc.surface
    com = sc.center_of_mass.astype(float)
    length = 0.5 * s.scale
    total = result.total
    loads = {"force": (total.force, "N"), "torque": (total.torque, "N m")}
    # Arrow lengths: the largest magnitude over the steps is drawn `length` long.
    peak = {k: max(float(np.linalg.norm(v, axis=-1).max()), np.finfo(float).tiny) for k, (v, _) in loads.items()}
    vertex_rgba = np.repeat(rgba, 3, axis=1)
    groups = total.groups
    moved = _moved_triangles(sc, result)
    for i in range(len(result.cases)):
        rec.set_time("step", sequence=i)
        if times is not None:
            rec.set_time("time", duration=float(times[i]))
        if moved is None:
            rec.log(MESH, rr.Mesh3D.from_fields(vertex_colors=vertex_rgba[i]))
        else:  # hinged parts move: the vertices of every step
            t = moved(i)
            normals = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
            normals /= np.linalg.norm(normals, axis=1, keepdims=True)
            rec.log(MESH, rr.Mesh3D.from_fields(vertex_positions=t.reshape(-1, 3).astype(np.float32), vertex_colors=vertex_rgba[i],
                                                vertex_normals=np.repeat(normals, 3, axis=0).astype(np.float32)))
            backs = one_sided_backs(sc, t)
            if len(backs):
                rec.log(MESH_BACK, rr.Mesh3D.from_fields(vertex_positions=backs.reshape(-1, 3).astype(np.float32)))
        if col.categories is None:
            rec.log(SCALE_MAX, rr.Scalars(float(col.values[i].max(initial=0.0))))
        for kind, (vec, unit) in loads.items():
            v = vec[i]
            rec.log(ARROWS[kind], rr.Arrows3D(origins=[com], vectors=[v / peak[kind] * length],
                                              labels=[f"{kind} {np.linalg.norm(v):.3e} {unit}"]))
        for src, origin, vector in source_arrows(result.cases.flow[i], result.cases.sun[i], com, length):
            rec.log(ARROWS[src], rr.Arrows3D(origins=[origin], vectors=[vector], labels=["flow" if src == "flow" else "sunlight"]))
        rec.log(ARROWS["nadir"], rr.Arrows3D(origins=[com], vectors=[0.6 * length * result.cases.nadir[i]], labels=["nadir"]))
        rec.log(REFERENCE, rr.Transform3D(translation=com, mat3x3=dcm[i]))
        for model, l in [*result.by_model.items(), ("total", total)]:
            for kind, vec in (("force", l.force[i]), ("torque", l.torque[i])):
                rec.log(f"{SERIES}/{kind}/{model}", rr.Scalars([*vec, np.linalg.norm(vec)]))
        for k, v in result.coefficients.items():
            if np.isfinite(v[i]):
                rec.log(f"{SERIES}/coefficients/{k}", rr.Scalars(float(v[i])))
        for k, v in steps.items():
            rec.log(f"{SERIES}/attitude/{k}", rr.Scalars(float(v[i])))
        for g, (panel, f) in enumerate(zip(groups, np.linalg.norm(total.panel_force[i], axis=-1))):
            rec.log(f"{PANEL_BARS}/{panel}", rr.BarChart([f], abscissa=[float(g)]))
        for k, v in series.items():
            rec.log(f"{MOMENTUM}/{k}", rr.Scalars([*v[i], np.linalg.norm(v[i])]))
        if progress is not None:
            progress(1)
        rec.log(PANEL_TABLE, rr.TextDocument(_panel_table(total, i, groups, steps, result), media_type="text/markdown"))


def source_arrows(flow: np.ndarray, sun: np.ndarray, com: np.ndarray, length: float) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, origin, vector) of the flow and sunlight arrows, drawn arriving at the centre of mass.

    When the two directions (nearly) coincide the sunlight arrow is moved sideways, by
    `SOURCE_OFFSET` of the length, so that both arrows and their labels show.
    """
    out = []
    for name, direction in (("flow", flow), ("sun", sun)):
        origin = com + 1.6 * length * direction
        if name == "sun" and float(flow @ sun) > SAME_SOURCE:
            side = np.cross(direction, [0.0, 0.0, 1.0] if abs(direction[2]) < 0.9 else [1.0, 0.0, 0.0])
            origin = origin + SOURCE_OFFSET * length * side / np.linalg.norm(side)
        out.append((name, origin, -0.8 * length * direction))
    return out


def _panel_table(total, i: int, groups: list[str], steps: dict, result: Result) -> str:
    vec = lambda v: ", ".join(f"{x:+.3e}" for x in v)
    head = ", ".join(f"{k} = {v[i]:.6g}" for k, v in steps.items()) or f"step {i}"
    lines = [f"## {head}", "", "bars of the bar chart in this order; body frame; torque about the CoM", "",
             "| panel | \\|F\\| (N) | F (N) | \\|T\\| (N m) | T (N m) |", "|---|---|---|---|---|"]
    for g, name in enumerate(groups):
        f, t = total.panel_force[i, g], total.panel_torque[i, g]
        lines.append(f"| {name} | {np.linalg.norm(f):.4e} | {vec(f)} | {np.linalg.norm(t):.4e} | {vec(t)} |")
    lines.append(f"| **total, all models** | {np.linalg.norm(total.force[i]):.4e} | {vec(total.force[i])} | "
                 f"{np.linalg.norm(total.torque[i]):.4e} | {vec(total.torque[i])} |")
    if result.coefficients:
        lines += ["", "  ".join(f"{k} = {v[i]:.5g}" for k, v in result.coefficients.items())]
    return "\n".join(lines)


def sweep_labels(sweep) -> dict[str, np.ndarray]:
    """The coordinates of an `attitude.Sweep` at each of its attitudes, flat (m,) in C order."""
    out = {}
    for name, (dims, values) in sweep.coords.items():
        shape = [sweep.shape[k] if d in dims else 1 for k, d in enumerate(sweep.dims)]
        out[name] = np.broadcast_to(np.reshape(values, shape), sweep.shape).ravel()
    return out
