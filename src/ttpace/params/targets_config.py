"""The ``optimizer.targets`` section of the configuration: fewer, coarser targets.

Kept beside :mod:`ttpace.params.config` (which includes it as ``OptimizerConfig.targets``) so
that neither module passes 600 lines.
"""

from __future__ import annotations

from pydantic import Field

from ttpace.params.section import _Section

#: The head unit's band about a target, as a fraction of it: the FIT workout's +-3 %
#: (``ttpace.outputs.export.POWER_RANGE_FRACTION``, a stage above this one; a test holds the
#: two equal).
HEAD_UNIT_BAND_FRACTION = 0.03


class TargetsConfig(_Section):
    """Neighbouring targets merged where the head unit cannot tell them apart and it costs
    next to nothing (a flat course's 34 targets between 389 and 397 W saved 0.5 s over one)."""

    merge: bool = Field(True, description="Merge neighbouring segments whose targets differ by less than "
                        "band_fraction (one within the other's band), while the merged plan, raced by the "
                        "simulator, is at most max_cost_s slower than the optimiser's.")
    band_fraction: float = Field(HEAD_UNIT_BAND_FRACTION, ge=0, le=0.2, description="The head unit's band about "
                                 "a target, a fraction of it (the FIT workout's 0.03 either side).")
    max_cost_s: float = Field(1.0, ge=0, le=600, description="Most time the merged plan may lose on the "
                              "optimiser's, raced by the same simulator [s]; the plan's JSON and its page say "
                              "what it cost.")
