"""Attitude laws over an orbit against their defining geometry (closed forms, to 1e-12)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from disturb import attitude
from disturb.errors import DisturbError
from disturb.attitude_laws import Inertial, Lvlh, SunPointing, Tabulated, directions, law
from disturb.constants import EARTH_EQUATORIAL_RADIUS, EARTH_ROTATION_RATE
from disturb.orbit import Elements, propagate
from disturb.sun import sun_position

EPOCH = np.datetime64("2026-06-21T00:00:00", "ns")


def state(i_deg=51.6, raan_deg=30.0, nu_deg=10.0, altitude=400e3, n=25, span=6000.0):
    el = Elements.circular(altitude, np.radians(i_deg), np.radians(raan_deg), np.radians(nu_deg))
    t = np.linspace(0.0, span, n)
    r, v = propagate(el, t)
    return t, r, v, sun_position(EPOCH + (t * 1e9).astype("timedelta64[ns]"))


def angle(a, b):
    """Angle between rows of a and b, rad, accurate near 0 and pi."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def test_lvlh_without_offset_is_the_attitude_reference_frame():
    """Circular orbit, no co-rotation: flow +x and nadir +z in body, to 1e-12 (disturb.attitude's reference)."""
    t, r, v, r_sun = state()
    dcm = Lvlh().dcm(t, r, v, r_sun)
    cases = directions(dcm, r, v, r_sun, corotating=False)
    np.testing.assert_allclose(cases.flow, np.tile([1.0, 0.0, 0.0], (len(t), 1)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(cases.nadir, np.tile([0.0, 0.0, 1.0], (len(t), 1)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("mij,mkj->mik", dcm, dcm), np.broadcast_to(np.eye(3), dcm.shape), atol=1e-12)


def test_lvlh_offset_follows_the_angle_of_attack_convention():
    """An aoa/aos offset puts the flow at d(alpha, beta) = (cos a cos b, sin b, sin a cos b) (docs/theory.md, Frames and conventions)."""
    a, b = np.radians(12.0), np.radians(-7.0)
    t, r, v, r_sun = state()
    cases = directions(Lvlh(attitude.from_angles(12.0, -7.0)).dcm(t, r, v, r_sun), r, v, r_sun, corotating=False)
    expected = [np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)]
    np.testing.assert_allclose(cases.flow, np.tile(expected, (len(t), 1)), rtol=0, atol=1e-12)


def test_corotating_atmosphere_turns_the_flow_cross_track():
    """Polar orbit at the node: the air moves east at omega R, so flow_y/flow_x = -omega R / v in LVLH."""
    el = Elements.circular(400e3, np.pi / 2)
    r, v = propagate(el, [0.0])
    cases = directions(Lvlh().dcm([0.0], r, v, r), r, v, r + [0.0, 0.0, 1e11])
    ratio = cases.flow[0, 1] / cases.flow[0, 0]
    assert ratio == pytest.approx(-EARTH_ROTATION_RATE * (EARTH_EQUATORIAL_RADIUS + 400e3) / np.linalg.norm(v[0]), rel=1e-12)
    assert abs(cases.flow[0, 2]) < 1e-12


def test_inertial_quaternion_convention():
    """A quaternion turning the ECI axes by +90 deg about z puts body x on ECI y: C (0,1,0) = (1,0,0)."""
    q = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]
    t, r, v, r_sun = state(n=5)
    dcm = Inertial(attitude.from_quaternion(q)).dcm(t, r, v, r_sun)
    np.testing.assert_allclose(dcm @ [0.0, 1.0, 0.0], np.tile([1.0, 0.0, 0.0], (5, 1)), atol=1e-15)


@pytest.mark.parametrize("align_to", ["north", "nadir", "velocity", "orbit-normal", np.array([0.3, -0.2, 0.9])])
def test_sun_pointing_puts_the_axis_on_the_sun(align_to):
    """Chosen axis on the Sun to 1e-12 rad; the second axis comes within |angle(a,b) - angle(sun,ref)| of the reference."""
    axis, second = np.array([0.2, -0.5, 0.8]), np.array([1.0, 0.3, 0.1])
    t, r, v, r_sun = state(n=40, span=20 * 86400.0)
    pointing = SunPointing(axis / np.linalg.norm(axis), second / np.linalg.norm(second), align_to)
    dcm = pointing.dcm(t, r, v, r_sun)
    sun = r_sun - r
    cases = directions(dcm, r, v, r_sun)
    assert angle(cases.sun, np.broadcast_to(axis, sun.shape)).max() < 1e-12
    ref = pointing.reference(r, v)
    second_eci = np.einsum("mji,j->mi", dcm, second)
    best = np.abs(angle(axis, second) - angle(sun, ref))
    np.testing.assert_allclose(angle(second_eci, ref), best, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(dcm), 1.0, atol=1e-12)


def test_sun_pointing_bad_axes_and_degenerate_reference():
    with pytest.raises(DisturbError, match="parallel"):
        SunPointing(np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -2.0]))
    t, r, v, r_sun = state(n=3)
    with pytest.raises(DisturbError, match="align-to"):
        SunPointing(align_to=np.array([1.0, 0.0, 0.0])).dcm(t, r, v, np.tile([1e11, 0.0, 0.0], (3, 1)) + r)
    with pytest.raises(DisturbError, match="align-to"):
        SunPointing(align_to="moon")


def test_tabulated_slerp_recovers_a_uniform_rotation(tmp_path):
    """Samples every 60 s of a constant-rate rotation: slerp between them is that rotation, to 1e-12."""
    rate, axis = np.radians(0.5), np.array([1.0, 2.0, -1.0]) / np.sqrt(6.0)
    exact = lambda t: Rotation.from_rotvec(np.outer(rate * np.asarray(t), axis))
    nodes = np.arange(0.0, 601.0, 60.0)
    quats = exact(nodes).as_quat(scalar_first=True)
    lines = ["# attitude from a simulator", "t,qw,qx,qy,qz"] + [",".join(repr(float(x)) for x in (t, *q)) for t, q in zip(nodes, quats)]
    path = tmp_path / "att.csv"
    path.write_text("\n".join(lines) + "\n")
    table = law(str(path))
    assert isinstance(table, Tabulated)
    t = np.linspace(0.0, 600.0, 77)
    dcm = table.dcm(t, None, None, None)
    np.testing.assert_allclose(dcm, np.swapaxes(exact(t).as_matrix(), -1, -2), rtol=0, atol=1e-12)
    with pytest.raises(DisturbError, match="covers t = 0 .. 600"):
        table.dcm([0.0, 601.0], None, None, None)


@pytest.mark.parametrize(
    "text, message",
    [
        ("t,qw,qx,qy,qz\n0,1,0,0,0\nten,1,0,0,0\n", ":3: expected 5 numbers"),
        ("0,1,0,0,0\n10,1,0,0\n", ":2: expected 5 finite numbers"),
        ("0,1,0,0,0\n10,0.9,0,0,0\n", ":2: quaternion '10,0.9,0,0,0' has norm 0.9"),
        ("0,1,0,0,0\n10,1,0,0,0\n5,1,0,0,0\n", "times must increase strictly"),
        ("t,qw,qx,qy,qz\n0,1,0,0,0\n", "at least 2 rows"),
    ],
)
def test_malformed_csv_is_a_one_line_error(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DisturbError, match=message) as err:
        law(str(path))
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_unknown_law_and_misplaced_options():
    with pytest.raises(DisturbError, match="expected lvlh, inertial, sun-pointing"):
        law("spin")
    with pytest.raises(DisturbError, match="sun-pointing only"):
        law("lvlh", axis=np.array([1.0, 0.0, 0.0]))
    with pytest.raises(DisturbError, match="lvlh and inertial only"):
        law("sun-pointing", np.eye(3))
