"""Seeing the loads: Rerun recordings of a sweep or orbit, and static matplotlib plots.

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

    rec = rr.RecordingStream(name)
    rec.set_log_time_enabled(False)  # wall-clock time of logging is noise here
    blueprint = _blueprint(result)

    def log() -> None:
        _log_static(rec, sc, result, col, cmap)
        _log_steps(rec, sc, result, rgba, col, steps, times, dcm)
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


def _blueprint(result: Result):
    import rerun.blueprint as rrb

    tabs = [rrb.TimeSeriesView(origin=f"{SERIES}/force", name="force (N)"), rrb.TimeSeriesView(origin=f"{SERIES}/torque", name="torque (N m)")]
    if result.coefficients:
        tabs.append(rrb.TimeSeriesView(origin=f"{SERIES}/coefficients", name="coefficients"))
    tabs.append(rrb.TimeSeriesView(origin=f"{SERIES}/attitude", name="attitude"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="body", name="loads (body frame)"),
            rrb.Vertical(
                rrb.Tabs(*tabs),
                rrb.Tabs(
                    rrb.TextDocumentView(origin=PANEL_TABLE, name="per panel"),
                    rrb.BarChartView(origin=PANEL_BARS, name="|F| per panel"),
                    rrb.TextDocumentView(origin=SCALE, name="colour scale"),
                ),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def _log_static(rec, sc: Spacecraft, result: Result, col: Coloring, cmap: str) -> None:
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
    for kind in ("force", "torque"):
        for model in [*result.by_model, "total"]:
            axes_names = ["x", "y", "z", "magnitude"]
            rec.log(f"{SERIES}/{kind}/{model}", rr.SeriesLines(names=[f"{model} {a}" for a in axes_names]), static=True)


def _log_steps(rec, sc: Spacecraft, result: Result, rgba: np.ndarray, col: Coloring, steps: dict, times, dcm: np.ndarray) -> None:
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
        for src, direction in (("flow", result.cases.flow[i]), ("sun", result.cases.sun[i])):
            # Drawn arriving: from the source side towards the centre of mass.
            rec.log(ARROWS[src], rr.Arrows3D(origins=[com + 1.6 * length * direction], vectors=[-0.8 * length * direction],
                                            labels=["flow" if src == "flow" else "sunlight"]))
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
        rec.log(PANEL_BARS, rr.BarChart(np.linalg.norm(total.panel_force[i], axis=-1)))
        rec.log(PANEL_TABLE, rr.TextDocument(_panel_table(total, i, groups, steps, result), media_type="text/markdown"))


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


# --- static plots (matplotlib, PNG) -------------------------------------------------------


def _figure(size: tuple[int, int], dpi: int):
    from matplotlib.figure import Figure

    w, h = size
    if w < 50 or h < 50:
        raise DisturbError(f"plot size {w}x{h} px is too small (at least 50x50)")
    return Figure(figsize=(w / dpi, h / dpi), dpi=dpi, layout="constrained")


def _save_png(fig, path: str | Path) -> Path:
    """Write `fig` as a PNG of exactly its pixel size, atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=fig.dpi)
    return path


def plot_coefficients(
    x: np.ndarray,
    curves: Mapping[str, np.ndarray],
    path: str | Path,
    *,
    xlabel: str = "angle (deg)",
    title: str | None = None,
    size: tuple[int, int] = (800, 500),
    dpi: int = 100,
) -> Path:
    """Coefficient-versus-angle curves of a 1-D sweep as a PNG of `size` pixels.

    Moment coefficients (names starting "Cm") get their own lower axes when force
    coefficients (CD, CL, CR, ...) are plotted too: their scales differ.
    """
    x = np.asarray(x, float)
    if not curves:
        raise DisturbError("no coefficients to plot: enable models.aero or models.srp")
    moments = {k: v for k, v in curves.items() if k.startswith("Cm")}
    forces = {k: v for k, v in curves.items() if not k.startswith("Cm")}
    fig = _figure(size, dpi)
    groups = [g for g in (forces, moments) if g]
    axes = fig.subplots(len(groups), 1, sharex=True, squeeze=False)[:, 0]
    for ax, group, ylabel in zip(axes, groups, ["coefficient" if forces else "moment coefficient", "moment coefficient"]):
        for name, y in group.items():
            ax.plot(x, np.asarray(y, float), marker="o" if len(x) < 40 else None, ms=3, label=name)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small", ncols=min(len(group), 4))
    axes[-1].set_xlabel(xlabel)
    if title:
        axes[0].set_title(title)
    return _save_png(fig, path)


def plot_heatmap(
    data,
    path: str | Path,
    *,
    title: str | None = None,
    size: tuple[int, int] = (900, 400),
    cmap: str = CMAP,
    dpi: int = 100,
) -> Path:
    """Heat maps of 2-D xarray DataArrays (one panel each) as a PNG of `size` pixels.

    The first dimension runs up the panel, the second across; axis labels come from the
    dimension names and their coordinates' `units` attribute, the colour-bar label from
    the array's name and `units`.
    """
    arrays = [data] if hasattr(data, "dims") else list(data)
    if not arrays:
        raise DisturbError("plot_heatmap: nothing to plot")
    fig = _figure(size, dpi)
    axes = fig.subplots(1, len(arrays), squeeze=False)[0]
    for ax, da in zip(axes, arrays):
        if da.ndim != 2:
            raise DisturbError(f"plot_heatmap: {da.name!r} has dimensions {tuple(da.dims)}; a heat map needs exactly two")
        ydim, xdim = da.dims
        xs, ys = (np.asarray(da[d].values if d in da.coords else np.arange(da.sizes[d]), float) for d in (xdim, ydim))
        mesh = ax.pcolormesh(xs, ys, np.asarray(da.values, float), shading="nearest", cmap=cmap)
        label = lambda name, obj: f"{name} ({obj.attrs['units']})" if "units" in obj.attrs else str(name)
        ax.set_xlabel(label(xdim, da[xdim]) if xdim in da.coords else xdim)
        ax.set_ylabel(label(ydim, da[ydim]) if ydim in da.coords else ydim)
        fig.colorbar(mesh, ax=ax, label=label(da.name or "value", da))
    if title:
        fig.suptitle(title)
    return _save_png(fig, path)


def render_loads_png(
    sc: Spacecraft,
    result: Result,
    path: str | Path,
    *,
    color: str = "pressure",
    step: int = 0,
    size: tuple[int, int] = (800, 600),
    elev: float = 25.0,
    azim: float = -55.0,
    cmap: str = CMAP,
    title: str | None = None,
    dpi: int = 100,
) -> Path:
    """The elements coloured by load at one step, drawn with mplot3d, with a colour bar.

    Orthographic view from elevation `elev` and azimuth `azim` (degrees, matplotlib's
    convention, body frame). Faces turned away from the eye are culled, which draws the
    right face of each two-sided sheet; the flow and sunlight are drawn as arriving arrows.
    """
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if not 0 <= step < len(result.cases):
        raise DisturbError(f"step {step} is outside the result's {len(result.cases)} steps")
    s = sc.surface
    col = coloring(sc, result, color)
    rgba = col.colors(cmap)[step] / 255.0
    e, a = np.radians(elev), np.radians(azim)
    eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    front = s.normals @ eye > 0.0
    backs = _one_sided_backs(sc)
    if len(backs):
        bn = np.cross(backs[:, 1] - backs[:, 0], backs[:, 2] - backs[:, 0])
        backs = backs[bn @ eye > 0.0]
    polys = np.concatenate([s.triangles[front], backs])
    colors = np.concatenate([rgba[front], np.tile(BACKSIDE / 255.0, (len(backs), 1))])

    fig = _figure(size, dpi)
    ax = fig.add_subplot(projection="3d", proj_type="ortho")
    # Edges in the face colour hide the hairline seams antialiasing leaves between triangles.
    ax.add_collection3d(Poly3DCollection(polys, facecolors=colors, edgecolors=colors, linewidths=0.3))
    lo, hi = s.bounds
    com = sc.center_of_mass
    length = 0.5 * s.scale
    sources = [(result.cases.flow[step], "flow", "tab:blue"), (result.cases.sun[step], "sunlight", "orange")]
    if sources[0][0] @ sources[1][0] > 0.999:  # one arrow, or the labels overprint
        sources = [(sources[0][0], "flow, sunlight", "tab:blue")]
    for d, label, c in sources:
        start = com + 1.1 * length * d
        ax.quiver(*start, *(-0.5 * length * d), color=c, linewidth=2, arrow_length_ratio=0.25)
        ax.text(*(start + 0.08 * length * d), label, color=c, fontsize="small")
        lo, hi = np.minimum(lo, start), np.maximum(hi, start)
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]), xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax.set_box_aspect(hi - lo)
    ax.view_init(elev=elev, azim=azim)
    ax.tick_params(labelsize="x-small")
    if col.categories is not None:
        handles = [Patch(color=c / 255.0, label=n) for n, c in zip(col.categories, categorical_colors(np.arange(len(col.categories))))]
    else:
        fig.colorbar(ScalarMappable(Normalize(col.vmin, col.vmax), cmap), ax=ax, shrink=0.7, label=col.label)
        handles = [Patch(color=SHADOW / 255.0, label=col.dark_means.split(" (")[0])] if col.dark[step].any() else []
    if len(backs):
        handles.append(Patch(color=BACKSIDE / 255.0, label="back of one-sided sheet"))
    if handles:
        ax.legend(handles=handles, loc="upper left", fontsize="small")
    fig.suptitle(title or f"{col.label}, step {step}", fontsize="medium")
    return _save_png(fig, path)


def sweep_labels(sweep) -> dict[str, np.ndarray]:
    """The coordinates of an `attitude.Sweep` at each of its attitudes, flat (m,) in C order."""
    out = {}
    for name, (dims, values) in sweep.coords.items():
        shape = [sweep.shape[k] if d in dims else 1 for k, d in enumerate(sweep.dims)]
        out[name] = np.broadcast_to(np.reshape(values, shape), sweep.shape).ravel()
    return out


def plot_sweep(result: Result, sweep, path: str | Path, *, size: tuple[int, int] | None = None) -> Path:
    """Coefficient curves of a sweep along one axis, or heat maps over two (CD, CL, CR and |torque|).

    `result` holds the attitudes of `sweep` in its C order (as `Sweep.flat_dcm`).
    """
    import xarray as xr

    varying = [k for k, n in enumerate(sweep.shape) if n > 1]
    if not varying or len(varying) > 2:
        raise DisturbError(f"a plot needs a sweep along one or two axes (this one has {len(varying)}): give e.g. --aoa 0:90:5")
    unit = "deg" if sweep.kind in ("angles", "sphere", "euler") else ""
    axis = lambda k: sweep.coords[sweep.dims[k]][1] if sweep.dims[k] in sweep.coords else np.arange(sweep.shape[k])
    keep = tuple(slice(None) if k in varying else 0 for k in range(len(sweep.shape)))
    if len(varying) == 1:
        (k,) = varying
        curves = {name: v.reshape(sweep.shape)[keep] for name, v in result.coefficients.items()}
        return plot_coefficients(axis(k), curves, path, xlabel=f"{sweep.dims[k]} ({unit})" if unit else sweep.dims[k],
                                 size=size or (800, 500))
    dims = [sweep.dims[k] for k in varying]
    coords = {d: xr.Variable(d, axis(k), attrs={"units": unit} if unit else {}) for d, k in zip(dims, varying)}
    arrays = [xr.DataArray(result.coefficients[name].reshape(sweep.shape)[keep], dims=dims, coords=coords, name=name)
              for name in ("CD", "CL", "CR") if name in result.coefficients]
    torque = np.linalg.norm(result.total.torque, axis=-1).reshape(sweep.shape)[keep]
    arrays.append(xr.DataArray(torque, dims=dims, coords=coords, name="|torque|", attrs={"units": "N m"}))
    return plot_heatmap(arrays, path, size=size or (380 * len(arrays), 360))
