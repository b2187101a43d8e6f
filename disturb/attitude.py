"""Attitudes: how the body frame sits in the reference frame.

Reference frame: the flow frame of an orbiting spacecraft, LVLH-like: +x along the
velocity relative to the atmosphere, +z towards nadir, +y completing the right-handed set.
An attitude is the direction-cosine matrix `C` that maps reference-frame components to
body-frame components, `v_B = C v_R` (Basilisk's [BN]). So the flow source direction in
body frame is `C e_x` and the nadir is `C e_z`.

- Angles of attack and sideslip (docs/theory.md, Frames and conventions): `C e_x = (cos a cos b, sin b, sin a cos b)`,
  `C` the wind-to-body matrix of flight mechanics.
- Quaternion (scalar first) or Euler angles (scipy sequence, e.g. "ZYX" yaw-pitch-roll):
  the rotation that carries the reference axes onto the body axes; `C` is its transpose.

Sweeps (`Sweep`) are sets of attitudes on named axes, for lookup tables:
- `angle_grid`: aoa x aos grids, angles in degrees (`parse_range` reads START:STOP:STEP).
- `sphere_grid`: every source direction as an aoa/aos grid, aoa in [-180, 180) and aos in
  [-90, 90]: aoa is an azimuth about the body y axis, from +x towards +z, and aos an
  elevation towards +y (the poles aos = +-90 deg are the body +-y axis).
- `fibonacci_directions`: a near-uniform set of N source directions (golden-angle spiral
  about the body y axis), each stored as its aoa/aos so the attitude is `from_angles`.
- `euler_grid`: grids of three Euler angles about an explicit scipy sequence.
- `read_quaternions`: a CSV of scalar-first unit quaternions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import DisturbError


def from_angles(aoa_deg: np.ndarray | float, aos_deg: np.ndarray | float) -> np.ndarray:
    """DCMs (..., 3, 3) for angles of attack and sideslip in degrees."""
    a, b = np.radians(aoa_deg), np.radians(aos_deg)
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    zero = np.zeros_like(ca * cb)
    rows = [
        [ca * cb, -ca * sb, -sa + zero],
        [sb + zero, cb + zero, zero],
        [sa * cb, -sa * sb, ca + zero],
    ]
    return np.moveaxis(np.array(rows, dtype=float), (0, 1), (-2, -1))


def from_quaternion(q: np.ndarray) -> np.ndarray:
    """DCMs (..., 3, 3) from scalar-first quaternions (w, x, y, z), unit to 1e-6."""
    q = np.asarray(q, dtype=float)
    norm = np.linalg.norm(q, axis=-1)
    if q.shape[-1] != 4 or not np.all(np.abs(norm - 1.0) < 1e-6):
        raise DisturbError(f"quaternion {q.tolist()} must have 4 components and unit norm (|q| = {np.round(norm, 6).tolist()})")
    from scipy.spatial.transform import Rotation  # deferred: scipy.spatial costs `disturb --help` a third of a second

    rot = Rotation.from_quat(q.reshape(-1, 4), scalar_first=True)
    return np.swapaxes(rot.as_matrix(), -1, -2).reshape(q.shape[:-1] + (3, 3))


def from_euler(sequence: str, angles_deg: np.ndarray) -> np.ndarray:
    """DCMs (..., 3, 3) from Euler angles in degrees about `sequence` (scipy notation)."""
    from scipy.spatial.transform import Rotation  # deferred, as in from_quaternion

    angles = np.asarray(angles_deg, dtype=float)
    try:
        rot = Rotation.from_euler(sequence, angles.reshape(-1, 3), degrees=True)
    except ValueError as exc:
        raise DisturbError(f"Euler sequence {sequence!r}: {exc}") from None
    return np.swapaxes(rot.as_matrix(), -1, -2).reshape(angles.shape[:-1] + (3, 3))


def flow_direction(dcm: np.ndarray) -> np.ndarray:
    """Unit velocity relative to the atmosphere in body frame, `C e_x`."""
    return dcm[..., :, 0]


def nadir_direction(dcm: np.ndarray) -> np.ndarray:
    """Unit nadir in body frame, `C e_z`."""
    return dcm[..., :, 2]


# A sweep larger than this is almost always a step given in the wrong unit.
MAX_ATTITUDES = 5_000_000
# Quaternions in a CSV must have unit norm to this tolerance (as `from_quaternion`).
UNIT_TOLERANCE = 1e-6


@dataclass
class Sweep:
    """Attitudes on named axes: the grid (or list) a lookup table is made over.

    Attributes
    ----------
    kind : str
        "angles" (aoa x aos), "sphere" (an aoa/aos grid over every direction),
        "fibonacci", "euler" or "quaternions".
    dims : tuple of str
        Axes of the sweep; the attitudes fill them in C order.
    coords : dict
        name -> (dims, values): coordinate values along the axes, angles in degrees.
    dcm : (*shape, 3, 3) float64
        Reference-to-body DCM `C` of every attitude.
    attrs : dict of str
        Extra description, e.g. the Euler sequence.
    """

    kind: str
    dims: tuple[str, ...]
    coords: dict[str, tuple[tuple[str, ...], np.ndarray]]
    dcm: np.ndarray
    attrs: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.dcm[..., 0, 0].size > MAX_ATTITUDES:
            raise DisturbError(f"the sweep has {self.dcm[..., 0, 0].size:,} attitudes (limit {MAX_ATTITUDES:,}); use a larger step")

    @property
    def shape(self) -> tuple[int, ...]:
        return self.dcm.shape[:-2]

    def __len__(self) -> int:
        return int(np.prod(self.shape))

    @property
    def flat_dcm(self) -> np.ndarray:
        """(m, 3, 3) DCMs in C order of the axes."""
        return self.dcm.reshape(-1, 3, 3)


def parse_range(text: str, flag: str, unit: str = "degrees", example: str = "-10:10:5") -> np.ndarray:
    """Values (angles in degrees, or `unit`) from "START:STOP:STEP" (STOP included when it
    lands on the grid) or one number.

    A zero or negative STEP, or STOP below START, is a `DisturbError` naming `flag`.
    """
    parts = text.split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) not in (1, 3) or not np.all(np.isfinite(values)):
        raise DisturbError(f"{flag} {text!r}: expected START:STOP:STEP in {unit} (or one value), e.g. {example}")
    if len(values) == 1:
        return np.array(values)
    start, stop, step = values
    if step <= 0:
        raise DisturbError(f"{flag} {text!r}: STEP must be positive (got {step:g})")
    if stop < start:
        raise DisturbError(f"{flag} {text!r}: STOP {stop:g} is below START {start:g}")
    count = (stop - start) / step
    if count > MAX_ATTITUDES:
        raise DisturbError(f"{flag} {text!r}: {count:,.0f} values (limit {MAX_ATTITUDES:,}); use a larger STEP")
    # The tolerance admits a STOP that misses the grid by rounding only (e.g. 0:0.3:0.1).
    return start + step * np.arange(int(np.floor(count + 1e-9)) + 1)


def angle_grid(aoa_deg: np.ndarray, aos_deg: np.ndarray, kind: str = "angles") -> Sweep:
    """Every combination of angles of attack and sideslip (degrees), axes ("aoa", "aos")."""
    aoa, aos = np.asarray(aoa_deg, dtype=float), np.asarray(aos_deg, dtype=float)
    a, b = np.meshgrid(aoa, aos, indexing="ij")
    return Sweep(kind, ("aoa", "aos"), {"aoa": (("aoa",), aoa), "aos": (("aos",), aos)}, from_angles(a, b))


def sphere_grid(step_deg: float) -> Sweep:
    """Every source direction: aoa in [-180, 180) and aos in [-90, 90] at `step_deg`.

    The step must divide 180 so that the grid closes on itself in aoa and reaches both poles;
    5 degrees gives 72 x 37 = 2,664 directions.
    """
    step = float(step_deg)
    n = 180.0 / step if step > 0 else 0.0
    if not (step > 0 and abs(n - round(n)) < 1e-9):
        raise DisturbError(f"--sphere {step_deg:g}: the step (degrees) must divide 180, e.g. 5, 10, 15")
    n = int(round(n))
    return angle_grid(-180.0 + step * np.arange(2 * n), -90.0 + step * np.arange(n + 1), kind="sphere")


def fibonacci_directions(count: int) -> Sweep:
    """`count` near-uniform source directions (Fibonacci lattice), axis ("direction",).

    Point i sits at `sin(aos) = 1 - 2 (i + 1/2) / count` and `aoa` advancing by the golden
    angle; each is stored as its (aoa, aos) so that its attitude is `from_angles(aoa, aos)`.
    """
    if not 1 <= count <= MAX_ATTITUDES:
        raise DisturbError(f"--fibonacci {count}: expected a number of directions between 1 and {MAX_ATTITUDES:,}")
    i = np.arange(count) + 0.5
    aos = np.degrees(np.arcsin(1.0 - 2.0 * i / count))
    aoa = np.degrees(np.pi * (1.0 + np.sqrt(5.0)) * i)
    aoa = (aoa + 180.0) % 360.0 - 180.0
    coords = {"aoa": (("direction",), aoa), "aos": (("direction",), aos)}
    return Sweep("fibonacci", ("direction",), coords, from_angles(aoa, aos))


def euler_grid(sequence: str, angles_deg: list[np.ndarray]) -> Sweep:
    """Every combination of three Euler angles (degrees) about `sequence`, axes ("euler1", "euler2", "euler3")."""
    if len(angles_deg) != 3:
        raise DisturbError(f"Euler grid: expected 3 angle ranges, got {len(angles_deg)}")
    axes = [np.asarray(a, dtype=float) for a in angles_deg]
    grids = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    dims = ("euler1", "euler2", "euler3")
    coords = {d: ((d,), a) for d, a in zip(dims, axes)}
    return Sweep("euler", dims, coords, from_euler(sequence, grids), {"euler_sequence": sequence})


def parse_euler_grid(text: str) -> Sweep:
    """An Euler grid from "SEQ:R1,R2,R3", each R a START:STOP:STEP range or one angle (degrees)."""
    seq, sep, rest = text.partition(":")
    ranges = rest.split(",")
    if not sep or len(seq) != 3 or len(ranges) != 3:
        raise DisturbError(f"--euler {text!r}: expected SEQ:R1,R2,R3 with each R START:STOP:STEP or one angle, e.g. ZYX:-180:180:30,0,-90:90:30")
    return euler_grid(seq, [parse_range(r, f"--euler angle {k + 1}") for k, r in enumerate(ranges)])


def read_quaternion_csv(path: str | Path, columns: str = "w,x,y,z", what: str = "quaternion file") -> np.ndarray:
    """The rows of a CSV of scalar-first unit quaternions, (k, len(columns)).

    `columns` names the columns, the quaternion last: "w,x,y,z" for attitudes, "t,qw,qx,qy,qz"
    for an attitude history. A first line that is not numbers is a header; blank lines and
    lines starting with "#" are skipped. Each quaternion must have unit norm within 1e-6:
    anything else is a `DisturbError` naming the file and line.
    """
    path = Path(path)
    if not path.is_file():
        raise DisturbError(f"{path}: {what} not found")
    n = len(columns.split(","))
    rows: list[list[float]] = []
    header = False
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        line = line.strip()
        if not line or line.startswith("#") or not line.strip(", "):
            continue
        try:
            values = [float(x) for x in line.split(",")]
        except ValueError:
            if not rows and not header:
                header = True  # one header line before the data
                continue
            raise DisturbError(f"{path}:{number}: expected {n} numbers {columns}, got {line!r}") from None
        if len(values) != n or not np.all(np.isfinite(values)):
            raise DisturbError(f"{path}:{number}: expected {n} finite numbers {columns}, got {line!r}")
        norm = float(np.linalg.norm(values[-4:]))
        if abs(norm - 1.0) > UNIT_TOLERANCE:
            raise DisturbError(f"{path}:{number}: quaternion {line!r} has norm {norm:.9g}; expected a unit quaternion (within {UNIT_TOLERANCE:g})")
        rows.append(values)
    if not rows:
        raise DisturbError(f"{path}: no quaternions (expected lines {columns})")
    return np.array(rows)


def read_quaternions(path: str | Path) -> Sweep:
    """Attitudes from a CSV of scalar-first quaternions "w,x,y,z" (`read_quaternion_csv`), axis ("attitude",)."""
    q = read_quaternion_csv(path)
    coords = {f"q{c}": (("attitude",), q[:, k]) for k, c in enumerate("wxyz")}
    return Sweep("quaternions", ("attitude",), coords, from_quaternion(q), {"quaternion_file": str(path)})
