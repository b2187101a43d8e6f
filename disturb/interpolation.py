"""Interpolation in lookup tables: `Interpolator` (set up once, called per step),
`interpolate` (a Dataset at some coordinates) and `lookup` (one attitude as JSON).

Angle axes that close over 360 degrees wrap around; the other axes are queried inside
their range. Along an altitude axis, where the free stream falls about exponentially, the
aerodynamic loads are interpolated per dynamic pressure, times the dynamic pressure
interpolated (like the density) as its logarithm.

A TPMC table's standard errors (variables whose `statistic` is "standard_error") are those of
the interpolated value, which is a weighted sum `sum_i w_i y_i` of the grid values: points of
different attitudes drew independent molecules (each attitude's generator is seeded by its
flow direction), points that differ along configuration axes only ("environment.altitude_km")
the same ones, so their errors are taken as fully correlated:
`SE^2 = sum_a w_a^2 (sum_e w_e sigma_ae)^2` over the attitude points a and configuration points e;
attitude points of one body-frame flow (every aoa at aos = +-90) add up before the squares.
Interpolating the standard errors like the loads gave sqrt(2) too much midway between two
attitudes of equal error, and with a cubic spline's negative weights down to 0.43 of it (the
test's tables).
"""

from __future__ import annotations

import bisect
import itertools
import math

import numpy as np
import xarray as xr
from scipy.interpolate import RegularGridInterpolator, make_interp_spline
from scipy.sparse.linalg import spsolve

from .errors import DisturbError


# "deg" in tables written before the UDUNITS spelling "degree".
ANGLE_UNITS = ("degree", "deg")
# The environment axis along which the free stream falls about exponentially, and the variables then interpolated as
# their logarithms (`Interpolator`).
ALTITUDE = "environment.altitude_km"
LOG_VARIABLES = ("density", "dynamic_pressure")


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
    variable or all of them: build it once for the many lookups of a simulation (one number per axis is checked in
    plain floats; a linear lookup of it takes about 0.04 ms, the same to the bit as arrays). A TPMC table's
    standard errors (`*_se`) come out as those of the interpolated values (module notes).

    Examples
    --------
    >>> at = Interpolator(table, ["aoa", "aos"])
    >>> at(aoa=12.5, aos=3.0)["force_aero"]          # (3,) N, body frame
    """

    def __init__(self, table: xr.Dataset, axes, method: str = "linear", *, _whole: bool = False) -> None:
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
        # A sweep keeps its axes in the order given ("--axis environment.altitude_km=2100,1800,1500").
        unsorted = [name for name in axes if np.any(np.diff(np.asarray(table[name].values, dtype=float)) <= 0)]
        if unsorted:
            table = table.sortby(unsorted)
            for name in unsorted:
                if np.any(np.diff(np.asarray(table[name].values, dtype=float)) == 0):
                    raise DisturbError(f"the table's axis {name} repeats a value: it cannot be interpolated along")
        self.axes, self.method = axes, method
        self.grids = {name: np.asarray(table[name].values, dtype=float) for name in axes}
        self.periods = {name: _period(x) if table[name].attrs.get("units") in ANGLE_UNITS else None for name, x in self.grids.items()}
        self._ends = {name: (float(x[0]), float(x[-1]), self.periods[name]) for name, x in self.grids.items()}
        # An altitude axis that rises above the atmosphere's top: no gas at its last points, where the dynamic pressure
        # is 0 and the coefficients are undefined. The gas-filled points make a table of their own, interpolated per
        # dynamic pressure (one zero had turned that off for the whole table: a linear drag 50 % off between its
        # points, a cubic one 4 times, of the wrong sign above); the cells above the last of them interpolate the
        # loads as they are, linearly, down to 0 at the first point without gas, and leave the coefficients undefined.
        self._split = None
        top = None if _whole else _gas_filled(table, axes)
        if top is not None:
            if method == "cubic" and 1 < top < 4:
                raise DisturbError(f"cubic interpolation needs at least 4 points along {ALTITUDE} with gas (the table has "
                                   f"{top} below the atmosphere's top); use linear")
            gas = Interpolator(table.isel({ALTITUDE: slice(0, top)}), axes, method)
            above = Interpolator(table.isel({ALTITUDE: slice(top - 1, None)}), axes, "linear", _whole=True)
            self._split = (self.grids[ALTITUDE][top - 1], gas, above)
            self.kept, self.layout, self._errors = gas.kept, gas.layout, gas._errors
            return
        for name, x in self.grids.items():
            if method == "cubic" and 1 < len(x) < 4 and self.periods[name] is None:
                raise DisturbError(f"cubic interpolation needs at least 4 points along {name} (the table has {len(x)})")
        # Variables over any queried axis, stacked along one trailing axis.
        self.kept: dict[str, xr.DataArray] = {}
        self.layout: list[tuple[str, tuple[str, ...], tuple[int, ...], slice]] = []
        # Along an altitude axis the dynamic pressure falls about exponentially: the aerodynamic loads are interpolated
        # as loads per dynamic pressure (smooth in altitude) times the dynamic pressure, it and the density as their
        # logarithms (exact for an exponential atmosphere; along attitude axes both are constant). Along other axes
        # (an explicit density, to which the loads are proportional) they interpolate as they are.
        q = table.data_vars.get("dynamic_pressure")
        scaled = ALTITUDE in axes and q is not None and np.issubdtype(q.dtype, np.floating) and bool(np.all(q.values > 0))
        self._log, self._per_q, self._unit = set(), set(), set()
        blocks, width = [], 0
        se_blocks = []
        for var_name, var in table.data_vars.items():
            if not set(axes) & set(var.dims) or not np.issubdtype(var.dtype, np.floating):
                self.kept[var_name] = var
                continue
            standard_error = var.attrs.get("statistic") == "standard_error"
            if scaled and var_name in LOG_VARIABLES and bool(np.all(var.values > 0)):
                var = np.log(var)
                self._log.add(var_name)
            elif scaled and var.attrs.get("model") == "aero" and not var_name.endswith("_norm"):
                var = var / q
                self._per_q.add(var_name)
            if str(var.attrs.get("long_name", "")).startswith("unit ") and var.dims[-1:] == ("axis",):
                self._unit.add(var_name)  # a direction (flow_B, sun_B, nadir_B): unit again after interpolating
            # Over some of the axes only (the free stream over an altitude axis): constant along the others.
            var = var.expand_dims({name: table.sizes[name] for name in axes if name not in var.dims})
            rest = tuple(d for d in var.dims if d not in axes)
            values = var.transpose(*axes, *rest).values
            shape = values.shape[len(axes):]
            if standard_error:
                se_blocks.append((var_name, rest, shape, values.reshape(values.shape[: len(axes)] + (-1,))))
                continue
            blocks.append(values.reshape(values.shape[: len(axes)] + (-1,)))
            self.layout.append((var_name, rest, shape, slice(width, width + blocks[-1].shape[-1])))
            width += blocks[-1].shape[-1]
        values = np.concatenate(blocks, axis=-1) if blocks else np.zeros(tuple(len(x) for x in self.grids.values()) + (0,))
        self._errors = _StandardErrors(self, se_blocks, table) if se_blocks else None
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
        # Undefined values (NaN: the aero coefficients where no gas flows) would make a linear interpolation at the
        # grid point beside them NaN too (its cell's far corner, of weight 0, times NaN): they are interpolated as 0
        # and an interpolated indicator marks where they have a weight. A cubic spline spreads them everywhere.
        missing = np.isnan(values) if method == "linear" and grid_x else None
        self._width = None  # with undefined values: the columns, those after them their indicator
        if missing is not None and missing.any():
            self._width = values.shape[-1]
            values = np.concatenate([np.where(missing, 0.0, values), missing.astype(float)], axis=-1)
        self._values, self._grid = values, [x.tolist() for x in grid_x]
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
        step = self._step(at) if self._split is None else None
        if step is not None:  # a simulation's step: numbers, checked in plain floats (numpy's checks cost 40 us a call)
            points, lead = np.array([step]), ()
        else:
            queries, points = self._points(at)
            if self._split is not None:
                return self._parts(queries[0].shape, points)
            lead = queries[0].shape
        inside = points[:, self._use]
        if self._rgi is None:
            flat = np.broadcast_to(self._values, (len(points),) + self._values.shape)
        elif self.method == "linear" and len(points) == 1:
            flat = _weighted(self._values, self._corners(inside[0].tolist()))[None]
        else:
            flat = self._rgi(inside)
        if self._width is not None:
            flat = np.where(flat[:, self._width:] > 0.0, np.nan, flat[:, :self._width])
        out = {name: flat[:, cols].reshape(lead + shape) for name, _, shape, cols in self.layout}
        if self._errors is not None:
            out |= self._errors(points, lead)
        for name in self._log:
            out[name] = np.exp(out[name])
        if self._per_q:  # the dynamic pressure varies along the altitude axis: it is interpolated too
            rest = {name: dims for name, dims, _, _ in self.layout + (self._errors.layout if self._errors else [])}
            for name in self._per_q:
                out[name] = out[name] * _along(out["dynamic_pressure"], rest["dynamic_pressure"], rest[name], len(lead))
        for name in self._unit:
            # Between grid points a chord of unit vectors is shorter than 1 (cos 2.5 degrees midway on a 5-degree grid).
            if out[name].ndim == 1:  # one point: numpy's norm took 10 us; the same sum of squares, in order
                norm = math.sqrt(sum(x * x for x in out[name].tolist()))
                out[name] = out[name] / norm if norm > 0 else out[name].copy()
                continue
            norm = np.linalg.norm(out[name], axis=-1, keepdims=True)
            out[name] = np.divide(out[name], norm, out=out[name].copy(), where=norm > 0)
        return out

    def _step(self, at: dict) -> list[float] | None:
        """The point of `at` as `_points` makes it (wrapped, clipped to the grid's ends), when it is one number per axis
        inside the table; else None, and `_points` takes it (arrays, and the errors that name what is wrong)."""
        if len(at) != len(self.axes):
            return None
        point = []
        for name in self.axes:
            q = at.get(name)
            if not isinstance(q, (float, int)) or isinstance(q, bool) or not math.isfinite(q):
                return None
            low, high, period = self._ends[name]
            if period:
                point.append(low + (float(q) - low) % period)  # Python's float modulo is numpy's `mod`, to the bit
            elif low - 1e-9 <= q <= high + 1e-9 and high > low:
                point.append(min(max(float(q), low), high))
            else:
                return None
        return point

    def _corners(self, point: list[float]) -> list[tuple[float, tuple[int, ...]]]:
        """The corners of the grid cell holding `point` (inside the grid) with a weight in a linear interpolation:
        (weight, index). In Python floats: for one point RegularGridInterpolator's own work cost 0.15 ms a call."""
        cells = []
        for x, q in zip(self._grid, point):
            i = min(max(bisect.bisect_right(x, q) - 1, 0), len(x) - 2)
            t = (q - x[i]) / (x[i + 1] - x[i])
            cells.append(((1.0 - t, i), (t, i + 1)))
        corners = []
        for corner in itertools.product(*cells):
            weight = math.prod(w for w, _ in corner)
            if weight != 0.0:
                corners.append((weight, tuple(i for _, i in corner)))
        return corners

    def _parts(self, lead: tuple, points: np.ndarray) -> dict[str, np.ndarray]:
        """The values at `points` (`_points`) of a table split at the atmosphere's top (`__init__`)."""
        last, gas, above = self._split
        low = points[:, self.axes.index(ALTITUDE)] <= last
        out = {}
        for part, rows in ((gas, low), (above, ~low)):
            if rows.any():
                values = part(**{name: points[rows, k] for k, name in enumerate(self.axes)})
                for name, value in values.items():
                    out.setdefault(name, np.empty((len(points),) + value.shape[1:], value.dtype))[rows] = value
        return {name: value.reshape(lead + value.shape[1:]) for name, value in out.items()}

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
                outside = q.ravel()[(q.ravel() < x[0] - 1e-9) | (q.ravel() > x[-1] + 1e-9)]
                raise DisturbError(f"{name} = {_values(q, outside)} is outside the table's range [{x[0]:g}, {x[-1]:g}]")
            if len(x) == 1 and not np.allclose(q, x[0]):
                raise DisturbError(f"{name} = {_values(q, q.ravel()[~np.isclose(q.ravel(), x[0])])}: the table has the "
                                   f"single value {x[0]:g}")
            points.append(x[0] + np.mod(q - x[0], period) if period else np.clip(q, x[0], x[-1]))
        return queries, np.stack([p.ravel() for p in points], axis=-1)


def _gas_filled(table: xr.Dataset, axes: list[str]) -> int | None:
    """The number of points with gas along an altitude axis of `axes` (ascending) when they come first and the others
    have none (dynamic pressure 0 at every other coordinate); None if every point has gas, or none, or not so."""
    q = table.data_vars.get("dynamic_pressure")
    if ALTITUDE not in axes or q is None or ALTITUDE not in q.dims or not np.issubdtype(q.dtype, np.floating):
        return None
    others = [d for d in q.dims if d != ALTITUDE]
    gas, vacuum = (q > 0).all(others).values, (q == 0).all(others).values
    top = int(np.argmin(gas)) if not gas.all() else len(gas)
    if not 0 < top < len(gas) or not vacuum[top:].all():
        return None
    return top


def _along(values: np.ndarray, dims: tuple[str, ...], target: tuple[str, ...], lead: int) -> np.ndarray:
    """`values` (`lead` point axes, then `dims`) arranged to broadcast against an array over the points and `target`
    (which holds `dims`, perhaps in another order): the dynamic pressure over the axes kept (a hinge angle not asked
    for), against a load over those and more."""
    kept = [d for d in target if d in dims]
    values = np.transpose(values, [*range(lead), *(lead + dims.index(d) for d in kept)])
    return values.reshape(values.shape[:lead] + tuple(values.shape[lead + kept.index(d)] if d in kept else 1 for d in target))


def _weighted(values: np.ndarray, corners: list[tuple[float, tuple[int, ...]]]) -> np.ndarray:
    """The sum of `values`' rows at the corners (`Interpolator._corners`), weighted."""
    out = 0.0
    for weight, index in corners:
        out = out + weight * values[index]
    return out


def _values(query: np.ndarray, wrong: np.ndarray) -> str:
    """The `wrong` values of a query for an error message: all of a few, else how many and the extremes (an array
    of a thousand printed in full made an error of 20 kB)."""
    if query.size <= 5:
        return str(query.ravel().tolist())
    return f"{wrong.min():g}..{wrong.max():g} ({len(wrong)} of the {query.size} values)"


class _StandardErrors:
    """The standard errors of an `Interpolator`'s interpolated values (module notes), from per-axis weights.

    Both methods are tensor products of one-dimensional interpolations, so a point's weight on a grid point is the
    product of its weights along each axis; those come from interpolating the identity along the axis (on a periodic
    axis its wrapped copy, so that a point and its copies count as one).
    """

    # Points handled at once: the contractions hold (points, grid points) arrays.
    POINTS = 256

    def __init__(self, interpolator: "Interpolator", blocks: list, table: xr.Dataset) -> None:
        self.layout, width = [], 0
        for name, rest, shape, values in blocks:
            self.layout.append((name, rest, shape, slice(width, width + values.shape[-1])))
            width += values.shape[-1]
        sigma = np.concatenate([values for *_, values in blocks], axis=-1)
        axes = []  # (column of the query points, errors correlated along it, weights along it)
        for k, name in enumerate(interpolator.axes):
            x, period = interpolator.grids[name], interpolator.periods[name]
            if len(x) == 1:
                sigma = sigma[0]  # the axes before it were taken already: it is the first left
                continue
            xs, identity = _wrap(x, np.eye(len(x)), period, 0) if period else (x, np.eye(len(x)))
            # The spline RegularGridInterpolator fits along one axis (not-a-knot for cubic), solved once here: its
            # own calls solve again each time, 0.1 ms an axis.
            weights = make_interp_spline(xs, identity, k=1 if interpolator.method == "linear" else 3)
            axes.append((k, "." in name, weights))  # a configuration axis: the same molecules all along it
            sigma = np.moveaxis(sigma, 0, -1)  # this axis to the back, so that the next one is in front
        sigma = np.moveaxis(sigma, 0, -1) if axes else sigma  # (axes..., columns) again
        # Correlated (configuration) axes first: their weights apply to the errors, the others' squares to the variances.
        order = sorted(range(len(axes)), key=lambda d: not axes[d][1])
        self.sigma = np.transpose(sigma, order + [len(axes)])
        self.axes = [axes[d] for d in order]
        # NaN errors (the coefficients' where no gas flows) are left out of the sums and mark what they touch.
        missing = np.isnan(self.sigma)
        self.unknown = missing.astype(float) if missing.any() and self.axes else None
        self.sigma = np.where(missing, 0.0, self.sigma) if self.unknown is not None else self.sigma
        self.correlated = sum(correlated for _, correlated, _ in self.axes)
        attitude = [interpolator.axes[k] for k, correlated, _ in self.axes if not correlated]
        self.shared = _shared_flows(table, interpolator, attitude, self.sigma.shape[self.correlated:-1])

    def __call__(self, points: np.ndarray, lead: tuple) -> dict[str, np.ndarray]:
        if not self.axes:
            out = np.broadcast_to(self.sigma, (len(points),) + self.sigma.shape)
        else:
            out = np.empty((len(points), self.sigma.shape[-1]))
            for start in range(0, len(points), self.POINTS):
                out[start:start + self.POINTS] = self._part(points[start:start + self.POINTS])
        return {name: out[:, cols].reshape(lead + shape) for name, _, shape, cols in self.layout}

    def _part(self, points: np.ndarray) -> np.ndarray:
        """The configuration axes' weights on the errors, then the attitude axes' squared weights on their squares;
        the attitude points that share a flow (`shared`) add their weighted errors up before the squares instead.
        Unknown where a grid point of unknown error (NaN: no gas there) has a weight."""
        n = self.correlated
        weights = [a[2](points[:, a[0]]) for a in self.axes]
        acc = _contract(self.sigma, weights[:n], True)
        if n == len(self.axes):
            out = np.abs(acc)
        else:
            variance = _contract(np.square(acc), [np.square(w) for w in weights[n:]], n == 0)
            if self.shared is not None:
                index, starts = self.shared
                w = np.prod([wd[:, i] for wd, i in zip(weights[n:], index)], axis=0)  # (points, shared attitude points)
                terms = w[:, :, None] * acc[(slice(None),) * (n > 0) + tuple(index)]
                sums = np.add.reduceat(terms, starts, axis=1)  # (points, flows, columns)
                variance = variance + np.square(sums).sum(axis=1) - np.square(terms).sum(axis=1)
            out = np.sqrt(np.maximum(variance, 0.0))  # rounding: the correction may overshoot by an ulp
        if self.unknown is not None:  # a linear interpolation away from them stays known, as the loads do
            out[_contract(self.unknown, [np.abs(w) for w in weights], True) > 0] = np.nan
        return out


def _contract(acc: np.ndarray, weights: list[np.ndarray], first: bool) -> np.ndarray:
    """`acc` contracted along its leading grid axes (after a points axis unless `first`) with `weights`
    ((points, grid points) each, in the axes' order)."""
    for d, w in enumerate(weights):
        acc = np.tensordot(w, acc, axes=(1, 0)) if first and d == 0 else np.einsum("mi,mi...->m...", w, acc)
    return acc


def _shared_flows(table: xr.Dataset, interpolator: "Interpolator", names: list[str], shape: tuple) \
        -> tuple[tuple[np.ndarray, ...], np.ndarray] | None:
    """The attitude grid points (over the axes `names`, of `shape`) whose body-frame flow another one has too (to the
    12 decimals that seed their molecules, `raytrace.keyed`): their indices along each axis, those of one flow
    together, and where each flow's begin; None if every point has its own or the table does not say (no `flow_B`
    over those axes alone)."""
    from .raytrace import keyed

    flow = table.data_vars.get("flow_B")
    if flow is None or not names:
        return None
    flow = flow.isel({d: 0 for d in flow.dims if d in interpolator.grids and len(interpolator.grids[d]) == 1})
    if set(flow.dims) - set(names) - {"axis"}:
        return None
    flow = flow.expand_dims({d: table.sizes[d] for d in names if d not in flow.dims}).transpose(*names, "axis")
    _, group, count = np.unique(keyed(flow.values.reshape(-1, 3)), axis=0, return_inverse=True, return_counts=True)
    group = group.ravel()
    points = np.flatnonzero(count[group] > 1)
    if not len(points):
        return None
    points = points[np.argsort(group[points], kind="stable")]
    starts = np.flatnonzero(np.r_[True, np.diff(group[points]) != 0])
    return np.unravel_index(points, shape), starts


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
    for name, rest, _, _ in interpolator.layout + (interpolator._errors.layout if interpolator._errors else []):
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
    "torque_norm"}}), "coefficients", "projected_area", "reference_area" (the table's one, for every attitude),
    "reference_area_source", "units"
    ({"<model> <key>": units}); of TPMC tables also "standard_error" ({"force_aero", "torque_aero",
    "drag_aero", "lift_aero", "CD", ...}, as `disturb run --json` gives them) and "molecules".
    """
    left = [d for d in table.dims if d not in at and d != "axis"]
    if left:
        flags = [f"--{d} VALUE" if d in ("aoa", "aos") else f"--at {d}=VALUE" for d in left]
        raise DisturbError(f"the table also varies along {', '.join(left)}: give {', '.join(flags)}")
    point = interpolate(table, method=method, **at)
    out: dict = {"at": {k: float(v) for k, v in at.items()}, "by_model": {}, "coefficients": {}, "projected_area": {}, "units": {}}
    for name, var in point.data_vars.items():
        # NaN (aero normalised by a zero dynamic pressure) is null in JSON.
        value = np.where(np.isfinite(var.values), var.values, None).tolist() if np.issubdtype(var.dtype, np.floating) else var.values.tolist()
        model = var.attrs.get("model")
        if name.endswith("_se"):  # TPMC's standard errors, keyed as in `disturb run --json`
            out.setdefault("standard_error", {})[name[:-3]] = value
        elif name == "tpmc_molecules":
            out["molecules"] = value
        elif model and name.startswith(("force_", "torque_")):
            key = name.split("_")[0] + ("_norm" if name.endswith("_norm") else "")
            out["by_model"].setdefault(model, {})[key] = value
            out["units"][f"{model} {key}"] = var.attrs.get("units", "")
        elif name.startswith("projected_area_"):
            out["projected_area"][name[15:]] = value
        elif name == "reference_area":
            out["reference_area"] = value
            out["reference_area_source"] = var.attrs.get("source", "")
        elif var.attrs.get("long_name", "").startswith("coefficient"):
            out["coefficients"][name] = value
    return out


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
