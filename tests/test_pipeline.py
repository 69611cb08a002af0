"""End to end: the Snakemake pipeline on a copy of the repository with a small config.

One GPX dropped into data/tracks (and one rider into data/riders) gets its plans,
studies and figures with no other change; a second run does nothing; editing one GPX reruns only what depends on it;
a run killed mid-way and started again gives the results of an uninterrupted run.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import REPO, copy_tracked_files, enu_to_latlon, write_gpx

# One worker runs these in order (they share repo_copy's pipeline run): see addopts in pyproject.toml.
pytestmark = pytest.mark.xdist_group("pipeline")

SMALL = """
weather:
  calm: {wind_speed_mps: 0, wind_from_deg: 0, rain: false}
  wind-toward-east-10: {wind_speed_mps: 10, wind_from_deg: 270, rain: false}
optimizer:
  levels: {count: 5}
  tree: {n: 20, k: 3}
studies:
  wind_grid: {speeds_mps: [0, 10], directions: 4}
  random_winds: 200
  missed_targets: {races: 50}
  convergence: {rider: ganna, course: none, fallback_course: demo-park-loop, n: [5, 10]}
# The bounds (every calm plan's and paper plan's) on a coarser grid: at the default 100 m they were
# a quarter of these runs' job time (114 s of 432 s); tests/test_bound.py checks them at any grid.
bound: {grid_m: 250.0}
robust:
  members: 4
  draws: 2
  steps_w: [8.0]
  max_rounds: 3
  pipeline: {rider: ganna, course: demo-park-loop, objective: p90}
"""


def copy_repo(dest: Path):
    copy_tracked_files(dest)
    for f in ("demo-hilly-loop.gpx", "demo-flat-p2p.gpx"):
        (dest / "data" / "tracks" / f).unlink()
    for f in ("vanderpoel.yaml", "vanderpoel.mmp.csv", "dygert.yaml", "dygert.mmp.csv"):
        (dest / "data" / "riders" / f).unlink()  # one rider and one course to start with
    config = yaml.safe_load((dest / "config.yaml").read_text())
    config.update(yaml.safe_load(SMALL))  # replaces whole sections, so only these weathers run
    (dest / "config.yaml").write_text(yaml.safe_dump(config))
    return dest


def env():
    e = dict(os.environ)
    e["PATH"] = str(Path(sys.executable).parent) + os.pathsep + e["PATH"]
    e["TTPACE_SHARED_DATA"] = "/nonexistent"  # validation reports absence instead of running
    e.pop("CI", None)
    return e


def snakemake(workdir, *args, check=True, timeout=900):
    cmd = [sys.executable, "-m", "snakemake", "-c2", *args]
    out = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, env=env(), timeout=timeout)
    if check and out.returncode != 0:
        raise AssertionError(out.stdout[-3000:] + out.stderr[-3000:])
    return out


def scheduled_outputs(dry_run_text):
    """The output lines of the jobs a dry run would run."""
    return [line.split("output: ", 1)[1] for line in dry_run_text.splitlines() if "output: " in line]


def new_course(path):
    a = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    east, north = 450 * np.cos(a) + 300 * np.cos(3 * a), 450 * np.sin(a)
    lat, lon = enu_to_latlon(east, north, 47.0, 8.0)
    write_gpx(path, lat, lon, 400 + 20 * np.sin(2 * a))


@pytest.fixture(scope="module")
def repo_copy(tmp_path_factory):
    d = copy_repo(tmp_path_factory.mktemp("pipeline"))
    snakemake(d)
    return d


def test_full_run_makes_the_report(repo_copy):
    d = repo_copy
    for f in ("results/report/index.html", "results/report/index.md",
              "results/report/race-plans/race-plan-ganna-demo-park-loop.pdf",
              "results/report/figures/wind-grid-ganna-demo-park-loop.svg",
              "results/report/tables/validation.md", "results/report/figures/convergence.png",
              "results/studies/ganna/demo-park-loop/missed-targets.parquet",
              "results/report/tables/robust.md", "results/report/figures/robust.png",
              "results/report/race-plans/robust-plan-ganna-demo-park-loop.pdf",
              "results/report/race-plans/race-plan-ganna-demo-park-loop.html"):
        assert (d / f).exists(), f
    # The front page links the plan's HTML page and its FIT files.
    front = (d / "results/report/index.html").read_text()
    assert 'href="race-plans/race-plan-ganna-demo-park-loop.html"' in front
    assert 'href="../plans/ganna/demo-park-loop/calm.workout.fit"' in front
    rob = json.loads((d / "results/robust/ganna/demo-park-loop/calm.json").read_text())["robust"]
    assert rob["objective"] == "p90" and rob["robust"]["p90_s"] <= rob["deterministic"]["p90_s"]
    assert "reference data absent" in (d / "results/report/tables/validation.md").read_text()
    for rule in ("course", "plan", "wind_grid", "random_winds", "rain_table", "missed_targets", "race_plan",
                 "robust_plan", "robust_report", "robust_race_plan", "plan_page"):
        assert any((d / "results" / "logs" / rule).rglob("*.log")), rule
        assert any((d / "results" / "benchmarks" / rule).rglob("*.tsv")), rule


def test_second_run_does_nothing(repo_copy):
    text = snakemake(repo_copy, "-n").stdout
    assert "Nothing to be done" in text


def test_a_studys_key_reruns_that_study_alone(repo_copy):
    """Each study job got the whole studies section, so editing the convergence study (or one
    study's numbers) reran every wind-grid, random-winds, rain and missed-targets job."""
    def scheduled(change):
        return scheduled_outputs(snakemake(repo_copy, "-n", "--config", change).stdout)

    def studies_made(outputs):  # the study files the scheduled jobs write
        return {Path(f.strip()).name for o in outputs for f in o.split(",") if "results/studies/" in f}

    # The convergence study is one job an n and their gather: its files alone.
    made = studies_made(scheduled("studies={convergence: {repeats: 2}}"))
    assert "convergence.parquet" in made and len(made) > 1
    assert all(f == "convergence.parquet" or (f.startswith("n") and f.endswith(".parquet")) for f in made), made
    assert studies_made(scheduled("studies={random_winds: 37}")) == {"random-winds.parquet", "random-winds.json"}


def test_dropped_gpx_and_rider_get_everything_and_an_edit_reruns_only_its_course(repo_copy):
    d = repo_copy
    new_course(d / "data" / "tracks" / "dropped-in.gpx")
    for ext in ("yaml", "mmp.csv"):  # a new rider, dropped in the same way
        shutil.copy(REPO / "data" / "riders" / f"vanderpoel.{ext}", d / "data" / "riders" / f"newrider.{ext}")
    outputs = scheduled_outputs(snakemake(d, "-n").stdout)
    assert any("results/courses/dropped-in.parquet" in o for o in outputs)
    assert not any("results/courses/demo-park-loop.parquet" in o for o in outputs)  # not remade
    assert not any("plans/ganna/demo-park-loop" in o for o in outputs)
    snakemake(d)
    for f in ("results/plans/ganna/dropped-in/calm.csv", "results/plans/ganna/dropped-in/wind-toward-east-10.csv",
              "results/studies/ganna/dropped-in/missed-targets.json",
              "results/studies/ganna/dropped-in/wind-grid.parquet",
              "results/report/figures/strategy-dropped-in-calm.png",
              "results/report/figures/course-dropped-in-3d.png",
              "results/report/race-plans/race-plan-ganna-dropped-in.png",
              "results/riders/newrider.json", "results/plans/newrider/demo-park-loop/calm.csv",
              "results/plans/newrider/dropped-in/wind-toward-east-10.csv",
              "results/studies/newrider/dropped-in/random-winds.parquet",
              "results/report/race-plans/race-plan-newrider-demo-park-loop.pdf"):
        assert (d / f).exists(), f
    assert "newrider" in (d / "results/report/tables/rider-models.md").read_text()
    assert "dropped-in" in (d / "results/report/index.md").read_text()
    # Snakemake reruns on changed content (a bare `touch` keeps the checksum and is ignored).
    with open(d / "data" / "tracks" / "demo-park-loop.gpx", "a") as f:
        f.write("<!-- edited -->\n")
    outputs = scheduled_outputs(snakemake(d, "-n").stdout)
    assert any("courses/demo-park-loop.parquet" in o for o in outputs)
    assert not any("dropped-in" in o and "report/" not in o and "tables" not in o for o in outputs)


STUDIES = Path("results/studies/ganna/demo-park-loop")
RESUMED = ("wind-grid.parquet", "missed-targets.parquet", "rain.csv")


def test_killed_run_resumes_to_the_same_results(repo_copy, tmp_path):
    """Killed after its first plan and resumed, a run gives the uninterrupted run's plans and
    studies. Only the files compared are asked for (the plans and studies, not the report
    built on them): the kill and the resumption are the same, at half the jobs."""
    d = copy_repo(tmp_path)
    plans = sorted((repo_copy / "results" / "plans" / "ganna" / "demo-park-loop").glob("*.csv"))
    assert len(plans) == 2  # calm and wind-toward-east-10
    targets = [str(f.relative_to(repo_copy)) for f in plans] + [str(STUDIES / f) for f in RESUMED]
    cmd = [sys.executable, "-m", "snakemake", "-c2", *targets]
    proc = subprocess.Popen(cmd, cwd=d, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and not list((d / "results" / "plans").rglob("*.csv")):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)  # mid-way: after the first plan, before the studies
    proc.wait()
    assert not any((d / STUDIES / f).exists() for f in RESUMED)
    snakemake(d, "--unlock")  # a killed Snakemake leaves its lock behind
    snakemake(d, "--rerun-incomplete", *targets)
    for f in plans:
        assert (d / f.relative_to(repo_copy)).read_text() == f.read_text(), f.name
    for f in RESUMED:
        import pandas as pd

        rel = STUDIES / f
        if f.endswith(".parquet"):
            pd.testing.assert_frame_equal(pd.read_parquet(d / rel), pd.read_parquet(repo_copy / rel))
        else:
            assert (d / rel).read_text() == (repo_copy / rel).read_text()
