"""Laps of a lap course: where each lap starts, the first lap's segment boundaries repeated on
every later lap of the same road, and which segments repeat which (one power for both).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ttpace.inputs.segment_cuts import segment_boundaries

#: How close [m] the track must pass to the start point, and follow the first lap's
#: path, for that pass to start a new lap. GPS tracks of the same road on two laps
#: differ by a few metres (Tokyo 2020's two laps: 3.0 m apart everywhere); a road
#: crossing near the start is tens to hundreds of metres off within ``LAP_MATCH_M``.
LAP_TOLERANCE_M = 15.0
#: Length of path after a pass compared with the course's first metres [m].
LAP_MATCH_M = 300.0
#: Shortest lap [m]: a pass nearer than this to the start or the finish is not a lap
#: (the finish line of a loop is within metres of its start line).
MIN_LAP_M = 1000.0


def lap_starts_m(course: pd.DataFrame, tolerance_m=LAP_TOLERANCE_M, match_m=LAP_MATCH_M,
                 min_lap_m=MIN_LAP_M) -> np.ndarray:
    """Where each lap of a lap course starts [m]: 0, then every pass of the start point.

    A pass is a local minimum of the horizontal distance from the start point along the
    gridded path (``east_m, north_m``), refined to the point of the path nearest the start
    point (the start point projected onto the grid edges beside the minimum), that is
    within ``tolerance_m`` of it and followed by ``match_m`` of path within
    ``tolerance_m`` of the course's first ``match_m`` (same road, same direction). A
    course that never passes its start again (point to point, or one loop) has one
    lap, ``[0.0]``; so has a profile-only course (no path).

    Parameters
    ----------
    course : DataFrame  the gridded course (``distance_m, east_m, north_m``) [m]
    tolerance_m, match_m, min_lap_m : float [m]
    """
    d = course["distance_m"].to_numpy(float)
    if "east_m" not in course or not np.isfinite(course["east_m"]).all():
        return np.array([0.0])
    xy = course[["east_m", "north_m"]].to_numpy(float)
    r = np.hypot(*(xy - xy[0]).T)
    s = np.arange(0.0, match_m + 1e-9, 10.0)
    first = np.column_stack([np.interp(s, d, xy[:, 0]), np.interp(s, d, xy[:, 1])])
    starts = [0.0]
    for i in np.flatnonzero((r[1:-1] <= r[:-2]) & (r[1:-1] <= r[2:])) + 1:
        best, at = np.inf, d[i]
        for j in (i - 1, i):  # the two grid edges beside the minimum
            edge = xy[j + 1] - xy[j]
            u = np.clip(np.dot(xy[0] - xy[j], edge) / max(np.dot(edge, edge), 1e-12), 0.0, 1.0)
            gap = np.hypot(*(xy[j] + u * edge - xy[0]))
            if gap < best:
                best, at = gap, d[j] + u * (d[j + 1] - d[j])
        if best > tolerance_m or at - starts[-1] < min_lap_m or d[-1] - at < min_lap_m:
            continue
        after = np.column_stack([np.interp(at + s, d, xy[:, 0]), np.interp(at + s, d, xy[:, 1])])
        if np.hypot(*(after - first).T).max() <= tolerance_m:
            starts.append(float(at))
    return np.array(starts)


#: boundary of the first lap is looked for on a later lap [-]: two recorded laps of the same road
#: differ in length by GPS noise (tenths of a percent), not by percents.
LAP_SEARCH_FRACTION = 0.02


def _nearest_on_lap(xy, point, lo: int, hi: int) -> tuple[int, float]:
    """Grid index in [lo, hi) nearest (horizontally) to ``point``, and its distance [m]."""
    gap = np.hypot(*(xy[lo:hi] - point).T)
    i = int(np.argmin(gap))
    return lo + i, float(gap[i])


#: Every this many grid points (and the last) of a later lap's stretch are checked to be on the
#: first lap's road: 50 m apart on the 10 m grid, closer than any turn off a road.
_ROAD_CHECK_EVERY = 5


def _on_same_road(xy, lo: int, hi: int, ref_lo: int, ref_hi: int, tolerance_m: float) -> bool:
    """Whether the path's grid points lo..hi are all within ``tolerance_m`` of points ref_lo..ref_hi."""
    # Imported here, not with the module: scipy.spatial costs a third of a second to import and
    # only a lap course's gridding needs it, while every job that reads a course imports this.
    from scipy.spatial import cKDTree

    points = xy[np.unique(np.r_[np.arange(lo, hi, _ROAD_CHECK_EVERY), hi])]
    gap, _ = cKDTree(xy[ref_lo:ref_hi + 1]).query(points, distance_upper_bound=tolerance_m)
    return bool(np.isfinite(gap).all())


def lap_boundaries(distance_m, elevation_m, slope, xy, lap_starts_m, min_length_m: float, smoothing: int,
                   tolerance_m=LAP_TOLERANCE_M):
    """Segment boundaries (grid indices) of a lap course: the first lap's, repeated on every lap.

    The first lap is cut by :func:`segment_boundaries`. On each later lap, each of its boundaries
    is put at the grid point of that lap nearest (horizontally) to the same place on the road,
    looked for within :data:`LAP_SEARCH_FRACTION` of a lap of as far on from the boundary before
    as on lap 1, and the lap's last segment ends where the lap does. A segment is repeated only
    if its boundary is within ``tolerance_m`` of lap 1's and every 50 m of it within
    ``tolerance_m`` of the road of its twin on lap 1; the first that is not (the lap leaves the
    road: a finish up another road, or past the line) ends the repetition, and the rest of that
    lap is cut afresh. A last piece shorter than ``min_length_m`` joins the segment before it.
    So every lap has the same segments as far as it is the same road, and a plan can give each
    lap the same targets (:func:`lap_segment_groups`). Laps shorter than ``min_length_m``: the
    course is cut as one (:func:`segment_boundaries`), segments spanning laps.

    Parameters
    ----------
    distance_m, elevation_m, slope : arrays of the grid [m], [m], [rad]
    xy : array (n, 2)  east and north of the grid points [m]
    lap_starts_m : array [m]  from :func:`lap_starts_m`; one lap gives :func:`segment_boundaries`
    """
    d = np.asarray(distance_m, float)
    starts = [int(np.argmin(np.abs(d - s))) for s in lap_starts_m] + [d.size - 1]
    if len(starts) <= 2 or d[starts[1]] < min_length_m:
        return segment_boundaries(d, elevation_m, slope, min_length_m, smoothing)
    first = segment_boundaries(d[:starts[1] + 1], elevation_m[:starts[1] + 1], slope[:starts[1] + 1],
                               min_length_m, smoothing)
    bounds = list(first)
    window = max(2, int(LAP_SEARCH_FRACTION * starts[1]))
    for k in range(1, len(starts) - 1):
        a, z = starts[k], starts[k + 1]
        last, twin_last = a, 0  # the last boundary repeated on this lap, and its twin on lap 1
        for twin in first[1:]:
            if twin == first[-1]:  # the lap's end
                i = z
            else:
                expected = last + (twin - twin_last)
                lo, hi = max(last + 1, expected - window), min(z, expected + window + 1)
                if lo >= hi:
                    break
                i, gap = _nearest_on_lap(xy, xy[twin], lo, hi)
                if gap > tolerance_m:
                    break
            if not _on_same_road(xy, last, i, twin_last, twin, tolerance_m):
                break
            if i != z:
                bounds.append(i)
            last, twin_last = i, twin
        if last != z:  # the lap left the first lap's road: cut the rest afresh
            rest = segment_boundaries(d[last:z + 1], elevation_m[last:z + 1], slope[last:z + 1], min_length_m,
                                      smoothing)
            bounds.extend(int(r) + last for r in rest[1:-1])
        if d[z] - d[bounds[-1]] < min_length_m and bounds[-1] != a:
            bounds.pop()
        bounds.append(z)
    return np.asarray(bounds, dtype=int)


#: Largest difference in mean grade between a segment of a later lap and the first lap's segment
#: it repeats for the two to be given one power [-]: GPS elevations of one road on two laps
#: differ by metres, a few tenths of a percent over the shortest segment (800 m).
LAP_GRADE_TOLERANCE = 0.005


def lap_segment_groups(course: pd.DataFrame, segments: pd.DataFrame, starts_m=None, tolerance_m=LAP_TOLERANCE_M,
                       grade_tolerance=LAP_GRADE_TOLERANCE) -> np.ndarray:
    """Which segments repeat a segment of the first lap: one group number per segment.

    A segment of a later lap is in the group of the first lap's segment that starts and ends
    within ``tolerance_m`` (horizontally) of the same places and whose mean grade is within
    ``grade_tolerance``; every other segment is a group of its own. Groups are numbered from 0
    without gaps, in the order of their first segment. One lap (or a profile without a map)
    gives ``0, 1, ..., n − 1``.

    Parameters
    ----------
    course : DataFrame  the gridded course (``distance_m``, ``east_m``, ``north_m``)
    segments : DataFrame  ``start_m, end_m`` (grades from the course's elevation at their ends)
    starts_m : array [m], optional  the laps' starts, if known: :func:`lap_starts_m`
    """
    n = len(segments)
    groups = np.arange(n)
    starts = lap_starts_m(course) if starts_m is None else np.asarray(starts_m, float)
    if starts.size < 2:
        return groups
    d = course["distance_m"].to_numpy(float)
    east, north = course["east_m"].to_numpy(float), course["north_m"].to_numpy(float)
    a, z = segments["start_m"].to_numpy(float), segments["end_m"].to_numpy(float)
    elevation = course["elevation_m"].to_numpy(float)
    grade = (np.interp(z, d, elevation) - np.interp(a, d, elevation)) / (z - a)
    pa = np.column_stack([np.interp(a, d, east), np.interp(a, d, north)])
    pz = np.column_stack([np.interp(z, d, east), np.interp(z, d, north)])
    lap1 = np.flatnonzero(z <= starts[1] + tolerance_m)
    for j in np.flatnonzero(a >= starts[1] - tolerance_m):
        near = ((np.hypot(*(pa[lap1] - pa[j]).T) <= tolerance_m) & (np.hypot(*(pz[lap1] - pz[j]).T) <= tolerance_m)
                & (np.abs(grade[lap1] - grade[j]) <= grade_tolerance))
        if near.any():
            groups[j] = groups[lap1[np.flatnonzero(near)[0]]]
    return np.unique(groups, return_inverse=True)[1].astype(np.int64)
