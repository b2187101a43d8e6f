"""Benchmark moving parts: the box-wing with Sun-tracking arrays against the same spacecraft rigid.

Times, each against the same number of cases on the rigid mesh (the configuration without
its `[groups.*.hinge]` tables), best of `--repeat` runs, rigid and hinged runs alternating
so that both see the same load on a shared machine; wall-clock and process CPU time (all
threads), the second less sensitive to other work on the machine:

- an orbit (`orbit_budget.simulate`, LVLH, 557 steps over one orbit): every step has its own
  tracking angle, so every step moves the arrays;
- a sweep (`sweeps.build_table`) of aoa x aos with a 7-value hinge angle axis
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

from disturb import articulation, attitude, attitude_laws, orbit_budget, sweep as sweeps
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


def best(runs, repeat: int) -> list[tuple[float, float]]:
    """Best (wall, CPU) seconds of each of `runs`, run in turn `repeat` times."""
    wall, cpu = [[] for _ in runs], [[] for _ in runs]
    for _ in range(repeat):
        for k, run in enumerate(runs):
            t0, c0 = time.perf_counter(), time.process_time()
            run()
            wall[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    return [(min(w), min(c)) for w, c in zip(wall, cpu)]


def line(label: str, rigid: tuple[float, float], hinged: tuple[float, float]) -> str:
    return (f"{label:<40}{rigid[0]:>8.2f} s rigid {hinged[0]:>8.2f} s hinged  ratio {hinged[0] / rigid[0]:.2f} wall, "
            f"{hinged[1] / rigid[1]:.2f} CPU ({rigid[1]:.2f} / {hinged[1]:.2f} s)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--steps", type=int, default=557)
    args = parser.parse_args()
    tracking, fixed, rigid = configs()
    epoch = orbit_budget.parse_epoch("2026-06-21T00:00:00")
    times = np.linspace(0.0, float(period(orbit_budget.orbit_elements(tracking).a)), args.steps)
    law = attitude_laws.law("lvlh")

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
    print(f"{'spacecraft + Embree scenes':<40}{build_rigid:>8.2f} s rigid {build_track:>8.2f} s hinged")

    def orbit(cfg, sc):
        sc.articulation and sc.articulation.poses.clear()  # every repeat moves the arrays anew
        return orbit_budget.simulate(cfg, sc, law, epoch, times)

    t_rigid, t_track = best([lambda: orbit(rigid, sc_rigid), lambda: orbit(tracking, sc_track)], args.repeat)
    print(line(f"orbit, {len(times)} steps (LVLH, tracking)", t_rigid, t_track))

    # Where the orbit's extra time goes.
    steps = orbit_budget.orbit_steps(tracking, law, epoch, times)
    angles = sc_track.articulation.angles(steps.cases)

    def pose_all():
        sc_track.articulation.poses.clear()
        return [articulation._posed(sc_track, sc_track.articulation, (float(a),)) for a in angles[:, 0]]

    (t_pose,) = best([pose_all], args.repeat)
    posed = articulation.posed(sc_track, (float(angles[0, 0]),))
    sun = steps.cases.sun
    t_rays_rigid, t_rays_posed = best([lambda: [sc_rigid.visibility.lit(sun[i]) for i in range(len(sun))],
                                       lambda: [posed.visibility.lit(sun[i]) for i in range(len(sun))]], args.repeat)
    print(f"{f'  moving the arrays, {len(angles)} angles':<40}{t_pose[0]:>8.2f} s ({1e3 * t_pose[0] / len(angles):.2f} ms per angle, {1e3 * t_pose[1] / len(angles):.2f} ms CPU)")
    print(line(f"  Sun rays alone, {len(sun)} steps", t_rays_rigid, t_rays_posed) + "  (+ the moving parts' scene)")

    sweep = attitude.angle_grid(attitude.parse_range("-180:170:10", "--aoa"), attitude.parse_range("-60:60:30", "--aos"))
    hinge_axis = {"groups.array.hinge.angle": list(np.arange(0.0, 91.0, 15.0))}
    env_axis = {"environment.altitude_km": list(np.linspace(400.0, 700.0, 7))}
    t_sweep_rigid, t_sweep_hinge = best([lambda: sweeps.build_table(rigid, sweep, axes=env_axis),
                                         lambda: sweeps.build_table(fixed, sweep, axes=hinge_axis)], args.repeat)
    print(line(f"sweep, {len(sweep) * 7:,} cases (7-value axis)", t_sweep_rigid, t_sweep_hinge))


if __name__ == "__main__":
    main()
