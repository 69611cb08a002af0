"""The warnings that matter, gathered from the run's files: each plan's (its JSON's ``warnings``,
:mod:`ttpace.planning.plan_warnings`) and each fitted rider's (:mod:`ttpace.model.rider_fit`),
each naming the rider, the course and what to check. Shown on the report's front page
(:mod:`ttpace.outputs.index_page`) and printed at the end of a pipeline run (the Snakefile's
``onsuccess``), where a user of ``snakemake -c2`` sees them: the rule logs said them alone."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ttpace.planning.plan_files import plan_place


def _warnings_of(path: Path) -> list:
    """The ``warnings`` list of a JSON file; none for a file that is absent, unreadable or has
    none (a plan written before plans kept them: its log has said it)."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    found = data.get("warnings") if isinstance(data, dict) else None
    return [w for w in found if isinstance(w, dict) and "message" in w] if isinstance(found, list) else []


def gather_warnings(plan_summaries=(), fits=()) -> list[dict]:
    """Every warning of the plans' JSON files (``results/plans/RIDER/COURSE/WEATHER.json``) and of
    the fitted riders (``results/riders/RIDER.json``), as ``{rider, course, weather, kind, message,
    check, file}``; a fit's course is every course (``None``): its curve is raced on all of them."""
    out = []
    for f in map(Path, fits):
        out += [{"rider": f.stem, "course": None, "weather": None, **w, "file": str(f)} for w in _warnings_of(f)]
    for f in map(Path, plan_summaries):
        rider, course, weather = plan_place(f)
        out += [{"rider": rider, "course": course, "weather": weather, **w, "file": str(f)}
                for w in _warnings_of(f)]
    return out


def warning_line(w: dict) -> str:
    """One warning in words: who, where, what and what to check."""
    where = f"on {w['course']}" + (f" ({w['weather']})" if w.get("weather") else "") if w.get("course") \
        else "on every course (the fitted curve)"
    check = f" Check: {w['check']}." if w.get("check") else ""
    return f"{w['rider']} {where}: {w['message']}{check}"


def print_run_warnings(plan_summaries=(), fits=(), stream=None) -> list[dict]:
    """Print the run's warnings, one a line under a heading (nothing when there is none)."""
    found = gather_warnings(plan_summaries, fits)
    stream = stream or sys.stderr
    if found:
        print(f"\nttpace: {len(found)} warning{'s' if len(found) > 1 else ''} to check before racing "
              "(also on results/report/index.html):", file=stream)
        for w in found:
            print(f"  - {warning_line(w)}", file=stream)
    return found
