"""The roster screen's chunks as files: what ``ttpace step team-squad-chunk`` writes of one chunk
(:mod:`ttpace.planning.team_squad`: :func:`~ttpace.planning.team_squad.chunks`) and what
``ttpace team --squad-parts`` reads back and checks before it gathers them.

A part is a small strict-JSON file: which chunk of how many, the key of what it was screened
from (:func:`squad_key`: the sha256 of the inputs' bytes, the model's parameters, the team's
rules and the screen's search settings), and each team planned (names, finish time, lower bound,
races). Parts of another team, course, rider fit or setting are refused, and so are a chunk
given twice, a chunk missing and parts that do not agree on the count of chunks.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

from ttpace.base.errors import InputError
from ttpace.base.tables import write_json

#: What a part says it is (a JSON file of anything else is refused by it).
KIND = "ttpace roster screen chunk"
#: The team settings a team's plan in the screen depends on (the plan's own budget does not).
SCREEN_SETTINGS = ("drafting", "gap", "drift_back_mps", "pull_choices_m", "drop_fractions", "max_rounds",
                   "squad_max_evaluations", "squad_time_budget_s")
PART_KEYS = ("chunk", "chunks", "key", "teams", "chunk_teams", "planned", "dropped_by_bound", "bound_valid")


def squad_key(input_hashes: dict, params_record: dict, team_settings: dict, rules: dict) -> str:
    """The sha256 of what every team's plan in the screen is made from (module docstring)."""
    what = {"inputs": input_hashes, "params": params_record, "rules": rules,
            "team": {k: team_settings[k] for k in SCREEN_SETTINGS}}
    return hashlib.sha256(json.dumps(what, sort_keys=True, default=str).encode()).hexdigest()


def parse_chunk(text: str) -> tuple[int, int]:
    """``K/N`` (1 <= K <= N) as (K, N); a bad one is refused in one line."""
    try:
        k, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise InputError("--chunk", text, "expected K/N, the K-th of N chunks (e.g. 2/4)") from None
    if not 1 <= k <= n:
        raise InputError("--chunk", text, f"chunk {k} of {n}: K must be from 1 to N")
    return k, n


def write_part(path, chunk: int, chunks: int, key: str, n_teams: int, chunk_teams, rows, dropped: int,
               bound_valid: bool, team_name: str) -> None:
    write_json({"kind": KIND, "team_name": team_name, "chunk": chunk, "chunks": chunks, "key": key,
                "teams": n_teams, "chunk_teams": [list(t) for t in chunk_teams], "planned": rows,
                "dropped_by_bound": dropped, "bound_valid": bound_valid}, path)


def read_part(path) -> dict:
    """A part, its finish times back as numbers (null, a team with no plan within the curves: inf)."""
    try:
        part = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(path, "", f"not a roster screen's part (`ttpace step team-squad-chunk`): {exc}") from None
    if not isinstance(part, dict) or part.get("kind") != KIND:
        raise InputError(path, "kind", "not a roster screen's part (`ttpace step team-squad-chunk`)")
    missing = [k for k in PART_KEYS if k not in part]
    if missing:
        raise InputError(path, missing[0], "missing: not a whole roster screen's part")
    for key in ("chunk", "chunks", "teams", "dropped_by_bound"):
        if not isinstance(part[key], int) or isinstance(part[key], bool) or part[key] < 0:
            raise InputError(path, key, f"{part[key]!r}: a whole number expected")
    if not 1 <= part["chunk"] <= part["chunks"]:
        raise InputError(path, "chunk", f"chunk {part['chunk']} of {part['chunks']}: from 1 to the count of chunks")
    if not isinstance(part["planned"], list):
        raise InputError(path, "planned", "a list of the teams planned expected")
    for k, row in enumerate(part["planned"]):
        _check_row(path, k, row)
        row["finish_time_s"] = math.inf if row["finish_time_s"] is None else float(row["finish_time_s"])
    part["path"] = str(path)
    return part


def _check_row(path, k, row) -> None:
    """A planned team of a part: its riders' names, its time (null: none within the curves), bound and races."""
    place = f"planned[{k}]"
    if not isinstance(row, dict) or not all(x in row for x in ("team", "finish_time_s", "lower_bound_s",
                                                                 "evaluations")):
        raise InputError(path, place, "a team planned needs team, finish_time_s, lower_bound_s and evaluations")
    if not isinstance(row["team"], list) or not all(isinstance(n, str) for n in row["team"]):
        raise InputError(path, f"{place}.team", "a list of riders' names expected")
    numbers = [row["lower_bound_s"]] + ([] if row["finish_time_s"] is None else [row["finish_time_s"]])
    if any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in numbers):
        raise InputError(path, place, "finish_time_s and lower_bound_s must be numbers (the time null: no plan)")


def check_parts(parts: list[dict], key: str) -> int:
    """Refuse parts that are not every chunk of one screen of this team (module docstring);
    the count of chunks."""
    if not parts:
        raise InputError("--squad-parts", "", "no part given")
    n = parts[0]["chunks"]
    seen: dict[int, str] = {}
    for part in parts:
        if part["key"] != key:
            raise InputError(part["path"], "key", "screened from other inputs or settings than this plan's (the "
                             "team file, course, riders' fits, model parameters or the screen's team settings "
                             "differ): screen its chunks again")
        if part["chunks"] != n:
            raise InputError(part["path"], "chunks", f"a chunk of {part['chunks']}, but {parts[0]['path']} is "
                             f"one of {n}: parts of one screen")
        if part["chunk"] in seen:
            raise InputError(part["path"], "chunk", f"chunk {part['chunk']} of {n} is {seen[part['chunk']]} too")
        seen[part["chunk"]] = part["path"]
    missing = sorted(set(range(1, n + 1)) - set(seen))
    if missing:
        raise InputError(parts[0]["path"], "chunks", f"chunk {missing[0]} of {n} is not among the parts: give "
                         "every chunk")
    return n
