"""`disturb.special.erfc` (Cody 1969) against the C library's erfc and closed forms."""

from __future__ import annotations

import math

import numpy as np

from disturb.special import erfc

# Cody's approximations are good to a few units in the last place: 1e-15 relative leaves ~4.
RTOL = 1e-15


def test_erfc_matches_the_c_library_over_minus_30_to_26_5():
    """Relative to erfc itself, also where it is tiny (x up to 26.5, erfc 1e-307): where 1 - erf keeps nothing."""
    x = np.concatenate([np.linspace(-30.0, 26.5, 565_001),
                        np.geomspace(1e-300, 26.5, 20_000), -np.geomspace(1e-300, 30.0, 20_000),
                        [0.46875, 0.46875 + 1e-16, -0.46875, -0.46875 - 1e-16, 4.0, 4.0 + 1e-15, 5.9, 26.5]])
    theirs = np.array([math.erfc(v) for v in x])
    assert np.all(np.abs(erfc(x) - theirs) <= RTOL * theirs)


def test_erfc_closed_forms():
    """erfc(x) + erfc(-x) = 2; erfc(x) = 1 - (2x/sqrt(pi))(1 - x^2/3) near 0 (1 - erfc keeps 1e-16 / x of it);
    0 from where it underflows, 2 at -inf; NaN kept; scalars stay scalars."""
    x = np.linspace(-30.0, 30.0, 6001)
    assert np.allclose(erfc(x) + erfc(-x), 2.0, rtol=0.0, atol=4e-16)
    small = np.geomspace(1e-5, 1e-3, 50)
    assert np.allclose(1.0 - erfc(small), 2.0 * small / np.sqrt(np.pi) * (1.0 - small**2 / 3.0), rtol=3e-11, atol=0.0)
    assert erfc(0.0) == 1.0 and erfc(27.0) == 0.0 and erfc(np.inf) == 0.0 and erfc(-np.inf) == 2.0
    assert np.isnan(erfc(np.nan))
    assert isinstance(erfc(0.5), float)
    assert erfc(np.array([[0.5]])).shape == (1, 1)
