# ttpace: from GPX courses, rider power curves and weather to race plans and a report.
from snakemake.utils import min_version

min_version("8.0")


configfile: "config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/courses.smk"
include: "workflow/rules/riders.smk"
include: "workflow/rules/bounds.smk"
include: "workflow/rules/plans.smk"
include: "workflow/rules/studies.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/export.smk"
include: "workflow/rules/teams.smk"
include: "workflow/rules/robust.smk"


rule all:
    default_target: True
    input:
        all_targets(),


# The warnings that matter (a plan above the rider's record, a small W', a fitted curve above
# the best on record), which the rule logs alone said: printed where the user looks.
onsuccess:
    from ttpace.outputs.run_warnings import print_run_warnings

    print_run_warnings(*RUN.warning_sources())
