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

On top of a state, :func:`flow_parameters` gives the vehicle-dependent numbers
(Mach, Knudsen, Reynolds, molecular speed ratio, flow regime).

Units are SI throughout; molar masses are in kg/kmol (numerically g/mol), as in
the seed's Table 1.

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

import datetime as _dt
import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DisturbError
from .files import atomic_path

__all__ = [
    "AVOGADRO",
    "BOLTZMANN",
    "EARTH_RADIUS_M",
    "G0",
    "GAMMA",
    "LAYER_BASE_M",
    "LAYER_LAPSE_K_PER_M",
    "LAYER_MOLAR_MASS",
    "LAYER_MOLECULAR_TEMPERATURE_K",
    "MAX_ALTITUDE_M",
    "M0",
    "MODELS",
    "R0",
    "R_UNIVERSAL",
    "TABLE_GAS_CONSTANT",
    "AtmosphereState",
    "FlowParameters",
    "atmosphere",
    "exponential_atmosphere",
    "exponential_density",
    "fit_exponential",
    "flow_parameters",
    "layer_base_pressures",
    "nrlmsis",
    "plot_profile",
    "standard_atmosphere",
]

# ---------------------------------------------------------------------------
# Constants (seed 000; kept at the seed's values so results can be checked
# against its equations digit by digit)
# ---------------------------------------------------------------------------
G0: float = 9.80665
"""Standard gravity at sea level [m/s^2]."""
EARTH_RADIUS_M: float = 6371.0e3
"""Mean Earth radius r0 used by the gravity law (20)-(21) [m]."""
BETA: float = 2.0 / EARTH_RADIUS_M
"""Linear gravity-decay coefficient beta = 2/r0 of eq. (21) [1/m]."""
R_UNIVERSAL: float = 8314.32
"""Universal gas constant [J/(kmol K)]."""
M0: float = 28.9644
"""Sea-level molar mass of air [kg/kmol]."""
R0: float = R_UNIVERSAL / M0
"""Gas constant paired with the molecular-scale temperature [J/(kg K)]."""
GAMMA: float = 1.4
"""Ratio of specific heats."""
AVOGADRO: float = 6.0220978e23
"""Avogadro's number as given in the seed (eq. 45) [1/mol]."""
BOLTZMANN: float = R_UNIVERSAL / (1000.0 * AVOGADRO)
"""Boltzmann constant derived from the seed's R and N_a [J/K].

It differs from CODATA (1.380649e-23) by 2e-5; deriving it keeps ``p = n k T``
and ``p = rho R T`` identical, so the speed ratio ``v sqrt(m/(2kT))`` equals
``v/sqrt(2 R0 T_M)`` to rounding."""
COLLISION_DIAMETER_M: float = 3.65e-10
"""Effective collision diameter of an air molecule (eq. 45) [m]."""
SEA_LEVEL_PRESSURE_PA: float = 101325.0
SUTHERLAND_BETA: float = 1.458e-6
SUTHERLAND_S_K: float = 110.4
MAX_ALTITUDE_M: float = 2000.0e3
"""Upper altitude limit [m].

The seed's USSA 1962 layers were defined to 2000 km.  Its linearised gravity
``g0 (1 - 2h/r0)`` is 8 % low at 1000 km and 36 % low at 2000 km and reaches
zero at r0/2 = 3186 km, beyond which eq. (38) would make pressure grow."""

# Knudsen-number limits of the flow regimes, item (f) of section 3.2.
KNUDSEN_FREE_MOLECULAR: float = 10.0
KNUDSEN_CONTINUUM: float = 0.01

# ---------------------------------------------------------------------------
# Table 1 of seed 000.  T is the molecular-scale temperature T_M.
# ---------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------
# Result types
# ---------------------------------------------------------------------------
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
        return R_UNIVERSAL / self.molar_mass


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
        ``"free-molecular"`` (Kn >= 10), ``"continuum"`` (Kn <= 0.01) or ``"transition"``.
    """

    mach: NDArray[np.float64]
    knudsen: NDArray[np.float64]
    reynolds: NDArray[np.float64]
    speed_ratio: NDArray[np.float64]
    dynamic_pressure: NDArray[np.float64]
    regime: Any


# ---------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------
def _validate_altitude(altitude_m: ArrayLike) -> NDArray[np.float64]:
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


def _positive(value: ArrayLike, name: str, unit: str) -> NDArray[np.float64]:
    """Return ``value`` as a float array, or raise naming ``name`` if not finite and > 0."""
    try:
        x = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DisturbError(f"{name} must be a positive number in {unit}, got {value!r}") from None
    bad = ~np.isfinite(x) | (x <= 0.0)
    if np.any(bad):
        raise DisturbError(
            f"{name} must be finite and > 0 {unit}, got {float(x[bad].flat[0]):g}"
        )
    return x


def _scalarise(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Turn 0-d arrays into NumPy scalars so scalar input gives scalar output."""
    return x[()] if np.ndim(x) == 0 else x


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
    k = G0 / (r * a_safe)
    gradient = -k * (1.0 + BETA * (t_i / a_safe - h_i)) * np.log1p(a_safe * dh / t_i) + k * BETA * dh
    isotherm = -(G0 / (r * t_i)) * dh * (1.0 - 0.5 * BETA * (h + h_i))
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


def _thermal_conductivity(t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Thermal conductivity of air, empirical law (44) [W/(m K)]."""
    return 2.64638e-3 * t**1.5 / (t + 245.4 * 10.0 ** (-12.0 / t))


def _build_state(
    h: NDArray[np.float64],
    pressure: NDArray[np.float64],
    density: NDArray[np.float64],
    temperature: NDArray[np.float64],
    molar_mass: NDArray[np.float64],
    model: str,
) -> AtmosphereState:
    """Derive the aerothermal quantities (section 3.2 of seed 000) from p, rho, T, M."""
    r = R_UNIVERSAL / molar_mass
    t_m = temperature * M0 / molar_mass
    speed_of_sound = np.sqrt(GAMMA * r * temperature)
    # Transport properties depend on the gas's real (kinetic) temperature.
    viscosity = SUTHERLAND_BETA * temperature**1.5 / (temperature + SUTHERLAND_S_K)
    c_p = r * GAMMA / (GAMMA - 1.0)
    prandtl = viscosity * c_p / _thermal_conductivity(temperature)
    # Eq. (45) wants the molar mass in kg/mol.
    mean_free_path = (molar_mass / 1000.0) / (
        np.sqrt(2.0) * np.pi * COLLISION_DIAMETER_M**2 * density * AVOGADRO
    )
    fields = [h, pressure, density, temperature, t_m, molar_mass, speed_of_sound,
              viscosity, prandtl, mean_free_path]
    shape = np.shape(h)
    fields = [_scalarise(np.broadcast_to(np.asarray(f, dtype=float), shape).copy()) for f in fields]
    return AtmosphereState(*fields, model=model)


# ---------------------------------------------------------------------------
# Public models
# ---------------------------------------------------------------------------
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
    h = _validate_altitude(altitude_m)
    p, t_m, rho = _seed_profile(h)
    m = _seed_molar_mass(h)
    return _build_state(h, p, rho, t_m * m / M0, m, model="seed")


def exponential_density(
    altitude_m: ArrayLike, rho0: float = 1.752, scale_height: float = 6700.0
) -> NDArray[np.float64]:
    """Exponential density ``rho0 exp(-h/H)`` (eq. 48).

    Parameters
    ----------
    altitude_m : float or array_like
        Geometric altitude [m], 0 to 2000 km.
    rho0 : float, default 1.752
        Base density [kg/m^3] (Example 9.2; not the sea-level density).
    scale_height : float, default 6700.0
        Scale height H [m] (Example 9.2).  The defaults fit the standard
        atmosphere well for 5-50 km only.

    Returns
    -------
    ndarray
        Density [kg/m^3], shaped like ``altitude_m``.

    Raises
    ------
    ValueError
        For a bad altitude, or ``rho0``/``scale_height`` not finite and positive.
    """
    h = _validate_altitude(altitude_m)
    rho0 = float(_positive(rho0, "rho0", "kg/m^3"))
    scale_height = float(_positive(scale_height, "scale_height", "m"))
    return _scalarise(rho0 * np.exp(-h / scale_height))


def exponential_atmosphere(
    altitude_m: ArrayLike, rho0: float = 1.752, scale_height: float = 6700.0
) -> AtmosphereState:
    """Full state of the exponential model (48), made thermodynamically consistent.

    The exponential law is the isothermal layer (47) with ``H = R0 T/g0``; the
    state therefore uses that one temperature, ``T = T_M = g0 H / R0`` (229 K
    for the default H), sea-level molar mass, and ``p = rho R0 T``.  Pressure
    and density thus obey the ideal-gas law and ``dp/dh = -rho g0`` exactly,
    which a mix with the standard model's temperature would not.

    Parameters
    ----------
    altitude_m : float or array_like
        Geometric altitude [m], 0 to 2000 km.
    rho0 : float, default 1.752
        Base density [kg/m^3].
    scale_height : float, default 6700.0
        Scale height [m].

    Returns
    -------
    AtmosphereState
        With ``model == "exponential"``.
    """
    rho = np.asarray(exponential_density(altitude_m, rho0, scale_height))
    h = np.asarray(altitude_m, dtype=float)
    t = np.full(h.shape, G0 * float(scale_height) / R0)
    m = np.full(h.shape, M0)
    return _build_state(h, rho * R0 * t, rho, t, m, model="exponential")


def fit_exponential(
    h_min: float,
    h_max: float,
    n: int = 200,
    density: Callable[[NDArray[np.float64]], ArrayLike] | None = None,
) -> tuple[float, float]:
    """Fit ``rho0`` and ``H`` of (48) to a density profile over an altitude range.

    Least squares on ``ln rho = ln rho0 - h/H`` (the log-linear form of 47) at
    ``n`` altitudes evenly spaced in ``[h_min, h_max]``.

    Parameters
    ----------
    h_min, h_max : float
        Altitude range [m], ``0 <= h_min < h_max <= 2000 km``.
    n : int, default 200
        Number of sample altitudes (at least 2).
    density : callable, optional
        ``density(h) -> rho`` [kg/m^3] for an array of altitudes; defaults to
        the seed standard atmosphere.

    Returns
    -------
    rho0 : float
        Base density [kg/m^3].
    scale_height : float
        Scale height H [m].

    Raises
    ------
    ValueError
        For a bad range, ``n < 2``, or a non-positive density sample.
    """
    lo, hi = _validate_altitude([h_min, h_max])
    if not lo < hi:
        raise DisturbError(f"h_min must be below h_max, got h_min={lo!r} m, h_max={hi!r} m")
    if int(n) != n or n < 2:
        raise DisturbError(f"n must be an integer >= 2, got {n!r}")
    h = np.linspace(lo, hi, int(n))
    rho = np.asarray(
        standard_atmosphere(h).density if density is None else density(h), dtype=float
    )
    if rho.shape != h.shape or np.any(~np.isfinite(rho) | (rho <= 0.0)):
        raise DisturbError("density must return finite, positive values, one per altitude")
    slope, intercept = np.polyfit(h, np.log(rho), 1)
    if slope >= 0.0:
        raise DisturbError("density does not decrease with altitude over the range; no scale height")
    return float(np.exp(intercept)), float(-1.0 / slope)


# Molar masses [kg/kmol] of the species pymsis returns, in its output column order (1-8).
SPECIES_MOLAR_MASS = {
    "N2": 28.0134,
    "O2": 31.9988,
    "O": 15.9994,
    "He": 4.002602,
    "H": 1.00794,
    "Ar": 39.948,
    "N": 14.0067,
    "anomalous_O": 15.9994,
}
_MSIS_SPECIES_MOLAR_MASS = dict(enumerate(SPECIES_MOLAR_MASS.values(), start=1))
# Column 9 (NO) is left out on purpose: MSIS's total mass density does not
# count it, and mixing it in would break rho = n m.  It is < 0.04 % by mass.


def _to_datetime64(date: Any) -> NDArray[np.datetime64]:
    """Dates as UTC datetime64[ms] for pymsis (`orbit.utc_datetime64`)."""
    from .orbit import utc_datetime64

    return utc_datetime64(date, "ms")


def nrlmsis(
    altitude_m: ArrayLike,
    date: Any = None,
    latitude_deg: ArrayLike | None = None,
    longitude_deg: ArrayLike | None = None,
    f107: ArrayLike | None = None,
    f107a: ArrayLike | None = None,
    ap: ArrayLike | None = None,
    *,
    version: float | str = 2.1,
) -> AtmosphereState:
    """NRLMSIS 2.x density, temperature and composition through ``pymsis``.

    Every input is required: with any space-weather index missing, ``pymsis``
    would try to download a space-weather file, which this tool never does.

    Parameters
    ----------
    altitude_m : float or array_like
        Altitude [m], 0 to 2000 km (passed to MSIS as geodetic height; MSIS is
        fitted to data up to about 1000 km).
    date : datetime, numpy.datetime64, ISO string, or array_like of these
        UTC epoch.  Aware datetimes are converted to UTC.
    latitude_deg, longitude_deg : float or array_like
        Geodetic latitude and longitude [deg].
    f107 : float or array_like
        Daily F10.7 solar flux of the previous day [sfu].
    f107a : float or array_like
        81-day centred average of F10.7 [sfu].
    ap : float or array_like
        Daily Ap index; or, with a trailing axis of length 7, the full MSIS
        Ap vector (daily, then 3-hourly values, used in storm-time mode).
    version : {2.1, 2.0, 0}, default 2.1
        MSIS version passed to ``pymsis.calculate``.

    Returns
    -------
    AtmosphereState
        ``density`` is MSIS's total mass density and ``temperature`` its
        temperature; ``molar_mass`` = density / total number density (the
        species MSIS counts in its mass density); ``pressure = n k T``;
        ``molecular_temperature = T M0/M``.  Other fields follow from T and M
        as for the seed model.  All inputs broadcast together.

    Raises
    ------
    ValueError
        If any of F10.7, F10.7a, Ap, date, latitude or longitude is missing,
        or an input is out of range.
    """
    missing = [name for name, value in (("f107", f107), ("f107a", f107a), ("ap", ap)) if value is None]
    if missing:
        raise DisturbError(
            f"nrlmsis needs {', '.join(missing)} given explicitly (F10.7, F10.7a and Ap have no "
            "defaults; pymsis would otherwise download space-weather files)"
        )
    for name, value in (("date", date), ("latitude_deg", latitude_deg), ("longitude_deg", longitude_deg)):
        if value is None:
            raise DisturbError(f"nrlmsis needs {name} given explicitly")
    h = _validate_altitude(altitude_m)
    lat = np.asarray(latitude_deg, dtype=float)
    lon = np.asarray(longitude_deg, dtype=float)
    if np.any(~np.isfinite(lat) | (np.abs(lat) > 90.0)):
        raise DisturbError("latitude_deg must be finite and within [-90, 90] deg")
    if np.any(~np.isfinite(lon)):
        raise DisturbError("longitude_deg must be finite")
    f107 = _positive(f107, "f107", "sfu")
    f107a = _positive(f107a, "f107a", "sfu")
    ap_arr = np.asarray(ap, dtype=float)
    if np.any(~np.isfinite(ap_arr) | (ap_arr < 0.0)):
        raise DisturbError("ap must be finite and >= 0")
    full_ap = ap_arr.ndim >= 1 and ap_arr.shape[-1] == 7
    dates = _to_datetime64(date)

    shape = np.broadcast_shapes(
        h.shape, dates.shape, lat.shape, lon.shape, f107.shape, f107a.shape,
        ap_arr.shape[:-1] if full_ap else ap_arr.shape,
    )
    count = int(np.prod(shape))
    flat = lambda x: np.broadcast_to(x, shape).reshape(count)  # noqa: E731
    aps = (np.broadcast_to(ap_arr, shape + (7,)) if full_ap
           else np.broadcast_to(ap_arr[..., None], shape + (7,))).reshape(count, 7)

    import pymsis  # deferred: the Fortran extension is only needed for this model

    # Equal-length inputs select pymsis's fly-through mode (one point per row,
    # no grid expansion), and explicit indices keep it offline.
    out = pymsis.calculate(
        flat(dates), flat(lon), flat(lat), flat(h) / 1000.0,
        flat(f107), flat(f107a), aps, version=version,
    )
    out = np.asarray(out, dtype=float).reshape(count, 11)
    rho = out[:, 0]
    n_total = np.nansum(out[:, list(_MSIS_SPECIES_MOLAR_MASS)], axis=1)
    t = out[:, 10]
    molar_mass = rho / n_total * AVOGADRO * 1000.0
    pressure = n_total * BOLTZMANN * t
    state = _build_state(
        h, pressure.reshape(shape), rho.reshape(shape), t.reshape(shape),
        molar_mass.reshape(shape), model="nrlmsis",
    )
    # MSIS gives NaN for a species it does not model at that height: none of it there.
    species = {name: _scalarise(np.nan_to_num(out[:, column]).reshape(shape))
               for column, name in enumerate(SPECIES_MOLAR_MASS, start=1)}
    return replace(state, species_density=species)


MODELS: dict[str, Callable[..., AtmosphereState]] = {
    "seed": standard_atmosphere,
    "exponential": exponential_atmosphere,
    "nrlmsis": nrlmsis,
}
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
    ValueError
        If ``speed`` or ``length`` is not finite and positive.
    """
    v = _positive(speed, "speed", "m/s")
    l_c = _positive(length, "length", "m")
    mach = v / state.speed_of_sound
    knudsen = state.mean_free_path / l_c
    reynolds = state.density * v * l_c / state.viscosity
    # Eq. (3.76) with the per-molecule mass and the kinetic temperature.
    speed_ratio = v * np.sqrt(state.molecule_mass / (2.0 * BOLTZMANN * state.temperature))
    dynamic_pressure = 0.5 * state.density * v**2
    knudsen, mach, reynolds, speed_ratio, dynamic_pressure = np.broadcast_arrays(
        knudsen, mach, reynolds, speed_ratio, dynamic_pressure
    )
    regime = np.where(
        knudsen >= KNUDSEN_FREE_MOLECULAR,
        "free-molecular",
        np.where(knudsen <= KNUDSEN_CONTINUUM, "continuum", "transition"),
    )
    return FlowParameters(
        mach=_scalarise(np.array(mach)),
        knudsen=_scalarise(np.array(knudsen)),
        reynolds=_scalarise(np.array(reynolds)),
        speed_ratio=_scalarise(np.array(speed_ratio)),
        dynamic_pressure=_scalarise(np.array(dynamic_pressure)),
        regime=str(regime) if regime.ndim == 0 else regime,
    )


def plot_profile(
    h_min_m: float = 0.0,
    h_max_m: float = 200.0e3,
    path: str | os.PathLike[str] = "atmosphere_profile.png",
    model: str = "seed",
    n: int = 500,
    dpi: int = 110,
    **model_kwargs: Any,
) -> Path:
    """Plot density, pressure and temperature versus altitude (Example 9.1).

    Density and pressure are on logarithmic axes; the temperature panel shows
    the kinetic and the molecular-scale temperature.  The PNG is written to a
    temporary file in the target folder and moved into place, so a reader
    never sees a half-written file.

    Parameters
    ----------
    h_min_m, h_max_m : float, default 0 and 200 km
        Altitude range [m].
    path : str or PathLike
        Output PNG path; its folder must exist.
    model : str, default "seed"
        Model name, as for :func:`atmosphere`.
    n : int, default 500
        Number of altitudes.
    dpi : int, default 110
        Resolution of the PNG.
    **model_kwargs
        Passed to the model (e.g. the NRLMSIS date and indices).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    lo, hi = _validate_altitude([h_min_m, h_max_m])
    if not lo < hi:
        raise DisturbError(f"h_min_m must be below h_max_m, got {lo!r} m and {hi!r} m")
    if int(n) != n or n < 2:
        raise DisturbError(f"n must be an integer >= 2, got {n!r}")
    target = Path(path)
    if not target.parent.is_dir():
        raise DisturbError(f"path folder does not exist: {target.parent}")
    h = np.linspace(lo, hi, int(n))
    state = atmosphere(h, model=model, **model_kwargs)

    # Figure without pyplot: no global backend switch, safe in threads; PNG
    # output goes through the Agg canvas.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax_rho, ax_p, ax_t = fig.subplots(1, 3, sharey=True)
    km = h / 1e3
    ax_rho.semilogx(state.density, km, color="tab:blue")
    ax_rho.set_xlabel("density [kg/m$^3$]")
    ax_rho.set_ylabel("geometric altitude [km]")
    ax_p.semilogx(state.pressure, km, color="tab:red")
    ax_p.set_xlabel("pressure [Pa]")
    ax_t.plot(state.temperature, km, color="tab:green", label="kinetic $T$")
    ax_t.plot(state.molecular_temperature, km, color="tab:orange", ls="--",
              label="molecular-scale $T_M$")
    ax_t.set_xlabel("temperature [K]")
    ax_t.legend(loc="best", fontsize="small")
    for ax in (ax_rho, ax_p, ax_t):
        ax.grid(True, which="both", alpha=0.3)
        ax.set_ylim(km[0], km[-1])
    fig.suptitle(f"Atmosphere profile ({model} model), {km[0]:g}-{km[-1]:g} km")

    with atomic_path(target) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return target
