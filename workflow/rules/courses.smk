# Course stage: GPX or profile CSV -> 10 m grid (Parquet) + segments (CSV) + figures.


rule course:
    input:
        course_file,
    output:
        course="results/courses/{course}.parquet",
        segments="results/courses/{course}.segments.csv",
        figures=report(
            multiext(
                "results/report/figures/course-{course}-",
                "3d.png",
                "3d.svg",
                "radius.png",
                "radius.svg",
                "segments.png",
                "segments.svg",
            ),
            caption="../report/course.rst",
            category="Courses",
            subcategory="{course}",
        ),
    log:
        "results/logs/course/{course}.log",
    benchmark:
        "results/benchmarks/course/{course}.tsv"
    conda:
        "../envs/ttpace.yaml"
    params:
        c=config["course"],
    shell:
        "ttpace course {input:q} -o {output.course} --segments {output.segments}"
        " --figures results/report/figures --name {wildcards.course}"
        " --grid-step-m {params.c[grid_step_m]} --slope-k {params.c[slope_k]}"
        " --radius-points {params.c[radius_points]}"
        " --min-segment-length-m {params.c[min_segment_length_m]} > {log} 2>&1"
