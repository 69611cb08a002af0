"""The team search's budget in races of the line, and the roster screen in chunks.

References: the search's own count of races (each best_scale call's, recorded as it is made);
the same search run again, in this process and in another; brute force over every team of a
made-up screen (sorted times); the one-job run of the same screen.
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO
from test_team import _riders, fitted, hilly, run  # noqa: F401 (fixtures)

from ttpace.inputs.drafting import line_fractions, read_drafting
from ttpace.params.model_params import ModelParams
from ttpace.planning import team as T
from ttpace.planning import team_refine as R
from ttpace.planning import team_squad as S
from ttpace.planning.team_line import TeamLine

pytestmark = pytest.mark.xdist_group("team")

THREE = ["ganna", "vanderpoel", "synthetic-rouleur-4"]
SQUAD = ("name: Squad\nroster: [ganna, vanderpoel, synthetic-rouleur-1, synthetic-rouleur-2, synthetic-rouleur-4]\n"
         "size: 4\ncounted: 3\n")


@pytest.fixture(scope="module")
def small(fitted, hilly):  # noqa: F811
    _, course, segments = hilly
    params = ModelParams()
    line = TeamLine(course, _riders(fitted, THREE, params), params, line_fractions(read_drafting()))
    space = T.Space(pull_choices_m=(300.0, 700.0), drop_choices_m=(1000.0, 2000.0),
                    shapes=(("speed", 0.0), ("power", 0.05)))
    return line, T.LeadPower(line, segments), T.Rules(counted=2, allow_drops=True), space


def test_the_same_plan_twice_is_the_same_decisions_and_times(small):
    """Exactly equal (no tolerance): the search is deterministic once it stops at a count of races."""
    line, lead, rules, space = small
    a = R.plan(line, lead, rules, space, max_evaluations=600)
    b = R.plan(line, lead, rules, space, max_evaluations=600)
    assert a.best.decisions == b.best.decisions and a.best.scale == b.best.scale
    assert a.best.finish_time_s == b.best.finish_time_s and a.evaluations == b.evaluations
    assert a.history == b.history and np.array_equal(a.best.race.time_s, b.best.race.time_s)


def test_the_budget_is_honoured(small, monkeypatch):
    """The search stops once it has raced max_evaluations times, at most one decision's races
    (the largest count one best_scale call made, recorded as the search makes them) past it, and
    says so; an unlimited search races more (so the budget bound); a cut search still starts from
    and keeps to faster moves than its baselines. (The grid's descents stop at half the budget;
    the refinement may then converge below it. A local search cut short may land a hair faster
    than the whole one, so no order between the two is asserted.)"""
    line, lead, rules, space = small
    free = R.plan(line, lead, rules, space)
    assert free.stopped_by is None
    calls = []
    real = T.best_scale

    def counted(*args, **kwargs):
        out = real(*args, **kwargs)
        calls.append(out.evaluations)
        return out

    monkeypatch.setattr(T, "best_scale", counted)
    for budget in (free.evaluations // 3, 2 * free.evaluations // 3):
        calls.clear()
        plan = R.plan(line, lead, rules, space, max_evaluations=budget)
        assert plan.stopped_by == "max_evaluations"
        assert plan.evaluations <= budget + max(calls)
        assert free.evaluations > plan.evaluations
        assert plan.best.finish_time_s <= min(plan.equal_pulls.finish_time_s, plan.cp_proportional.finish_time_s)


def _team(fitted, hilly, tmp_path, out, *extra, team_text="name: Four\nroster: [ganna, vanderpoel, "  # noqa: F811
          "synthetic-rouleur-1, synthetic-rouleur-4]\nsize: 4\ncounted: 3\n", settings=None):
    team = tmp_path / "team.yaml"
    team.write_text(team_text)
    settings = settings or {"team": {"max_evaluations": 300, "squad_max_evaluations": 150}}
    return ["--course", str(hilly[0]), "--team", str(team), "--riders", str(fitted), "--settings",
            json.dumps(settings), *extra, "-o", str(out)]


def _without_wall_times(obj):
    if isinstance(obj, dict):
        return {k: _without_wall_times(v) for k, v in obj.items() if "wall" not in k}
    return [_without_wall_times(v) for v in obj] if isinstance(obj, list) else obj


def test_a_team_plan_in_two_processes_is_byte_identical(fitted, hilly, tmp_path):  # noqa: F811
    """plan.csv byte for byte and plan.json but its wall time, from two separate processes."""
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        subprocess.run([sys.executable, "-m", "ttpace.cli.main", "team", *_team(fitted, hilly, tmp_path, out)],
                       check=True, cwd=REPO, capture_output=True)
    assert (outs[0] / "plan.csv").read_bytes() == (outs[1] / "plan.csv").read_bytes()
    a, b = (json.loads((o / "plan.json").read_text()) for o in outs)
    assert _without_wall_times(a) == _without_wall_times(b) and a["search"]["stopped_by"] == "max_evaluations"


def test_chunks_are_dealt_round_robin_in_order_of_the_bound():
    teams = [("a",), ("b",), ("c",), ("d",), ("e",)]
    bounds = {("a",): 5.0, ("b",): 1.0, ("c",): 3.0, ("d",): 1.0, ("e",): 2.0}
    # order by bound, ties in the teams' order: b, d, e, c, a
    assert S.chunks(teams, bounds, 2) == [[("b",), ("e",), ("a",)], [("d",), ("c",)]]
    assert S.chunks(teams, bounds, 7)[5:] == [[], []]  # more chunks than teams: some empty


class _Planned:
    def __init__(self, t):
        self.best = T.Outcome(None, math.nan, t)
        self.evaluations = 1


@pytest.mark.parametrize("seed", range(20))
def test_the_best_teams_gathered_over_chunks_are_those_of_every_team(seed):
    """Made-up screens with a valid bound (below each time, at random): the KEEP best gathered
    over any count of chunks are the KEEP best of all teams (brute force: every time, sorted),
    though each chunk drops teams by its own bound."""
    rng = np.random.default_rng(seed)
    teams = [(f"t{i:02d}",) for i in range(int(rng.integers(5, 30)))]
    times = {t: float(rng.uniform(100, 200)) for t in teams}
    bounds = {t: times[t] * float(rng.uniform(0.3, 1.0)) for t in teams}
    brute = sorted(teams, key=times.get)[:S.KEEP]
    for n in (1, 2, 3, 7):
        screened = [S.screen_chunk(c, bounds, lambda t: _Planned(times[t])) for c in S.chunks(teams, bounds, n)]
        best = S.gather(rows for rows, _ in screened)
        assert [tuple(r["team"]) for r in best[:S.KEEP]] == brute
        assert len(best) + sum(d for _, d in screened) == len(teams)


def test_the_chunked_screen_gives_the_one_job_plan(fitted, hilly, tmp_path):  # noqa: F811
    """Three chunk jobs gathered against one job: the same squad summary and plan (plan.csv byte
    for byte, plan.json but its wall time); one chunk against three: the same team, the same KEEP
    best with the same times and races (only the per-chunk counts differ), the same plan.csv."""
    settings = {"team": {"max_evaluations": 300, "squad_max_evaluations": 150, "squad_chunks": 3}}
    one = tmp_path / "one"
    assert run(["team", *_team(fitted, hilly, tmp_path, one, team_text=SQUAD, settings=settings)]) == 0
    parts = []
    for k in (1, 2, 3):
        part = tmp_path / f"part{k}.json"
        args = _team(fitted, hilly, tmp_path, part, "--chunk", f"{k}/3", team_text=SQUAD, settings=settings)
        assert run(["step", "team-squad-chunk", *args]) == 0
        parts.append(str(part))
    chunked = tmp_path / "chunked"
    assert run(["team", *_team(fitted, hilly, tmp_path, chunked, "--squad-parts", *parts, team_text=SQUAD,
                               settings=settings)]) == 0
    assert (one / "plan.csv").read_bytes() == (chunked / "plan.csv").read_bytes()
    a, b = (json.loads((o / "plan.json").read_text()) for o in (one, chunked))
    assert _without_wall_times(a) == _without_wall_times(b)
    squad = a["squad"]
    assert squad["teams"] == 5 and squad["chunks"] == 3 and [c["teams"] for c in squad["per_chunk"]] == [2, 2, 1]
    whole = tmp_path / "whole"
    settings["team"]["squad_chunks"] = 1
    assert run(["team", *_team(fitted, hilly, tmp_path, whole, team_text=SQUAD, settings=settings)]) == 0
    c = json.loads((whole / "plan.json").read_text())
    assert c["team"] == a["team"] and c["squad"]["best"] == squad["best"][:len(c["squad"]["best"])]
    assert (whole / "plan.csv").read_bytes() == (one / "plan.csv").read_bytes()


@pytest.fixture(scope="module")
def parts(fitted, hilly, tmp_path_factory):  # noqa: F811
    d = tmp_path_factory.mktemp("parts")
    settings = {"team": {"max_evaluations": 100, "squad_max_evaluations": 60, "squad_chunks": 2}}
    out = []
    for k in (1, 2):
        part = d / f"part{k}.json"
        assert run(["step", "team-squad-chunk", *_team(fitted, hilly, d, part, "--chunk", f"{k}/2", team_text=SQUAD,
                                                       settings=settings)]) == 0
        out.append(part)
    return d, settings, out


def _bad_parts(tmp_path, parts):
    d, _, (p1, p2) = parts
    other = json.loads(p1.read_text())
    other["key"] = "0" * 64
    (tmp_path / "other.json").write_text(json.dumps(other))
    three = json.loads(p2.read_text())
    three["chunks"] = 3
    (tmp_path / "three.json").write_text(json.dumps(three))
    (tmp_path / "broken.json").write_text('{"kind": "ttpace roster')
    (tmp_path / "plan.json").write_text('{"finish_time_s": 1}')
    row = json.loads(p2.read_text())
    row["planned"][0].pop("lower_bound_s")
    (tmp_path / "row.json").write_text(json.dumps(row))
    names = json.loads(p2.read_text())
    names["planned"][0]["team"] = "ganna"
    (tmp_path / "names.json").write_text(json.dumps(names))
    beyond = json.loads(p2.read_text())
    beyond["chunk"] = 5
    (tmp_path / "beyond.json").write_text(json.dumps(beyond))
    return [
        ([p1], str(p1), "chunk 2 of 2 is not among the parts"),
        ([p1, p1], str(p1), "chunk 1 of 2 is"),
        ([tmp_path / "other.json", p2], "other.json", "other inputs or settings"),
        ([p1, tmp_path / "three.json"], "three.json", "a chunk of 3"),
        ([tmp_path / "broken.json"], "broken.json", "not a roster screen's part"),
        ([tmp_path / "plan.json"], "plan.json", "not a roster screen's part"),
        ([tmp_path / "missing.json"], "missing.json", "No such file"),
        ([p1, tmp_path / "row.json"], "row.json: planned[0]", "needs team, finish_time_s, lower_bound_s"),
        ([p1, tmp_path / "names.json"], "names.json: planned[0].team", "a list of riders' names"),
        ([p1, tmp_path / "beyond.json"], "beyond.json: chunk", "chunk 5 of 2"),
    ]


def test_bad_squad_parts_are_one_line_and_write_nothing(fitted, hilly, parts, tmp_path, capsys):  # noqa: F811
    _, settings, _ = parts
    for given, named, problem in _bad_parts(tmp_path, parts):
        out = tmp_path / "out"
        args = _team(fitted, hilly, tmp_path, out, "--squad-parts", *map(str, given), team_text=SQUAD,
                     settings=settings)
        capsys.readouterr()
        assert run(["team", *args]) == 2, given
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and named in err[0] and problem in err[0], err
        assert not out.exists()


def test_parts_of_another_setting_or_for_a_team_of_its_size_are_refused(fitted, hilly, parts, tmp_path,  # noqa: F811
                                                                      capsys):
    _, settings, (p1, p2) = parts
    other = {"team": {**settings["team"], "squad_max_evaluations": 61}}
    out = tmp_path / "out"
    assert run(["team", *_team(fitted, hilly, tmp_path, out, "--squad-parts", str(p1), str(p2), team_text=SQUAD,
                               settings=other)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "part1.json" in err[0] and "other inputs or settings" in err[0] and not out.exists()
    assert run(["team", *_team(fitted, hilly, tmp_path, out, "--squad-parts", str(p1), str(p2))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--squad-parts" in err[0] and "not screened" in err[0] and not out.exists()


@pytest.mark.parametrize("chunk, problem", [("3/2", "K must be from 1 to N"), ("0/2", "K must be from 1 to N"),
                                            ("two", "expected K/N"), ("1/2/3", "expected K/N")])
def test_a_bad_chunk_is_one_line_and_writes_nothing(fitted, hilly, tmp_path, capsys, chunk, problem):  # noqa: F811
    out = tmp_path / "part.json"
    assert run(["step", "team-squad-chunk", *_team(fitted, hilly, tmp_path, out, "--chunk", chunk,
                                                   team_text=SQUAD)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--chunk" in err[0] and problem in err[0] and not out.exists()


def test_a_chunk_of_a_team_of_its_size_is_refused(fitted, hilly, tmp_path, capsys):  # noqa: F811
    out = tmp_path / "part.json"
    assert run(["step", "team-squad-chunk", *_team(fitted, hilly, tmp_path, out, "--chunk", "1/2")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "team.yaml" in err[0] and "no roster screen" in err[0] and not out.exists()
