"""The bound study (ttpace.analysis.bound_study, `ttpace step bound-study`): the discrete
plan's gap to the continuous bound as its segments and levels grow, on the demo park loop."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from ttpace.analysis.bound_study import equal_segments
from ttpace.cli.main import main as cli
from ttpace.inputs.course import read_course
from ttpace.inputs.segments import check_segments
from ttpace.planning.bound_gap import PLAN_BEATS_BOUND

#: The table's resolution: its CSV keeps 6 significant figures, 1e-3 s of a 700 s race (two
#: races of the same powers cell by cell, cut into segments differently, differ by far less),
#: and far below what one level's change on one segment moves (tenths of a second and more).
SAME_RACE_S = 1e-3
CARD = "data/riders/ganna.yaml"
#: One worker for the module: its fixture solves a bound (20-80 s), once.
pytestmark = pytest.mark.xdist_group("bound_study")


def test_equal_segments_tile_the_course_and_nest(park_and_ganna):
    course, _ = read_course(park_and_ganna / "park.parquet")
    d = course["distance_m"].to_numpy()
    cuts = {}
    for n in (1, 5, 10, 20):
        seg = equal_segments(course, n)
        check_segments(seg, "equal", course)  # the checks every segments file passes
        assert len(seg) == n and seg["start_m"].iloc[0] == 0 and seg["end_m"].iloc[-1] == d[-1]
        np.testing.assert_allclose(seg["length_m"], d[-1] / n, atol=float(np.diff(d).max()))  # within a cell
        cuts[n] = set(seg["end_m"])
    assert cuts[5] <= cuts[10] <= cuts[20]  # nested: a coarser plan is one of the finer problem's


@pytest.fixture(scope="module")
def study(park_and_ganna):
    d = park_and_ganna
    common = ["--course", str(d / "park.parquet"), "--rider", str(d / "ganna.json"), "--rider-card", CARD]
    assert cli(["bound", *common, "--grid-m", "200", "-o", str(d / "study-bound.csv")]) == 0
    assert cli(["optimize", *common, "-o", str(d / "study-plan.csv")]) == 0
    settings = json.dumps({"optimizer": {"levels": {"count": 9}},
                           "bound": {"study": {"segment_counts": [2, 4, 8], "level_counts": [3, 5, 9]}}})
    args = ["step", "bound-study", *common, "--bound", str(d / "study-bound.json"), "--plan",
            str(d / "study-plan.csv"), "--settings", settings, "--name", "test", "--table", str(d / "gap"),
            "--figure", str(d / "gap"), "--profile-figure", str(d / "profile")]
    return d, common, args


def test_the_study_is_monotone_where_the_problems_nest_and_never_beats_the_bound(study):
    d, common, args = study
    assert cli(args) == 0
    df = pd.read_csv(d / "gap.csv")
    bound_s = json.loads((d / "study-bound.json").read_text())["finish_time_s"]
    assert len(df) == 4 * (1 + 3)  # the course's own segments and three equal ones, each DP+refine and 3 DPs
    # A lower bound: no plan beats it beyond the discretisation the plans' own check allows.
    assert (df["finish_time_s"] >= bound_s * (1 - PLAN_BEATS_BOUND)).all()
    np.testing.assert_allclose(df["gap_to_bound_s"], df["finish_time_s"] - bound_s, atol=SAME_RACE_S)
    dp = df[df["optimiser"] == "dp"]
    # Exact DP on nested problems (3 in 5 in 9 levels; 2 in 4 in 8 equal segments): never slower.
    for _, rows in dp.groupby("segmentation"):
        assert np.all(np.diff(rows.sort_values("levels")["finish_time_s"]) <= SAME_RACE_S)
    equal = dp[dp["segmentation"] != "course"]
    for _, rows in equal.groupby("levels"):
        assert np.all(np.diff(rows.sort_values("segments")["finish_time_s"]) <= SAME_RACE_S)
    # The refinement starts from the DP at the configured 9 levels: never slower than it.
    for seg, rows in df.groupby("segmentation"):
        refined = rows[rows["optimiser"] == "dp+refine"]["finish_time_s"].item()
        assert refined <= rows[(rows["optimiser"] == "dp") & (rows["levels"] == 9)]["finish_time_s"].item() + \
            SAME_RACE_S, seg
    # The pipeline's own plan is the study's row on the course's segments.
    own = df[(df["optimiser"] == "dp+refine") & (df["segmentation"] == "course")]["finish_time_s"].item()
    plan = json.loads((d / "study-plan.json").read_text())
    plan_s = (plan.get("merged_targets") or {}).get("unmerged_finish_time_s", plan["finish_time_s"])
    # The same optimiser before the plan's targets were merged: it started from the DP at 10
    # levels, the study's at 9; 0.05 s is what the refinement leaves between the two starts.
    assert own == pytest.approx(plan_s, abs=0.05)
    for stem in ("gap", "profile"):
        assert (d / f"{stem}.png").stat().st_size > 10_000


def test_a_bound_of_another_race_is_refused_and_nothing_written(study, capsys):
    d, common, args = study
    other = [a.replace(str(d / "gap"), str(d / "bad")).replace(str(d / "profile"), str(d / "bad-profile"))
             for a in args]
    assert cli([*other, "--param", "cda_m2=0.3"]) == 2
    err = capsys.readouterr().err.strip()
    assert "study-bound.json" in err and "params.cda_m2" in err and len(err.splitlines()) == 1
    assert not list(d.glob("bad*"))
