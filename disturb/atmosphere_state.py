"""The state of the atmosphere, whichever model gives it, and the air laws it is derived with.

Every model (`atmosphere_seed`, `atmosphere_exponential`, `atmosphere_nrlmsis`) finds pressure,
density, kinetic temperature and molar mass; :func:`build_state` derives the rest (section 3.2
of seed 000: speed of sound, viscosity, Prandtl number, mean free path). Units are SI; molar
masses in kg/kmol (numerically g/mol).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arrays import scalarise
from .constants import AVOGADRO, UNIVERSAL_GAS_CONSTANT
from .errors import DisturbError
from .flow import mean_free_path

# The seed's laws for air (seed 000), at its values so results can be checked against its
# equations digit by digit; physical constants are in constants.py.
M0: float = 28.9644
"""Sea-level molar mass of air [kg/kmol]."""
GAMMA: float = 1.4
"""Ratio of specific heats."""
SUTHERLAND_BETA: float = 1.458e-6
SUTHERLAND_S_K: float = 110.4
MAX_ALTITUDE_M: float = 2000.0e3
"""Upper altitude limit [m].

The seed's USSA 1962 layers were defined to 2000 km.  Its linearised gravity
``g0 (1 - 2h/r0)`` is 8 % low at 1000 km and 36 % low at 2000 km and reaches
zero at r0/2 = 3186 km, beyond which eq. (38) would make pressure grow."""


@dataclass(frozen=True)
class AtmosphereState:
    """Thermodynamic state of the atmosphere at one or more altitudes.

    Every field has the shape of the altitude input (a NumPy scalar for a
    scalar input).

    Attributes
    ----------
    altitude : ndarray
        Geometric altitude above mean sea level [m].
    pressure : ndarray
        Static pressure [Pa].
    density : ndarray
        Mass density [kg/m^3].
    temperature : ndarray
        Kinetic temperature T [K]; what a gas-surface model needs as ``T_i``.
    molecular_temperature : ndarray
        Molecular-scale temperature ``T_M = T M0/M`` [K] (eq. 40).
    molar_mass : ndarray
        Mean molar mass M [kg/kmol] (numerically g/mol).
    speed_of_sound : ndarray
        ``sqrt(gamma R T)`` with ``R = 8314.32/M`` [m/s].
    viscosity : ndarray
        Dynamic viscosity by Sutherland's law (41) at the kinetic temperature [Pa s].
    prandtl : ndarray
        Prandtl number ``mu c_p / k_T`` (42)-(44).
    mean_free_path : ndarray
        Mean free path (45) [m].
    model : str
        Which model produced the state: ``"seed"``, ``"exponential"`` or ``"nrlmsis"``.
    species_density : dict or None
        Number density [1/m^3] of each species of ``SPECIES_MOLAR_MASS`` (NRLMSIS only;
        None for the one mean gas of the other models).

    Notes
    -----
    Viscosity, conductivity, ``gamma = 1.4`` and the collision diameter are
    the seed's laws for air.  Like the seed, they are applied at every
    altitude; above about 150 km, where atomic oxygen dominates, the Prandtl
    number and speed of sound are indicative only (the free-molecular models
    need density, kinetic temperature and molecule mass, which stay valid).
    """

    altitude: NDArray[np.float64]
    pressure: NDArray[np.float64]
    density: NDArray[np.float64]
    temperature: NDArray[np.float64]
    molecular_temperature: NDArray[np.float64]
    molar_mass: NDArray[np.float64]
    speed_of_sound: NDArray[np.float64]
    viscosity: NDArray[np.float64]
    prandtl: NDArray[np.float64]
    mean_free_path: NDArray[np.float64]
    model: str = "seed"
    # Left out of equality and hashing: the totals above already tell states apart.
    species_density: dict[str, NDArray[np.float64]] | None = field(default=None, compare=False)

    @property
    def molecule_mass(self) -> NDArray[np.float64]:
        """Mean mass of one molecule ``m = M / (1000 N_a)`` [kg]."""
        return self.molar_mass / (1000.0 * AVOGADRO)

    @property
    def gas_constant(self) -> NDArray[np.float64]:
        """Specific gas constant of the local mixture ``8314.32/M`` [J/(kg K)]."""
        return UNIVERSAL_GAS_CONSTANT / self.molar_mass

def validate_altitude(altitude_m: ArrayLike) -> NDArray[np.float64]:
    """Return altitudes as a float array, or raise naming ``altitude``."""
    try:
        h = np.asarray(altitude_m, dtype=float)
    except (TypeError, ValueError):
        raise DisturbError(
            f"altitude must be a number or array of numbers in metres, got {altitude_m!r}"
        ) from None
    bad = ~np.isfinite(h) | (h < 0.0) | (h > MAX_ALTITUDE_M)
    if np.any(bad):
        first = h[bad].flat[0]
        raise DisturbError(
            f"altitude must be finite and within [0, {MAX_ALTITUDE_M:.0f}] m, got {float(first):g} m"
        )
    return h


def _thermal_conductivity(t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Thermal conductivity of air, empirical law (44) [W/(m K)]."""
    return 2.64638e-3 * t**1.5 / (t + 245.4 * 10.0 ** (-12.0 / t))


def build_state(
    h: NDArray[np.float64],
    pressure: NDArray[np.float64],
    density: NDArray[np.float64],
    temperature: NDArray[np.float64],
    molar_mass: NDArray[np.float64],
    model: str,
) -> AtmosphereState:
    """Derive the aerothermal quantities (section 3.2 of seed 000) from p, rho, T, M."""
    r = UNIVERSAL_GAS_CONSTANT / molar_mass
    t_m = temperature * M0 / molar_mass
    speed_of_sound = np.sqrt(GAMMA * r * temperature)
    # Transport properties depend on the gas's real (kinetic) temperature.
    viscosity = SUTHERLAND_BETA * temperature**1.5 / (temperature + SUTHERLAND_S_K)
    c_p = r * GAMMA / (GAMMA - 1.0)
    prandtl = viscosity * c_p / _thermal_conductivity(temperature)
    fields = [h, pressure, density, temperature, t_m, molar_mass, speed_of_sound,
              viscosity, prandtl, mean_free_path(density, molar_mass)]
    shape = np.shape(h)
    fields = [scalarise(np.broadcast_to(np.asarray(f, dtype=float), shape).copy()) for f in fields]
    return AtmosphereState(*fields, model=model)
