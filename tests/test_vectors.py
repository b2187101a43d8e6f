"""`vectors.unit`, the one place a user's or an orbit's direction is normalised: unit to 1e-15, or one error naming it."""

from __future__ import annotations

import numpy as np
import pytest

from disturb.errors import DisturbError
from disturb.vectors import cross, unit


def test_unit_normalises_along_the_last_axis():
    v = np.random.default_rng(2).normal(size=(4, 5, 3)) * 1e3
    u = unit(v, "v")
    np.testing.assert_allclose(np.linalg.norm(u, axis=-1), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(u * np.linalg.norm(v, axis=-1, keepdims=True), v, rtol=1e-15)
    assert unit(np.zeros((0, 3)), "v").shape == (0, 3)


@pytest.mark.parametrize("bad", [[0.0, 0.0, 0.0], [np.nan, 1.0, 0.0], [np.inf, 0.0, 0.0], [1.0, 2.0], 3.0])
def test_a_zero_infinite_nan_or_misshapen_vector_names_the_key(bad):
    with pytest.raises(DisturbError, match=r"^--sun = .* must be a finite, non-zero 3-vector$"):
        unit(bad, "--sun")


def test_one_bad_vector_among_many_names_the_key():
    with pytest.raises(DisturbError, match=r"^flow direction must be finite, non-zero 3-vectors$"):
        unit([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]], "flow direction")


def test_cross_is_numpys_to_the_bit_under_broadcasting():
    """`cross` (the attitude totals' cross products) against `np.cross`: the same bits on broadcast shapes, the
    zeros' signs included, and a x b = -(b x a)."""
    rng = np.random.default_rng(5)
    for a_shape, b_shape in (((3,), (4, 5, 3)), ((7, 3), (7, 3)), ((2, 1, 3), (1, 6, 3)), ((0, 3), (0, 3))):
        a, b = rng.normal(size=a_shape) * 1e3, rng.normal(size=b_shape)
        out = cross(a, b)
        assert out.shape == np.cross(a, b).shape
        assert np.array_equal(out, np.cross(a, b))
        assert np.array_equal(np.signbit(cross(a, 0.0 * b)), np.signbit(np.cross(a, 0.0 * b)))
        np.testing.assert_array_equal(cross(b, a), -out)
