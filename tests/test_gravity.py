"""Gravity-gradient torque against the seed's closed forms (2.18)-(2.22)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from disturb.models.gravity import gravity_gradient_torque
from disturb.constants import EARTH_EQUATORIAL_RADIUS, EARTH_GM

RADIUS = EARTH_EQUATORIAL_RADIUS + 500e3
GAIN = 3.0 * EARTH_GM / RADIUS**3
MOMENTS = np.array([12.0, 30.0, 41.0])


def random_units(n: int, seed: int = 1) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.mark.parametrize("i,j", [(0, 1), (1, 2), (0, 2)])
def test_45_degree_maximum_matches_2_22(i, j):
    """At 45 deg between principal axes i and j the magnitude is 3 mu/(2R^3)|I_i - I_j| (2.22)."""
    v = np.zeros(3)
    v[i] = v[j] = np.sqrt(0.5)
    torque = gravity_gradient_torque(v, RADIUS, np.diag(MOMENTS))
    expected = 1.5 * EARTH_GM / RADIUS**3 * abs(MOMENTS[i] - MOMENTS[j])
    assert np.linalg.norm(torque) == pytest.approx(expected, rel=1e-12)


def test_45_degrees_is_the_maximum_over_the_plane():
    """Sweeping v in the x-y principal plane, the magnitude peaks at 45 deg (within 0.5 deg)."""
    alpha = np.deg2rad(np.linspace(0.0, 90.0, 181))
    v = np.stack([np.cos(alpha), -np.sin(alpha), np.zeros_like(alpha)], axis=1)  # (2.20)
    mag = np.linalg.norm(gravity_gradient_torque(v, RADIUS, np.diag(MOMENTS)), axis=1)
    assert np.rad2deg(alpha[np.argmax(mag)]) == pytest.approx(45.0, abs=0.5)


def test_cylinder_example_2_21_sign_restores_alignment():
    """(2.21): T_z = -(3mu/R^3) cos(a) sin(a) (I_y - I_x) for v = (cos a, -sin a, 0), to 1e-12."""
    alpha = 0.3
    j = np.diag([2.0, 9.0, 9.0])
    torque = gravity_gradient_torque([np.cos(alpha), -np.sin(alpha), 0.0], RADIUS, j)
    expected = -GAIN * np.cos(alpha) * np.sin(alpha) * (9.0 - 2.0)
    np.testing.assert_allclose(torque, [0.0, 0.0, expected], rtol=1e-12, atol=1e-20)


def test_zero_for_spherical_inertia():
    """Spherical inertia gives no torque in any direction (to 1e-12 of the gain times I)."""
    torque = gravity_gradient_torque(random_units(500), RADIUS, 7.0 * np.eye(3))
    assert np.abs(torque).max() <= 1e-12 * GAIN * 7.0


def test_torque_is_perpendicular_to_the_vertical_and_nadir_equals_zenith():
    """T . v = 0 (to 1e-12 relative) and T(-v) = T(v) exactly, for a general inertia."""
    rot = Rotation.from_euler("zyx", [0.4, -0.7, 1.1]).as_matrix()
    j = rot @ np.diag(MOMENTS) @ rot.T
    v = random_units(1000)
    torque = gravity_gradient_torque(v, RADIUS, j)
    scale = GAIN * MOMENTS.max()
    assert np.abs(np.einsum("ni,ni->n", torque, v)).max() <= 1e-12 * scale
    np.testing.assert_array_equal(gravity_gradient_torque(-v, RADIUS, j), torque)


def test_principal_axes_form_2_19_matches_general_form():
    """(2.19) written out component-wise equals (2.18) with a diagonal J, to 1e-13 relative."""
    v = random_units(1000, seed=7)
    jx, jy, jz = MOMENTS
    principal = GAIN * np.stack(
        [v[:, 1] * v[:, 2] * (jz - jy), v[:, 0] * v[:, 2] * (jx - jz), v[:, 0] * v[:, 1] * (jy - jx)], axis=1
    )
    general = gravity_gradient_torque(v, RADIUS, np.diag(MOMENTS))
    np.testing.assert_allclose(general, principal, rtol=0.0, atol=1e-13 * GAIN * MOMENTS.max())


def test_rotated_body_gives_rotated_torque():
    """Frame independence (2.16)-(2.18): T(A v, A J A^T) = A T(v, J), to 1e-12 relative."""
    a = Rotation.from_rotvec([0.3, -1.2, 0.5]).as_matrix()
    j = np.diag(MOMENTS)
    v = random_units(200, seed=3)
    lhs = gravity_gradient_torque(v @ a.T, RADIUS, a @ j @ a.T)
    rhs = gravity_gradient_torque(v, RADIUS, j) @ a.T
    np.testing.assert_allclose(lhs, rhs, rtol=0.0, atol=1e-12 * GAIN * MOMENTS.max())


def test_scales_as_inverse_cube_of_radius_and_broadcasts():
    """Doubling the radius divides the torque by 8; radii broadcast against directions."""
    v = random_units(4)
    radii = np.array([RADIUS, 2.0 * RADIUS, RADIUS, 2.0 * RADIUS])
    torque = gravity_gradient_torque(v, radii, np.diag(MOMENTS))
    single = gravity_gradient_torque(v, RADIUS, np.diag(MOMENTS))
    np.testing.assert_allclose(torque[1::2] * 8.0, single[1::2], rtol=1e-12)
    np.testing.assert_allclose(torque[::2], single[::2], rtol=1e-15)


@pytest.mark.parametrize(
    "v,radius,j,word",
    [
        ([1.0, 1.0, 0.0], RADIUS, np.eye(3), "nadir_or_zenith_body"),
        ([1.0, 0.0], RADIUS, np.eye(3), "nadir_or_zenith_body"),
        ([1.0, 0.0, 0.0], 0.0, np.eye(3), "radius_m"),
        ([1.0, 0.0, 0.0], RADIUS, np.eye(2), "inertia"),
        ([1.0, 0.0, 0.0], RADIUS, [[1, 2, 0], [0, 1, 0], [0, 0, 1]], "inertia"),
    ],
)
def test_bad_input_names_the_parameter(v, radius, j, word):
    with pytest.raises(ValueError, match=word):
        gravity_gradient_torque(v, radius, j)
