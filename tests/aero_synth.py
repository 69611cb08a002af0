"""Synthetic rides with a known CdA and C_rr, for the aero tests: ridden by a force balance
integrated here (not by the energy balance ttpace.analysis.aero inverts), with a head
unit's noise, and written as FIT files.

The rider follows Chung's protocol: out-and-backs (or laps) on a rolling road at two or
more powers, no braking (the rider stops pedalling before each turn and coasts up the
rise to it, as one does at a turnaround with a roundabout).
"""

from __future__ import annotations

import math
from datetime import datetime, timedelta, timezone

import numpy as np
import pandas as pd

from ttpace.model import physics as ph
from ttpace.params.model_params import ModelParams

START = datetime(2024, 5, 1, 6, tzinfo=timezone.utc)
MASS_KG, BIKE_KG = 72.0, 8.0
#: The simulator's wheel convention, as ttpace.model.physics.resolve takes it: 0.14 kg m² for both wheels.
WHEEL_INERTIA_KGM2 = 0.14
ETA = 0.976  # the realistic profile's drivetrain efficiency, which aero assumes
LAT0, LON0 = 45.0, 7.0
#: Length of the out-and-back road [m] and radius of the turn at either end [m].
ROAD_M, TURN_R_M = 3000.0, 12.0
#: Coast this far before each turn [m]: no braking anywhere, so the power balance holds throughout.
COAST_M = 150.0


def road_elevation_m(x_m):
    """Rolling road, 0-3 km: two hills of some 6 m and a rise of 4 m to each end (slows the rider
    for the turn); grades under 3 %."""
    x = np.asarray(x_m, float)
    ends = 4.0 * (np.exp(-((x - 0.0) / 250.0) ** 2) + np.exp(-((x - ROAD_M) / 250.0) ** 2))
    return 200.0 + 6.0 * np.sin(2 * np.pi * x / 1500.0) ** 2 + 2.0 * np.sin(2 * np.pi * x / 700.0) + ends


def _out_and_back_geometry(s_m):
    """Elevation, east and north [m] of arc length s on one out-and-back."""
    half = ROAD_M + math.pi * TURN_R_M
    s = s_m % (2 * half)
    if s < ROAD_M:
        return float(road_elevation_m(s)), 0.0, s
    if s < half:  # the turn at the far end, a half circle
        a = (s - ROAD_M) / TURN_R_M
        return float(road_elevation_m(ROAD_M)), TURN_R_M * (1 - math.cos(a)), ROAD_M + TURN_R_M * math.sin(a)
    if s < half + ROAD_M:
        x = ROAD_M - (s - half)
        return float(road_elevation_m(x)), 2 * TURN_R_M, x
    a = (s - half - ROAD_M) / TURN_R_M
    return float(road_elevation_m(0.0)), TURN_R_M * (1 + math.cos(a)), -TURN_R_M * math.sin(a)


LOOP_M = 4000.0


def _loop_geometry(s_m):
    """A circular loop of 4 km over two hills of some 8 m (grades under 2 %): elevation, east, north [m]."""
    s = s_m % LOOP_M
    r = LOOP_M / (2 * math.pi)
    a = s / r
    h = 200.0 + 8.0 * math.sin(a) ** 2 + 2.0 * math.sin(5 * a)
    return h, r * math.sin(a), r * (1 - math.cos(a))


def _ou(rng, n, dt_s, sd, tau_s):
    """Ornstein-Uhlenbeck series: a noise correlated over tau_s with stationary sd."""
    phi = math.exp(-dt_s / tau_s)
    e = rng.standard_normal(n) * sd * math.sqrt(1 - phi * phi)
    out = np.empty(n)
    x = sd * rng.standard_normal()
    for i in range(n):
        x = phi * x + e[i]
        out[i] = x
    return out


#: One out-and-back (or lap) at each: speeds of some 7 to 13 m/s, which is what tells C_rr
#: (the same at every speed) from CdA (growing as v²); Chung asks for widely different speeds.
POWERS_W = (120.0, 380.0, 160.0, 340.0, 200.0, 300.0, 140.0, 360.0)


def simulate(seed, cda_m2=0.25, crr=0.004, powers_w=POWERS_W, kind="out-and-back", mean_wind_mps=None,
             dt_s=0.2, noise=1.0, gust_sd_mps=0.25):
    """1 Hz recorded ride (DataFrame) of a rider with ``cda_m2`` and ``crr`` on the protocol.

    Each power is one out-and-back (or one lap). Noise, per second unless said: the rider's
    own power varies (sd 6 %, over some 5 s); the power meter reads it with sd 1.5 % white
    and a slow 0.5 % wander (over 10 min), whole watts; speed from a wheel sensor, sd 0.05 m/s,
    mm/s resolution; barometric altitude sd 0.2 m white plus a drift that wanders by about
    1 m over 20 min, stored at 0.2 m; GPS positions sd 3 m. Wind: a steady wind up to 1 m/s
    from any direction (a calm morning, as the protocol asks) plus gusts of sd 0.25 m/s over
    some 20 s (turbulence of some 20-30 % of such a wind near the ground). Air: 10-25 °C
    (recorded, as head units do) and 30-80 % humidity (not recorded). ``noise`` scales all
    of it but the gusts (``gust_sd_mps``); 0 gives the ride as ridden.
    """
    rng = np.random.default_rng(seed)
    params = ModelParams()
    inertial = MASS_KG + BIKE_KG + WHEEL_INERTIA_KGM2 / params.wheel_radius_m**2
    m = MASS_KG + BIKE_KG
    g = ph.G_MPS2
    temp_c = rng.uniform(10, 25)
    rh = rng.uniform(0.3, 0.8)
    wind = rng.uniform(0, 1.0) * noise if mean_wind_mps is None else mean_wind_mps
    wind_from = rng.uniform(0, 360)
    geometry = _out_and_back_geometry if kind == "out-and-back" else _loop_geometry
    circuit_m = 2 * (ROAD_M + math.pi * TURN_R_M) if kind == "out-and-back" else LOOP_M
    total_m = circuit_m * len(powers_w)
    n_max = int(3 * total_m / 5.0 / dt_s)
    gust = _ou(rng, n_max // 10 + 2, 1.0, gust_sd_mps, 20.0)
    effort = _ou(rng, n_max // 10 + 2, 1.0, 0.06, 5.0)
    rows = []
    s, v, t = 0.0, 3.0, 0.0
    i = 0
    while s < total_m:
        h, east, north = geometry(s)
        h2, east2, north2 = geometry(s + 0.5)
        heading = math.degrees(math.atan2(east2 - east, north2 - north))
        grade = (h2 - h) / 0.5
        lap = min(int(s // circuit_m), len(powers_w) - 1)
        s_in = s % circuit_m
        coasting = kind == "out-and-back" and (ROAD_M - COAST_M < s_in < ROAD_M or s_in > circuit_m - COAST_M)
        sec = int(t)
        p_true = 0.0 if coasting else powers_w[lap] * (1 + effort[sec])
        tail = float(ph.wind_along_mps(heading, wind, wind_from)) + gust[sec]
        rho = float(ph.air_density_kgpm3(h, temp_c, params.pressure_hpa, rh))
        va = v - tail
        force = ETA * p_true / max(v, 0.5) - 0.5 * rho * cda_m2 * va * abs(va) \
            - crr * m * g * math.cos(math.atan(grade)) - m * g * math.sin(math.atan(grade))
        if i % int(round(1 / dt_s)) == 0:
            rows.append((t, v, p_true, h, east, north))
        v = max(v + force / inertial * dt_s, 0.5)
        s += v * dt_s
        t += dt_s
        i += 1
    rec = pd.DataFrame(rows, columns=["time_s", "v_true", "p_true", "h_true", "east_m", "north_m"])
    rec["time_s"] = np.round(rec["time_s"])
    n = len(rec)
    wander = _ou(rng, n, 1.0, 0.005 * noise, 600.0)
    power = rec["p_true"] * (1 + 0.015 * noise * rng.standard_normal(n) + wander)
    drift = np.cumsum(rng.standard_normal(n)) * (noise / math.sqrt(1200.0))
    elev = rec["h_true"] + 0.2 * noise * rng.standard_normal(n) + drift
    east = rec["east_m"] + 3.0 * noise * rng.standard_normal(n)
    north = rec["north_m"] + 3.0 * noise * rng.standard_normal(n)
    ride = pd.DataFrame({
        "time_s": rec["time_s"], "power_w": np.round(np.maximum(power, 0.0)),
        "speed_mps": np.round(np.maximum(rec["v_true"] + 0.05 * noise * rng.standard_normal(n), 0.0), 3),
        "elevation_m": np.round(elev / 0.2) * 0.2,
        "lat_deg": LAT0 + north / 111_195.0, "lon_deg": LON0 + east / (111_195.0 * math.cos(math.radians(LAT0))),
        "temperature_c": np.round(temp_c + 0.3 * rng.standard_normal(n)),
    })
    # The wind blows toward (east, north) = -(sin, cos) of where it comes from.
    toward = -wind * np.array([math.sin(math.radians(wind_from)), math.cos(math.radians(wind_from))])
    ride.attrs["truth"] = {"cda_m2": cda_m2, "crr": crr, "wind_toward_en_mps": toward, "temperature_c": temp_c,
                           "relative_humidity": rh}
    return ride


def write_fit(path, ride, fields=("power", "speed", "altitude", "temperature", "position")):
    """The ride as a head unit's FIT activity (records only), with the fields named."""
    from garmin_fit_sdk import Encoder, Profile

    enc = Encoder()
    enc.write_mesg({"mesg_num": Profile["mesg_num"]["FILE_ID"], "type": "activity",
                    "manufacturer": "development", "product": 0, "time_created": START})
    for row in ride.itertuples():
        rec = {"mesg_num": Profile["mesg_num"]["RECORD"], "timestamp": START + timedelta(seconds=row.time_s)}
        if "position" in fields:
            rec["position_lat"] = int(round(row.lat_deg * 2**31 / 180))
            rec["position_long"] = int(round(row.lon_deg * 2**31 / 180))
        if "power" in fields:
            rec["power"] = int(row.power_w)
        if "speed" in fields:
            rec["speed"] = float(row.speed_mps)
        if "altitude" in fields:
            rec["altitude"] = float(row.elevation_m)
        if "temperature" in fields and hasattr(row, "temperature_c"):
            rec["temperature"] = int(row.temperature_c)
        enc.write_mesg(rec)
    path.write_bytes(enc.close())
    return path


def card(path):
    path.write_text(f"name: Synthetic\nmass_kg: {MASS_KG}\nbike_mass_kg: {BIKE_KG}\n")
    return path
