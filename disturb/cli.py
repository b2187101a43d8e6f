"""The `disturb` command: a thin layer over the Python API.

Each subcommand parses its flags, calls the API and prints; user mistakes raise
`DisturbError` (or `ValueError`) and come out as one line on stderr with exit status 2.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import sys
import threading
from dataclasses import asdict
from pathlib import Path

import numpy as np

from . import __version__, articulation, atmosphere, attitude
from .analysis import Cases, enabled_models, evaluate
from .config import (SCHEMA, Config, UnitGuess, common_overrides, default_config_for_mesh, guess_mesh_units,
                     load_config, material_of, unit_hint)
from .constants import EARTH_EQUATORIAL_RADIUS
from .environment import flow_regime, from_config, gas_surface_report
from .errors import DisturbError
from .files import check_writable
from .flow import flow_parameters
from .geometry import MESH_SUFFIXES, UNITS
from .init import write_starter_config
from .mass import principal_axes
from .materials import LIBRARY, library_material
from .models.mixture import summary as gas_summary
from .models.tpmc import kernel_name
from .orbit import circular_speed
from .raytrace import TraceSettings
from .spacecraft import Spacecraft, build_spacecraft
from .vectors import parse_direction, parse_vector

EXAMPLES = """examples:
  disturb run meshes/cubesat-3u.obj --aoa 10 --aos 0      a bare mesh: the defaults it takes go to stderr
  disturb init meshes/cubesat-3u.obj -o my-sat.toml       write them into a configuration to edit
  disturb info configs/cubesat-3u.toml
  disturb run configs/cubesat-3u.toml --aoa 10 --aos 0
  disturb run configs/box-wing.toml --quat 1,0,0,0 --sun 0,1,0 --json
  disturb run configs/cubesat-3u.toml --set environment.altitude_km=300 --set models.srp=false
  disturb orbit configs/cubesat-3u.toml --epoch 2026-06-21T00:00:00 --duration 3orbits --out budget.nc
  disturb view configs/cubesat-3u.toml --aoa 0:90:10 --aos 20    then: rerun configs/cubesat-3u.rrd
  disturb atmosphere --altitude-km 0:700:10 --speed 7700 --length 1
"""


def _load(args: argparse.Namespace) -> tuple[Config, Spacecraft]:
    """The configuration and spacecraft CONFIG names: a TOML file, or a bare mesh with defaults.

    The common flags (--units, --com, --altitude-km, --material) replace defaults of a bare
    mesh and override a configuration's keys; `--set` comes last. A bare mesh prints every
    default it takes on stderr, so stdout stays the command's output.
    """
    config, guess = _configure(args)
    sc = build_spacecraft(config)
    _report(args, config, sc, guess)
    return config, sc


def _load_config(args: argparse.Namespace) -> Config:
    """`_load` for commands that build the spacecraft later or elsewhere (orbit, sweep).

    A bare mesh's spacecraft is built here once more, for the centre of mass in its header.
    """
    config, guess = _configure(args)
    if _bare(args):
        _report(args, config, build_spacecraft(config), guess)
    return config


def _bare(args: argparse.Namespace) -> bool:
    return args.config.suffix.lower() in MESH_SUFFIXES


def _configure(args: argparse.Namespace) -> tuple[Config, UnitGuess | None]:
    """The configuration of CONFIG with the common flags, and a bare mesh's unit guess."""
    com = parse_vector(args.com, 3, "--com").tolist() if args.com else None
    guess = None
    if _bare(args):
        if args.material:
            library_material(args.material)  # an unknown name fails before the mesh is read
        guess = None if args.units else guess_mesh_units(args.config)
        units = args.units or guess.units
        config = default_config_for_mesh(args.config, units, com, args.altitude_km, args.material, args.set or [])
        if guess and config["spacecraft"]["units"] != guess.units:
            guess = None  # --set spacecraft.units said it
    else:
        if args.material:
            raise DisturbError(
                f"--material {args.material}: only for a bare mesh; a configuration gives materials with "
                f"groups.NAME.material (built-in: {', '.join(LIBRARY)}; `disturb init MESH` writes them into a starter configuration)"
            )
        config = load_config(args.config, [*common_overrides(args.units, com, args.altitude_km), *(args.set or [])])
    return config, guess


def _report(args: argparse.Namespace, config: Config, sc: Spacecraft, guess: UnitGuess | None) -> None:
    """On stderr: a bare mesh's defaults, and a hint when the units look wrong."""
    if _bare(args):
        _print_defaults(args, config, sc, guess)
    hint = None if guess else unit_hint(sc.surface.scale, config["spacecraft"]["units"])
    if hint:
        print(f"warning: {hint}", file=sys.stderr)


def _print_defaults(args: argparse.Namespace, config: Config, sc: Spacecraft, guess: UnitGuess | None) -> None:
    """The header of a bare-mesh run on stderr: every default taken, with the flag that changes it."""
    sc_cfg, env = config["spacecraft"], config["environment"]
    if guess is None:
        units = f"{sc_cfg['units']} (given)"
    else:
        units = f"{sc_cfg['units']} (ambiguous: see the warning below)" if guess.ambiguous else guess.describe()
    # Round-off of a symmetric mesh's centroid (1e-18 m) would read as a real offset.
    c = np.where(np.abs(sc.center_of_mass) < 1e-12 * sc.surface.scale, 0.0, sc.center_of_mass)
    com = "given" if sc_cfg["center_of_mass"] is not None else "from the mesh"
    material = ", ".join(f"{k} {v:g}" + (" K" if k == "wall_temperature" else "") if isinstance(v, float) else f"{k} {v}"
                         for k, v in asdict(material_of(config, "default")).items())
    speed = env["speed"] or float(circular_speed(EARTH_EQUATORIAL_RADIUS + env["altitude_km"] * 1000.0))
    speed_note = "circular orbit" if env["speed"] is None else "environment.speed"
    sun = "along the flow: +x body at aoa = aos = 0  [--sun X,Y,Z]" if env["sun"] is None else f"{env['sun']} (environment.sun)"
    sheets = [name for name, (_, back) in sc.group_material.items() if back is not None]
    rows = [
        ("units", f"{units}  [--units]"),
        ("centre of mass", f"[{c[0]:.6g}, {c[1]:.6g}, {c[2]:.6g}] m, {com}  [--com X,Y,Z]"),
        ("mass", f"{sc.mass:g} kg ({sc.mass_model})"),
        ("material", f"{args.material or 'default'} on every group: {material}  [--material {'|'.join(LIBRARY)}]"),
        *([("two-sided", f"{', '.join(sheets)}: open sheets, both faces exposed  [--set groups.NAME.two_sided=false]")] if sheets else []),
        ("environment", f"{env['altitude_km']:g} km, {env['atmosphere']} atmosphere, {speed:.6g} m/s ({speed_note})  [--altitude-km H]"),
        *([("Sun", sun)] if hasattr(args, "sun") else []),  # commands with --sun take it from the attitude
        ("models", f"{', '.join(enabled_models(config)) or 'none'} (gas-surface {config['models']['gas_surface']})"),
    ]
    print(f"{args.config}: a bare mesh, run with these defaults "
          f"(`disturb init {args.config}` writes them into a configuration to edit):", file=sys.stderr)
    for name, text in rows:
        print(f"  {name:<15} {text}", file=sys.stderr)
    if guess is not None and guess.ambiguous:
        print(f"warning: {guess.describe()}", file=sys.stderr)


def cmd_init(args: argparse.Namespace) -> int:
    com = parse_vector(args.com, 3, "--com").tolist() if args.com else None
    out = args.output or Path(args.mesh.stem + ".toml")
    guess = write_starter_config(args.mesh, out, force=args.force, units=args.units, com=com,
                                 altitude_km=args.altitude_km, material=args.material)
    if guess is not None:
        print(f"{'warning' if guess.ambiguous else 'units'}: {guess.describe()}", file=sys.stderr)
    print(f"wrote {out}: edit it, then `disturb info {out}` and `disturb run {out} --aoa 10 --aos 0`", file=sys.stderr)
    return 0


def add_common_flags(p: argparse.ArgumentParser, mesh_only: bool = False) -> None:
    """--units, --com, --altitude-km, --material: a bare mesh's defaults, a configuration's overrides."""
    title = "settings instead of the defaults" if mesh_only else \
        "common settings (for a bare mesh instead of its defaults; for a configuration, overrides)"
    group = p.add_argument_group(title)
    group.add_argument("--units", choices=tuple(UNITS), help="length unit of the mesh (default: guessed from its size)")
    group.add_argument("--com", metavar="X,Y,Z", help="centre of mass, body frame, m (default: from the mesh)")
    group.add_argument("--altitude-km", type=float, metavar="H", help="altitude, km (default 400)")
    group.add_argument("--material", metavar="NAME", help=f"built-in material of every group{'' if mesh_only else ', bare mesh only'}: "
                       f"{', '.join(LIBRARY)}")


def add_attitude_flags(p: argparse.ArgumentParser) -> None:
    group = p.add_argument_group("attitude (reference frame: +x along the velocity, +z nadir)")
    group.add_argument("--aoa", type=float, help="angle of attack, degrees (default 0)")
    group.add_argument("--aos", type=float, help="angle of sideslip, degrees (default 0)")
    group.add_argument("--quat", metavar="W,X,Y,Z", help="attitude quaternion, scalar first, reference to body")
    group.add_argument("--euler", metavar="SEQ:A,B,C", help="Euler angles in degrees, e.g. ZYX:yaw,pitch,roll")
    p.add_argument("--sun", metavar="X,Y,Z", help="direction to the Sun, body frame (default: environment.sun, else the flow direction)")


def cmd_info(args: argparse.Namespace) -> int:
    config, sc = _load(args)
    s = sc.surface
    lo, hi = s.bounds
    print(f"mesh              {config.mesh_path}")
    print(f"elements          {len(s):,} exposed ({int(sc.back.sum()):,} back faces of two-sided sheets), "
          f"{len(sc.blockers):,} in the Embree scene, {sc.samples} rays each")
    print(f"area              {s.areas[~sc.back].sum():.6g} m^2 (front faces)")
    closed = "closed" if sc.closed.all() else ("partly closed" if sc.closed.any() else "open")
    print(f"surface           {closed}")
    print(f"bounding box      [{lo[0]:.4g}, {lo[1]:.4g}, {lo[2]:.4g}] .. [{hi[0]:.4g}, {hi[1]:.4g}, {hi[2]:.4g}] m")
    c = sc.center_of_mass
    # Rounding leaves 1e-20 products of inertia on symmetric meshes: print them as 0.
    row = lambda v: "[" + ", ".join(f"{x:.6g}" for x in np.where(np.abs(v) < 1e-12 * np.abs(v).max(), 0.0, v) + 0.0) + "]"
    source = lambda key: "configuration" if config["spacecraft"][key] is not None else "mass properties of the mesh"
    print(f"mass              {sc.mass:g} kg ({sc.mass_model})")
    print(f"centre of mass    {row(c)} m ({source('center_of_mass')})")
    print(f"inertia           {', '.join(row(r) for r in sc.inertia)} kg m^2, about the centre of mass, body axes "
          f"({source('inertia')})")
    moments, axes = principal_axes(sc.inertia)
    print(f"principal moments {row(moments)} kg m^2")
    print(f"principal axes    {', '.join(row(a) for a in axes.T)} (body frame, in the order of the moments)")
    print("groups:")
    for g, name in enumerate(s.group_names):
        members = (s.group == g) & ~sc.back
        if not members.any():
            continue
        front, back = sc.group_material.get(name, ("default", None))
        faces = f"front {front}, back {back}" if back else front
        print(f"  {name:<20} {int(members.sum()):>8,} elements {s.areas[members].sum():>10.4g} m^2   {faces}")
    if sc.articulation:
        print("hinges:")
        for h in sc.articulation.hinges:
            print(f"  {h.describe()}")
        print(f"  centre of mass and inertia {sc.articulation.mass_note}")
    for w in sc.warnings:
        print(f"warning: {w}", file=sys.stderr)
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    dcm = attitude.one_attitude(args.aoa, args.aos, args.quat, args.euler)  # flags are checked before the mesh is read
    if args.sun:
        parse_direction(args.sun, "--sun")
    config, sc = _load(args)
    env = from_config(config)
    cases = Cases(*(d[None] for d in attitude.case_directions(dcm, args.sun, config["environment"]["sun"])))
    models = enabled_models(config)
    result = evaluate(sc, env, cases, models, config["models"]["gas_surface"],
                      tracing=TraceSettings.from_config(config, progress=sys.stderr.isatty()))
    out = result.to_dict(0)
    if "molecules" in out:  # TPMC: the scattering kernel the molecules used
        out["tpmc_kernel"] = kernel_name(config["tpmc"]["kernel"], config["models"]["gas_surface"])
    regime = flow_regime(env, sc.length)
    out["flow"] = regime.to_dict()
    out["environment"] = {
        "altitude_km": env.altitude / 1000.0,
        "density": env.stream.density,
        "temperature": env.stream.temperature,
        "molar_mass": env.stream.molar_mass,
        "speed": env.stream.speed,
        "speed_ratio": env.stream.speed_ratio,
        "dynamic_pressure": env.stream.dynamic_pressure,
        "solar_pressure": env.eclipsed_solar_pressure,
    }
    if "aero" in models:
        out["gas_surface"] = gas_surface_report(config, env, sc.materials)
    if sc.articulation:
        out["hinges"] = articulation.report(sc, result.hinge_angles)
    out["units"] = RUN_UNITS
    if "standard_error" in out:  # TPMC
        out["units"] = {**RUN_UNITS, "standard_error": "force_aero, drag_aero, lift_aero N; torque_aero N m; coefficients 1"}
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if "aero" in models and not regime.free_molecular:
        print(f"warning: Kn = {regime.knudsen:.3g} < 10 ({regime.regime} flow, length {regime.length:.3g} m): "
              "the free-molecular aerodynamics is outside its validity", file=sys.stderr)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(_table(out))
    return 0


# Units of `disturb run --json`, by key (nested keys joined by "."; by_model and by_panel
# entries have the units of "force" and "torque").
RUN_UNITS = {
    "force": "N", "torque": "N m", "by_model": "force N, torque N m", "by_panel": "force N, torque N m",
    "coefficients": "1", "reference_area": "m2", "reference_length": "m", "projected_area": "m2", "directions": "1 (unit vectors, body frame)",
    "flow.length": "m", "flow.mean_free_path": "m", "flow.knudsen": "1", "flow.mach": "1", "flow.speed_ratio": "1",
    "environment.altitude_km": "km", "environment.density": "kg m-3", "environment.temperature": "K",
    "environment.molar_mass": "g mol-1", "environment.speed": "m s-1", "environment.speed_ratio": "1",
    "environment.dynamic_pressure": "Pa", "environment.solar_pressure": "Pa",
}
# Components below this fraction of the largest force (torque) component print as 0: round-off.
ROUND_OFF = 1e-12


def _table(out: dict) -> str:
    panels = out["by_panel"].values()
    scale = {kind: max([np.abs(v[kind]).max(initial=0.0) for v in [out, *out["by_model"].values(), *panels] if kind in v])
             for kind in ("force", "torque")}
    fmt = lambda v, kind: "  ".join(f"{x:+.4e}" for x in np.where(np.abs(v) < ROUND_OFF * scale[kind], 0.0, v) + 0.0)
    rows = []
    for name, loads in out["by_model"].items():
        if name != "gravity_gradient":  # a body torque: no force
            rows.append((f"{name} force", loads["force"], "force"))
        rows.append((f"{name} torque", loads["torque"], "torque"))
    rows += [("total force", out["force"], "force"), ("total torque", out["torque"], "torque")]
    unit = {"force": "N", "torque": "N m"}
    w = max(len("coefficients"), *(len(label) for label, _, _ in rows)) + 2
    lines = [f"{'':{w}}{'x':>11}  {'y':>11}  {'z':>11}"]
    lines += [f"{label:<{w}}{fmt(v, kind)}  {unit[kind]}" for label, v, kind in rows]
    number = lambda v, spec: "-" if v is None else f"{v:{spec}}"  # None: undefined (no gas: q = 0, Kn infinite)
    if out["coefficients"]:
        coeffs = "  ".join(f"{k} {number(v, '.5g')}" for k, v in out["coefficients"].items())
        area = "undefined: edge-on, set spacecraft.reference_area" if out["reference_area"] is None else \
            f"{out['reference_area']:.5g} m^2, {out['reference_area_source']}"
        lines.append(f"{'coefficients':<{w}}{coeffs}  (reference area {area})")
    if "standard_error" in out:  # TPMC aerodynamics
        se = out["standard_error"]
        lines.append(f"{'aero SE':<{w}}{fmt(se['force_aero'], 'force')}  N  (TPMC, {out['molecules']:,} test molecules, "
                     f"kernel {out['tpmc_kernel']}; "
                     + "  ".join(f"{k} {number(se[k], '.2g')}" for k in ("CD", "CL", "Cmx", "Cmy", "Cmz")) + ")")
    f = out["flow"]
    gas = "" if f["regime"] == "vacuum" else f"  Mach {f['mach']:.4g}  s {f['speed_ratio']:.4g}"  # no gas: no Mach number
    lines.append(f"{'flow':<{w}}{f['regime']}  Kn {number(f['knudsen'], '.4g')}{gas}  (length {f['length']:.4g} m)")
    if "gas_surface" in out:
        lines.append(f"{'gas-surface':<{w}}{gas_summary(out['gas_surface'])}")
    if "hinges" in out:
        h = out["hinges"]
        lines.append("hinges:  " + "  ".join(f"{k} {v:.6g} deg" for k, v in h["angles_deg"].items()) + f"  (mass properties {h['mass_properties']})")
    lines.append("by panel (torque about the centre of mass):")
    p = max((len(name) for name in out["by_panel"]), default=0) + 2
    for name, loads in out["by_panel"].items():
        lines.append(f"  {name:<{p}}F {fmt(loads['force'], 'force')} N  T {fmt(loads['torque'], 'torque')} N m")
    return "\n".join(lines)


# (JSON key, table heading, unit) of the atmosphere command's columns, in the API's names.
ATMOSPHERE_COLUMNS = [
    ("pressure", "p", "Pa"), ("density", "rho", "kg/m^3"), ("temperature", "T", "K"),
    ("molecular_temperature", "T_M", "K"), ("molar_mass", "M", "g/mol"), ("speed_of_sound", "a", "m/s"),
    ("viscosity", "mu", "Pa s"), ("prandtl", "Pr", ""), ("mean_free_path", "lambda", "m"),
]
FLOW_COLUMNS = [("mach", "Mach", ""), ("knudsen", "Kn", ""), ("reynolds", "Re", ""), ("speed_ratio", "s", ""),
                ("dynamic_pressure", "q", "Pa")]
NRLMSIS_FLAGS = ("f107", "f107a", "ap", "date", "lat", "lon")


def altitudes_km(text: str) -> np.ndarray:
    """Altitudes (km) from `H` or `START:STOP:STEP` (STOP included when the steps land on it)."""
    h = attitude.parse_range(text, "--altitude-km", unit="km", example="0:700:10")
    top = atmosphere.MAX_ALTITUDE_M / 1000.0
    if np.any((h < 0) | (h > top)):
        raise DisturbError(f"--altitude-km {text!r}: altitudes must be within [0, {top:g}] km")
    return h


def cmd_atmosphere(args: argparse.Namespace) -> int:
    given = [f for f in NRLMSIS_FLAGS if getattr(args, f) is not None]
    kwargs = {}
    if args.model == "nrlmsis":
        atmosphere.check_space_weather(vars(args), "--model nrlmsis", prefix="--")
        env = SCHEMA["environment"]
        kwargs = {"f107": args.f107, "f107a": args.f107a, "ap": args.ap,
                  "date": args.date or env["date"].default,
                  "latitude_deg": env["latitude_deg"].default if args.lat is None else args.lat,
                  "longitude_deg": env["longitude_deg"].default if args.lon is None else args.lon}
    elif given:
        raise DisturbError(f"{', '.join('--' + f for f in given)}: only for --model nrlmsis")
    if (args.speed is None) != (args.length is None):
        raise DisturbError("--speed and --length go together (Mach, Knudsen and Reynolds numbers need both)")
    if args.altitude_km is None and args.plot is None:
        raise DisturbError("give --altitude-km H (or START:STOP:STEP), or --plot FILE.png")
    if args.plot is not None and args.plot.suffix.lower() != ".png":
        raise DisturbError(f"--plot {args.plot}: expected a .png file name")
    if args.plot is not None:
        check_writable(args.plot, "--plot")

    h = altitudes_km(args.altitude_km) if args.altitude_km is not None else None
    if args.plot is not None:
        lo, hi = (h[0], h[-1]) if h is not None and len(h) > 1 else (0.0, 200.0)  # Example 9.1: 0-200 km
        from .plots import plot_profile  # matplotlib only when a plot is asked for

        plot_profile(lo * 1000.0, hi * 1000.0, args.plot, model=args.model, **kwargs)
        print(f"wrote {args.plot}", file=sys.stderr)
    if h is None or (args.plot is not None and not (args.table or args.json)):  # the plot was asked for, not the rows
        return 0
    single = args.altitude_km.count(":") == 0
    state = atmosphere.atmosphere(h[0] * 1000.0 if single else h * 1000.0, model=args.model, **kwargs)
    columns = {key: getattr(state, key) for key, _, _ in ATMOSPHERE_COLUMNS}
    if args.speed is not None:
        numbers = flow_parameters(state, args.speed, args.length)
        columns |= {key: getattr(numbers, key) for key, _, _ in FLOW_COLUMNS} | {"regime": numbers.regime}
    out = {"model": args.model, "altitude_km": h[0] if single else h} | columns
    if args.speed is not None:
        out |= {"speed": args.speed, "length": args.length}
    out = {k: (np.asarray(v).tolist() if not isinstance(v, str) else v) for k, v in out.items()}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(_atmosphere_table(out, single))
    return 0


def _atmosphere_table(out: dict, single: bool) -> str:
    columns = ATMOSPHERE_COLUMNS + (FLOW_COLUMNS + [("regime", "regime", "")] if "regime" in out else [])
    if single:
        lines = [f"{'altitude':<10}{out['altitude_km']:.6g} km  ({out['model']} model)"]
        for key, head, symbol in columns:
            v = out[key]
            lines.append(f"{head:<10}{v if isinstance(v, str) else format(v, '.6g')} {symbol}".rstrip())
        return "\n".join(lines)
    heads = ["h km"] + [f"{head} {symbol}".strip() for _, head, symbol in columns]
    regime = int("regime" in out)
    widths = [11] * (len(heads) - regime) + [14] * regime  # "free-molecular" is 14 wide
    row = lambda cells: "  ".join(f"{x:>{w}}" for x, w in zip(cells, widths))
    lines = [row(heads)]
    for i, km in enumerate(out["altitude_km"]):
        lines.append(row([f"{km:.6g}"] + [out[key][i] if key == "regime" else f"{out[key][i]:.4e}" for key, _, _ in columns]))
    return "\n".join(lines)


def cmd_orbit(args: argparse.Namespace) -> int:
    from . import attitude_laws, orbit_budget, progress
    from .orbit import period

    for path in args.out or []:
        if path.suffix not in (".nc", ".csv"):
            raise DisturbError(f"--out {path}: expected a .nc or .csv file")
        check_writable(path, "--out")
    for flag, path, suffix in (("--plot", args.plot, ".png"), ("--rrd", args.rrd, ".rrd")):
        if path is not None:
            if path.suffix.lower() != suffix:
                raise DisturbError(f"{flag} {path}: expected a {suffix} file name")
            check_writable(path, flag)
    config = _load_config(args)
    epoch = orbit_budget.parse_epoch(args.epoch) if args.epoch else orbit_budget.parse_epoch(config["orbit"]["epoch"], config.where("orbit.epoch"))
    elements = orbit_budget.orbit_elements(config)
    times = orbit_budget.time_grid(orbit_budget.parse_duration(args.duration, float(period(elements.a))), args.step)
    if args.offset_euler and args.quat:
        raise DisturbError("give one rotation: --offset-euler or --quat")
    rotation = None
    if args.quat:
        rotation = attitude.parse_quaternion(args.quat)
    elif args.offset_euler:
        rotation = attitude.parse_euler(args.offset_euler, "--offset-euler")
    sun_pointing = {}
    for flag, key in (("sun_axis", "axis"), ("align_axis", "align_axis")):
        if getattr(args, flag):
            sun_pointing[key] = parse_direction(getattr(args, flag), "--" + flag.replace("_", "-"))
    if args.align_to:
        sun_pointing["align_to"] = args.align_to if args.align_to in attitude_laws.REFERENCES else parse_vector(args.align_to, 3, "--align-to")
    law = attitude_laws.law(args.attitude, rotation, **sun_pointing)
    sc = build_spacecraft(config)
    for w in sc.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if args.rrd and len(times) * len(sc) > MAX_VIEW_VALUES:
        raise DisturbError(f"--rrd: {len(times):,} steps x {len(sc):,} elements is too much to record "
                           f"(limit {MAX_VIEW_VALUES:,}); use a longer --step or a shorter --duration")

    with progress.bar("orbit loads", len(times), quiet=args.quiet) as advance:
        ds = orbit_budget.simulate(config, sc, law, epoch, times, advance, law_name=args.attitude,
                             recording=args.rrd, color=args.color)
    summary = orbit_budget.summarise(ds)
    written = [f for path in args.out or [] for f in orbit_budget.write(ds, path)]
    if args.plot:
        orbit_budget.plot(ds, args.plot)
        written.append(args.plot)
    print(json.dumps(summary, indent=2) if args.json else orbit_budget.format_summary(summary, ds))
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
    if args.rrd:
        print(f"wrote {args.rrd}: open it with `rerun {args.rrd}`", file=sys.stderr)
    return 0


# Steps x elements `disturb view` keeps: every step's per-element loads stay in memory (~1 GB).
MAX_VIEW_VALUES = 4_000_000


def cmd_view(args: argparse.Namespace) -> int:
    from . import plots, progress, viz

    sweep = attitude.view_grid(args.aoa, args.aos, args.quat, args.euler)  # flags and outputs are checked before the mesh is read
    if args.sun:
        parse_direction(args.sun, "--sun")
    path = None if args.spawn else (args.rrd or args.config.with_suffix(".rrd"))
    if path is not None and path.suffix != ".rrd":
        raise DisturbError(f"--rrd {path}: expected a .rrd file name")
    if args.rrd is None and path is not None and path.exists() and not args.force:
        raise DisturbError(f"{path} exists (the default recording beside the configuration): give --force to overwrite it, "
                           "or --rrd FILE.rrd")
    if path is not None:
        check_writable(path, "--rrd")
    if args.plot:
        check_writable(args.plot, "--plot")
    if args.spawn:
        viz.check_viewer()
    config, sc = _load(args)
    if len(sweep) * len(sc) > MAX_VIEW_VALUES:
        raise DisturbError(f"{len(sweep):,} attitudes x {len(sc):,} elements is too much to view (limit {MAX_VIEW_VALUES:,} "
                           "element-steps); use a larger step, or `disturb sweep` for tables")
    dcm = sweep.flat_dcm
    cases = Cases(*attitude.case_directions(dcm, args.sun, config["environment"]["sun"]))
    with progress.bar("loads", len(cases), quiet=args.quiet) as advance:
        result = evaluate(sc, from_config(config), cases, enabled_models(config), config["models"]["gas_surface"],
                          keep_elements=True, progress=advance, tracing=TraceSettings.from_config(config))
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    # The colouring is checked before anything is written or spawned.
    scale = viz.coloring(sc, result, args.color)
    if args.plot:
        plots.plot_sweep(result, sweep, args.plot)
        print(f"wrote {args.plot}")
    with progress.bar("recording", len(cases), quiet=args.quiet) as advance:
        viz.record(sc, result, path, spawn=args.spawn, color=args.color, steps=viz.sweep_labels(sweep), attitudes=dcm,
                   progress=advance)
    where = "the viewer" if args.spawn else path
    print(f"{'sent to' if args.spawn else 'wrote'} {where}: {len(cases)} steps x {len(sc):,} elements, "
          f"coloured by {scale.label}" + ("" if scale.categories else f" from {scale.vmin:.4g} to {scale.vmax:.4g}"))
    if not args.spawn:
        print(f"open it with: rerun {path}")
    return 0


def _axis(text: str) -> tuple[str, list[float]]:
    key, sep, values = text.partition("=")
    if sep and key.strip() and ":" in values:
        return key.strip(), attitude.parse_range(values, f"--axis {key.strip()}=", unit="the key's unit", example="0:90:15").tolist()
    try:
        numbers = [float(v) for v in values.split(",")] if sep and key.strip() else []
    except ValueError:
        numbers = []
    if not numbers:
        raise DisturbError(f"--axis {text!r}: expected dotted.key=V1,V2,... or START:STOP:STEP with numbers, "
                           "e.g. environment.altitude_km=300,400,500 or groups.array.hinge.angle=0:90:15")
    return key.strip(), numbers


def cmd_sweep(args: argparse.Namespace) -> int:
    import time

    from . import sweep as sweeps, table_files, tables

    config = _load_config(args)
    sweep, shown = attitude.sweep_from_flags(**{f: getattr(args, f) for f in attitude.SWEEP_FLAGS})
    sun = parse_direction(args.sun, "--sun") if args.sun else None
    axes = dict(_axis(a) for a in args.axis or [])
    fixed_sun = sun is not None or config["environment"]["sun"] is not None
    tables.check_output(args.out, enabled_models(config), fixed_sun, axes)
    if args.chunk is not None and args.chunk < 1:
        raise DisturbError(f"--chunk {args.chunk}: expected a positive number of attitudes")
    start = time.perf_counter()
    with sweeps.dask_client(args.dask) as client:
        table = sweeps.sweep_to_file(config, sweep, args.out, resume=not args.no_resume, sun=sun, axes=axes,
                                     chunk=args.chunk, client=client, progress=not args.quiet, description=shown)
    elapsed = time.perf_counter() - start
    for w in filter(None, table.attrs["warnings"].split("\n")):
        print(f"warning: {w}", file=sys.stderr)
    count = len(sweep) * int(np.prod([len(v) for v in axes.values()]))
    print(f"wrote {args.out}: {count:,} attitudes in {elapsed:.1f} s ({count / elapsed:,.1f} attitudes/s)")
    if args.out.suffix.lower() == ".csv":
        print(f"wrote {table_files.sidecar(args.out)}: the CSV's metadata (units, attributes, axes)")
    return 0


def cmd_lookup(args: argparse.Namespace) -> int:
    from . import interpolation, tables

    table = tables.open_table(args.table)
    at = {k: getattr(args, k) for k in ("aoa", "aos") if getattr(args, k) is not None}
    for item in args.at or []:
        key, values = _axis(item)
        if len(values) != 1:
            raise DisturbError(f"--at {item!r}: expected one value")
        at[key] = values[0]
    # An axis with one value (--euler ZYX:0:90:10,0,0 gives one euler2 and euler3) is taken as given.
    at |= {d: float(table[d].values[0]) for d in table.dims if d not in at and d in table.coords and table.sizes[d] == 1
           and table[d].dtype.kind == "f"}
    out = interpolation.lookup(table, method=args.method, **at)
    models = [m for m in out["by_model"].values() if None not in m["force"] + m["torque"]]
    out["total"] = {k: np.sum([m[k] for m in models], axis=0).tolist() for k in ("force", "torque")} if models else {}
    out["units"] |= {"total force": "N", "total torque": "N m"}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    number = lambda x, spec: f"{'-':>13}" if x is None else f"{x:{spec}}"  # None: undefined (aero normalised in a vacuum)
    fmt = lambda v: "  ".join(number(x, "+.6e") for x in v)
    print("at  " + "  ".join(f"{k} {v:g}" for k, v in out["at"].items()) + f"  ({args.method})")
    for model, loads in out["by_model"].items():
        for key, value in loads.items():
            print(f"{model + ' ' + key:<22}{fmt(value)}  {out['units'][model + ' ' + key]}")
    for key, value in out["total"].items():
        print(f"{'total ' + key:<22}{fmt(value)}  {out['units']['total ' + key]}")
    if out["coefficients"]:
        print("coefficients          " + "  ".join(f"{k} {'-' if v is None else f'{v:.6g}'}" for k, v in out["coefficients"].items()))
    for key, value in out["projected_area"].items():
        print(f"{'projected area ' + key:<22}{value:.6g} m^2")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="disturb",
        description="Environmental disturbance forces and torques on a spacecraft from its surface mesh.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"disturb {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, func, help: str, example: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help, description=help, epilog=f"example:\n  {example}",
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(func=func)
        return p

    def config_flags(p: argparse.ArgumentParser) -> None:
        p.add_argument("config", type=Path, metavar="CONFIG",
                       help=f"configuration file (TOML), or a bare mesh ({' '.join(MESH_SUFFIXES)}) run with defaults printed on stderr")
        p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a configuration key, e.g. environment.altitude_km=300")
        add_common_flags(p)

    p = command("info", cmd_info, "describe the spacecraft model: elements, groups, materials, mass",
                "disturb info configs/cubesat-3u.toml\n  disturb info meshes/cubesat-3u-mm.stl      (a bare mesh: units guessed, mm here)")
    config_flags(p)

    p = command("init", cmd_init, "write a commented starter configuration for a mesh, to edit",
                "disturb init meshes/cubesat-3u.obj -o my-sat.toml --material aluminium")
    p.add_argument("mesh", type=Path, metavar="MESH", help=f"the mesh ({' '.join(MESH_SUFFIXES)})")
    p.add_argument("-o", "--output", type=Path, metavar="CONFIG", help="configuration to write (default: MESH's name with .toml, here)")
    p.add_argument("--force", action="store_true", help="overwrite CONFIG if it exists")
    add_common_flags(p, mesh_only=True)

    p = command("run", cmd_run, "forces and torques at one attitude",
                "disturb run configs/cubesat-3u.toml --aoa 10 --aos 0 --json\n"
                "  disturb run meshes/cubesat-3u.obj --aoa 10 --material aluminium   (a bare mesh with defaults)")
    config_flags(p)
    add_attitude_flags(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")

    p = command("orbit", cmd_orbit, "disturbance torques and accumulated angular momentum over an orbit",
                "disturb orbit configs/cubesat-3u.toml --epoch 2026-06-21T00:00:00 --duration 1orbit --step 10 "
                "--attitude lvlh --out budget.nc --plot budget.png")
    config_flags(p)
    p.add_argument("--epoch", metavar="ISO", help="UTC epoch of the orbit elements, e.g. 2026-06-21T00:00:00 (default orbit.epoch)")
    p.add_argument("--duration", default="1orbit", metavar="SECONDS|Norbits", help="how long, s or orbits, e.g. 3orbits (default 1orbit)")
    p.add_argument("--step", type=float, default=10.0, metavar="SECONDS", help="time step, s (default 10)")
    p.add_argument("--attitude", default="lvlh", metavar="LAW",
                   help="lvlh, inertial, sun-pointing or FILE.csv of t,qw,qx,qy,qz (s since the epoch; ECI to body) (default lvlh)")
    p.add_argument("--offset-euler", metavar="SEQ:A,B,C", help="lvlh: offset rotation LVLH to body; inertial: the attitude (degrees)")
    p.add_argument("--quat", metavar="W,X,Y,Z", help="lvlh: offset quaternion LVLH to body; inertial: ECI to body (scalar first)")
    p.add_argument("--sun-axis", metavar="X,Y,Z", help="sun-pointing: body axis on the Sun (default 0,0,1)")
    p.add_argument("--align-axis", metavar="X,Y,Z", help="sun-pointing: body axis kept closest to --align-to (default 1,0,0)")
    p.add_argument("--align-to", metavar="REF", help="sun-pointing: north, nadir, zenith, velocity, orbit-normal or X,Y,Z in ECI (default north)")
    p.add_argument("--out", type=Path, action="append", metavar="FILE.nc|FILE.csv", help="write every step (repeatable)")
    p.add_argument("--plot", type=Path, metavar="FILE.png", help="plot torques and momentum")
    p.add_argument("--rrd", type=Path, metavar="FILE.rrd", help="also write a Rerun recording: elements coloured by load over the orbit")
    p.add_argument("--color", default="pressure", metavar="QUANTITY", help="what colours the elements in --rrd (as for disturb view)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = command("view", cmd_view, "a Rerun recording of the loads over a sweep: elements coloured by load, arrows, series",
                "disturb view configs/cubesat-3u.toml --aoa 0:90:5 --aos 20 --color pressure")
    config_flags(p)
    group = p.add_argument_group("attitudes (reference frame: +x along the velocity, +z nadir)")
    group.add_argument("--aoa", metavar="DEG|START:STOP:STEP", help="angle(s) of attack, degrees (default 0)")
    group.add_argument("--aos", metavar="DEG|START:STOP:STEP", help="angle(s) of sideslip, degrees (default 0)")
    group.add_argument("--quat", metavar="W,X,Y,Z", help="one attitude quaternion, scalar first, reference to body")
    group.add_argument("--euler", metavar="SEQ:R1,R2,R3", help="Euler angles or START:STOP:STEP ranges, degrees, e.g. ZYX:0:90:10,0,0")
    p.add_argument("--sun", metavar="X,Y,Z", help="direction to the Sun, body frame (default: environment.sun, else the flow direction)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--rrd", type=Path, metavar="FILE.rrd", help="recording to write (default: the config's name with .rrd, beside it)")
    out.add_argument("--spawn", action="store_true", help="start the Rerun viewer and stream to it instead of writing a file")
    p.add_argument("--color", default="pressure", metavar="QUANTITY",
                   help="element colours: pressure (default), force, torque, lit, lit:sun, material or model:NAME (e.g. model:srp)")
    p.add_argument("--plot", type=Path, metavar="FILE.png",
                   help="also plot the coefficients against the angle (one varying axis) or heat maps (two)")
    p.add_argument("--force", action="store_true", help="overwrite the default recording CONFIG.rrd if it exists")
    p.add_argument("--quiet", action="store_true", help="no progress bars")

    p = command("atmosphere", cmd_atmosphere, "atmosphere state and flow numbers at an altitude or over a range",
                "disturb atmosphere --altitude-km 0:700:10 --model seed")
    p.add_argument("--altitude-km", metavar="H|START:STOP:STEP", help="geometric altitude, km, or a range (a table)")
    p.add_argument("--model", choices=tuple(atmosphere.MODELS), default="seed", help="atmosphere model (default seed)")
    p.add_argument("--json", action="store_true", help="print one JSON object (lists for a range)")
    p.add_argument("--plot", type=Path, metavar="FILE.png",
                   help="plot density, pressure and temperature over the range (default 0-200 km, the seed's Example 9.1)")
    p.add_argument("--table", action="store_true", help="with --plot: print the rows too")
    p.add_argument("--speed", type=float, metavar="M/S", help="vehicle speed: adds Mach, Knudsen, Reynolds, s, regime")
    p.add_argument("--length", type=float, metavar="M", help="characteristic length l_c for Knudsen and Reynolds, m")
    msis = p.add_argument_group("NRLMSIS (--model nrlmsis; F10.7, F10.7a and Ap are required, nothing is downloaded)")
    msis.add_argument("--f107", type=float, help="daily F10.7 of the previous day, sfu")
    msis.add_argument("--f107a", type=float, help="81-day mean F10.7, sfu")
    msis.add_argument("--ap", type=float, help="daily Ap index")
    msis.add_argument("--date", help=f"UTC date, ISO 8601 (default {SCHEMA['environment']['date'].default})")
    msis.add_argument("--lat", type=float, help="geodetic latitude, degrees (default 0)")
    msis.add_argument("--lon", type=float, help="longitude, degrees (default 0)")

    p = command("sweep", cmd_sweep, "a lookup table over an attitude sweep (NetCDF, CSV or Basilisk SRP XML)",
                "disturb sweep configs/cubesat-3u.toml --aoa -180:180:5 --aos -90:90:5 --out table.nc")
    config_flags(p)
    group = p.add_argument_group("sweep (one of; angles in degrees; the Sun follows the source direction unless --sun)")
    group.add_argument("--aoa", metavar="START:STOP:STEP", help="angles of attack (STOP included when on the grid)")
    group.add_argument("--aos", metavar="START:STOP:STEP", help="angles of sideslip")
    group.add_argument("--sphere", type=float, metavar="STEP", help="every direction: aoa -180..180-STEP x aos -90..90")
    group.add_argument("--fibonacci", type=int, metavar="N", help="N near-uniform directions")
    group.add_argument("--euler", metavar="SEQ:R1,R2,R3", help="Euler-angle grid, e.g. ZYX:-180:180:30,0,-90:90:30")
    group.add_argument("--quat-csv", type=Path, metavar="FILE", help="CSV of unit quaternions w,x,y,z (reference to body)")
    p.add_argument("--sun", metavar="X,Y,Z", help="fix the Sun direction, body frame")
    p.add_argument("--axis", action="append", metavar="KEY=V1,V2,...", help="a configuration axis, e.g. environment.altitude_km=300,400,500 "
                   "or groups.array.hinge.angle=0:90:15")
    p.add_argument("--out", required=True, type=Path, metavar="FILE", help="output: .nc (CF NetCDF), .csv (one row per attitude, metadata in FILE.csv.json) or .xml (Basilisk SRP lookup)")
    p.add_argument("--dask", metavar="ADDRESS|local", help="run on a Dask scheduler at ADDRESS, or on a new local cluster")
    p.add_argument("--chunk", type=int, metavar="N", help="attitudes per task (default: by mesh size)")
    p.add_argument("--no-resume", action="store_true", help="do not keep or reuse finished chunks in FILE.partial/")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = command("lookup", cmd_lookup, "interpolate a lookup table at an attitude",
                "disturb lookup table.nc --aoa 12.5 --aos 3 --json")
    p.add_argument("table", type=Path, help="table written by disturb sweep (.nc or .csv)")
    p.add_argument("--aoa", type=float, help="angle of attack, degrees")
    p.add_argument("--aos", type=float, help="angle of sideslip, degrees")
    p.add_argument("--at", action="append", metavar="NAME=VALUE", help="another axis of the table, e.g. euler1=30")
    p.add_argument("--method", choices=("linear", "cubic"), default="linear", help="interpolation (default linear)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return parser


def attach_negative_values(argv: list[str]) -> list[str]:
    """`--aoa -180:180:5` -> `--aoa=-180:180:5`: argparse takes such values for flags."""
    out: list[str] = []
    for token in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and re.match(r"-\.?\d", token):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line naming the command, like every other user mistake."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def _interrupt(signum, frame) -> None:
    """The first Ctrl-C stops the command; the rest are ignored while it unwinds."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(attach_negative_values(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:  # --help, --version and argparse's errors
        return int(exc.code or 0)
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGINT, _interrupt)
    try:
        return args.func(args)
    except DisturbError as exc:
        print(f"disturb: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):  # output piped into `head`: not an error of ours
            sys.stderr.close()
            return 0
        if exc.filename is None:
            raise
        print(f"disturb: error: {exc.filename}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("disturb: interrupted", file=sys.stderr)
        sys.stderr.flush()
        if argv is None:
            # A command-line run ends here: worker threads and Dask processes would print
            # their own shutdown tracebacks while the interpreter waits for them.
            _end_children()
            os._exit(130)
        return 130
    finally:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, previous)


def _end_children() -> None:
    try:
        import psutil
    except ImportError:
        return
    for child in psutil.Process().children(recursive=True):
        try:
            child.kill()
        except psutil.Error:
            pass


if __name__ == "__main__":
    sys.exit(main())
