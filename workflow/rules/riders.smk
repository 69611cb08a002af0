# Rider stage: power curve (+ rider card) -> fitted Omni-PD rider, figure and model table.


rule fit_rider:
    input:
        mmp=rider_curve,
        card=rider_card,
    output:
        "results/riders/{rider}.json",
    conda:
        "../envs/ttpace.yaml"
    log:
        "results/logs/fit_rider/{rider}.log",
    benchmark:
        "results/benchmarks/fit_rider/{rider}.tsv"
    shell:
        "ttpace fit {input.mmp} --card {input.card} -o {output} > {log} 2>&1"


rule riders_report:
    input:
        expand("results/riders/{rider}.json", rider=RIDERS),
    output:
        figure=report(
            multiext("results/report/figures/riders-power-duration", ".png", ".svg"),
            caption="../report/riders.rst",
            category="Riders",
        ),
        table=report(
            multiext("results/report/tables/rider-models", ".csv", ".md"),
            caption="../report/rider_models.rst",
            category="Riders",
        ),
    conda:
        "../envs/ttpace.yaml"
    log:
        "results/logs/riders_report.log",
    benchmark:
        "results/benchmarks/riders_report.tsv"
    shell:
        "ttpace riders-report {input} --figure results/report/figures/riders-power-duration"
        " --table results/report/tables/rider-models > {log} 2>&1"
