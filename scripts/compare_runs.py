"""Compare two results/ trees of one configuration, such as a local run and a SLURM run.

    python scripts/compare_runs.py results-local results

Plans must be the same byte for byte: every plan CSV and FIT file under results/plans,
results/paper-plans and results/teams. Their JSON summaries and Parquet traces must be equal
with their wall times set aside (the bytes hold how long the search took), and so must every
other JSON, Parquet (data and metadata) and CSV table of the run, a column or key named for a
wall time set aside. Not compared: figures and pages (PNG, SVG, PDF, HTML), logs, benchmarks,
a Markdown table whose CSV twin is compared, and report/index.md, which quotes those tables.

Team plans are compared as every other plan: their search stops at a count of races
(``team.max_evaluations``, ``team.squad_max_evaluations``), not at a wall time, so a loaded
node plans them as a free one does (a run that sets the optional wall-time caps
``team.time_budget_s`` or ``team.squad_time_budget_s`` gives that up, and is reported as
differing). The sha256 of a file that holds a wall time (a plan's record of its bound) is set
aside with the wall time. Exit 1, listing what differs,
when anything else compared differs or a file is in one tree only.
"""

from __future__ import annotations

import io
import json
import re
import sys
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

PLAN_FOLDERS = ("plans", "paper-plans", "teams", "team-studies")
NOT_COMPARED = {".png", ".svg", ".pdf", ".log", ".tsv", ".html"}
WALL_TIME = re.compile(r"wall", re.I)


def _holds_wall_time(obj) -> bool:
    if isinstance(obj, dict):
        return any(WALL_TIME.search(k) or _holds_wall_time(v) for k, v in obj.items())
    return isinstance(obj, list) and any(_holds_wall_time(v) for v in obj)


def without_wall_times(obj):
    """``obj`` without its wall times, nor the sha256 of a record that holds one (a plan's record
    of its bound file: the file holds the solver's wall time, so its hash differs with it)."""
    if isinstance(obj, dict):
        hashed_time = _holds_wall_time(obj)
        return {k: without_wall_times(v) for k, v in obj.items()
                if not WALL_TIME.search(k) and not (k == "sha256" and hashed_time)}
    if isinstance(obj, list):
        return [without_wall_times(v) for v in obj]
    return obj


def _table(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=[c for c in df.columns if WALL_TIME.search(str(c))])


def _parquet(path: Path) -> tuple[pd.DataFrame, dict]:
    table = pq.read_table(path)
    meta = json.loads((table.schema.metadata or {}).get(b"ttpace", b"{}"))
    return _table(table.to_pandas()), without_wall_times(meta)


def differs(a: Path, b: Path, rel: Path) -> str:
    """"" when the two files agree as this run's rules say, else how they differ."""
    x, y = a.read_bytes(), b.read_bytes()
    if x == y:
        return ""
    if rel.suffix == ".json":
        same = without_wall_times(json.loads(x)) == without_wall_times(json.loads(y))
        return "" if same else "JSON differs beyond wall times"
    if rel.suffix == ".parquet":
        (da, ma), (db, mb) = _parquet(a), _parquet(b)
        return "" if da.equals(db) and ma == mb else "Parquet differs beyond wall times"
    if rel.parts[0] in PLAN_FOLDERS:
        return "plan file differs (bytes)"
    if rel.suffix == ".csv":
        ta, tb = (_table(pd.read_csv(io.BytesIO(z), dtype=str, keep_default_na=False)) for z in (x, y))
        return "" if ta.equals(tb) else "table differs beyond wall times"
    return "bytes differ"


def compared(root: Path) -> set[Path]:
    out = set()
    for p in root.rglob("*"):
        rel = p.relative_to(root)
        if not p.is_file() or p.suffix in NOT_COMPARED or {"logs", "benchmarks"} & set(rel.parts):
            continue
        if rel == Path("report/index.md") or (p.suffix == ".md" and p.with_suffix(".csv").exists()):
            continue
        out.add(rel)
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    a, b = map(Path, argv)
    for root in (a, b):
        if not root.is_dir():
            print(f"compare_runs: {root}: not a folder", file=sys.stderr)
            return 2
    fa, fb = compared(a), compared(b)
    problems = [f"{rel}: only in {a}" for rel in sorted(fa - fb)] + [f"{rel}: only in {b}" for rel in sorted(fb - fa)]
    problems += [f"{rel}: {why}" for rel in sorted(fa & fb) if (why := differs(a / rel, b / rel, rel))]
    plans = sum(1 for rel in fa & fb if rel.parts[0] in PLAN_FOLDERS)
    print(f"compare_runs: {len(fa & fb)} files compared ({plans} of plans), {len(problems)} differ")
    for line in problems:
        print(f"  {line}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
