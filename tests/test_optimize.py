"""Optimisers against brute force, and the properties any good plan has."""

import json

import numpy as np
import pandas as pd
import pytest
from test_simulate import make_course

from ttpace import physics as ph
from ttpace.cli import main as cli
from ttpace.optimize import brute_force, dynamic_programming, optimise, power_levels, refine, tree_search
from ttpace.simulate import RaceModel

TT = {"cp_w": 420.0, "w_prime_j": 22000.0, "pmax_w": 1200.0, "a_w": 25.0}
PUNCHEUR = {"cp_w": 380.0, "w_prime_j": 30000.0, "pmax_w": 1500.0, "a_w": 30.0}


def segments(length_m, n):
    b = np.linspace(0, length_m, n + 1)
    return pd.DataFrame({"segment_id": np.arange(1, n + 1), "start_m": b[:-1], "end_m": b[1:]})


SMALL = {  # 5 segments x 4 levels = 1,024 plans, few enough to race them all
    "hills-tt-calm": (make_course(5000, lambda d: 40 * np.sin(d / 800)), TT, {}),
    "climb-puncheur-wbal": (make_course(5000, lambda d: np.where(d < 2500, 0.0, 0.08 * (d - 2500))), PUNCHEUR,
                            dict(fatigue="wbal")),
    "flat-wind-tt": (make_course(5000, lambda d: 0 * d, heading=lambda d: np.where(d < 2500, 0.0, 180.0)), TT,
                     dict(wind_speed_mps=7, wind_from_deg=0)),
    "corners-rain-puncheur": (make_course(5000, lambda d: 10 * np.sin(d / 500),
                                          radius=lambda d: np.where(d % 700 < 20, 12.0, np.inf)), PUNCHEUR,
                              dict(rain=True)),
}


def small_model(name):
    course, rider, kw = SMALL[name]
    return RaceModel(course, segments(5000, 5), rider, ph.ModelParams(mass_kg=75.0, **kw)), rider


@pytest.mark.parametrize("name", sorted(SMALL))
def test_dp_finds_the_enumerated_optimum(name):
    model, rider = small_model(name)
    levels = power_levels(rider["cp_w"], 4, 0.9, 1.5)
    exact = brute_force(model, levels)
    dp = dynamic_programming(model, levels)
    # The same plan raced by the same simulator: equal to the last bit, not approximately.
    assert dp.finish_time_s == exact.finish_time_s
    assert dp.settings["boundaries_capped"] == 0
    refined = refine(model, dp)
    assert refined.finish_time_s <= exact.finish_time_s


@pytest.mark.parametrize("name", sorted(SMALL))
def test_tree_search_finds_it_with_n_large(name):
    """With n = 2000 completions of at most 4^4 = 256 kinds, each kind is drawn
    (a given one is missed with probability (255/256)^2000 = 4e-4), and k = 1 scores
    each level by its best completion: the search is then exhaustive."""
    model, rider = small_model(name)
    levels = power_levels(rider["cp_w"], 4, 0.9, 1.5)
    exact = brute_force(model, levels)
    tree = tree_search(model, levels, n=2000, k=1, rng=np.random.default_rng(5))
    assert tree.finish_time_s == exact.finish_time_s


def test_tree_search_small_n_is_worse_or_equal():
    model, rider = small_model("hills-tt-calm")
    levels = power_levels(rider["cp_w"], 4, 0.9, 1.5)
    exact = brute_force(model, levels)
    for seed in range(3):
        tree = tree_search(model, levels, n=5, k=3, rng=np.random.default_rng(seed))
        assert tree.finish_time_s >= exact.finish_time_s


def test_reported_time_is_the_simulators():
    model, rider = small_model("flat-wind-tt")
    for method in ("tree", "best"):
        plan = optimise(model, method, power_levels(rider["cp_w"], 6), n=50, k=5, seed=1)
        assert plan.finish_time_s == model.simulate(plan.power_w[None]).finish_time_s[0]


def _best(course, segs, rider, **kw):
    model = RaceModel(course, segs, rider, ph.ModelParams(mass_kg=75.0, **kw))
    plan = optimise(model, "best", power_levels(rider["cp_w"], 10))
    return model, plan


@pytest.mark.parametrize("fatigue", ["paper", "wbal"])
def test_flat_calm_optimum_is_even_power(fatigue):
    """On a flat calm road even power (after the start segment) is as good as the optimum.

    The landscape is flat there: plans that differ by 100 W on one segment differ by a few
    hundredths of a second, below the simulator's own error (2e-4 of the time, 0.3 s), so
    the test compares times, not powers: the best even plan within 0.01 % of the optimiser's,
    and the optimiser no slower than it.
    """
    course = make_course(20000, lambda d: 0 * d)
    segs = segments(20000, 8)
    model, plan = _best(course, segs, TT, fatigue=fatigue)
    even = np.repeat(np.linspace(0.95, 1.15, 401)[:, None] * TT["cp_w"], 8, axis=1)
    even[:, 0] = plan.power_w[0]
    t_even = model.simulate(even).finish_time_s.min()
    assert plan.finish_time_s <= t_even
    assert t_even / plan.finish_time_s - 1 < 1e-4


def test_more_power_on_climbs():
    course = make_course(12000, lambda d: 60 * np.sin(2 * np.pi * d / 6000))
    segs = segments(12000, 8)
    model, plan = _best(course, segs, TT)
    grade = np.diff(60 * np.sin(2 * np.pi * np.linspace(0, 12000, 9) / 6000)) / 1500
    up, down = plan.power_w[grade > 0.01], plan.power_w[grade < -0.01]
    assert up.mean() > down.mean() + 20


def test_more_power_into_headwind():
    course = make_course(12000, lambda d: 0 * d, heading=lambda d: np.where(d < 6000, 0.0, 180.0))
    segs = segments(12000, 6)
    model, plan = _best(course, segs, TT, wind_speed_mps=6, wind_from_deg=0)  # headwind going north
    assert plan.power_w[:3].mean() > plan.power_w[3:].mean() + 10


def test_plan_empties_the_tank():
    course = make_course(15000, lambda d: 30 * np.sin(d / 1500))
    model, plan = _best(course, segments(15000, 6), TT)
    res = model.simulate(plan.power_w[None])
    assert res.min_energy[0] < 0.02


def test_cli_writes_plan_and_summary(tmp_path, capsys):
    assert cli(["course", "data/tracks/demo-park-loop.gpx", "-o", str(tmp_path / "c.parquet")]) == 0
    assert cli(["fit", "data/riders/vanderpoel.mmp.csv", "-o", str(tmp_path / "r.json")]) == 0
    out = tmp_path / "plan.csv"
    args = ["optimize", "--course", str(tmp_path / "c.parquet"), "--rider", str(tmp_path / "r.json"),
            "--rider-card", "data/riders/vanderpoel.yaml", "--method", "tree", "--n", "30", "--k", "3",
            "--levels", "350,400,450,500", "--seed", "7", "-o", str(out)]
    assert cli(args) == 0
    plan = pd.read_csv(out)
    assert list(plan.columns) == ["segment_id", "start_m", "end_m", "power_w", "split_time_s", "energy_end",
                                  "empty_at_m"]
    emptied = plan["empty_at_m"].dropna()
    for seg_id, at in emptied.items():  # where the energy runs out lies inside that segment
        assert plan.loc[seg_id, "start_m"] <= at <= plan.loc[seg_id, "end_m"]
    summary = json.loads(out.with_suffix(".json").read_text())
    assert summary["finish_time_s"] == pytest.approx(plan["split_time_s"].iloc[-1])
    assert summary["seed"] == 7 and summary["settings"]["n"] == 30 and summary["levels_w"] == [350, 400, 450, 500]
    cp = json.loads((tmp_path / "r.json").read_text())["cp_w"]
    assert set(plan["power_w"].round(6)) <= {350, 400, 450, 500, round(cp, 6)}  # a level, or CP once empty
    # Same seed, same plan.
    out2 = tmp_path / "plan2.csv"
    assert cli(args[:-1] + [str(out2)]) == 0
    assert out.read_text() == out2.read_text()
    # The plan races to the same time through `ttpace simulate`.
    capsys.readouterr()
    assert cli(["simulate", "--course", str(tmp_path / "c.parquet"), "--rider", str(tmp_path / "r.json"),
                "--rider-card", "data/riders/vanderpoel.yaml", "--plan", str(out), "--json"]) == 0
    # The CSV keeps ten digits of each power: racing it gives back the reported time.
    assert json.loads(capsys.readouterr().out)["finish_time_s"] == pytest.approx(summary["finish_time_s"], rel=1e-9)


def test_cli_bad_levels(tmp_path, capsys):
    assert cli(["course", "data/tracks/demo-park-loop.gpx", "-o", str(tmp_path / "c.parquet")]) == 0
    assert cli(["fit", "data/riders/vanderpoel.mmp.csv", "-o", str(tmp_path / "r.json")]) == 0
    rc = cli(["optimize", "--course", str(tmp_path / "c.parquet"), "--rider", str(tmp_path / "r.json"),
              "--rider-card", "data/riders/vanderpoel.yaml", "--levels", "300,abc", "-o", str(tmp_path / "p.csv")])
    assert rc == 2 and "--levels" in capsys.readouterr().err and not (tmp_path / "p.csv").exists()


def test_plan_table_says_where_the_energy_runs_out():
    from ttpace.optimize import Plan, plan_table

    model, rider = small_model("hills-tt-calm")
    p = np.array([700.0, 700.0, 300.0, 420.0, 420.0])  # 700 W empties E within the first 2 km
    table = plan_table(model, Plan(p, 0.0, "hand", 0.0))
    trace = model.trace(p)
    first_empty = trace.loc[trace["energy"] <= 0, "distance_m"].iloc[0]
    row = table[table["empty_at_m"].notna()].iloc[0]
    assert row["empty_at_m"] == first_empty
    assert row["start_m"] <= first_empty <= row["end_m"]
    assert table["split_time_s"].iloc[-1] == model.simulate(p[None]).finish_time_s[0]
