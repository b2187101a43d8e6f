"""The length unit of a mesh, guessed from its size, and a hint when a configuration's looks wrong.

Mesh and CAD tools export metres or millimetres by default, with nothing in the file to say
which; a spacecraft is 5 cm to 20 m across, so the bounding box tells them apart.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .geometry import UNITS, load_surface


# Bounding-box diagonals a spacecraft plausibly has, m. A unit guess picks between metres
# and millimetres, the units mesh and CAD tools export by default; a size that fits neither
# is reported as ambiguous rather than guessed silently.
PLAUSIBLE_DIAGONAL = (0.05, 20.0)
UNIT_NAMES = {"m": "metres", "cm": "centimetres", "mm": "millimetres", "in": "inches"}


@dataclass(frozen=True)
class UnitGuess:
    """Length unit of a mesh guessed from its size (see `guess_units`).

    Attributes
    ----------
    units : str
        "m" or "mm".
    diagonal : float
        Bounding-box diagonal in the file's own units.
    ambiguous : bool
        The size fits neither metres nor millimetres: `units` is only the nearer of the two.
    """

    units: str
    diagonal: float
    ambiguous: bool

    def describe(self) -> str:
        if not self.ambiguous:
            size = self.diagonal * UNITS[self.units]
            return (f"{self.units}, guessed from the size: the bounding-box diagonal is {self.diagonal:.4g} "
                    f"in the file's units, {size:.3g} m if they are {UNIT_NAMES[self.units]}")
        sizes = ", ".join(f"{self.diagonal * UNITS[u]:.3g} m in {u}" for u in UNITS)
        return (f"the mesh units are ambiguous: its bounding-box diagonal of {self.diagonal:.4g} is "
                f"{sizes}; took {self.units}: pass --units {'|'.join(UNITS)} to say")


def guess_units(diagonal: float) -> UnitGuess:
    """Guess a mesh's length unit from its bounding-box diagonal in file units.

    Metres when the diagonal is 0.05-20 (a spacecraft 5 cm to 20 m across), millimetres
    when it is 50-20,000; otherwise ambiguous, taking whichever of the two gives a size
    nearer that range (by ratio).
    """
    lo, hi = PLAUSIBLE_DIAGONAL
    for units in ("m", "mm"):
        if lo <= diagonal * UNITS[units] <= hi:
            return UnitGuess(units, diagonal, False)
    miss = lambda units: max(lo / (diagonal * UNITS[units]), diagonal * UNITS[units] / hi)
    return UnitGuess(min(("m", "mm"), key=miss), diagonal, True)


def guess_mesh_units(mesh_path: str | Path) -> UnitGuess:
    """`guess_units` for a mesh file."""
    # The bounding box alone is read ~20 times faster than a full load_surface, which is
    # left to name the problem with a file trimesh cannot read.
    import trimesh  # deferred: trimesh costs `disturb --help` ~0.4 s

    try:
        bounds = np.asarray(trimesh.load_scene(mesh_path, process=False).bounds, dtype=float)
    except Exception:  # trimesh raises many types for unreadable files
        bounds = np.full((2, 3), np.nan)
    if bounds.shape != (2, 3):  # no geometry at all (an empty or truncated file)
        bounds = np.full((2, 3), np.nan)
    diagonal = float(np.linalg.norm(bounds[1] - bounds[0]))
    if not (np.isfinite(diagonal) and diagonal > 0):
        diagonal = load_surface(mesh_path, "m").scale
    return guess_units(diagonal)


def unit_hint(diagonal_m: float, units: str) -> str | None:
    """A hint when a mesh read in `units` is implausibly sized but fits another unit clearly.

    Parameters
    ----------
    diagonal_m : float
        Bounding-box diagonal of the mesh in metres, read in `units`.
    """
    lo, hi = PLAUSIBLE_DIAGONAL
    if lo <= diagonal_m <= hi:
        return None
    guess = guess_units(diagonal_m / UNITS[units])
    if guess.ambiguous or guess.units == units:
        return None
    return (f"the spacecraft is {diagonal_m:.4g} m across with units = {units!r}: "
            f"units look like {UNIT_NAMES[guess.units]}: pass --units {guess.units}")
