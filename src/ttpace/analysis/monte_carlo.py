"""The validation's Monte Carlo: each uncertain input of a race, its draws, the races they run, the tornado.

What each sample races (``ride``, validation.ride): the plan optimised for the nominal
conditions, every target times one multiple. The question a prediction answers is "how
fast will this rider be, riding the plan we give him", and a rider paces by effort: a plan
in absolute watts would exhaust a rider weaker than we think (or waste one who is
stronger), which measures our plan's mismatch, not the race.

- ``fastest-multiple`` (the default): the multiple with which the sample rider finishes
  soonest (:func:`fastest_multiple`): the plan's shape ridden to the sample's own tank, as a
  rider paces by feel; under ``curve`` the highest multiple that never empties him before the
  line.
- ``cp-scaled``: the sample rider's CP over the nominal CP. A draw that changes the mix of
  CP and W' then rides at the wrong effort: with a low 4-min point the tank runs dry early
  (Ganna, Tokyo: 3,388.1 s, where scaled by the curve's power at the race's duration the
  plan took 3,374.0 s and re-optimised 3,362.7 s), with a low A it finishes with a sixth of
  it unspent.

Re-optimising every sample would answer "how fast could the sample rider be at best"; near
the optimum the finishing time is flat in the plan (first-order optimality), so the plan
ridden to the sample's tank differs from it by second-order amounts, which is measured on a
few samples (``reoptimise_check``) and reported.

Sampling: one uniform number per input and sample from a seeded
``numpy.random.Generator``, mapped through the input's inverse distribution
function, so the tornado's 5 % and 95 % points are the same distributions'.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd
from scipy import stats

from ttpace.analysis.race_inputs import DAY_QUANTITIES, GRIP_LABELS, DayQuantity, RaceDay
from ttpace.base.errors import InputError
from ttpace.inputs.grid import has_headings
from ttpace.model import physics as ph
from ttpace.model.race_model import RaceModel
from ttpace.model.rider_fit import fit_omni_pd
from ttpace.params.config import OptimizerConfig
from ttpace.params.model_params import PARAM_RANGES, ModelParams
from ttpace.planning.optimize import optimise, power_levels

#: Quantiles of the tornado and of the interval.
LOW_Q, HIGH_Q = 0.05, 0.95
#: Inputs that are model parameters of the same name (the others: the day's air, the curve).
MODEL_INPUTS = ("mass_kg", "bike_mass_kg", "cda_m2", "crr", "drivetrain_efficiency", "temperature_c",
                "wind_speed_mps", "wind_from_deg", *GRIP_LABELS)

# ---------------------------------------------------------- the inputs


@dataclass
class Uncertain:
    """One uncertain input: a frozen distribution, its nominal value and what it is."""

    name: str
    label: str
    dist: object  # scipy frozen distribution (ppf)
    nominal: float
    why: str

    def at(self, u):
        return self.dist.ppf(u)


def _frozen(spec, centre):
    kind = spec["distribution"]
    if kind == "normal":
        sd = float(spec["sd"])
        lo = (float(spec["min"]) - centre) / sd if "min" in spec else -np.inf
        hi = (float(spec["max"]) - centre) / sd if "max" in spec else np.inf
        return stats.truncnorm(lo, hi, loc=centre, scale=sd)
    if kind == "lognormal":
        return stats.lognorm(float(spec["sigma"]), scale=centre)
    low, high = float(spec["low"]), float(spec["high"])
    if kind == "uniform":
        return stats.uniform(low, high - low)
    mode = min(max(centre, low), high)  # triangular: mode at the model's value
    return stats.triang((mode - low) / (high - low), loc=low, scale=high - low)


class _Point:
    """A degenerate distribution (an exact value)."""

    def __init__(self, v):
        self.v = float(v)

    def ppf(self, u):
        return np.full(np.shape(u), self.v) if np.ndim(u) else self.v


def _day_dist(q: DayQuantity, key):
    """The day's value drawn: uniform on low..high, else normal cut at its quantity's range."""
    quantity = DAY_QUANTITIES[key]
    lo, hi = (None, None) if quantity is None else (quantity.low, quantity.high)
    if q.low is not None:
        return stats.uniform(q.low, q.high - q.low)
    if not q.sd:
        return _Point(q.value)
    a = -np.inf if lo is None else (lo - q.value) / q.sd
    b = np.inf if hi is None else (hi - q.value) / q.sd
    return stats.truncnorm(a, b, loc=q.value, scale=q.sd)


@dataclass
class RaceSetup:
    """Everything one (race-day entry, model) Monte Carlo needs."""

    entry: str
    day: RaceDay
    course: pd.DataFrame
    segments: pd.DataFrame
    card: object
    mmp: pd.DataFrame
    fit: dict
    params: ModelParams  # nominal, with the day's weather
    inputs: list = field(default_factory=list)
    point_cols: list = field(default_factory=list)  # input names of the curve's points
    fixed_cols: list = field(default_factory=list)  # input names of the card's fixed parameters
    notes: list = field(default_factory=list)


def build_inputs(setup: RaceSetup, priors: dict) -> list[Uncertain]:
    """Every uncertain input of one race under one model, each centred on what the model uses."""

    p, card, q = setup.params, setup.card, setup.day.quantities
    generic = priors["inputs"]
    rider_priors = priors["riders"].get(setup.day.rider)
    priors_file = priors.get("path", "priors")
    if rider_priors is None:
        raise InputError(priors_file, f"riders.{setup.day.rider}", "missing: the validation needs "
                         "this rider's spreads (points: default and why; a prior for each parameter the card "
                         "fixes; see the other riders there)")
    dry = ph.resolve(replace(p, rain=False), card)
    realistic = p.physics != "paper"
    mass = p.mass_kg if p.mass_kg is not None else card.mass_kg
    out = [Uncertain("mass_kg", "rider mass [kg]", _frozen({**generic["mass_kg"], "min": 30.0}, mass), mass,
                     generic["mass_kg"]["why"])]
    if realistic:
        bike = dry.moving_mass_kg - mass
        out += [
            Uncertain("bike_mass_kg", "bike mass [kg]", _frozen({**generic["bike_mass_kg"], "min": 5.0}, bike), bike,
                      generic["bike_mass_kg"]["why"]),
            Uncertain("cda_m2", "CdA [m²]", _frozen({**generic["cda_m2"], "min": 0.1}, dry.cda_m2), dry.cda_m2,
                      generic["cda_m2"]["why"]),
            Uncertain("crr", "C_rr (dry) [-]", _frozen(generic["crr"], dry.crr), dry.crr, generic["crr"]["why"]),
            Uncertain("drivetrain_efficiency", "drivetrain efficiency [-]",
                      _frozen(generic["drivetrain_efficiency"], dry.drivetrain_efficiency),
                      dry.drivetrain_efficiency, generic["drivetrain_efficiency"]["why"]),
        ]
        for key, label in (("temperature_c", "air temperature [°C]"),
                           ("sea_level_pressure_hpa", "sea-level pressure [hPa]"),
                           ("relative_humidity_pct", "relative humidity [%]")):
            out.append(Uncertain(key, label, _day_dist(q[key], key), q[key].value, q[key].source))
    # Grip: the one parameter that sets the corners in this model on this day's road (the
    # realistic profile's lateral limit, the paper's friction), centred on the limit it resolves to.
    grip_key = ph.cornering_limit_param(p)
    grip = getattr(p, grip_key)
    if grip is None:  # the profile's default lateral limit
        grip = ph.resolve(p, card).cornering_mu * p.g_mps2
    # Truncated at the simulator's lowest accepted value (physics.PARAM_RANGES), far in the tail.
    low = PARAM_RANGES[grip_key].low
    out.append(Uncertain(grip_key, GRIP_LABELS[grip_key], _frozen({**generic[grip_key], "min": low}, grip), grip,
                         generic[grip_key]["why"]))
    if has_headings(setup.course):
        for key, label in (("wind_speed_mps", "wind speed [m/s]"), ("wind_from_deg", "wind direction [°]")):
            out.append(Uncertain(key, label, _day_dist(q[key], key), q[key].value, q[key].source))
    else:
        setup.notes.append("profile course (no headings): wind not sampled")
    sd = rider_priors["point_sd"]
    setup.point_cols = []
    for d, pw in zip(setup.mmp["duration_s"], setup.mmp["power_w"]):
        frac = sd.get(f"{d:g}", sd.get("default"))
        if frac is None:
            raise InputError(priors_file, f"riders.{setup.day.rider}.points", f"no spread for the {d:g} s point "
                             "(give default)")
        name = f"point_{d:g}s"
        setup.point_cols.append(name)
        out.append(Uncertain(name, f"curve point {d:g} s ({pw:g} W) [W]",
                             _frozen({"distribution": "normal", "sd": frac * pw, "min": 1.0}, pw), pw,
                             rider_priors["points_why"]))
    setup.fixed_cols = []
    for k, v in card.fixed.items():
        spec = rider_priors["fixed"].get(k)
        if spec is None:
            raise InputError(priors_file, f"riders.{setup.day.rider}.fixed.{k}", "missing: the card fixes it, "
                             "so the validation needs its prior")
        name = f"fixed_{k}"
        setup.fixed_cols.append(name)
        out.append(Uncertain(name, f"{k} (fixed in the card)", _frozen(spec, v), v, spec["why"]))
    return out


# ----------------------------------------------------------- sampling


def _rider_fit(setup: RaceSetup, values: dict):
    """The Omni-PD rider of one draw: the points and fixed parameters drawn, refitted."""

    mmp = setup.mmp.copy()
    mmp["power_w"] = [values[c] for c in setup.point_cols]
    # A draw can reorder close points; the fit needs a non-increasing curve, as MMP is.
    mmp["power_w"] = np.minimum.accumulate(mmp["power_w"].to_numpy())
    fixed = {c[len("fixed_"):]: values[c] for c in setup.fixed_cols}
    return fit_omni_pd(mmp, fixed, "validation draw")


def sample_model(setup: RaceSetup, values: dict):
    """RaceModel and rider of one draw (``values``: input name -> value; absent means nominal)."""

    changes = {k: values[k] for k in MODEL_INPUTS if k in values}
    # The day's air goes to the simulator as air, which computes moist-air density per cell.
    if "sea_level_pressure_hpa" in values:
        changes["pressure_hpa"] = values["sea_level_pressure_hpa"]
    if "relative_humidity_pct" in values:
        changes["relative_humidity"] = values["relative_humidity_pct"] / 100.0
    params = replace(setup.params, **changes)
    rider = setup.fit if not (setup.point_cols or setup.fixed_cols) else _rider_fit(setup, values)
    return RaceModel(setup.course, setup.segments, rider, params, setup.card), rider


def draw(inputs: list[Uncertain], n: int, rng: np.random.Generator) -> pd.DataFrame:
    """n draws of every input (columns), through each input's inverse distribution function."""
    u = rng.random((n, len(inputs)))
    return pd.DataFrame({x.name: np.asarray(x.at(u[:, j]), float) for j, x in enumerate(inputs)})


#: How a draw rides the nominal plan (module docstring; validation.ride).
RIDES = ("fastest-multiple", "cp-scaled")
#: The multiple's bracket [-] (a draw's rider 30 % weaker or 40 % stronger than the nominal is
#: far outside any prior) and its search: three rounds of 63 races, one simulator call each,
#: each zooming on the fastest and its two neighbours (steps of 0.011, 3.7e-4, then 1.2e-5 of
#: the multiple), where the time is flat (first order) in the multiple.
MULTIPLE_BRACKET = (0.7, 1.4)
_MULTIPLE_ROUNDS, _MULTIPLE_PER_ROUND = 3, 63


def fastest_multiple(model: RaceModel, plan_w) -> tuple[float, float]:
    """(the multiple [-] of the plan's targets with which the model's rider finishes soonest,
    within :data:`MULTIPLE_BRACKET` (its high end no more than Pmax over the highest target),
    and that race's finishing time [s]). A rider who paces by feel rides the plan's shape as hard
    as he can last: under the ``curve`` model that is the highest multiple that never empties
    him before the line (harder, he empties and crawls home at the exhausted power); under the
    paper's model, whose exhausted rider still holds CP, riding empty at CP costs nothing, and
    "never empty" would hold him far below his best."""
    plan = np.asarray(plan_w, float)
    low, high = MULTIPLE_BRACKET
    high = max(min(high, float(model.rider["pmax_w"]) / float(plan.max())), low)
    best_m, best_s = 1.0, np.inf
    for _ in range(_MULTIPLE_ROUNDS):
        m = np.linspace(low, high, _MULTIPLE_PER_ROUND)
        t = model.simulate(m[:, None] * plan[None, :]).finish_time_s
        k = int(np.argmin(np.where(np.isfinite(t), t, np.inf)))
        if np.isfinite(t[k]) and t[k] < best_s:
            best_m, best_s = float(m[k]), float(t[k])
        low, high = m[max(k - 1, 0)], m[min(k + 1, m.size - 1)]
    return best_m, best_s


def race_draws(setup: RaceSetup, draws: pd.DataFrame, plan_w, cp_nominal_w, ride="fastest-multiple"):
    """(finishing time [s], CP [W], multiple of the plan ridden [-]) of each draw racing the
    nominal plan as ``ride`` says (:data:`RIDES`); NaN for a draw whose curve cannot be fitted."""
    if ride not in RIDES:
        raise ValueError(f"ride must be one of {', '.join(RIDES)}, got {ride!r}")
    times, cps, multiples = (np.full(len(draws), np.nan) for _ in range(3))
    for i, row in enumerate(draws.to_dict("records")):
        try:
            model, rider = sample_model(setup, row)
        except InputError:  # a draw whose curve cannot be fitted (Pmax <= CP): counted, not raced
            continue
        cps[i] = rider["cp_w"]
        if ride == "cp-scaled":
            multiples[i] = rider["cp_w"] / cp_nominal_w
            times[i] = model.simulate((np.asarray(plan_w) * multiples[i])[None, :]).finish_time_s[0]
        else:
            multiples[i], times[i] = fastest_multiple(model, plan_w)
    return times, cps, multiples


def nominal_values(inputs) -> dict:
    return {x.name: float(x.nominal) for x in inputs}


def tornado(setup: RaceSetup, inputs, plan_w, cp_nominal_w, nominal_s, ride="fastest-multiple"):
    """Each input alone at its 5 % and 95 % points, the others nominal, each ridden as the draws
    are (``ride``): time minus nominal [s]."""
    base = nominal_values(inputs)
    rows = []
    for x in inputs:
        lo_v, hi_v = float(x.at(LOW_Q)), float(x.at(HIGH_Q))
        pair = pd.DataFrame([{**base, x.name: lo_v}, {**base, x.name: hi_v}])
        t, _, _ = race_draws(setup, pair, plan_w, cp_nominal_w, ride)
        rows.append({"input": x.name, "label": x.label, "low_value": lo_v, "high_value": hi_v,
                     "nominal_value": float(x.nominal), "at_low_s": t[0] - nominal_s,
                     "at_high_s": t[1] - nominal_s, "why": x.why})
    df = pd.DataFrame(rows)
    df["swing_s"] = (df["at_high_s"] - df["at_low_s"]).abs()
    return df.sort_values("swing_s", ascending=False).reset_index(drop=True)


# ------------------------------------------------------------- running


def inputs_to_reach(tornado_df: pd.DataFrame, inputs, nominal_s, real_s) -> pd.DataFrame:
    """For a race outside its interval: where each input alone would have to be for the nominal
    prediction to equal the real time, by linear extrapolation of its tornado bar, and how far
    into its own distribution that is (the quantile; near 0 or 1 is implausible).

    Where the line leaves the distribution's support (a uniform's bounds, a cut normal's
    physical limits, a log-normal's 0), no value of that input alone reaches the real time:
    ``needed_value`` is NaN (null in the JSON) and ``note`` says so (the line gave a Pmax of
    -48,763,544 W)."""
    dists = {x.name: x.dist for x in inputs}
    rows = []
    for r in tornado_df.itertuples():
        span = r.high_value - r.low_value
        slope = (r.at_high_s - r.at_low_s) / span if span else 0.0
        if not slope or not np.isfinite(slope):
            continue
        needed = r.nominal_value + (real_s - nominal_s) / slope
        cdf = getattr(dists.get(r.input), "cdf", None)
        quantile = float(cdf(needed)) if cdf else np.nan
        support = getattr(dists.get(r.input), "support", None)
        low, high = support() if support else (-np.inf, np.inf)
        outside = not low <= needed <= high  # a normal's far tail (cdf 1.0 past 8 sd) is no end
        rows.append({"input": r.input, "nominal_value": r.nominal_value, "needed_value": np.nan if outside else needed,
                     "quantile": quantile,
                     "note": "unreachable: past the end of its distribution" if outside else ""})
    return pd.DataFrame(rows)


@dataclass
class ModelSpec:
    """A model compared in the validation: its name and parameters (physics, fatigue, overrides)."""

    name: str
    params: ModelParams


def _nominal_plan(model, opt: OptimizerConfig):
    """The plan every plan stage would make (``opt``: the config's ``optimizer`` section)."""

    return optimise(model, opt.method, power_levels(model.cp_w, **opt.levels.model_dump()), n=opt.tree.n,
                    k=opt.tree.k, seed=opt.seed, laps=opt.laps)


def day_params(base: ModelParams, day: RaceDay) -> ModelParams:
    """The model's parameters with the race day's nominal air, wind and road."""
    q = day.quantities
    return replace(base, temperature_c=q["temperature_c"].value, pressure_hpa=q["sea_level_pressure_hpa"].value,
                   relative_humidity=q["relative_humidity_pct"].value / 100.0,
                   wind_speed_mps=q["wind_speed_mps"].value, wind_from_deg=q["wind_from_deg"].value,
                   rain=q["road"].value == "wet")


def predict(setup: RaceSetup, priors: dict, opt: OptimizerConfig, samples: int, rng: np.random.Generator,
            reoptimise_check: int = 0, ride: str = "fastest-multiple") -> dict:
    """The Monte Carlo of one race under one model: summary, draws with their times, tornado."""
    setup.inputs = inputs = build_inputs(setup, priors)
    # The nominal conditions go through the same path as every draw (the day's air, the refit), so
    # the draws differ from the nominal prediction by their inputs only.
    model0, rider0 = sample_model(setup, nominal_values(inputs))
    plan = _nominal_plan(model0, opt)
    cp0 = float(rider0["cp_w"])
    draws = draw(inputs, samples, rng)
    times, cps, multiples = race_draws(setup, draws, plan.power_w, cp0, ride)
    draws["cp_w"], draws["plan_multiple"], draws["finish_time_s"] = cps, multiples, times
    ok = np.isfinite(times)
    check = []
    for i in np.flatnonzero(ok)[:reoptimise_check]:
        model, _ = sample_model(setup, draws.iloc[i].to_dict())
        check.append(times[i] - _nominal_plan(model, opt).finish_time_s)
    low, median, high = np.quantile(times[ok], [LOW_Q, 0.5, HIGH_Q]) if ok.any() else (np.nan,) * 3
    return {
        "nominal_s": float(plan.finish_time_s), "median_s": float(median),
        "low_s": float(low), "high_s": float(high), "samples": int(samples), "failed_draws": int((~ok).sum()),
        "nominal_cp_w": cp0, "nominal_w_prime_j": float(rider0["w_prime_j"]),
        "plan_power_w": plan.power_w.tolist(), "plan_method": plan.method,
        "reoptimise_gain_s": [float(x) for x in check],
        "ride": ride,
        "draws": draws, "tornado": tornado(setup, inputs, plan.power_w, cp0, float(plan.finish_time_s), ride),
    }
