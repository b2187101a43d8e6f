"""How fine a table's grid must be: the largest error of a lookup between grid points, per variable.

    python scripts/interpolation_error.py [--config configs/cubesat-3u.toml] [--steps 5,10,15,30]

Tables over the angle of attack (aos 0, every `--steps` degrees) are looked up, linearly and with
cubic splines, at every whole degree, against a 1-degree table (its points are `disturb run`'s, to
1e-12): the largest difference over the circle relative to the variable's largest magnitude ("-" for
a torque that vanishes by symmetry).
Loads of a shape with shadow edges and edge-on panels have kinks, so the error falls about
linearly with the step and a cubic spline is not always the better (it overshoots at the kinks).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from disturb.attitude import sweep_from_flags
from disturb.config import load_config
from disturb.interpolation import Interpolator
from disturb.sweep import build_table

ROOT = Path(__file__).resolve().parent.parent
NAMES = ("force_aero", "torque_aero", "force_srp", "torque_srp")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "configs/cubesat-3u.toml"))
    parser.add_argument("--steps", default="5,10,15,30")
    args = parser.parse_args()
    config = load_config(Path(args.config))
    table = lambda step: build_table(config, sweep_from_flags(aoa=f"-180:180:{step}", aos="0")[0], progress=False)
    fine = table(1)
    aoa, length = fine["aoa"].values, float(fine.attrs["reference_length"])
    print(f"{Path(args.config).name}, aos 0: largest error between grid points, relative to the variable's peak")
    print(f"{'step':>5}  {'method':<7}" + "".join(f"{n:>13}" for n in NAMES))
    for step in [int(s) for s in args.steps.split(",")]:
        coarse = table(step)
        for method in ("linear", "cubic"):
            out = Interpolator(coarse, ["aoa", "aos"], method)(aoa=aoa, aos=np.zeros_like(aoa))
            cells = []
            for name in NAMES:
                truth = fine[name].values.reshape(len(aoa), 3)
                peak = np.abs(truth).max()
                force = np.abs(fine[name.replace("torque", "force")].values).max()
                if peak <= 1e-9 * force * length:  # a torque that vanishes by symmetry: its round-off has no error
                    cells.append(f"{'-':>13}")
                    continue
                cells.append(f"{np.abs(out[name].reshape(len(aoa), 3) - truth).max() / peak:>13.2%}")
            print(f"{step:>5}  {method:<7}" + "".join(cells))


if __name__ == "__main__":
    main()
