# Bound stage: (course, rider, weather) -> the continuous bound (ttpace bound), the least
# time of any power profile in the same model, once per plan; the plan jobs read it and
# record their gap to it (bound_s, gap_to_bound_s).


rule bound:
    input:
        course="results/courses/{course}.parquet",
        rider="results/riders/{rider}.json",
        card=rider_card,
    output:
        profile="results/bounds/{rider}/{course}/{weather}.csv",
        summary="results/bounds/{rider}/{course}/{weather}.json",
    log:
        "results/logs/bound/{rider}/{course}/{weather}.log",
    benchmark:
        "results/benchmarks/bound/{rider}/{course}/{weather}.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    # IPOPT's solve: 10-60 s on the demo courses at the 100 m grid, 11 min on Tokyo's 44 km in
    # the realistic physics (BENCHMARKS.md, the bound's rounds); 340-405 MB resident in the
    # pipeline tests' bound jobs, so one job's 1,000 MB as the others (a group job's pool).
    resources:
        mem_mb=1000,
        runtime=30,
    params:
        settings=lambda wc: settings("model", "bound", weather=wc.weather),
    shell:
        "NUMBA_NUM_THREADS={threads} ttpace bound --course {input.course}"
        " --rider {input.rider} --rider-card {input.card} --settings {params.settings:q}"
        " --weather {wildcards.weather} -o {output.profile} > {log} 2>&1"


# The bound of the paper-model plans (studies.fatigue).
use rule bound as paper_bound with:
    output:
        profile="results/paper-bounds/{rider}/{course}/{weather}.csv",
        summary="results/paper-bounds/{rider}/{course}/{weather}.json",
    log:
        "results/logs/paper_bound/{rider}/{course}/{weather}.log",
    benchmark:
        "results/benchmarks/paper_bound/{rider}/{course}/{weather}.tsv"
    params:
        settings=lambda wc: settings("model", "bound", weather=wc.weather, paper=True),


# The report's bound study (bound.study): the discrete plan's gap to the bound of its race as
# the segments and levels grow, and the pipeline's plan against the bound's profile.
rule bound_study:
    input:
        unpack(lambda wildcards: RUN.bound_study_inputs()),
    output:
        table="results/report/tables/bound-gap.md",
        figure=report(
            "results/report/figures/bound-gap.png",
            caption="../report/bound_gap.rst",
            category="How far from the best possible",
        ),
        profile=report(
            "results/report/figures/bound-profile.png",
            caption="../report/bound_profile.rst",
            category="How far from the best possible",
        ),
    log:
        "results/logs/bound_study.log",
    benchmark:
        "results/benchmarks/bound_study.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    # 30 DP plans and 6 refinements on the demo loop: 33-50 s, 1 to 80 segments.
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        settings=settings("model", "optimizer", "bound", weather=RUN.race_plan_weather),
        weather=RUN.race_plan_weather,
        name=f"{RUN.config['bound']['study']['rider']} on {RUN.config['bound']['study']['course']},"
        f" {RUN.race_plan_weather}",
    shell:
        "NUMBA_NUM_THREADS={threads} ttpace step bound-study --course {input.course}"
        " --segments {input.segments} --rider {input.rider} --rider-card {input.card}"
        " --settings {params.settings:q} --weather {params.weather}"
        " --bound {input.bound} --plan {input.plan} --name {params.name:q}"
        " --table results/report/tables/bound-gap --figure results/report/figures/bound-gap"
        " --profile-figure results/report/figures/bound-profile > {log} 2>&1"
