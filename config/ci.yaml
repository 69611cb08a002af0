# CI: one demo course and two real courses of ../shared/data (the validation and the
# convergence study run on the real Tokyo courses), two riders, four weathers (the sample
# forecast among them, planned on demo-hilly-loop only) and the
# studies cut down so the run stays short.
tracks_dirs: [data/tracks, ../shared/data/courses]
# Three courses of the eight, one of each kind, so that every rule and every figure and
# table of the report is made at least once on a demo course and on real ones:
# demo-hilly-loop (demo GPX: climb, hairpins, every heading), tokyo2020-women-itt (real
# GPX: a validation race's course, with its FIT course export) and flanders2021-men-itt
# (real profile course: no headings, so calm and rain only, no FIT course). Cut:
# demo-park-loop and demo-flat-p2p (the same rules on another demo course; demo-park-loop
# runs every rule in tests/test_pipeline.py), tokyo2020-men-itt, its profile twin and
# riderman-bad-duerrheim-itt (the same rules on another real course; tokyo2020-men-itt is
# still gridded for the convergence study and, with the other two validation courses, for
# the validation, which tracks_dirs above brings in whatever `courses` says). Every rule
# of the full run still runs (the same 23 rules, `all` included, three of them `use rule`
# copies), on 103 jobs instead of 176 (`snakemake -n` on a clean checkout, with and
# without this file). When it was 101 jobs against 251, their benchmarks from a full CI
# run added up to 796 s of job time against 2,060 s (19 min on 2 cores); most jobs take
# 5-10 s, so the run scales with the job count.
courses: [demo-hilly-loop, tokyo2020-women-itt, flanders2021-men-itt]
riders: [ganna, dygert]
weathers: [calm, wind-toward-north-10, rain, sample-forecast]
studies:
  wind_grid: {speeds_mps: [0, 5, 10], directions: 8}
  random_winds: 2000
  missed_targets: {races: 300}
  convergence: {n: [100, 300]}
# 150 draws per race and model keep the validation job to some 20 s a race (each draw's ride is
# searched: 3 rounds of 63 multiples); the README's intervals come from the full 1,000 of config.yaml.
validation: {samples: 150}
# The team plans (workflow/rules/teams.smk) on a shorter search, in races of the line (the
# same plans on any node, so the SLURM run's equal the local run's): 2,000 a plan and 300 a
# team of the roster screen, about the 10 s and 1.5 s the former wall-time budgets gave here
# (the full run's 45 s plan reached 9,178 races on the demo hilly loop), the demo squad's
# 7 teams screened in 4 chunks. On the demo hilly loop only (its climb, hairpins and every heading
# of wind: the hardest of the three for a line): the team rules run on the real courses in the
# tests and the full run, and on all three here they were 39 of the run's 173 jobs and 288 s of its
# 911 s of job time (a full CI run's benchmarks), paid twice (CI runs the pipeline again on SLURM).
team: {max_evaluations: 2000, squad_max_evaluations: 300, squad_chunks: 4, courses: [demo-hilly-loop]}
# The robust plan (workflow/rules/robust.smk, the sample forecast's 31 members) on 5 draws of
# missed targets and form, not 20: 155 race days, a job of about half a minute.
robust: {draws: 5}
# The bounds the plans record their gap to on a coarser grid (corners still on their cells),
# and on the demo loop only, in the race-plan weather as config.yaml has it: a bound there took
# 30 s (372 IPOPT iterations), and the 32 of all three courses would have doubled the run
# (twice over: CI runs the pipeline again on SLURM).
bound: {grid_m: 200.0, courses: [demo-hilly-loop]}
