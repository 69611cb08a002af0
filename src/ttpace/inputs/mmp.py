"""Ride files (GPX with power extensions, FIT) and maximal-mean-power curves.

Gaps: a ride is put on a 1 s clock. Missing seconds inside a gap of at most
:data:`MAX_FILLED_GAP_S` (a dropped sample or two) are filled by linear
interpolation between the neighbouring readings; a longer gap (a stop, a paused
recording) splits the ride into pieces and no averaging window crosses it. A gap
is never counted as zero power, which would lower every curve that spans it.

What real head units write, and what is done with it (each said in a warning):

- a FIT file whose end is damaged (no closing CRC, a unit that died mid-write):
  every record decoded before the damage is kept;
- a multisport FIT file: only the records inside its cycling sessions count;
- readings above :data:`MAX_PLAUSIBLE_POWER_W` are dropped as missing.

The curve itself is not always monotone: the best 60 s can beat the best 45 s
when 45 does not divide 60. A fit uses the non-increasing envelope
(:func:`envelope_w`), the best power held for *at least* each duration.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np
import pandas as pd

from ttpace.base.errors import InputError, atomic_output
from ttpace.base.provenance import sha256_of

log = logging.getLogger(__name__)

#: Standard durations of the curve [s], 1 s to 2 h.
STANDARD_DURATIONS_S = (1, 2, 5, 10, 15, 20, 30, 45, 60, 90, 120, 180, 240, 300, 420, 600, 900, 1200,
                        1800, 2700, 3600, 5400, 7200)
#: Longest gap in the recording that is bridged by interpolation [s].
MAX_FILLED_GAP_S = 5.0
#: Highest power a reading may have [W]. The highest peak powers measured on elite track
#: sprinters are about 2,400-2,600 W (Dorel et al. 2005, Eur J Appl Physiol 94:1; the
#: 1 s peaks of world-class sprinters reported since); 3,000 W leaves a margin above them,
#: so a higher reading is a power-meter glitch, not a rider.
MAX_PLAUSIBLE_POWER_W = 3000.0
#: FIT session sports whose records count as a ride.
CYCLING_SPORTS = {"cycling", "e_biking"}
_POWER_TAGS = {"power", "powerinwatts", "watts"}
_DEG_PER_SEMICIRCLE = 180.0 / 2**31
#: How the CSV written by :func:`write_mmp` says what its columns are.
MMP_CSV_HEADER = (
    "# power_w: maximal mean power, the best average over exactly duration_s (not always monotone).\n"
    "# envelope_power_w: the best power held for at least duration_s, the largest power_w at this or\n"
    "# any longer duration; this non-increasing envelope is what `ttpace fit` fits. Where the two differ\n"
    "# the source says which longer duration raised the point.\n")


@dataclass
class Ride:
    """One ride as recorded: a reading per row, NaN where the unit logged no value.

    ``notes`` are the warnings raised while reading it (what was left out or kept, and why).
    """

    path: Path
    data: pd.DataFrame  # time_s, power_w, speed_mps, distance_m, elevation_m, lat_deg, lon_deg[, temperature_c]
    notes: list[str] = field(default_factory=list)
    scope: str = "the ride"  # what was counted, for messages: "the ride" or "the cycling sessions"


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1].lower()


def _warn(notes, path, message):
    notes.append(message)
    log.warning("%s: %s", path, message)


def read_gpx(path) -> Ride:
    """Track points of a GPX: time, power (from the extensions), elevation and distance."""
    import gpxpy
    import gpxpy.gpx

    path = Path(path)
    try:
        gpx = gpxpy.parse(path.read_text(errors="replace"))
    except gpxpy.gpx.GPXException as exc:
        raise InputError(path, "", f"not a readable GPX file ({exc})") from None
    rows = []
    for trk in gpx.tracks:
        for seg in trk.segments:
            prev = None
            for p in seg.points:
                if p.time is None:
                    continue
                value = np.nan
                for ext in p.extensions:
                    for el in ext.iter():
                        if _local(el.tag) in _POWER_TAGS and el.text and el.text.strip():
                            try:
                                value = float(el.text.strip())
                            except ValueError:
                                raise InputError(path, f"track point at {p.time}",
                                                 f"power is not a number: {el.text.strip()!r}") from None
                step = 0.0 if prev is None else p.distance_2d(prev) or 0.0
                rows.append((p.time.timestamp(), value, np.nan, step,
                             np.nan if p.elevation is None else float(p.elevation), p.latitude, p.longitude))
                prev = p
    df = pd.DataFrame(rows, columns=["time_s", "power_w", "speed_mps", "distance_m", "elevation_m", "lat_deg",
                                     "lon_deg"])
    df["distance_m"] = df["distance_m"].cumsum()  # along each track segment, from the GPS positions
    return Ride(path, df)


def _timestamp_s(ts):
    return ts.timestamp() if isinstance(ts, datetime) else float(ts)


def read_fit(path) -> Ride:
    """Record messages of a FIT file, cycling sessions only, keeping what precedes any damage."""
    path = Path(path)
    notes: list[str] = []
    messages, errors, bytes_read = _decode_fit(path)
    records = [r for r in messages.get("record_mesgs", []) if r.get("timestamp") is not None]
    if errors:
        if not records:
            raise InputError(path, "", f"not a readable FIT file ({errors[0]})")
        size = path.stat().st_size
        first, last = _timestamp_s(records[0]["timestamp"]), _timestamp_s(records[-1]["timestamp"])
        _warn(notes, path, f"damaged FIT file ({errors[0]}, at byte {bytes_read:,} of {size:,}): "
                           f"kept the {len(records):,} records read before the damage, "
                           f"{last - first:,.0f} s of riding")
    df = _fit_record_table(records)
    sessions = [s for s in messages.get("session_mesgs", [])
                if s.get("start_time") is not None and s.get("timestamp") is not None]
    if sessions:
        keep, left_out = _inside_cycling_sessions(path, df["time_s"].to_numpy(), sessions)
        if left_out:
            what = ", ".join(f"{s} {d:,.0f} s ({n:,} records)" for s, d, n in left_out)
            _warn(notes, path, f"multisport file: counted the cycling sessions only, left out {what}")
        df = df[keep].reset_index(drop=True)
        if left_out:
            return Ride(path, df, notes, "the cycling sessions")
    return Ride(path, df, notes)


def _decode_fit(path: Path) -> tuple[dict, list, int]:
    """The FIT file's messages, the decoder's errors (a damaged end), and the byte it stopped at."""
    from garmin_fit_sdk import Decoder, Stream

    try:
        stream = Stream.from_file(str(path))
        decoder = Decoder(stream)
        if not decoder.is_fit():
            raise InputError(path, "", "not a FIT file")
        messages, errors = decoder.read()
    except InputError:
        raise
    except Exception as exc:  # the SDK raises bare exceptions on files it cannot open
        raise InputError(path, "", f"not a readable FIT file ({exc})") from None
    return messages, errors, stream.position()


def _fit_record_table(records: list[dict]) -> pd.DataFrame:
    """The record messages as a Ride's table, NaN where a record lacks a field (the first of
    ``key, *alternatives`` that it has: a unit writes enhanced_speed, speed, or both)."""

    def column(key, *alternatives):
        out = np.full(len(records), np.nan)
        for i, r in enumerate(records):
            for k in (key, *alternatives):
                v = r.get(k)
                if v is not None:
                    out[i] = float(v)
                    break
        return out

    t = np.array([_timestamp_s(r["timestamp"]) for r in records], float)
    return pd.DataFrame({"time_s": t, "power_w": column("power"),
                         "speed_mps": column("enhanced_speed", "speed"), "distance_m": column("distance"),
                         "elevation_m": column("enhanced_altitude", "altitude"),
                         "lat_deg": column("position_lat") * _DEG_PER_SEMICIRCLE,
                         "lon_deg": column("position_long") * _DEG_PER_SEMICIRCLE,
                         "temperature_c": column("temperature")})


def _inside_cycling_sessions(path: Path, time_s: np.ndarray, sessions: list[dict]):
    """Which records (by their time [s]) fall in a cycling session, and the other sessions
    as (sport, duration [s], records in it); refused if no session is a ride."""
    keep = np.zeros(time_s.size, bool)
    left_out = []
    for s in sessions:
        start, end = _timestamp_s(s["start_time"]), _timestamp_s(s["timestamp"])
        inside = (time_s >= start) & (time_s <= end)
        sport = str(s.get("sport", "unknown"))
        if sport in CYCLING_SPORTS:
            keep |= inside
        else:
            left_out.append((sport, end - start, int(inside.sum())))
    if not keep.any() and left_out:
        raise InputError(path, "", "not a ride: no cycling session (sessions: "
                         + ", ".join(sorted({s for s, _, _ in left_out})) + ")")
    return keep, left_out


def read_ride(path) -> Ride:
    """A ride file, by its suffix (.gpx or .fit), in time order."""
    path = Path(path)
    if not path.exists():
        raise InputError(path, "", "no such file")
    suffix = path.suffix.lower()
    if suffix == ".gpx":
        ride = read_gpx(path)
    elif suffix == ".fit":
        ride = read_fit(path)
    else:
        raise InputError(path, "", "unknown ride format (expected .gpx or .fit)")
    # Numbers throughout, NaN where nothing was logged (a GPX without power has None there).
    data = ride.data.apply(pd.to_numeric, errors="coerce").astype(float)
    ride.data = data.sort_values("time_s", kind="stable").reset_index(drop=True)
    return ride


class NoPowerError(InputError):
    """A ride with no plausible power reading: among several rides it is left out."""


def ride_power(ride: Ride, max_power_w=MAX_PLAUSIBLE_POWER_W):
    """(timestamps [s], power [W]) of the readings that carry a plausible power.

    Readings above ``max_power_w`` are dropped as missing, with a warning; none left, none at
    all, or only readings of 0 W (a unit with no power meter paired), raises :class:`NoPowerError`.
    """
    t = ride.data["time_s"].to_numpy(float)
    p = ride.data["power_w"].to_numpy(float)
    has = np.isfinite(p)
    if not has.any():
        raise NoPowerError(ride.path, "", f"{ride.scope} {'has' if ride.scope == 'the ride' else 'have'} "
                           "no power readings (no power meter)")
    bad = has & (p < 0)
    if bad.any():
        raise InputError(ride.path, f"reading {int(np.flatnonzero(bad)[0]) + 1}", "negative power")
    spikes = has & (p > max_power_w)
    if spikes.any():
        _warn(ride.notes, ride.path, f"dropped {int(spikes.sum())} reading(s) above the plausible maximum "
                                     f"of {max_power_w:g} W (highest {p[spikes].max():,.0f} W) as missing")
    keep = has & ~spikes
    if not keep.any():
        raise NoPowerError(ride.path, "", "no power reading is plausible")
    if not (p[keep] > 0).any():
        # A head unit with no power meter paired writes 0 W in every record (the Edge 500 and
        # others do): its curve would be 0 W at every duration, which `ttpace fit` then refused
        # without naming the ride. Zeros among real readings are coasting and are kept.
        raise NoPowerError(ride.path, "", f"every power reading of {ride.scope} is 0 W (no power meter paired)")
    return t[keep], p[keep]


def read_ride_power(path):
    """(timestamps [s], power [W]) of a ride file; see :func:`read_ride` and :func:`ride_power`."""
    return ride_power(read_ride(path))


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


def envelope_w(power_w):
    """Non-increasing envelope of a curve sorted by duration [W].

    At each duration, the largest power at that or any longer duration: the best
    power held for at least that long (what sweatpy's ``monotonic=True`` gives).

    Parameters
    ----------
    power_w : array [W]  maximal mean power at increasing durations
    """
    p = np.asarray(power_w, float)
    return np.maximum.accumulate(p[::-1])[::-1]


def mmp_from_rides(paths, durations_s=STANDARD_DURATIONS_S) -> pd.DataFrame:
    """The maximal-mean-power curve over several rides, its envelope, and which ride set each point.

    Columns ``duration_s, power_w, envelope_power_w, source`` (see :data:`MMP_CSV_HEADER`);
    ``attrs["notes"]`` holds the warnings raised while reading the rides. A ride given twice
    (the same file, or another file with the same bytes: a copy) is counted once, with a
    warning: the curve is the same either way, but the rider meant to give two rides. Of
    several rides, one without a plausible power reading (no power field, or 0 W throughout: no
    power meter) is left out with a warning naming it; of one, or when none has power, it is
    refused in one line naming each ride and what it lacks.
    """
    best = np.full(len(durations_s), np.nan)
    source = [""] * len(durations_s)
    notes = []
    seen = {}  # the bytes' digest -> the first path with them
    powerless = []
    for path in paths:
        digest = sha256_of(path) if Path(path).is_file() else None
        if digest is not None and digest in seen:
            first = seen[digest]
            what = "given twice" if Path(path).resolve() == Path(first).resolve() else f"the same bytes as {first}"
            message = f"{what}: counted once (one ride, not two)"
            notes.append(f"{Path(path).name}: {message}")
            log.warning("%s: %s", path, message)
            continue
        if digest is not None:
            seen[digest] = path
        ride = read_ride(path)
        try:
            b = best_mean_power(one_hz_pieces(*ride_power(ride)), durations_s)
        except NoPowerError as exc:
            if len(paths) == 1:
                raise
            # A season's rides with one commute on a bike without a power meter refused them all.
            message = f"{exc.problem}: left out of the curve"
            notes.append(f"{Path(path).name}: {message}")
            log.warning("%s: %s", path, message)
            powerless.append((str(path), exc.problem))
            continue
        notes += [f"{Path(path).name}: {n}" for n in ride.notes]
        for i in range(len(durations_s)):
            if np.isfinite(b[i]) and not (b[i] <= best[i]):
                best[i], source[i] = b[i], f"best {durations_s[i]} s of ride {Path(path).name}"
    ok = np.isfinite(best)
    if powerless and len(powerless) == len(seen):
        if len(seen) == 1:  # one ride, given twice
            raise NoPowerError(paths[0], "", powerless[0][1])
        each = "; ".join(f"{name}: {problem}" for name, problem in powerless)
        folder = os.path.commonpath([str(Path(p).resolve().parent) for p, _ in powerless])
        raise InputError(folder, "", f"none of the {len(seen)} rides has a plausible power reading ({each})")
    if not ok.any():
        raise InputError(paths[0], "", "no ride is long enough for the shortest duration")
    d = np.asarray(durations_s)[ok]
    raw = np.round(best[ok], 1)
    env = envelope_w(raw)
    source = list(np.asarray(source, dtype=object)[ok])
    for i in np.flatnonzero(env > raw):
        j = i + int(np.flatnonzero(raw[i:] == env[i])[0])
        source[i] += f"; envelope raised to the best {d[j]} s ({source[j].split(' of ride ')[-1]})"
    df = pd.DataFrame({"duration_s": d, "power_w": raw, "envelope_power_w": env, "source": source})
    df.attrs["notes"] = notes
    return df


def write_mmp(df: pd.DataFrame, path) -> None:
    with atomic_output(path) as tmp:
        with open(tmp, "w") as f:
            f.write(MMP_CSV_HEADER)
            df.to_csv(f, index=False)


def raised_points(duration_s, power_w):
    """Points of a curve that its envelope raises: ``[{duration_s, power_w, envelope_power_w}]``."""
    d = np.asarray(duration_s, float)
    p = np.asarray(power_w, float)
    env = envelope_w(p)
    return [{"duration_s": float(d[i]), "power_w": float(p[i]), "envelope_power_w": float(env[i])}
            for i in np.flatnonzero(env > p)]
