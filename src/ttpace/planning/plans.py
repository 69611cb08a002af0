"""Plan making: the weather of a run's plan, making a plan, and racing one (the model settings of
a run are :mod:`ttpace.params.run_settings`).

The files a plan is written to and read from are :mod:`ttpace.planning.plan_files`; the
report's tables of plans (one row a plan, one row a lap) :mod:`ttpace.planning.plan_tables`.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from ttpace.base.errors import InputError
from ttpace.base.provenance import finite_or_none, input_record, json_safe
from ttpace.inputs.course import read_course
from ttpace.inputs.rider import read_card, read_fitted_for
from ttpace.inputs.segments import check_segments
from ttpace.model.kernel import C_H, C_K
from ttpace.model.race_model import RaceModel, load_model, summary
from ttpace.params.config import Config, OptimizerConfig, WeatherScenario
from ttpace.params.model_params import ModelParams, check_power_w, params_record
from ttpace.params.run_settings import model_params
from ttpace.planning.feasibility import plan_checks
from ttpace.planning.optimize import optimise, plan_table, power_levels, time_lost_in_corners_s
from ttpace.planning.plan_files import (
    distance_segments,
    is_distance_plan,
    plan_power_w,
    read_plan_csv,
    segment_powers,
)

# -------------------------------------------------------- model settings


def weather_name(cfg: Config, weather: str | None, params: ModelParams) -> str | None:
    """The weather scenario a plan was made for, by name, for its page; None without one, or
    where ``params`` (its ``--param`` pairs) changed any of the scenario's air and road (a
    plan of ``--weather calm --param wind_speed_mps=5`` read "planned for: calm (wind 5 m/s
    ...)")."""
    if weather is None:
        return None
    scenario = model_params(cfg, weather, forecast_ok=True)
    fields = [f for f in WeatherScenario.model_fields if hasattr(params, f)]
    return weather if all(getattr(params, f) == getattr(scenario, f) for f in fields) else None


def scenario_forecast(cfg: Config, weather: str | None, forecast=None, start=None):
    """(forecast file, start time) a run races: ``--forecast``/``--start`` if given (both), else
    the weather scenario's; (None, None) for constant weather."""
    if (forecast is None) != (start is None):
        raise InputError("--forecast" if start is None else "--start", "", "--forecast and --start go together")
    if forecast is not None:
        return str(forecast), str(start)
    w = cfg.weather.get(weather) if weather is not None else None
    return (w.forecast, w.start) if w is not None and w.forecast is not None else (None, None)


# ---------------------------------------------------------- making plans


def stalled_at_m(model, powers, trace=None) -> float | None:
    """Where a plan's rider stalls [m]: the end of the first cell of its trace at the stall
    speed (a stalled rider's trace holds it from there on); None where the rider never does."""
    trace = model.trace(np.asarray(powers, float)) if trace is None else trace
    crawl = trace["distance_m"][trace["speed_mps"] <= model.params.stall_speed_mps * (1 + 1e-9)]
    return float(crawl.iloc[0]) if crawl.size else None


def check_reachable(model, levels, where="--levels", hint=None):
    """Refuse a race no power level can finish (the rider stalls however the levels are spent).

    Each level is raced at constant power; if every one stalls (a wall too steep, a
    headwind too strong, a rider too weak), no plan over these levels is likely to
    finish and the optimisers would have nothing to choose from. The line names the
    segment (and its kilometres) where the level that got furthest stalled.
    """
    levels = np.asarray(levels, float)
    res = model.simulate(np.repeat(levels[:, None], model.n_segments, axis=1))
    if np.isfinite(res.finish_time_s).any():
        return
    # Segment by segment, to see where each level stalls (a stalled rider's clock runs on at
    # the stall speed, so the finishing splits do not say where).
    state = model.initial_state(levels.size)
    stalled_in = np.full(levels.size, -1)
    for s in range(model.n_segments):
        model.advance(state, levels[:, None], first_segment=s, last_segment=s + 1)
        stalled_in[(stalled_in < 0) & state.stalled] = s
    furthest = int(np.argmax(stalled_in))
    seg = model.segments.iloc[int(stalled_in[furthest])]
    where_m = stalled_at_m(model, np.full(model.n_segments, levels[furthest]))
    at = f", at km {where_m / 1000:.2f}" if where_m is not None else ""
    if hint is None:
        hint = ("give higher --levels" if where == "--levels" else "raise --high-cp-fraction or give --levels") \
            + " if the rider can"
    raise InputError(where, f"{levels.min():.0f}-{levels.max():.0f} W",
                     "at every power level the rider stalls before the line (too steep a climb, too strong "
                     f"a headwind, or too weak a rider for this course; {hint}); the furthest "
                     f"any level gets is segment {int(seg['segment_id'])} of {model.course_path} (km "
                     f"{seg['start_m'] / 1000:.2f}-{seg['end_m'] / 1000:.2f}), where it stalls{at}")


def physics_used(model) -> dict:
    """The numbers the race was run with, after the physics profile and the rider card
    (``params`` keeps what was asked: null where the card or the profile decides).
    ``air_density_kgpm3`` null: per cell from altitude and the race-day air, whose mean over
    the road is ``mean_air_density_kgpm3`` [kg/m³]."""

    used = json_safe(asdict(model.resolved))
    drag_w = model.cells[:, C_K]  # 0.5 rho CdA of each cell
    used["mean_air_density_kgpm3"] = float(np.average(drag_w / (0.5 * model.resolved.cda_m2),
                                                      weights=model.cells[:, C_H]))
    return used


def make_plan(model, opt: OptimizerConfig, inputs: dict, bound_seed=None):
    """Optimise a plan; returns (plan table, trace, summary). ``bound_seed(levels)``: the bound's
    profile as a start for the best optimiser (powers per segment [W], the bound's time [s]).
    Neighbouring targets the head unit cannot tell apart are then merged
    (:func:`ttpace.planning.merge_targets.merge_targets`, ``opt.targets``), what it cost in
    the summary's ``merged_targets``."""

    levels = power_levels(model.cp_w, **opt.levels.model_dump())
    check_reachable(model, levels, "--levels" if opt.levels.power_w is not None else "--high-cp-fraction")
    plan = optimise(model, opt.method, levels, n=opt.tree.n, k=opt.tree.k, seed=opt.seed, laps=opt.laps,
                    bound_seed=None if bound_seed is None else bound_seed(levels))
    merged = None
    if opt.targets.merge and model.n_segments > 1:
        from ttpace.planning.merge_targets import merge_plan_targets

        plan.power_w, plan.finish_time_s, merged = merge_plan_targets(model, plan, opt.targets)
    table, trace, summary = describe_plan(model, plan, opt, levels, inputs)
    if merged is not None:
        summary["merged_targets"] = merged
    return table, trace, summary


def describe_plan(model, plan, opt: OptimizerConfig, levels, inputs: dict):
    """A plan's (table, trace, summary), as :func:`make_plan` writes them (a robust plan's too)."""
    trace = model.trace(plan.power_w)
    table = plan_table(model, plan, trace)
    finish = float(table["split_time_s"].iloc[-1])
    summary = {
        "finish_time_s": finite_or_none(finish), "finished": bool(np.isfinite(finish)),
        "optimizer": plan.method, "method": opt.method, "settings": plan.settings, "seed": opt.seed,
        "wall_time_s": plan.wall_time_s, "levels_w": [float(x) for x in levels], "params": params_record(model.params),
        "physics_used": physics_used(model),
        "inputs": input_record(inputs), "min_energy": float(table["energy_end"].min()), "cp_w": model.cp_w,
    }
    summary["power_w"] = [float(x) for x in table["power_w"]]  # what the CSV says: an edit of it is seen
    summary["time_lost_in_corners_s"] = time_lost_in_corners_s(model, plan)
    summary["coasting_m"] = float(table["coasting_m"].sum())
    summary["power_cv_excluding_start"] = power_variation(table)
    summary.update(plan_checks(model, plan.power_w, trace))  # within the curve? faster than the rules?
    return table, trace, summary


def power_variation(table: pd.DataFrame) -> float | None:
    """Coefficient of variation of a plan's planned power, the start excluded [-].

    The standard deviation of the segment powers, each weighted by the time spent on
    its segment (from ``split_time_s``), over their weighted mean, from the second
    segment on: the first holds the standing start's effort. Issue 12's yardstick for a
    plan a coach recognises: on a flat calm road at most 0.03. None for a plan of one
    segment or one that does not finish.
    """
    t = np.diff(np.concatenate([[0.0], table["split_time_s"].to_numpy(float)]))[1:]
    p = table["power_w"].to_numpy(float)[1:]
    if p.size == 0 or not np.all(np.isfinite(t)) or t.sum() <= 0:
        return None
    mean = np.average(p, weights=t)
    return float(np.sqrt(np.average((p - mean) ** 2, weights=t)) / mean)


def plan_outputs(csv_path) -> dict:
    """The three files of a plan, by the option that names them."""
    out = Path(csv_path)
    return {"-o": out, "-o (its JSON summary)": out.with_suffix(".json"),
            "-o (its trace)": out.with_suffix(".trace.parquet")}


def plan_inputs(option, csv_path) -> dict:
    """A plan read as an input, with the summary and trace beside it (which the command may read
    too, so no output may overwrite them), by the option that names it; ``{}`` for no plan."""
    if not csv_path:
        return {}
    plan = Path(csv_path)
    return {option: plan, f"{option} (its JSON summary)": plan.with_suffix(".json"),
            f"{option} (its trace)": plan.with_suffix(".trace.parquet")}


# ---------------------------------------------------------- racing plans


def race_model(course_path, rider_path, card_path, segments_path, params, forecast=(None, None), segments=None):
    """The model a command races: :func:`ttpace.model.race_model.load_model`, or with a forecast
    (file, start) the control member's (:func:`ttpace.model.forecast_model.load_member_models`)."""
    if forecast[0] is not None:
        from ttpace.model.forecast_model import load_member_models  # noqa: PLC0415

        return load_member_models(course_path, rider_path, card_path, segments_path, params, *forecast, members=[0],
                                  segments=segments)[0]
    if segments is None:
        return load_model(course_path, rider_path, card_path, segments_path, params)
    card = read_card(card_path) if card_path else None
    return RaceModel(read_course(course_path)[0], segments, read_fitted_for(rider_path, card, params), params, card,
                     course_path=course_path)


def distance_plan_model(course_path, rider_path, card_path, plan: pd.DataFrame, params, plan_path="plan",
                        forecast=(None, None)):
    """A RaceModel whose segments are the rows of a plan by distance (checked to tile the course)."""

    course, _ = read_course(course_path)
    segments = check_segments(distance_segments(plan, plan_path), plan_path, course, max_rows=None)
    return race_model(course_path, rider_path, card_path, None, params, forecast, segments)


def simulation_inputs(course_path, rider_path, card_path, segments_path, params, plan_path=None, power_w=None,
                      forecast=(None, None)):
    """The model and the one strategy, (1, segments) [W], that ``ttpace simulate`` races.

    A plan by segment is raced on the course's segments, a plan by distance on its own
    rows (a finer plan is not squeezed onto the course's); with no plan, ``power_w`` held
    from start to finish.
    """

    if plan_path is None:
        model = race_model(course_path, rider_path, card_path, segments_path, params, forecast)
        return model, np.full((1, model.n_segments), check_power_w(power_w, "--power"))
    plan = read_plan_csv(plan_path)
    if is_distance_plan(plan):
        model = distance_plan_model(course_path, rider_path, card_path, plan, params, plan_path, forecast)
        return model, plan_power_w(plan, plan_path)[None, :]
    model = race_model(course_path, rider_path, card_path, segments_path, params, forecast)
    return model, segment_powers(plan, model.segments, plan_path)[None, :]


def simulate_plan(course_path, rider_path, card_path, segments_path, params, plan_path=None, power_w=None,
                  trace=False, forecast=(None, None)):
    """What ``ttpace simulate`` reports: the race of a plan (or one power throughout) as the
    JSON-ready :func:`ttpace.model.race_model.summary` with the model's parameters, and its trace
    (a DataFrame, or None). ``forecast``: (file, start) to race in its control member's weather."""

    model, powers = simulation_inputs(course_path, rider_path, card_path, segments_path, params, plan_path, power_w,
                                      forecast)
    res = model.simulate(powers, splits=True)
    if forecast[0] is not None:
        from ttpace.model.forecast_model import finish_within_forecast, forecast_record  # noqa: PLC0415

        finish_within_forecast(model, res.finish_time_s)
    out = summary(model, powers, res)
    if forecast[0] is not None:
        out["forecast"] = forecast_record(model)
    traced = model.trace(powers[0]) if trace or out["stalled"] else None
    # Where a race ends short: "did not finish" said nowhere where (a coach's run up a wall).
    out["stalled_at_m"] = stalled_at_m(model, powers[0], traced) if out["stalled"] else None
    out["params"] = params_record(model.params)
    out["physics_used"] = physics_used(model)
    return out, (traced if trace else None)
