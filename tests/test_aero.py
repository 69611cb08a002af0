"""ttpace aero end to end: a synthetic out-and-back ride written as FIT, the refusals, the
warnings, and the real rides of shared/data/rides."""

import json

import numpy as np
import pytest
from aero_synth import BIKE_KG, MASS_KG, simulate, write_fit

from ttpace.analysis import aero
from ttpace.base.errors import InputError
from ttpace.cli.main import main as cli
from ttpace.inputs.rider import read_card
from ttpace.model import physics as ph
from ttpace.params.model_params import ModelParams

CDA_M2, CRR = 0.25, 0.004


@pytest.fixture(scope="module")
def ride_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("aero")
    ride = simulate(7, cda_m2=CDA_M2, crr=CRR)
    card = d / "card.yaml"
    card.write_text(f"name: Synthetic\nmass_kg: {MASS_KG}\nbike_mass_kg: {BIKE_KG}\ncda_m2: 0.3\n")
    return {"ride": write_fit(d / "ride.fit", ride), "card": card, "dir": d, "frame": ride}


def _aero_json(capsys, *argv):
    assert cli(["aero", *map(str, argv), "--json"]) == 0
    captured = capsys.readouterr()
    return json.loads(captured.out), captured.err


def test_synthetic_ride_gives_back_cda_and_crr(ride_files, capsys):
    """Eight out-and-backs at 120-380 W through a FIT file: CdA and C_rr within 3 of their
    error bars (the 50-ride coverage is in test_aero_protocol.py), the bars themselves of the
    size the bootstrap gives with this noise (1-3 % of CdA; the old least-squares ones were
    0.3 %), and the air and inertia the issue asked for."""
    fig = ride_files["dir"] / "ve"
    out, err = _aero_json(capsys, ride_files["ride"], "--rider-card", ride_files["card"], "--figure", fig)
    assert abs(out["cda_m2"] - CDA_M2) < 3 * out["cda_m2_stderr"] and abs(out["crr"] - CRR) < 3 * out["crr_stderr"]
    assert 0.01 * CDA_M2 < out["cda_m2_stderr"] < 0.03 * CDA_M2
    assert out["protocol"] == "8 out-and-backs" and out["crr_from"] == "data" and err == ""
    assert all(c["kind"] == "out-and-back" for c in out["circuits"]) and len(out["circuits"]) == 8
    truth = ride_files["frame"].attrs["truth"]
    assert out["assumed"]["temperature_c"] == pytest.approx(truth["temperature_c"], abs=0.5)  # recorded, whole °C
    assert out["assumed"]["relative_humidity_source"] == "not recorded: 0.5, the planning default"
    # Wheel inertia: 0.14 kg m² on the default wheel radius, I/r², the simulator's convention.
    assert out["assumed"]["inertial_mass_kg"] == pytest.approx(
        MASS_KG + BIKE_KG + 0.14 / ModelParams().wheel_radius_m**2)
    assert fig.with_suffix(".png").exists() and fig.with_suffix(".svg").exists()


def test_a_card_without_cda_is_enough_to_measure_it(ride_files, tmp_path, capsys):
    """aero measures the CdA: a card without it gives the same answer as with any made-up value."""
    bare = tmp_path / "bare.yaml"
    bare.write_text(f"name: Synthetic\nmass_kg: {MASS_KG}\nbike_mass_kg: {BIKE_KG}\n")
    without, _ = _aero_json(capsys, ride_files["ride"], "--rider-card", bare)
    with_cda, _ = _aero_json(capsys, ride_files["ride"], "--rider-card", ride_files["card"])
    assert without["cda_m2"] == with_cda["cda_m2"] and without["crr"] == with_cda["crr"]
    with pytest.raises(InputError, match="cda_m2"):  # racing still needs it
        read_card(bare)


@pytest.mark.parametrize("option, value", [("--from-s", "-5"), ("--to-s", "-1"), ("--from-s", "nan"),
                                           ("--crr", "-0.01")])
def test_bad_options_refused(ride_files, capsys, option, value):
    argv = ["aero", str(ride_files["ride"]), "--rider-card", str(ride_files["card"]), option, value]
    assert cli(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ttpace: error: {option}: ") and err.count("\n") == 1


def test_virtual_elevation_closes_with_the_truth_and_wheel_inertia_counts():
    """The signal: with the true CdA, C_rr and inertial mass the virtual profile of a calm,
    noise-free ride ends within a metre of the road (1 Hz sampling of a 0.2 s simulation);
    leaving the wheels out of the kinetic term moves every interval by ½ (I/r²) Δv², which
    summed is the kinetic energy the wheels' spin took from the start to the end, in metres."""
    ride = simulate(3, noise=0.0, gust_sd_mps=0.0, mean_wind_mps=0.0)
    truth = ride.attrs["truth"]
    args = (ride["time_s"], ride["speed_mps"], ride["power_w"], ride["elevation_m"])
    rho = ph.air_density_kgpm3(ride["elevation_m"], truth["temperature_c"], 1013.25, truth["relative_humidity"])
    wheels_kg = 0.14 / ModelParams().wheel_radius_m**2
    m = MASS_KG + BIKE_KG
    true = aero.virtual_elevation_m(*args, CDA_M2, CRR, m, 0.976, rho, inertial_mass_kg=m + wheels_kg)
    assert abs(true[-1] - ride["elevation_m"].iloc[-1]) < 1.0
    without = aero.virtual_elevation_m(*args, CDA_M2, CRR, m, 0.976, rho)
    v = ride["speed_mps"].to_numpy()
    assert (without - true)[-1] == pytest.approx(0.5 * wheels_kg * (v[-1] ** 2 - v[0] ** 2) / (m * ph.G_MPS2),
                                                abs=1e-9)


def test_a_stretch_and_an_assumed_wind(ride_files, capsys):
    """Out-and-backs 3-6 (the stretch starting at a pass of the start): fitted on those alone;
    a wind assumed from the north at 3 m/s (along the road) lowers CdA, since the same drag is
    then made at a higher mean air speed², by about v²/(v² + w²) (some 9 % at 10 m/s)."""
    whole, _ = _aero_json(capsys, ride_files["ride"], "--rider-card", ride_files["card"])
    a, b = whole["circuits"][2]["from_s"], whole["circuits"][5]["to_s"]
    part, _ = _aero_json(capsys, ride_files["ride"], "--rider-card", ride_files["card"], "--from-s", a, "--to-s", b)
    assert part["segment"]["from_s"] == a and part["segment"]["to_s"] == pytest.approx(b, abs=5)
    assert part["protocol"] == "4 out-and-backs"
    assert abs(part["cda_m2"] - CDA_M2) < 3 * part["cda_m2_stderr"]
    windy, _ = _aero_json(capsys, ride_files["ride"], "--rider-card", ride_files["card"], "--wind-speed-mps", 3,
                          "--wind-from-deg", 0)
    assert windy["cda_m2"] < 0.96 * whole["cda_m2"] and windy["fitted_wind"] is None


def test_c_rr_that_one_speed_cannot_separate_comes_from_the_prior(tmp_path, capsys):
    """Two out-and-backs at the same 250 W: drag and rolling cannot be told apart (the same
    speeds), the bootstrap's C_rr spread is wider than the prior's, so C_rr is bounded by the
    prior, said, and CdA's error bar widens to take it: it still covers the truth (3 sd)."""
    ride = simulate(11, powers_w=(250.0, 250.0))
    path = write_fit(tmp_path / "one-speed.fit", ride)
    card = tmp_path / "card.yaml"
    card.write_text(f"name: Synthetic\nmass_kg: {MASS_KG}\nbike_mass_kg: {BIKE_KG}\n")
    out, err = _aero_json(capsys, path, "--rider-card", card)
    assert out["crr_from"] == "prior" and out["crr_stderr"] <= aero.CRR_PRIOR_SD
    assert "cannot tell C_rr from CdA (its own C_rr spread is wider than the prior's); C_rr is bounded by the " \
           "prior (0.0045 ± 0.0012, assumption" in err
    assert abs(out["cda_m2"] - CDA_M2) < 3 * out["cda_m2_stderr"]
    fixed, _ = _aero_json(capsys, path, "--rider-card", card, "--crr", CRR)
    assert fixed["crr"] == CRR and fixed["crr_from"] == "fixed (--crr)" and fixed["crr_stderr"] == 0.0
    assert fixed["cda_m2_stderr"] < out["cda_m2_stderr"]  # knowing C_rr narrows CdA


@pytest.mark.parametrize("fields, problem", [
    (("power", "altitude", "position"), "the ride has no speed or distance readings; the virtual elevation "
     "method needs them"),
    (("power", "speed", "position"), "the ride has no elevation readings; the virtual elevation method needs them"),
    (("speed", "altitude", "position"), "the ride has no power readings; the virtual elevation method needs power"),
    (("power", "speed", "altitude"), "positions: the ride has no positions, so its laps or out-and-back cannot be "
     "found; the method needs one (Chung's protocol)"),
])
def test_ride_without_what_the_method_needs_is_refused(ride_files, tmp_path, capsys, fields, problem):
    ride = write_fit(tmp_path / "bare.fit", ride_files["frame"].iloc[:900], fields)
    fig = tmp_path / "ve"
    assert cli(["aero", str(ride), "--rider-card", str(ride_files["card"]), "--figure", str(fig)]) == 2
    assert capsys.readouterr().err == f"ttpace: error: {ride}: {problem}\n"
    assert not fig.with_suffix(".png").exists()


def test_a_ride_that_never_comes_back_is_refused(ride_files, tmp_path, capsys):
    """The way out of the first out-and-back alone (point to point): one line, nothing written."""
    frame = ride_files["frame"]
    out_only = write_fit(tmp_path / "out.fit", frame[frame["time_s"] < 200])
    fig = tmp_path / "ve"
    assert cli(["aero", str(out_only), "--rider-card", str(ride_files["card"]), "--figure", str(fig)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ttpace: error: {out_only}: positions: no laps or out-and-back: the stretch ends ")
    assert "never passes within 30 m of it again" in err and err.count("\n") == 1
    assert not fig.with_suffix(".png").exists()


def test_rolling_resistance_above_road_tyres_is_warned_of(tmp_path, capsys):
    """A ride on gravel (C_rr 0.015, measured, not the prior's): the warning says what such a
    C_rr usually means on a road and what to do."""
    path = write_fit(tmp_path / "gravel.fit", simulate(5, crr=0.015))
    card = tmp_path / "card.yaml"
    card.write_text(f"name: Synthetic\nmass_kg: {MASS_KG}\nbike_mass_kg: {BIKE_KG}\n")
    out, err = _aero_json(capsys, path, "--rider-card", card)
    assert out["crr_from"] == "data" and out["crr"] > aero.PLAUSIBLE_ROAD_CRR
    assert f"C_rr {out['crr']:.4f} is above 0.012" in err and "steady riding" in err


def test_a_stretch_with_missing_ends_is_said(ride_files, tmp_path, capsys):
    """A timer stop at the stretch's start and --to-s past the end: fitted on what is there,
    from the first reading after the stop (the start the circuits are found from), and said."""
    ride = ride_files["frame"]
    paused = write_fit(tmp_path / "paused.fit", ride[(ride["time_s"] < 100) | (ride["time_s"] >= 1000)])
    end_s = float(ride["time_s"].iloc[-1])
    out, err = _aero_json(capsys, paused, "--rider-card", ride_files["card"], "--from-s", 300, "--to-s", end_s + 500)
    assert out["segment"]["from_s"] == 1000.0
    said = f"the stretch asked for is 300-{end_s + 500:g} s, but its laps or out-and-backs with readings run from 1000"
    assert said in err


def test_real_rides(shared_data, tmp_path, capsys):
    """The real head-unit rides. Three are loops from home (one circuit each, the Edge 810's
    two: it passes its start at 2,421 s; ridden with stops and braking): fitted, with C_rr
    from the prior (a ride at road speeds cannot tell it from CdA) and the misfit said
    (11-45 m rms: braking the power meter did not see), so that no number is copied.
    Refused: the rides without power, and a stretch that is not a loop (600-2400 s of
    4078723797: it never comes back). No assertion on CdA's value: the riders' masses and
    positions are unknown."""
    card = tmp_path / "card.yaml"
    card.write_text("name: Unknown\nmass_kg: 75\nbike_mass_kg: 8\n")
    rides = shared_data / "rides"
    for name, laps in (("4078723797.fit", "1 lap"), ("Edge810-Vector-2013-08-16-15-35-10.fit", "2 laps"),
                       ("2019-02-17-062644-ELEMNT-297E-195-0.fit", "1 lap")):
        out, err = _aero_json(capsys, rides / name, "--rider-card", card)
        assert out["protocol"] == laps and out["crr_from"] == "prior"
        assert out["rmse_elevation_m"] > aero.POOR_FIT_RMSE_M and "do not copy" in err
    for name in ("garmin-edge-500-activity.fit", "activity-large-fenxi2-multisport.fit"):
        assert cli(["aero", str(rides / name), "--rider-card", str(card)]) == 2
        assert "no power readings" in capsys.readouterr().err
    assert cli(["aero", str(rides / "4078723797.fit"), "--rider-card", str(card), "--from-s", "600",
                "--to-s", "2400"]) == 2
    assert "positions: no laps or out-and-back" in capsys.readouterr().err


def _track(east_m, north_m):
    """Latitudes and longitudes of points east and north of 45° N, 7° E [m]."""
    return 45.0 + np.asarray(north_m) / 111_195.0, 7.0 + np.asarray(east_m) / (111_195.0 * np.cos(np.radians(45.0)))


def test_circuits_are_found_from_positions():
    """An out-and-back of 1 km (the way back 8 m to the side: the other side of the road) is one
    out-and-back; three times round a 2 km circle are three laps; pottering within 200 m of the
    start (under MIN_EXCURSION_M, 300 m) and a road that ends 1 km away are neither."""
    from ttpace.analysis.aero_circuits import find_circuits

    x = np.arange(0, 1000, 10.0)
    lat, lon = _track(np.r_[np.zeros(x.size), np.full(x.size, 8.0)], np.r_[x, x[::-1]])
    found = find_circuits("oab.fit", lat, lon)
    assert found.kinds == ["out-and-back"] and found.bounds[0] == 0 and found.bounds[-1] == 2 * x.size - 1
    a = np.linspace(0, 3 * 2 * np.pi, 600, endpoint=False)
    r = 2000 / (2 * np.pi)
    lat, lon = _track(r * np.sin(a), r * (1 - np.cos(a)))
    assert find_circuits("laps.fit", np.r_[lat, lat[:1]], np.r_[lon, lon[:1]]).describe() == "3 laps"
    lat, lon = _track(200 * np.sin(a), 0 * a)
    with pytest.raises(InputError, match="potter.fit: positions: no laps or out-and-back"):
        find_circuits("potter.fit", lat, lon)
    lat, lon = _track(0 * x, x)
    # 990 m on the sphere the track was laid out on; WGS84's ellipsoid there says 989 m.
    with pytest.raises(InputError, match="the stretch ends 989 m from where it starts"):
        find_circuits("road.fit", lat, lon)
