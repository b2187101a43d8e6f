"""The README's figure: one orbit of the box-wing with Sun-tracking arrays against the same arrays fixed.

Runs `disturb orbit configs/box-wing-tracking.toml` (LVLH, 10 s steps) as configured and with
the arrays held at 0 degrees (`groups.array.hinge.track = "none"`), and plots the hinge
angle, the total torque about body y (the arrays' drag and SRP acting 10 cm above the centre
of mass) and the accumulated body momentum H_B of each.

Usage: python scripts/plot_tracking_budget.py [--out docs/box-wing-tracking.png] [--epoch ISO]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from disturb import attitude_laws, orbit_budget
from disturb.config import load_config
from disturb.orbit import period
from disturb.spacecraft import build_spacecraft

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "box-wing-tracking.toml"


def orbit(overrides: list[str], epoch: str, step: float):
    config = load_config(CONFIG, overrides)
    times = orbit_budget.time_grid(float(period(orbit_budget.orbit_elements(config).a)), step)
    return orbit_budget.simulate(config, build_spacecraft(config), attitude_laws.law("lvlh"), orbit_budget.parse_epoch(epoch), times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "box-wing-tracking.png")
    parser.add_argument("--epoch", default="2026-06-21T00:00:00")
    parser.add_argument("--step", type=float, default=10.0)
    args = parser.parse_args()
    runs = {"Sun-tracking arrays": orbit([], args.epoch, args.step),
            "arrays fixed at 0 deg": orbit(["groups.array.hinge.track=none"], args.epoch, args.step)}

    fig = Figure(figsize=(9, 8), constrained_layout=True)
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    for label, ds in runs.items():
        minutes = ds["time"].values / 60.0
        axes[0].plot(minutes, np.degrees(np.unwrap(np.radians(ds["hinge_angle_array"].values))), label=label)  # 180 = -180
        axes[1].plot(minutes, ds["torque"].sel(model="total", axis="y").values, label=label)
        axes[2].plot(minutes, ds["momentum_body"].sel(model="total", axis="y").values, label=label)
        h = ds["momentum_body"].sel(model="total").values[-1]
        print(f"{label:<24} H_B after one orbit [{', '.join(f'{x:+.4e}' for x in h)}] N m s; "
              f"peak |T| {np.linalg.norm(ds['torque'].sel(model='total').values, axis=1).max():.4e} N m")
    axes[0].set_ylabel("array angle (deg)")
    axes[1].set_ylabel("total torque T_y (N m)")
    axes[2].set_ylabel("H_B,y = ∫T_y dt (N m s)")
    dark = next(iter(runs.values()))["shadow"].values < 1.0
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
        ax.fill_between(minutes, 0, 1, where=dark, transform=ax.get_xaxis_transform(), color="0.85", zorder=0, lw=0)
    axes[-1].set_xlabel(f"time since {args.epoch} UTC (min); grey: Earth shadow")
    fig.suptitle("box-wing, LVLH, 500 km, i = 51.6 deg: aero + SRP + gravity gradient")
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
