"""The workflow's run planned by a tested function (issue 31): ttpace.pipeline.plan_run on small
configs, a course or two and a rider in tmp folders, without Snakemake."""

import json
import logging
import shutil

import pytest
from conftest import REPO

from ttpace.base.errors import InputError
from ttpace.pipeline import plan_run, wildcard_pattern


@pytest.fixture
def run_dir(tmp_path, monkeypatch):
    """A run's folders: one GPX course and one profile course, one rider (ganna), the shipped
    race days and priors; no reference data."""
    tracks, riders, data = tmp_path / "tracks", tmp_path / "riders", tmp_path / "data"
    for d in (tracks, riders, data):
        d.mkdir()
    shutil.copy(REPO / "data" / "tracks" / "demo-park-loop.gpx", tracks)
    (tracks / "flat.profile.csv").write_text("distance_m,elevation_m\n0,100\n1000,100\n2000,110\n3000,100\n")
    for f in ("ganna.yaml", "ganna.mmp.csv"):
        shutil.copy(REPO / "data" / "riders" / f, riders)
    for f in ("race-days.yaml", "input-priors.yaml"):
        shutil.copy(REPO / "data" / f, data)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def small_config(**changes):
    config = {"tracks_dirs": ["tracks"], "riders_dir": "riders", "shared_data": "no-shared-data",
              "weather": {"calm": {"wind_speed_mps": 0, "wind_from_deg": 0, "rain": False},
                          "windy": {"wind_speed_mps": 5, "wind_from_deg": 90, "rain": False}},
              "studies": {"convergence": {"rider": "ganna", "course": "none", "fallback_course": "demo-park-loop"}},
              "validation": {"race_days": "data/race-days.yaml", "priors": "data/input-priors.yaml"}}
    config.update(changes)
    return config


NO_SHARED = {}  # no $TTPACE_SHARED_DATA: the config's shared_data, absent here


def test_a_run_of_two_courses_and_a_rider_lists_every_target(run_dir):
    run = plan_run(small_config(), NO_SHARED)
    assert run.courses == ["demo-park-loop", "flat"] and run.riders == ["ganna"]
    assert run.course_files == {"demo-park-loop": "tracks/demo-park-loop.gpx", "flat": "tracks/flat.profile.csv"}
    assert list(run.weather) == ["calm", "windy"]
    # A profile course has no headings: no wind planned on it, no FIT course.
    assert run.weathers_for("demo-park-loop") == ["calm", "windy"] and run.weathers_for("flat") == ["calm"]
    assert run.plan_files() == [
        "results/plans/ganna/demo-park-loop/calm.csv", "results/plans/ganna/demo-park-loop/windy.csv",
        "results/plans/ganna/flat/calm.csv", "results/paper-plans/ganna/demo-park-loop/calm.csv",
        "results/paper-plans/ganna/demo-park-loop/windy.csv", "results/paper-plans/ganna/flat/calm.csv"]
    assert run.study_files() == [f"results/studies/ganna/{c}/{k}.json" for c in ("demo-park-loop", "flat")
                                 for k in ("wind-grid", "random-winds", "rain", "missed-targets")]
    assert run.export_files() == ["results/plans/ganna/demo-park-loop/calm.workout.fit",
                                  "results/plans/ganna/demo-park-loop/calm.course.fit",
                                  "results/plans/ganna/flat/calm.workout.fit"]
    assert run.race_plan_files() == ["results/report/race-plans/race-plan-ganna-demo-park-loop.png",
                                     "results/report/race-plans/race-plan-ganna-flat.png"]
    assert run.strategy_figures() == ["results/report/figures/strategy-demo-park-loop-calm.png",
                                      "results/report/figures/strategy-demo-park-loop-windy.png",
                                      "results/report/figures/strategy-flat-calm.png"]
    # The convergence study falls back to the course of the run.
    assert (run.convergence_course, run.convergence_rider) == ("demo-park-loop", "ganna")
    assert "results/report/tables/laps.md" in run.convergence_files()
    targets = run.all_targets()
    assert targets[0] == "results/courses/demo-park-loop.parquet" and targets[-1] == "results/report/index.html"
    assert "results/report/figures/course-flat-segments.svg" in targets
    assert set(run.table_targets()) <= set(targets) and set(run.figure_targets()) <= set(targets)
    # No reference data: no race day is validated, the race results are named but absent.
    assert run.validation_entries == [] and run.validation_cards == []
    assert run.race_results == "no-shared-data/results/race-results.csv"
    assert run.all_rider_cards == ["riders/ganna.yaml"] and run.rider_curve("ganna") == "riders/ganna.mmp.csv"


def test_settings_hand_each_job_only_what_it_reads(run_dir):
    run = plan_run(small_config(), NO_SHARED)
    plan = json.loads(run.settings("model", "optimizer", weather="windy", paper=True))
    assert set(plan) == {"model", "optimizer", "weather", "report"}
    assert plan["weather"] == {"windy": run.config["weather"]["windy"]}
    assert plan["model"]["fatigue"] == run.config["studies"]["fatigue"]  # the paper's plans
    assert json.loads(run.settings(study="rain")) == {"studies": {"seed": run.config["studies"]["seed"]}}
    assert list(json.loads(run.settings(study="convergence"))["studies"]) == ["convergence"]
    assert run.config["course"]["grid_step_m"] == 10  # every default resolved
    assert run.race_plan_weather == "calm"


def test_the_run_narrowed_by_courses_riders_and_weathers(run_dir):
    run = plan_run(small_config(courses=["flat"], weathers=["calm"]), NO_SHARED)
    assert run.courses == ["flat"] and list(run.weather) == ["calm"]
    # The convergence study's fallback course is not in the run: no convergence files.
    assert run.convergence_course == "demo-park-loop" and run.convergence_files() == []
    with pytest.raises(InputError, match=r"^config: courses: nowhere not found \(known: demo-park-loop, flat\)$"):
        plan_run(small_config(courses=["nowhere"]), NO_SHARED)
    with pytest.raises(InputError, match=r"^config: riders: x not found \(known: ganna\)$"):
        plan_run(small_config(riders=["x"]), NO_SHARED)


def test_the_reference_data_brings_the_convergence_and_validation_courses(run_dir):
    shared = run_dir / "shared"
    (shared / "courses").mkdir(parents=True)
    (shared / "courses" / "tokyo2020-men-itt.profile.csv").write_text("distance_m,elevation_m\n0,0\n3000,0\n")
    run = plan_run(small_config(studies={"convergence": {"rider": "ganna", "course": "tokyo2020-men-itt"}}),
                   {"TTPACE_SHARED_DATA": str(shared)})
    assert run.shared_data == str(shared)
    assert run.convergence_course == "tokyo2020-men-itt"
    # Gridded for the convergence study and the validation, but no course of the run's plans.
    assert run.course_files["tokyo2020-men-itt"] == str(shared / "courses" / "tokyo2020-men-itt.profile.csv")
    assert "tokyo2020-men-itt" not in run.courses
    assert run.validation_entries == ["tokyo2020-men-itt"] and run.validation_cards == ["riders/ganna.yaml"]
    assert run.validation_courses == ["tokyo2020-men-itt"] and run.validation_riders == ["ganna"]


@pytest.mark.parametrize("change, said", [
    ({"riders_dir": "data"}, "data: no rider card (NAME.yaml with NAME.mmp.csv beside it)"),
    ({"studies": {"convergence": {"rider": "nobody"}}}, "config: studies.convergence.rider: 'nobody' is not a rider"),
    ({"studies": {"convergence": {"course": "x", "fallback_course": "y"}}},
     "config: studies.convergence: neither course 'x' nor fallback_course 'y' is a course of tracks"),
    ({"validation": {"priors": "nope.yaml"}}, "config: validation.priors: nope.yaml: no such file"),
    ({"weathers": ["storm"]}, "config: weathers: storm not in weather (known: calm, windy)"),
    ({"model": {"overrides": {"mas_kg": 70}}}, "config: model.overrides"),
])
def test_a_slip_is_one_line_before_any_job(run_dir, change, said):
    with pytest.raises(InputError) as exc:
        plan_run(small_config(**change), NO_SHARED)
    assert str(exc.value).startswith(said) and "\n" not in str(exc.value)


def test_a_card_left_out_is_warned_of_and_a_bad_card_refused(run_dir, caplog):
    shutil.copy(REPO / "data" / "riders" / "dygert.yaml", run_dir / "riders" / "orphan.yaml")
    with caplog.at_level(logging.WARNING, logger="ttpace"):
        assert plan_run(small_config(), NO_SHARED).riders == ["ganna"]
    assert "orphan.yaml: left out of the run: no orphan.mmp.csv beside it" in caplog.text
    card = run_dir / "riders" / "ganna.yaml"
    card.write_text(card.read_text().replace("cda_m2:", "cda:"))
    with pytest.raises(InputError, match="ganna.yaml"):
        plan_run(small_config(), NO_SHARED)


def test_wildcard_patterns_match_exactly_the_names():
    assert wildcard_pattern(["a-b", "c.d"]) == r"a\-b|c\.d"
    assert wildcard_pattern([]) == "(?!)"


def test_validate_takes_the_files_the_rule_gives(tmp_path, monkeypatch, capsys):
    """The validation rule names each file its command reads (the courses, their segments, the
    fits and the cards), not folders; the command reads them where they are, and refuses files
    of two folders (it reads each race's file by name in one) in one line."""
    from ttpace.analysis import validation
    from ttpace.cli.main import main as cli

    got = {}

    def recorded(cfg, params, race_days, priors, results, courses_dir, fits_dir, riders_dir, races):
        got.update(courses=courses_dir, fits=fits_dir, riders=riders_dir, races=races)
        raise InputError("stop", "", "recorded")

    monkeypatch.setattr(validation, "run_configured", recorded)
    out = tmp_path / "out"
    common = ["validate", "--results", "", "--race-days", str(REPO / "data/race-days.yaml"), "--priors",
              str(REPO / "data/input-priors.yaml"), "--table", str(out / "v"), "--figure", str(out / "f"),
              "--tornado-dir", str(out), "--draws", str(out / "d.parquet"), "--races", "tokyo2020-men-itt"]
    files = ["--courses", "results/courses/a.parquet", "results/courses/b.parquet", "--segments",
             "results/courses/a.segments.csv", "results/courses/b.segments.csv", "--fits", "results/riders/ganna.json",
             "--rider-cards", str(REPO / "data/riders/ganna.yaml")]
    assert cli([*common, *files]) == 2 and "stop: recorded" in capsys.readouterr().err
    assert got == {"courses": "results/courses", "fits": "results/riders", "riders": str(REPO / "data/riders"),
                   "races": ["tokyo2020-men-itt"]}
    # No race validated (no reference data): empty lists, nothing to read.
    assert cli([*common, "--courses", "--segments", "--fits", "--rider-cards"]) == 2
    assert got["courses"] == got["fits"] == got["riders"] == "."
    capsys.readouterr()
    assert cli([*common, *files[:2], "elsewhere/c.parquet", *files[3:]]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--courses" in err and "files of 2 folders" in err
    assert cli([*common, *files[:4], "x/b.segments.csv", *files[6:]]) == 2
    assert "--segments: x/b.segments.csv: not beside the courses (results/courses)" in capsys.readouterr().err


def test_a_team_file_dropped_in_adds_its_plans_on_every_course(run_dir, caplog):
    """Team files are found like courses: each is planned on every course of the race-plan weather,
    and its roster's riders (a team-only rider of team.riders_dir too) are fitted for it."""
    teams, team_riders = run_dir / "teams", run_dir / "teams" / "riders"
    team_riders.mkdir(parents=True)
    for f in ("synthetic-rouleur-1.yaml", "synthetic-rouleur-1.mmp.csv"):
        shutil.copy(REPO / "data" / "teams" / "riders" / f, team_riders)
    (teams / "duo.yaml").write_text("name: Duo\nroster: [ganna, synthetic-rouleur-1, ganna2, x]\nsize: 4\n")
    with caplog.at_level(logging.WARNING, logger="ttpace"):  # a rider with no card: the team left out, said
        run = plan_run(small_config(team={"teams_dir": "teams", "riders_dir": "teams/riders"}), NO_SHARED)
    assert run.team_plan_files() == []
    assert "teams/duo.yaml: left out of the run: rider ganna2 has no card" in caplog.text
    (teams / "twice.yaml").write_text("name: T\nroster: [ganna, ganna, x, y]\nsize: 4\n")
    with pytest.raises(InputError, match="named twice"):  # a slip of the file itself stops the run in one line
        plan_run(small_config(team={"teams_dir": "teams", "riders_dir": "teams/riders"}), NO_SHARED)
    (teams / "twice.yaml").unlink()
    for f in ("ganna.yaml", "ganna.mmp.csv"):
        (run_dir / "riders" / f.replace("ganna", "ganna2")).write_bytes((run_dir / "riders" / f).read_bytes())
        (run_dir / "riders" / f.replace("ganna", "x")).write_bytes((run_dir / "riders" / f).read_bytes())
    run = plan_run(small_config(team={"teams_dir": "teams", "riders_dir": "teams/riders"}, riders=["ganna"]),
                   NO_SHARED)
    assert run.team_plan_files() == ["results/teams/duo/demo-park-loop", "results/teams/duo/flat"]
    assert set(run.team_plan_files()) <= set(run.all_targets())
    assert run.riders == ["ganna"] and sorted(run.fit_cards) == ["ganna", "ganna2", "synthetic-rouleur-1", "x"]
    assert run.rider_curve("synthetic-rouleur-1") == "teams/riders/synthetic-rouleur-1.mmp.csv"
    assert plan_run(small_config(), NO_SHARED).team_plan_files() == []  # no team folder: no team plans
    # team.courses narrows the team plans, their pages and studies (not the riders' plans) to its courses
    team = {"teams_dir": "teams", "riders_dir": "teams/riders", "courses": ["flat"]}
    narrowed = plan_run(small_config(team=team, riders=["ganna"]), NO_SHARED)
    assert narrowed.team_plan_files() == ["results/teams/duo/flat"]
    assert {f for f in narrowed.all_targets() if "team-" in f} == {
        "results/report/race-plans/team-plan-duo-flat.html", "results/report/figures/team-study-duo-flat.png",
        "results/report/tables/team-study-duo-flat.md"}
    assert narrowed.race_plan_courses() == ["demo-park-loop", "flat"]
    with pytest.raises(InputError, match="team.courses: nowhere is not a course of the run"):
        plan_run(small_config(team={**team, "courses": ["nowhere"]}, riders=["ganna"]), NO_SHARED)


def test_bound_courses_naming_a_course_not_in_the_run_is_refused(run_dir):
    with pytest.raises(InputError, match="bound.courses: nowhere is not a course of the run"):
        plan_run(small_config(bound={"courses": ["nowhere"]}), NO_SHARED)


def test_bound_weathers_naming_a_weather_not_in_the_run_is_refused(run_dir):
    with pytest.raises(InputError, match="bound.weathers: stormy is not a weather of the run"):
        plan_run(small_config(bound={"weathers": ["stormy"]}), NO_SHARED)


@pytest.mark.parametrize(("bound", "expected"), [
    ({"weathers": None}, {("demo-park-loop", "calm"), ("demo-park-loop", "windy"), ("flat", "calm")}),
    ({}, {("demo-park-loop", "calm"), ("flat", "calm")}),  # race-plan: the report's weather, calm
    ({"weathers": ["calm"]}, {("demo-park-loop", "calm"), ("flat", "calm")}),
    ({"weathers": ["windy"]}, {("demo-park-loop", "windy")}),
    ({"courses": ["flat"], "weathers": ["windy"]}, set()),
    ({"courses": ["demo-park-loop"], "weathers": ["calm", "windy"]},
     {("demo-park-loop", "calm"), ("demo-park-loop", "windy")}),
])
def test_the_plans_bounded_are_those_both_bound_courses_and_bound_weathers_name(run_dir, bound, expected):
    run = plan_run(small_config(bound=bound), NO_SHARED)
    got = {(c, w) for c in run.courses for w in run.weathers_for(c) if run.bounded(c, w)}
    assert got == expected
    assert not run.bounded("tokyo2020-men-itt", "calm")  # a course of no plan: never bounded


def test_the_bound_study_runs_where_its_rider_and_course_are_and_its_race_is_bounded(run_dir):
    study = {"rider": "ganna", "course": "demo-park-loop"}
    files = ["results/report/tables/bound-gap.md", "results/report/figures/bound-gap.png",
             "results/report/figures/bound-profile.png"]
    run = plan_run(small_config(bound={"study": study}), NO_SHARED)
    assert run.bound_study_files() == files and set(files) <= set(run.all_targets())
    assert run.bound_study_inputs()["bound"] == "results/bounds/ganna/demo-park-loop/calm.json"
    assert plan_run(small_config(), NO_SHARED).bound_study_files() == []  # demo-hilly-loop: not in the run
    assert plan_run(small_config(bound={"study": study, "weathers": ["windy"]}), NO_SHARED).bound_study_files() == []
    assert plan_run(small_config(bound={"study": study, "weathers": None}), NO_SHARED).bound_study_files() == files
    assert plan_run(small_config(bound={"study": {**study, "rider": "x"}}), NO_SHARED).bound_study_files() == []


def test_reading_the_workflow_imports_no_simulator():
    """Snakemake reads the workflow (common.smk: ttpace.pipeline) before any job and, on a cluster,
    again inside every job (the SLURM plugin starts one Snakemake per job of a group job): the
    simulator's numba, scipy and the figures' matplotlib cost a second there per job, so the run
    plan imports none of them. In a fresh interpreter, as a job starts."""
    import subprocess
    import sys

    heavy = ("numba", "scipy", "matplotlib", "ttpace.model.race_model", "ttpace.analysis.studies")
    code = ("import sys, ttpace.pipeline; "
            f"print(' '.join(m for m in {heavy!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"reading the workflow imports {out.stdout.strip()}"
