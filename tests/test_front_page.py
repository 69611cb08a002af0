"""The report's front page (results/report/index.html): the order a coach reads it in, its contents
and anchors, the links of every race plan, captions in words, times and ratios as a reader
wants them, and the run's warnings gathered from the plans' and fits' JSON files (also printed at
the end of a pipeline run)."""

import io
import json
import re
from html.parser import HTMLParser
from pathlib import Path

import pandas as pd
import pytest
from test_report import shipped_configs

from ttpace.outputs.index_page import figure_caption, index_page, split_subject
from ttpace.outputs.report_tables import cell, clock, clock_columns, header, html_table
from ttpace.outputs.run_warnings import gather_warnings, print_run_warnings


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids, self.hrefs, self.imgs, self.captions, self._in_caption = set(), [], [], [], False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "a" and "href" in a:
            self.hrefs.append(a["href"])
        if tag == "img":
            self.imgs.append(a["src"])
        self._in_caption = self._in_caption or tag == "figcaption"
        if tag == "figcaption":
            self.captions.append("")

    def handle_endtag(self, tag):
        if tag == "figcaption":
            self._in_caption = False

    def handle_data(self, data):
        if self._in_caption:
            self.captions[-1] += data


def fake_run(root: Path):
    """A run's files as the pipeline lays them out: two riders' race plans on a course whose name
    has dashes, a study figure of each kind, a validation figure, tables with times and ratios."""
    report = root / "results" / "report"
    for d in ("figures", "race-plans", "tables"):
        (report / d).mkdir(parents=True)
    for name in ("course-demo-park-loop-3d", "course-demo-park-loop-radius", "course-demo-park-loop-segments",
                 "riders-power-duration", "strategy-demo-park-loop-wind-toward-east-10",
                 "missed-targets-van-der-x-demo-park-loop", "validation", "validation-tornado-tokyo2020-men-itt"):
        (report / "figures" / f"{name}.png").write_bytes(b"png")
    plans = {}
    for rider in ("ganna", "van-der-x"):
        for ext in ("png", "pdf", "html"):
            (report / "race-plans" / f"race-plan-{rider}-demo-park-loop.{ext}").write_bytes(b"x")
        folder = root / "results" / "plans" / rider / "demo-park-loop"
        folder.mkdir(parents=True)
        for kind in ("workout", "course"):
            (folder / f"calm.{kind}.fit").write_bytes(b"fit")
        plans[rider] = folder / "calm.json"
    plans["ganna"].write_text(json.dumps({"finish_time_s": 719.6, "warnings": []}))
    plans["van-der-x"].write_text(json.dumps({"finish_time_s": 3661.4, "warnings": [
        {"kind": "plan_above_record", "message": "the plan asks 530 W for 2:25, 101.6 % of the rider's best.",
         "check": "the fitted curve against the rider's rides"}]}))
    tables = []
    for name, df in (("plans", pd.DataFrame({"rider": ["ganna"], "finish_time_s": [3421.12], "hardest_effort_ratio":
                                             [0.999698], "saved_vs_even_s": [70.4], "within_curve": [True]})),
                     ("validation", pd.DataFrame({"race": ["tokyo"], "real_s": [3369.93], "error_pct": [0.950967]})),
                     ("random-winds", pd.DataFrame({"rider": ["ganna"], "median_s": [3400.26]}))):
        df.to_csv(report / "tables" / f"{name}.csv", index=False)
        (report / "tables" / f"{name}.md").write_text(df.to_markdown(index=False))
        tables.append(report / "tables" / f"{name}.md")
    return report, tables, list(plans.values())


@pytest.fixture
def run(tmp_path):
    return fake_run(tmp_path)


def test_front_page_reads_plans_then_predictions_then_studies(run):
    report, tables, summaries = run
    _, ci = shipped_configs()
    md, page = index_page(report, tables, ci, gather_warnings(summaries))
    heads = re.findall(r'<h2 id="([^"]+)"', page)
    assert heads == ["what-to-check-before-racing", "race-plans", "predictions-against-real-races",
                     "the-paper-s-studies"]
    # The plans' table goes with the plans, validation with the predictions, the rest with the studies.
    order = [page.index(s) for s in ("Every plan: its time", "Predicted against real times", "Random winds:")]
    assert order == sorted(order) and page.index('id="race-plans"') < order[0] < page.index('id="predictions')
    links = _Links()
    links.feed(page)
    # Every contents entry points at an anchor of the page.
    local = [h[1:] for h in links.hrefs if h.startswith("#")]
    assert local and set(local) <= links.ids, set(local) - links.ids
    # Every file linked or shown exists, relative to the page.
    files = [h for h in links.hrefs + links.imgs if not h.startswith("#")]
    assert all((report / f).resolve().exists() for f in files), [f for f in files if not (report / f).exists()]
    for rider in ("ganna", "van-der-x"):
        for f in (f"race-plans/race-plan-{rider}-demo-park-loop.pdf", f"race-plans/race-plan-{rider}-demo-park-loop"
                  ".html", f"../plans/{rider}/demo-park-loop/calm.workout.fit",
                  f"../plans/{rider}/demo-park-loop/calm.course.fit"):
            assert f in links.hrefs, f
    # Captions say what is shown, never a file's name.
    assert links.captions and not any(re.search(r"\w+-\w+\.png|^[\w-]+$", c.strip()) for c in links.captions)
    assert "van-der-x on demo-park-loop: finishing times when every target is missed." in links.captions


def test_front_page_times_and_ratios_are_for_a_reader(run):
    report, tables, summaries = run
    _, page = index_page(report, tables, shipped_configs()[1], gather_warnings(summaries))
    assert "Finish in 0:12:00 (h:mm:ss)" in page and "Finish in 1:01:01 (h:mm:ss)" in page  # 719.6 s, 3661.4 s
    assert "0:57:01" in page and "99.97 %" in page and "0.999698" not in page and "3421.12" not in page
    assert "<td>70.4</td>" in page  # a time saved stays seconds, to a tenth, even over a minute


def test_warnings_name_the_rider_the_course_and_what_to_check(run, tmp_path):
    report, tables, summaries = run
    fit = tmp_path / "results" / "riders" / "newrider.json"
    fit.parent.mkdir(parents=True)
    fit.write_text(json.dumps({"cp_w": 300, "warnings": [{"kind": "small_w_prime", "message": "W' of 3.1 kJ is "
                                                          "under 5 kJ.", "check": "add rides with sprints"}]}))
    absent = tmp_path / "results" / "plans" / "x" / "c" / "calm.json"  # a job not run: nothing, no error
    found = gather_warnings([*summaries, absent], [fit])
    assert [(w["rider"], w["course"], w["kind"]) for w in found] == [
        ("newrider", None, "small_w_prime"), ("van-der-x", "demo-park-loop", "plan_above_record")]
    _, page = index_page(report, tables, shipped_configs()[1], found)
    box = page[page.index('id="what-to-check'):page.index('id="race-plans"')]
    assert "van-der-x on demo-park-loop (calm): the plan asks 530 W" in box and \
        "Check: the fitted curve against the rider&#x27;s rides." in box
    assert "newrider on every course (the fitted curve): W&#x27; of 3.1 kJ" in box
    out = io.StringIO()
    print_run_warnings([*summaries, absent], [fit], stream=out)
    lines = out.getvalue().strip().splitlines()
    assert lines[0].startswith("ttpace: 2 warnings to check") and len(lines) == 3
    assert print_run_warnings(summaries[:1], [], stream=(quiet := io.StringIO())) == [] and not quiet.getvalue()
    _, page = index_page(report, tables, shipped_configs()[1], [])
    assert "No warning" in page


def test_table_cells_by_their_columns():
    # Closed forms: 3421.12 s is 57 min 1 s; 0.999698 is 99.97 %; a negative time keeps its sign.
    assert clock(3421.12) == "0:57:01" and clock(-125) == "-0:02:05" and clock(-0.2) == "0:00:00"
    assert cell("hardest_effort_ratio", 0.999698, False) == "99.97 %"
    assert cell("exhausted_fraction", 1, False) == "100.00 %"
    assert cell("power_cv_excluding_start", 0.0097, False) == "0.97 %"
    assert cell("within_curve", True, False) == "True" and cell("note", float("nan"), False) == ""
    assert header("finish_time_s", True) == "finish time (h:mm:ss)" and header("mean_power_w", False) == \
        "mean power (W)"
    df = pd.DataFrame({"planned_s": [3377.7], "sd_s": [62.3], "saved_vs_even_s": [0.7], "time_lost_in_corners_s":
                       [66.0], "wall_time_s": [120.0]})
    assert clock_columns(df) == {"planned_s"}  # differences and spreads stay seconds
    assert "<td>0:56:18</td>" in html_table(df) and "<td>62.3</td>" in html_table(df)


@pytest.mark.parametrize("subject, courses, expected", [
    ("van-der-x-demo-park-loop", ["demo-park-loop", "loop"], ("van-der-x", "demo-park-loop")),
    ("ganna-loop", ["demo-park-loop", "loop"], ("ganna", "loop")),
    ("demo-park-loop", ["demo-park-loop"], ("", "demo-park-loop")),
])
def test_a_figures_subject_is_split_at_the_courses_name(subject, courses, expected):
    assert split_subject(subject, sorted(courses, key=len, reverse=True)) == expected


def test_strategy_caption_names_course_and_weather():
    assert figure_caption("strategy-demo-park-loop-wind-toward-east-10", "strategy-", "", ["demo-park-loop"]) == \
        "demo-park-loop, wind-toward-east-10 weather: every rider's power per segment and energy."
