"""The HTML pages of :mod:`ttpace.outputs.plan_html` from the files of the earlier stages: a rider's
plan (``ttpace optimize``'s CSV, JSON and trace) and a team's (``ttpace team``'s folder)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from ttpace.base.errors import InputError
from ttpace.base.tables import read_text_csv
from ttpace.inputs.course import read_course, recorded_course_name
from ttpace.inputs.rider import read_card
from ttpace.outputs.export import plan_rider_name
from ttpace.outputs.plan_html import race_plan_html, team_plan_html
from ttpace.planning.plan_files import check_plan_on_course, plan_trace_for, read_plan

#: A trace's columns the page draws.
TRACE_COLUMNS = ("distance_m", "time_s", "speed_mps", "energy", "segment_id")
#: A team plan's columns the page draws (and energy_RIDER for each rider).
TEAM_COLUMNS = ("start_m", "end_m", "lead_power_w", "speed_mps", "duration_s")


def race_plan_page_file(course_path, plan_path, rider_card=None, rider_name=None, course_name="", weather_name="",
                        tiles=False) -> str:
    """The page of one plan (``ttpace step plan-page``); names as on the race-plan PNG."""
    course, meta = read_course(course_path)
    plan, summary, _ = read_plan(plan_path)
    check_plan_on_course(plan, plan_path, course, course_path)
    trace = plan_trace_for(plan_path, plan)
    trace_path = Path(plan_path).with_suffix(".trace.parquet")
    if trace is None:
        raise InputError(trace_path, "", "no trace beside the plan: the page draws the expected speed and time "
                         "along the course from it (ttpace optimize writes it)")
    missing = [c for c in TRACE_COLUMNS if c not in trace.columns]
    if missing:
        raise InputError(trace_path, "", f"lacks {', '.join(missing)}; not a plan trace written by ttpace optimize")
    unknown = set(trace["segment_id"].astype(int)) - set(plan["segment_id"].astype(int))
    if unknown:
        raise InputError(trace_path, "segment_id", f"segments {sorted(unknown)[:5]} are not in the plan "
                         f"{Path(plan_path).name}: a trace of another plan")
    name = read_card(rider_card).name if rider_card else rider_name or plan_rider_name(plan_path, summary) or "rider"
    course_name = course_name or recorded_course_name(course_path, meta)
    weather = weather_name or str(summary.get("weather") or Path(plan_path).stem)
    return race_plan_html(course, plan, summary, trace, f"{name}: race plan, {course_name}",
                          f"Planned for {weather} weather, fatigue model {summary.get('fatigue_model', '?')}.", tiles)


def read_team_plan(plan_dir) -> tuple[pd.DataFrame, dict]:
    """A team's plan.csv (a row a pull, its numbers checked) and plan.json."""
    plan_dir = Path(plan_dir)
    csv_path, json_path = plan_dir / "plan.csv", plan_dir / "plan.json"
    table = read_text_csv(csv_path, "team plan CSV")
    missing = [c for c in (*TEAM_COLUMNS, "leader") if c not in table.columns]
    if missing:
        raise InputError(csv_path, "header", f"lacks {', '.join(missing)}: not a team plan written by ttpace team")
    for col in [*TEAM_COLUMNS, *(c for c in table.columns if c.startswith("energy_"))]:
        values = pd.to_numeric(table[col], errors="coerce")
        # A rider dropped from the line has no energy from there on: an empty cell, not a number.
        blank = (table[col].str.strip() == "").to_numpy() if col.startswith("energy_") else False
        bad = ~np.isfinite(values.to_numpy(float)) & ~blank
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputError(csv_path, f"row {i + 1}, {col}", f"not a number: {table[col].iloc[i]!r}")
        table[col] = values
    if table.empty or (table["end_m"] <= table["start_m"]).any() or (table["speed_mps"] <= 0).any():
        raise InputError(csv_path, "", "no pulls, a pull that does not go forward, or a speed not above 0")
    try:
        summary = json.loads(json_path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(json_path, "", f"not a team plan summary ({exc})") from None
    if not isinstance(summary, dict):
        raise InputError(json_path, "", "not a team plan summary (a JSON object)")
    return table, summary


def team_plan_page_file(course_path, plan_dir, course_name="", tiles=False) -> str:
    """The page of a team's plan (``ttpace step team-page``)."""
    course, meta = read_course(course_path)
    table, summary = read_team_plan(plan_dir)
    length_m = float(course["distance_m"].iloc[-1])
    if abs(float(table["end_m"].iloc[-1]) - length_m) > 1.0:  # 1 m: the grid's ends agree to rounding
        raise InputError(Path(plan_dir) / "plan.csv", "end_m", f"the plan ends at {table['end_m'].iloc[-1]:.0f} m, "
                         f"the course {course_path} at {length_m:.0f} m: a plan of another course")
    course_name = course_name or recorded_course_name(course_path, meta)
    team = summary.get("team_name") or Path(plan_dir).parent.name
    return team_plan_html(course, table, summary, f"{team}: team time trial plan, {course_name}",
                          f"Planned for {summary.get('weather') or 'the race-plan'} weather.", tiles)
