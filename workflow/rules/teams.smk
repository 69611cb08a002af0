# Team time trials: every team file of team.teams_dir on every course, in the race-plan
# weather. The output is the plan's folder, written whole by ttpace team (a temporary folder
# renamed): plan.csv (a row a pull), plan.json, the one-page plan plan.png and plan.pdf, and a
# FIT workout per starting rider NAME.workout.fit (who starts is the roster screen's choice
# when the roster is larger than the team, so the workouts are known only once it has run).
# That screen runs as team.squad_chunks jobs (team_squad_chunk: each plans its chunk of the
# roster's teams, dealt round-robin in order of their lower bound) whose parts the plan
# gathers (the best over the chunks): the same team and plan as one job would make.


rule team_squad_chunk:
    input:
        course="results/courses/{course}.parquet",
        segments="results/courses/{course}.segments.csv",
        team=team_file,
        riders=team_riders,
    output:
        "results/team-squads/{team}/{course}/chunk{chunk}.json",
    log:
        "results/logs/team_squad_chunk/{team}/{course}/chunk{chunk}.log",
    benchmark:
        "results/benchmarks/team_squad_chunk/{team}/{course}/chunk{chunk}.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        settings=lambda wildcards: settings(
            "model", "team", weather=RUN.race_plan_weather
        ),
        weather=RUN.race_plan_weather,
        chunks=config["team"]["squad_chunks"],
    shell:
        "NUMBA_NUM_THREADS={threads} ttpace step team-squad-chunk --course {input.course}"
        " --segments {input.segments} --team {input.team} --riders results/riders"
        " --settings '{params.settings}' --weather {params.weather}"
        " --chunk {wildcards.chunk}/{params.chunks} -o {output} > {log} 2>&1"


rule team_plan:
    input:
        course="results/courses/{course}.parquet",
        segments="results/courses/{course}.segments.csv",
        team=team_file,
        riders=team_riders,
        parts=team_squad_parts,
    output:
        plan=directory("results/teams/{team}/{course}"),
    log:
        "results/logs/team_plan/{team}/{course}.log",
    benchmark:
        "results/benchmarks/team_plan/{team}/{course}.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        settings=lambda wildcards: settings(
            "model", "team", weather=RUN.race_plan_weather
        ),
        weather=RUN.race_plan_weather,
        parts=squad_parts_option,
    shell:
        "ttpace team --course {input.course} --segments {input.segments} --team {input.team}"
        " --riders results/riders --settings '{params.settings}' --weather {params.weather}"
        " {params.parts} -o {output.plan} > {log} 2>&1"


# The report's team studies (team.studies): each team on each course planned again with one
# rule or model choice changed, then one figure and one table against the plan and its
# baselines (ttpace.outputs.team_study).
TEAM_VARIANTS = {
    "no-drops": "--no-drops",
    "counted-3": "--counted 3",
    "gap-low": "--gap range_low",
    "gap-high": "--gap range_high",
}


rule team_variant:
    input:
        course="results/courses/{course}.parquet",
        segments="results/courses/{course}.segments.csv",
        team=team_file,
        riders=team_riders,
    output:
        plan=directory("results/team-studies/{team}/{course}/{variant}"),
    log:
        "results/logs/team_variant/{team}/{course}/{variant}.log",
    benchmark:
        "results/benchmarks/team_variant/{team}/{course}/{variant}.tsv"
    wildcard_constraints:
        variant="|".join(TEAM_VARIANTS),
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        settings=lambda wildcards: settings(
            "model", "team", weather=RUN.race_plan_weather
        ),
        weather=RUN.race_plan_weather,
        flags=lambda wildcards: TEAM_VARIANTS[wildcards.variant],
    shell:
        "ttpace team --course {input.course} --segments {input.segments} --team {input.team}"
        " --riders results/riders --settings '{params.settings}' --weather {params.weather}"
        " {params.flags} -o {output.plan} > {log} 2>&1"


rule team_study:
    input:
        plan="results/teams/{team}/{course}",
        variants=expand(
            "results/team-studies/{{team}}/{{course}}/{variant}", variant=TEAM_VARIANTS
        ),
    output:
        figure=report(
            "results/report/figures/team-study-{team}-{course}.png",
            caption="../report/team_study.rst",
            category="Team time trials",
        ),
        table="results/report/tables/team-study-{team}-{course}.md",
    log:
        "results/logs/team_study/{team}/{course}.log",
    benchmark:
        "results/benchmarks/team_study/{team}/{course}.tsv"
    conda:
        "../envs/ttpace.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "ttpace step team-study --plan {input.plan} --variants {input.variants}"
        " --name '{wildcards.team} on {wildcards.course}'"
        " --figure results/report/figures/team-study-{wildcards.team}-{wildcards.course}"
        " --table results/report/tables/team-study-{wildcards.team}-{wildcards.course} > {log} 2>&1"
