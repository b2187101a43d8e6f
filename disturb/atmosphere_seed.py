"""The seeds' 21-layer standard atmosphere (Tewari ch. 9, seed 000, Table 1): the ``seed`` model.

USSA 1976 below 86 km and the molecular-scale temperature profile of the USSA 1962 above,
linear in geometric altitude in every layer (eq. 8), hydrostatic pressure from eqs. (34)/(38),
density from (39).

Gas-constant pairing
--------------------
Table 1 lists a column ``R = 8314.32/M`` next to the *molecular-scale*
temperature ``T_M``.  ``R`` belongs to the kinetic temperature ``T = T_M M/M0``
(eq. 40), so pairing ``R`` with ``T_M`` counts the drop in molar mass twice and
overestimates the density above 86 km (about 1.9x at 400 km, 7x at 700 km).
This module uses the consistent pairing ``R0 = 8314.32/M0`` with ``T_M`` in
(34), (38) and (39); equivalently ``8314.32/M`` with the kinetic ``T``.

What the seed model is (and is not)
-----------------------------------
Above 86 km the table is the USSA 1962 thermosphere, whose exospheric
temperature is about 1500 K, against 1000 K in the USSA 1976.  Integrated
consistently it reproduces the USSA 1976 to 0.3 % below 50 km, 0.7 % at 86 km
and 5 % at 100 and 150 km (up to 30 % denser around 120 km), but it is 1.5x
denser at 200 km, 2.7x at 400 km and 6.4x at 700 km (a hotter, more extended thermosphere, not a coding error: a direct
numerical integration of the hydrostatic equation gives the same numbers).  For
orbital drag in a given epoch use ``nrlmsis``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .atmosphere_state import M0, AtmosphereState, build_state, validate_altitude
from .constants import EARTH_MEAN_RADIUS, STANDARD_GRAVITY, UNIVERSAL_GAS_CONSTANT

# Model parameters (seed 000; kept at the seed's values so results can be checked against
# its equations digit by digit).
BETA: float = 2.0 / EARTH_MEAN_RADIUS
"""Linear gravity-decay coefficient beta = 2/r0 of eq. (21) [1/m]."""
R0: float = UNIVERSAL_GAS_CONSTANT / M0
"""Gas constant paired with the molecular-scale temperature [J/(kg K)]."""
SEA_LEVEL_PRESSURE_PA: float = 101325.0

LAYER_BASE_M: NDArray[np.float64] = 1.0e3 * np.array(
    [0.0, 11.0191, 20.0631, 32.1619, 47.3501, 51.4125, 71.8020, 86.0, 100.0, 110.0,
     120.0, 150.0, 160.0, 170.0, 190.0, 230.0, 300.0, 400.0, 500.0, 600.0, 700.0]
)
LAYER_MOLECULAR_TEMPERATURE_K: NDArray[np.float64] = np.array(
    [288.15, 216.65, 216.65, 228.65, 270.65, 270.65, 214.65, 186.946, 210.65, 260.65,
     360.65, 960.65, 1110.65, 1210.65, 1350.65, 1550.65, 1830.65, 2160.65, 2420.65,
     2590.65, 2700.65]
)
LAYER_LAPSE_K_PER_M: NDArray[np.float64] = 1.0e-3 * np.array(
    [-6.5, 0.0, 1.0, 2.8, 0.0, -2.8, -2.0, 1.693, 5.0, 10.0, 20.0, 15.0, 10.0, 7.0,
     5.0, 4.0, 3.3, 2.6, 1.7, 1.1, 0.0]
)
LAYER_MOLAR_MASS: NDArray[np.float64] = np.array(
    [28.9644] * 8
    + [28.88, 28.56, 28.07, 26.92, 26.66, 26.4, 25.85, 24.7, 22.66, 19.94, 17.94,
       16.84, 16.17]
)
TABLE_GAS_CONSTANT: NDArray[np.float64] = np.array(
    [287.0] * 6
    + [287.02, 287.02, 287.84, 291.06, 308.79, 311.80, 313.69, 321.57, 336.68,
       366.84, 416.88, 463.36, 493.63, 514.08, 514.08]
)
"""Table 1's ``R`` column [J/(kg K)], kept for reference only.

It is ``8314.32/M``, the gas constant of the *kinetic* temperature; the model
does not use it (see the module notes on the pairing)."""

_N_LAYERS = LAYER_BASE_M.size


def _log_pressure_ratio(
    layer: NDArray[np.intp], h: NDArray[np.float64], gas_constant: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``ln(p/p_i)`` inside ``layer`` at altitude ``h`` (eqs. 34 and 38).

    Written as a logarithm because the power law of (34) has exponents of order
    -20 to -200; adding logs keeps the 21-layer chain accurate to rounding.
    """
    h_i = LAYER_BASE_M[layer]
    t_i = LAYER_MOLECULAR_TEMPERATURE_K[layer]
    a = LAYER_LAPSE_K_PER_M[layer]
    r = gas_constant[layer]
    dh = h - h_i
    isothermal = a == 0.0
    # Dummy lapse rate in isothermal layers keeps (34) free of division by
    # zero; np.where then picks (38) there.
    a_safe = np.where(isothermal, 1.0, a)
    k = STANDARD_GRAVITY / (r * a_safe)
    gradient = -k * (1.0 + BETA * (t_i / a_safe - h_i)) * np.log1p(a_safe * dh / t_i) + k * BETA * dh
    isotherm = -(STANDARD_GRAVITY / (r * t_i)) * dh * (1.0 - 0.5 * BETA * (h + h_i))
    return np.where(isothermal, isotherm, gradient)


def _base_pressures(gas_constant: NDArray[np.float64]) -> NDArray[np.float64]:
    """Chain layer base pressures from ``p1 = 101325 Pa`` (each from the layer below)."""
    p = np.empty(_N_LAYERS)
    p[0] = SEA_LEVEL_PRESSURE_PA
    for i in range(_N_LAYERS - 1):
        ratio = _log_pressure_ratio(np.array(i), np.array(LAYER_BASE_M[i + 1]), gas_constant)
        p[i + 1] = p[i] * np.exp(ratio)
    return p


_CONSISTENT_R = np.full(_N_LAYERS, R0)
_BASE_PRESSURE_PA = _base_pressures(_CONSISTENT_R)


def layer_base_pressures() -> NDArray[np.float64]:
    """Pressure at the base of each of the 21 layers [Pa] (a copy).

    Returns
    -------
    ndarray, shape (21,)
        ``p_i`` chained from 101325 Pa with the consistent gas constant ``R0``.
    """
    return _BASE_PRESSURE_PA.copy()


def _layer_index(h: NDArray[np.float64]) -> NDArray[np.intp]:
    # A base altitude belongs to the layer it starts; the last layer continues upward.
    return np.clip(np.searchsorted(LAYER_BASE_M, h, side="right") - 1, 0, _N_LAYERS - 1)


def _seed_profile(
    h: NDArray[np.float64], gas_constant: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Pressure, molecular-scale temperature and density of the layered model.

    ``gas_constant`` (one value per layer) defaults to the consistent ``R0``;
    passing :data:`TABLE_GAS_CONSTANT` reproduces the naive pairing, which the
    tests and the comparison script use to show how far off it is.
    """
    if gas_constant is None:
        gas_constant, p_base = _CONSISTENT_R, _BASE_PRESSURE_PA
    else:
        gas_constant = np.asarray(gas_constant, dtype=float)
        p_base = _base_pressures(gas_constant)
    layer = _layer_index(h)
    t_m = LAYER_MOLECULAR_TEMPERATURE_K[layer] + LAYER_LAPSE_K_PER_M[layer] * (h - LAYER_BASE_M[layer])
    p = p_base[layer] * np.exp(_log_pressure_ratio(layer, h, gas_constant))
    rho = p / (gas_constant[layer] * t_m)
    return p, t_m, rho


def _seed_molar_mass(h: NDArray[np.float64]) -> NDArray[np.float64]:
    # Linear in altitude between Table 1 rows, constant above 700 km: the seed's
    # own program interpolates M this way, and it keeps the kinetic temperature
    # continuous (a per-layer constant M would make T jump by up to 1.7 % at
    # each base).  The density does not depend on this choice.
    return np.interp(h, LAYER_BASE_M, LAYER_MOLAR_MASS)


def standard_atmosphere(altitude_m: ArrayLike) -> AtmosphereState:
    """The seeds' 21-layer standard atmosphere (seed 000, Table 1).

    Temperature is linear in geometric altitude in each layer (8); pressure
    follows from hydrostatic equilibrium with ``g = g0 (1 - 2h/r0)`` by (34)
    or, in isothermal layers, (38), the base pressures chained from 101325 Pa;
    density by (39) with the consistent pairing ``R0 = 8314.32/M0`` and the
    molecular-scale temperature.  The kinetic temperature is ``T_M M/M0`` (40)
    with M linear in altitude between table rows.

    Parameters
    ----------
    altitude_m : float or array_like
        Geometric altitude above mean sea level [m], 0 to 2000 km; above
        700 km the last (isothermal) layer continues.

    Returns
    -------
    AtmosphereState
        Fields shaped like ``altitude_m``.

    Raises
    ------
    ValueError
        If an altitude is negative, above 2000 km or not finite.

    Notes
    -----
    Below 86 km the result is within 0.3 % of the USSA 1976 up to 50 km and
    0.7 % at 86 km; between 86 and 700 km it is the USSA 1962 thermosphere,
    which is denser than the USSA 1976 (up to 1.3x near 120 km, 1.5x at
    200 km, 2.7x at 400 km, 6.4x at 700 km).  The tabulated T_M
    jumps by 1.1 K at 71.8 km and 0.7 K at 86 km (the lower lapse rates are
    per geopotential kilometre but applied per geometric one); pressure is
    continuous there, density jumps by the same 0.4-0.5 %.
    """
    h = validate_altitude(altitude_m)
    p, t_m, rho = _seed_profile(h)
    m = _seed_molar_mass(h)
    return build_state(h, p, rho, t_m * m / M0, m, model="seed")
