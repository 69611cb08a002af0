"""What a coach must check in a plan, kept in the plan's JSON (``warnings``) as well as said in
the job's log: a plan that asks more than the rider's best on record for some duration. The
report's front page and the end of a pipeline run gather them (:mod:`ttpace.outputs.run_warnings`)
with the fits' own (a W' under 5 kJ, a fitted curve above the best on record:
:mod:`ttpace.model.rider_fit`)."""

from __future__ import annotations


def _m_ss(seconds) -> str:
    """A duration [s] as m:ss (h:mm:ss from an hour), rounded to the second before it splits."""
    whole = round(seconds)
    if whole < 3600:
        return f"{whole // 60}:{whole % 60:02d}"
    return f"{whole // 3600}:{whole // 60 % 60:02d}:{whole % 60:02d}"


def above_record_warning(summary: dict, fatigue: str, record_file: str) -> dict | None:
    """The warning of a plan above the rider's best on record (``summary["against_record"]`` not
    within), None when it is within: ``{"kind", "message", "check"}``, the message in the log's
    words. ``fatigue``: the fatigue model the plan was made with; ``record_file``: the rider's
    curve (the MMP file the fit read)."""
    rec = summary.get("against_record")
    if not rec or rec["within"]:
        return None
    # A plan of the paper's model is beyond the curve as well: the curve is not to blame there.
    hard = summary.get("hardest_effort")
    if summary.get("within_curve", True):
        why = "the curve it keeps within is above the rider's own best there"
        check = ("the fitted curve against the rider's rides (a long all-out effort on record, or cp_w fixed on "
                 "the card), and ride the plan's hardest stretch by feel")
    else:
        why = "it is beyond the rider's fitted curve too" + (
            f", {hard['ratio'] * 100:.1f} % of it for {_m_ss(hard['duration_s'])}" if hard else "") + \
            f" (fatigue model {fatigue})"
        check = f"the fatigue model: the {fatigue} model lets a plan exceed the rider's curve"
    message = (f"the plan asks {rec['plan_w']:.0f} W for {_m_ss(rec['duration_s'])}, {rec['ratio'] * 100:.1f} % of "
               f"the rider's best on record for that long ({rec['recorded_w']:.0f} W, {record_file}): {why}")
    return {"kind": "plan_above_record", "message": message + ".", "check": check}
