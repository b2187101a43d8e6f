"""UTC epochs: the one parser of dates, and Julian centuries from J2000.0."""

from __future__ import annotations

from datetime import datetime, timezone

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DisturbError


def utc_datetime64(date: object, unit: str = "ns") -> NDArray[np.datetime64]:
    """UTC instants as datetime64: datetimes, datetime64 values, ISO 8601 strings, or arrays of them.

    The one parser of dates: naive datetimes and strings are UTC, aware ones and strings
    with an offset (or Z) are converted. Anything else, or NaT, is a `DisturbError`.
    """
    def one(d: object) -> np.datetime64:
        if isinstance(d, str):
            d = datetime.fromisoformat(d.strip())
        if isinstance(d, datetime) and d.tzinfo is not None:
            d = d.astimezone(timezone.utc).replace(tzinfo=None)
        return np.datetime64(d, unit)

    try:
        if np.asarray(date).dtype.kind == "M":
            # Already datetime64 (any unit): an object round trip would turn
            # nanosecond values into plain integers.
            out = np.asarray(date).astype(f"datetime64[{unit}]")
        else:
            arr = np.asarray(date, dtype=object)
            out = np.vectorize(one, otypes=[f"datetime64[{unit}]"])(arr) if arr.ndim else np.asarray(one(arr.item()))
    except (TypeError, ValueError):
        raise DisturbError(f"date {date!r}: expected an ISO 8601 UTC date and time (e.g. 2026-06-21T12:00:00), a datetime or a datetime64") from None
    if np.any(np.isnat(out)):
        raise DisturbError("date must not be NaT")
    return out


def julian_centuries(epoch: datetime | np.datetime64 | ArrayLike) -> NDArray[np.float64]:
    """Julian centuries of UTC from J2000.0 (2000-01-01 12:00, JD 2451545.0)."""
    try:
        stamps = np.asarray(utc_datetime64(epoch))
    except DisturbError:
        stamps = np.asarray(np.datetime64("NaT"))
    if stamps.size == 0 or np.any(np.isnat(stamps)):
        raise DisturbError(f"epoch: expected UTC datetime(s), numpy datetime64 or ISO strings, got {epoch!r}")
    seconds = (stamps - np.datetime64("2000-01-01T12:00:00", "ns")) / np.timedelta64(1, "s")
    return seconds / (86400.0 * 36525.0)
