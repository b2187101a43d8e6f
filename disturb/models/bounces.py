"""Radiation pressure of reflected light that meets the spacecraft again (multiple bounces).

The single-bounce model (`radiation.surface_loads`, seed 4.23-4.25) lets every reflected
photon leave. Here the light each lit sample point reflects is traced on with Embree
closest-hit queries and its momentum is deposited where it lands:

- a primary sample ray (one of `samples` equal-area points of a front-facing element,
  the same rays that give the lit fraction) that reaches the Sun carries momentum flux
  `w0 = p cos(eta) dA / samples` (N) along `s = -d`;
- its specular part `e w0` leaves along the mirror direction `r = v - 2 (v . n) n` as one
  ray; its diffuse part `delta w0` leaves as `diffuse_rays` Lambertian (cosine-weighted)
  rays of `delta w0 / diffuse_rays` each (after the first reflection, one ray per diffuse
  reflection, so the ray count grows linearly with the bounces, not geometrically);
- a ray of weight `w` that arrives along `v` on an element with facing normal `n`
  (`c = -v . n`) deposits the single-bounce law with `p cos(eta) dA` replaced by `w`:
  `dF = w (1 - e) v - w [2 e c + (2/3)(delta + nu alpha)] n` at the hit point (`deposit`);
  its reflections are traced on in turn;
- a ray stops when it misses (its momentum leaves), after `bounces` interactions (what the
  last one reflects leaves), or when it carries less than `min_power` of its primary ray.

The single-bounce loads already contain each reflection's recoil; the traced rays add what
they deposit where they land, so `bounces = 1` is today's model and the loads here are
added to it. Bookkeeping per attitude (`Budget`): every unit of incident power ends
absorbed (alpha of every interaction) or escaped (rays that miss, the reflections of the
last interaction, rays cut by `min_power`); the two sum to the incident power.

Not modelled: the isothermal body's temperature balance and the Earth sources (albedo,
infrared) use the primary light only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..loads import ElementLoads
from ..materials import MaterialArrays
from ..raytrace import TraceSettings, Tracer, cosine_directions, direction_seed
from ..vectors import unit
from .radiation import diffuse_recoil


@dataclass
class Budget:
    """Power of one attitude's light, as momentum flux (N; times c for watts).

    Attributes
    ----------
    incident : float
        Carried by the primary rays that reach the spacecraft.
    absorbed : float
        Absorbed at every interaction.
    escaped : float
        Left the spacecraft: missed rays, reflections of the last interaction, rays under `min_power`.
    cut : float
        The part of `escaped` stopped by `min_power`.
    occlusion_rays, closest_rays : int
        Rays cast: towards the Sun from the sample points, and traced after reflections.
    """

    incident: float = 0.0
    absorbed: float = 0.0
    escaped: float = 0.0
    cut: float = 0.0
    occlusion_rays: int = 0
    closest_rays: int = 0


@dataclass
class _Rays:
    """Rays leaving a set of interactions: scene-coordinate origins and unit directions (float32),
    weights (N) and the weight of each ray's primary (for `min_power`)."""

    origin: np.ndarray
    direction: np.ndarray
    weight: np.ndarray
    primary: np.ndarray


def deposit(weight: np.ndarray, incoming: np.ndarray, normal: np.ndarray, specular: np.ndarray, recoil: np.ndarray) -> np.ndarray:
    """(r, 3) force of rays of `weight` (r,) arriving along unit `incoming` on faces of unit `normal` (facing the ray).

    `specular` and `recoil` (`diffuse_recoil`) are the hit elements' values: the seed's
    (4.24)-(4.25) with `p cos(eta) dA` replaced by the ray's momentum flux.
    """
    c = -np.einsum("rk,rk->r", incoming, normal)
    return (weight * (1.0 - specular))[:, None] * incoming - (weight * (2.0 * specular * c + recoil))[:, None] * normal


def secondary_loads(tracer: Tracer, normals: np.ndarray, areas: np.ndarray, material: MaterialArrays,
                    directions: np.ndarray, pressure: np.ndarray, settings: TraceSettings) -> tuple[ElementLoads, list[Budget]]:
    """What reflected light deposits on the elements, for m Sun directions.

    Parameters
    ----------
    tracer : Tracer
        The spacecraft's closest-hit queries (and, through it, its sample rays).
    normals, areas : (n, 3), (n,)
        Exposed elements.
    material : MaterialArrays
        Their optical properties.
    directions : (m, 3)
        Unit vectors towards the Sun, body frame.
    pressure : (m,)
        Radiation pressure at the spacecraft, Pa (0 in eclipse).
    settings : TraceSettings
        `bounces` (> 1 to trace anything), `diffuse_rays`, `min_power`, `radiation_seed`.

    Returns
    -------
    ElementLoads (m, n, 3) to add to the single-bounce loads, and each attitude's `Budget`.
    """
    n = len(normals)
    force, moment = np.zeros((len(directions), n, 3)), np.zeros((len(directions), n, 3))
    budgets = []
    for i, (d, p) in enumerate(zip(unit(directions, "Sun direction"), np.asarray(pressure, float))):
        rng = np.random.default_rng(direction_seed(settings.radiation_seed, d))
        f, mo, budget = _one_direction(tracer, normals, areas, material, d, p, settings, rng)
        force[i], moment[i] = f, mo
        budgets.append(budget)
    return ElementLoads(force, moment), budgets


def _one_direction(tracer, normals, areas, material, d, p, settings, rng):
    n = len(normals)
    vis = tracer.visibility
    loads = np.zeros((n, 6))  # force and moment about the body origin per element
    budget = Budget()
    front, origins, dirs = vis.rays(d)
    if p <= 0.0 or len(front) == 0:
        return loads[:, :3], loads[:, 3:], budget
    free = ~vis.occluded(origins, dirs)
    budget.occlusion_rays = len(origins)
    element = np.repeat(front, vis.samples)[free]
    w0 = p * (normals[element] @ d) * areas[element] / vis.samples
    budget.incident = float(w0.sum())
    budget.absorbed = float(w0 @ material.absorbed[element])
    if settings.bounces == 1:  # every reflection leaves
        budget.escaped = float(w0 @ (material.specular[element] + material.diffuse[element]))
        return loads[:, :3], loads[:, 3:], budget
    recoil = diffuse_recoil(material)
    blocker = tracer.blocker_of[element]
    side = np.sign(np.einsum("rk,rk->r", normals[element], tracer.normals[blocker]))  # -1 on back copies
    rays = _reflections(origins[free], np.broadcast_to(-d, (len(w0), 3)), normals[element], tracer, blocker, side,
                        element, w0, w0, material, settings, rng, True, budget)
    for level in range(2, settings.bounces + 1):
        hits = tracer.trace(rays.origin, rays.direction)
        budget.closest_rays += len(rays.weight)
        w, v, e = rays.weight[hits.ray], rays.direction[hits.ray], hits.element
        budget.escaped += float(rays.weight.sum() - w.sum())  # the rays that missed
        f = deposit(w, v, hits.normal, material.specular[e], recoil[e])
        point = hits.point + tracer.origin
        # One bincount over (element, component) pairs instead of six.
        both = np.hstack([f, np.cross(point, f)])
        loads += np.bincount((e[:, None] * 6 + np.arange(6)).ravel(), both.ravel(), 6 * n).reshape(n, 6)
        budget.absorbed += float(w @ material.absorbed[e])
        if level == settings.bounces:
            budget.escaped += float(w @ (material.specular[e] + material.diffuse[e]))
            break
        start = hits.point + tracer.offset * hits.normal
        rays = _reflections(start, v, hits.normal, tracer, hits.blocker, hits.side, e, w, rays.primary[hits.ray],
                            material, settings, rng, False, budget)
    return loads[:, :3], loads[:, 3:], budget


def _reflections(origin, incoming, normal, tracer, blocker, side, element, weight, primary, material, settings, rng,
                 first, budget) -> _Rays:
    """The specular ray and diffuse rays leaving interactions of `weight` at `origin` (already off the surface);
    only those above `min_power` of their primary, the rest counted as cut."""
    k = settings.diffuse_rays if first else 1
    floor = settings.min_power * primary
    w_spec = weight * material.specular[element]
    w_diff = weight * (material.diffuse[element] / k)
    spec = np.flatnonzero(w_spec > floor)
    diff = np.flatnonzero(w_diff > floor)
    cut = float(w_spec.sum() - w_spec[spec].sum() + k * (w_diff.sum() - w_diff[diff].sum()))
    budget.escaped += cut
    budget.cut += cut
    v = incoming[spec]
    n = normal[spec]
    spec_dir = v - (2.0 * np.einsum("rk,rk->r", v, n))[:, None] * n
    # Embree takes float32: the rays are built in it (half the memory traffic of float64).
    origins = np.concatenate([origin[spec].astype(np.float32), np.tile(origin[diff].astype(np.float32), (k, 1))])
    directions = np.concatenate([spec_dir.astype(np.float32), cosine_directions(tracer.frames(blocker[diff], side[diff]), k, rng)])
    return _Rays(origins, directions, np.r_[w_spec[spec], np.tile(w_diff[diff], k)], np.r_[primary[spec], np.tile(primary[diff], k)])
