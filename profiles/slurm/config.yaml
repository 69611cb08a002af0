# Snakemake profile for a SLURM cluster: `snakemake --profile profiles/slurm`.
# Needs the executor plugin: `pip install snakemake-executor-plugin-slurm`.
# Set slurm_partition (and slurm_account if your site needs one) for your cluster.
executor: slurm
jobs: 50
latency-wait: 60
retries: 1
rerun-incomplete: true
default-resources:
  slurm_partition: "standard"
  mem_mb: 1000
  runtime: 10
set-threads:
  plan: 2
  wind_grid: 2
  random_winds: 2
  missed_targets: 2
  convergence: 2
  validation: 2
set-resources:
  course:
    mem_mb: 1000
    runtime: 5
  fit_rider:
    mem_mb: 1000
    runtime: 5
  riders_report:
    mem_mb: 1000
    runtime: 5
  plan:
    mem_mb: 2000
    runtime: 15
  wind_grid:
    mem_mb: 2000
    runtime: 15
  random_winds:
    mem_mb: 3000
    runtime: 20
  missed_targets:
    mem_mb: 2000
    runtime: 15
  rain_table:
    mem_mb: 1000
    runtime: 10
  strategies_figure:
    mem_mb: 1000
    runtime: 5
  convergence:
    mem_mb: 2000
    runtime: 30
  validation:
    mem_mb: 2000
    runtime: 30
  race_plan:
    mem_mb: 1000
    runtime: 5
  studies_tables:
    mem_mb: 1000
    runtime: 5
  report_index:
    mem_mb: 1000
    runtime: 5
