# Helpers shared by the rules: what courses, riders and weathers the run covers.
import os

from ttpace.course import discover_courses
from ttpace.rider import discover_riders


def _select(found, wanted, what):
    if not wanted:
        return found
    unknown = [w for w in wanted if w not in found]
    if unknown:
        raise ValueError(
            f"config.yaml: {what}: {', '.join(unknown)} not found (known: {', '.join(found)})"
        )
    return {k: v for k, v in found.items() if k in wanted}


COURSE_FILES = _select(discover_courses(config["tracks_dirs"]), config["courses"], "courses")
COURSES = list(COURSE_FILES)
RIDER_CARDS = _select(discover_riders(config["riders_dir"]), config["riders"], "riders")
RIDERS = list(RIDER_CARDS)


def course_file(wildcards):
    return COURSE_FILES[wildcards.course]


def course_figures():
    return expand(
        "results/report/figures/course-{course}-{kind}.{ext}",
        course=COURSES,
        kind=["3d", "radius", "segments"],
        ext=["png", "svg"],
    )


def all_targets():
    return (
        expand("results/courses/{course}.parquet", course=COURSES)
        + course_figures()
        + expand("results/riders/{rider}.json", rider=RIDERS)
        + ["results/report/figures/riders-power-duration.png", "results/report/tables/rider-models.md"]
    )
