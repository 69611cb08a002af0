"""Is a plan within the rider's power curve? The check every plan gets.

From the plan's trace (time and mean power of every cell of the course grid) the
cumulative work is taken on a uniform 1 s time grid (exact: the power is
constant within a cell, so the work is linear in time there), and the maximal
mean power at every whole duration from 5 s (from 1 s in a race shorter than 5 s)
to the race's length is the largest
difference of cumulative work over that many seconds, divided by it. Against the
fitted Omni-PD curve at the same duration, the hardest effort is the duration
where the plan asks most of the curve.
"""

from __future__ import annotations

import numpy as np

from ttpace.model.fatigue import energy_after
from ttpace.model.power_models import omni_pd_power
from ttpace.planning import pacing_rules

#: Shortest effort checked [s]: below it the standing start and the cell length
#: (a cell of 10 m lasts ~0.7 s) dominate.
MIN_DURATION_S = 5
#: Relative error of the simulator on a maximal mean power [-]. Its finishing times are
#: within 4.2e-4 of solve_ivp at worst (ttpace.model.kernel), which at a given time is about
#: three times that in power (P grows as v³ on the flat): 1.3e-3. The kernel cuts its step
#: where E reaches 0 (an adaptive step aimed just past it, accepted within 1 % of a step),
#: so a rider rides at most a fraction of a step past exhaustion at the planned power:
#: measured on constant powers of the curve from 30 s to 50 min raced to exhaustion with
#: the ``curve`` model (tests/test_feasibility.py), no hardest effort is above the curve
#: (the closest is 6.4e-7 below it). 0.2 % covers both, with 7e-4 to spare.
SIMULATOR_ERROR = 0.002


def cumulative_work_j(time_s, power_w, step_s=1.0):
    """Cumulative work [J] at 0, step, 2 step, ... up to the trace's end.

    Parameters
    ----------
    time_s : array [s]  time at the end of each cell (increasing, from a start at 0)
    power_w : array [W]  mean power over each cell
    """
    t = np.asarray(time_s, float)
    p = np.asarray(power_w, float)
    dt = np.diff(t, prepend=0.0)
    work = np.concatenate([[0.0], np.cumsum(p * dt)])
    grid = np.arange(0.0, t[-1] + 1e-9, step_s)
    return np.interp(grid, np.concatenate([[0.0], t]), work)


def maximal_mean_power(time_s, power_w, min_duration_s=MIN_DURATION_S):
    """(durations [s], maximal mean power [W]) for every whole second from ``min_duration_s``.

    Windows are on the 1 s grid from the start (offsets of a fraction of a second
    change a maximal mean power by less than a cell's share of it).
    """
    w = cumulative_work_j(time_s, power_w)
    n = w.size - 1
    durations = np.arange(min_duration_s, n + 1)
    best = np.array([np.max(w[d:] - w[:-d]) / d for d in durations])
    return durations.astype(float), best


def hardest_effort(time_s, power_w, rider: dict) -> dict:
    """The duration where the plan's maximal mean power is highest against the curve.

    Returns ``duration_s`` [s], ``plan_w`` and ``curve_w`` [W] and ``ratio`` (plan over curve).
    """
    # A race shorter than MIN_DURATION_S (a course of 21 m, 4.6 s) has no 5-s effort: its
    # hardest is among its whole seconds, or the race itself if it lasts under one.
    t, p = np.asarray(time_s, float), np.asarray(power_w, float)
    d, mmp = maximal_mean_power(t, p, MIN_DURATION_S if t[-1] >= MIN_DURATION_S - 1e-9 else 1)
    if d.size == 0:
        d, mmp = t[-1:], np.array([np.sum(p * np.diff(t, prepend=0.0)) / t[-1]])
    curve = omni_pd_power(d, float(rider["cp_w"]), float(rider["w_prime_j"]), float(rider["pmax_w"]),
                          float(rider["a_w"]))
    i = int(np.argmax(mmp / curve))
    return {"duration_s": float(d[i]), "plan_w": float(mmp[i]), "curve_w": float(curve[i]),
            "ratio": float(mmp[i] / curve[i])}


def against_record(time_s, power_w, rider: dict) -> dict | None:
    """The plan against the rider's own record: its maximal mean power at each duration the
    rider has a best for (the points the curve was fitted to, ``rider["points"]``, as the
    envelope made them: the best for a duration is at least the best for any longer one),
    where it is highest against that best.

    The curve the plans keep within is a fit: between and past the points it is the model's
    word, not the rider's (a coach's rider fitted from two training rides had a curve 27 W
    above his own 30-min best, and a plan of 325.6 W for 27:19 passed its check). Returns
    ``duration_s``, ``plan_w``, ``recorded_w``, ``ratio``, ``longest_recorded_s`` (the
    longest best on record, of any length) and ``within`` (the ratio at most 1 plus
    :data:`SIMULATOR_ERROR`); None when no best on record is as short as the race.
    """
    points = rider.get("points") or {}
    d_rec = np.asarray(points.get("duration_s") or [], float)
    p_rec = np.asarray(points.get("power_w") or [], float)
    t, p = np.asarray(time_s, float), np.asarray(power_w, float)
    usable = (d_rec >= MIN_DURATION_S) & (d_rec <= np.floor(t[-1] + 1e-9)) & (p_rec > 0)
    if not usable.any():
        return None
    d, mmp = maximal_mean_power(t, p)
    plan_w = np.interp(d_rec[usable], d, mmp)  # whole seconds: every recorded duration of a fit is one
    ratio = plan_w / p_rec[usable]
    i = int(np.argmax(ratio))
    return {"duration_s": float(d_rec[usable][i]), "plan_w": float(plan_w[i]), "recorded_w": float(p_rec[usable][i]),
            "ratio": float(ratio[i]), "longest_recorded_s": float(d_rec.max()),
            "within": bool(ratio[i] <= 1.0 + SIMULATOR_ERROR)}


def within_curve(hardest: dict, tolerance=SIMULATOR_ERROR) -> bool:
    """True when the hardest effort is at most the curve, within the simulator's error."""
    return bool(hardest["ratio"] <= 1.0 + tolerance)


#: How far below empty the curve model's energy may go before a plan fails its check [-, of
#: the tank]: the kernel cuts its step where E reaches 0 (within 1 % of a step, a fraction of
#: a 10 m cell at the planned power), so a plan made with ``curve`` ends a cell at most that
#: far past empty; 1e-3 of W' (34 J of Ganna's) covers it, and an impossible plan (two
#: 3-min efforts at the curve with minutes at 0 W between them) is tenths below.
CURVE_ENERGY_TOLERANCE = 1e-3


def curve_energy_check(time_s, power_w, distance_m, rider: dict) -> dict:
    """The plan's powers (a trace: cell end times [s], each cell's power [W] and end [m])
    through the curve-consistent model's own energy ODE, solved exactly cell by cell from a
    full tank with no exhausted cap (:func:`ttpace.model.fatigue.energy_after`): its lowest
    energy [-], where it first falls below empty (``empty_at_m``, null if never) and whether
    the plan ``holds`` (never below ``-CURVE_ENERGY_TOLERANCE``), whatever fatigue model made
    the plan. :func:`within_curve` is necessary, not sufficient: two 3-min efforts at the
    curve's 3-min power with minutes at 0 W between them pass it and empty this tank."""
    t = np.asarray(time_s, float)
    if t.size == 0:
        return {"lowest_energy": 1.0, "empty_at_m": None, "holds": True, "tolerance": CURVE_ENERGY_TOLERANCE}
    energy, _ = energy_after(power_w, np.diff(np.concatenate([[0.0], t])), rider, "curve", path=True)
    energy = energy[0]
    below = np.flatnonzero(energy < -CURVE_ENERGY_TOLERANCE)
    return {"lowest_energy": float(energy.min()),
            "empty_at_m": float(np.asarray(distance_m, float)[below[0]]) if below.size else None,
            "holds": not below.size, "tolerance": CURVE_ENERGY_TOLERANCE}


def plan_checks(model, powers, trace=None) -> dict:
    """Every plan-JSON key of the feasibility check and the pacing rules, for one plan.

    ``hardest_effort``, ``within_curve`` and ``simulator_error``; ``against_record`` (the
    plan against the rider's own bests, :func:`against_record`); the plan against
    even pacing and against the gradient rule (:mod:`ttpace.planning.pacing_rules`), raced in the
    same model: ``saved_vs_even_s``, ``saved_vs_gradient_rule_s`` (positive: the
    plan is faster) and what those rules ride (``even_power_w``,
    ``gradient_rule_flat_power_w``, their times).

    Parameters
    ----------
    model : RaceModel
    powers : array (segments,) [W]
    trace : DataFrame, optional  ``model.trace(powers)`` when the caller has it
    """
    trace = model.trace(powers) if trace is None else trace
    t = trace["time_s"].to_numpy(float)
    hardest = hardest_effort(t, trace["power_w"].to_numpy(float), model.rider)
    finish = float(t[-1])
    even_w, even_s = pacing_rules.even_pacing(model)
    _, rule_s, rule_flat_w = pacing_rules.gradient_rule(model)
    return {
        "hardest_effort": hardest,
        "within_curve": within_curve(hardest),
        "curve_energy": curve_energy_check(t, trace["power_w"].to_numpy(float), trace["distance_m"].to_numpy(float),
                                           model.rider),
        "against_record": against_record(t, trace["power_w"].to_numpy(float), model.rider),
        "simulator_error": SIMULATOR_ERROR,
        "fatigue_model": model.params.fatigue,
        "exhausted_power_w": model.exhausted_power_w,
        "saved_vs_even_s": even_s - finish,
        "saved_vs_gradient_rule_s": rule_s - finish,
        "even_power_w": even_w, "even_finish_time_s": even_s,
        "gradient_rule_flat_power_w": rule_flat_w, "gradient_rule_finish_time_s": rule_s,
        "gradient_rule": {"climb_grade": pacing_rules.CLIMB_GRADE, "raise_fraction": pacing_rules.RAISE_FRACTION,
                          "ease_fraction": pacing_rules.EASE_FRACTION},
    }
