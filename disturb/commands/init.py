"""`disturb init MESH`: write a commented starter configuration for a mesh."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..init import write_starter_config
from ..vectors import parse_vector


def command(args: argparse.Namespace) -> int:
    """Write a starter configuration for MESH, with the units guessed unless --units."""
    com = parse_vector(args.com, 3, "--com").tolist() if args.com else None
    out = args.output or Path(args.mesh.stem + ".toml")
    guess = write_starter_config(args.mesh, out, force=args.force, units=args.units, com=com,
                                 altitude_km=args.altitude_km, material=args.material)
    if guess is not None:
        print(f"{'warning' if guess.ambiguous else 'units'}: {guess.describe()}", file=sys.stderr)
    print(f"wrote {out}: edit it, then `disturb info {out}` and `disturb run {out} --aoa 10 --aos 0`", file=sys.stderr)
    return 0
