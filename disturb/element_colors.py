"""The element colours of a result: one quantity per element and step, through a colour map.

Recordings (`disturb.viz`) and PNG plots (`disturb.plots`) colour the elements alike.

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

from dataclasses import dataclass

import numpy as np

from .analysis import Result
from .errors import DisturbError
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


def one_sided_backs(sc: Spacecraft, triangles: np.ndarray | None = None) -> np.ndarray:
    """Reversed triangles (k, 3, 3) of open sheets exposed on their front only, to draw their backs
    (of the elements at `triangles`, default where they are meshed)."""
    s = sc.surface
    two_sided = np.isin(s.group, np.unique(s.group[sc.back]))
    closed = sc.closed if sc.closed is not None else np.zeros(len(s), bool)
    return (s.triangles if triangles is None else triangles)[~closed & ~two_sided & ~sc.back][:, ::-1]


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
