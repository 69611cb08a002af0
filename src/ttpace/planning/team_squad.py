"""The roster screen: the best ``size`` riders of a larger squad, with a lower bound on every
team's time that never drops the best team.

The bound (:func:`lower_bound_s`). In any plan every rider who stays keeps within his curve, so
over the race's time T his mean power is at most his curve's ``P_i(T)`` (times 1 + the
simulator's error, the check's tolerance), and since ``t P_i(t)`` grows with t, a rider who drops
earlier did at most ``T P_i(T)`` of work too. What the line must do is at least: the drag of a
line of n riders (n from ``counted`` to ``size``: drops only shorten it) at its smallest, the
largest fractions of the drafting table paired with the smallest CdAs (the rearrangement
inequality), over a speed whose road integral ``∫ v² ds`` is at least ``L³/T²`` for a road of
length L ridden in time T (Hölder), at the thinnest air of the course and the tuck's CdA (a
coasting rider's, the lower); the rolling resistance and
climb of the riders who finish, at least ``counted`` of them, ``m g (C_rr L_h + Δh)`` (``L_h``
the model's ``Σ h cos θ`` and Δh its ``Σ h sin θ`` over the cells), the least of such sets;
less the kinetic energy of the start.
Braking, the standing start's acceleration, the changes of lead and every rider's own limit
(pooled here) only add to it. So ``η (1 + tol) T Σ P_i(T) ≥ ½ ρ_min F_min L³/T² + R_min`` holds in
every plan of the team, and its least root is a lower bound on the team's time.

Where it holds: the ``curve`` fatigue model (whose energy at or above 0 keeps the rider within
his curve over windows up to 1 h, :mod:`ttpace.model.fatigue`), calm air (a tailwind lowers the
drag), and times up to 3600 s (a bound found above is reported as 3600 s, which holds: no time
below it is possible). Elsewhere no team is screened out.

The screen (:func:`screen`): teams in order of their bound; each is planned until the next
bound is above the fourth best time found (the chosen team and the next three are exact under
the search's own budget), every team after it is dropped by the bound.

In chunks (:func:`chunks`, :func:`screen_chunk`, :func:`gather`): the teams in order of their
bound dealt round-robin into N chunks (each gets good and bad teams), each chunk screened on its
own (a job each on a cluster), and the best over the chunks taken. This is safe as long as the
bound is valid (:func:`bound_holds`): a team of the best :data:`KEEP` of all is among the best
:data:`KEEP` of its own chunk, whose KEEP-th best time is at least the overall KEEP-th, so its
bound (at most its time) is never above it and no chunk drops it; the gathered best KEEP are
those of one screen of every team. A team's plan depends only on the team (its search stops at a
count of races, not at a wall time), so the one-job run (:func:`ttpace.planning.team_files.
choose_team`) screens the same chunks in turn and gives the same numbers as the chunked one.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ttpace.model.power_models import omni_pd_power
from ttpace.planning.feasibility import SIMULATOR_ERROR

#: Longest race the bound is valid for [s]: the curve model keeps efforts within the curve up
#: to its tangent duration (``fatigue.CURVE_TANGENT_S``).
BOUND_MAX_S = 3600.0
#: Teams whose plans are kept and reported: the chosen one and the next three.
KEEP = 4


def course_terms(line) -> dict:
    """The course's numbers the bound takes, as the model has them: road length, ``Σ h cos θ``
    (rolling) and ``Σ h sin θ`` (climb) over its cells, the thinnest air, the tuck's CdA factor."""
    model = line.lead_model(0, len(line.riders))
    h = model.cells[:, 0]
    return {"road_m": float(h.sum()), "horizontal_m": float(np.sum(h * line._cos)),
            "rise_m": float(np.sum(h * line._sin)), "half_rho_min": float(np.min(line._half_rho)),
            "tuck": min(1.0, float(model.resolved.tuck_cda_factor))}


def min_drag_area_m2(cdas, fractions, counted, size) -> float:
    """Least ``Σ_pos f_pos × CdA`` of any line of ``counted`` to ``size`` of these riders [m²]."""
    c = np.sort(np.asarray(cdas, float))
    best = math.inf
    for n in range(counted, size + 1):
        f = np.sort(np.asarray(fractions[n], float))[::-1]
        best = min(best, float(np.sum(f * c[:n])))
    return best


def lower_bound_s(riders, fractions, counted, terms, g_mps2, start_speed_mps) -> float:
    """The bound of the module docstring on the time of a line of ``riders`` [s]."""
    res = [r.resolved for r in riders]
    f_min = min_drag_area_m2([x.cda_m2 for x in res], fractions, counted, len(riders))
    roll = sorted(x.moving_mass_kg * g_mps2 * (x.crr * terms["horizontal_m"] + terms["rise_m"])
                  - 0.5 * x.inertial_mass_kg * start_speed_mps ** 2 for x in res)
    need_fixed = sum(roll[:counted]) + sum(x for x in roll[counted:] if x < 0)
    eta = max(x.drivetrain_efficiency for x in res)
    cp = [(float(r.fitted["cp_w"]), float(r.fitted["w_prime_j"]), float(r.fitted["pmax_w"]), float(r.fitted["a_w"]))
          for r in riders]
    drag = terms["half_rho_min"] * terms["tuck"] * f_min * terms["road_m"] ** 3  # coasting in a tuck: less

    def surplus(t):
        supply = eta * (1 + SIMULATOR_ERROR) * t * sum(float(omni_pd_power(t, *p)) for p in cp)
        return supply - drag / (t * t) - need_fixed

    lo, hi = 1.0, BOUND_MAX_S
    if surplus(hi) < 0:
        return BOUND_MAX_S
    if surplus(lo) >= 0:
        return lo
    while hi - lo > 1e-6 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if surplus(mid) < 0 else (lo, mid)
    return lo


def bound_holds(params) -> bool:
    """Whether the bound is valid for these model parameters (module docstring)."""
    return params.fatigue == "curve" and params.wind_speed_mps == 0


def teams_of(roster, size, must_finish) -> list[tuple[str, ...]]:
    """Every team of ``size`` of the roster that holds every rider who must finish."""
    rest = [r for r in roster if r not in must_finish]
    return [tuple(r for r in roster if r in set(must_finish) | set(extra))
            for extra in itertools.combinations(rest, size - len(must_finish))]


def screen(teams, bound_of, plan_of, screening=True):
    """Plan teams in order of their bound until the next bound is above the :data:`KEEP`-th best
    time; returns (the planned teams, best first, each ``(team, time, bound, plan)``, the number
    dropped by the bound)."""
    bounds = {t: (bound_of(t) if screening else 0.0) for t in teams}
    order = sorted(teams, key=lambda t: bounds[t])
    planned = []
    for k, team in enumerate(order):
        times = sorted(p[1] for p in planned)
        if len(times) >= KEEP and bounds[team] > times[KEEP - 1]:
            return sorted(planned, key=lambda p: p[1]), len(order) - k
        plan = plan_of(team)
        planned.append((team, plan.best.finish_time_s, bounds[team], plan))
    return sorted(planned, key=lambda p: p[1]), 0


def chunks(teams, bounds: dict, n_chunks: int) -> list[list]:
    """The teams in ``n_chunks`` chunks: in order of their bound (ties in the order of ``teams``)
    dealt round-robin, chunk k (from 0) the k-th, (k + N)-th... of that order; a chunk may be empty."""
    order = sorted(teams, key=lambda t: bounds[t])
    return [order[k::n_chunks] for k in range(n_chunks)]


def screen_chunk(chunk, bounds: dict, plan_of):
    """One chunk screened (:func:`screen`, its teams in the order :func:`chunks` gives them):
    (rows, each ``{"team", "finish_time_s", "lower_bound_s", "evaluations"}``, best first; the number
    dropped by the bound)."""
    planned, dropped = screen(chunk, bounds.get, plan_of)
    rows = [{"team": list(t), "finish_time_s": float(time_s), "lower_bound_s": float(b),
             "evaluations": int(plan.evaluations)} for t, time_s, b, plan in planned]
    return rows, dropped


def gather(rows_per_chunk) -> list[dict]:
    """Every chunk's planned teams, best first (ties: the team that comes first in name order)."""
    rows = [r for rows in rows_per_chunk for r in rows]
    return sorted(rows, key=lambda r: (r["finish_time_s"], r["team"]))
