"""The typed configuration: every setting of a run, each default and range stated once.

The sections mirror ``config.yaml``: ``course``, ``model``, ``weather``,
``optimizer``, ``studies``, ``report``, ``validation``. Three things are derived
from these models and so agree by construction:

* ``workflow/schemas/config.schema.yaml`` (``python -m ttpace.params.config``
  regenerates it; a test checks it is current),
* the type, choices, default and help of the ``ttpace`` options that set a config key
  (:mod:`ttpace.cli.generate` builds them from the field),
* the values the Snakemake rules hand each stage (:func:`load` resolves the
  defaults, and the rules pass the resolved section).

Model parameters (``model.overrides``) are not listed here: they are
:class:`ttpace.params.model_params.ModelParams`, and the plan stage checks them
(:func:`ttpace.params.run_settings.check_config`) when the pipeline starts.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, Field, ValidationError, model_validator

from ttpace.base.errors import InputError
from ttpace.params.bound_study_config import BoundStudyConfig
from ttpace.params.forecast_config import ForecastKeys
from ttpace.params.quantities import (
    RELATIVE_HUMIDITY,
    SEA_LEVEL_PRESSURE,
    TEMPERATURE,
    WIND_FROM,
    WIND_SPEED,
    FatigueModel,
    PhysicsProfile,
)
from ttpace.params.robust_config import RobustConfig
from ttpace.params.section import _Section
from ttpace.params.targets_config import TargetsConfig
from ttpace.params.team_config import TeamConfig

#: A course longer than this is refused: the longest time trials raced are
#: about 60 km (a Tour de France stage) and the longest road races under 300 km;
#: beyond 500 km the input is almost surely not a course (or a unit mix-up), and
#: the optimisers' cost grows with the number of segments.
MAX_COURSE_LENGTH_M = 500_000.0
#: More segments than this a course is cut into (or an optimiser is given) is refused: no rider
#: follows a plan of 1,000 targets, and the DP's cost (segments x levels x labels) would run for
#: hours. A plan by distance is only raced, not optimised: it may have a row a grid cell
#: (ttpace.inputs.course.check_segments, ``max_rows=None``).
MAX_SEGMENTS = 1000
#: Highest speed of the random winds study [m/s]: the paper's (speed uniform on 0 to 10 m/s, the
#: strongest wind of its heat maps). Not a config key; the studies and the report's captions take it
#: from here.
RANDOM_WIND_MAX_SPEED_MPS = 10.0


#: What a weather scenario, a rider, a course or a race-day entry may be named (each is part
#: of results file names): letters (any alphabet), digits, '_' and '-', not starting with '-';
#: no space (Snakemake's shell commands split on it), no '.', which the writers read as the
#: start of an extension (a course "demo.v2" had its figures written as course-demo.png, and
#: Snakemake waited for course-demo.v2.png); 64 characters and 100 bytes in UTF-8 at most, so
#: that a file named by two of them and its kind (missed-targets-RIDER-COURSE.svg), and its
#: temporary twin while it is written (.NAME.XXXXXXXX.svg), stays within the 255 bytes a file
#: name may have: a letter of another alphabet takes two to four bytes, and two names of 64
#: Cyrillic letters made a 276-byte file name that no file system takes.
RESULT_NAME = re.compile(r"[^\W][\w-]{0,63}")
RESULT_NAME_MAX_BYTES = 100
RESULT_NAME_RULE = ("letters, digits, '_' and '-', not starting with '-', at most 64 characters (and 100 bytes "
                    "in UTF-8: 50 Greek or Cyrillic letters), no space or '.'")


def is_result_name(name: str) -> bool:
    """Whether ``name`` may name results files (:data:`RESULT_NAME_RULE`)."""
    return bool(RESULT_NAME.fullmatch(name)) and len(name.encode("utf-8")) <= RESULT_NAME_MAX_BYTES

#: Files beside the plans in results/plans/RIDER/COURSE/ that a weather may not be named as.
RESERVED_WEATHER_NAMES = {"missed-targets"}


PositiveFloat = Annotated[float, Field(gt=0)]


class CourseConfig(_Section):
    """How courses are gridded and segmented."""

    grid_step_m: float = Field(10.0, gt=0, le=1000, description="Spacing of the grid of horizontal distance [m] "
                               "(at most 1 km: coarser grids lose every corner and climb).")
    slope_k: int = Field(5, ge=1, le=1000, description="Slope is taken over +-k grid points (a baseline of 2 k "
                         "steps); k = 0 would divide by zero.")
    radius_points: int = Field(7, ge=3, le=1001, description="Track points in each least-squares circle for the "
                               "radius of curvature (a circle needs at least 3).")
    path_smoothing_m: float = Field(20.0, ge=0, le=500, description="Gaussian smoothing of the path (its sd) "
                                    "before its radius of curvature is taken [m], so GPS noise invents no corners; "
                                    "0 keeps the raw points.")
    min_segment_length_m: float = Field(800.0, ge=0, description="Segments shorter than this are merged into a "
                                        "neighbour [m].")
    gap_warning_m: float = Field(500.0, gt=0, description="Warn about gaps between track points longer than this "
                                 "[m].")
    spike_warning_grade: float = Field(0.35, gt=0, description="Warn about a jump in elevation steeper than this "
                                       "grade between two track points.")


class ModelConfig(_Section):
    """Physics and fatigue models of the simulator."""

    physics: PhysicsProfile = Field(
        "realistic", description="'paper' reproduces the paper as printed (rho = 1, eta = 1, rider mass only, CdA "
        "0.24, Crr 0.0025); 'realistic' uses air density from altitude, bike mass, drivetrain efficiency and the "
        "rider's CdA.")
    fatigue: FatigueModel = Field(
        "curve", description="'curve' (default: consistent with the rider's power-duration curve, no pacing "
        "averages more than the curve over any duration up to an hour; see ttpace.model.fatigue), 'paper' (the paper's "
        "energy balance with the inverse power curve) or 'wbal' (Skiba's differential W'bal).")
    overrides: dict[str, str | bool | int | float] = Field(
        default_factory=dict, description="Any simulator parameter (see `ttpace simulate --help`), NAME -> value, "
        "applied to every simulation; checked when the pipeline starts.")


class WeatherScenario(ForecastKeys):
    """One race-day weather: constant, or a forecast's (:class:`ttpace.params.forecast_config.ForecastKeys`)."""

    wind_speed_mps: float = WIND_SPEED.field(0.0, "Wind speed [m/s].")
    wind_from_deg: float = WIND_FROM.field(0.0, "Direction the wind blows from [deg clockwise from north].")
    rain: bool = Field(False, description="Wet road: C_rr x 1.3 and the wet corner limits; under 'realistic' "
                       "the lateral-grip limit 0.6 g -> 0.4 g and braking 4.8 -> 2.4 m/s^2, under 'paper' static "
                       "friction 0.8 -> 0.55 (ttpace.model.physics.resolve).")
    # Race-day air: None keeps the model's default (ttpace.params.model_params.ModelParams); the
    # range of each is the quantity's, the model parameter's too.
    temperature_c: float | None = TEMPERATURE.field(None, "Air temperature [deg C]; empty: the model's default.")
    pressure_hpa: float | None = SEA_LEVEL_PRESSURE.field(None, "Sea-level pressure [hPa]; empty: the model's "
                                                          "default.")
    relative_humidity: float | None = RELATIVE_HUMIDITY.field(None, "Relative humidity [0-1]; empty: the model's "
                                                              "default.")


def _default_weather():
    return {
        "calm": WeatherScenario(),
        "wind-toward-north-10": WeatherScenario(wind_speed_mps=10, wind_from_deg=180),
        "wind-toward-east-10": WeatherScenario(wind_speed_mps=10, wind_from_deg=270),
        "rain": WeatherScenario(rain=True),
        "sample-forecast": WeatherScenario(forecast="data/forecasts/demo-hilly-loop.sample.json",
                                           start="2026-06-14T14:00+02:00", courses=["demo-hilly-loop"]),
    }


class LevelsConfig(_Section):
    """Discrete power levels, evenly spaced between two fractions of the rider's CP (or given in watts)."""

    count: int = Field(10, ge=2, le=200, description="Number of levels (the optimisers' cost grows with it).")
    low_cp_fraction: float = Field(0.8, gt=0, le=5, description="Lowest level / CP.")
    high_cp_fraction: float = Field(1.35, gt=0, le=5, description="Highest level / CP.")
    power_w: list[Annotated[float, Field(gt=0, le=3000)]] | None = Field(
        None, min_length=2, description="Explicit levels [W] (at most 3,000 W, above any sustained human power); "
        "null takes count levels from the CP fractions.")

    @model_validator(mode="after")
    def _ordered(self):
        if self.high_cp_fraction <= self.low_cp_fraction:
            raise ValueError("high_cp_fraction must exceed low_cp_fraction")
        if self.power_w is not None and len(set(self.power_w)) < 2:
            raise ValueError("power_w needs at least two different levels")
        return self


class TreeConfig(_Section):
    """Tree search settings."""

    n: int = Field(1000, ge=1, description="Random completions per level and segment.")
    k: int = Field(10, ge=1, description="A level is scored by its k-th best completion (k <= n).")

    @model_validator(mode="after")
    def _k_within_n(self):
        if self.k > self.n:
            raise ValueError(f"k ({self.k}) cannot exceed n ({self.n}): there are only n completions")
        return self


class OptimizerConfig(_Section):
    """The plan optimiser."""

    method: Literal["best", "tree"] = Field(
        "best", description="'best' (dynamic programming over the rider's state, then continuous refinement) or "
        "'tree' (the paper's tree search with Monte-Carlo evaluation).")
    seed: int = Field(2229048, ge=0, description="Seed of the random generator (numpy needs it >= 0).")
    laps: Literal["same", "free"] = Field(
        "same", description="On a lap course, 'same': the same target on each segment every lap (the segments "
        "repeat lap to lap); 'free': each lap's own targets, the fatigue model's optimum (which spends early: "
        "see ttpace.planning.optimize.best_plan). Method 'best' only; a course of one lap gives the same plan "
        "either way.")
    levels: LevelsConfig = Field(default_factory=LevelsConfig)
    tree: TreeConfig = Field(default_factory=TreeConfig)
    targets: TargetsConfig = Field(default_factory=TargetsConfig)


class BoundConfig(_Section):
    """The continuous bound (``ttpace bound``, :mod:`ttpace.planning.bound`): direct collocation, IPOPT."""

    grid_m: float | None = Field(100.0, gt=0, le=10_000, description="Length of a collocation interval [m] "
                                 "(intervals end at grid cells; the cells of corners and their braking zones "
                                 "are each their own); null: every grid cell of the course, 10 m. 100 m: the "
                                 "pipeline solves a bound per plan (the hilly demo loop's within 0.3 s of 50 m's).")
    tol: float = Field(1e-8, gt=0, lt=1, description="IPOPT's convergence tolerance (its scaled NLP error).")
    max_iter: int = Field(3000, ge=1, description="Most IPOPT iterations; a solve that needs more is an error, "
                          "never a number.")
    courses: list[str] | None = Field(None, description="The courses whose plans the pipeline bounds; null: "
                                      "every course of the run (a bound costs a plan's time or more).")
    weathers: list[str] | Literal["race-plan"] | None = Field(
        "race-plan", description="The weathers whose plans the pipeline bounds: race-plan, the report's race-plan "
        "weather only (a bound takes a plan's time or more); a list of them; null: every weather of the run (a "
        "forecast's never: the bound's air is steady).")
    study: BoundStudyConfig = Field(default_factory=BoundStudyConfig)


class WindGridConfig(_Section):
    """Grid of winds a plan is raced in."""

    speeds_mps: list[Annotated[float, Field(ge=0, le=60)]] = Field(
        [0.0, 2.5, 5.0, 7.5, 10.0], min_length=1, description="Wind speeds [m/s].")
    directions: int = Field(16, ge=1, le=3600, description="Number of evenly spaced directions.")


class MissedTargetsConfig(_Section):
    """Races in which each segment's power misses the plan by a normal error."""

    races: int = Field(1000, ge=1, description="Number of races.")
    sd_fraction: float = Field(0.02, ge=0, le=1, description="Standard deviation of the error / planned power.")
    stretch_m: tuple[float, float] | None = Field(
        None, description="[start_m, end_m] of the stretch whose split is studied; null takes the course's longest "
        "climb. Must lie within the course.")

    @model_validator(mode="after")
    def _ordered(self):
        if self.stretch_m is not None and not 0 <= self.stretch_m[0] < self.stretch_m[1]:
            raise ValueError(f"stretch_m {list(self.stretch_m)}: need 0 <= start_m < end_m")
        return self


class ConvergenceConfig(_Section):
    """Tree search against the better optimiser as n grows."""

    rider: str = Field("ganna", description="Rider of the study.")
    course: str = Field("tokyo2020-men-itt", description="Course of the study when present.")
    fallback_course: str = Field("demo-hilly-loop", description="Course used when the first is absent.")
    n: list[Annotated[int, Field(ge=1)]] = Field([100, 300, 1000, 3000], min_length=1, description="Values of n.")
    repeats: int = Field(3, ge=1, description="Tree searches per n, each with its own seed (the search is random).")


#: The kinds of ``ttpace step study``, in the order of their random streams: the registry
#: :data:`ttpace.params.study_kinds.STUDY_KINDS` holds one study a name, checked on import; the CLI's
#: choices read this (its --help does not import the studies' numba and pandas).
StudyKind = Literal["wind-grid", "random-winds", "rain", "missed-targets"]


class StudiesConfig(_Section):
    """Sensitivity studies."""

    seed: int = Field(2229048, ge=0, description="Seed of every random study (numpy needs it >= 0).")
    fatigue: FatigueModel = Field(
        "paper", description="Fatigue model of the paper-reproduction plans, studies and figures (wind grid, random "
        "winds, rain, missed targets, strategies, convergence), so that they reproduce the paper; race plans, "
        "head-unit files and validation use model.fatigue.")
    wind_grid: WindGridConfig = Field(default_factory=WindGridConfig)
    random_winds: int = Field(10000, ge=1, description="Number of random winds (direction uniform, speed uniform "
                              f"on 0 to {RANDOM_WIND_MAX_SPEED_MPS:g} m/s).")
    missed_targets: MissedTargetsConfig = Field(default_factory=MissedTargetsConfig)
    convergence: ConvergenceConfig = Field(default_factory=ConvergenceConfig)


class ReportConfig(_Section):
    """The report."""

    race_plan_weather: str = Field("calm", description="Weather scenario whose plan goes on the one-page race "
                                   "plans.")
    page_tiles: bool = Field(False, description="Add a map on OpenStreetMap tiles to each plan's HTML page (the "
                             "browser fetches them: online only; the plain map stays, and without this the page "
                             "sends no request).")


class ValidationConfig(_Section):
    """Predicted intervals against real finishing times (the reference data folder is the top-level shared_data).

    Each race is a Monte Carlo over its uncertain inputs, for the configured model and the paper's."""

    race_days: str = Field("data/race-days.yaml", description="Race-day conditions of every validation race "
                           "(weather, road), each value with its source or marked assumed, and its spread.")
    priors: str = Field("data/input-priors.yaml", description="Distributions of the uncertain inputs (CdA, C_rr, "
                        "masses, drivetrain, grip, the rider's curve), each with why.")
    samples: int = Field(1000, ge=1, description="Monte Carlo draws per race-day entry (a race and its rider) and "
                         "model.")
    seed: int = Field(2229048, ge=0, description="Seed of the Monte Carlo (numpy needs it >= 0).")
    reoptimise_check: int = Field(3, ge=0, description="Draws re-optimised for their own conditions, to measure "
                                  "what racing the nominal plan scaled to the draw's CP gives away.")
    ride: Literal["fastest-multiple", "cp-scaled"] = Field(
        "fastest-multiple", description="How each draw rides the nominal plan: its targets times the multiple "
        "with which the draw's rider finishes soonest (under curve, the highest that never empties him before the "
        "line), or times its CP over the nominal CP (a draw with another mix of CP and W' then empties early or "
        "finishes with energy to spare).")
    paper_model: dict[str, str | bool | int | float] = Field(
        default_factory=lambda: {"physics": "paper", "fatigue": "paper"},
        description="Model parameters of the paper's model, the second model of the validation table.")


class Config(_Section):
    """ttpace pipeline configuration (config.yaml). Unknown keys are errors."""

    tracks_dirs: list[str] = Field(["data/tracks"], min_length=1, description="Folders searched for courses, "
                                   "NAME.gpx or NAME.profile.csv (distance_m, elevation_m).")
    riders_dir: str = Field("data/riders", description="Folder of rider cards NAME.yaml with their power curves "
                            "NAME.mmp.csv.")
    courses: list[str] = Field([], description="Course names to run; empty runs every course found.")
    riders: list[str] = Field([], description="Rider names to run; empty runs every rider found.")
    weathers: list[str] = Field([], description="Weather scenario names to run (keys of `weather`); empty runs "
                                "every scenario.")
    course: CourseConfig = Field(default_factory=CourseConfig)
    model: ModelConfig = Field(default_factory=ModelConfig)
    weather: dict[str, WeatherScenario] = Field(default_factory=_default_weather, min_length=1,
                                                description="Weather scenarios, name -> wind and rain. Plans are "
                                                "made for every scenario.")
    optimizer: OptimizerConfig = Field(default_factory=OptimizerConfig)
    bound: BoundConfig = Field(default_factory=BoundConfig)
    studies: StudiesConfig = Field(default_factory=StudiesConfig)
    report: ReportConfig = Field(default_factory=ReportConfig)
    validation: ValidationConfig = Field(default_factory=ValidationConfig)
    team: TeamConfig = Field(default_factory=TeamConfig)
    robust: RobustConfig = Field(default_factory=RobustConfig)
    shared_data: str = Field("../shared/data", description="Folder of the reference data (real courses, race "
                             "results) for validation; $TTPACE_SHARED_DATA overrides it. When absent, validation "
                             "reports that it is absent.")

    @model_validator(mode="after")
    def _names_exist(self):
        unknown = [w for w in self.weathers if w not in self.weather]
        if unknown:
            raise ValueError(f"weathers: {', '.join(unknown)} not in weather (known: {', '.join(self.weather)})")
        # A scenario's name is a file name (results/plans/RIDER/COURSE/WEATHER.csv): "a/b" made a
        # folder, "" a hidden ".csv".
        bad = [w for w in self.weather if not is_result_name(w) or w in RESERVED_WEATHER_NAMES]
        if bad:
            raise ValueError(f"weather: {bad[0]!r} cannot name a weather scenario: its name is a file name, so "
                             f"{RESULT_NAME_RULE}, and not " + ", ".join(sorted(RESERVED_WEATHER_NAMES))
                             + " (a study's file beside the plans)")
        if self.report.race_plan_weather not in self.weather:
            raise ValueError(f"report.race_plan_weather: {self.report.race_plan_weather!r} is not a weather "
                             f"scenario (known: {', '.join(self.weather)}; a weather section given replaces the "
                             "default scenarios, so name one of these in report.race_plan_weather or add "
                             f"{self.report.race_plan_weather!r} to it)")
        if self.weathers and self.report.race_plan_weather not in self.weathers:
            raise ValueError(f"report.race_plan_weather: {self.report.race_plan_weather!r} is not among the weathers "
                             f"run ({', '.join(self.weathers)}): its plan goes on the race-plan page, so set it to "
                             "one of them")
        return self


# ----------------------------------------------------------------- loading


def _first_error(exc: ValidationError):
    errors = exc.errors(include_url=False)
    err = errors[0]
    where = tuple(err["loc"])
    if where and where[-1] in ("str", "bool", "int", "float"):
        # A value of a union (an override: text, true/false or a number) fails each member: the
        # number's reason is the one to give ("got nan" was "Input should be a valid string").
        members = {e["loc"][-1]: e for e in errors if tuple(e["loc"][:-1]) == where[:-1]}
        err, where = members.get("float", err), where[:-1]
    loc = ".".join(str(x) for x in where)
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif "input" in err and not isinstance(err["input"], (dict, list)):
        msg += f", got {err['input']!r}"
    return loc, msg


def load(data: dict | None, source="config") -> Config:
    """Validate a config mapping (defaults filled in); the first problem as one InputError."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(source, "", "a config is a mapping of keys to values")
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        loc, msg = _first_error(exc)
        raise InputError(source, loc, msg) from None


_MERGE_TAG = "tag:yaml.org,2002:merge"


def _refuse_repeated_keys(root) -> None:
    """A key given twice in one mapping of the composed YAML is an error (PyYAML keeps the last
    one silently: a card with ``mass_kg`` twice raced the second; a race-day entry copied and
    left unrenamed replaced the first). Checked on the nodes as written, before any ``<<:``
    merge is flattened into them (flattening rewrites a merged mapping in place, so a check at
    construction saw a merged key twice), and only a mapping's own keys: a key given beside
    ``<<:`` may override one it merges."""
    stack, seen = [root], set()
    while stack:
        node = stack.pop()
        if node is None or id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            own = set()
            for key, value in node.value:
                if key.tag != _MERGE_TAG and isinstance(key, yaml.ScalarNode):
                    if (key.tag, key.value) in own:
                        raise yaml.constructor.ConstructorError(None, None, f"key {key.value!r} given twice",
                                                                key.start_mark)
                    own.add((key.tag, key.value))
                stack.extend((key, value))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend(node.value)


#: Deepest nesting of brackets a card or config may have; theirs is 4 or 5.
MAX_YAML_DEPTH = 100


def _nesting_depth(text: str) -> int:
    """Deepest nesting of flow brackets ([ and {) in ``text``, by counting: brackets inside
    quoted text count too, which only overstates the depth of a file far from the limit."""
    depth = deepest = 0
    for ch in text:
        if ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(depth - 1, 0)
    return deepest


def read_yaml(path, what="YAML file", aliases=False):
    """A small YAML file: errors (and YAML alias bombs) as one line naming the file and place.

    ``aliases``: accept ``&anchor``/``*alias`` (the race-day file shares a race's day between
    its riders' entries with ``<<: *race``); a card or config refuses them."""
    path = Path(path)
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise InputError(path, "", "no such file") from None
    except IsADirectoryError:
        raise InputError(path, "", "is a folder, not a file") from None
    except OSError as exc:
        raise InputError(path, "", f"cannot read ({exc.strerror})") from None
    try:
        text = text.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(path, f"byte {exc.start}", f"not UTF-8 text; a {what} is UTF-8") from None
    if _nesting_depth(text) > MAX_YAML_DEPTH:  # PyYAML takes minutes on 100,000 nested brackets
        raise InputError(path, "", f"nested too deeply to be a {what} (over {MAX_YAML_DEPTH} levels)")
    try:
        # Aliases let a few lines expand to gigabytes (a "billion laughs"); no card or config needs them.
        for event in [] if aliases else yaml.parse(text, Loader=yaml.SafeLoader):
            if isinstance(event, yaml.AliasEvent):
                raise InputError(path, f"line {event.start_mark.line + 1}", "YAML aliases (*name) are not accepted")
        # One parse: the composed nodes are checked, then constructed (compose, then safe_load,
        # parsed the text twice).
        loader = yaml.SafeLoader(text)
        try:
            node = loader.get_single_node()
            _refuse_repeated_keys(node)
            return None if node is None else loader.construct_document(node)
        finally:
            loader.dispose()
    except RecursionError:  # thousands of nested [ or {: no card or config is built so
        raise InputError(path, "", f"nested too deeply to be a {what}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        place = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(path, place, f"not valid YAML ({problem})") from None


def settings_source(value) -> str:
    """How a message names where ``--settings`` came from: the file, or ``--settings`` for
    JSON text (what the pipeline's rules pass)."""
    return "--settings" if str(value).lstrip().startswith("{") else str(value)


def read_settings(value) -> tuple[dict, str]:
    """``--settings``: JSON text (what the rules pass) or a YAML/JSON file such as config.yaml."""
    value = str(value)
    if settings_source(value) == "--settings":
        try:
            data = json.loads(value)
        except json.JSONDecodeError as exc:
            raise InputError("--settings", f"column {exc.colno}", f"not valid JSON ({exc.msg})") from None
        except RecursionError:
            raise InputError("--settings", "", "nested too deeply to be a config") from None
        return data, "--settings"
    data = read_yaml(value, "config")
    return ({} if data is None else data), value


def get(cfg: Config, path: str):
    """``get(cfg, "optimizer.tree.n")``."""
    obj = cfg
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def field_info(path: str):
    """The pydantic FieldInfo of a dotted config key (its default and description)."""
    model = Config
    parts = path.split(".")
    for part in parts[:-1]:
        model = model.model_fields[part].annotation
    return model.model_fields[parts[-1]]


def default(path: str):
    return get(Config(), path)


def resolve(settings_value, given: dict[str, tuple[str, object]]) -> Config:
    """Defaults < the ``--settings`` file < options given on the command line.

    ``given`` maps a dotted key to (option, value) for every option the user gave;
    a bad value is reported under the option's name, a bad file key under the file.
    """
    data, source = read_settings(settings_value) if settings_value else ({}, "config")
    if not isinstance(data, dict):
        raise InputError(source, "", "a config is a mapping of keys to values")
    data = json.loads(json.dumps(data))  # a deep copy we may change
    for path, (_, value) in given.items():
        node = data
        parts = path.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise InputError(source, part, "must be a mapping")
        node[parts[-1]] = value
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        loc, msg = _first_error(exc)
        for path, (option, value) in given.items():
            if loc == path or loc.startswith(path + "."):
                raise InputError(option, str(_show(value)), msg.split(", got ")[0]) from None
        # A check across a section's keys (k <= n) reports the section: blame an option given
        # in it whose key the message names, else the option alone in it, else the file.
        inside = [(path, option, value) for path, (option, value) in given.items()
                  if loc and path.startswith(loc + ".")]
        named = [x for x in inside if x[0].rsplit(".", 1)[-1] in msg]
        keys = [k for k in _section_keys(loc) if k in msg]
        for _, option, value in named or (inside if not keys else []):
            raise InputError(option, str(_show(value)), msg.split(", got ")[0]) from None
        raise InputError(source, loc, msg) from None


def _section_keys(loc: str) -> list[str]:
    """The keys of the config section at dotted ``loc`` (none where it is not a section)."""
    try:
        model = field_info(loc).annotation
    except (KeyError, AttributeError):  # no such key, or inside a mapping (a weather scenario)
        return []
    return list(model.model_fields) if isinstance(model, type) and issubclass(model, BaseModel) else []


def _show(value):
    if isinstance(value, (list, tuple)):
        return ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    return f"{value:g}" if isinstance(value, float) and math.isfinite(value) else value


def schema() -> dict:
    """The JSON schema of config.yaml, with every key's description and default."""
    s = Config.model_json_schema(mode="validation")
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **s}


SCHEMA_HEADER = ("# GENERATED from src/ttpace/params/config.py by `python -m ttpace.params.config`; do not edit.\n"
                 "# Every key of config.yaml, with its description, default and range.\n")


def schema_yaml() -> str:
    return SCHEMA_HEADER + yaml.safe_dump(schema(), sort_keys=False, width=100)


if __name__ == "__main__":  # pragma: no cover - regenerates the schema file
    import argparse

    ap = argparse.ArgumentParser(prog="python -m ttpace.params.config",
                                 description="Write the JSON schema of config.yaml (as YAML) from the typed model.")
    ap.add_argument("out", nargs="?", default="workflow/schemas/config.schema.yaml", help="where to write it")
    out = Path(ap.parse_args().out)
    out.write_text(schema_yaml())
    print(f"wrote {out}")
