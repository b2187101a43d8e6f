"""Radiation pressure on surface elements (seed 001, ch. 4).

Frame and signs: `d` is the unit direction from the spacecraft towards the source (body
frame); photons travel along `s = -d`. An element with outward normal `n` is illuminated
when `cos(eta) = d . n > 0` (4.26). Optical fractions per element: specular `e`, diffuse
`delta`, absorbed `alpha` (4.8), so `gamma rho = e` and `gamma (1 - rho) = delta`.

On the lit part of each element (lit fraction times area, force at the lit centroid):

    dF = p cos(eta) (1 - e) s dA - p cos(eta) [2 e cos(eta) + (2/3)(delta + nu alpha)] n dA   (4.23)-(4.25)

Thermal re-emission of the absorbed light, per material `reemission`:

- "none": `nu = 0` (default; as in Basilisk, Orekit and pyRTX).
- "insulated": `nu = 1`, each lit element re-emits all it absorbs, diffusely (4.16).
- "temperature": a known wall temperature `T_w` and emissivity `epsilon`; every element,
  lit or not, emits `dF = -(2/3) epsilon (sigma/c) T_w^4 n dA` at its centroid (4.20),
  (4.27), (4.29). This emission does not depend on any source; `thermal=True` adds it
  (the SRP model does, the Earth sources do not, so it is counted once).
- "isothermal": the elements with this setting form one conducting body at a uniform
  temperature `T` set by the energy balance `sigma T^4 sum(epsilon dA) = sum(alpha p c cos(eta) dA_lit)`
  over those elements (absorbed power = emitted power, 4.17). Each of them emits
  `-(2/3) epsilon sigma T^4 / c n dA` at its centroid. With uniform `epsilon` and `alpha`
  this is the seed's `-(2/3) p alpha (A_p/A_t) n dA` (4.18), (4.31); the absorbed power is
  linear in the source pressure, so summing over many sources (Earth elements) is exact.
  With `radiation.bounces > 1` the power bounced light leaves on the body is absorbed too, and
  `bounces` adds the emission it raises.

Loads are returned as `SurfaceLoads` (`dF = a n + b s` per element, the lit part of a partly
lit element at its lit centroid, emission at the centroid), so they sum exactly.
"""

from __future__ import annotations

import numpy as np

from ..constants import SPEED_OF_LIGHT, STEFAN_BOLTZMANN
from ..loads import SurfaceLoads
from ..materials import REEMISSION, MaterialArrays
from ..visibility import Lit


_INSULATED = REEMISSION.index("insulated")
_TEMPERATURE = REEMISSION.index("temperature")
_ISOTHERMAL = REEMISSION.index("isothermal")


def diffuse_recoil(material: MaterialArrays) -> np.ndarray:
    """(n,) normal recoil per unit incident momentum of what leaves diffusely, `(2/3)(delta + nu alpha)` (4.24).

    `nu = 1` only for `reemission = "insulated"`; the other settings emit independently of the source.
    """
    return (2.0 / 3.0) * (material.diffuse + (material.reemission == _INSULATED) * material.absorbed)


def isothermal_absorptance(material: MaterialArrays) -> np.ndarray:
    """(n,) absorptance of the elements of the isothermal body, 0 for the others."""
    return np.where(material.reemission == _ISOTHERMAL, material.absorbed, 0.0)


def isothermal_emission(material: MaterialArrays, areas: np.ndarray) -> np.ndarray | None:
    """(n,) normal force (along n, N) on each element of the isothermal body per unit momentum flux it absorbs
    (N: absorbed power over c): `-(2/3) eps dA / sum(eps dA)` (4.17, 4.20), 0 off the body; None if there is no
    isothermal element. Absorbed = emitted power, shared by emissivity times area."""
    iso = material.reemission == _ISOTHERMAL
    if not iso.any():
        return None
    emissivity_area = np.where(iso, material.emissivity * areas, 0.0)
    return -(2.0 / 3.0) * emissivity_area / emissivity_area.sum()


def surface_loads(
    areas: np.ndarray,
    centroids: np.ndarray,
    material: MaterialArrays,
    lit: Lit,
    direction: np.ndarray,
    pressure: float | np.ndarray,
    thermal: bool = True,
) -> SurfaceLoads:
    """Radiation force on every element for m source directions, as `dF = a n + b s`.

    Parameters
    ----------
    areas, centroids : (n,), (n, 3)
        Element geometry, body frame, m.
    material : MaterialArrays
        Per-element optical properties and re-emission setting.
    lit : Lit
        `Visibility.lit` for the m directions `direction`.
    direction : (m, 3)
        Unit vectors from the spacecraft towards the source, body frame.
    pressure : float or (m,) array
        Radiation pressure of the source at the spacecraft, `p = S/c`, Pa.
    thermal : bool
        Add the source-independent emission of elements with `reemission = "temperature"`.
    """
    direction = np.asarray(direction, dtype=float)
    pressure = np.broadcast_to(np.asarray(pressure, dtype=float), direction.shape[:1])
    e, kind = material.specular, material.reemission
    diffuse = diffuse_recoil(material)

    c = np.clip(lit.cos, 0.0, None)
    pc = pressure[:, None] * c * (lit.fraction * areas)
    f_n = -pc * (2.0 * e * c + diffuse)  # (4.24)
    f_s = pc * (1.0 - e)  # (4.25), along s = -d
    # Emission (4.20) along -n at each centroid: the known-temperature elements' own, and
    # the isothermal body's share of the absorbed power.
    a = f_n.copy()
    hot = (kind == _TEMPERATURE) & thermal
    if hot.any():
        exitance = material.emissivity * STEFAN_BOLTZMANN * material.wall_temperature**4
        a += np.where(hot, -(2.0 / 3.0) * exitance / SPEED_OF_LIGHT * areas, 0.0)
    share = isothermal_emission(material, areas)
    if share is not None:
        a += (pc @ isothermal_absorptance(material))[:, None] * share
    # The lit part of a partly lit element acts at its lit centroid.
    rows, cols = lit.partial
    return SurfaceLoads(a, f_s, -direction, lit.partial, lit.partial_centroid - centroids[cols], f_n[rows, cols], f_s[rows, cols])

