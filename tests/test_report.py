"""The report's index: its captions give the numbers of the configuration the run used."""

import json
import re

import fitdecode
import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import REPO

from ttpace.cli.main import main as cli
from ttpace.outputs.index_page import index_page, index_sections
from ttpace.params import config as cfgmod
from ttpace.planning.robust import REPORT_QUANTILES


def shipped_configs():
    """config.yaml, and config.yaml with config/ci.yaml on top (what CI runs: Snakemake's
    --configfile merges the second file's sections into the first's, key by key)."""
    full = yaml.safe_load((REPO / "config.yaml").read_text())
    ci = yaml.safe_load((REPO / "config/ci.yaml").read_text())

    def merge(a, b):
        return {**a, **{k: merge(a[k], v) if isinstance(v, dict) and isinstance(a.get(k), dict) else v
                        for k, v in b.items()}}

    return cfgmod.load(full), cfgmod.load(merge(full, ci))


def fake_report(tmp_path):
    """One PNG of each section (the index lists only figures that exist)."""
    figures = tmp_path / "figures"
    figures.mkdir()
    for name in ("course-demo-3d", "course-demo-radius", "course-demo-segments", "riders-power-duration",
                 "strategy-demo-calm", "wind-grid-ganna-demo", "random-winds-ganna-demo",
                 "missed-targets-ganna-demo", "convergence", "validation"):
        (figures / f"{name}.png").write_bytes(b"")
    return tmp_path


def numbers_of(cfg):
    """The run's numbers as a reader should find them in the index, written by hand (not through
    index_sections) from the config's values."""
    st = cfg.studies
    return {
        "random winds": f"{st.random_winds:,} random winds",
        "missed races": f"{st.missed_targets.races:,} races",
        "missed sd": f"({st.missed_targets.sd_fraction:g} P)",
        "grid": f"{', '.join(f'{v:g}' for v in st.wind_grid.speeds_mps)} m/s x {st.wind_grid.directions} directions",
        "convergence n": "n = " + ", ".join(f"{n:,}" for n in st.convergence.n),
        "repeats": f"{st.convergence.repeats} seeds each",
        "draws": f"{cfg.validation.samples:,} Monte Carlo draws",
    }


def test_index_captions_give_the_numbers_of_the_config_used(tmp_path):
    full, ci = shipped_configs()
    # The two runs differ in every number checked below, so a caption fixed to either fails for the other.
    assert (full.studies.random_winds, full.studies.missed_targets.races, full.validation.samples) == (10000, 1000,
                                                                                                       1000)
    assert (ci.studies.random_winds, ci.studies.missed_targets.races, ci.validation.samples) == (2000, 300, 150)
    report = fake_report(tmp_path)
    pages = {}
    for name, cfg in (("full", full), ("ci", ci)):
        md, page = index_page(report, [], cfg)
        pages[name] = md
        for what, text in numbers_of(cfg).items():
            assert text in md, (name, what, text)
            assert text in page, (name, what)
    assert "10,000 random winds" not in pages["ci"] and "2,000 random winds" not in pages["full"]
    assert "300 races" in pages["ci"] and "1,000 races" in pages["full"]
    # The paper's 1/50 is the config's 0.02: a config with another sd says its own.
    other = full.model_copy(update={"studies": full.studies.model_copy(update={
        "missed_targets": full.studies.missed_targets.model_copy(update={"sd_fraction": 0.05})})})
    md, _ = index_page(report, [], other)
    assert "(0.05 P)" in md and "P/50" not in md and "(0.02 P)" not in md


def test_no_caption_of_the_index_has_a_number_the_config_does_not_give():
    """Every number in the captions is one of the config's (or the random winds' top speed, a
    constant of the studies), for both shipped configs."""
    for cfg in shipped_configs():
        allowed = set(re.findall(r"[\d,.]+", " ".join(numbers_of(cfg).values())))
        allowed |= {f"{cfg.course.path_smoothing_m:g}", f"{cfg.course.min_segment_length_m:g}",
                    f"{cfg.optimizer.tree.k}", f"{cfgmod.RANDOM_WIND_MAX_SPEED_MPS:g}", "0"}
        # The robust plans' counts and objective (p90), and P10/P90, the quantiles every robust
        # report gives (ttpace.planning.robust.REPORT_QUANTILES, a constant as the winds' top speed).
        allowed |= {f"{cfg.robust.members}", f"{cfg.robust.draws}", cfg.robust.pipeline.objective.lstrip("p")}
        allowed |= {f"{round(q * 100)}" for q in REPORT_QUANTILES.values()}
        allowed = {a.strip(",.") for a in allowed}
        for title, _, _, caption in index_sections(cfg):
            # Figure numbers of the paper ("Figure 1") are in the titles, not the captions.
            for number in re.findall(r"\d[\d,.]*\d|\d", caption):
                assert number in allowed, (title, number, caption)


def test_report_index_command_takes_the_settings(tmp_path):
    _, ci = shipped_configs()
    report = fake_report(tmp_path)
    settings = ci.model_dump_json()
    assert cli(["step", "report-index", "--report-dir", str(report), "--settings", settings]) == 0
    md = (report / "index.md").read_text()
    assert "2,000 random winds" in md and "10,000" not in md


def test_report_index_rule_hands_the_config_to_the_index():
    text = (REPO / "workflow/rules/report.smk").read_text()
    rule = text[text.index("rule report_index:"):]
    assert "--settings {params.settings:q}" in rule and "settings(" in rule


def test_snakemake_report_captions_give_the_numbers_of_the_config_used():
    """The captions of Snakemake's report (workflow/report/*.rst, Jinja templates of
    ``snakemake.config``) rendered with each shipped config show that config's numbers, and the
    random winds' top speed they quote is the studies' constant."""
    from types import SimpleNamespace

    import jinja2

    templates = {f.stem: f.read_text() for f in (REPO / "workflow/report").glob("*.rst")}
    for cfg in shipped_configs():
        snakemake = SimpleNamespace(config=cfg.model_dump(mode="json"),
                                    wildcards=SimpleNamespace(course="demo-hilly-loop", weather="calm"))
        text = {k: jinja2.Template(t).render(snakemake=snakemake) for k, t in templates.items()}
        n = numbers_of(cfg)
        assert n["random winds"] in text["random_winds"]
        assert f"0 to {cfgmod.RANDOM_WIND_MAX_SPEED_MPS:g} m/s" in text["random_winds"]
        assert n["missed races"] in text["missed_targets"]
        assert f"{cfg.studies.missed_targets.sd_fraction:g} P" in text["missed_targets"]
        assert "n = " + ", ".join(str(v) for v in cfg.studies.convergence.n) in text["convergence"]
        assert f"{cfg.validation.samples:,} draws" in text["validation"]


def test_times_in_words_round_before_they_split():
    """The race-plan page's times: rounded to what is printed first, so a minute never shows 60
    seconds; a saving under 10 s keeps its tenths (0.25 s once read "saves 0 s")."""
    from ttpace.outputs.plots import race_clock
    from ttpace.outputs.race_plan_sheet import minutes_seconds, plan_check_lines

    assert [minutes_seconds(x) for x in (59.4, 59.6, 119.6, 250.0, 3599.6)] == ["0:59", "1:00", "2:00", "4:10",
                                                                                 "1:00:00.0"]
    assert [race_clock(x) for x in (59.96, 3599.96, 3661.25)] == ["1:00.0", "1:00:00.0", "1:01:01.2"]
    summary = {"hardest_effort": {"duration_s": 250.0, "ratio": 0.97}, "saved_vs_even_s": 0.25,
               "saved_vs_gradient_rule_s": 12.4}
    assert plan_check_lines(summary)[1] == "saves 0.2 s on even pacing, 12 s on a gradient rule"
    summary.update(saved_vs_even_s=-0.04, saved_vs_gradient_rule_s=-0.4)  # no "-0.0"
    assert plan_check_lines(summary)[1] == "saves 0.0 s on even pacing, -0.4 s on a gradient rule"
    # A course given as an elevation profile has no corners raced: not "corners cost 0 s".
    summary["time_lost_in_corners_s"] = 0.0
    assert plan_check_lines(summary)[-1] == "corners cost 0 s (braking in and out)"
    assert plan_check_lines(summary, has_map=False)[-1] == "corners not raced (an elevation profile has no map)"
    # A plan the curve model's own tank does not hold (tests/test_feasibility.py) says so and where;
    # one that holds says nothing of it.
    dry = "the fitted curve's own energy model runs dry at km 7.2: efforts too close together (check the plan " \
          "before riding it)"
    assert dry in plan_check_lines({**summary, "curve_energy": {"holds": False, "empty_at_m": 7200.0}})
    assert not any("runs dry" in line for line in plan_check_lines({**summary, "curve_energy": {"holds": True}}))
    # A rule the rider could not last with (no time: null in the JSON) leaves its line out.
    summary["saved_vs_gradient_rule_s"] = None
    assert not any(line.startswith("saves") for line in plan_check_lines(summary))
    # A lap course planned with the same targets every lap says what that costs against free laps.
    summary.update(finish_time_s=3394.23, settings={"laps": {"count": 2, "free_finish_time_s": 3392.45}})
    assert "the same targets on both laps: 1.8 s slower than laps paced freely" in plan_check_lines(summary)
    summary["settings"]["laps"]["count"] = 3
    assert "the same targets on all 3 laps: 1.8 s slower than laps paced freely" in plan_check_lines(summary)
    summary["settings"]["laps"] = {"count": 3, "targets": "free"}  # paced freely: nothing to say
    assert not any("laps" in line for line in plan_check_lines(summary))


def test_climb_tops_are_climbs_not_false_flats():
    """The ▲top marks of the race-plan page's splits: where a climb a rider paces as one ends.
    Hand-built profiles of 1 km segments (elevation at each segment end), tops counted by eye."""
    from ttpace.outputs.race_plan_sheet import climb_tops

    def tops(elevations_m, seg_m=1000.0):
        e = np.asarray(elevations_m, float)
        ends = seg_m * np.arange(1, e.size)
        plan = {"start_m": ends - seg_m, "end_m": ends, "elevation_start_m": e[:-1], "elevation_end_m": e[1:]}
        return climb_tops(pd.DataFrame(plan), course=None)

    # 20 m over 4 km (0.5 %): a false flat; 20 m over 500 m (4 %) is a climb; 15 m over 500 m
    # (3 %) is not: under CLIMB_MIN_GAIN_M, a bump (the park loop's 9-10 m was called a climb).
    assert tops([0, 5, 10, 15, 20, 10, 5]) == []
    assert tops([0, 5, 10, 15, 20, 10, 5], seg_m=125.0) == [3]
    assert tops([0, 4, 8, 12, 15, 10, 5], seg_m=125.0) == []
    # A 10 m bump after a descent is no climb, though it stands 30 m above the course's lowest
    # point (the foot is the valley before it); the climb before it is one.
    assert tops([0, 100, 20, 30, 25]) == [0]
    # A dip of less than min_gain_m does not end a climb: the top at 45 counts its 45 m from the
    # bottom, not 10 m from the 5 m dip (the ramp before the dip is a top of its own). A larger
    # dip does end it: Tokyo's rise to the lap line, 548 -> 593 m, after a top at 580 m and a
    # dip through 560 m, counts from 548 (45 m at 2.25 %).
    assert tops([0, 40, 35, 45]) == [0, 2]
    assert tops([500, 580, 560, 548, 561, 593, 590]) == [0, 4]
    # A peak lower than an earlier top counts from its own foot: 100 m down, then 50 m up at
    # 2.5 % (a top), or 15 m up at 0.75 % (not one: under 20 m).
    assert tops([0, 50, 100, 50, 0, 25, 50, 0]) == [1, 5]
    assert tops([0, 50, 100, 50, 0, 5, 15, 0]) == [1]
    # A plateau at the top: its last end is the top, the climb below it counted.
    assert tops([0, 30, 60, 60, 30]) == [2]
    # The gain must be its own: a rise of 19 m is below min_gain_m whatever the grade.
    assert tops([0, 9, 19, 0], seg_m=100.0) == []


def test_race_plan_power_axis_spans_a_tenth_of_the_mean_either_side(tmp_path):
    """A plan whose powers differ by a few watts must not be drawn as a cliff: the page's
    power axis shows at least ±10 % of the mean power; a plan varied more shows all of it."""
    import matplotlib.pyplot as plt
    from bad_inputs import make_good

    from ttpace.outputs.report import race_plan_figure

    g = make_good(tmp_path / "good", cli)
    plan = pd.read_csv(g.plan)
    for name, powers in (("nearly flat", 330.0 + np.arange(len(plan)) % 2 * 5.0),
                         ("varied", np.linspace(250.0, 600.0, len(plan)))):
        path = tmp_path / f"{name}.csv"
        plan.assign(power_w=powers).to_csv(path, index=False)
        summary = json.loads(g.plan.with_suffix(".json").read_text())
        summary["power_w"] = powers.tolist()  # the summary of these powers (another plan's is refused)
        (tmp_path / f"{name}.json").write_text(json.dumps(summary))
        fig = race_plan_figure(g.course, path, rider_name="X", course_name="road", weather_name="calm")
        (axis,) = [a for a in fig.axes if a.get_ylabel() == "power [W]"]
        lo, hi = axis.get_ylim()
        assert lo <= powers.min() and hi >= powers.max(), name
        assert hi - lo >= 2 * 0.10 * np.mean(powers) - 1e-9, name
        plt.close(fig)


def test_race_plan_names_default_from_the_files(tmp_path):
    """--course-name and --weather may be left out (they were required): the page is made
    with the course file's name and the plan's (WEATHER.csv); --rider-name too: the name on
    the card the plan was made with, and where it records none, the plan's folder (as
    ``ttpace export`` names the workout)."""
    import matplotlib.pyplot as plt
    from bad_inputs import make_good

    from ttpace.outputs.report import race_plan_figure

    g = make_good(tmp_path / "good", cli)
    out = tmp_path / "page"
    assert cli(["step", "race-plan", "--course", str(g.course), "--plan", str(g.plan), "-o", str(out)]) == 0
    assert out.with_suffix(".png").exists() and out.with_suffix(".pdf").exists()
    fig = race_plan_figure(g.course, g.plan)
    title = fig._suptitle.get_text()
    # road.parquet and calm.csv: "Filippo Ganna — road" (the card optimize was given), planned for
    # calm (said once: not "calm (calm, ...)")
    assert title.startswith("Filippo Ganna — road\n") and title.endswith("planned for: calm, dry road"), title
    plt.close(fig)
    summary = json.loads(g.plan.with_suffix(".json").read_text())
    del summary["inputs"]["rider_card"]
    g.plan.with_suffix(".json").write_text(json.dumps(summary))
    fig = race_plan_figure(g.course, g.plan)  # no card recorded: the folders RIDER/COURSE/calm.csv name him
    assert fig._suptitle.get_text().startswith(f"{g.plan.parent.parent.name} — road\n")
    plt.close(fig)


def test_race_plan_says_where_the_energy_runs_out_near_a_segments_end(tmp_path):
    """The energy runs out 200 m before the line: the page read "327, 282 from km 10.0" on a
    10.0 km course (the kilometre to one decimal is the segment's end); it says the metres left.
    20 m before it the page, like the workout, gives the segment one power (no step of 20 m)."""
    import matplotlib.pyplot as plt
    from bad_inputs import make_good

    from ttpace.outputs.report import race_plan_figure

    g = make_good(tmp_path / "good", cli)
    plan = pd.read_csv(g.plan)
    summary = json.loads(g.plan.with_suffix(".json").read_text())
    held = summary.get("exhausted_power_w", summary.get("cp_w"))
    for left_m, expected in ((200.0, f"{plan['power_w'].iloc[-1]:.0f}, {held:.0f} last 200 m"),
                             (20.0, f"{plan['power_w'].iloc[-1]:.0f}")):
        plan["empty_at_m"] = np.nan
        plan.loc[plan.index[-1], "empty_at_m"] = plan["end_m"].iloc[-1] - left_m
        plan.to_csv(g.plan, index=False)
        fig = race_plan_figure(g.course, g.plan)
        (table,) = [t for ax in fig.axes for t in ax.tables]
        rows = {}
        for (r, c), cell in table.get_celld().items():
            rows.setdefault(r, {})[c] = cell.get_text().get_text()
        assert rows[len(plan)][3] == expected, rows[len(plan)]
        assert not any("from km" in row[3] for row in rows.values())
        plt.close(fig)


def test_race_plan_says_where_the_rider_tucks():
    """A segment at 400 W of which the trace coasts 500 m (a descent above the top pedalling
    speed) read "400" only, and the whole plan "no pedalling (tuck) for 0.5 km" with no word of
    when: its row says "400, tuck 500 m", a segment that empties and tucks says both, and the
    line gives the speed (20 m/s: 72 km/h)."""
    import matplotlib.pyplot as plt
    from test_simulate import make_course

    from ttpace.outputs.race_plan_drawing import race_plan_page

    plan = pd.DataFrame({"segment_id": [1, 2, 3], "start_m": [0.0, 1000.0, 2000.0], "end_m": [1000.0, 2000.0, 3000.0],
                         "power_w": [400.0, 350.0, 300.0], "split_time_s": [70.0, 150.0, 200.0],
                         "energy_end": [0.5, 0.3, 0.0], "empty_at_m": [np.nan, np.nan, 2400.0]})
    end = np.arange(10.0, 3000.0 + 1e-9, 10.0)
    tucked = ((end > 1200) & (end <= 1700)) | ((end > 2600) & (end <= 2800))
    trace = pd.DataFrame({"distance_m": end, "time_s": end / 15.0, "power_w": np.where(tucked, 0.0, 350.0),
                          "coasting_m": np.where(tucked, 10.0, 0.0)})
    summary = {"finish_time_s": 200.0, "exhausted_power_w": 280.0, "coasting_m": 700.0,
               "physics_used": {"max_pedalling_speed_mps": 20.0}}
    fig = race_plan_page(make_course(3000.0, lambda d: 100 - d / 100), plan, summary, None, "A", "c", "calm", {},
                         trace=trace)
    (table,) = [t for ax in fig.axes for t in ax.tables]
    power_column = [table[r, 3].get_text().get_text() for r in (1, 2, 3)]
    assert power_column == ["400", "350, tuck 500 m", "300, 280 last 600 m, tuck 200 m"]

    said = " ".join(" ".join(t.get_text() for t in fig.findobj(plt.Text)).split())  # lines wrap on the page
    assert "no pedalling (tuck) for 0.7 km: above 72 km/h" in said
    assert "lap 2" not in said  # a course without laps (no track: a profile) marks none
    # The profile shades the two tucks, from where to where, with a legend saying what it is.
    spans = [p.get_extents().transformed(ax.transData.inverted()) for ax in fig.axes for p in ax.patches
             if p.get_alpha() == 0.2]
    assert [(round(b.x0, 6), round(b.x1, 6)) for b in spans] == [(1.2, 1.7), (2.6, 2.8)]
    assert "tuck: no pedalling" in said
    plt.close(fig)
    # A tuck over a whole segment and into both its neighbours (Tokyo's profile: a KeyError, and
    # the segment left out of the workout): its row says so, and each neighbour its own share.
    tucked = (end > 700) & (end <= 2300)
    trace = trace.assign(coasting_m=np.where(tucked, 10.0, 0.0), power_w=np.where(tucked, 0.0, 350.0))
    fig = race_plan_page(make_course(3000.0, lambda d: 100 - d / 100), plan, summary, None, "A", "c", "calm", {},
                         trace=trace)
    (table,) = [t for ax in fig.axes for t in ax.tables]
    assert [table[r, 3].get_text().get_text() for r in (1, 2, 3)] == ["400, tuck 300 m", "tuck (else 350)",
                                                                       "300, 280 last 600 m, tuck 300 m"]
    plt.close(fig)


@pytest.mark.parametrize("segments", [17, 30, 60])
def test_race_plan_table_text_fits_its_cells_and_the_page_is_a4(segments, tmp_path):
    """The longest texts a row holds ("647, 422 for the last 430 m" overflowed its column on the
    Tokyo women's page, cut to "647, 422 for the last 430 r"): on a 150 km course of four-digit
    powers and splits over an hour, every cell's text lies within its cell, measured by the
    renderer. The page was saved to its drawn extent, and 32 rows or more ran past A4's foot
    (Tokyo's page was 9.9 x 13.2 in): it is A4 (595 x 842 pt, the PDF's media box), everything
    drawn lies on it, 60 rows go in two columns and no row's font is below 8 pt (a cell whose
    text is too long for its column shrinks alone)."""
    import matplotlib.pyplot as plt
    from test_simulate import make_course

    from ttpace.outputs import plots
    from ttpace.outputs.race_plan_drawing import TABLE_FONT_MIN_PT, race_plan_page
    from ttpace.outputs.race_plan_sheet import ONE_COLUMN_MAX_ROWS, TABLE_HEADER

    course = make_course(150_000.0, lambda d: 100 + 50 * np.sin(d / 9000))
    b = np.linspace(0.0, 150_000.0, segments + 1)
    plan = pd.DataFrame({"segment_id": np.arange(1, segments + 1), "start_m": b[:-1], "end_m": b[1:],
                         "power_w": 1234.0, "split_time_s": np.linspace(3600.0, 36000.0, segments),
                         "energy_end": 0.0, "empty_at_m": b[:-1] + 100.0})  # "1234, 1000 from km 123.4"
    plan.loc[plan.index[::2], "empty_at_m"] = b[1:][::2] - 999.0  # "1234, 1000 last 999 m"
    summary = {"finish_time_s": 36000.0, "exhausted_power_w": 1000.0,
               "hardest_effort": {"duration_s": 35999.0, "plan_w": 1234.0, "ratio": 0.99},
               "saved_vs_even_s": 123.4, "saved_vs_gradient_rule_s": 12.3}
    study = {"missed_targets": {"sd_fraction": 0.02, "p5_s": 35000.0, "p95_s": 37000.0, "stretch_m": [0.0, b[1]],
                                "stretch_median_s": 3700.0}}  # a fourth line in the title, a longer note
    fig = race_plan_page(course, plan, summary, study, "A Rider", "a course", "calm", {},
                         ["a-very-long-name-of-a-rider.workout.fit", "a-very-long-name-of-a-rider.course.fit"])
    fig.canvas.draw()  # the cells' texts are placed when drawn
    renderer = fig.canvas.get_renderer()
    # The title's four lines ran into the map's title, and ten lines of notes into the profile's.
    title = fig._suptitle.get_window_extent(renderer)
    for ax in fig.axes:
        assert not title.overlaps(ax.title.get_window_extent(renderer)) or not ax.title.get_text()
        for note in ax.texts:
            if note.get_text().startswith("length"):
                assert note.get_window_extent(renderer).y0 >= ax.get_window_extent(renderer).y0 - 0.5
                assert note.get_fontsize() >= 7.5, note.get_fontsize()
    tables = [t for ax in fig.axes for t in ax.tables]
    assert len(tables) == (1 if segments <= ONE_COLUMN_MAX_ROWS else 2)
    cells = [c for t in tables for c in t.get_celld().values()]
    assert len(cells) == len(TABLE_HEADER) * (segments + len(tables))
    for cell in cells:
        box, text = cell.get_window_extent(renderer), cell.get_text().get_window_extent(renderer)
        assert text.x0 >= box.x0 and text.x1 <= box.x1, (cell.get_text().get_text(), text.width, box.width)
    assert min(t[r, 0].get_text().get_fontsize() for t in tables for r in range(1, segments // len(tables))) >= 8.0
    # One size a column: a long text shrinks its column, not itself alone (4.4 pt beside 12 pt),
    # but for a few texts that would take their column below TABLE_FONT_MIN_PT (at 60 rows the
    # splits "1:45:45.8 ▲top"): those shrink alone, at most a quarter of the column; where more
    # would (the kilometres of three digits), the column has one size.
    for t in tables:
        for c in range(len(TABLE_HEADER)):
            sizes = [round(cell.get_text().get_fontsize(), 6) for (r, cc), cell in t.get_celld().items() if cc == c]
            readable = {s for s in sizes if s >= TABLE_FONT_MIN_PT}
            assert len(readable) <= 1, (c, readable)
            if len(set(sizes)) > 1:
                assert len(readable) == 1 and sum(s < TABLE_FONT_MIN_PT for s in sizes) <= len(sizes) // 4, (c, sizes)
    page = fig.bbox
    for artist in fig.findobj(plt.Text):
        if artist.get_visible() and artist.get_text().strip():
            box = artist.get_window_extent(renderer)
            assert page.x0 <= box.x0 and box.x1 <= page.x1 and page.y0 <= box.y0 and box.y1 <= page.y1, \
                (artist.get_text(), box, page)
    said = [c.get_text().get_text() for c in cells]
    assert sum("1000 last 999 m" in t for t in said) == (segments + 1) // 2
    assert sum(re.fullmatch(r"1234, 1000 from km \d+\.\d", t) is not None for t in said) == segments // 2
    plots.save(fig, tmp_path / "page", formats=("pdf",), tight=False)
    box = re.search(rb"/MediaBox \[ 0 0 ([\d.]+) ([\d.]+) \]", (tmp_path / "page.pdf").read_bytes())
    # A4 is 210 x 297 mm, 595.3 x 841.9 pt; the figure is given to 0.01 in (0.7 pt).
    assert float(box[1]) == pytest.approx(595.3, abs=0.8) and float(box[2]) == pytest.approx(841.9, abs=0.8)


def test_race_plan_page_gives_the_power_ridden_and_the_plans_own_climb_time():
    """The page's "mean power" was the targets' mean (483 W where Ganna rides 444 W on the
    Tokyo women's course: the tuck's 0 W and an empty rider's lower power left out), and its
    climb time the missed-targets study's median, unsaid. From a trace of 100 s at 400 W, 50 s
    coasting and 50 s at 300 W: 275 W, 366.7 W pedalling; the climb over segment 2 is its
    split difference, the study's median beside it."""
    import matplotlib.pyplot as plt
    from test_simulate import make_course

    from ttpace.outputs.race_plan_drawing import race_plan_page
    from ttpace.outputs.race_plan_sheet import mean_power_line

    plan = pd.DataFrame({"segment_id": [1, 2, 3], "start_m": [0.0, 1000.0, 2000.0], "end_m": [1000.0, 2000.0, 3000.0],
                         "power_w": [400.0, 350.0, 300.0], "split_time_s": [70.0, 150.0, 200.0],
                         "energy_end": [0.5, 0.3, 0.1]})
    trace = pd.DataFrame({"time_s": [100.0, 150.0, 200.0], "power_w": [400.0, 0.0, 300.0]})
    assert mean_power_line(plan, trace) == "mean power 275 W, 367 W pedalling"
    assert mean_power_line(plan) == f"mean target {(400 * 70 + 350 * 80 + 300 * 50) / 200:.0f} W"
    study = {"missed_targets": {"sd_fraction": 0.02, "p5_s": 201.0, "p95_s": 209.0, "stretch_m": [1000.0, 2000.0],
                                "stretch_median_s": 83.2, "exhausted_fraction": 0.683}}
    fig = race_plan_page(make_course(3000.0, lambda d: d / 100), plan, {"finish_time_s": 200.0}, study, "A",
                         "c", "calm", {}, trace=trace)
    said = " ".join(" ".join(t.get_text() for t in fig.findobj(plt.Text)).split())  # lines wrap on the page
    # The stretch rises 10 m (1 % over 1 km): under CLIMB_MIN_GAIN_M, so not called a climb.
    assert "stretch km 1.0-2.0: 1:20.0 as planned, 1:23.2 with targets missed (median)" in said
    assert "mean power 275 W" in said
    # The range (3:21.0 to 3:29.0) lies above the expected 3:20.0: the page says why, in plain words.
    assert "every missed target costs time: the plan already uses all your energy (68 % of the races with targets " \
           "missed ran out early)" in said
    plt.close(fig)
    # A range that holds the expected time needs no such word.
    study["missed_targets"]["p5_s"] = 199.0
    fig = race_plan_page(make_course(3000.0, lambda d: d / 100), plan, {"finish_time_s": 200.0}, study, "A",
                         "c", "calm", {}, trace=trace)
    assert "only cost time" not in " ".join(" ".join(t.get_text() for t in fig.findobj(plt.Text)).split())
    plt.close(fig)


def test_race_plan_of_too_many_segments_is_warned_of(caplog):
    """150 segments made every row 3.4 pt, with no word."""
    import logging

    import matplotlib.pyplot as plt
    from test_simulate import make_course

    from ttpace.outputs.race_plan_drawing import TABLE_FONT_MIN_PT, race_plan_page

    b = np.linspace(0.0, 75_000.0, 151)
    plan = pd.DataFrame({"segment_id": np.arange(1, 151), "start_m": b[:-1], "end_m": b[1:], "power_w": 300.0,
                         "split_time_s": np.linspace(20.0, 3000.0, 150), "energy_end": 0.5, "empty_at_m": np.nan})
    with caplog.at_level(logging.WARNING):
        fig = race_plan_page(make_course(75_000.0, lambda d: 100 + 0 * d), plan, {"finish_time_s": 3000.0}, None,
                             "A", "c", "calm", {})
    (table, _) = [t for ax in fig.axes for t in ax.tables]
    assert table[1, 0].get_text().get_fontsize() < TABLE_FONT_MIN_PT
    assert "150 segments make the table's rows" in caplog.text and "too small to read" in caplog.text
    plt.close(fig)


def test_one_long_text_shrinks_alone_below_a_readable_column(caplog):
    """A segment that empties and tucks on a two-column page ("476, 422 last 710 m, tuck 190 m",
    Ganna's Tokyo plan at 400 m segments) made the whole power column 5.0 pt, its 31 other rows
    too; a column held at 6 pt still stood below the other table's 7.8 pt. The long text
    shrinks alone, still within its cell, the rest of its column is as large as the other
    table's (the same texts: "1234"), and the warning names the text and its segment."""
    import logging

    import matplotlib.pyplot as plt
    from test_simulate import make_course

    from ttpace.outputs.race_plan_drawing import TABLE_FONT_MIN_PT, race_plan_page

    segments = 64
    b = np.linspace(0.0, 64_000.0, segments + 1)
    plan = pd.DataFrame({"segment_id": np.arange(1, segments + 1), "start_m": b[:-1], "end_m": b[1:],
                         "power_w": 1234.0, "split_time_s": np.linspace(60.0, 3600.0, segments),
                         "energy_end": 0.0, "empty_at_m": np.nan})
    plan.loc[49, "empty_at_m"] = b[50] - 400.0  # segment 50 (1 km): tucks 500 m, empties 400 m before its end
    end = np.arange(10.0, 64_000.0 + 1e-9, 10.0)
    tucked = (end > b[49]) & (end <= b[49] + 500.0)
    trace = pd.DataFrame({"distance_m": end, "time_s": end / 18.0, "power_w": np.where(tucked, 0.0, 1234.0),
                          "coasting_m": np.where(tucked, 10.0, 0.0)})
    summary = {"finish_time_s": 3600.0, "exhausted_power_w": 1000.0, "coasting_m": 500.0}
    with caplog.at_level(logging.WARNING):
        fig = race_plan_page(make_course(64_000.0, lambda d: 100 + 0 * d), plan, summary, None, "A", "c", "calm",
                             {}, trace=trace)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    (left, right) = [t for ax in fig.axes for t in ax.tables]
    long_text = "1234, 1000 last 400 m, tuck 500 m"
    column = {r: cell.get_text() for (r, c), cell in right.get_celld().items() if c == 3}
    (row,) = [r for r, text in column.items() if text.get_text() == long_text]
    others = {round(text.get_fontsize(), 6) for r, text in column.items() if r not in (0, row)}
    left_sizes = {round(cell.get_text().get_fontsize(), 6) for (r, c), cell in left.get_celld().items() if c == 3 and r}
    # 32 rows a column: the long page's rows hold 8 pt (under the 9 pt floor, which is warned of).
    assert len(others) == 1 and others == left_sizes and others.pop() >= 8.0
    assert column[row].get_fontsize() < TABLE_FONT_MIN_PT
    box, text = right[row, 3].get_window_extent(renderer), column[row].get_window_extent(renderer)
    assert box.x0 <= text.x0 and text.x1 <= box.x1
    assert f"1 of the table's texts shrank below {TABLE_FONT_MIN_PT:.0f} pt" in caplog.text
    assert "too small to read" in caplog.text
    assert f"the smallest segment 50's {long_text!r} at {column[row].get_fontsize():.1f} pt" in caplog.text
    # The rows themselves are under 9 pt at 32 a column: said too, in its own warning.
    assert f"64 segments make the table's rows {left_sizes.pop():.1f} pt" in caplog.text
    plt.close(fig)


def test_race_plan_title_names_the_course_and_weather_the_plan_was_made_for(tmp_path):
    """A course written to x.parquet and its plan to p.csv had the page read "A — x" and
    "planned for: p (calm, dry road)": the files' names, not the race's. The course keeps the
    name `ttpace course` gave it (the track's, or --name), the plan the --weather it was made
    with (none without one, or where --param changed its air or road); a summary whose weather
    is not a name is refused."""
    import matplotlib.pyplot as plt

    from ttpace.base.errors import InputError
    from ttpace.outputs.report import race_plan_figure

    course, plan = tmp_path / "x.parquet", tmp_path / "p.csv"
    assert cli(["course", str(REPO / "data/tracks/demo-park-loop.gpx"), "-o", str(course)]) == 0
    rider = tmp_path / "r.json"
    assert cli(["fit", str(REPO / "data/riders/ganna.mmp.csv"), "-o", str(rider)]) == 0
    card = str(REPO / "data/riders/ganna.yaml")
    titles = {}
    for case, extra in {None: [], "rain": ["--weather", "rain"],
                        "calm+wind": ["--weather", "calm", "--param", "wind_speed_mps=5"]}.items():
        assert cli(["optimize", "--course", str(course), "--rider", str(rider), "--rider-card", card, "-o", str(plan)]
                   + extra) == 0
        fig = race_plan_figure(course, plan)
        titles[case] = fig._suptitle.get_text()
        plt.close(fig)
    assert titles[None].splitlines()[0].endswith("— demo-park-loop")
    assert titles[None].splitlines()[-1] == "planned for: calm, dry road"
    assert titles["rain"].splitlines()[-1] == "planned for: rain (calm, wet road)"
    # A scenario changed by --param is not that scenario: "calm (wind 5 m/s ...)" said both.
    assert titles["calm+wind"].splitlines()[-1].startswith("planned for: wind 5 m/s")
    # The head unit's workout is named after the course too ("Filippo Ganna x").
    workout = tmp_path / "p.workout.fit"
    assert cli(["export", str(plan), "--course", str(course), "--format", "fit-workout", "-o", str(workout)]) == 0
    with fitdecode.FitReader(workout) as reader:
        (name,) = [m.get_value("wkt_name") for m in reader if m.frame_type == fitdecode.FIT_FRAME_DATA
                   and m.name == "workout"]
    assert name == "Filippo Ganna demo-park-loop"
    summary = json.loads(plan.with_suffix(".json").read_text())
    plan.with_suffix(".json").write_text(json.dumps({**summary, "weather": 3}))
    with pytest.raises(InputError, match="weather: must be null or the weather scenario's name, got 3"):
        race_plan_figure(course, plan)


def test_profile_power_labels_do_not_run_into_each_other():
    """64 segments on Tokyo (400 m) labelled every change of power over the profile, and the
    labels ran into "484484484". None overlaps another now, drawn, and each one names the
    power of the segment under it; the first segment is labelled."""
    import matplotlib.pyplot as plt
    from test_simulate import make_course

    from ttpace.outputs.race_plan_drawing import race_plan_page

    rng = np.random.default_rng(3)
    segments = 64
    b = np.linspace(0.0, 44_000.0, segments + 1)
    power_w = rng.choice([422.0, 483.4, 484.4, 545.0], size=segments)
    plan = pd.DataFrame({"segment_id": np.arange(1, segments + 1), "start_m": b[:-1], "end_m": b[1:],
                         "power_w": power_w, "split_time_s": np.linspace(50.0, 3400.0, segments),
                         "energy_end": 0.5, "empty_at_m": np.nan})
    fig = race_plan_page(make_course(44_000.0, lambda d: 100 + 30 * np.sin(d / 3000)), plan,
                         {"finish_time_s": 3400.0}, None, "A", "c", "calm", {})
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    labels = [t for ax in fig.axes if ax.get_ylabel() == "power [W]" for t in ax.texts]
    assert len(labels) >= 10
    boxes = [t.get_window_extent(renderer) for t in labels]
    for i in range(len(boxes)):
        for j in range(i):
            assert not boxes[i].overlaps(boxes[j]), (labels[i].get_text(), labels[j].get_text())
    for t in labels:
        x_km = t.get_position()[0]
        under = plan[(plan["start_m"] / 1000 < x_km) & (x_km < plan["end_m"] / 1000)]
        assert t.get_text() == f"{under['power_w'].iloc[0]:.0f}"
    assert labels[0].get_position()[0] == pytest.approx(b[1] / 2000)
    plt.close(fig)


def test_race_plan_marks_where_each_lap_starts():
    """On a lap course the profile marks each lap's start (a dashed line, "lap 2"), where the
    same targets start again; 6 km of two 3 km laps."""
    import matplotlib.pyplot as plt
    from test_laps import circuit

    from ttpace.outputs.race_plan_drawing import race_plan_page

    course = circuit(3000.0, 2, lambda d: 20 * np.sin(2 * np.pi * d / 3000))
    plan = pd.DataFrame({"segment_id": [1, 2, 3, 4], "start_m": [0.0, 1500.0, 3000.0, 4500.0],
                         "end_m": [1500.0, 3000.0, 4500.0, 6000.0], "power_w": [400.0, 350.0, 400.0, 350.0],
                         "split_time_s": [100.0, 190.0, 290.0, 380.0], "energy_end": [0.8, 0.6, 0.3, 0.0],
                         "empty_at_m": [np.nan] * 4})
    fig = race_plan_page(course, plan, {"finish_time_s": 380.0}, None, "A", "c", "calm", {})
    said = [t.get_text() for t in fig.findobj(plt.Text)]
    assert said.count(" lap 2") == 1 and " lap 3" not in said
    lines = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert [ln.get_xdata()[0] for ln in lines] == pytest.approx([3.0], abs=0.01)
    plt.close(fig)


def test_race_plan_sheet_says_the_plans_numbers():
    """The sheet's content, before any drawing (issue 31: the page computed and drew in one
    166-line function): a plan of three segments over a climb, with a missed-targets study,
    gives a title, notes, rows and power axis whose numbers are the plan's."""
    from test_simulate import make_course

    from ttpace.outputs.plots import race_clock
    from ttpace.outputs.race_plan_sheet import POWER_AXIS_MIN_HALF_SPAN, race_plan_sheet

    course = make_course(3000.0, lambda d: np.where(d < 2000, d * 0.02, 40.0 - (d - 2000) * 0.02))
    plan = pd.DataFrame({"segment_id": [1, 2, 3], "start_m": [0.0, 1000.0, 2000.0],
                         "end_m": [1000.0, 2000.0, 3000.0], "power_w": [420.0, 400.0, 300.0],
                         "split_time_s": [100.0, 205.0, 290.0], "energy_end": [0.6, 0.2, 0.05],
                         "empty_at_m": [np.nan, np.nan, np.nan]})
    summary = {"finish_time_s": 290.0, "saved_vs_even_s": 3.21, "saved_vs_gradient_rule_s": 1.0}
    study = {"missed_targets": {"sd_fraction": 0.02, "p5_s": 288.0, "p95_s": 295.0, "stretch_m": [0.0, 2000.0],
                                "stretch_median_s": 206.0}}
    sheet = race_plan_sheet(course, plan, summary, study, "A Rider", "a hill", "calm", {}, ["calm.workout.fit"])
    assert sheet.title.splitlines() == ["A Rider — a hill", f"expected {race_clock(290.0)}",
                                        f"if each target is missed by 2 % (sd): {race_clock(288.0)} to "
                                        f"{race_clock(295.0)} (5-95 %)", "planned for: calm, dry road"]
    assert sheet.title_lines == 4
    # Each number with its unit: energy_end 0.05 is 5 % of W' (it read "0.05").
    assert sheet.notes[:3] == [f"3.0 km at {3000 / 290 * 3.6:.1f} km/h on average",
                               f"mean target {np.average([420, 400, 300], weights=[100, 105, 85]):.0f} W",
                               "energy above CP left at the line: 5 % of W′"]
    assert "saves 3.2 s on even pacing, 1.0 s on a gradient rule" in sheet.notes
    assert "on the head unit: calm.workout.fit" in sheet.notes
    assert f"climb km 0.0-2.0: {race_clock(205.0)} as planned, {race_clock(206.0)} with targets missed (median)" \
        in sheet.notes
    # One row a segment: its number, kilometres, grade (40 m over 2 km up, 40 m over 1 km down:
    # +2.0, +2.0, -2.0 %), power, speed (1 km in 100, 105 and 85 s: 36.0, 34.3, 42.4 km/h) and
    # elapsed time; the climb's top (40 m, over CLIMB_MIN_GAIN_M) at segment 2's end.
    assert sheet.rows == [["1", "0.0–1.0", "+2.0 %", "420", "36.0", race_clock(100.0)],
                          ["2", "1.0–2.0", "+2.0 %", "400", "34.3", race_clock(205.0) + " ▲"],
                          ["3", "2.0–3.0", "-2.0 %", "300", "42.4", race_clock(290.0)]]
    assert sheet.table_header == ["seg", "km", "grade", "target W", "km/h", "elapsed"]
    assert (sheet.table_columns, sheet.rows_a_column, sheet.long_table) == (1, 3, False)
    half = max(0.5 * 120 * 1.15 + 6.0, POWER_AXIS_MIN_HALF_SPAN * plan["power_w"].mean())
    assert sheet.power_axis_w == pytest.approx((360.0 - half, 360.0 + half))
    assert sheet.lap_starts_m == [] and sheet.tuck_spans_m == []  # one lap, no trace: no tuck known
