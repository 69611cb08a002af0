"""Laps of a lap course: found from the track, and each lap's time, work and power."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ttpace.inputs.laps import lap_starts_m
from ttpace.params.model_params import ModelParams
from ttpace.planning.plan_tables import lap_table


def figure_eight(loop_m, loops, step_m=10.0):
    """A gridded course of ``loops`` laps of a figure eight of two circles of circumference ``loop_m``
    tangent at the start, first the right-hand circle, then the left: after each circle the path is back
    at the start heading the same way (north), but only after both is it on the same road again."""
    d = np.arange(0.0, loops * 2 * loop_m + 1e-9, step_m)
    if d[-1] < loops * 2 * loop_m:
        d = np.append(d, loops * 2 * loop_m)
    r = loop_m / (2 * np.pi)
    s = np.mod(d, 2 * loop_m)
    right = s < loop_m
    a = np.where(right, s, s - loop_m) / r
    # right circle: centre (r, 0), clockwise from (0, 0); left circle: centre (-r, 0), anticlockwise.
    east = np.where(right, r - r * np.cos(a), -r + r * np.cos(a))
    north = r * np.sin(a)
    return pd.DataFrame({"distance_m": d, "east_m": east, "north_m": north})


def test_laps_start_where_the_track_passes_the_start_on_the_same_road():
    # 1003 m circles: the second lap starts at 4012 m, between grid points (4010, 4020). The start
    # point is projected on the grid edges: the chord of a 10 m edge on a 160 m radius is off the
    # arc by 8 mm, and the distance along it by less than a millimetre; 0.01 m allows both.
    course = figure_eight(1003.0, 3)
    starts = lap_starts_m(course)
    assert starts == pytest.approx([0.0, 2006.0, 4012.0], abs=0.01)
    # The passes after each first circle (1003, 3009, 5015 m) are at the start heading north too,
    # but on the other circle: not a lap.


def test_a_lap_course_with_gps_noise_and_a_point_to_point_course():
    course = figure_eight(1000.0, 2)
    lap2 = course["distance_m"] >= 2000.0
    shifted = course.copy()
    shifted.loc[lap2, "east_m"] += 3.0  # the second lap's GPS 3 m off, as Tokyo 2020's
    # Found to within the 3 m the laps' tracks are apart (here 0.9 m: the jump is on one grid edge).
    assert lap_starts_m(shifted) == pytest.approx([0.0, 2000.0], abs=3.0)
    shifted.loc[lap2, "east_m"] += 30.0  # 33 m off: another road, not the same lap
    assert lap_starts_m(shifted).tolist() == [0.0]
    line = pd.DataFrame({"distance_m": np.arange(0, 5001, 10.0)})
    line["east_m"], line["north_m"] = line["distance_m"], 0.0
    assert lap_starts_m(line).tolist() == [0.0]


def test_lap_table_against_a_hand_built_trace():
    # Lap 1: 2000 m at 10 m/s and 300 W. Lap 2: 2000 m at 8 m/s, 250 W, except 200 m coasted (0 W).
    d = np.arange(10.0, 4001.0, 10.0)
    lap2 = d > 2000.0
    coast = (d > 3000.0) & (d <= 3200.0)
    speed = np.where(lap2, 8.0, 10.0)
    power = np.where(coast, 0.0, np.where(lap2, 250.0, 300.0))
    trace = pd.DataFrame({"distance_m": d, "time_s": np.cumsum(10.0 / speed), "power_w": power,
                          "coasting_m": np.where(coast, 10.0, 0.0)})
    table = lap_table(trace, [0.0, 2000.0])
    # Closed forms: times 200 s and 250 s; work 300 W x 200 s and 250 W x (1800 m / 8 m/s).
    assert table["time_s"].to_numpy() == pytest.approx([200.0, 250.0], rel=1e-12)
    assert table["work_j"].to_numpy() == pytest.approx([60000.0, 250.0 * 225.0], rel=1e-12)
    assert table["mean_power_w"].to_numpy() == pytest.approx([300.0, 250.0 * 225.0 / 250.0], rel=1e-12)
    assert table["pedalling_power_w"].to_numpy() == pytest.approx([300.0, 250.0], rel=1e-12)
    assert table["coasting_m"].to_numpy() == pytest.approx([0.0, 200.0])
    assert table["time_vs_lap_1"].iloc[1] == pytest.approx(0.25)
    assert table["power_vs_lap_1"].iloc[1] == pytest.approx(225.0 / 300.0 - 1.0)
    # A boundary inside a cell splits it by distance: at 2005 m lap 1 gets half of a lap-2 cell.
    split = lap_table(trace, [0.0, 2005.0])
    assert split["time_s"].to_numpy() == pytest.approx([200.0 + 5 / 8, 250.0 - 5 / 8], rel=1e-12)
    assert split["time_s"].sum() == pytest.approx(450.0, rel=1e-12)
    with pytest.raises(ValueError):
        lap_table(trace, [100.0, 2000.0])


def test_cli_laps_sum_to_the_plan_and_refuse_bad_lap_starts(tmp_path, capsys):
    from ttpace.cli.main import main as cli

    assert cli(["course", "data/tracks/demo-park-loop.gpx", "-o", str(tmp_path / "c.parquet")]) == 0
    assert cli(["fit", "data/riders/vanderpoel.mmp.csv", "-o", str(tmp_path / "r.json")]) == 0
    plan = tmp_path / "vanderpoel" / "park" / "calm.csv"  # the results layout names the rider
    assert cli(["optimize", "--course", str(tmp_path / "c.parquet"), "--rider", str(tmp_path / "r.json"),
                "--rider-card", "data/riders/vanderpoel.yaml", "--method", "tree", "--n", "30", "--k", "3",
                "--levels", "350,400,450,500", "-o", str(plan)]) == 0
    table = tmp_path / "laps"
    assert cli(["step", "laps", "--course", str(tmp_path / "c.parquet"), "--plans", str(plan), "--lap-starts", "0,1500",
                "--table", str(table)]) == 0
    laps = pd.read_csv(table.with_suffix(".csv"))
    assert laps["rider"].tolist() == ["vanderpoel", "vanderpoel"] and laps["lap"].tolist() == [1, 2]
    trace = pd.read_parquet(plan.with_suffix(".trace.parquet"))
    # The laps tile the race: their times add up to the finish, their work to the trace's (rounding
    # of the CSV's six digits: 1e-5).
    assert laps["time_s"].sum() == pytest.approx(trace["time_s"].iloc[-1], rel=1e-5)
    work = (trace["power_w"] * np.diff(trace["time_s"], prepend=0.0)).sum()
    assert laps["work_j"].sum() == pytest.approx(work, rel=1e-5)
    capsys.readouterr()
    bad = tmp_path / "bad"
    assert cli(["step", "laps", "--course", str(tmp_path / "c.parquet"), "--plans", str(plan), "--lap-starts",
                "0,99999", "--table", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ttpace: error: --lap-starts: 0,99999:")
    assert not bad.with_suffix(".csv").exists() and not bad.with_suffix(".md").exists()


# ------------------------------------------------------- the same targets every lap


def circuit(lap_m, laps, elevation, step_m=10.0, leave_after_m=None, length_m=None):
    """A gridded course of ``laps`` laps of a circle of circumference ``lap_m``, elevation a
    function of the distance into the lap. ``leave_after_m``: past this distance the road runs
    straight on (tangent to the circle), away from the laps: a finish up another road.
    ``length_m``: where the course ends (default: after the last lap)."""
    d = np.arange(0.0, (laps * lap_m if length_m is None else length_m) + 1e-9, step_m)
    r = lap_m / (2 * np.pi)
    a = d / r
    east, north = r * np.sin(a), r * (1 - np.cos(a))
    if leave_after_m is not None:
        a0 = leave_after_m / r
        off = d > leave_after_m
        east = np.where(off, r * np.sin(a0) + np.cos(a0) * (d - leave_after_m), east)
        north = np.where(off, r * (1 - np.cos(a0)) + np.sin(a0) * (d - leave_after_m), north)
    e = elevation(np.mod(d, lap_m))
    return pd.DataFrame({"distance_m": d, "elevation_m": e, "east_m": east, "north_m": north,
                         "slope_rad": np.arctan(np.gradient(e, d)), "heading_deg": 0.0, "radius_m": np.inf})


def hills(d):
    """Two hills on a 4 km lap whose line is part-way up the first, at no extremum of elevation or slope."""
    x = 2 * np.pi * (d + 700.0) / 4000
    return 30 * np.sin(x) + 12 * np.sin(3 * x)


def test_every_lap_is_cut_like_the_first():
    from ttpace.inputs.course import CourseSettings
    from ttpace.inputs.laps import lap_segment_groups
    from ttpace.inputs.segment_cuts import segment_boundaries
    from ttpace.inputs.segments import segment_table

    settings = CourseSettings(min_segment_length_m=400.0)
    course = circuit(4000.0, 3, hills)
    segs = segment_table(course, settings)
    lap = course.iloc[:401]  # the first lap alone, cut as a course of its own
    first = lap["distance_m"].to_numpy()[segment_boundaries(lap["distance_m"], lap["elevation_m"],
                                                           lap["slope_rad"].to_numpy(), 400.0, settings.slope_k)]
    n = first.size - 1
    assert n >= 4 and len(segs) == 3 * n
    for k in range(3):  # each lap: the first lap's boundaries, a lap on, to the grid point
        assert segs["start_m"].iloc[k * n:(k + 1) * n].to_numpy() == pytest.approx(first[:-1] + 4000.0 * k)
    assert lap_segment_groups(course, segs).tolist() == list(range(n)) * 3
    # Cut as one course, a segment spans each lap line (no extremum there), so lap 2 is not cut like lap 1.
    free = segment_boundaries(course["distance_m"], course["elevation_m"], course["slope_rad"].to_numpy(), 400.0,
                              settings.slope_k)
    assert not np.isin([400, 800], free).any()


def test_a_lap_that_leaves_the_road_or_climbs_otherwise_keeps_its_own_targets():
    from ttpace.inputs.course import CourseSettings
    from ttpace.inputs.laps import lap_segment_groups
    from ttpace.inputs.segments import segment_table

    settings = CourseSettings(min_segment_length_m=400.0)
    left = circuit(4000.0, 2, hills, leave_after_m=6000.0)  # lap 2 turns off the circuit 2 km in
    segs = segment_table(left, settings)
    groups = lap_segment_groups(left, segs)
    lap2 = segs["start_m"].to_numpy() >= 4000.0
    on_road = lap2 & (segs["end_m"].to_numpy() <= 6000.0)
    assert on_road.any() and (lap2 & ~on_road).any()
    n1 = int((~lap2).sum())
    assert (groups[on_road] < n1).all()  # repeats of lap 1's segments
    assert (groups[lap2 & ~on_road] >= n1).all() and np.unique(groups).size == len(segs) - on_road.sum()
    # The same road but a steeper lap 2 (its hills 1.1 times as high: grades of 2-6 %, off by
    # 0.2-0.6 %): a segment of lap 2 shares its target with lap 1's if, and only if, its grade is
    # within LAP_GRADE_TOLERANCE (0.5 %) of its twin's.
    steeper = circuit(4000.0, 2, hills)
    steeper.loc[steeper["distance_m"] > 4000.0, "elevation_m"] *= 1.1
    steeper["slope_rad"] = np.arctan(np.gradient(steeper["elevation_m"], steeper["distance_m"]))
    segs = segment_table(steeper, settings)
    groups = lap_segment_groups(steeper, segs)
    grade = segs["mean_grade"].to_numpy()
    n1 = int((segs["end_m"].to_numpy() <= 4000.0).sum())
    assert len(segs) == 2 * n1
    tied = groups[n1:] == np.arange(n1)
    assert tied.tolist() == (np.abs(grade[n1:] - grade[:n1]) <= 0.005).tolist() and 0 < tied.sum() < n1


def test_a_lap_leaving_the_road_in_its_last_segment_is_cut_afresh_there():
    """Lap 2 turns off the circuit 3.5 km in, inside lap 1's last segment (3,300-4,000 m), and
    climbs 60 m on another road for 4.5 km. Its boundaries before that repeat lap 1's; its last
    segment is not a copy of lap 1's but is cut afresh, at the other road's top (8,500 m); under
    a check of the boundaries alone (all found on lap 2) it was one segment of 4.7 km."""
    from ttpace.inputs.course import CourseSettings
    from ttpace.inputs.laps import lap_segment_groups, lap_starts_m
    from ttpace.inputs.segments import segment_table

    course = circuit(4000.0, 2, hills, leave_after_m=7500.0, length_m=12000.0)
    d = course["distance_m"].to_numpy()
    climb = hills(3500.0) + np.where(d < 8500.0, 0.06 * (d - 7500.0), 60.0 - 0.02 * (d - 8500.0))
    course["elevation_m"] = np.where(d > 7500.0, climb, course["elevation_m"])
    course["slope_rad"] = np.arctan(np.gradient(course["elevation_m"], d))
    assert lap_starts_m(course) == pytest.approx([0.0, 4000.0])
    segs = segment_table(course, CourseSettings(min_segment_length_m=400.0))
    start = segs["start_m"].to_numpy()
    n1 = int((start < 4000.0).sum())
    assert start[n1:2 * n1 - 1] == pytest.approx(start[:n1 - 1] + 4000.0)  # all but lap 1's last segment
    assert start[2 * n1 - 1] == pytest.approx(start[n1 - 1] + 4000.0)  # where the last one starts...
    # ...and it is cut at the top, found on the smoothed profile (11 points, 110 m): within 50 m.
    assert len(segs) > 2 * n1 and np.abs(segs["end_m"].to_numpy() - 8500.0).min() <= 50.0
    groups = lap_segment_groups(course, segs)
    assert groups[:2 * n1 - 1].tolist() == list(range(n1)) + list(range(n1 - 1))
    assert np.unique(groups).size == len(segs) - (n1 - 1) and groups.max() == np.unique(groups).size - 1


def test_a_last_lap_short_of_the_line_ends_in_a_segment_no_shorter_than_the_minimum():
    """The race finishes 400 m before the lap line of lap 2: a copy of lap 1's last segment
    (3,300-4,000 m) would be 300 m, under the 400 m minimum, so it joins the segment before it.
    The segments that do repeat lap 1's share its targets, the last one not: the plan is of the
    same targets all the same (its groups numbered without a gap)."""
    from ttpace.inputs.course import CourseSettings
    from ttpace.inputs.laps import lap_segment_groups
    from ttpace.inputs.segments import segment_table
    from ttpace.model.race_model import RaceModel
    from ttpace.planning.optimize import best_plan, power_levels

    course = circuit(4000.0, 2, hills, length_m=7600.0)
    segs = segment_table(course, CourseSettings(min_segment_length_m=400.0))
    start, end = segs["start_m"].to_numpy(), segs["end_m"].to_numpy()
    n1 = int((start < 4000.0).sum())
    assert end[-1] == 7600.0 and segs["length_m"].min() >= 400.0
    assert len(segs) == 2 * n1 - 1 and start[-1] == pytest.approx(start[n1 - 2] + 4000.0)
    groups = lap_segment_groups(course, segs)
    assert groups.tolist() == list(range(n1)) + list(range(n1 - 2)) + [n1]
    rider = {"cp_w": 420.0, "w_prime_j": 22000.0, "pmax_w": 1200.0, "a_w": 25.0}
    model = RaceModel(course, segs, rider, ModelParams(mass_kg=75.0))
    plan = best_plan(model, power_levels(model.cp_w, 5, 0.85, 1.3))
    assert plan.settings["laps"]["groups"] == n1 + 1
    assert plan.power_w[n1:2 * n1 - 2].tolist() == plan.power_w[:n1 - 2].tolist()
    assert plan.settings["laps"]["free_finish_time_s"] <= plan.finish_time_s


def test_laps_shorter_than_the_shortest_segment_are_cut_as_one_course():
    """Three laps of 1.2 km with segments of at least 2 km: no lap can have its own segments, so
    the course is cut as one (segments across the lap lines) and no target repeats."""
    from ttpace.inputs.course import CourseSettings
    from ttpace.inputs.laps import lap_segment_groups, lap_starts_m
    from ttpace.inputs.segments import segment_table

    course = circuit(1200.0, 3, lambda d: 8 * np.sin(2 * np.pi * d / 1200))
    assert lap_starts_m(course) == pytest.approx([0.0, 1200.0, 2400.0])
    segs = segment_table(course, CourseSettings(min_segment_length_m=2000.0))
    assert segs["length_m"].min() >= 2000.0 or len(segs) == 1
    assert lap_segment_groups(course, segs).tolist() == list(range(len(segs)))


def _circuit_model(laps, params=None):
    from ttpace.inputs.course import CourseSettings
    from ttpace.inputs.segments import segment_table
    from ttpace.model.race_model import RaceModel

    course = circuit(3000.0, laps, lambda d: 25 * np.sin(2 * np.pi * d / 3000))
    segs = segment_table(course, CourseSettings(min_segment_length_m=600.0))
    rider = {"cp_w": 420.0, "w_prime_j": 22000.0, "pmax_w": 1200.0, "a_w": 25.0}
    return RaceModel(course, segs, rider, params or ModelParams(mass_kg=75.0)), segs


def test_the_same_targets_every_lap_against_brute_force():
    """Two laps of a 3 km circuit with one hill, cut in 4 segments a lap. The plan of the same
    targets every lap gives each segment its twin's power, is no slower than the best of every
    combination of 5 levels for the 4 targets of a lap (brute force over 625 plans raced on both
    laps; the refinement is continuous, so it can reach the best of them: a local optimum slower
    than it fails here), and no faster than the free plan it records (the same
    targets are one plan among the free ones; refinement finds local optima, so best_plan
    refines the free plan again from the same targets where they came out faster; here the
    free plan spends early, 0.3 s faster)."""
    from ttpace.planning.optimize import best_plan, power_levels

    model, segs = _circuit_model(2)
    n = len(segs) // 2
    assert len(segs) == 2 * n and n >= 2
    levels = power_levels(model.cp_w, 5, 0.85, 1.3)
    plan = best_plan(model, levels)
    assert plan.power_w[:n].tolist() == plan.power_w[n:].tolist()
    grids = np.meshgrid(*[levels] * n, indexing="ij")
    lap_plans = np.stack([g.ravel() for g in grids], axis=1)
    brute_s = model.simulate(np.hstack([lap_plans, lap_plans])).finish_time_s.min()
    assert plan.finish_time_s <= brute_s + 1e-9
    assert plan.settings["laps"]["free_finish_time_s"] <= plan.finish_time_s + 1e-9
    assert plan.settings["laps"]["count"] == 2 and plan.settings["laps"]["groups"] == n
    free = best_plan(model, levels, laps="free")
    assert free.finish_time_s == pytest.approx(plan.settings["laps"]["free_finish_time_s"], abs=1e-9)
    assert free.settings["laps"] == {"count": 2, "targets": "free"}


def test_one_lap_plans_the_same_either_way():
    from ttpace.planning.optimize import best_plan, power_levels

    model, _ = _circuit_model(1)
    levels = power_levels(model.cp_w, 5, 0.85, 1.3)
    same, free = best_plan(model, levels), best_plan(model, levels, laps="free")
    assert same.power_w.tolist() == free.power_w.tolist() and "laps" not in same.settings


def test_tokyo_laps_within_one_percent(shared_data):
    """Issue 12: the two laps of Tokyo (Ganna, calm, realistic physics, the default model and
    optimiser) differ by at most 1 % in time and in mean power. Paced freely they do not (the
    model's optimum spends early: lap 2 about 2 % lower in power), which is why the default
    gives every lap the same targets; that costs the model's time under 0.1 %."""
    from ttpace.inputs.course import build_course
    from ttpace.inputs.rider import read_card
    from ttpace.model.race_model import RaceModel
    from ttpace.model.rider_fit import fit_rider
    from ttpace.params.config import OptimizerConfig
    from ttpace.planning.plans import make_plan

    repo = Path(__file__).resolve().parents[1]
    course, segs, meta = build_course(shared_data / "courses" / "tokyo2020-men-itt.gpx")
    assert meta["lap_starts_m"] == pytest.approx([0.0, 22110.0], abs=5.0)  # the course file says where
    rider = fit_rider(repo / "data/riders/ganna.mmp.csv", repo / "data/riders/ganna.yaml")
    model = RaceModel(course, segs, rider, ModelParams(physics="realistic", fatigue="curve"),
                      read_card(repo / "data/riders/ganna.yaml"))
    starts = lap_starts_m(course)
    laps = {}
    for mode in ("same", "free"):
        # The optimiser's laps, before its targets are merged (what this test is of).
        _, trace, summary = make_plan(model, OptimizerConfig(laps=mode, targets={"merge": False}), {})
        laps[mode] = (lap_table(trace, starts), summary)
    table, summary = laps["same"]
    assert len(table) == 2
    assert abs(table["time_vs_lap_1"].iloc[1]) <= 0.01 and abs(table["power_vs_lap_1"].iloc[1]) <= 0.01
    assert summary["within_curve"] and summary["saved_vs_even_s"] > 0 and summary["saved_vs_gradient_rule_s"] > 0
    free_table, free_summary = laps["free"]
    assert abs(free_table["power_vs_lap_1"].iloc[1]) > 0.01  # what the default mends
    cost_s = summary["finish_time_s"] - free_summary["finish_time_s"]
    assert 0 <= cost_s <= 0.001 * free_summary["finish_time_s"]
    assert summary["settings"]["laps"]["free_finish_time_s"] == pytest.approx(free_summary["finish_time_s"], abs=1e-6)


def test_cli_a_two_lap_gpx_gets_the_same_targets_and_free_on_asking(tmp_path, capsys):
    """From a GPX of two laps of a 3 km circuit (one hill) through `ttpace course` and `ttpace
    optimize`: the course says where lap 2 starts, its segments repeat, the default plan gives
    each repeat its twin's power and says so in its JSON, and `--laps free` plans each lap freely."""
    from conftest import enu_to_latlon, write_gpx

    from ttpace.cli.main import main as cli

    d = np.arange(0.0, 6000.0 + 1e-9, 20.0)
    r = 3000.0 / (2 * np.pi)
    lat, lon = enu_to_latlon(r * np.sin(d / r), r * (1 - np.cos(d / r)))
    gpx = write_gpx(tmp_path / "circuit.gpx", lat, lon, 500 + 25 * np.sin(2 * np.pi * d / 3000))
    course = tmp_path / "circuit.parquet"
    capsys.readouterr()
    assert cli(["course", str(gpx), "--min-segment-length-m", "600", "-o", str(course)]) == 0
    said = json.loads(capsys.readouterr().out)
    assert said["lap_starts_m"] == pytest.approx([0.0, 3000.0], abs=5.0)
    segs = pd.read_csv(tmp_path / "circuit.segments.csv")
    n = len(segs) // 2
    assert len(segs) == 2 * n and segs["start_m"].iloc[n:].to_numpy() == pytest.approx(
        segs["start_m"].iloc[:n].to_numpy() + said["lap_starts_m"][1], abs=10.0)  # to the grid point
    assert cli(["fit", "data/riders/ganna.mmp.csv", "-o", str(tmp_path / "r.json")]) == 0
    plans = {}
    for mode in ("same", "free"):
        out = tmp_path / f"{mode}.csv"
        assert cli(["optimize", "--course", str(course), "--rider", str(tmp_path / "r.json"), "--rider-card",
                    "data/riders/ganna.yaml", "--laps", mode, "-o", str(out)]) == 0
        plans[mode] = (pd.read_csv(out)["power_w"].to_numpy(), json.loads(out.with_suffix(".json").read_text()))
    power, summary = plans["same"]
    assert power[:n].tolist() == power[n:].tolist()
    assert summary["settings"]["laps"]["count"] == 2 and summary["settings"]["laps"]["groups"] == n
    free_power, free_summary = plans["free"]
    assert free_summary["settings"]["laps"] == {"count": 2, "targets": "free"}
    # The optimiser's finishes, before the targets were merged (lap by lap alike: the powers above).
    same_s, free_s = (s["merged_targets"]["unmerged_finish_time_s"] for s in (summary, free_summary))
    assert summary["settings"]["laps"]["free_finish_time_s"] == pytest.approx(free_s, abs=1e-6)
    assert free_s <= same_s
