"""Validation: the Monte Carlo against a closed form, its inputs' checks, and the rule's inputs."""

import os
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import REPO, copy_tracked_files
from scipy import optimize as sopt
from scipy import stats

from ttpace.analysis import monte_carlo as MC
from ttpace.analysis import race_inputs as RI
from ttpace.analysis import validation as V
from ttpace.base.errors import InputError
from ttpace.cli.main import main as cli
from ttpace.inputs.rider import RiderCard, discover_riders, read_card, read_mmp
from ttpace.model import physics as ph
from ttpace.model.rider_fit import fit_rider
from ttpace.params.config import OptimizerConfig
from ttpace.params.model_params import ModelParams

RIDER = {"cp_w": 400.0, "w_prime_j": 20000.0, "pmax_w": 1200.0, "a_w": 20.0}
MASS_KG, BIKE_KG, CRR, ETA, RHO = 70.0, 8.0, 0.003, 0.976, 1.2
POWER_W, LENGTH_M, CDA_M2 = 300.0, 20_000.0, 0.22


def flat_course(length_m=LENGTH_M, step=10.0):
    d = np.arange(0.0, length_m + 1e-9, step)
    return pd.DataFrame({
        "distance_m": d, "lat_deg": np.nan, "lon_deg": np.nan, "elevation_m": np.zeros_like(d),
        "east_m": np.nan, "north_m": np.nan, "slope_rad": np.zeros_like(d),
        "heading_deg": np.zeros_like(d), "radius_m": np.full_like(d, np.inf)})


def steady_speed_mps(cda_m2):
    """Flat, calm, constant power: η P = ½ ρ CdA v³ + C_rr m g v, solved for v (one real root)."""
    return sopt.brentq(lambda v: 0.5 * RHO * cda_m2 * v**3 + CRR * (MASS_KG + BIKE_KG) * ph.G_MPS2 * v
                       - ETA * POWER_W, 0.1, 40.0)


def closed_form_setup(cda_sd):
    """One uncertain input (CdA, normal) on a flat straight road; every other input exact.

    ρ is the constant 1.2 kg/m³ the model is given (the day's air is exact and cannot
    change it). The rider starts at the
    nominal steady speed, so the only transient is a draw's speed settling to its own
    steady speed (about 1 % of speed over a few hundred metres of a 20 km race)."""
    card = RiderCard(Path("synthetic.yaml"), "synthetic", MASS_KG, BIKE_KG, CDA_M2, crr=CRR)
    params = ModelParams(physics="realistic", air_density_kgpm3=RHO, start_speed_mps=steady_speed_mps(CDA_M2))
    segments = pd.DataFrame({"segment_id": [1], "start_m": [0.0], "end_m": [LENGTH_M]})
    setup = MC.RaceSetup("synthetic", None, flat_course(), segments, card, None, RIDER, params)
    exact = {"mass_kg": MASS_KG, "bike_mass_kg": BIKE_KG, "crr": CRR, "drivetrain_efficiency": ETA,
             "temperature_c": 15.0, "sea_level_pressure_hpa": 1013.25, "relative_humidity_pct": 0.0}
    inputs = [MC.Uncertain("cda_m2", "CdA", stats.norm(CDA_M2, cda_sd), CDA_M2, "test")]
    inputs += [MC.Uncertain(k, k, MC._Point(v), v, "exact") for k, v in exact.items()]
    return setup, inputs


def monte_carlo(cda_sd, n=2000, seed=7):
    setup, inputs = closed_form_setup(cda_sd)
    draws = MC.draw(inputs, n, np.random.default_rng(seed))
    # At the power given (the draws' CP is the nominal): the closed form's race.
    times, cps, _ = MC.race_draws(setup, draws, np.array([POWER_W]), RIDER["cp_w"], ride="cp-scaled")
    return draws, times


def cipm2007_density_kgpm3(temperature_c, pressure_pa, relative_humidity, x_co2=0.0004):
    """Density of moist air by the CIPM-2007 equation (Picard, Davis, Glaser and Fujii 2008,
    Metrologia 45, 149-155): real-gas compressibility Z, enhancement factor f and the Davis
    saturation vapour pressure, none of which ttpace's ideal-gas mixture uses."""
    t, T, p = temperature_c, temperature_c + 273.15, pressure_pa
    psv = np.exp(1.2378847e-5 * T**2 - 1.9121316e-2 * T + 33.93711047 - 6.3431645e3 / T)
    f = 1.00062 + 3.14e-8 * p + 5.6e-7 * t**2
    xv = relative_humidity * f * psv / p
    z = (1 - p / T * (1.58123e-6 - 2.9331e-8 * t + 1.1043e-10 * t**2 + (5.707e-6 - 2.051e-8 * t) * xv
                      + (1.9898e-4 - 2.376e-6 * t) * xv**2)
         + (p / T) ** 2 * (1.83e-11 - 0.765e-8 * xv**2))
    ma = (28.96546 + 12.011 * (x_co2 - 0.0004)) * 1e-3
    return p * ma / (z * 8.314472 * T) * (1 - xv * (1 - 18.01528e-3 / ma))


def test_air_density_against_cipm_2007():
    # The value the CIPM-2007 equation gives at 20 °C, 1013.25 hPa, 50 % RH, 400 ppm CO2 is
    # 1.1993 kg/m³ (as commonly tabulated, 1.199); checks the reference implementation above.
    assert cipm2007_density_kgpm3(20.0, 101_325.0, 0.5) == pytest.approx(1.1993, abs=1e-4)
    # ttpace's ideal-gas mixture against CIPM-2007 from cold and dry to hot and saturated: the
    # compressibility of air (1 - Z is 3e-4 at 40 °C, 7e-4 at -10 °C near 1 atm) dominates; the
    # molar mass behind R_d = 287.058 is 3.5e-5 lighter, the Magnus fit's 0.4 % of e_s at most
    # 0.4 % · 0.378 e/p ≈ 2e-5, the enhancement factor (1.004) 2e-5: 8e-4 in all.
    for t, p_hpa, rh in ((20.0, 1013.25, 0.5), (0.0, 1030.0, 0.2), (30.0, 1000.0, 1.0), (-10.0, 990.0, 0.0),
                         (40.0, 1013.25, 0.8)):
        got = ph.air_density_kgpm3(0.0, t, p_hpa, rh)
        assert got == pytest.approx(cipm2007_density_kgpm3(t, 100.0 * p_hpa, rh), rel=8e-4)


HOT_HUMID_DAY = {"temperature_c": 30.0, "sea_level_pressure_hpa": 1000.0, "relative_humidity_pct": 90.0}


def test_a_draw_with_given_air_races_the_same_as_the_model_given_that_air():
    """The race day's air reaches the simulator as air (temperature, pressure, humidity), not
    as a factor on CdA: a draw races exactly the RaceModel built by hand from the same air,
    and on a flat calm road its time is the closed form at the CIPM-2007 density."""
    from ttpace.model.race_model import RaceModel

    rho = cipm2007_density_kgpm3(30.0, 100_000.0, 0.9)
    # Start at the steady speed of that air, so the whole race is at one speed: T = L / v.
    v = sopt.brentq(lambda v: 0.5 * rho * CDA_M2 * v**3 + CRR * (MASS_KG + BIKE_KG) * ph.G_MPS2 * v
                    - ETA * POWER_W, 0.1, 40.0)
    card = RiderCard(Path("synthetic.yaml"), "synthetic", MASS_KG, BIKE_KG, CDA_M2, crr=CRR)
    segments = pd.DataFrame({"segment_id": [1], "start_m": [0.0], "end_m": [LENGTH_M]})
    params = ModelParams(start_speed_mps=v)
    setup = MC.RaceSetup("synthetic", None, flat_course(), segments, card, None, RIDER, params)
    values = {"mass_kg": MASS_KG, "bike_mass_kg": BIKE_KG, "cda_m2": CDA_M2, "crr": CRR,
              "drivetrain_efficiency": ETA, **HOT_HUMID_DAY}
    times, _, _ = MC.race_draws(setup, pd.DataFrame([values]), np.array([POWER_W]), RIDER["cp_w"], ride="cp-scaled")
    by_hand = RaceModel(flat_course(), segments, RIDER, ModelParams(
        start_speed_mps=v, mass_kg=MASS_KG, bike_mass_kg=BIKE_KG, cda_m2=CDA_M2, crr=CRR, drivetrain_efficiency=ETA,
        temperature_c=30.0, pressure_hpa=1000.0, relative_humidity=0.9), card)
    # The same parameters through the same kernel: equal to rounding.
    assert times[0] == pytest.approx(by_hand.simulate(np.array([[POWER_W]])).finish_time_s[0], rel=1e-12)
    # Against L / v: the integrator's error is below 2e-4 (kernel.py's measured figure) and the
    # ideal gas is 4e-4 off CIPM-2007 in density, a third of that in speed; hence 4e-4. A day's
    # air applied on top of the default 50 % humidity (the old CdA factor) was 0.5 % denser
    # here, 1.7e-3 in time, and fails this.
    assert times[0] == pytest.approx(LENGTH_M / v, rel=4e-4)


def test_day_params_carry_the_race_day_air():
    day = RI.read_race_days(REPO / "data/race-days.yaml")["tokyo2020-men-itt"]
    q = day.quantities
    p = MC.day_params(ModelParams(), day)
    assert (p.temperature_c, p.pressure_hpa, p.relative_humidity) == (
        q["temperature_c"].value, q["sea_level_pressure_hpa"].value, q["relative_humidity_pct"].value / 100)


def test_monte_carlo_matches_the_closed_form():
    draws, times = monte_carlo(0.01)
    exact = LENGTH_M / np.array([steady_speed_mps(c) for c in draws["cda_m2"]])
    # Draw by draw: the simulator against L / v of the cubic. Its integration error is below
    # 2e-4 (kernel.py's measured figure); the speed transient of a draw (|Δv| ≈ 1 % over
    # m/(ρ CdA) ≈ 300 m) adds under 1 s in 1,600 s. Hence 1e-3.
    np.testing.assert_allclose(times, exact, rtol=1e-3)
    # The interval: T is monotone in CdA, so its 5 % and 95 % points are T at CdA's. The
    # empirical 5 % quantile of 2,000 draws has a standard error of
    # sqrt(.05 · .95 / 2000) / φ(1.645) = 0.047 sd of CdA, about 1 s here; 4 s is 4 of them.
    low, high = np.quantile(times, [0.05, 0.95])
    for q, got in ((0.05, low), (0.95, high)):
        want = LENGTH_M / steady_speed_mps(stats.norm(CDA_M2, 0.01).ppf(q))
        assert got == pytest.approx(want, abs=4.0)


def test_interval_narrows_with_smaller_spread_and_contains_the_nominal():
    nominal = LENGTH_M / steady_speed_mps(CDA_M2)
    widths = {}
    for sd in (0.01, 0.005):
        _, times = monte_carlo(sd)
        low, high = np.quantile(times, [0.05, 0.95])
        assert low < nominal < high
        widths[sd] = high - low
    # The same uniform draws map through a normal: CdA's deviations halve exactly, and T is
    # nearly linear in CdA over ±0.02 m² (curvature under 2 % of the slope), so the width halves.
    assert widths[0.005] / widths[0.01] == pytest.approx(0.5, abs=0.01)


def test_predict_end_to_end_on_a_synthetic_course():
    """The whole chain (priors, refit per draw, optimised nominal plan, tornado) on a short road."""
    d = np.arange(0.0, 3000.0 + 1e-9, 10.0)
    course = flat_course(3000.0)
    course["elevation_m"] = 400 + 20 * np.sin(d / 500)
    course["slope_rad"] = np.arctan(np.gradient(course["elevation_m"], d))
    segments = pd.DataFrame({"segment_id": [1, 2, 3], "start_m": [0.0, 1000.0, 2000.0],
                             "end_m": [1000.0, 2000.0, 3000.0]})
    card = read_card(REPO / "data/riders/ganna.yaml")
    mmp = read_mmp(REPO / "data/riders/ganna.mmp.csv")
    fit = fit_rider(REPO / "data/riders/ganna.mmp.csv", REPO / "data/riders/ganna.yaml")
    day = RI.read_race_days(REPO / "data/race-days.yaml")["tokyo2020-men-itt"]
    priors = RI.read_priors(REPO / "data/input-priors.yaml")
    setup = MC.RaceSetup("synthetic", day, course, segments, card, mmp, fit, MC.day_params(ModelParams(), day))
    res = MC.predict(setup, priors, OptimizerConfig(levels={"count": 4}), 200, np.random.default_rng(3))
    # The nominal draw refits the card's own curve: it must be the rider stage's fit.
    assert res["nominal_cp_w"] == pytest.approx(fit["cp_w"], rel=1e-9)
    assert res["failed_draws"] == 0 and len(res["draws"]) == 200
    assert res["low_s"] < res["median_s"] < res["high_s"]
    names = {x.name for x in setup.inputs}
    assert {"cda_m2", "crr", "mass_kg", "bike_mass_kg", "drivetrain_efficiency", "max_lateral_accel_mps2",
            "temperature_c", "wind_speed_mps", "point_240s", "point_1200s", "fixed_pmax_w", "fixed_a_w"} <= names
    assert set(res["tornado"]["input"]) == names
    # A heavier CdA is slower: the tornado's sign for it is not a matter of taste.
    row = res["tornado"].set_index("input").loc["cda_m2"]
    assert row["at_low_s"] < 0 < row["at_high_s"]


# ------------------------------------------------------------- cornering grip

#: The parameter that sets the corners, by profile and road, as physics.resolve reads it
#: (written out here, not taken from ttpace.model.physics.cornering_limit_param).
GRIP_PARAM = {("realistic", False): "max_lateral_accel_mps2", ("realistic", True): "wet_max_lateral_accel_mps2",
              ("paper", False): "static_friction", ("paper", True): "wet_static_friction"}
CORNER_RADIUS_M = 15.0


def hairpin_setup(physics, wet):
    """Ganna on a flat 3 km road with two 15 m hairpins (a cornering race), the Tokyo day's air."""
    course = flat_course(3000.0)
    d = course["distance_m"].to_numpy()
    corners = (np.abs(d - 1000.0) < 15.0) | (np.abs(d - 2000.0) < 15.0)
    course["radius_m"] = np.where(corners, CORNER_RADIUS_M, np.inf)
    segments = pd.DataFrame({"segment_id": [1, 2, 3], "start_m": [0.0, 1000.0, 2000.0],
                             "end_m": [1000.0, 2000.0, 3000.0]})
    card = read_card(REPO / "data/riders/ganna.yaml")
    fit = fit_rider(REPO / "data/riders/ganna.mmp.csv", REPO / "data/riders/ganna.yaml")
    day = RI.read_race_days(REPO / "data/race-days.yaml")["tokyo2020-men-itt"]
    params = replace(MC.day_params(ModelParams(physics=physics), day), rain=wet)
    setup = MC.RaceSetup("hairpins", day, course, segments, card, read_mmp(REPO / "data/riders/ganna.mmp.csv"),
                        fit, params)
    inputs = MC.build_inputs(setup, RI.read_priors(REPO / "data/input-priors.yaml"))
    return setup, inputs


@pytest.mark.parametrize("physics,wet", list(GRIP_PARAM))
def test_the_grip_input_is_the_parameter_that_sets_the_corners(physics, wet):
    """The validation samples the grip parameter the profile's corners use: the realistic
    profile's lateral limit (static friction has no effect there), the paper's friction."""
    setup, inputs = hairpin_setup(physics, wet)
    grip = [x for x in inputs if x.name in GRIP_PARAM.values()]
    assert [x.name for x in grip] == [GRIP_PARAM[physics, wet]]
    grip = grip[0]
    # physics.resolve reads that parameter and none of the other three: scaling it by 1.1 scales
    # the cornering friction by 1.1 (to rounding), scaling any other leaves it as it was. (A
    # lateral limit left unset is the profile's default; giving one would override the paper's
    # friction, which is a different model, so only the grip input is set where unset.)
    base = ph.resolve(setup.params, setup.card).cornering_mu
    for name in GRIP_PARAM.values():
        value = getattr(setup.params, name)
        if value is None and name != grip.name:
            continue
        value = grip.nominal if value is None else value
        mu = ph.resolve(replace(setup.params, **{name: 1.1 * value}), setup.card).cornering_mu
        assert mu == pytest.approx(1.1 * base if name == grip.name else base, rel=1e-12), name
    # Centred on what the profile resolves to: 0.6 g / 0.4 g (realistic), 0.8 / 0.55 (paper).
    want = {("realistic", False): 0.6 * ph.G_MPS2, ("realistic", True): 0.4 * ph.G_MPS2,
            ("paper", False): 0.8, ("paper", True): 0.55}[physics, wet]
    assert grip.nominal == pytest.approx(want, rel=1e-12)
    # The drawn value reaches the simulator's corners: the cap at a 15 m hairpin is the flat-road
    # closed form v = sqrt(r a) (a = μ g for the paper's friction), to rounding.
    value = float(grip.at(MC.HIGH_Q))
    model, _ = MC.sample_model(setup, {**MC.nominal_values(inputs), grip.name: value})
    a = value if "lateral" in grip.name else value * ph.G_MPS2
    assert model.corner_cap_mps.min() == pytest.approx(np.sqrt(CORNER_RADIUS_M * a), rel=1e-12)



@pytest.mark.parametrize("wet", [False, True])
def test_realistic_grip_moves_a_cornering_race_and_its_tornado_bar(wet):
    """On a course of hairpins the realistic profile's grip input changes the time (more grip,
    faster), and its tornado bar is not zero; static friction, the input sampled before,
    moves nothing there."""
    setup, inputs = hairpin_setup("realistic", wet)
    key = GRIP_PARAM["realistic", wet]
    grip = next(x for x in inputs if x.name == key)
    base = MC.nominal_values(inputs)
    plan_w = np.full(3, setup.fit["cp_w"])
    # At the plan's watts, so that only the grip moves the time.
    t, _, _ = MC.race_draws(setup, pd.DataFrame([{**base, key: float(grip.at(q))} for q in (0.05, 0.95)]), plan_w,
                           setup.fit["cp_w"], ride="cp-scaled")
    t_mu, _, _ = MC.race_draws(setup, pd.DataFrame([{**base, "static_friction": mu, "wet_static_friction": mu_wet}
                                                   for mu, mu_wet in ((0.7, 0.45), (0.9, 0.65))]), plan_w,
                              setup.fit["cp_w"], ride="cp-scaled")
    assert np.isfinite(t).all() and np.isfinite(t_mu).all()
    # Two 15 m hairpins braked into and out of: the 5-95 % grip range (about +-0.8 m/s² around the
    # limit) moves the corner speed v = sqrt(r a) by about +-7 %, 4-6 s here; 0.1 s is far below that
    # and far above the simulator's rounding, so only a grip input that is not read can fail it.
    assert t[0] - t[1] > 0.1
    # Static friction is not read by the realistic profile: the same time to the last bit.
    assert t_mu[0] == t_mu[1]
    nominal_s, _, _ = MC.race_draws(setup, pd.DataFrame([base]), plan_w, setup.fit["cp_w"], ride="cp-scaled")
    bars = MC.tornado(setup, inputs, plan_w, setup.fit["cp_w"], nominal_s[0], ride="cp-scaled").set_index("input")
    assert bars.loc[key, "swing_s"] == pytest.approx(t[0] - t[1], rel=1e-12)


# ---------------------------------------------------------------- bad input

RESULTS = pd.DataFrame({"race": ["tokyo2020-men-itt"], "rider": ["Filippo Ganna"], "time_s": [3369.93]})


def race_days_with(tmp_path, edit):
    data = yaml.safe_load((REPO / "data/race-days.yaml").read_text())
    data = {"tokyo2020-men-itt": data["tokyo2020-men-itt"]}
    edit(data)
    path = tmp_path / "race-days.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_shipped_race_days_and_priors_are_valid(shared_data):
    results = pd.read_csv(shared_data / "results" / "race-results.csv")
    days = RI.read_race_days(REPO / "data/race-days.yaml", results)
    assert set(days) == {"tokyo2020-men-itt", "tokyo2020-women-itt", "flanders2021-men-itt"}
    RI.read_priors(REPO / "data/input-priors.yaml")


@pytest.mark.parametrize("edit, place, problem", [
    (lambda d: d.update({"paris2024-men-itt": d["tokyo2020-men-itt"]}), "paris2024-men-itt", "unknown race"),
    (lambda d: d["tokyo2020-men-itt"]["temperature_c"].pop("source"), "tokyo2020-men-itt.temperature_c",
     "missing source"),
    (lambda d: d["tokyo2020-men-itt"]["relative_humidity_pct"].update(value=-5),
     "tokyo2020-men-itt.relative_humidity_pct.value", "negative"),
    (lambda d: d["tokyo2020-men-itt"]["road"].update(value="damp"), "tokyo2020-men-itt.road", "dry or wet"),
    (lambda d: d["tokyo2020-men-itt"]["wind_speed_mps"].pop("sd"), "tokyo2020-men-itt.wind_speed_mps",
     "missing spread"),
])
def test_bad_race_days_are_refused(tmp_path, edit, place, problem):
    path = race_days_with(tmp_path, edit)
    with pytest.raises(InputError) as exc:
        RI.read_race_days(path, RESULTS)
    assert exc.value.place == place and problem in exc.value.problem


def second_rider_days(tmp_path, edit=None):
    """The Tokyo men's entry and a second rider of that race (an entry named otherwise, with
    race:), the day shared through YAML's merge key as the race-day file's header shows."""
    text = (REPO / "data/race-days.yaml").read_text()
    tokyo = yaml.safe_load(text)["tokyo2020-men-itt"]
    path = tmp_path / "race-days.yaml"
    path.write_text(yaml.safe_dump({"tokyo2020-men-itt": tokyo}).replace("tokyo2020-men-itt:", "tokyo2020-men-itt: &t",
                                                                         1)
                    + "tokyo2020-men-itt-dygert:\n  <<: *t\n  race: tokyo2020-men-itt\n  rider: dygert\n"
                    "  rider_name: Chloe Dygert\n")
    if edit:
        path.write_text(edit(path.read_text()))
    return path


#: Ganna and a second rider of his race: Dygert (whose card and curve are shipped) with a time
#: made up for the test, results as race-results.csv writes them.
TWO_RIDERS = pd.DataFrame({"race": ["tokyo2020-men-itt"] * 2, "rider": ["Filippo Ganna", "Chloe Dygert"],
                           "time_s": [3369.93, 3800.0], "derived": ["yes", "no"]})


def test_a_second_rider_of_a_race_is_an_entry_naming_its_race(tmp_path):
    days = RI.read_race_days(second_rider_days(tmp_path), TWO_RIDERS)
    assert list(days) == ["tokyo2020-men-itt", "tokyo2020-men-itt-dygert"]
    first, second = days.values()
    assert (first.entry, first.race, first.rider) == ("tokyo2020-men-itt", "tokyo2020-men-itt", "ganna")
    assert (second.entry, second.race, second.rider, second.rider_name) == (
        "tokyo2020-men-itt-dygert", "tokyo2020-men-itt", "dygert", "Chloe Dygert")
    assert second.quantities == first.quantities and second.date == first.date  # the merge key's day


@pytest.mark.parametrize("edit, place, problem", [
    # An entry not named by its race, without race: the race it names does not exist.
    (lambda t: t.replace("  race: tokyo2020-men-itt\n", ""), "tokyo2020-men-itt-dygert",
     "'tokyo2020-men-itt-dygert' is not in race-results.csv (an entry not named by its race names it with race:)"),
    (lambda t: t.replace("  race: tokyo2020-men-itt\n", "  race: tokyo2021-men-itt\n"), "tokyo2020-men-itt-dygert.race",
     "unknown race: 'tokyo2021-men-itt' is not in race-results.csv"),
    (lambda t: t.replace("  race: tokyo2020-men-itt\n", "  race: 2020\n"), "tokyo2020-men-itt-dygert.race",
     "must be a race of race-results.csv, got 2020"),
    (lambda t: t.replace("Chloe Dygert", "Primoz Roglic Jr"), "tokyo2020-men-itt-dygert.rider_name",
     "'Primoz Roglic Jr' has no result in tokyo2020-men-itt"),
    # Copied and left unrenamed: PyYAML kept the last entry, and the first vanished.
    (lambda t: t.replace("tokyo2020-men-itt-dygert:", "tokyo2020-men-itt:"),
     lambda t: f"line {t.splitlines().index('tokyo2020-men-itt:') + 1}, column 1",
     "not valid YAML (key 'tokyo2020-men-itt' given twice)"),
    # Copied and renamed: the same rider of the same race twice, two rows of one prediction.
    (lambda t: t.replace("  rider: dygert\n  rider_name: Chloe Dygert\n", ""), "tokyo2020-men-itt-dygert",
     "predicts Filippo Ganna in tokyo2020-men-itt, as entry tokyo2020-men-itt does"),
    # YAML reads the key yes as True: an entry named "True".
    (lambda t: t.replace("tokyo2020-men-itt-dygert:", "yes:"), "True", "YAML reads this one as bool: quote it"),
    (lambda t: t.replace("tokyo2020-men-itt-dygert:", "tokyo2020.dygert:"), "tokyo2020.dygert",
     "no space or '.'"),
    (lambda t: t.replace("tokyo2020-men-itt-dygert:", "x" * 65 + ":"), "x" * 65, "at most 64 characters"),
    # The entry names its tornado figure: a space would make a file name the pipeline refuses.
    (lambda t: t.replace("tokyo2020-men-itt-dygert:", "tokyo 2020 dygert:"), "tokyo 2020 dygert",
     "may have only"),
])
def test_a_bad_second_rider_entry_is_refused(tmp_path, edit, place, problem):
    path = second_rider_days(tmp_path, edit)
    with pytest.raises(InputError) as exc:
        RI.read_race_days(path, TWO_RIDERS)
    place = place(path.read_text()) if callable(place) else place
    assert exc.value.place == place and problem in exc.value.problem, exc.value


def test_an_entry_races_the_card_of_the_rider_it_predicts(tmp_path):
    """An entry sharing another's day through <<: inherits its rider: too; with only rider_name
    changed it validated Ganna's card and curve against Dygert's time."""
    days = RI.read_race_days(second_rider_days(tmp_path, lambda t: t.replace("  rider: dygert\n", "")), TWO_RIDERS)
    second = days["tokyo2020-men-itt-dygert"]
    assert second.rider == "ganna"  # what the merge key gave it
    with pytest.raises(InputError) as exc:
        RI.check_entry_rider("race-days.yaml", second, read_card(REPO / "data/riders/ganna.yaml"))
    assert str(exc.value) == ("race-days.yaml: tokyo2020-men-itt-dygert.rider: the card ganna.yaml is Filippo Ganna's, "
                              "but the entry predicts Chloe Dygert (rider_name): set rider: to that rider's card")
    RI.check_entry_rider("race-days.yaml", days["tokyo2020-men-itt"], read_card(REPO / "data/riders/ganna.yaml"))
    # The results' spelling of a name is not the card's: accents, case and spaces aside, and
    # letters with no accent to drop written as race results write them.
    for on_card, in_results in (("Primož  Roglič", "primoz roglic"), ("Søren Wærenskjold", "Soren Waerenskjold"),
                                ("Łukasz Wiśniowski", "Lukasz Wisniowski")):
        card = replace(read_card(REPO / "data/riders/ganna.yaml"), name=on_card)
        RI.check_entry_rider("race-days.yaml", replace(second, rider_name=in_results), card)
    # A name in another script is compared as written (it was not reduced to nothing).
    card = replace(read_card(REPO / "data/riders/ganna.yaml"), name="Иван Петров")
    with pytest.raises(InputError):
        RI.check_entry_rider("race-days.yaml", replace(second, rider_name="Пётр Иванов"), card)


def _validate_args(empty_dir, out):
    """`validate`'s arguments with the shipped race days, priors and cards, no courses or fits
    (``empty_dir``), every output under ``out``."""
    return ["--race-days", str(REPO / "data/race-days.yaml"), "--priors", str(REPO / "data/input-priors.yaml"),
            "--courses", str(empty_dir), "--fits", str(empty_dir), "--riders-dir", str(REPO / "data/riders"),
            "--table", str(out / "v"), "--figure", str(out / "f"), "--tornado-dir", str(out),
            "--draws", str(out / "d.parquet")]


def test_races_named_are_entries_of_the_race_day_file_once(tmp_path, monkeypatch):
    """--races naming no entry, with the reference data absent, wrote a figure for it; named
    twice, the tornado was written twice (an error after all the draws)."""
    monkeypatch.delenv("CI", raising=False)
    out = tmp_path / "out"
    common = _validate_args(tmp_path, out)
    assert cli(["validate", "--results", "", *common, "--races", "tokyo2020-men-it"]) == 2
    assert not out.exists()
    with pytest.raises(InputError, match="an entry named twice"):
        V._entries_named("race-days.yaml", {"a": None, "b": None}, ["a", "b", "a"])
    assert V._entries_named("race-days.yaml", {"a": None, "b": None}, None) == ["a", "b"]


def test_a_power_model_parameter_is_refused_not_ignored(tmp_path, monkeypatch, capsys):
    """`validate --param cp_w=...` raced every draw with the curve's own CP: the parameter was
    taken and had no effect. It is refused, before any draw, naming the parameter, with nothing
    written."""
    monkeypatch.delenv("CI", raising=False)
    out = tmp_path / "out"
    common = _validate_args(tmp_path, out)
    for param in ("cp_w=400", "a_w=30"):
        assert cli(["validate", "--results", "", *common, "--param", param]) == 2
        err = capsys.readouterr().err
        assert param.split("=")[0] in err and "fit.fixed" in err, err
        assert not out.exists()
    # A parameter of the physics is still taken (the refusal is of the power model only).
    assert cli(["validate", "--results", "", *common, "--param", "cda_m2=0.21", "--races", "nope"]) == 2
    err = capsys.readouterr().err
    assert "unknown race" in err and "fit.fixed" not in err, err


def _two_riders_of_one_race(tmp_path):
    """Ganna's and Dygert's fits, a short road under the men's race's name and the results of
    both riders on it: (courses folder, fits folder, results CSV)."""
    courses, fits = tmp_path / "courses", tmp_path / "fits"
    assert cli(["course", str(REPO / "data/tracks/demo-park-loop.gpx"), "-o",
                str(courses / "tokyo2020-men-itt.parquet")]) == 0  # a short road under the race's name
    for rider in ("ganna", "dygert"):
        card = REPO / "data" / "riders" / f"{rider}.yaml"
        fit = fits / f"{rider}.json"
        assert cli(["fit", str(card.with_suffix(".mmp.csv")), "--card", str(card), "-o", str(fit)]) == 0
    results = tmp_path / "race-results.csv"
    TWO_RIDERS.to_csv(results, index=False)
    return courses, fits, results


def test_races_validated_apart_and_gathered_are_the_validation_of_both(tmp_path):
    """What a cluster does (workflow/rules/report.smk): one job a race, then a gather. The
    table, the draws and the summary are those of one run on both races, to the bit: each
    entry's generator is seeded by its own name. A part of other settings, and a race in two
    parts, are refused."""
    courses, fits, results = _two_riders_of_one_race(tmp_path)
    days = second_rider_days(tmp_path)

    def validate(out, *races, samples="8"):
        argv = ["validate", "--results", str(results), "--race-days", str(days), "--priors",
                str(REPO / "data/input-priors.yaml"), "--courses", str(courses), "--fits", str(fits),
                "--riders-dir", str(REPO / "data/riders"), "--samples", samples,
                "--settings", '{"optimizer": {"levels": {"count": 4}}}', "--table", str(out / "v"),
                "--figure", str(out / "f"), "--tornado-dir", str(out), "--draws", str(out / "d.parquet")]
        assert cli(argv + (["--races", *races] if races else [])) == 0
        return out / "d.parquet"

    def gather(out, *parts):
        return cli(["step", "validation-gather", "--parts", *map(str, parts), "--table", str(out / "v"),
                    "--figure", str(out / "f"), "--draws", str(out / "d.parquet")])

    one = tmp_path / "one"
    validate(one)
    parts = [validate(tmp_path / e, e) for e in ("tokyo2020-men-itt", "tokyo2020-men-itt-dygert")]
    gathered = tmp_path / "gathered"
    assert gather(gathered, *parts) == 0
    for name in ("v.csv", "v.md", "d.json"):
        assert (gathered / name).read_bytes() == (one / name).read_bytes(), name
    pd.testing.assert_frame_equal(pd.read_parquet(gathered / "d.parquet"), pd.read_parquet(one / "d.parquet"))
    assert len(pd.read_csv(one / "v.csv")) == 4  # two entries, two models: not two empty tables agreeing

    assert gather(tmp_path / "twice", parts[0], parts[0]) == 2
    other = validate(tmp_path / "other", "tokyo2020-men-itt-dygert", samples="9")
    assert gather(tmp_path / "mixed", parts[1], other) == 2
    assert not (tmp_path / "twice").exists() and not (tmp_path / "mixed").exists()


def test_two_riders_of_one_race_are_validated_apart(tmp_path, monkeypatch):
    """Both entries of one race are predicted, each against its own rider's real time, in the
    table, the draws, the summary and the tornados; the first entry's draws are those it has
    alone (each entry's generator is seeded by its name, not by its race)."""
    courses, fits, results = _two_riders_of_one_race(tmp_path)
    models = [MC.ModelSpec("default", ModelParams())]
    opt = OptimizerConfig(levels={"count": 4})

    def run(races):
        return V.run(second_rider_days(tmp_path), REPO / "data/input-priors.yaml", results, courses, fits,
                     REPO / "data/riders", races, models, opt, samples=24, seed=5)

    both, alone = run(None), run(["tokyo2020-men-itt"])
    table = both.table.set_index("entry")
    assert list(table.index) == ["tokyo2020-men-itt", "tokyo2020-men-itt-dygert"]
    assert (table["race"] == "tokyo2020-men-itt").all()
    assert table.loc["tokyo2020-men-itt-dygert", ["rider", "card", "real_s"]].tolist() == ["Chloe Dygert", "dygert",
                                                                                          3800.0]
    assert table.loc["tokyo2020-men-itt", ["rider", "real_s"]].tolist() == ["Filippo Ganna", 3369.93]
    # Dygert's curve on the men's day: a weaker rider, a slower prediction (not the same rows twice).
    assert table.loc["tokyo2020-men-itt-dygert", "nominal_s"] > table.loc["tokyo2020-men-itt", "nominal_s"]
    assert set(both.tornados) == set(table.index)
    assert set(both.summary) - {"settings"} == {"tokyo2020-men-itt/default", "tokyo2020-men-itt-dygert/default"}
    assert both.summary["tokyo2020-men-itt-dygert/default"]["rider"] == "Chloe Dygert"
    assert both.draws.groupby("entry").size().to_dict() == {"tokyo2020-men-itt": 24, "tokyo2020-men-itt-dygert": 24}
    first = both.draws[both.draws["entry"] == "tokyo2020-men-itt"].reset_index(drop=True)
    pd.testing.assert_frame_equal(first[alone.draws.columns], alone.draws)
    from ttpace.outputs import plots

    fig = plots.validation_intervals(both.table)
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["tokyo2020-men-itt\nFilippo Ganna",
                                                                   "tokyo2020-men-itt\nChloe Dygert"]
    with pytest.raises(InputError, match="not an entry of the race-day file"):
        run(["tokyo2020-men-itt-roglic"])
    # With the race's official distance, a course of another length is not its course.
    from ttpace.inputs.course import read_course

    grid = read_course(courses / "tokyo2020-men-itt.parquet")[0]
    length_km = float(grid["distance_m"].iloc[-1]) / 1000
    for official_km, refused in ((length_km / 1.049, False), (length_km / 1.051, True), (44.2, True)):
        TWO_RIDERS.assign(distance_km=official_km).to_csv(results, index=False)
        if refused:
            with pytest.raises(InputError, match=f"tokyo2020-men-itt.course: tokyo2020-men-itt is {length_km:.1f} km, "
                               f"but tokyo2020-men-itt was {official_km:g} km"):
                run(["tokyo2020-men-itt"])
        else:
            day = RI.read_race_days(second_rider_days(tmp_path))["tokyo2020-men-itt"]
            V.check_course_is_the_race("race-days.yaml", day, grid, pd.read_csv(results))
    TWO_RIDERS.to_csv(results, index=False)
    # The command: a tornado per entry, titled by race and rider (the entry's name said neither
    # rider of the shipped entries).
    titles, tornado = [], plots.tornado
    monkeypatch.setattr(plots, "tornado", lambda df, title: titles.append(title) or tornado(df, title))
    out = tmp_path / "out"
    assert cli(["validate", "--results", str(results), "--race-days", str(second_rider_days(tmp_path)),
                "--priors", str(REPO / "data/input-priors.yaml"), "--courses", str(courses), "--fits", str(fits),
                "--riders-dir", str(REPO / "data/riders"), "--samples", "8",
                "--settings", '{"optimizer": {"levels": {"count": 4}}}',
                "--table", str(out / "v"), "--figure", str(out / "f"), "--tornado-dir", str(out),
                "--draws", str(out / "d.parquet")]) == 0
    assert titles == ["tokyo2020-men-itt, Filippo Ganna", "tokyo2020-men-itt, Chloe Dygert"]
    assert {p.name for p in out.glob("validation-tornado-*.png")} == {
        "validation-tornado-tokyo2020-men-itt.png", "validation-tornado-tokyo2020-men-itt-dygert.png"}
    table = pd.read_csv(out / "v.csv")  # the configured model's and the paper's
    entries = ("tokyo2020-men-itt", "tokyo2020-men-itt-dygert")
    assert list(zip(table["entry"], table["model"])) == [(e, m) for e in entries for m in ("default", "paper")]


def _validate_with_bad_race_days(tmp_path, tornado_dir=None):
    """``ttpace validate`` with a race-day file whose humidity is -5 %: (exit code, its path,
    the output folder)."""
    path = race_days_with(tmp_path, lambda d: d["tokyo2020-men-itt"]["relative_humidity_pct"].update(value=-5))
    results = tmp_path / "race-results.csv"
    RESULTS.assign(derived="no").to_csv(results, index=False)
    out = tmp_path / "out"
    code = cli(["validate", "--results", str(results), "--race-days", str(path), "--priors",
                str(REPO / "data/input-priors.yaml"), "--courses", str(tmp_path), "--fits", str(tmp_path),
                "--riders-dir", str(REPO / "data/riders"), "--table", str(out / "v"), "--assumptions",
                str(out / "a"), "--figure", str(out / "f"), "--tornado-dir", str(tornado_dir or out),
                "--draws", str(out / "d.parquet")])
    return code, path, out


def test_cli_refuses_a_bad_race_day_file_in_one_line_and_writes_nothing(tmp_path, capsys):
    code, path, out = _validate_with_bad_race_days(tmp_path)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err == (f"ttpace: error: {path}: tokyo2020-men-itt.relative_humidity_pct.value: negative: -5 "
                   "(must be within 0..100)")
    assert not out.exists()


def test_cli_refuses_a_tornado_folder_that_is_a_file_before_any_work(tmp_path, capsys):
    """The tornado figures are written last, after the draws: a --tornado-dir that cannot be a
    folder is refused up front (here before the bad race-day file is even read)."""
    blocker = tmp_path / "figures"
    blocker.write_text("a file where the folder should be")
    code, _, out = _validate_with_bad_race_days(tmp_path, blocker)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith("ttpace: error: --tornado-dir:") and f"{blocker} is a file, not a folder" in err, err
    assert not out.exists()


def test_rider_assumptions_command_lists_every_card_as_written(tmp_path, capsys):
    """``ttpace step rider-assumptions``: one row per card value, fixed fit parameter and power point,
    the values those of the files (read here independently, with yaml and pandas)."""
    out = tmp_path / "t" / "assumptions"
    assert cli(["step", "rider-assumptions", "--riders-dir", str(REPO / "data/riders"), "--priors",
                str(REPO / "data/input-priors.yaml"), "-o", str(out)]) == 0
    table = pd.read_csv(out.with_suffix(".csv"))
    names = sorted(p.stem for p in (REPO / "data/riders").glob("*.yaml"))
    assert sorted(table["rider"].unique()) == names
    assert capsys.readouterr().out.strip() == f"{len(names)} riders, {len(table)} assumptions"
    for name in names:
        card = yaml.safe_load((REPO / f"data/riders/{name}.yaml").read_text())
        mmp = pd.read_csv(REPO / f"data/riders/{name}.mmp.csv", comment="#")
        rows = table[table["rider"] == name].set_index("input")
        assert float(rows.loc["mass_kg", "value"]) == pytest.approx(card["mass_kg"])
        powers = rows[rows.index.str.startswith("power ")]
        assert len(powers) == len(mmp)
        assert sorted(powers["value"].astype(float)) == sorted(mmp["power_w"].astype(float))
    assert out.with_suffix(".md").read_text().count("\n") >= len(table) + 2  # header, rule, rows


def test_validate_still_writes_the_assumptions_table_when_asked(tmp_path, monkeypatch):
    """``validate --assumptions`` (for a user outside the pipeline): the same table as
    ``rider-assumptions`` writes, here with the reference data absent (seconds)."""
    monkeypatch.delenv("CI", raising=False)
    out = tmp_path / "out"
    common = ["--priors", str(REPO / "data/input-priors.yaml")]
    assert cli(["validate", "--results", "", "--race-days", str(REPO / "data/race-days.yaml"), *common,
                "--courses", str(tmp_path), "--fits", str(tmp_path), "--riders-dir", str(REPO / "data/riders"),
                "--table", str(out / "v"), "--assumptions", str(out / "a"), "--figure", str(out / "f"),
                "--tornado-dir", str(out), "--draws", str(out / "d.parquet")]) == 0
    assert cli(["step", "rider-assumptions", "--riders-dir", str(REPO / "data/riders"), *common,
                "-o", str(out / "b")]) == 0
    assert (out / "a.md").read_text() == (out / "b.md").read_text()
    assert "reference data absent" in (out / "v.md").read_text()


@pytest.mark.parametrize("make, problem", [
    (lambda d: d / "nowhere", "not a folder"),
    (lambda d: d, "no rider card"),
])
def test_rider_assumptions_refuses_a_folder_without_cards(tmp_path, capsys, make, problem):
    riders = make(tmp_path)
    out = tmp_path / "t" / "assumptions"
    assert cli(["step", "rider-assumptions", "--riders-dir", str(riders), "--priors",
                str(REPO / "data/input-priors.yaml"), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ttpace: error: ") and problem in err and str(riders) in err
    assert not out.parent.exists() or not any(out.parent.iterdir())


# ------------------------------------------------------------------ the rule


def _env(shared):
    e = dict(os.environ)
    e["PATH"] = str(Path(sys.executable).parent) + os.pathsep + e["PATH"]
    e["TTPACE_SHARED_DATA"] = str(shared)
    e.pop("CI", None)
    return e


def _smk(d, shared, *args):
    out = subprocess.run([sys.executable, "-m", "snakemake", "-c1", *args], cwd=d, capture_output=True, text=True,
                         env=_env(shared), timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return out.stdout


TARGET = "results/report/tables/validation.md"


ASSUMPTIONS = "results/report/tables/rider-assumptions.md"


def test_editing_the_race_days_reruns_validation_and_a_new_card_only_the_assumptions(tmp_path):
    """Run the validation job (reference data absent: it writes that, in seconds) and the
    rider-assumptions job, then edit their inputs one at a time. With no reference data no
    rider is validated, so a card edited or added reruns the assumptions table, not the
    validation (with the real data, the next test shows the validated riders' cards among
    the validation races' inputs)."""
    d = copy_tracked_files(tmp_path)
    _smk(d, "/nonexistent", TARGET, ASSUMPTIONS)
    assert "reference data absent" in (d / TARGET).read_text()
    assert "| ganna " in (d / ASSUMPTIONS).read_text()
    assert "rule validation:" not in _smk(d, "/nonexistent", "-n", TARGET, ASSUMPTIONS)

    def edit(files, reruns, spared):
        for f in files:
            with open(d / f, "a") as fh:
                fh.write("# edited\n")
        plan = _smk(d, "/nonexistent", "-n", TARGET, ASSUMPTIONS)
        for rule in reruns:
            assert f"rule {rule}:" in plan, (files, rule)
        for rule in spared:
            assert f"rule {rule}:" not in plan, (files, rule)
        _smk(d, "/nonexistent", "--touch", TARGET, ASSUMPTIONS)  # up to date again: the next edit alone

    # No race in the run: the gather job reads no race's draws, so what the races would read
    # (the race days, the priors) reruns no validation job; with races, their jobs read both.
    edit(["data/race-days.yaml"], [], ["validation", "validation_race", "rider_assumptions"])
    edit(["data/input-priors.yaml"], ["rider_assumptions"], ["validation", "validation_race"])
    edit(["data/riders/ganna.yaml"], ["rider_assumptions"], ["validation"])
    edit(["data/riders/dygert.mmp.csv"], ["rider_assumptions"], ["validation"])
    for ext in (".yaml", ".mmp.csv"):
        shutil.copy(d / f"data/riders/ganna{ext}", d / f"data/riders/newcomer{ext}")
    edit([], ["rider_assumptions"], ["validation"])
    _smk(d, "/nonexistent", ASSUMPTIONS, "--forcerun", "rider_assumptions")
    assert "| newcomer " in (d / ASSUMPTIONS).read_text()


def test_rule_declares_every_file_it_reads(tmp_path, shared_data):
    """With the real courses in the run (as config/ci.yaml does), each race's job reads its
    course's grid and segments, its rider's fit, card and curve, the race-day file, the priors
    and the race results; the gather reads every race's draws."""
    d = copy_tracked_files(tmp_path)
    extra = tmp_path / "real.yaml"
    extra.write_text(yaml.safe_dump({"tracks_dirs": ["data/tracks", str(shared_data / "courses")],
                                     "riders": ["ganna", "dygert"]}))
    text = _smk(d, shared_data, "-n", TARGET, "--configfile", "config.yaml", str(extra))

    def inputs(block):
        return block.split("input: ", 1)[1].splitlines()[0].split(", ")

    jobs = text.split("\nrule ")  # a job's block runs to the next job's rule line
    races = {b.split("wildcards: entry=", 1)[1].splitlines()[0]: b for b in jobs if b.startswith("validation_race:")}
    assert set(races) == {"tokyo2020-men-itt", "tokyo2020-women-itt", "flanders2021-men-itt"}
    common = ["data/race-days.yaml", "data/input-priors.yaml", str(shared_data / "results/race-results.csv")]
    for entry, rider, course in (("tokyo2020-men-itt", "ganna", "tokyo2020-men-itt"),
                                 ("tokyo2020-women-itt", "dygert", "tokyo2020-women-itt"),
                                 ("flanders2021-men-itt", "ganna", "flanders2021-men-itt")):
        want = [*common, f"data/riders/{rider}.yaml", f"data/riders/{rider}.mmp.csv", f"results/riders/{rider}.json",
                f"results/courses/{course}.parquet", f"results/courses/{course}.segments.csv"]
        assert sorted(inputs(races[entry])) == sorted(want), entry
        assert f"results/report/figures/validation-tornado-{entry}.png" in races[entry]
    gather = next(b for b in jobs if b.startswith("validation:"))
    assert sorted(inputs(gather)) == sorted([*(f"results/validation/races/{e}.parquet" for e in races),
                                             str(shared_data / "results/race-results.csv")])
    # A card of the folder that is not validated (not in this run) is the assumptions table's
    # input only: a new rider does not rerun minutes of draws.
    others = sorted(set(discover_riders(d / "data/riders")) - {"ganna", "dygert"})
    assert others, "the test needs a card beside the two validated riders"
    text = _smk(d, shared_data, "-n", ASSUMPTIONS, TARGET, "--configfile", "config.yaml", str(extra))
    table_job = text[text.index("rule rider_assumptions:"):].split("\n\n")[0]
    for name in others:
        assert not any(f"data/riders/{name}.yaml" in inputs(b) for b in races.values()), name
        assert f"data/riders/{name}.yaml" in table_job, name


def test_inputs_to_reach_extrapolates_the_tornado_linearly():
    # A bar from -10 s (value 1) to +10 s (value 3) around nominal 2: 10 s per unit, so a real
    # time 15 s slower needs the value 3.5, the 62.5 % point of a uniform on 1..5.
    tor = pd.DataFrame([{"input": "x", "low_value": 1.0, "high_value": 3.0, "nominal_value": 2.0,
                         "at_low_s": -10.0, "at_high_s": 10.0}])
    inputs = [MC.Uncertain("x", "x", stats.uniform(1.0, 4.0), 2.0, "test")]
    row = MC.inputs_to_reach(tor, inputs, 100.0, 115.0).iloc[0]
    assert row["needed_value"] == pytest.approx(3.5) and row["quantile"] == pytest.approx(0.625)
    assert row["note"] == ""
    # 40 s slower needs 6, beyond the uniform's 5: no value of x alone gets there.
    row = MC.inputs_to_reach(tor, inputs, 100.0, 140.0).iloc[0]
    assert np.isnan(row["needed_value"]) and row["quantile"] == 1.0 and row["note"].startswith("unreachable")
    # A normal has no end: 12 sd out (its cdf rounds to 1.0) is implausible, not unreachable.
    normal = [MC.Uncertain("x", "x", stats.norm(2.0, 0.1), 2.0, "test")]
    row = MC.inputs_to_reach(tor, normal, 100.0, 100.0 + 10.0 * 1.2).iloc[0]  # needs 2 + 1.2 = 3.2, 12 sd
    assert row["needed_value"] == pytest.approx(3.2) and row["quantile"] == 1.0 and row["note"] == ""


def test_a_rider_without_priors_is_named_with_the_priors_file():
    """A rider added to the race days but not to the priors: the error named "priors", not the
    file, and not what to add there."""
    setup, _ = hairpin_setup("realistic", False)
    priors = RI.read_priors(REPO / "data/input-priors.yaml")
    del priors["riders"]["ganna"]
    with pytest.raises(InputError) as err:
        MC.build_inputs(setup, priors)
    assert str(err.value).startswith(f"{REPO / 'data/input-priors.yaml'}: riders.ganna: missing") and \
        "a prior for each parameter the card fixes" in str(err.value)


# ---------------------------------------------------------------- how a draw rides the plan


def _steady_speed_at(power_w, cda_m2=CDA_M2):
    return sopt.brentq(lambda v: 0.5 * RHO * cda_m2 * v**3 + CRR * (MASS_KG + BIKE_KG) * ph.G_MPS2 * v
                       - ETA * power_w, 0.1, 40.0)


def test_a_draw_rides_the_plan_to_its_own_tank_as_the_closed_form_says():
    """fastest-multiple: on a flat straight road a one-target plan is ridden at the power that
    empties the rider exactly at the line (harder, he empties and crawls home), L / v(P) = T(P),
    with v the cubic's steady speed and T the curve's time to exhaustion (the curve model
    drains 1/T(P) a second at powers held up to an hour). The rider starts at v(P), so the
    race is at one speed. 1e-3: the simulator's time error (2e-4) and the search's last step
    (1e-5 of the power), far below a watt's effect."""
    from ttpace.model.fatigue import curve_time_to_exhaustion_s

    p_star = sopt.brentq(lambda p: LENGTH_M / _steady_speed_at(p) - float(curve_time_to_exhaustion_s(
        np.array([p]), RIDER)[0]), RIDER["cp_w"], RIDER["pmax_w"] - 1)
    card = RiderCard(Path("synthetic.yaml"), "synthetic", MASS_KG, BIKE_KG, CDA_M2, crr=CRR)
    params = ModelParams(physics="realistic", air_density_kgpm3=RHO, start_speed_mps=_steady_speed_at(p_star))
    segments = pd.DataFrame({"segment_id": [1], "start_m": [0.0], "end_m": [LENGTH_M]})
    setup = MC.RaceSetup("synthetic", None, flat_course(), segments, card, None, RIDER, params)
    _, inputs = closed_form_setup(0.0)
    plan_w = np.array([RIDER["cp_w"]])  # the lasting multiple lies in its bracket, 0.7 to 1.4
    times, _, multiples = MC.race_draws(setup, pd.DataFrame([MC.nominal_values(inputs)]), plan_w, RIDER["cp_w"])
    assert multiples[0] * plan_w[0] == pytest.approx(p_star, rel=1e-3)
    assert times[0] == pytest.approx(LENGTH_M / _steady_speed_at(p_star), rel=1e-3)


def test_a_draw_with_less_w_prime_rides_below_the_cp_scaled_plan_and_is_faster():
    """The issue's case: a draw of the same CP and less W' (a low 4-min point). Scaled by CP it
    rides the nominal plan as it is, runs dry before the line and crawls home at the exhausted
    power; the fastest multiple is below 1 and faster, and no multiple of a brute-force grid
    (0.001 apart) is faster than it by more than 0.01 s (the time is flat at its best, and the
    search's last step is 1e-5)."""
    from ttpace.model.race_model import RaceModel
    from ttpace.planning.pacing_rules import even_pacing

    card = RiderCard(Path("synthetic.yaml"), "synthetic", MASS_KG, BIKE_KG, CDA_M2, crr=CRR)
    params = ModelParams(physics="realistic", air_density_kgpm3=RHO, start_speed_mps=_steady_speed_at(420.0))
    segments = pd.DataFrame({"segment_id": [1], "start_m": [0.0], "end_m": [LENGTH_M]})
    nominal = RaceModel(flat_course(), segments, RIDER, params, card)
    even_w, _ = even_pacing(nominal)
    weak = RaceModel(flat_course(), segments, {**RIDER, "w_prime_j": 0.6 * RIDER["w_prime_j"]}, params, card)
    plan = np.array([even_w])
    m, time_s = MC.fastest_multiple(weak, plan)
    as_is = weak.simulate(plan[None, :])
    assert time_s == weak.simulate(m * plan[None, :]).finish_time_s[0]  # the search's own race of it
    assert as_is.min_energy[0] == 0.0 and m < 1.0 and time_s < as_is.finish_time_s[0]
    grid = np.arange(0.9, 1.1, 0.001)
    assert time_s <= weak.simulate(grid[:, None] * plan[None, :]).finish_time_s.min() + 0.01
    # The nominal rider on his own even pacing (the highest power that lasts): the multiple is 1.
    assert MC.fastest_multiple(nominal, plan)[0] == pytest.approx(1.0, abs=1e-3)
