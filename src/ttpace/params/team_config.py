"""The ``team`` section of the configuration: the team time trial's model and search.

Kept beside :mod:`ttpace.params.config` (which holds every other section and includes this
one as ``Config.team``) so that neither module passes 600 lines.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from ttpace.params.section import _Section

#: The default budgets [races]: what the former wall-time budgets (45 s a plan, 10 s a team of
#: the roster screen) reached on the demo courses on this project's 2-core machine.
MAX_EVALUATIONS = 9000
SQUAD_MAX_EVALUATIONS = 2000


class TeamConfig(_Section):
    """The team time trial (``ttpace team``): drafting, the change of lead, the plan's search."""

    teams_dir: str = Field("data/teams", description="Folder of team files NAME.yaml: the pipeline plans every "
                           "team found there on every course, in the race-plan weather.")
    riders_dir: str = Field("data/teams/riders", description="Folder of riders only teams ride (cards NAME.yaml "
                            "with curves NAME.mmp.csv, as in riders_dir), fitted for the teams' plans only.")
    teams: list[str] = Field([], description="Team names to run; empty runs every team found.")
    courses: list[str] | None = Field(None, description="The courses the pipeline plans the teams on (in the "
                                      "race-plan weather); null: every course of the run that gets a race plan. "
                                      "A team plan, its roster screen and its studies cost some minutes a course.")
    drafting: str = Field("data/drafting.csv", description="The drafting table: drag fraction of the solo CdA by "
                          "position for lines of 1 to 8 riders at each wheel gap, with sources.")
    gap: Literal["nominal", "range_low", "range_high"] = Field(
        "nominal", description="Which wheel gap of the drafting table the line rides: its nominal one (0.15 m) or "
        "an end of the studies' range (0.05 m, 1.0 m).")
    drift_back_mps: float = Field(
        2.0, gt=0.2, le=10, description="How much slower the leader who swings off rides while the line passes "
        "him [m/s]; he is out of the draft for (riders - 1) x (1.85 m + gap) / this (5 s for a line of six at "
        "0.15 m). An assumption: a rider drifting back at 7 km/h below the line's speed.")
    pull_choices_m: list[Annotated[float, Field(ge=0, le=20000)]] = Field(
        [0, 200, 400, 600, 800, 1000, 1200, 1400, 1600], min_length=2,
        description="Pull lengths the search moves between [m] (0: the rider never leads).")
    drop_fractions: list[Annotated[float, Field(gt=0, lt=1)]] = Field(
        [0.5, 0.65, 0.8, 0.9], description="Where a rider may be planned to drop, as fractions of the course.")
    max_rounds: int = Field(50, ge=0, le=10000, description="Most rounds of the plan's descent.")
    max_evaluations: int = Field(
        MAX_EVALUATIONS, ge=1, le=10_000_000, description="Races of the line after which the plan's search "
        "stops (half for the grid's descents, the rest for the refinement; it stops at most one decision's "
        "races past it): the same plan on any machine. 9,000 is about what the former 45 s wall-time budget "
        "reached on the demo hilly loop on a 2-core AMD EPYC (9,178 races in 45.9 s; 7,255 on Tokyo).")
    time_budget_s: float | None = Field(None, gt=0, description="Optional safety cap on the plan's search "
                                        "[s] of wall time, off (null) by default: where a search it stops ends "
                                        "depends on the machine's speed and load, so two runs may differ.")
    studies: bool = Field(True, description="The report's team studies: every team on every course planned again "
                          "with no drops, timed on its third rider, and at each end of the drafting table's range of "
                          "gaps, against its plan and the plan's baselines (a figure and a table each).")
    squad_max_evaluations: int = Field(
        SQUAD_MAX_EVALUATIONS, ge=1, le=10_000_000, description="Races of the line after which the search of "
        "each team the roster screen plans stops, when the roster is larger than the team's size; the chosen "
        "team is then planned again with max_evaluations. 2,000 is about what the former 10 s budget reached "
        "per team on the demo hilly loop on a 2-core AMD EPYC (the 45 s plan: 9,178 races).")
    squad_time_budget_s: float | None = Field(None, gt=0, description="Optional safety cap on the search of "
                                              "each team of the roster screen [s] of wall time, off (null) by "
                                              "default (see time_budget_s).")
    squad_chunks: int = Field(4, ge=1, le=10_000, description="Chunks the roster screen's teams are split into "
                              "(round-robin in order of their lower bound), each screened on its own (a job of "
                              "the pipeline each) and gathered: the best over the chunks. A one-job run screens "
                              "the same chunks in turn, so the chosen team and its plan are the same.")

    @model_validator(mode="after")
    def _some_pull(self):
        if not any(x > 0 for x in self.pull_choices_m):
            raise ValueError("pull_choices_m needs a length above 0 (someone must lead)")
        return self
