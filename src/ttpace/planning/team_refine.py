"""The team plan's continuous refinement: each rider's pull, each stretch's lead power, each drop.

:func:`ttpace.planning.team.optimise` searches a grid (pull lengths of ``team.pull_choices_m``,
drops at ``team.drop_fractions``, a lead power of one shape over the race). On a grid the line's
speed is set by its most tired rider while the others finish with energy unused (on the demo
hilly loop Ganna kept 66 % of his at the finish of the grid's best). :func:`refine` leaves the
grid, from the grid's best:

1. balance (:func:`balance`): each rider who pulls has his pull scaled by
   ``exp(κ (E_i − Ē))``, ``E_i`` the lowest energy he reaches while in the line and ``Ē`` its
   mean over those who pull: who has energy left pulls longer, the most tired shorter, and the
   best scale (:func:`ttpace.planning.team.best_scale`) turns the energy freed into speed. Kept
   while it is faster; κ halves when it is not;
2. a pattern search (:func:`continuous_moves`): one rider's pull, one stretch's factor on the lead
   power (the course's segments: a stretch may be ridden harder than the shape says) or one
   planned drop point, up and down by a relative step; the first faster move is taken, and the
   step halves when none is (:data:`STEPS`).

Every decision raced is at its best scale, so every rider who stays in the line stays within
his own curve (his energy never below 0 in the configured fatigue model), as on the grid; every
move is taken only if faster, so the refined plan is never slower than the grid's best nor
than either baseline.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ttpace.planning import team as T

#: Share of the budget (races, and the wall-time cap if set) the grid's descents may use; the
#: refinement has the rest.
DESCENT_SHARE = 0.5
#: Relative steps of the pattern search, largest first: a pull or a stretch factor times
#: ``1 ± step``, a drop point moved by ``step`` x :data:`DROP_STEP_FRACTION` of the course.
STEPS = (0.16, 0.08, 0.04, 0.02)
DROP_STEP_FRACTION = 0.25
#: Bounds of a stretch's factor on the lead power [-]: as wide as the ``power`` shape's 0.5-1.5
#: and a little more (the shape's factor times this one).
STRETCH_RANGE = (0.5, 1.6)
#: Shortest pull the refinement makes [m]: two 10 m cells, a change of lead each 1.5 s at 50 km/h.
MIN_PULL_M = 20.0
#: Most balancing steps, and the smallest κ tried before the balancing stops.
BALANCE_ROUNDS = 12
MIN_KAPPA = 0.05


def lowest_energy(race) -> np.ndarray:
    """Each rider's lowest energy while in the line [-] (1 for a rider never in it)."""
    low = np.where(race.active, race.energy, np.inf).min(axis=1)
    return np.where(np.isfinite(low), low, 1.0)


def _faster(out, best) -> bool:
    return out.finish_time_s < best.finish_time_s - T.MIN_GAIN_S


def balance(line, lead, rules, best: T.Outcome, budget: T.Budget, used: int = 0):
    """Scale the pulls to the energy each rider has left (module docstring, 1), until ``budget``
    is spent (``used`` races before count against it); (best, races)."""
    kappa, evaluations = 1.0, 0
    for _ in range(BALANCE_ROUNDS):
        d = best.decisions
        pullers = [i for i in d.order if d.pull_m[i] > 0]
        low = lowest_energy(best.race)
        if len(pullers) < 2 or np.ptp(low[pullers]) < 1e-3 or kappa < MIN_KAPPA or budget.spent(used + evaluations):
            break
        mean = float(np.mean(low[pullers]))
        pulls = list(d.pull_m)
        for i in pullers:
            pulls[i] = max(MIN_PULL_M, d.pull_m[i] * math.exp(kappa * (low[i] - mean)))
        out = T.best_scale(line, lead, replace(d, pull_m=tuple(pulls)), rules, hint=best.scale)
        evaluations += out.evaluations
        if _faster(out, best):
            best = out
        else:
            kappa *= 0.5
    return best, evaluations


def continuous_moves(d: T.Decisions, step: float, length_m: float):
    """Every decision one continuous move from ``d`` (module docstring, 2)."""
    for i in d.order:
        if d.pull_m[i] > 0:
            for sign in (1.0, -1.0):
                pulls = list(d.pull_m)
                pulls[i] = max(MIN_PULL_M, d.pull_m[i] * (1.0 + sign * step))
                yield replace(d, pull_m=tuple(pulls))
    for k, factor in enumerate(d.stretch):
        for sign in (1.0, -1.0):
            stretch = list(d.stretch)
            stretch[k] = float(np.clip(factor * (1.0 + sign * step), *STRETCH_RANGE))
            yield replace(d, stretch=tuple(stretch))
    for i in d.order:
        if math.isfinite(d.drop_m[i]):
            for sign in (1.0, -1.0):
                drops = list(d.drop_m)
                drops[i] = float(np.clip(d.drop_m[i] + sign * step * DROP_STEP_FRACTION * length_m,
                                         0.05 * length_m, 0.99 * length_m))
                yield replace(d, drop_m=tuple(drops))


def pattern_search(line, lead, rules, best: T.Outcome, budget: T.Budget, used: int = 0):
    """The first faster move at each step, the step halved when none is (module docstring, 2),
    until ``budget`` is spent (``used`` races before count against it); (best, races, moves taken)."""
    length_m = float(line.cell_end_m[-1])
    seen, evaluations, taken = {best.decisions}, 0, 0
    for step in STEPS:
        improved = True
        while improved and not budget.spent(used + evaluations):
            improved = False
            for cand in continuous_moves(best.decisions, step, length_m):
                if cand in seen:
                    continue
                seen.add(cand)
                out = T.best_scale(line, lead, cand, rules, hint=best.scale)
                evaluations += out.evaluations
                if _faster(out, best):
                    best, improved, taken = out, True, taken + 1
                    break
                if budget.spent(used + evaluations):
                    break
    return best, evaluations, taken


def refine(line, lead, rules, start: T.Outcome, budget: T.Budget | None = None, used: int = 0):
    """The grid's best refined (module docstring) until ``budget`` is spent (``used`` races
    before count against it); (best, races, moves taken)."""
    if start.race is None or not math.isfinite(start.finish_time_s):
        return start, 0, 0
    budget = budget or T.Budget()
    best = start
    if not best.decisions.stretch:  # every stretch at 1: the same decision, now free to move
        best = replace(best, decisions=replace(best.decisions, stretch=(1.0,) * lead.n_stretches))
    best, n_balance = balance(line, lead, rules, best, budget, used)
    best, n_pattern, taken = pattern_search(line, lead, rules, best, budget, used + n_balance)
    return best, n_balance + n_pattern, taken


def plan(line, lead, rules, space: T.Space, max_rounds=50, max_evaluations=None, time_budget_s=None) -> T.TeamPlan:
    """The team plan: the grid's search (:func:`ttpace.planning.team.optimise`, in
    :data:`DESCENT_SHARE` of the budget), its best refined in the rest (:func:`refine`). The
    budget is ``max_evaluations`` races (where the search stops does not depend on the machine)
    and, if given, a wall-time cap ``time_budget_s`` [s] (it does); None: no limit."""
    t0 = time.perf_counter()
    budget = T.Budget.of(max_evaluations, time_budget_s)
    share = budget.share(0, DESCENT_SHARE)
    grid = T.optimise(line, lead, rules, space, max_rounds=max_rounds, budget=share)
    grid_stopped = share.spent(grid.evaluations)  # the grid's descents cut short: the refinement may still converge
    best, evaluations, taken = refine(line, lead, rules, grid.best, budget, grid.evaluations)
    history = list(grid.history) + ([best.finish_time_s] if _faster(best, grid.best) else [])
    total = grid.evaluations + evaluations
    stopped_by = None
    if grid_stopped or budget.spent(total):
        timed_out = budget.deadline is not None and time.perf_counter() > budget.deadline
        stopped_by = "time_budget_s" if timed_out else "max_evaluations"
    return replace(grid, best=best, evaluations=total, wall_time_s=time.perf_counter() - t0,
                   history=history, grid_best=grid.best, refine_moves=taken, stopped_by=stopped_by)
