"""The command line's attitude flags as plain values (`disturb.attitude`), without argparse."""

from __future__ import annotations

import numpy as np
import pytest

from disturb import attitude
from disturb.errors import DisturbError


def test_one_attitude_agrees_across_its_three_forms():
    """aoa 30 about body y equals the quaternion (cos 15, 0, sin 15, 0) and the Euler "ZYX:0,30,0" (pitch up 30)
    to 1e-15, and gives flow (cos 30, 0, sin 30)."""
    by_angles = attitude.one_attitude(aoa=30.0)
    h = np.radians(15.0)
    by_quat = attitude.one_attitude(quat=f"{float(np.cos(h))!r},0,{float(np.sin(h))!r},0")
    by_euler = attitude.one_attitude(euler="ZYX:0,30,0")
    np.testing.assert_allclose(by_quat, by_angles, atol=1e-15)
    np.testing.assert_allclose(by_euler, by_angles, atol=1e-15)
    np.testing.assert_allclose(attitude.flow_direction(by_angles), [np.cos(2 * h), 0.0, np.sin(2 * h)], atol=1e-15)


def test_case_directions_take_the_sun_flag_then_the_configured_sun_then_the_flow():
    dcm = attitude.one_attitude(aoa=10.0, aos=5.0)
    flow, sun, nadir = attitude.case_directions(dcm)
    np.testing.assert_array_equal(sun, flow)
    np.testing.assert_allclose(nadir, dcm[:, 2], atol=1e-15)
    _, sun, _ = attitude.case_directions(dcm, configured=np.array([0.0, 0.0, 2.0]))
    np.testing.assert_allclose(sun, [0.0, 0.0, 1.0], atol=1e-15)
    _, sun, _ = attitude.case_directions(dcm, sun="3,4,0", configured=np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(sun, [0.6, 0.8, 0.0], atol=1e-15)


def test_sweep_from_flags_names_the_flags_and_refuses_two_kinds():
    sweep, shown = attitude.sweep_from_flags(aoa="-10:10:5", aos="0")
    assert sweep.shape == (5, 1) and shown == "--aoa -10:10:5 --aos 0"
    sweep, shown = attitude.sweep_from_flags(sphere=90.0)
    assert sweep.dims == ("aoa", "aos") and shown == "--sphere 90.0"
    with pytest.raises(DisturbError, match="give one sweep"):
        attitude.sweep_from_flags(aoa="0", fibonacci=10)
    with pytest.raises(DisturbError, match="give one attitude"):
        attitude.view_grid(aoa="0", quat="1,0,0,0")
    with pytest.raises(DisturbError, match="--euler 'ZYX': expected SEQ:A,B,C"):
        attitude.one_attitude(euler="ZYX")
