"""Earth albedo and Earth infrared radiation pressure (seed 001, ch. 5).

The Earth is a sphere of radius `R_T` (`constants.EARTH_EQUATORIAL_RADIUS`); the spacecraft is at `r = (R_T + h)/R_T`
Earth radii from its centre (5.6) and sees the cap `theta <= acos(1/r)` (5.13). The cap is
cut into elements; each is a radiation source with its own direction and pressure, and the
SRP element model (`radiation.surface_loads`) with visibility is applied to it and summed.

Elements. The cap is gridded as the spacecraft sees it: the cone of half-angle
`psi_max = asin(1/r)` about nadir is split into `3 k^2` cells of equal solid angle
`dOmega = 2 pi (1 - cos psi_max) / (3 k^2)` (ring `j` of `k` holds `3 (2j + 1)` sectors; cell
centres at the mid-value of `cos psi` and of the azimuth). A cell's ray from the spacecraft
meets the Earth at the element `(theta, phi)` of the cap frame. Since
`cos(delta_s) dA_T / rho_s^2 = dOmega` (5.3), (5.5), (5.7), (5.8), every element sends

    albedo:   dp_D = p_s (a / pi) <max(cos(beta_s), 0)> dOmega                 (5.9)
              cos(beta_s) = cos(theta) s_x + sin(theta) (cos(phi) s_y + sin(phi) s_z)   (5.4)
    infrared: dp_E = S_E / (pi c) dOmega                                        (5.19)

the seed's (5.9) and (5.19) after that change of variables, `s` the Sun direction in the cap
frame; `< >` is the mean over `SUBCELLS^2` points of the element, so one the terminator
crosses carries its lit share. Gridding by solid angle rather than by Earth area puts the
elements where the irradiance comes from: at 400 km the irradiance (view factor) of a
uniform Earth is exact for any `k` (the midpoint in `cos psi` integrates it exactly), where
an equal-Earth-area grid is 7 % off with 192 elements and 0.5 % off with 3,072. With the
default 192 elements the force on the 3U CubeSat is within 0.55 % of its 3,072-element
value at 400 km and GEO (`scripts/bench_radiation.py`).

Cap frame: `x^c` from the Earth's centre through the spacecraft (zenith, `-nadir`), `y^c`
the body axis least aligned with it made perpendicular, `z^c = x^c x y^c`. The seed's albedo
frame (5.1) is this frame turned about `x^c` until the Sun lies in the `x-y` plane
(`s_z = 0`, `s_x = cos(theta_a)`), which gives (5.4) its printed form. Fixing the grid to
the body rather than to the Sun makes the elements' body-frame directions depend on the
nadir alone: an Earth-pointing spacecraft on a circular orbit sees the same directions at
every step, and `loads` casts their rays once (`Spacecraft.earth_cache`). Only lit
elements (`cos(beta_s) > 0`) carry albedo; infrared comes from every visible element.

With `radiation.bounces > 1` each Earth element's light is traced on after it reflects,
as the Sun's is (`bounces`): same optical properties, same `diffuse_rays`, `min_power`
and seed (each element's rays seeded by its direction), `earth_samples` primary rays per
spacecraft element. Infrared reflects with the optical properties the single-bounce model
gives it, the solar ones.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..constants import EARTH_EQUATORIAL_RADIUS, SPEED_OF_LIGHT
from ..loads import ElementLoads, Loads, total
from ..raytrace import keyed
from . import bounces, radiation

if TYPE_CHECKING:
    from ..environment import Environment, Environments
    from ..raytrace import TraceSettings
    from ..spacecraft import Spacecraft

EARTH_MODELS = ("albedo", "earth_ir")
# Element-direction pairs per visibility call: bounds the (k, n, 3) arrays to ~25 MB each.
PAIRS = 1_000_000
# Values of one block of unit loads (m, e, 2, g, 3): about 40 MB.
UNIT_VALUES = 5_000_000


def cap_grid(elements: int, sub: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Equal-area grid of the unit disc in `3 k^2` cells, `k = round(sqrt(elements / 3))`.

    Ring `j` of `k` (squared radius from `(j/k)^2` to `((j+1)/k)^2`) holds `3 (2j + 1)`
    sectors, so every cell has the area `pi / (3 k^2)`.

    Parameters
    ----------
    elements : int
        Requested number of cells.
    sub : int
        Points per cell along each of its two sides: the centres of `sub x sub` equal-area
        sub-cells (1: the cell centre).

    Returns
    -------
    area : (3 k^2, sub^2) float
        Squared radius of each point (the share of the disc's area inside it), in (0, 1).
    azimuth : (3 k^2, sub^2) float
        Azimuth of each point, rad; cell centres are symmetric about 0.
    """
    k = max(1, int(round(np.sqrt(elements / 3.0))))
    j = np.arange(k)
    sectors = 3 * (2 * j + 1)
    ring = np.repeat(j, sectors)[:, None]
    index = (np.arange(sectors.sum()) - np.repeat(np.cumsum(sectors) - sectors, sectors))[:, None]
    q = (np.arange(sub) + 0.5) / sub
    radial, around = np.repeat(q, sub)[None, :], np.tile(q, sub)[None, :]
    area = (ring**2 + (2 * ring + 1) * radial) / (k * k)
    azimuth = 2.0 * np.pi * (index + around) / sectors[ring] - np.pi
    return area, azimuth


@dataclass
class EarthSources:
    """Earth-cap elements seen from the spacecraft, per case.

    Attributes
    ----------
    direction : (m, e, 3) float
        Unit vectors from the spacecraft towards each Earth element's centre, body frame.
    solid_angle : float
        Solid angle of each element seen from the spacecraft, sr.
    sunlit : (m, e) float
        Mean of `max(cos(beta_s), 0)` (5.4) over each element (`SUBCELLS^2` points), so an
        element the terminator crosses carries its lit share: 0 on the night side.
    """

    direction: np.ndarray
    solid_angle: float
    sunlit: np.ndarray


# Points per side of an Earth element for its mean Sun elevation (geometry only; rays go
# to the element's centre). Measured on a nadir plate: 2 halves the error where the
# terminator crosses the cap and at GEO (sqrt-steep limb); more points do not help, as
# the lit share then sits off the element's ray.
SUBCELLS = 2


def cap_frame(nadir: np.ndarray) -> np.ndarray:
    """(m, 3, 3) rows `x^c, y^c, z^c` in body frame: the zenith and two axes across it fixed to the body."""
    x = -nadir / np.linalg.norm(nadir, axis=-1, keepdims=True)
    axis = np.eye(3)[np.argmin(np.abs(x), axis=1)]
    y = axis - np.einsum("mk,mk->m", axis, x)[:, None] * x
    y /= np.linalg.norm(y, axis=-1, keepdims=True)
    return np.stack([x, y, np.cross(x, y)], axis=1)


def _view(area: np.ndarray, azimuth: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rays of the grid points from `r` Earth radii: direction (cap frame), cos and sin theta.

    A point's squared disc radius `area` maps to `cos(psi) = 1 - (1 - cos(psi_max)) area`
    (equal solid angle). The ray meets the Earth after the nearer root `t` of
    `|r x^a + t d| = 1`, at the element `cos(theta) = r - t cos(psi)`, `sin(theta) = t sin(psi)`,
    `phi = azimuth`.
    """
    cos_max = np.sqrt(1.0 - 1.0 / r**2)
    cos_psi = 1.0 - (1.0 - cos_max) * area
    sin_psi = np.sqrt(1.0 - cos_psi**2)
    t = r * cos_psi - np.sqrt(np.clip(r**2 * cos_psi**2 - (r**2 - 1.0), 0.0, None))
    local = np.stack([-cos_psi, sin_psi * np.cos(azimuth), sin_psi * np.sin(azimuth)], axis=-1)
    return local, r - t * cos_psi, t * sin_psi


def sources(nadir: np.ndarray, sun: np.ndarray, r: float, elements: int) -> EarthSources:
    """The Earth elements visible from `r` Earth radii for each case.

    Parameters
    ----------
    nadir, sun : (m, 3)
        Unit directions towards the Earth's centre and towards the Sun, body frame.
    r : float
        Distance from the Earth's centre in Earth radii (5.6), > 1.
    elements : int
        Requested number of Earth elements (rounded to `3 k^2`).
    """
    nadir, sun = np.asarray(nadir, float), np.asarray(sun, float)
    frame = cap_frame(nadir)
    area, azimuth = cap_grid(elements)
    local = _view(area[:, 0], azimuth[:, 0], r)[0]
    direction = np.einsum("ei,mik->mek", local, frame)
    s = np.einsum("mik,mk->mi", frame, sun / np.linalg.norm(sun, axis=-1, keepdims=True))[:, :, None, None]
    area, azimuth = cap_grid(elements, SUBCELLS)
    _, cos_theta, sin_theta = _view(area, azimuth, r)
    cos_sun = cos_theta * s[:, 0] + sin_theta * (np.cos(azimuth) * s[:, 1] + np.sin(azimuth) * s[:, 2])  # (5.4)
    sunlit = np.clip(cos_sun, 0.0, None).mean(axis=-1)
    solid_angle = 2.0 * np.pi * (1.0 - np.sqrt(1.0 - 1.0 / r**2)) / len(area)
    return EarthSources(direction, solid_angle, sunlit)


def source_pressures(src: EarthSources, env: "Environment | Environments", models: list[str]) -> dict[str, np.ndarray]:
    """(m, e) radiation pressure of each Earth element at the spacecraft, Pa, per model in `models`.

    `env` is one environment, or one per case (`Environments`: sunlight and albedo per case).
    """
    out = {}
    per_case = lambda x: np.reshape(np.asarray(x, float), (-1, 1))  # one value, or one per case
    if "albedo" in models:
        p_s = per_case(env.unobstructed_solar_pressure)
        out["albedo"] = p_s * per_case(env.albedo) / np.pi * src.sunlit * src.solid_angle  # (5.9)
    if "earth_ir" in models:
        out["earth_ir"] = np.broadcast_to(per_case(env.earth_emission) / (np.pi * SPEED_OF_LIGHT) * src.solid_angle, src.sunlit.shape)  # (5.19)
    return out


def loads(
    sc: "Spacecraft", env: "Environment | Environments", nadir: np.ndarray, sun: np.ndarray, models: list[str], keep_elements: bool = False,
    tracing: "TraceSettings | None" = None,
) -> dict[str, tuple[Loads, ElementLoads | None]]:
    """Albedo and infrared loads, summed over the Earth elements.

    Parameters
    ----------
    sc : Spacecraft
        Elements, materials and the visibility scene.
    env : Environment or Environments
        Altitude, sunlight, albedo, infrared exitance and the number of Earth elements; per
        case (`Environments`) the sunlight, albedo and exitance may differ, the altitude and
        the number of Earth elements may not.
    nadir, sun : (m, 3)
        Unit directions towards the Earth's centre and the Sun, body frame, per case.
    models : list of str
        Which of "albedo", "earth_ir" to compute.
    keep_elements : bool
        Also return each element's force and moment (memory grows as cases x elements).
    tracing : TraceSettings, optional
        With `bounces > 1`, the light each Earth element sends is traced on after it reflects
        (`bounces.binned_loads`, as for the Sun) and what it deposits is added.

    Returns
    -------
    dict
        Per model: the force and torque about the centre of mass, in total and per group
        (batched over the m cases), and with `keep_elements` the per-element force (N) and
        moment about the body origin (N m), (m, n, 3); else None.

    Notes
    -----
    Without the source-independent emission the loads are linear in the source pressure.
    Each Earth element's direction is cast once (`unit_cap_loads`) and its per-group force
    and torque at unit pressure kept; each case then weights its elements by each model's
    pressures. Those unit loads depend only on the case's nadir and altitude, so they are
    kept in `sc.earth_cache` and reused by later cases with the same nadir and altitude
    (to 1e-12 and 1e-9 Earth radii): the steps of an Earth-pointing spacecraft on a
    circular orbit cast no rays after the first. With `keep_elements` the per-element loads
    are built instead (uncached) and summed into the totals. Bounced light is linear in the
    source pressure too: it enters the unit loads.
    """
    s = sc.surface
    m, g = len(nadir), len(s.group_names)
    if tracing is not None and tracing.bounces > 1 and tracing.earth_bounces:
        # Bounced light draws by its source's direction to 12 decimals (`raytrace.keyed`): the cap's come from these.
        nadir, sun = keyed(nadir), keyed(sun)
    r = float(np.ravel(env.radius)[0]) / EARTH_EQUATORIAL_RADIUS
    src = sources(nadir, sun, r, env.earth_elements)
    pressure = source_pressures(src, env, [k for k in models if k in EARTH_MODELS])
    names = list(pressure)
    need = np.any([p > 0.0 for p in pressure.values()], axis=0)  # (m, e)
    if keep_elements:  # the per-element loads give the totals too: one cast of each direction
        kept = _element_loads(sc, src, pressure, need, tracing)
        return {k: (total(kept[k], sc.group_sums, sc.center_of_mass), kept[k]) for k in names}
    panel = np.zeros((len(names), 2, m, g, 3))  # force, torque
    block = max(1, UNIT_VALUES // (need.shape[1] * g * 6))  # cases per (m, e, 2, g, 3) block
    for a in range(0, m, block):
        cases = slice(a, a + block)
        unit = unit_cap_loads(sc, src.direction[cases], nadir[cases], r, need[cases], tracing)
        for j, k in enumerate(names):
            panel[j, :, cases] = np.einsum("me,meagk->amgk", pressure[k][cases], unit)
    return {k: (Loads(f.sum(axis=1), t.sum(axis=1), f, t, list(s.group_names)), None) for k, (f, t) in zip(names, panel)}


def traces_earth(tracing: "TraceSettings | None") -> bool:
    """Whether Earth light is traced on after it reflects (`radiation.bounces > 1` and `radiation.earth_bounces`)."""
    return tracing is not None and tracing.bounces > 1 and tracing.earth_bounces


def unit_cap_loads(sc: "Spacecraft", direction: np.ndarray, nadir: np.ndarray, r: float, need: np.ndarray,
                   tracing: "TraceSettings | None" = None) -> np.ndarray:
    """(m, e, 2, g, 3) per-group force and torque (about the centre of mass) from each Earth
    element at unit pressure, where `need` (m, e) is True; zero elsewhere. `direction`
    (m, e, 3) are the elements' directions (`EarthSources.direction`); `tracing` as for `loads`.

    Cached per (nadir, altitude, number of Earth elements, bounce settings) in `sc.earth_cache`:
    the directions of the cap's elements depend on nothing else (`cap_frame`).
    """
    s = sc.surface
    m, e, g = need.shape[0], need.shape[1], len(s.group_names)
    traced = tracing if traces_earth(tracing) else None
    bounce_key = () if traced is None else (traced.bounces, traced.diffuse_rays, traced.min_power, traced.radiation_seed)
    ids: dict[tuple, int] = {}
    index = np.array([ids.setdefault((tuple(np.round(nadir[i], 12) + 0.0), round(r, 9), e, sc.earth_samples, *bounce_key), len(ids))
                      for i in range(m)])
    keys = list(ids)
    entries = [sc.earth_cache.get(key) or (np.zeros((e, 2, g, 3)), np.zeros(e, bool)) for key in keys]
    case_of = np.unique(index, return_index=True)[1]  # a case of each key: its directions
    wanted = np.zeros((len(keys), e), bool)
    np.logical_or.at(wanted, index, need)
    key, cell = np.nonzero(wanted & ~np.array([done for _, done in entries]))
    step = max(1, PAIRS // max(len(s), 1))
    for a in range(0, len(key), step):
        k, c = key[a : a + step], cell[a : a + step]
        d = direction[case_of[k], c]
        let_go = sc.lit_filter(len(d), sc.earth_samples, traced is not None)  # elements lit whole, where it pays
        lit = sc.visibility.lit(d, samples=sc.earth_samples, keep_free=traced is not None, let_go=let_go)
        per_direction = sc.total(radiation.surface_loads(s.areas, s.centroids, sc.material, lit, d, 1.0, thermal=False))
        force, torque = per_direction.panel_force, per_direction.panel_torque
        if traced is not None:
            extra = bounces.binned_loads(sc.tracer, s.normals, s.areas, sc.material, d, 1.0, traced, sc.earth_samples, s.group, g,
                                          lit=lit)[0]
            force, torque = force + extra[..., :3], torque + extra[..., 3:] - np.cross(sc.center_of_mass, extra[..., :3])
        for j in np.unique(k):
            values, done = entries[j]
            rows = k == j
            values[c[rows], 0], values[c[rows], 1] = force[rows], torque[rows]
            done[c[rows]] = True
    for key_, entry in zip(keys, entries):
        sc.earth_cache.put(key_, entry)
    values = np.stack([values for values, _ in entries])[index]
    return np.where(need[:, :, None, None, None], values, 0.0)


def _element_loads(sc: "Spacecraft", src: EarthSources, pressure: dict[str, np.ndarray], need: np.ndarray,
                   tracing: "TraceSettings | None") -> dict[str, ElementLoads]:
    """Per-element force and moment about the body origin (m, n, 3) of each model, for viewing
    (with `tracing.bounces > 1`, the bounced light's deposits included)."""
    s = sc.surface
    names = list(pressure)
    m, n = need.shape[0], len(s)
    force, moment = np.zeros((len(names), m, n * 3)), np.zeros((len(names), m, n * 3))
    case, cell = np.nonzero(need)  # sorted by case
    step = max(1, PAIRS // max(n, 1))
    for a in range(0, len(case), step):
        c, e = case[a : a + step], cell[a : a + step]
        d = src.direction[c, e]
        let_go = sc.lit_filter(len(d), sc.earth_samples, traces_earth(tracing))
        lit = sc.visibility.lit(d, samples=sc.earth_samples, keep_free=traces_earth(tracing), let_go=let_go)
        el = radiation.surface_loads(s.areas, s.centroids, sc.material, lit, d, 1.0, thermal=False).elements(s.normals, s.centroids)
        if traces_earth(tracing):
            el = el + bounces.secondary_loads(sc.tracer, s.normals, s.areas, sc.material, d, 1.0, tracing, sc.earth_samples,
                                             lit=lit)[0]
        cases, row = np.unique(c, return_inverse=True)
        weight = np.zeros((len(names), len(cases), len(c)))
        for j, k in enumerate(names):
            weight[j, row, np.arange(len(c))] = pressure[k][c, e]
        weight = weight.reshape(-1, len(c))
        force[:, cases] += (weight @ el.force.reshape(len(c), -1)).reshape(len(names), len(cases), -1)
        moment[:, cases] += (weight @ el.moment.reshape(len(c), -1)).reshape(len(names), len(cases), -1)
    return {k: ElementLoads(force[j].reshape(m, n, 3), moment[j].reshape(m, n, 3)) for j, k in enumerate(names)}
