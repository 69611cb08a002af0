#!/usr/bin/env python3
"""The team time trial on a real course: the demo six, and six identical riders against one alone.

    python benchmarks/team.py [--shared ../shared/data] [--course tokyo2020-men-itt.gpx]
                              [--rider ganna] [--max-evaluations 9000]

Builds the course (``ttpace course``), fits the demo team's riders (``ttpace fit``), then times
``ttpace team`` on the shipped demo team (the issue asks under 60 s on Tokyo), and on a team of
six copies of one rider (``--rider``, his fit copied under six names) against his own
individual plan (``ttpace optimize``, default method) on the same course and model: how much
faster the line is than the rider alone. Each command is a fresh process; its wall time is
measured around it. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RIDERS = ["ganna", "vanderpoel", "synthetic-rouleur-1", "synthetic-rouleur-2", "synthetic-rouleur-3",
          "synthetic-rouleur-4"]


def ttpace(*args) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ttpace.cli.main", *map(str, args)], check=True, cwd=REPO,
                   stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def card_dir(name):
    return REPO / ("data/teams/riders" if name.startswith("synthetic") else "data/riders")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", default=str(REPO.parent / "shared/data"))
    ap.add_argument("--course", default="tokyo2020-men-itt.gpx")
    ap.add_argument("--rider", default="ganna")
    ap.add_argument("--max-evaluations", type=int, default=9000, help="team.max_evaluations [races]")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        course = tmp / "course.parquet"
        ttpace("course", Path(a.shared) / "courses" / a.course, "-o", course)
        riders = tmp / "riders"
        riders.mkdir()
        for name in RIDERS:
            ttpace("fit", card_dir(name) / f"{name}.mmp.csv", "-o", riders / f"{name}.json")
        copies = [f"{a.rider}-{k}" for k in range(1, 7)]
        for c in copies:
            shutil.copy(riders / f"{a.rider}.json", riders / f"{c}.json")
        same = tmp / "same-six.yaml"
        same.write_text(f"name: six {a.rider}\nroster: [{', '.join(copies)}]\n")
        settings = json.dumps({"team": {"max_evaluations": a.max_evaluations}})
        rows = []
        for label, team in (("demo six", REPO / "data/teams/demo-six.yaml"), (f"six {a.rider}", same)):
            out = tmp / label.replace(" ", "-")
            wall = ttpace("team", "--course", course, "--team", team, "--riders", riders, "--settings", settings,
                          "-o", out)
            plan = json.loads((out / "plan.json").read_text())
            rows.append((label, plan, wall))
        solo_out = tmp / "solo.csv"
        solo_wall = ttpace("optimize", "--course", course, "--rider", riders / f"{a.rider}.json", "-o", solo_out)
        solo = json.loads(solo_out.with_suffix(".json").read_text())
    print("| team | plan [s] | grid's best [s] | equal pulls [s] | CP-proportional [s] | wall [s] | "
          "lowest energy of each rider |\n| --- | --- | --- | --- | --- | --- | --- |")
    for label, plan, wall in rows:
        b, s = plan["baselines"], plan["search"]
        low = ", ".join(f"{r['lowest_energy']:.2f}" + (" (drops)" if r["dropped_at_m"] else "") for r in plan["riders"])
        print(f"| {label} | {plan['finish_time_s']:.1f} | {s['grid_best_s']:.1f} | {b['equal_pulls_s']:.1f} | "
              f"{b['cp_proportional_s']:.1f} | {wall:.1f} | {low} |")
    t_solo = solo["finish_time_s"]
    t_team = rows[1][1]["finish_time_s"]
    print(f"\n{a.rider} alone (`ttpace optimize`): {t_solo:.1f} s ({solo_wall:.1f} s wall); six of him: "
          f"{t_team:.1f} s, {100 * (t_solo - t_team) / t_solo:.1f} % less time, "
          f"{100 * (t_solo / t_team - 1):.1f} % more speed")


if __name__ == "__main__":
    main()
