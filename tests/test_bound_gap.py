"""A plan's gap to the continuous bound (`ttpace optimize --bound`): the bound's JSON of the
same race read and recorded, one of another race refused, and the gap against the plan's
own time and the bound's."""

import json

import numpy as np
import pytest

from ttpace.cli.main import main as cli

#: The bound's discretisation against the simulator's (ttpace.planning.bound.DISCRETISATION):
#: a real plan, raced by the simulator, may finish at most this fraction of its time under it.
DISCRETISATION = 1e-3


def _common(d):
    return ["--course", str(d / "park.parquet"), "--rider", str(d / "ganna.json"),
            "--rider-card", "data/riders/ganna.yaml", "--settings", "config.yaml", "--weather", "calm"]


@pytest.fixture(scope="module")
def park_bound(park_and_ganna):
    """The bound of the park loop, Ganna, calm, on a 50 m grid (its corners on their cells)."""
    out = park_and_ganna / "gap-bound.csv"
    assert cli(["bound", *_common(park_and_ganna), "--grid-m", "50", "-o", str(out)]) == 0
    return out.with_suffix(".json")


def test_the_plan_records_its_gap_to_the_bound(park_and_ganna, park_bound):
    out = park_and_ganna / "gap-plan.csv"
    assert cli(["optimize", *_common(park_and_ganna), "--bound", str(park_bound), "-o", str(out)]) == 0
    plan = json.loads(out.with_suffix(".json").read_text())
    bound = json.loads(park_bound.read_text())
    assert plan["bound_s"] == bound["finish_time_s"]
    assert plan["gap_to_bound_s"] == pytest.approx(plan["finish_time_s"] - bound["finish_time_s"], abs=1e-9)
    assert plan["gap_to_bound_pct"] == pytest.approx(100 * plan["gap_to_bound_s"] / plan["bound_s"], rel=1e-12)
    # The DP's plan is a plan the simulator races: the bound is below it, to its discretisation.
    assert plan["gap_to_bound_s"] >= -DISCRETISATION * plan["bound_s"]
    assert not plan["plan_beats_bound"]
    assert plan["bound"]["file"] == str(park_bound) and plan["bound"]["solver"]["status"] == "Solve_Succeeded"
    # The plans table carries it.
    from ttpace.planning.plan_tables import plans_summary_table

    plan_dir = park_and_ganna / "table" / "ganna" / "park"
    plan_dir.mkdir(parents=True, exist_ok=True)
    for suffix in (".csv", ".json", ".trace.parquet"):
        (plan_dir / f"calm{suffix}").write_bytes(out.with_suffix("").with_name(out.stem + suffix).read_bytes()
                                                 if suffix != ".csv" else out.read_bytes())
    row = plans_summary_table([plan_dir / "calm.csv"]).iloc[0]
    assert row["gap_to_bound_s"] == pytest.approx(plan["gap_to_bound_s"])


@pytest.mark.parametrize("more, place", [
    (["--param", "wind_speed_mps=4"], "params.wind_speed_mps"),  # another weather
    (["--param", "fatigue=wbal"], "params.fatigue"),  # another model
])
def test_a_bound_of_another_race_is_refused(park_and_ganna, park_bound, capsys, more, place):
    out = park_and_ganna / "gap-bad.csv"
    assert cli(["optimize", *_common(park_and_ganna), *more, "--bound", str(park_bound), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert str(park_bound) in err and place in err and len(err.splitlines()) == 1
    assert not out.exists() and not out.with_suffix(".json").exists()


def test_a_bound_of_another_rider_or_a_broken_file_is_refused(park_and_ganna, park_bound, tmp_path, capsys):
    other = tmp_path / "other.json"
    data = json.loads(park_bound.read_text())
    data["inputs"]["rider"]["sha256"] = "0" * 64
    other.write_text(json.dumps(data))
    broken = tmp_path / "broken.json"
    broken.write_text('{"finish_time_s": ')
    unsolved = tmp_path / "unsolved.json"
    unsolved.write_text(json.dumps({**data, "solver": {"status": "Maximum_Iterations_Exceeded", "success": False}}))
    for path, place in ((other, "inputs.rider"), (broken, "line 1"), (unsolved, "solver")):
        out = tmp_path / "plan.csv"
        assert cli(["optimize", *_common(park_and_ganna), "--bound", str(path), "-o", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert f"{path}: {place}" in err and len(err.splitlines()) == 1
        assert not out.exists()


def test_a_large_gap_refines_from_the_bounds_profile(park_and_ganna, park_bound):
    """The park loop's twenty corners leave the segment plan over 0.3 % above the bound: the
    optimiser refined from the bound's profile too, kept the faster plan, and said what it gained."""
    out = park_and_ganna / "gap-seeded.csv"
    assert cli(["optimize", *_common(park_and_ganna), "--bound", str(park_bound), "-o", str(out)]) == 0
    plan = json.loads(out.with_suffix(".json").read_text())
    assert plan["gap_to_bound_pct"] > 0.3
    seeded = plan["settings"]["seeded_from_bound"]
    # The optimiser's plan, before its targets were merged, is the faster of the two.
    optimised_s = plan["merged_targets"]["unmerged_finish_time_s"]
    assert optimised_s == pytest.approx(min(seeded["before_s"], seeded["refined_s"]), rel=1e-12)
    assert seeded["gained_s"] == pytest.approx(max(seeded["before_s"] - seeded["refined_s"], 0.0), abs=1e-12)
    assert seeded["refined_s"] <= seeded["seed_s"]  # refinement never returns a slower plan than its start


def test_segment_seed_is_the_time_weighted_mean_snapped_to_a_level():
    """Against a hand computation: two segments, three intervals; the middle interval's midpoint
    (150 m) is in segment 1 (0-200 m)."""
    import pandas as pd

    from ttpace.planning.bound_gap import segment_seed_w

    profile = pd.DataFrame({"start_m": [0.0, 100.0, 200.0], "end_m": [100.0, 200.0, 400.0],
                            "power_w": [500.0, 300.0, 410.0], "time_s": [10.0, 40.0, 60.0]})
    segments = pd.DataFrame({"segment_id": [1, 2], "start_m": [0.0, 200.0], "end_m": [200.0, 400.0]})
    # segment 1: (500 * 10 + 300 * 30) / 40 = 350 W -> the nearest level 340; segment 2: 410 -> 420
    got = segment_seed_w(profile, segments, [300.0, 340.0, 380.0, 420.0])
    np.testing.assert_array_equal(got, [340.0, 420.0])
