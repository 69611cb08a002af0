"""Ride files -> maximal-mean-power curves, on real head-unit files and made-up damaged ones.

The reference for every curve is computed here independently of ttpace: the FIT file
decoded by fitdecode (not the Garmin SDK ttpace reads with), the GPX parsed with
ElementTree, then a plain numpy rolling mean (np.convolve) over the 1 Hz series.
"""

import logging
import xml.etree.ElementTree as ET
from datetime import datetime, timedelta, timezone

import fitdecode
import numpy as np
import pandas as pd
import pytest

from ttpace.cli.main import main as cli
from ttpace.inputs import mmp as M
from ttpace.inputs import rider as R

START = datetime(2024, 5, 1, 8, tzinfo=timezone.utc)

# What each real ride gives: a curve `ttpace fit` accepts, or the one-line refusal.
REAL_RIDES = {
    "Edge810-Vector-2013-08-16-15-35-10.fit": None,
    "2019-02-17-062644-ELEMNT-297E-195-0.fit": None,
    "4078723797.fit": None,
    "4078723797_strava.gpx": None,
    "activity-large-fenxi2-multisport.fit": "the cycling sessions have no power readings",
    "garmin-edge-500-activity.fit": "the ride has no power readings",
}


def fitdecode_power(path, limit=None):
    """(timestamps [s], power [W]) of the record messages with power, by fitdecode."""
    t, p = [], []
    with fitdecode.FitReader(str(path), check_crc=fitdecode.CrcCheck.DISABLED) as reader:
        n = 0
        for frame in reader:
            if frame.frame_type != fitdecode.FIT_FRAME_DATA or frame.name != "record":
                continue
            n += 1
            if limit is not None and n > limit:
                break
            if frame.has_field("power") and frame.get_value("power") is not None:
                t.append(frame.get_value("timestamp").timestamp())
                p.append(float(frame.get_value("power")))
    return np.array(t), np.array(p)


def etree_power(path):
    t, p = [], []
    for pt in ET.parse(path).getroot().iter("{http://www.topografix.com/GPX/1/1}trkpt"):
        power = [e.text for e in pt.iter() if e.tag.rsplit("}", 1)[-1] == "power"]
        when = pt.find("{http://www.topografix.com/GPX/1/1}time")
        if power and when is not None:
            t.append(datetime.fromisoformat(when.text.replace("Z", "+00:00")).timestamp())
            p.append(float(power[0]))
    return np.array(t), np.array(p)


def rolling_best(t, p, durations, max_gap_s=5.0):
    """Best mean power by np.convolve over 1 Hz pieces split at gaps over max_gap_s."""
    t, idx = np.unique(t, return_index=True)  # repeated timestamps: the first reading
    p = p[idx]
    best = {}
    for piece_t, piece_p in zip(np.split(t, np.flatnonzero(np.diff(t) > max_gap_s) + 1),
                                np.split(p, np.flatnonzero(np.diff(t) > max_gap_s) + 1)):
        series = np.interp(np.arange(piece_t[0], piece_t[-1] + 1), piece_t, piece_p)
        for d in durations:
            if d <= series.size:
                best[d] = max(best.get(d, -1.0), np.convolve(series, np.ones(d) / d, "valid").max())
    return best


def fit_ride(path, seconds, sessions=()):
    """A FIT activity written with the Garmin SDK encoder: ``seconds`` is a list of (power or None)."""
    from garmin_fit_sdk import Encoder, Profile

    enc = Encoder()
    enc.write_mesg({"mesg_num": Profile["mesg_num"]["FILE_ID"], "type": "activity",
                    "manufacturer": "development", "product": 0, "time_created": START})
    for i, w in enumerate(seconds):
        rec = {"mesg_num": Profile["mesg_num"]["RECORD"], "timestamp": START + timedelta(seconds=i)}
        if w is not None:
            rec["power"] = int(w)
        enc.write_mesg(rec)
    for sport, a, b in sessions:
        enc.write_mesg({"mesg_num": Profile["mesg_num"]["SESSION"], "sport": sport,
                        "start_time": START + timedelta(seconds=a), "timestamp": START + timedelta(seconds=b),
                        "total_elapsed_time": float(b - a)})
    path.write_bytes(enc.close())
    return path


# --------------------------------------------------------------- envelope

def test_envelope_against_brute_force():
    rng = np.random.default_rng(3)
    p = rng.uniform(100, 500, 40)
    brute = np.array([p[i:].max() for i in range(p.size)])
    np.testing.assert_array_equal(M.envelope_w(p), brute)
    # DESIGN.md's example: 100, 0, 100 W is 50 W for 2 s but 66.7 W for 3 s.
    best = M.best_mean_power([np.array([100.0, 0.0, 100.0])], (1, 2, 3))
    np.testing.assert_allclose(best, [100, 50, 200 / 3])
    np.testing.assert_allclose(M.envelope_w(best), [100, 200 / 3, 200 / 3])


def test_fit_accepts_a_rising_curve_and_says_what_it_raised(tmp_path, capsys):
    f = tmp_path / "me.mmp.csv"
    f.write_text("duration_s,power_w\n5,900\n45,389.6\n60,392.3\n300,340\n600,323.3\n900,326.5\n1800,300\n"
                 "3600,280\n")
    out = tmp_path / "me.json"
    assert cli(["fit", str(f), "-o", str(out)]) == 0  # warnings are shown once the command has succeeded
    assert "raised 45 s from 389.6 to 392.3 W, 600 s from 323.3 to 326.5 W" in capsys.readouterr().err
    import json

    fitted = json.loads(out.read_text())
    assert fitted["raised_points"] == [
        {"duration_s": 45.0, "power_w": 389.6, "envelope_power_w": 392.3},
        {"duration_s": 600.0, "power_w": 323.3, "envelope_power_w": 326.5}]
    assert fitted["points"]["power_w"] == [900, 392.3, 392.3, 340, 326.5, 326.5, 300, 280]


# ----------------------------------------------------------- real rides

@pytest.mark.parametrize("name", sorted(REAL_RIDES))
def test_real_ride_gives_a_fittable_curve_or_one_line_refusal(shared_data, tmp_path, capsys, name):
    ride = shared_data / "rides" / name
    curve = tmp_path / "me.mmp.csv"
    code = cli(["mmp", str(ride), "-o", str(curve)])
    err = capsys.readouterr().err
    if REAL_RIDES[name] is not None:
        assert code == 2 and not curve.exists()
        errors = [line for line in err.splitlines() if line.startswith("ttpace: error:")]
        assert errors == [f"ttpace: error: {ride}: {REAL_RIDES[name]} (no power meter)"], err
        return
    assert code == 0, err
    assert cli(["fit", str(curve), "-o", str(tmp_path / "me.json")]) == 0, capsys.readouterr().err
    df = pd.read_csv(curve, comment="#")
    t, p = etree_power(ride) if name.endswith(".gpx") else fitdecode_power(ride)
    ref = rolling_best(t, p, M.STANDARD_DURATIONS_S)
    assert sorted(ref) == df["duration_s"].tolist()
    # 0.1 W: the CSV rounds to 0.1 W (0.05 W at most) and the float sums differ by far less.
    np.testing.assert_allclose(df["power_w"], [ref[d] for d in df["duration_s"]], atol=0.1, rtol=0)
    np.testing.assert_array_equal(df["envelope_power_w"], M.envelope_w(df["power_w"]))
    raised = df["envelope_power_w"] > df["power_w"]
    assert df.loc[raised, "source"].str.contains("envelope raised to the best").all()
    assert not df.loc[~raised, "source"].str.contains("envelope").any()


def test_real_ride_non_monotone_as_measured(shared_data, tmp_path):
    """SOURCES.md measured 389.6 W for 45 s and 392.3 W for 60 s on ride 4078723797."""
    for name in ("4078723797.fit", "4078723797_strava.gpx"):  # same ride, two exports: same curve
        df = M.mmp_from_rides([shared_data / "rides" / name]).set_index("duration_s")
        assert df.loc[45, "power_w"] == 389.6 and df.loc[60, "power_w"] == 392.3
        assert df.loc[600, "power_w"] == 323.3 and df.loc[900, "power_w"] == 326.5
        assert df.loc[45, "envelope_power_w"] == 392.3


def test_csv_says_how_and_reads_back(shared_data, tmp_path):
    out = tmp_path / "me.mmp.csv"
    assert cli(["mmp", str(shared_data / "rides" / "4078723797.fit"), "-o", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("# power_w: maximal mean power") and "envelope_power_w" in text.splitlines()[1]
    curve = R.read_mmp(out)
    assert [r["duration_s"] for r in curve.attrs["raised_points"]] == [45.0, 600.0]


def test_damaged_fit_keeps_what_was_read(shared_data, tmp_path, caplog):
    """A unit that died: the file cut at 60 %, with no closing CRC and no session message."""
    whole = (shared_data / "rides" / "4078723797.fit").read_bytes()
    cut = tmp_path / "died.fit"
    cut.write_bytes(whole[:int(0.6 * len(whole))])
    with caplog.at_level(logging.WARNING):
        df = M.mmp_from_rides([cut])
    notes = " ".join(df.attrs["notes"])
    assert "damaged FIT file" in notes and "kept the 5,000 records read before the damage" in notes
    assert "damaged FIT file" in caplog.text
    # 5,000 records: what the SDK decoded before the cut, the same as fitdecode's first 5,000.
    ref = rolling_best(*fitdecode_power(shared_data / "rides" / "4078723797.fit", limit=5000),
                       M.STANDARD_DURATIONS_S)
    assert sorted(ref) == df["duration_s"].tolist() and max(ref) == 3600  # 83 min kept: no 90 min
    np.testing.assert_allclose(df["power_w"], [ref[d] for d in df["duration_s"]], atol=0.1, rtol=0)


def test_damaged_crc_only_keeps_everything(tmp_path, caplog):
    ride = fit_ride(tmp_path / "a.fit", [250] * 700)
    data = bytearray(ride.read_bytes())
    data[-1] ^= 0xFF  # the closing CRC is wrong, the records are intact
    ride.write_bytes(bytes(data))
    df = M.mmp_from_rides([ride]).set_index("duration_s")
    assert "CRC" in df.attrs["notes"][0] and "kept the 700 records" in df.attrs["notes"][0]
    assert df.loc[600, "power_w"] == 250


def test_multisport_counts_cycling_only(tmp_path):
    """Running power 400 W, cycling 250 W with a 60 s burst at 300 W: the curve is the ride's."""
    power = [400] * 600 + [None] * 60 + [250] * 1200
    power[900:960] = [300] * 60
    ride = fit_ride(tmp_path / "tri.fit", power, [("running", 0, 599), ("transition", 600, 659),
                                                 ("cycling", 660, 1859)])
    df = M.mmp_from_rides([ride]).set_index("duration_s")
    assert df.loc[1, "power_w"] == 300 and df.loc[1200, "power_w"] == 250 + 60 * 50 / 1200 and 1800 not in df.index
    note = df.attrs["notes"][0]
    assert "counted the cycling sessions only" in note and "running 599 s (600 records)" in note


def test_not_a_ride(tmp_path, capsys):
    ride = fit_ride(tmp_path / "run.fit", [300] * 600, [("running", 0, 599)])
    assert cli(["mmp", str(ride), "-o", str(tmp_path / "x.csv")]) == 2
    expected = f"ttpace: error: {ride}: not a ride: no cycling session (sessions: running)"
    assert capsys.readouterr().err.strip() == expected


def test_implausible_power_dropped(tmp_path):
    """A 3 s spike at 60,000 W inside a 300 W ride: dropped, bridged, never the 1 s best."""
    power = [300] * 1300
    power[500:503] = [60000] * 3
    power[800:805] = [500] * 5  # a real 5 s effort
    df = M.mmp_from_rides([fit_ride(tmp_path / "spike.fit", power)]).set_index("duration_s")
    assert df.loc[1, "power_w"] == 500 and df.loc[1200, "power_w"] == pytest.approx(300 + 5 * 200 / 1200, abs=0.05)
    assert "dropped 3 reading(s) above the plausible maximum of 3000 W (highest 60,000 W)" in df.attrs["notes"][0]


def test_a_ride_given_twice_is_counted_once_with_a_warning(tmp_path, caplog):
    """The same file twice, or a copy of it under another name: one ride, warned, and the curve
    that of the distinct rides (a second, different ride still counts)."""
    one = fit_ride(tmp_path / "a.fit", [300] * 700)
    copy = tmp_path / "copy-of-a.fit"
    copy.write_bytes(one.read_bytes())
    other = fit_ride(tmp_path / "b.fit", [300] * 650 + [420] * 5 + [300] * 45)
    distinct = M.mmp_from_rides([one, other])
    for repeat, what in ((one, "given twice"), (copy, f"the same bytes as {one}")):
        caplog.clear()
        df = M.mmp_from_rides([one, repeat, other])
        assert [n for n in df.attrs["notes"] if "counted once" in n] == \
            [f"{repeat.name}: {what}: counted once (one ride, not two)"]
        assert f"{repeat}: {what}: counted once" in caplog.text
        pd.testing.assert_frame_equal(df, distinct)
        assert df.set_index("duration_s").loc[1, "power_w"] == 420  # the other ride counted


# --------------------------------------------------------------- rides with no power

def test_a_ride_at_0_w_throughout_is_left_out_by_name(tmp_path, capsys):
    """A unit with no power meter paired writes 0 W in every record: of several rides it is left
    out with a warning naming it (its curve was 0 W, which `ttpace fit` then refused without
    naming the ride); alone, it is refused in one line. Zeros among real readings (coasting)
    are kept: the 1 s reference below is the brute-force mean with them."""
    powered_w = [300] * 200 + [0] * 100 + [320] * 300
    powered = fit_ride(tmp_path / "race.fit", powered_w)
    zeros = fit_ride(tmp_path / "commute.fit", [0] * 900)
    out = tmp_path / "me.mmp.csv"
    assert cli(["mmp", str(powered), str(zeros), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert f"{zeros}: every power reading of the ride is 0 W (no power meter paired): left out of the curve" \
        in err, err
    curve = pd.read_csv(out, comment="#").set_index("duration_s")
    reference = rolling_best(np.arange(600.0), np.array(powered_w, float), curve.index)
    for d, power_w in curve["power_w"].items():
        # The CSV rounds to 0.1 W: half of that is the most the two can differ by.
        assert power_w == pytest.approx(reference[d], abs=0.05), d
    assert curve["source"].str.contains("race.fit").all()
    out.unlink()
    assert cli(["mmp", str(zeros), "-o", str(out)]) == 2
    assert capsys.readouterr().err.strip() == \
        f"ttpace: error: {zeros}: every power reading of the ride is 0 W (no power meter paired)"
    assert not out.exists()


def test_nothing_left_is_refused_naming_each_ride(tmp_path, capsys):
    """Rides with 0 W throughout, with no power field at all, and with only implausible readings:
    none left, so one line naming each file and what it lacks, and no curve written."""
    rides = [fit_ride(tmp_path / "zeros.fit", [0] * 600), fit_ride(tmp_path / "nofield.fit", [None] * 600),
             fit_ride(tmp_path / "glitch.fit", [5000] * 600)]
    out = tmp_path / "me.mmp.csv"
    assert cli(["mmp", *map(str, rides), "-o", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    refusal = [line for line in lines if line.startswith("ttpace: error:")]
    assert len(refusal) == 1, lines
    assert refusal[0] == (
        f"ttpace: error: {tmp_path}: none of the 3 rides has a plausible power reading ("
        f"{rides[0]}: every power reading of the ride is 0 W (no power meter paired); "
        f"{rides[1]}: the ride has no power readings (no power meter); "
        f"{rides[2]}: no power reading is plausible)")
    assert not out.exists() and not list(tmp_path.glob(".me.mmp.csv*"))
