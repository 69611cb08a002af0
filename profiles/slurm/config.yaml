# Snakemake profile for a SLURM cluster: `snakemake --profile profiles/slurm`.
# Needs the executor plugin: `pip install -e '.[slurm]'` (snakemake-executor-plugin-slurm).
# Set slurm_partition (and slurm_account if your site needs one: the plugin guesses one
# otherwise) for your cluster. Each rule says what one of its jobs needs (threads, mem_mb,
# runtime in minutes: workflow/rules/*.smk); this file only says how jobs are packed.
executor: slurm
jobs: 50
latency-wait: 60
retries: 1
rerun-incomplete: true
default-resources:
  slurm_partition: "standard"
# A season's sweep is thousands of jobs of a few seconds each (a plan takes 5-15 s); one
# SLURM job apiece would spend more time queued and starting Python than running. The
# small jobs of a kind are packed into group jobs of up to 40 (group-components), each
# run by one Snakemake inside one SLURM job, so that 2,000 plans are 50 cluster jobs of
# about seven minutes each (a plan's 5-15 s and the job step's start, one after another).
# The bounds (30 s to minutes each, one a plan) go ten to a group job. A roster screen's
# chunks (a few teams' searches each, team_squad_chunk) go with the plans. The big jobs
# (validation races, the convergence study's n, team plans and their variants, robust
# plans) stay one job each.
groups:
  bound: bounds
  paper_bound: bounds
  course: inputs
  fit_rider: inputs
  plan: plans
  team_squad_chunk: plans
  paper_plan: plans
  race_plan: pages
  robust_race_plan: pages
  plan_page: pages
  team_page: pages
  export_workout: pages
  export_course: pages
  wind_grid: studies
  random_winds: studies
  missed_targets: studies
  rain_table: studies
  strategies_figure: studies
  race_plan_missed_targets: studies
  bound_study: studies
  plan_vs_curve_figure: report
  laps_table: report
  plans_table: report
  studies_tables: report
  rider_assumptions: report
  riders_report: report
  report_index: report
  robust_report: report
  team_study: report
# One job at a time in a group job: the SLURM plugin runs a group's jobs one after another
# (--jobs 1 in the job: snakemake-executor-plugin-slurm issue 469, open), so a group job that
# asked for more than one job's cores would leave them idle. mem_mb is a group job's own pool
# (Snakemake's local resource scope): 1,000 MB, one job's, makes each group job one core, one
# job's memory and the sum of its jobs' run times, and the cluster runs many groups at once.
resources:
  mem_mb: 1000
group-components:
  bounds: 10
  inputs: 40
  plans: 40
  pages: 40
  studies: 40
  report: 10
