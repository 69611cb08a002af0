# Report: race plans for the top tube, validation against real races, summary
# tables and the index page.


rule race_plan:
    input:
        course="results/courses/{course}.parquet",
        segments="results/courses/{course}.segments.csv",
        plan=f"results/plans/{{rider}}/{{course}}/{RUN.race_plan_weather}.csv",
        study="results/plans/{rider}/{course}/missed-targets.json",
        card=rider_card,
        head_unit=lambda wc: RUN.head_unit_files(wc.rider, wc.course),  # the page lists them
    output:
        report(
            multiext(
                "results/report/race-plans/race-plan-{rider}-{course}", ".png", ".pdf"
            ),
            caption="../report/race_plan.rst",
            category="Race plans",
            subcategory="{rider}",
        ),
    log:
        "results/logs/race_plan/{rider}-{course}.log",
    benchmark:
        "results/benchmarks/race_plan/{rider}-{course}.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "ttpace step race-plan --course {input.course} --segments {input.segments} --plan {input.plan}"
        " --study {input.study} --rider-card {input.card} --course-name {wildcards.course}"
        f" --weather {RUN.race_plan_weather}"
        " -o results/report/race-plans/race-plan-{wildcards.rider}-{wildcards.course} > {log} 2>&1"


# The plan's page for a browser beside its PNG and PDF: one self-contained HTML file
# (plotly.js inlined: it opens offline and sends no request).
rule plan_page:
    input:
        course="results/courses/{course}.parquet",
        plan=multiext(
            f"results/plans/{{rider}}/{{course}}/{RUN.race_plan_weather}",
            ".csv",
            ".json",
            ".trace.parquet",
        ),
        card=rider_card,
    output:
        report(
            "results/report/race-plans/race-plan-{rider}-{course}.html",
            caption="../report/plan_page.rst",
            category="Race plans",
            subcategory="{rider}",
        ),
    log:
        "results/logs/plan_page/{rider}-{course}.log",
    benchmark:
        "results/benchmarks/plan_page/{rider}-{course}.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        weather=RUN.race_plan_weather,
        tiles="--tiles" if config["report"]["page_tiles"] else "",
    shell:
        "ttpace step plan-page --course {input.course} --plan {input.plan[0]} --rider-card {input.card}"
        " --course-name {wildcards.course} --weather {params.weather} {params.tiles} -o {output} > {log} 2>&1"


rule team_page:
    input:
        course="results/courses/{course}.parquet",
        plan="results/teams/{team}/{course}",
    output:
        report(
            "results/report/race-plans/team-plan-{team}-{course}.html",
            caption="../report/plan_page.rst",
            category="Race plans",
            subcategory="{team}",
        ),
    log:
        "results/logs/team_page/{team}-{course}.log",
    benchmark:
        "results/benchmarks/team_page/{team}-{course}.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        tiles="--tiles" if config["report"]["page_tiles"] else "",
    shell:
        "ttpace step team-page --course {input.course} --plan {input.plan}"
        " --course-name {wildcards.course} {params.tiles} -o {output} > {log} 2>&1"


# Lap by lap (Tokyo's two laps when the reference data is there): time, work and
# mean power of each lap, the laps found where the track passes the start again.
rule laps_table:
    input:
        course=f"results/courses/{RUN.convergence_course}.parquet",
        plans=[
            f"results/{kind}/{RUN.convergence_rider}/{RUN.convergence_course}/{RUN.race_plan_weather}.csv"
            for kind in ("paper-plans", "plans")
        ],
    output:
        report(
            multiext("results/report/tables/laps", ".csv", ".md"),
            caption="../report/laps.rst",
            category="Plans",
        ),
    log:
        "results/logs/laps_table.log",
    benchmark:
        "results/benchmarks/laps_table.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "ttpace step laps --course {input.course} --plans {input.plans}"
        " --table results/report/tables/laps > {log} 2>&1"


rule plans_table:
    input:
        plans=RUN.plan_files(),
        summaries=[f.replace(".csv", ".json") for f in RUN.plan_files()],
    output:
        report(
            multiext("results/report/tables/plans", ".csv", ".md"),
            caption="../report/plans.rst",
            category="Plans",
        ),
    log:
        "results/logs/plans_table.log",
    benchmark:
        "results/benchmarks/plans_table.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "ttpace step plans-table --plans {input.plans} --table results/report/tables/plans > {log} 2>&1"


rule studies_tables:
    input:
        RUN.study_files(),
    output:
        report(
            expand(
                "results/report/tables/{table}.{ext}",
                table=["rain", "missed-targets", "random-winds"],
                ext=["csv", "md"],
            ),
            caption="../report/studies.rst",
            category="Studies",
        ),
    log:
        "results/logs/studies_tables.log",
    benchmark:
        "results/benchmarks/studies_tables.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "ttpace step studies-tables {input} --outdir results/report/tables > {log} 2>&1"


# Validation: the entries of the race-day file (a race and its rider) whose course and
# rider are in the run (config/ci.yaml adds the real courses of ../shared/data to
# tracks_dirs), each a Monte Carlo over its uncertain inputs, with the configured model
# and the paper's.
rule rider_assumptions:
    input:
        priors=config["validation"]["priors"],
        cards=RUN.all_rider_cards,
        curves=[c.replace(".yaml", ".mmp.csv") for c in RUN.all_rider_cards],
    output:
        report(
            multiext("results/report/tables/rider-assumptions", ".csv", ".md"),
            caption="../report/validation.rst",
            category="Validation",
        ),
    log:
        "results/logs/rider_assumptions.log",
    benchmark:
        "results/benchmarks/rider_assumptions.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        riders_dir=lambda w, input: os.path.dirname(input.cards[0]),
    shell:
        "ttpace step rider-assumptions --riders-dir {params.riders_dir} --priors {input.priors}"
        " -o results/report/tables/rider-assumptions > {log} 2>&1"


# The validation: one job a race (each race's draws are seeded by its own name, so the jobs
# are independent and a cluster spreads them), then one that gathers them into the table,
# figure and draws one job on every race would have made, to the bit
# (tests/test_validation.py, test_races_validated_apart_and_gathered_...).
rule validation_race:
    input:
        race_days=config["validation"]["race_days"],
        priors=config["validation"]["priors"],
        # Absent reference data: the job writes that it is absent (an error under CI=true).
        results=[RUN.race_results] if os.path.exists(RUN.race_results) else [],
        card=lambda wc: RUN.rider_cards[RUN.validation_days[wc.entry].rider],
        curve=lambda wc: RUN.rider_curve(RUN.validation_days[wc.entry].rider),
        fit=lambda wc: f"results/riders/{RUN.validation_days[wc.entry].rider}.json",
        course=lambda wc: f"results/courses/{RUN.validation_days[wc.entry].course}.parquet",
        segments=lambda wc: f"results/courses/{RUN.validation_days[wc.entry].course}.segments.csv",
    output:
        part=multiext("results/validation/races/{entry}", ".parquet", ".json"),
        table=multiext("results/validation/races/{entry}", ".csv", ".md"),
        figure=multiext("results/validation/races/{entry}-intervals", ".png", ".svg"),
        tornado=report(
            multiext(
                "results/report/figures/validation-tornado-{entry}", ".png", ".svg"
            ),
            caption="../report/validation.rst",
            category="Validation",
        ),
    log:
        "results/logs/validation_race/{entry}.log",
    benchmark:
        "results/benchmarks/validation_race/{entry}.tsv"
    priority: 50
    conda:
        "../envs/ttpace.yaml"
    # One thread, and a priority that starts it as soon as its inputs are there: on two
    # threads the run's longest job waited for both cores and ran alone at the end, one of
    # them mostly idle (174 s wall for 262 s of CPU); on one it runs beside the plans. The
    # results are the same on any thread count: the kernel gives each race the same bits
    # (tests/test_simulate.py, test_one_thread_and_two_give_the_same_bits).
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        settings=settings("model", "optimizer", "validation"),
    shell:
        "NUMBA_NUM_THREADS={threads} ttpace validate --results '{input.results}'"
        " --race-days {input.race_days} --priors {input.priors} --courses {input.course}"
        " --segments {input.segments} --fits {input.fit} --rider-cards {input.card}"
        " --races {wildcards.entry} --settings {params.settings:q}"
        " --table results/validation/races/{wildcards.entry}"
        " --figure results/validation/races/{wildcards.entry}-intervals"
        " --tornado-dir results/report/figures"
        " --draws {output.part[0]} > {log} 2>&1"


rule validation:
    input:
        # No race in the run (its courses or riders left out, or no reference data): the
        # gather writes why.
        parts=expand(
            "results/validation/races/{entry}.parquet", entry=RUN.validation_entries
        ),
        results=[RUN.race_results] if os.path.exists(RUN.race_results) else [],
    output:
        table=report(
            multiext("results/report/tables/validation", ".csv", ".md"),
            caption="../report/validation.rst",
            category="Validation",
        ),
        figure=report(
            multiext("results/report/figures/validation", ".png", ".svg"),
            caption="../report/validation.rst",
            category="Validation",
        ),
        draws=multiext("results/validation/draws", ".parquet", ".json"),
    log:
        "results/logs/validation.log",
    benchmark:
        "results/benchmarks/validation.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        results=lambda wc, input: f"--results {input.results}" if input.results else "",
    shell:
        "ttpace step validation-gather --parts {input.parts} {params.results}"
        " --table results/report/tables/validation"
        " --figure results/report/figures/validation"
        " --draws results/validation/draws.parquet > {log} 2>&1"


rule report_index:
    input:
        figures=RUN.figure_targets(),
        tables=RUN.table_targets(),
        teams=RUN.team_plan_files(),
        # The page links every plan's HTML page and FIT files, and shows the warnings first.
        pages=RUN.plan_pages(),
        fit_files=RUN.export_files(),
        summaries=RUN.warning_sources()[0],
        fits=RUN.warning_sources()[1],
    output:
        md="results/report/index.md",
        html=report(
            "results/report/index.html",
            caption="../report/index.rst",
            category="Report",
        ),
    log:
        "results/logs/report_index.log",
    benchmark:
        "results/benchmarks/report_index.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        # The captions give the run's numbers (winds, races, draws, n): the sections they quote.
        settings=settings(
            "bound",
            "course",
            "model",
            "optimizer",
            "robust",
            "studies",
            "validation",
            weather=RUN.race_plan_weather,
        ),
    shell:
        "ttpace step report-index --report-dir results/report --tables {input.tables}"
        " --plan-summaries {input.summaries} --fits {input.fits}"
        " --settings {params.settings:q} > {log} 2>&1"
