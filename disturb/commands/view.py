"""`disturb view CONFIG`: a Rerun recording of the loads over a sweep of attitudes."""

from __future__ import annotations

import argparse
import sys

from .. import attitude, element_colors, plots, progress, viz
from ..analysis import Cases, enabled_models, evaluate
from ..environment import from_config
from ..errors import DisturbError
from ..files import check_writable
from ..raytrace import TraceSettings
from ..vectors import parse_direction
from .loading import load_spacecraft


# Steps x elements `disturb view` keeps: every step's per-element loads stay in memory (~1 GB).
MAX_VIEW_VALUES = 4_000_000


def command(args: argparse.Namespace) -> int:
    """Write (or stream) a Rerun recording of the loads over a sweep of attitudes."""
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
    config, sc = load_spacecraft(args)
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
    scale = element_colors.coloring(sc, result, args.color)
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
