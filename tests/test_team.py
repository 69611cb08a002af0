"""The team time trial: drafting table, team files, the line model, the plan and `ttpace team`.

References: the individual simulator (a line of one at fraction 1) and scipy's solve_ivp
(tests/reference.py); the closed-form steady-state power balance on a flat calm road; brute
force over every decision of small problems; the baselines raced in the same model.
"""

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import REPO
from reference import reference_race

from ttpace.base.errors import InputError
from ttpace.cli.main import main
from ttpace.inputs.course import read_course
from ttpace.inputs.drafting import line_fractions, read_drafting
from ttpace.inputs.rider import read_card, read_fitted
from ttpace.inputs.segments import read_segments
from ttpace.inputs.team import read_team
from ttpace.model import fatigue
from ttpace.model.race_model import RaceModel
from ttpace.params.model_params import ModelParams
from ttpace.planning import team as T
from ttpace.planning.team_line import Pull, TeamLine, energy_traces, line_rider

pytestmark = pytest.mark.xdist_group("team")

RIDERS = ["ganna", "vanderpoel", "synthetic-rouleur-1", "synthetic-rouleur-2", "synthetic-rouleur-3",
          "synthetic-rouleur-4"]


def rider_file(name, suffix):
    """A rider's card (.yaml) or curve (.mmp.csv): the demo team's synthetic riders are in data/teams/riders."""
    folder = REPO / "data/teams/riders" if name.startswith("synthetic") else REPO / "data/riders"
    return folder / f"{name}{suffix}"


def run(argv):
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """The demo team's riders fitted (`ttpace fit`) into a folder, each recording its card."""
    d = tmp_path_factory.mktemp("riders")
    for name in RIDERS:
        assert run(["fit", str(rider_file(name, ".mmp.csv")), "-o", str(d / f"{name}.json")]) == 0
    return d


def _profile_course(d: Path, name, points):
    prof = d / f"{name}.profile.csv"
    prof.write_text("distance_m,elevation_m\n" + "".join(f"{x},{y}\n" for x, y in points))
    out = d / f"{name}.parquet"
    assert run(["course", str(prof), "-o", str(out)]) == 0
    course, _ = read_course(out)
    return out, course, read_segments(out.with_suffix(".segments.csv"), course)


@pytest.fixture(scope="module")
def flat(tmp_path_factory):
    return _profile_course(tmp_path_factory.mktemp("flat"), "flat", [(0, 100), (20000, 100)])


@pytest.fixture(scope="module")
def hilly(tmp_path_factory):
    """3 km: 1 km flat, 1 km at 4 %, 1 km down at 4 %."""
    return _profile_course(tmp_path_factory.mktemp("hilly"), "hilly", [(0, 100), (1000, 100), (2000, 140),
                                                                        (3000, 100)])


def _riders(fitted, names, params):
    return [line_rider(n, read_fitted(fitted / f"{n}.json"), read_card(rider_file(n, ".yaml")), params)
            for n in names]


# ------------------------------------------------------------------ the drafting table


def test_the_shipped_drafting_table_is_complete_and_a_fraction():
    table = read_drafting()
    for gap in ("nominal", "range_low", "range_high"):
        f = line_fractions(table, gap)
        assert sorted(f) == list(range(1, 9))
        for n, fr in f.items():
            assert fr.size == n and np.all((fr > 0) & (fr <= 1))
            assert n == 1 or fr[0] < 1 and fr[1:].max() < fr[0]  # every follower drafts more than the front
    # a looser line drafts less, position by position (Blocken et al. 2018's figures)
    lo, nom, hi = (line_fractions(table, g)[6] for g in ("range_low", "nominal", "range_high"))
    assert np.all(lo <= nom) and np.all(nom <= hi)


@pytest.mark.parametrize("value, problem", [("0", "in (0, 1]"), ("1.2", "in (0, 1]"), ("-0.3", "in (0, 1]"),
                                            ("half", "must be a number"), ("nan", "must be finite")])
def test_a_drafting_table_that_is_not_a_fraction_is_refused_in_one_line(tmp_path, value, problem):
    text = (REPO / "data/drafting.csv").read_text().splitlines()
    i = next(k for k, line in enumerate(text) if line.startswith("0.15,nominal,4,2,"))
    cells = text[i].split(",")
    cells[4] = value
    text[i] = ",".join(cells)
    bad = tmp_path / "drafting.csv"
    bad.write_text("\n".join(text) + "\n")
    with pytest.raises(InputError) as err:
        read_drafting(bad)
    msg = str(err.value)
    assert str(bad) in msg and f"line {i + 1}" in msg and problem in msg and "\n" not in msg


def test_a_drafting_table_missing_a_position_is_refused(tmp_path):
    text = [x for x in (REPO / "data/drafting.csv").read_text().splitlines() if not x.startswith("1,range_high,5,3,")]
    bad = tmp_path / "drafting.csv"
    bad.write_text("\n".join(text) + "\n")
    with pytest.raises(InputError, match="a line of 5 riders needs positions 1 to 5"):
        read_drafting(bad)


# ------------------------------------------------------------------ team files


@pytest.mark.parametrize("body, place, problem", [
    ("name: t\nroster: [ganna, nobody, dygert, vanderpoel]\nsize: 4\n", "roster", "'nobody' does not exist"),
    ("name: t\nroster: [ganna, dygert, vanderpoel]\nsize: 4\ncounted: 4\n", "roster", "fewer than counted"),
    ("name: t\nroster: [ganna, dygert, vanderpoel, synthetic-rouleur-1]\nsize: 5\ncounted: 4\n", "size",
     "larger than the roster"),
    ("name: t\nroster: [ganna, dygert, ganna, vanderpoel]\nsize: 4\n", "roster", "'ganna' is named twice"),
    ("name: t\nroster: [ganna, dygert, vanderpoel, synthetic-rouleur-1, synthetic-rouleur-2]\nsize: 4\n"
     "counted: 5\n", "counted", "more than the riders who start"),
    ("name: t\nroster: [ganna, dygert, vanderpoel, synthetic-rouleur-1]\nsize: 4\nleader: ganna\n", "leader",
     "unknown key"),
    ("name: t\nroster: [ganna, dygert, vanderpoel, synthetic-rouleur-1]\nsize: 9\n", "size", "less than or equal"),
])
def test_a_bad_team_file_is_one_line_naming_the_file_and_problem(tmp_path, body, place, problem):
    f = tmp_path / "team.yaml"
    f.write_text(body)
    known = ["ganna", "dygert", "vanderpoel", "synthetic-rouleur-1", "synthetic-rouleur-2"]
    with pytest.raises(InputError) as err:
        read_team(f, known)
    msg = str(err.value)
    assert msg.startswith(f"{f}: key '{place}") and problem in msg and "\n" not in msg


def test_the_demo_team_reads_with_its_defaults():
    team = read_team(REPO / "data/teams/demo-six.yaml", RIDERS)
    assert (team.size, team.counted, team.allow_drops, team.must_finish) == (6, 4, True, ())
    assert set(team.roster) == set(RIDERS)
    for name in RIDERS:  # each rider's card says SYNTHETIC or the curve names its published sources
        card = rider_file(name, ".yaml").read_text()
        curve = rider_file(name, ".mmp.csv").read_text()
        assert "SYNTHETIC" in card if name.startswith("synthetic") else "http" in curve


# ------------------------------------------------------------------ the line model


def _one_pull_line(course, riders, params, fractions):
    line = TeamLine(course, riders, params, fractions)
    pulls = [Pull(0, line.n_cells, 0, tuple(range(len(riders))))]
    return line, pulls


def test_a_line_of_one_at_fraction_one_is_the_individual_simulator(fitted, hilly):
    """The same kernel over the same cells: the line's time is the individual model's to 1e-9 s
    (only where segments end differs, which changes no step), and within solve_ivp's 1e-3 (the
    simulator's bound against it, tests/test_simulate.py)."""
    _, course, segments = hilly
    params = ModelParams()
    riders = _riders(fitted, ["ganna"], params)
    line, pulls = _one_pull_line(course, riders, params, {1: np.array([1.0])})
    race = line.race(pulls, np.full(line.n_cells, 420.0))
    model = RaceModel(course, segments, riders[0].fitted, params, riders[0].card)
    alone = model.simulate(np.full((1, model.n_segments), 420.0))
    assert race.finish_time_s == pytest.approx(float(alone.finish_time_s[0]), abs=1e-9)
    t_ref, _, e_ref = reference_race(course, segments, riders[0].fitted, params, np.full(len(segments), 420.0),
                                     riders[0].card)
    assert race.finish_time_s == pytest.approx(t_ref, rel=1e-3)
    # His energy, integrated by the line on the kernel's trace, is the kernel's own to 1e-4
    # (the 1 W rate table and the cell's mean power against the kernel's steps).
    assert race.energy[0, -1] == pytest.approx(float(alone.end_energy[0]), abs=1e-4)
    assert race.energy[0, -1] == pytest.approx(e_ref, abs=1e-3)


def test_follower_power_is_the_closed_form_at_steady_speed(fitted, flat):
    """Flat calm road, steady speed: P = (m g C_rr + ½ ρ CdA f v²) v / η for each follower, his
    own mass, CdA and C_rr and his position's fraction. The line's speed after 20 km at
    constant power changes by under 1e-6 m/s a cell, so the kinetic term is below 1e-5 of it."""
    _, course, _ = flat
    params = ModelParams()
    riders = _riders(fitted, ["ganna", "synthetic-rouleur-4", "vanderpoel"], params)
    fractions = {3: np.array([0.98, 0.62, 0.5])}
    line, pulls = _one_pull_line(course, riders, params, fractions)
    race = line.race(pulls, np.full(line.n_cells, 450.0))
    v = race.speed_mps[-1]
    assert abs(race.speed_mps[-1] - race.speed_mps[-2]) < 1e-6
    rho = line._half_rho[-1] * 2
    for pos, r in enumerate(riders[1:], start=1):
        res = r.resolved
        expect = (res.moving_mass_kg * params.g_mps2 * res.crr + 0.5 * rho * res.cda_m2 * fractions[3][pos] * v * v) \
            * v / res.drivetrain_efficiency
        assert race.power_w[pos, -1] == pytest.approx(expect, rel=1e-5)
    assert race.power_w[0, -1] == pytest.approx(450.0, rel=1e-9)  # the leader rides the kernel's power


def test_a_follower_like_the_leader_rides_the_leaders_power_while_accelerating(fitted, hilly):
    """The follower's power balance on the simulator's trace against the simulator's own power:
    a follower with the leader's card and fraction needs what the leader rides, while the line
    accelerates and climbs. To 4e-3 in a cell after the first 100 m, and 5e-4 in the work over
    the whole race: the kernel's steps keep the energy balance to their truncation error only
    (its times are within 4.2e-4 of solve_ivp's), most where the acceleration changes fastest
    (the standing start, the crest: 2.6e-3 measured there), and Simpson's drag over the cell is
    second order in the cell's change of speed."""
    _, course, _ = hilly
    params = ModelParams()
    riders = _riders(fitted, ["ganna", "ganna"], params)
    line, pulls = _one_pull_line(course, riders, params, {2: np.array([0.9, 0.9])})
    race = line.race(pulls, np.full(line.n_cells, 430.0))
    # cells the leader pedalled throughout (not coasting above the top pedalling speed on the descent)
    pedalling = (line.cell_start_m >= 100) & np.isclose(race.power_w[0], 430.0, rtol=1e-9)
    assert pedalling.sum() > 0.5 * line.n_cells
    np.testing.assert_allclose(race.power_w[1, pedalling], race.power_w[0, pedalling], rtol=4e-3)
    dt = np.diff(race.time_s, prepend=0.0)[pedalling]
    assert np.sum(race.power_w[1, pedalling] * dt) == pytest.approx(np.sum(race.power_w[0, pedalling] * dt),
                                                                     rel=5e-4)


def test_energy_traces_are_the_closed_form_of_the_fatigue_model(fitted):
    """The compiled cell-by-cell energy with tabulated rates against fatigue.energy_after (the
    same closed form, rates computed directly): within 1e-5 (the 1 W table's interpolation)."""
    params = ModelParams()
    riders = _riders(fitted, ["ganna", "synthetic-rouleur-3"], params)
    rng = np.random.default_rng(3)
    power = rng.uniform(0, 700, size=(2, 400))
    dt = rng.uniform(0.3, 1.5, size=400)
    got = energy_traces(riders, power, dt, np.ones((2, 400), bool))
    for i, r in enumerate(riders):
        final, _ = fatigue.energy_after(power[i], dt, r.fitted, "curve")
        assert got[i, -1] == pytest.approx(float(final[0]), abs=1e-5)


def test_a_change_of_lead_costs_the_rider_who_swings_off(fitted, flat):
    params = ModelParams()
    _, course, _ = flat
    riders = _riders(fitted, ["ganna", "synthetic-rouleur-1", "synthetic-rouleur-2"], params)
    fr = line_fractions(read_drafting())
    costly = TeamLine(course, riders, params, fr, drift_back_mps=2.0)
    free = TeamLine(course, riders, params, fr, drift_back_mps=1e12)
    d = T.Decisions((0, 1, 2), (500.0,) * 3, (math.inf,) * 3, "power", 0.0)
    pulls = T.build_pulls(costly, d)
    a = costly.race(pulls, np.full(costly.n_cells, 450.0))
    b = free.race(pulls, np.full(costly.n_cells, 450.0))
    assert a.finish_time_s == b.finish_time_s  # the leader's power sets the speed: the same trace
    dt = np.diff(a.time_s, prepend=0.0)
    extra_j = np.sum((a.power_w - b.power_w) * dt)
    changes = sum(1 for x, y in zip(pulls, pulls[1:]) if x.leader != y.leader)
    # out of the draft for (3 - 1) x (1.85 + 0.15) / 2 = 2 s a change: (1 - f_back) of his drag for 2 s
    v = a.speed_mps[-1]
    rho = costly._half_rho[-1] * 2
    f = fr[3]
    per_change = np.mean([0.5 * rho * r.resolved.cda_m2 * (1 - f[2]) * v ** 3 / r.resolved.drivetrain_efficiency
                          for r in riders]) * 2.0
    assert extra_j / changes == pytest.approx(per_change, rel=0.02)  # riders' cards differ by 2 % in CdA


# ------------------------------------------------------------------ the plan


@pytest.fixture(scope="module")
def small(fitted, hilly):
    _, course, segments = hilly
    params = ModelParams()
    riders = _riders(fitted, ["ganna", "vanderpoel", "synthetic-rouleur-4"], params)
    line = TeamLine(course, riders, params, line_fractions(read_drafting()))
    lead = T.LeadPower(line, segments)
    rules = T.Rules(counted=2, allow_drops=True)
    space = T.Space(pull_choices_m=(300.0, 700.0), drop_choices_m=(1000.0, 2000.0),
                    shapes=(("speed", 0.0), ("power", 0.05)))
    return line, lead, rules, space


def test_the_best_scale_is_where_the_most_tired_rider_just_lasts(small):
    """Time falls and the margin falls as the scale rises (the bisection's premise), and the
    scale found is the highest allowed to its tolerance."""
    line, lead, rules, _ = small
    d = T.Decisions((0, 1, 2), (700.0, 300.0, 300.0), (math.inf,) * 3, "power", 0.0)
    out = T.best_scale(line, lead, d, rules)
    pulls = T.build_pulls(line, d)
    scales = out.scale * np.array([0.9, 0.97, 1.0, 1.01, 1.05])
    races = [line.race(pulls, lead.cells("power", 0.0, s)) for s in scales]
    times = [r.finish_time_s for r in races]
    margins = [T.margin(r, d) for r in races]
    assert np.all(np.diff(times) < 0) and np.all(np.diff(margins) < 0)
    assert margins[2] >= 0 > margins[3]


def test_the_optimiser_matches_brute_force_on_a_small_problem(small):
    """3 riders, the course's 2 stretches, pulls of 300 or 700 m or the CP-proportional start's
    (3 a rider), a drop at 1 or 2 km or none (at most one: 2 of 3 are counted), two lead-power
    shapes, every order: 6 x 27 x 7 x 2 decisions. The descent from the baselines reaches brute
    force's best. Tolerance 2e-4 of the time: each decision's scale is found to 1e-4 of itself
    (SCALE_TOLERANCE), from another first bracket in the descent (around the last scale) than
    in brute force, and the time moves by less than the scale does."""
    line, lead, rules, space = small
    plan = T.optimise(line, lead, rules, space)
    extra = plan.cp_proportional.decisions.pull_m  # the CP-proportional start's pulls are reachable too
    brute = T.brute_force(line, lead, rules, space, extra_pull_m=extra)
    assert math.isfinite(brute.finish_time_s)
    assert plan.best.finish_time_s == pytest.approx(brute.finish_time_s, rel=2e-4)
    # no slower than either baseline, which it started from
    assert plan.best.finish_time_s <= plan.equal_pulls.finish_time_s
    assert plan.best.finish_time_s <= plan.cp_proportional.finish_time_s


def test_drops_not_allowed_and_riders_who_must_finish_are_kept(small):
    line, lead, _, space = small
    no_drops = T.optimise(line, lead, T.Rules(counted=2, allow_drops=False), space)
    assert all(math.isinf(x) for x in no_drops.best.decisions.drop_m)
    keep = T.optimise(line, lead, T.Rules(counted=2, allow_drops=True, must_finish=(0, 1, 2)), space)
    assert all(math.isinf(x) for x in keep.best.decisions.drop_m)
    free = T.optimise(line, lead, T.Rules(counted=2, allow_drops=True), space)
    assert free.best.finish_time_s <= no_drops.best.finish_time_s + 1e-6  # more freedom is never slower


# ------------------------------------------------------------------ the command


def test_ttpace_team_writes_a_row_a_pull_and_the_plan_json(fitted, hilly, tmp_path):
    course_path, _, _ = hilly
    team = tmp_path / "four.yaml"
    team.write_text("name: Four\nroster: [ganna, vanderpoel, synthetic-rouleur-1, synthetic-rouleur-4]\n"
                    "size: 4\ncounted: 3\n")
    out = tmp_path / "out"
    assert run(["team", "--course", str(course_path), "--team", str(team), "--riders", str(fitted), "-o", str(out),
                "--max-rounds", "3"]) == 0
    plan = pd.read_csv(out / "plan.csv")
    summary = json.loads((out / "plan.json").read_text())
    names = ["ganna", "vanderpoel", "synthetic-rouleur-1", "synthetic-rouleur-4"]
    for col in ["start_m", "end_m", "leader", "lead_power_w", "speed_mps", *(f"power_w_{n}" for n in names),
                *(f"energy_{n}" for n in names)]:
        assert col in plan.columns
    assert plan["start_m"].iloc[0] == 0 and np.allclose(plan["start_m"].iloc[1:], plan["end_m"].iloc[:-1])
    assert summary["team"] == names and summary["counted"] == 3
    assert summary["finish_time_s"] <= min(summary["baselines"]["equal_pulls_s"],
                                           summary["baselines"]["cp_proportional_s"])
    finished = [r for r in summary["riders"] if r["finish_time_s"] is not None]
    assert len(finished) >= 3 and all(r["within_curve"] for r in summary["riders"])
    assert {"team", "course", "drafting"} <= {k.split(" ")[0] for k in summary["inputs"]}
    assert summary["change_of_lead"]["changes"] == int((plan["leader"] != plan["leader"].shift()).sum()) - 1
    # the one-page plan, as PNG and PDF
    assert (out / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "plan.pdf").read_bytes()[:4] == b"%PDF"
    from ttpace.outputs.team_sheet import pulls_of

    for name in names:  # the page's pulls of a rider cover exactly the rows he leads
        p = pulls_of(plan, name)
        led = plan[plan["leader"] == name]
        assert p["duration_s"].sum() == pytest.approx(led["duration_s"].sum(), rel=1e-9)
    # a FIT workout per rider (decoded by fitdecode, CRC checked): his pulls with a power target
    # at his power on the front, the rest open; the steps tile the course up to where he drops
    import fitdecode

    for rider in summary["riders"]:
        with fitdecode.FitReader(str(out / f"{rider['name']}.workout.fit"), check_crc=fitdecode.CrcCheck.RAISE) as f:
            steps = [{x.name: x.value for x in fr.fields} for fr in f
                     if fr.frame_type == fitdecode.FIT_FRAME_DATA and fr.name == "workout_step"]
        led = plan[plan["leader"] == rider["name"]]
        fronts = [x for x in steps if x["target_type"] == "power"]
        assert len(fronts) >= 1 if len(led) else not fronts
        for x in fronts:
            assert x["custom_target_power_low"] < x["custom_target_power_high"]
        total_m = sum(x["duration_distance"] for x in steps)
        end_m = rider["dropped_at_m"] or float(plan["end_m"].iloc[-1])
        assert total_m == pytest.approx(end_m, abs=0.05 * len(steps))  # whole centimetres a step


def test_a_bad_team_file_writes_nothing(fitted, hilly, tmp_path, capsys):
    course_path, _, _ = hilly
    team = tmp_path / "bad.yaml"
    team.write_text("name: Bad\nroster: [ganna, ganna, vanderpoel, synthetic-rouleur-1]\nsize: 4\n")
    out = tmp_path / "out"
    assert run(["team", "--course", str(course_path), "--team", str(team), "--riders", str(fitted),
                "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(team) in err[0] and "named twice" in err[0]
    assert not out.exists()


# ------------------------------------------------------------------ the roster screen


def test_the_bound_is_below_every_teams_plan_on_a_squad(fitted, hilly):
    """Every team of 4 from a squad of 6 (15 teams) planned: the lower bound of
    ttpace.planning.team_squad is below each team's planned time (it is a bound on any plan of
    the team), so the screen, which drops only teams whose bound is above a time found, never
    drops the best team."""
    from ttpace.planning import team_squad as S

    _, course, segments = hilly
    params = ModelParams()
    riders = {r.name: r for r in _riders(fitted, RIDERS, params)}
    fractions = line_fractions(read_drafting())
    space = T.Space((300.0, 700.0), (1500.0,), (("power", 0.0),))
    times, bounds = {}, {}
    for team in S.teams_of(RIDERS, 4, ()):
        line = TeamLine(course, [riders[n] for n in team], params, fractions)
        bounds[team] = S.lower_bound_s(line.riders, fractions, 3, S.course_terms(line), params.g_mps2,
                                       params.start_speed_mps)
        times[team] = T.optimise(line, T.LeadPower(line, segments), T.Rules(3, True), space,
                                 max_rounds=3).best.finish_time_s
    assert len(times) == 15
    assert all(bounds[t] < times[t] for t in times)
    planned, dropped = S.screen(list(times), bounds.get, lambda t: _Planned(times[t]))
    assert planned[0][0] == min(times, key=times.get) and len(planned) + dropped == 15


class _Planned:
    def __init__(self, t):
        self.best = T.Outcome(None, math.nan, t)


def test_the_screen_stops_where_the_next_bound_is_above_the_fourth_best_time():
    """Teams in order of their bound; planned until the next bound exceeds the 4th best time."""
    from ttpace.planning import team_squad as S

    bounds = {"a": 1.0, "b": 2.0, "c": 3.0, "d": 4.0, "e": 5.0, "f": 9.0, "g": 10.0}
    times = {"a": 8.0, "b": 6.0, "c": 7.0, "d": 8.5, "e": 5.5, "f": 20.0, "g": 4.0}
    planned, dropped = S.screen(list(bounds), bounds.get, lambda t: _Planned(times[t]))
    assert [p[0] for p in planned] == ["e", "b", "c", "a", "d"] and dropped == 2  # f's bound 9 > 8, the 4th best
    # "g" (time 4) was dropped by its bound 10: a bound above a time it does not have would be a
    # wrong bound, which the test above rules out for ttpace's; here the screen only does as told
    planned, dropped = S.screen(list(bounds), bounds.get, lambda t: _Planned(times[t]), screening=False)
    assert planned[0][0] == "g" and dropped == 0


def test_a_roster_larger_than_the_team_is_screened_and_reported(fitted, hilly, tmp_path):
    course_path, _, _ = hilly
    team = tmp_path / "squad.yaml"
    team.write_text("name: Squad\nroster: [ganna, vanderpoel, synthetic-rouleur-1, synthetic-rouleur-2, "
                    "synthetic-rouleur-4]\nsize: 4\ncounted: 3\nmust_finish: [vanderpoel]\n")
    out = tmp_path / "out"
    assert run(["team", "--course", str(course_path), "--team", str(team), "--riders", str(fitted), "-o", str(out),
                "--max-rounds", "2", "--settings", '{"team": {"squad_max_evaluations": 200}}']) == 0
    summary = json.loads((out / "plan.json").read_text())
    squad = summary["squad"]
    assert squad["teams"] == 4 and squad["planned"] + squad["dropped_by_bound"] == 4  # C(4, 3): vanderpoel stays
    assert all("vanderpoel" in t["team"] for t in squad["best"])
    assert summary["team"] == squad["best"][0]["team"]
    times = [t["finish_time_s"] for t in squad["best"]]
    assert times == sorted(times) and all(t["lower_bound_s"] < t["finish_time_s"] for t in squad["best"])
