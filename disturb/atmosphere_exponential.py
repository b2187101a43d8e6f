"""The exponential atmosphere ``rho = rho0 exp(-h/H)`` (seed 000, eq. 48), and fits of it.

The default constants are those of the seed's Example 9.2.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arrays import positive, scalarise
from .atmosphere_seed import R0, standard_atmosphere
from .atmosphere_state import M0, AtmosphereState, build_state, validate_altitude
from .constants import STANDARD_GRAVITY
from .errors import DisturbError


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
    h = validate_altitude(altitude_m)
    rho0 = float(positive(rho0, "rho0", "kg/m^3"))
    scale_height = float(positive(scale_height, "scale_height", "m"))
    return scalarise(rho0 * np.exp(-h / scale_height))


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
    t = np.full(h.shape, STANDARD_GRAVITY * float(scale_height) / R0)
    m = np.full(h.shape, M0)
    return build_state(h, rho * R0 * t, rho, t, m, model="exponential")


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
    lo, hi = validate_altitude([h_min, h_max])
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
