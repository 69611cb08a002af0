"""CdA and C_rr from a ride: the virtual elevation method (Chung 2003), on Chung's protocol.

Over each interval of a ride the work of the rider goes into kinetic energy,
height, rolling resistance and air drag. Solved for the height gained,

    m g Δh = η P̄ Δt − ½ M (v₁² − v₀²) − C_rr m g Δs − ½ ρ CdA v̄_a |v̄_a| Δs,

with ``M = m + I/r²`` the inertial mass (the wheels spin up with the bike: the
simulator's convention, ``ResolvedPhysics.inertial_mass_kg``), ``Δs = v̄ Δt`` the road
distance, ``v̄`` and ``P̄`` the interval's mean speed and power, ``v̄_a = v̄ − w`` the air
speed with ``w`` the tailwind along the road, and ``cos θ ≈ 1`` in the rolling term
(under 0.2 % at 6 %). Summed, it gives a *virtual* elevation profile for any (CdA, C_rr).
Source: R. Chung, "Estimating CdA with a power meter" (2003), the method behind Golden
Cheetah's Aerolab.

Chung's protocol: the stretch must be laps or out-and-backs (found from the positions,
:mod:`ttpace.analysis.aero_circuits`), where the rider comes back to the same place and
so the same height, ridden at different speeds (C_rr is the same at every speed, drag
grows as v²); a ride that never comes back is refused. The virtual profile is linear in
CdA, C_rr and a steady wind (linearised, refitted), and the fit is linear least squares
of the height gained over one-minute windows (:func:`_design`). The errors of the
balance are serially correlated (gusts, altimeter drift, a power meter's wander), so the
error bars come from a moving-block bootstrap (:func:`block_bootstrap`), not the
least-squares covariance, which was 30-60 times too small on real rides. Where the
stretch cannot tell C_rr from CdA (the bootstrap's C_rr spread wider than the prior's),
C_rr is bounded by the prior :data:`CRR_PRIOR_MEAN` ± :data:`CRR_PRIOR_SD` and CdA
follows; ``--crr`` fixes it instead.

Across a recording gap (longer than :data:`ttpace.inputs.mmp.MAX_FILLED_GAP_S`) or an interval
without a power, speed or elevation reading, nothing is known of the work done: the
virtual profile takes the recorded change there and is fitted only elsewhere.
Mass, wheel inertia and drivetrain efficiency come from the rider card and the
``realistic`` physics profile (:func:`ttpace.model.physics.resolve`); air density from
the recorded elevation, the ride's temperature and humidity where recorded, else the
planning defaults (20 °C, 50 %).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ttpace.analysis.aero_circuits import find_circuits
from ttpace.base.errors import InputError
from ttpace.base.geo import local_enu_m
from ttpace.inputs.mmp import MAX_FILLED_GAP_S, MAX_PLAUSIBLE_POWER_W, read_ride
from ttpace.inputs.rider import read_card
from ttpace.model import physics as ph
from ttpace.params.model_params import ModelParams, check_field

log = logging.getLogger(__name__)

#: Highest C_rr taken as a road tyre's on asphalt [-] (road tyres about 0.003-0.008; 0.01
#: to 0.02 is gravel, as the card's range says): a fit above it is warned of.
PLAUSIBLE_ROAD_CRR = 0.012
#: Relative standard error of CdA above which the stretch did not measure it: a CdA 25 % off
#: moves a time-trial prediction by some 8 % (the time goes about as CdA^(1/3)), more than the
#: spread of the priors the validation draws it from.
POORLY_DETERMINED_CDA_FRACTION = 0.25
#: Readings missing at either end of the stretch asked for, beyond which the stretch fitted is
#: said (a timer stop, or --to-s past the ride's end) [s].
STRETCH_SHORTFALL_S = 30.0
#: Elevation rmse [m] above which the virtual elevation does not follow the recorded one: a
#: head unit's barometric altitude drifts by some 1-3 m over a ride, and laps the power balance
#: explains follow it to within that (the synthetic protocol rides of the tests, with drift,
#: gusts and a power meter's wander: 1.6 m on average); 11-45 m (the real whole rides, with
#: stops and braked descents) means energy lost that the power meter did not see.
POOR_FIT_RMSE_M = 5.0
#: Prior on C_rr where the stretch cannot measure it [-]. An assumption, with its reasoning:
#: road tyres on a drum measure 0.002-0.004 (the model's 0.0025 is such a drum figure), and
#: real asphalt adds some 30 % and more on rough chip seal (the issue: 0.0032 for the drum's
#: 0.0025); a road tyre on ordinary asphalt is therefore put at 0.0045, and its sd 0.0012
#: puts 0.0021-0.0069 within two sd: a good time-trial tyre on smooth tarmac to a training
#: tyre on rough road. No measured distribution of road C_rr was found to take it from.
CRR_PRIOR_MEAN = 0.0045
CRR_PRIOR_SD = 0.0012
CRR_PRIOR_SOURCE = ("assumption: road tyres on asphalt, drum figures 0.002-0.004 raised for real roads; "
                    "0.0021-0.0069 within two sd")
#: Length of the bootstrap's blocks [s]: longer than the errors stay correlated (gusts of
#: some 10-60 s, a power meter's wander and the altimeter's drift over minutes) and than a
#: hill, so a block holds a climb with its descent; short enough that a 40-minute ride
#: still has 8 of them to draw. The coverage of the error bars over 50 synthetic rides
#: (tests/test_aero_protocol.py) is the check of this choice.
BLOCK_S = 300.0
#: Window of the least squares [intervals, 1 s each on a head unit]: see :func:`_design`.
WINDOW_N = 60
#: Bootstrap replicates: the sd from 400 is within some 3.5 % of its limit (1/sqrt(2 n)).
N_BOOTSTRAP = 400


def _intervals(time_s, speed_mps, power_w, elevation_m, air_density_kgpm3, tailwind_mps):
    """The readings as arrays, and per interval between them (trapezoids): its duration [s], road
    distance [m], air speed along the road [m/s] and mean air density [kg/m³]."""
    t, v, p, h = (np.asarray(x, float) for x in (time_s, speed_mps, power_w, elevation_m))
    rho = np.broadcast_to(np.asarray(air_density_kgpm3, float), t.shape)
    tail = np.broadcast_to(np.asarray(tailwind_mps, float), t.shape)
    dt = np.diff(t)
    v_mid = 0.5 * (v[1:] + v[:-1])
    ds = v_mid * dt
    va = v_mid - 0.5 * (tail[1:] + tail[:-1])
    return t, v, p, h, dt, ds, va, 0.5 * (rho[1:] + rho[:-1])


def virtual_elevation_m(time_s, speed_mps, power_w, elevation_m, cda_m2, crr, mass_kg, drivetrain_efficiency,
                        air_density_kgpm3, tailwind_mps=0.0, valid=None, g_mps2=ph.G_MPS2,
                        inertial_mass_kg=None):
    """Elevation the power balance implies at every reading [m] (Chung 2003).

    Starts at the first recorded elevation; across intervals that are not ``valid`` it
    takes the recorded change.

    Parameters
    ----------
    time_s, speed_mps, power_w, elevation_m : array (n,) [s], [m/s], [W], [m]
    cda_m2 : float [m²]
    crr : float [-]
    mass_kg : float [kg]  rider, bike and kit
    inertial_mass_kg : float [kg], optional  mass_kg plus the wheels' I/r² (default mass_kg)
    drivetrain_efficiency : float [-]
    air_density_kgpm3 : array (n,) or float [kg/m³]
    tailwind_mps : array (n,) or float [m/s]  wind along the direction of travel
    valid : bool array (n − 1,), optional  intervals where the balance holds
    """
    t, v, p, h, dt, ds, va, rho_mid = _intervals(time_s, speed_mps, power_w, elevation_m, air_density_kgpm3,
                                                 tailwind_mps)
    work = drivetrain_efficiency * 0.5 * (p[1:] + p[:-1]) * dt
    kinetic = 0.5 * (mass_kg if inertial_mass_kg is None else inertial_mass_kg) * (v[1:] ** 2 - v[:-1] ** 2)
    drag = 0.5 * rho_mid * cda_m2 * va * np.abs(va) * ds
    dh = (work - kinetic - crr * mass_kg * g_mps2 * ds - drag) / (mass_kg * g_mps2)
    if valid is not None:
        dh = np.where(valid, dh, np.diff(h))
    return h[0] + np.concatenate([[0.0], np.cumsum(dh)])


def ride_series(path, from_s=None, to_s=None, frame=None):
    """(time_s, speed_mps, power_w, elevation_m, data frame, valid) of a ride, for the method.

    ``frame``: the ride's readings already read (the columns of ``read_ride(path).data``),
    ``path`` then only names it. Refuses, in one line, a ride without power, speed (or
    distance) or elevation.
    """
    for option, value in (("--from-s", from_s), ("--to-s", to_s)):  # before the ride is read
        if value is not None and not value >= 0:  # also NaN
            raise InputError(option, f"{value:g}", "must be >= 0 s (seconds from the ride's start)")
    df = (read_ride(path).data if frame is None else frame).copy()
    df["time_s"] -= df["time_s"].iloc[0] if len(df) else 0.0  # seconds from the start of the ride
    if not np.isfinite(df["power_w"]).any():
        raise InputError(path, "", "the ride has no power readings; the virtual elevation method needs power")
    if not np.isfinite(df["speed_mps"]).any():
        dist_ok = np.isfinite(df["distance_m"]).sum() > 1
        if not dist_ok:
            raise InputError(path, "", "the ride has no speed or distance readings; the virtual elevation "
                             "method needs them")
        ok = np.isfinite(df["distance_m"])
        d = np.interp(df["time_s"], df["time_s"][ok], df["distance_m"][ok])
        df["speed_mps"] = np.gradient(d, df["time_s"]) if len(df) > 1 else 0.0
    if not np.isfinite(df["elevation_m"]).any():
        raise InputError(path, "", "the ride has no elevation readings; the virtual elevation method needs them")
    lo = df["time_s"].iloc[0] if from_s is None else from_s
    hi = df["time_s"].iloc[-1] if to_s is None else to_s
    if not hi > lo:
        raise InputError(path, "--from-s/--to-s", f"the segment must end after it starts ({lo:g} to {hi:g} s)")
    df = df[(df["time_s"] >= lo) & (df["time_s"] <= hi)].reset_index(drop=True)
    df.loc[df["power_w"] > MAX_PLAUSIBLE_POWER_W, "power_w"] = np.nan  # a glitch, as in the power curve
    ok = np.isfinite(df[["power_w", "speed_mps", "elevation_m"]]).all(axis=1).to_numpy()
    dt = np.diff(df["time_s"].to_numpy(float))
    valid = ok[1:] & ok[:-1] & (dt > 0) & (dt <= MAX_FILLED_GAP_S)
    if valid.sum() < 60:
        raise InputError(path, "", f"only {int(valid.sum())} s of the segment ({lo:g} to {hi:g} s) have power, "
                         "speed and elevation together; the method needs at least a minute")
    # Where a reading is missing the interval is not valid; the gap-filled values only keep arrays finite.
    filled = {c: df[c].interpolate(limit_direction="both").to_numpy(float)
              for c in ("power_w", "speed_mps", "elevation_m")}
    return (df["time_s"].to_numpy(float), filled["speed_mps"], filled["power_w"], filled["elevation_m"], df,
            valid)


def _air_density(df, h):
    """Air density at every reading [kg/m³], and what was assumed for it.

    The ride's own temperature (per reading) where the head unit recorded one, its relative
    humidity where recorded, else the planning defaults (ModelParams: 20 °C, 50 %): at 20 °C
    humidity 0 against 50 % moves ρ, and with it CdA, by 0.6 %.
    """
    defaults = ModelParams()
    assumed = {}
    columns = {"temperature_c": defaults.temperature_c, "relative_humidity": defaults.relative_humidity}
    values = {}
    for column, default in columns.items():
        rec = df[column].to_numpy(float) if column in df else np.full(len(df), np.nan)
        if np.isfinite(rec).any():
            values[column] = df[column].interpolate(limit_direction="both").to_numpy(float)
            assumed[column] = f"recorded (mean {np.nanmean(rec):.3g})"
        else:
            values[column] = np.full(len(df), default)
            assumed[column] = f"not recorded: {default:g}, the planning default"
    rho = ph.air_density_kgpm3(h, values["temperature_c"], defaults.pressure_hpa, values["relative_humidity"])
    return rho, assumed, float(np.mean(values["temperature_c"]))


def _headings_deg(df):
    """Direction of travel at every reading [deg from north], from positions smoothed over 5 s
    (a head unit's GPS scatters by metres, its readings 10-15 m apart: a raw bearing swings 20°)."""
    # A reading without a position keeps the last one seen (find_circuits has made sure there are some).
    pos = df[["lat_deg", "lon_deg"]].ffill().bfill()
    lat, lon = pos["lat_deg"].to_numpy(float), pos["lon_deg"].to_numpy(float)
    east, north, _ = local_enu_m(lat, lon, 0.0, lat[0], lon[0], 0.0)
    kernel = np.ones(5) / 5
    e = np.convolve(np.pad(east, 2, mode="edge"), kernel, mode="valid")
    n = np.convolve(np.pad(north, 2, mode="edge"), kernel, mode="valid")
    return np.degrees(np.arctan2(np.gradient(e), np.gradient(n)))


def energy_increments(t, v, p, h, rho, tail, valid, mass_kg, inertial_mass_kg, eta, g_mps2=ph.G_MPS2,
                      wind_axes=None):
    """Per interval, the columns of the (linear) virtual elevation balance [m].

    ``Δh_virtual − Δh_recorded = a − CdA · b − C_rr · c + Σ_k CdA δw_k · e_k``: ``a`` the work less
    the kinetic energy gained (inertial mass: the wheels spin up too) less the recorded change,
    ``b`` the drag work per m² of CdA at the air speed ``v − tail``, ``c`` the road distance
    (rolling work per unit C_rr, in metres of height), and ``e_k`` how the drag changes with a
    steady wind δw_k blowing toward the unit vector ``wind_axes[k]`` (east, north):
    ``∂(v_a|v_a|)/∂w = −2|v_a| (ŵ·heading)`` (linearised about ``tail``). Intervals not ``valid``
    are zero in all: the profile takes the recorded change there and they weigh nothing.
    """
    t, v, p, h, dt, ds, va, rho_mid = _intervals(t, v, p, h, rho, tail)
    mg = mass_kg * g_mps2
    a = (eta * 0.5 * (p[1:] + p[:-1]) * dt - 0.5 * inertial_mass_kg * (v[1:] ** 2 - v[:-1] ** 2)) / mg
    b = 0.5 * rho_mid * va * np.abs(va) * ds / mg
    cols = [a - np.diff(h), b, ds]
    for along in (wind_axes if wind_axes is not None else []):
        cols.append(rho_mid * np.abs(va) * ds / mg * along)
    cols = np.column_stack(cols)
    cols[~np.asarray(valid, bool)] = 0.0
    return cols


def _design(inc, crr_fixed, window_n=None):
    """(target, design) of the least squares over windows of ``window_n`` intervals.

    Each row is the gap of virtual to recorded elevation gained over one window (the
    cumulative profile's change across it): the errors that make the profile wander (gusts,
    power-meter wander, altimeter drift) add up within a window but not across windows, so
    rows are close to independent, unlike the profile's own points, where one gust's error
    is in every point after it and a least-squares fit of the profile weighs it thousands of
    times. Windows of a minute hold a hill, and average the altimeter's white noise (it
    enters each row twice, at its ends, not once per second).
    """
    window_n = WINDOW_N if window_n is None else window_n
    cum = np.vstack([np.zeros((1, inc.shape[1])), np.cumsum(inc, axis=0)])
    ends = np.unique(np.r_[np.arange(0, len(cum), window_n), len(cum) - 1])
    rows = np.diff(cum[ends], axis=0)
    target = rows[:, 0] - (0.0 if crr_fixed is None else crr_fixed * rows[:, 2])
    keep = [1] + ([2] if crr_fixed is None else []) + list(range(3, inc.shape[1]))
    return target, rows[:, keep]


def _solve(inc, crr_fixed=None):
    """(CdA, C_rr, −CdA·δw...) minimising the squared gap of virtual to recorded elevation.

    The profile is linear in all of them, so this is linear least squares of the cumulative
    sums over windows (:func:`_design`), solved exactly. Signs: the gap is
    ``target − design · θ`` with θ = (CdA, C_rr, −CdA δw...).
    """
    target, design = _design(inc, crr_fixed)
    theta = np.linalg.lstsq(design, target, rcond=None)[0]
    if crr_fixed is not None:
        theta = np.insert(theta, 1, crr_fixed)
    return theta


def _profile_gap_m(inc, theta):
    """Virtual minus recorded elevation at every reading [m], with the offset that centres it."""
    cum = np.vstack([np.zeros((1, inc.shape[1])), np.cumsum(inc, axis=0)])
    gap = cum[:, 0] - cum[:, 1:] @ theta
    return gap - gap.mean()


def block_bootstrap(inc, block_n, n_boot=N_BOOTSTRAP, crr_fixed=None, seed=0):
    """Parameters (as :func:`_solve`) of ``n_boot`` rides made of drawn stretches of ``block_n`` intervals.

    A moving-block bootstrap (Künsch 1989): the errors of the balance are serially correlated
    (gusts, the altimeter's drift, a power meter's slow wander), so resampling single seconds,
    or the least-squares covariance, would treat 3,000 correlated seconds as 3,000 independent
    ones and give error bars far too small. Blocks longer than the correlation keep it.
    """
    rng = np.random.default_rng(seed)
    n = len(inc)
    block_n = int(min(max(block_n, 1), n))
    k = -(-n // block_n)
    out = np.empty((n_boot, inc.shape[1] - 1))
    for i in range(n_boot):
        starts = rng.integers(0, n - block_n + 1, size=k)
        rows = (starts[:, None] + np.arange(block_n)).ravel()[:n]
        out[i] = _solve(inc[rows], crr_fixed)
    return out


def combine_with_crr_prior(theta, cov, crr_mean, crr_sd):
    """The data's parameters (C_rr second) and covariance, combined with a normal prior on C_rr alone.

    Product of the two normals (flat in the rest): where the data cannot tell C_rr from CdA
    (a long, thin ellipse) the prior fixes C_rr and CdA moves along the ellipse with it;
    where they can, the prior hardly moves either.
    """
    prior_precision = np.zeros_like(cov)
    prior_precision[1, 1] = 1.0 / crr_sd**2
    prior_mean = np.zeros(len(theta))
    prior_mean[1] = crr_mean
    precision = np.linalg.inv(cov) + prior_precision
    post_cov = np.linalg.inv(precision)
    return post_cov @ (np.linalg.solve(cov, theta) + prior_precision @ prior_mean), post_cov


def wind_axes(heading_deg, inc_weight):
    """Unit vectors (east, north) along which the headings ridden measure a steady wind.

    A wind along the road of an out-and-back is measured (it helps one way and hinders the
    other); across it, only the turns see it, and a component fitted from them would be noise:
    an axis is kept where the weighted headings' spread along it is over a tenth of the largest.
    """
    hd = np.radians(heading_deg)
    # The interval's direction as the mean of its ends' unit vectors: a mean of the angles
    # would make 179° and -179° (both south) north.
    unit = np.column_stack([np.sin(hd[1:]) + np.sin(hd[:-1]), np.cos(hd[1:]) + np.cos(hd[:-1])])
    unit /= np.maximum(np.hypot(unit[:, 0], unit[:, 1]), 1e-12)[:, None]
    u = unit * inc_weight[:, None]
    vals, vecs = np.linalg.eigh(u.T @ u)
    keep = vals > 0.1 * vals.max() if vals.max() > 0 else np.zeros(2, bool)
    return [vecs[:, k] for k in range(2) if keep[k]], unit


def _fit_wind(series, crr_fixed, iterations=4):
    """(increments, steady wind toward (east, north) [m/s]): the drag linearised about the wind
    found so far, refitted a few times (Gauss-Newton; the wind changes by mm/s after 3)."""
    t, v, p, h, rho, valid, mass, inertial, eta, heading = series
    w_en = np.zeros(2)
    base = energy_increments(t, v, p, h, rho, np.zeros(t.size), valid, mass, inertial, eta)
    axes, unit = wind_axes(heading, np.abs(base[:, 2]))
    unit_r = np.column_stack([np.sin(np.radians(heading)), np.cos(np.radians(heading))])
    along = [unit @ ax for ax in axes]
    for _ in range(iterations):
        inc = energy_increments(t, v, p, h, rho, unit_r @ w_en, valid, mass, inertial, eta, wind_axes=along)
        theta = _solve(inc, crr_fixed)
        if not theta[0] > 0:  # no drag measured: no wind to find either
            break
        for k, ax in enumerate(axes):
            w_en = w_en - ax * theta[2 + k] / theta[0]  # θ_k = −CdA δw_k
    return inc, w_en


def _estimate(inc, block_n, crr_fixed):
    """(θ, cov, crr_from): the data's estimate, its bootstrap covariance, and the prior
    applied where the data do not measure C_rr."""
    theta = _solve(inc, crr_fixed)
    boot = block_bootstrap(inc, block_n, crr_fixed=crr_fixed)
    cov = np.atleast_2d(np.cov(boot.T))
    if crr_fixed is not None:
        return theta, cov, "fixed (--crr)"
    if np.sqrt(cov[1, 1]) < CRR_PRIOR_SD:
        return theta, cov, "data"
    post, cov = combine_with_crr_prior(theta, cov, CRR_PRIOR_MEAN, CRR_PRIOR_SD)
    return post, cov, "prior"


def _stretch(path, df, t, valid):
    """Readings from the first pass at the stretch's start to the last return, and the circuits."""
    circuits = find_circuits(path, df["lat_deg"].to_numpy(float), df["lon_deg"].to_numpy(float))
    lo, hi = circuits.bounds[0], circuits.bounds[-1]
    if valid[lo:hi].sum() < 60:
        raise InputError(path, "", f"only {int(valid[lo:hi].sum())} s of the circuits ({t[lo]:g} to {t[hi]:g} s) "
                         "have power, speed and elevation together; the method needs at least a minute")
    return lo, hi, circuits


def fit_aero(path, card_path, from_s=None, to_s=None, wind_speed_mps=0.0, wind_from_deg=None,
             params: ModelParams | None = None, crr=None, frame=None) -> dict:
    """CdA and C_rr of a ride's laps or out-and-backs (Chung's protocol), with bootstrap error bars.

    Returns ``cda_m2, crr``, their ``_stderr`` (one standard deviation, from the block
    bootstrap, and the C_rr prior where it was used), ``crr_from`` (data, prior or fixed),
    ``rmse_elevation_m``, the circuits, the segment used, what was assumed, and the two
    profiles (for the figure).
    """
    check_field("wind_speed_mps", wind_speed_mps, "--wind-speed-mps")
    if wind_speed_mps and wind_from_deg is None:
        # A wind with no direction was taken from the north: CdA 0.050, the fit's bound (a coach's run).
        raise InputError("--wind-from-deg", "", f"needed with --wind-speed-mps {wind_speed_mps:g}: the direction the "
                         "wind blows from, degrees clockwise from north")
    wind_from_deg = 0.0 if wind_from_deg is None else wind_from_deg
    check_field("wind_from_deg", wind_from_deg, "--wind-from-deg")
    if crr is not None:
        check_field("crr", crr, "--crr")
    card = read_card(card_path, need_cda=False)  # the CdA is what is measured here
    phys = ph.resolve(params or ModelParams(), card)
    t, v, p, h, df, valid = ride_series(path, from_s, to_s, frame)
    asked = (t[0] if from_s is None else from_s, t[-1] if to_s is None else to_s)
    lo, hi, circuits = _stretch(path, df, t, valid)
    keep = slice(lo, hi + 1)
    t, v, p, h, valid = t[keep], v[keep], p[keep], h[keep], valid[lo:hi]
    df = df.iloc[keep].reset_index(drop=True)
    rho, air_assumed, temperature_c = _air_density(df, h)
    heading = _headings_deg(df)
    mass, inertial, eta = phys.moving_mass_kg, phys.inertial_mass_kg, phys.drivetrain_efficiency
    if wind_speed_mps:  # the wind given is taken as it is
        tail = ph.wind_along_mps(heading, wind_speed_mps, wind_from_deg)
        inc = energy_increments(t, v, p, h, rho, tail, valid, mass, inertial, eta)
        wind_en = None
    else:  # a steady wind is fitted: on an out-and-back it would otherwise bend the profile by metres
        inc, wind_en = _fit_wind((t, v, p, h, rho, valid, mass, inertial, eta, heading), crr)
    block_n = max(1, int(round(BLOCK_S / max(np.median(np.diff(t)), 1e-9))))
    theta, cov, crr_from = _estimate(inc, block_n, crr)
    cda, crr_fit = float(theta[0]), float(theta[1])
    ve = h + _profile_gap_m(inc, theta)
    cda_se = float(np.sqrt(cov[0, 0]))
    crr_se = float(np.sqrt(cov[1, 1])) if crr is None else 0.0
    rmse_m = float(np.sqrt(np.mean((ve - h) ** 2)))
    _warn(path, asked, t, cda, cda_se, crr_fit, crr_from, rmse_m)
    b = circuits.bounds
    return {
        "cda_m2": float(cda), "cda_m2_stderr": cda_se, "crr": float(crr_fit), "crr_stderr": crr_se,
        "crr_from": crr_from, "cda_crr_correlation": float(cov[0, 1] / np.sqrt(cov[0, 0] * cov[1, 1]))
        if crr is None else None, "fitted_wind": _wind_report(wind_en),
        "rmse_elevation_m": rmse_m, "n_points": int(t.size), "n_intervals_used": int(valid.sum()),
        "circuits": [{"kind": k, "from_s": float(t[i - b[0]]),
                      "to_s": float(t[j - b[0]]),
                      "closure_m": float((ve[j - b[0]] - h[j - b[0]]) - (ve[i - b[0]] - h[i - b[0]]))}
                     for k, i, j in zip(circuits.kinds, b[:-1], b[1:])],
        "protocol": circuits.describe(),
        "segment": {"from_s": float(t[0]), "to_s": float(t[-1]), "distance_m": float(np.sum(inc[:, 2]))},
        "assumed": {"mass_kg": mass, "inertial_mass_kg": inertial, "drivetrain_efficiency": eta,
                    "temperature_c": temperature_c, **{f"{k}_source": s for k, s in air_assumed.items()},
                    "mean_air_density_kgpm3": float(np.mean(rho)), "wind_speed_mps": float(wind_speed_mps),
                    "wind_from_deg": float(wind_from_deg), "bootstrap_block_s": BLOCK_S,
                    "crr_prior": {"mean": CRR_PRIOR_MEAN, "sd": CRR_PRIOR_SD, "source": CRR_PRIOR_SOURCE}},
        "ride_file": str(path), "rider_card": str(card_path),
        "profile": {"time_s": t, "elevation_m": h, "virtual_elevation_m": ve},
    }


def _wind_report(wind_en):
    """The steady wind fitted, as speed and the direction it blows from (None: the wind was given)."""
    if wind_en is None:
        return None
    speed = float(np.hypot(*wind_en))
    # Only along the axes the headings measure it (an out-and-back: along its road only).
    return {"speed_mps": speed, "from_deg": float(np.degrees(np.arctan2(-wind_en[0], -wind_en[1])) % 360.0)}


def _warn(path, asked, t, cda, cda_se, crr_fit, crr_from, rmse_m):
    """What the numbers alone do not say: a stretch cut short, a C_rr or CdA not to copy."""
    if t[0] - asked[0] > STRETCH_SHORTFALL_S or asked[1] - t[-1] > STRETCH_SHORTFALL_S:
        log.warning("%s: the stretch asked for is %g-%g s, but its laps or out-and-backs with readings run from %g "
                    "to %g s only (a timer stop, --to-s past the ride's end, or road before the first pass at the "
                    "start), and the fit is of those", path, asked[0], asked[1], t[0], t[-1])
    if crr_from == "prior":
        log.warning("%s: this stretch cannot tell C_rr from CdA (its own C_rr spread is wider than the prior's); "
                    "C_rr is bounded by the prior (%.4f ± %.4f, %s), and CdA with it: ride laps or out-and-backs "
                    "at two or more speeds to measure both", path,
                    CRR_PRIOR_MEAN, CRR_PRIOR_SD, CRR_PRIOR_SOURCE)
    elif crr_from == "data" and crr_fit > PLAUSIBLE_ROAD_CRR:
        # Braking and freewheeling into stops look like rolling resistance to the method (energy
        # lost that the power meter did not see): the usual cause on a ride of ordinary roads.
        log.warning("%s: C_rr %.4f is above %.3f, more than road tyres lose on asphalt: the stretch likely has "
                    "braking, stops or drafting; choose one of steady riding (--from-s/--to-s) before "
                    "copying CdA or C_rr into the card", path, crr_fit, PLAUSIBLE_ROAD_CRR)
    if cda_se > POORLY_DETERMINED_CDA_FRACTION * abs(cda):
        log.warning("%s: CdA %.3f m² is not determined by this stretch (standard error %.3f m², over %.0f %% of it): "
                    "do not copy it into a card; choose a longer stretch of steady riding without braking",
                    path, cda, cda_se, POORLY_DETERMINED_CDA_FRACTION * 100)
    if rmse_m > POOR_FIT_RMSE_M:
        log.warning("%s: the virtual elevation misses the recorded one by %.1f m rms (over %.0f m): the power "
                    "balance does not explain this stretch (braking, stops, drafting, wind?); do not copy CdA or "
                    "C_rr into a card, choose a stretch of steady riding (--from-s/--to-s)", path, rmse_m,
                    POOR_FIT_RMSE_M)


def describe(result: dict, as_json=False) -> str:
    """The result as one JSON object (without the profiles) or one line of text."""
    import json

    out = {k: v for k, v in result.items() if k != "profile"}
    if as_json:
        return json.dumps(out, indent=2)
    source = {"data": "", "prior": ", bounded by the prior"}.get(out["crr_from"], ", fixed")
    return (f"CdA {out['cda_m2']:.4f} m² (± {out['cda_m2_stderr']:.4f}), C_rr {out['crr']:.5f} "
            f"(± {out['crr_stderr']:.5f}{source}) on {out['protocol']}, elevation rmse "
            f"{out['rmse_elevation_m']:.2f} m over {out['n_points']} readings, "
            f"{out['segment']['from_s']:g}-{out['segment']['to_s']:g} s")


def virtual_elevation_figure(result: dict, title: str = ""):
    """Virtual against recorded elevation over the segment used."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    prof = result["profile"]
    fig, (ax, axr) = plt.subplots(2, 1, figsize=(9, 6), sharex=True, height_ratios=[3, 1])
    minutes = prof["time_s"] / 60
    ax.plot(minutes, prof["elevation_m"], color="0.4", lw=1.2, label="recorded")
    ax.plot(minutes, prof["virtual_elevation_m"], color="C3", lw=1.0,
            label=f"virtual: CdA {result['cda_m2']:.3f} m², C_rr {result['crr']:.4f}")
    ax.set_ylabel("elevation [m]")
    ax.legend()
    ax.set_title(title or f"virtual elevation (Chung 2003): {Path(result['ride_file']).name}")
    axr.plot(minutes, prof["virtual_elevation_m"] - prof["elevation_m"], color="C0", lw=0.8)
    axr.set(xlabel="time [min]", ylabel="virtual − recorded [m]")
    axr.axhline(0, color="0.6", lw=0.6)
    return fig
