import json
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ttpace.cli.main import main as cli
from ttpace.inputs import mmp as M
from ttpace.inputs import rider as R
from ttpace.model import power_models as pm
from ttpace.model import rider_fit as F

REPO = Path(__file__).resolve().parents[1]

DURATIONS = np.array([1, 5, 15, 30, 60, 120, 180, 300, 600, 900, 1200, 1800, 2400, 3600, 5400])
PARAM_SETS = [  # (CP, W', Pmax, A): a TT specialist, a puncheur, an elite woman
    (450.0, 25000.0, 1300.0, 25.0),
    (400.0, 20000.0, 1500.0, 40.0),
    (270.0, 15000.0, 950.0, 15.0),
]


def curve_csv(path, t, p):
    pd.DataFrame({"duration_s": t, "power_w": p, "source": "synthetic"}).to_csv(path, index=False)
    return path


@pytest.mark.parametrize("params", PARAM_SETS)
def test_fit_recovers_exact_parameters(params):
    p = pm.omni_pd_power(DURATIONS, *params)
    fit = F.fit_omni_pd(pd.DataFrame({"duration_s": DURATIONS, "power_w": p}))
    # Noise-free points: the least-squares optimum is the truth; 1e-4 relative is the
    # solver's convergence level, far tighter than any physically meaningful difference.
    for name, true in zip(R.OMNI_PARAMS, params):
        assert fit[name] == pytest.approx(true, rel=1e-4), name
    assert fit["rmse_w"] < 1e-3


@pytest.mark.parametrize("params", PARAM_SETS)
def test_fit_recovers_parameters_with_noise(params):
    rng = np.random.default_rng(42)
    true = pm.omni_pd_power(DURATIONS, *params)
    noisy = true * (1 + rng.normal(0, 0.01, DURATIONS.size))
    fit = F.fit_omni_pd(pd.DataFrame({"duration_s": DURATIONS, "power_w": noisy}))
    # 1 % noise on 15 points: CP sits within 3 standard errors of the truth, and the
    # standard error itself is a few watts; W' and A, less constrained, within 3 sigma too.
    for name, value in zip(R.OMNI_PARAMS, params):
        assert abs(fit[name] - value) < 3 * fit[f"{name}_stderr"] + 1e-9, name
    assert fit["cp_w_stderr"] < 0.02 * params[0]
    # The reported RMSE is the fitted curve's, recomputed here from its parameters; and
    # least squares reaches no worse than the true parameters do on the same noisy points
    # (the truth is one candidate it searched over), which a fit stuck short of the optimum fails.
    fitted = pm.omni_pd_power(DURATIONS, *(fit[n] for n in R.OMNI_PARAMS))
    assert fit["rmse_w"] == pytest.approx(np.sqrt(np.mean((fitted - noisy) ** 2)), rel=1e-9)
    assert fit["rmse_w"] <= np.sqrt(np.mean((true - noisy) ** 2)) * (1 + 1e-9)


def test_fixed_parameters_and_flags():
    t = np.array([1218.0])
    fit = F.fit_omni_pd(pd.DataFrame({"duration_s": t, "power_w": [284.0]}),
                        fixed={"w_prime_j": 16000, "pmax_w": 1000, "a_w": 15})
    # Closed form with the others fixed: CP = P − W'/t · (1 − exp(−t (Pmax − CP)/W')); the
    # exponential is e^-55, so CP = 284 − 16000/1218.
    assert fit["cp_w"] == pytest.approx(284 - 16000 / 1218, rel=1e-6)
    assert fit["poorly_determined"] == ["cp_w"] and fit["cp_w_stderr"] is None
    with pytest.raises(R.InputError, match="1 point.*cannot fit 4 free"):
        F.fit_omni_pd(pd.DataFrame({"duration_s": t, "power_w": [284.0]}))


def test_inverse_round_trip():
    cp, wp, pmax, a = PARAM_SETS[0]
    p = np.linspace(cp + 1e-3, pmax - 1e-3, 20001)
    t = pm.omni_pd_time_to_exhaustion(p, cp, wp, pmax, a)
    # The issue asks 1e-9 relative; the root is found to float rounding.
    np.testing.assert_allclose(pm.omni_pd_power(t, cp, wp, pmax, a), p, rtol=1e-9)
    assert np.all(np.diff(t) < 0)
    edge = pm.omni_pd_time_to_exhaustion([cp, cp - 10, pmax, pmax + 10, np.nan], cp, wp, pmax, a)
    assert np.isinf(edge[0]) and np.isinf(edge[1]) and edge[2] == 0 and edge[3] == 0 and np.isnan(edge[4])


def test_omni_pd_limits():
    cp, wp, pmax, a = PARAM_SETS[1]
    assert pm.omni_pd_power(0.0, cp, wp, pmax, a) == pmax
    assert pm.omni_pd_power(1e-6, cp, wp, pmax, a) == pytest.approx(pmax, rel=1e-6)
    # At T_CPmax the two branches meet; beyond it A ln(t/T_CPmax) is subtracted: at 2 T_CPmax, A ln 2.
    below = pm.omni_pd_power(3600, cp, wp, pmax, 0.0)
    assert pm.omni_pd_power(3600, cp, wp, pmax, a) == pytest.approx(below - a * np.log(2), rel=1e-12)


def test_classic_models_closed_forms():
    t = np.array([120.0, 300.0, 600.0, 1200.0])
    fit = F.fit_classic(pd.DataFrame({"duration_s": t, "power_w": pm.cp2_power(t, 380, 18000)}))
    cp2 = fit[0]
    assert cp2["cp_w"] == pytest.approx(380, rel=1e-6) and cp2["w_prime_j"] == pytest.approx(18000, rel=1e-6)
    p3 = pm.morton3_power(t, 380, 18000, 1200)
    m3 = F.fit_classic(pd.DataFrame({"duration_s": t, "power_w": p3}))[1]
    assert (m3["cp_w"], m3["w_prime_j"], m3["pmax_w"]) == pytest.approx((380, 18000, 1200), rel=1e-4)
    # Morton's t = W'/(P − CP) + W'/(CP − Pmax) holds for the powers the model returns.
    np.testing.assert_allclose(18000 / (p3 - 380) + 18000 / (380 - 1200), t, rtol=1e-12)


def test_shipped_riders_fit(tmp_path):
    for name in ("ganna", "vanderpoel", "dygert"):
        out = tmp_path / f"{name}.json"
        assert cli(["fit", f"data/riders/{name}.mmp.csv", "-o", str(out)]) == 0
        fit = R.read_fitted(out)
        assert fit["pmax_w"] > fit["cp_w"] > 0 and fit["w_prime_j"] > 0 and fit["a_w"] >= 0
        assert fit["input_sha256"] and fit["card_file"].endswith(f"{name}.yaml")
    # The puncheur has the higher sprint, the specialist the higher CP (the paper's Figure 4).
    g, v = R.read_fitted(tmp_path / "ganna.json"), R.read_fitted(tmp_path / "vanderpoel.json")
    assert g["cp_w"] > v["cp_w"] and v["pmax_w"] > g["pmax_w"]


def test_shipped_curves_cite_published_figures(shared_data):
    """Every point of a shipped curve is a figure of the published row its source names.

    The point's power must appear as a whole number (not part of a longer one: 45
    does not match 1450) in a row of the same rider in published-power.csv, and in
    the row of the URL the point cites when that URL is among the published rows
    (Ganna's 4-min pursuit figure cites a source the reference table does not hold).
    """
    import re

    published = pd.read_csv(shared_data / "riders" / "published-power.csv", dtype=str).fillna("")
    riders = {"ganna": "Filippo Ganna", "vanderpoel": "Mathieu van der Poel", "dygert": "Chloe Dygert"}
    for name, full in riders.items():
        rows = published[published["rider"] == full]
        assert len(rows), full
        curve = R.read_mmp(f"data/riders/{name}.mmp.csv")
        for source, p in zip(curve["source"], curve["power_w"]):
            url = re.search(r"https?://\S+", source)
            assert url, (name, source)
            cited = rows[rows["source_url"] == url.group(0).rstrip(".;,")]
            text = " ".join((cited if len(cited) else rows).drop(columns="source_url").to_numpy().ravel())
            assert re.search(rf"(?<![\d.]){p:g}(?![\d.])", text), (name, p, url.group(0))


def test_curve_comments_are_whole_lines(tmp_path):
    """Only a line that starts with # is a comment: a # inside a row is the row's text (an
    anchor in a source's URL was cut off there, silently), and each row knows its file line."""
    f = tmp_path / "r.mmp.csv"
    f.write_text("# bests\n  # indented comment\nduration_s,power_w,source\n60,500,https://a.example/p#fig-2\n\n"
                 "# between rows\n1200,380,\"quoted, with # too\"\n")
    curve = R.read_mmp(f)
    assert curve["source"].tolist() == ["https://a.example/p#fig-2", "quoted, with # too"]
    assert curve["row"].tolist() == ["line 4", "line 7"]
    assert curve["power_w"].tolist() == [500.0, 380.0]
    # A header written with spaces after its commas, as its cells may be; a form feed in a
    # source is text, not a line end (str.splitlines took it for one, and refused the row).
    f.write_text(" duration_s, power_w, source\n60, 500, a\f b\n1200, 380, c\n")
    curve = R.read_mmp(f)
    assert curve["power_w"].tolist() == [500.0, 380.0] and curve["source"].iloc[0] == " a\f b"
    assert curve["row"].tolist() == ["line 2", "line 3"]
    # A spreadsheet's export: a byte-order mark and CRLF line ends (pandas dropped the mark;
    # the file read as text must too, or its header is not "duration_s").
    f.write_bytes(b"\xef\xbb\xbf# bests\r\nduration_s,power_w\r\n60,500\r\n1200,38O\r\n")
    with pytest.raises(R.InputError, match="line 4, column power_w: must be a positive number, got '38O'"):
        R.read_mmp(f)


# ------------------------------------------------------------- rides -> MMP


def test_mmp_of_known_ride():
    """An hour at 200 W with 5 min at 400 W inside: the answer is known by construction."""
    p = np.full(3600, 200.0)
    p[1000:1300] = 400.0
    best = M.best_mean_power([p], (1, 300, 600, 3600))
    np.testing.assert_allclose(best, [400, 400, (300 * 400 + 300 * 200) / 600, (300 * 400 + 3300 * 200) / 3600])


def test_gaps_split_rides_and_are_not_zero():
    t = np.concatenate([np.arange(0, 600), np.arange(1200, 1800)])  # a 10-min stop in the middle
    p = np.full(t.size, 300.0)
    t = np.delete(t, [100, 101])  # two dropped samples: bridged
    p = np.delete(p, [100, 101])
    pieces = M.one_hz_pieces(t, p)
    assert [x.size for x in pieces] == [600, 600]
    best = M.best_mean_power(pieces, (600, 900))
    assert best[0] == 300.0 and np.isnan(best[1])  # no 15-min window spans the stop


def _gpx_ride(path, powers, start=datetime(2024, 5, 1, 8, tzinfo=timezone.utc), ns=True):
    pts = []
    for i, w in enumerate(powers):
        ts = (start + timedelta(seconds=i)).strftime("%Y-%m-%dT%H:%M:%SZ")
        ext = f"<extensions><power>{w}</power></extensions>" if w is not None else ""
        pts.append(f'<trkpt lat="{45 + i * 1e-4}" lon="7"><ele>100</ele><time>{ts}</time>{ext}</trkpt>')
    path.write_text('<?xml version="1.0"?><gpx version="1.1" xmlns="http://www.topografix.com/GPX/1/1">'
                    f"<trk><trkseg>{''.join(pts)}</trkseg></trk></gpx>")
    return path


def _fit_ride(path, powers, start=datetime(2024, 5, 1, 8, tzinfo=timezone.utc)):
    from garmin_fit_sdk import Encoder, Profile

    enc = Encoder()
    enc.write_mesg({"mesg_num": Profile["mesg_num"]["FILE_ID"], "type": "activity",
                    "manufacturer": "development", "product": 0, "time_created": start})
    for i, w in enumerate(powers):
        enc.write_mesg({"mesg_num": Profile["mesg_num"]["RECORD"],
                        "timestamp": start + timedelta(seconds=i), "power": int(w)})
    path.write_bytes(enc.close())
    return path


def test_mmp_cli_best_of_gpx_and_fit(tmp_path):
    a = np.full(900, 250)
    a[100:160] = 500
    b = np.full(1300, 320)
    ride_a = _gpx_ride(tmp_path / "a.gpx", a.tolist())
    ride_b = _fit_ride(tmp_path / "b.fit", b.tolist())
    out = tmp_path / "me.mmp.csv"
    assert cli(["mmp", str(ride_a), str(ride_b), "-o", str(out)]) == 0
    curve = R.read_mmp(out)
    got = dict(zip(curve["duration_s"], curve["power_w"]))
    assert got[60] == 500 and got[600] == 320 and got[1200] == 320
    assert 1800 not in got  # neither ride is 30 min long
    assert "a.gpx" in curve.set_index("duration_s").loc[60, "source"]
    assert "b.fit" in curve.set_index("duration_s").loc[600, "source"]


# --------------------------------------------------------------- bad input

CURVES = {
    "few": ("duration_s,power_w\n60,500\n300,400\n", "2 point(s) cannot fit 3 free"),
    "zero": ("duration_s,power_w\n0,500\n300,400\n", "line 2, column duration_s: must be a positive number"),
    "negative": ("duration_s,power_w\n60,-5\n300,400\n", "line 2, column power_w: must be a positive number"),
    "nan": ("duration_s,power_w\n60,abc\n300,400\n", "line 2, column power_w: must be a positive number"),
    "dupes": ("duration_s,power_w\n60,500\n60,480\n600,400\n1200,380\n",
              "line 2 and line 3: duration 60 s given twice"),
    "nocol": ("seconds,power_w\n60,500\n", "missing column duration_s"),
    # Under comments and a blank line the message names the line a reader finds (it said
    # "row 3", the third line of the comments).
    # Prose in a source: an unquoted comma made pandas say "line 3" of the text without the
    # comments (the file's line 5).
    "comma": ("# bests\n# of a rider\nduration_s,power_w,source\n60,500,a\n1200,380,20 min, published\n",
              "line 5: 4 cells where the header has 3: a cell with a comma in it goes in double quotes"),
    "unclosed": ("# bests\nduration_s,power_w,source\n60,500,\"a\n1200,380,b\n",
                 "line 3: a double quote opens a cell that no quote closes"),
    "semicolons": ("duration_s;power_w;source\n60;500;a\n", "separated by commas; this header is separated by "
                   "semicolons?"),
    "power-twice": ("duration_s,power_w,power_w\n60,500,480\n", "header: column power_w given twice"),
    # With a space pandas does not rename the repeat: two power_w columns, and a traceback.
    "power-twice-spaced": ("duration_s,power_w, power_w\n60,500,480\n", "header: column power_w given twice"),
    # A quoted cell spanning lines: pandas counts records, not lines, so no line is named
    # rather than a wrong one (it said line 3 of a fault on line 6).
    "multiline-cell": ("# c\nduration_s,power_w,source\n60,400,\"a\nb\"\n1200,300,b,c\n",
                       "a row has 4 cells where the header has 3"),
    "multiline-cell-value": ("# c\nduration_s,power_w,source\n60,400,\"a\nb\"\n1200,3x0,b\n",
                             "data row 2 (under the header), column power_w"),
    "cr-latin-1": ("# ok\rduration_s,power_w,source\r60,500,a\r1200,380,Chlo\xe9\r".encode("latin-1"),
                   "line 4: not UTF-8 text"),
    "latin-1": ("# ok\nduration_s,power_w,source\n60,500,Chlo\xe9\n".encode("latin-1"),
                "line 3: not UTF-8 text"),
    "only-comments": ("# bests to come\n\n", "no header: the file has only comments or blank lines"),
    "commented": ("# a rider's published bests\n#\n\nduration_s,power_w,source\n60,500,a\n"
                  "300,4o0,b\n1200,380,c\n", "line 6, column power_w: must be a positive number, got '4o0'"),
}


@pytest.mark.parametrize("case", sorted(CURVES))
def test_bad_curves(tmp_path, capsys, case):
    text, expected = CURVES[case]
    f = tmp_path / f"{case}.mmp.csv"
    f.write_bytes(text) if isinstance(text, bytes) else f.write_text(text)
    (tmp_path / f"{case}.yaml").write_text("name: X\nmass_kg: 70\nbike_mass_kg: 8\ncda_m2: 0.2\n"
                                            "fit: {fixed: {a_w: 20}}\n")
    out = tmp_path / "out.json"
    assert cli(["fit", str(f), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and expected in err, err
    assert not out.exists()


CARDS = {
    "nomass": ("name: X\nbike_mass_kg: 8\ncda_m2: 0.2\n", "key 'mass_kg': missing"),
    "unknown": ("name: X\nmass_kg: 70\nbike_mass_kg: 8\ncda_m2: 0.2\nheight_cm: 180\n", "key 'height_cm': unknown key"),
    "badmass": ("name: X\nmass_kg: heavy\nbike_mass_kg: 8\ncda_m2: 0.2\n", "'mass_kg': must be a number in [30, 200]"),
    "badfix": ("name: X\nmass_kg: 70\nbike_mass_kg: 8\ncda_m2: 0.2\nfit: {fixed: {ftp: 3}}\n",
               "not an Omni-PD parameter"),
    "notyaml": ("name: [unclosed\n", "not valid YAML"),
    # YAML reads "yes" as true: "got True" alone did not say where the True came from.
    "yescrr": ("name: X\nmass_kg: 70\nbike_mass_kg: 8\ncda_m2: 0.2\ncrr: yes\n",
               "'crr': must be a number in [0.001, 0.05], got True (YAML reads yes/no/on/off/true/false as a"),
    "onfix": ("name: X\nmass_kg: 70\nbike_mass_kg: 8\ncda_m2: 0.2\nfit: {fixed: {a_w: on}}\n",
              "'fit.fixed.a_w': must be a number in [0, 500], got True (YAML reads"),
}


@pytest.mark.parametrize("case", sorted(CARDS))
def test_bad_cards(tmp_path, capsys, case):
    text, expected = CARDS[case]
    curve = curve_csv(tmp_path / "c.mmp.csv", DURATIONS, pm.omni_pd_power(DURATIONS, *PARAM_SETS[0]))
    card = tmp_path / f"{case}.yaml"
    card.write_text(text)
    out = tmp_path / "out.json"
    assert cli(["fit", str(curve), "--card", str(card), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(card) in err and expected in err, err
    assert not out.exists()


def test_ride_without_power(tmp_path, capsys):
    ride = _gpx_ride(tmp_path / "nopower.gpx", [None] * 50)
    out = tmp_path / "x.mmp.csv"
    assert cli(["mmp", str(ride), "-o", str(out)]) == 2
    assert "no power readings" in capsys.readouterr().err and not out.exists()
    # Of several rides, one without a power meter is left out, said by name: a season's rides
    # with one commute among them were all refused. None with power is refused.
    powered = _gpx_ride(tmp_path / "powered.gpx", [300.0] * 120)
    assert cli(["mmp", str(powered), str(ride), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "nopower.gpx: the ride has no power readings (no power meter): left out of the curve" in err
    curve = pd.read_csv(out, comment="#")
    assert (curve["power_w"] == 300.0).all() and curve["source"].str.contains("powered.gpx").all()
    out.unlink()
    spiky = _gpx_ride(tmp_path / "spiky.gpx", [4000.0] * 60)  # every reading above 3,000 W: dropped
    assert cli(["mmp", str(powered), str(spiky), "-o", str(out)]) == 0
    assert "spiky.gpx: no power reading is plausible: left out of the curve" in capsys.readouterr().err
    out.unlink()
    other = _gpx_ride(tmp_path / "nopower2.gpx", [None] * 60)
    assert cli(["mmp", str(ride), str(other), "-o", str(out)]) == 2
    assert "none of the 2 rides has a plausible power reading" in capsys.readouterr().err and not out.exists()
    # One ride given twice is one ride: its own message, not "none of the 1 rides".
    assert cli(["mmp", str(ride), str(ride), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "the ride has no power readings (no power meter)" in err and "none of" not in err and not out.exists()
    bad = tmp_path / "junk.fit"
    bad.write_bytes(b"not a fit file at all")
    assert cli(["mmp", str(bad), "-o", str(out)]) == 2
    assert "junk.fit" in capsys.readouterr().err and not out.exists()


def test_card_beside_the_curve(tmp_path):
    """``ttpace fit`` without --card takes NAME.yaml beside NAME.mmp.csv, and no card where there is none."""
    from ttpace.inputs.rider import card_beside

    riders = Path(__file__).resolve().parents[1] / "data" / "riders"
    assert card_beside(riders / "ganna.mmp.csv") == riders / "ganna.yaml"
    lone = tmp_path / "ganna.mmp.csv"
    lone.write_text((riders / "ganna.mmp.csv").read_text())
    assert card_beside(lone) is None


def test_a_rider_raced_with_another_card_is_warned_of(tmp_path, capsys):
    """One rider's fitted curve with another rider's card is a likely slip: a warning names both
    (not a refusal: it may be meant). The rider's own card edited after the fit (another mass,
    another file) is no slip: no warning. A plan by distance is checked the same way."""
    riders = Path(__file__).resolve().parents[1] / "data" / "riders"
    fitted = tmp_path / "ganna.json"
    assert cli(["fit", str(riders / "ganna.mmp.csv"), "-o", str(fitted)]) == 0
    course = tmp_path / "flat.parquet"
    assert cli(["course", "data/tracks/demo-flat-p2p.gpx", "-o", str(course)]) == 0
    edited = tmp_path / "my-ganna.yaml"
    edited.write_text((riders / "ganna.yaml").read_text().replace("mass_kg: 82", "mass_kg: 81"))
    assert edited.read_text() != (riders / "ganna.yaml").read_text()
    by_distance = tmp_path / "plan.csv"
    by_distance.write_text("start_m,end_m,power_w\n0,20000,420\n20000," +
                           f"{pd.read_parquet(course)['distance_m'].iloc[-1]},410\n")
    capsys.readouterr()
    for card, plan, warned in ((riders / "dygert.yaml", None, True), (riders / "dygert.yaml", by_distance, True),
                               (riders / "ganna.yaml", None, False), (edited, None, False)):
        what = ["--plan", str(plan)] if plan else ["--power", "400"]
        assert cli(["simulate", "--course", str(course), "--rider", str(fitted), "--rider-card", str(card), *what]) == 0
        err = capsys.readouterr().err
        assert ("raced with the card of Chloe Dygert" in err and "ganna.yaml" in err) == warned, (card, plan, err)


def test_the_card_given_as_the_rider_is_explained(tmp_path, capsys):
    """A rider card YAML where the fitted JSON belongs: the line says which file goes where; no
    card at all: the line names --rider-card."""
    riders = REPO / "data" / "riders"
    course = tmp_path / "flat.parquet"
    assert cli(["course", str(REPO / "data/tracks/demo-flat-p2p.gpx"), "-o", str(course)]) == 0
    fitted = tmp_path / "ganna.json"
    assert cli(["fit", str(riders / "ganna.mmp.csv"), "-o", str(fitted)]) == 0
    capsys.readouterr()
    assert cli(["simulate", "--course", str(course), "--rider", str(riders / "ganna.yaml"), "--power", "400"]) == 2
    assert "a fitted rider is the JSON `ttpace fit` writes" in capsys.readouterr().err
    # The card gone that the fit recorded: the line names --rider-card.
    curve, card = tmp_path / "me.mmp.csv", tmp_path / "me.yaml"
    curve.write_text((riders / "ganna.mmp.csv").read_text())
    card.write_text((riders / "ganna.yaml").read_text())
    mine = tmp_path / "me.json"
    assert cli(["fit", str(curve), "-o", str(mine)]) == 0
    card.unlink()
    capsys.readouterr()
    assert cli(["simulate", "--course", str(course), "--rider", str(mine), "--power", "400"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ttpace: error: --rider-card: mass_kg: no rider card given")
    assert f"the card the fit of {mine} recorded is not there: {card}" in err and err.count("\n") == 1


def test_a_fit_made_in_one_folder_finds_its_card_from_another(tmp_path, monkeypatch, capsys):
    """``ttpace fit`` with a relative card path, then ``simulate`` from another folder: the
    recorded relative path means nothing there, so the card is found where it was at the fit
    (the same finishing time as with --rider-card). Where the relative path does lead to a
    card, but another one (another project's card of the same name), the one with the fit's
    sha256 is taken."""
    riders = REPO / "data" / "riders"
    project, elsewhere = tmp_path / "project", tmp_path / "elsewhere"
    (project / "riders").mkdir(parents=True)
    elsewhere.mkdir()
    (project / "riders" / "me.mmp.csv").write_text((riders / "ganna.mmp.csv").read_text())
    (project / "riders" / "me.yaml").write_text((riders / "ganna.yaml").read_text())
    course, fitted = tmp_path / "flat.parquet", tmp_path / "me.json"
    assert cli(["course", str(REPO / "data/tracks/demo-flat-p2p.gpx"), "-o", str(course)]) == 0
    monkeypatch.chdir(project)
    assert cli(["fit", "riders/me.mmp.csv", "--card", "riders/me.yaml", "-o", str(fitted)]) == 0
    assert json.loads(fitted.read_text())["card_file"] == "riders/me.yaml"
    monkeypatch.chdir(elsewhere)
    race = ["simulate", "--course", str(course), "--rider", str(fitted), "--power", "400", "--json"]
    capsys.readouterr()
    assert cli([*race, "--rider-card", str(project / "riders" / "me.yaml")]) == 0
    given = json.loads(capsys.readouterr().out)["finish_time_s"]
    assert cli(race) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["finish_time_s"] == given
    assert f"recorded, {project / 'riders' / 'me.yaml'}" in out.err and "changed since" not in out.err
    # Another card at the recorded relative path, here: not the fit's, so not the one raced.
    (elsewhere / "riders").mkdir()
    (elsewhere / "riders" / "me.yaml").write_text((riders / "dygert.yaml").read_text())
    assert cli(race) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["finish_time_s"] == given
    assert f"recorded, {project / 'riders' / 'me.yaml'}" in out.err
    # The fit's own card edited since (a corrected mass) and moved out of reach: the other is
    # taken, and the warning says it is not the card fitted with.
    (project / "riders" / "me.yaml").unlink()
    assert cli(race) == 0
    out = capsys.readouterr()
    assert "recorded, riders/me.yaml (changed since the fit)" in out.err
    assert json.loads(out.out)["finish_time_s"] != given


def test_without_a_card_the_one_the_fit_recorded_is_used_and_named(tmp_path, capsys):
    """``simulate`` and ``optimize`` with a fitted rider and no --rider-card race with the card
    ``ttpace fit`` recorded (here the one beside the curve): the same numbers as with it given,
    and a warning naming it."""
    riders = REPO / "data" / "riders"
    course = tmp_path / "flat.parquet"
    assert cli(["course", str(REPO / "data/tracks/demo-flat-p2p.gpx"), "-o", str(course)]) == 0
    fitted = tmp_path / "ganna.json"
    assert cli(["fit", str(riders / "ganna.mmp.csv"), "-o", str(fitted)]) == 0
    recorded = json.loads(fitted.read_text())["card_file"]
    assert Path(recorded).resolve() == (riders / "ganna.yaml").resolve()
    def finish_s(command, out, tag):
        if command[0] == "simulate":
            return json.loads(out)["finish_time_s"]
        return json.loads((tmp_path / f"plan-{tag}.json").read_text())["finish_time_s"]

    for command in (["simulate", "--power", "400", "--json"], ["optimize"]):
        capsys.readouterr()
        base = [command[0], "--course", str(course), "--rider", str(fitted), *command[1:]]
        out = (lambda tag: ["-o", str(tmp_path / f"plan-{tag}.csv")]) if command[0] == "optimize" else (lambda tag: [])
        assert cli([*base, "--rider-card", str(riders / "ganna.yaml"), *out("given")]) == 0
        given = capsys.readouterr()
        assert "no --rider-card given" not in given.err
        assert cli([*base, *out("defaulted")]) == 0
        defaulted = capsys.readouterr()
        assert f"no --rider-card given: using the card the fit of {fitted} recorded, {recorded}" in defaulted.err
        assert finish_s(command, defaulted.out, "defaulted") == finish_s(command, given.out, "given")


def test_a_curve_without_maximal_short_efforts_is_warned_of(tmp_path, capsys):
    """W' under 5 kJ: what rides without sprints give (a newcomer's two rides fitted 3.1 kJ).
    Ganna's published curve (34 kJ) fits without the warning; an exact Omni-PD curve with W' 3 kJ
    (fitted back to it) is warned of, and a curve fitted with no card says so."""
    riders = Path(__file__).resolve().parents[1] / "data" / "riders"
    assert cli(["fit", str(riders / "ganna.mmp.csv"), "-o", str(tmp_path / "g.json")]) == 0
    assert "WARNING" not in capsys.readouterr().err
    curve = curve_csv(tmp_path / "small.mmp.csv", DURATIONS, pm.omni_pd_power(DURATIONS, 320.0, 3000.0, 1000.0, 10.0))
    assert cli(["fit", str(curve), "-o", str(tmp_path / "s.json")]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["w_prime_j"] == pytest.approx(3000.0, rel=1e-3)
    assert "W' of 3.0 kJ is under 5 kJ" in captured.err and "no rider card" in captured.err
    # Kept in the fit too (gathered by the report's front page); Ganna's has none.
    assert [w["kind"] for w in json.loads((tmp_path / "s.json").read_text())["warnings"]] == ["small_w_prime"]
    assert json.loads((tmp_path / "g.json").read_text())["warnings"] == []


def test_a_curve_above_the_riders_long_bests_is_warned_of(tmp_path, capsys):
    """A coach's rider fitted from two training rides had a curve 8.9 % above his own best 30
    min, and nothing said so until a plan asked it. An exact Omni-PD curve fits back without a
    word; the same curve with its points from 30 min on 12 % low (rides not all out that long)
    leaves the fit, which follows the eleven shorter points, well above them: said, at the worst
    of them from 10 to 60 min, with its numbers. Its 90-min point alone lowered the same is no
    measure (past an hour)."""
    t = DURATIONS
    exact = pm.omni_pd_power(t, 400.0, 20000.0, 1500.0, 40.0)
    assert cli(["fit", str(curve_csv(tmp_path / "a.mmp.csv", t, exact)), "-o", str(tmp_path / "a.json")]) == 0
    assert "curve is" not in capsys.readouterr().err
    low = np.where(t >= 1800, exact * 0.88, exact)
    assert cli(["fit", str(curve_csv(tmp_path / "b.mmp.csv", t, low)), "-o", str(tmp_path / "b.json")]) == 0
    captured = capsys.readouterr()
    fit = json.loads(captured.out)
    curve = pm.omni_pd_power(t, fit["cp_w"], fit["w_prime_j"], fit["pmax_w"], fit["a_w"])
    worst = int(np.argmax(np.where((t >= 600) & (t <= 3600), curve / low, 0)))
    assert t[worst] in (1800, 2400, 3600) and curve[worst] / low[worst] - 1 > F.CURVE_ABOVE_POINT_FRACTION
    minutes = t[worst] // 60
    assert (f"b.mmp.csv: the fitted curve is {(curve[worst] / low[worst] - 1) * 100:.1f} % above the best "
            f"{minutes}:00 on record ({curve[worst]:.0f} W against {low[worst]:.0f} W)") in captured.err
    kept = json.loads((tmp_path / "b.json").read_text())["warnings"]
    assert [w["kind"] for w in kept] == ["curve_above_record"] and f"best {minutes}:00" in kept[0]["message"]
    assert json.loads((tmp_path / "a.json").read_text())["warnings"] == []
    late = np.where(t == 5400, exact * 0.88, exact)
    assert cli(["fit", str(curve_csv(tmp_path / "c.mmp.csv", t, late)), "-o", str(tmp_path / "c.json")]) == 0
    assert "curve is" not in capsys.readouterr().err


def test_racing_a_fitted_rider_does_not_import_the_fitting_library(tmp_path):
    """lmfit (and the scipy.stats it imports) is the fit's alone: imported with the rider
    module it cost 0.9 s at the start of every pipeline job that reads a fitted rider (an
    optimize job on a demo course: 3.95 s, 2.96 s without). A child process runs
    ``ttpace simulate`` on a fitted rider and has neither module loaded (both were before)."""
    import subprocess
    import sys

    course, fitted = tmp_path / "flat.parquet", tmp_path / "ganna.json"
    assert cli(["course", str(REPO / "data/tracks/demo-flat-p2p.gpx"), "-o", str(course)]) == 0
    assert cli(["fit", str(REPO / "data/riders/ganna.mmp.csv"), "-o", str(fitted)]) == 0
    code = ("import sys\nfrom ttpace.cli.main import main\n"
            f"main(['simulate', '--course', {str(course)!r}, '--rider', {str(fitted)!r}, '--power', '400'])\n"
            "print(sorted(m for m in ('lmfit', 'scipy.stats') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "finish" in out.stdout and out.stdout.strip().splitlines()[-1] == "[]", out.stdout + out.stderr


def test_racing_without_a_card_says_what_is_guessed(tmp_path, capsys):
    """No card, the mass by --param: the realistic profile's bike mass and CdA are raced, which
    no one gave; the warning names both with their values, and goes where both are given."""
    course, fitted = tmp_path / "flat.parquet", tmp_path / "nocard.json"
    assert cli(["course", str(REPO / "data/tracks/demo-flat-p2p.gpx"), "-o", str(course)]) == 0
    assert cli(["fit", str(REPO / "data" / "riders" / "ganna.mmp.csv"), "-o", str(fitted)]) == 0
    recorded = json.loads(fitted.read_text())
    for key in ("card_file", "card_file_resolved"):  # a fit that recorded no card
        del recorded[key]
    fitted.write_text(json.dumps(recorded))
    race = ["simulate", "--course", str(course), "--rider", str(fitted), "--power", "400", "--json",
            "--param", "mass_kg=70"]
    capsys.readouterr()
    assert cli(race) == 0
    out = capsys.readouterr()
    used = json.loads(out.out)["physics_used"]
    assert (used["moving_mass_kg"], used["cda_m2"]) == (78.0, 0.22)
    assert f"{fitted}: raced with no rider card: bike mass 8 kg and CdA 0.22 m² are the realistic profile's" in out.err
    assert cli([*race, "--param", "bike_mass_kg=7", "--param", "cda_m2=0.2"]) == 0
    assert "raced with no rider card" not in capsys.readouterr().err
