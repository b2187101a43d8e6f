"""`disturb info CONFIG`: describe the spacecraft model (elements, groups, materials, mass)."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ..mass import principal_axes
from ..materials import LIBRARY
from .loading import load_spacecraft


def command(args: argparse.Namespace) -> int:
    """Print the spacecraft model CONFIG describes: elements, area, mass properties, groups, hinges."""
    config, sc = load_spacecraft(args)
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
        front, back = (_source(config, m) for m in sc.group_material.get(name, ("default", None)))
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


def _source(config, material: str | None) -> str | None:
    """A material's name, marked "(built-in)" where no [materials] table defines it (`config.material_of`)."""
    return f"{material} (built-in)" if material in LIBRARY and material not in config["materials"] else material
