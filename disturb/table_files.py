"""Files for the ecosystems that read tables and orbit records: CF NetCDF, plain CSV, Basilisk XML.

- NetCDF (`write_netcdf`, `read_netcdf`): CF-1.10 as far as it applies. Units in UDUNITS
  spelling, `standard_name` where CF has one, no `_FillValue` on coordinates, no dot in a
  dimension name (an environment axis "environment.altitude_km" is stored as
  "environment_altitude_km" with its key in the `config_key` attribute), and string labels
  ("x", "y", "z"; model names) as auxiliary coordinates `<dim>_label` on an integer index,
  since CF coordinate variables are numeric. An orbit's `time` is "seconds since <epoch>",
  which xarray decodes into datetimes. `read_netcdf` undoes the renaming.
- CSV (`write_csv`, `read_csv`): one row per point of the row dimensions (attitudes and
  environment axes; orbit steps), one column per value, `name[_label...] [units]`, so
  `pandas.read_csv(path)` reads it without options. Everything else (attributes, each
  variable's dimensions and attributes, the coordinates) is in the sidecar `PATH.json`,
  from which `read_csv` rebuilds the Dataset exactly.
- Basilisk XML (`write_basilisk`, `read_basilisk`): `srp_values` with `sHatBValues`,
  `forceBValues`, `torqueBValues` as Basilisk's `parseSRPLookup.py` reads them (children
  counted, `index` attributes, `value_1..3`); a leading XML comment (ignored by that
  parser) says what the numbers are. Repeated Sun directions (aoa = -180 and 180, every aoa
  at a pole) are written once, and a sweep that leaves part of the sphere far from every
  entry gets a warning: Basilisk applies the nearest entry whatever its distance.
"""

from __future__ import annotations

import csv
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.spatial import cKDTree

from . import attitude
from .errors import DisturbError

CONVENTIONS = "CF-1.10"
# CF standard names of the variables that have one (CF standard name table v84).
STANDARD_NAMES = {"density": "air_density", "temperature": "air_temperature", "speed": "platform_speed_wrt_air"}
LABEL = "_label"
SIDECAR = ".json"
CSV_FORMAT = "disturb-csv 1"
# Directions closer than this (chord, unit vectors) are one entry of a Basilisk table.
SAME_DIRECTION = 1e-9
COVERAGE_PROBES = 4000


# --- NetCDF --------------------------------------------------------------------------


def write_netcdf(ds: xr.Dataset, path: str | Path) -> None:
    """Write `ds` as CF NetCDF (h5netcdf) to `path`."""
    cf = ds.copy()
    renames = {d: d.replace(".", "_") for d in cf.dims if "." in d}
    for old, new in renames.items():
        cf[old].attrs["config_key"] = old
    cf = cf.rename(renames)
    for dim in [d for d in cf.dims if d in cf.coords and cf[d].dtype.kind in "OUS"]:
        labels = cf[dim]
        cf = cf.drop_vars(dim).assign_coords({dim + LABEL: ((dim,), labels.values.astype(str), {"long_name": f"{dim} label"})})
        cf = cf.assign_coords({dim: ((dim,), np.arange(labels.size, dtype=np.int32), {"long_name": f"{dim} index", "units": "1"})})
    for name, var in cf.variables.items():
        if name in STANDARD_NAMES:
            var.attrs.setdefault("standard_name", STANDARD_NAMES[name])
    # No fill value on coordinates (CF); Fletcher-32 checksums, so a damaged file fails to read
    # instead of giving wrong numbers.
    encoding = {name: {"fletcher32": True} for name, var in cf.variables.items() if var.dtype.kind in "fiu" and var.ndim}
    for name in cf.coords:
        encoding.setdefault(name, {})["_FillValue"] = None
    cf.attrs["Conventions"] = CONVENTIONS
    cf.to_netcdf(path, engine="h5netcdf", encoding=encoding)


def read_netcdf(path: str | Path) -> xr.Dataset:
    """A NetCDF file of `write_netcdf` as the Dataset that was written (labels and dotted names restored)."""
    with xr.open_dataset(path, engine="h5netcdf", decode_times=False) as ds:
        ds = ds.load()
    for label in [c for c in ds.coords if c.endswith(LABEL) and c[: -len(LABEL)] in ds.dims]:
        dim = label[: -len(LABEL)]
        ds = ds.drop_vars(dim).rename_vars({label: dim}).set_xindex(dim)
        ds[dim].attrs = {}
    ds = ds.rename({c: ds[c].attrs["config_key"] for c in list(ds.coords) if "config_key" in ds[c].attrs})
    for name in list(ds.coords):
        ds[name].attrs.pop("config_key", None)
    for name, var in ds.variables.items():
        if var.attrs.get("standard_name") == STANDARD_NAMES.get(name):
            var.attrs.pop("standard_name", None)
    ds.attrs.pop("Conventions", None)
    return ds


# --- CSV -----------------------------------------------------------------------------


def sidecar(path: str | Path) -> Path:
    """The metadata file beside a CSV: `PATH.json`."""
    path = Path(path)
    return path.with_name(path.name + SIDECAR)


def _columns(ds: xr.Dataset, rows: list[str]) -> dict[str, tuple[str, dict]]:
    """Column name -> (variable, selection along its non-row dimensions), in file order."""
    out = {}
    names = [c for c in ds.coords if c not in rows and ds[c].dims and set(ds[c].dims) <= set(rows)]
    for name in [*rows, *names, *ds.data_vars]:
        var = ds[name]
        inner = [d for d in var.dims if d not in rows]
        unit = var.attrs.get("units")
        suffix = f" [{unit}]" if unit else ""
        labels = [[str(v) for v in ds[d].values] if d in ds.coords else [str(i) for i in range(ds.sizes[d])] for d in inner]
        for combo in np.ndindex(*[len(l) for l in labels]):
            tail = "".join(f"_{labels[k][i]}" for k, i in enumerate(combo))
            out[f"{name}{tail}{suffix}"] = (name, dict(zip(inner, combo)))
    return out


def _text(value) -> str:
    if isinstance(value, np.datetime64):
        return str(np.datetime_as_string(value, unit="ms"))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return str(value.item() if hasattr(value, "item") else value)


def write_csv(ds: xr.Dataset, path: str | Path, rows: list[str], sidecar_path: str | Path | None = None) -> None:
    """Write `ds` as a CSV with one row per point of the dimensions `rows` (C order), and its sidecar.

    Coordinates over the rows come first as columns too, so the CSV stands alone; the
    sidecar (`sidecar_path`, default `PATH.json`) holds the attributes, every coordinate's
    values and each column's variable and position.
    """
    rows = list(rows)
    columns = _columns(ds, rows)
    meta = {
        "format": CSV_FORMAT,
        "rows": rows,
        "attrs": {k: _json(v) for k, v in ds.attrs.items()},
        "coords": {c: {"dims": list(ds[c].dims), "dtype": ds[c].dtype.str, "values": _json(ds[c].values), "attrs": dict(ds[c].attrs)}
                   for c in ds.coords},
        "variables": {v: {"dims": list(ds[v].dims), "attrs": dict(ds[v].attrs)} for v in ds.data_vars},
        "columns": [[head, name, select] for head, (name, select) in columns.items()],
    }
    shape = tuple(ds.sizes[d] for d in rows)
    arrays = []
    for name, select in columns.values():
        var = ds[name].isel(select)
        present = [d for d in rows if d in var.dims]
        values = var.transpose(*present).values.reshape([shape[k] if d in present else 1 for k, d in enumerate(rows)])
        arrays.append(np.broadcast_to(values, shape).ravel())
    with open(path, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(columns)
        for row in zip(*arrays):
            out.writerow([_text(x) for x in row])
    Path(sidecar_path or sidecar(path)).write_text(json.dumps(meta, indent=1))


def read_csv(path: str | Path) -> xr.Dataset:
    """The Dataset a CSV of `write_csv` holds, from the CSV and its sidecar `PATH.json`."""
    path = Path(path)
    meta_path = sidecar(path)
    if not meta_path.is_file():
        raise DisturbError(f"{path}: its metadata file {meta_path.name} is missing (disturb writes it beside the CSV)")
    meta = json.loads(meta_path.read_text())
    if meta.get("format") != CSV_FORMAT:
        raise DisturbError(f"{meta_path}: not a disturb CSV sidecar (format {meta.get('format')!r}, expected {CSV_FORMAT!r})")
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, [])
        cells = list(reader)
    if header != [c[0] for c in meta["columns"]]:
        raise DisturbError(f"{path}: the columns are not those {meta_path.name} lists (was the CSV edited?)")
    rows, specs = meta["rows"], meta["variables"]
    coords = {c: xr.Variable(s["dims"], np.asarray(s["values"], s["dtype"]), s["attrs"])
              for c, s in meta["coords"].items()}
    shape = tuple(coords[d].size for d in rows)
    present = len(cells)
    if present > int(np.prod(shape)) or any(len(r) != len(header) for r in cells[:-1]):
        raise DisturbError(f"{path}: {present} rows of {len(header)} cells where {meta_path.name} says {int(np.prod(shape))}")
    # A file cut short keeps its first rows; the rest are missing (NaN), for the caller's
    # completeness check to name.
    cells = [r + ["nan"] * (len(header) - len(r)) for r in cells] + [["nan"] * len(header)] * (int(np.prod(shape)) - present)
    arrays = {v: np.full([coords[d].size for d in s["dims"]], np.nan) for v, s in specs.items()}
    for k, (head, name, select) in enumerate(meta["columns"]):
        column = [r[k] for r in cells]
        if name in coords:  # the coordinates in the CSV repeat the sidecar's: check, do not read
            expected = np.broadcast_to(coords[name].values.reshape(
                [shape[i] if d in coords[name].dims else 1 for i, d in enumerate(rows)]), shape).ravel()
            if [_text(x) for x in expected[:present]] != column[:present]:
                raise DisturbError(f"{path}: column {head!r} is not the grid {meta_path.name} lists (rows reordered?)")
            continue
        dims = specs[name]["dims"]
        along = [d for d in rows if d in dims]
        try:
            values = np.array(column, float).reshape(shape)
        except ValueError:
            raise DisturbError(f"{path}: column {head!r} holds a value that is not a number") from None
        values = values[tuple(slice(None) if d in along else 0 for d in rows)]
        order = [d for d in dims if d not in select]
        arrays[name][tuple(select.get(d, slice(None)) for d in dims)] = np.moveaxis(
            values, range(len(along)), [order.index(d) for d in along])
    ds = xr.Dataset({v: xr.Variable(s["dims"], arrays[v], s["attrs"]) for v, s in specs.items()}, coords)
    ds.attrs.update(meta["attrs"])
    return ds


def _json(value):
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "M":
            return np.datetime_as_string(value, unit="ns").tolist()
        return value.tolist()
    return value.item() if isinstance(value, np.generic) else value


# --- Basilisk ------------------------------------------------------------------------


def unique_directions(s_hat: np.ndarray) -> np.ndarray:
    """Indices of the first occurrence of each distinct unit vector (rows of `s_hat`), in order."""
    tree = cKDTree(s_hat)
    first = np.full(len(s_hat), -1)
    for i, j in sorted(tree.query_pairs(SAME_DIRECTION)):
        first[j] = i if first[j] < 0 else min(first[j], i)
    return np.flatnonzero(first < 0)


def coverage(s_hat: np.ndarray) -> tuple[float, float]:
    """(gap, spacing) in degrees: the farthest any direction is from its nearest entry, and the
    largest distance from an entry to its nearest neighbour (the grid's own step)."""
    tree = cKDTree(s_hat)
    probes = attitude.flow_direction(attitude.fibonacci_directions(COVERAGE_PROBES).flat_dcm)
    chord = lambda d: np.degrees(2.0 * np.arcsin(np.clip(d / 2.0, 0.0, 1.0)))
    gap = float(chord(tree.query(probes)[0]).max())
    spacing = float(chord(tree.query(s_hat, k=2)[0][:, 1]).max()) if len(s_hat) > 1 else 0.0
    return gap, spacing


def write_basilisk(s_hat: np.ndarray, force: np.ndarray, torque: np.ndarray, path: str | Path, about: dict[str, str]) -> list[str]:
    """Write Basilisk's SRP lookup to `path`; return the warnings (partial coverage).

    Parameters
    ----------
    s_hat, force, torque : (m, 3)
        Sun direction (unit, body frame), SRP force (N) and torque about point B (N m) at 1 AU.
    about : lines of the leading comment, name -> text (tool, mesh, centre of mass, ...).
    """
    keep = unique_directions(s_hat)
    s_hat, force, torque = s_hat[keep], force[keep], torque[keep]
    gap, spacing = coverage(s_hat)
    warnings = []
    if gap > spacing + 1e-6:
        warnings.append(f"Basilisk lookup: the Sun directions cover part of the sphere only: some directions are {gap:.0f} deg from "
                        f"every entry (the grid step is {spacing:.0f} deg), and Basilisk applies the nearest entry however "
                        "far; sweep every direction (--sphere STEP) for a simulation")
    notes = {**about, "entries": f"{len(keep)} distinct Sun directions (repeated directions written once)",
             "coverage": f"every direction within {gap:.3g} deg of an entry", **({"warning": warnings[0]} if warnings else {})}
    root = ET.Element("srp_values")
    # "--" may not appear inside an XML comment.
    root.append(ET.Comment("\n" + "\n".join(f"  {k}: {v}".replace("--", "- -") for k, v in notes.items()) + "\n"))
    for group, item, values in (("sHatBValues", "sHat_B", s_hat), ("forceBValues", "force_B", force), ("torqueBValues", "torque_B", torque)):
        node = ET.SubElement(root, group)
        for i, v in enumerate(values):
            entry = ET.SubElement(node, item, index=str(i))
            for k in range(3):
                # 17 significant digits: Basilisk's own files use fixed 16 decimals, which
                # would keep only a few digits of forces of order 1e-6 N.
                ET.SubElement(entry, f"value_{k + 1}").text = f"{v[k]:.17g}"
    ET.indent(root, space="   ")
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
    return warnings


def read_basilisk(path: str | Path) -> xr.Dataset:
    """`sHat_B`, `forceB`, `torqueB` per index, as Basilisk reads them."""
    root = ET.parse(path).getroot()
    out = {}
    for group, item, name in (("sHatBValues", "sHat_B", "sHat_B"), ("forceBValues", "force_B", "forceB"), ("torqueBValues", "torque_B", "torqueB")):
        node = root.find(group)
        if node is None:
            raise DisturbError(f"{path}: no <{group}> element (not a Basilisk SRP lookup)")
        entries = node.findall(item)
        values = np.full((len(entries), 3), np.nan)
        for entry in entries:
            values[int(entry.attrib["index"])] = [float(entry.find(f"value_{k + 1}").text) for k in range(3)]
        out[name] = xr.Variable(("index", "axis"), values)
    return xr.Dataset(out, {"axis": ["x", "y", "z"]})
