# ttpace pipeline configuration: the science of a run. Every key is described, with
# its default, in workflow/schemas/config.schema.yaml; an unknown key is an error.

# Folders searched for courses (NAME.gpx, NAME.profile.csv). Dropping a file in one
# of them adds that race.
tracks_dirs: [data/tracks]
riders_dir: data/riders
# Narrow the run; empty means every course / rider found.
courses: []
riders: []
weathers: []

course:
  grid_step_m: 10
  slope_k: 5
  radius_points: 7
  path_smoothing_m: 20
  min_segment_length_m: 800
  gap_warning_m: 500
  spike_warning_grade: 0.35

model:
  physics: realistic
  fatigue: curve
  overrides: {}

# Wind: speed at 10 m and the direction it blows FROM (meteorological). The paper's
# "northward wind" blows toward the north, i.e. from the south (180 deg). Optional
# race-day air per scenario: temperature_c, pressure_hpa (sea level), relative_humidity
# (defaults 20 C, 1013.25 hPa, 0.5). Or a forecast file (Open-Meteo's JSON, or the forecast
# CSV) and the start (ISO 8601 with its offset): the rider meets its control member's wind,
# air and rain where and when he passes (a scenario with a forecast sets no wind, air or
# rain of its own); `courses` limits a scenario to the courses it is for. sample-forecast
# is SYNTHETIC (scripts/make_sample_forecast.py), for the demo hilly loop only.
weather:
  calm: {wind_speed_mps: 0, wind_from_deg: 0, rain: false}
  wind-toward-north-10: {wind_speed_mps: 10, wind_from_deg: 180, rain: false}
  wind-toward-east-10: {wind_speed_mps: 10, wind_from_deg: 270, rain: false}
  rain: {wind_speed_mps: 0, wind_from_deg: 0, rain: true}
  sample-forecast: {forecast: data/forecasts/demo-hilly-loop.sample.json, start: "2026-06-14T14:00+02:00",
                    courses: [demo-hilly-loop]}

optimizer:
  method: best
  seed: 2229048
  laps: same
  levels: {count: 10, low_cp_fraction: 0.8, high_cp_fraction: 1.35, power_w: null}
  tree: {n: 1000, k: 10}
  # Neighbouring targets within the head unit's band (the FIT workout's +-3 percent) merged while
  # the merged plan, raced by the simulator, loses at most max_cost_s [s] (the plan's JSON says it).
  targets: {merge: true, band_fraction: 0.03, max_cost_s: 1.0}

# The continuous bound (`ttpace bound`): the least time over every power profile, by direct
# collocation (CasADi + IPOPT), once per plan of the courses and weathers named (each such
# plan records its gap to it). grid_m: intervals of about 100 m, corners on their 10 m cells;
# null: one interval a 10 m grid cell. The race-plan weather only: a bound takes 20-45 s on a
# demo course alone, 72 of them (every weather, both models) added 25-50 min to this run;
# weathers: null bounds every plan, a list those weathers' plans.
# study: the report's measure of what the discrete problem leaves on the road (the DP alone
# at nested numbers of levels, any power a segment on nested equal segmentations, each against
# the race's bound; README, "The continuous bound").
bound:
  grid_m: 100.0
  tol: 1.0e-8
  max_iter: 3000
  courses: null
  weathers: race-plan
  study: {rider: ganna, course: demo-hilly-loop, segment_counts: [5, 10, 20, 40, 80], level_counts: [3, 5, 9, 17]}

# The paper's analyses (wind grid, random winds, rain, missed targets, strategies,
# convergence) are reproduced with the paper's fatigue model; race plans, head-unit
# files and validation use model.fatigue above.
studies:
  seed: 2229048
  fatigue: paper
  wind_grid: {speeds_mps: [0, 2.5, 5, 7.5, 10], directions: 16}
  random_winds: 10000
  missed_targets: {races: 1000, sd_fraction: 0.02, stretch_m: null}
  convergence:
    rider: ganna
    course: tokyo2020-men-itt
    fallback_course: demo-hilly-loop
    n: [100, 300, 1000, 3000]
    repeats: 3

report:
  race_plan_weather: calm
  # A map on OpenStreetMap tiles on each plan's HTML page, fetched by the browser (online
  # only); false: the page is one file that sends no request.
  page_tiles: false

# Real courses and race results for validation; $TTPACE_SHARED_DATA overrides.
shared_data: ../shared/data

# Validation against real races: a Monte Carlo over every uncertain input, for the
# model above and the paper's. The races' courses must be in the run (config/ci.yaml
# adds ../shared/data/courses to tracks_dirs).
validation:
  race_days: data/race-days.yaml
  priors: data/input-priors.yaml
  samples: 1000
  seed: 2229048
  reoptimise_check: 3
  # each draw rides the nominal plan's targets times the multiple it finishes soonest with
  # (cp-scaled: times its CP over the nominal CP, the rule before 2026-12-25)
  ride: fastest-multiple
  paper_model: {physics: paper, fatigue: paper}

# The team time trial (`ttpace team`, README "The team time trial"): the drafting table
# (Blocken et al. 2018) and which of its gaps the line rides, the change of lead, and the
# plan's search (pull lengths, drop points, rounds and budgets: counts of races of the line,
# so the same plan on any machine).
team:
  teams_dir: data/teams
  riders_dir: data/teams/riders
  teams: []
  courses: null  # every course of the run that gets a race plan
  drafting: data/drafting.csv
  gap: nominal
  drift_back_mps: 2.0
  pull_choices_m: [0, 200, 400, 600, 800, 1000, 1200, 1400, 1600]
  drop_fractions: [0.5, 0.65, 0.8, 0.9]
  max_rounds: 50
  max_evaluations: 9000
  time_budget_s: null
  studies: true
  squad_max_evaluations: 2000
  squad_time_budget_s: null
  squad_chunks: 4

# Plans that hold up (`ttpace optimize --objective`): the objective over the race day's
# scenarios (forecast members, or members of the wind error model, x draws of missed
# targets and of the rider's form), the local search from the candidate plans, plan B.
robust:
  objective: deterministic
  members: 50
  draws: 20
  seed: 2229048
  sd_fraction: 0.02
  wind_error_sd_mps: 1.42
  form: true
  reserve_ladder: [0.005, 0.01, 0.02, 0.03, 0.05]
  steps_w: [8.0, 4.0, 2.0]
  max_rounds: 40
  pipeline: {rider: ganna, course: demo-hilly-loop, weather: sample-forecast, objective: p90}
  plan_b: true
