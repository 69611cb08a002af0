"""Laps and out-and-backs of a ride, from its positions: what Chung's protocol needs.

The virtual elevation method (Chung 2003) can only be checked, and CdA told from
C_rr, where the rider comes back to where the stretch started: there the true
elevation is the same, so the virtual profile must be too, whatever the altimeter's
drift. A ride that never comes back (point to point) gives a profile that any
(CdA, C_rr) along a line fits about as well, and is refused.

A *circuit* runs from one pass at the stretch's first position to the next; each is
a *lap* (a loop) or an *out-and-back* (the way back retraces the way out).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ttpace.base.errors import InputError
from ttpace.base.geo import local_enu_m

#: A pass at the start: the rider comes within this distance of the stretch's first position [m].
#: A head unit's GPS is good to some 5-10 m, and at 1 Hz and 15 m/s the nearest reading to a
#: point ridden through is up to 7.5 m from it: 30 m holds both with room, and is short of the
#: width of a road junction, where another road would start.
RETURN_RADIUS_M = 30.0
#: Farther than this from the start between two passes, or the "circuit" is a rider standing
#: or circling at the start [m]: a shorter circuit has too little road to measure drag on.
MIN_EXCURSION_M = 300.0
#: The way back retraces the way out when its median distance from it is under this [m]:
#: the two sides of one road are some 5-10 m apart, plus GPS error.
RETRACE_M = 30.0


@dataclass(frozen=True)
class Circuits:
    """Where the closed circuits of a stretch are (indices into its readings)."""

    bounds: list  # reading index of each pass at the start, first to last
    kinds: list  # "lap" or "out-and-back", one per circuit

    def describe(self) -> str:
        counts = {k: self.kinds.count(k) for k in ("out-and-back", "lap") if k in self.kinds}
        return ", ".join(f"{n} {k}{'s' if n > 1 else ''}" for k, n in counts.items())


def _passes(dist_m):
    """Reading index of the nearest approach to the start in each visit after an excursion."""
    passes = [0]
    i, n = 0, dist_m.size
    while True:
        away = np.flatnonzero(dist_m[i:] > MIN_EXCURSION_M)
        if away.size == 0:
            return passes
        j = i + away[0]
        back = np.flatnonzero(dist_m[j:] < RETURN_RADIUS_M)
        if back.size == 0:
            return passes
        k = j + back[0]
        leave = np.flatnonzero(dist_m[k:] >= RETURN_RADIUS_M)
        stop = k + leave[0] if leave.size else n
        # Nearest reading of this visit: the pass is there, not at the visit's edge.
        passes.append(k + int(np.argmin(dist_m[k:stop])))
        i = stop


def _kind(east_m, north_m):
    """'out-and-back' when the way back (after the farthest point) retraces the way out."""
    far = int(np.argmax(np.hypot(east_m - east_m[0], north_m - north_m[0])))
    out = np.column_stack([east_m[: far + 1], north_m[: far + 1]])
    back = np.column_stack([east_m[far:], north_m[far:]])
    if len(out) < 2 or len(back) < 2:
        return "lap"
    gap_m, _ = cKDTree(out).query(back)
    return "out-and-back" if np.median(gap_m) < RETRACE_M else "lap"


def find_circuits(path, lat_deg, lon_deg) -> Circuits:
    """The laps and out-and-backs of a stretch; refuses, in one line, a stretch with none."""
    lat = np.asarray(lat_deg, float)
    lon = np.asarray(lon_deg, float)
    ok = np.isfinite(lat) & np.isfinite(lon)
    if ok.sum() < 2:
        raise InputError(path, "positions", "the ride has no positions, so its laps or out-and-back cannot be "
                         "found; the method needs one (Chung's protocol)")
    # Readings without a position keep the last one seen: they cannot mark a pass of their own.
    idx = np.maximum.accumulate(np.where(ok, np.arange(lat.size), 0))
    first = int(np.argmax(ok))
    idx[:first] = first
    east, north, _ = local_enu_m(lat[idx], lon[idx], 0.0, lat[first], lon[first], 0.0)
    dist = np.hypot(east, north)
    bounds = _passes(dist)
    if len(bounds) < 2:
        raise InputError(path, "positions", f"no laps or out-and-back: the stretch ends {dist[-1]:.0f} m from "
                         f"where it starts and never passes within {RETURN_RADIUS_M:.0f} m of it again; the "
                         "method needs the rider back where the stretch starts (Chung's protocol): choose "
                         "--from-s/--to-s around laps or an out-and-back")
    kinds = [_kind(east[a:b + 1], north[a:b + 1]) for a, b in zip(bounds[:-1], bounds[1:])]
    return Circuits(bounds=bounds, kinds=kinds)
