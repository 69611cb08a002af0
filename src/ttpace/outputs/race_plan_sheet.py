"""The race-plan sheet's content: every number, line and row the page says, before any drawing.

:func:`race_plan_sheet` is pure (tables in, a :class:`RacePlanSheet` out): the title, the notes
beside the map, the table's rows, and the profile's markers (laps, tucks) and power axis. The
page is drawn from it by :func:`ttpace.outputs.race_plan_drawing.draw_race_plan`, which adds
only layout: where a text fits, at what size.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ttpace.inputs.grid import has_headings
from ttpace.inputs.laps import lap_starts_m
from ttpace.outputs.export import plan_steps
from ttpace.outputs.plots import race_clock

#: Half the power axis of the race-plan page at least, as a fraction of the mean power [-].
POWER_AXIS_MIN_HALF_SPAN = 0.10
#: Most segments the page's table lists in one column; more go in two side by side (a 150 km
#: course of 60 segments ran 2 in past the page's foot in one; at 9 pt, the least the page
#: prints, a row is 0.18 in and 32 rows took half the page).
ONE_COLUMN_MAX_ROWS = 20
#: Least gain of a climb [m]: the page's ▲top and the word "climb". A course's elevations come
#: from GPS or a terrain model, a few metres off (SRTM's vertical error is about 5-10 m, Rodriguez
#: et al. 2006): a bump of 9-10 m, once called a climb, may be no more than that; and 20 m at
#: race speed is ridden over in well under a minute, carried by the speed, not paced as a climb.
CLIMB_MIN_GAIN_M = 20.0
#: Rows a column from which the table takes room from the map and the profile rather than
#: shrinking its font.
LONG_TABLE_ROWS = 20


def climb_tops(plan: pd.DataFrame, course: pd.DataFrame, min_gain_m=CLIMB_MIN_GAIN_M, min_grade=0.01):
    """Segment ends that are tops of climbs: elevation peaks at least min_gain_m [m] above the
    climb's foot, at a mean grade of at least min_grade (a fraction) from the foot.

    The foot is found walking down from the top, segment end by segment end: the lowest point
    before the road, looking back, rises again by more than min_gain_m (a dip smaller than a
    climb's least gain does not end the climb; a larger one does, so a climb after a valley
    counts from that valley, not from the lowest point of the course). The grade keeps a false
    flat off the page: 20 m over 5 km (0.4 %, a demo course's) is no climb a rider paces as one.
    At 1 % gravity is more than half the air's resistance (90 kg, CdA 0.21 m², 40 km/h: 8.8 N
    against 15.2 N), at 0.4 % under a quarter. Grades are between segment ends, so a climb's
    reads lower than its steepest part: Tokyo's rise to the finish is 34 m over 1.76 km
    (1.9 %) between the plan's segment ends."""
    e = np.concatenate([[plan["elevation_start_m"].iloc[0]], plan["elevation_end_m"].to_numpy()]) \
        if "elevation_end_m" in plan else np.interp(np.concatenate([[0], plan["end_m"]]), course["distance_m"],
                                                     course["elevation_m"])
    at_m = np.concatenate([[plan["start_m"].iloc[0]], plan["end_m"].to_numpy(float)])
    tops = []
    for i in range(1, e.size):
        nxt = e[i + 1] if i + 1 < e.size else -np.inf
        if not (e[i] >= e[i - 1] and e[i] > nxt):
            continue
        foot = i
        for k in range(i - 1, -1, -1):
            if e[k] > e[foot] + min_gain_m:
                break
            if e[k] < e[foot]:
                foot = k
        gain_m = e[i] - e[foot]
        if gain_m >= min_gain_m and gain_m >= min_grade * (at_m[i] - at_m[foot]):
            tops.append(i - 1)
    return tops


def minutes_seconds(seconds):
    """A duration to the whole second [s -> "m:ss", or the race clock from an hour]."""
    whole = round(seconds)  # rounded first: 119.6 s reads 2:00, not 1:60, and 3599.6 s 1:00:00.0
    return f"{whole // 60}:{whole % 60:02d}" if whole < 3600 else race_clock(whole)


def _saved_s(seconds):
    """A time saved, in words' precision: tenths under 10 s (0.25 s is not "0 s")."""
    # + 0.0 turns the -0.0 that rounding a small loss gives into 0.0
    return f"{round(seconds, 1) + 0.0:.1f}" if abs(seconds) < 10 else f"{seconds:.0f}"


def plan_check_lines(summary, has_map=True) -> list[str]:
    """The feasibility check, the time saved against the pacing rules, the corners and the
    tuck, in words.

    ``has_map`` False (a course given as an elevation profile): its corners are unknown, not
    free, so no line says they cost 0 s."""
    # "Your best" meant two things on one page (the fitted curve's power and the record's):
    # each is named for what it is.
    h = summary.get("hardest_effort")
    lines = []
    if h:
        d = minutes_seconds(h["duration_s"])
        lines.append(f"hardest effort: {d}" + (f" at {h['plan_w']:.0f} W" if h.get("plan_w") is not None else "")
                     + f", {h['ratio'] * 100:.0f} % of your fitted power curve for {d}"
                     + ("" if summary.get("within_curve", True) else " (beyond the curve!)"))
    tank = summary.get("curve_energy")
    if tank and not tank.get("holds", True):  # within the curve is necessary, not sufficient
        where = tank.get("empty_at_m")
        lines.append("the fitted curve's own energy model runs dry"
                     + (f" at km {where / 1000:.1f}" if where is not None else "")
                     + ": efforts too close together (check the plan before riding it)")
    rec = summary.get("against_record")
    if rec:  # the curve is a fit: the rider's own bests say where it is more than the model's word
        d = minutes_seconds(rec["duration_s"])
        lines.append(f"against your record: the plan's best {d} is {rec['ratio'] * 100:.0f} % of your "
                     f"record for {d} ({rec['recorded_w']:.0f} W)"
                     + ("" if rec.get("within", True) else " (above it!)"))
        if h and h["duration_s"] > rec["longest_recorded_s"]:
            lines.append(f"past {minutes_seconds(rec['longest_recorded_s'])}, your longest record, the fitted "
                         "curve is extrapolated")
    if summary.get("saved_vs_even_s") is not None and summary.get("saved_vs_gradient_rule_s") is not None:
        lines.append(f"saves {_saved_s(summary['saved_vs_even_s'])} s on even pacing, "
                     f"{_saved_s(summary['saved_vs_gradient_rule_s'])} s on a gradient rule")
    if summary.get("gap_to_bound_s") is not None:  # ttpace optimize --bound: the continuous bound's
        lines.append(f"{_saved_s(summary['gap_to_bound_s'])} s ({summary['gap_to_bound_pct']:.2f} %) above the best "
                     f"possible ({minutes_seconds(summary['bound_s'])}, power free along the road)")
    laps = (summary.get("settings") or {}).get("laps")
    if laps and laps.get("free_finish_time_s") is not None and summary.get("finish_time_s") is not None:
        cost_s = summary["finish_time_s"] - laps["free_finish_time_s"]
        which = "both" if laps["count"] == 2 else f"all {laps['count']}"
        lines.append(f"the same targets on {which} laps: {_saved_s(cost_s)} s slower than laps paced freely")
    if not has_map:
        lines.append("corners not raced (an elevation profile has no map)")
    elif summary.get("time_lost_in_corners_s") is not None:
        lines.append(f"corners cost {summary['time_lost_in_corners_s']:.0f} s (braking in and out)")
    if summary.get("coasting_m"):
        top = (summary.get("physics_used") or {}).get("max_pedalling_speed_mps")
        lines.append(f"no pedalling (tuck) for {summary['coasting_m'] / 1000:.1f} km"
                     + (f": above {top * 3.6:.0f} km/h" if top else ""))
    return lines


def mean_power_line(plan, trace=None) -> str:
    """The page's mean power: of the race ridden (the trace: the tuck's 0 W and an empty
    rider's lower power in it), and while pedalling; without a trace, of the targets."""
    if trace is None:
        targets = np.average(plan["power_w"], weights=np.diff(plan["split_time_s"], prepend=0))
        return f"mean target {targets:.0f} W"
    dt = np.diff(np.r_[0.0, trace["time_s"].to_numpy(float)])
    power = trace["power_w"].to_numpy(float)
    pedalling = power > 0
    line = f"mean power {np.average(power, weights=dt):.0f} W"
    if pedalling.any():
        line += f", {np.average(power[pedalling], weights=dt[pedalling]):.0f} W pedalling"
    return line


@dataclass(frozen=True)
class RacePlanSheet:
    """What one race-plan page says.

    ``course`` and ``plan`` are the tables drawn (the map, the profile and the power per
    segment); the rest is what the page writes and marks on them.
    """

    course: pd.DataFrame
    plan: pd.DataFrame
    #: The page's title: rider and course, the expected time (and the missed-target range),
    #: the weather planned for; one line each.
    title: str
    #: Lines beside the map, unwrapped: length, speed, power, energy, checks, files, climb.
    notes: list[str]
    #: The table: segment, kilometres, grade, power to hold (with where it empties or tucks),
    #: expected speed, elapsed time (▲ at a climb's top), under :attr:`table_header`.
    rows: list[list[str]]
    #: Columns the table is set in (1, or 2 above :data:`ONE_COLUMN_MAX_ROWS` segments).
    table_columns: int
    #: (low, high) of the profile's power axis [W].
    power_axis_w: tuple[float, float]
    #: Where each lap after the first starts [m].
    lap_starts_m: list[float] = field(default_factory=list)
    #: (start, end) of each stretch ridden in a tuck, no pedalling [m].
    tuck_spans_m: list[tuple[float, float]] = field(default_factory=list)
    #: The wind where and when the rider passes: (distance [m], speed at 10 m [m/s], from [deg],
    #: the race clock there [s]), drawn as arrows over the profile (north up).
    wind_arrows: list[tuple[float, float, float, float]] = field(default_factory=list)

    @property
    def table_header(self) -> list[str]:
        return TABLE_HEADER if self.table_columns == 1 else NARROW_TABLE_HEADER

    @property
    def title_lines(self) -> int:
        return self.title.count("\n") + 1

    @property
    def rows_a_column(self) -> int:
        return -(-len(self.rows) // self.table_columns)

    @property
    def long_table(self) -> bool:
        return self.rows_a_column > LONG_TABLE_ROWS


def has_map(course) -> bool:
    """Whether the page draws the course from above (a track's positions; a profile has none)."""
    return "east_m" in course and bool(np.isfinite(course["east_m"]).all())


def race_plan_sheet(course, plan, summary, study, rider_name, course_name, weather_name, weather_spec,
                    head_unit_files=(), trace=None) -> RacePlanSheet:
    """The content of one page a directeur sportif can tape to the top tube.

    ``plan``: the plan's table (with the segments' end elevations where known, for the
    climbs' tops); ``summary`` its JSON; ``study`` the missed-targets study of this plan or
    None; ``weather_spec`` the wind and road it was planned for; ``head_unit_files`` the FIT
    files written beside it; ``trace`` the plan's simulated race (``ttpace optimize`` writes
    it beside the plan), for the mean power ridden and the tucks (without it the page gives
    the targets' mean).
    """
    miss = (study or {}).get("missed_targets", {})
    exhausted_w = summary.get("exhausted_power_w", summary.get("cp_w"))  # what an empty rider can hold
    # As the head unit's workout: split where the energy runs out and where the rider coasts.
    steps = plan_steps(plan, exhausted_w, trace)
    segments = plan
    plan = target_rows(segments, merged_groups(summary, segments))  # a row a target, as the workout's steps
    lo, hi = float(plan["power_w"].min()), float(plan["power_w"].max())
    # At least ±10 % of the mean power in view: a plan varied by 5 W must not read as a cliff.
    mid, half = 0.5 * (lo + hi), max(0.5 * (hi - lo) * 1.15 + 6.0, POWER_AXIS_MIN_HALF_SPAN * plan["power_w"].mean())
    return RacePlanSheet(
        course=course, plan=plan,
        # The title names a wind only where the map draws it: an elevation profile has no map
        # (nor headings for a wind to act along).
        title=title_text(summary["finish_time_s"], miss, rider_name, course_name, weather_name,
                         weather_spec if has_map(course) else {"rain": weather_spec.get("rain", False)})
        + robust_title(summary.get("robust")),
        notes=note_lines(course, segments, summary, miss, head_unit_files, trace)
        + robust_lines(summary.get("robust"), segments) + [table_key(len(plan) > ONE_COLUMN_MAX_ROWS)],
        rows=table_rows(plan, steps, set(climb_tops(plan, course)), course, narrow=len(plan) > ONE_COLUMN_MAX_ROWS),
        table_columns=1 if len(plan) <= ONE_COLUMN_MAX_ROWS else 2,
        power_axis_w=(mid - half, mid + half),
        lap_starts_m=[float(m) for m in lap_starts_m(course)[1:]],  # where the targets start again
        tuck_spans_m=[(step.start_m, step.end_m) for step in steps[steps["coast"]].itertuples()],
        wind_arrows=wind_arrows(plan, weather_spec) if has_headings(course) else [])


#: Arrows of the wind over the profile.
WIND_ARROWS = 6


def wind_arrows(plan, weather_spec, n=WIND_ARROWS):
    """The wind where and when the rider passes, at ``n`` places evenly along the course: (distance
    [m], speed [m/s], from [deg], race clock [s] from the plan's splits). One wind all day (a config
    weather, the scenario planned for) unless ``weather_spec`` gives ``wind_at`` (a forecast's,
    ``f(distance_m, clock_s) -> (speed, from)``) or ``hourly`` (one series: ``time_s``,
    ``wind_speed_mps``, ``wind_from_deg`` from the start), read where and when he is there."""
    ends = np.r_[plan["start_m"].iloc[0], plan["end_m"].to_numpy(float)]
    splits = np.r_[0.0, plan["split_time_s"].to_numpy(float)]
    where_m = ends[0] + (np.arange(n) + 0.5) / n * (ends[-1] - ends[0])
    clock_s = np.interp(where_m, ends, splits)
    hourly = weather_spec.get("hourly")
    if callable(weather_spec.get("wind_at")):  # a forecast's wind at each place and hour
        speed, from_deg = weather_spec["wind_at"](where_m, clock_s)
    elif hourly:
        t = np.asarray(hourly["time_s"], float)
        speed = np.interp(clock_s, t, hourly["wind_speed_mps"])
        north = np.interp(clock_s, t, np.cos(np.radians(hourly["wind_from_deg"])))
        east = np.interp(clock_s, t, np.sin(np.radians(hourly["wind_from_deg"])))
        from_deg = np.degrees(np.arctan2(east, north)) % 360
    else:
        speed = np.full(n, float(weather_spec.get("wind_speed_mps", 0.0)))
        from_deg = np.full(n, float(weather_spec.get("wind_from_deg", 0.0)))
    return [(float(a), float(b), float(c), float(d)) for a, b, c, d in zip(where_m, speed, from_deg, clock_s)]


def robust_title(rob) -> str:
    """The title's line of a robust plan: the predicted finish as a median with its P10 to P90
    over the race day's scenarios."""
    if not rob or rob["robust"]["median_s"] is None:
        return ""
    r, sc = rob["robust"], rob["scenarios"]
    p10 = race_clock(r["p10_s"]) if r["p10_s"] is not None else "?"
    p90 = race_clock(r["p90_s"]) if r["p90_s"] is not None else "did not finish"
    return f"\npredicted {race_clock(r['median_s'])} (P10 {p10} to P90 {p90}, {sc['scenarios']} race days)"


def _watts_changes(base, other, ids):
    """Plan B in words: the segments whose target changes, grouped by the change ("S3-5 +8 W")."""
    diff = np.round(np.asarray(other, float) - np.asarray(base, float))
    parts, i = [], 0
    while i < diff.size:
        j = i
        while j + 1 < diff.size and diff[j + 1] == diff[i]:
            j += 1
        if diff[i] != 0:
            parts.append(f"S{ids[i]}{'' if j == i else f'-{ids[j]}'} {diff[i]:+.0f} W")
        i = j + 1
    return ", ".join(parts) if parts else "no change"


def robust_lines(rob, plan) -> list[str]:
    """The notes of a robust plan: what it is made for, what it buys and costs against the
    deterministic plan in the same races, the reserve, and plan B for a windier or calmer day."""
    if not rob:
        return []
    r, d = rob["robust"], rob["deterministic"]
    lines = [f"plan made for its {rob['objective']} over {rob['scenarios']['scenarios']} race days (winds x missed "
             "targets x form)"]
    if rob.get("gain_s") is not None:
        cost = rob.get("median_cost_s")
        lines.append(f"{rob['objective']} {rob['gain_s']:.1f} s better than the fastest plan for the forecast; "
                     + (f"median {abs(cost):.1f} s {'slower' if cost > 0 else 'faster'}" if cost is not None else ""))
    lines.append(f"empty before the line in {r['emptied_share'] * 100:.0f} % of race days "
                 f"(fastest plan: {d['emptied_share'] * 100:.0f} %); energy above CP left at the line "
                 f"{r['end_energy_mean'] * 100:.0f} % of W′ on average")
    b = rob.get("plan_b") or {}
    power = plan["power_w"].to_numpy(float)
    for side, word in (("windier", "windier"), ("calmer", "calmer")):
        if side in b and len(b[side]["power_w"]) == power.size:
            lines.append(f"plan B, {word} (wind {b[side]['mean_wind_speed_mps']:.1f} m/s): "
                         + _watts_changes(power, b[side]["power_w"], plan["segment_id"].astype(int).tolist()))
    return lines


def weather_text(weather_spec) -> str:
    """The wind and the road a plan was made for, in words ("calm, dry road")."""
    if weather_spec.get("wind_at"):  # a forecast's: its wind changes along the course and in time
        return "the forecast's wind and air"
    wind = weather_spec.get("wind_speed_mps", 0)
    return (f"wind {wind:g} m/s from {weather_spec.get('wind_from_deg', 0):g}°" if wind else "calm") + \
        (", wet road" if weather_spec.get("rain") else ", dry road")


def title_text(finish_s, miss, rider_name, course_name, weather_name, weather_spec) -> str:
    """The page's title: who and where, the expected time (and its range when each target is
    missed, from the missed-targets study ``miss``), and the weather planned for."""
    rng = f"\nif each target is missed by {miss.get('sd_fraction', 0) * 100:.0f} % (sd): {race_clock(miss['p5_s'])} " \
          f"to {race_clock(miss['p95_s'])} (5-95 %)" if miss else ""
    weather = weather_text(weather_spec)
    # "calm (calm, dry road)" says calm twice: the scenario's name only where it adds something.
    planned_for = weather if not weather_name or weather_name == weather.split(",")[0] \
        else f"{weather_name} ({weather})"
    return f"{rider_name} — {course_name}\nexpected {race_clock(finish_s)}{rng}\nplanned for: {planned_for}"


def note_lines(course, plan, summary, miss, head_unit_files=(), trace=None) -> list[str]:
    """The notes beside the map: the course's length and speed, the power, the energy left,
    the plan's checks (:func:`plan_check_lines`), the head-unit files, and the climb's time
    planned and under missed targets."""
    finish_s, length_m = summary["finish_time_s"], course["distance_m"].iloc[-1]
    # energy_end is the fraction of W' (the work above CP) left: a percentage, with its name.
    lines = [f"{length_m / 1000:.1f} km at {length_m / finish_s * 3.6:.1f} km/h on average",
             mean_power_line(plan, trace),
             f"energy above CP left at the line: {plan['energy_end'].iloc[-1] * 100:.0f} % of W′"]
    lines += plan_check_lines(summary, has_headings(course))
    merged = summary.get("merged_targets")
    numbers = isinstance(merged, dict) and all(
        isinstance(merged.get(k), (int, float)) and not isinstance(merged.get(k), bool) and np.isfinite(merged[k])
        for k in ("targets_before", "targets_after", "band_fraction", "cost_s", "max_cost_s"))
    if numbers and merged["targets_after"] < merged["targets_before"]:  # a hand-edited record: no line
        # What the fewer beeps cost, raced by the simulator against the optimiser's targets.
        lines.append(f"{merged['targets_before']} targets merged into {merged['targets_after']} within the head "
                     f"unit's ±{merged['band_fraction'] * 100:.0f} % band: {_saved_s(merged['cost_s'])} s slower "
                     f"(at most {merged['max_cost_s']:g} s allowed)")
    if head_unit_files:  # the FIT workout and course written beside the plan (ttpace export)
        lines.append("on the head unit: " + ", ".join(Path(f).name for f in head_unit_files))
    if miss:
        a, b = miss["stretch_m"]
        ends, splits = np.r_[plan["start_m"].iloc[0], plan["end_m"]], np.r_[0.0, plan["split_time_s"]]
        planned_s = float(np.interp(b, ends, splits) - np.interp(a, ends, splits))  # the stretch ends at segment ends
        # The study's stretch is a climb only if it climbs (the park loop's 9-10 m bump was one).
        what = "climb" if stretch_gain_m(course, a, b) >= CLIMB_MIN_GAIN_M else "stretch"
        lines.append(f"{what} km {a / 1000:.1f}-{b / 1000:.1f}: {race_clock(planned_s)} as planned, "
                     f"{race_clock(miss['stretch_median_s'])} with targets missed (median)")
        if miss["p5_s"] > finish_s:
            # The title's range lies wholly above the expected time (Dygert's flat demo plan:
            # 57:01.1 expected, 57:02.4 to 57:07.9): why, in plain words.
            emptied = miss.get("exhausted_fraction")
            lines.append("every missed target costs time: the plan already uses all your energy"
                         + (f" ({emptied * 100:.0f} % of the races with targets missed ran out early)" if emptied
                            else ""))
    return lines


def stretch_gain_m(course, start_m, end_m) -> float:
    """The most the road climbs between ``start_m`` and ``end_m`` [m]: the highest point less the
    lowest before it."""
    d = course["distance_m"].to_numpy(float)
    inside = (d >= start_m) & (d <= end_m)
    e = course["elevation_m"].to_numpy(float)[inside]
    return float(np.max(e - np.minimum.accumulate(e))) if e.size else 0.0


def segment_grades(plan, course) -> np.ndarray:
    """Each segment's mean grade [%]: its rise over its length, from its ends' elevations (the
    segments file's, else the course's at the ends)."""
    if "elevation_end_m" in plan and "elevation_start_m" in plan:
        rise_m = plan["elevation_end_m"].to_numpy(float) - plan["elevation_start_m"].to_numpy(float)
    else:
        d, e = course["distance_m"].to_numpy(float), course["elevation_m"].to_numpy(float)
        rise_m = np.interp(plan["end_m"], d, e) - np.interp(plan["start_m"], d, e)
    return 100.0 * rise_m / (plan["end_m"].to_numpy(float) - plan["start_m"].to_numpy(float))


def segment_speeds_kmh(plan) -> np.ndarray:
    """Each segment's expected mean speed [km/h]: its length over the time between its splits."""
    seg_s = np.diff(np.r_[0.0, plan["split_time_s"].to_numpy(float)])
    return (plan["end_m"].to_numpy(float) - plan["start_m"].to_numpy(float)) / seg_s * 3.6


#: The table's header: "split" was the race clock at a segment's end and nothing said so.
TABLE_HEADER = ["seg", "km", "grade", "target W", "km/h", "elapsed"]
#: ... of a table in two columns, each half the page: the kilometre where each segment ends
#: (the next one starts there, the notes say so), so that every text fits at 9 pt.
NARROW_TABLE_HEADER = ["seg", "km", "grade", "target W", "km/h", "elapsed"]
#: A climb's top in the elapsed column, said in the notes under the map.
TOP_MARK = " ▲"


def merged_groups(summary, plan) -> list[tuple[int, int]]:
    """The plan's targets as (first, last) row of ``plan``: the merged targets the summary records
    (``merged_targets.merged``, segment numbers from 1), each row alone where it records none or
    the plan no longer holds one power over each (edited since)."""
    alone = [(i, i) for i in range(len(plan))]
    rec = (summary.get("merged_targets") or {}).get("merged")
    if not isinstance(rec, list) or not rec:
        return alone
    try:
        groups = [(int(a) - 1, int(b) - 1) for a, b in rec]
    except (TypeError, ValueError):
        return alone
    power = plan["power_w"].to_numpy(float)
    contiguous = groups[0][0] == 0 and groups[-1][1] == len(plan) - 1 and all(
        a <= b and (k == 0 or a == groups[k - 1][1] + 1) for k, (a, b) in enumerate(groups))
    if not contiguous or any(np.ptp(power[a:b + 1]) > 0.01 for a, b in groups):
        return alone
    return groups


def target_rows(plan, groups) -> pd.DataFrame:
    """``plan`` with a row a target: the rows of each group of ``groups`` joined (from the first's
    start to the last's end, at the last's split and energy), ``label`` its segments ("5–7")."""
    rows = []
    for a, b in groups:
        part = plan.iloc[a:b + 1]
        first, last = part.iloc[0], part.iloc[-1]
        row = {"segment_id": int(first["segment_id"]), "start_m": float(first["start_m"]),
               "end_m": float(last["end_m"]), "power_w": float(first["power_w"]),
               "split_time_s": float(last["split_time_s"]), "energy_end": float(last["energy_end"])}
        # read_plan keeps the optional columns as written (text where a cell is empty): numbers here.
        if "empty_at_m" in part:
            empty = pd.to_numeric(part["empty_at_m"], errors="coerce").dropna()
            row["empty_at_m"] = float(empty.iloc[0]) if len(empty) else np.nan
        if "coasting_m" in part:
            row["coasting_m"] = float(pd.to_numeric(part["coasting_m"], errors="coerce").fillna(0.0).sum())
        if "elevation_start_m" in part:
            row["elevation_start_m"] = float(first["elevation_start_m"])
        if "elevation_end_m" in part:
            row["elevation_end_m"] = float(last["elevation_end_m"])
        row["label"] = f"{int(first['segment_id'])}" if a == b else \
            f"{int(first['segment_id'])}–{int(last['segment_id'])}"
        rows.append(row)
    return pd.DataFrame(rows)


def table_key(narrow) -> str:
    """The table's columns in words, under the notes."""
    return ("km: where the segment ends; " if narrow else "") + \
        "grade: the segment's mean; km/h: its expected mean speed; elapsed: the race time at its end; " \
        "▲: the top of a climb"


def table_rows(plan, steps, tops, course=None, narrow=False) -> list[list[str]]:
    """The table's rows: segment, kilometres (where it ends only, if ``narrow``), mean grade,
    power to hold (:func:`power_text`), expected speed, elapsed time at the segment's end, with
    :data:`TOP_MARK` at the segments (by position in ``plan``) in ``tops``."""
    grades = segment_grades(plan, course) if course is not None or "elevation_end_m" in plan \
        else np.full(len(plan), np.nan)
    speeds = segment_speeds_kmh(plan)
    labels = plan["label"] if "label" in plan else plan["segment_id"].astype(int).astype(str)
    ends = np.r_[plan["segment_id"].to_numpy(int)[1:], np.iinfo(np.int64).max]  # the next target's first segment
    return [[labels.iloc[i],
             f"{r.end_m / 1000:.1f}" if narrow else f"{r.start_m / 1000:.1f}–{r.end_m / 1000:.1f}",
             "" if not np.isfinite(grades[i]) else f"{round(grades[i], 1) + 0.0:+.1f} %",
             power_text(r, steps[(steps["segment_id"] >= r.segment_id) & (steps["segment_id"] < ends[i])]),
             f"{speeds[i]:.1f}",
             race_clock(r.split_time_s) + (TOP_MARK if i in tops else "")]
            for i, r in enumerate(plan.itertuples())]


def power_text(segment, steps) -> str:
    """What the rider holds on ``segment`` (a row of the plan), from its ``steps``
    (:func:`ttpace.outputs.export.plan_steps`): its power, the exhausted power from where the
    energy runs out, and how far it tucks."""
    if steps["coast"].all():  # a segment inside a descent: a tuck, its power only if slower
        return f"tuck (else {steps['pedalling_w'].iloc[0]:.0f})"
    pedalling = steps.drop_duplicates("pedalling_w")  # the plan's power, then an empty rider's
    text = f"{pedalling['pedalling_w'].iloc[0]:.0f}"
    if len(pedalling) > 1:
        # The energy runs out inside the segment: the exhausted power from there. Near the
        # segment's end a kilometre to one decimal would read as its end ("from km 10.0" of a
        # segment ending at 10.0): the metres left say it, in few letters ("for the last 710 m,
        # tuck 190 m" shrank a two-column page's power column to 3.4 pt).
        empty, left_m = pedalling["start_m"].iloc[1], segment.end_m - pedalling["start_m"].iloc[1]
        where = f"last {left_m:.0f} m" if left_m < 1000 else f"from km {empty / 1000:.1f}"
        text += f", {pedalling['pedalling_w'].iloc[1]:.0f} {where}"
    coast_m = float((steps["end_m"] - steps["start_m"])[steps["coast"]].sum())
    if coast_m:
        text += f", tuck {coast_m / 1000:.1f} km" if coast_m >= 1000 else f", tuck {coast_m:.0f} m"
    return text
