#!/usr/bin/env python
"""Benchmark of the aerodynamic path: visibility rays against per-element physics.

The box-wing spacecraft (meshes/box-wing.obj: a bus with two-sided solar arrays on booms,
which the bus shades at many attitudes) is refined to about 100,000 exposed elements. One
attitude and a sweep of attitudes go through `analysis.evaluate`, the path of `disturb run`
and `disturb sweep`; the time inside `Visibility.lit` (Embree rays, lit fractions and lit
centroids) is reported apart from the physics (`aero.surface_loads` and `loads.total_surface`).

    python scripts/bench_aero.py [--attitudes 1000] [--max-edge 0.035] [--samples 16] [--threads 0]
                                 [--gas-surface NAME] [--species]

`--gas-surface` picks the model (`models.gas_surface`); `--species` takes the free stream from
NRLMSIS at 400 km (F10.7 = 150, Ap = 15), the eight species it gives summed by mass, instead of
the seed atmosphere's one mean gas.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
from rich.progress import Progress

from disturb import spacecraft
from disturb.analysis import Cases, evaluate
from disturb.config import from_dict
from disturb.environment import from_config
from disturb.models import aero
from disturb.models.gas_surface import MODELS
from disturb.spacecraft import build_spacecraft

ROOT = Path(__file__).resolve().parents[1]
CHUNK = 100  # attitudes per evaluate call of the sweep (progress granularity)


def timed(table: dict[str, float], name: str, func):
    """`func` that adds its wall time to `table[name]`."""

    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return func(*args, **kwargs)
        finally:
            table[name] += time.perf_counter() - t0

    return wrapper


def directions(n: int) -> np.ndarray:
    """About `n` flow directions d(alpha, beta) on an angle grid over the whole sphere."""
    n_beta = max(1, int(round(np.sqrt(n / 1.6))))
    n_alpha = int(np.ceil(n / n_beta))
    a, b = np.meshgrid(np.linspace(-np.pi, np.pi, n_alpha, endpoint=False), np.linspace(-1.5, 1.5, n_beta))
    a, b = a.ravel()[:n], b.ravel()[:n]
    return np.column_stack([np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)])


def run(sc, env, d: np.ndarray, table: dict[str, float], progress: Progress | None = None, model: str = "schaaf-chambre") -> float:
    """Evaluate the aerodynamics at every direction of `d`; return the wall time."""
    task = progress.add_task("sweep", total=len(d)) if progress else None
    t0 = time.perf_counter()
    for a in range(0, len(d), CHUNK):
        part = d[a : a + CHUNK]
        evaluate(sc, env, Cases(part, part, -part), ["aero"], model)
        if progress:
            progress.advance(task, len(part))
    return time.perf_counter() - t0


def report(label: str, wall: float, table: dict[str, float], rays: int) -> None:
    vis, phys = table["visibility"], table["surface_loads"] + table["total"]
    print(f"{label}: {wall:8.3f} s wall")
    print(f"  visibility {vis:8.3f} s  ({rays:,} rays, {rays / vis / 1e6:6.2f} Mray/s)")
    print(f"  physics    {phys:8.3f} s  (surface_loads {table['surface_loads']:.3f} s, total_surface {table['total']:.3f} s)"
          f"  = {phys / vis:.2f} x visibility")
    print(f"  other      {wall - vis - phys:8.3f} s  (coefficients, concatenation)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--attitudes", type=int, default=1000, help="attitudes of the sweep (default 1000)")
    parser.add_argument("--max-edge", type=float, default=0.035, help="refinement edge, m (default 0.035: 86,050 elements)")
    parser.add_argument("--samples", type=int, default=16, help="rays per element (default 16)")
    parser.add_argument("--threads", type=int, default=0, help="threads calling Embree (default all cores)")
    parser.add_argument("--gas-surface", default="schaaf-chambre", choices=list(MODELS), help="gas-surface model (default schaaf-chambre)")
    parser.add_argument("--species", action="store_true", help="NRLMSIS's eight species instead of one mean gas")
    args = parser.parse_args()

    config = from_dict({
        "spacecraft": {"mesh": str(ROOT / "meshes" / "box-wing.obj")},
        "groups": {"array": {"two_sided": True}, "array2": {"two_sided": True}},
        "environment": {"altitude_km": 400.0, **({"atmosphere": "nrlmsis", "f107": 150.0, "f107a": 150.0, "ap": 15.0} if args.species else {})},
        "models": {"aero": True, "srp": False, "gas_surface": args.gas_surface},
        "visibility": {"samples": args.samples, "max_edge": args.max_edge, "threads": args.threads},
    })
    t0 = time.perf_counter()
    sc = build_spacecraft(config)
    env = from_config(config)
    t1 = time.perf_counter()
    vis = sc.visibility
    t2 = time.perf_counter()
    print(f"box-wing: {len(sc):,} exposed elements ({int(sc.back.sum()):,} back faces), {len(sc.blockers):,} in the scene, "
          f"{sc.samples} rays per element, {vis.threads} Embree threads")
    print(f"gas-surface {args.gas_surface}, {len(env.stream.species)} species ({', '.join(env.stream.species)})")
    print(f"build: spacecraft {t1 - t0:.2f} s, Embree scene and sample points {t2 - t1:.2f} s")

    table: dict[str, float] = defaultdict(float)
    vis.lit = timed(table, "visibility", vis.lit)
    aero.surface_loads = timed(table, "surface_loads", aero.surface_loads)
    spacecraft.total_surface = timed(table, "total", spacecraft.total_surface)

    front = lambda d: int((d @ sc.surface.normals.T > 0).sum()) * sc.samples  # rays cast for directions d
    one = directions(7)[3:4]
    run(sc, env, one, defaultdict(float), model=args.gas_surface)  # warm-up: thread pool, first-touch allocations
    table.clear()
    report("1 attitude", run(sc, env, one, table, model=args.gas_surface), table, front(one))

    d = directions(args.attitudes)
    table.clear()
    with Progress(transient=True) as progress:
        wall = run(sc, env, d, table, progress, args.gas_surface)
    report(f"{len(d):,} attitudes", wall, table, front(d))
    pairs = len(d) * len(sc)
    print(f"  per attitude {wall / len(d) * 1e3:.1f} ms; per element-attitude: visibility {table['visibility'] / pairs * 1e9:.0f} ns,"
          f" physics {(table['surface_loads'] + table['total']) / pairs * 1e9:.0f} ns")


if __name__ == "__main__":
    main()
