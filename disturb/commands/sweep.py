"""`disturb sweep CONFIG`: a lookup table over an attitude sweep (NetCDF, CSV or Basilisk XML)."""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from .. import attitude, sweep as sweeps, table_files, tables
from ..analysis import enabled_models
from ..errors import DisturbError
from ..vectors import parse_direction
from .loading import load_configuration


def axis_values(text: str, flag: str = "--axis") -> tuple[str, list[float]]:
    """The key and the values of `flag`'s "dotted.key=V1,V2,..." or "dotted.key=START:STOP:STEP"."""
    key, sep, values = text.partition("=")
    if sep and key.strip() and ":" in values:
        return key.strip(), attitude.parse_range(values, f"{flag} {key.strip()}=", unit="the key's unit", example="0:90:15").tolist()
    try:
        numbers = [float(v) for v in values.split(",")] if sep and key.strip() else []
    except ValueError:
        numbers = []
    if not numbers:
        raise DisturbError(f"{flag} {text!r}: expected dotted.key=V1,V2,... or START:STOP:STEP with numbers, "
                           "e.g. environment.altitude_km=300,400,500 or groups.array.hinge.angle=0:90:15")
    return key.strip(), numbers


def command(args: argparse.Namespace) -> int:
    """Write the lookup table of an attitude sweep (and configuration axes) to --out."""
    axes = {}
    for key, values in (axis_values(a) for a in args.axis or []):
        if key in axes:  # a dict keeps the last
            raise DisturbError(f"--axis {key}: given twice; give all its values in one --axis")
        axes[key] = values
    sweep, shown = attitude.sweep_from_flags(**{f: getattr(args, f) for f in attitude.SWEEP_FLAGS})
    sweeps.check_axes(axes, sweep.dims)
    # The configuration is checked at an axis' first value, so that a key the axis gives at every point (an explicit
    # free stream's density) need not be set as well.
    args.set = [*(args.set or []), *(f"{key}={sweeps.axis_setting(values[0])}" for key, values in axes.items())]
    config, sc = load_configuration(args)
    sun = parse_direction(args.sun, "--sun") if args.sun else None
    fixed_sun = sun is not None or config["environment"]["sun"] is not None
    tables.check_output(args.out, enabled_models(config), fixed_sun, axes)
    if args.chunk is not None and args.chunk < 1:
        raise DisturbError(f"--chunk {args.chunk}: expected a positive number of attitudes")
    start = time.perf_counter()
    with sweeps.dask_client(args.dask) as client:
        table = sweeps.sweep_to_file(config, sweep, args.out, resume=not args.no_resume, sun=sun, axes=axes,
                                     chunk=args.chunk, client=client, progress=not args.quiet, description=shown,
                                     spacecraft=sc)
    elapsed = time.perf_counter() - start
    for w in filter(None, table.attrs["warnings"].split("\n")):
        print(f"warning: {w}", file=sys.stderr)
    count = len(sweep) * int(np.prod([len(v) for v in axes.values()]))
    print(f"wrote {args.out}: {count:,} attitudes in {elapsed:.1f} s ({count / elapsed:,.1f} attitudes/s)")
    if args.out.suffix.lower() == ".csv":
        print(f"wrote {table_files.sidecar(args.out)}: the CSV's metadata (units, attributes, axes)")
    return 0
