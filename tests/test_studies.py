"""Each study on a small case against a direct computation."""

import numpy as np
import pandas as pd
import pytest
from test_optimize import TT, segments
from test_simulate import make_course

from ttpace.analysis import studies
from ttpace.model.race_model import RaceModel
from ttpace.params.model_params import ModelParams
from ttpace.planning.optimize import optimise, power_levels

COURSE = make_course(6000, lambda d: 25 * np.sin(d / 600), heading=lambda d: (d / 6000 * 360 * 1.5) % 360,
                     radius=lambda d: np.where(d % 1000 < 20, 15.0, np.inf))
SEGS = segments(6000, 5)


def model(**kw):
    return RaceModel(COURSE, SEGS, TT, ModelParams(mass_kg=75.0, **kw))


PLAN = np.array([450.0, 430.0, 470.0, 420.0, 440.0])


def test_wind_grid_calm_entries_equal_the_calm_race():
    m = model()
    grid = studies.wind_grid(m, PLAN, [0.0, 5.0], 8)
    calm_t = m.simulate(PLAN[None]).finish_time_s[0]
    assert (grid.loc[grid["wind_speed_mps"] == 0, "finish_time_s"] == calm_t).all()


def test_wind_grid_entry_equals_a_model_built_with_that_wind():
    grid = studies.wind_grid(model(), PLAN, [4.0, 9.0], 4)
    for _, row in grid.iterrows():
        direct = model(wind_speed_mps=row.wind_speed_mps, wind_from_deg=row.wind_from_deg).simulate(PLAN[None])
        # Two arithmetic paths to the same wind component (precomputed per cell, or projected per
        # strategy): they agree to rounding, 1e-12 relative.
        assert row.finish_time_s == pytest.approx(direct.finish_time_s[0], rel=1e-12)


def test_random_winds_are_uniform_and_each_race_is_right():
    rng = np.random.default_rng(11)
    df = studies.random_winds(model(), PLAN, 4000, rng)
    assert df["wind_speed_mps"].between(0, 10).all() and df["wind_from_deg"].between(0, 360).all()
    # Uniform on [0, 10]: mean 5 with a standard error of 10/sqrt(12·4000) = 0.046; 4 sigma.
    assert df["wind_speed_mps"].mean() == pytest.approx(5.0, abs=0.19)
    for i in (0, 1234, 3999):
        row = df.iloc[i]
        direct = model(wind_speed_mps=row.wind_speed_mps, wind_from_deg=row.wind_from_deg).simulate(PLAN[None])
        assert row.finish_time_s == pytest.approx(direct.finish_time_s[0], rel=1e-12)
    again = studies.random_winds(model(), PLAN, 4000, np.random.default_rng(11))
    pd.testing.assert_frame_equal(df, again)  # seeded: the same config gives the same study


def test_rain_table_diagonal_equals_the_optimised_times():
    levels = power_levels(TT["cp_w"], 6)
    dry_model, wet_model = model(), model(rain=True)
    dry = optimise(dry_model, "best", levels)
    wet = optimise(wet_model, "best", levels)
    table = studies.rain_table(lambda w: model(rain=w), {False: dry.power_w, True: wet.power_w})
    t = table.set_index(["planned_for", "raced_in"])["finish_time_s"]
    assert t["dry", "dry"] == dry.finish_time_s and t["rain", "rain"] == wet.finish_time_s
    # Each plan is the better one in the weather it was made for, and a wet road is slower.
    assert t["dry", "dry"] <= t["rain", "dry"] and t["rain", "rain"] <= t["dry", "rain"]
    assert t["dry", "rain"] > t["dry", "dry"]


def test_missed_targets_against_direct_races():
    m = model()
    stretch = (1200.0, 3600.0)
    zero = studies.missed_targets(m, PLAN, 5, 0.0, np.random.default_rng(1), stretch)
    assert (zero["finish_time_s"] == m.simulate(PLAN[None]).finish_time_s[0]).all()
    df = studies.missed_targets(m, PLAN, 200, 0.02, np.random.default_rng(2), stretch)
    noisy = PLAN[None, :] * (1 + np.random.default_rng(2).normal(0, 0.02, (200, PLAN.size)))
    direct = m.simulate(noisy[:3], splits=True)
    np.testing.assert_array_equal(df["finish_time_s"].to_numpy()[:3], direct.finish_time_s)
    # Stretch 1200..3600 m snaps to segment boundaries 1200 and 3600: segments 2 and 3.
    np.testing.assert_array_equal(df["stretch_time_s"].to_numpy()[:3],
                                  direct.split_times_s[:, 2] - direct.split_times_s[:, 0])
    # 2 % noise on every segment moves the time by well under 2 %.
    assert df["finish_time_s"].std() / df["finish_time_s"].mean() < 0.01


def test_longest_climb():
    segs = pd.DataFrame({"start_m": [0, 1000, 2000, 3000, 4000, 5000], "end_m": [1000, 2000, 3000, 4000, 5000, 6000],
                         "length_m": [1000] * 6, "mean_grade": [0.01, -0.02, 0.03, 0.05, -0.01, 0.02],
                         "elevation_start_m": [0, 10, -10, 20, 70, 60], "elevation_end_m": [10, -10, 20, 70, 60, 80]})
    assert studies.longest_climb(segs) == (2000.0, 4000.0)


def test_convergence_table():
    levels = power_levels(TT["cp_w"], 5)
    m = model()
    df = studies.convergence(m, levels, [3, 30], k=2, seed=4, repeats=2)
    assert list(df["method"]) == ["tree"] * 4 + ["best"] and list(df["n"]) == [3, 3, 30, 30, 0]
    # Each row is the simulator's time of the plan that optimiser makes with that n and
    # seed (repeat r uses seed + r); the simulator, not the optimiser, is the judge here.
    for _, row in df[df["method"] == "tree"].iterrows():
        plan = optimise(m, "tree", levels, n=int(row["n"]), k=2, seed=4 + int(row["repeat"]))
        assert row["finish_time_s"] == m.simulate(plan.power_w[None]).finish_time_s[0]
    best = optimise(m, "best", levels)
    assert df["finish_time_s"].iloc[-1] == m.simulate(best.power_w[None]).finish_time_s[0]
    assert df["gap_to_best_s"].iloc[-1] == 0.0
    assert (df["wall_time_s"] > 0).all()


def test_convergence_runs_at_each_n_gathered_are_the_run_at_every_n(park_and_ganna, tmp_path):
    """What a cluster does (workflow/rules/studies.smk): one job an n, then a gather. The rows
    are those of one run at every n, to the bit but the wall times (a repeat's seed is the
    study's seed plus the repeat, whatever the other n). An n in two parts, and a part of
    another seed, are refused in one line with nothing written."""
    from ttpace.cli.main import main as cli

    d = park_and_ganna

    def run(out, *ns, seed="7"):
        argv = ["step", "convergence", "--course", str(d / "park.parquet"), "--rider", str(d / "ganna.json"),
                "--ns", ",".join(ns), "--repeats", "2", "--k", "2", "--seed", seed, "--level-count", "4",
                "--name", "park", "-o", str(out)]
        assert cli(argv) == 0
        return out

    def gather(out, *parts):
        return cli(["step", "convergence-gather", "--parts", *map(str, parts), "--name", "park", "-o", str(out),
                    "--table", str(tmp_path / "t"), "--figure", str(tmp_path / "f")])

    one = pd.read_parquet(run(tmp_path / "one.parquet", "5", "20"))
    parts = [run(tmp_path / f"n{n}.parquet", n) for n in ("5", "20")]
    assert gather(tmp_path / "gathered.parquet", *parts) == 0
    gathered = pd.read_parquet(tmp_path / "gathered.parquet")
    assert list(gathered["n"]) == [5, 5, 20, 20, 0]
    pd.testing.assert_frame_equal(gathered.drop(columns="wall_time_s"), one.drop(columns="wall_time_s"))
    assert (tmp_path / "t.csv").exists() and (tmp_path / "f.png").exists()
    other_seed = run(tmp_path / "seed8.parquet", "50", seed="8")
    for bad in ((parts[0], parts[0]), (parts[0], other_seed)):
        assert gather(tmp_path / "bad.parquet", *bad) == 2
        assert not (tmp_path / "bad.parquet").exists()


def test_run_study_names_a_figure_that_plots_draws_with_the_configs_numbers():
    """The study, not the CLI, chooses its figure (plots comes later in the stages, so it is named here)."""
    import matplotlib

    matplotlib.use("Agg")
    from ttpace.outputs import plots
    from ttpace.params.config import StudiesConfig

    cfg = StudiesConfig(random_winds=37, missed_targets={"races": 23, "sd_fraction": 0.03, "stretch_m": [1200, 4800]})
    plans = {"calm": (PLAN, model().params)}
    for kind, draw, n in (("random-winds", "distributions", "37 random winds"),
                          ("missed-targets", "distributions", "23 races"), ("wind-grid", "wind_heatmaps", None)):
        out = studies.run_study(kind, lambda p: model(), plans, cfg, 5, name="rider-course")
        name, args = out["figure"]
        assert name == draw
        if n:  # the title carries the config's count, not a number written into the code
            assert n in args[2] and "rider-course" in args[2]
        fig = getattr(plots, name)(*args)
        assert fig.axes
    # Rain draws nothing.
    assert studies.run_study("rain", lambda p: model(), plans, cfg, 5)["figure"] is None


def test_missed_targets_of_one_plan_are_raced_in_its_own_weather():
    """The race-plan page's range came from a study that raced the calm plan in calm air, so a
    windy race day's page quoted another plan's range. A study of one plan races that plan in
    the weather it was made for: its races with no miss (sd 0) are the plan's own race in that
    wind, not the calm one; its summary carries the powers the page checks. Several plans
    (the paper's study) still race the calm one in calm air."""
    from dataclasses import replace

    from ttpace.params.config import StudiesConfig

    windy = replace(model().params, wind_speed_mps=6.0, wind_from_deg=90.0)
    windy_plan = PLAN * 1.01
    cfg = StudiesConfig(missed_targets={"races": 4, "sd_fraction": 0.0, "stretch_m": [1200, 4800]})

    def build(params):
        return RaceModel(COURSE, SEGS, TT, params)

    own = float(build(windy).simulate(windy_plan[None]).finish_time_s[0])
    in_calm = float(model().simulate(windy_plan[None]).finish_time_s[0])
    assert abs(own - in_calm) > 1.0  # the wind matters on this course: the test can tell them apart
    out = studies.run_study("missed-targets", build, {"windy": (windy_plan, windy)}, cfg, 5)
    assert out["table"]["finish_time_s"].tolist() == [own] * 4
    s = out["summary"]["missed_targets"]
    assert s["planned_s"] == own and s["plan"] == "windy" and s["power_w"] == windy_plan.tolist()
    assert out["summary"]["raced_in"] == {"wind_speed_mps": 6.0, "wind_from_deg": 90.0, "rain": False}
    both = studies.run_study("missed-targets", build, {"windy": (windy_plan, windy), "calm": (PLAN, model().params)},
                             cfg, 5)
    calm_t = float(model().simulate(PLAN[None]).finish_time_s[0])
    assert both["table"]["finish_time_s"].tolist() == [calm_t] * 4
    assert both["summary"]["missed_targets"]["plan"] == "calm"


def test_the_study_registry_names_each_kind_once_with_its_config_keys():
    """STUDIES is the one list of ``ttpace step study`` kinds (issue 31): the command's choices, the
    workflow's study targets and each job's settings come from it. Its order is that of the
    random streams (a kind inserted before another would change that one's draws), and every
    config key it names is a key of the studies section."""
    from ttpace.params.config import StudiesConfig
    from ttpace.params.study_kinds import CONVERGENCE_CONFIG_KEYS

    assert list(studies.STUDIES) == ["wind-grid", "random-winds", "rain", "missed-targets"]
    assert studies.KINDS == tuple(studies.STUDIES)
    for name, study in studies.STUDIES.items():
        assert study.name == name and study.description
        assert set(study.config_keys) <= set(StudiesConfig.model_fields), name
        assert study.table_suffix in (".parquet", ".csv")
    assert set(CONVERGENCE_CONFIG_KEYS) <= set(StudiesConfig.model_fields)
    assert [k for k, s in studies.STUDIES.items() if not s.draws_figure] == ["rain"]
    assert [k for k, s in studies.STUDIES.items() if s.needs_headings] == ["wind-grid", "random-winds"]
    # The streams: one per kind, from the seed, each kind's the same whatever else runs.
    draws = {k: studies.study_rng(7, k).uniform() for k in studies.STUDIES}
    assert len(set(draws.values())) == len(draws)
    assert draws["rain"] == np.random.default_rng(np.random.SeedSequence(7).spawn(4)[2]).uniform()
