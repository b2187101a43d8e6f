"""Benchmark the command line's start-up: whole `disturb` processes, median of N runs.

Times, as the shell sees them (interpreter start, imports, work, exit),

- `disturb --help` (the parser alone: no mesh, no model),
- `disturb run configs/cubesat-3u.toml` (one attitude of the bundled 3U CubeSat),

each run as `python -m disturb.cli` in a source tree (so it imports that tree's package), so this tree and a
baseline checkout (`--baseline DIR`, e.g. an export of an older commit) are measured in the
same run, interleaved, under the same load. The machine is shared: compare the columns of
one run, not figures from different runs; the CPU seconds (user + system of the process)
are the steadier figure under load. Goals (issue 12): `--help` <= 0.25 s, `run` <= 0.45 s.

The children run without PYTHONDONTWRITEBYTECODE (which this environment sets), so they
write and then use .pyc caches as an installed package does: without them every run
recompiles the package, which users never see.

Usage: python scripts/bench_startup.py [--repeat 5] [--baseline DIR]
See also `python -X importtime -m disturb.cli --help` for where the import time goes.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = {
    "disturb --help": ["--help"],
    "disturb run configs/cubesat-3u.toml": ["run", str(ROOT / "configs" / "cubesat-3u.toml")],
}
GOALS = {"disturb --help": 0.25, "disturb run configs/cubesat-3u.toml": 0.45}
# Floors, timed alongside: what `--help` (argparse and numpy) and `run` (numpy and Embree:
# the mesh, its topology and erf need nothing else) cannot go below.
FLOORS = {"python -c 'import numpy'": "import argparse, numpy",
          "python -c 'import numpy, embreex'": "import numpy, embreex.rtcore_scene"}
# The environment of every child: caches written and used, as users have them.
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def once(tree: Path, args: list[str]) -> tuple[float, float]:
    """Wall-clock and CPU seconds of one `python -m disturb.cli ARGS` run on `tree`'s package."""
    # `-m` puts the working directory first on sys.path: run in the tree, not in ROOT.
    env = {**ENV, "PYTHONPATH": str(tree)}
    cpu, start = children_cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "disturb.cli", *args], cwd=tree, env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start, children_cpu() - cpu


def floor(code: str) -> tuple[float, float]:
    """Wall-clock and CPU seconds of one `python -c CODE`."""
    cpu, start = children_cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-c", code], env=ENV, check=True)
    return time.perf_counter() - start, children_cpu() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per command and tree (median reported)")
    parser.add_argument("--baseline", type=Path, help="another source tree to time in the same run")
    args = parser.parse_args()
    trees = {"this tree": ROOT, **({"baseline": args.baseline.resolve()} if args.baseline else {})}
    for tree in trees.values():  # compile the .pyc files before timing
        for command in COMMANDS.values():
            once(tree, command)
    times: dict[tuple[str, str], list[tuple[float, float]]] = {(c, t): [] for c in COMMANDS for t in trees}
    floors: dict[str, list[tuple[float, float]]] = {name: [] for name in FLOORS}
    for _ in range(args.repeat):
        for name, command in COMMANDS.items():
            for label, tree in trees.items():
                times[name, label].append(once(tree, command))
        for name, code in FLOORS.items():
            floors[name].append(floor(code))
    median = lambda runs: "  ".join(f"{statistics.median(r[k] for r in runs):>6.3f}" for k in (0, 1))
    print(f"median of {args.repeat} runs, wall and CPU s ({os.cpu_count()} cores, load {os.getloadavg()[0]:.2f})")
    print(f"{'command':<40}" + "".join(f"{label + ' wall  cpu':>20}" for label in trees) + f"{'goal':>8}")
    for name in COMMANDS:
        print(f"{name:<40}" + "".join(f"{median(times[name, label]):>20}" for label in trees) + f"{GOALS[name]:>8.2f}")
    for name in FLOORS:
        print(f"{name:<40}{median(floors[name]):>20}   (floor)")


if __name__ == "__main__":
    main()
