"""What CONFIG names on the command line: a configuration, or a bare mesh run with defaults.

The common flags (--units, --com, --altitude-km, --material) replace defaults of a bare mesh
and override a configuration's keys; a bare mesh's defaults are printed on stderr.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict

import numpy as np

from ..analysis import enabled_models
from ..bare_mesh import common_overrides, default_config_for_mesh
from ..config import Config, load_config, material_of
from ..constants import EARTH_EQUATORIAL_RADIUS
from ..errors import DisturbError
from ..geometry import MESH_SUFFIXES
from ..materials import LIBRARY, library_material
from ..mesh_units import UnitGuess, guess_mesh_units, unit_hint
from ..orbit import circular_speed
from ..spacecraft import Spacecraft, build_spacecraft
from ..vectors import parse_vector


def load_spacecraft(args: argparse.Namespace) -> tuple[Config, Spacecraft]:
    """The configuration and spacecraft CONFIG names: a TOML file, or a bare mesh with defaults.

    The common flags (--units, --com, --altitude-km, --material) replace defaults of a bare
    mesh and override a configuration's keys; `--set` comes last. A bare mesh prints every
    default it takes on stderr, so stdout stays the command's output.
    """
    config, guess = _configure(args)
    sc = build_spacecraft(config)
    _report(args, config, sc, guess)
    return config, sc


def load_configuration(args: argparse.Namespace) -> tuple[Config, Spacecraft | None]:
    """`load_spacecraft` for commands that check more flags before they build the spacecraft
    (orbit, sweep): the configuration, and a bare mesh's spacecraft (else None).

    A bare mesh's spacecraft is built here for the centre of mass in its header; the command
    uses it rather than building it again.
    """
    config, guess = _configure(args)
    if not is_bare_mesh(args):
        return config, None
    sc = build_spacecraft(config)
    _report(args, config, sc, guess)
    return config, sc


def is_bare_mesh(args: argparse.Namespace) -> bool:
    """Whether CONFIG is a mesh file (run with defaults) rather than a configuration."""
    return args.config.suffix.lower() in MESH_SUFFIXES


def _configure(args: argparse.Namespace) -> tuple[Config, UnitGuess | None]:
    """The configuration of CONFIG with the common flags, and a bare mesh's unit guess."""
    com = parse_vector(args.com, 3, "--com").tolist() if args.com else None
    guess = None
    if is_bare_mesh(args):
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
    if is_bare_mesh(args):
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
    sheets = []
    for g, name in enumerate(sc.surface.group_names):
        backs, open_elements = sc.two_sided_elements(g)
        if backs:
            sheets.append(name if backs == open_elements else f"{name} (its single sheets: {backs:,} of {open_elements:,} open elements)")
    rows = [
        ("units", f"{units}  [--units]"),
        ("centre of mass", f"[{c[0]:.6g}, {c[1]:.6g}, {c[2]:.6g}] m, {com}  [--com X,Y,Z]"),
        ("mass", f"{sc.mass:g} kg ({sc.mass_model})"),
        ("material", f"{args.material or 'default'} on every group: {material}  [--material {'|'.join(LIBRARY)}]"),
        *([("two-sided", f"{', '.join(sheets)}: open sheets, both faces exposed  [--set groups.NAME.two_sided=true|false]")] if sheets else []),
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
