"""`vectors.unit`, the one place a user's or an orbit's direction is normalised: unit to 1e-15, or one error naming it."""

from __future__ import annotations

import numpy as np
import pytest

from disturb.errors import DisturbError
from disturb.vectors import unit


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
