"""`disturb run CONFIG`: forces and torques at one attitude, as a table or JSON."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .. import attitude
from ..analysis import Cases, enabled_models, evaluate
from ..environment import flow_regime, from_config, gas_surface_report
from ..models.mixture import summary as gas_summary
from ..raytrace import TraceSettings
from ..vectors import parse_direction
from .loading import load_spacecraft
from .printing import coefficients_without_round_off, largest, without_round_off


def command(args: argparse.Namespace) -> int:
    """Print the forces and torques at one attitude, as a table or with --json one JSON object."""
    dcm = attitude.one_attitude(args.aoa, args.aos, args.quat, args.euler)  # flags are checked before the mesh is read
    if args.sun:
        parse_direction(args.sun, "--sun")
    config, sc = load_spacecraft(args)
    env = from_config(config)
    cases = Cases(*(d[None] for d in attitude.case_directions(dcm, args.sun, config["environment"]["sun"])))
    models = enabled_models(config)
    result = evaluate(sc, env, cases, models, config["models"]["gas_surface"],
                      tracing=TraceSettings.from_config(config, progress=sys.stderr.isatty()))
    out = result.to_dict(0)
    if "molecules" in out:  # TPMC: the scattering kernel the molecules used
        from ..models.tpmc import kernel_name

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
    }
    # The share of the solar disc the eclipse model leaves (1 without one), as the SRP took it: SRP 0 with an
    # unobstructed solar pressure beside it left the user to guess why.
    visible = float(np.ravel(env.visible_sun(cases.nadir, cases.sun))[0])
    out["environment"] |= {"solar_pressure": env.eclipsed_solar_pressure * visible, "visible_sun": visible,
                           "eclipse": env.eclipse}
    if "aero" in models:
        out["gas_surface"] = gas_surface_report(config, env, sc.materials)
    if sc.articulation:
        from ..articulation import report

        out["hinges"] = report(sc, result.hinge_angles)
    out["units"] = RUN_UNITS
    if "standard_error" in out:  # TPMC
        out["units"] = {**RUN_UNITS, "standard_error": "force_aero, drag_aero, lift_aero N; torque_aero N m; coefficients 1"}
    for w in result.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if "aero" in models and not regime.free_molecular:
        print(f"warning: Kn = {regime.knudsen:.3g} < 10 ({regime.regime} flow, length {regime.length:.3g} m): "
              "the free-molecular aerodynamics is outside its validity", file=sys.stderr)
    if args.json:
        import json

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
    "environment.dynamic_pressure": "Pa", "environment.solar_pressure": "Pa", "environment.visible_sun": "1",
}

def _table(out: dict) -> str:
    panels = out["by_panel"].values()
    scale = largest([out, *out["by_model"].values(), *panels], ("force", "torque"))
    fmt = lambda v, kind: "  ".join(f"{x:+.4e}" for x in without_round_off(v, scale[kind]))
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
        coeffs = "  ".join(f"{k} {number(v, '.5g')}" for k, v in coefficients_without_round_off(out["coefficients"]).items())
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
    e = out["environment"]
    if e["eclipse"] != "none":
        where = "in the Earth's shadow" if e["visible_sun"] == 0 else "sunlit" if e["visible_sun"] == 1 else "penumbra"
        lines.append(f"{'sunlight':<{w}}{where}: {e['visible_sun']:.3g} of the solar disc visible (eclipse {e['eclipse']}), "
                     f"solar pressure {e['solar_pressure']:.4g} Pa")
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
