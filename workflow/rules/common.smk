# The run, planned once when the workflow is read (ttpace.pipeline.plan_run): the checked
# config, the courses, riders and weathers it covers, and every file it makes. Here only
# the glue the rules use: settings(), the input functions and the wildcard constraints.
import logging
import sys

from ttpace.base.errors import InputError
from ttpace.pipeline import plan_run, wildcard_pattern

# What the package warns of while the workflow is read (a card left out, a race day found
# nowhere) in the command line's form: without a handler Python printed the bare message.
_ttpace_handler = logging.StreamHandler(sys.stderr)
_ttpace_handler.setFormatter(logging.Formatter("ttpace: %(levelname)s: %(message)s"))
logging.getLogger("ttpace").addHandler(_ttpace_handler)

# A bad key or value, a course, card, curve or race day the run cannot use: one line,
# before any job runs, instead of a failure in every job.
try:
    RUN = plan_run(config)
except InputError as exc:
    sys.exit(f"ttpace: error: {exc}")
# Rules and report captions see every default, resolved.
config.update(RUN.config)
settings = RUN.settings
all_targets = RUN.all_targets


def rider_card(wildcards):
    return RUN.card_of(wildcards.rider)


def rider_curve(wildcards):
    return RUN.rider_curve(wildcards.rider)


def team_file(wildcards):
    return RUN.team_files[wildcards.team]


def team_riders(wildcards):
    return [f"results/riders/{r}.json" for r in RUN.team_rosters[wildcards.team]]


# A team whose roster is larger than its size is screened for its best team in
# team.squad_chunks chunks, a job each (workflow/rules/teams.smk), gathered by its plan.
def team_squad_parts(wildcards):
    if not RUN.is_screened(wildcards.team):
        return []
    return expand(
        "results/team-squads/{team}/{course}/chunk{chunk}.json",
        team=wildcards.team,
        course=wildcards.course,
        chunk=range(1, config["team"]["squad_chunks"] + 1),
    )


def squad_parts_option(wildcards, input):
    return f"--squad-parts {' '.join(input.parts)}" if input.parts else ""


def course_file(wildcards):
    return RUN.course_files[wildcards.course]


# What a job asks a cluster for (each step of the workflow states it: threads, mem_mb and a
# run time in minutes): one thread (NUMBA_NUM_THREADS={threads}: the kernel gives the same bits
# on any count), 1,000 MB against the largest resident set of a full run, 375 MB (the
# validation; every other job 213-360 MB), and a run time of at least five times the longest
# job of its kind in a full run on this 2-core machine (5 min; 15 for a team plan, a
# validation race, a convergence n). Local runs ignore the run time; SLURM kills a job that
# outlives it. (The word for a step is kept out of this comment: `snakemake --lint` reads it
# as one, in a file of functions.)
# Names contain dashes, so file patterns like strategy-{course}-{weather} need the lists.
wildcard_constraints:
    course=wildcard_pattern(RUN.course_files),
    rider=wildcard_pattern({*RUN.riders, *RUN.fit_cards}),
    team=wildcard_pattern(RUN.team_files),
    weather=wildcard_pattern(RUN.weather),
    entry=wildcard_pattern(RUN.validation_days),
    n=r"\d+",
    chunk=r"\d+",


def plan_bound(folder, ext):
    """The bound a plan job reads (workflow/rules/bounds.smk), for the plans RUN.bounded says."""

    def bound_file(wildcards):
        if not RUN.bounded(wildcards.course, wildcards.weather):
            return []
        return f"results/{folder}/{wildcards.rider}/{wildcards.course}/{wildcards.weather}.{ext}"

    return bound_file


def bound_option(wildcards, input):
    return f"--bound {input.bound}" if input.bound else ""
