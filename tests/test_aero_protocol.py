"""Chung's protocol on synthetic rides with a known CdA and C_rr: accuracy, and error bars
that cover the truth at their stated rate.

The rides are ridden by the force balance of tests/aero_synth.py (integrated in 0.2 s
steps, not the energy balance the method inverts) with a head unit's noise: power
meter, speed sensor, barometric altitude, GPS, gusts and a steady wind (see
aero_synth.simulate). The truth is what the simulation was given.
"""

import logging
from pathlib import Path

import numpy as np
import pytest
from aero_synth import card, simulate
from scipy import stats

from ttpace.analysis import aero

N_RIDES = 50
#: Coverage is a count of successes in 50 rides: Binomial(50, p) for error bars that cover
#: at their stated rate p. The counts accepted are its central 99 % (scipy's binom.interval):
#: an honest method fails this test once in 100 seeds; error bars 30-60 times too small (the
#: issue) cover almost never, and bars twice too wide cover 95 % at the "68 %" level, outside
#: it.
COVERAGE_CONFIDENCE = 0.99


@pytest.fixture(scope="module")
def fits(tmp_path_factory):
    """The fit of 50 synthetic out-and-back rides (seeds 1000-1049), errors against the truth."""
    rider = card(tmp_path_factory.mktemp("protocol") / "card.yaml")
    logging.disable(logging.WARNING)  # the warnings are tested in test_aero.py
    try:
        out = []
        for seed in range(1000, 1000 + N_RIDES):
            ride = simulate(seed)
            res = aero.fit_aero(Path(f"synthetic-{seed}.fit"), rider, frame=ride)
            out.append((res, ride.attrs["truth"]))
    finally:
        logging.disable(logging.NOTSET)
    return out


def _relative_errors(fits, name):
    return np.array([(r[name] - truth[name]) / truth[name] for r, truth in fits])


def test_every_ride_is_found_to_be_out_and_backs_with_c_rr_from_the_data(fits):
    """Eight out-and-backs at 120-380 W: the protocol is recognised and the data measure C_rr."""
    assert all(r["protocol"] == "8 out-and-backs" for r, _ in fits)
    assert all(r["crr_from"] == "data" for r, _ in fits)


def test_cda_within_2_and_crr_within_10_percent(fits):
    """The issue's measure. Per ride the bootstrap says the error is some 1.6 % (CdA) and 8 %
    (C_rr), one sd; so the measure is taken as the rms error over the 50 rides (a ride's own
    error is judged by its error bar, below), with the bias (the mean error) within 3
    standard errors of its mean (3 sd/sqrt(50): some 0.7 % of CdA, 3.4 % of C_rr): a
    method biased by 1 % of CdA (more than a wrong humidity, 0.6 %, or a missing wheel
    inertia, about 1.8 % of the kinetic term) would show."""
    cda, crr = _relative_errors(fits, "cda_m2"), _relative_errors(fits, "crr")
    assert np.sqrt(np.mean(cda**2)) < 0.02
    assert np.sqrt(np.mean(crr**2)) < 0.10
    for err in (cda, crr):
        assert abs(err.mean()) < 3 * err.std(ddof=1) / np.sqrt(err.size)


@pytest.mark.parametrize("name", ["cda_m2", "crr"])
@pytest.mark.parametrize("z, stated", [(1.0, stats.norm.cdf(1) - stats.norm.cdf(-1)), (1.96, 0.95)])
def test_error_bars_cover_the_truth_at_their_stated_rate(fits, name, z, stated):
    """±1 stderr should cover the truth in 68.3 % of rides, ±1.96 stderr in 95 %."""
    covered = sum(abs(r[name] - truth[name]) <= z * r[f"{name}_stderr"] for r, truth in fits)
    lo, hi = stats.binom.interval(COVERAGE_CONFIDENCE, N_RIDES, stated)
    assert lo <= covered <= hi, f"{name}: ±{z} stderr covered {covered}/{N_RIDES}, expected {lo:.0f}-{hi:.0f}"


def test_the_steady_wind_is_found_along_the_road(fits):
    """The road runs north-south: the fitted wind's north component is the truth's, within
    0.3 m/s (gusts of 0.25 m/s over 20 s, averaged over an hour, leave some 0.05 m/s; the
    rest is the trade against CdA); its east component is not measured (only the turns see it)."""
    north_err = []
    for r, truth in fits:
        w = r["fitted_wind"]
        toward_north = -w["speed_mps"] * np.cos(np.radians(w["from_deg"]))
        north_err.append(toward_north - truth["wind_toward_en_mps"][1])
        assert w["speed_mps"] == pytest.approx(abs(toward_north), abs=1e-6)  # nothing east
    assert np.max(np.abs(north_err)) < 0.3


def test_laps_give_back_cda_and_crr(tmp_path):
    """Eight laps of a 4 km loop (a circle, the wind seen from every side): recognised as laps,
    and CdA and C_rr within 3 of their error bars of the truth (3 sd: a 0.3 % chance each for
    honest bars, on these 5 rides together some 3 %)."""
    rider = card(tmp_path / "card.yaml")
    for seed in range(5):
        ride = simulate(2000 + seed, kind="lap")
        res = aero.fit_aero(Path("laps.fit"), rider, frame=ride)
        assert res["protocol"] == "8 laps"
        for name in ("cda_m2", "crr"):
            assert abs(res[name] - ride.attrs["truth"][name]) < 3 * res[f"{name}_stderr"]
        assert res["cda_m2_stderr"] < 0.03 * ride.attrs["truth"]["cda_m2"]
