"""Flow numbers of a gas around a body: mean free path, Knudsen, Mach and Reynolds numbers,
molecular speed ratio and flow regime (seed 000, section 3.2).

The one mean-free-path formula (45) and the one set of Knudsen limits of the regimes live
here; the atmosphere models call :func:`mean_free_path` for their states, and
:func:`flow_parameters` gives the vehicle-dependent numbers of a state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arrays import positive, scalarise
from .constants import AVOGADRO, BOLTZMANN

if TYPE_CHECKING:
    from .atmosphere_state import AtmosphereState

COLLISION_DIAMETER_M: float = 3.65e-10
"""Effective collision diameter of an air molecule (seed 000, eq. 45) [m]."""

# Knudsen-number limits of the flow regimes, item (f) of section 3.2.
KNUDSEN_FREE_MOLECULAR: float = 10.0
KNUDSEN_CONTINUUM: float = 0.01


def mean_free_path(density: ArrayLike, molar_mass: ArrayLike) -> NDArray[np.float64]:
    """Mean free path (45) [m] of a gas of ``density`` [kg/m^3] and ``molar_mass`` [g/mol].

    ``lambda = m / (sqrt(2) pi sigma^2 rho N_a)`` with ``m`` in kg/mol and the collision
    diameter ``sigma`` of air; infinite where the density is zero.
    """
    rho = np.asarray(density, dtype=float)
    with np.errstate(divide="ignore"):
        return (np.asarray(molar_mass, dtype=float) / 1000.0) / (
            np.sqrt(2.0) * np.pi * COLLISION_DIAMETER_M**2 * rho * AVOGADRO
        )


def regime(knudsen: ArrayLike) -> Any:
    """``"free-molecular"`` (Kn >= 10), ``"continuum"`` (Kn <= 0.01) or ``"transition"``.

    A str for a scalar Knudsen number, else an array of str.
    """
    kn = np.asarray(knudsen, dtype=float)
    names = np.where(
        kn >= KNUDSEN_FREE_MOLECULAR,
        "free-molecular",
        np.where(kn <= KNUDSEN_CONTINUUM, "continuum", "transition"),
    )
    return str(names) if names.ndim == 0 else names


@dataclass(frozen=True)
class FlowParameters:
    """Vehicle-dependent flow numbers for one state, speed and length.

    Attributes
    ----------
    mach : ndarray
        ``v / a_inf``.
    knudsen : ndarray
        ``lambda / l_c``.
    reynolds : ndarray
        ``rho v l_c / mu``.
    speed_ratio : ndarray
        Molecular speed ratio ``s = v sqrt(m/(2 k T))`` (seed 001, eq. 3.76),
        identically ``v / sqrt(2 R0 T_M)``.
    dynamic_pressure : ndarray
        ``rho v^2 / 2`` [Pa].
    regime : str or ndarray of str
        As :func:`regime` of the Knudsen number.
    """

    mach: NDArray[np.float64]
    knudsen: NDArray[np.float64]
    reynolds: NDArray[np.float64]
    speed_ratio: NDArray[np.float64]
    dynamic_pressure: NDArray[np.float64]
    regime: Any


def flow_parameters(state: AtmosphereState, speed: ArrayLike, length: ArrayLike) -> FlowParameters:
    """Mach, Knudsen and Reynolds numbers, speed ratio and regime for a vehicle.

    Parameters
    ----------
    state : AtmosphereState
        Free-stream state.
    speed : float or array_like
        Speed relative to the atmosphere [m/s], > 0; broadcasts with the state.
    length : float or array_like
        Characteristic length l_c [m], > 0.

    Returns
    -------
    FlowParameters
        ``regime`` is a str for scalar results, else an array of str.

    Raises
    ------
    DisturbError
        If ``speed`` or ``length`` is not finite and positive.
    """
    v = positive(speed, "speed", "m/s")
    l_c = positive(length, "length", "m")
    mach = v / state.speed_of_sound
    knudsen = state.mean_free_path / l_c
    reynolds = state.density * v * l_c / state.viscosity
    # Eq. (3.76) with the per-molecule mass and the kinetic temperature.
    speed_ratio = v * np.sqrt(state.molecule_mass / (2.0 * BOLTZMANN * state.temperature))
    dynamic_pressure = 0.5 * state.density * v**2
    knudsen, mach, reynolds, speed_ratio, dynamic_pressure = np.broadcast_arrays(
        knudsen, mach, reynolds, speed_ratio, dynamic_pressure
    )
    return FlowParameters(
        mach=scalarise(np.array(mach)),
        knudsen=scalarise(np.array(knudsen)),
        reynolds=scalarise(np.array(reynolds)),
        speed_ratio=scalarise(np.array(speed_ratio)),
        dynamic_pressure=scalarise(np.array(dynamic_pressure)),
        regime=regime(knudsen),
    )
