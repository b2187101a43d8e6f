"""Orbit state, reference frames, Sun ephemeris and Earth's shadow.

Frames and conventions
----------------------
ECI
    Geocentric inertial frame of the seed (1.3.1): x towards the vernal equinox, z towards
    the North pole. Two-body orbits are expressed in it; the Sun ephemeris gives the mean
    equator and equinox of date, which differs from J2000 by the precession since 2000
    (about 0.36 deg in 2026), negligible for disturbance torques.
Rotation matrices
    ``A`` maps the components of a vector in frame a to the components of the same vector in
    frame b: ``r_b = A @ r_a`` (seed 1.1). The elementary rotations :func:`rot_x`,
    :func:`rot_y`, :func:`rot_z` are the seed's (1.3)-(1.5).
Earth
    A sphere of radius ``R_EARTH`` (the WGS84 equatorial radius) for altitude, perigee checks
    and shadows; :func:`geodetic_altitude` gives the WGS84 ellipsoidal height instead.
    Altitude over the sphere is up to 21.4 km below the geodetic altitude near the poles.

Units are SI: metres, seconds, radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DisturbError
from .vectors import unit

MU_EARTH = 3.986004418e14
"""Earth's gravitational parameter, m^3/s^2 (EGM96/WGS84)."""
R_EARTH = 6378137.0
"""Earth's equatorial radius (WGS84), m; also the radius of the spherical Earth used here."""
OMEGA_EARTH = 7.2921159e-5
"""Earth's rotation rate about the ECI z axis, rad/s."""
AU = 149597870700.0
"""Astronomical unit, m (IAU 2012)."""
R_SUN = 6.957e8
"""Nominal solar radius, m (IAU 2015 B3)."""
WGS84_F = 1.0 / 298.257223563
"""WGS84 flattening."""

Float = float | NDArray[np.float64]


def _vectors(x: ArrayLike, name: str) -> NDArray[np.float64]:
    """Float array whose last axis has length 3, or a one-line error naming ``name``."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise DisturbError(f"{name}: expected 3-vectors (shape (..., 3)), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DisturbError(f"{name}: expected finite values")
    return a


# --------------------------------------------------------------------------- rotations


def rot_x(theta: ArrayLike) -> NDArray[np.float64]:
    """Frame rotation by ``theta`` about x, seed eq. (1.3).

    Parameters
    ----------
    theta : array_like, rad
        Rotation angle, positive right-handed about x; any shape ``s``.

    Returns
    -------
    ndarray, shape ``s + (3, 3)``
        Matrix taking components in the original frame to components in the rotated frame.
    """
    t = np.asarray(theta, dtype=float)
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(t), np.zeros_like(t)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, s], -1), np.stack([z, -s, c], -1)], -2)


def rot_y(theta: ArrayLike) -> NDArray[np.float64]:
    """Frame rotation by ``theta`` about y, seed eq. (1.4); conventions as :func:`rot_x`."""
    t = np.asarray(theta, dtype=float)
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(t), np.zeros_like(t)
    return np.stack([np.stack([c, z, -s], -1), np.stack([z, o, z], -1), np.stack([s, z, c], -1)], -2)


def rot_z(theta: ArrayLike) -> NDArray[np.float64]:
    """Frame rotation by ``theta`` about z, seed eq. (1.5); conventions as :func:`rot_x`."""
    t = np.asarray(theta, dtype=float)
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(t), np.zeros_like(t)
    return np.stack([np.stack([c, s, z], -1), np.stack([-s, c, z], -1), np.stack([z, z, o], -1)], -2)


# --------------------------------------------------------------------------- elements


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
        if not 0.0 <= self.e < 1.0:
            raise DisturbError(f"eccentricity: expected 0 <= e < 1 (closed orbit), got {self.e}")
        if self.a <= 0.0:
            raise DisturbError(f"semi-major axis: expected > 0 m, got {self.a}")
        perigee_altitude = self.a * (1.0 - self.e) - R_EARTH
        if perigee_altitude < 0.0:
            raise DisturbError(
                f"perigee altitude: expected >= 0 m above the Earth (R = {R_EARTH} m), "
                f"got {perigee_altitude:.1f} m"
            )

    @classmethod
    def circular(cls, altitude: float, i: float = 0.0, raan: float = 0.0, nu: float = 0.0) -> Elements:
        """Circular orbit at ``altitude`` (m) over the spherical Earth.

        ``nu`` is then the argument of latitude (angle from the ascending node); the argument
        of perigee is set to zero.
        """
        if not np.isfinite(altitude) or altitude < 0.0:
            raise DisturbError(f"altitude: expected a finite value >= 0 m, got {altitude}")
        return cls(a=R_EARTH + altitude, e=0.0, i=i, raan=raan, argp=0.0, nu=nu)


def period(a: ArrayLike, mu: float = MU_EARTH) -> Float:
    """Orbital period ``2 pi sqrt(a^3/mu)`` in s, for semi-major axis ``a`` in m."""
    a = np.asarray(a, dtype=float)
    if np.any(~(a > 0.0)):
        raise DisturbError("a: expected a semi-major axis > 0 m")
    return 2.0 * np.pi * np.sqrt(a**3 / mu)


def circular_speed(r: ArrayLike, mu: float = MU_EARTH) -> Float:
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


def elements_to_state(el: Elements, mu: float = MU_EARTH) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """ECI position (m) and velocity (m/s), each shape (3,), at the true anomaly ``el.nu``."""
    return _state_at(el, np.asarray(el.nu, dtype=float), mu)


def propagate(
    el: Elements, t: ArrayLike, mu: float = MU_EARTH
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


# --------------------------------------------------------------------------- frames


def orbital_frame(r: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """Rotation ECI -> the seed's geocentric orbital frame (section 1.3.2).

    Axes: ``x^o`` radial, from the Earth's centre through the spacecraft (zenith);
    ``y^o`` orbit normal, along the angular momentum ``r x v``; ``z^o = x^o x y^o``, which
    points against the along-track direction (``-v`` for a circular orbit).

    This is the frame the seed's text defines and docs/theory.md adopts. The seed's matrix
    (1.12), ``R^z(argp + nu) R^x(i) R^z(raan)``, instead puts the normal on z (axes radial,
    transverse, normal, as its remark that the frame turns about z^o once per orbit); the
    two are related by ``orbital_frame = rot_x(pi/2) @ (1.12)``.

    Parameters
    ----------
    r, v : array_like, shape (3,) or (n, 3)
        ECI position (m) and velocity (m/s).

    Returns
    -------
    ndarray, shape (3, 3) or (n, 3, 3)
        ``A`` with ``r_orbital = A @ r_eci``; its rows are the orbital axes in ECI.
    """
    r = _vectors(r, "r")
    v = _vectors(v, "v")
    x = unit(r, "r")
    y = unit(np.cross(r, v), "r x v (angular momentum)")
    return np.stack([x, y, np.cross(x, y)], axis=-2)


def lvlh_frame(r: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """Rotation ECI -> local-vertical local-horizontal frame (the usual attitude convention).

    Axes: ``z`` nadir (``-r/|r|``), ``y`` against the orbit normal (``-(r x v)/|r x v|``),
    ``x = y x z``, along the velocity for a circular orbit (in the orbit plane, normal to r).

    Parameters
    ----------
    r, v : array_like, shape (3,) or (n, 3)
        ECI position (m) and velocity (m/s).

    Returns
    -------
    ndarray, shape (3, 3) or (n, 3, 3)
        ``A`` with ``r_lvlh = A @ r_eci``; its rows are the LVLH axes in ECI.
    """
    r = _vectors(r, "r")
    v = _vectors(v, "v")
    z = -unit(r, "r")
    y = -unit(np.cross(r, v), "r x v (angular momentum)")
    return np.stack([np.cross(y, z), y, z], axis=-2)


def altitude(r: ArrayLike) -> Float:
    """Altitude (m) over the spherical Earth of radius ``R_EARTH``: ``|r| - R_EARTH``.

    ``r`` is a position in any Earth-centred frame, shape (..., 3), in m.
    """
    return np.linalg.norm(_vectors(r, "r"), axis=-1) - R_EARTH


def geodetic_altitude(r: ArrayLike) -> Float:
    """Height (m) above the WGS84 ellipsoid of Earth-centred positions `r` (m); see `geodetic`."""
    return geodetic(r)[0]


def geodetic(r: ArrayLike) -> tuple[Float, Float]:
    """Height (m) above the WGS84 ellipsoid and geodetic latitude (degrees), Heikkinen's closed form (exact, no iteration).

    Parameters
    ----------
    r : array_like, shape (..., 3), m
        Earth-centred position. ECI works as well as ECEF: the height does not depend on
        the rotation about the polar axis that separates them.

    Returns
    -------
    height : ndarray or float, m
        Ellipsoidal height; valid everywhere except within about 43 km of the Earth's centre.
    latitude : ndarray or float, degrees
        Geodetic latitude (the ellipsoid normal's), what NRLMSIS expects.
    """
    r = _vectors(r, "r")
    a = R_EARTH
    e2 = WGS84_F * (2.0 - WGS84_F)
    b = a * (1.0 - WGS84_F)
    p = np.hypot(r[..., 0], r[..., 1])
    z = r[..., 2]
    f = 54.0 * b**2 * z**2
    g = p**2 + (1.0 - e2) * z**2 - e2 * (a**2 - b**2)
    c = e2**2 * f * p**2 / g**3
    s = np.cbrt(1.0 + c + np.sqrt(c**2 + 2.0 * c))
    k = s + 1.0 + 1.0 / s
    pp = f / (3.0 * k**2 * g**2)
    q = np.sqrt(1.0 + 2.0 * e2**2 * pp)
    r0 = -pp * e2 * p / (1.0 + q) + np.sqrt(
        np.maximum(a**2 / 2.0 * (1.0 + 1.0 / q) - pp * (1.0 - e2) * z**2 / (q * (1.0 + q)) - pp * p**2 / 2.0, 0.0)
    )
    u = np.hypot(p - e2 * r0, z)
    w = np.sqrt((p - e2 * r0) ** 2 + (1.0 - e2) * z**2)
    z0 = b**2 * z / (a * w)
    latitude = np.degrees(np.arctan2(z + (a**2 - b**2) / b**2 * z0, p))
    return u * (1.0 - b**2 / (a * w)), latitude


def relative_velocity(r: ArrayLike, v: ArrayLike, omega: float = OMEGA_EARTH) -> NDArray[np.float64]:
    """Velocity relative to an atmosphere co-rotating with the Earth: ``v - omega z x r``.

    Parameters
    ----------
    r, v : array_like, shape (..., 3)
        ECI position (m) and inertial velocity (m/s).
    omega : float, rad/s
        Rotation rate of the atmosphere about the ECI z axis.

    Returns
    -------
    ndarray, shape (..., 3), m/s
        ECI components of the velocity of the spacecraft relative to the local air; its
        direction is the aerodynamic source direction ``d`` (docs/theory.md, Frames and conventions).
    """
    r = _vectors(r, "r")
    v = _vectors(v, "v")
    wxr = np.stack([-omega * r[..., 1], omega * r[..., 0], np.zeros_like(r[..., 0])], -1)
    return v - wxr


# --------------------------------------------------------------------------- Sun


def utc_datetime64(date: object, unit: str = "ns") -> NDArray[np.datetime64]:
    """UTC instants as datetime64: datetimes, datetime64 values, ISO 8601 strings, or arrays of them.

    The one parser of dates: naive datetimes and strings are UTC, aware ones and strings
    with an offset (or Z) are converted. Anything else, or NaT, is a `DisturbError`.
    """
    def one(d: object) -> np.datetime64:
        if isinstance(d, str):
            d = datetime.fromisoformat(d.strip())
        if isinstance(d, datetime) and d.tzinfo is not None:
            d = d.astimezone(timezone.utc).replace(tzinfo=None)
        return np.datetime64(d, unit)

    try:
        if np.asarray(date).dtype.kind == "M":
            # Already datetime64 (any unit): an object round trip would turn
            # nanosecond values into plain integers.
            out = np.asarray(date).astype(f"datetime64[{unit}]")
        else:
            arr = np.asarray(date, dtype=object)
            out = np.vectorize(one, otypes=[f"datetime64[{unit}]"])(arr) if arr.ndim else np.asarray(one(arr.item()))
    except (TypeError, ValueError):
        raise DisturbError(f"date {date!r}: expected an ISO 8601 UTC date and time (e.g. 2026-06-21T12:00:00), a datetime or a datetime64") from None
    if np.any(np.isnat(out)):
        raise DisturbError("date must not be NaT")
    return out


def _julian_centuries(epoch: datetime | np.datetime64 | ArrayLike) -> NDArray[np.float64]:
    """Julian centuries of UTC from J2000.0 (2000-01-01 12:00, JD 2451545.0)."""
    try:
        stamps = np.asarray(utc_datetime64(epoch))
    except DisturbError:
        stamps = np.asarray(np.datetime64("NaT"))
    if stamps.size == 0 or np.any(np.isnat(stamps)):
        raise DisturbError(f"epoch: expected UTC datetime(s), numpy datetime64 or ISO strings, got {epoch!r}")
    seconds = (stamps - np.datetime64("2000-01-01T12:00:00", "ns")) / np.timedelta64(1, "s")
    return seconds / (86400.0 * 36525.0)


def _sun_ecliptic(epoch: datetime | np.datetime64 | ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """Ecliptic longitude (rad), distance (AU) and mean obliquity (rad) of the Sun.

    The Astronomical Almanac's low-precision formulae (Vallado, Algorithm 29), about 0.01 deg
    over 1950-2050. They want TDB; UTC is used instead, a 69 s offset that moves the Sun
    by 0.0008 deg.
    """
    t = _julian_centuries(epoch)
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
    rho = dist * AU
    return np.stack([rho * np.cos(lam), rho * np.cos(eps) * np.sin(lam), rho * np.sin(eps) * np.sin(lam)], -1)


def sun_declination(epoch: datetime | np.datetime64 | ArrayLike) -> Float:
    """Declination of the Sun (rad, north positive, mean equator of date) at UTC ``epoch``."""
    lam, _, eps = _sun_ecliptic(epoch)
    return np.arcsin(np.sin(eps) * np.sin(lam))


def sun_distance_au(epoch: datetime | np.datetime64 | ArrayLike) -> Float:
    """Earth-Sun centre distance in AU at UTC ``epoch`` (the ``R/R0`` of seed eq. 4.4)."""
    return _sun_ecliptic(epoch)[1]


# --------------------------------------------------------------------------- eclipse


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
        ``"cylindrical"``: shadow cylinder of radius ``R_EARTH`` along the Earth-Sun line,
        fraction 0 inside and 1 outside. ``"conical"``: Sun disc of radius ``R_SUN`` and Earth
        disc as seen from the spacecraft (Montenbruck & Gill, Satellite Orbits, 3.4); the
        fraction is the visible share of the solar disc: 0 in the umbra, between 0 and 1 in
        the penumbra (overlap of two discs), ``1 - (b/a)^2`` in an antumbra.

    Returns
    -------
    ndarray or float, in [0, 1]
        1 in full Sun, 0 in the umbra. Multiplies the solar flux ``S`` of eq. (4.4).
    """
    r = _vectors(r_sc, "r_sc")
    s = _vectors(r_sun, "r_sun")
    if np.any(np.linalg.norm(s, axis=-1) == 0.0):
        raise DisturbError("r_sun: expected a non-zero Sun position vector")
    r, s = np.broadcast_arrays(r, s)
    rn = np.linalg.norm(r, axis=-1)
    if np.any(rn <= R_EARTH):
        raise DisturbError(f"r_sc: expected positions outside the Earth (|r| > {R_EARTH} m)")
    if model == "cylindrical":
        s_hat = s / np.linalg.norm(s, axis=-1, keepdims=True)
        along = np.sum(r * s_hat, axis=-1)
        across = np.linalg.norm(r - along[..., None] * s_hat, axis=-1)
        return np.where((along < 0.0) & (across < R_EARTH), 0.0, 1.0)
    if model != "conical":
        raise DisturbError(f"model: expected 'cylindrical' or 'conical', got {model!r}")
    to_sun = s - r
    dn = np.linalg.norm(to_sun, axis=-1)
    a = np.arcsin(np.minimum(R_SUN / dn, 1.0))  # apparent radius of the Sun
    b = np.arcsin(R_EARTH / rn)  # apparent radius of the Earth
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


# --------------------------------------------------------------------------- Earth rotation


def earth_rotation_angle(epoch: datetime | np.datetime64 | ArrayLike) -> NDArray[np.float64]:
    """Angle (rad, in [0, 2 pi)) from the ECI x axis to the Greenwich meridian at UTC ``epoch``.

    The IAU 2000 Earth rotation angle ``2 pi (0.7790572732640 + 1.00273781191135448 D)``,
    ``D`` days from J2000.0, with UTC for UT1 (under 0.9 s, 0.004 deg). Against the equinox
    of date it differs from sidereal time by the equation of the origins (about 0.36 deg
    in 2026), negligible for the longitude an atmosphere model needs.
    """
    days = _julian_centuries(epoch) * 36525.0
    return 2.0 * np.pi * ((0.7790572732640 + 1.00273781191135448 * days) % 1.0)


def geocentric_latitude_longitude(r: ArrayLike, epoch: datetime | np.datetime64 | ArrayLike) -> tuple[Float, Float]:
    """Geocentric latitude and east longitude (degrees) of ECI positions ``r`` (m) at ``epoch``.

    ``epoch`` broadcasts against ``r.shape[:-1]``; longitude is in (-180, 180].
    """
    r = _vectors(r, "r")
    lat = np.degrees(np.arctan2(r[..., 2], np.hypot(r[..., 0], r[..., 1])))
    lon = np.degrees(np.arctan2(r[..., 1], r[..., 0]) - earth_rotation_angle(epoch))
    return lat, (lon + 180.0) % 360.0 - 180.0
