"""Benchmark: full visibility (lit fraction and centroid) against raw Embree occlusion.

The mesh is the box-wing satellite refined to about 100k elements (self-shadowing from the
arrays and booms). For each thread count the same directions are evaluated three times:
`Visibility.lit` (ray set-up, Embree, lit fraction and lit centroid), the bare Embree
occlusion calls on the same prepared rays, and `Visibility.lit` with the boxes in front of the
faces lighting whole the elements whose every ray misses them (`raytrace.LitFilter`: what the
evaluations that trace, or that ask for many rays, use; the boxes' build timed apart). The ratio
of the first two rates is the overhead; the rate of the third counts every ray, cast or not.

    python scripts/bench_visibility.py [--elements 100000] [--directions 40] [--samples 16]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from disturb.config import load_config
from disturb.geometry import load_surface, refine
from disturb.spacecraft import build_spacecraft

ROOT = Path(__file__).resolve().parents[1]


def benchmark_edge(elements: int) -> float:
    """The longest edge (`visibility.max_edge`) that refines the box-wing to at least `elements` elements."""
    surface = load_surface(ROOT / "meshes" / "box-wing.obj")
    edge = 1.0
    while len(refine(surface, edge)[0]) < elements:
        edge *= 0.9
    return edge


def directions(n: int, seed: int = 1) -> np.ndarray:
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--elements", type=int, default=100_000)
    p.add_argument("--directions", type=int, default=40)
    p.add_argument("--samples", type=int, default=16)
    args = p.parse_args()

    edge = benchmark_edge(args.elements)
    dirs = directions(args.directions)
    for threads in (1, 2):
        sc = build_spacecraft(load_config(ROOT / "configs" / "box-wing.toml", [
            f"visibility.max_edge={edge}", f"visibility.samples={args.samples}", f"visibility.threads={threads}"]))
        if threads == 1:
            print(f"mesh: box-wing refined to {len(sc):,} elements, {args.samples} rays per element, {len(dirs)} directions")
        t0 = time.perf_counter()
        vis = sc.visibility
        build = time.perf_counter() - t0
        vis.lit(dirs[:2])  # warm-up: first Embree calls commit the scene

        rays = [vis.rays(d) for d in dirs]
        n_rays = sum(len(o) for _, o, _ in rays)
        t0 = time.perf_counter()
        for _, origins, d in rays:
            vis.occluded(origins, d)
        raw = time.perf_counter() - t0

        t0 = time.perf_counter()
        every = vis.lit(dirs)
        full = time.perf_counter() - t0

        t0 = time.perf_counter()
        let_go = sc.tracer.lit_filter(len(dirs))
        boxes = time.perf_counter() - t0
        vis.lit(dirs[:2], let_go=let_go)  # warm-up: the compiled test, the sample origins' boxes
        t0 = time.perf_counter()
        boxed = vis.lit(dirs, let_go=let_go)
        filtered = time.perf_counter() - t0
        assert np.array_equal(boxed.fraction, every.fraction), "the boxes changed a lit fraction"
        print(
            f"threads {threads}: scene+samples {build:.2f} s | raw Embree {n_rays / raw / 1e6:6.2f} Mray/s | "
            f"full visibility {n_rays / full / 1e6:6.2f} Mray/s | ratio {raw / full:.0%} | "
            f"with the boxes ({boxes:.2f} s to build) {n_rays / filtered / 1e6:6.2f} Mray/s, {full / filtered:.2f}x"
        )


if __name__ == "__main__":
    main()
