"""Sensitivity studies of a plan: wind, rain, missed targets; and the tree search's convergence.

Every study races its variations in one batch through the vectorised simulator:
a plan raced in many winds is one call with a wind per strategy.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ttpace.base.errors import InputError
from ttpace.inputs.course import read_course
from ttpace.model.race_model import RaceModel, load_model
from ttpace.params.config import RANDOM_WIND_MAX_SPEED_MPS
from ttpace.params.study_kinds import STUDY_KINDS, StudyKindInfo
from ttpace.planning.optimize import optimise, power_levels
from ttpace.planning.plan_files import check_plan_on_course, plan_place, read_plan


def wind_grid(model: RaceModel, power_w, speeds_mps, n_directions: int) -> pd.DataFrame:
    """Finishing time of one plan raced in every wind of a grid (speed x direction it blows from)."""
    directions = np.arange(n_directions) * 360.0 / n_directions
    s, d = np.meshgrid(np.asarray(speeds_mps, float), directions, indexing="ij")
    s, d = s.ravel(), d.ravel()
    res = model.simulate(np.repeat(np.asarray(power_w, float)[None, :], s.size, axis=0),
                         wind_speed_mps=s, wind_from_deg=d)
    return pd.DataFrame({"wind_speed_mps": s, "wind_from_deg": d, "finish_time_s": res.finish_time_s,
                         "min_energy": res.min_energy})


def random_winds(model: RaceModel, power_w, n: int, rng, max_speed_mps=RANDOM_WIND_MAX_SPEED_MPS) -> pd.DataFrame:
    """n random winds, direction uniform on [0, 360) and speed uniform on [0, max_speed_mps]."""
    s = rng.uniform(0.0, max_speed_mps, n)
    d = rng.uniform(0.0, 360.0, n)
    res = model.simulate(np.repeat(np.asarray(power_w, float)[None, :], n, axis=0), wind_speed_mps=s,
                         wind_from_deg=d)
    return pd.DataFrame({"wind_speed_mps": s, "wind_from_deg": d, "finish_time_s": res.finish_time_s})


def longest_climb(segments: pd.DataFrame):
    """(start_m, end_m) of the run of consecutive climbing segments with the most elevation gain."""
    g = segments["mean_grade"].to_numpy() if "mean_grade" in segments else np.zeros(len(segments))
    best, best_gain, i = None, 0.0, 0
    rise = (segments["elevation_end_m"] - segments["elevation_start_m"]).to_numpy() if "elevation_end_m" in segments \
        else g * segments["length_m"].to_numpy()
    while i < len(segments):
        if g[i] > 0:
            j = i
            while j + 1 < len(segments) and g[j + 1] > 0:
                j += 1
            gain = rise[i:j + 1].sum()
            if gain > best_gain:
                best, best_gain = (i, j), gain
            i = j + 1
        else:
            i += 1
    if best is None:
        return float(segments["start_m"].iloc[0]), float(segments["end_m"].iloc[-1])
    return float(segments["start_m"].iloc[best[0]]), float(segments["end_m"].iloc[best[1]])


def stretch_segments(segments: pd.DataFrame, stretch_m):
    """Segment indices (first, last) whose boundaries are nearest the stretch's ends."""
    starts = segments["start_m"].to_numpy(float)
    ends = segments["end_m"].to_numpy(float)
    first = int(np.argmin(np.abs(starts - stretch_m[0])))
    last = int(np.argmin(np.abs(ends - stretch_m[1])))
    if last < first:
        raise ValueError(f"stretch {stretch_m} covers no whole segment")
    return first, last


def missed_targets(model: RaceModel, power_w, n: int, sd_fraction: float, rng, stretch_m) -> pd.DataFrame:
    """n races in which each segment's power misses the plan by N(0, (sd_fraction·P)²).

    Also the time over the stretch, from the split at the boundary nearest its start
    to the one nearest its end.
    """
    p = np.asarray(power_w, float)
    noisy = np.clip(p[None, :] * (1.0 + rng.normal(0.0, sd_fraction, (n, p.size))), 0.0, None)
    res = model.simulate(noisy, splits=True)
    first, last = stretch_segments(model.segments, stretch_m)
    start_t = res.split_times_s[:, first - 1] if first > 0 else np.zeros(n)
    return pd.DataFrame({"race": np.arange(n), "finish_time_s": res.finish_time_s,
                         "stretch_time_s": res.split_times_s[:, last] - start_t,
                         "exhausted": res.exhausted, "mean_power_w": noisy.mean(axis=1)})


def rain_table(build_model, plans: dict) -> pd.DataFrame:
    """2 x 2: plan optimised dry or wet, raced dry or wet. ``build_model(rain: bool)``."""
    rows = []
    models = {False: build_model(False), True: build_model(True)}
    for planned_for, power in plans.items():
        for raced_wet, model in models.items():
            t = float(model.simulate(np.asarray(power, float)[None, :]).finish_time_s[0])
            rows.append({"planned_for": "rain" if planned_for else "dry",
                         "raced_in": "rain" if raced_wet else "dry", "finish_time_s": t})
    return pd.DataFrame(rows)


def run_convergence(course_path, rider_path, card_path, segments_path, params, cfg):
    """What ``ttpace step convergence`` writes: :func:`convergence` at the config's n, k, seed and
    levels, and the metadata of its table."""

    model = load_model(course_path, rider_path, card_path, segments_path, params)
    levels = power_levels(model.cp_w, **cfg.optimizer.levels.model_dump())
    conv, k, seed = cfg.studies.convergence, cfg.optimizer.tree.k, cfg.optimizer.seed
    df = convergence(model, levels, conv.n, k, seed, repeats=conv.repeats)
    return df, {"course": str(course_path), "rider": str(rider_path), "seed": seed, "levels_w": levels.tolist(),
                "k": k, "n": [int(n) for n in conv.n], "repeats": conv.repeats}


def gather_convergence(parts: list[tuple[str, pd.DataFrame, dict]]) -> tuple[pd.DataFrame, dict]:
    """One convergence study from runs at some n each, ``parts`` of (path, table, metadata).

    A tree search's seed is the study's seed plus its repeat, whatever the other n of the run
    (:func:`convergence`), so the searches at each n can run in separate jobs and give here the
    rows one run at every n gives (in the order of ``parts``), but the wall times. Refused: parts
    of another course, rider, seed, k, levels or repeats, an n in two parts, and a DP (the
    ``best`` row, in every part) that differs between them.
    """
    if not parts:
        raise InputError("--parts", "", "no part to gather")
    same_keys = ("course", "rider", "seed", "levels_w", "k", "repeats")
    path0, df0, meta0 = parts[0]
    best0 = df0[df0["method"] == "best"]
    trees, ns = [], []
    for path, df, meta in parts:
        other = [k for k in same_keys if meta.get(k) != meta0.get(k)]
        if other:
            raise InputError(path, other[0], f"{meta.get(other[0])!r}, but {meta0.get(other[0])!r} in {path0}: "
                             "not parts of one study")
        twice = sorted(set(meta.get("n", [])) & set(ns))
        if twice:
            raise InputError(path, "n", f"n = {twice[0]} is in another part too")
        best = df[df["method"] == "best"]
        if best["finish_time_s"].tolist() != best0["finish_time_s"].tolist():
            raise InputError(path, "best", f"the DP's time differs from {path0}'s: not the same problem")
        ns += meta.get("n", [])
        trees.append(df[df["method"] == "tree"])
    out = pd.concat([*trees, best0], ignore_index=True)
    out["gap_to_best_s"] = out["finish_time_s"] - float(best0["finish_time_s"].iloc[0])
    return out, {**meta0, "n": ns}


def convergence(model: RaceModel, levels, ns, k: int, seed: int, repeats: int = 1) -> pd.DataFrame:
    """Tree search at several n against the better optimiser: time, wall time, gap.

    Cost: one DP plus ``len(ns) * repeats`` tree searches, each about
    segments x levels x n races of the remaining course.
    """
    import sys

    from tqdm import tqdm


    rows = []
    best = optimise(model, "best", levels, laps="free")  # the tree search plans each lap freely too
    runs = [(n, r) for n in ns for r in range(repeats)]
    # A bar when run by hand; silent when stderr is a log file (Snakemake).
    for n, r in tqdm(runs, desc="tree searches", leave=False, disable=not sys.stderr.isatty()):
        t0 = time.perf_counter()
        plan = optimise(model, "tree", levels, n=int(n), k=k, seed=seed + r)
        rows.append({"method": "tree", "n": int(n), "repeat": r, "finish_time_s": plan.finish_time_s,
                     "wall_time_s": time.perf_counter() - t0})
    rows.append({"method": "best", "n": 0, "repeat": 0, "finish_time_s": best.finish_time_s,
                 "wall_time_s": best.wall_time_s})
    df = pd.DataFrame(rows)
    df["gap_to_best_s"] = df["finish_time_s"] - best.finish_time_s
    return df


def calm(params):
    return replace(params, wind_speed_mps=0.0, wind_from_deg=0.0, rain=False)


# ------------------------------------------------------------ orchestration


@dataclass
class StudyRun:
    """One study of one rider's plans on one course, as its racing function sees it.

    ``plans``: label -> (power per segment [W], ModelParams the plan was made for); ``model``
    the course raced in calm, dry air (``base`` its parameters); ``calm_label`` the calm, dry
    plan, ``calm_times_s`` every plan's time in calm air; ``cfg`` the ``studies`` config
    section; ``rng`` the study's own stream; ``summary`` and ``meta`` the JSON summary and the
    table's metadata so far, which the study adds to."""

    kind: str
    build_model: Callable
    plans: dict
    cfg: object
    rng: np.random.Generator
    model: RaceModel
    base: object
    calm_label: str
    calm_times_s: dict
    summary: dict
    meta: dict
    stretch_where: str
    name: str

    @property
    def wind_labels(self) -> list[str]:
        """The plans raced in wind: every plan of a dry road."""
        return [k for k, (_, p) in self.plans.items() if not p.rain]


@dataclass(frozen=True)
class Study(StudyKindInfo):
    """One kind of ``ttpace step study`` (an entry of :data:`STUDIES`): its
    :class:`~ttpace.params.study_kinds.StudyKindInfo`, and ``runs(run: StudyRun, out: dict)``,
    which races the plans and puts the table, its metadata and the figure into ``out`` (and its
    numbers into ``run.summary``)."""

    runs: Callable | None = None


def _wind_grid_study(run: StudyRun, out: dict):
    g = run.cfg.wind_grid
    grid = pd.concat([wind_grid(run.model, run.plans[k][0], g.speeds_mps, g.directions).assign(plan=k)
                      for k in run.wind_labels], ignore_index=True)
    out["table"], out["table_meta"] = grid, {**run.meta, "speeds_mps": g.speeds_mps, "directions": g.directions}
    out["figure"] = ("wind_heatmaps", (grid, run.calm_times_s, run.name))
    run.summary["worst_s"] = {k: _finite(gr["finish_time_s"].max()) for k, gr in grid.groupby("plan", sort=False)}


def _random_winds_study(run: StudyRun, out: dict):
    n = run.cfg.random_winds
    rand = pd.concat([random_winds(run.model, run.plans[k][0], n, run.rng).assign(plan=k)
                      for k in run.wind_labels], ignore_index=True)
    out["table"], out["table_meta"] = rand, {**run.meta, "n": n}
    out["figure"] = ("distributions", ({k: g["finish_time_s"] for k, g in rand.groupby("plan", sort=False)},
                                       "finishing time [s]", f"{run.name}: {n:,} random winds"))
    run.summary["random_winds"] = {k: {"median_s": _finite(g["finish_time_s"].median()),
                                       "p5_s": _finite(g["finish_time_s"].quantile(0.05)),
                                       "p95_s": _finite(g["finish_time_s"].quantile(0.95))}
                                   for k, g in rand.groupby("plan", sort=False)}


def _rain_study(run: StudyRun, out: dict):
    rain_labels = [k for k, (_, p) in run.plans.items() if p.rain and p.wind_speed_mps == 0]
    if rain_labels:
        rain = rain_table(lambda wet: run.build_model(replace(run.base, rain=wet)),
                          {False: run.plans[run.calm_label][0], True: run.plans[rain_labels[0]][0]})
    else:
        rain = pd.DataFrame(columns=["planned_for", "raced_in", "finish_time_s"])
        run.summary["note"] = "no rain scenario among the plans"
    out["table"], out["table_meta"] = rain, run.meta
    run.summary["rain"] = [{**r, "finish_time_s": _finite(r["finish_time_s"])} for r in rain.to_dict("records")]


def _calm_missed_targets_study(run: StudyRun, out: dict):
    _missed_targets_study(out, run.model, run.calm_label, run.plans[run.calm_label][0],
                          run.calm_times_s[run.calm_label], run.cfg.missed_targets, run.rng, run.stretch_where,
                          run.name, run.meta)


_RUNS = {"wind-grid": _wind_grid_study, "random-winds": _random_winds_study, "rain": _rain_study,
         "missed-targets": _calm_missed_targets_study}
#: Every kind of ``ttpace step study``, in the order of their random streams
#: (:data:`~ttpace.params.study_kinds.STUDY_KINDS`), with how each runs.
STUDIES: dict[str, Study] = {name: Study(**{f.name: getattr(info, f.name) for f in fields(info)}, runs=_RUNS[name])
                             for name, info in STUDY_KINDS.items()}
KINDS = tuple(STUDIES)


def study_rng(seed: int, kind: str) -> np.random.Generator:
    """The study's own reproducible stream: one independent stream per kind, all from the seed."""
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(len(KINDS))[KINDS.index(kind)])


def check_stretch(segments: pd.DataFrame, stretch_m, where="studies.missed_targets.stretch_m"):
    """A stretch inside the course that covers at least one whole segment, or an InputError."""
    start, end = float(segments["start_m"].iloc[0]), float(segments["end_m"].iloc[-1])
    a, b = stretch_m
    if not (start <= a < b <= end + 1.0):
        raise InputError(where, f"{a:g},{b:g}", f"must lie within the course ({start:g}..{end:g} m) with start < end")
    try:
        return stretch_segments(segments, stretch_m)
    except ValueError:
        raise InputError(where, f"{a:g},{b:g}", "covers no whole segment") from None


def run_study(kind: str, build_model, plans: dict, cfg, seed: int,
              stretch_where="studies.missed_targets.stretch_m", name="") -> dict:
    """One study (:data:`STUDIES`) of one rider's plans on one course.

    ``plans``: label -> (power per segment, ModelParams the plan was made for); every
    study races the calm, dry plan in calm air, except a missed-targets study of one plan,
    which races it in the weather it was made for (the race plan's own range);
    ``build_model(params)`` -> RaceModel; ``cfg``: the ``studies`` config section;
    ``name``: RIDER-COURSE for the figure's title. Returns ``{"table": DataFrame,
    "table_meta": dict, "summary": dict, "figure": (plots function name, arguments) or None}``;
    the caller writes them and draws the figure with ``getattr(plots, name)(*arguments)``
    (studies come before plots in the stages, so the figure is named here, drawn there).
    """
    rng = study_rng(seed, kind)
    if kind == "missed-targets" and len(plans) == 1:
        return _plan_missed_targets(build_model, plans, cfg, seed, rng, stretch_where, name)
    run = _calm_run(kind, build_model, plans, cfg, seed, rng, stretch_where, name)
    out = {"summary": run.summary, "figure": None}
    if STUDIES[kind].needs_headings and not run.model.has_headings:
        why = "not studied: the course has no headings (an elevation profile without coordinates)"
        run.summary["note"] = why
        out["table"] = pd.DataFrame({"plan": pd.Series(dtype=str), "wind_speed_mps": pd.Series(dtype=float),
                                     "wind_from_deg": pd.Series(dtype=float),
                                     "finish_time_s": pd.Series(dtype=float)})
        out["table_meta"] = {**run.meta, "note": why}
        out["figure"] = ("note", (why, name))
    else:
        STUDIES[kind].runs(run, out)
    return out


def _calm_run(kind, build_model, plans, cfg, seed, rng, stretch_where, name) -> StudyRun:
    """The study of ``plans`` raced from the calm, dry plan's model, every plan's calm time known
    (refused where there is no calm, dry plan or one does not finish in calm air)."""
    calm_labels = [k for k, (_, p) in plans.items() if p.wind_speed_mps == 0 and not p.rain]
    if not calm_labels:
        raise InputError("--plans", ",".join(plans), "the study needs a plan for calm, dry weather")
    calm_label = calm_labels[0]
    base = calm(plans[calm_label][1])
    model = build_model(base)
    calm_times = {k: float(model.simulate(p[None]).finish_time_s[0]) for k, (p, _) in plans.items()}
    unfinished = [k for k, t in calm_times.items() if not np.isfinite(t)]
    if unfinished:
        raise InputError("--plans", unfinished[0], "this plan does not reach the line in calm weather")
    summary = {"kind": kind, "calm_plan": calm_label, "seed": seed, "calm_times_s": calm_times}
    return StudyRun(kind, build_model, plans, cfg, rng, model, base, calm_label, calm_times, summary,
                    {"kind": kind, "seed": seed}, stretch_where, name)


def _plan_missed_targets(build_model, plans, cfg, seed, rng, stretch_where, name) -> dict:
    """The missed-targets study of one plan (the race plan's own range, which its page quotes),
    raced in the weather it was made for: the race-plan page of a windy race-day plan quoted
    the calm plan's range."""
    ((label, (power, params)),) = plans.items()
    model = build_model(params)
    planned_s = float(model.simulate(np.asarray(power, float)[None]).finish_time_s[0])
    if not np.isfinite(planned_s):
        raise InputError("--plans", label, "this plan does not reach the line in the weather it was made for")
    summary = {"kind": "missed-targets", "plan": label, "seed": seed,
               "raced_in": {"wind_speed_mps": params.wind_speed_mps, "wind_from_deg": params.wind_from_deg,
                            "rain": params.rain}}
    out = {"summary": summary}
    _missed_targets_study(out, model, label, power, planned_s, cfg.missed_targets, rng, stretch_where, name,
                          {"kind": "missed-targets", "seed": seed})
    return out


def _missed_targets_study(out, model, label, power, planned_s, m, rng, stretch_where, name, meta):
    """The missed-targets study of the plan ``label`` (its powers ``power``, ``planned_s`` its
    time in ``model``'s weather) into ``out``: its table, the metadata, the figure and the
    summary's ``missed_targets``."""
    stretch = tuple(m.stretch_m) if m.stretch_m is not None else longest_climb(model.segments)
    first, last = check_stretch(model.segments, stretch, stretch_where)
    miss = missed_targets(model, power, m.races, m.sd_fraction, rng, stretch)
    out["table"] = miss
    out["table_meta"] = {**meta, "n": m.races, "sd_fraction": m.sd_fraction, "stretch_m": list(stretch)}
    over = f"km {model.segments['start_m'].iloc[first] / 1000:.1f}-{model.segments['end_m'].iloc[last] / 1000:.1f}"
    out["figure"] = ("distributions", ({"finishing": miss["finish_time_s"], over: miss["stretch_time_s"]},
                                       "time [s]", f"{name}: {m.races:,} races missing each target by "
                                       f"N(0, ({m.sd_fraction:g} P)²)", {"finishing": planned_s}, True))
    finished = np.isfinite(miss["finish_time_s"])
    out["summary"]["missed_targets"] = {
        "n": m.races, "sd_fraction": m.sd_fraction, "plan": label, "planned_s": planned_s,
        # The plan raced, for the race-plan page to check the study is of its plan.
        "power_w": [float(x) for x in np.asarray(power, float)],
        "median_s": _finite(miss["finish_time_s"].median()), "sd_s": _finite(miss["finish_time_s"][finished].std()),
        "p5_s": _finite(miss["finish_time_s"].quantile(0.05)),
        "p95_s": _finite(miss["finish_time_s"].quantile(0.95)),
        "stalled_fraction": float(1.0 - finished.mean()),
        "stretch_m": [float(model.segments["start_m"].iloc[first]), float(model.segments["end_m"].iloc[last])],
        "stretch_median_s": _finite(miss["stretch_time_s"].median()),
        "stretch_p5_s": _finite(miss["stretch_time_s"].quantile(0.05)),
        "stretch_p95_s": _finite(miss["stretch_time_s"].quantile(0.95)),
        "exhausted_fraction": float(miss["exhausted"].mean())}


def study_plans(course, rider, rider_card, segments, plan_paths, kind, cfg, name, stretch_where) -> dict:
    """:func:`run_study` on files: the plans (each with its JSON) raced on the course by the rider.

    The table's metadata names the files; the summary carries ``name``.
    """
    course_table, _ = read_course(course)
    by_label, path_of = {}, {}
    for f in plan_paths:
        table, _, params = read_plan(f)
        check_plan_on_course(table, f, course_table, course)
        by_label[Path(f).stem] = (table["power_w"].to_numpy(float), params)
        path_of[Path(f).stem] = f

    def build_model(params):
        model = load_model(course, rider, rider_card, segments, params)
        for label, (power, _) in by_label.items():
            if power.size != model.n_segments:
                raise InputError(path_of[label], "", f"{power.size} segments, but the course's segments file has "
                                 f"{model.n_segments}: a plan of other segments")
        return model

    result = run_study(kind, build_model, by_label, cfg, cfg.seed, stretch_where, name)
    result["table_meta"] = {**result["table_meta"], "course": course, "rider": rider, "plans": list(plan_paths)}
    result["summary"]["name"] = name
    # What the race-plan page checks a study against (a study of another course once gave a
    # page "expected 11:39.5" beside a range of 26:11 to 26:17).
    result["summary"]["course"] = {"file": str(course), "length_m": float(course_table["distance_m"].iloc[-1])}
    return result


def read_summaries(paths) -> dict:
    """Study summaries ``results/studies/RIDER/COURSE/KIND.json`` merged per (rider, course)."""
    merged = {}
    for f in paths:
        key = plan_place(f)[:2]
        try:
            merged.setdefault(key, {}).update(json.loads(Path(f).read_text()))
        except (OSError, ValueError, RecursionError) as exc:
            raise InputError(f, "", f"not a study summary ({exc})") from None
    return merged


def _finite(x):
    """None for a time that does not exist (a stalled race: inf); the stalled fraction says why."""
    x = float(x)
    return x if np.isfinite(x) else None


def summary_tables(summaries: dict) -> dict:
    """The report's study tables from every study summary: ``{(rider, course): merged summary}``."""
    rain, miss, winds = [], [], []
    for (rider, course), s in summaries.items():
        for r in s.get("rain", []):
            rain.append({"rider": rider, "course": course, **r})
        if "missed_targets" in s:
            m = s["missed_targets"]
            miss.append({"rider": rider, "course": course, "planned_s": m["planned_s"], "median_s": m["median_s"],
                         "sd_s": m["sd_s"], "p5_s": m["p5_s"], "p95_s": m["p95_s"],
                         "stretch_km": f"{m['stretch_m'][0] / 1000:.2f}-{m['stretch_m'][1] / 1000:.2f}",
                         "stretch_median_s": m["stretch_median_s"], "stretch_p5_s": m["stretch_p5_s"],
                         "stretch_p95_s": m["stretch_p95_s"], "exhausted_fraction": m["exhausted_fraction"]})
        for plan, w in s.get("random_winds", {}).items():
            winds.append({"rider": rider, "course": course, "plan": plan, "calm_s": s["calm_times_s"][plan], **w})
    rain_df = pd.DataFrame(rain, columns=["rider", "course", "planned_for", "raced_in", "finish_time_s"])
    if not rain_df.empty:
        rain_df = rain_df.pivot_table(index=["rider", "course", "planned_for"], columns="raced_in",
                                      values="finish_time_s").reset_index()
        rain_df.columns = [c if c not in ("dry", "rain") else f"raced_{c}_s" for c in rain_df.columns]
    return {"rain": rain_df, "missed-targets": pd.DataFrame(miss),
            "random-winds": pd.DataFrame(winds, columns=["rider", "course", "plan", "calm_s", "median_s", "p5_s",
                                                         "p95_s"])}
