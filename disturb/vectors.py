"""Unit vectors, checked: the one place a direction given by a user or an orbit is normalised."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DisturbError


def unit(vectors: ArrayLike, name: str) -> NDArray[np.float64]:
    """`vectors` (..., 3) normalised along the last axis.

    A zero, infinite or NaN vector is a `DisturbError` naming `name` (a flag, a key, or what
    the vector is), with the value when there is one vector.
    """
    v = np.asarray(vectors, dtype=float)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if v.ndim == 0 or v.shape[-1] != 3 or not np.all(np.isfinite(n)) or np.any(n == 0.0):
        shown = f" = {v.tolist()}" if v.ndim <= 1 else ""
        raise DisturbError(f"{name}{shown} must be finite, non-zero 3-vectors" if v.ndim > 1 else f"{name}{shown} must be a finite, non-zero 3-vector")
    return v / n
