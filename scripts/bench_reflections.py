"""Benchmark of the multiple-reflection models against raw Embree closest-hit queries, in one run.

    python scripts/bench_reflections.py [--directions 3] [--attitudes 0,30,60,90] [--threads 2]
                                        [--earth-elements 48,192] [--only srp|earth|tpmc]

1. SRP with `radiation.bounces = 3` (4 diffuse rays per primary diffuse reflection) on the
   box-wing refined to 86,002 elements (`visibility.max_edge = 0.04`), through
   `analysis.evaluate` for `--directions` random Sun directions: every ray it casts (the
   lit-fraction rays, which the bounces start from, and every reflected ray) per second, against raw
   `Visibility.closest` on as many rays from the same sample points in cosine-weighted
   directions; and a profile of one direction on one thread that says where the time goes.
2. Albedo and Earth infrared with 3 bounces on the same box-wing, each Earth-cap element's
   light traced on (`--earth-elements` cap elements): seconds per attitude against the
   single-bounce models, and what the bounced light changes.
3. TPMC drag of the bundled 3U CubeSat (deployed panels) to 0.5 % standard error at each
   angle of attack of `--attitudes`: seconds per attitude, the molecule-segment rate (of the
   whole attitude, and of `tpmc.evaluate` alone) against raw Embree closest hits on exactly
   the rays that attitude's molecules traced (recorded: the backward rays of the molecules drawn
   where they meet the spacecraft, and the re-emissions), as many threads, in bare calls as TPMC
   makes them (hit ids only: the faster of `CHUNK`s through a pool and one call a thread on equal
   parts; an attitude's 17 k rays are one `CHUNK`, one thread) and through `Visibility.closest`,
   every column timed in turn with the others; the TPMC-minus-panel differences with
   their standard errors; every attitude in one call (as a sweep's chunk: whole attitudes on
   each thread) against bare Embree on its rays; and the batches of one attitude on one thread
   with Embree, the compiled pass and (apart, on as many molecules) the seeding timed.
   Measured at load 0.5-0.8 on 2 shared cores (six runs): 0.005-0.009 s per attitude (8,192
   molecules), 1.8-3.2 M segments/s (3.6-6.2 in `tpmc.evaluate` alone), 13-19 % of bare Embree on
   the same rays (11-21 M/s, one call a thread) for the whole attitude and 23-33 % for
   `tpmc.evaluate`, 25-33 % for the four attitudes in one call (0.003-0.004 s each); on one thread
   24-27 %, Embree 31-39 % of the batches, seeding 22-29 %, the interactions 30-37 %, Python 7-9 %.

Timings are wall-clock on whatever machine runs this (shared machines are noisy); both
columns of each comparison are measured in the same run, on the same number of rays.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from disturb.analysis import Cases, evaluate
from disturb.attitude import flow_direction, from_angles
from disturb.config import load_config
from disturb.environment import from_config
from disturb.models import bounces, draws, molecules, tpmc
from disturb.raytrace import TraceSettings, cosine_directions
from disturb.spacecraft import build_spacecraft
from disturb.visibility import CHUNK, single_threaded_blas

ROOT = Path(__file__).resolve().parent.parent
# Timings are kept the fastest of this many runs; TPMC's (a tenth of a second each, both columns) of more.
REPEAT = 3
REPEAT_TPMC = 7


def units(n: int, seed: int) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def best(run, repeat: int = REPEAT):
    """(Fewest seconds of `repeat` calls of `run`, its last result): the least disturbed by other work on a shared machine."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t)
    return min(times), out


def fastest(runs: dict, repeat: int) -> dict[str, float]:
    """Fewest seconds of each of `runs` (name: call) over `repeat` rounds that call each once in turn: a slow
    spell of a shared machine then slows every column alike, and their ratios hold."""
    out = dict.fromkeys(runs, np.inf)
    for _ in range(repeat):
        for name, run in runs.items():
            t = time.perf_counter()
            run()
            out[name] = min(out[name], time.perf_counter() - t)
    return out


def bare_calls(hits_of, pool: ThreadPoolExecutor, threads: int, o: np.ndarray, d: np.ndarray) -> dict:
    """Raw Embree closest hits (`hits_of`, TPMC's bare call) on the rays `o`, `d`, as two columns for `fastest`: in
    `CHUNK`s through `pool`, and in one call a thread on `threads` equal parts (this thread and the pool's), which
    spends the least on hand-offs; the baseline is the faster of the two."""
    origins, directions = np.array_split(o, threads), np.array_split(d, threads)  # views: rows stay contiguous

    def halves():
        rest = [pool.submit(hits_of, a, b) for a, b in zip(origins[1:], directions[1:])]
        hits_of(origins[0], directions[0])
        return [r.result() for r in rest]

    return {"bare": lambda: list(pool.map(lambda a: hits_of(o[a : a + CHUNK], d[a : a + CHUNK]), range(0, len(o), CHUNK))),
            "parts": halves}


def baseline(t: dict[str, float]) -> float:
    """Seconds of the raw Embree baseline among `fastest`'s columns: the faster of `bare_calls`' two."""
    return min(t["bare"], t["parts"])


def raw_closest(vis, origins: np.ndarray, directions: np.ndarray) -> float:
    """Seconds of `Visibility.closest` alone on float32 rays."""
    o, d = np.ascontiguousarray(origins, np.float32), np.ascontiguousarray(directions, np.float32)
    t = time.perf_counter()
    vis.closest(o, d)
    return time.perf_counter() - t


def bench_srp(n_dirs: int, threads: int) -> None:
    config = load_config(ROOT / "configs/box-wing.toml", ["visibility.max_edge=0.04", f"visibility.threads={threads}"])
    sc = build_spacecraft(config)
    env, vis, s = from_config(config), sc.visibility, sc.surface
    settings = TraceSettings(bounces=3, diffuse_rays=4)
    sun = units(n_dirs, 1)
    cases = Cases(sun, sun, -sun)
    evaluate(sc, env, cases[:1], ["srp"], tracing=settings)  # warm-up: scene, sample points, compiled kernels
    t = time.perf_counter()
    one = evaluate(sc, env, cases, ["srp"])
    t_one = time.perf_counter() - t
    t = time.perf_counter()
    three = evaluate(sc, env, cases, ["srp"], tracing=settings)
    t_three = time.perf_counter() - t
    _, budgets = bounces.secondary_loads(sc.tracer, s.normals, s.areas, sc.material, sun,
                                         np.full(n_dirs, env.eclipsed_solar_pressure), settings)
    lit_rays = sum(len(vis.rays(d)[1]) for d in sun)
    rays = lit_rays + sum(b.closest_rays for b in budgets)  # evaluate traces on from the lit-fraction rays
    # Raw closest hits on as many rays: sample points of the lit elements, cosine-weighted directions.
    raw, count = 0.0, 0
    rng = np.random.default_rng(0)
    for d, b in zip(sun, budgets):
        front, origins, _ = vis.rays(d)
        element = np.repeat(front, vis.samples)
        blocker = sc.tracer.blocker_of[element]
        side = np.sign(np.einsum("rk,rk->r", s.normals[element], sc.tracer.normals[blocker]))
        k = max(1, round((b.occlusion_rays + b.closest_rays) / len(origins)))
        directions = cosine_directions(sc.tracer.frames(blocker, side), k, rng)
        raw += raw_closest(vis, np.tile(origins, (k, 1)), directions)
        count += len(directions)
    raw_rate = count / raw
    rate = rays / t_three
    change = np.linalg.norm(three.by_model["srp"].force - one.by_model["srp"].force, axis=1) / np.linalg.norm(one.by_model["srp"].force, axis=1)
    print(f"SRP, box-wing {len(sc):,} elements, {n_dirs} Sun directions, {threads} threads")
    print(f"  single bounce: {t_one / n_dirs:.3f} s per direction")
    print(f"  3 bounces:     {t_three / n_dirs:.3f} s per direction, {rays / n_dirs / 1e6:.2f} M rays each "
          f"({sum(b.closest_rays for b in budgets) / n_dirs / 1e6:.2f} M closest-hit)")
    print(f"  ray rate {rate / 1e6:.2f} M/s vs raw closest-hit {raw_rate / 1e6:.2f} M/s on {count / n_dirs / 1e6:.2f} M rays "
          f"per direction: {rate / raw_rate:.0%}")
    print(f"  secondary light changes |F| by {', '.join(f'{c:.2%}' for c in change)}; "
          f"bookkeeping |absorbed + escaped - incident| / incident <= "
          f"{max(abs(b.absorbed + b.escaped - b.incident) / b.incident for b in budgets):.1e}")

    # Where the time goes: the secondary light of one direction on one thread, by function.
    single = build_spacecraft(load_config(ROOT / "configs/box-wing.toml", ["visibility.max_edge=0.04", "visibility.threads=1"]))
    trace = lambda: bounces.secondary_loads(single.tracer, s.normals, s.areas, single.material, sun[:1], np.ones(1), settings)
    trace()  # warm-up
    profile = cProfile.Profile()
    profile.enable()
    trace()
    profile.disable()
    stats = pstats.Stats(profile).stats
    own = lambda file, *names: sum(v[2] for f, v in stats.items() if f[0].endswith(file) and f[2] in names)
    whole = sum(v[3] for f, v in stats.items() if f[2] == "secondary_loads")
    parts = {"Embree closest hit": own("visibility.py", "_closest"), "Embree occlusion": own("visibility.py", "_run"),
             "hits (settle)": own("bounce_kernels.py", "settle"), "lit rays (first_reflections)": own("bounce_kernels.py", "first_reflections"),
             "diffuse rays (copies)": own("bounce_kernels.py", "diffuse_copies", "diffuse_places"),
             "Lambertian draws (numpy)": own("bounces.py", "_lambertian", "part")}
    print(f"  one direction on one thread: {whole:.2f} s; " + ", ".join(f"{k} {v / whole:.0%}" for k, v in parts.items())
          + f", rest {1 - sum(parts.values()) / whole:.0%}")


def bench_earth(threads: int, elements: list[int]) -> None:
    """Albedo and Earth infrared of the box-wing with 3 bounces against single-bounce, per attitude."""
    for e in elements:
        config = load_config(ROOT / "configs/box-wing.toml", ["visibility.max_edge=0.04", f"visibility.threads={threads}",
                                                              f"environment.earth_elements={e}"])
        sc, env = build_spacecraft(config), from_config(config)
        sun, nadir = units(2, 2), units(2, 3)
        nadir *= -np.sign(np.einsum("mk,mk->m", sun, nadir))[:, None]  # the sunlit side of the Earth in view
        cases = Cases(sun, sun, nadir)
        settings = TraceSettings(bounces=3, diffuse_rays=4)
        models = ["albedo", "earth_ir"]
        evaluate(sc, env, cases[:1], models, tracing=settings)  # warm-up
        seconds, results = [], []
        for tracing in (None, settings):
            sc.earth_cache.clear()  # every attitude casts its rays
            t = time.perf_counter()
            results.append(evaluate(sc, env, cases, models, tracing=tracing))
            seconds.append((time.perf_counter() - t) / len(cases))
        change = {m: np.linalg.norm(results[1].by_model[m].force - results[0].by_model[m].force, axis=1)
                  / np.linalg.norm(results[0].by_model[m].force, axis=1) for m in models}
        print(f"\nAlbedo + Earth IR, box-wing {len(sc):,} elements, {3 * round(np.sqrt(e / 3)) ** 2} Earth elements, "
              f"{sc.earth_samples} rays per element and Earth element, {threads} threads")
        print(f"  single bounce {seconds[0]:.2f} s per attitude, 3 bounces {seconds[1]:.2f} s per attitude; "
              + "; ".join(f"{m} |F| changes by {', '.join(f'{c:.2%}' for c in v)}" for m, v in change.items()))


def recorded(tracer, run):
    """(`run()`, and the origins and directions (float32) of every ray TPMC traced in it through `tracer`, in order)."""
    rays, hits_of = [], tracer.hits
    tracer.hits = lambda o, d: (rays.append((o.copy(), d.copy())), hits_of(o, d))[1]
    try:
        with single_threaded_blas():
            out = run()
    finally:
        del tracer.hits
    return out, np.concatenate([r[0] for r in rays]), np.concatenate([r[1] for r in rays])


def bench_tpmc(attitudes: list[float], threads: int) -> None:
    config = load_config(ROOT / "configs/cubesat-3u.toml", [f"visibility.threads={threads}"])
    sc = build_spacecraft(config)
    env, vis, tracer = from_config(config), sc.visibility, sc.tracer
    settings = TraceSettings(aero_method="tpmc", standard_error=0.005)
    st, model = env.stream, config["models"]["gas_surface"]
    print(f"\nTPMC drag, 3U CubeSat with deployed panels, {len(sc):,} elements, s = {st.speed_ratio:.2f}, "
          f"target 0.5 % SE, {threads} threads; rates in M segments (rays) per second, fastest of {REPEAT_TPMC}")
    evaluate(sc, env, Cases(np.array([[1.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0, 0, 1.0]])), ["aero"], model,
             tracing=TraceSettings(aero_method="tpmc", molecules=50_000))  # warm-up
    print("  aoa  s/attitude  molecules  segments  hits  TPMC rate (attitude / tpmc)  raw Embree  Visibility.closest  "
          "ratio   CD panel  CD tpmc +- SE     d(CD)/SE  Cmy panel  Cmy tpmc +- SE")
    pool = ThreadPoolExecutor(threads)
    hits_of = tracer.hits
    for aoa in attitudes:
        flow = flow_direction_of(aoa)
        cases = Cases(flow, flow, np.array([[0.0, 0.0, 1.0]]))
        panel = evaluate(sc, env, cases, ["aero"], model)
        whole = lambda: evaluate(sc, env, cases, ["aero"], model, tracing=settings)
        tpmc_only = lambda: tpmc.evaluate(tracer, sc.material, flow, st, settings, sc.center_of_mass, model).runs[0]
        traced = whole()
        # Every ray this attitude's molecules traced (the backward rays, then re-emissions), in the order traced.
        run, o, d = recorded(tracer, tpmc_only)
        hits = np.mean(hits_of(o, d) >= 0)
        # Raw Embree on exactly those rays, as many threads: bare closest-hit calls (what TPMC calls), and
        # `Visibility.closest` (with its merge of scenes in numpy).
        with single_threaded_blas():
            t = fastest({"whole": whole, "tpmc": tpmc_only, **bare_calls(hits_of, pool, threads, o, d),
                         "vis": lambda: vis.closest(o, d)}, REPEAT_TPMC)
        seconds, tpmc_seconds = t["whole"], t["tpmc"]
        raw, raw_vis = len(o) / baseline(t), len(o) / t["vis"]
        rate, rate_tpmc = run.segments / seconds, run.segments / tpmc_seconds
        se = traced.standard_error
        cd_p, cd_t, cd_se = panel.coefficients["CD"][0], traced.coefficients["CD"][0], se["CD"][0]
        print(f"  {aoa:3.0f}  {seconds:10.3f}  {run.molecules:9,d}  {run.segments:8,d}  {hits:4.0%}  {rate / 1e6:12.2f} / "
              f"{rate_tpmc / 1e6:4.2f}  {raw / 1e6:10.2f}  {raw_vis / 1e6:18.2f}  "
              f"{rate / raw:4.0%}/{rate_tpmc / raw:4.0%}  {cd_p:8.4f}  {cd_t:7.4f} +- {cd_se:.4f}  {(cd_t - cd_p) / cd_se:8.1f}  "
              f"{panel.coefficients['Cmy'][0]:9.5f}  {traced.coefficients['Cmy'][0]:8.5f} +- {se['Cmy'][0]:.5f}")
    print("  ratio: TPMC rate (whole attitude / tpmc.evaluate alone) over raw Embree on TPMC's own rays")

    # Every attitude in one call (as a sweep's chunk makes it): whole attitudes on each thread (`ATTITUDES_PER_THREAD`).
    flows = np.concatenate([flow_direction_of(a) for a in attitudes])
    together = lambda: tpmc.evaluate(tracer, sc.material, flows, st, settings, sc.center_of_mass, model).runs
    runs, o, d = recorded(tracer, together)
    with single_threaded_blas():
        t = fastest({"tpmc": together, **bare_calls(hits_of, pool, threads, o, d)}, REPEAT_TPMC)
    t["bare"] = baseline(t)
    segments = sum(r.segments for r in runs)
    mode = "whole attitudes on each thread" if len(flows) >= tpmc.ATTITUDES_PER_THREAD * threads else "batches on every thread"
    print(f"  the {len(flows)} attitudes in one call ({mode}): {t['tpmc'] / len(flows):.3f} s per attitude, "
          f"{segments / t['tpmc'] / 1e6:.2f} M segments/s, raw Embree {len(o) / t['bare'] / 1e6:.2f} M/s on the same rays: "
          f"{t['bare'] / t['tpmc'] * segments / len(o):.0%}")

    # The same comparison on one thread (the first attitude, `tpmc.evaluate` alone): two threads share this
    # machine's caches (and, in a VM, perhaps one physical core), which costs TPMC's compiled work more than Embree.
    one = build_spacecraft(load_config(ROOT / "configs/cubesat-3u.toml", ["visibility.threads=1"]))
    flow = flow_direction_of(attitudes[0])
    alone = lambda: tpmc.evaluate(one.tracer, one.material, flow, st, settings, one.center_of_mass, model).runs[0]
    run, o, d = recorded(one.tracer, alone)
    with single_threaded_blas():
        t = fastest({"tpmc": alone, "bare": lambda: [hits_of(o[a : a + CHUNK], d[a : a + CHUNK]) for a in range(0, len(o), CHUNK)],
                     "parts": lambda: hits_of(o, d)}, REPEAT_TPMC)
    t["bare"] = baseline(t)
    print(f"  one thread, aoa {attitudes[0]:.0f}: TPMC {run.segments / t['tpmc'] / 1e6:.2f} M segments/s, raw Embree "
          f"{len(o) / t['bare'] / 1e6:.2f} M/s on the same rays: {t['bare'] / t['tpmc'] * len(o) / run.segments:.0%}")

    # Where the time goes: the batches of one attitude on this thread, each compiled loop and Embree timed apart.
    # Embree's share is also TPMC's rate over raw Embree's on the same rays, one thread each: a ratio a shared
    # machine disturbs less than the two-thread one (where either may get less than two cores).
    flow = flow_direction_of(attitudes[0])
    gas = tpmc._Gas.of(sc.material, st, tpmc.kernel_name(settings.kernel, model))
    inflow = gas.inflow(tracer, -st.speed * flow[0], st.density)
    parts: dict[str, float] = {}

    def timed(name, f):
        def call(*args):
            t = time.perf_counter()
            out = f(*args)
            parts[name] = parts.get(name, 0.0) + time.perf_counter() - t
            return out
        return call

    def batches():
        parts.clear()
        t = time.perf_counter()
        segments = sum(tpmc._batch(tracer, gas, inflow, tpmc.BATCH, draws.generator_state(b))[4] for b in range(tpmc.ROUND))
        return time.perf_counter() - t, dict(parts), segments

    compiled = {"advance": molecules.advance}
    tracer.hits = timed("Embree closest hit", hits_of)
    for name, f in compiled.items():
        setattr(molecules, name, timed(name, f))
    try:
        with single_threaded_blas():
            whole, split, segments = min((batches() for _ in range(REPEAT_TPMC)), key=lambda r: r[0])  # the fastest, its own split
    finally:
        del tracer.hits
        for name, f in compiled.items():
            setattr(molecules, name, f)
    n = tpmc.ROUND * tpmc.BATCH
    # Seeding happens inside `advance` (the freed slots' refill): timed apart on as many molecules by `seed`.
    slot, tags = np.empty((tpmc.SLOTS, molecules.FLOATS)), np.empty((tpmc.SLOTS, molecules.INTS), np.int64)
    o32, d32 = np.empty((tpmc.SLOTS, 3), np.float32), np.empty((tpmc.SLOTS, 3), np.float32)
    state, sides = draws.generator_state(7), tracer.sides[0]
    seed = lambda: [molecules.seed(tracer.offset, inflow.drift, inflow.species, sides, inflow.tables, inflow.groups.start,
                                   inflow.groups.members, state, slot, tags, o32, d32)
                    for _ in range(n // tpmc.SLOTS)]
    seeding = fastest({"seed": seed}, REPEAT_TPMC)["seed"]
    split["advance"] -= seeding
    split = {"seeding": seeding, "interactions (the rest of advance)": split.pop("advance"), **split}
    print(f"  {n:,} molecules on one thread: {whole:.3f} s, " + ", ".join(f"{k} {v / whole:.0%} ({v / n * 1e9:.0f} ns a molecule)"
                                                                   for k, v in split.items())
          + f", Python between them {1 - sum(split.values()) / whole:.0%}; {segments / n:.2f} segments a molecule")


def flow_direction_of(aoa_deg: float) -> np.ndarray:
    """(1, 3) flow direction at angle of attack `aoa_deg`, no sideslip."""
    return flow_direction(from_angles(np.array([aoa_deg]), np.array([0.0]))).reshape(1, 3)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--directions", type=int, default=3)
    p.add_argument("--attitudes", default="0,30,60,90", help="angles of attack, degrees")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--earth-elements", default="48,192", help="Earth-cap elements of the albedo and infrared runs")
    p.add_argument("--only", choices=("srp", "earth", "tpmc"), help="run one of the benchmarks")
    args = p.parse_args()
    if args.only in (None, "srp"):
        bench_srp(args.directions, args.threads)
    if args.only in (None, "earth"):
        bench_earth(args.threads, [int(e) for e in args.earth_elements.split(",")])
    if args.only in (None, "tpmc"):
        bench_tpmc([float(a) for a in args.attitudes.split(",")], args.threads)


if __name__ == "__main__":
    main()
