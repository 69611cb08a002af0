"""Maximal-mean-power curves from recorded rides (GPX with power extensions, FIT).

Gaps: a ride is put on a 1 s clock. Missing seconds inside a gap of at most
:data:`MAX_FILLED_GAP_S` (a dropped sample or two) are filled by linear
interpolation between the neighbouring readings; a longer gap (a stop, a paused
recording) splits the ride into pieces and no averaging window crosses it. A gap
is never counted as zero power, which would lower every curve that spans it.
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import InputError, atomic_output

#: Standard durations of the curve [s], 1 s to 2 h.
STANDARD_DURATIONS_S = (1, 2, 5, 10, 15, 20, 30, 45, 60, 90, 120, 180, 240, 300, 420, 600, 900, 1200,
                        1800, 2700, 3600, 5400, 7200)
#: Longest gap in the recording that is bridged by interpolation [s].
MAX_FILLED_GAP_S = 5.0
_POWER_TAGS = {"power", "powerinwatts", "watts"}


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1].lower()


def read_gpx_power(path):
    """(timestamps [s since epoch], power [W]) of the track points of a GPX that carry power."""
    import gpxpy
    import gpxpy.gpx

    path = Path(path)
    try:
        gpx = gpxpy.parse(path.read_text(errors="replace"))
    except gpxpy.gpx.GPXException as exc:
        raise InputError(path, "", f"not a readable GPX file ({exc})") from None
    times, powers = [], []
    for trk in gpx.tracks:
        for seg in trk.segments:
            for p in seg.points:
                value = None
                for ext in p.extensions:
                    for el in ext.iter():
                        if _local(el.tag) in _POWER_TAGS and el.text and el.text.strip():
                            value = el.text.strip()
                if value is None or p.time is None:
                    continue
                try:
                    powers.append(float(value))
                except ValueError:
                    raise InputError(path, f"track point at {p.time}", f"power is not a number: {value!r}") from None
                times.append(p.time.timestamp())
    return np.array(times, float), np.array(powers, float)


def read_fit_power(path):
    """(timestamps [s], power [W]) of the record messages of a FIT file that carry power."""
    from garmin_fit_sdk import Decoder, Stream

    path = Path(path)
    try:
        decoder = Decoder(Stream.from_file(str(path)))
        if not decoder.is_fit():
            raise InputError(path, "", "not a FIT file")
        messages, errors = decoder.read()
    except InputError:
        raise
    except Exception as exc:  # the SDK raises bare exceptions on corrupt files
        raise InputError(path, "", f"not a readable FIT file ({exc})") from None
    if errors:
        raise InputError(path, "", f"not a readable FIT file ({errors[0]})")
    times, powers = [], []
    for rec in messages.get("record_mesgs", []):
        if rec.get("power") is None or rec.get("timestamp") is None:
            continue
        ts = rec["timestamp"]
        times.append(ts.timestamp() if isinstance(ts, datetime) else float(ts))
        powers.append(float(rec["power"]))
    return np.array(times, float), np.array(powers, float)


def read_ride(path):
    path = Path(path)
    if not path.exists():
        raise InputError(path, "", "no such file")
    suffix = path.suffix.lower()
    if suffix == ".gpx":
        t, p = read_gpx_power(path)
    elif suffix == ".fit":
        t, p = read_fit_power(path)
    else:
        raise InputError(path, "", "unknown ride format (expected .gpx or .fit)")
    if t.size == 0:
        raise InputError(path, "", "the ride has no power readings")
    bad = ~np.isfinite(p) | (p < 0)
    if bad.any():
        raise InputError(path, f"reading {int(np.flatnonzero(bad)[0]) + 1}", "negative or invalid power")
    order = np.argsort(t, kind="stable")
    return t[order], p[order]


def one_hz_pieces(times_s, power_w, max_filled_gap_s=MAX_FILLED_GAP_S):
    """Split at gaps longer than ``max_filled_gap_s`` and resample each piece to 1 Hz.

    A reading stands for the second that ends at its timestamp (how head units log).
    """
    t = np.asarray(times_s, float)
    p = np.asarray(power_w, float)
    keep = np.concatenate([[True], np.diff(t) > 0])  # repeated timestamps: keep the first
    t, p = t[keep], p[keep]
    cuts = np.flatnonzero(np.diff(t) > max_filled_gap_s) + 1
    pieces = []
    for tt, pp in zip(np.split(t, cuts), np.split(p, cuts)):
        grid = np.arange(tt[0], tt[-1] + 0.5, 1.0)
        pieces.append(np.interp(grid, tt, pp))
    return pieces


def best_mean_power(pieces, durations_s=STANDARD_DURATIONS_S):
    """Best average power over each duration, taken over all pieces [W]; NaN if none is that long."""
    best = np.full(len(durations_s), np.nan)
    for piece in pieces:
        c = np.concatenate([[0.0], np.cumsum(piece)])
        for i, d in enumerate(durations_s):
            if d <= piece.size:
                m = float(np.max(c[d:] - c[:-d]) / d)
                best[i] = m if not np.isfinite(best[i]) else max(best[i], m)
    return best


def mmp_from_rides(paths, durations_s=STANDARD_DURATIONS_S) -> pd.DataFrame:
    """The maximal-mean-power curve over several rides, with which ride set each point."""
    best = np.full(len(durations_s), np.nan)
    source = [""] * len(durations_s)
    for path in paths:
        t, p = read_ride(path)
        b = best_mean_power(one_hz_pieces(t, p), durations_s)
        for i in range(len(durations_s)):
            if np.isfinite(b[i]) and not (b[i] <= best[i]):
                best[i], source[i] = b[i], f"best {durations_s[i]} s of ride {Path(path).name}"
    ok = np.isfinite(best)
    if not ok.any():
        raise InputError(paths[0], "", "no ride is long enough for the shortest duration")
    return pd.DataFrame({"duration_s": np.asarray(durations_s)[ok], "power_w": np.round(best[ok], 1),
                         "source": np.asarray(source, dtype=object)[ok]})


def write_mmp(df: pd.DataFrame, path) -> None:
    with atomic_output(path) as tmp:
        df.to_csv(tmp, index=False)
