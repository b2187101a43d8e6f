"""Benchmark `disturb orbit`: one orbit of the 3U CubeSat at 10 s steps, time per step by model.

Enables aero, SRP, albedo, Earth IR and gravity gradient (each one the installed
`analysis.evaluate` supports; the others are reported as not available), then times

- the orbit, attitude and environment of every step (`orbit_budget.orbit_steps`),
- each model alone over a sample of the steps (`analysis.evaluate(..., [model])`),
- the whole run with every available model (`orbit_budget.simulate`, one `evaluate` call).

Usage: python scripts/bench_orbit.py [--config configs/cubesat-3u.toml] [--step 10]
       [--sample 60] [--attitude lvlh] [--epoch 2026-06-21T00:00:00] [--set KEY=VALUE ...]
The panels get 0.1 kg each (bus 3.6 kg) so the gravity gradient sees a realistic inertia.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from disturb import attitude_laws, orbit_budget
from disturb.analysis import MODELS, evaluate
from disturb.config import load_config
from disturb.orbit import period
from disturb.spacecraft import build_spacecraft

ROOT = Path(__file__).resolve().parents[1]
PANELS = [f"groups.panel_{p}.mass=0.1" for p in ("px", "mx", "py", "my")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "configs" / "cubesat-3u.toml"))
    parser.add_argument("--epoch", default="2026-06-21T00:00:00")
    parser.add_argument("--step", type=float, default=10.0)
    parser.add_argument("--sample", type=int, default=60, help="steps timed per model alone")
    parser.add_argument("--attitude", default="lvlh")
    parser.add_argument("--set", action="append", default=[])
    args = parser.parse_args()

    overrides = [f"models.{m}=true" for m in MODELS] + PANELS + ["orbit.i_deg=51.6"] + args.set
    config = load_config(args.config, overrides)
    t0 = time.perf_counter()
    sc = build_spacecraft(config)
    sc.visibility
    setup = time.perf_counter() - t0
    epoch = orbit_budget.parse_epoch(args.epoch)
    times = orbit_budget.time_grid(float(period(orbit_budget.orbit_elements(config).a)), args.step)
    law = attitude_laws.law(args.attitude)
    print(f"{Path(args.config).name}: {len(sc)} elements, {sc.samples} rays each; {os.cpu_count()} cores; "
          f"one orbit = {len(times)} steps of {args.step:g} s; attitude {args.attitude}; spacecraft + BVH {setup:.2f} s")

    t0 = time.perf_counter()
    steps = orbit_budget.orbit_steps(config, law, epoch, times)
    per_step_env = (time.perf_counter() - t0) / len(times)
    print(f"{'orbit + attitude + environment':<32}{1e3 * per_step_env:>10.3f} ms/step")

    pick = np.unique(np.linspace(0, len(times) - 1, min(args.sample, len(times))).astype(int))
    sample_envs, sample_cases = [steps.envs[i] for i in pick], steps.cases[pick]
    available = []
    for model in MODELS:
        try:
            evaluate(sc, sample_envs[:1], sample_cases[:1], [model])
        except Exception as exc:  # a model another engineer has not landed yet
            print(f"{model:<32}{'not available':>10}  ({type(exc).__name__}: {exc})")
            continue
        available.append(model)
        t0 = time.perf_counter()
        evaluate(sc, sample_envs, sample_cases, [model])
        dt = (time.perf_counter() - t0) / len(pick)
        line = f"{model:<32}{1e3 * dt:>10.3f} ms/step"
        direction = {"aero": sample_cases.flow, "srp": sample_cases.sun}.get(model)
        if direction is not None:
            rays = sc.samples * np.count_nonzero(direction @ sc.surface.normals.T > 0.0) / len(pick)
            line += f"  ({rays:,.0f} rays/step, {rays / dt / 1e6:.2f} Mray/s incl. physics)"
        print(line)

    enabled = {f"models.{m}={'true' if m in available else 'false'}" for m in MODELS}
    config = load_config(args.config, overrides + sorted(enabled))
    t0 = time.perf_counter()
    ds = orbit_budget.simulate(config, sc, law, epoch, times, law_name=args.attitude)
    wall = time.perf_counter() - t0
    print(f"{'whole orbit, ' + ' + '.join(available):<32}{1e3 * wall / len(times):>10.3f} ms/step  ({wall:.1f} s in all)")
    print(orbit_budget.format_summary(orbit_budget.summarise(ds), ds))


if __name__ == "__main__":
    main()
