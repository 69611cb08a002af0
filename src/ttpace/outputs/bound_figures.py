"""Figures of the bound study (:mod:`ttpace.analysis.bound_study`): the segment plan's gap to
the continuous bound against its segments and levels, and the plan against the bound's
profile over the course. Functions take tables, not files, and return a Figure."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd


def gap_by_segments_and_levels(df: pd.DataFrame, name: str):
    """The gap [% of the bound] against the number of segments: a line per number of levels of
    the dynamic programme alone, one for any power per segment (DP then refinement), on equal
    segments; the course's own segments (cut at its slope changes) as open markers."""
    fig, ax = plt.subplots(figsize=(10.5, 4.8))
    equal = df[df["segmentation"] != "course"]
    own = df[df["segmentation"] == "course"]
    dp = equal[equal["optimiser"] == "dp"]
    colours = plt.cm.viridis(np.linspace(0.0, 0.85, dp["levels"].nunique()))
    for colour, (count, rows) in zip(colours, dp.groupby("levels"), strict=True):
        rows = rows.sort_values("segments")
        ax.plot(rows["segments"], rows["gap_to_bound_pct"], marker="o", color=colour,
                label=f"{count} power levels (the DP alone)")
        mine = own[(own["optimiser"] == "dp") & (own["levels"] == count)]
        ax.plot(mine["segments"], mine["gap_to_bound_pct"], marker="D", mfc="none", color=colour, ls="none")
    free = equal[equal["optimiser"] == "dp+refine"].sort_values("segments")
    ax.plot(free["segments"], free["gap_to_bound_pct"], marker="s", color="black", lw=2,
            label="any power per segment\n(DP + refinement: the pipeline's)")
    mine = own[own["optimiser"] == "dp+refine"]
    ax.plot(mine["segments"], mine["gap_to_bound_pct"], marker="*", ms=14, mfc="none", mec="black", ls="none",
            label="open markers: on the course's own\nsegments (cut at slope changes)")
    ax.set_xscale("log")
    ticks = sorted(df["segments"].unique())
    ax.set_xticks(ticks, [str(t) for t in ticks])
    ax.minorticks_off()
    ax.set_ylim(bottom=0)
    ax.set_xlabel("segments of equal length, each of one target power")
    ax.set_ylabel("slower than the bound [% of the bound's time]")
    ax.set_title(f"What the discrete plan leaves on the road: {name}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    return fig


def _steps(start_m, end_m, values):
    x = np.column_stack([start_m, end_m]).ravel() / 1000.0
    return x, np.repeat(np.asarray(values, float), 2)


def plan_against_bound(course: pd.DataFrame, plan: pd.DataFrame, trace: pd.DataFrame, profile: pd.DataFrame,
                       name: str):
    """Three panels over distance [km]: the elevation; the plan's target power [W] (a step a
    segment) against the bound's continuous profile; the plan's elapsed time less the
    bound's [s], which shows where the plan loses its gap."""
    fig, (ax_e, ax_p, ax_t) = plt.subplots(3, 1, figsize=(9.0, 7.0), sharex=True,
                                           gridspec_kw={"height_ratios": [1, 2.2, 1.4]})
    ax_e.fill_between(course["distance_m"] / 1000.0, course["elevation_m"], course["elevation_m"].min(),
                      color="0.8")
    ax_e.plot(course["distance_m"] / 1000.0, course["elevation_m"], color="0.3", lw=1)
    ax_e.set_ylabel("elevation [m]")
    ax_p.plot(*_steps(profile["start_m"], profile["end_m"], profile["power_w"]), color="tab:orange", lw=1,
              label="the bound's profile (a power a collocation interval)")
    # Merged targets (optimizer.targets) keep their segments: count the targets, not the rows.
    targets = 1 + int(np.count_nonzero(np.diff(plan["power_w"].to_numpy(float))))
    ax_p.plot(*_steps(plan["start_m"], plan["end_m"], plan["power_w"]), color="tab:blue", lw=2,
              label=f"the segment plan ({targets} targets on {len(plan)} segments)")
    ax_p.set_ylabel("power [W]")
    ax_p.legend(fontsize=9, loc="upper right")
    ax_p.grid(alpha=0.3)
    ends_m = profile["end_m"].to_numpy(float)
    plan_s = np.interp(ends_m, trace["distance_m"], trace["time_s"])
    ahead_s = plan_s - profile["time_s"].to_numpy(float)
    ax_t.plot(ends_m / 1000.0, ahead_s, color="tab:red")
    ax_t.axhline(0, color="0.5", lw=0.8)
    ax_t.set_ylabel("plan's time less\nthe bound's [s]")
    ax_t.set_xlabel("distance [km]")
    ax_t.grid(alpha=0.3)
    plan_total = float(plan["split_time_s"].iloc[-1])
    bound_total = float(profile["time_s"].iloc[-1])
    ax_e.set_title(f"{name}: the segment plan {plan_total:.1f} s against the bound {bound_total:.1f} s "
                   f"({plan_total - bound_total:+.1f} s)")
    fig.tight_layout()
    return fig
