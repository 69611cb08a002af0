"""The team time trial's plan: rotation order, pull lengths, the lead power per stretch and who
drops where, chosen to minimise the counted rider's finishing time.

Decisions (:class:`Decisions`):

- ``order``: the rotation, the starters by index into the line's riders; the first leads first;
- ``pull_m``: each rider's pull on the front [m] (0: he never leads and sits at the back);
- ``drop_m``: where each rider leaves the line [m] (inf: he rides to the line);
- the lead power per stretch (the course's segments), a shape and its scale: ``speed``, the
  power the team's average rider at the front needs to hold the speed ``scale`` [m/s] on each
  stretch (constant speed), or ``power``, ``scale`` [W] times ``1 + gain`` per % of the
  stretch's mean grade (clipped to 0.5 to 1.5; gain 0: one lead power).

For given order, pulls, drops and shape, the finishing time falls and every rider's energy
use rises as the scale rises (more lead power, more speed, more power for every follower),
so the best scale is the highest at which every rider stays within his curve (his energy
never below 0 while in the line): :func:`best_scale` finds it by bisection to a relative
:data:`SCALE_TOLERANCE`. The search over the discrete decisions (:func:`optimise`) is a
descent from the two baselines (:func:`baselines`: equal pulls, and pulls in proportion to
CP, each at its best constant speed), over moves of one rider's pull to the next length of
the grid, a swap of two riders in the order, one rider's drop point, and the shape, taking
the best move of each round until none is faster; it is checked against brute force over
every order, pull split, drop and shape on small problems (tests/test_team.py). The plan
starts from the baselines and only takes moves that are faster, so it is never slower than
either.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ttpace.planning.team_line import Pull, TeamLine

#: Relative width of the scale's bracket at which :func:`best_scale` stops: a speed within
#: 1e-4 (0.0015 m/s at 15 m/s), a finishing time within about 1e-4 of the best scale's.
SCALE_TOLERANCE = 1e-4
#: Brackets of the scale: constant speed [m/s] and lead power as a fraction of the mean CP.
SPEED_BRACKET_MPS = (4.0, 25.0)
POWER_BRACKET_CP = (0.5, 2.5)
#: A move must gain this much [s] to be taken (below it two plans are the same time).
MIN_GAIN_S = 1e-6


@dataclass(frozen=True)
class Decisions:
    order: tuple[int, ...]
    pull_m: tuple[float, ...]
    drop_m: tuple[float, ...]
    shape: str = "speed"
    gain: float = 0.0
    #: Factor on the shape's lead power per stretch (the course's segments, in order) [-]; empty:
    #: 1 on every stretch. The search's own freedom to ride one stretch harder than another
    #: beyond what the shape gives.
    stretch: tuple[float, ...] = ()


@dataclass(frozen=True)
class Rules:
    """The race's rules: the counted rider, whether drops are allowed, who must finish (indices)."""

    counted: int = 4
    allow_drops: bool = True
    must_finish: tuple[int, ...] = ()


@dataclass
class Space:
    """The choices the search takes moves in."""

    pull_choices_m: tuple[float, ...]
    drop_choices_m: tuple[float, ...]
    shapes: tuple[tuple[str, float], ...] = (("speed", 0.0), ("power", 0.0), ("power", 0.03))
    #: Factors a stretch's lead power moves between in the descent (1 among them); empty: no
    #: stretch moves (every stretch at 1, unless the refinement moves them).
    stretch_choices: tuple[float, ...] = ()


@dataclass
class Outcome:
    """A decision with its best scale raced: time (inf: no scale keeps every rider within his curve)."""

    decisions: Decisions
    scale: float
    finish_time_s: float
    race: object = None  # LineRace at the best scale
    evaluations: int = 0


@dataclass(frozen=True)
class Budget:
    """Where a search stops: at ``max_evaluations`` races of the line [count] (the same place on
    any machine), or, if a wall-time cap is set, at ``deadline`` (a :func:`time.perf_counter`
    value [s]; where it stops then depends on the machine's speed and load). None: no limit.
    A search checks it between races of the scale (:func:`best_scale`'s), so it stops at most
    one decision's races past ``max_evaluations``."""

    max_evaluations: int | None = None
    deadline: float | None = None

    def spent(self, evaluations: int) -> bool:
        """Whether a search that has raced ``evaluations`` times must stop."""
        if self.max_evaluations is not None and evaluations >= self.max_evaluations:
            return True
        return self.deadline is not None and time.perf_counter() > self.deadline

    def share(self, evaluations: int, fraction: float) -> Budget:
        """A budget of ``fraction`` of what is left after ``evaluations`` races (and of the time left)."""
        left = None if self.max_evaluations is None else max(0, self.max_evaluations - evaluations)
        now = time.perf_counter()
        return Budget(None if left is None else evaluations + int(fraction * left),
                      None if self.deadline is None else now + fraction * max(0.0, self.deadline - now))

    @staticmethod
    def of(max_evaluations=None, time_budget_s=None) -> Budget:
        """A budget of a count of races and an optional wall-time cap [s] from now."""
        return Budget(max_evaluations, None if time_budget_s is None else time.perf_counter() + time_budget_s)


@dataclass
class TeamPlan:
    best: Outcome
    equal_pulls: Outcome
    cp_proportional: Outcome
    evaluations: int
    wall_time_s: float
    rounds: int
    history: list = field(default_factory=list)
    grid_best: Outcome | None = None  # the grid's best, before ttpace.planning.team_refine refined it
    refine_moves: int = 0  # continuous moves the refinement took
    #: What stopped the search: "max_evaluations", "time_budget_s" (the wall-time cap) or None
    #: (it converged: no move was faster).
    stopped_by: str | None = None


# ------------------------------------------------------------------ pulls and lead power


def build_pulls(line: TeamLine, d: Decisions) -> list[Pull] | None:
    """The pulls of a decision: the leader of each stretch of cells and the line behind him.

    Leaders take turns in ``order`` among the riders still in the line who pull (``pull_m`` >
    0); a pull ends after its length, at a drop (the line is one shorter from there; the same
    leader goes on with what is left of his pull unless it is he who drops) or at the finish.
    Riders who do not pull ride at the back. None where no rider is left to lead."""
    n = line.n_cells
    drop_cell = {i: (line.cell_of(d.drop_m[i]) if math.isfinite(d.drop_m[i]) else n + 1) for i in d.order}
    cell_m = float(line.cell_end_m[0] - line.cell_start_m[0])
    pulls, c, turn, left, leader = [], 0, -1, 0, None
    while c < n:
        in_line = [i for i in d.order if drop_cell[i] > c]
        pullers = [i for i in in_line if d.pull_m[i] > 0]
        if not pullers:
            return None
        if leader not in pullers or left <= 0:
            turn = _next_turn(d.order, pullers, turn)
            leader = d.order[turn]
            left = max(1, int(round(d.pull_m[leader] / cell_m)))
        k = pullers.index(leader)
        behind = pullers[k:] + pullers[:k] + [i for i in in_line if i not in pullers]
        next_drop = min([drop_cell[i] for i in in_line if c < drop_cell[i] <= n] + [n])
        c1 = min(c + left, next_drop, n)
        pulls.append(Pull(c, c1, leader, tuple(behind)))
        left -= c1 - c
        c = c1
    return pulls


def _next_turn(order, pullers, turn):
    """The index in ``order`` of the next rider after ``turn`` who pulls."""
    for step in range(1, len(order) + 1):
        j = (turn + step) % len(order)
        if order[j] in pullers:
            return j
    raise ValueError("no rider pulls")


class LeadPower:
    """The lead power per cell for a shape and scale, stretch by stretch (the course's segments)."""

    def __init__(self, line: TeamLine, segments):
        self.line = line
        seg_end = segments["end_m"].to_numpy(float)
        mid = 0.5 * (line.cell_start_m + line.cell_end_m)
        self.cell_stretch = np.minimum(np.searchsorted(seg_end, mid), len(seg_end) - 1)
        self.n_stretches = len(seg_end)
        grade = segments["mean_grade"].to_numpy(float) if "mean_grade" in segments else np.zeros(len(seg_end))
        self.grade = grade
        riders = line.riders
        self.mean_cp_w = float(np.mean([r.cp_w for r in riders]))
        self._reference(riders)

    def _reference(self, riders):
        """The team's average rider at the front of the full line: what holds a speed."""
        line = self.line
        m0 = line.lead_model(0, len(riders))
        frac = float(line.fractions[len(riders)][0])
        res = [r.resolved for r in riders]
        mass = np.mean([r.moving_mass_kg for r in res])
        crr = np.mean([r.crr for r in res])
        cda = np.mean([r.cda_m2 for r in res]) * frac
        self.eta = float(np.mean([r.drivetrain_efficiency for r in res]))
        self.fgr = mass * line.params.g_mps2 * (line._sin + crr * line._cos)
        self.k = line._half_rho * cda
        self.h = m0.cells[:, 0]
        self.m0 = m0

    def of(self, d: Decisions, scale: float) -> np.ndarray:
        """Lead power per cell [W] of a decision at a scale: its shape, times its stretch factors."""
        power = self.cells(d.shape, d.gain, scale)
        if d.stretch:
            power = power * np.asarray(d.stretch, float)[self.cell_stretch]
        return power

    def cells(self, shape: str, gain: float, scale: float) -> np.ndarray:
        """Lead power per cell [W]."""
        if shape == "power":
            factor = np.clip(1.0 + gain * 100.0 * self.grade, 0.5, 1.5)
            return scale * factor[self.cell_stretch]
        if shape != "speed":
            raise ValueError(f"unknown lead-power shape {shape!r}")
        line = self.line
        v = np.full(self.h.size, float(scale))
        drag = line._drag_integral(self.m0, v, v) / self.h  # v_a |V_rel| at the speed
        cell_w = np.maximum((self.fgr + self.k * drag) * scale / self.eta, 0.0)
        weights = np.bincount(self.cell_stretch, weights=self.h)
        per_stretch = np.bincount(self.cell_stretch, weights=cell_w * self.h) / np.maximum(weights, 1e-12)
        return per_stretch[self.cell_stretch]

    def bracket(self, shape: str):
        if shape == "speed":
            return SPEED_BRACKET_MPS
        return POWER_BRACKET_CP[0] * self.mean_cp_w, POWER_BRACKET_CP[1] * self.mean_cp_w


# ------------------------------------------------------------------ feasibility and the best scale


def margin(race, d: Decisions) -> float:
    """How much energy the most tired rider has left at his lowest while in the line [-]; -1
    for a line that stalls or whose leader the kernel found empty (he was capped at the power
    an exhausted rider holds: beyond his curve). At least 0: every rider within his curve."""
    if race.stalled or race.leader_emptied:
        return -1.0
    lowest = np.where(race.active, race.energy, np.inf).min(axis=1)
    return float(lowest[list(d.order)].min())


def allowed(d: Decisions, rules: Rules) -> bool:
    """The decision keeps the rules: drops only where allowed, never a rider who must finish,
    and at least ``counted`` riders left."""
    dropped = [i for i in d.order if math.isfinite(d.drop_m[i])]
    if dropped and not rules.allow_drops:
        return False
    if any(i in rules.must_finish for i in dropped):
        return False
    return len(d.order) - len(dropped) >= rules.counted


def best_scale(line: TeamLine, lead: LeadPower, d: Decisions, rules: Rules, hint=None) -> Outcome:
    """The highest scale at which every rider stays within his curve (module docstring): the
    root of :func:`margin` in the scale, bracketed and closed by the Illinois method (regula
    falsi that halves the weight of an end kept twice) to :data:`SCALE_TOLERANCE`; ``hint``, a
    scale, narrows the first bracket around it."""
    pulls = build_pulls(line, d) if allowed(d, rules) else None
    if pulls is None:
        return Outcome(d, math.nan, math.inf)
    count = [0]

    def run(scale):
        count[0] += 1
        race = line.race(pulls, lead.of(d, scale))
        return race, margin(race, d)

    lo, hi = lead.bracket(d.shape)
    ends = None
    if hint is not None and lo < 0.97 * hint and 1.03 * hint < hi:
        a, b = run(0.97 * hint), run(1.03 * hint)
        if a[1] >= 0 > b[1]:
            ends = (0.97 * hint, a, 1.03 * hint, b)
    if ends is None:
        a = run(lo)
        while a[1] < 0 and a[0].stalled and lo * 1.25 < hi:  # too slow to finish: a stall, not fatigue
            lo *= 1.25
            a = run(lo)
        if a[1] < 0:
            return Outcome(d, math.nan, math.inf, a[0], count[0])
        b = run(hi)
        if b[1] >= 0:
            return Outcome(d, hi, b[0].finish_time_s, b[0], count[0])
        ends = (lo, a, hi, b)
    return _illinois(run, *ends, d, count)


def _illinois(run, x0, a, x1, b, d, count):
    """Close [x0, x1] (margin ≥ 0 at x0, < 0 at x1) on the margin's root; the allowed end raced."""
    f0, f1 = a[1], b[1]
    side = 0
    while x1 - x0 > SCALE_TOLERANCE * x0:
        x = x0 + (x1 - x0) * f0 / (f0 - f1) if f0 != f1 else 0.5 * (x0 + x1)
        x = min(max(x, x0 + 0.05 * (x1 - x0)), x1 - 0.05 * (x1 - x0))  # never at an end: the bracket shrinks
        r = run(x)
        if r[1] >= 0:
            x0, a, f0 = x, r, r[1]
            f1 = f1 * 0.5 if side == 0 else f1
            side = 0
        else:
            x1, f1 = x, r[1]
            f0 = f0 * 0.5 if side == 1 else f0
            side = 1
    return Outcome(d, x0, a[0].finish_time_s, a[0], count[0])


# ------------------------------------------------------------------ baselines and the search


def _start_order(line: TeamLine) -> tuple[int, ...]:
    return tuple(range(len(line.riders)))


def baselines(line, lead, rules: Rules, space: Space):
    """(equal pulls, CP-proportional pulls): each the best of the pull grid's lengths (as the mean
    pull) at its best constant speed, every rider to the line, in the roster's order."""
    order = _start_order(line)
    n = len(order)
    no_drops = (math.inf,) * n
    cps = np.array([r.cp_w for r in line.riders])
    best_equal = best_cp = Outcome(None, math.nan, math.inf)
    for length in [x for x in space.pull_choices_m if x > 0]:
        equal = best_scale(line, lead, Decisions(order, (float(length),) * n, no_drops, "speed", 0.0), rules)
        cp_pulls = tuple(float(x) for x in length * n * cps / cps.sum())
        prop = best_scale(line, lead, Decisions(order, cp_pulls, no_drops, "speed", 0.0), rules)
        best_equal = equal if equal.finish_time_s < best_equal.finish_time_s else best_equal
        best_cp = prop if prop.finish_time_s < best_cp.finish_time_s else best_cp
    return best_equal, best_cp


#: A grid of up to this many values is a move to each of them; a longer one to the values next
#: below and above (a descent on a coarse grid otherwise stops where two steps would gain).
ALL_VALUES_UP_TO = 4


def _neighbours(value, grid):
    """The grid's values next below and next above ``value`` (every other value of a short grid,
    :data:`ALL_VALUES_UP_TO`)."""
    if len(grid) <= ALL_VALUES_UP_TO:
        return [g for g in sorted(grid) if abs(g - value) > 1e-9]
    grid = sorted(grid)
    below = [g for g in grid if g < value - 1e-9]
    above = [g for g in grid if g > value + 1e-9]
    return ([below[-1]] if below else []) + ([above[0]] if above else [])


def moves(d: Decisions, rules: Rules, space: Space):
    """Every decision one move from ``d``: a pull to the next grid length, a swap of two riders in
    the order, one rider's drop point, the shape."""
    n = len(d.order)
    for i in d.order:
        for length in _neighbours(d.pull_m[i], space.pull_choices_m):
            pulls = list(d.pull_m)
            pulls[i] = float(length)
            yield replace(d, pull_m=tuple(pulls))
    for a, b in itertools.combinations(range(n), 2):
        order = list(d.order)
        order[a], order[b] = order[b], order[a]
        yield replace(d, order=tuple(order))
    if rules.allow_drops:
        for i in d.order:
            if i in rules.must_finish:
                continue
            for where in (math.inf, *space.drop_choices_m):
                if where != d.drop_m[i]:
                    drops = list(d.drop_m)
                    drops[i] = float(where)
                    yield replace(d, drop_m=tuple(drops))
    for shape, gain in space.shapes:
        if (shape, gain) != (d.shape, d.gain):
            yield replace(d, shape=shape, gain=gain)
    for k, factor in enumerate(d.stretch if space.stretch_choices else ()):
        for other in _neighbours(factor, space.stretch_choices):
            stretch = list(d.stretch)
            stretch[k] = float(other)
            yield replace(d, stretch=tuple(stretch))


#: Up to this many riders every order is a start of the descent (4! = 24); a larger team
#: starts from its roster order, strongest first and weakest first.
ALL_ORDERS_UP_TO = 4


def start_orders(line) -> list[tuple[int, ...]]:
    """The rotation orders the descent starts from (:data:`ALL_ORDERS_UP_TO`)."""
    n = len(line.riders)
    if n <= ALL_ORDERS_UP_TO:
        return list(itertools.permutations(range(n)))
    by_cp = tuple(int(i) for i in np.argsort([-r.cp_w for r in line.riders], kind="stable"))
    return list(dict.fromkeys([tuple(range(n)), by_cp, by_cp[::-1]]))


def descend(line, lead, rules, space, start: Outcome, cache: dict, max_rounds, budget: Budget, used: int = 0):
    """Steepest descent from ``start``: each round races every move not seen yet in this descent
    (``cache`` keeps every decision raced, by any descent) and takes the fastest if it gains,
    until ``budget`` is spent (``used`` races before this descent count against it);
    (best, evaluations, rounds, times)."""
    best, evaluations, rounds, history = start, 0, 0, [start.finish_time_s]
    seen = {start.decisions}
    while rounds < max_rounds and math.isfinite(best.finish_time_s):
        rounds += 1
        round_best = best
        for cand in moves(best.decisions, rules, space):
            if budget.spent(used + evaluations):
                break  # within the round too: a round on a long course may outlast a start's share
            if cand in seen:
                continue
            seen.add(cand)
            if cand in cache:
                out = cache[cand]
            else:
                same = cand.shape == best.decisions.shape and cand.gain == best.decisions.gain
                out = best_scale(line, lead, cand, rules, hint=best.scale if same else None)
                evaluations += out.evaluations
                cache[cand] = replace(out, race=None)  # its trace is kept only while it is the best
            if out.finish_time_s < round_best.finish_time_s - MIN_GAIN_S:
                round_best = out
        if round_best is best:
            break
        best = round_best
        history.append(best.finish_time_s)
        if budget.spent(used + evaluations):
            break
    return best, evaluations, rounds, history


def _start_sequence(starts):
    """The best start of each shape (fastest first), then every other start (fastest first)."""
    ranked = sorted(starts, key=lambda o: o.finish_time_s)
    firsts = list({(o.decisions.shape, o.decisions.gain): o for o in reversed(ranked)}.values())
    firsts.sort(key=lambda o: o.finish_time_s)
    return firsts + [o for o in ranked if all(o is not f for f in firsts)]


def optimise(line, lead, rules: Rules, space: Space, max_rounds=50, budget: Budget | None = None) -> TeamPlan:
    """The discrete search (module docstring): the baselines, then a steepest descent from the
    better one's pulls in each start order (:func:`start_orders`) and each lead-power shape; the
    fastest. Stops starting descents (and a descent its rounds) once ``budget`` is spent (the
    baselines and the starts are always raced). :func:`ttpace.planning.team_refine.plan` refines
    its best with continuous moves."""
    t0 = time.perf_counter()
    budget = budget or Budget()
    equal, prop = baselines(line, lead, rules, space)
    base = min((equal, prop), key=lambda o: o.finish_time_s)
    best, evaluations = base, equal.evaluations + prop.evaluations
    cache, history, rounds = {}, [base.finish_time_s], 0
    stretch = (1.0,) * lead.n_stretches if space.stretch_choices else ()
    starts = []
    for order in start_orders(line):
        for shape, gain in space.shapes:
            if base.decisions is None:
                continue
            d = replace(base.decisions, order=order, shape=shape, gain=gain, stretch=stretch)
            if d in cache:
                continue
            start = best_scale(line, lead, d, rules)
            cache[d] = replace(start, race=None)
            evaluations += start.evaluations
            starts.append(start)
    # Each shape's best start first, each of those with an equal share of what is left of the
    # budget: on a short budget the first descent (constant speed, which descends poorly on a
    # hilly course) otherwise spent it all before another shape was tried.
    for k, start in enumerate(_start_sequence(starts)):
        if budget.spent(evaluations):
            break
        share = budget.share(evaluations, 1.0 / max(1, len(space.shapes) - k))
        found, n_eval, n_rounds, _ = descend(line, lead, rules, space, start, cache, max_rounds, share, evaluations)
        evaluations += n_eval
        rounds += n_rounds
        if found.finish_time_s < best.finish_time_s - MIN_GAIN_S:
            best = found
            history.append(best.finish_time_s)
    if best.race is None:  # found again from the cache, which keeps no traces: race it again
        best = best_scale(line, lead, best.decisions, rules, hint=best.scale)
    return TeamPlan(best, equal, prop, evaluations, time.perf_counter() - t0, rounds, history)


def brute_force(line, lead, rules: Rules, space: Space, extra_pull_m=None) -> Outcome:
    """The best decision over every order, pull split (the grid's lengths per rider, and his
    ``extra_pull_m`` if given), drop (each rider: none or a drop choice), shape and factor of each
    stretch's lead power (``space.stretch_choices``, if any), each at its best scale: the
    optimiser's reference on small problems."""
    n = len(line.riders)
    choices = [sorted(set(space.pull_choices_m) | ({float(extra_pull_m[i])} if extra_pull_m is not None else set()))
               for i in range(n)]
    best = Outcome(None, math.nan, math.inf)
    drop_options = (math.inf, *space.drop_choices_m) if rules.allow_drops else (math.inf,)
    stretches = (list(itertools.product(space.stretch_choices, repeat=lead.n_stretches)) if space.stretch_choices
                 else [()])
    grid = itertools.product(itertools.permutations(range(n)), itertools.product(*choices),
                             itertools.product(drop_options, repeat=n), space.shapes, stretches)
    for order, pulls, drops, (shape, gain), stretch in grid:
        d = Decisions(order, tuple(float(x) for x in pulls), tuple(float(x) for x in drops), shape, gain,
                      tuple(float(x) for x in stretch))
        if not allowed(d, rules):
            continue
        out = best_scale(line, lead, d, rules)
        if out.finish_time_s < best.finish_time_s:
            best = out
    return best
