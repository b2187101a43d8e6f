"""Benchmark of the radiation models on a ~100k-element mesh, and the Earth-element study.

    python scripts/bench_radiation.py [--config configs/box-wing.toml] [--max-edge 0.04]
                                      [--directions 1000] [--earth-cases 2]
                                      [--study-config configs/cubesat-3u.toml] [--no-convergence]

1. SRP for `--directions` random Sun directions through `analysis.evaluate` (visibility,
   per-element loads, sums), and raw Embree (`Visibility.occluded`) on the same rays
   (`Visibility.rays(d)`), in the same run: rays per second of each.
2. Albedo + Earth infrared with the default number of Earth elements for `--earth-cases`
   random attitudes, against raw Embree on the same Earth-element rays.
3. Convergence of albedo and infrared force on `--study-config` (default the 3U CubeSat
   with its deployed panels) with the number of Earth elements, against 3,072 elements,
   at 400 km and GEO and several Sun angles: the study behind `environment.earth_elements`.

Timings are wall-clock on whatever machine runs this; the rays are the same in both columns.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from disturb.analysis import Cases, evaluate
from disturb.config import load_config
from disturb.environment import from_config
from disturb.models import earth
from disturb.constants import EARTH_EQUATORIAL_RADIUS
from disturb.spacecraft import build_spacecraft

ROOT = Path(__file__).resolve().parent.parent


def units(n: int, seed: int) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def raw_embree(vis, directions: np.ndarray, samples: int | None = None) -> tuple[int, float]:
    """Rays and seconds of `Visibility.occluded` alone on each direction's rays."""
    rays, seconds = 0, 0.0
    for d in directions:
        _, origins, dirs = vis.rays(d, samples)
        t = time.perf_counter()
        vis.occluded(origins, dirs)
        seconds += time.perf_counter() - t
        rays += len(origins)
    return rays, seconds


def bench(config_path: Path, max_edge: float, n_dirs: int, n_earth: int) -> None:
    config = load_config(config_path, [f"visibility.max_edge={max_edge}"])
    t = time.perf_counter()
    sc = build_spacecraft(config)
    vis = sc.visibility
    build = time.perf_counter() - t
    env = from_config(config)
    print(f"mesh {config.mesh_path.name}: {len(sc):,} elements, {len(sc.blockers):,} in the scene, "
          f"{sc.samples} rays each, {vis.threads} threads; build + BVH {build:.2f} s")

    sun = units(n_dirs, 1)
    cases = Cases(sun, sun, np.broadcast_to([0.0, 0.0, 1.0], sun.shape))
    t = time.perf_counter()
    evaluate(sc, env, cases, ["srp"])
    srp_s = time.perf_counter() - t
    rays, raw_s = raw_embree(vis, sun)
    print(f"SRP, {n_dirs:,} Sun directions: {srp_s:.2f} s ({1e3 * srp_s / n_dirs:.1f} ms each), "
          f"{rays / srp_s / 1e6:.1f} Mray/s; raw Embree on the same {rays / 1e6:.0f} M rays: "
          f"{raw_s:.2f} s, {rays / raw_s / 1e6:.1f} Mray/s (evaluate at {raw_s / srp_s:.0%} of raw)")

    nadir, sun = units(n_earth, 2), units(n_earth, 3)
    cases = Cases(sun, sun, nadir)
    t = time.perf_counter()
    evaluate(sc, env, cases, ["albedo", "earth_ir"])
    earth_s = time.perf_counter() - t
    src = earth.sources(nadir, sun, env.radius / EARTH_EQUATORIAL_RADIUS, env.earth_elements)
    rays, raw_s = raw_embree(vis, src.direction.reshape(-1, 3), sc.earth_samples)
    k = src.direction.shape[1]
    print(f"albedo + infrared, {n_earth} attitudes x {k} Earth elements at {env.altitude / 1e3:.0f} km, "
          f"{sc.earth_samples} rays per element: "
          f"{earth_s:.2f} s ({earth_s / n_earth:.2f} s each), {rays / earth_s / 1e6:.1f} Mray/s; raw Embree on the "
          f"same {rays / 1e6:.0f} M rays: {raw_s:.2f} s, {rays / raw_s / 1e6:.1f} Mray/s")


def convergence(config_path: Path) -> None:
    """Worst relative force error over Sun angles per Earth-element count, vs 3,072.

    One ray per element: self-shadowing is the same for every count, and what is measured
    is the Earth discretisation alone.
    """
    config = load_config(config_path, ["visibility.samples=1"])
    sc = build_spacecraft(config)
    base = from_config(config)
    counts = (12, 48, 108, 192, 300, 768)
    print(f"\nEarth elements: worst |F - F_3072| / |F_3072| over the Sun at 0, 45, 80 deg "
          f"from the zenith and 4 attitudes ({config.mesh_path.name}, {len(sc):,} elements)")
    print(f"{'altitude':>10} {'model':>9} " + " ".join(f"{c:>8}" for c in counts))
    nadir = units(4, 7)
    for altitude in (400.0, 35786.0):
        worst = {m: np.zeros(len(counts)) for m in ("albedo", "earth_ir")}
        for theta_a in np.radians([0.0, 45.0, 80.0]):
            across = np.cross(nadir, units(4, 8))
            across /= np.linalg.norm(across, axis=1, keepdims=True)
            sun = np.cos(theta_a) * -nadir + np.sin(theta_a) * across
            cases = Cases(sun, sun, nadir)

            def force(n: int) -> dict[str, np.ndarray]:
                env = replace(base, earth_elements=n, altitude=altitude * 1e3)
                r = evaluate(sc, env, cases, ["albedo", "earth_ir"])
                return {m: r.by_model[m].force for m in worst}

            ref = force(3072)
            for i, n in enumerate(counts):
                got = force(n)
                for m in worst:
                    err = np.linalg.norm(got[m] - ref[m], axis=1) / np.linalg.norm(ref[m], axis=1)
                    worst[m][i] = max(worst[m][i], err.max())
        for m, e in worst.items():
            print(f"{altitude:>8.0f}km {m:>9} " + " ".join(f"{x:>8.1e}" for x in e))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", type=Path, default=ROOT / "configs" / "box-wing.toml")
    p.add_argument("--max-edge", type=float, default=0.04, help="refinement, m (0.04: ~86k elements on box-wing)")
    p.add_argument("--directions", type=int, default=1000)
    p.add_argument("--earth-cases", type=int, default=2)
    p.add_argument("--study-config", type=Path, default=ROOT / "configs" / "cubesat-3u.toml")
    p.add_argument("--no-convergence", action="store_true")
    args = p.parse_args()
    bench(args.config, args.max_edge, args.directions, args.earth_cases)
    if not args.no_convergence:
        convergence(args.study_config)


if __name__ == "__main__":
    main()
