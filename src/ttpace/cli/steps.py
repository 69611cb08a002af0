"""The handlers of the pipeline's own steps (``ttpace step NAME``): what the Snakemake rules
run, each also runnable by hand. As the user's commands (:mod:`ttpace.cli.handlers`): check
the paths, call one function of a stage module (imported here, when the step runs), write.
"""

from __future__ import annotations

from pathlib import Path

from ttpace.base.errors import InputError, atomic_output, output_path
from ttpace.base.provenance import check_paths
from ttpace.cli.handlers import config_of, model_inputs, run_params, write_text


def riders_report(args):
    from ttpace.base.tables import write_csv_md
    from ttpace.inputs.rider import models_table, read_fitted
    from ttpace.outputs import plots

    check_paths({"fits": args.fits}, {"--figure": output_path(args.figure, ".png"),
                                      "--table": output_path(args.table, ".csv")})
    fits = {Path(f).stem: read_fitted(f) for f in args.fits}
    write_csv_md(models_table(fits), args.table)
    plots.save(plots.power_duration(fits), Path(args.figure))


def study(args):
    from ttpace.analysis import studies
    from ttpace.base.tables import write_json, write_parquet
    from ttpace.outputs import plots

    out = Path(args.output)
    summary_path = out.with_name(out.name.split(".")[0] + ".json")
    if out.suffix.lower() == ".json":
        raise InputError("-o", str(out), "is the study's table (Parquet, CSV for rain); its JSON summary is "
                         f"written beside it ({summary_path.name} of -o {out.with_suffix('.parquet').name})")
    if args.kind != "rain" and not args.figure:
        raise InputError("--figure", args.kind, "this study draws a figure; give its path without extension")
    check_paths({**model_inputs(args), "--plans": args.plans,
                 "--plans (JSON)": [Path(p).with_suffix(".json") for p in args.plans]},
                {"-o": out, "-o (its JSON summary)": summary_path,
                 "--figure": output_path(args.figure, ".png") if args.figure else None})
    cfg = config_of(args)
    result = studies.study_plans(args.course, args.rider, args.rider_card, args.segments, args.plans, args.kind,
                                 cfg.studies, args.name,
                                 "--stretch" if args.stretch else "studies.missed_targets.stretch_m")
    if args.kind == "rain":
        with atomic_output(out) as tmp:
            result["table"].to_csv(tmp, index=False)
    else:
        write_parquet(result["table"], out, result["table_meta"])
    if result["figure"] is not None:
        draw, figure_args = result["figure"]
        plots.save(getattr(plots, draw)(*figure_args), Path(args.figure))
    write_json(result["summary"], summary_path)


def plot_strategies(args):
    from ttpace.outputs import plots
    from ttpace.outputs.report import strategies_figure

    traces_in = [Path(f).with_suffix(".trace.parquet") for f in args.plans]
    check_paths({"--course": args.course, "--plans": args.plans, "traces": traces_in},
                {"--figure": output_path(args.figure, ".png")})
    plots.save(strategies_figure(args.course, args.plans, args.name, args.weather), Path(args.figure))


def plot_plan_vs_curve(args):
    from ttpace.outputs import plots
    from ttpace.outputs.report import plan_vs_curve_figure

    traces_in = [Path(f).with_suffix(".trace.parquet") for f in args.plans]
    check_paths({"--course": args.course, "--rider": args.rider, "--plans": args.plans, "traces": traces_in},
                {"--figure": output_path(args.figure, ".png")})
    plots.save(plan_vs_curve_figure(args.course, args.rider, args.plans, args.name), Path(args.figure))


def laps(args):
    from ttpace.base.tables import write_csv_md
    from ttpace.inputs.course import read_course
    from ttpace.planning.plan_tables import plans_lap_table

    traces = [Path(f).with_suffix(".trace.parquet") for f in args.plans]
    check_paths({"--course": args.course, "--plans": args.plans, "traces": traces},
                {"--table": output_path(args.table, ".csv")})
    course, _ = read_course(args.course)
    write_csv_md(plans_lap_table(course, args.plans, args.lap_starts, args.course), args.table)


def plans_table(args):
    from ttpace.base.tables import write_csv_md
    from ttpace.planning.plan_tables import plans_summary_table

    check_paths({"--plans": args.plans, "summaries": [Path(f).with_suffix(".json") for f in args.plans]},
                {"--table": output_path(args.table, ".csv"),
                 "--table (md)": output_path(args.table, ".md")})
    write_csv_md(plans_summary_table(args.plans), args.table)


def convergence(args):
    from ttpace.analysis.studies import run_convergence
    from ttpace.base.tables import write_parquet

    check_paths(model_inputs(args), {"-o": args.output, **_table_and_figure(args)})
    cfg = config_of(args)
    df, meta = run_convergence(args.course, args.rider, args.rider_card, args.segments, run_params(args, cfg), cfg)
    write_parquet(df, Path(args.output), meta)
    _write_convergence_table_and_figure(df, args)


def _table_and_figure(args) -> dict:
    return {"--table": output_path(args.table, ".csv") if args.table else None,
            "--figure": output_path(args.figure, ".png") if args.figure else None}


def _write_convergence_table_and_figure(df, args) -> None:
    from ttpace.base.tables import write_csv_md
    from ttpace.outputs import plots

    if args.table:
        write_csv_md(df, Path(args.table))
    if args.figure:
        plots.save(plots.convergence(df, args.name), Path(args.figure))


def convergence_gather(args):
    from ttpace.analysis.studies import gather_convergence
    from ttpace.base.tables import read_parquet_meta, write_parquet

    check_paths({"--parts": args.parts}, {"-o": args.output, **_table_and_figure(args)})
    df, meta = gather_convergence([(p, *read_parquet_meta(p)) for p in args.parts])
    write_parquet(df, Path(args.output), meta)
    _write_convergence_table_and_figure(df, args)


def race_plan(args):
    from ttpace.outputs import plots
    from ttpace.outputs.report import race_plan_figure
    from ttpace.planning.plans import plan_inputs

    check_paths({"--course": args.course, "--segments": args.segments, **plan_inputs("--plan", args.plan),
                 "--study": args.study, "--rider-card": args.rider_card},
                {"-o": output_path(args.output, ".png"), "-o (pdf)": output_path(args.output, ".pdf")})
    fig = race_plan_figure(args.course, args.plan, args.segments, args.study, args.rider_card, args.rider_name,
                           args.course_name, args.weather)
    plots.save(fig, Path(args.output), formats=("png", "pdf"), metadata={"plan": args.plan}, tight=False)


def plan_page(args):
    from ttpace.cli.handlers import require_suffix
    from ttpace.outputs.plan_pages import race_plan_page_file
    from ttpace.planning.plans import plan_inputs

    require_suffix("-o", args.output, ".html", "the page is HTML: give NAME.html")
    check_paths({"--course": args.course, **plan_inputs("--plan", args.plan), "--rider-card": args.rider_card},
                {"-o": Path(args.output)})
    write_text(args.output, race_plan_page_file(args.course, args.plan, args.rider_card, args.rider_name,
                                                args.course_name, args.weather, args.tiles))


def team_page(args):
    from ttpace.cli.handlers import require_suffix
    from ttpace.outputs.plan_pages import team_plan_page_file

    require_suffix("-o", args.output, ".html", "the page is HTML: give NAME.html")
    check_paths({"--course": args.course, "--plan (plan.csv)": Path(args.plan) / "plan.csv",
                 "--plan (plan.json)": Path(args.plan) / "plan.json"}, {"-o": Path(args.output)})
    write_text(args.output, team_plan_page_file(args.course, args.plan, args.course_name, args.tiles))


def rider_assumptions(args):
    from ttpace.analysis.race_inputs import read_priors
    from ttpace.analysis.validation import assumptions_table
    from ttpace.base.tables import write_csv_md

    check_paths({"--priors": args.priors}, {"-o": output_path(args.output, ".csv")})
    if not Path(args.riders_dir).is_dir():
        raise InputError("--riders-dir", args.riders_dir, "not a folder")
    table = assumptions_table(args.riders_dir, read_priors(args.priors))
    if table.empty:
        raise InputError(args.riders_dir, "", "no rider card (NAME.yaml with NAME.mmp.csv beside it)")
    write_csv_md(table, Path(args.output))
    print(f"{table['rider'].nunique()} riders, {len(table)} assumptions")


def studies_tables(args):
    from ttpace.analysis.studies import read_summaries, summary_tables
    from ttpace.base.tables import write_csv_md

    out = Path(args.outdir)
    check_paths({"summaries": args.summaries}, {f"--outdir ({t})": out / f"{t}.csv" for t in
                                                ("rain", "missed-targets", "random-winds")})
    for name, table in summary_tables(read_summaries(args.summaries)).items():
        write_csv_md(table, out / name)


def bound_study(args):
    import pandas as pd

    from ttpace.analysis.bound_study import gap_by_segments_and_levels
    from ttpace.base.tables import write_csv_md
    from ttpace.outputs import bound_figures, plots
    from ttpace.planning.bound_gap import read_bound_for, read_bound_profile
    from ttpace.planning.plans import race_model

    plan_json, trace = Path(args.plan).with_suffix(".json"), Path(args.plan).with_suffix(".trace.parquet")
    inputs = model_inputs(args)
    check_paths({**inputs, "--bound": args.bound, "--bound (its profile)": Path(args.bound).with_suffix(
        ".csv"), "--plan": args.plan, "--plan (JSON)": plan_json, "--plan (trace)": trace},
        {"--table": output_path(args.table, ".csv"), "--figure": output_path(args.figure, ".png"),
         "--profile-figure": output_path(args.profile_figure, ".png")})
    cfg = config_of(args)
    params = run_params(args, cfg)
    model = race_model(args.course, args.rider, args.rider_card, inputs["--segments"], params)
    bound = read_bound_for(args.bound, model, {"course": args.course, "rider": args.rider,
                                               "rider_card": args.rider_card})
    # Every input read and both figures drawn before any file is written: a bad profile or
    # trace leaves nothing half-written.
    plan, trace_df, profile = pd.read_csv(args.plan), pd.read_parquet(trace), read_bound_profile(args.bound)
    study = cfg.bound.study
    df = gap_by_segments_and_levels(model, cfg.optimizer, float(bound["finish_time_s"]), study.segment_counts,
                                    study.level_counts)
    gap_figure = bound_figures.gap_by_segments_and_levels(df, args.name)
    profile_figure = bound_figures.plan_against_bound(model.course, plan, trace_df, profile, args.name)
    write_csv_md(df, Path(args.table))
    plots.save(gap_figure, Path(args.figure))
    plots.save(profile_figure, Path(args.profile_figure))


def team_study(args):
    from ttpace.base.tables import write_csv_md
    from ttpace.outputs import plots
    from ttpace.outputs.team_study import study_figure, study_table

    check_paths({"--plan": args.plan, "--variants": args.variants},
                {"--figure": output_path(args.figure, ".png"), "--table": output_path(args.table, ".csv")})
    table = study_table(args.plan, args.variants)
    write_csv_md(table, args.table)
    plots.save(study_figure(table, args.name), Path(args.figure))


def team_squad_chunk(args):
    from ttpace.planning import team_files
    from ttpace.planning import team_squad_parts as P

    chunk, chunks = P.parse_chunk(args.chunk)
    check_paths({"--course": args.course, "--segments": args.segments, "--team": args.team, "--riders": args.riders,
                 "--settings": args.settings}, {"-o": Path(args.output)})
    cfg = config_of(args)
    params = run_params(args, cfg)
    team_files.check_team_params(params)
    ti = team_files.read_team_inputs(args.course, args.team, args.riders, cfg, params, args.segments)
    part = team_files.screen_chunk(ti, chunk, chunks)
    P.write_part(args.output, chunk, chunks, part["key"], part["teams"], part["chunk_teams"], part["planned"],
                 part["dropped_by_bound"], part["bound_valid"], ti.team.name)
    print(f"{ti.team.name}: chunk {chunk}/{chunks}: {len(part['chunk_teams'])} of {part['teams']} teams, "
          f"{len(part['planned'])} planned, {part['dropped_by_bound']} dropped by the bound")


def report_index(args):
    from ttpace.outputs.index_page import index_page

    report_dir = Path(args.report_dir)
    from ttpace.outputs.run_warnings import gather_warnings

    check_paths({"--tables": args.tables, "--plan-summaries": args.plan_summaries, "--fits": args.fits},
                {"--report-dir (md)": report_dir / "index.md", "--report-dir (html)": report_dir / "index.html"})
    md, page = index_page(report_dir, [Path(t) for t in args.tables], config_of(args),
                          gather_warnings(args.plan_summaries, args.fits))
    write_text(report_dir / "index.md", md)
    write_text(report_dir / "index.html", page)


def validation_gather(args):
    from ttpace.analysis.validation import gather, read_part
    from ttpace.cli.handlers import write_validation

    check_paths({"--parts": args.parts, "--parts (JSON)": [Path(p).with_suffix(".json") for p in args.parts]},
                {"--table": output_path(args.table, ".csv"), "--figure": output_path(args.figure, ".png"),
                 "--draws": Path(args.draws)})
    res = gather([read_part(p) for p in args.parts], args.results)
    write_validation(res, args.table, args.figure, args.draws)
    print(res.note or res.table.to_string(index=False))
