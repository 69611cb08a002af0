"""The HTML page of a plan and of a team's plan (ttpace.outputs.plan_html, ttpace step plan-page and
team-page): what it draws checked against the plan's own files and closed forms of the test road,
its self-containment, and its refusals. tests/test_browser.py loads the pages in a browser."""

import json
import re

import numpy as np
import pandas as pd
import pytest
from bad_inputs import make_good

from ttpace.cli.main import main as cli
from ttpace.inputs.course import read_course
from ttpace.outputs.plan_html import MAX_POINTS, clock, power_range_w, race_plan_figures, team_plan_figures, thinned
from ttpace.planning.plan_files import read_plan, read_plan_trace


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    return make_good(tmp_path_factory.mktemp("pages"), cli)


def outside_plotlyjs(page: str) -> str:
    """The page without the inlined plotly.js (whose source names URLs it never fetches here)."""
    start = page.index('<script id="plotlyjs">')
    return page[:start] + page[page.index("</script>", start):]


def test_clock_is_h_mm_ss_rounded_before_it_splits():
    # Closed forms: 3599.6 s rounds to 3600 s, one hour (never 0:59:60); 59.4 s is 59 s.
    assert [clock(t) for t in (0, 59.4, 3599.6, 3661, 7322.5)] == ["0:00:00", "0:00:59", "1:00:00", "1:01:01",
                                                                    "2:02:02"]


@pytest.mark.parametrize("n", [1, 2, MAX_POINTS - 1, MAX_POINTS, MAX_POINTS + 1, 4401, 10_000])
def test_thinning_keeps_the_ends_and_at_most_the_limit(n):
    idx = thinned(n)
    assert idx[0] == 0 and idx[-1] == n - 1 and (np.diff(idx) > 0).all()
    # One over the limit at most: the last point is kept even off the stride.
    assert len(idx) <= MAX_POINTS + 1
    assert len(idx) == n if n <= MAX_POINTS else len(idx) > MAX_POINTS // 2


def test_colour_scale_spans_a_tenth_of_the_mean_either_side():
    lo, hi = power_range_w([248.0, 249.0])  # the 1 W plan: not the scale's two ends
    assert lo <= 248.0 and hi >= 249.0 and hi - lo == pytest.approx(0.2 * 248.5)
    lo, hi = power_range_w([200.0, 400.0])  # varied more than that: all of it, no more
    assert (lo, hi) == (200.0, 400.0)


def test_race_plan_page_draws_the_plans_numbers(good):
    course, _ = read_course(good.course)
    plan, _, _ = read_plan(good.plan)
    trace = read_plan_trace(good.plan)
    figures = race_plan_figures(course, plan, trace)
    assert [k for k, _ in figures] == ["map", "profile"]
    flat_map, profile = figures[0][1], figures[1][1]
    coloured = flat_map.data[0]  # the line that hovers; the coloured runs lie over it
    # The test road runs due north: the map is x = 0, y = distance (the local tangent plane's
    # error over 3 km is under a metre; 2 m also covers the grid's interpolation).
    km = np.asarray(coloured.customdata[:, 0], float)
    assert np.allclose(coloured.x, 0.0, atol=2.0) and np.allclose(coloured.y, 1000.0 * km, atol=2.0)
    # Each coloured run is the target of the plan segments its points lie in (read off the CSV),
    # and its colour that target's place on the scale.
    from plotly.colors import get_colorscale, sample_colorscale

    runs = [t for t in flat_map.data if t.meta is not None]
    assert [r.meta for r in runs] == pytest.approx(list(plan["power_w"]))
    lo, hi = power_range_w(plan["power_w"])
    for r in runs:
        d_m = np.asarray(r.y, float)[:-1]  # the last point is the next run's first
        seg = np.clip(np.searchsorted(plan["end_m"].to_numpy(float), d_m - 2.0, side="left"), 0, len(plan) - 1)
        assert np.allclose(plan["power_w"].to_numpy(float)[seg], r.meta)
        assert r.line.color == sample_colorscale(get_colorscale("Viridis"), [(r.meta - lo) / (hi - lo)])[0]
    d_m = 1000.0 * km
    # Hover: the grade of 200 + 30 sin(pi s / 3000) is 100 * 30 pi / 3000 cos(pi s / 3000) %; 0.1 point
    # covers the slope's smoothing (+-50 m, 0.05 % of it) and the GPX's 25 m chords.
    grade = np.asarray(coloured.customdata[:, 1], float)
    assert np.allclose(grade, 100 * 30 * np.pi / 3000 * np.cos(np.pi * d_m / 3000), atol=0.1)
    # The finish: the plan's last split, as h:mm:ss; the elapsed panel's end in minutes.
    assert coloured.customdata[-1, 4] == clock(plan["split_time_s"].iloc[-1])
    elapsed = [t for t in profile.data if t.name == "elapsed"][0]
    assert elapsed.y[-1] == pytest.approx(plan["split_time_s"].iloc[-1] / 60.0, rel=1e-9)
    # Every panel hovers with the same fields, and the segments are shaded bands.
    assert all(t.hovertemplate and "elapsed" in t.hovertemplate for t in profile.data)
    bands = {(s.x0, s.x1) for s in profile.layout.shapes}  # one a panel, the same on each
    assert bands == {(a / 1000, b / 1000) for a, b in zip(plan["start_m"][::2], plan["end_m"][::2])}


def test_race_plan_page_file_is_self_contained_and_its_table_is_the_plan(good, tmp_path):
    out = tmp_path / "page.html"
    assert cli(["step", "plan-page", "--course", str(good.course), "--plan", str(good.plan), "-o", str(out)]) == 0
    page = out.read_text()
    assert out.stat().st_size < 10e6
    rest = outside_plotlyjs(page)
    # Nothing the page loads or links leaves the file: no URL at all outside the library.
    assert not re.search(r"https?://", rest), re.search(r".{60}https?://.{60}", rest).group(0)
    assert "default-src 'none'" in rest and "width=device-width" in rest and '"responsive": true' in rest
    plan = pd.read_csv(good.plan)
    # The table: elapsed time at each segment's end is the CSV's split; the expected speed its
    # length over the time it took (closed form from the CSV, to the printed 0.1 km/h).
    rows = re.findall(r"<tr><td>(\d+)</td><td>([\d.]+)</td><td>([\d.]+)</td><td>(-?[\d.]+)</td><td>(\d+)</td>"
                      r"<td>([\d.]+)</td><td>([\d:]+)</td></tr>", rest)
    assert len(rows) == len(plan)
    took = np.diff(np.concatenate([[0.0], plan["split_time_s"]]))
    for row, (_, p) in zip(rows, plan.iterrows()):
        assert row[6] == clock(p["split_time_s"]) and int(row[4]) == round(p["power_w"])
        assert float(row[5]) == pytest.approx(3.6 * (p["end_m"] - p["start_m"]) / took[int(p["segment_id"]) - 1],
                                              abs=0.051)


def test_tiles_only_when_asked_for(good, tmp_path):
    course, _ = read_course(good.course)
    plan, _, _ = read_plan(good.plan)
    trace = read_plan_trace(good.plan)
    assert not any(t.type == "scattermap" for _, f in race_plan_figures(course, plan, trace) for t in f.data)
    tiled = race_plan_figures(course, plan, trace, tiles=True)
    assert [k for k, _ in tiled] == ["map", "map", "profile"]  # the plain map stays: it reads offline
    assert tiled[1][1].data[0].type == "scattermap"
    out = tmp_path / "tiles.html"
    assert cli(["step", "plan-page", "--course", str(good.course), "--plan", str(good.plan), "--tiles",
                "-o", str(out)]) == 0
    assert "connect-src https:" in outside_plotlyjs(out.read_text())


def _team_plan(d, course_path):
    """A team plan folder as ttpace team writes it, of three pulls on the test road; rider B
    dropped after the second (his energy cells empty)."""
    course, _ = read_course(course_path)
    length = float(course["distance_m"].iloc[-1])
    ends = np.array([1000.0, 2000.0, length])
    speeds = np.array([12.0, 10.0, 14.0])
    lengths = np.diff(np.concatenate([[0.0], ends]))
    table = pd.DataFrame({"start_m": ends - lengths, "end_m": ends, "leader": ["A", "B", "A"], "line_riders": 2,
                          "lead_power_w": [420.0, 450.0, 400.0], "speed_mps": speeds, "duration_s": lengths / speeds,
                          "power_w_A": [420.0, 300.0, 400.0], "power_w_B": [300.0, 450.0, ""],
                          "energy_A": [0.9, 0.85, 0.7], "energy_B": [0.95, 0.6, ""]})
    d.mkdir(parents=True, exist_ok=True)
    table.to_csv(d / "plan.csv", index=False)
    (d / "plan.json").write_text(json.dumps({"team_name": "Two", "counted": 1,
                                             "finish_time_s": float(np.sum(lengths / speeds))}))
    return d, ends, speeds


def test_team_page_times_each_pull_at_its_speed(good, tmp_path):
    folder, ends, speeds = _team_plan(tmp_path / "team", good.course)
    from ttpace.outputs.plan_pages import read_team_plan

    course, _ = read_course(good.course)
    table, _ = read_team_plan(folder)
    flat_map, profile = (f for _, f in team_plan_figures(course, table))
    coloured = flat_map.data[0]
    d_m = 1000.0 * np.asarray(coloured.customdata[:, 0], float)
    # Independent of the durations column: the clock of constant-speed pulls, summed by hand.
    starts = np.concatenate([[0.0], ends[:-1]])
    expected_s = [sum((min(d, b) - a) / v for a, b, v in zip(starts, ends, speeds) if d > a) for d in d_m]
    elapsed = [t for t in profile.data if t.name == "elapsed"][0]
    assert np.allclose(60.0 * np.asarray(elapsed.y, float), expected_s, atol=1e-6)  # float rounding only
    lead = np.asarray(coloured.customdata[:, 5])
    assert set(lead[d_m < 1000.0]) == {"A"} and set(lead[(d_m > 1000.0) & (d_m < 2000.0)]) == {"B"}
    # B dropped after the second pull: no energy drawn for him past it.
    energy_b = np.asarray([t for t in profile.data if t.name == "B"][0].y, float)
    assert np.isnan(energy_b[d_m > 2000.0]).all() and np.isfinite(energy_b[d_m < 2000.0]).all()
    out = tmp_path / "team.html"
    assert cli(["step", "team-page", "--course", str(good.course), "--plan", str(folder), "-o", str(out)]) == 0
    assert "Two: team time trial plan" in out.read_text()


def _no_trace(d, g):
    import shutil

    for ext in (".csv", ".json"):
        shutil.copy(g.plan.with_suffix(ext), d / f"calm{ext}")
    return d / "calm.csv", "calm.trace.parquet"


def _other_trace(d, g):
    plan, trace = _no_trace(d, g)
    t = read_plan_trace(g.plan)
    t.assign(time_s=t["time_s"] * 1.1).to_parquet(d / "calm.trace.parquet")
    return plan, "a trace of another plan"


@pytest.mark.parametrize("make", [_no_trace, _other_trace])
def test_plan_page_refuses_in_one_line_and_writes_nothing(good, tmp_path, capsys, make):
    plan, named = make(tmp_path, good)
    out = tmp_path / "page.html"
    assert cli(["step", "plan-page", "--course", str(good.course), "--plan", str(plan), "-o", str(out)]) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and named in err, err
    assert not out.exists() and not list(tmp_path.glob(".page.html*"))


def test_plan_page_refuses_an_output_that_is_not_html(good, tmp_path, capsys):
    assert cli(["step", "plan-page", "--course", str(good.course), "--plan", str(good.plan),
                "-o", str(tmp_path / "page.png")]) != 0
    assert "NAME.html" in capsys.readouterr().err


def _bad_cell(d):
    t = pd.read_csv(d / "plan.csv")
    t["speed_mps"] = t["speed_mps"].astype(object)
    t.loc[1, "speed_mps"] = "fast"
    t.to_csv(d / "plan.csv", index=False)
    return "row 2, speed_mps"


def _no_json(d):
    (d / "plan.json").unlink()
    return "plan.json"


def _bad_json(d):
    (d / "plan.json").write_text("[1, 2")
    return "plan.json"


def _no_leader(d):
    pd.read_csv(d / "plan.csv").drop(columns="leader").to_csv(d / "plan.csv", index=False)
    return "lacks leader"


def _backwards(d):
    t = pd.read_csv(d / "plan.csv")
    t.loc[0, "end_m"] = -5
    t.to_csv(d / "plan.csv", index=False)
    return "does not go forward"


def _short(d):
    t = pd.read_csv(d / "plan.csv")
    t.iloc[:-1].to_csv(d / "plan.csv", index=False)
    return "a plan of another course"


def _dropped_leader_power(d):
    t = pd.read_csv(d / "plan.csv")
    t["lead_power_w"] = t["lead_power_w"].astype(object)
    t.loc[2, "lead_power_w"] = ""  # only the energy of a dropped rider may be empty
    t.to_csv(d / "plan.csv", index=False)
    return "row 3, lead_power_w"


@pytest.mark.parametrize("break_it", [_bad_cell, _no_json, _bad_json, _no_leader, _backwards, _short,
                                      _dropped_leader_power])
def test_team_page_refuses_in_one_line_naming_the_file(good, tmp_path, capsys, break_it):
    folder, _, _ = _team_plan(tmp_path / "team", good.course)
    named = break_it(folder)
    out = tmp_path / "team.html"
    assert cli(["step", "team-page", "--course", str(good.course), "--plan", str(folder), "-o", str(out)]) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and named in err and str(folder) in err, err
    assert not out.exists()


def test_a_real_courses_page_is_under_10_mb_with_every_trace_thinned(shared_data, tmp_path):
    """Tokyo 2020's men's course (44 km, 4,400 cells of 10 m): the page stays a fraction of the
    10 MB the issue allows (plotly.js is 4.7 MB of it) because no trace keeps more than
    MAX_POINTS points, and the thinned map still spans the whole course."""
    from bad_inputs import GANNA_CARD, GANNA_MMP

    course, rider, plan, out = (tmp_path / n for n in ("tokyo.parquet", "ganna.json", "calm.csv", "tokyo.html"))
    assert cli(["course", str(shared_data / "courses" / "tokyo2020-men-itt.gpx"), "-o", str(course)]) == 0
    assert cli(["fit", str(GANNA_MMP), "--card", str(GANNA_CARD), "-o", str(rider)]) == 0
    assert cli(["optimize", "--course", str(course), "--rider", str(rider), "--rider-card", str(GANNA_CARD),
                "--level-count", "3", "-o", str(plan)]) == 0
    assert cli(["step", "plan-page", "--course", str(course), "--plan", str(plan), "-o", str(out)]) == 0
    assert out.stat().st_size < 10e6
    grid, _ = read_course(course)
    table, _, _ = read_plan(plan)
    figures = race_plan_figures(grid, table, read_plan_trace(plan))
    assert len(grid) > 4000 and all(len(t.x) <= MAX_POINTS + 1 for _, f in figures for t in f.data)
    flat_map = figures[0][1]
    # The thinned points keep one in three of the 10 m cells: the course's extent to 30 m.
    xs = np.concatenate([np.asarray(t.x, float) for t in flat_map.data])
    ys = np.concatenate([np.asarray(t.y, float) for t in flat_map.data])
    for got, want in ((xs, grid["east_m"]), (ys, grid["north_m"])):
        assert abs(got.min() - want.min()) < 30.0 and abs(got.max() - want.max()) < 30.0
    assert flat_map.data[0].customdata[-1, 4] == clock(table["split_time_s"].iloc[-1])


def test_a_profile_courses_page_has_no_map_and_says_so(good, tmp_path):
    """A course given as distance and elevation (NAME.profile.csv, as Flanders 2021 in CI) has no
    east/north: its page is the profile alone (a map of NaN drew an empty box)."""
    course, plan, out = tmp_path / "flat.parquet", tmp_path / "calm.csv", tmp_path / "flat.html"
    assert cli(["course", str(good.profile), "-o", str(course)]) == 0
    assert cli(["optimize", "--course", str(course), "--rider", str(good.rider), "--rider-card", str(good.card),
                "--level-count", "3", "-o", str(plan)]) == 0
    grid, _ = read_course(course)
    assert not np.isfinite(grid["east_m"]).any()
    table, _, _ = read_plan(plan)
    figures = race_plan_figures(grid, table, read_plan_trace(plan), tiles=True)
    assert [k for k, _ in figures] == ["profile"]  # no map, tiles asked for or not
    assert cli(["step", "plan-page", "--course", str(course), "--plan", str(plan), "-o", str(out)]) == 0
    assert "no map" in out.read_text()
    # A team's plan on it likewise (the profile is 3,000 m long, as the test road).
    folder, _, _ = _team_plan(tmp_path / "team", course)
    from ttpace.outputs.plan_pages import read_team_plan

    team, _ = read_team_plan(folder)
    assert [k for k, _ in team_plan_figures(grid, team, tiles=True)] == ["profile"]
    assert cli(["step", "team-page", "--course", str(course), "--plan", str(folder), "-o",
                str(tmp_path / "team.html")]) == 0


def test_every_target_gets_a_colour_of_the_scale_at_its_ends_too():
    """The plan's top and bottom targets sit on the colour scale's ends, a division of floats away
    from 0 and 1 (a pipeline plan's 1.0000000000000002 failed plotly's colour lookup): 500 random
    plans, each drawn without error and its extremes at the scale's two end colours."""
    from plotly.colors import get_colorscale

    from ttpace.outputs.plan_html import map_figure

    ends = {get_colorscale("Viridis")[0][1], get_colorscale("Viridis")[-1][1]}
    ends = {f"rgb({int(c[1:3], 16)}, {int(c[3:5], 16)}, {int(c[5:7], 16)})" for c in ends}
    rng = np.random.default_rng(36)
    for _ in range(500):
        power = np.repeat(rng.uniform(150.0, 600.0, size=rng.integers(2, 8)), 3)
        custom = np.zeros((len(power), 5), dtype=object)
        fig = map_figure(np.arange(len(power), dtype=float), np.zeros(len(power)), power, custom)
        colours = {t.meta: t.line.color for t in fig.data if t.meta is not None}
        lo, hi = power_range_w(power)
        if hi - lo == power.max() - power.min():  # the plan's own range: its extremes are the ends
            assert {colours[power.min()], colours[power.max()]} == ends
