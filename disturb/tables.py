"""Lookup tables: the schema of an attitude sweep's labelled xarray Dataset, its assembly, and reading and writing it.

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
  (m^2, m^3); srp, albedo and earth_ir by the unobstructed solar pressure at the
  spacecraft's Sun distance, no eclipse, `p_s = S / c` (`Environment.unobstructed_solar_pressure`;
  m^2, m^3; the SRP at 1 AU is `norm * solar_pressure_1au`); the gravity-gradient torque by
  `3 mu / R^3` (kg m^2). A surface emitting at a fixed wall temperature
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

The sweep that fills a table runs in `disturb.sweep`; lookups in it are `disturb.interpolation`.
"""

from __future__ import annotations

import hashlib
import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import xarray as xr

from . import __version__, table_files
from .analysis import coefficient_values
from .attitude import Sweep
from .config import Config
from .constants import SPEED_OF_LIGHT
from .environment import Environment, from_config, gas_surface_report
from .errors import DisturbError
from .files import atomic_path, check_writable
from .models import tpmc
from .spacecraft import Spacecraft


FORMATS = {".nc": "NetCDF", ".csv": "CSV (with its PATH.json sidecar)", ".xml": "Basilisk SRP lookup XML"}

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


def environment_scalars(env: Environment) -> dict[str, float]:
    """The scales a simulator multiplies the normalised loads by, and the free stream."""
    s = env.stream
    return {
        "dynamic_pressure": s.dynamic_pressure,
        "solar_pressure": env.unobstructed_solar_pressure,
        "solar_pressure_1au": env.solar_flux_1au / SPEED_OF_LIGHT,
        "density": s.density,
        "speed": s.speed,
        "temperature": s.temperature,
        "speed_ratio": float(s.speed_ratio),
        "gravity_gradient_scale": 3.0 * env.mu / env.radius**3,
    }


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


def assemble(sweep, axes, envs, tasks, results, m, flow, sun, nadir, sc) -> xr.Dataset:
    """The table of a finished sweep: the chunks' `results` by (environment, first attitude), with the
    environment scalars, normalised loads, coefficients, directions and coordinates."""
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
    if name.endswith("_se"):  # before the loads': `force_aero_se` is no load of a model "aero_se"
        base = _variable_attrs(name[:-3])
        return {**base, "long_name": f"standard error of the {base['long_name']} (TPMC)", "statistic": "standard_error"}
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


def attributes(config, sweep, models, fixed_sun, sun, files, digest, description, sc) -> dict[str, str | float]:
    """The table's global attributes: provenance, the configuration, the sweep and the conventions."""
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
