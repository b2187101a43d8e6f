"""Benchmark of the multiple-reflection models against raw Embree closest-hit queries, in one run.

    python scripts/bench_reflections.py [--directions 3] [--attitudes 0,30,60,90] [--threads 2]
                                        [--earth-elements 48,192] [--only srp|earth|tpmc]

1. SRP with `radiation.bounces = 3` (4 diffuse rays per primary diffuse reflection) on the
   box-wing refined to 86,002 elements (`visibility.max_edge = 0.04`), through
   `analysis.evaluate` for `--directions` random Sun directions: every ray it casts (the
   lit-fraction rays, which the bounces start from, and every reflected ray) per second, against raw
   Embree closest hits with their distances on as many rays from the same sample points in
   cosine-weighted directions (bare `rtcIntersect1` calls in the compiled loop, `closest_hits.hits`,
   and embreex's calls), each the fastest of `REPEAT` timed in turn with the others; and a
   profile of one direction on one thread that says where the time goes. Ten runs at load
   0.7-1.3 on 2 cores: 0.23-0.33 s per direction, 49-66 % of the bare calls' rate (22-31 M/s); since the reflected
   rays that miss the box in front of their face are let go (`Tracer.clearance`), 0.205 s and 72 % (26.9 M/s).
2. Albedo and Earth infrared with 3 bounces on the same box-wing, each Earth-cap element's
   light traced on (`--earth-elements` cap elements): seconds per attitude against the
   single-bounce models, and what the bounced light changes.
3. TPMC drag of the bundled 3U CubeSat (deployed panels) to 0.5 % standard error at each
   angle of attack of `--attitudes`: seconds per attitude, the molecule-segment rate (of the
   whole attitude, and of `tpmc.evaluate` alone) against raw Embree closest hits on exactly
   the rays that attitude's molecules traced (noted by `molecules.trace`: the backward rays of
   the molecules drawn where they meet the spacecraft, and the re-emissions), as many threads,
   through both bindings (the compiled loop of `rtcIntersect1` calls TPMC itself uses, and
   embreex's calls), each in `CHUNK`s through a pool and in one call a thread on equal parts,
   the fastest of the four the baseline; every column timed in turn with the others; the
   TPMC-minus-panel differences with their standard errors; every attitude in one call (as a
   sweep's chunk: whole attitudes on each thread) against raw Embree on its rays; and a round
   of one attitude on one thread, timed whole and with its hits replayed (the molecules'
   own work, Embree not called), with the seeding timed apart on as many molecules.
   The raw rays are every ray of the molecules, those TPMC let go without Embree (they miss the box in front of
   the face they leave, `Tracer.clearance`) included, and Embree is checked to meet nothing on those.
   Measured on 2 shared cores of an AMD EPYC VM (2026-12-17, its good spells): 0.002 s per attitude (8,192
   molecules), 16.7-18.4 M segments/s in `tpmc.evaluate`, 37-45 % of raw Embree on the same rays (37-49 M/s), 13-19 %
   for the whole attitude, 39-40 % for the four attitudes in one call; on one thread 45-47 %: 154-155 ns a molecule,
   the seeding 68 of it, Embree asked for 7 % of the rays; in its bad spells (minutes long, everything 1.6-2 times
   slower) 29-45 % in `tpmc.evaluate`. Every figure before, and what each change bought: docs/performance.md.

Timings are wall-clock on whatever machine runs this (shared machines are noisy); both
columns of each comparison are measured in the same run, on the same number of rays.
"""

from __future__ import annotations

import argparse
import cProfile
import inspect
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
from disturb.loads import ElementLoads
from disturb.raytrace import TraceSettings, keyed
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


def bare_calls(pool: ThreadPoolExecutor, threads: int, tracer, o: np.ndarray, d: np.ndarray) -> dict:
    """Raw Embree closest hits on the rays `o`, `d`, as columns for `fastest`, through both bindings: the compiled
    loop of `rtcIntersect1` calls TPMC's molecules use (`Tracer.hits`) and embreex's `run` (its scene, as
    `Visibility` builds it); each in `CHUNK`s through `pool` and in one call a thread on `threads` equal parts (this
    thread and the pool's), which spends the least on hand-offs. The baseline is the fastest column (`baseline`)."""
    origins, directions = np.array_split(o, threads), np.array_split(d, threads)  # views: rows stay contiguous
    out = {}
    for name, hits_of in (("compiled", tracer.hits), ("embreex", tracer.visibility._scene.run)):
        def halves(hits_of=hits_of):
            rest = [pool.submit(hits_of, a, b) for a, b in zip(origins[1:], directions[1:])]
            hits_of(origins[0], directions[0])
            return [r.result() for r in rest]

        out[f"{name} chunks"] = lambda hits_of=hits_of: list(pool.map(lambda a: hits_of(o[a : a + CHUNK], d[a : a + CHUNK]),
                                                                      range(0, len(o), CHUNK)))
        out[f"{name} parts"] = halves
    return out


def baseline(t: dict[str, float]) -> float:
    """Seconds of the raw Embree baseline among `fastest`'s columns: the fastest of `bare_calls`'."""
    return min(v for k, v in t.items() if k.startswith(("compiled ", "embreex ")))


def cosine_directions(frames: np.ndarray, side: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """`k` Lambertian (cosine-weighted) directions about each of r frames (r, 3, 3) (`Tracer.frames`) seen from `side`
    (r,) (+-1): (k r, 3) float32, copy by copy, for the raw rays (numpy's draws: not those of the bounces)."""
    u = rng.random((k, len(frames), 1), dtype=np.float32)
    phi = rng.random((k, len(frames), 1), dtype=np.float32) * np.float32(2.0 * np.pi)
    radius = np.sqrt(u)
    normal = frames[:, 2] * side[:, None].astype(np.float32)
    out = radius * np.cos(phi) * frames[:, 0] + radius * np.sin(phi) * frames[:, 1] + np.sqrt(1.0 - u) * normal
    return out.reshape(-1, 3).astype(np.float32)


def raw_closest(vis, origins: np.ndarray, directions: np.ndarray) -> float:
    """Seconds of Embree's closest hits with their distances alone on float32 rays (`closest_hits.hits`, the compiled
    loop of `rtcIntersect1` calls the bounces ask), in chunks on the pool."""
    from disturb.closest_hits import hits

    o, d = np.ascontiguousarray(origins, np.float32), np.ascontiguousarray(directions, np.float32)
    scene = vis.hit_scene()
    t = time.perf_counter()
    vis._map(lambda a: hits(*scene, o[a : a + CHUNK], d[a : a + CHUNK], distances=True), range(0, len(o), CHUNK))
    return time.perf_counter() - t


def raw_closest_embreex(vis, origins: np.ndarray, directions: np.ndarray) -> float:
    """Seconds of embreex's closest hits with their distances (`run(..., output=1)`, what the bounces called before
    2026-12-16 evening) on float32 rays of a scene with no moving parts, in the same chunks on the same pool."""
    o, d = np.ascontiguousarray(origins, np.float32), np.ascontiguousarray(directions, np.float32)
    t = time.perf_counter()
    vis._map(lambda a: vis._scene.run(o[a : a + CHUNK], d[a : a + CHUNK], output=1), range(0, len(o), CHUNK))
    return time.perf_counter() - t


def bench_srp(n_dirs: int, threads: int) -> None:
    config = load_config(ROOT / "configs/box-wing.toml", ["visibility.max_edge=0.04", f"visibility.threads={threads}"])
    sc = build_spacecraft(config)
    env, vis, s = from_config(config), sc.visibility, sc.surface
    settings = TraceSettings(bounces=3, diffuse_rays=4)
    sun = units(n_dirs, 1)
    cases = Cases(sun, sun, -sun)
    evaluate(sc, env, cases[:1], ["srp"], tracing=settings)  # warm-up: scene, sample points, compiled kernels
    _, budgets = bounces.secondary_loads(sc.tracer, s.normals, s.areas, sc.material, sun,
                                         np.full(n_dirs, env.eclipsed_solar_pressure), settings)
    lit_rays = sum(len(vis.rays(d)[1]) for d in sun)
    rays = lit_rays + sum(b.closest_rays for b in budgets)  # evaluate traces on from the lit-fraction rays
    # Raw closest hits on as many rays: sample points of the lit elements, cosine-weighted directions.
    raw_rays = []
    rng = np.random.default_rng(0)
    for d, b in zip(sun, budgets):
        front, origins, _ = vis.rays(d)
        element = np.repeat(front, vis.samples)
        blocker = sc.tracer.blocker_of[element]
        side = np.sign(np.einsum("rk,rk->r", s.normals[element], sc.tracer.normals[blocker]))
        k = max(1, round((b.occlusion_rays + b.closest_rays) / len(origins)))
        raw_rays.append((np.tile(origins, (k, 1)), cosine_directions(sc.tracer.frames[blocker], side, k, rng)))
    count = sum(len(o) for o, _ in raw_rays)
    results = {}
    runs = {"single bounce": lambda: results.__setitem__("one", evaluate(sc, env, cases, ["srp"])),
            "3 bounces": lambda: results.__setitem__("three", evaluate(sc, env, cases, ["srp"], tracing=settings)),
            "raw compiled": lambda: sum(raw_closest(vis, o, d) for o, d in raw_rays),
            "raw embreex": lambda: sum(raw_closest_embreex(vis, o, d) for o, d in raw_rays)}
    t = fastest(runs, REPEAT)
    one, three = results["one"], results["three"]
    t_one, t_three = t["single bounce"], t["3 bounces"]
    raw_rate, embreex_rate = count / t["raw compiled"], count / t["raw embreex"]
    rate = rays / t_three
    change = np.linalg.norm(three.by_model["srp"].force - one.by_model["srp"].force, axis=1) / np.linalg.norm(one.by_model["srp"].force, axis=1)
    print(f"SRP, box-wing {len(sc):,} elements, {n_dirs} Sun directions, {threads} threads")
    print(f"  single bounce: {t_one / n_dirs:.3f} s per direction")
    print(f"  3 bounces:     {t_three / n_dirs:.3f} s per direction, {rays / n_dirs / 1e6:.2f} M rays each "
          f"({sum(b.closest_rays for b in budgets) / n_dirs / 1e6:.2f} M closest-hit)")
    print(f"  ray rate {rate / 1e6:.2f} M/s vs raw closest-hit {raw_rate / 1e6:.2f} M/s on {count / n_dirs / 1e6:.2f} M rays "
          f"per direction: {rate / raw_rate:.0%} (through embreex's calls, with Embree's distances, the raw rate is "
          f"{embreex_rate / 1e6:.2f} M/s: {rate / embreex_rate:.0%})")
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
    # The compiled closest-hit loop is a numba call: its time is `closest_hits.hits`' own with it.
    cumulative = lambda file, name: sum(v[3] for f, v in stats.items() if f[0].endswith(file) and f[2] == name)
    parts = {"Embree closest hit": cumulative("closest_hits.py", "hits"), "Embree occlusion": own("visibility.py", "_run"),
             "hits and their reflections (settle)": own("bounce_kernels.py", "settle"),
             "lit rays and their reflections (first_reflections)": own("bounce_kernels.py", "first_reflections")}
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


# Rays a molecule may trace at most in `recorded` (2.0-2.1 on the CubeSat): room to note them all.
ROOM = 12


def recorded(run):
    """(`run()`, and the origins and directions (float32) of every ray of TPMC's molecules in it, round after round and
    stream after stream (`molecules.trace` notes them, in room for each stream's rays that a round's threads share),
    whether Embree was asked for each, and the rays of each stream)."""
    rays, real = [], molecules.run_round
    names = list(inspect.signature(real.py_func).parameters)
    rooms = {}

    def noting(*args):
        given = dict(zip(names, args))
        sizes, meta = given["sizes"], given["meta"]
        room = rooms.setdefault((given["root"].tobytes(), given["key"]),
                                np.empty((len(sizes), ROOM * int(sizes.max()), 7), np.float32))
        out = real(*args, room)
        if given["lead"]:
            while not given["done"].all():  # streams the lead stopped waiting for (`tpmc.SPINS`) end on their threads
                time.sleep(0)
            assert np.all(meta[: len(sizes), 2] <= room.shape[1]), "more rays than room"
            rays.extend(room[i, : meta[i, 2]] for i in range(len(sizes)))
        return out

    molecules.run_round = noting
    try:
        with single_threaded_blas():
            out = run()
    finally:
        molecules.run_round = real
    every = np.concatenate(rays)
    return out, np.ascontiguousarray(every[:, :3]), np.ascontiguousarray(every[:, 3:6]), every[:, 6] > 0, rays


def replaying(run, hits: np.ndarray):
    """`run()` (one round on one thread) with its molecules taking the hits `hits` (`replay_rows`), Embree not called."""
    real = molecules.run_round
    molecules.run_round = lambda *args: real(*args, None, hits)
    try:
        return run()
    finally:
        molecules.run_round = real


def replay_rows(hits: np.ndarray, streams: list[np.ndarray]) -> np.ndarray:
    """`hits` (the rays of `streams`, in order) as rows a stream, for `replaying`."""
    out = np.full((len(streams), max(len(r) for r in streams)), -1, np.int64)
    at = 0
    for i, r in enumerate(streams):
        out[i, : len(r)] = hits[at : at + len(r)]
        at += len(r)
    return out


def bench_tpmc(attitudes: list[float], threads: int) -> None:
    config = load_config(ROOT / "configs/cubesat-3u.toml", [f"visibility.threads={threads}"])
    sc = build_spacecraft(config)
    env, tracer = from_config(config), sc.tracer
    settings = TraceSettings(aero_method="tpmc", standard_error=0.005)
    st, model = env.stream, config["models"]["gas_surface"]
    print(f"\nTPMC drag, 3U CubeSat with deployed panels, {len(sc):,} elements, s = {st.speed_ratio:.2f}, "
          f"target 0.5 % SE, {threads} threads; rates in M segments (rays) per second, fastest of {REPEAT_TPMC}")
    evaluate(sc, env, Cases(np.array([[1.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0, 0, 1.0]])), ["aero"], model,
             tracing=TraceSettings(aero_method="tpmc", molecules=50_000))  # warm-up
    print("  aoa  s/attitude  molecules  segments  asked  hits  TPMC rate (attitude / tpmc)  raw Embree (compiled / embreex)  "
          "ratio   CD panel  CD tpmc +- SE     d(CD)/SE  Cmy panel  Cmy tpmc +- SE")
    pool = ThreadPoolExecutor(threads)
    for aoa in attitudes:
        flow = flow_direction_of(aoa)
        cases = Cases(flow, flow, np.array([[0.0, 0.0, 1.0]]))
        panel = evaluate(sc, env, cases, ["aero"], model)
        whole = lambda: evaluate(sc, env, cases, ["aero"], model, tracing=settings)
        tpmc_only = lambda: tpmc.evaluate(tracer, sc.material, flow, st, settings, sc.center_of_mass, model).runs[0]
        traced = whole()
        # Every ray of this attitude's molecules (the backward rays, then re-emissions), Embree asked or not.
        run, o, d, asked, _ = recorded(tpmc_only)
        hit = tracer.hits(o, d)
        assert np.all(hit[~asked] < 0), "Embree meets something on a ray the clearance boxes let go"
        hits = np.mean(hit >= 0)
        with single_threaded_blas():
            t = fastest({"whole": whole, "tpmc": tpmc_only, **bare_calls(pool, threads, tracer, o, d)}, REPEAT_TPMC)
        seconds, tpmc_seconds = t["whole"], t["tpmc"]
        raw = len(o) / baseline(t)
        compiled, embreex = (len(o) / min(t[f"{k} chunks"], t[f"{k} parts"]) for k in ("compiled", "embreex"))
        rate, rate_tpmc = run.segments / seconds, run.segments / tpmc_seconds
        se = traced.standard_error
        cd_p, cd_t, cd_se = panel.coefficients["CD"][0], traced.coefficients["CD"][0], se["CD"][0]
        print(f"  {aoa:3.0f}  {seconds:10.3f}  {run.molecules:9,d}  {run.segments:8,d}  {run.traced / run.segments:5.0%}  "
              f"{hits:4.0%}  {rate / 1e6:12.2f} / "
              f"{rate_tpmc / 1e6:4.2f}  {compiled / 1e6:21.2f} / {embreex / 1e6:5.2f}  "
              f"{rate / raw:4.0%}/{rate_tpmc / raw:4.0%}  {cd_p:8.4f}  {cd_t:7.4f} +- {cd_se:.4f}  {(cd_t - cd_p) / cd_se:8.1f}  "
              f"{panel.coefficients['Cmy'][0]:9.5f}  {traced.coefficients['Cmy'][0]:8.5f} +- {se['Cmy'][0]:.5f}")
    print("  ratio: TPMC rate (whole attitude / tpmc.evaluate alone) over raw Embree (the faster binding) on every ray of\n"
          "  TPMC's molecules; asked: the share of them TPMC asked Embree for (the others miss the box in front of the face\n"
          "  they leave, `Tracer.clearance`); hits: the share Embree finds a hit for")

    # Every attitude in one call (as a sweep's chunk makes it): whole attitudes on each thread (`ATTITUDES_PER_THREAD`).
    flows = np.concatenate([flow_direction_of(a) for a in attitudes])
    together = lambda: tpmc.evaluate(tracer, sc.material, flows, st, settings, sc.center_of_mass, model).runs
    runs, o, d, _, _ = recorded(together)
    with single_threaded_blas():
        t = fastest({"tpmc": together, **bare_calls(pool, threads, tracer, o, d)}, REPEAT_TPMC)
    bare = baseline(t)
    segments = sum(r.segments for r in runs)
    mode = "whole attitudes on each thread" if len(flows) >= tpmc.ATTITUDES_PER_THREAD * threads else "streams on every thread"
    print(f"  the {len(flows)} attitudes in one call ({mode}): {t['tpmc'] / len(flows):.3f} s per attitude, "
          f"{segments / t['tpmc'] / 1e6:.2f} M segments/s, raw Embree {len(o) / bare / 1e6:.2f} M/s on the same rays: "
          f"{bare / t['tpmc'] * segments / len(o):.0%}")

    # One thread: a round of one attitude, timed whole and with its hits replayed (the molecules' own work,
    # Embree not called), against the compiled bare calls on their rays. Two threads share this machine's caches (and,
    # in a VM, perhaps one physical core): a ratio a shared machine disturbs less than the two-thread one.
    flow = flow_direction_of(attitudes[0])
    gas = tpmc._Gas.of(sc.material, st, tpmc.kernel_name(settings.kernel, model))
    inflow = gas.inflow(tracer, -st.speed * flow[0], st.density)
    n, root = tpmc.ROUND, draws.direction_state(settings.seed, keyed(-flow[0]))

    def one_round():
        out = ElementLoads(np.zeros((len(gas.elements), 3)), np.zeros((len(gas.elements), 3)))
        tpmc._round(tracer, gas, inflow, root, 0, n, out, np.zeros(6), np.zeros((6, 6)), threads=1)
        return out.force

    force, o, d, asked, streams = recorded(one_round)
    hits = replay_rows(tracer.hits(o, d).astype(np.int64), streams)
    replayed = lambda: replaying(one_round, hits)
    with single_threaded_blas():
        t = fastest({"round": one_round, "replayed": replayed, "embree": lambda: tracer.hits(o, d)}, REPEAT_TPMC)
    assert np.array_equal(force, replayed()), "the replayed hits changed the molecules"
    ns = lambda seconds: seconds / n * 1e9
    print(f"  one thread, aoa {attitudes[0]:.0f}, a round of {n:,} molecules ({len(o) / n:.2f} segments a molecule, "
          f"Embree asked for {asked.mean():.0%}): TPMC "
          f"{len(o) / t['round'] / 1e6:.2f} M segments/s, raw Embree {len(o) / t['embree'] / 1e6:.2f} M/s on the same "
          f"rays: {t['embree'] / t['round']:.0%}; {ns(t['round']):.0f} ns a molecule, of which the molecules' own "
          f"work (hits replayed) {ns(t['replayed']):.0f} and Embree in the loop {ns(t['round'] - t['replayed']):.0f} "
          f"(bare: {ns(t['embree']):.0f})")
    # The molecules' own work split: seeding alone (`molecules.seed`, as many molecules) against the rest.
    state, sides = draws.generator_state(7), tracer.sides[0]
    buffers = (np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3), np.float32), np.empty((n, 3), np.float32),
               np.empty(n, np.int64), np.empty(n, np.int64))
    seed = lambda: molecules.seed(tracer.offset, inflow.drift, inflow.species, sides, inflow.tables, inflow.groups.start,
                                  inflow.groups.members, state, *buffers)
    seeding = fastest({"seed": seed}, REPEAT_TPMC)["seed"]
    print(f"  the molecules' own work: seeding {ns(seeding):.0f} ns a molecule (drawn alone, into arrays), the "
          f"interactions, their bookkeeping and the Python call {ns(t['replayed'] - seeding):.0f}")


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
