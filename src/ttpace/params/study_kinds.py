"""What each kind of ``ttpace step study`` is (its table, figure and config keys), apart from how
it races its plans (:data:`ttpace.analysis.studies.STUDIES`).

The workflow reads these when Snakemake reads the Snakefile, in every job of a cluster run
(each job reads the workflow again): here they cost no import of the simulator, numba or scipy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import get_args

from ttpace.params.config import StudyKind


@dataclass(frozen=True)
class StudyKindInfo:
    """One kind of study. ``table_suffix``: the table's format (``.parquet`` or ``.csv``);
    ``draws_figure``: whether the study draws one (``--figure``); ``config_keys``: the keys of the
    config's ``studies`` section it reads (the workflow hands each study job only these, so that
    editing one study reruns no other); ``needs_headings``: a wind study, which a course without
    headings (an elevation profile) cannot have."""

    name: str
    table_suffix: str
    draws_figure: bool
    config_keys: tuple[str, ...]
    needs_headings: bool
    description: str


#: Every kind, in the order of their random streams (each draws from its own stream of the seed,
#: :func:`ttpace.analysis.studies.study_rng`: a new kind goes last, or every study's draws change).
STUDY_KINDS: dict[str, StudyKindInfo] = {s.name: s for s in (
    StudyKindInfo("wind-grid", ".parquet", True, ("seed", "wind_grid"), True,
                  "the plans raced in every wind of a grid of speeds and directions"),
    StudyKindInfo("random-winds", ".parquet", True, ("seed", "random_winds"), True,
                  "the plans raced in random winds"),
    StudyKindInfo("rain", ".csv", False, ("seed",), False,
                  "plans for dry and wet roads raced on both"),
    StudyKindInfo("missed-targets", ".parquet", True, ("seed", "missed_targets"), False,
                  "the plan raced missing each target by a random fraction"),
)}
if tuple(STUDY_KINDS) != get_args(StudyKind):  # the CLI's choices and the config's names are StudyKind's
    raise ImportError(f"the study kinds {tuple(STUDY_KINDS)} are not ttpace.params.config.StudyKind "
                      f"{get_args(StudyKind)}")
#: The keys of the studies section the convergence study (``ttpace step convergence``) reads.
CONVERGENCE_CONFIG_KEYS = ("convergence",)
