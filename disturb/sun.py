"""The Sun seen from the Earth: its ECI position and distance, and the Earth's shadow on the spacecraft.

ECI is the mean equator and equinox of date (see `frames`); units are SI.
"""

from __future__ import annotations

from datetime import datetime
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arrays import Float
from .constants import ASTRONOMICAL_UNIT, EARTH_EQUATORIAL_RADIUS, SOLAR_RADIUS
from .epochs import julian_centuries
from .errors import DisturbError
from .vectors import three_vectors


def _sun_ecliptic(epoch: datetime | np.datetime64 | ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """Ecliptic longitude (rad), distance (AU) and mean obliquity (rad) of the Sun.

    The Astronomical Almanac's low-precision formulae (Vallado, Algorithm 29), about 0.01 deg
    over 1950-2050. They want TDB; UTC is used instead, a 69 s offset that moves the Sun
    by 0.0008 deg.
    """
    t = julian_centuries(epoch)
    mean_longitude = np.deg2rad((280.460 + 36000.771 * t) % 360.0)
    mean_anomaly = np.deg2rad((357.5291092 + 35999.05034 * t) % 360.0)
    longitude = mean_longitude + np.deg2rad(
        1.914666471 * np.sin(mean_anomaly) + 0.019994643 * np.sin(2.0 * mean_anomaly)
    )
    distance = 1.000140612 - 0.016708617 * np.cos(mean_anomaly) - 0.000139589 * np.cos(2.0 * mean_anomaly)
    obliquity = np.deg2rad(23.439291 - 0.0130042 * t)
    return longitude, distance, obliquity


def sun_position(epoch: datetime | np.datetime64 | ArrayLike) -> NDArray[np.float64]:
    """Geocentric Sun position in ECI (mean equator and equinox of date), m.

    Parameters
    ----------
    epoch : datetime, numpy.datetime64, ISO string or array of these
        UTC instant(s). A naive datetime is taken as UTC; an aware one is converted.

    Returns
    -------
    ndarray, shape (3,) for one epoch or (..., 3) for an array of epochs, m
        Vector from the Earth's centre to the Sun's centre; about 0.01 deg accurate
        (Astronomical Almanac low-precision formulae).
    """
    lam, dist, eps = _sun_ecliptic(epoch)
    rho = dist * ASTRONOMICAL_UNIT
    return np.stack([rho * np.cos(lam), rho * np.cos(eps) * np.sin(lam), rho * np.sin(eps) * np.sin(lam)], -1)


def sun_declination(epoch: datetime | np.datetime64 | ArrayLike) -> Float:
    """Declination of the Sun (rad, north positive, mean equator of date) at UTC ``epoch``."""
    lam, _, eps = _sun_ecliptic(epoch)
    return np.arcsin(np.sin(eps) * np.sin(lam))


def sun_distance_au(epoch: datetime | np.datetime64 | ArrayLike) -> Float:
    """Earth-Sun centre distance in AU at UTC ``epoch`` (the ``R/R0`` of seed eq. 4.4)."""
    return _sun_ecliptic(epoch)[1]


def shadow_fraction(
    r_sc: ArrayLike,
    r_sun: ArrayLike,
    model: Literal["cylindrical", "conical"] = "conical",
) -> Float:
    """Fraction of the solar flux that reaches the spacecraft past the Earth.

    Parameters
    ----------
    r_sc : array_like, shape (..., 3), m
        Spacecraft position from the Earth's centre (any Earth-centred frame).
    r_sun : array_like, shape (..., 3), m
        Sun position from the Earth's centre, same frame; broadcasts against ``r_sc``.
    model : {"cylindrical", "conical"}
        ``"cylindrical"``: shadow cylinder of radius ``EARTH_EQUATORIAL_RADIUS`` along the Earth-Sun line,
        fraction 0 inside and 1 outside. ``"conical"``: Sun disc of radius ``SOLAR_RADIUS`` and Earth
        disc as seen from the spacecraft (Montenbruck & Gill, Satellite Orbits, 3.4); the
        fraction is the visible share of the solar disc: 0 in the umbra, between 0 and 1 in
        the penumbra (overlap of two discs), ``1 - (b/a)^2`` in an antumbra.

    Returns
    -------
    ndarray or float, in [0, 1]
        1 in full Sun, 0 in the umbra. Multiplies the solar flux ``S`` of eq. (4.4).
    """
    r = three_vectors(r_sc, "r_sc")
    s = three_vectors(r_sun, "r_sun")
    if np.any(np.linalg.norm(s, axis=-1) == 0.0):
        raise DisturbError("r_sun: expected a non-zero Sun position vector")
    r, s = np.broadcast_arrays(r, s)
    rn = np.linalg.norm(r, axis=-1)
    if np.any(rn <= EARTH_EQUATORIAL_RADIUS):
        raise DisturbError(f"r_sc: expected positions outside the Earth (|r| > {EARTH_EQUATORIAL_RADIUS} m)")
    if model == "cylindrical":
        s_hat = s / np.linalg.norm(s, axis=-1, keepdims=True)
        along = np.sum(r * s_hat, axis=-1)
        across = np.linalg.norm(r - along[..., None] * s_hat, axis=-1)
        return np.where((along < 0.0) & (across < EARTH_EQUATORIAL_RADIUS), 0.0, 1.0)
    if model != "conical":
        raise DisturbError(f"model: expected 'cylindrical' or 'conical', got {model!r}")
    to_sun = s - r
    dn = np.linalg.norm(to_sun, axis=-1)
    a = np.arcsin(np.minimum(SOLAR_RADIUS / dn, 1.0))  # apparent radius of the Sun
    b = np.arcsin(EARTH_EQUATORIAL_RADIUS / rn)  # apparent radius of the Earth
    c = np.arccos(np.clip(-np.sum(r * to_sun, axis=-1) / (rn * dn), -1.0, 1.0))  # their separation
    # Partial overlap of the two discs; evaluated everywhere on guarded values, used only
    # where |a - b| < c < a + b.
    cs = np.where(c > 0.0, c, 1.0)
    x = (cs**2 + a**2 - b**2) / (2.0 * cs)
    y = np.sqrt(np.maximum(a**2 - x**2, 0.0))
    overlap = (
        a**2 * np.arccos(np.clip(x / a, -1.0, 1.0)) + b**2 * np.arccos(np.clip((cs - x) / b, -1.0, 1.0)) - cs * y
    )
    lit = 1.0 - overlap / (np.pi * a**2)
    lit = np.where(c <= a - b, 1.0 - (b / a) ** 2, lit)
    lit = np.where(c <= b - a, 0.0, lit)
    return np.clip(np.where(c >= a + b, 1.0, lit), 0.0, 1.0)
