"""Fitting a rider: the Omni-PD model and the classic ones, least squares on a power curve.

The model stage's, not the inputs': a fit is of :mod:`ttpace.model.power_models`; the power curve
and the rider card it fits are read by :mod:`ttpace.inputs.rider`. The bounds of the fit are the
power-model quantities (:data:`ttpace.params.quantities.POWER_MODEL`), the range the fitted rider
and ``--param cp_w=...`` are checked against too.
"""

from __future__ import annotations

import logging
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from ttpace.base.errors import InputError
from ttpace.base.provenance import sha256_of
from ttpace.inputs.rider import read_card, read_mmp
from ttpace.model import power_models as pm
from ttpace.params.quantities import POWER_MODEL

log = logging.getLogger(__name__)

#: A fitted W' below this is warned of [J]: the shipped riders' (published curves of elite
#: riders) are 21 and 34 kJ fitted, 16 kJ fixed from a published value; under 5 kJ the
#: curve's short efforts are almost surely not maximal (a rider's own rides without
#: sprints), not a property of the rider.
SMALL_W_PRIME_J = 5000.0
#: A fitted parameter whose standard error exceeds this fraction of its value is flagged.
POORLY_DETERMINED_REL_STDERR = 0.25
#: The fitted curve may lie above a point of CURVE_ABOVE_POINT_FROM_S or longer by this
#: fraction before it is said [-]: beyond it the fit follows the shorter efforts and plans of
#: that length ask more than the rides show (a coach's rider from two training rides: 8.9 %
#: above his best 30 min; the shipped riders at most 3.9 %, van der Poel's 18:34).
CURVE_ABOVE_POINT_FRACTION = 0.05
#: Points that check looks at [s]: the durations time trials are paced over, 10 to 60 min
#: (a 2-h ride's best 2 h is seldom all out: the curve above it says little).
CURVE_ABOVE_POINT_FROM_S, CURVE_ABOVE_POINT_TO_S = 600.0, 3600.0


def _bounds(names):
    """Lower and upper bounds of the fit of ``names``: the power-model quantities' ranges."""
    return [POWER_MODEL[n].low for n in names], [POWER_MODEL[n].high for n in names]


def _fit(model_fn, names, init, lower, upper, t, p, fixed, path):
    # Imported here, not with the module: lmfit imports scipy.stats, 0.9 s of every pipeline
    # job's start, and only the fit needs it (the other jobs read a fitted rider).
    import lmfit

    params = lmfit.Parameters()
    for n, v0, lo, hi in zip(names, init, lower, upper):
        if n in fixed:
            params.add(n, value=fixed[n], vary=False)
        else:
            params.add(n, value=v0, min=lo, max=hi)
    free = [n for n in names if n not in fixed]
    if len(t) < len(free):
        raise InputError(path, "", f"{len(t)} point(s) cannot fit {len(free)} free parameter(s) "
                         f"({', '.join(free)}); add points or fix parameters in the rider card (fit.fixed)")

    def residual(pars):
        return model_fn(t, *(pars[n].value for n in names)) - p

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # lmfit's correlation of a zero-residual fit
        result = lmfit.minimize(residual, params, method="least_squares")
    values = {n: float(result.params[n].value) for n in names}
    exactly_determined = len(t) == len(free)  # no residual degrees of freedom: no error estimate
    stderr = {}
    for n in names:
        se = result.params[n].stderr
        undefined = n in fixed or exactly_determined or se is None or not np.isfinite(se)
        stderr[n] = None if undefined else float(se)
    rmse = float(np.sqrt(np.mean(residual(result.params) ** 2)))
    return values, stderr, rmse, free


def fit_omni_pd(mmp: pd.DataFrame, fixed: dict | None = None, path="power curve") -> dict:
    """Least-squares Omni-PD fit (lmfit) with physical bounds; ``fixed`` pins parameters.

    Bounds keep CP > 0, W' > 0, A >= 0; Pmax > CP is checked on the result, and a
    fit that violates it is an error rather than a silent unphysical rider.
    """
    fixed = dict(fixed or {})
    t = mmp["duration_s"].to_numpy(float)
    p = mmp["power_w"].to_numpy(float)
    long = p[t >= 600].min() if (t >= 600).any() else 0.8 * p.min()
    cp0 = fixed.get("cp_w", 0.9 * long)
    if "pmax_w" in fixed and "cp_w" in fixed and fixed["pmax_w"] <= fixed["cp_w"]:
        raise InputError(path, "fit.fixed", "pmax_w must exceed cp_w")
    names = ("cp_w", "w_prime_j", "pmax_w", "a_w")

    def model(tt, cp, wp, pmax, a):
        return pm.omni_pd_power(tt, cp, wp, pmax, a)

    values, stderr, rmse, free = _fit(
        model, names, [cp0, 20000.0, max(1.5 * p.max(), cp0 * 2), 20.0], *_bounds(names), t, p, fixed, path)
    if values["pmax_w"] <= values["cp_w"]:
        raised = mmp.attrs.get("raised_points") or []
        why = (f" (the curve does not fall with duration: the envelope raised {len(raised)} of its {len(t)} points, "
               f"from {raised[0]['duration_s']:g} s on; a power curve is the best power held for each duration, "
               "lower the longer)") if raised else ""
        raise InputError(path, "", "fit gives Pmax <= CP; the data cannot fix a physical Omni-PD model" + why)
    for n in free:
        lo, hi = POWER_MODEL[n].low, POWER_MODEL[n].high
        # A parameter stuck on a bound was not fitted: the curve lies outside what a human rides.
        if lo > 0 and np.isclose(values[n], lo, rtol=1e-6) or np.isclose(values[n], hi, rtol=1e-6):
            raise InputError(path, "", f"the fit stops at the bound {n} = {values[n]:g} (allowed {lo:g} to {hi:g}); "
                             "the curve is not a human rider's (check its units)")
    poorly = [n for n in free if stderr[n] is None or stderr[n] > POORLY_DETERMINED_REL_STDERR * abs(values[n])]
    out = {**values, "tcpmax_s": pm.TCPMAX_S}
    out.update({f"{n}_stderr": stderr[n] for n in names})
    out.update(rmse_w=rmse, n_points=int(len(t)), n_free_parameters=len(free),
               fixed_parameters=sorted(fixed), poorly_determined=poorly)
    return out


def fit_classic(mmp: pd.DataFrame, path="power curve") -> list[dict]:
    """CP2 and Morton-3P fits of the same points; a model with too few points is reported, not fitted."""
    t = mmp["duration_s"].to_numpy(float)
    p = mmp["power_w"].to_numpy(float)
    rows = []
    specs = [
        ("cp2", pm.cp2_power, ("cp_w", "w_prime_j"), [0.9 * p.min(), 20000.0], *_bounds(("cp_w", "w_prime_j"))),
        ("morton3", pm.morton3_power, ("cp_w", "w_prime_j", "pmax_w"),
         [0.9 * p.min(), 20000.0, 1.5 * p.max()], *_bounds(("cp_w", "w_prime_j", "pmax_w"))),
    ]
    for name, fn, names, init, lo, hi in specs:
        row = {"model": name, "n_points": int(len(t))}
        if len(t) < len(names):
            row["note"] = f"needs {len(names)} points, has {len(t)}"
            rows.append(row)
            continue
        values, stderr, rmse, _ = _fit(fn, names, init, lo, hi, t, p, {}, path)
        row.update(values)
        row.update({f"{n}_stderr": stderr[n] for n in names})
        row["rmse_w"] = rmse
        rows.append(row)
    return rows


def fit_rider(mmp_path, card_path=None) -> dict:
    """Everything the rider rule writes: Omni-PD fit, classic fits, provenance."""
    mmp_path = Path(mmp_path)
    card = read_card(card_path) if card_path else None
    mmp = read_mmp(mmp_path)
    fixed = card.fixed if card else {}
    result = fit_omni_pd(mmp, fixed, mmp_path)
    result["classic"] = fit_classic(mmp, mmp_path)
    result["input_file"] = str(mmp_path)
    result["input_sha256"] = sha256_of(mmp_path)
    if card:
        result["card_file"] = str(card.path)  # as given: a path relative to the project, in the pipeline
        # Where it is on this machine too: a command run from another folder finds it there.
        result["card_file_resolved"] = str(card.path.resolve())
        result["card_sha256"] = sha256_of(card.path)
        result["card_name"] = card.name
        result["fit_note"] = card.fit_note
    result["points"] = mmp[["duration_s", "power_w"]].to_dict(orient="list")
    result["raised_points"] = mmp.attrs["raised_points"]  # points the envelope raised, as read
    if card is None:
        log.warning("%s: no rider card (no --card, no %s beside it): all four parameters fitted, none "
                    "fixed, and no card recorded to race with", mmp_path,
                    mmp_path.name.removesuffix(".mmp.csv") + ".yaml")
    # What a coach must check, kept in the fit (the report's front page and the end of a pipeline
    # run gather them: ttpace.outputs.run_warnings), not only in the job's log.
    result["warnings"] = []
    if result["w_prime_j"] < SMALL_W_PRIME_J and "w_prime_j" not in fixed:  # a fixed W' is the card's word
        check = (f"add rides with sprints and hard minutes, or fix w_prime_j in {card.path if card else 'a rider card'}"
                 " (fit.fixed)")
        message = (f"W' of {result['w_prime_j'] / 1000:.1f} kJ is under {SMALL_W_PRIME_J / 1000:.0f} kJ: a curve "
                   "whose short durations (1 s to a few minutes) are not all-out efforts gives this, and plans will "
                   "then allow almost nothing above CP")
        log.warning("%s: %s; %s", mmp_path, message, check)
        result["warnings"].append({"kind": "small_w_prime", "message": message + ".", "check": check})
    _warn_curve_above_points(result, mmp_path, card)
    return result


def _warn_curve_above_points(fit: dict, mmp_path, card):
    """Say where the fitted curve lies above a best on record of 10 to 60 min by more than
    :data:`CURVE_ABOVE_POINT_FRACTION` (the worst such point)."""
    t = np.asarray(fit["points"]["duration_s"], float)
    p = np.asarray(fit["points"]["power_w"], float)
    curve = pm.omni_pd_power(t, fit["cp_w"], fit["w_prime_j"], fit["pmax_w"], fit["a_w"])
    above = np.where((t >= CURVE_ABOVE_POINT_FROM_S) & (t <= CURVE_ABOVE_POINT_TO_S), curve / p - 1.0, -np.inf)
    i = int(np.argmax(above))
    if above[i] > CURVE_ABOVE_POINT_FRACTION:
        minutes, seconds = divmod(round(t[i]), 60)
        message = (f"the fitted curve is {above[i] * 100:.1f} % above the best {minutes}:{seconds:02d} on record "
                   f"({curve[i]:.0f} W against {p[i]:.0f} W): the fit follows the shorter efforts, so plans that long "
                   "ask more than these rides show (each plan says so, against_record)")
        check = f"add a long all-out effort, or fix cp_w in {card.path if card else 'a rider card'} (fit.fixed)"
        log.warning("%s: %s; %s", mmp_path, message, check)
        fit.setdefault("warnings", []).append({"kind": "curve_above_record", "message": message + ".",
                                               "check": check})
