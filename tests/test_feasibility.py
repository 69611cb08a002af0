"""The plan-vs-curve check: hand-built traces with known maximal mean powers, and real plans."""

import numpy as np
import pandas as pd
import pytest
from conftest import REPO
from test_simulate import make_course

from ttpace.inputs.course import build_course
from ttpace.inputs.rider import read_card, read_fitted
from ttpace.model.power_models import omni_pd_power
from ttpace.model.race_model import RaceModel
from ttpace.model.rider_fit import fit_rider
from ttpace.params.model_params import ModelParams
from ttpace.planning import feasibility as fz
from ttpace.planning.optimize import optimise

RIDER = {"cp_w": 440.0, "w_prime_j": 25000.0, "pmax_w": 1300.0, "a_w": 25.0}


def hand_built_trace(rng):
    """100 s at 500 W, 600 s at 300 W, 300 s at 400 W, in cells of 0.3-0.9 s that do not
    fall on whole seconds except at the block edges (where the trace must end a cell)."""
    edges = [0.0]
    for block_end in (100.0, 700.0, 1000.0):
        while edges[-1] + 0.9 < block_end:
            edges.append(edges[-1] + rng.uniform(0.3, 0.9))
        edges.append(block_end)
    t = np.array(edges[1:])
    mid = 0.5 * (t + np.array(edges[:-1]))
    p = np.where(mid < 100, 500.0, np.where(mid < 700, 300.0, 400.0))
    return t, p


def naive_mmp(t, p, durations):
    """Reference: power second by second (exact, the blocks start on whole seconds), every window tried."""
    per_second = np.array([p[np.searchsorted(t, k + 0.5)] for k in range(int(t[-1]))])
    return np.array([max(per_second[s:s + d].mean() for s in range(per_second.size - d + 1)) for d in durations])


def test_maximal_mean_power_of_a_hand_built_trace():
    t, p = hand_built_trace(np.random.default_rng(1))
    d, mmp = fz.maximal_mean_power(t, p)
    assert d[0] == 5 and d[-1] == 1000
    by_d = dict(zip(d.astype(int), mmp))
    # Worked out by hand: the 500 W block alone; the last 400 s (300 s at 400 W + 100 s at 300 W);
    # the whole trace (50 kJ + 180 kJ + 120 kJ over 1000 s). Tolerance: float rounding of the sums.
    assert by_d[100] == pytest.approx(500.0, rel=1e-12)
    assert by_d[400] == pytest.approx(375.0, rel=1e-12)
    assert by_d[1000] == pytest.approx(350.0, rel=1e-12)
    sample = np.array([5, 37, 100, 101, 250, 399, 400, 401, 699, 700, 850, 999, 1000])
    np.testing.assert_allclose([by_d[k] for k in sample], naive_mmp(t, p, sample), rtol=1e-12)


def test_hardest_effort_and_within_curve():
    # A trace at the curve's 4:10 power for exactly 250 s, then easy: the hardest effort is 4:10 at 100 %.
    t = np.arange(1, 1201, dtype=float)
    p_250 = float(omni_pd_power(250.0, **RIDER))
    p = np.where(t <= 250, p_250, 200.0)
    h = fz.hardest_effort(t, p, RIDER)
    assert h["duration_s"] == 250 and h["ratio"] == pytest.approx(1.0, rel=1e-12)
    assert h["plan_w"] == pytest.approx(p_250) and h["curve_w"] == pytest.approx(p_250)
    assert fz.within_curve(h)
    h_over = fz.hardest_effort(t, np.where(t <= 250, 1.02 * p_250, 200.0), RIDER)
    assert h_over["ratio"] == pytest.approx(1.02, rel=1e-9) and not fz.within_curve(h_over)


def test_a_race_shorter_than_five_seconds_has_its_hardest_effort_too():
    """A 21 m course raced in 4.6 s crashed the check (no 5-s window): its whole seconds count."""
    t = np.array([1.0, 2.0, 3.0, 4.0, 4.6])
    p = np.array([1000.0, 800.0, 900.0, 700.0, 600.0])
    h = fz.hardest_effort(t, p, RIDER)
    curve = omni_pd_power(np.arange(1.0, 5.0), **RIDER)
    # Reference: every window of 1-4 whole seconds from the start, by hand.
    best = [max(p[s:s + d].mean() for s in range(5 - d)) for d in range(1, 5)]
    k = int(np.argmax(np.array(best) / curve))
    assert h["duration_s"] == k + 1 and h["plan_w"] == pytest.approx(best[k], rel=1e-12)
    # Under a second: the race is its own hardest effort.
    h = fz.hardest_effort(np.array([0.4, 0.8]), np.array([900.0, 600.0]), RIDER)
    assert h["duration_s"] == 0.8 and h["plan_w"] == pytest.approx(750.0, rel=1e-12)


def test_simulator_error_bound_holds_for_efforts_raced_to_exhaustion():
    """Constant powers from 30 s to 50 min raced in the simulator with the curve model, on past
    exhaustion: the hardest effort of each is within SIMULATOR_ERROR of the curve (the kernel
    cuts its step just past where E reaches 0, so a rider may overshoot by a fraction of a step)."""
    course = make_course(60000, lambda d: 0 * d)
    segs = pd.DataFrame({"segment_id": [1], "start_m": [0.0], "end_m": [60000.0]})
    model = RaceModel(course, segs, RIDER, ModelParams(mass_kg=75.0, physics="paper"))
    worst = 0.0
    for t_curve in (30.0, 60.0, 240.0, 1200.0, 3000.0):
        tr = model.trace(np.array([float(omni_pd_power(t_curve, **RIDER))]))
        worst = max(worst, fz.hardest_effort(tr["time_s"], tr["power_w"], RIDER)["ratio"])
    # Below: the kernel's steps end where E reaches 0 to within its error estimate and the trace
    # is resampled on 1 s, so the effort falls short of the curve by a hair (6.4e-7 measured with
    # the adaptive kernel, at 50 min); 1e-6 would still catch a rider emptied a step too early.
    assert 1.0 - 1e-6 < worst <= 1.0 + fz.SIMULATOR_ERROR


@pytest.fixture(scope="module")
def demo_models():
    out = {}
    for track in sorted((REPO / "data" / "tracks").glob("*.gpx")):
        course, segments, _ = build_course(track)
        for card_path in sorted((REPO / "data" / "riders").glob("*.yaml")):
            rider = fit_rider(card_path.with_suffix(".mmp.csv"), card_path)
            out[track.stem, card_path.stem] = (course, segments, rider, read_card(card_path))
    return out


def test_every_pipeline_plan_is_within_the_curve(demo_models):
    """3 riders x 3 demo courses, the default model and optimiser: every plan within the curve,
    and faster than both pacing rules (saved >= 0, up to the simulator's 1e-6 s rounding)."""
    assert len(demo_models) == 9
    for (track, rider_name), (course, segments, rider, card) in demo_models.items():
        model = RaceModel(course, segments, rider, ModelParams(), card)
        plan = optimise(model)
        checks = fz.plan_checks(model, plan.power_w)
        assert checks["within_curve"], (track, rider_name, checks["hardest_effort"])
        assert checks["saved_vs_even_s"] >= -1e-6, (track, rider_name, checks)
        assert checks["saved_vs_gradient_rule_s"] >= -1e-6, (track, rider_name, checks)


def test_paper_plan_outside_the_curve_on_the_flat_default_plan_within(demo_models):
    """The issue's finding, where it survives the race physics: on a flat road (no descent to
    coast down) the paper model's plan averages 2.5 % over Ganna's curve for the whole race
    (476 W against 465 W, measured); the default plan is within. (On Tokyo, with coasting in a
    tuck on the descents and Ganna's refitted curve, both plans now stay within: 96 % of it.)"""
    course, segments, rider, card = demo_models["demo-flat-p2p", "ganna"]
    ratios = {}
    for name in ("paper", "curve"):
        model = RaceModel(course, segments, rider, ModelParams(fatigue=name), card)
        checks = fz.plan_checks(model, optimise(model).power_w)
        ratios[name] = checks["hardest_effort"]["ratio"]
        assert checks["within_curve"] == (name == "curve")
    assert ratios["paper"] > 1.02


def test_tokyo_default_plan_within_the_curve(shared_data):
    course, segments, _ = build_course(shared_data / "courses" / "tokyo2020-men-itt.gpx")
    rider = fit_rider(REPO / "data/riders/ganna.mmp.csv", REPO / "data/riders/ganna.yaml")
    model = RaceModel(course, segments, rider, ModelParams(), read_card(REPO / "data/riders/ganna.yaml"))
    assert fz.plan_checks(model, optimise(model).power_w)["within_curve"]


def test_optimize_cli_writes_the_checks_and_the_page_says_them(tmp_path):
    import json

    from ttpace.cli.main import main as cli
    from ttpace.outputs import plots
    from ttpace.outputs.race_plan_sheet import plan_check_lines

    course, plan = tmp_path / "park.parquet", tmp_path / "plan.csv"
    assert cli(["course", str(REPO / "data/tracks/demo-park-loop.gpx"), "-o", str(course)]) == 0
    assert cli(["fit", str(REPO / "data/riders/ganna.mmp.csv"), "-o", str(tmp_path / "ganna.json")]) == 0
    cli(["optimize", "--course", str(course), "--rider", str(tmp_path / "ganna.json"), "--rider-card",
         str(REPO / "data/riders/ganna.yaml"), "-o", str(plan)])
    summary = json.loads(plan.with_suffix(".json").read_text())
    h = summary["hardest_effort"]
    assert set(h) == {"duration_s", "plan_w", "curve_w", "ratio"} and summary["within_curve"] is True
    assert summary["params"]["fatigue"] == "curve"
    # Recomputed from the trace the command wrote beside the plan: the same hardest effort.
    trace = pd.read_parquet(plan.with_suffix(".trace.parquet"))
    assert fz.hardest_effort(trace["time_s"], trace["power_w"], read_fitted(tmp_path / "ganna.json")) == \
        pytest.approx(h)
    lines = plan_check_lines(summary)
    minutes, seconds = divmod(int(h["duration_s"]), 60)
    # "Your best" meant the fitted curve here and the record below: each is named.
    assert lines[0] == f"hardest effort: {minutes}:{seconds:02d} at {h['plan_w']:.0f} W, {h['ratio'] * 100:.0f} % " \
                       f"of your fitted power curve for {minutes}:{seconds:02d}"
    def said(x):  # tenths under 10 s
        return f"{x:.1f}" if abs(x) < 10 else f"{x:.0f}"

    # Ganna's bests on record are 4 and 20 min (data/riders/ganna.mmp.csv): the park loop's
    # race (about 13 min) has the 4-min one, which the plan's own 4-min best stays under.
    rec = summary["against_record"]
    assert rec["duration_s"] == 240.0 and rec["recorded_w"] == 607.0 and rec["longest_recorded_s"] == 1200.0
    assert rec["within"] is True and rec["ratio"] < 1.0
    assert lines[1] == f"against your record: the plan's best 4:00 is {rec['ratio'] * 100:.0f} % of your record " \
                       "for 4:00 (607 W)"
    assert lines[2] == (f"saves {said(summary['saved_vs_even_s'])} s on even pacing, "
                        f"{said(summary['saved_vs_gradient_rule_s'])} s on a gradient rule")
    # The park loop's twenty right-angle corners cost time (issue 11 wants it on the page).
    assert summary["time_lost_in_corners_s"] > 0
    assert lines[3] == f"corners cost {summary['time_lost_in_corners_s']:.0f} s (braking in and out)"
    course_df = pd.read_parquet(course)
    fig = plots.plan_vs_curve(course_df, {"default": trace}, read_fitted(tmp_path / "ganna.json"), "park")
    marker = [ln for ln in fig.axes[2].lines if ln.get_marker() == "o"][0]
    assert marker.get_xdata()[0] == h["duration_s"] and marker.get_ydata()[0] == pytest.approx(100 * h["ratio"])


def test_a_plan_against_the_riders_own_record():
    """The curve is a fit: a coach's rider fitted from two training rides had a curve 27 W above
    his own 30-min best, and a plan of 325.6 W for 27:19 passed its check against the curve.
    Against the rider's bests, worked by hand: 30 s at 600 W then 570 s at 300 W has a best
    minute of (30 x 600 + 30 x 300) / 60 = 450 W and a best 10 minutes of 315 W; against
    bests of 500 W (1 min) and 400 W (10 min) the minute is the hardest, at 90 %; against 400
    W for a minute, 112.5 %, above the record. A best longer than the race is no measure;
    with none as short as the race there is no check."""
    t = np.arange(1.0, 601.0)
    p = np.where(t <= 30, 600.0, 300.0)
    rider = {"points": {"duration_s": [60.0, 600.0, 1800.0], "power_w": [500.0, 400.0, 300.0]}}
    rec = fz.against_record(t, p, rider)
    assert rec == {"duration_s": 60.0, "plan_w": pytest.approx(450.0, rel=1e-12), "recorded_w": 500.0,
                   "ratio": pytest.approx(0.9, rel=1e-12), "longest_recorded_s": 1800.0, "within": True}
    rec = fz.against_record(t, p, {"points": {"duration_s": [60.0, 600.0], "power_w": [400.0, 300.0]}})
    assert rec["ratio"] == pytest.approx(1.125, rel=1e-12) and rec["within"] is False
    assert fz.against_record(t, p, {"points": {"duration_s": [1800.0], "power_w": [300.0]}}) is None
    assert fz.against_record(t, p, {}) is None


def test_optimize_warns_when_the_plan_is_above_the_riders_record(tmp_path, capsys):
    """A coach takes the plan to the road from the terminal: a plan within the curve but above
    the rider's own best is said there, with the duration and the file of the bests. Ganna's
    4-min best lowered to 450 W (his plan's 4-min best on the park loop is above it; the fit
    itself is left as it was)."""
    import json

    from ttpace.cli.main import main as cli

    course, plan, rider = tmp_path / "park.parquet", tmp_path / "plan.csv", tmp_path / "ganna.json"
    assert cli(["course", str(REPO / "data/tracks/demo-park-loop.gpx"), "-o", str(course)]) == 0
    assert cli(["fit", str(REPO / "data/riders/ganna.mmp.csv"), "-o", str(rider)]) == 0
    fitted = json.loads(rider.read_text())
    fitted["points"]["power_w"][0] = 450.0  # the 240-s point
    rider.write_text(json.dumps(fitted))
    capsys.readouterr()
    assert cli(["optimize", "--course", str(course), "--rider", str(rider), "--rider-card",
                str(REPO / "data/riders/ganna.yaml"), "-o", str(plan)]) == 0
    rec = json.loads(plan.with_suffix(".json").read_text())["against_record"]
    assert rec["within"] is False and rec["duration_s"] == 240.0 and rec["recorded_w"] == 450.0
    err = capsys.readouterr().err
    assert f"plan.csv: the plan asks {rec['plan_w']:.0f} W for 4:00, {rec['ratio'] * 100:.1f} % of the rider's " \
           "best on record for that long (450 W, " in err and "ganna.mmp.csv" in err
    assert "the curve it keeps within is above the rider's own best there" in err
    # The same warning in the plan's JSON, which the report's front page and the pipeline's end gather.
    (warning,) = json.loads(plan.with_suffix(".json").read_text())["warnings"]
    assert warning["kind"] == "plan_above_record" and warning["message"].removesuffix(".") in err
    assert "fitted curve" in warning["check"]


def test_optimize_says_a_plan_of_the_papers_model_is_beyond_the_curve_too(tmp_path, capsys):
    """The paper's model plans van der Poel's flat demo course at 103.5 % of his curve for 51:33
    and at 103.9 % of his best 18:34: the warning does not blame the curve, which that plan does
    not keep within."""
    import json

    from ttpace.cli.main import main as cli

    course, plan, rider = tmp_path / "flat.parquet", tmp_path / "plan.csv", tmp_path / "vanderpoel.json"
    assert cli(["course", str(REPO / "data/tracks/demo-flat-p2p.gpx"), "-o", str(course)]) == 0
    assert cli(["fit", str(REPO / "data/riders/vanderpoel.mmp.csv"), "-o", str(rider)]) == 0
    capsys.readouterr()
    assert cli(["optimize", "--course", str(course), "--rider", str(rider), "--rider-card",
                str(REPO / "data/riders/vanderpoel.yaml"), "--param", "fatigue=paper", "-o", str(plan)]) == 0
    summary = json.loads(plan.with_suffix(".json").read_text())
    assert summary["within_curve"] is False and summary["against_record"]["within"] is False
    err = capsys.readouterr().err
    hard = summary["hardest_effort"]
    assert f"it is beyond the rider's fitted curve too, {hard['ratio'] * 100:.1f} % of it for " \
           f"{hard['duration_s'] // 60:.0f}:{hard['duration_s'] % 60:02.0f} (fatigue model paper)" in err
    assert "the curve it keeps within" not in err
    assert [w["kind"] for w in summary["warnings"]] == ["plan_above_record"]
    assert "fatigue model" in summary["warnings"][0]["check"]


# ------------------------------------------------------------------ the curve model's own energy


def _efforts(*pieces):
    """(end times [s], powers [W]) of 1 s steps of (power, seconds) pieces."""
    p = np.concatenate([np.full(int(n), float(w)) for w, n in pieces])
    return np.arange(1, p.size + 1, dtype=float), p


@pytest.mark.parametrize("rest_s", [120, 300, 600])
def test_two_efforts_at_the_curve_pass_within_curve_and_fail_the_energy_check(rest_s):
    """The issue's counter-example: two 3-min efforts at the curve's 3-min power with minutes at
    0 W between them. No window of either is above the curve, so within_curve passes; the curve
    model's own tank is empty after the first (its drain at P(180 s) empties it in exactly
    180 s) and recovers only a part in the rest, so the second takes it below empty."""
    p3 = float(omni_pd_power(180.0, *(RIDER[k] for k in ("cp_w", "w_prime_j", "pmax_w", "a_w"))))
    t, p = _efforts((p3, 180), (0.0, rest_s), (p3, 180))
    assert fz.within_curve(fz.hardest_effort(t, p, RIDER))
    check = fz.curve_energy_check(t, p, 10.0 * t, RIDER)
    assert not check["holds"] and check["lowest_energy"] < -0.1
    assert 10.0 * (180 + rest_s) < check["empty_at_m"] <= 10.0 * (360 + rest_s)  # in the second effort


@pytest.mark.parametrize("tau_s", [60.0, 600.0, 1800.0])
def test_the_energy_check_is_the_closed_form_at_constant_power(tau_s):
    """Above the tangent power (durations up to an hour) the curve model drains 1/T(P) per
    second: at P(τ) for 0.9 τ the tank holds exactly 0.1, and for τ it is exactly empty
    (1e-9: rounding of a sum of τ steps)."""
    p = float(omni_pd_power(tau_s, *(RIDER[k] for k in ("cp_w", "w_prime_j", "pmax_w", "a_w"))))
    t, power = _efforts((p, 0.9 * tau_s))
    assert fz.curve_energy_check(t, power, t, RIDER)["lowest_energy"] == pytest.approx(0.1, abs=1e-9)
    t, power = _efforts((p, tau_s))
    full = fz.curve_energy_check(t, power, t, RIDER)
    assert full["lowest_energy"] == pytest.approx(0.0, abs=1e-9) and full["holds"] and full["empty_at_m"] is None
