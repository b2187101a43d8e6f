"""Two-body orbits: classical elements, Kepler's equation, propagation in ECI.

ECI, rotation matrices and the Earth's shape are as in `frames`; units are SI: metres,
seconds, radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arrays import Float
from .constants import EARTH_EQUATORIAL_RADIUS, EARTH_GM
from .errors import DisturbError
from .frames import rot_x, rot_z


def check_elements(a: float, e: float, e_name: str = "eccentricity", where: str = "orbital elements") -> None:
    """Raise unless ``a`` (m) and ``e`` describe a closed orbit whose perigee clears the Earth.

    The one orbit validation, for :class:`Elements` and the ``[orbit]`` section: the errors
    name ``e_name`` (the eccentricity as the caller spells it, e.g. ``orbit.e``) and ``where``.
    """
    if not 0.0 <= e < 1.0:
        raise DisturbError(f"{e_name} = {e:g}: expected 0 <= e < 1 (a closed orbit)")
    if a <= 0.0:
        raise DisturbError(f"{where}: semi-major axis {a:g} m: expected > 0 m")
    perigee = a * (1.0 - e) - EARTH_EQUATORIAL_RADIUS
    if perigee < 0.0:
        raise DisturbError(f"{where}: perigee {perigee / 1e3:.1f} km below the Earth's surface "
                           f"(a = {a / 1e3:.3f} km, e = {e:g}); expected a (1 - e) >= {EARTH_EQUATORIAL_RADIUS / 1e3:.3f} km")


@dataclass(frozen=True)
class Elements:
    """Classical (Keplerian) elements of a closed Earth orbit, in ECI.

    Attributes
    ----------
    a : float, m
        Semi-major axis.
    e : float
        Eccentricity, ``0 <= e < 1``.
    i : float, rad
        Inclination of the orbit plane to the equator.
    raan : float, rad
        Right ascension of the ascending node, from the ECI x axis.
    argp : float, rad
        Argument of perigee, from the ascending node in the direction of motion.
    nu : float, rad
        True anomaly at the epoch of the elements, from perigee.

    Raises
    ------
    ValueError
        For ``e`` outside [0, 1), non-positive ``a`` or a perigee below the spherical Earth.
    """

    a: float
    e: float
    i: float = 0.0
    raan: float = 0.0
    argp: float = 0.0
    nu: float = 0.0

    def __post_init__(self) -> None:
        values = (self.a, self.e, self.i, self.raan, self.argp, self.nu)
        if not all(np.isfinite(values)):
            raise DisturbError(f"orbital elements: expected finite values, got {values}")
        check_elements(self.a, self.e)

    @classmethod
    def circular(cls, altitude: float, i: float = 0.0, raan: float = 0.0, nu: float = 0.0) -> Elements:
        """Circular orbit at ``altitude`` (m) over the spherical Earth.

        ``nu`` is then the argument of latitude (angle from the ascending node); the argument
        of perigee is set to zero.
        """
        if not np.isfinite(altitude) or altitude < 0.0:
            raise DisturbError(f"altitude: expected a finite value >= 0 m, got {altitude}")
        return cls(a=EARTH_EQUATORIAL_RADIUS + altitude, e=0.0, i=i, raan=raan, argp=0.0, nu=nu)


def period(a: ArrayLike, mu: float = EARTH_GM) -> Float:
    """Orbital period ``2 pi sqrt(a^3/mu)`` in s, for semi-major axis ``a`` in m."""
    a = np.asarray(a, dtype=float)
    if np.any(~(a > 0.0)):
        raise DisturbError("a: expected a semi-major axis > 0 m")
    return 2.0 * np.pi * np.sqrt(a**3 / mu)


def circular_speed(r: ArrayLike, mu: float = EARTH_GM) -> Float:
    """Speed ``sqrt(mu/r)`` in m/s of a circular orbit of radius ``r`` in m."""
    r = np.asarray(r, dtype=float)
    if np.any(~(r > 0.0)):
        raise DisturbError("r: expected an orbit radius > 0 m")
    return np.sqrt(mu / r)


def solve_kepler(mean_anomaly: ArrayLike, e: float) -> NDArray[np.float64]:
    """Eccentric anomaly ``E`` solving Kepler's equation ``M = E - e sin E``.

    Vectorised Newton iteration from Danby's starting value ``M + 0.85 e sign(sin M)``,
    which converges for every ``M`` when ``0 <= e < 1``.

    Parameters
    ----------
    mean_anomaly : array_like, rad
        Mean anomaly ``M``, any shape, any number of revolutions.
    e : float
        Eccentricity, ``0 <= e < 1``.

    Returns
    -------
    ndarray, rad
        ``E`` with the same shape and the same number of whole revolutions as ``M``
        (``|E - e sin E - M|`` at the rounding level of ``M``).
    """
    if not 0.0 <= e < 1.0:
        raise DisturbError(f"eccentricity: expected 0 <= e < 1, got {e}")
    m = np.asarray(mean_anomaly, dtype=float)
    # Work on [-pi, pi] where the starting value is good, then restore the revolutions.
    turns = np.round(m / (2.0 * np.pi))
    mw = m - 2.0 * np.pi * turns
    ecc = mw + 0.85 * e * np.sign(np.sin(mw))
    for _ in range(50):
        step = (ecc - e * np.sin(ecc) - mw) / (1.0 - e * np.cos(ecc))
        ecc = ecc - step
        # Newton is quadratic: after a 1e-10 step the remaining error is below rounding.
        if np.all(np.abs(step) < 1e-10):
            break
    else:
        raise RuntimeError("solve_kepler: Newton iteration did not converge")
    return ecc + 2.0 * np.pi * turns


def mean_to_true_anomaly(mean_anomaly: ArrayLike, e: float) -> NDArray[np.float64]:
    """True anomaly (rad) from mean anomaly (rad); keeps the revolution count."""
    ecc = solve_kepler(mean_anomaly, e)
    # Half-angle form keeps the quadrant and the revolution of E.
    return 2.0 * np.arctan2(np.sqrt(1.0 + e) * np.sin(ecc / 2.0), np.sqrt(1.0 - e) * np.cos(ecc / 2.0))


def true_to_mean_anomaly(nu: ArrayLike, e: float) -> NDArray[np.float64]:
    """Mean anomaly (rad) from true anomaly (rad), in (-pi, pi] for ``nu`` in (-pi, pi]."""
    if not 0.0 <= e < 1.0:
        raise DisturbError(f"eccentricity: expected 0 <= e < 1, got {e}")
    nu = np.asarray(nu, dtype=float)
    ecc = 2.0 * np.arctan2(np.sqrt(1.0 - e) * np.sin(nu / 2.0), np.sqrt(1.0 + e) * np.cos(nu / 2.0))
    return ecc - e * np.sin(ecc)


def _perifocal_to_eci(el: Elements) -> NDArray[np.float64]:
    # ECI -> perifocal is R^z(argp) R^x(i) R^z(raan), eq. (1.12) with f = 0; transpose back.
    return (rot_z(el.argp) @ rot_x(el.i) @ rot_z(el.raan)).T


def _state_at(el: Elements, nu: NDArray[np.float64], mu: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    p = el.a * (1.0 - el.e**2)
    radius = p / (1.0 + el.e * np.cos(nu))
    zero = np.zeros_like(nu)
    r_pf = np.stack([radius * np.cos(nu), radius * np.sin(nu), zero], -1)
    v_pf = np.sqrt(mu / p) * np.stack([-np.sin(nu), el.e + np.cos(nu), zero], -1)
    q = _perifocal_to_eci(el)
    return r_pf @ q.T, v_pf @ q.T


def propagate(
    el: Elements, t: ArrayLike, mu: float = EARTH_GM
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two-body (Keplerian) ECI state at times ``t``.

    Parameters
    ----------
    el : Elements
        Orbit; ``el.nu`` holds at ``t = 0``.
    t : array_like, s
        Times since the epoch of ``el``, shape (n,) (a scalar gives n = 1).
    mu : float, m^3/s^2
        Gravitational parameter.

    Returns
    -------
    r, v : ndarray, shape (n, 3)
        ECI position (m) and velocity (m/s).
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise DisturbError("t: expected a 1-D array of finite times in s")
    mean_motion = np.sqrt(mu / el.a**3)
    m = true_to_mean_anomaly(el.nu, el.e) + mean_motion * t
    return _state_at(el, mean_to_true_anomaly(m, el.e), mu)
