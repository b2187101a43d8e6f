"""Array inputs of the gas models: a checked positive number, and scalar in, scalar out."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DisturbError

# What a scalar-in, scalar-out function returns: a NumPy scalar for a scalar, else an array.
Float = float | NDArray[np.float64]


def positive(value: ArrayLike, name: str, unit: str) -> NDArray[np.float64]:
    """Return ``value`` as a float array, or raise naming ``name`` if not finite and > 0."""
    try:
        x = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DisturbError(f"{name} must be a positive number in {unit}, got {value!r}") from None
    bad = ~np.isfinite(x) | (x <= 0.0)
    if np.any(bad):
        raise DisturbError(
            f"{name} must be finite and > 0 {unit}, got {float(x[bad].flat[0]):g}"
        )
    return x


def scalarise(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Turn 0-d arrays into NumPy scalars so scalar input gives scalar output."""
    return x[()] if np.ndim(x) == 0 else x
