"""Summation: the matrix-product totals of `SurfaceLoads` equal the element-by-element sums."""

from __future__ import annotations

import numpy as np

from disturb.analysis import Cases, evaluate
from disturb.config import load_config
from disturb.environment import from_config
from disturb.loads import total
from disturb.spacecraft import build_spacecraft

from .conftest import CONFIGS


def test_surface_totals_equal_element_sums_with_partial_shadows():
    """CubeSat, aero + SRP with the Sun apart from the flow, attitudes where the bus shades
    parts of the panels, and albedo + IR (summed over the Earth elements per group): per-panel force and torque about the centre of mass from the
    matrix products equal the sums of the per-element forces and moments, to 1e-12 of the scale."""
    config = load_config(CONFIGS / "cubesat-3u.toml", ["environment.sun=[0.3, 0.2, 0.93]"])
    sc, env = build_spacecraft(config), from_config(config)
    rng = np.random.default_rng(3)
    flow = rng.normal(size=(12, 3))
    flow /= np.linalg.norm(flow, axis=1, keepdims=True)
    sun = np.broadcast_to(np.array([0.3, 0.2, 0.93]) / np.linalg.norm([0.3, 0.2, 0.93]), flow.shape)
    result = evaluate(sc, env, Cases(flow, sun, np.broadcast_to([0.0, 0.0, 1.0], flow.shape)), ["aero", "srp"], keep_elements=True)
    s = sc.surface
    partly = ((result.lit_fraction["flow"] > 0) & (result.lit_fraction["flow"] < 1)).sum()
    assert partly > 50  # the check covers lit-centroid corrections
    # Albedo and IR: the cached per-group path (no elements kept) against the element sums.
    earth_cases = Cases(flow[:3], sun[:3], -flow[:3])
    result.by_model.update(evaluate(sc, env, earth_cases, ["albedo", "earth_ir"]).by_model)
    result.elements.update(evaluate(sc, env, earth_cases, ["albedo", "earth_ir"], keep_elements=True).elements)
    for model in ("aero", "srp", "albedo", "earth_ir"):
        fast = result.by_model[model]
        slow = total(result.elements[model], sc.group_sums, sc.center_of_mass)
        f_scale = np.abs(slow.panel_force).max()
        t_scale = f_scale * s.scale
        np.testing.assert_allclose(fast.panel_force, slow.panel_force, rtol=0, atol=1e-12 * f_scale)
        np.testing.assert_allclose(fast.panel_torque, slow.panel_torque, rtol=0, atol=1e-12 * t_scale)


def test_aero_moment_puts_lit_and_hidden_parts_at_their_own_centroids():
    """Independent of `SurfaceLoads`: for every element, the lit part's force acts at the lit
    centroid and the hidden part's (the lee-side value at -c) at the centroid of the rest."""
    from disturb.models import gas_surface

    config = load_config(CONFIGS / "cubesat-3u.toml", ["models.srp=false"])
    sc, env = build_spacecraft(config), from_config(config)
    s = sc.surface
    d = np.array([[np.cos(0.4), 0.1, np.sin(0.4)]])
    d /= np.linalg.norm(d)
    lit = sc.visibility.lit(d)
    result = evaluate(sc, env, Cases(d, d, np.array([[0.0, 0.0, 1.0]])), ["aero"], keep_elements=True)

    q, u = env.stream.dynamic_pressure, -d[0]
    c, f = lit.cos[0], lit.fraction[0]
    model = gas_surface.SchaafChambre()
    p_n, p_u = model.pressures(c, env.stream.speed_ratio, env.stream.molar_mass, env.stream.temperature, sc.material)
    h_n, h_u = model.pressures(-c, env.stream.speed_ratio, env.stream.molar_mass, env.stream.temperature, sc.material)
    front = c > 0
    lit_area = np.where(front, f, 1.0) * s.areas
    hidden_area = np.where(front, 1.0 - f, 0.0) * s.areas
    f_lit = q * lit_area[:, None] * (p_n[:, None] * s.normals + p_u[:, None] * u)
    f_hidden = q * hidden_area[:, None] * (h_n[:, None] * s.normals + h_u[:, None] * u)
    share = np.where(front, f, 1.0)[:, None]
    hidden_point = np.divide(s.centroids - share * lit.centroid[0], 1.0 - share, out=s.centroids.copy(), where=share < 1.0)
    moment = np.cross(lit.centroid[0], f_lit) + np.cross(hidden_point, f_hidden)
    assert ((f > 0) & (f < 1)).sum() >= 20
    got = result.elements["aero"]
    np.testing.assert_allclose(got.force[0], f_lit + f_hidden, rtol=0, atol=1e-12 * np.abs(f_lit).max())
    np.testing.assert_allclose(got.moment[0], moment, rtol=0, atol=1e-12 * np.abs(moment).max())
