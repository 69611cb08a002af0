"""Fewer, coarser targets: neighbouring segments merged where the head unit cannot tell their
targets apart, as long as the merged plan, raced by the same simulator, loses at most a set time.

A head unit shows a target with a band about it (the FIT workout's +-3 %) and beeps when the
rider leaves it: on a flat course 34 targets between 389 and 397 W beeped for 1 W changes inside
that band and saved 0.5 s over holding one power. Two neighbouring targets within each other's
band become one, at their time-weighted mean power (the work of the two kept, at the same
speed), if racing the whole merged plan again costs no more than ``max_cost_s`` over the
optimiser's plan. The plan keeps its segments (the studies, the segments file and the laps
are the optimiser's): the merged segments hold one power each, which the head unit's workout
joins into one step (:func:`ttpace.outputs.export.merge_equal_steps`) and the page into one row.
Greedy: each round races every merge of two neighbours within the band, all
at once, and keeps the one whose plan is fastest, until each is outside the band or over the
cost (a merge refused once is tried again: the merges made since change what it costs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class MergedTargets:
    """Which of the optimiser's segments each merged target covers, and what merging cost."""

    #: (first, last) index into the optimiser's segments of each merged target.
    groups: list[tuple[int, int]]
    #: The merged targets [W], one per group.
    power_w: np.ndarray
    #: The optimiser's plan's finish and the merged plan's, raced by the same simulator [s].
    unmerged_s: float
    merged_s: float

    @property
    def cost_s(self) -> float:
        return self.merged_s - self.unmerged_s

    def expanded_w(self, n_segments) -> np.ndarray:
        """The merged targets on the optimiser's segments [W] (each group's one power repeated)."""
        out = np.empty(n_segments)
        for (a, b), p in zip(self.groups, self.power_w):
            out[a:b + 1] = p
        return out


def within_band(power_a_w, power_b_w, band_fraction) -> np.ndarray:
    """Two targets [W] a head unit cannot tell apart: they differ by less than the band
    (``band_fraction`` of their mean), so each lies within the other's."""
    a, b = np.asarray(power_a_w, float), np.asarray(power_b_w, float)
    return np.abs(a - b) < band_fraction * 0.5 * (a + b)


def _group_power(power_w, seg_time_s, a, b):
    """The time-weighted mean power of segments a..b [W]: the work they held, over their time."""
    return float(np.average(power_w[a:b + 1], weights=seg_time_s[a:b + 1]))


def merge_targets(model, power_w, band_fraction, max_cost_s, group_of=None) -> MergedTargets:
    """Merge neighbouring targets of ``power_w`` (one per segment of ``model`` [W]) within
    ``band_fraction`` of each other while the merged plan, raced by ``model.simulate``, is at
    most ``max_cost_s`` [s] slower than ``power_w`` raced the same way.

    ``group_of``: for a model whose strategies are one power per group of the race's segments
    (:class:`ttpace.planning.optimize.SameEveryLap`, whose splits are the segments'), each
    segment's group, so that a target's time is its group's over every lap."""
    p = np.asarray(power_w, float)
    base = model.simulate(p[None, :], splits=True)
    unmerged_s = float(base.finish_time_s[0])
    seg_time_s = np.diff(np.r_[0.0, base.split_times_s[0]])
    if group_of is not None:
        seg_time_s = np.bincount(group_of, seg_time_s, minlength=p.size)
    groups = [(i, i) for i in range(p.size)]
    targets = p.copy()
    merged_s = unmerged_s
    if not np.isfinite(unmerged_s) or not np.all(seg_time_s > 0):
        return MergedTargets(groups, targets, unmerged_s, merged_s)
    while len(groups) > 1:
        tries = [k for k in range(len(groups) - 1) if within_band(targets[k], targets[k + 1], band_fraction)]
        if not tries:
            break
        strategies = np.empty((len(tries), p.size))
        for row, k in enumerate(tries):
            merged_w = _group_power(p, seg_time_s, groups[k][0], groups[k + 1][1])
            strategies[row] = MergedTargets(groups[:k] + [(groups[k][0], groups[k + 1][1])] + groups[k + 2:],
                                            np.r_[targets[:k], merged_w, targets[k + 2:]], 0.0, 0.0
                                            ).expanded_w(p.size)
        finish_s = model.simulate(strategies).finish_time_s
        over = finish_s - unmerged_s > max_cost_s
        if over.all():
            break
        best = int(np.argmin(np.where(over, np.inf, finish_s)))
        k = tries[best]
        merged = (groups[k][0], groups[k + 1][1])
        targets = np.r_[targets[:k], _group_power(p, seg_time_s, *merged), targets[k + 2:]]
        groups = groups[:k] + [merged] + groups[k + 2:]
        merged_s = float(finish_s[best])
    return MergedTargets(groups, targets, unmerged_s, merged_s)


def segment_runs(power_w) -> list[tuple[int, int]]:
    """(first, last) index of each run of one power along a plan: the targets a rider sees."""
    p = np.asarray(power_w, float)
    cuts = np.flatnonzero(np.diff(p) != 0) + 1
    starts = np.r_[0, cuts]
    ends = np.r_[cuts - 1, p.size - 1]
    return [(int(a), int(b)) for a, b in zip(starts, ends)]


def merge_plan_targets(model, plan, targets) -> tuple[np.ndarray, float, dict]:
    """The merged targets of ``plan`` (an :class:`ttpace.planning.optimize.Plan` on ``model``)
    under ``targets`` (``optimizer.targets``): (power per segment [W], the merged plan's finish
    [s], the record for the plan's JSON). A plan of the same targets every lap is merged lap by
    lap alike (its groups of repeated segments), so that it stays the same every lap."""
    from ttpace.inputs.laps import lap_segment_groups, lap_starts_m
    from ttpace.planning.optimize import SameEveryLap

    laps = (plan.settings or {}).get("laps") or {}
    if laps.get("targets") == "same":
        tie = lap_segment_groups(model.course, model.segments, lap_starts_m(model.course))
        tied = SameEveryLap(model, tie)
        result = merge_targets(tied, tied.project(plan.power_w), targets.band_fraction, targets.max_cost_s, tie)
        power_w = tied.expand(result.expanded_w(tied.n_segments))
    else:
        result = merge_targets(model, plan.power_w, targets.band_fraction, targets.max_cost_s)
        power_w = result.expanded_w(model.n_segments)
    before = segment_runs(plan.power_w)
    after = segment_runs(power_w)
    record = {"targets_before": len(before), "targets_after": len(after),
              "band_fraction": float(targets.band_fraction), "max_cost_s": float(targets.max_cost_s),
              "unmerged_finish_time_s": result.unmerged_s, "cost_s": result.cost_s,
              "merged": [[a + 1, b + 1] for a, b in after]}
    return power_w, result.merged_s, record
