"""Disturbance budget over an orbit: loads at each step and the momentum they accumulate.

`simulate` propagates the `[orbit]` elements (two-body), finds at each step the
environment (altitude, free stream of the configured atmosphere, Sun direction and distance,
Earth's shadow) and the attitude of a law from `disturb.attitude_laws`, evaluates every enabled
model through `analysis.evaluate` (one call, one environment per step) and integrates the
torque into angular momentum:

- ``H_I(t) = int_0^t C^T T_B dt`` (trapezoid), inertial (ECI) axes: the momentum an
  actuator system must absorb;
- ``H_B(t) = int_0^t T_B dt``: the body components of the torque integrated one by one.
  It is *not* ``C H_I`` when the body turns (LVLH pointing); it is what a body-fixed
  momentum store would accumulate if gyroscopic coupling were ignored, the usual first
  sizing figure for Earth-pointing spacecraft.

Secular versus cyclic (`summarise`): the secular torque is the time-mean torque
``H(t_end)/t_end``, the secular momentum ``mean x t``; the cyclic amplitude is half the
peak-to-peak of the residual ``H - mean x t``. Over a whole number of orbits the mean
holds no once- or twice-per-orbit term (exactly so with uniform steps, where the trapezoid
integrates them without error); over a fraction of an orbit part of the cyclic term
shows up as secular.

Frames: body (the mesh's axes), ECI (`disturb.orbit`). Units SI: s, m, N, N m, N m s.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import xarray as xr
from numpy.typing import NDArray
from scipy.integrate import cumulative_trapezoid
from scipy.spatial.transform import Rotation

from . import __version__, attitude_laws, table_files
from .analysis import Cases, enabled_models, evaluate
from .config import Config
from .constants import EARTH_EQUATORIAL_RADIUS, EARTH_ROTATION_RATE
from .environment import Environment, Environments, atmosphere_state, free_stream, from_config, gas_surface_report
from .errors import DisturbError
from .epochs import utc_datetime64
from .files import atomic_path
from .frames import altitude, geocentric_latitude_longitude, geodetic, relative_velocity
from .models.gas_surface import gas_surface_model
from .orbit import Elements, check_elements, period, propagate
from .raytrace import TraceSettings, direction_seed
from .spacecraft import Spacecraft
from .sun import shadow_fraction, sun_distance_au, sun_position
from .vectors import unit

AXES = ("x", "y", "z")
# The orbit plot's log panel shows torques down to this fraction of the largest.
LOG_FLOOR = 1e-8


def parse_epoch(text: str, name: str = "--epoch") -> np.datetime64:
    """UTC instant from an ISO 8601 string (naive = UTC; an offset or Z is converted), naming `name` if it is not one."""
    try:
        return utc_datetime64(str(text))[()]
    except DisturbError:
        raise DisturbError(f"{name} {text!r}: expected an ISO 8601 UTC date and time, e.g. 2026-06-21T12:00:00") from None


def orbit_elements(config: Config) -> Elements:
    """Classical elements of the `[orbit]` section (altitude default: environment.altitude_km)."""
    o = config["orbit"]
    if o["altitude_km"] is not None and o["a_km"] is not None:
        raise DisturbError(f"{config.where('orbit')}: give altitude_km or a_km, not both")
    if o["a_km"] is not None:
        a = o["a_km"] * 1e3
    else:
        a = EARTH_EQUATORIAL_RADIUS + 1e3 * (o["altitude_km"] if o["altitude_km"] is not None else config["environment"]["altitude_km"])
    e = o["e"]
    check_elements(a, e, config.where("orbit.e"), config.where("orbit"))
    deg = np.radians
    return Elements(a, e, deg(o["i_deg"]), deg(o["raan_deg"]), deg(o["argp_deg"]), deg(o["nu_deg"]))


def parse_duration(text: str, orbit_period: float) -> float:
    """Seconds from "5400", "5400s", "1orbit" or "3orbits" (whole or fractional orbits)."""
    match = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*(orbits?|s)?\s*", str(text))
    if not match or not float(match.group(1)) > 0.0:
        raise DisturbError(f"--duration {text!r}: expected seconds (5400) or orbits (3orbits), > 0")
    value = float(match.group(1))
    return value * orbit_period if match.group(2) and match.group(2).startswith("orbit") else value


# Steps of one orbit run: each keeps its loads and environment (~2 kB), and takes ~5 ms.
MAX_STEPS = 1_000_000


def time_grid(duration: float, step: float) -> NDArray[np.float64]:
    """Times 0, step, 2 step, ... up to `duration` (s), ending exactly at `duration`."""
    if not (np.isfinite(step) and step > 0.0):
        raise DisturbError(f"--step {step:g}: expected a time step > 0 s")
    if not step <= duration:
        raise DisturbError(f"--step {step:g} s is longer than the duration ({duration:g} s)")
    count = int(np.floor(duration / step + 1e-9))
    if count + 1 > MAX_STEPS:
        raise DisturbError(f"--duration {duration:g} s with --step {step:g} s is {count + 1:,} steps (limit {MAX_STEPS:,}); "
                           "use a longer --step or a shorter --duration")
    times = np.arange(count + 1) * step
    return times if abs(times[-1] - duration) <= 1e-9 * duration else np.r_[times, duration]


@dataclass
class Steps:
    """What the models need at each step of an orbit (m steps; ECI vectors (m, 3), SI units).

    `dcm` (m, 3, 3) maps ECI to body; `cases` holds the body-frame flow, Sun and nadir
    directions; `envs` the batch of one `Environment` per step; `shadow` the solar-disc fraction seen
    past the Earth; `distance` the Sun distance in AU; `speed` the speed relative to the air.
    """

    elements: Elements
    times: NDArray[np.float64]
    stamps: NDArray
    r: NDArray[np.float64]
    v: NDArray[np.float64]
    r_sun: NDArray[np.float64]
    distance: NDArray[np.float64]
    shadow: NDArray[np.float64]
    speed: NDArray[np.float64]
    dcm: NDArray[np.float64]
    cases: Cases
    envs: Environments


def orbit_steps(config: Config, law: attitude_laws.AttitudeLaw, epoch: np.datetime64, times: NDArray[np.float64]) -> Steps:
    """Orbit state, attitude, directions and environment at `times` s after `epoch`.

    The `[environment]` section gives the atmosphere model, the solar flux at 1 AU and the
    Earth radiation settings; its altitude, speed, date, latitude, longitude, Sun distance
    and eclipse are replaced by the orbit's at each step (the shadow of `orbit.eclipse`
    scales the solar flux; `environment.density` etc., if given, stay fixed).
    """
    el = orbit_elements(config)
    o, env_cfg = config["orbit"], config["environment"]
    times = np.asarray(times, float)
    stamps = epoch + np.round(times * 1e9).astype("timedelta64[ns]")
    r, v = propagate(el, times)
    r_sun = sun_position(stamps)
    distance = sun_distance_au(stamps)
    shadow = np.ones(len(times)) if o["eclipse"] == "none" else shadow_fraction(r, r_sun, o["eclipse"])
    dcm = law.dcm(times, r, v, r_sun)
    cases = attitude_laws.directions(dcm, r, v, r_sun, o["corotating"])
    cases.time = times  # for hinge angle laws

    speed = np.linalg.norm(relative_velocity(r, v, EARTH_ROTATION_RATE if o["corotating"] else 0.0), axis=1)
    heights = altitude(r)
    # NRLMSIS takes geodetic coordinates; the seed and exponential models are spherical.
    # (The height over the sphere and the geocentric latitude made the density 1.4x too
    # high near the poles of a 400 km polar orbit.)
    ellipsoid_height, geodetic_lat = geodetic(r)
    _, lon = geocentric_latitude_longitude(r, stamps)
    nrlmsis = env_cfg["atmosphere"] == "nrlmsis"
    base = from_config(config)
    envs = []
    for k in range(len(times)):
        local = {**env_cfg, "date": stamps[k], "latitude_deg": float(geodetic_lat[k]), "longitude_deg": float(lon[k])}
        state = atmosphere_state(local, float(ellipsoid_height[k] if nrlmsis else heights[k]))
        envs.append(replace(
            base,
            altitude=float(heights[k]),
            stream=free_stream(local, float(heights[k]), float(speed[k]), state=state),
            solar_flux=float(shadow[k] * base.solar_flux_1au / distance[k] ** 2),
            sun_distance_au=float(distance[k]),
            shadow=float(shadow[k]),
            eclipse="none",  # the shadow is in solar_flux already
            state=state,
        ))
    return Steps(el, times, stamps, r, v, r_sun, distance, shadow, speed, dcm, cases, Environments(envs))


def simulate(
    config: Config,
    sc: Spacecraft,
    law: attitude_laws.AttitudeLaw,
    epoch: np.datetime64,
    times: NDArray[np.float64],
    progress: Callable[[int], None] | None = None,
    law_name: str = "",
    recording: str | Path | None = None,
    color: str = "pressure",
) -> xr.Dataset:
    """Loads of every enabled model and accumulated momentum at `times` s after `epoch`.

    Parameters
    ----------
    config : Config
        `[orbit]` (elements, co-rotation, eclipse), `[environment]` (as `orbit_steps`), `[models]`.
    sc : Spacecraft
    law : attitude law (`disturb.attitude_laws`).
    epoch : UTC instant of the elements.
    times : (m,) s since the epoch, increasing.
    progress : called with the number of steps finished.
    law_name : how to describe the law in the output attributes.
    recording : a Rerun .rrd file to write as well: the elements coloured by `color` at every
        step, on a "time" timeline (per-element loads of every step are kept for it).

    Returns
    -------
    xarray.Dataset
        Per step (dim "time"): orbit state (ECI), environment, body-frame directions,
        attitude quaternion, and per model ("model", with "total") body-frame force and
        torque about the centre of mass, H_B and H_I. Every variable has `units`.
    """
    st = orbit_steps(config, law, epoch, times)
    el, times, stamps, r, v, dcm, cases, envs = st.elements, st.times, st.stamps, st.r, st.v, st.dcm, st.cases, st.envs
    o, env_cfg = config["orbit"], config["environment"]
    tracing = TraceSettings.from_config(config)
    result = evaluate(sc, envs, cases, enabled_models(config), config["models"]["gas_surface"], progress=progress,
                      keep_elements=recording is not None, tracing=tracing)
    names = [*result.by_model, "total"]
    loads = [*result.by_model.values(), result.total]
    force = np.stack([l.force for l in loads])
    torque = np.stack([l.torque for l in loads])
    h_body = cumulative_trapezoid(torque, times, axis=1, initial=0.0)
    h_inertial = cumulative_trapezoid(np.einsum("tji,mtj->mti", dcm, torque), times, axis=1, initial=0.0)
    if recording is not None:
        from . import viz

        labels = {"altitude_km": np.array([e.altitude for e in envs]) / 1000.0, "sunlit_fraction": st.shadow}
        momentum = {"inertial": h_inertial[-1], "body": h_body[-1]}  # H_I, H_B of all models together
        viz.record(sc, result, recording, color=color, steps=labels, times=times, name="disturb orbit", series=momentum)

    # Quaternion of the rotation carrying ECI onto body axes (C^T), sign kept continuous.
    quat = Rotation.from_matrix(np.swapaxes(dcm, -1, -2)).as_quat(scalar_first=True)
    flips = np.r_[1.0, np.sign(np.einsum("ti,ti->t", quat[1:], quat[:-1]))]
    quat *= np.cumprod(np.where(flips == 0.0, 1.0, flips))[:, None]

    stream = [e.stream for e in envs]
    per_step = lambda attr: np.array([getattr(s, attr) for s in stream])
    vec = ("time", "axis")
    per_model = ("model", "time", "axis")
    data = {
        "position": (vec, r, "m", "spacecraft position, ECI"),
        "velocity": (vec, v, "m s-1", "inertial velocity, ECI"),
        "altitude": ("time", np.array([e.altitude for e in envs]), "m", "altitude over the spherical Earth"),
        "density": ("time", per_step("density"), "kg m-3", "free-stream density"),
        "temperature": ("time", per_step("temperature"), "K", "free-stream kinetic temperature"),
        "speed": ("time", st.speed, "m s-1", "speed relative to the atmosphere"),
        "dynamic_pressure": ("time", per_step("dynamic_pressure"), "Pa", "rho v^2 / 2"),
        "sunlit_fraction": ("time", st.shadow, "1", f"fraction of the solar disc seen past the Earth ({o['eclipse']}): 1 in full Sun"),
        "solar_flux": ("time", np.array([e.solar_flux for e in envs]), "W m-2", "solar flux at the spacecraft, eclipse included"),
        "sun_distance": ("time", st.distance, "au", "Earth-Sun distance"),
        "flow_body": (vec, cases.flow, "1", "velocity relative to the air, body frame, unit"),
        "sun_body": (vec, cases.sun, "1", "spacecraft to Sun, body frame, unit"),
        "nadir_body": (vec, cases.nadir, "1", "spacecraft to Earth's centre, body frame, unit"),
        "quaternion": (("time", "component"), quat, "1", "scalar-first quaternion carrying ECI axes onto body axes"),
        "force": (per_model, force, "N", "force, body frame"),
        "torque": (per_model, torque, "N m", "torque about the centre of mass, body frame"),
        "momentum_body": (per_model, h_body, "N m s", "integral of the body-frame torque components (not C H_I)"),
        "momentum_inertial": (per_model, h_inertial, "N m s", "integral of the torque in ECI axes, int C^T T dt"),
        **{f"hinge_angle_{name}": ("time", angles, "deg", f"angle of the hinge of group {name}, right hand about its axis, 0 = as meshed")
           for name, angles in result.hinge_angles.items()},
    }
    gas_coords = {}
    if "aero" in result.by_model:
        gas, gas_coords = _gas_surface_variables(config, sc, envs)
        data.update(gas)
    if "torque_aero" in result.standard_error:
        data.update(_tpmc_variables(result.standard_error, times, dcm, cases.flow, tracing.seed))
    ds = xr.Dataset(
        {k: (dims, values, {"units": units, "long_name": doc}) for k, (dims, values, units, doc) in data.items()},
        coords={
            "time": ("time", times, {"units": "s", "long_name": "time since the epoch"}),
            "utc": ("time", stamps),
            "model": names,
            "axis": list(AXES),
            "component": ["w", "x", "y", "z"],
            **gas_coords,
        },
    )
    ds.attrs = {
        "title": "disturb orbit: disturbance torques and accumulated angular momentum",
        "tool": f"disturb {__version__}",
        "history": f"{datetime.now(timezone.utc).isoformat(timespec='seconds')} made by disturb {__version__} orbit",
        "epoch": str(epoch.astype("datetime64[s]")),
        "attitude": law_name or type(law).__name__,
        "a_m": el.a, "e": el.e, "i_deg": np.degrees(el.i), "raan_deg": np.degrees(el.raan),
        "argp_deg": np.degrees(el.argp), "nu_deg": np.degrees(el.nu),
        "period_s": float(period(el.a)),
        "corotating_atmosphere": int(o["corotating"]),
        "atmosphere": "explicit free stream" if env_cfg["density"] is not None else env_cfg["atmosphere"],
        "gas_surface": config["models"]["gas_surface"],
        "aero_method": config["models"]["aero_method"],
        "radiation_bounces": config["radiation"]["bounces"],
        "accommodation": env_cfg["accommodation"],
        "mass_kg": sc.mass,
        "center_of_mass_m": sc.center_of_mass,
        "inertia_kg_m2": sc.inertia.ravel(),
        "config": str(config.path or ""),
    }
    if "torque_aero" in result.standard_error:
        from .models.tpmc import kernel_name

        target = f"{tracing.molecules} molecules" if tracing.molecules else f"drag standard error {tracing.standard_error:g}"
        ds.attrs["tpmc"] = (f"kernel {kernel_name(tracing.kernel, config['models']['gas_surface'])}, seed {tracing.seed}, "
                            f"{target} per step")
    if sc.articulation:
        ds.attrs["hinges"] = "; ".join(h.describe() for h in sc.articulation.hinges)
        ds.attrs["mass_properties"] = sc.articulation.mass_note
    return ds


def _tpmc_variables(standard_error: dict, times: NDArray[np.float64], dcm: NDArray[np.float64], flow: NDArray[np.float64],
                    seed: int) -> dict:
    """The TPMC noise of each step (force, torque, molecules) and of the momentum it accumulates, as `data` entries.

    The momentum's is an upper bound (`momentum_standard_error`): steps along one body-frame flow direction draw the
    same molecules (`raytrace.direction_seed`), so their errors are added as fully correlated, and the ECI components
    bound the unknown correlation of the body ones, `sum_j |C_ji| se_j`.
    """
    keys = [tuple(direction_seed(seed, u)) for u in -unit(flow, "flow direction")]
    torque = standard_error["torque_aero"]
    inertial = np.einsum("tji,tj->ti", np.abs(dcm), torque)
    vec = ("time", "axis")
    bound = "upper bound of the standard error (TPMC noise; steps of one flow direction draw the same molecules)"
    return {
        "force_aero_se": (vec, standard_error["force_aero"], "N", "standard error of the aerodynamic force (TPMC), body frame"),
        "torque_aero_se": (vec, torque, "N m", "standard error of the aerodynamic torque about the centre of mass (TPMC), "
                                                "body frame; the total's is the same"),
        "momentum_body_aero_se": (vec, momentum_standard_error(times, torque, keys), "N m s", f"{bound} of momentum_body"),
        "momentum_inertial_aero_se": (vec, momentum_standard_error(times, inertial, keys), "N m s",
                                      f"{bound} of momentum_inertial"),
        "tpmc_molecules": ("time", standard_error["molecules"], "1", "test molecules traced per step (TPMC)"),
    }


def momentum_standard_error(times: NDArray[np.float64], se: NDArray[np.float64], keys: list) -> NDArray[np.float64]:
    """Upper bound of the standard error of the trapezoid integral `int_0^t x dt` at each of the m `times`, per
    component, from the standard errors `se` (m, k) of the m steps' x: the errors of steps of one key (`keys`, m)
    added as fully correlated (the sum of the weighted errors, the largest a correlation up to 1 gives), those of
    different keys as independent (their squares added). (m, k), zero at the first step."""
    half = np.diff(times) / 2.0
    out = np.zeros_like(se, dtype=float)
    partial: dict = {}  # per key, the sum of its steps' weighted errors so far
    total = np.zeros(se.shape[1])  # the sum over keys of their squares
    for n in range(1, len(times)):
        for i in (n - 1, n):  # the interval (t_{n-1}, t_n) weighs both its ends by half its length
            old = partial.get(keys[i], 0.0)
            new = partial[keys[i]] = old + half[n - 1] * se[i]
            total += new * new - old * old
        out[n] = np.sqrt(np.maximum(total, 0.0))
    return out


def _gas_surface_variables(config: Config, sc: Spacecraft, envs: list[Environment]) -> tuple[dict, dict]:
    """Per-step gas-surface parameters per material and mass fractions per species (they change
    along an orbit with the gas and the accommodation), as `data` entries and their coordinates."""
    reports = [gas_surface_report(config, e, sc.materials) for e in envs]
    materials = list(sc.materials)
    data = {}
    for key in gas_surface_model(config["models"]["gas_surface"]).parameters:
        values = np.array([[r["accommodation"]["by_material"][m][key] for m in materials] for r in reports])
        data[f"gas_surface_{key}"] = (("time", "material"), values, "K" if key == "wall_temperature" else "1",
                                      f"gas-surface parameter {key} used on each material ({reports[0]['accommodation']['kind']})")
    species = list(dict.fromkeys(k for r in reports for k in r["composition"]))
    fractions = np.array([[r["composition"].get(k, 0.0) for k in species] for r in reports])
    data["mass_fraction"] = (("time", "species"), fractions, "1", f"mass fraction of each gas species ({reports[0]['composition_source']})")
    return data, {"material": materials, "species": species}


def summarise(ds: xr.Dataset) -> dict:
    """Peak and RMS torque per model, momentum after one orbit, secular and cyclic parts.

    RMS is over the steps (uniform steps: the time RMS). Momentum "after one orbit" is
    interpolated at t = period, or taken at the end of a shorter run (`one_orbit_s` says
    which). Secular and cyclic parts as in the module notes.
    """
    t = ds["time"].values
    duration, p = float(t[-1]), float(ds.attrs["period_s"])
    at = min(p, duration)
    out: dict = {"duration_s": duration, "orbits": duration / p, "steps": len(t), "one_orbit_s": at, "models": {}}
    for m in ds["model"].values:
        torque = ds["torque"].sel(model=m).values
        mag = np.linalg.norm(torque, axis=1)
        entry = {"peak_torque": float(mag.max()), "rms_torque": float(np.sqrt(np.mean(mag**2)))}
        for frame in ("inertial", "body"):
            h = ds[f"momentum_{frame}"].sel(model=m).values
            mean = h[-1] / duration
            residual = h - np.outer(t, mean)
            entry[frame] = {
                "momentum_one_orbit": [float(np.interp(at, t, h[:, k])) for k in range(3)],
                "secular_torque": mean.tolist(),
                "secular_momentum_per_orbit": (mean * p).tolist(),
                "cyclic_amplitude": (0.5 * (residual.max(axis=0) - residual.min(axis=0))).tolist(),
            }
        out["models"][str(m)] = entry
    out["eclipse_fraction"] = float(np.mean(ds["sunlit_fraction"].values < 1.0))
    if "torque_aero_se" in ds:  # TPMC: the noise of the torque and of the momentum
        out["tpmc"] = {"molecules_per_step": float(ds["tpmc_molecules"].mean()),
                       "rms_torque_se": float(np.sqrt(np.mean(np.sum(ds["torque_aero_se"].values ** 2, axis=1)))),
                       **{f"momentum_{frame}_se_bound": [float(np.interp(at, t, ds[f"momentum_{frame}_aero_se"].values[:, k]))
                                                          for k in range(3)] for frame in ("inertial", "body")}}
    return out


def format_summary(summary: dict, ds: xr.Dataset) -> str:
    """The summary as a plain-text table."""
    a = ds.attrs
    vec = lambda v: "[" + ", ".join(f"{x:+.3e}" for x in v) + "]"
    lines = [
        f"orbit      a = {a['a_m'] / 1e3:.3f} km, e = {a['e']:g}, i = {a['i_deg']:g} deg, period {a['period_s']:.1f} s; "
        f"{summary['orbits']:.3g} orbits in {summary['steps']} steps; epoch {a['epoch']} UTC",
        f"attitude   {a['attitude']}; {100 * summary['eclipse_fraction']:.1f} % of the steps in shadow or penumbra",
    ]
    for name in (v for v in ds.data_vars if v.startswith("hinge_angle_")):
        angles = ds[name].values
        lines.append(f"hinge      {name[12:]}: {angles.min():.4g} to {angles.max():.4g} deg over the steps "
                     f"({a['hinges']}); centre of mass and inertia {a['mass_properties']}")
    lines.append(f"{'torque (body, about CoM)':<26}{'peak |T| N m':>14}{'RMS |T| N m':>14}")
    for m, e in summary["models"].items():
        lines.append(f"  {m:<24}{e['peak_torque']:>14.4e}{e['rms_torque']:>14.4e}")
    when = "after one orbit" if summary["orbits"] >= 1 - 1e-9 else f"at the end ({summary['duration_s']:.0f} s)"
    for frame, label in (("inertial", "inertial (ECI) H_I"), ("body", "body H_B = int T_B dt")):
        lines.append(f"momentum {label}, N m s:")
        for m, e in summary["models"].items():
            f = e[frame]
            lines.append(f"  {m:<18} {when}: {vec(f['momentum_one_orbit'])}  secular/orbit {vec(f['secular_momentum_per_orbit'])}  "
                         f"cyclic amplitude {vec(f['cyclic_amplitude'])}")
    if "tpmc" in summary:
        e = summary["tpmc"]
        lines.append(f"TPMC noise ({a['tpmc']}; {e['molecules_per_step']:,.0f} molecules a step on average): RMS torque SE "
                     f"{e['rms_torque_se']:.3e} N m; momentum SE {when} at most H_I {vec(e['momentum_inertial_se_bound'])}, "
                     f"H_B {vec(e['momentum_body_se_bound'])} N m s")
    return "\n".join(lines)


def write(ds: xr.Dataset, path: str | Path) -> list[Path]:
    """Write the dataset to CF NetCDF (.nc) or CSV (.csv, one row per step, sidecar PATH.json), atomically.

    Returns the files written. In the NetCDF file `time` is "seconds since <epoch>" (xarray
    decodes it into UTC datetimes), so the `utc` column of the CSV is left out there.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise DisturbError(f"{path}: folder {path.parent} does not exist")
    if path.suffix == ".nc":
        epoch = np.datetime_as_string(ds["utc"].values[0] - np.timedelta64(int(round(float(ds["time"][0]) * 1e9)), "ns"), unit="ms")
        cf = ds.drop_vars("utc")
        cf = cf.assign_coords(time=cf["time"].assign_attrs(units=f"seconds since {epoch.replace('T', ' ')}", calendar="standard",
                                                           standard_name="time", axis="T"))
        with atomic_path(path) as tmp:
            table_files.write_netcdf(cf, tmp)
        return [path]
    if path.suffix == ".csv":
        meta = table_files.sidecar(path)
        with atomic_path(meta) as tmp_meta, atomic_path(path) as tmp:
            table_files.write_csv(ds, tmp, ["time"], tmp_meta)
        return [path, meta]
    raise DisturbError(f"--out {path}: expected a .nc or .csv file")


def plot(ds: xr.Dataset, path: str | Path):
    """PNG of torque magnitude per model, total torque, and H_I and H_B components over time.

    Returns the matplotlib Figure (its first axes is the log panel of |T|).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise DisturbError(f"--plot {path}: expected a .png file")
    if not path.parent.is_dir():
        raise DisturbError(f"{path}: folder {path.parent} does not exist")
    minutes = ds["time"].values / 60.0
    fig = Figure(figsize=(10, 11), constrained_layout=True)
    FigureCanvasAgg(fig)
    axes = fig.subplots(4, 1, sharex=True)
    for m in ds["model"].values:
        mag = np.linalg.norm(ds["torque"].sel(model=m).values, axis=1)
        # A torque that is 0 (SRP in the Earth's shadow, albedo over the night side) is left out, not drawn
        # down to the log axis's bottom: that vertical line stood at the last sample before the shadow.
        axes[0].plot(minutes, np.where(mag > 0.0, mag, np.nan), label=str(m), lw=2.0 if m == "total" else 1.2)
    magnitudes = np.linalg.norm(ds["torque"].values, axis=-1)
    peak = float(magnitudes.max())
    if peak > 0:
        # Round-off (a gravity-gradient torque of 1e-24 N m where it vanishes by symmetry)
        # would stretch the log axis over twenty decades: clip below LOG_FLOOR of the peak. Above that, down to
        # half the smallest torque drawn: an empty band of decades under the curves squeezed them together.
        axes[0].set_yscale("log")
        axes[0].set_ylim(bottom=max(LOG_FLOOR * peak, 0.5 * float(magnitudes[magnitudes > 0].min())), top=2.0 * peak)
    axes[0].set_ylabel("|T| (N m)")
    axes[0].legend(fontsize="small", ncol=3)
    panels = (("torque", "total torque, body (N m)"), ("momentum_inertial", "H_I, ECI (N m s)"), ("momentum_body", "H_B = ∫T_B dt (N m s)"))
    for ax, (name, label) in zip(axes[1:], panels):
        values = ds[name].sel(model="total").values
        # TPMC: the aerodynamic torque's standard error, the total's only noise (the momentum's an upper bound), as a band.
        se = ds[f"{name}_aero_se"].values if f"{name}_aero_se" in ds else None
        for k, c in enumerate(AXES):
            line, = ax.plot(minutes, values[:, k], label=c)
            if se is not None:
                ax.fill_between(minutes, values[:, k] - se[:, k], values[:, k] + se[:, k], color=line.get_color(), alpha=0.25,
                                lw=0)
        ax.set_ylabel(label)
        if se is not None:
            band = "± 1 SE (TPMC)" if name == "torque" else "± SE, upper bound (TPMC)"
            ax.fill_between([], [], [], color="0.5", alpha=0.25, lw=0, label=band)  # the bands' legend entry
        ax.legend(fontsize="small", ncol=4)
    dark = ds["sunlit_fraction"].values < 1.0
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.fill_between(minutes, 0, 1, where=dark, transform=ax.get_xaxis_transform(), color="0.85", zorder=0, lw=0)
    axes[-1].set_xlabel(f"time since {ds.attrs['epoch']} UTC (min); grey: Earth shadow")
    fig.suptitle(f"{ds.attrs['attitude']}: disturbance torques and accumulated momentum")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    return fig
