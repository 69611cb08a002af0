"""The ``bound.study`` section: the discrete plan's gap to the continuous bound as its
segments and power levels grow (:mod:`ttpace.analysis.bound_study`).

Kept beside :mod:`ttpace.params.config` (which includes it as ``BoundConfig.study``) so that
neither module passes 600 lines.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from ttpace.params.section import _Section


class BoundStudyConfig(_Section):
    """The report's study of the paper's own limits: few segments and few power levels, measured
    as the segment plan's distance to the continuous bound (issue 34)."""

    rider: str = Field("ganna", description="Rider of the study (one of the run's; the study is left out if not).")
    course: str = Field("demo-hilly-loop", description="Course of the study (one of the run's whose race-plan "
                        "weather is bounded: bound.courses and bound.weathers; the study is left out if not).")
    segment_counts: list[Annotated[int, Field(ge=1, le=1000)]] = Field(
        [5, 10, 20, 40, 80], min_length=1,
        description="Numbers of equal segments of each segmentation, beside the course's own segments (5, 10, 20, "
        "40, 80 are nested: each cuts where the one before does, so the exact optimum can only improve along "
        "them).")
    level_counts: list[Annotated[int, Field(ge=2, le=64)]] = Field(
        [3, 5, 9, 17], min_length=1, description="Numbers of power levels of the dynamic programme alone "
        "(the levels span optimizer.levels' CP fractions; 3, 5, 9, 17 are nested: each set holds the one before, "
        "so the exact optimum can only improve along them).")
