# GENERATED from src/ttpace/params/config.py by `python -m ttpace.params.config`; do not edit.
# Every key of config.yaml, with its description, default and range.
$schema: https://json-schema.org/draft/2020-12/schema
$defs:
  BoundConfig:
    additionalProperties: false
    description: 'The continuous bound (``ttpace bound``, :mod:`ttpace.planning.bound`): direct collocation,
      IPOPT.'
    properties:
      grid_m:
        anyOf:
        - exclusiveMinimum: 0
          maximum: 10000
          type: number
        - type: 'null'
        default: 100.0
        description: 'Length of a collocation interval [m] (intervals end at grid cells; the cells of
          corners and their braking zones are each their own); null: every grid cell of the course, 10
          m. 100 m: the pipeline solves a bound per plan (the hilly demo loop''s within 0.3 s of 50 m''s).'
        title: Grid M
      tol:
        default: 1.0e-08
        description: IPOPT's convergence tolerance (its scaled NLP error).
        exclusiveMaximum: 1
        exclusiveMinimum: 0
        title: Tol
        type: number
      max_iter:
        default: 3000
        description: Most IPOPT iterations; a solve that needs more is an error, never a number.
        minimum: 1
        title: Max Iter
        type: integer
      courses:
        anyOf:
        - items:
            type: string
          type: array
        - type: 'null'
        default: null
        description: 'The courses whose plans the pipeline bounds; null: every course of the run (a bound
          costs a plan''s time or more).'
        title: Courses
      weathers:
        anyOf:
        - items:
            type: string
          type: array
        - const: race-plan
          type: string
        - type: 'null'
        default: race-plan
        description: 'The weathers whose plans the pipeline bounds: race-plan, the report''s race-plan
          weather only (a bound takes a plan''s time or more); a list of them; null: every weather of
          the run (a forecast''s never: the bound''s air is steady).'
        title: Weathers
      study:
        $ref: '#/$defs/BoundStudyConfig'
    title: BoundConfig
    type: object
  BoundStudyConfig:
    additionalProperties: false
    description: 'The report''s study of the paper''s own limits: few segments and few power levels, measured

      as the segment plan''s distance to the continuous bound (issue 34).'
    properties:
      rider:
        default: ganna
        description: Rider of the study (one of the run's; the study is left out if not).
        title: Rider
        type: string
      course:
        default: demo-hilly-loop
        description: 'Course of the study (one of the run''s whose race-plan weather is bounded: bound.courses
          and bound.weathers; the study is left out if not).'
        title: Course
        type: string
      segment_counts:
        default:
        - 5
        - 10
        - 20
        - 40
        - 80
        description: 'Numbers of equal segments of each segmentation, beside the course''s own segments
          (5, 10, 20, 40, 80 are nested: each cuts where the one before does, so the exact optimum can
          only improve along them).'
        items:
          maximum: 1000
          minimum: 1
          type: integer
        minItems: 1
        title: Segment Counts
        type: array
      level_counts:
        default:
        - 3
        - 5
        - 9
        - 17
        description: 'Numbers of power levels of the dynamic programme alone (the levels span optimizer.levels''
          CP fractions; 3, 5, 9, 17 are nested: each set holds the one before, so the exact optimum can
          only improve along them).'
        items:
          maximum: 64
          minimum: 2
          type: integer
        minItems: 1
        title: Level Counts
        type: array
    title: BoundStudyConfig
    type: object
  ConvergenceConfig:
    additionalProperties: false
    description: Tree search against the better optimiser as n grows.
    properties:
      rider:
        default: ganna
        description: Rider of the study.
        title: Rider
        type: string
      course:
        default: tokyo2020-men-itt
        description: Course of the study when present.
        title: Course
        type: string
      fallback_course:
        default: demo-hilly-loop
        description: Course used when the first is absent.
        title: Fallback Course
        type: string
      n:
        default:
        - 100
        - 300
        - 1000
        - 3000
        description: Values of n.
        items:
          minimum: 1
          type: integer
        minItems: 1
        title: N
        type: array
      repeats:
        default: 3
        description: Tree searches per n, each with its own seed (the search is random).
        minimum: 1
        title: Repeats
        type: integer
    title: ConvergenceConfig
    type: object
  CourseConfig:
    additionalProperties: false
    description: How courses are gridded and segmented.
    properties:
      grid_step_m:
        default: 10.0
        description: 'Spacing of the grid of horizontal distance [m] (at most 1 km: coarser grids lose
          every corner and climb).'
        exclusiveMinimum: 0
        maximum: 1000
        title: Grid Step M
        type: number
      slope_k:
        default: 5
        description: Slope is taken over +-k grid points (a baseline of 2 k steps); k = 0 would divide
          by zero.
        maximum: 1000
        minimum: 1
        title: Slope K
        type: integer
      radius_points:
        default: 7
        description: Track points in each least-squares circle for the radius of curvature (a circle needs
          at least 3).
        maximum: 1001
        minimum: 3
        title: Radius Points
        type: integer
      path_smoothing_m:
        default: 20.0
        description: Gaussian smoothing of the path (its sd) before its radius of curvature is taken [m],
          so GPS noise invents no corners; 0 keeps the raw points.
        maximum: 500
        minimum: 0
        title: Path Smoothing M
        type: number
      min_segment_length_m:
        default: 800.0
        description: Segments shorter than this are merged into a neighbour [m].
        minimum: 0
        title: Min Segment Length M
        type: number
      gap_warning_m:
        default: 500.0
        description: Warn about gaps between track points longer than this [m].
        exclusiveMinimum: 0
        title: Gap Warning M
        type: number
      spike_warning_grade:
        default: 0.35
        description: Warn about a jump in elevation steeper than this grade between two track points.
        exclusiveMinimum: 0
        title: Spike Warning Grade
        type: number
    title: CourseConfig
    type: object
  LevelsConfig:
    additionalProperties: false
    description: Discrete power levels, evenly spaced between two fractions of the rider's CP (or given
      in watts).
    properties:
      count:
        default: 10
        description: Number of levels (the optimisers' cost grows with it).
        maximum: 200
        minimum: 2
        title: Count
        type: integer
      low_cp_fraction:
        default: 0.8
        description: Lowest level / CP.
        exclusiveMinimum: 0
        maximum: 5
        title: Low Cp Fraction
        type: number
      high_cp_fraction:
        default: 1.35
        description: Highest level / CP.
        exclusiveMinimum: 0
        maximum: 5
        title: High Cp Fraction
        type: number
      power_w:
        anyOf:
        - items:
            exclusiveMinimum: 0
            maximum: 3000
            type: number
          minItems: 2
          type: array
        - type: 'null'
        default: null
        description: Explicit levels [W] (at most 3,000 W, above any sustained human power); null takes
          count levels from the CP fractions.
        title: Power W
    title: LevelsConfig
    type: object
  MissedTargetsConfig:
    additionalProperties: false
    description: Races in which each segment's power misses the plan by a normal error.
    properties:
      races:
        default: 1000
        description: Number of races.
        minimum: 1
        title: Races
        type: integer
      sd_fraction:
        default: 0.02
        description: Standard deviation of the error / planned power.
        maximum: 1
        minimum: 0
        title: Sd Fraction
        type: number
      stretch_m:
        anyOf:
        - maxItems: 2
          minItems: 2
          prefixItems:
          - type: number
          - type: number
          type: array
        - type: 'null'
        default: null
        description: '[start_m, end_m] of the stretch whose split is studied; null takes the course''s
          longest climb. Must lie within the course.'
        title: Stretch M
    title: MissedTargetsConfig
    type: object
  ModelConfig:
    additionalProperties: false
    description: Physics and fatigue models of the simulator.
    properties:
      physics:
        default: realistic
        description: '''paper'' reproduces the paper as printed (rho = 1, eta = 1, rider mass only, CdA
          0.24, Crr 0.0025); ''realistic'' uses air density from altitude, bike mass, drivetrain efficiency
          and the rider''s CdA.'
        enum:
        - paper
        - realistic
        title: Physics
        type: string
      fatigue:
        default: curve
        description: '''curve'' (default: consistent with the rider''s power-duration curve, no pacing
          averages more than the curve over any duration up to an hour; see ttpace.model.fatigue), ''paper''
          (the paper''s energy balance with the inverse power curve) or ''wbal'' (Skiba''s differential
          W''bal).'
        enum:
        - curve
        - paper
        - wbal
        title: Fatigue
        type: string
      overrides:
        additionalProperties:
          anyOf:
          - type: string
          - type: boolean
          - type: integer
          - type: number
        description: Any simulator parameter (see `ttpace simulate --help`), NAME -> value, applied to
          every simulation; checked when the pipeline starts.
        title: Overrides
        type: object
    title: ModelConfig
    type: object
  OptimizerConfig:
    additionalProperties: false
    description: The plan optimiser.
    properties:
      method:
        default: best
        description: '''best'' (dynamic programming over the rider''s state, then continuous refinement)
          or ''tree'' (the paper''s tree search with Monte-Carlo evaluation).'
        enum:
        - best
        - tree
        title: Method
        type: string
      seed:
        default: 2229048
        description: Seed of the random generator (numpy needs it >= 0).
        minimum: 0
        title: Seed
        type: integer
      laps:
        default: same
        description: 'On a lap course, ''same'': the same target on each segment every lap (the segments
          repeat lap to lap); ''free'': each lap''s own targets, the fatigue model''s optimum (which spends
          early: see ttpace.planning.optimize.best_plan). Method ''best'' only; a course of one lap gives
          the same plan either way.'
        enum:
        - same
        - free
        title: Laps
        type: string
      levels:
        $ref: '#/$defs/LevelsConfig'
      tree:
        $ref: '#/$defs/TreeConfig'
      targets:
        $ref: '#/$defs/TargetsConfig'
    title: OptimizerConfig
    type: object
  ReportConfig:
    additionalProperties: false
    description: The report.
    properties:
      race_plan_weather:
        default: calm
        description: Weather scenario whose plan goes on the one-page race plans.
        title: Race Plan Weather
        type: string
      page_tiles:
        default: false
        description: 'Add a map on OpenStreetMap tiles to each plan''s HTML page (the browser fetches
          them: online only; the plain map stays, and without this the page sends no request).'
        title: Page Tiles
        type: boolean
    title: ReportConfig
    type: object
  RobustConfig:
    additionalProperties: false
    description: The plan's objective over the race day's scenarios, and how the scenarios are drawn.
    properties:
      objective:
        default: deterministic
        description: 'What a plan minimises: ''deterministic'' (the finishing time in the weather planned
          for, as the optimiser always did), ''expected'' (the mean finishing time over the scenarios)
          or a quantile ''p1''..''p99'' of it (''p90'': the time beaten in 90 % of the scenarios). Scenarios:
          every forecast member, or members drawn from the wind error model, each raced with every draw
          of missed targets and form.'
        title: Objective
        type: string
      members:
        default: 50
        description: 'Wind members drawn from the error model when the weather is one wind (no ensemble
          forecast): the forecast''s wind plus a vector error of wind_error_sd_mps in each component.'
        maximum: 1000
        minimum: 1
        title: Members
        type: integer
      draws:
        default: 20
        description: Draws per member of missed targets (each segment's power x (1 + N(0, sd_fraction^2)),
          as the missed-targets study draws them) and of the rider's form on the day (CP and W' from the
          fit's standard errors).
        maximum: 1000
        minimum: 1
        title: Draws
        type: integer
      seed:
        default: 2229048
        description: Seed of the scenarios' draws.
        minimum: 0
        title: Seed
        type: integer
      sd_fraction:
        default: 0.02
        description: Standard deviation of a missed target / the planned power, as studies.missed_targets.sd_fraction.
        maximum: 0.5
        minimum: 0
        title: Sd Fraction
        type: number
      wind_error_sd_mps:
        default: 1.42
        description: 'Standard deviation of each component (north, east) of the forecast 10 m wind''s
          error [m/s]. 1.42: the median RMSE of ECMWF analyses of 10 m wind speed at 171 French stations
          (Goutham et al. 2021, Boundary-Layer Meteorology 179), a floor: a forecast a day ahead errs
          more.'
        maximum: 20
        minimum: 0
        title: Wind Error Sd Mps
        type: number
      form:
        default: true
        description: Draw the rider's CP and W' on the day from the fitted values and their standard errors
          (a parameter the card fixes is not drawn).
        title: Form
        type: boolean
      reserve_ladder:
        default:
        - 0.005
        - 0.01
        - 0.02
        - 0.03
        - 0.05
        description: 'Candidate plans: the deterministic plan with every power lowered by each of these
          fractions (a reserve kept), before the local search.'
        items:
          exclusiveMaximum: 0.3
          exclusiveMinimum: 0
          type: number
        title: Reserve Ladder
        type: array
      steps_w:
        default:
        - 8.0
        - 4.0
        - 2.0
        description: 'Steps of the local search [W]: each round moves one target (one per lap-repeated
          group) up or down by the step; the step halves to the next when no move helps.'
        items:
          exclusiveMinimum: 0
          maximum: 100
          type: number
        minItems: 1
        title: Steps W
        type: array
      max_rounds:
        default: 40
        description: Most rounds of the local search.
        maximum: 1000
        minimum: 0
        title: Max Rounds
        type: integer
      pipeline:
        $ref: '#/$defs/RobustPipelineConfig'
      plan_b:
        default: true
        description: 'Also plan for the day turning out windier and calmer than forecast: the robust plan
          searched again over the windiest and calmest third of the members (by mean headwind along the
          course).'
        title: Plan B
        type: boolean
    title: RobustConfig
    type: object
  RobustPipelineConfig:
    additionalProperties: false
    description: 'The pipeline''s robust plan: one rider and course, whose plan, report table, figure
      and race

      plan show what a plan that holds up buys (one job: the search races some 10^5 scenarios).'
    properties:
      rider:
        default: ganna
        description: Rider of the pipeline's robust plan (left out where not in the run).
        title: Rider
        type: string
      course:
        default: demo-hilly-loop
        description: Course of the pipeline's robust plan (left out where not in the run).
        title: Course
        type: string
      weather:
        anyOf:
        - type: string
        - type: 'null'
        default: sample-forecast
        description: 'Weather scenario it is planned for: a forecast''s (every member a scenario), or
          a constant one (the error model''s winds around it); null, or a scenario the run does not plan
          on the course: report.race_plan_weather.'
        title: Weather
      objective:
        default: p90
        description: Its objective (as objective; not deterministic).
        title: Objective
        type: string
    title: RobustPipelineConfig
    type: object
  StudiesConfig:
    additionalProperties: false
    description: Sensitivity studies.
    properties:
      seed:
        default: 2229048
        description: Seed of every random study (numpy needs it >= 0).
        minimum: 0
        title: Seed
        type: integer
      fatigue:
        default: paper
        description: Fatigue model of the paper-reproduction plans, studies and figures (wind grid, random
          winds, rain, missed targets, strategies, convergence), so that they reproduce the paper; race
          plans, head-unit files and validation use model.fatigue.
        enum:
        - curve
        - paper
        - wbal
        title: Fatigue
        type: string
      wind_grid:
        $ref: '#/$defs/WindGridConfig'
      random_winds:
        default: 10000
        description: Number of random winds (direction uniform, speed uniform on 0 to 10 m/s).
        minimum: 1
        title: Random Winds
        type: integer
      missed_targets:
        $ref: '#/$defs/MissedTargetsConfig'
      convergence:
        $ref: '#/$defs/ConvergenceConfig'
    title: StudiesConfig
    type: object
  TargetsConfig:
    additionalProperties: false
    description: 'Neighbouring targets merged where the head unit cannot tell them apart and it costs

      next to nothing (a flat course''s 34 targets between 389 and 397 W saved 0.5 s over one).'
    properties:
      merge:
        default: true
        description: Merge neighbouring segments whose targets differ by less than band_fraction (one
          within the other's band), while the merged plan, raced by the simulator, is at most max_cost_s
          slower than the optimiser's.
        title: Merge
        type: boolean
      band_fraction:
        default: 0.03
        description: The head unit's band about a target, a fraction of it (the FIT workout's 0.03 either
          side).
        maximum: 0.2
        minimum: 0
        title: Band Fraction
        type: number
      max_cost_s:
        default: 1.0
        description: Most time the merged plan may lose on the optimiser's, raced by the same simulator
          [s]; the plan's JSON and its page say what it cost.
        maximum: 600
        minimum: 0
        title: Max Cost S
        type: number
    title: TargetsConfig
    type: object
  TeamConfig:
    additionalProperties: false
    description: 'The team time trial (``ttpace team``): drafting, the change of lead, the plan''s search.'
    properties:
      teams_dir:
        default: data/teams
        description: 'Folder of team files NAME.yaml: the pipeline plans every team found there on every
          course, in the race-plan weather.'
        title: Teams Dir
        type: string
      riders_dir:
        default: data/teams/riders
        description: Folder of riders only teams ride (cards NAME.yaml with curves NAME.mmp.csv, as in
          riders_dir), fitted for the teams' plans only.
        title: Riders Dir
        type: string
      teams:
        default: []
        description: Team names to run; empty runs every team found.
        items:
          type: string
        title: Teams
        type: array
      courses:
        anyOf:
        - items:
            type: string
          type: array
        - type: 'null'
        default: null
        description: 'The courses the pipeline plans the teams on (in the race-plan weather); null: every
          course of the run that gets a race plan. A team plan, its roster screen and its studies cost
          some minutes a course.'
        title: Courses
      drafting:
        default: data/drafting.csv
        description: 'The drafting table: drag fraction of the solo CdA by position for lines of 1 to
          8 riders at each wheel gap, with sources.'
        title: Drafting
        type: string
      gap:
        default: nominal
        description: 'Which wheel gap of the drafting table the line rides: its nominal one (0.15 m) or
          an end of the studies'' range (0.05 m, 1.0 m).'
        enum:
        - nominal
        - range_low
        - range_high
        title: Gap
        type: string
      drift_back_mps:
        default: 2.0
        description: 'How much slower the leader who swings off rides while the line passes him [m/s];
          he is out of the draft for (riders - 1) x (1.85 m + gap) / this (5 s for a line of six at 0.15
          m). An assumption: a rider drifting back at 7 km/h below the line''s speed.'
        exclusiveMinimum: 0.2
        maximum: 10
        title: Drift Back Mps
        type: number
      pull_choices_m:
        default:
        - 0
        - 200
        - 400
        - 600
        - 800
        - 1000
        - 1200
        - 1400
        - 1600
        description: 'Pull lengths the search moves between [m] (0: the rider never leads).'
        items:
          maximum: 20000
          minimum: 0
          type: number
        minItems: 2
        title: Pull Choices M
        type: array
      drop_fractions:
        default:
        - 0.5
        - 0.65
        - 0.8
        - 0.9
        description: Where a rider may be planned to drop, as fractions of the course.
        items:
          exclusiveMaximum: 1
          exclusiveMinimum: 0
          type: number
        title: Drop Fractions
        type: array
      max_rounds:
        default: 50
        description: Most rounds of the plan's descent.
        maximum: 10000
        minimum: 0
        title: Max Rounds
        type: integer
      max_evaluations:
        default: 9000
        description: 'Races of the line after which the plan''s search stops (half for the grid''s descents,
          the rest for the refinement; it stops at most one decision''s races past it): the same plan
          on any machine. 9,000 is about what the former 45 s wall-time budget reached on the demo hilly
          loop on a 2-core AMD EPYC (9,178 races in 45.9 s; 7,255 on Tokyo).'
        maximum: 10000000
        minimum: 1
        title: Max Evaluations
        type: integer
      time_budget_s:
        anyOf:
        - exclusiveMinimum: 0
          type: number
        - type: 'null'
        default: null
        description: 'Optional safety cap on the plan''s search [s] of wall time, off (null) by default:
          where a search it stops ends depends on the machine''s speed and load, so two runs may differ.'
        title: Time Budget S
      studies:
        default: true
        description: 'The report''s team studies: every team on every course planned again with no drops,
          timed on its third rider, and at each end of the drafting table''s range of gaps, against its
          plan and the plan''s baselines (a figure and a table each).'
        title: Studies
        type: boolean
      squad_max_evaluations:
        default: 2000
        description: 'Races of the line after which the search of each team the roster screen plans stops,
          when the roster is larger than the team''s size; the chosen team is then planned again with
          max_evaluations. 2,000 is about what the former 10 s budget reached per team on the demo hilly
          loop on a 2-core AMD EPYC (the 45 s plan: 9,178 races).'
        maximum: 10000000
        minimum: 1
        title: Squad Max Evaluations
        type: integer
      squad_time_budget_s:
        anyOf:
        - exclusiveMinimum: 0
          type: number
        - type: 'null'
        default: null
        description: Optional safety cap on the search of each team of the roster screen [s] of wall time,
          off (null) by default (see time_budget_s).
        title: Squad Time Budget S
      squad_chunks:
        default: 4
        description: 'Chunks the roster screen''s teams are split into (round-robin in order of their
          lower bound), each screened on its own (a job of the pipeline each) and gathered: the best over
          the chunks. A one-job run screens the same chunks in turn, so the chosen team and its plan are
          the same.'
        maximum: 10000
        minimum: 1
        title: Squad Chunks
        type: integer
    title: TeamConfig
    type: object
  TreeConfig:
    additionalProperties: false
    description: Tree search settings.
    properties:
      n:
        default: 1000
        description: Random completions per level and segment.
        minimum: 1
        title: N
        type: integer
      k:
        default: 10
        description: A level is scored by its k-th best completion (k <= n).
        minimum: 1
        title: K
        type: integer
    title: TreeConfig
    type: object
  ValidationConfig:
    additionalProperties: false
    description: 'Predicted intervals against real finishing times (the reference data folder is the top-level
      shared_data).


      Each race is a Monte Carlo over its uncertain inputs, for the configured model and the paper''s.'
    properties:
      race_days:
        default: data/race-days.yaml
        description: Race-day conditions of every validation race (weather, road), each value with its
          source or marked assumed, and its spread.
        title: Race Days
        type: string
      priors:
        default: data/input-priors.yaml
        description: Distributions of the uncertain inputs (CdA, C_rr, masses, drivetrain, grip, the rider's
          curve), each with why.
        title: Priors
        type: string
      samples:
        default: 1000
        description: Monte Carlo draws per race-day entry (a race and its rider) and model.
        minimum: 1
        title: Samples
        type: integer
      seed:
        default: 2229048
        description: Seed of the Monte Carlo (numpy needs it >= 0).
        minimum: 0
        title: Seed
        type: integer
      reoptimise_check:
        default: 3
        description: Draws re-optimised for their own conditions, to measure what racing the nominal plan
          scaled to the draw's CP gives away.
        minimum: 0
        title: Reoptimise Check
        type: integer
      ride:
        default: fastest-multiple
        description: 'How each draw rides the nominal plan: its targets times the multiple with which
          the draw''s rider finishes soonest (under curve, the highest that never empties him before the
          line), or times its CP over the nominal CP (a draw with another mix of CP and W'' then empties
          early or finishes with energy to spare).'
        enum:
        - fastest-multiple
        - cp-scaled
        title: Ride
        type: string
      paper_model:
        additionalProperties:
          anyOf:
          - type: string
          - type: boolean
          - type: integer
          - type: number
        description: Model parameters of the paper's model, the second model of the validation table.
        title: Paper Model
        type: object
    title: ValidationConfig
    type: object
  WeatherScenario:
    additionalProperties: false
    description: 'One race-day weather: constant, or a forecast''s (:class:`ttpace.params.forecast_config.ForecastKeys`).'
    properties:
      forecast:
        anyOf:
        - type: string
        - type: 'null'
        default: null
        description: 'Forecast file (Open-Meteo forecast or ensemble JSON, or the plain forecast CSV;
          see the README) whose weather this scenario races: the wind, air and rain the rider meets at
          each point at the hour he passes it (its control member). It replaces the scenario''s wind,
          air and rain, which may then not be set. Empty: the scenario''s constant weather.'
        title: Forecast
      start:
        anyOf:
        - type: string
        - type: 'null'
        default: null
        description: The rider's start, ISO 8601 with its UTC offset (e.g. 2026-06-14T14:00+02:00); needed
          with forecast.
        title: Start
      courses:
        default: []
        description: 'Courses this scenario is planned on (a forecast is for one place); empty: every
          course.'
        items:
          type: string
        title: Courses
        type: array
      wind_speed_mps:
        default: 0.0
        description: 'Wind speed [m/s]. Range [0, 120] m/s: the strongest surface gust measured is 113
          m/s.'
        maximum: 120.0
        minimum: 0.0
        title: Wind Speed Mps
        type: number
        unit: m/s
      wind_from_deg:
        default: 0.0
        description: 'Direction the wind blows from [deg clockwise from north]. Range [-360, 360] deg:
          a direction, one turn either way from north (clockwise).'
        maximum: 360.0
        minimum: -360.0
        title: Wind From Deg
        type: number
        unit: deg
      rain:
        default: false
        description: 'Wet road: C_rr x 1.3 and the wet corner limits; under ''realistic'' the lateral-grip
          limit 0.6 g -> 0.4 g and braking 4.8 -> 2.4 m/s^2, under ''paper'' static friction 0.8 -> 0.55
          (ttpace.model.physics.resolve).'
        title: Rain
        type: boolean
      temperature_c:
        anyOf:
        - maximum: 50.0
          minimum: -40.0
          type: number
        - type: 'null'
        default: null
        description: "Air temperature [deg C]; empty: the model's default. Range [-40, 50] \xB0C: the\
          \ air a race is ridden in; no race is held beyond -40..50 \xB0C."
        title: Temperature C
        unit: "\xB0C"
      pressure_hpa:
        anyOf:
        - maximum: 1100.0
          minimum: 850.0
          type: number
        - type: 'null'
        default: null
        description: 'Sea-level pressure [hPa]; empty: the model''s default. Range [850, 1100] hPa: sea-level
          pressure records are 870 and 1084 hPa.'
        title: Pressure Hpa
        unit: hPa
      relative_humidity:
        anyOf:
        - maximum: 1.0
          minimum: 0.0
          type: number
        - type: 'null'
        default: null
        description: 'Relative humidity [0-1]; empty: the model''s default. Range [0, 1]: a fraction,
          0 to 1.'
        title: Relative Humidity
        unit: '-'
    title: WeatherScenario
    type: object
  WindGridConfig:
    additionalProperties: false
    description: Grid of winds a plan is raced in.
    properties:
      speeds_mps:
        default:
        - 0.0
        - 2.5
        - 5.0
        - 7.5
        - 10.0
        description: Wind speeds [m/s].
        items:
          maximum: 60
          minimum: 0
          type: number
        minItems: 1
        title: Speeds Mps
        type: array
      directions:
        default: 16
        description: Number of evenly spaced directions.
        maximum: 3600
        minimum: 1
        title: Directions
        type: integer
    title: WindGridConfig
    type: object
additionalProperties: false
description: ttpace pipeline configuration (config.yaml). Unknown keys are errors.
properties:
  tracks_dirs:
    default:
    - data/tracks
    description: Folders searched for courses, NAME.gpx or NAME.profile.csv (distance_m, elevation_m).
    items:
      type: string
    minItems: 1
    title: Tracks Dirs
    type: array
  riders_dir:
    default: data/riders
    description: Folder of rider cards NAME.yaml with their power curves NAME.mmp.csv.
    title: Riders Dir
    type: string
  courses:
    default: []
    description: Course names to run; empty runs every course found.
    items:
      type: string
    title: Courses
    type: array
  riders:
    default: []
    description: Rider names to run; empty runs every rider found.
    items:
      type: string
    title: Riders
    type: array
  weathers:
    default: []
    description: Weather scenario names to run (keys of `weather`); empty runs every scenario.
    items:
      type: string
    title: Weathers
    type: array
  course:
    $ref: '#/$defs/CourseConfig'
  model:
    $ref: '#/$defs/ModelConfig'
  weather:
    additionalProperties:
      $ref: '#/$defs/WeatherScenario'
    description: Weather scenarios, name -> wind and rain. Plans are made for every scenario.
    minProperties: 1
    title: Weather
    type: object
  optimizer:
    $ref: '#/$defs/OptimizerConfig'
  bound:
    $ref: '#/$defs/BoundConfig'
  studies:
    $ref: '#/$defs/StudiesConfig'
  report:
    $ref: '#/$defs/ReportConfig'
  validation:
    $ref: '#/$defs/ValidationConfig'
  team:
    $ref: '#/$defs/TeamConfig'
  robust:
    $ref: '#/$defs/RobustConfig'
  shared_data:
    default: ../shared/data
    description: Folder of the reference data (real courses, race results) for validation; $TTPACE_SHARED_DATA
      overrides it. When absent, validation reports that it is absent.
    title: Shared Data
    type: string
title: Config
type: object
