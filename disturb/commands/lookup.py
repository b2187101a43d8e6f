"""`disturb lookup TABLE`: interpolate a lookup table written by `disturb sweep` at an attitude."""

from __future__ import annotations

import argparse
import json

import numpy as np

from .. import interpolation, tables
from ..errors import DisturbError
from .printing import coefficients_without_round_off, largest, without_round_off
from .sweep import axis_values


def command(args: argparse.Namespace) -> int:
    """Print the loads a table interpolates at one attitude (and its other axes' --at values)."""
    table = tables.open_table(args.table)
    at = {k: getattr(args, k) for k in ("aoa", "aos") if getattr(args, k) is not None}
    for item in args.at or []:
        key, values = axis_values(item, "--at")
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
    if "standard_error" in out:
        out["units"]["standard_error"] = "force_aero, drag_aero, lift_aero N; torque_aero N m; coefficients 1"
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    number = lambda x, spec: f"{'-':>13}" if x is None else f"{x:{spec}}"  # None: undefined (aero normalised in a vacuum)
    # Round-off against the largest component of its kind (force, torque, force_norm, torque_norm) over the models.
    scale = largest([*out["by_model"].values(), out["total"]], ("force", "torque", "force_norm", "torque_norm"))
    fmt = lambda v, key: "  ".join(number(None if x is None else float(without_round_off(x, scale[key])), "+.6e")
                                   for x in v)
    rows = []  # (label, value): the labels in one column, as wide as the longest ("gravity_gradient torque_norm")
    for model, values in out["by_model"].items():
        rows += [(f"{model} {key}", f"{fmt(value, key)}  {out['units'][model + ' ' + key]}") for key, value in values.items()]
    rows += [(f"total {key}", f"{fmt(value, key)}  {out['units']['total ' + key]}") for key, value in out["total"].items()]
    if out["coefficients"]:
        coefficients = coefficients_without_round_off(out["coefficients"])
        area = out.get("reference_area")  # the table's one for every attitude (`run` takes each attitude's own)
        area = "" if area is None else f"  (reference area {area:.6g} m^2, {out['reference_area_source']})"
        rows.append(("coefficients", "  ".join(f"{k} {'-' if v is None else f'{v:.6g}'}" for k, v in coefficients.items())
                     + area))
    se = out.get("standard_error", {})
    rows += [(f"{key.replace('_aero', '')} aero SE", f"{'  '.join(number(x, '+.6e') for x in se[key])}  {units}  (TPMC, interpolated)")
             for key, units in (("force_aero", "N"), ("torque_aero", "N m")) if key in se]
    rows += [(f"projected area {key}", f"{value:.6g} m^2") for key, value in out["projected_area"].items()]
    width = max(22, *(len(label) + 2 for label, _ in rows))
    print("at  " + "  ".join(f"{k} {v:g}" for k, v in out["at"].items()) + f"  ({args.method})")
    for label, text in rows:
        print(f"{label:<{width}}{text}")
    return 0
