"""The README's "Your own rider" walk-through, run as written on the real rides."""

import json
import re
import shlex
import shutil
from pathlib import Path

import fitdecode
import numpy as np
import pandas as pd
import pytest

from ttpace.cli.main import main as cli
from ttpace.inputs.mmp import envelope_w

REPO = Path(__file__).resolve().parents[1]


def walkthrough():
    """(card YAML, [argv, ...]) from the README section: its indented blocks, in order."""
    text = (REPO / "README.md").read_text()
    section = text.split("## Your own rider", 1)[1].split("\n## ", 1)[0]
    blocks, current = [], []
    for line in section.splitlines():
        if line.startswith("    "):
            current.append(line[4:])
        elif current:
            blocks.append(current)
            current = []
    if current:
        blocks.append(current)
    card = next(b for b in blocks if b[0].startswith("name:"))
    commands = [shlex.split(c) for b in blocks for c in b if c.startswith("ttpace ")]
    return "\n".join(card) + "\n", commands


def test_readme_walkthrough_end_to_end(shared_data, tmp_path, monkeypatch, capsys):
    card, commands = walkthrough()
    assert [c[1] for c in commands] == ["mmp", "fit", "aero", "course", "optimize", "export", "export", "step",
                                        "step"]
    assert [c[2] for c in commands[-2:]] == ["race-plan", "plan-page"]  # steps of the pipeline, run by hand
    (tmp_path / "data" / "riders").mkdir(parents=True)
    (tmp_path / "data" / "riders" / "me.yaml").write_text(card)
    shutil.copytree(REPO / "data" / "tracks", tmp_path / "data" / "tracks")
    monkeypatch.chdir(tmp_path)
    said = {}
    for argv in commands:
        argv = [a.replace("../shared/data", str(shared_data)) for a in argv[1:]]
        assert cli(argv) == 0, (argv, capsys.readouterr().err)
        said.setdefault(argv[0], capsys.readouterr())
    # "What you should see" (README): the numbers and the two warnings it names.
    fit_out = json.loads(said["fit"].out)
    assert (round(fit_out["cp_w"], 1), round(fit_out["w_prime_j"] / 1000, 1)) == (323.7, 3.1)
    assert "W' of 3.1 kJ is under 5 kJ" in said["fit"].err
    assert "CdA 0.4032 m² (± 0.0166), C_rr 0.00739 (± 0.00098, bounded by the prior) on 2 laps" in said["aero"].out
    assert "cannot tell C_rr from CdA" in said["aero"].err
    assert "misses the recorded one by 11.1 m rms" in said["aero"].err

    curve = pd.read_csv("data/riders/me.mmp.csv", comment="#")
    np.testing.assert_array_equal(curve["envelope_power_w"], envelope_w(curve["power_w"]))
    fitted = json.loads((tmp_path / "results/riders/me.json").read_text())
    assert fitted["a_w"] == 25 and fitted["fixed_parameters"] == ["a_w"]
    # Both rides are in the curve. Ride 4078723797's best 600 s (323.3 W) is below its best
    # 900 s (326.5 W, SOURCES.md) and the Edge 810 does neither better: the envelope raises 600 s.
    assert fitted["raised_points"] == [{"duration_s": 600.0, "power_w": 323.3, "envelope_power_w": 326.5}]
    assert curve["source"].str.contains("Edge810").any() and curve["source"].str.contains("4078723797").any()
    assert (tmp_path / "results" / "me-aero.png").exists()

    plan = pd.read_csv("results/plans/me/demo-park-loop/calm.csv")
    summary = json.loads((tmp_path / "results/plans/me/demo-park-loop/calm.json").read_text())
    assert summary["finish_time_s"] > 0 and np.isfinite(plan["split_time_s"]).all()
    # The warnings the README names, kept in the fit's and the plan's JSON for the front page.
    assert [w["kind"] for w in fitted["warnings"]] == ["small_w_prime", "curve_above_record"]
    assert [w["kind"] for w in summary["warnings"]] == ["plan_above_record"]
    assert "of the rider's best on record" in summary["warnings"][0]["message"]
    assert (tmp_path / "results" / "me-race-plan.html").stat().st_size < 10e6
    with fitdecode.FitReader("results/plans/me/demo-park-loop/calm.workout.fit") as reader:
        steps = [f for f in reader if f.frame_type == fitdecode.FIT_FRAME_DATA and f.name == "workout_step"]
    # The park loop neither empties nor coasts, so the head unit gets one step a run of
    # segments of the same whole watts (neighbours that ask no change are joined).
    assert not np.isfinite(plan["empty_at_m"]).any() and (plan["coasting_m"] == 0).all()
    watts = plan["power_w"].round().to_numpy()
    assert len(steps) == 1 + int((watts[1:] != watts[:-1]).sum())
    total = sum(s.get_value("duration_distance") for s in steps)
    assert total == pytest.approx(plan["end_m"].iloc[-1], abs=0.01 * len(steps))  # cm rounding a step
    with fitdecode.FitReader("results/plans/me/demo-park-loop/calm.course.fit") as reader:
        names = [f.get_value("name") for f in reader
                 if f.frame_type == fitdecode.FIT_FRAME_DATA and f.name == "course_point"]
    assert re.fullmatch(rf"S1(-\d+)? {plan['power_w'].iloc[0]:.0f} W", names[0]) and len(names) == len(steps)
    # The page, named from the card the plan recorded (no --rider-card given to race-plan).
    assert (tmp_path / "results" / "me-race-plan.png").stat().st_size > 0
    assert (tmp_path / "results" / "me-race-plan.pdf").read_bytes().startswith(b"%PDF")

