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


def rider_card(wildcards):
    return RIDER_CARDS[wildcards.rider]


def rider_curve(wildcards):
    return RIDER_CARDS[wildcards.rider].replace(".yaml", ".mmp.csv")


def course_file(wildcards):
    return COURSE_FILES[wildcards.course]


def course_figures():
    return expand(
        "results/report/figures/course-{course}-{kind}.{ext}",
        course=COURSES,
        kind=["3d", "radius", "segments"],
        ext=["png", "svg"],
    )


WEATHER = config["weather"]


def is_profile_course(course):
    return COURSE_FILES[course].endswith(".profile.csv")


def weathers_for(course):
    """Profile courses have no headings: only windless weather can be planned on them."""
    return [
        w
        for w, spec in WEATHER.items()
        if not (is_profile_course(course) and spec.get("wind_speed_mps", 0) > 0)
    ]


def plan_combinations():
    return [(r, c, w) for r in RIDERS for c in COURSES for w in weathers_for(c)]


def model_param_args(weather=None):
    """--param flags for the model settings of the config and a weather scenario."""
    m = config["model"]
    pairs = {"physics": m["physics"], "fatigue": m["fatigue"], **m["overrides"]}
    if weather is not None:
        spec = WEATHER[weather]
        pairs.update(
            wind_speed_mps=spec.get("wind_speed_mps", 0),
            wind_from_deg=spec.get("wind_from_deg", 0),
            rain=spec.get("rain", False),
        )
    return " ".join(f"--param {k}={v}" for k, v in pairs.items())


def optimizer_args():
    o = config["optimizer"]
    lv = o["levels"]
    return (
        f"--method {o['method']} --seed {o['seed']} --n {o['tree']['n']} --k {o['tree']['k']}"
        f" --level-count {lv['count']} --low-cp-fraction {lv['low_cp_fraction']}"
        f" --high-cp-fraction {lv['high_cp_fraction']}"
    )


def plan_files():
    return [f"results/plans/{r}/{c}/{w}.csv" for r, c, w in plan_combinations()]


def all_targets():
    return (
        expand("results/courses/{course}.parquet", course=COURSES)
        + course_figures()
        + expand("results/riders/{rider}.json", rider=RIDERS)
        + ["results/report/figures/riders-power-duration.png", "results/report/tables/rider-models.md"]
        + plan_files()
    )
