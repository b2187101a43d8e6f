"""Numbers as the commands print them: components of round-off size (a symmetric case's 1e-18 N beside 1e-5 N)
print as 0. JSON outputs keep every value as computed."""

from __future__ import annotations

import numpy as np

# Components below this fraction of the largest of their kind print as 0.
ROUND_OFF = 1e-12


def largest(loads, kinds) -> dict[str, float]:
    """Per kind (a key of the dicts `loads`: "force", "torque", ...), the largest size of its components over them
    (None components, undefined, left out): the scale `without_round_off` takes."""
    return {kind: max((abs(x) for load in loads for x in np.ravel(load.get(kind, [])) if x is not None), default=0.0)
            for kind in kinds}


def without_round_off(values, scale: float) -> np.ndarray:
    """`values` with those below `ROUND_OFF * scale` in size as 0 (and -0 as 0)."""
    values = np.asarray(values, dtype=float)
    return np.where(np.abs(values) < ROUND_OFF * scale, 0.0, values) + 0.0


def coefficients_without_round_off(coefficients: dict) -> dict:
    """The coefficients ({name: value or None}) with round-off as 0, the moment coefficients ("Cm...") against the
    largest of them, the others against theirs."""
    family = lambda name: name.startswith("Cm")
    scale = {kind: max([abs(v) for k, v in coefficients.items() if v is not None and family(k) == kind], default=0.0)
             for kind in (True, False)}
    return {k: None if v is None else float(without_round_off(v, scale[family(k)])) for k, v in coefficients.items()}
