"""Sensitivity studies of a plan: wind, rain, missed targets; and the tree search's convergence.

Every study races its variations in one batch through the vectorised simulator:
a plan raced in many winds is one call with a wind per strategy.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pandas as pd

from .simulate import RaceModel


def wind_grid(model: RaceModel, power_w, speeds_mps, n_directions: int) -> pd.DataFrame:
    """Finishing time of one plan raced in every wind of a grid (speed x direction it blows from)."""
    directions = np.arange(n_directions) * 360.0 / n_directions
    s, d = np.meshgrid(np.asarray(speeds_mps, float), directions, indexing="ij")
    s, d = s.ravel(), d.ravel()
    res = model.simulate(np.repeat(np.asarray(power_w, float)[None, :], s.size, axis=0),
                         wind_speed_mps=s, wind_from_deg=d)
    return pd.DataFrame({"wind_speed_mps": s, "wind_from_deg": d, "finish_time_s": res.finish_time_s,
                         "min_energy": res.min_energy})


def random_winds(model: RaceModel, power_w, n: int, rng, max_speed_mps=10.0) -> pd.DataFrame:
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


def convergence(model: RaceModel, levels, ns, k: int, seed: int, repeats: int = 1) -> pd.DataFrame:
    """Tree search at several n against the better optimiser: time, wall time, gap."""
    from .optimize import optimise

    rows = []
    best = optimise(model, "best", levels)
    for n in ns:
        for r in range(repeats):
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
