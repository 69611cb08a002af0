"""Fatigue models: how the rider's energy E in [0, 1] changes with power.

Every model is written in one form the simulator's kernel integrates,
``dE/dt = r_const(P) + r_lin(P) (1 − E)`` [1/s], plus the power an exhausted
rider (E = 0) can still hold, :func:`exhausted_power_w`. E starts at 1 and is
kept in [0, 1].

``curve`` (the default): consistent with the rider's own Omni-PD curve
    Let ``T(P)`` be the full inverse of the Omni-PD curve (Puchowicz, Baker and
    Clarke 2020), *including* its ``− A ln(t/T_CPmax)`` term past T_CPmax, so that
    ``T`` is finite at CP and below (:func:`curve_time_to_exhaustion_s`). Write
    ``g(P) = −r_const(P) − r_lin(P)``, the fastest the energy can fall at power P.
    With ``T_r = 3600 s`` (:data:`CURVE_TANGENT_S`), ``P_r = P(T_r)`` and ``s`` the
    slope of ``1/T(P)`` at ``P_r``:

    - ``P >= P_r``: ``r_const = −1/T(P)``, ``r_lin = 0``: at constant power the time to
      exhaustion is the curve's, exactly (1 s to 60 min);
    - ``P0 <= P < P_r``: ``r_const = −s (P − P0)``, ``r_lin = 0``: the tangent to
      ``1/T`` at ``P_r``, which reaches 0 at ``P0 = P_r − 1/(s T_r)``, below CP;
    - ``P < P0``: ``r_const = 0``, ``r_lin = s (P0 − P)``: recovery in the form of
      Skiba et al. 2015's differential W'bal, ``dW'bal/dt = (CP − P)(W' − W'bal)/W'``,
      with its threshold CP replaced by ``P0`` and its ``1/W'`` by ``s``;
    - an exhausted rider holds ``P0`` (holding it costs nothing).

    Why this keeps every effort within the curve: ``g`` is convex on [0, Pmax)
    (``1/T`` is convex above ``P_r``; below it ``g`` is the tangent line, continued
    through zero by the recovery term), and over any window of length τ the energy
    falls by at most 1, while ``dE/dt <= −g(P)`` because ``1 − E <= 1``.
    So ``mean g(P) <= 1/τ``, and by Jensen ``g(mean P) <= mean g(P) <= 1/τ = g(P(τ))``
    for τ <= T_r: no pacing averages more than ``P(τ)`` over any window up to an
    hour. The kernel's cap (an exhausted rider holds ``P0``, where ``g = 0``) keeps
    the same inequality.

    Where it departs, and why: past 60 min the tangent lies below ``1/T``, so a
    constant power held longer than an hour lasts longer than the curve says (Ganna's
    90-min power, 443.3 W, lasts 97.6 min). Recovery starts at ``P0``, below CP (Ganna:
    422.1 W against CP 464.4 W; an exhausted rider holds P0, not CP), and is slower than
    Skiba's: ``1/s`` is ``W' + A T_r`` (the curve's exponential term is negligible at an
    hour) instead of W' (Ganna: 124.3 kJ against 34.3 kJ), and Bartram et al. 2018 found
    elite cyclists recover faster still than Skiba's constants. That is the price of a
    single energy state with the A term: the curve drains at 1/T(CP) > 0 at CP (Ganna:
    T(CP) = 2,893 s), so any faster recovery makes ``g`` concave at the recovery
    threshold and lets on/off efforts average more than the curve.
    :func:`worst_on_off_ratio` measures it by brute force: with this model no two-level
    effort beats the curve at any duration (to 1e-9); with Skiba's rate ``1/W'`` below
    P0 instead, 64 on/off cycles over 3,400 s average 1.8 % (Ganna), 2.9 % (van der
    Poel), 2.2 % (Dygert) above the curve's 3,400-s power (the function's default grid;
    riders fitted from data/riders). Short efforts (minutes) are untouched by the
    choice: the drain above P_r is the curve's either way.

    A consequence for pacing: recovery in Skiba's form is fastest when the tank is
    emptiest (the ``(1 − E)`` factor), so the optimum spends early and recovers more on
    every later descent. On Tokyo (Ganna, calm) the plan optimised with each lap free
    (``optimizer.laps: free``) has its second lap 2.2 % lower in mean power than its first
    (+0.69 % in time, :func:`ttpace.planning.plan_tables.lap_table`). Re-optimised with no recovery below
    P0 the laps differ by 0.3 % in power; with recovery ``s (P0 − P)`` or half that at
    every E (no faster when emptier, unlike the published kinetics: Ferguson et al. 2010
    saw W' refill quickly at first, then slower) by 0.9 % and 1.0 %
    (``benchmarks/lap_balance.py``, README "Laps"). The early spending gains 1.8 s and
    costs 11.3 s if there is no recovery below P0, so the default plan gives every lap the
    same targets (:func:`ttpace.planning.optimize.best_plan`): laps −0.2 % / −0.4 %.

``paper`` (the MCM paper, DESIGN.md): ``r_const = −1/f⁻¹(P)`` above CP, with f⁻¹
:func:`ttpace.model.power_models.omni_pd_time_to_exhaustion`, the inverse of the Omni-PD
curve with its A term (past T_CPmax) but ``inf`` at and below CP (Ganna at 470 W:
2,494 s; without the A term it would be 6,125 s), and ``(CP − P)/(7200 CP)`` at or
below CP; ``r_lin = 0``. ``wbal`` (Skiba et al. 2015, differential W'bal):
``r_const = −(P − CP)/W'`` above CP, ``r_lin = (CP − P)/W'`` below it. Both let an
exhausted rider hold CP, for ever.

References
----------
Puchowicz M. J., Baker J., Clarke D. C. (2020). Development and field validation of
an omni-domain power-duration model. J. Sports Sci. 38(7), 801-813.
doi:10.1080/02640414.2020.1735609
Skiba P. F., Fulford J., Clarke D. C., Vanhatalo A., Jones A. M. (2015). Intramuscular
determinants of the ability to recover work capacity above critical power. Eur. J.
Appl. Physiol. 115(4), 703-713.
Ferguson C., Rossiter H. B., Whipp B. J., Cathcart A. J., Murgatroyd S. R., Ward S. A.
(2010). Effect of recovery duration from prior exhaustive exercise on the parameters of the
power-duration relationship. J. Appl. Physiol. 108(4), 866-874.
Bartram J. C., Thewlis D., Martin D. T., Norton K. I. (2018). Accuracy of W' recovery
kinetics in high performance cyclists: modeling intermittent work capacity. Int. J.
Sports Physiol. Perform. 13(6), 724-728.
"""

from __future__ import annotations

import numpy as np

from ttpace.model.power_models import TCPMAX_S, omni_pd_power, omni_pd_time_to_exhaustion
from ttpace.params.quantities import FATIGUE_MODELS

#: The duration up to which the ``curve`` model matches the curve exactly [s].
CURVE_TANGENT_S = 3600.0
#: Shortest time to exhaustion the ``curve`` model uses [s]: at and above Pmax the curve
#: gives 0, and the kernel needs a finite rate (one step empties the rider either way).
_MIN_TTE_S = 1e-3


def _omni(rider):
    return float(rider["cp_w"]), float(rider["w_prime_j"]), float(rider["pmax_w"]), float(rider["a_w"])


def curve_time_to_exhaustion_s(power_w, rider: dict):
    """Time for which the Omni-PD curve, A term included, says ``power_w`` can be held [s].

    The root of ``P(t) = power_w`` for every power below Pmax, also at and below CP
    (where :func:`ttpace.model.power_models.omni_pd_time_to_exhaustion` says ``inf``):
    with ``A > 0`` the curve falls below CP after a finite time. ``P >= Pmax`` gives 0;
    with ``A = 0``, ``P <= CP`` gives ``inf``.

    Parameters
    ----------
    power_w : array [W]
    rider : dict  fitted Omni-PD rider (``cp_w, w_prime_j, pmax_w, a_w``)
    """
    cp, wp, pmax, a = _omni(rider)
    p = np.asarray(power_w, dtype=float)
    if a <= 0:
        return omni_pd_time_to_exhaustion(p, cp, wp, pmax, a)
    out = np.where(p >= pmax, 0.0, np.nan)
    inside = p < pmax
    if inside.any():
        target = p[inside]

        def excess(log_t, target):
            return omni_pd_power(np.exp(log_t), cp, wp, pmax, a) - target

        lo = np.full(target.shape, np.log(1e-9))
        # Far enough out that the A term takes the curve below any power asked for.
        hi = np.full(target.shape, np.log(TCPMAX_S) + (cp + wp / TCPMAX_S - min(target.min(), 0.0)) / a + 1.0)
        # Imported here: scipy.optimize (with scipy.spatial) costs a quarter of a second to import, and
        # the jobs that draw, tabulate or export import this module without inverting the curve.
        from scipy.optimize import elementwise

        res = elementwise.find_root(excess, (lo, hi), args=(target,),
                                    tolerances=dict(xatol=0.0, xrtol=4 * np.finfo(float).eps, fatol=0.0, frtol=0.0))
        t = np.where(excess(lo, target) < 0, 0.0, np.exp(res.x))
        out[inside] = t
    return out


def _curve_slope_wps(t_s, rider):
    """dP/dt of the Omni-PD curve at duration t [W/s] (negative)."""
    cp, wp, pmax, a = _omni(rider)
    k = (pmax - cp) / wp
    t = float(t_s)
    slope = -wp / t ** 2 * -np.expm1(-k * t) + wp * k * np.exp(-k * t) / t
    return slope - (a / t if t > TCPMAX_S else 0.0)


def curve_parameters(rider: dict) -> dict:
    """The numbers of the ``curve`` model for a rider (see the module docstring).

    Returns ``tangent_s`` (T_r) [s], ``tangent_power_w`` (P_r) [W], ``slope_per_ws`` (s)
    [1/(W s)], ``recovery_threshold_w`` (P0) [W], and ``equivalent_w_prime_j`` (1/s) [J].
    """
    t_r = CURVE_TANGENT_S
    p_r = float(omni_pd_power(t_r, *_omni(rider)))
    s = 1.0 / (t_r ** 2 * -_curve_slope_wps(t_r, rider))  # d(1/T)/dP = −T'(P)/T² with T'(P) = 1/P'(T)
    return {"tangent_s": t_r, "tangent_power_w": p_r, "slope_per_ws": s,
            "recovery_threshold_w": p_r - 1.0 / (s * t_r), "equivalent_w_prime_j": 1.0 / s}


def _curve_rates(p, rider, recovery_slope_per_ws=None):
    c = curve_parameters(rider)
    p_r, s, p0 = c["tangent_power_w"], c["slope_per_ws"], c["recovery_threshold_w"]
    s_rec = s if recovery_slope_per_ws is None else recovery_slope_per_ws
    uniq, inv = np.unique(p, return_inverse=True)  # plans repeat a few levels: invert each once
    high = uniq >= p_r
    r_const = np.where(uniq >= p0, -s * (uniq - p0), 0.0)
    if high.any():
        r_const[high] = -1.0 / np.maximum(curve_time_to_exhaustion_s(uniq[high], rider), _MIN_TTE_S)
    r_lin = np.where(uniq < p0, s_rec * (p0 - uniq), 0.0)
    return r_const[inv].reshape(p.shape), r_lin[inv].reshape(p.shape)


def rates(power_w, rider: dict, model: str):
    """(r_const, r_lin) of ``dE/dt = r_const + r_lin (1 − E)`` for each power [1/s].

    Parameters
    ----------
    power_w : array [W]
    rider : dict  fitted Omni-PD rider (``cp_w, w_prime_j, pmax_w, a_w``)
    model : str  one of :data:`FATIGUE_MODELS`
    """
    p = np.asarray(power_w, dtype=float)
    cp, wp = float(rider["cp_w"]), float(rider["w_prime_j"])
    if model == "curve":
        return _curve_rates(p, rider)
    if model == "wbal":
        return np.where(p > cp, -(p - cp) / wp, 0.0), np.where(p < cp, (cp - p) / wp, 0.0)
    if model != "paper":
        raise ValueError(f"unknown fatigue model {model!r} (known: {', '.join(FATIGUE_MODELS)})")
    uniq, inv = np.unique(p, return_inverse=True)
    tte = omni_pd_time_to_exhaustion(uniq, cp, wp, float(rider["pmax_w"]), float(rider["a_w"]))
    with np.errstate(divide="ignore"):
        r = np.where(uniq > cp, -1.0 / tte, (cp - uniq) / (7200.0 * cp))
    return r[inv].reshape(p.shape), np.zeros(p.shape)


def exhausted_power_w(rider: dict, model: str) -> float:
    """The most an exhausted rider (E = 0) can hold [W].

    CP for ``paper`` and ``wbal``; the recovery threshold P0 for ``curve``, where
    holding the power neither costs nor restores energy.
    """
    if model == "curve":
        return float(curve_parameters(rider)["recovery_threshold_w"])
    return float(rider["cp_w"])


def energy_after(power_w, duration_s, rider: dict, model: str, rates_fn=None, path=False):
    """Energy after riding constant-power pieces from E = 1, solved exactly piece by piece.

    Within a piece ``dE/dt = r_c + r_l (1 − E)`` is linear, so ``1 − E`` relaxes
    exponentially to ``−r_c/r_l`` (or changes linearly when ``r_l = 0``). No exhausted
    cap: the returned minimum says whether the rider lasted.

    Parameters
    ----------
    power_w, duration_s : array (pieces,) or (n, pieces) [W], [s]
    rates_fn : callable, optional  ``power -> (r_const, r_lin)``; default :func:`rates`

    Returns
    -------
    (final, lowest) : arrays of E at the end and the lowest E at any piece end [-],
        unclipped below 0 (E is clipped at 1 as in the kernel); with ``path``, (E at each
        piece's end, shape (n, pieces), lowest).
    """
    p = np.atleast_2d(np.asarray(power_w, float))
    d = np.broadcast_to(np.atleast_2d(np.asarray(duration_s, float)), p.shape)
    rc, rl = (rates_fn or (lambda x: rates(x, rider, model)))(p)
    x = np.zeros(p.shape[0])  # 1 − E
    lowest = np.ones(p.shape[0])
    ends = np.empty(p.shape) if path else None
    for j in range(p.shape[1]):
        c, r, h = rc[:, j], rl[:, j], d[:, j]
        with np.errstate(divide="ignore", invalid="ignore"):
            decay = np.exp(-r * h)
            relaxed = -c / r + (x + c / r) * decay
        x = np.where(r > 0, relaxed, x - c * h)
        x = np.maximum(x, 0.0)
        lowest = np.minimum(lowest, 1.0 - x)
        if path:
            ends[:, j] = 1.0 - x
    return (ends if path else 1.0 - x), lowest


def worst_on_off_ratio(rider: dict, duration_s: float, model="curve", rates_fn=None, n_off=41, n_frac=39,
                       cycles=(1, 2, 3, 5, 8, 16, 32, 64)):
    """Best mean power of two-level on/off efforts over ``duration_s``, over the curve's power [-].

    Brute force over the off power (0 to Pmax), the fraction of time on and the
    number of cycles (each cycle: on, then off); for each, the highest on power the
    rider lasts (E >= 0 throughout, from E = 1) is found by bisection (lasting is
    monotone in the on power). A ratio above 1 is an effort the model allows and
    the rider's curve does not. Returns ``(ratio, detail)``.
    """
    cp, wp, pmax, a = _omni(rider)
    curve_w = float(omni_pd_power(duration_s, cp, wp, pmax, a))
    off, f = np.meshgrid(np.linspace(0.0, pmax, n_off), np.linspace(0.025, 1.0, n_frac), indexing="ij")
    off, f = off.ravel(), f.ravel()
    best, detail = -np.inf, {}
    for n_cyc in cycles:
        period = duration_s / n_cyc
        d = np.tile(np.column_stack([f * period, (1 - f) * period]), (1, n_cyc))
        lo, hi = off.copy(), np.full(off.shape, pmax)
        lasts_lo = energy_after(np.tile(np.column_stack([lo, off]), (1, n_cyc)), d, rider, model, rates_fn)[1] >= 0
        for _ in range(40):  # 40 halvings of Pmax: far below a milliwatt
            mid = 0.5 * (lo + hi)
            ok = energy_after(np.tile(np.column_stack([mid, off]), (1, n_cyc)), d, rider, model, rates_fn)[1] >= 0
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        mean = np.where(lasts_lo, f * lo + (1 - f) * off, -np.inf)
        i = int(np.argmax(mean))
        if mean[i] > best:
            best = float(mean[i])
            detail = {"on_w": float(lo[i]), "off_w": float(off[i]), "on_fraction": float(f[i]),
                      "cycles": n_cyc, "mean_w": best, "curve_w": curve_w}
    return best / curve_w, detail
