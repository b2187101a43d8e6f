"""Benchmark moving parts: the box-wing with Sun-tracking arrays against the same spacecraft rigid.

Times, each against the same number of cases on the rigid mesh (the configuration without
its `[groups.*.hinge]` tables), best of `--repeat` runs:

- an orbit (`budget.simulate`, LVLH, 557 steps over one orbit): every step has its own
  tracking angle, so every step moves the arrays;
- a sweep (`tables.build_table`) of aoa x aos with a 7-value hinge angle axis
  (`groups.array.hinge.angle=0:90:15`) against a 7-value `environment.altitude_km` axis on
  the rigid mesh;

and where the articulated orbit's extra time goes: moving the geometry (`articulation.posed`
for 557 angles) and the extra rays against the moving parts' scenes (`Visibility.lit` on a
posed spacecraft against the rigid one's, over the orbit's Sun directions).

Usage: python scripts/bench_articulation.py [--repeat 3] [--steps 557]
"""

from __future__ import annotations

import argparse
import copy
import os
import time
import tomllib
from pathlib import Path

import numpy as np

from disturb import articulation, attitude, budget, laws, tables
from disturb.config import from_dict
from disturb.orbit import period
from disturb.spacecraft import build_spacecraft

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "box-wing-tracking.toml"


def configs():
    """The tracking configuration, the same with a fixed hinge angle, and the rigid one."""
    raw = tomllib.loads(CONFIG.read_text())
    tracking = from_dict(raw, CONFIG)
    fixed_raw = copy.deepcopy(raw)
    fixed_raw["groups"]["array"]["hinge"]["track"] = "none"
    rigid_raw = copy.deepcopy(raw)
    for group in rigid_raw["groups"].values():
        group.pop("hinge", None)
    return tracking, from_dict(fixed_raw, CONFIG), from_dict(rigid_raw, CONFIG)


def best(run, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--steps", type=int, default=557)
    args = parser.parse_args()
    tracking, fixed, rigid = configs()
    epoch = budget.parse_epoch("2026-06-21T00:00:00")
    times = np.linspace(0.0, float(period(budget.orbit_elements(tracking).a)), args.steps)
    law = laws.law("lvlh")

    t0 = time.perf_counter()
    sc_rigid = build_spacecraft(rigid)
    sc_rigid.visibility
    build_rigid = time.perf_counter() - t0
    t0 = time.perf_counter()
    sc_track = build_spacecraft(tracking)
    sc_track.visibility
    build_track = time.perf_counter() - t0
    print(f"box-wing-tracking: {len(sc_rigid):,} elements ({int(sc_track.articulation.elements[0].sum()):,} on the arrays), "
          f"{sc_rigid.samples} rays each; {os.cpu_count()} cores (shared: timings are noisy); best of {args.repeat}")
    print(f"{'spacecraft + Embree scenes':<44}{build_rigid:>9.3f} s rigid {build_track:>9.3f} s hinged")

    def orbit(cfg, sc):
        sc.articulation and sc.articulation.poses.clear()  # every repeat moves the arrays anew
        return budget.simulate(cfg, sc, law, epoch, times)

    t_rigid = best(lambda: orbit(rigid, sc_rigid), args.repeat)
    t_track = best(lambda: orbit(tracking, sc_track), args.repeat)
    print(f"{f'orbit, {len(times)} steps (LVLH, tracking)':<44}{t_rigid:>9.3f} s rigid {t_track:>9.3f} s hinged  "
          f"ratio {t_track / t_rigid:.2f}")

    # Where the orbit's extra time goes.
    steps = budget.orbit_steps(tracking, law, epoch, times)
    angles = sc_track.articulation.angles(steps.cases)

    def pose_all():
        sc_track.articulation.poses.clear()
        return [articulation._posed(sc_track, sc_track.articulation, (float(a),)) for a in angles[:, 0]]

    t_pose = best(pose_all, args.repeat)
    posed = articulation.posed(sc_track, (float(angles[0, 0]),))
    sun = steps.cases.sun
    t_rays_rigid = best(lambda: [sc_rigid.visibility.lit(sun[i]) for i in range(len(sun))], args.repeat)
    t_rays_posed = best(lambda: [posed.visibility.lit(sun[i]) for i in range(len(sun))], args.repeat)
    print(f"{'  moving the arrays, 557 angles':<44}{t_pose:>9.3f} s ({1e3 * t_pose / len(angles):.2f} ms per angle)")
    print(f"{'  Sun rays per step, 557 steps':<44}{t_rays_rigid:>9.3f} s rigid {t_rays_posed:>9.3f} s posed "
          f"(the moving parts' own scene)")

    sweep = attitude.angle_grid(attitude.parse_range("-180:170:10", "--aoa"), attitude.parse_range("-60:60:30", "--aos"))
    hinge_axis = {"groups.array.hinge.angle": list(np.arange(0.0, 91.0, 15.0))}
    env_axis = {"environment.altitude_km": list(np.linspace(400.0, 700.0, 7))}
    tables._SPACECRAFT.clear()
    t_sweep_rigid = best(lambda: tables.build_table(rigid, sweep, axes=env_axis), args.repeat)
    t_sweep_hinge = best(lambda: tables.build_table(fixed, sweep, axes=hinge_axis), args.repeat)
    cases = len(sweep) * 7
    print(f"{f'sweep, {cases:,} cases (7-value axis)':<44}{t_sweep_rigid:>9.3f} s rigid {t_sweep_hinge:>9.3f} s hinged  "
          f"ratio {t_sweep_hinge / t_sweep_rigid:.2f}")


if __name__ == "__main__":
    main()
