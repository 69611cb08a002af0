"""How long a run would take on a cluster of N nodes, from a dry run and the rules' benchmarks.

    snakemake -n -F --profile profiles/slurm --configfile config.yaml config/sweep.yaml \\
        --slurm-no-account > sweep-dry-run.txt
    python scripts/cluster_estimate.py sweep-dry-run.txt results/benchmarks --nodes 1 4 16 64

Reads the dry run's job count per rule and its group jobs ("Group job NAME" lines), and the
median wall time of each rule's jobs in a finished run's benchmarks (results/benchmarks/RULE/...
.tsv, one file a job). A rule the benchmarks do not have is named and counted at the median of
all jobs. The estimate, per N nodes of C cores (--cores-per-node): the work W (the sum over
rules of jobs x median seconds), plus a start-up of --overhead-s seconds for each cluster job
(group jobs and ungrouped jobs) and of --job-overhead-s for each rule job (inside a SLURM job the
plugin runs every job of a group through srun in a Snakemake of its own, which reads the
workflow again), spread over N x C cores, and never less than the run's longest cluster job
(--longest-s; by default the longest group job, its jobs one after another as the SLURM plugin
runs them, or the longest job alone: a dependent chain of short jobs is far shorter on these DAGs):

    T(N) = max(longest cluster job, (W + jobs x job overhead + cluster jobs x overhead) / (N x C)).

It assumes the queue starts every job at once (an idle cluster) and that one job uses one core
(every rule asks for one thread).
"""

from __future__ import annotations

import argparse
import re
import statistics
from collections import Counter
from pathlib import Path

import pandas as pd


def dry_run_counts(text: str) -> tuple[dict[str, int], Counter]:
    """(rule -> jobs, group -> group jobs) of a `snakemake -n` output."""
    stats = text.split("Job stats:", 1)[1].split("\n\n", 1)[0]
    counts = {}
    for line in stats.splitlines()[3:]:
        parts = line.split()
        if len(parts) >= 2 and parts[0] != "total" and parts[1].isdigit():
            counts[parts[0]] = int(parts[1])
    return counts, Counter(re.findall(r"Group job (\S+) \(", text))


def rule_medians(benchmarks: Path) -> dict[str, float]:
    """rule -> median wall time [s] of its jobs' benchmark files."""
    times: dict[str, list[float]] = {}
    for tsv in benchmarks.rglob("*.tsv"):
        rel = tsv.relative_to(benchmarks)
        rule = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        times.setdefault(rule, []).append(float(pd.read_csv(tsv, sep="\t")["s"].iloc[0]))
    return {rule: statistics.median(ts) for rule, ts in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dry_run", type=Path)
    ap.add_argument("benchmarks", type=Path)
    ap.add_argument("--nodes", type=int, nargs="+", default=[1, 4, 16, 64])
    ap.add_argument("--cores-per-node", type=int, default=32)
    ap.add_argument("--overhead-s", type=float, default=15.0, help="start-up of one cluster job [s]")
    ap.add_argument("--job-overhead-s", type=float, default=2.5, help="start-up of one rule job inside a cluster "
                    "job [s]: the Snakemake the plugin starts for it (2.0-2.4 s measured here for this workflow, "
                    "BENCHMARKS.md)")
    ap.add_argument("--longest-s", type=float, default=None, help="the longest single job [s] (default: the "
                    "slowest rule's median)")
    args = ap.parse_args()
    counts, groups = dry_run_counts(args.dry_run.read_text())
    medians = rule_medians(args.benchmarks)
    fallback = statistics.median(medians.values())
    missing = sorted(r for r in counts if r not in medians and r != "all")
    work_s = sum(n * medians.get(rule, fallback) for rule, n in counts.items() if rule != "all")
    grouped_rules, group_s = set(), []
    for block in args.dry_run.read_text().split("Group job ")[1:]:
        # a group's jobs are indented under it, and run one after another (the plugin's way)
        members = re.findall(r"^ {4}rule (\w+):", block, re.M)
        grouped_rules.update(members)
        group_s.append(sum(medians.get(r, fallback) + args.job_overhead_s for r in members))
    ungrouped = sum(n for rule, n in counts.items() if rule not in grouped_rules and rule != "all")
    cluster_jobs = sum(groups.values()) + ungrouped
    alone_s = [medians.get(r, fallback) + args.job_overhead_s for r in counts if r not in grouped_rules and r != "all"]
    longest = args.longest_s or max(group_s + alone_s)
    print(f"jobs: {sum(n for r, n in counts.items() if r != 'all')} in {len(counts) - 1} rules; cluster jobs: "
          f"{cluster_jobs} ({sum(groups.values())} group jobs: "
          + ", ".join(f"{g} {n}" for g, n in sorted(groups.items())) + f"; {ungrouped} jobs alone)")
    print(f"longest cluster job: {longest / 60:.1f} min (a group job's jobs in turn, or a job alone)")
    print(f"work: {work_s:,.0f} s = {work_s / 3600:.1f} core-hours (rule medians of {args.benchmarks})"
          + (f"; no benchmark for {', '.join(missing)}: counted at {fallback:.1f} s" if missing else ""))
    jobs = sum(n for r, n in counts.items() if r != "all")
    for n in args.nodes:
        t = max(longest, (work_s + jobs * args.job_overhead_s + cluster_jobs * args.overhead_s)
                / (n * args.cores_per_node))
        print(f"  {n:4d} nodes x {args.cores_per_node} cores: {t / 60:7.1f} min")


if __name__ == "__main__":
    main()
