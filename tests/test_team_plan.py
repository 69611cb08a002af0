"""The team plan's new decisions: the lead power per stretch and the continuous refinement.

References: brute force over every order, pull split and stretch factor of a small problem (3
riders, 3 stretches); each rider's maximal mean power against his own fitted curve
(ttpace.planning.feasibility, which reads the curve, not the fatigue model the plan kept to).
"""

import json
import math

import numpy as np
import pandas as pd
import pytest
from test_team import _riders, fitted, hilly  # noqa: F401 (fixtures)

from ttpace.inputs.drafting import line_fractions, read_drafting
from ttpace.params.model_params import ModelParams
from ttpace.planning import team as T
from ttpace.planning import team_refine as R
from ttpace.planning.feasibility import hardest_effort, within_curve
from ttpace.planning.team_line import TeamLine

pytestmark = pytest.mark.xdist_group("team")


@pytest.fixture(scope="module")
def thirds(fitted, hilly):  # noqa: F811
    """Ganna, van der Poel and a synthetic rouleur on the 3 km test course cut in its three
    stretches (1 km flat, 1 km at 4 %, 1 km down at 4 %): the lead power may differ on each."""
    _, course, _ = hilly
    params = ModelParams()
    riders = _riders(fitted, ["ganna", "vanderpoel", "synthetic-rouleur-4"], params)
    line = TeamLine(course, riders, params, line_fractions(read_drafting()))
    end_m = float(line.cell_end_m[-1])
    stretches = pd.DataFrame({"segment_id": [1, 2, 3], "start_m": [0.0, 1000.0, 2000.0],
                              "end_m": [1000.0, 2000.0, end_m], "mean_grade": [0.0, 0.04, -0.04]})
    return line, T.LeadPower(line, stretches)


def test_the_lead_power_per_stretch_matches_brute_force(thirds):
    """Every order (6), pull split (300 or 700 m or the CP-proportional start's: 27) and factor
    on each stretch's lead power (1 or 1.15: 8), 1,296 decisions each at its best scale: the
    grid's descent reaches brute force's best, and a stretch is ridden harder than the shape
    says there. Drops are left out here (test_team's brute force has them) to keep brute force
    under half a minute. Tolerance 2e-4 of the time: each decision's scale is found to 1e-4 of
    itself (SCALE_TOLERANCE) from another first bracket in the descent than in brute force."""
    line, lead = thirds
    rules = T.Rules(counted=3, allow_drops=False)
    space = T.Space(pull_choices_m=(300.0, 700.0), drop_choices_m=(), shapes=(("speed", 0.0),),
                    stretch_choices=(1.0, 1.15))
    grid = T.optimise(line, lead, rules, space)
    brute = T.brute_force(line, lead, rules, space, extra_pull_m=grid.cp_proportional.decisions.pull_m)
    assert math.isfinite(brute.finish_time_s)
    assert grid.best.finish_time_s == pytest.approx(brute.finish_time_s, rel=2e-4)
    assert any(f != 1.0 for f in brute.decisions.stretch)  # the new decision matters here
    # the same decisions with every stretch at 1 (the first landing's only lead power) are slower
    flat = T.best_scale(line, lead, T.Decisions(brute.decisions.order, brute.decisions.pull_m,
                                                brute.decisions.drop_m, "speed", 0.0, (1.0,) * 3), rules)
    assert brute.finish_time_s < flat.finish_time_s


@pytest.fixture(scope="module")
def refined(thirds):
    line, lead = thirds
    rules = T.Rules(counted=2, allow_drops=True)
    space = T.Space(pull_choices_m=(300.0, 700.0), drop_choices_m=(1500.0,), shapes=(("speed", 0.0),),
                    stretch_choices=(1.0, 1.15))
    return line, lead, rules, R.plan(line, lead, rules, space)


def test_the_refined_plan_is_no_slower_and_every_rider_within_his_curve(refined):
    """The refinement only takes faster moves: no slower than the grid's best or either baseline.
    Each rider who stays in the line (a dropped rider up to his drop) is within his fitted curve
    at every duration, checked on his maximal mean power against the Omni-PD curve itself
    (within the simulator's error, as for every individual plan), not on the fatigue model's
    energy the search kept to."""
    line, _, rules, plan = refined
    best = plan.best
    assert best.finish_time_s <= plan.grid_best.finish_time_s
    assert best.finish_time_s <= min(plan.equal_pulls.finish_time_s, plan.cp_proportional.finish_time_s)
    assert T.margin(best.race, best.decisions) >= 0.0
    race = best.race
    for i, rider in enumerate(line.riders):
        last = int(np.flatnonzero(race.active[i])[-1])
        hard = hardest_effort(race.time_s[:last + 1], race.power_w[i, :last + 1], rider.fitted)
        assert within_curve(hard), (rider.name, hard)


def test_the_refinement_spends_the_energy_the_grid_left(refined):
    """On the grid the most tired rider sets the speed and the others finish with energy left;
    refined, the riders who pull end nearer empty: the largest energy left by a rider who pulls
    falls (to under 5 % here, from 15 % on the grid), and the plan is faster by more than the
    scale's tolerance can explain (1e-4 of the time)."""
    line, lead, rules, plan = refined
    grid = plan.grid_best
    if grid.race is None:
        grid = T.best_scale(line, lead, grid.decisions, rules, hint=grid.scale)

    def most_left(out):
        low = R.lowest_energy(out.race)
        return max(low[i] for i in out.decisions.order if out.decisions.pull_m[i] > 0)

    assert most_left(plan.best) < 0.05 < most_left(grid)
    assert plan.best.finish_time_s < grid.finish_time_s * (1 - 1e-3)


def test_continuous_moves_stay_in_their_bounds():
    d = T.Decisions((0, 1), (25.0, 500.0), (math.inf, 2900.0), "speed", 0.0, (1.55, 0.52))
    for cand in R.continuous_moves(d, 0.16, 3000.0):
        assert all(p >= R.MIN_PULL_M for p in cand.pull_m)
        assert all(R.STRETCH_RANGE[0] <= f <= R.STRETCH_RANGE[1] for f in cand.stretch)
        assert math.isinf(cand.drop_m[0]) and 0 < cand.drop_m[1] < 3000.0


# ------------------------------------------------------------------ bad input: one line, nothing written

KNOWN = ["ganna", "dygert", "vanderpoel", "synthetic-rouleur-1", "synthetic-rouleur-2"]


@pytest.mark.parametrize("body, where, problem", [
    ("name: t\nroster: [ganna, dygert\n", "", "YAML"),  # not YAML: a flow list never closed
    ("- ganna\n- dygert\n", "", "a team file is a mapping"),
    ("name: t\nroster: [ganna, dygert, vanderpoel, synthetic-rouleur-1]\nsize: 3\ncounted: 3\n", "key 'size'",
     "greater than or equal to 4"),
    ("name: t\nroster: [ganna, dygert, vanderpoel, synthetic-rouleur-1]\nsize: 4\nmust_finish: [nobody]\n",
     "key 'must_finish'", "'nobody' is not in the roster"),
    ("name: t\nroster: [ganna, dygert, vanderpoel, synthetic-rouleur-1]\nsize: 4\nmust_finish: [dygert, dygert]\n",
     "key 'must_finish'", "named twice"),
    ("name: t\nroster: [ganna, dygert, vanderpoel, synthetic-rouleur-1]\nsize: four\n", "key 'size'",
     "valid integer"),
])
def test_more_bad_team_files_are_one_line_naming_the_file(tmp_path, body, where, problem):
    """The bad inputs test_team does not try: a file that is not YAML or not a mapping, a size
    below 4, must_finish naming a rider off the roster or twice, a size that is not a number."""
    f = tmp_path / "team.yaml"
    f.write_text(body)
    from ttpace.base.errors import InputError
    from ttpace.inputs.team import read_team

    with pytest.raises(InputError) as err:
        read_team(f, KNOWN)
    msg = str(err.value)
    assert msg.startswith(f"{f}:") and where in msg and problem in msg and "\n" not in msg, msg


FOUR = "name: t\nroster: [ganna, vanderpoel, synthetic-rouleur-1, synthetic-rouleur-4]\nsize: 4\n"


@pytest.mark.parametrize("team_body, drafting_row, problem", [
    ("name: t\nroster: [ganna, nobody, vanderpoel, synthetic-rouleur-1]\nsize: 4\n", None, "'nobody' does not exist"),
    ("name: t\nroster: [ganna, vanderpoel, synthetic-rouleur-1]\nsize: 4\ncounted: 4\n", None, "fewer than counted"),
    ("name: t\nroster: [ganna, vanderpoel, synthetic-rouleur-1, synthetic-rouleur-4]\nsize: 5\n", None,
     "larger than the roster"),
    ("name: t\nroster: [ganna, ganna, vanderpoel, synthetic-rouleur-1]\nsize: 4\n", None, "named twice"),
    ("name: t\nroster: [ganna, vanderpoel\n", None, "YAML"),
    ("name: t\nroster: [ganna, vanderpoel, synthetic-rouleur-1, synthetic-rouleur-4]\ncaptain: ganna\n", None,
     "unknown key"),
    ("name: t\nroster: [ganna, vanderpoel, synthetic-rouleur-1, synthetic-rouleur-4]\nsize: 9\n", None,
     "less than or equal to 8"),
    ("name: t\nroster: [ganna, vanderpoel, synthetic-rouleur-1, synthetic-rouleur-4]\nsize: 4\n"
     "must_finish: [dygert]\n", None, "'dygert' is not in the roster"),
    (FOUR, "1.20", "drag_fraction"),  # a drafting table that is not a fraction
    (FOUR, "0", "drag_fraction"),
])
def test_ttpace_team_on_bad_input_says_one_line_and_writes_nothing(fitted, hilly, tmp_path, capsys,  # noqa: F811
                                                                    team_body, drafting_row, problem):
    """Each of the issue's bad inputs and those it forgot, through the command: exit 2, one line
    on stderr naming the file, no output folder and no temporary one left beside it."""
    from test_team import run

    from ttpace.inputs.drafting import DEFAULT_DRAFTING

    course_path, _, _ = hilly
    team = tmp_path / "team.yaml"
    team.write_text(team_body)
    argv = ["team", "--course", str(course_path), "--team", str(team), "--riders", str(fitted)]
    named = team
    if drafting_row is not None:  # the shipped table with one fraction broken (a line of 4, position 2)
        text = DEFAULT_DRAFTING.read_text().splitlines()
        i = next(k for k, line in enumerate(text) if line.startswith("0.15,nominal,4,2,"))
        parts = text[i].split(",")
        parts[4] = drafting_row
        text[i] = ",".join(parts)
        named = tmp_path / "drafting.csv"
        named.write_text("\n".join(text) + "\n")
        argv += ["--settings", json.dumps({"team": {"drafting": str(named)}})]
    out = tmp_path / "out" / "plan"
    assert run([*argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(named) in err[0] and problem in err[0], err
    assert not out.exists() and not (out.parent.exists() and any(out.parent.iterdir()))


def test_a_plan_that_fails_half_way_leaves_the_folder_as_it_was(tmp_path):
    """The output folder is written as a whole: an error after some files leaves no partial
    folder and an earlier plan's folder untouched."""
    from ttpace.planning.team_files import atomic_folder, check_team_folder

    out = tmp_path / "plan"
    out.mkdir()
    (out / "plan.json").write_text("old")
    with pytest.raises(RuntimeError), atomic_folder(out) as tmp:
        (tmp / "plan.csv").write_text("new")
        raise RuntimeError("the page failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan"] and (out / "plan.json").read_text() == "old"
    with atomic_folder(out) as tmp:
        (tmp / "plan.csv").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == ["plan.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan"]
    (out / "notes.txt").write_text("mine")  # a folder with other files is not the plan's to replace
    from ttpace.base.errors import InputError

    with pytest.raises(InputError, match="holds files that are not a team plan's"):
        check_team_folder(out)


def test_the_index_page_links_each_teams_plan_page(tmp_path):
    """results/report/index.html shows each team's page and links its PDF, table and summary,
    by paths relative to the report that exist."""
    from ttpace.outputs.index_page import team_plans_section

    report = tmp_path / "results" / "report"
    report.mkdir(parents=True)
    assert team_plans_section(report) == ([], [])  # no team planned: no section
    for team, course in (("demo-six", "tokyo"), ("demo-six", "flat"), ("duo", "flat")):
        folder = tmp_path / "results" / "teams" / team / course
        folder.mkdir(parents=True)
        for f in ("plan.png", "plan.pdf", "plan.csv", "plan.json"):
            (folder / f).write_text(f)
    md, body = team_plans_section(report)
    page = "\n".join(body)
    assert [line for line in md if line.startswith("### ")] == ["### demo-six on flat", "### demo-six on tokyo",
                                                                "### duo on flat"]
    for href in ("../teams/duo/flat/plan.pdf", "../teams/demo-six/tokyo/plan.png", "../teams/demo-six/flat/plan.json"):
        assert f'"{href}"' in page and (report / href).resolve().exists()


# ------------------------------------------------------------------ the report's team studies


def _fake_plan(folder, t, counted=4, allow_drops=True, gap=0.15, baselines=(0.0, 0.0)):
    folder.mkdir(parents=True)
    (folder / "plan.json").write_text(json.dumps({
        "finish_time_s": t, "counted": counted, "allow_drops": allow_drops, "drafting": {"gap_m": gap},
        "baselines": {"equal_pulls_s": baselines[0], "cp_proportional_s": baselines[1]}}))
    return folder


def test_the_team_study_table_is_each_case_against_the_plan(tmp_path):
    """The table's times are the plans' own, and each difference is that time minus the plan's
    (numbers chosen so that every row differs)."""
    from ttpace.outputs.team_study import study_figure, study_table

    plan = _fake_plan(tmp_path / "plan", 1500.0, baselines=(1600.5, 1580.25))
    variants = [_fake_plan(tmp_path / "no-drops", 1510.0, allow_drops=False),
                _fake_plan(tmp_path / "counted-3", 1490.5, counted=3),
                _fake_plan(tmp_path / "gap-low", 1495.0, gap=0.05), _fake_plan(tmp_path / "gap-high", 1530.0, gap=1.0)]
    table = study_table(plan, variants)
    assert list(table["case"]) == ["optimised plan", "equal pulls (baseline)", "CP-proportional pulls (baseline)",
                                   "no-drops", "counted-3", "gap-low", "gap-high"]
    assert list(table["finish_time_s"]) == [1500.0, 1600.5, 1580.25, 1510.0, 1490.5, 1495.0, 1530.0]
    assert list(table["vs_plan_s"]) == [0.0, 100.5, 80.25, 10.0, -9.5, -5.0, 30.0]
    assert "(0.05 m)" in table["what"].iloc[5] and "(1 m)" in table["what"].iloc[6]
    fig = study_figure(table, "t")
    assert len(fig.axes[0].patches) == 6  # a bar a case, the plan itself being the zero line
    from ttpace.base.errors import InputError

    with pytest.raises(InputError, match="not a team study's variant"):
        study_table(plan, [_fake_plan(tmp_path / "other", 1.0)])


def test_ttpace_team_counted_and_no_drops_replace_the_team_files(fitted, hilly, tmp_path, capsys):  # noqa: F811
    """--counted 3 --no-drops: the plan is timed on the third rider and nobody drops; a counted
    beyond the team's size is refused in one line before any work."""
    from test_team import run

    course_path, _, _ = hilly
    team = tmp_path / "four.yaml"
    team.write_text(FOUR)
    out = tmp_path / "out"
    base = ["team", "--course", str(course_path), "--team", str(team), "--riders", str(fitted),
            "--max-evaluations", "400"]
    assert run([*base, "--counted", "3", "--no-drops", "-o", str(out)]) == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["counted"] == 3 and plan["allow_drops"] is False
    assert all(r["dropped_at_m"] is None for r in plan["riders"])
    capsys.readouterr()
    assert run([*base, "--counted", "5", "-o", str(tmp_path / "no")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--counted" in err[0] and "size (4" in err[0] and not (tmp_path / "no").exists()
