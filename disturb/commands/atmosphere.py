"""`disturb atmosphere`: the atmosphere state and flow numbers at an altitude or over a range."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .. import atmosphere, attitude
from ..config import SCHEMA
from ..errors import DisturbError
from ..files import check_writable
from ..flow import flow_parameters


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


def command(args: argparse.Namespace) -> int:
    """Print the atmosphere (and flow numbers with --speed, --length) at --altitude-km, or plot its profile."""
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
        from ..plots import plot_profile  # matplotlib only when a plot is asked for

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
