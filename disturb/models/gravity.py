"""Gravity-gradient torque (seed 001, chapter 2).

The torque on a rigid body in the field of a point mass, to first order in
(body size / orbit radius), about the centre of mass:

    T = (3 mu / R^3) v x (J v)                                                    (2.18)

with ``v`` the unit local vertical in body axes and ``J`` the inertia matrix about the
centre of mass in the same axes. ``T`` is quadratic in ``v``, so the zenith and the nadir
give the same torque; it is always perpendicular to ``v`` and vanishes for spherical
inertia. In principal axes it reduces to (2.19) and peaks at ``3 mu/(2 R^3)|I_i - I_j|``
(2.22) when ``v`` lies at 45 degrees between principal axes i and j.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import DisturbError
from ..constants import EARTH_GM


def gravity_gradient_torque(
    nadir_or_zenith_body: ArrayLike,
    radius_m: ArrayLike,
    inertia: ArrayLike,
    mu: float = EARTH_GM,
) -> NDArray[np.float64]:
    """Gravity-gradient torque about the centre of mass, eq. (2.18).

    Parameters
    ----------
    nadir_or_zenith_body : array_like, shape (..., 3)
        Unit local vertical in body axes: the direction from the Earth's centre to the
        spacecraft (zenith, the seed's ``v^s``) or its opposite (nadir); the sign does not
        matter. Must be unit length to 1e-6.
    radius_m : array_like, m
        Distance from the Earth's centre to the centre of mass; a scalar or an array that
        broadcasts against ``nadir_or_zenith_body.shape[:-1]``.
    inertia : array_like, shape (3, 3), kg m^2
        Inertia matrix ``J = int (r.r I - r r^T) dm`` (2.11) about the centre of mass in
        body axes (products of inertia enter with a minus sign off the diagonal).
    mu : float, m^3/s^2
        Gravitational parameter of the central body.

    Returns
    -------
    ndarray, shape broadcast(nadir_or_zenith_body.shape[:-1], radius_m.shape) + (3,), N m
        Torque in body axes, about the centre of mass.

    Raises
    ------
    ValueError
        If the vertical is not a unit vector, the radius is not positive, or the inertia
        matrix is not a symmetric 3x3 matrix.
    """
    v = np.asarray(nadir_or_zenith_body, dtype=float)
    if v.ndim == 0 or v.shape[-1] != 3:
        raise DisturbError(f"nadir_or_zenith_body: expected unit 3-vectors (shape (..., 3)), got shape {v.shape}")
    if not np.all(np.abs(np.linalg.norm(v, axis=-1) - 1.0) <= 1e-6):
        raise DisturbError("nadir_or_zenith_body: expected unit vectors (|v| = 1 to 1e-6)")
    radius = np.asarray(radius_m, dtype=float)
    if not np.all(radius > 0.0) or not np.all(np.isfinite(radius)):
        raise DisturbError("radius_m: expected a finite orbit radius > 0 m")
    j = np.asarray(inertia, dtype=float)
    if j.shape != (3, 3) or not np.all(np.isfinite(j)):
        raise DisturbError(f"inertia: expected a finite 3x3 matrix in kg m^2, got shape {j.shape}")
    if not np.allclose(j, j.T, rtol=0.0, atol=1e-9 * np.abs(j).max()):
        raise DisturbError("inertia: expected a symmetric matrix")
    gain = 3.0 * mu / radius**3
    return gain[..., None] * np.cross(v, v @ j.T)
