"""Free-molecular aerodynamics: the free stream and per-element forces (seed 001, ch. 3).

Frame and signs: `d` is the spacecraft's velocity relative to the atmosphere (body frame,
unit), the flow moves along `u = -d`, and an element's incidence is `c = cos(theta) = d . n`.
A gas-surface model (`gas_surface`) gives, per unit dynamic pressure `q = rho v^2 / 2`, the
pressure `p_n` along the outward normal (negative: pushing into the surface) and the shear
`p_u` along `u`, so the element force is `dF = q (p_n n + p_u u) dA` (3.163); a mixture sums
its species by mass (`mixture`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from ..atmosphere_nrlmsis import SPECIES_MOLAR_MASS
from ..constants import UNIVERSAL_GAS_CONSTANT
from ..loads import SurfaceLoads
from ..materials import MaterialArrays
from ..visibility import Lit
from .accommodation import Accommodation
from .gas_surface import GasSurfaceModel
from .mixture import Composition, Pressures, number_density

if TYPE_CHECKING:
    from concurrent.futures import ThreadPoolExecutor

# Element-direction pairs per block of `surface_loads`: a block's temporaries stay small
# enough to be reused from the heap (and cache) instead of being mapped afresh on every
# operation, which made the unblocked version 2-3x slower on 100k-element sweeps.
BLOCK_PAIRS = 65_536


@dataclass(frozen=True)
class FreeStream:
    """Atmosphere seen by the spacecraft.

    Attributes
    ----------
    density : float
        kg/m^3.
    temperature : float
        Kinetic temperature of the incident gas, K.
    molar_mass : float
        Mean molar mass, g/mol (= kg/kmol).
    speed : float
        Speed relative to the atmosphere, m/s.
    composition : tuple of (str, float)
        Mass fraction by species (`atmosphere.SPECIES_MOLAR_MASS`); empty for one mean gas of
        `molar_mass`.
    accommodation : Accommodation
        Where the gas-surface models' energy accommodation comes from.
    """

    density: float
    temperature: float
    molar_mass: float
    speed: float
    composition: Composition = ()
    accommodation: Accommodation = Accommodation()

    @property
    def dynamic_pressure(self) -> float:
        """q = rho v^2 / 2, Pa."""
        return 0.5 * self.density * self.speed**2

    @property
    def speed_ratio(self) -> float:
        """s = v / sqrt(2 k T / m) (3.76) of the mean molecule."""
        return self.speed / np.sqrt(2.0 * UNIVERSAL_GAS_CONSTANT / self.molar_mass * self.temperature)

    @property
    def species(self) -> tuple[str, ...]:
        """Species names; ("mean",) for one mean gas."""
        return tuple(k for k, _ in self.composition) or ("mean",)

    @property
    def species_molar_mass(self) -> np.ndarray:
        """(J,) molar mass of each species, g/mol."""
        if not self.composition:
            return np.array([self.molar_mass])
        return np.array([SPECIES_MOLAR_MASS[k] for k, _ in self.composition])

    @property
    def mass_fractions(self) -> np.ndarray:
        """(J,) mass fraction of each species."""
        return np.array([w for _, w in self.composition]) if self.composition else np.ones(1)

    @property
    def oxygen_density(self) -> float | None:
        """Atomic-oxygen number density, 1/m^3; None for a mean gas (not known)."""
        if not self.composition:
            return None
        return number_density(self.composition, self.density, "O") or 0.0

    def energy_accommodation(self, surface_mass: np.ndarray) -> np.ndarray | None:
        """The environment's energy accommodation on surfaces of atomic mass `surface_mass`
        (g/mol); None where the materials' own values hold (`accommodation.kind == "fixed"`)."""
        return self.accommodation.energy(surface_mass, self.molar_mass, self.oxygen_density, self.temperature)


def surface_loads(
    areas: np.ndarray,
    centroids: np.ndarray,
    material: MaterialArrays,
    lit: Lit,
    direction: np.ndarray,
    stream: FreeStream,
    model: GasSurfaceModel,
    threads: int | None = None,
) -> SurfaceLoads:
    """Free-molecular force on every element for m flow directions, as `dF = a n + b u`.

    Parameters
    ----------
    areas, centroids : (n,), (n, 3)
        Element geometry, body frame.
    material : MaterialArrays
        Per-element properties.
    lit : Lit
        `Visibility.lit` for the m directions `direction`.
    direction : (m, 3)
        Velocity relative to the atmosphere (unit, body frame).
    stream : FreeStream
        Density, temperature, molar mass and speed.
    model : GasSurfaceModel
        Gas-surface interaction, summed over the stream's species (`mixture.Pressures`).
    threads : int, optional
        Threads for the element blocks (`visibility.threads`); default every core.

    Notes
    -----
    Front-facing elements (`c > 0`) receive the flux of (3.164)-(3.165) on their lit part,
    acting at the lit centroid (3.6.4: the stream does not reach what is hidden). Their
    hidden part gets the lee-side value at `-c`, the thermal tail only (a factor
    exp(-s^2 c^2) smaller), so the force is continuous at grazing incidence. Lee-side
    elements keep the thermal terms over their whole area, at their centroid.
    """
    q = stream.dynamic_pressure
    pressures = Pressures(model, stream, material, lit.cos.size)
    cos, fraction = lit.cos, lit.fraction
    a, b = np.empty_like(cos), np.empty_like(cos)
    n = cos.shape[-1]
    step = max(1, BLOCK_PAIRS * n // max(cos.size, 1))

    def block(start: int) -> None:
        e = slice(start, start + step)
        c, f = cos[:, e], fraction[:, e]
        p_n, p_u = pressures(c, e)
        front = c > 0.0
        w = q * areas[e] * np.where(front, f, 1.0)
        a_e, b_e = a[:, e], b[:, e]
        np.multiply(p_n, w, out=a_e)
        np.multiply(p_u, w, out=b_e)
        # The hidden part of a front-facing element receives what a lee face of the same
        # tilt would: the thermal tail at -c. Without it the force would jump where c
        # changes sign (a panel edge-on to the flow, partly behind the bus).
        hidden = np.nonzero(front & (f < 1.0))
        if len(hidden[0]):
            k = hidden[1] + start
            h_n, h_u = pressures(-c[hidden], k)
            w_h = q * areas[k] * (1.0 - f[hidden])
            a_e[hidden] += h_n * w_h
            b_e[hidden] += h_u * w_h

    starts = range(0, n, step)
    # numpy releases the GIL inside each operation: blocks on every core, as the rays are.
    pool = _pool(threads or os.cpu_count() or 1) if len(starts) > 1 else None
    if pool is not None:
        list(pool.map(block, starts))
    else:
        for start in starts:
            block(start)

    # Partly lit elements: the lit part acts at the lit centroid, the hidden part at the
    # centroid of the rest, so the moment about the centroid is lever x qAf [p(c) - p(-c)].
    rows, cols = lit.partial
    c, f = cos[rows, cols], fraction[rows, cols]
    (p_n, p_u), (h_n, h_u) = pressures(c, cols), pressures(-c, cols)
    w = q * areas[cols] * f
    return SurfaceLoads(a, b, -np.asarray(direction, dtype=float), lit.partial, lit.partial_centroid - centroids[cols],
                        w * (p_n - h_n), w * (p_u - h_u))


@cache
def _pool(threads: int) -> ThreadPoolExecutor | None:
    """One pool per thread count, as `visibility.threads` asks (none for one thread)."""
    from concurrent.futures import ThreadPoolExecutor  # imported where a pool is made: a small mesh needs none

    return ThreadPoolExecutor(threads, thread_name_prefix="aero") if threads > 1 else None
