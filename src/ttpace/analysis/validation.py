"""Validation: predictions with error bars, against real races (the run).

For each entry of ``data/race-days.yaml`` (a race and its rider) whose course and rider are
in the run, and for each model compared (the configured one and the paper's), the prediction is
a Monte Carlo over every uncertain input (:mod:`ttpace.analysis.monte_carlo`): the rider's CdA,
C_rr, body and bike mass, drivetrain efficiency, the race-day air (temperature, pressure,
humidity) and wind, the cornering grip (the parameter that sets the corners in the model
compared: :func:`ttpace.model.physics.cornering_limit_param`), and the rider's power curve (each
published point with its measurement spread, each parameter the card fixes drawn from its prior,
and the Omni-PD curve refitted to every draw). The distributions and why are in
``data/input-priors.yaml`` and ``data/race-days.yaml`` (read by :mod:`ttpace.analysis.race_inputs`).
The output is the median and the 5-95 % interval of the finishing time, whether the real time
(read from ``../shared/data/results/race-results.csv``) is inside, and a one-at-a-time
sensitivity of every input (the tornado).
"""

from __future__ import annotations

import json
import os
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ttpace.analysis.monte_carlo import ModelSpec, RaceSetup, day_params, inputs_to_reach, predict
from ttpace.analysis.race_inputs import RaceDay, check_entry_rider, read_priors, read_race_days, shared_data_dir
from ttpace.base.errors import InputError
from ttpace.base.tables import read_parquet_meta
from ttpace.inputs.course import read_course, segments_path_for
from ttpace.inputs.rider import discover_riders, read_card, read_fitted, read_mmp
from ttpace.inputs.segments import read_segments
from ttpace.params.config import OptimizerConfig
from ttpace.params.model_params import ModelParams, params_record, parse_params
from ttpace.params.quantities import POWER_MODEL


@dataclass
class ValidationResult:
    table: pd.DataFrame
    draws: pd.DataFrame
    tornados: dict  # race -> DataFrame (column model)
    summary: dict
    note: str = ""


def assumptions_table(riders_dir, priors: dict) -> pd.DataFrame:
    """Every assumption of every rider card (masses, CdA, C_rr, fixed fit parameters), its spread and source.

    Every card of ``riders_dir``, validated or not (``ttpace step rider-assumptions``; the pipeline's
    job of that name, apart from the validation's, so that a new rider card does not rerun
    minutes of validation draws)."""

    rows = []
    generic = priors["inputs"]
    for name, card_path in discover_riders(riders_dir).items():
        card = read_card(card_path)
        rp = priors["riders"].get(name, {"sources": {}, "fixed": {}, "point_sd": {}, "points_why": ""})
        src = rp["sources"]

        def spread(spec):
            kind = spec["distribution"]
            if kind == "normal":
                return f"normal, sd {spec['sd']:g}"
            if kind == "lognormal":
                return f"log-normal, sigma {spec['sigma']:g}"
            return f"{kind} {spec['low']:g}..{spec['high']:g}"

        for key in ("mass_kg", "bike_mass_kg", "cda_m2", "crr"):
            value = getattr(card, key)
            rows.append({"rider": name, "input": key, "value": value if value is not None else "",
                         "spread": spread(generic[key]), "source": src.get(key, "not stated"),
                         "why_spread": generic[key]["why"].strip()})
        for key, value in card.fixed.items():
            spec = rp["fixed"].get(key)
            rows.append({"rider": name, "input": f"fit.fixed.{key}", "value": value,
                         "spread": spread(spec) if spec else "no prior", "source": src.get(key, card.fit_note.strip()),
                         "why_spread": spec["why"].strip() if spec else ""})
        mmp = read_mmp(Path(card_path).with_name(f"{name}.mmp.csv"))
        for d, pw, s in zip(mmp["duration_s"], mmp["power_w"], mmp["source"]):
            frac = rp["point_sd"].get(f"{d:g}", rp["point_sd"].get("default"))
            rows.append({"rider": name, "input": f"power {d:g} s", "value": pw,
                         "spread": f"normal, sd {100 * frac:g} %" if frac is not None else "no prior",
                         "source": s, "why_spread": rp["points_why"]})
    return pd.DataFrame(rows)


#: How far a course's length may be from the race's official distance: GPS tracks of the
#: validation races are within 0.1 % of it; 5 % is a track of another race.
COURSE_DISTANCE_TOLERANCE = 0.05


def check_course_is_the_race(path, day: RaceDay, course: pd.DataFrame, result: pd.DataFrame) -> None:
    """The entry's course is about as long as its race was (``distance_km`` of race-results.csv,
    when given): an entry of one race with ``race:`` naming another compared Flanders'
    prediction with a Wollongong time."""
    official_km = pd.to_numeric(result["distance_km"], errors="coerce").iloc[0] if "distance_km" in result else np.nan
    length_km = float(course["distance_m"].iloc[-1]) / 1000.0
    if np.isfinite(official_km) and abs(length_km / official_km - 1.0) > COURSE_DISTANCE_TOLERANCE:
        raise InputError(path, f"{day.entry}.course", f"{day.course} is {length_km:.1f} km, but {day.race} was "
                         f"{official_km:g} km (race-results.csv): the course of another race?")


def _absent(results_csv) -> str:
    """Why there is no validation when the reference data is absent ("" when it is there); under
    CI=true its absence is a failure."""
    if results_csv and Path(results_csv).exists():
        return ""
    if os.environ.get("CI") == "true":
        raise InputError(results_csv or "race results", "", "CI=true but the shared reference data is absent")
    where = f" at {results_csv}" if results_csv else ""
    return f"reference data absent{where}: validation not run (set TTPACE_SHARED_DATA)"


def _noted(note: str) -> ValidationResult:
    return ValidationResult(pd.DataFrame({"note": [note]}), pd.DataFrame(), {}, {}, note)


NO_RACE = "no race of the race-day file has its course and rider in this run"


def _entries_named(path, days: dict, races) -> list[str]:
    """The entries ``races`` names (all of them for None), each an entry of ``days``, once."""
    names = list(days) if races is None else list(races)
    for r in names:
        if r not in days:
            raise InputError(path, r, f"unknown race: not an entry of the race-day file (its entries: "
                             f"{', '.join(days)})")
    if len(set(names)) < len(names):
        raise InputError("--races", " ".join(names), "an entry named twice")
    return names


def run(race_days_path, priors_path, results_csv, courses_dir, fits_dir, riders_dir, races, models: list[ModelSpec],
        opt: OptimizerConfig, samples=1000, seed=0, reoptimise_check=0, ride="fastest-multiple") -> ValidationResult:
    """Validate the race-day entries named (all of the file's when None).

    ``results_csv`` None or absent: the reference data is not there; the result says so (an
    error under CI=true, where its absence is a failure).
    """

    priors = read_priors(priors_path)
    if samples < 1:
        raise InputError("--samples", str(samples), "must be at least 1")
    why = _absent(results_csv)
    if why:
        _entries_named(race_days_path, read_race_days(race_days_path), races)  # still checked
        return _noted(why)
    results = pd.read_csv(results_csv)
    days = read_race_days(race_days_path, results)
    names = _entries_named(race_days_path, days, races)
    rows, all_draws, tornados, summary = [], [], {}, {}
    for entry in names:
        day = days[entry]
        race = day.race
        course_path = Path(courses_dir) / f"{day.course}.parquet"
        course, _ = read_course(course_path)
        segments = read_segments(segments_path_for(course_path), course)
        card = read_card(Path(riders_dir) / f"{day.rider}.yaml")
        check_entry_rider(race_days_path, day, card)
        mmp = read_mmp(Path(riders_dir) / f"{day.rider}.mmp.csv")
        fit = read_fitted(Path(fits_dir) / f"{day.rider}.json")
        real = results[(results["race"] == race) & (results["rider"] == day.rider_name)]
        t_real = float(real["time_s"].iloc[0])
        check_course_is_the_race(race_days_path, day, course, real)
        tornados[entry] = []
        for spec in models:
            setup = RaceSetup(entry, day, course, segments, card, mmp, fit, day_params(spec.params, day))
            # One generator per entry and model, from the seed and their names: an entry's draws do
            # not depend on which other entries are in the run.
            rng = np.random.default_rng([seed, zlib.crc32(entry.encode()), zlib.crc32(spec.name.encode())])
            res = predict(setup, priors, opt, samples, rng, reoptimise_check, ride)
            inside = bool(res["low_s"] <= t_real <= res["high_s"])
            rows.append({
                "entry": entry, "race": race, "rider": day.rider_name, "card": day.rider, "course": day.course,
                "model": spec.name,
                "real_s": t_real, "predicted_s": res["median_s"], "low_s": res["low_s"], "high_s": res["high_s"],
                "inside": inside, "nominal_s": res["nominal_s"],
                "error_pct": 100 * (res["median_s"] / t_real - 1),
                "half_width_pct": 100 * (res["high_s"] - res["low_s"]) / 2 / res["median_s"],
                "physics": spec.params.physics, "fatigue": spec.params.fatigue, "samples": res["samples"],
                "failed_draws": res["failed_draws"],
                "real_time_derived": real["derived"].iloc[0],
                "note": "; ".join(dict.fromkeys(setup.notes)),
            })
            d = res.pop("draws")
            d.insert(0, "model", spec.name)
            d.insert(0, "race", race)
            d.insert(0, "entry", entry)
            all_draws.append(d)
            tor = res.pop("tornado")
            tor.insert(0, "model", spec.name)
            tornados[entry].append(tor)
            if not inside:
                reach = inputs_to_reach(tor, setup.inputs, res["nominal_s"], t_real)
                res["inputs_to_reach_real_time"] = reach.to_dict("records")
            summary[f"{entry}/{spec.name}"] = {**res, "race": race, "rider": day.rider_name, "real_s": t_real,
                                               "inside": inside,
                                               "model_params": params_record(setup.params),
                                               "tornado": tor.drop(columns="why").to_dict("records")}
        tornados[entry] = pd.concat(tornados[entry], ignore_index=True)
    draws = pd.concat(all_draws, ignore_index=True) if all_draws else pd.DataFrame()
    summary["settings"] = {"samples": samples, "seed": seed, "reoptimise_check": reoptimise_check, "ride": ride,
                           "optimiser": opt.model_dump(), "models": [m.name for m in models],
                           "race_days": str(race_days_path), "priors": str(priors_path),
                           "results": str(results_csv)}
    if not rows:
        return ValidationResult(pd.DataFrame({"note": [NO_RACE]}), draws, tornados, summary, NO_RACE)
    return ValidationResult(pd.DataFrame(rows), draws, tornados, summary, "")


def run_configured(cfg, params: ModelParams, race_days_path, priors_path, results_csv, courses_dir, fits_dir,
                   riders_dir, races=None) -> ValidationResult:
    """:func:`run` with the configuration's models, optimiser and Monte Carlo settings.

    ``cfg``: the resolved :class:`ttpace.params.config.Config`; ``params``: the configured model's
    parameters (``model`` section, overrides applied). ``results_csv`` None: the race results
    of the configured shared data folder; ``""``: absent (the pipeline without reference data).
    """
    # The validation draws each rider's power model from the uncertainty of the published curve
    # (and a card's fit.fixed); a CP given for every race at once would be ignored by every draw.
    given = [k for k in POWER_MODEL if getattr(params, k) is not None]
    if given:
        raise InputError("--param", given[0], "the validation draws the power model from each rider's published "
                         "curve and its spread; fix a parameter in the rider card's fit.fixed instead")
    if results_csv is None:
        results_csv = shared_data_dir(cfg.shared_data) / "results" / "race-results.csv"
    models = [ModelSpec("default", params),
              ModelSpec("paper", parse_params(dict(cfg.validation.paper_model), where="validation.paper_model"))]
    v = cfg.validation
    return run(race_days_path, priors_path, results_csv or None, courses_dir, fits_dir, riders_dir, races, models,
               cfg.optimizer, v.samples, v.seed, v.reoptimise_check, v.ride)


@dataclass
class ValidationPart:
    """One run of the validation on some of its races (``ttpace validate --races ENTRY``), as its
    files keep it: ``meta`` the draws Parquet's metadata (``settings``, ``note``, ``table`` as
    records, so that the numbers come back to the bit), ``draws`` and ``summary`` (the JSON)."""

    path: str
    meta: dict
    draws: pd.DataFrame
    summary: dict


def read_part(path) -> ValidationPart:
    """The draws Parquet of a validation run (``ttpace validate --draws``) and the JSON beside it."""
    draws, meta = read_parquet_meta(path)
    if "table" not in meta:
        raise InputError(path, "metadata", "no table rows: written by a ttpace before the validation could be "
                         "gathered; rerun `ttpace validate`")
    return ValidationPart(str(path), meta, draws, json.loads(Path(path).with_suffix(".json").read_text()))


def gather(parts: list[ValidationPart], results_csv=None) -> ValidationResult:
    """The validation of every race of ``parts``, as one run on all of them would have made it.

    Each entry's draws come from a generator seeded by the seed and the entry's and model's
    names (:func:`run`), so the races can be drawn in separate jobs (a cluster spreads them)
    and gathered here with the same numbers; the rows come in the order of ``parts``. Parts
    made with other settings are refused, and so is an entry in two parts. No part (no race in
    the run): the note a run on none would write, the reference data's absence
    (``results_csv``) first.
    """
    if not parts:  # no race in the run: why, as one run on none would say it
        return _noted(_absent(results_csv) or NO_RACE)
    first = parts[0]
    seen: dict[str, str] = {}
    tables, draws, summary = [], [], {}
    for part in parts:
        if part.meta.get("settings") != first.meta.get("settings"):
            raise InputError(part.path, "settings", f"made with other settings than {first.path}: not parts of "
                             "one validation")
        table = pd.DataFrame.from_records(part.meta.get("table") or [])
        for entry in table.get("entry", pd.Series(dtype=object)).unique():
            if entry in seen:
                raise InputError(part.path, entry, f"this race is in {seen[entry]} too")
            seen[entry] = part.path
        if "entry" in table:
            tables.append(table)
        if not part.draws.empty:
            draws.append(part.draws)
        summary.update({k: v for k, v in part.summary.items() if k != "settings"})
    summary["settings"] = first.summary.get("settings")
    if not tables:  # no race in any part (absent reference data, races left out): the note stands
        note = first.meta.get("note", "")
        return ValidationResult(pd.DataFrame({"note": [note]}), pd.DataFrame(), {}, summary, note)
    return ValidationResult(pd.concat(tables, ignore_index=True),
                            pd.concat(draws, ignore_index=True) if draws else pd.DataFrame(), {}, summary, "")
