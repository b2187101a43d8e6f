"""`disturb.special.erf` (Cody 1969) against scipy.special.erf and closed forms."""

from __future__ import annotations

import numpy as np
import scipy.special

from disturb.special import erf

# Cody's approximations are good to a few units in the last place: 1e-15 relative leaves ~4.
RTOL = 1e-15


def test_erf_matches_scipy_over_minus_30_to_30():
    x = np.concatenate([np.linspace(-30.0, 30.0, 600_001),
                        np.geomspace(1e-300, 30.0, 20_000), -np.geomspace(1e-300, 30.0, 20_000),
                        [0.46875, 0.46875 + 1e-16, 4.0, 4.0 + 1e-15, 5.9, 26.543, 26.6]])
    ours, theirs = erf(x), scipy.special.erf(x)
    assert np.all(np.abs(ours - theirs) <= RTOL * np.abs(theirs))


def test_erf_closed_forms():
    """Odd, erf(x) = 2x/sqrt(pi) (1 - x^2/3) for tiny x, 1 beyond 6, NaN kept, scalars stay scalars."""
    x = np.geomspace(1e-300, 1e-9, 50)
    assert np.allclose(erf(x), 2.0 * x / np.sqrt(np.pi), rtol=RTOL, atol=0.0)
    assert np.array_equal(erf(-x), -erf(x))
    assert erf(0.0) == 0.0 and erf(6.0) == 1.0 and erf(-np.inf) == -1.0 and np.isnan(erf(np.nan))
    assert isinstance(erf(0.5), float)
    assert erf(np.array([[0.5]])).shape == (1, 1)
