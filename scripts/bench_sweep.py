"""Benchmark: a full-sphere lookup table (aero + SRP) against raw Embree occlusion for the same rays.

The spacecraft is the box-wing satellite (bus, booms, two-sided arrays) refined to about
100k elements, 16 rays each. The sweep is `--sphere 5` (72 x 37 = 2,664 directions) with
the Sun along the flow, so aero and SRP share one ray cast per direction. In the same run
the same rays are cast again through the bare Embree query (`Visibility.rays(d)` then
`Visibility.occluded`), and the sweep's time is compared with that; `Visibility.lit` alone
for the same directions splits the rest into visibility and model arithmetic. Wall and
CPU time (all threads) are both shown: on a shared machine the CPU times are the steadier.

    python scripts/bench_sweep.py [--elements 100000] [--step 5] [--samples 16] [--out table.nc]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from disturb import attitude, sweep as sweeps, tables
from disturb.config import load_config
from disturb.geometry import load_surface, refine

ROOT = Path(__file__).resolve().parents[1]
CONFIG = """
[spacecraft]
mesh = "{mesh}"
mass = 500.0
[materials.cell]
specular = 0.05
diffuse = 0.05
[groups.array]
material = "cell"
two_sided = true
[groups.array2]
material = "cell"
two_sided = true
[models]
aero = true
srp = true
[visibility]
samples = {samples}
max_edge = {edge}
"""


def edge_for(elements: int) -> float:
    """The largest refinement edge (in 10 % steps from 1 m) that gives at least `elements` triangles."""
    surface = load_surface(ROOT / "meshes" / "box-wing.obj")
    edge = 1.0
    while len(refine(surface, edge)[0]) < elements:
        edge *= 0.9
    return edge


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--elements", type=int, default=100_000)
    p.add_argument("--step", type=float, default=5.0, help="sphere grid step, degrees")
    p.add_argument("--samples", type=int, default=16)
    p.add_argument("--out", type=Path, help="also write the table (.nc, .csv or .xml)")
    args = p.parse_args()

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "box-wing.toml"
        path.write_text(CONFIG.format(mesh=(ROOT / "meshes" / "box-wing.obj").as_posix(), samples=args.samples, edge=edge_for(args.elements)))
        config = load_config(path)
        sweep = attitude.sphere_grid(args.step)

        t0 = time.perf_counter()
        files = sweeps.mesh_files(config)
        sc = sweeps.Source(sweeps.files_digest(files)).spacecraft(config)
        build = time.perf_counter() - t0
        vis = sc.visibility
        print(f"mesh: box-wing, {len(sc):,} exposed elements, {len(sc.blockers):,} in the scene, "
              f"{vis.samples} rays each, {vis.threads} threads; build {build:.2f} s")

        wall, cpu = time.perf_counter(), time.process_time()
        table = sweeps.build_table(config, sweep, progress=True, spacecraft=sc)  # built above, timed apart
        sweep_time = (time.perf_counter() - wall, time.process_time() - cpu)

        rays, setup, occlusion = 0, np.zeros(2), np.zeros(2)
        flows = table.flow_B.values.reshape(-1, 3)
        for d in flows:
            t0 = np.array([time.perf_counter(), time.process_time()])
            _, origins, directions = vis.rays(d)
            t1 = np.array([time.perf_counter(), time.process_time()])
            vis.occluded(origins, directions)
            setup += t1 - t0
            occlusion += np.array([time.perf_counter(), time.process_time()]) - t1
            rays += len(origins)

        lit = np.zeros(2)
        for a in range(0, len(flows), 16):  # the batches an evaluate of this mesh uses, about
            t0 = np.array([time.perf_counter(), time.process_time()])
            vis.lit(flows[a : a + 16])
            lit += np.array([time.perf_counter(), time.process_time()]) - t0

    n = len(sweep)
    print(f"sweep: {n:,} directions (--sphere {args.step:g}), aero + SRP, {rays:,} rays")
    rows = (("table (aero + SRP)", sweep_time), ("Visibility.lit", lit), ("rays + occluded", setup + occlusion), ("occluded only", occlusion))
    print(f"  {'':20}{'wall s':>9}{'att/s':>9}{'Mray/s':>9}{'cpu s':>9}")
    for name, (w, c) in rows:
        print(f"  {name:20}{w:9.2f}{n / w:9.1f}{rays / w / 1e6:9.2f}{c:9.2f}")
    for what, i in (("wall", 0), ("cpu", 1)):
        print(f"  ratio ({what}): table / occluded {sweep_time[i] / occlusion[i]:.2f}x (target 1.5x), "
              f"table / (rays + occluded) {sweep_time[i] / (setup + occlusion)[i]:.2f}x, table / lit {sweep_time[i] / lit[i]:.2f}x")
    if args.out:
        tables.write_table(table, args.out)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
