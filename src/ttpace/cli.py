"""Command line: ``ttpace SUBCOMMAND ...``. Each subcommand is one pipeline step."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from .errors import InputError

log = logging.getLogger("ttpace")


def _course(args):
    from . import course as C
    from . import plots

    settings = C.CourseSettings(grid_step_m=args.grid_step_m, slope_k=args.slope_k,
                                radius_points=args.radius_points,
                                min_segment_length_m=args.min_segment_length_m)
    course, segments, meta = C.build_course(args.track, settings)
    out = Path(args.output)
    seg_path = Path(args.segments) if args.segments else out.with_name(out.name.replace(".parquet", "") + ".segments.csv")
    C.write_course(course, meta, out)
    from .errors import atomic_output
    with atomic_output(seg_path) as tmp:
        segments.to_csv(tmp, index=False, float_format="%.10g")
    if args.figures:
        name = C.course_name(args.track) if not args.name else args.name
        fig_dir = Path(args.figures)
        md = {"source": meta["source_file"], "sha256": meta["source_sha256"]}
        plots.save(plots.course_3d(course, name), fig_dir / f"course-{name}-3d", metadata=md)
        plots.save(plots.course_radius(course, name), fig_dir / f"course-{name}-radius", metadata=md)
        plots.save(plots.course_segments(course, segments, name), fig_dir / f"course-{name}-segments",
                   metadata=md)
    print(json.dumps({k: meta[k] for k in ("total_length_m", "elevation_gain_m", "n_segments")}))


def _fit(args):
    from .rider import fit_rider, write_json

    card = args.card
    if card is None:
        beside = Path(args.mmp).with_name(Path(args.mmp).name.replace(".mmp.csv", "") + ".yaml")
        card = beside if beside.exists() else None
    result = fit_rider(args.mmp, card)
    write_json(result, args.output)
    print(json.dumps({k: result[k] for k in ("cp_w", "w_prime_j", "pmax_w", "a_w", "rmse_w",
                                             "poorly_determined")}))


def _mmp(args):
    from .mmp import mmp_from_rides, write_mmp

    df = mmp_from_rides(args.rides)
    write_mmp(df, args.output)
    print(df.to_string(index=False))


def _riders_report(args):
    import pandas as pd

    from . import plots
    from .errors import atomic_output
    from .rider import read_fitted

    fits = {Path(f).stem: read_fitted(f) for f in args.fits}
    plots.save(plots.power_duration(fits), Path(args.figure))
    rows = []
    for name, fit in fits.items():
        rows.append({"rider": name, "model": "omni-pd", **{k: fit[k] for k in
                     ("cp_w", "w_prime_j", "pmax_w", "a_w", "rmse_w", "n_points")},
                     "cp_w_stderr": fit["cp_w_stderr"], "w_prime_j_stderr": fit["w_prime_j_stderr"],
                     "fixed": " ".join(fit["fixed_parameters"]),
                     "poorly_determined": " ".join(fit["poorly_determined"])})
        for c in fit["classic"]:
            rows.append({"rider": name, **c})
    table = pd.DataFrame(rows)
    cols = ["rider", "model", "cp_w", "cp_w_stderr", "w_prime_j", "w_prime_j_stderr", "pmax_w",
            "pmax_w_stderr", "a_w", "rmse_w", "n_points", "fixed", "poorly_determined", "note"]
    table = table.reindex(columns=cols)
    stem = Path(args.table)
    with atomic_output(stem.with_suffix(".csv")) as tmp:
        table.to_csv(tmp, index=False, float_format="%.4g")
    with atomic_output(stem.with_suffix(".md")) as tmp:
        tmp.write_text(table.astype(object).where(table.notna(), "").to_markdown(index=False, floatfmt=".4g")
                       + "\n")


def _model_params(args, base=None):
    from . import physics as ph

    return ph.parse_params(args.param or [], base)


def _simulate(args):
    import numpy as np
    import pandas as pd

    from .simulate import load_model, plan_to_segment_powers, summary

    model = load_model(args.course, args.rider, args.rider_card, args.segments, _model_params(args))
    if args.plan:
        try:
            plan = pd.read_csv(args.plan)
        except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
            raise InputError(args.plan, "", f"not a readable plan CSV ({exc})") from None
        powers = plan_to_segment_powers(plan, model.segments, args.plan)[None, :]
    else:
        powers = np.full((1, model.n_segments), args.power)
    res = model.simulate(powers, splits=True)
    out = summary(model, powers, res)
    from dataclasses import asdict

    out["params"] = asdict(model.params)
    if args.trace:
        from .errors import atomic_output

        with atomic_output(args.trace) as tmp:
            model.trace(powers[0]).to_csv(tmp, index=False, float_format="%.6g")
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        t = out["finish_time_s"]
        print(f"finish {t:.1f} s ({t / 60:.2f} min), {out['average_speed_mps'] * 3.6:.2f} km/h, "
              f"lowest energy {out['min_energy']:.3f}" if t else "did not finish (stalled)")


def _optimize(args):
    from dataclasses import asdict

    from .course import sha256_of
    from .errors import atomic_output
    from .optimize import optimise, plan_table, power_levels
    from .rider import write_json
    from .simulate import default_segments_path, load_model

    if args.levels:
        try:
            levels = [float(x) for x in args.levels.split(",")]
        except ValueError:
            raise InputError("--levels", args.levels, "expected comma-separated watts, e.g. 350,400,450") from None
        if len(levels) < 2 or min(levels) <= 0:
            raise InputError("--levels", args.levels, "need at least two positive levels")
    model = load_model(args.course, args.rider, args.rider_card, args.segments, _model_params(args))
    if not args.levels:
        levels = power_levels(model.cp_w, args.level_count, args.low_cp_fraction, args.high_cp_fraction)
    plan = optimise(model, args.method, levels, n=args.n, k=args.k, seed=args.seed)
    table = plan_table(model, plan)
    plan.finish_time_s = float(table["split_time_s"].iloc[-1])
    out = Path(args.output)
    seg_path = args.segments or default_segments_path(args.course)
    summary = {
        "finish_time_s": plan.finish_time_s, "optimizer": plan.method, "method": args.method,
        "settings": plan.settings, "seed": args.seed, "wall_time_s": plan.wall_time_s,
        "levels_w": [float(x) for x in levels], "params": asdict(model.params),
        "inputs": {name: {"file": str(f), "sha256": sha256_of(f)} for name, f in
                   (("course", args.course), ("segments", seg_path), ("rider", args.rider),
                    ("rider_card", args.rider_card)) if f},
        "min_energy": float(table["energy_end"].min()),
    }
    with atomic_output(out) as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    write_json(summary, out.with_suffix(".json"))
    print(f"{plan.method}: {plan.finish_time_s:.1f} s in {plan.wall_time_s:.1f} s of optimisation")


def _add_model_args(p):
    p.add_argument("--course", required=True, help="course Parquet (results/courses/NAME.parquet)")
    p.add_argument("--rider", required=True, help="fitted rider JSON (results/riders/NAME.json)")
    p.add_argument("--rider-card", help="rider card YAML (mass, bike mass, CdA, C_rr)")
    p.add_argument("--segments", help="segments CSV (default: beside the course)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="override a model parameter (repeatable): " + ", ".join(_param_names()))


def _param_names():
    from .physics import PARAM_NAMES

    return PARAM_NAMES


def build_parser():
    p = argparse.ArgumentParser(prog="ttpace", description=__doc__)
    p.add_argument("-v", "--verbose", action="store_true")
    sub = p.add_subparsers(dest="command", required=True)

    c = sub.add_parser("course", help="grid and segment a course (GPX or NAME.profile.csv)")
    c.add_argument("track")
    c.add_argument("-o", "--output", required=True, help="course Parquet")
    c.add_argument("--segments", help="segments CSV (default: beside the Parquet)")
    c.add_argument("--figures", help="folder for the course figures")
    c.add_argument("--name", help="course name in figure titles and file names")
    c.add_argument("--grid-step-m", type=float, default=10.0)
    c.add_argument("--slope-k", type=int, default=5)
    c.add_argument("--radius-points", type=int, default=7)
    c.add_argument("--min-segment-length-m", type=float, default=800.0)
    c.set_defaults(func=_course)

    f = sub.add_parser("fit", help="fit Omni-PD (and the classic models) to a power curve")
    f.add_argument("mmp", help="NAME.mmp.csv: duration_s, power_w, source")
    f.add_argument("-o", "--output", required=True, help="fitted rider JSON")
    f.add_argument("--card", help="rider card YAML (default: NAME.yaml beside the curve)")
    f.set_defaults(func=_fit)

    m = sub.add_parser("mmp", help="maximal-mean-power curve from rides (GPX with power, FIT)")
    m.add_argument("rides", nargs="+")
    m.add_argument("-o", "--output", required=True, help="NAME.mmp.csv")
    m.set_defaults(func=_mmp)

    r = sub.add_parser("riders-report", help="power-duration figure and model table of fitted riders")
    r.add_argument("fits", nargs="+")
    r.add_argument("--figure", required=True, help="figure path without extension")
    r.add_argument("--table", required=True, help="table path without extension")
    r.set_defaults(func=_riders_report)

    s = sub.add_parser("simulate", help="race one strategy: constant power or a plan")
    _add_model_args(s)
    g = s.add_mutually_exclusive_group(required=True)
    g.add_argument("--power", type=float, help="constant power [W]")
    g.add_argument("--plan", help="plan CSV: segment_id, power_w (or start_m, end_m, power_w)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--trace", help="write the full trace (time, distance, speed, power, energy) CSV")
    s.set_defaults(func=_simulate)

    o = sub.add_parser("optimize", help="optimise the power per segment")
    _add_model_args(o)
    o.add_argument("--method", choices=["tree", "best"], default="best",
                   help="tree: the paper's tree search; best: DP over the levels, then continuous refinement")
    o.add_argument("--levels", help="comma-separated power levels [W] (default: from the fractions of CP)")
    o.add_argument("--level-count", type=int, default=10)
    o.add_argument("--low-cp-fraction", type=float, default=0.8)
    o.add_argument("--high-cp-fraction", type=float, default=1.35)
    o.add_argument("--n", type=int, default=1000, help="tree search: random completions per level")
    o.add_argument("--k", type=int, default=10, help="tree search: score = k-th best completion")
    o.add_argument("--seed", type=int, default=0)
    o.add_argument("-o", "--output", required=True, help="plan CSV; its JSON summary is written beside it")
    o.set_defaults(func=_optimize)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="ttpace: %(levelname)s: %(message)s")
    try:
        args.func(args)
    except InputError as exc:
        print(f"ttpace: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
