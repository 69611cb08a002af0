"""How far the paper's discrete problem leaves its plans from the best possible: the segment
plan's gap to the continuous bound as the segments and the power levels grow (issue 34).

The paper chooses one of a few power levels on each of a few segments. Both choices are
measured against the one continuous bound (``ttpace bound``: the least time over every power
profile in the same model):

- the levels: the dynamic programme alone, the exact optimum of the discrete problem, at each
  number of levels (``level_counts``, spanning ``optimizer.levels``' CP fractions);
- the segments: the pipeline's optimiser (DP then continuous refinement: any power on each
  segment, so the levels no longer matter), on equal segments (``segment_counts`` of them, cut
  at grid points; the course's own segments, cut at its slope changes, are the
  pipeline plan's row).
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from ttpace.inputs.segments import SEGMENT_COLUMNS
from ttpace.params.config import OptimizerConfig
from ttpace.planning.optimize import dynamic_programming, power_levels
from ttpace.planning.plans import make_plan


def equal_segments(course: pd.DataFrame, count: int) -> pd.DataFrame:
    """``count`` segments of equal length, each cut at the first grid point at or past its end
    (so that ``count`` and ``2 count`` cut at the same points): a segments table as
    :func:`ttpace.inputs.segments.segment_table` writes it."""
    d = course["distance_m"].to_numpy(float)
    e = course["elevation_m"].to_numpy(float)
    cuts = np.unique(np.searchsorted(d, np.linspace(0.0, d[-1], int(count) + 1)).clip(0, d.size - 1))
    start, end = d[cuts[:-1]], d[cuts[1:]]
    return pd.DataFrame({
        "segment_id": np.arange(1, cuts.size), "start_m": start, "end_m": end, "length_m": end - start,
        "mean_grade": (e[cuts[1:]] - e[cuts[:-1]]) / (end - start),
        "elevation_start_m": e[cuts[:-1]], "elevation_end_m": e[cuts[1:]],
    })[SEGMENT_COLUMNS]


def _row(what, segmentation, segments, levels, time_s, bound_s, wall_s):
    return {"optimiser": what, "segmentation": segmentation, "segments": segments, "levels": levels,
            "finish_time_s": time_s, "gap_to_bound_s": time_s - bound_s,
            "gap_to_bound_pct": 100.0 * (time_s - bound_s) / bound_s, "wall_time_s": wall_s}


def gap_by_segments_and_levels(own, opt: OptimizerConfig, bound_s: float, segment_counts,
                               level_counts) -> pd.DataFrame:
    """One row per optimiser, segmentation and number of levels: the segments, the plan's time
    [s], its gap to ``bound_s`` [s] and [% of the bound], the optimiser's wall time [s].
    ``own``: the race's model on the course's own segments. ``optimiser``: ``dp`` (the discrete
    optimum at ``levels`` levels) or ``dp+refine`` (any power per segment; ``levels`` the
    configured count it started from). ``segmentation``: the course's own segments (``course``)
    or ``equal N``."""
    # The optimiser's plans as it makes them: merging targets the head unit cannot tell apart
    # (optimizer.targets) is for the rider, and would blur the segments' count.
    opt = opt.model_copy(update={"targets": opt.targets.model_copy(update={"merge": False})})
    models = [("course", own)] + [(f"equal {int(n)}", own.with_segments(equal_segments(own.course, n)))
                                  for n in segment_counts]
    rows = []
    for name, model in models:
        start = time.perf_counter()
        _, _, summary = make_plan(model, opt, {})
        t = summary["finish_time_s"]
        rows.append(_row("dp+refine", name, model.n_segments, opt.levels.count,
                         np.nan if t is None else t, bound_s, time.perf_counter() - start))
        for count in level_counts:
            levels = power_levels(model.cp_w, **{**opt.levels.model_dump(), "count": int(count), "power_w": None})
            start = time.perf_counter()
            plan = dynamic_programming(model, levels)
            rows.append(_row("dp", name, model.n_segments, int(count), float(plan.finish_time_s), bound_s,
                             time.perf_counter() - start))
    return pd.DataFrame(rows)
