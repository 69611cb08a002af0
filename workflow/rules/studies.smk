# Studies: every rider's plans on every course raced in other winds, in rain and
# with missed targets; the plans drawn together; the tree search's convergence.


rule study:
    input:
        course="results/courses/{course}.parquet",
        segments="results/courses/{course}.segments.csv",
        rider="results/riders/{rider}.json",
        card=rider_card,
        plans=lambda wc: expand(
            "results/plans/{{rider}}/{{course}}/{weather}.csv",
            weather=weathers_for(wc.course),
        ),
    output:
        summary="results/studies/{rider}/{course}/summary.json",
        tables=multiext(
            "results/studies/{rider}/{course}/",
            "wind-grid.parquet",
            "random-winds.parquet",
            "missed-targets.parquet",
            "rain.csv",
        ),
        figures=expand(
            "results/report/figures/{kind}-{{rider}}-{{course}}.{ext}",
            kind=["wind-grid", "random-winds", "missed-targets"],
            ext=["png", "svg"],
        ),
    params:
        s=config["studies"],
        stretch=study_stretch_arg(),
        speeds=",".join(str(v) for v in config["studies"]["wind_grid"]["speeds_mps"]),
    threads: 2
    conda:
        "../envs/ttpace.yaml"
    log:
        "results/logs/study/{rider}/{course}.log",
    benchmark:
        "results/benchmarks/study/{rider}/{course}.tsv"
    shell:
        "NUMBA_NUM_THREADS={threads} ttpace study --course {input.course} --segments {input.segments}"
        " --rider {input.rider} --rider-card {input.card} --plans {input.plans}"
        " --speeds {params.speeds} --directions {params.s[wind_grid][directions]}"
        " --random-winds {params.s[random_winds]} --missed {params.s[missed_targets][races]}"
        " --sd-fraction {params.s[missed_targets][sd_fraction]} {params.stretch}"
        " --seed {params.s[seed]} --name {wildcards.rider}-{wildcards.course}"
        " --outdir results/studies/{wildcards.rider}/{wildcards.course}"
        " --figures results/report/figures > {log} 2>&1"


rule strategies_figure:
    input:
        course="results/courses/{course}.parquet",
        plans=expand("results/plans/{rider}/{{course}}/{{weather}}.csv", rider=RIDERS),
        traces=expand("results/plans/{rider}/{{course}}/{{weather}}.trace.parquet", rider=RIDERS),
    output:
        report(
            multiext("results/report/figures/strategy-{course}-{weather}", ".png", ".svg"),
            caption="../report/strategy.rst",
            category="Plans",
            subcategory="{course}",
        ),
    conda:
        "../envs/ttpace.yaml"
    log:
        "results/logs/strategies_figure/{course}-{weather}.log",
    benchmark:
        "results/benchmarks/strategies_figure/{course}-{weather}.tsv"
    shell:
        "ttpace plot-strategies --course {input.course} --plans {input.plans} --name {wildcards.course}"
        " --weather {wildcards.weather}"
        " --figure results/report/figures/strategy-{wildcards.course}-{wildcards.weather} > {log} 2>&1"


rule convergence:
    input:
        course=f"results/courses/{CONVERGENCE_COURSE}.parquet",
        segments=f"results/courses/{CONVERGENCE_COURSE}.segments.csv",
        rider=f"results/riders/{CONVERGENCE_RIDER}.json",
        card=RIDER_CARDS.get(CONVERGENCE_RIDER, []),
    output:
        data="results/studies/convergence.parquet",
        table=report(
            multiext("results/report/tables/convergence", ".csv", ".md"),
            caption="../report/convergence.rst",
            category="Optimiser",
        ),
        figure=report(
            multiext("results/report/figures/convergence", ".png", ".svg"),
            caption="../report/convergence.rst",
            category="Optimiser",
        ),
    params:
        model=model_param_args("calm" if "calm" in WEATHER else None),
        ns=",".join(str(n) for n in config["studies"]["convergence"]["n"]),
        o=config["optimizer"],
    threads: 2
    conda:
        "../envs/ttpace.yaml"
    log:
        "results/logs/convergence.log",
    benchmark:
        "results/benchmarks/convergence.tsv"
    shell:
        "NUMBA_NUM_THREADS={threads} ttpace convergence --course {input.course}"
        " --segments {input.segments} --rider {input.rider} --rider-card {input.card} {params.model}"
        " --ns {params.ns} --k {params.o[tree][k]} --seed {params.o[seed]}"
        " --level-count {params.o[levels][count]} --low-cp-fraction {params.o[levels][low_cp_fraction]}"
        " --high-cp-fraction {params.o[levels][high_cp_fraction]} --name {CONVERGENCE_COURSE}"
        " -o {output.data} --table results/report/tables/convergence"
        " --figure results/report/figures/convergence > {log} 2>&1"
