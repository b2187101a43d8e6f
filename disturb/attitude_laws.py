"""Attitude laws over an orbit: the body attitude at each time, and the body-frame directions.

Every law gives, at each time, the direction-cosine matrix ``C`` (ECI -> body) with
``v_body = C @ v_eci``, the convention of `disturb.attitude` and `disturb.frames`:

- `Lvlh`: the body fixed in the LVLH frame of `frames.lvlh_frame` (+x along-track,
  +z nadir, +y against the orbit normal), the reference frame of `disturb.attitude`,
  optionally turned by an offset ``C_off``: ``C = C_off @ A_lvlh``. With no offset,
  `disturb orbit --attitude lvlh` is `disturb run --aoa 0 --aos 0` whenever the velocity
  relative to the air is along-track (circular orbit, no co-rotation).
- `Inertial`: a fixed ``C`` (from a quaternion that carries the ECI axes onto the body axes).
- `SunPointing`: a body axis exactly on the Sun, a second body axis as close as possible
  to a reference direction (north, nadir, orbit normal, velocity or a fixed ECI vector).
- `Tabulated`: quaternions against time from a CSV file, interpolated by slerp.

`directions` turns ``C`` and the orbit state into the body-frame flow, Sun and nadir
directions `analysis.evaluate` takes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from .analysis import Cases
from .attitude import read_quaternion_csv
from .errors import DisturbError
from .constants import EARTH_ROTATION_RATE
from .frames import lvlh_frame, relative_velocity
from .vectors import unit

REFERENCES = ("north", "nadir", "zenith", "velocity", "orbit-normal")


class AttitudeLaw(Protocol):
    """An attitude as a function of time and orbit state."""

    def dcm(self, t: NDArray, r: NDArray, v: NDArray, r_sun: NDArray) -> NDArray:
        """DCMs ECI -> body, (m, 3, 3), at times `t` (m,) s with ECI position `r` (m, 3) m,
        velocity `v` (m, 3) m/s and Sun position `r_sun` (m, 3) m from the Earth's centre."""
        ...


def _triad(first: NDArray, second: NDArray, name: str) -> NDArray:
    """Orthonormal frames (..., 3, 3) whose columns are `first`, the part of `second` normal to it, and their cross product."""
    e1 = unit(first, name)
    normal = second - np.sum(second * e1, axis=-1, keepdims=True) * e1
    # Parallel to within 1e-6 rad would leave the second axis to rounding.
    if np.any(np.linalg.norm(normal, axis=-1) <= 1e-6 * np.linalg.norm(second, axis=-1)):
        raise DisturbError(f"{name}: the two directions are parallel; the second one cannot fix the rotation about the first")
    e2 = unit(normal, name)
    return np.stack([e1, e2, np.cross(e1, e2)], axis=-1)


@dataclass(frozen=True)
class Lvlh:
    """Body fixed in LVLH, turned by `offset` (LVLH -> body DCM; default none)."""

    offset: NDArray = field(default_factory=lambda: np.eye(3))

    def dcm(self, t, r, v, r_sun):
        return self.offset @ lvlh_frame(r, v)


@dataclass(frozen=True)
class Inertial:
    """Body fixed in ECI: `fixed` is the ECI -> body DCM."""

    fixed: NDArray = field(default_factory=lambda: np.eye(3))

    def dcm(self, t, r, v, r_sun):
        return np.broadcast_to(self.fixed, (len(np.atleast_1d(t)), 3, 3)).copy()


@dataclass(frozen=True)
class SunPointing:
    """Body axis `axis` on the Sun; body axis `align_axis` as close as possible to `align_to`.

    `align_to` is one of `REFERENCES` ("north": the ECI +z axis) or a fixed ECI vector.
    With `axis` exactly on the Sun, the closest `align_axis` can come to the reference is
    the difference of the two angles (axis, align_axis) and (Sun, reference); the triad
    construction reaches it.
    """

    axis: NDArray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    align_axis: NDArray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    align_to: str | NDArray = "north"

    def __post_init__(self) -> None:
        _triad(np.asarray(self.axis, float), np.asarray(self.align_axis, float), "--sun-axis and --align-axis")
        if isinstance(self.align_to, str) and self.align_to not in REFERENCES:
            raise DisturbError(f"--align-to {self.align_to!r}: expected one of {', '.join(REFERENCES)} or X,Y,Z (ECI)")

    def reference(self, r: NDArray, v: NDArray) -> NDArray:
        """The reference direction in ECI, (m, 3)."""
        if not isinstance(self.align_to, str):
            return np.broadcast_to(np.asarray(self.align_to, float), r.shape)
        return {
            "north": lambda: np.broadcast_to([0.0, 0.0, 1.0], r.shape),
            "nadir": lambda: -r,
            "zenith": lambda: r,
            "velocity": lambda: v,
            "orbit-normal": lambda: np.cross(r, v),
        }[self.align_to]()

    def dcm(self, t, r, v, r_sun):
        body = _triad(np.asarray(self.axis, float), np.asarray(self.align_axis, float), "--sun-axis and --align-axis")
        try:
            eci = _triad(r_sun - r, self.reference(r, v), "Sun and --align-to reference")
        except DisturbError:
            raise DisturbError(f"sun-pointing: the Sun lies along the --align-to {self.align_to!r} direction "
                               "at some step, which leaves the attitude undefined; choose another --align-to") from None
        # Columns of `body` and `eci` are the same triad in the two frames: C = B E^T.
        return body @ np.swapaxes(eci, -1, -2)


@dataclass(frozen=True)
class Tabulated:
    """Quaternions (scalar first, ECI -> body rotation as `--quat`) against time, slerped.

    Attributes
    ----------
    times : (k,) s since the epoch, strictly increasing.
    rotations : scipy Rotation of length k, carrying the ECI axes onto the body axes.
    """

    times: NDArray
    rotations: Rotation
    source: str = ""

    @classmethod
    def from_csv(cls, path: str | Path) -> "Tabulated":
        """Read `t,qw,qx,qy,qz` rows (s since the epoch; an optional header line; `#` comments).

        Quaternions must be unit to 1e-6; they are normalised. Errors name the file and line.
        """
        data = read_quaternion_csv(path, "t,qw,qx,qy,qz", "attitude file")
        if len(data) < 2:
            raise DisturbError(f"{path}: expected at least 2 rows t,qw,qx,qy,qz, found {len(data)}")
        bad = np.flatnonzero(np.diff(data[:, 0]) <= 0.0)
        if bad.size:
            raise DisturbError(f"{path}: times must increase strictly (t = {data[bad[0] + 1, 0]:g} s after {data[bad[0], 0]:g} s)")
        return cls(data[:, 0], Rotation.from_quat(data[:, 1:], scalar_first=True), str(path))

    def dcm(self, t, r, v, r_sun):
        t = np.atleast_1d(np.asarray(t, float))
        lo, hi = self.times[0], self.times[-1]
        if np.any((t < lo) | (t > hi)):
            raise DisturbError(f"{self.source or 'attitude table'}: covers t = {lo:g} .. {hi:g} s, the orbit needs {t.min():g} .. {t.max():g} s")
        return np.swapaxes(Slerp(self.times, self.rotations)(t).as_matrix(), -1, -2)


def law(name: str, rotation: NDArray | None = None, **sun_pointing) -> AttitudeLaw:
    """The attitude law `name`: "lvlh", "inertial", "sun-pointing" or a CSV file path.

    `rotation` is a DCM: the LVLH -> body offset for "lvlh", the ECI -> body attitude for
    "inertial"; `sun_pointing` holds `axis`, `align_axis`, `align_to` of `SunPointing`.
    """
    if name in ("lvlh", "inertial"):
        if sun_pointing:
            raise DisturbError(f"--attitude {name}: {', '.join(sun_pointing)} apply to sun-pointing only")
        fixed = np.eye(3) if rotation is None else np.asarray(rotation, float)
        return Lvlh(fixed) if name == "lvlh" else Inertial(fixed)
    if rotation is not None:
        raise DisturbError(f"--attitude {name}: an offset or quaternion applies to lvlh and inertial only")
    if name == "sun-pointing":
        return SunPointing(**sun_pointing)
    if sun_pointing:
        raise DisturbError(f"--attitude {name}: {', '.join(sun_pointing)} apply to sun-pointing only")
    if name.lower().endswith(".csv"):
        return Tabulated.from_csv(name)
    raise DisturbError(f"--attitude {name!r}: expected lvlh, inertial, sun-pointing or a .csv file of t,qw,qx,qy,qz")


def directions(dcm: NDArray, r: NDArray, v: NDArray, r_sun: NDArray, corotating: bool = True) -> Cases:
    """Body-frame unit directions for `analysis.evaluate` at each step.

    Parameters
    ----------
    dcm : (m, 3, 3)
        ECI -> body.
    r, v, r_sun : (m, 3)
        ECI position (m), inertial velocity (m/s), Sun position from the Earth's centre (m).
    corotating : bool
        The atmosphere turns with the Earth: the flow source is ``v - omega_E z x r``
        (`frames.relative_velocity`), else the inertial velocity.

    Returns
    -------
    Cases
        flow: velocity relative to the air; sun: spacecraft -> Sun (parallax included);
        nadir: spacecraft -> Earth's centre; all body frame, unit.
    """
    v_rel = relative_velocity(r, v, EARTH_ROTATION_RATE if corotating else 0.0)
    to_body = lambda a: np.einsum("mij,mj->mi", dcm, a)
    return Cases(
        to_body(unit(v_rel, "relative velocity")),
        to_body(unit(r_sun - r, "Sun direction")),
        to_body(unit(-r, "nadir")),
    )
