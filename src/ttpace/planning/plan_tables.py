"""The report's tables of plans: one row a plan (its time and checks), one row a lap."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ttpace.base.errors import InputError
from ttpace.inputs.laps import lap_starts_m
from ttpace.planning.plan_files import check_plan_on_course, plan_place, read_plan, read_plan_trace
from ttpace.planning.plans import power_variation


def plans_summary_table(plan_paths) -> pd.DataFrame:
    """One row a plan (``RIDER/COURSE/WEATHER.csv`` with its JSON beside it): its time and
    its checks, for the report: the hardest effort against the rider's curve, the curve
    model's own energy (:func:`ttpace.planning.feasibility.curve_energy_check`), the time
    saved on the two pacing rules, the power's variation (:func:`power_variation`), the
    time corners cost, the metres coasted, and the gap to the continuous bound."""
    rows = []
    for f in plan_paths:
        f = Path(f)
        table, summary, params = read_plan(f)
        hardest = summary.get("hardest_effort") or {}
        rows.append({
            **dict(zip(("rider", "course", "weather"), plan_place(f))), "fatigue": params.fatigue,
            "finish_time_s": summary.get("finish_time_s"),
            "hardest_effort_s": hardest.get("duration_s"), "hardest_effort_ratio": hardest.get("ratio"),
            "within_curve": summary.get("within_curve"),
            # the curve model's own tank, whatever model made the plan: null for a plan made before it
            "curve_energy_holds": (summary.get("curve_energy") or {}).get("holds"),
            "curve_empty_at_m": (summary.get("curve_energy") or {}).get("empty_at_m"),
            "record_ratio": (summary.get("against_record") or {}).get("ratio"),
            "saved_vs_even_s": summary.get("saved_vs_even_s"),
            "saved_vs_gradient_rule_s": summary.get("saved_vs_gradient_rule_s"),
            "power_cv_excluding_start": power_variation(table),
            "time_lost_in_corners_s": summary.get("time_lost_in_corners_s"),
            "coasting_m": summary.get("coasting_m"),
            # the continuous bound's (ttpace optimize --bound): empty for a plan made without one
            "bound_s": summary.get("bound_s"), "gap_to_bound_s": summary.get("gap_to_bound_s"),
            "gap_to_bound_pct": summary.get("gap_to_bound_pct"),
            # where the gap was over 0.3 %: what refining from the bound's profile gained
            "gained_from_bound_s": ((summary.get("settings") or {}).get("seeded_from_bound") or {}).get("gained_s")})
    return pd.DataFrame(rows)


def lap_table(trace: pd.DataFrame, starts_m) -> pd.DataFrame:
    """Time, work and mean power of each lap of a plan's trace.

    The trace's cumulative time, work and coasting (cell ends, from 0 at the start) are
    interpolated linearly in distance at the lap boundaries; a boundary inside a cell
    (10 m, under a second) so puts that cell's share by distance into each lap.
    ``mean_power_w`` is the lap's work over its time: time-weighted, with the zeros of
    coasting (tuck, no pedalling) and any time at the exhausted power included, as a
    power meter's lap average with zeros. ``pedalling_power_w`` is the work over the
    time spent pedalling: the lap's time less its coasting time, each cell's coasting
    time taken as its share of the cell's length times the cell's time (a cell is
    10 m: the speed hardly changes within it). Lap 1 includes the standing start.
    ``time_vs_lap_1`` and ``power_vs_lap_1`` (of ``mean_power_w``) are each lap's over
    lap 1's, minus 1 [-].

    Parameters
    ----------
    trace : DataFrame  ``distance_m, time_s, power_w, coasting_m`` at each cell end
    starts_m : array [m]  start of each lap (the first is 0), e.g. :func:`lap_starts_m`
    """
    d = np.concatenate([[0.0], trace["distance_m"].to_numpy(float)])
    t = np.concatenate([[0.0], trace["time_s"].to_numpy(float)])
    dt = np.diff(t)
    coast_m = trace["coasting_m"].to_numpy(float)
    coast_s = np.minimum(coast_m / np.diff(d), 1.0) * dt
    cumulative = {"t": t, "w": np.concatenate([[0.0], np.cumsum(trace["power_w"].to_numpy(float) * dt)]),
                  "c": np.concatenate([[0.0], np.cumsum(coast_m)]), "cs": np.concatenate([[0.0], np.cumsum(coast_s)])}
    edges = np.concatenate([np.asarray(starts_m, float), [d[-1]]])
    if edges[0] != 0.0 or np.any(np.diff(edges) <= 0):
        raise ValueError(f"lap starts must begin at 0 and increase inside the course, got {list(starts_m)}")
    at = {name: np.diff(np.interp(edges, d, v)) for name, v in cumulative.items()}
    table = pd.DataFrame({"lap": np.arange(1, edges.size), "start_m": edges[:-1], "end_m": edges[1:],
                          "length_m": np.diff(edges), "time_s": at["t"], "work_j": at["w"],
                          "mean_power_w": at["w"] / at["t"], "pedalling_power_w": at["w"] / (at["t"] - at["cs"]),
                          "coasting_m": at["c"]})
    table["mean_speed_mps"] = table["length_m"] / table["time_s"]
    table["time_vs_lap_1"] = table["time_s"] / table["time_s"].iloc[0] - 1.0
    table["power_vs_lap_1"] = table["mean_power_w"] / table["mean_power_w"].iloc[0] - 1.0
    return table


def plans_lap_table(course: pd.DataFrame, plan_paths, starts_m=None, course_path="--course") -> pd.DataFrame:
    """The lap table of each plan (its trace beside it) on one course, one row a lap.

    ``starts_m``: where the laps start [m]; by default found from the track
    (:func:`lap_starts_m`). Each row also names the plan's rider (:func:`plan_place`), optimiser,
    fatigue model and finishing time.
    """
    starts = lap_starts_m(course) if starts_m is None else np.asarray(starts_m, float)
    length = float(course["distance_m"].iloc[-1])
    if not np.isfinite(starts).all() or starts[0] != 0.0 or np.any(np.diff(starts) <= 0) or starts[-1] >= length:
        raise InputError("--lap-starts", ",".join(f"{x:g}" for x in starts),
                         f"lap starts must be 0 first, then increase, all inside the course (0-{length:.0f} m)")
    rows = []
    for path in plan_paths:
        plan, summary, params = read_plan(path)
        check_plan_on_course(plan, path, course, course_path)
        table = lap_table(read_plan_trace(path), starts)
        table.insert(0, "finish_time_s", summary["finish_time_s"])
        table.insert(0, "fatigue_model", params.fatigue)
        table.insert(0, "optimizer", summary.get("optimizer", ""))
        table.insert(0, "rider", plan_place(path)[0])
        rows.append(table)
    return pd.concat(rows, ignore_index=True)
