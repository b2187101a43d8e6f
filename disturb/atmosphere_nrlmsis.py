"""NRLMSIS 2.x through ``pymsis``: density, temperature and composition for a date and place.

Driven by explicitly given F10.7, F10.7a and Ap (the one check of them is
:func:`check_space_weather`): disturb never downloads space-weather files.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .arrays import positive, scalarise
from .atmosphere_state import AtmosphereState, build_state, validate_altitude
from .constants import AVOGADRO, BOLTZMANN
from .epochs import utc_datetime64
from .errors import DisturbError


# Molar masses [kg/kmol] of the species pymsis returns, in its output column order (1-8).
SPECIES_MOLAR_MASS = {
    "N2": 28.0134,
    "O2": 31.9988,
    "O": 15.9994,
    "He": 4.002602,
    "H": 1.00794,
    "Ar": 39.948,
    "N": 14.0067,
    "anomalous_O": 15.9994,
}
_MSIS_SPECIES_MOLAR_MASS = dict(enumerate(SPECIES_MOLAR_MASS.values(), start=1))
# Column 9 (NO) is left out on purpose: MSIS's total mass density does not
# count it, and mixing it in would break rho = n m.  It is < 0.04 % by mass.


SPACE_WEATHER: tuple[str, ...] = ("f107", "f107a", "ap")
"""The NRLMSIS indices that have no default: F10.7 of the previous day, its 81-day mean, Ap."""


def check_space_weather(given: dict[str, Any], needed_by: str, prefix: str = "") -> None:
    """Raise unless every index of :data:`SPACE_WEATHER` in ``given`` is set (not None).

    The one check of the NRLMSIS indices, for the model, the configuration and the CLI:
    the error names ``needed_by`` (``"nrlmsis"``, a key, a flag) and each missing index as
    the caller spells it, ``prefix + name`` (``"environment.f107"``, ``"--f107"``).
    """
    missing = [prefix + name for name in SPACE_WEATHER if given.get(name) is None]
    if missing:
        raise DisturbError(
            f"{needed_by}: missing {', '.join(missing)}: F10.7, F10.7a and Ap must be given explicitly "
            "(they have no defaults, and disturb never downloads space-weather files)"
        )


def nrlmsis(
    altitude_m: ArrayLike,
    date: Any = None,
    latitude_deg: ArrayLike | None = None,
    longitude_deg: ArrayLike | None = None,
    f107: ArrayLike | None = None,
    f107a: ArrayLike | None = None,
    ap: ArrayLike | None = None,
    *,
    version: float | str = 2.1,
) -> AtmosphereState:
    """NRLMSIS 2.x density, temperature and composition through ``pymsis``.

    Every input is required: with any space-weather index missing, ``pymsis``
    would try to download a space-weather file, which this tool never does.

    Parameters
    ----------
    altitude_m : float or array_like
        Altitude [m], 0 to 2000 km (passed to MSIS as geodetic height; MSIS is
        fitted to data up to about 1000 km).
    date : datetime, numpy.datetime64, ISO string, or array_like of these
        UTC epoch.  Aware datetimes are converted to UTC.
    latitude_deg, longitude_deg : float or array_like
        Geodetic latitude and longitude [deg].
    f107 : float or array_like
        Daily F10.7 solar flux of the previous day [sfu].
    f107a : float or array_like
        81-day centred average of F10.7 [sfu].
    ap : float or array_like
        Daily Ap index; or, with a trailing axis of length 7, the full MSIS
        Ap vector (daily, then 3-hourly values, used in storm-time mode).
    version : {2.1, 2.0, 0}, default 2.1
        MSIS version passed to ``pymsis.calculate``.

    Returns
    -------
    AtmosphereState
        ``density`` is MSIS's total mass density and ``temperature`` its
        temperature; ``molar_mass`` = density / total number density (the
        species MSIS counts in its mass density); ``pressure = n k T``;
        ``molecular_temperature = T M0/M``.  Other fields follow from T and M
        as for the seed model.  All inputs broadcast together.

    Raises
    ------
    ValueError
        If any of F10.7, F10.7a, Ap, date, latitude or longitude is missing,
        or an input is out of range.
    """
    check_space_weather({"f107": f107, "f107a": f107a, "ap": ap}, "nrlmsis")
    for name, value in (("date", date), ("latitude_deg", latitude_deg), ("longitude_deg", longitude_deg)):
        if value is None:
            raise DisturbError(f"nrlmsis needs {name} given explicitly")
    h = validate_altitude(altitude_m)
    lat = np.asarray(latitude_deg, dtype=float)
    lon = np.asarray(longitude_deg, dtype=float)
    if np.any(~np.isfinite(lat) | (np.abs(lat) > 90.0)):
        raise DisturbError("latitude_deg must be finite and within [-90, 90] deg")
    if np.any(~np.isfinite(lon)):
        raise DisturbError("longitude_deg must be finite")
    f107 = positive(f107, "f107", "sfu")
    f107a = positive(f107a, "f107a", "sfu")
    ap_arr = np.asarray(ap, dtype=float)
    if np.any(~np.isfinite(ap_arr) | (ap_arr < 0.0)):
        raise DisturbError("ap must be finite and >= 0")
    full_ap = ap_arr.ndim >= 1 and ap_arr.shape[-1] == 7
    dates = utc_datetime64(date, "ms")

    shape = np.broadcast_shapes(
        h.shape, dates.shape, lat.shape, lon.shape, f107.shape, f107a.shape,
        ap_arr.shape[:-1] if full_ap else ap_arr.shape,
    )
    count = int(np.prod(shape))
    flat = lambda x: np.broadcast_to(x, shape).reshape(count)  # noqa: E731
    aps = (np.broadcast_to(ap_arr, shape + (7,)) if full_ap
           else np.broadcast_to(ap_arr[..., None], shape + (7,))).reshape(count, 7)

    import pymsis  # deferred: the Fortran extension is only needed for this model

    # Equal-length inputs select pymsis's fly-through mode (one point per row,
    # no grid expansion), and explicit indices keep it offline.
    out = pymsis.calculate(
        flat(dates), flat(lon), flat(lat), flat(h) / 1000.0,
        flat(f107), flat(f107a), aps, version=version,
    )
    out = np.asarray(out, dtype=float).reshape(count, 11)
    rho = out[:, 0]
    n_total = np.nansum(out[:, list(_MSIS_SPECIES_MOLAR_MASS)], axis=1)
    t = out[:, 10]
    molar_mass = rho / n_total * AVOGADRO * 1000.0
    pressure = n_total * BOLTZMANN * t
    state = build_state(
        h, pressure.reshape(shape), rho.reshape(shape), t.reshape(shape),
        molar_mass.reshape(shape), model="nrlmsis",
    )
    # MSIS gives NaN for a species it does not model at that height: none of it there.
    species = {name: scalarise(np.nan_to_num(out[:, column]).reshape(shape))
               for column, name in enumerate(SPECIES_MOLAR_MASS, start=1)}
    return replace(state, species_density=species)
