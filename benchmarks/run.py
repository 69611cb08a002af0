#!/usr/bin/env python3
"""Speed and memory of the course stage, the simulator and the optimisers.

    python benchmarks/run.py [--shared ../shared/data] [--only course,simulator,optimizer,validation]

Prints a Markdown table to paste into BENCHMARKS.md. Uses the real Tokyo 2020
men's course (44.2 km) from ../shared/data when it is there, the synthetic flat
43 km demo course otherwise.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
from numba.core import codegen

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))
sys.path.insert(0, str(REPO / "benchmarks"))

from reference_kernel import ReferenceKernel  # noqa: E402

from ttpace.inputs.course import CourseSettings, build_course  # noqa: E402
from ttpace.inputs.rider import read_card  # noqa: E402
from ttpace.model import race_model as race_model_module  # noqa: E402
from ttpace.model.race_model import RaceModel  # noqa: E402
from ttpace.model.rider_fit import fit_rider  # noqa: E402
from ttpace.params.model_params import ModelParams  # noqa: E402


def best_of(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


#: Rounds of the full model against the reference kernel, each one race of the batch by each, in turn.
ROUNDS = 7


def alternate(full, reference, rounds):
    """Batches per second of ``full`` and ``reference`` run in turn (A B A B ...), and each round's
    ratio full / reference: both see the same load, so the ratio holds where the rates do not."""
    a, b = [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        full()
        t1 = time.perf_counter()
        reference()
        t2 = time.perf_counter()
        a.append(1.0 / (t1 - t0))
        b.append(1.0 / (t2 - t1))
    return a, b, [x / y for x, y in zip(a, b)]


def cpu_features():
    """What numba compiles the kernels for: 'AVX-512' or 'no AVX-512' as its features say.

    ``NUMBA_CPU_NAME=haswell`` alone does not emulate an AVX2 machine on an AVX-512 one: numba
    still passes the host's features (``+avx512f``...) to LLVM, which then emits 512-bit code
    for the haswell name. ``NUMBA_CPU_FEATURES=""`` beside it leaves the name's own features."""
    features = numba.config.CPU_FEATURES
    if features is None:
        features = codegen.get_host_cpu_features()
    if features == "":
        return f"{numba.config.CPU_NAME}'s own (no AVX-512)" if numba.config.CPU_NAME else "generic"
    return "AVX-512" if "+avx512f" in features.split(",") else "no AVX-512"


def course_file(shared):
    f = Path(shared) / "courses" / "tokyo2020-men-itt.gpx"
    return f if f.exists() else REPO / "data" / "tracks" / "demo-flat-p2p.gpx"


def bench_course(shared, rows):
    f = course_file(shared)
    dt, (course, segs, meta) = best_of(lambda: build_course(f), 5)
    rows.append(("course stage", f"{f.name}, {meta['total_length_m'] / 1000:.1f} km, {meta['n_source_points']} points",
                 f"{dt:.3f} s", "target < 2 s"))


def race_model(shared, min_segment_m=600.0, path_smoothing_m=None, **params):
    f = course_file(shared)
    # CourseSettings is the pydantic config section (frozen): built with the changes, so they are checked.
    settings = CourseSettings(min_segment_length_m=min_segment_m,
                              **({} if path_smoothing_m is None else {"path_smoothing_m": path_smoothing_m}))
    course, segs, _ = build_course(f, settings)
    rider = fit_rider(REPO / "data/riders/ganna.mmp.csv", REPO / "data/riders/ganna.yaml")
    card = read_card(REPO / "data/riders/ganna.yaml")
    p = ModelParams(**params)
    return RaceModel(course, segs, rider, p, card), rider, f


def simulator_batch(shared):
    """The benchmark's model (Tokyo, realistic, wind 5 m/s, curve fatigue) and its 10,000 strategies
    from 10 levels; returns (model, rider, course file, strategies, the generator that drew them)."""
    model, rider, f = race_model(shared, wind_speed_mps=5.0, wind_from_deg=200.0)
    rng = np.random.default_rng(1)
    levels = np.linspace(0.8, 1.35, 10) * rider["cp_w"]
    p = rng.choice(levels, size=(10_000, model.n_segments))
    return model, rider, f, p, rng


def bench_kernel(shared, rows):
    """The full model against the reference kernel, in turn in this process (issue 38)."""
    model, _, f, p, _ = simulator_batch(shared)
    n = p.shape[0]
    model.simulate(p[:8])  # compile
    reference = ReferenceKernel(model)
    reference.finish_times_s(p[:8])
    full, ref, ratio = alternate(lambda: model.simulate(p), lambda: reference.finish_times_s(p), ROUNDS)
    # The same course raced by both (its simpler physics a little faster): the reference races the real work.
    finish = (model.simulate(p).finish_time_s.mean(), reference.finish_times_s(p).mean())
    cells = model.cell_seg.size
    load = os.getloadavg()
    rows.append(("simulator, full model", f"{f.name}, {model.n_segments} segments, {cells} cells, n = {n:,}, "
                 "realistic (inertia, apparent wind, coasting, corners + braking), wind, curve fatigue, "
                 f"powers from 10 levels; {ROUNDS} rounds alternated with the reference kernel",
                 f"{n * np.median(full):,.0f} races/s", f"{n * min(full):,.0f}-{n * max(full):,.0f}; "
                 f"{n * cells * np.median(full):.2e} cell updates/s; target 100,000 races/s"))
    rows.append(("reference kernel (benchmarks/reference_kernel.py)", "the paper's step, blocked, same course, "
                 "batch and rates, in turn with the full model", f"{n * np.median(ref):,.0f} races/s",
                 f"{n * min(ref):,.0f}-{n * max(ref):,.0f}; mean finish {finish[1]:.1f} s (full model "
                 f"{finish[0]:.1f} s)"))
    rows.append(("full model / reference kernel", f"median of the {ROUNDS} rounds' ratios; load average "
                 f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; numba threads {numba.get_num_threads()}, "
                 f"CPU {numba.config.CPU_NAME or 'host'}, features {cpu_features()}", f"{np.median(ratio):.3f}",
                 f"{min(ratio):.3f}-{max(ratio):.3f}; target 0.4"))


def bench_simulator(shared, rows):
    bench_kernel(shared, rows)
    model, rider, f, p, rng = simulator_batch(shared)
    n = p.shape[0]
    race_model_module.SHARED_OPENING_MIN_BATCH, min_batch = n + 1, race_model_module.SHARED_OPENING_MIN_BATCH
    try:
        dt, _ = best_of(lambda: model.simulate(p))
    finally:
        race_model_module.SHARED_OPENING_MIN_BATCH = min_batch
    rows.append(("simulator, openings not shared", "same, every strategy raced from the line (no strategy "
                 "copies the state of another with the same first powers)", f"{n / dt:,.0f} races/s", ""))
    pc = rng.uniform(0.8, 1.35, size=(n, model.n_segments)) * rider["cp_w"]
    dt, _ = best_of(lambda: model.simulate(pc))
    rows.append(("simulator, continuous powers", "same, every power different (one Omni-PD inverse each)",
                 f"{n / dt:,.0f} races/s", "includes 10,000 x segments inverses"))
    dt, _ = best_of(lambda: model.simulate(p, splits=True))
    rows.append(("simulator with splits", "same, split times at every segment end", f"{n / dt:,.0f} races/s", ""))
    one = p[0]
    dt_trace, _ = best_of(lambda: model.trace(one), 20)
    dt_one, _ = best_of(lambda: model.simulate(one[None]), 20)
    rows.append(("trace of one strategy", "same kernel with recording on, against one race without",
                 f"{dt_trace * 1e3:.2f} ms", f"{dt_one * 1e3:.2f} ms without recording"))
    out = subprocess.run([sys.executable, __file__, "--memory-child", "--shared", str(shared)],
                         capture_output=True, text=True, check=True).stdout.split()
    before, after = int(out[0]) / 1024, int(out[1]) / 1024
    rows.append(("simulator memory", "n = 100,000 races, no splits or traces",
                 f"peak RSS {after:.0f} MiB", f"{after - before:.0f} MiB above the loaded model"))


def bench_terms(shared, rows):
    """The effect of each term of the realistic physics on Ganna's Tokyo time, one at a time.

    Ganna rides his fitted CP all the way (a plan-free yardstick); each row switches one
    term off (or to the paper's form) and reports the change of the finishing time.
    The wind terms are shown in a 10 m/s wind from the west (config weather
    wind-toward-east-10); every other row is calm."""
    wind = dict(wind_speed_mps=10.0, wind_from_deg=270.0)
    cases = [
        ("wheel inertia (I = 0.14 kg m², I/r² = 1.45 kg)", {}, dict(wheel_inertia_kgm2=0.0)),
        ("apparent wind (crosswind in the drag), 10 m/s from W", wind, dict(wind, apparent_wind=False)),
        ("wind at rider height (x 0.60), 10 m/s from W", wind, dict(wind, wind_height_factor=1.0)),
        ("race-day air: 30 °C, 70 % RH, 1008 hPa against 20 °C, 50 %, 1013.25",
         dict(temperature_c=30.0, relative_humidity=0.7, pressure_hpa=1008.0), {}),
        ("coasting in a tuck above 20.3 m/s", {}, dict(max_pedalling_speed_mps=float("inf"), tuck_cda_factor=1.0)),
        ("corners: 0.6 g lateral and 4.8 m/s² braking, against no corner limit", {}, "no corners"),
        ("corners from the raw GPS path (no smoothing) instead of the smoothed one", dict(path_smoothing_m=0.0), {}),
        ("corners as the paper (mu 0.8, instant braking) instead of 0.6 g + braking",
         dict(max_lateral_accel_mps2=0.8 * 9.80665, max_braking_mps2=float("inf")), {}),
    ]
    for what, on, off in cases:
        m_on, rider, f = race_model(shared, **on)
        p = np.full((1, m_on.n_segments), rider["cp_w"])
        t_on = m_on.simulate(p).finish_time_s[0]
        if off == "no corners":
            t_off = m_on.without_corner_limits().simulate(p).finish_time_s[0]
        else:
            t_off = race_model(shared, **{**{k: v for k, v in on.items() if k in ("wind_speed_mps", "wind_from_deg")},
                                          **off})[0].simulate(p).finish_time_s[0]
        rows.append((f"term: {what}", f"{f.name}, Ganna at CP {rider['cp_w']:.0f} W",
                     f"{t_on - t_off:+.1f} s", f"{t_on:.1f} s with it, {t_off:.1f} s without"))


def radius_figure(shared, out):
    """The Tokyo course's radius of curvature from the raw GPS path and from the smoothed one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = course_file(shared)
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for ax, smoothing in zip(axes, (0.0, CourseSettings().path_smoothing_m)):
        course, _, _ = build_course(f, CourseSettings(path_smoothing_m=smoothing))
        r = course["radius_m"].to_numpy()
        tight = int((r < 30).sum())
        ax.semilogy(course["distance_m"] / 1000, np.where(np.isfinite(r), r, np.nan), lw=0.7)
        ax.set(ylabel="radius [m]", ylim=(3, 1e5),
               title=f"{'raw GPS path' if smoothing == 0 else f'path smoothed over {smoothing:g} m'}: "
                     f"{tight} grid points below 30 m")
        ax.grid(True, which="both", alpha=0.3)
    axes[-1].set_xlabel("distance [km]")
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out


def bench_optimizer(shared, rows):
    from ttpace.planning.optimize import optimise, power_levels

    model, rider, f = race_model(shared)
    levels = power_levels(rider["cp_w"], 10)
    model.simulate(np.full((1, model.n_segments), rider["cp_w"]))
    where = f"{f.name}, {model.n_segments} segments, 10 levels, calm"
    results = {}
    for n in (1000, 3000):
        plan = optimise(model, "tree", levels, n=n, k=10, seed=2229048)
        results[n] = plan.finish_time_s
        rows.append((f"tree search n = {n}", where, f"{plan.wall_time_s:.2f} s",
                     f"finish {plan.finish_time_s:.1f} s" + ("; target < 10 s" if n == 1000 else "")))
    plan = optimise(model, "best", levels)
    rows.append(("best (DP + refinement)", where, f"{plan.wall_time_s:.2f} s",
                 f"finish {plan.finish_time_s:.1f} s, {results[3000] - plan.finish_time_s:.1f} s faster than "
                 "the tree search at n = 3000; target < 30 s"))
    # The plan as the pipeline makes it (course defaults: 800 m segments; config defaults:
    # curve fatigue, realistic physics): optimisation plus the checks of every plan.
    from ttpace.params.config import resolve
    from ttpace.planning.plans import make_plan

    cfg = resolve(None, {})
    model, rider, f = race_model(shared, min_segment_m=cfg.course.min_segment_length_m, fatigue=cfg.model.fatigue)
    model.simulate(np.full((1, model.n_segments), rider["cp_w"]))
    t0 = time.perf_counter()
    _, _, summary = make_plan(model, cfg.optimizer, {})
    rows.append(("plan as `ttpace optimize` makes it (DP + refinement + checks)",
                 f"{f.name}, {model.n_segments} segments, {cfg.model.fatigue} fatigue, calm",
                 f"{time.perf_counter() - t0:.2f} s",
                 f"finish {summary['finish_time_s']:.1f} s, optimisation {summary['wall_time_s']:.2f} s, "
                 f"{summary['settings']['refine_rounds']} refinement rounds; target < 30 s"))


def bench_validation(shared, rows):
    """One race's Monte Carlo: 1,000 draws of every input, each refitted and raced (ttpace.analysis.monte_carlo)."""
    from ttpace.analysis import monte_carlo as MC
    from ttpace.analysis import race_inputs as RI
    from ttpace.inputs.rider import read_mmp
    from ttpace.params.config import OptimizerConfig

    f = course_file(shared)
    course, segs, _ = build_course(f)
    day = RI.read_race_days(REPO / "data/race-days.yaml")["tokyo2020-men-itt"]
    setup = MC.RaceSetup("tokyo2020-men-itt", day, course, segs, read_card(REPO / "data/riders/ganna.yaml"),
                         read_mmp(REPO / "data/riders/ganna.mmp.csv"),
                         fit_rider(REPO / "data/riders/ganna.mmp.csv", REPO / "data/riders/ganna.yaml"),
                         MC.day_params(ModelParams(), day))
    priors = RI.read_priors(REPO / "data/input-priors.yaml")
    dt, res = best_of(lambda: MC.predict(setup, priors, OptimizerConfig(), 1000, np.random.default_rng(0)), 1)
    rows.append(("validation Monte Carlo", f"{f.name}, Ganna, default model, 1,000 draws + nominal plan + tornado",
                 f"{dt:.1f} s", f"5-95 %: {res['low_s']:.0f}-{res['high_s']:.0f} s; target seconds to a minute"))


def memory_child(shared):
    """Run in a fresh process so that its peak RSS is the simulation's alone."""
    model, rider, _ = race_model(shared, wind_speed_mps=5.0, wind_from_deg=200.0)
    model.simulate(np.full((8, model.n_segments), rider["cp_w"]))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    p = np.random.default_rng(1).choice(np.linspace(0.8, 1.35, 10) * rider["cp_w"], size=(100_000, model.n_segments))
    model.simulate(p)
    print(before, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--shared", default=os.environ.get("TTPACE_SHARED_DATA", str(REPO.parent / "shared" / "data")))
    ap.add_argument("--only", default="course,simulator,optimizer,terms,validation",
                    help="also kernel: only the full model against the reference kernel (part of simulator)")
    ap.add_argument("--radius-figure", default=None, help="write the before/after radius figure here")
    ap.add_argument("--memory-child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.memory_child:
        return memory_child(args.shared)
    if numba.config.CPU_NAME and cpu_features() == "AVX-512":
        # Measured here (issue 38): the kernels' machine code then uses zmm registers and masks.
        print(f"benchmarks: NUMBA_CPU_NAME={numba.config.CPU_NAME} without NUMBA_CPU_FEATURES keeps this host's "
              "AVX-512 features: not an AVX2 machine's code (add NUMBA_CPU_FEATURES= for the name's own)",
              file=sys.stderr)
    if course_file(args.shared).parent == REPO / "data" / "tracks":
        # Said, not only named in each row: the flat demo course (no climbs, no coasting) races faster.
        print(f"benchmarks: no {Path(args.shared) / 'courses' / 'tokyo2020-men-itt.gpx'}: every row races the "
              "synthetic flat demo course, not the Tokyo course the targets are for (--shared DIR)", file=sys.stderr)
    rows = []
    only = args.only.split(",")
    if "course" in only:
        bench_course(args.shared, rows)
    if "simulator" in only:
        bench_simulator(args.shared, rows)
    elif "kernel" in only:
        bench_kernel(args.shared, rows)
    if "optimizer" in only:
        bench_optimizer(args.shared, rows)
    if "validation" in only:
        bench_validation(args.shared, rows)
    if "terms" in only:
        bench_terms(args.shared, rows)
    if args.radius_figure:
        radius_figure(args.shared, args.radius_figure)
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
               platform.processor())
    print(f"Machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"numpy {np.__version__}; {time.strftime('%Y-%m-%d')}\n")
    print("| what | case | result | note |\n| --- | --- | --- | --- |")
    for r in rows:
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main()
