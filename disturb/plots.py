"""Static plots (matplotlib, PNG): coefficient curves, heat maps, the loads drawn in 3-D, sweep plots,
the atmosphere profile.

Figures are made without pyplot (no global backend, safe in threads) and written
atomically, each of exactly the pixel size asked for. The colours are those of the Rerun
recordings (`disturb.element_colors`), so a PNG and a recording of one result agree.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .analysis import Result
from .atmosphere import atmosphere, validate_altitude
from .errors import DisturbError
from .files import atomic_path
from .spacecraft import Spacecraft
from .element_colors import BACKSIDE, CMAP, SHADOW, categorical_colors, coloring, one_sided_backs


def figure(size: tuple[int, int], dpi: int):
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
    errors: Mapping[str, np.ndarray] | None = None,
    xlabel: str = "angle (deg)",
    title: str | None = None,
    size: tuple[int, int] = (800, 500),
    dpi: int = 100,
) -> Path:
    """Coefficient-versus-angle curves of a 1-D sweep as a PNG of `size` pixels (`coefficient_figure`)."""
    return _save_png(coefficient_figure(x, curves, errors=errors, xlabel=xlabel, title=title, size=size, dpi=dpi), path)


def coefficient_figure(x: np.ndarray, curves: Mapping[str, np.ndarray], *, errors: Mapping[str, np.ndarray] | None = None,
                       xlabel: str = "angle (deg)", title: str | None = None, size: tuple[int, int] = (800, 500),
                       dpi: int = 100):
    """The figure of `plot_coefficients`: moment coefficients (names starting "Cm") get their own lower axes when
    force coefficients (CD, CL, CR, ...) are plotted too, their scales differ; the curves that `errors` gives a
    standard error (name: one per x, TPMC's) carry +-1 standard-error bars."""
    x = np.asarray(x, float)
    errors = errors or {}
    if not curves:
        raise DisturbError("no coefficients to plot: enable models.aero or models.srp")
    moments = {k: v for k, v in curves.items() if k.startswith("Cm")}
    forces = {k: v for k, v in curves.items() if not k.startswith("Cm")}
    fig = figure(size, dpi)
    groups = [g for g in (forces, moments) if g]
    axes = fig.subplots(len(groups), 1, sharex=True, squeeze=False)[:, 0]
    for ax, group, ylabel in zip(axes, groups, ["coefficient" if forces else "moment coefficient", "moment coefficient"]):
        for name, y in group.items():
            y = np.asarray(y, float)
            (line,) = ax.plot(x, y, marker="o" if len(x) < 40 else None, ms=3, label=name + (" ± SE" if name in errors else ""))
            if name in errors:
                ax.errorbar(x, y, yerr=np.asarray(errors[name], float), fmt="none", ecolor=line.get_color(), capsize=2, lw=0.8)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        # The legend in a band of its own above the curves: "best" placement avoids the points only, and on a sweep of
        # a few attitudes it sat across the lines between them.
        low, high = ax.get_ylim()
        ax.set_ylim(low, high + 0.35 * (high - low))
        ax.legend(fontsize="small", ncols=min(len(group), 4), loc="upper center")
    axes[-1].set_xlabel(xlabel)
    if title:
        axes[0].set_title(title)
    return fig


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
    coordinates' `label` attribute, else the dimension names and their `units` attribute,
    the colour-bar label from the array's name and `units`.
    """
    arrays = [data] if hasattr(data, "dims") else list(data)
    if not arrays:
        raise DisturbError("plot_heatmap: nothing to plot")
    fig = figure(size, dpi)
    axes = fig.subplots(1, len(arrays), squeeze=False)[0]
    for ax, da in zip(axes, arrays):
        if da.ndim != 2:
            raise DisturbError(f"plot_heatmap: {da.name!r} has dimensions {tuple(da.dims)}; a heat map needs exactly two")
        ydim, xdim = da.dims
        xs, ys = (np.asarray(da[d].values if d in da.coords else np.arange(da.sizes[d]), float) for d in (xdim, ydim))
        mesh = ax.pcolormesh(xs, ys, np.asarray(da.values, float), shading="nearest", cmap=cmap)
        label = lambda name, obj: obj.attrs.get("label") or (f"{name} [{obj.attrs['units']}]" if "units" in obj.attrs else str(name))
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
    backs = one_sided_backs(sc)
    if len(backs):
        bn = np.cross(backs[:, 1] - backs[:, 0], backs[:, 2] - backs[:, 0])
        backs = backs[bn @ eye > 0.0]
    polys = np.concatenate([s.triangles[front], backs])
    colors = np.concatenate([rgba[front], np.tile(BACKSIDE / 255.0, (len(backs), 1))])

    fig = figure(size, dpi)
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




# Names of the angles of the aerospace sequence (intrinsic Z, Y', X'': yaw, pitch, roll).
EULER_NAMES = {"ZYX": ("yaw", "pitch", "roll")}


def sweep_axis_names(sweep) -> tuple[dict[str, str], str]:
    """Plot labels of a sweep's axes, e.g. {"euler1": "yaw (Z) [deg]"}, and what is held fixed ("aos = 20 deg").

    The fixed part names every axis with a single value, so a plot over the others says
    where it was cut.
    """
    unit = "deg" if sweep.kind in ("angles", "sphere", "euler") else ""
    sequence = sweep.attrs.get("euler_sequence", "")
    names = {}
    for k, dim in enumerate(sweep.dims):
        name = dim
        if dim.startswith("euler") and sequence:
            j = int(dim[-1]) - 1
            known = EULER_NAMES.get(sequence)
            name = f"{known[j]} ({sequence[j]})" if known else f"{dim} about {sequence[j].upper()}"
        names[dim] = name
    fixed = []
    for k, dim in enumerate(sweep.dims):
        if sweep.shape[k] == 1 and dim in sweep.coords:
            fixed.append(f"{names[dim]} = {float(np.ravel(sweep.coords[dim][1])[0]):g}{' ' + unit if unit else ''}")
    labels = {d: f"{n} [{unit}]" if unit else n for d, n in names.items()}
    return labels, ", ".join(fixed)


def plot_sweep(result: Result, sweep, path: str | Path, *, size: tuple[int, int] | None = None) -> Path:
    """Coefficient curves of a sweep along one axis, or heat maps over two (CD, CL, CR and |torque|).

    `result` holds the attitudes of `sweep` in its C order (as `Sweep.flat_dcm`). The title
    says which axes were held fixed and at what value.
    """
    import xarray as xr

    varying = [k for k, n in enumerate(sweep.shape) if n > 1]
    if not varying or len(varying) > 2:
        raise DisturbError(f"a plot needs a sweep along one or two axes (this one has {len(varying)}): give e.g. --aoa 0:90:5")
    labels, fixed = sweep_axis_names(sweep)
    title = f"held fixed: {fixed}" if fixed else None
    axis = lambda k: sweep.coords[sweep.dims[k]][1] if sweep.dims[k] in sweep.coords else np.arange(sweep.shape[k])
    keep = tuple(slice(None) if k in varying else 0 for k in range(len(sweep.shape)))
    if len(varying) == 1:
        (k,) = varying
        curves = {name: v.reshape(sweep.shape)[keep] for name, v in result.coefficients.items()}
        errors = {name: result.standard_error[name].reshape(sweep.shape)[keep] for name in curves if name in result.standard_error}
        return plot_coefficients(axis(k), curves, path, errors=errors, xlabel=labels[sweep.dims[k]], title=title,
                                 size=size or (800, 500))
    dims = [sweep.dims[k] for k in varying]
    coords = {d: xr.Variable(d, axis(k), attrs={"label": labels[d]}) for d, k in zip(dims, varying)}
    arrays = [xr.DataArray(result.coefficients[name].reshape(sweep.shape)[keep], dims=dims, coords=coords, name=name)
              for name in ("CD", "CL", "CR") if name in result.coefficients]
    torque = np.linalg.norm(result.total.torque, axis=-1).reshape(sweep.shape)[keep]
    arrays.append(xr.DataArray(torque, dims=dims, coords=coords, name="|torque|", attrs={"units": "N m"}))
    return plot_heatmap(arrays, path, title=title, size=size or (380 * len(arrays), 360 + 30 * bool(title)))


def plot_profile(
    h_min_m: float = 0.0,
    h_max_m: float = 200.0e3,
    path: str | Path = "atmosphere_profile.png",
    model: str = "seed",
    n: int = 500,
    dpi: int = 110,
    **model_kwargs,
) -> Path:
    """Plot density, pressure and temperature versus altitude (Example 9.1).

    Density and pressure are on logarithmic axes; the temperature panel shows
    the kinetic and the molecular-scale temperature.  The PNG is written to a
    temporary file in the target folder and moved into place, so a reader
    never sees a half-written file.

    Parameters
    ----------
    h_min_m, h_max_m : float, default 0 and 200 km
        Altitude range [m].
    path : str or PathLike
        Output PNG path; its folder must exist.
    model : str, default "seed"
        Model name, as for :func:`disturb.atmosphere.atmosphere`.
    n : int, default 500
        Number of altitudes.
    dpi : int, default 110
        Resolution of the PNG.
    **model_kwargs
        Passed to the model (e.g. the NRLMSIS date and indices).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    lo, hi = validate_altitude([h_min_m, h_max_m])
    if not lo < hi:
        raise DisturbError(f"h_min_m must be below h_max_m, got {lo!r} m and {hi!r} m")
    if int(n) != n or n < 2:
        raise DisturbError(f"n must be an integer >= 2, got {n!r}")
    target = Path(path)
    if not target.parent.is_dir():
        raise DisturbError(f"path folder does not exist: {target.parent}")
    h = np.linspace(lo, hi, int(n))
    state = atmosphere(h, model=model, **model_kwargs)

    # Figure without pyplot: no global backend switch, safe in threads; PNG
    # output goes through the Agg canvas.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax_rho, ax_p, ax_t = fig.subplots(1, 3, sharey=True)
    km = h / 1e3
    ax_rho.semilogx(state.density, km, color="tab:blue")
    ax_rho.set_xlabel("density [kg/m$^3$]")
    ax_rho.set_ylabel("geometric altitude [km]")
    ax_p.semilogx(state.pressure, km, color="tab:red")
    ax_p.set_xlabel("pressure [Pa]")
    ax_t.plot(state.temperature, km, color="tab:green", label="kinetic $T$")
    ax_t.plot(state.molecular_temperature, km, color="tab:orange", ls="--",
              label="molecular-scale $T_M$")
    ax_t.set_xlabel("temperature [K]")
    ax_t.legend(loc="best", fontsize="small")
    for ax in (ax_rho, ax_p, ax_t):
        ax.grid(True, which="both", alpha=0.3)
        ax.set_ylim(km[0], km[-1])
    fig.suptitle(f"Atmosphere profile ({model} model), {km[0]:g}-{km[-1]:g} km")

    with atomic_path(target) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return target
