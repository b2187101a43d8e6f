"""Atmosphere models for the disturbance computations.

Three density models, all returning an :class:`AtmosphereState`:

``seed``
    The seeds' 21-layer standard atmosphere (Tewari ch. 9, seed 000, Table 1):
    USSA 1976 below 86 km and the molecular-scale temperature profile of the
    USSA 1962 above, linear in geometric altitude in every layer (eq. 8),
    hydrostatic pressure from eqs. (34)/(38), density from (39).
``exponential``
    ``rho = rho0 exp(-h/H)`` (eq. 48), with the seed's Example 9.2 constants.
``nrlmsis``
    NRLMSIS 2.x through ``pymsis``, driven by explicitly given F10.7, F10.7a and Ap.

On top of a state, :func:`disturb.flow.flow_parameters` gives the vehicle-dependent
numbers (Mach, Knudsen, Reynolds, molecular speed ratio, flow regime), and
:func:`disturb.plots.plot_profile` draws a profile.

Units are SI throughout; molar masses are in kg/kmol (numerically g/mol), as in
the seed's Table 1.

The state and the air laws are in `atmosphere_state`, each model in its own module
(`atmosphere_seed`, `atmosphere_exponential`, `atmosphere_nrlmsis`); this module names them
and picks one by name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numpy.typing import ArrayLike

from .atmosphere_exponential import exponential_atmosphere, exponential_density, fit_exponential
from .atmosphere_nrlmsis import SPACE_WEATHER, SPECIES_MOLAR_MASS, check_space_weather, nrlmsis
from .atmosphere_seed import (BETA, LAYER_BASE_M, LAYER_LAPSE_K_PER_M, LAYER_MOLAR_MASS, LAYER_MOLECULAR_TEMPERATURE_K,
                              R0, SEA_LEVEL_PRESSURE_PA, TABLE_GAS_CONSTANT, layer_base_pressures, standard_atmosphere)
from .atmosphere_state import GAMMA, M0, MAX_ALTITUDE_M, AtmosphereState, validate_altitude
from .cli_choices import ATMOSPHERE_MODELS
from .errors import DisturbError

__all__ = [
    "BETA",
    "GAMMA",
    "LAYER_BASE_M",
    "LAYER_LAPSE_K_PER_M",
    "LAYER_MOLAR_MASS",
    "LAYER_MOLECULAR_TEMPERATURE_K",
    "MAX_ALTITUDE_M",
    "M0",
    "MODELS",
    "R0",
    "SEA_LEVEL_PRESSURE_PA",
    "SPACE_WEATHER",
    "SPECIES_MOLAR_MASS",
    "TABLE_GAS_CONSTANT",
    "AtmosphereState",
    "atmosphere",
    "check_space_weather",
    "exponential_atmosphere",
    "exponential_density",
    "fit_exponential",
    "layer_base_pressures",
    "nrlmsis",
    "standard_atmosphere",
    "validate_altitude",
]


MODELS: dict[str, Callable[..., AtmosphereState]] = dict(zip(ATMOSPHERE_MODELS, (standard_atmosphere, exponential_atmosphere, nrlmsis)))
"""Atmosphere models by name, as accepted by :func:`atmosphere`."""


def atmosphere(altitude_m: ArrayLike, model: str = "seed", **kwargs: Any) -> AtmosphereState:
    """Atmospheric state from the named model.

    Parameters
    ----------
    altitude_m : float or array_like
        Geometric altitude [m].
    model : {"seed", "exponential", "nrlmsis"}, default "seed"
        ``"seed"``: :func:`standard_atmosphere` (no options);
        ``"exponential"``: :func:`exponential_atmosphere` (``rho0``, ``scale_height``);
        ``"nrlmsis"``: :func:`nrlmsis` (``date``, ``latitude_deg``,
        ``longitude_deg``, ``f107``, ``f107a``, ``ap``, ``version``).
    **kwargs
        Passed to the model function.

    Returns
    -------
    AtmosphereState

    Raises
    ------
    ValueError
        For an unknown model name, or whatever the model rejects.
    """
    try:
        func = MODELS[model]
    except (KeyError, TypeError):
        raise DisturbError(
            f"model must be one of {', '.join(repr(k) for k in MODELS)}, got {model!r}"
        ) from None
    return func(altitude_m, **kwargs)
