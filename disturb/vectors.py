"""Vectors, checked: 3-vectors, and the one place a direction given by a user or an orbit is normalised."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DisturbError


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """`np.cross(a, b)` of (..., 3) arrays, broadcast, to the bit: on the few vectors of an attitude's totals
    numpy's axis handling costs 30-60 us a call, these six products 5-15."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def three_vectors(x: ArrayLike, name: str) -> NDArray[np.float64]:
    """Float array whose last axis has length 3, or a one-line error naming ``name``."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise DisturbError(f"{name}: expected 3-vectors (shape (..., 3)), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DisturbError(f"{name}: expected finite values")
    return a


def unit(vectors: ArrayLike, name: str) -> NDArray[np.float64]:
    """`vectors` (..., 3) normalised along the last axis.

    A zero, infinite or NaN vector is a `DisturbError` naming `name` (a flag, a key, or what
    the vector is), with the value when there is one vector.
    """
    v = np.asarray(vectors, dtype=float)
    if v.ndim and v.shape[-1] == 3:
        n = np.sqrt((v * v).sum(axis=-1, keepdims=True))
        # No zero, infinite or NaN norm (NaN fails both tests) in two reductions: a call per attitude costs this.
        if n.size == 0 or (n.min() > 0.0 and n.max() < np.inf):
            return v / n
    shown = f" = {v.tolist()}" if v.ndim <= 1 else ""
    raise DisturbError(f"{name}{shown} must be finite, non-zero 3-vectors" if v.ndim > 1 else f"{name}{shown} must be a finite, non-zero 3-vector")


def parse_vector(text: str, n: int, flag: str) -> NDArray[np.float64]:
    """`n` finite numbers from the comma-separated `text` of `flag` (e.g. "--sun 1,0,0"), else a
    `DisturbError` naming the flag and the value."""
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) != n or not np.all(np.isfinite(values)):
        raise DisturbError(f"{flag} {text!r}: expected {n} comma-separated numbers")
    return np.array(values)


def parse_direction(text: str, flag: str) -> NDArray[np.float64]:
    """The unit 3-vector `text` of `flag` ("X,Y,Z"), checked by `parse_vector` and `unit`."""
    return unit(parse_vector(text, 3, flag), flag)
