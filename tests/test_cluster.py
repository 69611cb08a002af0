"""The cluster's tools: scripts/compare_runs.py (CI's local run against its SLURM run) and
scripts/cluster_estimate.py (a dry run and benchmarks into hours)."""

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[1]


def compare(a, b):
    return subprocess.run([sys.executable, str(REPO / "scripts/compare_runs.py"), str(a), str(b)],
                          capture_output=True, text=True)


def tree(root, plan_csv="segment_id,power_w\n0,400\n", wall=1.0, team_stopped="max_evaluations", team_csv="a\n1\n"):
    (root / "plans/ganna/park").mkdir(parents=True)
    (root / "plans/ganna/park/calm.csv").write_text(plan_csv)
    (root / "plans/ganna/park/calm.json").write_text(json.dumps({"finish_time_s": 600.0, "wall_time_s": wall}))
    (root / "report/tables").mkdir(parents=True)
    pd.DataFrame({"n": [1, 2], "wall_time_s": [wall, wall], "gap_s": [0.5, 0.25]}).to_csv(
        root / "report/tables/convergence.csv", index=False)
    (root / "logs").mkdir()
    (root / "logs/x.log").write_text(f"took {wall} s\n")
    (root / "teams/six/park").mkdir(parents=True)
    (root / "teams/six/park/plan.csv").write_text(team_csv)
    (root / "teams/six/park/plan.json").write_text(json.dumps({"search": {"stopped_by": team_stopped,
                                                                                 "wall_time_s": wall}}))
    return root


def test_runs_that_differ_only_in_wall_times_and_logs_are_the_same(tmp_path):
    res = compare(tree(tmp_path / "a"), tree(tmp_path / "b", wall=2.0))
    assert res.returncode == 0, res.stdout
    assert "0 differ" in res.stdout


def test_a_plan_one_byte_off_or_a_file_in_one_run_only_fails(tmp_path):
    res = compare(tree(tmp_path / "a"), tree(tmp_path / "b", plan_csv="segment_id,power_w\n0,401\n"))
    assert res.returncode == 1 and "plans/ganna/park/calm.csv: plan file differs" in res.stdout
    b = tree(tmp_path / "c")
    (b / "report/tables/extra.csv").write_text("x\n1\n")
    res = compare(tree(tmp_path / "d"), b)
    assert res.returncode == 1 and "report/tables/extra.csv: only in" in res.stdout


def test_a_team_plan_must_be_equal_even_when_its_search_stopped_at_its_budget(tmp_path):
    """A team search stops at a count of races, the same on any node: a team plan that differs
    fails however its search stopped (the former wall-time allowance is gone), and one that
    differs only in its wall time passes."""
    res = compare(tree(tmp_path / "a"), tree(tmp_path / "b", team_csv="a\n2\n"))
    assert res.returncode == 1 and "teams/six/park/plan.csv" in res.stdout
    res = compare(tree(tmp_path / "c", team_stopped="time_budget_s"), tree(tmp_path / "d", team_csv="a\n2\n"))
    assert res.returncode == 1 and "teams/six/park/plan.csv" in res.stdout
    res = compare(tree(tmp_path / "e"), tree(tmp_path / "f", wall=7.0))
    assert res.returncode == 0, res.stdout


def test_cluster_estimate_counts_jobs_groups_and_work(tmp_path):
    dry = tmp_path / "dry.txt"
    dry.write_text("Job stats:\njob      count\n-----  -------\nplan          80\nvalidation     1\nall            1\n"
                   "total         82\n\n[x] Group job plans (jobs in lexicogr. order):\n\n    rule plan:\n"
                   "[x] Group job plans (jobs in lexicogr. order):\n\n    rule plan:\n")
    for rule, seconds in (("plan", [4.0, 6.0, 5.0]), ("validation", [100.0])):
        for i, s in enumerate(seconds):
            f = tmp_path / "bench" / rule / f"{i}.tsv"
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_text(f"s\th:m:s\n{s}\t0:00:01\n")
    def estimate(job_overhead_s):
        return subprocess.run([sys.executable, str(REPO / "scripts/cluster_estimate.py"), str(dry),
                               str(tmp_path / "bench"), "--nodes", "1", "--cores-per-node", "4", "--overhead-s", "10",
                               "--job-overhead-s", str(job_overhead_s)], capture_output=True, text=True,
                              check=True).stdout

    out = estimate(0)
    # 80 plans at their median 5 s and one 100 s validation: 500 s of work; 2 group jobs and one
    # alone at 10 s each; on 4 cores (500 + 30) / 4 = 132.5 s = 2.2 min, above the longest job.
    assert "cluster jobs: 3 (2 group jobs: plans 2; 1 jobs alone)" in out
    assert "work: 500 s" in out and "2.2 min" in out
    # Each of the 81 jobs' own Snakemake at 2 s: (500 + 162 + 30) / 4 = 173 s = 2.9 min.
    assert "2.9 min" in estimate(2)
