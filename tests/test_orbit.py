"""Two-body orbits, frames, altitudes and the Sun ephemeris."""

from datetime import datetime, timedelta, timezone

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from disturb.constants import ASTRONOMICAL_UNIT, EARTH_EQUATORIAL_RADIUS, EARTH_FLATTENING, EARTH_GM, EARTH_ROTATION_RATE
from disturb.frames import altitude, geodetic, lvlh_frame, orbital_frame, relative_velocity, rot_x, rot_y, rot_z
from disturb.orbit import (Elements, circular_speed, mean_to_true_anomaly, period, propagate, solve_kepler,
                           true_to_mean_anomaly)
from disturb.sun import sun_declination, sun_distance_au, sun_position

def state_at_epoch(el: Elements) -> tuple[np.ndarray, np.ndarray]:
    """ECI position and velocity (3,) at the epoch of `el`."""
    r, v = propagate(el, 0.0)
    return r[0], v[0]


ECCENTRIC = Elements(a=EARTH_EQUATORIAL_RADIUS + 1200e3, e=0.1, i=np.deg2rad(51.6), raan=1.0, argp=2.0, nu=0.5)


# --------------------------------------------------------------------------- two-body


def test_geostationary_period_is_one_sidereal_day():
    """a = 42164.17 km gives the sidereal day 86164.09 s, to 1e-6 relative."""
    assert period(42164.17e3) == pytest.approx(86164.09, rel=1e-6)


def test_circular_state_has_circular_speed_and_returns_after_one_period():
    """400 km circular: |v| = sqrt(mu/r) = 7.67 km/s, v normal to r, back to start after T (1 mm)."""
    el = Elements.circular(400e3, i=np.deg2rad(97.0), raan=0.3, nu=1.0)
    r, v = state_at_epoch(el)
    assert np.linalg.norm(r) == pytest.approx(EARTH_EQUATORIAL_RADIUS + 400e3, rel=1e-15)
    assert np.linalg.norm(v) == pytest.approx(circular_speed(EARTH_EQUATORIAL_RADIUS + 400e3), rel=1e-14)
    assert circular_speed(EARTH_EQUATORIAL_RADIUS + 400e3) == pytest.approx(7668.6, abs=0.1)
    assert abs(r @ v) <= 1e-12 * np.linalg.norm(r) * np.linalg.norm(v)
    r1, v1 = propagate(el, [period(el.a)])
    np.testing.assert_allclose(r1[0], r, rtol=0.0, atol=1e-3)
    np.testing.assert_allclose(v1[0], v, rtol=0.0, atol=1e-6)


def test_energy_and_angular_momentum_conserved_over_ten_orbits():
    """e = 0.1: specific energy and angular momentum vector constant to 1e-9 relative over 10 orbits."""
    t = np.linspace(0.0, 10.0 * period(ECCENTRIC.a), 20001)
    r, v = propagate(ECCENTRIC, t)
    energy = 0.5 * np.einsum("ni,ni->n", v, v) - EARTH_GM / np.linalg.norm(r, axis=1)
    h = np.cross(r, v)
    assert np.abs(energy / (-EARTH_GM / (2.0 * ECCENTRIC.a)) - 1.0).max() <= 1e-9
    np.testing.assert_allclose(h, np.broadcast_to(h[0], h.shape), rtol=0.0, atol=1e-9 * np.linalg.norm(h[0]))
    radius = np.linalg.norm(r, axis=1)
    assert radius.min() == pytest.approx(ECCENTRIC.a * 0.9, rel=1e-6)
    assert radius.max() == pytest.approx(ECCENTRIC.a * 1.1, rel=1e-6)


def test_propagation_solves_the_equations_of_motion():
    """Kepler propagation agrees with a numerical integration of r'' = -mu r/|r|^3 to 1 cm over 2 orbits."""
    r0, v0 = state_at_epoch(ECCENTRIC)
    t = np.linspace(0.0, 2.0 * period(ECCENTRIC.a), 50)

    def rhs(_, y):
        return np.concatenate([y[3:], -EARTH_GM * y[:3] / np.linalg.norm(y[:3]) ** 3])

    sol = solve_ivp(rhs, (0.0, t[-1]), np.concatenate([r0, v0]), t_eval=t, method="DOP853", rtol=1e-13, atol=1e-6)
    r, _ = propagate(ECCENTRIC, t)
    assert np.abs(sol.y[:3].T - r).max() <= 1e-2


@pytest.mark.parametrize("e", [0.0, 0.1, 0.5, 0.9, 0.99])
def test_kepler_solver_round_trip(e):
    """E - e sin E = M to 1e-12 rad over +-2 revolutions; nu -> M -> nu to 1e-10 rad."""
    m = np.linspace(-4.0 * np.pi, 4.0 * np.pi, 4001)
    ecc = solve_kepler(m, e)
    assert np.abs(ecc - e * np.sin(ecc) - m).max() <= 1e-12
    nu = np.linspace(-np.pi + 1e-6, np.pi, 2001)
    back = mean_to_true_anomaly(true_to_mean_anomaly(nu, e), e)
    assert np.abs(back - nu).max() <= 1e-10


# --------------------------------------------------------------------------- frames


def test_elementary_rotations_follow_the_seed():
    """(1.3)-(1.5) are frame rotations: rotating the frame by +90 deg about z sees x_old on -y_new."""
    np.testing.assert_allclose(rot_z(np.pi / 2) @ [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(rot_x(np.pi / 2) @ [0.0, 1.0, 0.0], [0.0, 0.0, -1.0], atol=1e-15)
    np.testing.assert_allclose(rot_y(np.pi / 2) @ [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], atol=1e-15)
    assert rot_x(np.zeros(5)).shape == (5, 3, 3)


def test_orbital_frame_axes_and_relation_to_1_12():
    """x^o radial, y^o along r x v, right-handed; equals rot_x(90 deg) @ (1.12), to 1e-12."""
    t = np.linspace(0.0, period(ECCENTRIC.a), 37)
    r, v = propagate(ECCENTRIC, t)
    a = orbital_frame(r, v)
    np.testing.assert_allclose(a @ np.swapaxes(a, 1, 2), np.broadcast_to(np.eye(3), a.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(a), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", a, r)[:, 0], np.linalg.norm(r, axis=1), rtol=1e-12)
    h = np.cross(r, v)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", a, h)[:, 1], np.linalg.norm(h, axis=1), rtol=1e-12)

    m = true_to_mean_anomaly(ECCENTRIC.nu, ECCENTRIC.e) + np.sqrt(EARTH_GM / ECCENTRIC.a**3) * t
    nu = mean_to_true_anomaly(m, ECCENTRIC.e)
    seed = rot_z(ECCENTRIC.argp + nu) @ rot_x(ECCENTRIC.i) @ rot_z(ECCENTRIC.raan)
    np.testing.assert_allclose(a, rot_x(np.pi / 2) @ seed, atol=1e-12)


def test_lvlh_frame_is_nadir_pointing_with_x_along_velocity():
    """Circular orbit: z = -r/|r|, x = v/|v|, y = -orbit normal, to 1e-12."""
    t = np.linspace(0.0, 6000.0, 25)
    r, v = propagate(Elements.circular(500e3, i=1.0, raan=2.0), t)
    a = lvlh_frame(r, v)
    np.testing.assert_allclose(a[:, 2], -r / np.linalg.norm(r, axis=1, keepdims=True), atol=1e-12)
    np.testing.assert_allclose(a[:, 0], v / np.linalg.norm(v, axis=1, keepdims=True), atol=1e-12)
    h = np.cross(r, v)
    np.testing.assert_allclose(a[:, 1], -h / np.linalg.norm(h, axis=1, keepdims=True), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(a), 1.0, atol=1e-12)


def test_relative_velocity_of_an_equatorial_prograde_orbit():
    """Equatorial prograde circular orbit: the air moves with omega r, |v_rel| = v - omega r (1e-9)."""
    el = Elements.circular(300e3)
    r, v = state_at_epoch(el)
    v_rel = relative_velocity(r, v)
    assert np.linalg.norm(v_rel) == pytest.approx(np.linalg.norm(v) - EARTH_ROTATION_RATE * el.a, rel=1e-12)
    polar = Elements.circular(300e3, i=np.pi / 2)
    r, v = state_at_epoch(polar)
    # Over the equator of a polar orbit the air crosses the track at omega r.
    cross = relative_velocity(r, v) - v
    assert np.linalg.norm(cross) == pytest.approx(EARTH_ROTATION_RATE * polar.a, rel=1e-12)
    assert abs(cross @ v) <= 1e-9 * np.linalg.norm(cross) * np.linalg.norm(v)


def test_spherical_and_geodetic_altitude():
    """|r| - R_E over the sphere; WGS84 height round trip to 1 mm; over the pole h = |z| - b."""
    assert altitude([EARTH_EQUATORIAL_RADIUS + 400e3, 0.0, 0.0]) == pytest.approx(400e3, abs=1e-9)
    a, e2 = EARTH_EQUATORIAL_RADIUS, EARTH_FLATTENING * (2.0 - EARTH_FLATTENING)
    lat = np.deg2rad(np.linspace(-90.0, 90.0, 19))
    for h in (0.0, 400e3, 36000e3):
        n = a / np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
        r = np.stack([(n + h) * np.cos(lat), np.zeros_like(lat), (n * (1.0 - e2) + h) * np.sin(lat)], axis=1)
        np.testing.assert_allclose(geodetic(r)[0], h, atol=1e-3)
    b = a * (1.0 - EARTH_FLATTENING)
    assert geodetic([0.0, 0.0, b + 500e3])[0] == pytest.approx(500e3, abs=1e-3)


# --------------------------------------------------------------------------- Sun


def test_sun_declination_at_the_june_2026_solstice():
    """2026-06-21 08:24 UTC: declination = +23.44 deg (the obliquity) within 0.05 deg."""
    dec = np.rad2deg(sun_declination(datetime(2026, 6, 21, 8, 24)))
    assert dec == pytest.approx(23.44, abs=0.05)


def test_sun_declination_at_the_march_2026_equinox():
    """2026-03-20 14:46 UTC: declination 0 within 0.05 deg; the Sun is at the vernal point (+x)."""
    epoch = datetime(2026, 3, 20, 14, 46, tzinfo=timezone.utc)
    assert np.rad2deg(sun_declination(epoch)) == pytest.approx(0.0, abs=0.05)
    s = sun_position(epoch)
    assert np.rad2deg(np.arctan2(s[1], s[0])) == pytest.approx(0.0, abs=0.05)


def test_sun_distance_near_aphelion_and_perihelion():
    """2026-07-06: 1.0167 AU within 0.1 %; 2026-01-03: 0.9833 AU within 0.1 %; |r| consistent."""
    epochs = np.array(["2026-07-06T00:00", "2026-01-03T00:00"], dtype="datetime64[m]")
    dist = sun_distance_au(epochs)
    assert dist[0] == pytest.approx(1.0167, rel=1e-3)
    assert dist[1] == pytest.approx(0.9833, rel=1e-3)
    np.testing.assert_allclose(np.linalg.norm(sun_position(epochs), axis=1), dist * ASTRONOMICAL_UNIT, rtol=1e-15)


def test_sun_epochs_vectorise_and_accept_every_form():
    """datetime, aware datetime, datetime64 array and ISO string give the same vector (1e-9 relative)."""
    base = datetime(2026, 9, 1, 12, 0)
    many = np.datetime64("2026-09-01T12:00") + np.arange(3) * np.timedelta64(1, "h")
    vectors = sun_position(many)
    assert vectors.shape == (3, 3)
    for other in (base, base.replace(tzinfo=timezone.utc), "2026-09-01T12:00",
                  datetime(2026, 9, 1, 14, 0, tzinfo=timezone(timedelta(hours=2)))):
        np.testing.assert_allclose(sun_position(other), vectors[0], rtol=1e-9)
    np.testing.assert_allclose(sun_position([base, base + timedelta(hours=1)]), vectors[:2], rtol=1e-9)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("e", [1.0, 1.5, -0.1])
def test_eccentricity_outside_closed_orbits_is_rejected(e):
    with pytest.raises(ValueError, match="eccentricity"):
        Elements(a=EARTH_EQUATORIAL_RADIUS + 1000e3, e=e)


def test_perigee_below_the_surface_is_rejected():
    with pytest.raises(ValueError, match="perigee .* km below the Earth's surface"):
        Elements(a=EARTH_EQUATORIAL_RADIUS + 1000e3, e=0.2)
    with pytest.raises(ValueError, match="altitude"):
        Elements.circular(-10e3)


@pytest.mark.parametrize(
    "call,word",
    [
        (lambda: period(-1.0), "a"),
        (lambda: circular_speed(0.0), "r"),
        (lambda: orbital_frame([1.0, 0.0, 0.0], [2.0, 0.0, 0.0]), "angular momentum"),
        (lambda: lvlh_frame([0.0, 0.0, 0.0], [0.0, 1.0, 0.0]), "r"),
        (lambda: altitude([1.0, 2.0]), "r"),
        (lambda: sun_position("not a date"), "epoch"),
        (lambda: propagate(ECCENTRIC, [[0.0, 1.0]]), "t"),
    ],
)
def test_bad_input_names_the_parameter(call, word):
    with pytest.raises(ValueError, match=word):
        call()
