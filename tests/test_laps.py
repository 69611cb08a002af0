"""Laps of a lap course: found from the track, and each lap's time, work and power."""

import numpy as np
import pandas as pd
import pytest

from ttpace.plans import lap_starts_m, lap_table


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
    from ttpace.cli import main as cli

    assert cli(["course", "data/tracks/demo-park-loop.gpx", "-o", str(tmp_path / "c.parquet")]) == 0
    assert cli(["fit", "data/riders/vanderpoel.mmp.csv", "-o", str(tmp_path / "r.json")]) == 0
    plan = tmp_path / "vanderpoel" / "park" / "calm.csv"  # the results layout names the rider
    assert cli(["optimize", "--course", str(tmp_path / "c.parquet"), "--rider", str(tmp_path / "r.json"),
                "--rider-card", "data/riders/vanderpoel.yaml", "--method", "tree", "--n", "30", "--k", "3",
                "--levels", "350,400,450,500", "-o", str(plan)]) == 0
    table = tmp_path / "laps"
    assert cli(["laps", "--course", str(tmp_path / "c.parquet"), "--plans", str(plan), "--lap-starts", "0,1500",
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
    assert cli(["laps", "--course", str(tmp_path / "c.parquet"), "--plans", str(plan), "--lap-starts", "0,99999",
                "--table", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ttpace: error: --lap-starts: 0,99999:")
    assert not bad.with_suffix(".csv").exists() and not bad.with_suffix(".md").exists()
