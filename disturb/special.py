"""The complementary error function in numpy, so the gas-surface models need no scipy.special (~0.3 s to
import).

W. J. Cody, "Rational Chebyshev approximations for the error function", Mathematics of
Computation 23 (1969) 631-637, with the coefficients of his CALERF routine (SPECFUN,
netlib): a rational function of x^2 for |x| <= 0.46875, and erfc(|x|) = exp(-x^2) R(|x|)
for 0.46875 < |x| <= 4 and exp(-x^2) (1/sqrt(pi) - R(1/x^2) / x^2) / |x| above, with
exp(-x^2) split as exp(-t^2) exp(-(|x| - t)(|x| + t)), t = |x| rounded down to 1/16, to
keep its relative accuracy. The gas-surface models take `1 + erf(x)` as `erfc(-x)`: on a lee face
(x < -6) `1 + erf(x)` rounds to 0 and its loads to nothing. Measured against the C library's
erfc (glibc, within an ulp) over [-30, 26.5]: within 9e-16 relative, 4 units in the last place,
where scipy's erfc strays by up to 6e-14 beyond x = 10 (tests/test_special.py checks 1e-15).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

_A = (3.16112374387056560e00, 1.13864154151050156e02, 3.77485237685302021e02, 3.20937758913846947e03,
      1.85777706184603153e-1)
_B = (2.36012909523441209e01, 2.44024637934444173e02, 1.28261652607737228e03, 2.84423683343917062e03)
_C = (5.64188496988670089e-1, 8.88314979438837594e00, 6.61191906371416295e01, 2.98635138197400131e02,
      8.81952221241769090e02, 1.71204761263407058e03, 2.05107837782607147e03, 1.23033935479799725e03,
      2.15311535474403846e-8)
_D = (1.57449261107098347e01, 1.17693950891312499e02, 5.37181101862009858e02, 1.62138957456669019e03,
      3.29079923573345963e03, 4.36261909014324716e03, 3.43936767414372164e03, 1.23033935480374942e03)
_P = (3.05326634961232344e-1, 3.60344899949804439e-1, 1.25781726111229246e-1, 1.60837851487422766e-2,
      6.58749161529837803e-4, 1.63153871373020978e-2)
_Q = (2.56852019228982242e00, 1.87295284992346725e00, 5.27905102951428412e-1, 6.05183413124413191e-2,
      2.33520497626869185e-3)
_ONE_OVER_SQRT_PI = 5.6418958354775628695e-1
# Cody's interval bounds; above _BIG erfc underflows.
_SMALL, _BIG = 0.46875, 26.543


def erfc(x: ArrayLike) -> NDArray[np.float64] | float:
    """Complementary error function `1 - erf(x)`, elementwise, to full relative precision where it is small
    (x > 0.5: `1 - erf` would keep none of it beyond x = 6, where `erfc(x) < 2e-17`)."""
    x = np.asarray(x, dtype=float)
    y = np.abs(x)
    small = y <= _SMALL
    tail = _erfc_above(y, small)
    out = np.where(x < 0.0, 2.0 - tail, tail)
    out[small] = 1.0 - np.copysign(_erf_small(y[small]), x[small])
    return float(out) if out.ndim == 0 else out


def _erf_small(y: np.ndarray) -> np.ndarray:
    """erf(y) for 0 <= y <= 0.46875 (Cody's first interval)."""
    num, den = _rational(y**2, _A, _B)
    return y * num / den


def _erfc_above(y: np.ndarray, small: np.ndarray) -> np.ndarray:
    """erfc(y) for y >= 0 outside `small` (y <= 0.46875, where it is left 0): Cody's second and third intervals,
    0 where it underflows, NaN kept."""
    out = np.zeros_like(y)
    middle = ~small & (y <= 4.0)
    z = y[middle]
    num, den = _rational(z, _C, _D)
    out[middle] = _gauss(z) * num / den
    large = (y > 4.0) & (y < _BIG)
    z = y[large]
    w = 1.0 / z**2
    num, den = _rational(w, _P, _Q)
    out[large] = _gauss(z) * (_ONE_OVER_SQRT_PI - w * num / den) / z
    out[np.isnan(y)] = np.nan
    return out


def _rational(z: np.ndarray, p: tuple, q: tuple) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of Cody's ratio of polynomials in `z`, evaluated as CALERF does
    (`p` has one coefficient more than `q`, its last the leading one; the denominator's leading
    coefficient is 1). Apart, so that each caller multiplies before dividing, as CALERF does."""
    n = len(q)
    num, den = p[n] * z, z
    for a, b in zip(p[: n - 1], q[: n - 1]):
        num, den = (num + a) * z, (den + b) * z
    return num + p[n - 1], den + q[n - 1]


def _gauss(y: np.ndarray) -> np.ndarray:
    """exp(-y^2) as exp(-t^2) exp(-(y - t)(y + t)), t = y rounded down to 1/16: no rounding error in t^2."""
    t = np.trunc(y * 16.0) / 16.0
    return np.exp(-t * t) * np.exp(-(y - t) * (y + t))
