"""Reference frames: elementary rotations, the orbital and LVLH frames, and the Earth's
shape and rotation (altitude, geodetic coordinates, the air's velocity, latitude and longitude).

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
    A sphere of radius ``EARTH_EQUATORIAL_RADIUS`` (the WGS84 equatorial radius) for altitude, perigee checks
    and shadows; :func:`geodetic` gives the WGS84 ellipsoidal height instead.
    Altitude over the sphere is up to 21.4 km below the geodetic altitude near the poles.

Units are SI: metres, seconds, radians.
"""

from __future__ import annotations

from datetime import datetime

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arrays import Float
from .constants import EARTH_EQUATORIAL_RADIUS, EARTH_FLATTENING, EARTH_ROTATION_RATE
from .epochs import julian_centuries
from .vectors import three_vectors, unit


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
    r = three_vectors(r, "r")
    v = three_vectors(v, "v")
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
    # The orbital frame's axes reversed and turned: z = -x^o (nadir), y = -y^o, x = y x z = -z^o.
    return -orbital_frame(r, v)[..., ::-1, :]


def altitude(r: ArrayLike) -> Float:
    """Altitude (m) over the spherical Earth of radius ``EARTH_EQUATORIAL_RADIUS``: ``|r| - EARTH_EQUATORIAL_RADIUS``.

    ``r`` is a position in any Earth-centred frame, shape (..., 3), in m.
    """
    return np.linalg.norm(three_vectors(r, "r"), axis=-1) - EARTH_EQUATORIAL_RADIUS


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
    r = three_vectors(r, "r")
    a = EARTH_EQUATORIAL_RADIUS
    e2 = EARTH_FLATTENING * (2.0 - EARTH_FLATTENING)
    b = a * (1.0 - EARTH_FLATTENING)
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


def relative_velocity(r: ArrayLike, v: ArrayLike, omega: float = EARTH_ROTATION_RATE) -> NDArray[np.float64]:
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
    r = three_vectors(r, "r")
    v = three_vectors(v, "v")
    wxr = np.stack([-omega * r[..., 1], omega * r[..., 0], np.zeros_like(r[..., 0])], -1)
    return v - wxr


def earth_rotation_angle(epoch: datetime | np.datetime64 | ArrayLike) -> NDArray[np.float64]:
    """Angle (rad, in [0, 2 pi)) from the ECI x axis to the Greenwich meridian at UTC ``epoch``.

    The IAU 2000 Earth rotation angle ``2 pi (0.7790572732640 + 1.00273781191135448 D)``,
    ``D`` days from J2000.0, with UTC for UT1 (under 0.9 s, 0.004 deg). Against the equinox
    of date it differs from sidereal time by the equation of the origins (about 0.36 deg
    in 2026), negligible for the longitude an atmosphere model needs.
    """
    days = julian_centuries(epoch) * 36525.0
    return 2.0 * np.pi * ((0.7790572732640 + 1.00273781191135448 * days) % 1.0)


def geocentric_latitude_longitude(r: ArrayLike, epoch: datetime | np.datetime64 | ArrayLike) -> tuple[Float, Float]:
    """Geocentric latitude and east longitude (degrees) of ECI positions ``r`` (m) at ``epoch``.

    ``epoch`` broadcasts against ``r.shape[:-1]``; longitude is in (-180, 180].
    """
    r = three_vectors(r, "r")
    lat = np.degrees(np.arctan2(r[..., 2], np.hypot(r[..., 0], r[..., 1])))
    lon = np.degrees(np.arctan2(r[..., 1], r[..., 0]) - earth_rotation_angle(epoch))
    return lat, (lon + 180.0) % 360.0 - 180.0
