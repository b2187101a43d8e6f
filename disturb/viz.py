"""Seeing the loads: Rerun recordings of a sweep or orbit, and the element colours they (and `disturb.plots`) use.

The mesh never moves: it is drawn once in body frame, and each step of a sweep or orbit
sends only the element colours, the arrows (flow, Sun, force, torque) and the scalars.
Rerun colours meshes per vertex, so the elements are unwelded (three vertices each)
to give every element its own colour.

Element colours (`color=`):

- "pressure": |element force| / element area, N/m^2, all surface models summed;
- "force": |element force|, N;
- "torque": |(r - r_cg) x F| of each element about the centre of mass, N m;
- "lit", "lit:flow", "lit:sun": lit fraction towards a source (default: the flow, else the Sun);
- "material": one categorical colour per material;
- "model:NAME": pressure of one model, e.g. "model:srp".

Elements that receive no load (hidden from every source or facing away from it) are drawn
in the shadow colour `SHADOW`, outside the colour map; so are elements with zero lit fraction
in the "lit" views. The colour scale spans 0 to the largest value over all steps, so a
colour means the same number at every step.
"""

from __future__ import annotations

import os
import shutil
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .analysis import Result
from .errors import DisturbError
from .files import atomic_path
from .loads import ElementLoads
from .spacecraft import Spacecraft

SHADOW = np.array([150, 150, 150, 255], np.uint8)  # no load / unlit: a grey no colour map here contains
BACKSIDE = np.array([60, 60, 60, 255], np.uint8)  # back of a one-sided sheet: not an exposed surface
CMAP = "viridis"
MATERIAL_CMAP = "tab10"
# An element is "unloaded" below this fraction of the largest element force. Hidden parts
# keep the flow's thermal tail, exp(-s^2 c^2) of the lit value (1e-7 at s = 8, c = 0.5),
# while lee faces keep ~1/s^2 (1e-2): the threshold sits between the two.
ZERO_LOAD = 1e-6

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


@dataclass
class Coloring:
    """Per-element values of one quantity over the steps of a result, and their colours.

    Attributes
    ----------
    values : (m, n) float
        The quantity per step and element (for "material": the material index).
    dark : (m, n) bool
        Elements drawn in the shadow colour.
    label : str
        Name and unit, e.g. "pressure (N/m^2)".
    vmin, vmax : float
        Range of the colour map.
    categories : list of str or None
        Material names for the categorical "material" colouring.
    dark_means : str
        What the shadow colour stands for, for legends.
    """

    values: np.ndarray
    dark: np.ndarray
    label: str
    vmin: float
    vmax: float
    categories: list[str] | None = None
    dark_means: str = "no load (hidden from every source or facing away)"

    def colors(self, cmap: str = CMAP) -> np.ndarray:
        """(m, n, 4) uint8 RGBA per step and element."""
        if self.categories is not None:
            return categorical_colors(self.values.astype(int))
        return map_colors(self.values, self.dark, self.vmin, self.vmax, cmap)

    def describe(self, cmap: str = CMAP) -> str:
        """Markdown legend: what the colours mean and the numbers at the ends of the scale."""
        if self.categories is not None:
            rows = [f"| {name} | {_hex(c)} |" for name, c in zip(self.categories, categorical_colors(np.arange(len(self.categories))))]
            return "\n".join([f"## {self.label}", "", "| material | colour |", "|---|---|", *rows])
        return (
            f"## {self.label}\n\ncolour map `{cmap}`, linear: bottom = {self.vmin:.4g}, "
            f"top = {self.vmax:.4g}\n\n{_hex(SHADOW)} grey: {self.dark_means}\n\n"
            f"{_hex(BACKSIDE)} dark grey: back of a one-sided sheet (not an exposed surface)"
        )


def _hex(rgba: np.ndarray) -> str:
    return "#" + "".join(f"{int(c):02x}" for c in rgba[:3])


def map_colors(values: np.ndarray, dark: np.ndarray, vmin: float, vmax: float, cmap: str = CMAP) -> np.ndarray:
    """RGBA uint8 (..., 4) of `values` through the colour map over [vmin, vmax]; `dark` -> SHADOW.

    Values outside the range are clipped to its ends.
    """
    import matplotlib

    span = vmax - vmin if vmax > vmin else 1.0
    t = np.clip((np.asarray(values, float) - vmin) / span, 0.0, 1.0)
    rgba = np.round(np.asarray(matplotlib.colormaps[cmap](t)) * 255.0).astype(np.uint8)
    rgba[np.asarray(dark, bool)] = SHADOW
    return rgba


def categorical_colors(index: np.ndarray) -> np.ndarray:
    """RGBA uint8 (..., 4): one colour of the categorical map per index (repeats after 10)."""
    import matplotlib

    return np.round(np.asarray(matplotlib.colormaps[MATERIAL_CMAP](np.asarray(index) % 10)) * 255.0).astype(np.uint8)


def element_materials(sc: Spacecraft) -> tuple[np.ndarray, list[str]]:
    """Material index (n,) of every exposed element and the material names."""
    s = sc.surface
    names = sorted({m for pair in sc.group_material.values() for m in pair if m} | {"default"})
    front = np.array([names.index(sc.group_material.get(g, ("default", None))[0]) for g in s.group_names])
    back = np.array([names.index(sc.group_material.get(g, ("default", None))[1] or "default") for g in s.group_names])
    index = np.where(sc.back, back[s.group], front[s.group])
    used = sorted(set(index.tolist()))
    return np.searchsorted(used, index), [names[i] for i in used]


def coloring(sc: Spacecraft, result: Result, color: str = "pressure") -> Coloring:
    """The per-element quantity `color` names (see the module docstring) for every step of `result`.

    `result` must come from `evaluate(..., keep_elements=True)`.
    """
    m, n = len(result.cases), len(sc)
    if color == "material":
        index, names = element_materials(sc)
        return Coloring(np.broadcast_to(index, (m, n)), np.zeros((m, n), bool), "material", 0, len(names) - 1, names)
    if color == "lit" or color.startswith("lit:"):
        sources = result.lit_fraction
        key = color.partition(":")[2] or ("flow" if "flow" in sources else "sun")
        if key not in sources:
            have = ", ".join(f"lit:{k}" for k in sources) or "none (no surface model enabled)"
            raise DisturbError(f"--color {color}: no lit fraction towards {key!r} in this result (available: {have})")
        frac = sources[key]
        return Coloring(frac, frac <= 0.0, f"lit fraction towards the {key}", 0.0, 1.0, dark_means="unlit (hidden or facing away)")

    if not result.elements:
        raise DisturbError("no per-element loads to colour: no surface model is enabled (or evaluate(..., keep_elements=False))")
    if color.startswith("model:"):
        name = color.partition(":")[2]
        if name not in result.elements:
            raise DisturbError(f"--color {color}: no per-element loads of model {name!r} (available: {', '.join('model:' + k for k in result.elements)})")
        loads, what = result.elements[name], f"{name} pressure"
        color = "pressure"
    else:
        loads, what = _sum(result.elements.values()), color
    force = np.linalg.norm(loads.force, axis=-1)
    dark = force <= ZERO_LOAD * max(float(force.max(initial=0.0)), np.finfo(float).tiny)
    if color == "pressure":
        values, unit = force / sc.surface.areas, "N/m^2"
    elif color == "force":
        values, unit = force, "N"
    elif color == "torque":
        values = np.linalg.norm(loads.moment - np.cross(sc.center_of_mass, loads.force), axis=-1)
        what, unit = "torque about the centre of mass", "N m"
    else:
        raise DisturbError(f"--color {color!r}: expected pressure, force, torque, lit, lit:SOURCE, material or model:NAME")
    vmax = float(values.max(initial=0.0))
    return Coloring(values, dark, f"{what} ({unit})", 0.0, vmax if vmax > 0 else 1.0)


def _sum(parts) -> ElementLoads:
    parts = list(parts)
    out = parts[0]
    for p in parts[1:]:
        out = out + p
    return out


def attitude_matrices(result: Result) -> np.ndarray:
    """DCMs (m, 3, 3) reference -> body rebuilt from the flow (+x) and nadir (+z) of each case.

    Nadir is made orthogonal to the flow first (they are not quite orthogonal when the
    atmosphere co-rotates).
    """
    x = result.cases.flow / np.linalg.norm(result.cases.flow, axis=-1, keepdims=True)
    z = result.cases.nadir - np.einsum("mk,mk->m", result.cases.nadir, x)[:, None] * x
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    return np.stack([x, np.cross(z, x), z], axis=-1)


def _one_sided_backs(sc: Spacecraft, triangles: np.ndarray | None = None) -> np.ndarray:
    """Reversed triangles (k, 3, 3) of open sheets exposed on their front only, to draw their backs
    (of the elements at `triangles`, default where they are meshed)."""
    s = sc.surface
    two_sided = np.isin(s.group, np.unique(s.group[sc.back]))
    closed = sc.closed if sc.closed is not None else np.zeros(len(s), bool)
    return (s.triangles if triangles is None else triangles)[~closed & ~two_sided & ~sc.back][:, ::-1]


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
    rec = rr.RecordingStream(name)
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
    backs = _one_sided_backs(sc)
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
            backs = _one_sided_backs(sc, t)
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


def color_bar_image(col: Coloring, cmap: str = CMAP, size: tuple[int, int] = (520, 110), dpi: int = 100) -> np.ndarray:
    """(h, w, 3) uint8: the colour map with its numbers and the quantity's units, or the material legend.

    The no-load and back-face greys are shown beside the scale, as they are not in the map.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Patch

    from .plots import figure

    fig = figure(size, dpi)
    canvas = FigureCanvasAgg(fig)
    greys = [Patch(color=SHADOW / 255.0, label=col.dark_means.split(" (")[0]), Patch(color=BACKSIDE / 255.0, label="back of a sheet")]
    if col.categories is not None:
        handles = [Patch(color=c / 255.0, label=n) for n, c in zip(col.categories, categorical_colors(np.arange(len(col.categories))))]
        fig.legend(handles=handles + greys[1:], loc="center", ncols=min(len(handles) + 1, 4), fontsize="small", title=col.label)
    else:
        ax, key = fig.subplots(1, 2, width_ratios=[4, 1])
        fig.colorbar(ScalarMappable(Normalize(col.vmin, col.vmax), cmap), cax=ax, orientation="horizontal", label=col.label)
        key.axis("off")
        key.legend(handles=greys, loc="center", fontsize="x-small", frameon=False)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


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
