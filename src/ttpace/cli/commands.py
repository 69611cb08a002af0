"""What ``ttpace`` offers, as tables: :data:`COMMANDS`, the user's tools for their own files
(``ttpace COMMAND``), and :data:`STEPS`, the pipeline's own steps (``ttpace step NAME``,
what the Snakemake rules run). :mod:`ttpace.cli.generate` builds the parser from them.

A file argument many commands share is declared once below, with its role and help; a
command that says more of it (required, another help) says so with :meth:`Arg.but`. An
option that sets a config key is only named here (:class:`Setting`): its type, choices,
default and help are the config field's.
"""

from __future__ import annotations

from typing import get_args

from ttpace.cli import handlers, robust_handlers, steps
from ttpace.cli.generate import Command, Setting, floats, input_file, option, output_file
from ttpace.params.config import StudyKind

# ------------------------------------------------------------------ shared arguments


def _param_help() -> str:
    from ttpace.params.model_params import PARAM_NAMES

    return "override a model parameter (repeatable): " + ", ".join(PARAM_NAMES)


RECORDED_CARD_HELP = "rider card YAML (mass, bike mass, CdA, C_rr; default: the card the fit recorded, if still there)"

COURSE = input_file("--course", help="gridded course Parquet (`ttpace course`)", required=True)
SEGMENTS = input_file("--segments", help="segments CSV (default: NAME.segments.csv beside the course)")
RIDER = input_file("--rider", help="fitted rider JSON (`ttpace fit`)", required=True)
RIDER_CARD = input_file("--rider-card", help=RECORDED_CARD_HELP)
PLANS = input_file("--plans", help="plan CSVs, each with its JSON and trace beside it", nargs="+", required=True)
SETTINGS = input_file("--settings", metavar="CONFIG", help="a config file (config.yaml, or a YAML or JSON file "
                      "with any part of it) or JSON text starting with { whose values replace the defaults; "
                      "options given here win over it")
PRIORS = input_file("--priors", help="distributions of the uncertain inputs (data/input-priors.yaml)", required=True)
RIDERS_DIR = input_file("--riders-dir", help="folder of rider cards", required=True)

FIGURE = output_file("--figure", help="output figure, path without extension (PNG and SVG)", required=True)
TABLE = output_file("--table", help="output table, path without extension (CSV and Markdown)", required=True)

NAME = option("--name", help="name in the figure's title", required=True)
PARAM = option("--param", action="append", metavar="NAME=VALUE", help=_param_help)
WEATHER = option("--weather", metavar="NAME", help="weather scenario of the config (its wind, rain and air)")

#: What a command that races the model reads: the course, the rider and the settings.
MODEL_FILES = [COURSE.but("course Parquet (results/courses/NAME.parquet)"),
               RIDER.but("fitted rider JSON (results/riders/NAME.json)"), RIDER_CARD,
               SEGMENTS.but("segments CSV (default: beside the course)"), SETTINGS]
MODEL_OPTIONS = [PARAM, WEATHER]
#: A forecast to race in (its control member), instead of the weather scenario's constant weather.
FORECAST = input_file("--forecast", metavar="FILE", help="forecast file (Open-Meteo forecast or ensemble JSON, or "
                      "the forecast CSV): race in its control member's wind, air and rain, each where and when the "
                      "rider meets it (with --start; default: the --weather scenario's forecast, if it names one)")
START = option("--start", metavar="TIME", help="the rider's start, ISO 8601 with its UTC offset "
               "(2026-06-14T14:00+02:00); with --forecast")

LEVEL_KEYS = [Setting("--level-count", "optimizer.levels.count"),
              Setting("--low-cp-fraction", "optimizer.levels.low_cp_fraction"),
              Setting("--high-cp-fraction", "optimizer.levels.high_cp_fraction")]

#: What sets the objective and the race day's scenarios (``robust``: planning.robust, .scenarios).
ROBUST_KEYS = [Setting("--objective", "robust.objective"), Setting("--members", "robust.members"),
               Setting("--draws", "robust.draws"), Setting("--robust-seed", "robust.seed"),
               Setting("--wind-error-sd-mps", "robust.wind_error_sd_mps")]
#: The priors file the form on the day is drawn from (optional: robust.form).
ROBUST_PRIORS = input_file("--priors", help="distributions of the uncertain inputs, whose rider's curve "
                           "spreads draw the form on the day (default: validation.priors, data/input-priors.yaml, "
                           "where it is)")

#: The studies of ``ttpace step study``: :data:`ttpace.params.config.StudyKind`, the registry's names.
STUDY_KINDS = list(get_args(StudyKind))


# ------------------------------------------------------------------ the user's commands

COMMANDS = [
    Command("course", handlers.course, "grid and segment a course (GPX or NAME.profile.csv)", files=[
        input_file("track", help="GPX track or route, or NAME.profile.csv (distance_m, elevation_m)"),
        SETTINGS,
        output_file("-o", "--output", required=True, help="course Parquet"),
        output_file("--segments", help="segments CSV (default: beside the Parquet)"),
        output_file("--figures", help="folder for the course figures"),
    ], config_keys=[
        Setting("--grid-step-m", "course.grid_step_m"), Setting("--slope-k", "course.slope_k"),
        Setting("--radius-points", "course.radius_points"),
        Setting("--min-segment-length-m", "course.min_segment_length_m"),
    ], extra=[option("--name", help="course name in figure titles and file names")]),

    Command("fit", handlers.fit, "fit Omni-PD (and the classic models) to a power curve", files=[
        input_file("mmp", help="NAME.mmp.csv: duration_s, power_w, source"),
        input_file("--card", help="rider card YAML (default: NAME.yaml beside the curve)"),
        output_file("-o", "--output", required=True, help="fitted rider JSON"),
    ]),

    Command("mmp", handlers.mmp, "maximal-mean-power curve from rides (GPX with power, FIT)", files=[
        input_file("rides", nargs="+", help="ride files (FIT or GPX with power)"),
        output_file("-o", "--output", required=True, help="NAME.mmp.csv"),
    ]),

    Command("aero", handlers.aero, "CdA and C_rr from a ride with power, speed and elevation (virtual elevation)",
            files=[
                input_file("ride", help="ride file (FIT, or GPX with power extensions)"),
                RIDER_CARD.but("rider card YAML (mass, bike mass)", required=True),
                output_file("--figure", help="figure of virtual against recorded elevation, path without extension"),
            ], extra=[
                option("--from-s", type=float, help="start of the segment used [s from the ride's start]"),
                option("--to-s", type=float, help="end of the segment used [s from the ride's start]"),
                option("--wind-speed-mps", type=float, default=0.0, help="wind speed (default: calm air)"),
                option("--wind-from-deg", type=float, help="direction the wind blows from [deg clockwise from "
                       "north]; needed with --wind-speed-mps"),
                option("--crr", type=float, help="fix C_rr to a known tyre's value instead of measuring it (default: "
                       "measured, or bounded by a prior where the stretch cannot tell it from CdA)"),
                option("--json", action="store_true", help="print one JSON object"),
            ]),

    Command("optimize", handlers.optimize, "optimise the power per segment", files=[
        *MODEL_FILES, FORECAST, ROBUST_PRIORS,
        input_file("--bound", help="the bound's JSON (`ttpace bound`) of the same course, rider, model and weather: "
                   "the plan's JSON records bound_s and gap_to_bound_s"),
        output_file("-o", "--output", required=True, help="plan CSV; NAME.json and NAME.trace.parquet beside it"),
    ], config_keys=[
        Setting("--method", "optimizer.method"),
        Setting("--levels", "optimizer.levels.power_w", metavar="W,W,..."),
        *LEVEL_KEYS,
        Setting("--n", "optimizer.tree.n"), Setting("--k", "optimizer.tree.k"),
        Setting("--seed", "optimizer.seed"), Setting("--laps", "optimizer.laps"),
        Setting("--merge-cost-s", "optimizer.targets.max_cost_s"),
        *ROBUST_KEYS,
    ], extra=[*MODEL_OPTIONS, START]),

    Command("team", handlers.team, "plan a team time trial: rotation, pulls, lead power and drops", files=[
        COURSE.but("course Parquet (results/courses/NAME.parquet)"),
        SEGMENTS.but("segments CSV (default: beside the course): the stretches of the lead power"),
        input_file("--team", required=True, help="team file (data/teams/NAME.yaml): name, roster, size, counted, "
                   "allow_drops, must_finish"),
        input_file("--riders", required=True, help="folder of the fitted riders NAME.json (`ttpace fit`), each "
                   "with the card its fit recorded"),
        SETTINGS,
        input_file("--squad-parts", nargs="+", metavar="PART", help="the roster screen's parts, one a chunk "
                   "(`ttpace step team-squad-chunk`): the best team of them is planned instead of screening the "
                   "roster here (the same team and plan)"),
        output_file("-o", "--output", required=True, help="output folder: plan.csv (one row a pull) and plan.json"),
    ], config_keys=[
        Setting("--gap", "team.gap"), Setting("--drift-back-mps", "team.drift_back_mps"),
        Setting("--max-evaluations", "team.max_evaluations"), Setting("--time-budget-s", "team.time_budget_s"),
        Setting("--max-rounds", "team.max_rounds"),
    ], extra=[*MODEL_OPTIONS,
              option("--counted", type=int, metavar="N", help="time the team on its N-th rider instead of the "
                     "team file's counted (the report's study of counted rider 3 against 4)"),
              option("--no-drops", action="store_true", help="every rider rides to the line, whatever the team "
                     "file's allow_drops (the report's study of drops against none)")]),
    Command("bound", handlers.bound, "the least time over every continuous power profile (direct collocation, "
            "IPOPT): how far any plan is from the best possible", files=[
                *MODEL_FILES,
                output_file("-o", "--output", required=True, help="profile CSV (start_m, end_m, distance_m, power_w, "
                            "speed_mps, time_s, energy; a plan by distance `ttpace simulate --plan` races); "
                            "NAME.json beside it"),
            ], config_keys=[
                Setting("--grid-m", "bound.grid_m"), Setting("--tol", "bound.tol"),
                Setting("--max-iter", "bound.max_iter"),
            ], extra=MODEL_OPTIONS),

    Command("simulate", handlers.simulate, "race one strategy: constant power or a plan", files=[
        *MODEL_FILES, FORECAST,
        input_file("--plan", exclusive=True, help="plan CSV: segment_id, power_w (or start_m, end_m, power_w, "
                   "raced on its rows)"),
        output_file("--trace", help="write the full trace at every grid cell (distance, time, speed, power, "
                    "energy, segment, speed cap, coasting): Parquet if the name ends in .parquet, else CSV"),
        ROBUST_PRIORS,
        output_file("--scenarios-out", help="race the plan in every scenario of the race day (every forecast "
                    "member, or robust.members winds of the error model, x robust.draws of missed targets and "
                    "form) and write one row a scenario (CSV: member, draw, finish_time_s, emptied, end_energy, "
                    "wind_speed_mps, wind_from_deg, cp_w, w_prime_j)"),
    ], config_keys=ROBUST_KEYS[1:], extra=[
        *MODEL_OPTIONS, START,
        option("--power", type=float, exclusive=True, help="constant power [W]"),
        option("--json", action="store_true", help="print one JSON object (strict JSON: null where a number "
               "does not exist, with the flag saying why)"),
    ]),

    Command("forecast", handlers.forecast, "fetch a forecast for a course and a start from Open-Meteo (online): "
            "its JSON, as `--forecast` reads it", files=[
                COURSE.but("course Parquet (results/courses/NAME.parquet): where to forecast"),
                output_file("-o", "--output", required=True, help="forecast JSON (the API's answer, as it comes)"),
            ], extra=[
                option("--start", metavar="TIME", required=True, help="the rider's start, ISO 8601 with its UTC "
                       "offset: the forecast spans its day and the next"),
                option("--points", type=int, default=3, help="places along the course to forecast, the start "
                       "and the end among them (default 3)"),
                option("--ensemble", action="store_true", help="every ensemble member (the ensemble API) instead "
                       "of the one forecast"),
                option("--model", help="the API's `models` (e.g. icon_seamless, gfs_seamless); default: its own"),
            ]),

    Command("export", handlers.export, "a plan as a FIT workout or FIT course for a head unit", files=[
        input_file("plan", help="plan CSV (results/plans/RIDER/COURSE/WEATHER.csv)"),
        COURSE.but("course Parquet the plan was made for"),
        output_file("-o", "--output", required=True, help="FIT file"),
    ], extra=[
        option("--format", required=True, choices=["fit-workout", "fit-course"], help="fit-workout (power "
               "targets, any head unit) or fit-course (the route, with power at each point)"),
        option("--rider-name", help="default: from the plan's rider card"),
        option("--course-name", help="default: the name `ttpace course` gave it, its --name or the track's "
               "file name; for a course of an earlier version, the course file's"),
        option("--power-range-fraction", type=float, help="workout target: the planned power ± this fraction of "
               "it (default: ttpace.outputs.export.POWER_RANGE_FRACTION, 0.03)"),
    ]),

    # Files, not folders: the pipeline names every file the validation reads, so that a new
    # course or card in a folder does not rerun the draws (a folder is still taken by hand).
    Command("validate", handlers.validate, "predicted intervals against real finishing times (needs "
            "../shared/data)", files=[
                input_file("--race-days", required=True, help="race-day conditions YAML (data/race-days.yaml)"),
                PRIORS,
                input_file("--results", help="race-results.csv (default: results/race-results.csv of --shared)"),
                input_file("--courses", nargs="*", required=True, help="the races' gridded courses "
                           "(results/courses/COURSE.parquet, each with its COURSE.segments.csv beside it), or "
                           "their folder"),
                input_file("--segments", nargs="*", default=[], help="the races' segments files, beside their "
                           "courses"),
                input_file("--fits", nargs="*", required=True, help="the races' fitted riders "
                           "(results/riders/RIDER.json), or their folder"),
                input_file("--rider-cards", nargs="*", exclusive=True, help="the races' rider cards (RIDER.yaml, "
                           "RIDER.mmp.csv beside it)"),
                input_file("--riders-dir", exclusive=True, help="folder of rider cards"),
                SETTINGS,
                TABLE.but("validation table path without extension"),
                output_file("--assumptions", help="also write the rider-assumptions table here (path without "
                            "extension; the pipeline's rider-assumptions job writes it apart)"),
                FIGURE.but("intervals figure path without extension"),
                output_file("--tornado-dir", required=True, help="folder of the tornado figures, "
                            "validation-tornado-ENTRY per race-day entry"),
                output_file("--draws", required=True, help="Parquet of every draw (a JSON summary is written "
                            "beside it)"),
            ], config_keys=[
                Setting("--shared", "shared_data"),
                Setting("--samples", "validation.samples"), Setting("--mc-seed", "validation.seed"),
            ], extra=[
                option("--races", nargs="*", help="entries of the race-day file to validate, by name (default: "
                       "all; an entry is named by its race, or names it with race:)"),
                option("--param", action="append", metavar="NAME=VALUE",
                       help="override a parameter of the configured model (repeatable)"),
            ]),
]


# ------------------------------------------------------------------ the pipeline's steps

STEPS = [
    Command("riders-report", steps.riders_report, "power-duration figure and model table of fitted riders", files=[
        input_file("fits", nargs="+", help="fitted rider JSON files (`ttpace fit`)"),
        FIGURE.but("figure path without extension"),
        TABLE.but("table path without extension"),
    ]),

    Command("study", steps.study, "one sensitivity study of one rider's plans on one course", files=[
        COURSE, SEGMENTS, RIDER, RIDER_CARD,
        PLANS.but("plan CSVs (with their JSON); one must be calm, raced in calm air, but for missed-targets of "
                  "one plan, raced in the weather it was made for"),
        SETTINGS,
        output_file("-o", "--output", required=True, help="the study's table: Parquet (CSV for rain); its JSON "
                    "summary is written beside it, NAME.json"),
        FIGURE.but("figure path without extension: required for every kind but rain", required=False),
    ], config_keys=[
        Setting("--speeds", "studies.wind_grid.speeds_mps", metavar="MPS,MPS,..."),
        Setting("--directions", "studies.wind_grid.directions"),
        Setting("--random-winds", "studies.random_winds"),
        Setting("--missed", "studies.missed_targets.races"),
        Setting("--sd-fraction", "studies.missed_targets.sd_fraction"),
        Setting("--stretch", "studies.missed_targets.stretch_m", metavar="START_M,END_M"),
        Setting("--seed", "studies.seed"),
    ], extra=[
        option("kind", choices=STUDY_KINDS, help="which study: " + ", ".join(STUDY_KINDS)),
        NAME.but("RIDER-COURSE, for figure titles"),
    ]),

    Command("plot-strategies", steps.plot_strategies, "every rider's plan on one course, over its profile", files=[
        COURSE, PLANS.but("results/plans/RIDER/COURSE/WEATHER.csv"),
        FIGURE.but("path without extension"),
    ], extra=[NAME, option("--weather", required=True, help="the weather's name in the figure's title")]),

    Command("plot-plan-vs-curve", steps.plot_plan_vs_curve, "plans of one rider on one course against the "
            "rider's curve", files=[
                COURSE, RIDER.but("fitted rider JSON"), PLANS, FIGURE.but("path without extension"),
            ], extra=[NAME]),

    Command("laps", steps.laps, "time, work and mean power of each lap of plans on a lap course", files=[
        COURSE, PLANS, TABLE.but("path without extension (CSV and Markdown)"),
    ], extra=[option("--lap-starts", type=floats, metavar="M,M,...", help="lap starts [m] (default: from the "
                     "track)")]),

    Command("convergence", steps.convergence, "tree search at several n against the better optimiser", files=[
        *MODEL_FILES,
        output_file("-o", "--output", required=True, help="the study's table, Parquet"),
        TABLE.but("table path without extension (none: the Parquet only)", required=False),
        FIGURE.but("figure path without extension (none: no figure)", required=False),
    ], config_keys=[
        Setting("--ns", "studies.convergence.n", metavar="N,N,..."),
        Setting("--k", "optimizer.tree.k"),
        Setting("--repeats", "studies.convergence.repeats"),
        Setting("--seed", "optimizer.seed"),
        *LEVEL_KEYS,
    ], extra=[*MODEL_OPTIONS, NAME]),

    Command("convergence-gather", steps.convergence_gather, "one convergence study from runs at some n each "
            "(a cluster's jobs): the rows of one run at every n, but the wall times", files=[
                input_file("--parts", nargs="+", required=True, help="the Parquet of each run (`ttpace step "
                           "convergence --ns N -o PART.parquet`)"),
                output_file("-o", "--output", required=True, help="the study's table, Parquet"),
                TABLE, FIGURE,
            ], extra=[NAME]),

    Command("race-plan", steps.race_plan, "one-page race plan (PNG and PDF) for the top tube", files=[
        COURSE,
        SEGMENTS.but("segments CSV: the elevations of the segments' ends that place the climbs' tops (▲top) in "
                     "the table (default: read off the course's grid)"),
        input_file("--plan", required=True, help="plan CSV written by `ttpace optimize` (its JSON beside it)"),
        input_file("--study", help="missed-targets study summary (results/plans/RIDER/COURSE/missed-targets.json, "
                   "`ttpace step study missed-targets`): the range under missed targets and the climb's median"),
        RIDER_CARD.but("rider card YAML (name, mass, bike mass, CdA)"),
        output_file("-o", "--output", required=True, help="path without extension"),
    ], extra=[
        option("--rider-name", help="rider's name on the page when no --rider-card is given (default: the name "
               "on the card the plan was made with, else the plan's folder RIDER/COURSE/WEATHER.csv)"),
        option("--course-name", help="course name on the page (default: the name `ttpace course` gave it, its "
               "--name or the track's file name; for a course of an earlier version, the course file's)"),
        option("--weather", help="weather scenario's name on the page (default: the --weather the plan was made "
               "with, none if it had none; a plan of an earlier version: the plan file's name)"),
    ]),

    Command("plan-page", steps.plan_page, "one self-contained HTML page of a plan (opens offline): map, profile, "
            "targets, expected speed and time", files=[
                COURSE,
                input_file("--plan", required=True, help="plan CSV written by `ttpace optimize` (its JSON and trace "
                           "beside it)"),
                RIDER_CARD.but("rider card YAML: the rider's name on the page"),
                output_file("-o", "--output", required=True, help="the page, NAME.html"),
            ], extra=[
                option("--rider-name", help="rider's name on the page when no --rider-card is given (default: the "
                       "name on the card the plan was made with, else the plan's folder)"),
                option("--course-name", help="course name on the page (default: the name `ttpace course` gave it)"),
                option("--weather", help="weather scenario's name on the page (default: the plan's)"),
                option("--tiles", action="store_true", help="add a map on OpenStreetMap tiles, which the browser "
                       "then fetches (online only; the plain map stays)"),
            ]),

    Command("team-page", steps.team_page, "one self-contained HTML page of a team's plan (opens offline)", files=[
        COURSE,
        input_file("--plan", required=True, help="the team's plan folder (`ttpace team`: plan.csv, plan.json)"),
        output_file("-o", "--output", required=True, help="the page, NAME.html"),
    ], extra=[
        option("--course-name", help="course name on the page (default: the name `ttpace course` gave it)"),
        option("--tiles", action="store_true", help="add a map on OpenStreetMap tiles (online only)"),
    ]),

    Command("rider-assumptions", steps.rider_assumptions, "every assumption of every rider card: its value, "
            "spread and source", files=[
                RIDERS_DIR.but("folder of rider cards (NAME.yaml beside NAME.mmp.csv)"), PRIORS,
                output_file("-o", "--output", required=True, help="table path without extension: .csv and .md "
                            "are written"),
            ]),

    Command("validation-gather", steps.validation_gather, "one validation from runs of `ttpace validate` on "
            "some races each (a cluster's jobs): the same table, figure and draws as one run on them all", files=[
                input_file("--parts", nargs="*", default=[], help="the draws Parquet of each run (its JSON "
                           "beside it); none: the table says why there is no race"),
                input_file("--results", help="race-results.csv: with no part, its absence is the reason (an "
                           "error under CI=true)"),
                TABLE.but("validation table path without extension"),
                FIGURE.but("intervals figure path without extension"),
                output_file("--draws", required=True, help="Parquet of every draw (a JSON summary is written "
                            "beside it)"),
            ]),

    Command("studies-tables", steps.studies_tables, "summary tables of all studies", files=[
        input_file("summaries", nargs="+", help="study summary JSON files (`ttpace step study`)"),
        output_file("--outdir", required=True, help="folder of the output tables"),
    ]),

    Command("robust-report", robust_handlers.robust_report, "robust plans against their deterministic plans in "
            "the same scenarios: table and figure (P10, median, P90, emptied before the line)", files=[
                PLANS.but("robust plan CSVs (`ttpace optimize --objective`), each with its JSON beside it"),
                TABLE.but("output stem: STEM.csv and STEM.md"), FIGURE.but("path without extension"),
            ]),

    Command("plans-table", steps.plans_table, "one row a plan: its time and its checks (curve, pacing rules, "
            "power variation, corners)", files=[
                PLANS.but("plan CSVs (RIDER/COURSE/WEATHER.csv, JSON beside)"),
                TABLE.but("output stem: STEM.csv and STEM.md"),
            ]),

    Command("bound-study", steps.bound_study, "the segment plan's gap to the continuous bound as its segments "
            "and power levels grow (bound.study), and the plan against the bound's profile", files=[
                *MODEL_FILES,
                input_file("--bound", required=True, help="the bound's JSON (`ttpace bound -o`; its profile CSV "
                           "beside it) of the same rider, course and weather"),
                input_file("--plan", required=True, help="the pipeline's plan CSV of that race (its JSON and trace "
                           "beside it), drawn against the bound's profile"),
                TABLE, FIGURE.but("the gap's figure, path without extension (PNG and SVG)"),
                output_file("--profile-figure", required=True, help="the plan against the bound's profile, path "
                            "without extension (PNG and SVG)"),
            ], extra=[*MODEL_OPTIONS, NAME]),

    Command("team-squad-chunk", steps.team_squad_chunk, "one chunk of a team's roster screen (a cluster's job): "
            "its teams planned, for `ttpace team --squad-parts`", files=[
                COURSE.but("course Parquet (results/courses/NAME.parquet)"),
                SEGMENTS.but("segments CSV (default: beside the course)"),
                input_file("--team", required=True, help="team file whose roster is larger than its size"),
                input_file("--riders", required=True, help="folder of the fitted riders NAME.json"),
                SETTINGS,
                output_file("-o", "--output", required=True, help="the part, JSON"),
            ], config_keys=[
                Setting("--squad-max-evaluations", "team.squad_max_evaluations"),
            ], extra=[*MODEL_OPTIONS,
                      option("--chunk", required=True, metavar="K/N", help="the K-th of N chunks of the roster's "
                             "teams (in order of their lower bound, dealt round-robin)")]),

    Command("team-study", steps.team_study, "a team's studies: its plan against its baselines and its variants "
            "(no drops, counted rider 3, the drafting range's ends)", files=[
                input_file("--plan", required=True, help="the team's plan folder (`ttpace team`)"),
                input_file("--variants", nargs="+", required=True, help="plan folders of the same team and course, "
                           "each named for its variant: no-drops, counted-3, gap-low, gap-high"),
                FIGURE, TABLE,
            ], extra=[NAME]),

    Command("report-index", steps.report_index, "the report's front page (index.html, index.md beside it)", files=[
        input_file("--tables", nargs="*", default=[], help="tables (Markdown) to list in the index"),
        input_file("--plan-summaries", nargs="*", default=[], help="plan JSONs (RIDER/COURSE/WEATHER.json) whose "
                   "warnings the page shows first"),
        input_file("--fits", nargs="*", default=[], help="fitted riders (`ttpace fit`) whose warnings the page "
                   "shows first"),
        SETTINGS.but("the run's config, whose numbers the captions give: " + SETTINGS.help),
        output_file("--report-dir", required=True, help="folder of the report's figures and tables"),
    ]),
]
