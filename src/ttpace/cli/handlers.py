"""The handlers of the user's commands (``ttpace course``, ``fit``, ``optimize``...), and what
every handler shares: the resolved config, the model's input files, the model parameters.

Every handler does the same three things: check its paths (no output over an input or another
output, every output writable), call one function of a stage module, write. Stage modules are
imported inside the handlers, so that ``ttpace --help`` imports none of them (numba, pandas,
matplotlib). :func:`ttpace.cli.main.main` runs a handler inside
:func:`ttpace.base.provenance.all_or_nothing`, so a command writes all of its outputs or none.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from ttpace.base.errors import InputError, atomic_output, output_path
from ttpace.base.provenance import check_paths, find_recorded
from ttpace.params import config as cfgmod

log = logging.getLogger("ttpace")


# ------------------------------------------------------------------ shared by the handlers


def config_of(args) -> cfgmod.Config:
    """The resolved config of a command: defaults < --settings < the options given."""
    given = {}
    for dest, (option, key) in getattr(args, "_config_keys", {}).items():
        value = getattr(args, dest, None)
        if value is not None:
            given[key] = (option, value)
    return cfgmod.resolve(getattr(args, "settings", None), given)


def model_inputs(args) -> dict:
    from ttpace.inputs.course import segments_path_for

    _recorded_card(args)
    return {"--course": args.course, "--segments": args.segments or segments_path_for(args.course),
            "--rider": args.rider,
            "--rider-card": args.rider_card}


def _recorded_card(args):
    """No ``--rider-card``: the card the fit recorded (``ttpace fit --card``), where it still is.

    Looked for as recorded (relative to the folder the command runs in) and where it was
    when fitted (``card_file_resolved``), so that a fit made in the project's folder is
    raced from any other; of those that exist, the one whose sha256 is the fit's comes
    first. Named in a warning, since the card's masses and CdA set the physics; with no
    card recorded, or none of the recorded places there, the command goes on without one
    (where it needs a card, its error line says what was looked for)."""
    from ttpace.inputs.rider import read_fitted

    if args.rider_card or not args.rider or not Path(args.rider).is_file():
        return
    fitted = read_fitted(args.rider)
    card, same = find_recorded(fitted.get("card_file"), fitted.get("card_file_resolved"), fitted.get("card_sha256"))
    if card is None:
        places = [p for p in (fitted.get("card_file"), fitted.get("card_file_resolved")) if p]
        if places:  # warnings are shown only on success: said in the error line, if one comes (main)
            args.recorded_card_missing = (f"the card the fit of {args.rider} recorded is not there: "
                                          f"{' or '.join(dict.fromkeys(places))}, from {Path.cwd()}")
        return
    args.rider_card = card
    log.warning("no --rider-card given: using the card the fit of %s recorded, %s%s", args.rider, card,
                "" if same else " (changed since the fit)")


def _load_model(args, params):
    from ttpace.model.race_model import load_model

    return load_model(args.course, args.rider, args.rider_card, args.segments, params)


def run_params(args, cfg, forecast_ok=False):
    from ttpace.params.run_settings import model_params

    settings = getattr(args, "settings", None)
    source = cfgmod.settings_source(settings) if settings else "config"  # where a bad parameter is
    return model_params(cfg, getattr(args, "weather", None), args.param or [], source=source,
                        forecast_ok=forecast_ok)


def run_forecast(args, cfg):
    """(forecast file, start) the command races (``--forecast``/``--start``, else its weather
    scenario's), with the file's role for the path checks: ({}, (None, None)) for constant weather."""
    from ttpace.planning.plans import scenario_forecast

    forecast = scenario_forecast(cfg, getattr(args, "weather", None), args.forecast, args.start)
    return ({"--forecast": forecast[0]} if forecast[0] else {}), forecast


def write_text(path, text):
    with atomic_output(path) as tmp:
        Path(tmp).write_text(text)


def require_suffix(option, path, suffix, why):
    """Refuse an output whose name says another format than the one written (``why`` says which)."""
    if Path(path).suffix.lower() != suffix:
        raise InputError(option, str(path), why)


# ------------------------------------------------------------------ the user's commands


def course(args):
    from ttpace.base.tables import write_parquet
    from ttpace.inputs import course as C
    from ttpace.outputs import plots

    out = Path(args.output)
    # A course named x.csv would be Parquet bytes under a CSV name (segments named x.parquet, CSV
    # text under a Parquet name, were written over a course).
    require_suffix("-o", out, ".parquet", "a gridded course is Parquet: give NAME.parquet (its segments go "
                    "beside it as NAME.segments.csv)")
    seg_path = Path(args.segments) if args.segments else C.segments_path_for(out)
    require_suffix("--segments", seg_path, ".csv", "segments are a CSV table: give NAME.csv")
    name = args.name or C.course_name(args.track)
    figures = {}
    if args.figures:
        figures = {kind: Path(args.figures) / f"course-{name}-{kind}" for kind in ("3d", "radius", "segments")}
    check_paths({"track": args.track}, {"-o": out, "--segments": seg_path,
                                        **{f"--figures ({k})": output_path(p, ".png") for k, p in figures.items()}})
    cfg = config_of(args)
    course, segments, meta = C.build_course(args.track, cfg.course)
    meta["name"] = name  # the race-plan page's title: a course written to t400.parquet is still its GPX's
    write_parquet(course, out, meta)
    with atomic_output(seg_path) as tmp:
        segments.to_csv(tmp, index=False, float_format="%.10g")
    md = {"source": meta["source_file"], "sha256": meta["source_sha256"]}
    for kind, fig in (plots.course_figures(course, segments, name) if figures else {}).items():
        plots.save(fig, figures[kind], metadata=md)
    print(json.dumps({k: meta[k] for k in ("total_length_m", "elevation_gain_m", "n_segments", "lap_starts_m")}))


def fit(args):
    from ttpace.base.tables import write_json
    from ttpace.inputs.rider import card_beside
    from ttpace.model.rider_fit import fit_rider

    card = card_beside(args.mmp) if args.card is None else args.card
    require_suffix("-o", args.output, ".json", "a fitted rider is JSON: give NAME.json")
    check_paths({"mmp": args.mmp, "--card": card}, {"-o": args.output})
    result = fit_rider(args.mmp, card)
    write_json(result, args.output)
    print(json.dumps({k: result[k] for k in ("cp_w", "w_prime_j", "pmax_w", "a_w", "rmse_w",
                                             "poorly_determined")}))


def mmp(args):
    from ttpace.inputs.mmp import mmp_from_rides, write_mmp

    require_suffix("-o", args.output, ".csv", "a power curve is a CSV table: give NAME.mmp.csv")
    check_paths({"rides": args.rides}, {"-o": args.output})
    df = mmp_from_rides(args.rides)
    write_mmp(df, args.output)
    print(df.to_string(index=False))


def aero(args):
    from ttpace.analysis.aero import describe, fit_aero, virtual_elevation_figure
    from ttpace.outputs import plots

    figure = Path(args.figure) if args.figure else None
    check_paths({"ride": args.ride, "--rider-card": args.rider_card},
                {"--figure": figure and output_path(figure, ".png"),
                 "--figure (SVG)": figure and output_path(figure, ".svg")})
    result = fit_aero(args.ride, args.rider_card, args.from_s, args.to_s, args.wind_speed_mps, args.wind_from_deg,
                      crr=args.crr)
    if args.figure:
        plots.save(virtual_elevation_figure(result), Path(args.figure), metadata={"ride": args.ride})
    print(describe(result, as_json=args.json))


def export(args):
    from ttpace.outputs.export import POWER_RANGE_FRACTION, export_plan
    from ttpace.planning.plans import plan_inputs

    require_suffix("-o", args.output, ".fit", "a head unit reads FIT files: give NAME.fit")
    check_paths({**plan_inputs("plan", args.plan), "--course": args.course}, {"-o": args.output})
    fraction = POWER_RANGE_FRACTION if args.power_range_fraction is None else args.power_range_fraction
    print(json.dumps(export_plan(args.plan, args.course, args.format, args.output, args.rider_name,
                                 args.course_name, fraction)))


def simulate(args):
    from ttpace.base.provenance import dumps
    from ttpace.planning.plans import plan_inputs, simulate_plan

    cfg = config_of(args)
    forecast_file, forecast = run_forecast(args, cfg)
    check_paths({**model_inputs(args), **plan_inputs("--plan", args.plan), **forecast_file, "--priors": args.priors},
                {"--trace": args.trace, "--scenarios-out": args.scenarios_out})
    out, trace = simulate_plan(args.course, args.rider, args.rider_card, args.segments,
                               run_params(args, cfg, forecast_ok=True), args.plan, args.power, trace=bool(args.trace),
                               forecast=forecast)
    if args.scenarios_out:
        from ttpace.cli.robust_handlers import scenarios_out
        from ttpace.planning.plans import simulation_inputs

        params = run_params(args, cfg, forecast_ok=True)
        model, powers = simulation_inputs(args.course, args.rider, args.rider_card, args.segments, params,
                                          args.plan, args.power, forecast)
        out["scenarios"] = scenarios_out(args, cfg, model, powers[0], params, forecast).shape[0]
    if trace is not None and Path(args.trace).suffix.lower() == ".parquet":  # as the pipeline's traces
        from ttpace.base.tables import write_parquet

        write_parquet(trace, Path(args.trace), {"params": out["params"], "physics_used": out["physics_used"]})
    elif trace is not None:
        with atomic_output(args.trace) as tmp:
            trace.to_csv(tmp, index=False, float_format="%.6g")
    if args.json:
        print(dumps(out))
    else:
        t = out["finish_time_s"]
        # Asked more than the rider has: said, not left to "lowest energy 0.000".
        empty = (f" (the energy ran out: from there the rider held at most {out['exhausted_power_w']:.0f} W, not "
                 "the power asked)") if out["exhausted"] else ""
        print(f"finish {t:.1f} s ({t / 60:.2f} min), {out['average_speed_mps'] * 3.6:.2f} km/h, "
              f"lowest energy {out['min_energy']:.3f}{empty}, {out['time_lost_in_corners_s']:.1f} s lost in corners"
              if t else f"did not finish (stalled at km {out['stalled_at_m'] / 1000:.2f}: the power cannot hold "
              "the stall speed there)")


def optimize(args):
    from ttpace.planning import plans
    from ttpace.planning.plan_files import write_plan

    require_suffix("-o", args.output, ".csv", "a plan is a CSV table: give NAME.csv (its summary NAME.json and "
                    "trace NAME.trace.parquet go beside it)")
    outputs = plans.plan_outputs(args.output)
    cfg = config_of(args)
    forecast_file, forecast = run_forecast(args, cfg)
    check_paths({**model_inputs(args), **forecast_file, "--priors": args.priors, "--bound": args.bound}, outputs)
    params = run_params(args, cfg, forecast_ok=True)
    model = plans.race_model(args.course, args.rider, args.rider_card, args.segments, params, forecast)
    inputs = {option.lstrip("-").replace("-", "_"): path for option, path in {**model_inputs(args),
                                                                             **forecast_file}.items()}
    bound, seed = _bound_for(args, model, inputs)  # checked before the optimiser runs
    if cfg.robust.objective != "deterministic":
        from ttpace.cli.robust_handlers import optimize_robust

        table, trace, summary = optimize_robust(args, cfg, model, inputs, params, forecast)
    else:
        table, trace, summary = plans.make_plan(model, cfg.optimizer, inputs, bound_seed=seed)
    summary["weather"] = plans.weather_name(cfg, args.weather, params)  # its name on the race-plan page
    if forecast[0] is not None:  # raced in the control member: said in the plan, and checked covered
        from ttpace.model.forecast_model import finish_within_forecast, forecast_record

        finish_within_forecast(model, [summary["finish_time_s"] or 0.0])
        summary["forecast"] = forecast_record(model)
    if bound is not None:
        from ttpace.planning.bound_gap import gap_record

        summary.update(gap_record(summary["finish_time_s"], bound, args.bound))
    from ttpace.planning.plan_warnings import above_record_warning

    warning = above_record_warning(summary, model.params.fatigue, model.rider.get("input_file", args.rider))
    summary["warnings"] = [warning] if warning else []  # gathered by the report and the pipeline's end
    write_plan(args.output, table, trace, summary)
    if warning:  # a coach takes the plan to the road: the terminal says it
        log.warning("%s: %s", args.output, warning["message"].removesuffix("."))
    t = summary["finish_time_s"]
    print(f"{summary['optimizer']}: " + (f"{t:.1f} s" if t is not None else "does not finish") +
          f" in {summary['wall_time_s']:.1f} s of optimisation")


def forecast(args):
    from ttpace.inputs import forecast_fetch as F
    from ttpace.inputs.course import read_course
    from ttpace.inputs.forecast import parse_start, read_forecast

    require_suffix("-o", args.output, ".json", "a forecast is the API's JSON: give NAME.json")
    check_paths({"--course": args.course}, {"-o": args.output})
    start_s = parse_start(args.start)
    if args.points < 1:
        raise InputError("--points", str(args.points), "at least one point")
    course, _ = read_course(args.course)
    lat, lon = course["lat_deg"].to_numpy(float), course["lon_deg"].to_numpy(float)
    if not (np.isfinite(lat).all() and np.isfinite(lon).all()):
        raise InputError(args.course, "lat_deg", "a course without coordinates (a profile): no place to forecast")
    url = F.request_url(F.course_points(lat, lon, course["distance_m"].to_numpy(float), args.points), start_s,
                        args.ensemble, args.model)
    body = F.fetch_json(url)
    with atomic_output(args.output) as tmp:
        Path(tmp).write_bytes(body)
        try:  # what the readers refuse is not written
            fc = read_forecast(tmp)
        except InputError as exc:
            raise InputError(url.split("?")[0], exc.place, f"the API's answer: {exc.problem}") from None
        fc.check_covers(start_s, start_s, "the start")
    print(f"{args.output}: {fc.n_members} member(s), {fc.latitude_deg.size} point(s), {fc.time_utc.size} hours "
          f"from {fc.time_utc[0]}Z")


def _bound_for(args, model, inputs):
    """The bound's JSON of ``--bound``, checked to be of this plan's race, and the start its
    profile gives the optimiser (levels -> (powers per segment, the bound's time)); None, None
    without it."""
    if not getattr(args, "bound", None):
        return None, None
    from ttpace.planning.bound_gap import read_bound_for, read_bound_profile, segment_seed_w

    bound = read_bound_for(args.bound, model, inputs)
    profile = read_bound_profile(args.bound)
    return bound, lambda levels: (segment_seed_w(profile, model.segments, levels), float(bound["finish_time_s"]))


def team(args):
    from ttpace.planning import team_files

    outputs = team_files.team_outputs(args.output)
    from ttpace.planning.team_squad_parts import read_part

    inputs = {"--course": args.course, "--segments": args.segments, "--team": args.team, "--riders": args.riders,
              "--settings": args.settings, "--squad-parts": args.squad_parts}
    check_paths(inputs, outputs)
    team_files.check_team_folder(args.output)
    cfg = config_of(args)
    params = run_params(args, cfg)
    team_files.check_team_params(params)
    parts = [read_part(p) for p in args.squad_parts] if args.squad_parts else None
    table, summary = team_files.make_team_plan(args.course, args.team, args.riders, cfg, params, args.segments,
                                               counted=args.counted, allow_drops=False if args.no_drops else None,
                                               squad_parts=parts)
    summary["weather"] = getattr(args, "weather", None)
    with team_files.atomic_folder(args.output) as outdir:  # every file or none
        team_files.write_team_plan(outdir, table, summary)
        _team_workouts(outdir, table, summary)
        _team_page(args, table, summary, outdir)
    b = summary["baselines"]
    print(f"{summary['team_name']}: {summary['finish_time_s']:.1f} s (rider {summary['counted']}); equal pulls "
          f"{b['equal_pulls_s']:.1f} s, CP-proportional pulls {b['cp_proportional_s']:.1f} s; "
          f"{summary['search']['wall_time_s']:.1f} s of search")


def _team_workouts(outdir, table, summary):
    """A FIT workout per rider of a team plan: OUTDIR/NAME.workout.fit."""
    from ttpace.outputs.team_export import rider_steps, rider_workout_bytes

    for name in summary["team"]:
        steps = rider_steps(table, name)
        with atomic_output(Path(outdir) / f"{name}.workout.fit") as tmp:
            Path(tmp).write_bytes(rider_workout_bytes(steps, f"{summary['team_name']} {name}"[:40]))


def _team_page(args, table, summary, outdir):
    """The one-page team plan: OUTDIR/plan.png and plan.pdf."""
    from ttpace.inputs.course import read_course
    from ttpace.outputs import plots
    from ttpace.outputs.team_sheet import team_plan_figure

    course, _ = read_course(args.course)
    fig = team_plan_figure(table, summary, course, Path(args.course).stem)
    plots.save(fig, Path(outdir) / "plan", formats=("png", "pdf"), tight=False)


def bound(args):
    from ttpace.planning import bound as B
    from ttpace.planning.plans import weather_name

    require_suffix("-o", args.output, ".csv", "a bound's profile is a CSV table: give NAME.csv (its summary "
                    "NAME.json goes beside it)")
    out = Path(args.output)
    check_paths(model_inputs(args), {"-o": out, "-o (its JSON summary)": out.with_suffix(".json")})
    cfg = config_of(args)
    params = run_params(args, cfg)
    model = _load_model(args, params)
    inputs = {option.lstrip("-").replace("-", "_"): path for option, path in model_inputs(args).items()}
    result = B.solve_bound(model, cfg.bound)
    summary = B.bound_summary(model, result, inputs)
    summary["weather"] = weather_name(cfg, args.weather, params)
    B.write_bound(out, result.profile, summary)
    raced = summary["raced_finish_time_s"]
    if summary["raced_faster_than_bound"]:
        log.warning("%s: the profile raced by the simulator (%.2f s) is faster than the solution (%.2f s): IPOPT "
                    "found a local optimum, which bounds nothing", args.output, raced, result.finish_time_s)
    print(f"bound: {result.finish_time_s:.2f} s ({summary['solver']['status']}, {result.iterations} iterations, "
          f"{result.wall_time_s:.1f} s); its profile raced by the simulator: "
          + (f"{raced:.2f} s" if raced is not None else "does not finish"))


def _one_folder(option, paths) -> str:
    """The folder of ``paths`` (files the validation reads there by name, or the folder itself);
    "." for none (no race to validate: nothing is read)."""
    if len(paths) == 1 and Path(paths[0]).is_dir():
        return paths[0]
    folders = list(dict.fromkeys(str(Path(p).parent) for p in paths))
    if len(folders) > 1:
        raise InputError(option, " ".join(paths), f"files of {len(folders)} folders ({', '.join(folders)}): the "
                         "validation reads each race's file by name in one folder")
    return folders[0] if folders else "."


def write_validation(res, table, figure, draws) -> None:
    """The table, the intervals figure and the draws (Parquet, its JSON summary beside) of a
    validation. The draws' metadata keeps the table's rows too, to the bit (the CSV rounds), so
    that runs of some races each can be gathered into one (``ttpace step validation-gather``)."""
    from ttpace.base.tables import write_csv_md, write_json, write_parquet
    from ttpace.outputs import plots

    write_csv_md(res.table, Path(table))
    meta = {"settings": res.summary.get("settings"), "note": res.note, "table": res.table.to_dict("records")}
    write_parquet(res.draws, Path(draws), meta)
    write_json(res.summary, Path(draws).with_suffix(".json"))
    plots.save(plots.validation_intervals(res.table), Path(figure))


def validate(args):
    from ttpace.analysis.race_inputs import read_priors
    from ttpace.analysis.validation import assumptions_table, run_configured
    from ttpace.base.tables import write_csv_md
    from ttpace.outputs import plots

    courses_dir, fits_dir = _one_folder("--courses", args.courses), _one_folder("--fits", args.fits)
    riders_dir = args.riders_dir or _one_folder("--rider-cards", args.rider_cards)
    elsewhere = [f for f in args.segments if Path(f).parent != Path(courses_dir)]
    if elsewhere:
        raise InputError("--segments", elsewhere[0], f"not beside the courses ({courses_dir}): the validation reads "
                         "each course's segments beside it")
    check_paths({"--race-days": args.race_days, "--priors": args.priors, "--courses": args.courses,
                 "--segments": args.segments, "--fits": args.fits, "--rider-cards": args.rider_cards},
                {"--table": output_path(args.table, ".csv"),
                 "--assumptions": output_path(args.assumptions, ".csv") if args.assumptions else None,
                 "--figure": output_path(args.figure, ".png"), "--draws": Path(args.draws),
                 # the races' figures go in last, after minutes of draws: their folder is checked first
                 "--tornado-dir": Path(args.tornado_dir) / "validation-tornado.png"})
    cfg = config_of(args)
    # Before minutes of draws: a card of the folder it cannot read is refused first.
    assumptions = assumptions_table(riders_dir, read_priors(args.priors)) if args.assumptions else None
    # --results '' (what the pipeline passes when the reference data is absent): not there.
    res = run_configured(cfg, run_params(args, cfg), args.race_days, args.priors, args.results, courses_dir, fits_dir,
                         riders_dir, args.races)
    write_validation(res, args.table, args.figure, args.draws)
    if assumptions is not None:
        write_csv_md(assumptions, Path(args.assumptions))
    # Titled by race and rider: two riders of one race are two entries, two figures.
    who = {} if res.table.empty or "entry" not in res.table else \
        {r.entry: f"{r.race}, {r.rider}" for r in res.table.drop_duplicates("entry").itertuples()}
    for entry in args.races if args.races is not None else list(res.tornados):
        fig = plots.tornado(res.tornados[entry], who.get(entry, entry)) if entry in res.tornados else \
            plots.note(res.note, entry)
        plots.save(fig, Path(args.tornado_dir) / f"validation-tornado-{entry}")
    print(res.note or res.table.to_string(index=False))
