"""`disturb orbit CONFIG`: disturbance torques and accumulated angular momentum over an orbit."""

from __future__ import annotations

import argparse
import json
import sys

from .. import attitude, attitude_laws, orbit_budget, progress
from ..errors import DisturbError
from ..files import check_writable
from ..orbit import period
from ..spacecraft import build_spacecraft
from ..vectors import parse_direction, parse_vector
from .loading import load_configuration
from .view import MAX_VIEW_VALUES


def command(args: argparse.Namespace) -> int:
    """Print the orbit's torque and momentum summary; write its steps, plot and recording if asked."""
    for path in args.out or []:
        if path.suffix not in (".nc", ".csv"):
            raise DisturbError(f"--out {path}: expected a .nc or .csv file")
        check_writable(path, "--out")
    for flag, path, suffix in (("--plot", args.plot, ".png"), ("--rrd", args.rrd, ".rrd")):
        if path is not None:
            if path.suffix.lower() != suffix:
                raise DisturbError(f"{flag} {path}: expected a {suffix} file name")
            check_writable(path, flag)
    config, sc = load_configuration(args)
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
    sc = sc or build_spacecraft(config)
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
