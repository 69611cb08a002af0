"""The workflow's run, planned before any job: which courses, riders and weathers it covers, and
every file it is to make.

:func:`plan_run` is what ``workflow/rules/common.smk`` calls when Snakemake reads the workflow
(``snakemake -n`` included): it checks the config once, finds the courses and riders, reads
every card and curve, adds the courses of the reference data that the convergence study and
the validation need, checks the race days, and returns a :class:`RunPlan` whose lists the
rules take as their inputs and targets. A slip anywhere is one :class:`InputError` line,
said before any job runs.
"""

from __future__ import annotations

import json
import logging
import os
import re
from dataclasses import dataclass, field

import pandas as pd

from ttpace.analysis.race_inputs import check_entry_rider, read_race_days
from ttpace.base.errors import InputError
from ttpace.inputs.course import discover_courses
from ttpace.inputs.rider import discover_riders, read_card, read_mmp
from ttpace.inputs.team import read_team
from ttpace.params.config import load as load_config
from ttpace.params.run_settings import check_config
from ttpace.params.study_kinds import CONVERGENCE_CONFIG_KEYS, STUDY_KINDS

log = logging.getLogger(__name__)

#: The figures of the course stage, per course: kinds and formats.
COURSE_FIGURE_KINDS = ("3d", "radius", "segments")
FIGURE_FORMATS = ("png", "svg")
#: The studies drawn per rider and course on the report's index (rain is a table only).
DRAWN_STUDIES = tuple(k for k, study in STUDY_KINDS.items() if study.draws_figure)
#: The report's tables of the whole run (Markdown, each with a CSV beside it).
RUN_TABLES = ("rider-models", "plans", "rain", "missed-targets", "random-winds", "validation", "rider-assumptions")


@dataclass
class RunPlan:
    """What one run of the workflow covers and makes.

    ``config``: the config with every default resolved (what the rules' ``--settings`` and
    the report's captions quote). ``course_files``: course name -> its file, the run's
    courses (``courses``, in the order found) and the reference data's courses that the
    convergence study or the validation needs beside them. ``rider_cards``: rider -> card
    (``NAME.yaml``, its curve ``NAME.mmp.csv`` beside it) of the run's ``riders``;
    ``all_rider_cards`` every card of the riders folder (the assumptions table lists them
    all). ``weather``: the run's weather scenarios. ``race_days``: every entry of the
    race-day file; ``validation_days`` those whose course and rider are in the run.
    """

    config: dict
    course_files: dict[str, str]
    courses: list[str]
    rider_cards: dict[str, str]
    riders: list[str]
    all_rider_cards: list[str]
    weather: dict[str, dict]
    shared_data: str
    race_results: str
    convergence_course: str
    convergence_rider: str
    race_days: dict = field(default_factory=dict)
    validation_days: dict = field(default_factory=dict)
    #: Team name -> team file (``team.teams_dir``); its roster's riders -> cards to fit.
    team_files: dict = field(default_factory=dict)
    team_rosters: dict = field(default_factory=dict)
    #: Team name -> its size (a roster larger than it is screened for the best team).
    team_sizes: dict = field(default_factory=dict)
    fit_cards: dict = field(default_factory=dict)

    # ------------------------------------------------------------ settings

    @property
    def race_plan_weather(self) -> str:
        return self.config["report"]["race_plan_weather"]

    def settings(self, *sections, weather=None, paper=False, study=None) -> str:
        """JSON of the resolved config sections a stage needs, handed to its --settings.

        With ``weather``, only that scenario: editing another leaves the job's params
        (and so the job) unchanged. With ``paper``, the model's fatigue is that of the
        paper-reproduction studies (studies.fatigue). With ``study``, only that study's keys
        of the studies section (:data:`ttpace.params.study_kinds.STUDY_KINDS`, ``convergence``):
        each study job got the whole section, and editing one study reran them all.
        """
        config = self.config
        out = {s: config[s] for s in sections}
        if study is not None:
            keys = CONVERGENCE_CONFIG_KEYS if study == "convergence" else STUDY_KINDS[study].config_keys
            out["studies"] = {k: config["studies"][k] for k in keys}
        if paper:
            out["model"] = {**config["model"], "fatigue": config["studies"]["fatigue"]}
        if weather is not None:
            out["weather"] = {weather: config["weather"][weather]}
            out["report"] = {"race_plan_weather": weather}
        return json.dumps(out, sort_keys=True)

    # ------------------------------------------------------------ inputs

    def rider_curve(self, rider: str) -> str:
        return self.card_of(rider).replace(".yaml", ".mmp.csv")

    def card_of(self, rider: str) -> str:
        """The card a fit reads: a rider of the run's, or of a team's roster (maybe left out of
        the run's riders, or a team-only rider of ``team.riders_dir``)."""
        return self.rider_cards.get(rider) or self.fit_cards[rider]

    def is_profile_course(self, course: str) -> bool:
        return self.course_files[course].endswith(".profile.csv")

    def weathers_for(self, course: str) -> list[str]:
        """Profile courses have no headings: only windless weather can be planned on them (and no
        forecast, which has wind). A scenario listing ``courses`` is planned on those only."""
        return [w for w, spec in self.weather.items()
                if not (self.is_profile_course(course) and (spec.get("wind_speed_mps", 0) > 0 or spec.get("forecast")))
                and (not spec.get("courses") or course in spec["courses"])]

    def bounded(self, course: str, weather: str) -> bool:
        """Whether the plans of ``course`` in ``weather`` get their bound (bound.courses and
        bound.weathers, whose ``race-plan`` is the report's race-plan weather): not on a course
        only the convergence study brings in (its Tokyo bound would take longer than the rest of
        the run), nor in a forecast's weather (the bound has no time-varying weather, and refuses
        it)."""
        spec = self.config["bound"]
        weathers = [self.race_plan_weather] if spec["weathers"] == "race-plan" else spec["weathers"]
        return (course in self.courses and not self.forecast_file(weather)
                and (spec["courses"] is None or course in spec["courses"])
                and (weathers is None or weather in weathers))

    def forecast_file(self, weather: str) -> list[str]:
        """The forecast file a weather scenario races, as a job's input ([] for constant weather)."""
        spec = self.weather[weather]
        return [spec["forecast"]] if spec.get("forecast") else []

    @property
    def validation_entries(self) -> list[str]:
        return list(self.validation_days)

    @property
    def validation_riders(self) -> list[str]:
        return sorted({d.rider for d in self.validation_days.values()})

    @property
    def validation_courses(self) -> list[str]:
        return sorted({d.course for d in self.validation_days.values()})

    @property
    def validation_cards(self) -> list[str]:
        """The cards of the riders validated: the validation job reads only these, so a new card
        (or an edit of a rider with no race day) reruns the assumptions table, not the draws."""
        return [self.rider_cards[r] for r in self.validation_riders]

    # ------------------------------------------------------------ targets

    def course_figures(self) -> list[str]:
        return [f"results/report/figures/course-{c}-{kind}.{ext}"
                for c in self.courses for kind in COURSE_FIGURE_KINDS for ext in FIGURE_FORMATS]

    def plan_combinations(self) -> list[tuple[str, str, str]]:
        return [(r, c, w) for r in self.riders for c in self.courses for w in self.weathers_for(c)]

    def plan_files(self) -> list[str]:
        """Plans of the configured model (race plans) and of the paper's (its reproductions)."""
        return [f"results/{kind}/{r}/{c}/{w}.csv" for kind in ("plans", "paper-plans")
                for r, c, w in self.plan_combinations()]

    def study_files(self) -> list[str]:
        return [f"results/studies/{r}/{c}/{k}.json" for r in self.riders for c in self.courses for k in STUDY_KINDS]

    def strategy_figures(self) -> list[str]:
        return [f"results/report/figures/strategy-{c}-{w}.png" for c in self.courses for w in self.weathers_for(c)]

    def convergence_files(self) -> list[str]:
        if self.convergence_course not in self.course_files or self.convergence_rider not in self.rider_cards:
            return []
        return ["results/report/figures/convergence.png", "results/report/tables/convergence.md",
                "results/report/figures/plan-vs-curve.png", "results/report/tables/laps.md"]

    def race_plan_courses(self) -> list[str]:
        """The courses that get a race plan: those the race-plan weather can be planned on."""
        return [c for c in self.courses if self.race_plan_weather in self.weathers_for(c)]

    def race_plan_files(self) -> list[str]:
        return [f"results/report/race-plans/race-plan-{r}-{c}.png" for r in self.riders
                for c in self.race_plan_courses()]

    def plan_pages(self) -> list[str]:
        """The HTML page of every race plan and of every team plan (workflow/rules/report.smk)."""
        return ([f"results/report/race-plans/race-plan-{r}-{c}.html" for r in self.riders
                 for c in self.race_plan_courses()]
                + [f"results/report/race-plans/team-plan-{t}-{c}.html" for t in self.team_files
                   for c in self.team_courses()])

    def warning_sources(self) -> tuple[list[str], list[str]]:
        """(plan JSONs, fitted riders) whose warnings the run's end and the report's front page
        gather: the race plans (the configured model's, every weather), not the paper-model
        reproductions (whose model lets a plan exceed the curve: the studies are of it)."""
        return ([f"results/plans/{r}/{c}/{w}.json" for r, c, w in self.plan_combinations()],
                [f"results/riders/{r}.json" for r in self.riders])

    def head_unit_files(self, rider: str, course: str) -> list[str]:
        """The FIT files of workflow/rules/export.smk: a profile course has no map, so no FIT course."""
        kinds = ["workout"] if self.is_profile_course(course) else ["workout", "course"]
        return [f"results/plans/{rider}/{course}/{self.race_plan_weather}.{kind}.fit" for kind in kinds]

    def team_courses(self) -> list[str]:
        """The courses the teams are planned on: those of ``team.courses`` (null: all) that get a race plan."""
        named = self.config["team"].get("courses")
        return [c for c in self.race_plan_courses() if named is None or c in named]

    def team_plan_files(self) -> list[str]:
        """The plan folder of every team on every course of :meth:`team_courses`
        (workflow/rules/teams.smk: plan.csv, plan.json, plan.png, plan.pdf, the FIT workouts)."""
        return [f"results/teams/{t}/{c}" for t in self.team_files for c in self.team_courses()]

    def is_screened(self, team: str) -> bool:
        """Whether the team's roster is larger than its size (its starters are the screen's)."""
        return len(self.team_rosters[team]) > self.team_sizes[team]

    def team_study_files(self) -> list[str]:
        """The report's team studies (``team.studies``): a figure and a table per team and course,
        for the teams whose roster is the team: each variant of a screened roster would screen it
        again in its own job (three quarters of a squad's cost, some 40 CPU-minutes of the
        shipped run), and a study of other starters is not one of a rule's effect."""
        if not self.config["team"].get("studies", True):
            return []
        return [f"results/report/{kind}/team-study-{t}-{c}.{ext}" for t in self.team_files if not self.is_screened(t)
                for c in self.team_courses() for kind, ext in (("figures", "png"), ("tables", "md"))]

    @property
    def robust_weather(self) -> str:
        """The pipeline's robust plan's weather: robust.pipeline.weather where the run plans it on
        its course (the sample forecast on the demo hilly loop), else the race-plan weather."""
        p = self.config["robust"]["pipeline"]
        if p["weather"] and p["course"] in self.course_files and p["weather"] in self.weathers_for(p["course"]):
            return p["weather"]
        return self.race_plan_weather

    def robust_files(self) -> list[str]:
        """The pipeline's robust plan (robust.pipeline: one rider and course, if in the run), its
        report table and figure and its race-plan page (workflow/rules/robust.smk)."""
        p = self.config["robust"]["pipeline"]
        rider, course = p["rider"], p["course"]
        if rider not in self.riders or course not in self.courses or \
                self.robust_weather not in self.weathers_for(course):
            return []
        return [f"results/robust/{rider}/{course}/{self.robust_weather}.csv",
                "results/report/tables/robust.md", "results/report/figures/robust.png",
                f"results/report/race-plans/robust-plan-{rider}-{course}.png"]

    def bound_study_files(self) -> list[str]:
        """The bound study's table and figures (bound.study: one rider and course, if in the run
        and its race-plan weather's plans are bounded; workflow/rules/bounds.smk)."""
        p = self.config["bound"]["study"]
        rider, course, weather = p["rider"], p["course"], self.race_plan_weather
        if rider not in self.riders or course not in self.courses or weather not in self.weathers_for(course) \
                or not self.bounded(course, weather):
            return []
        return ["results/report/tables/bound-gap.md", "results/report/figures/bound-gap.png",
                "results/report/figures/bound-profile.png"]

    def bound_study_inputs(self) -> dict:
        """The bound study's inputs: the course, the rider, the bound and the plan of its race."""
        p = self.config["bound"]["study"]
        rider, course, weather = p["rider"], p["course"], self.race_plan_weather
        return {"course": f"results/courses/{course}.parquet", "segments": f"results/courses/{course}.segments.csv",
                "rider": f"results/riders/{rider}.json", "card": self.rider_cards.get(rider, []),
                "bound": f"results/bounds/{rider}/{course}/{weather}.json",
                "bound_profile": f"results/bounds/{rider}/{course}/{weather}.csv",
                "plan": f"results/plans/{rider}/{course}/{weather}.csv",
                "plan_trace": f"results/plans/{rider}/{course}/{weather}.trace.parquet"}

    def export_files(self) -> list[str]:
        return [f for r in self.riders for c in self.race_plan_courses() for f in self.head_unit_files(r, c)]

    def figure_targets(self) -> list[str]:
        return ([f for f in self.course_figures() if f.endswith(".png")]
                + ["results/report/figures/riders-power-duration.png"]
                + self.strategy_figures()
                + [f"results/report/figures/{k}-{r}-{c}.png" for k in DRAWN_STUDIES for r in self.riders
                   for c in self.courses]
                + [f for f in self.convergence_files() if f.endswith(".png")]
                + ["results/report/figures/validation.png"]
                + self.race_plan_files()
                + [f for f in self.team_study_files() if f.endswith(".png")]
                + [f for f in self.robust_files() if f.endswith(".png")]
                + [f for f in self.bound_study_files() if f.endswith(".png")])

    def table_targets(self) -> list[str]:
        return ([f"results/report/tables/{t}.md" for t in RUN_TABLES]
                + [f for f in self.convergence_files() if f.endswith(".md")]
                + [f for f in self.team_study_files() if f.endswith(".md")]
                + [f for f in self.robust_files() if f.endswith(".md")]
                + [f for f in self.bound_study_files() if f.endswith(".md")])

    def all_targets(self) -> list[str]:
        return ([f"results/courses/{c}.parquet" for c in self.courses]
                + self.course_figures()
                + [f"results/riders/{r}.json" for r in self.riders]
                + ["results/report/figures/riders-power-duration.png", "results/report/tables/rider-models.md"]
                + self.plan_files()
                + self.study_files()
                + self.strategy_figures()
                + self.convergence_files()
                + self.figure_targets()
                + self.table_targets()
                + self.export_files()
                + self.team_plan_files()
                + self.plan_pages()
                + self.robust_files()
                + ["results/report/index.html"])


def wildcard_pattern(names) -> str:
    """A regular expression of exactly ``names`` (names contain dashes, so file patterns like
    strategy-{course}-{weather} need the lists); one that matches nothing for none."""
    return "|".join(re.escape(n) for n in names) or "(?!)"


def plan_run(config: dict, environ=None) -> RunPlan:
    """The run of ``config`` (Snakemake's, as read from config.yaml and --config), checked.

    ``environ`` (default ``os.environ``): ``TTPACE_SHARED_DATA`` names the reference data
    folder, else the config's ``shared_data``. Raises :class:`InputError`, one line, for a
    config, a course, a card, a curve or a race day the run cannot use; warns (logging) of
    a race-day entry whose rider or course is found nowhere.
    """
    environ = os.environ if environ is None else environ
    # The config is checked once, here, against the typed configuration (the schema in
    # workflow/schemas is generated from it), model overrides included: a bad key or
    # value stops `snakemake -n` with one line instead of failing in every job.
    cfg = load_config(config, "config")
    check_config(cfg)
    resolved = {**config, **cfg.model_dump(mode="json")}  # rules and captions see every default
    found_courses = discover_courses(resolved["tracks_dirs"])
    found_riders = discover_riders(resolved["riders_dir"])
    course_files = _select(found_courses, resolved["courses"], "courses")
    rider_cards = _select(found_riders, resolved["riders"], "riders")
    cards = _read_cards(rider_cards)
    # Nothing to plan: said in one line here, not as a traceback from the first rule that
    # looks for a card or a course.
    if not rider_cards:
        raise InputError(resolved["riders_dir"], "", "no rider card (NAME.yaml with NAME.mmp.csv beside it)")
    if not course_files:
        raise InputError(", ".join(resolved["tracks_dirs"]), "", "no course (NAME.gpx or NAME.profile.csv)")
    courses, riders = list(course_files), list(rider_cards)
    for key, section in (("bound.courses", resolved["bound"]), ("team.courses", resolved["team"])):
        unknown = [c for c in section["courses"] or [] if c not in course_files]
        if unknown:  # a slip would leave the plans silently without their gap, or the teams unplanned
            raise InputError("config", key, f"{unknown[0]} is not a course of the run (its courses: "
                             f"{', '.join(courses)})")
    shared_data = environ.get("TTPACE_SHARED_DATA") or resolved["shared_data"]
    shared_courses = discover_courses([os.path.join(shared_data, "courses")])
    convergence_course = _convergence_course(resolved, found_courses, found_riders, course_files, shared_courses,
                                             shared_data)
    for key in ("race_days", "priors"):  # read by the validation and the assumptions table
        if not os.path.isfile(resolved["validation"][key]):
            raise InputError("config", f"validation.{key}", f"{resolved['validation'][key]}: no such file")
    race_results = os.path.join(shared_data, "results", "race-results.csv")
    race_days = _read_race_days(resolved["validation"]["race_days"], race_results, cards)
    # The real courses of the validation races, likewise gridded when the reference data is
    # there, so that `snakemake -c2` on the shipped config validates against the real races.
    for day in race_days.values():
        if day.course not in course_files and day.course in shared_courses:
            course_files[day.course] = shared_courses[day.course]
    _warn_of_entries_found_nowhere(resolved, race_days, found_riders, {**found_courses, **shared_courses},
                                   shared_data, race_results)
    weather = _select(resolved["weather"], resolved["weathers"], "weathers")
    bounded_weathers = resolved["bound"]["weathers"]
    unknown = [w for w in bounded_weathers if w not in weather] if isinstance(bounded_weathers, list) else []
    if unknown:
        raise InputError("config", "bound.weathers", f"{unknown[0]} is not a weather of the run (its weathers: "
                         f"{', '.join(weather)})")
    team_files, rosters, sizes, fit_cards = _teams(resolved, found_riders)
    return RunPlan(
        config=resolved, course_files=course_files, courses=courses, rider_cards=rider_cards, riders=riders,
        all_rider_cards=list(found_riders.values()), weather=weather, shared_data=shared_data,
        race_results=race_results, convergence_course=convergence_course,
        convergence_rider=resolved["studies"]["convergence"]["rider"], race_days=race_days,
        validation_days={entry: day for entry, day in race_days.items()
                         if day.course in course_files and day.rider in rider_cards},
        team_files=team_files, team_rosters=rosters, team_sizes=sizes, fit_cards=fit_cards)


def _teams(config, found_riders):
    """(team -> file, team -> roster, team -> size, rider -> card of every roster rider) of
    ``team.teams_dir``, each team file checked; a team whose riders have no card in riders_dir or team.riders_dir is
    left out with a warning (the shipped demo team, when riders_dir is another folder)."""
    team_cfg = config["team"]
    folder = team_cfg["teams_dir"]
    found = {os.path.splitext(f)[0]: os.path.join(folder, f) for f in sorted(os.listdir(folder))
             if f.endswith(".yaml")} if os.path.isdir(folder) else {}
    files = _select(found, team_cfg["teams"], "team.teams")
    team_riders = discover_riders(team_cfg["riders_dir"]) if os.path.isdir(team_cfg["riders_dir"]) else {}
    cards = {**found_riders, **team_riders}
    rosters, sizes = {}, {}
    for name, path in list(files.items()):
        team = read_team(path)  # a slip of the file itself: one line, as any input's
        roster = list(team.roster)
        missing = [r for r in roster if r not in cards]
        if missing:  # like a card without its curve: said, and the team left out (riders_dir may be another)
            log.warning("%s: left out of the run: rider %s has no card in %s or %s", path, missing[0],
                        config["riders_dir"], team_cfg["riders_dir"])
            del files[name]
            continue
        rosters[name] = roster
        sizes[name] = team.size
    needed = {r for roster in rosters.values() for r in roster}
    _read_cards({r: cards[r] for r in needed if r in team_riders})
    return files, rosters, sizes, {r: cards[r] for r in sorted(needed)}


def _select(found: dict, wanted, what: str) -> dict:
    """``found`` narrowed to the names ``wanted`` (all of them for none), refused where one is
    not there."""
    if not wanted:
        return dict(found)
    unknown = [w for w in wanted if w not in found]
    if unknown:
        raise InputError("config", what, f"{', '.join(unknown)} not found (known: {', '.join(found)})")
    return {k: v for k, v in found.items() if k in wanted}


def _read_cards(rider_cards: dict) -> dict:
    """Every card of the run read, its curve beside it too: a card's or a curve's slip (a
    misspelt key, a mass out of range, a power that is not a number) said by the dry run, in
    one line, not by its fit job after the courses are made. The curve's warnings (points
    raised to the envelope) are its fit job's to log, not said twice."""
    rider_log = logging.getLogger("ttpace.inputs.rider")
    level = rider_log.level
    rider_log.setLevel(logging.ERROR)
    cards = {}  # name -> RiderCard, also for the race days' check
    try:
        for name, card in rider_cards.items():
            cards[name] = read_card(card)
            read_mmp(os.path.join(os.path.dirname(card), f"{name}.mmp.csv"))
    finally:
        rider_log.setLevel(level)
    return cards


def _convergence_course(config, found_courses, found_riders, course_files, shared_courses, shared_data) -> str:
    """The convergence study's course: the configured one where it is in the run or the reference
    data (added to ``course_files``, gridded for this study only), else the fallback.

    A rider or course of the study that exists nowhere is a slip of the config (the study
    would vanish without a word); one left out by ``riders:`` or ``courses:`` is not."""
    conv = config["studies"]["convergence"]
    if conv["rider"] not in found_riders:
        raise InputError("config", "studies.convergence.rider",
                         f"{conv['rider']!r} is not a rider of {config['riders_dir']} (known: "
                         f"{', '.join(found_riders)}): set it to the rider of the convergence study, the laps table "
                         "and the plan-vs-curve figure")
    if not ({conv["course"], conv["fallback_course"]} & set(found_courses) or conv["course"] in shared_courses):
        raise InputError("config", "studies.convergence",
                         f"neither course {conv['course']!r} nor fallback_course {conv['fallback_course']!r} is a "
                         f"course of {', '.join(config['tracks_dirs'])} or of {shared_data}/courses")
    if conv["course"] in course_files:
        return conv["course"]
    if conv["course"] in shared_courses:
        course_files[conv["course"]] = shared_courses[conv["course"]]
        return conv["course"]
    return conv["fallback_course"]


def _read_race_days(race_days_path, race_results, cards) -> dict:
    """The race-day file's entries. With the reference data there, an entry's race and
    rider_name are checked against the results (a typo in race: passed the dry run and failed
    the validation job after every course and fit), and its card against the rider it predicts."""
    race_days = read_race_days(race_days_path,
                               pd.read_csv(race_results) if os.path.isfile(race_results) else None)
    for day in race_days.values():
        if day.rider in cards:
            check_entry_rider(race_days_path, day, cards[day.rider])
    return race_days


def _warn_of_entries_found_nowhere(config, race_days, found_riders, found_courses, shared_data, race_results):
    """An entry is left out of the validation, not refused, when its rider or course is not in
    the run (a run may narrow its riders or courses); but a name found nowhere is a slip, said
    here (the entry vanished without a word), when the reference data is there to validate."""
    if not os.path.isfile(race_results):
        return
    course_folders = ", ".join(dict.fromkeys([*config["tracks_dirs"], os.path.join(shared_data, "courses")]))
    for day in race_days.values():
        nowhere = [f"{what} {name!r} is not a {what} of {where}"
                   for what, name, found, where in (("rider", day.rider, found_riders, config["riders_dir"]),
                                                    ("course", day.course, found_courses, course_folders))
                   if name not in found]
        if nowhere:
            log.warning("%s: %s: left out of the validation: %s", config["validation"]["race_days"], day.entry,
                        "; ".join(nowhere))
