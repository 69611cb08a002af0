"""A team plan from the files of the earlier stages, and what ``ttpace team`` writes of it.

:func:`load_team_line` reads the course, the team file, each rider's fit (``RIDERS/NAME.json``)
with the card the fit recorded, and the drafting table, and builds the
:class:`ttpace.planning.team_line.TeamLine`; :func:`make_team_plan` plans it
(:func:`ttpace.planning.team.optimise`) and gives the plan table (one row a pull) and its
JSON summary; :func:`write_team_plan` writes ``plan.csv`` and ``plan.json``.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ttpace.base.errors import InputError, atomic_output
from ttpace.base.provenance import all_or_nothing, find_recorded, finite_or_none, input_record
from ttpace.base.tables import write_json
from ttpace.inputs.course import read_course, segments_path_for
from ttpace.inputs.drafting import DEFAULT_DRAFTING, gap_of, line_fractions, read_drafting
from ttpace.inputs.rider import read_card, read_fitted
from ttpace.inputs.segments import read_segments
from ttpace.inputs.team import fitted_riders_in, read_team, with_rules
from ttpace.params.model_params import params_record
from ttpace.planning import team as T
from ttpace.planning import team_refine as R
from ttpace.planning import team_squad as S
from ttpace.planning import team_squad_parts as P
from ttpace.planning.feasibility import SIMULATOR_ERROR, hardest_effort, within_curve
from ttpace.planning.team_line import TeamLine, line_rider, swing_off_s

#: Model parameters that are one rider's (his card's or his curve's): a team's riders each have
#: their own, so a --param setting one for all of them is refused.
RIDER_PARAMS = ("mass_kg", "bike_mass_kg", "cda_m2", "crr", "cp_w", "w_prime_j", "pmax_w", "a_w")


def check_team_params(params):
    """Refuse a rider's own parameter given for the whole team (every rider would race it)."""
    given = [k for k in RIDER_PARAMS if getattr(params, k) is not None]
    if given:
        raise InputError("--param", given[0], "is each rider's own (his card or his curve): a team's riders are "
                         "raced with their own; edit the cards or refit instead")


def drafting_path(setting: str) -> Path:
    """The drafting table a setting names; the shipped one where the default path is not there
    (``ttpace team`` run outside the project's folder)."""
    path = Path(setting)
    if not path.exists() and setting == "data/drafting.csv":
        return DEFAULT_DRAFTING
    return path


def _card_of(name, fitted_path):
    fitted = read_fitted(fitted_path)
    card, _ = find_recorded(fitted.get("card_file"), fitted.get("card_file_resolved"), fitted.get("card_sha256"))
    if card is None:
        raise InputError(fitted_path, "card_file", f"rider {name!r}: the card the fit recorded is not there "
                         f"({fitted.get('card_file')}, from {Path.cwd()}): a team's riders race with their cards "
                         "(mass, CdA, C_rr); fit them again with --card")
    return fitted, Path(card)


@dataclass
class TeamInputs:
    """Everything a team's plans are made from, read and checked once."""

    team: object  # ttpace.inputs.team.Team
    course: pd.DataFrame
    segments: pd.DataFrame
    riders: dict  # name -> LineRider, the whole roster
    fractions: dict
    gap_m: float
    params: object
    cfg: object
    course_path: str
    inputs: dict


def read_team_inputs(course_path, team_path, riders_dir, cfg, params, segments_path=None, counted=None,
                     allow_drops=None) -> TeamInputs:
    """The team file, the course, each roster rider's fit with the card it recorded, the drafting
    table; ``counted`` and ``allow_drops``, if given, replace the team file's (the studies)."""
    riders_files = fitted_riders_in(riders_dir)
    team = with_rules(read_team(team_path, riders_files, f"the riders folder {riders_dir}"), counted, allow_drops)
    course, _ = read_course(course_path)
    seg_path = segments_path or segments_path_for(course_path)
    segments = read_segments(seg_path, course)
    fits = {name: _card_of(name, riders_files[name]) for name in team.roster}
    draft_path = drafting_path(cfg.team.drafting)
    table = read_drafting(draft_path)
    riders = {n: line_rider(n, fits[n][0], read_card(fits[n][1]), params) for n in team.roster}
    inputs = {"course": course_path, "segments": seg_path, "team": team_path, "drafting": draft_path}
    for n in team.roster:
        inputs[f"rider {n}"] = riders_files[n]
        inputs[f"card {n}"] = fits[n][1]
    return TeamInputs(team, course, segments, riders, line_fractions(table, cfg.team.gap), gap_of(table, cfg.team.gap),
                      params, cfg, str(course_path), inputs)


def line_of(ti: TeamInputs, names):
    """(line, lead power, rules) of the riders ``names`` of the roster."""
    line = TeamLine(ti.course, [ti.riders[n] for n in names], ti.params, ti.fractions, gap_m=ti.gap_m,
                    drift_back_mps=ti.cfg.team.drift_back_mps, course_path=ti.course_path)
    lead = T.LeadPower(line, ti.segments)
    rules = T.Rules(ti.team.counted, ti.team.allow_drops,
                    tuple(names.index(r) for r in ti.team.must_finish if r in names))
    return line, lead, rules


def _squad_key(ti: TeamInputs) -> str:
    """The key a roster screen's parts of this team carry (:func:`ttpace.planning.team_squad_parts.squad_key`)."""
    hashes = {name: rec["sha256"] for name, rec in input_record(ti.inputs).items()}
    rules = {"counted": ti.team.counted, "allow_drops": ti.team.allow_drops, "size": ti.team.size,
             "roster": list(ti.team.roster), "must_finish": list(ti.team.must_finish)}
    return P.squad_key(hashes, params_record(ti.params), ti.cfg.team.model_dump(), rules)


def _screened(ti: TeamInputs):
    """(every team of the roster, their bounds, whether the bound holds, plan_of a team)."""
    team, cfg = ti.team, ti.cfg
    teams = S.teams_of(team.roster, team.size, team.must_finish)
    screening = S.bound_holds(ti.params)
    terms = None

    def bound_of(names):
        nonlocal terms
        if not screening:
            return 0.0
        line, _, _ = line_of(ti, list(names))
        terms = terms or S.course_terms(line)
        return S.lower_bound_s(line.riders, ti.fractions, team.counted, terms, ti.params.g_mps2,
                               ti.params.start_speed_mps)

    def plan_of(names):
        line, lead, rules = line_of(ti, list(names))
        return R.plan(line, lead, rules, search_space(line, cfg), max_rounds=cfg.team.max_rounds,
                      max_evaluations=cfg.team.squad_max_evaluations, time_budget_s=cfg.team.squad_time_budget_s)

    return teams, {t: bound_of(t) for t in teams}, screening, plan_of


def screen_chunk(ti: TeamInputs, chunk: int, chunks: int) -> dict:
    """The roster screen of the ``chunk``-th (from 1) of ``chunks`` chunks of the team's teams
    (:func:`ttpace.planning.team_squad.chunks`): the part ``ttpace step team-squad-chunk`` writes."""
    if len(ti.team.roster) == ti.team.size:
        raise InputError(ti.inputs["team"], "roster", f"{len(ti.team.roster)} riders for a team of "
                         f"{ti.team.size}: no roster screen to split (ttpace team plans it as it is)")
    teams, bounds, screening, plan_of = _screened(ti)
    mine = S.chunks(teams, bounds, chunks)[chunk - 1]
    rows, dropped = S.screen_chunk(mine, bounds, plan_of)
    return {"chunk": chunk, "chunks": chunks, "key": _squad_key(ti), "teams": len(teams), "chunk_teams": mine,
            "planned": rows, "dropped_by_bound": dropped, "bound_valid": screening, "path": f"chunk {chunk}"}


def choose_team(ti: TeamInputs, parts=None):
    """The starters: the roster itself when it is ``size`` riders, else the best of the roster
    screen (:mod:`ttpace.planning.team_squad`) gathered from ``parts`` (each read by
    :func:`ttpace.planning.team_squad_parts.read_part`) or, without them, from every chunk of
    ``team.squad_chunks`` screened here in turn: the same computation; (names, the squad's
    summary or None)."""
    team, cfg = ti.team, ti.cfg
    if len(team.roster) == team.size:
        if parts:
            raise InputError("--squad-parts", parts[0]["path"], f"{team.name} has a roster of its size "
                             f"({team.size}): it is not screened, so no parts go with it")
        return list(team.roster), None
    if parts is None:
        parts = [screen_chunk(ti, k, cfg.team.squad_chunks) for k in range(1, cfg.team.squad_chunks + 1)]
    n_chunks = P.check_parts(parts, _squad_key(ti))
    best = S.gather(p["planned"] for p in parts)
    parts = sorted(parts, key=lambda p: p["chunk"])
    squad = {"teams": parts[0]["teams"], "planned": len(best),
             "dropped_by_bound": sum(p["dropped_by_bound"] for p in parts), "bound_valid": parts[0]["bound_valid"],
             "max_evaluations_each": cfg.team.squad_max_evaluations,
             "time_budget_s_each": cfg.team.squad_time_budget_s, "chunks": n_chunks,
             "per_chunk": [{"chunk": p["chunk"], "teams": len(p["chunk_teams"]), "planned": len(p["planned"]),
                            "dropped_by_bound": p["dropped_by_bound"]} for p in parts],
             "best": [{"team": r["team"], "finish_time_s": finite_or_none(r["finish_time_s"]),
                       "lower_bound_s": r["lower_bound_s"], "evaluations": r["evaluations"]}
                      for r in best[:S.KEEP]]}
    return list(best[0]["team"]), squad


def search_space(line, cfg) -> T.Space:
    length = float(line.cell_end_m[-1])
    drops = tuple(float(np.round(f * length, -1)) for f in cfg.team.drop_fractions)
    return T.Space(tuple(float(x) for x in cfg.team.pull_choices_m), drops)


# ------------------------------------------------------------------ the plan's files


def _pull_rows(line, out, names) -> pd.DataFrame:
    """One row a pull: where, who leads, his power, the speed, every rider's power and energy."""
    race, rows = out.race, []
    t0 = np.concatenate([[0.0], race.time_s])
    for p in race.pulls:
        s = slice(p.c0, p.c1)
        dt = np.diff(t0[p.c0:p.c1 + 1])
        dur = float(dt.sum())
        row = {"start_m": float(line.cell_start_m[p.c0]), "end_m": float(line.cell_end_m[p.c1 - 1]),
               "leader": names[p.leader], "line_riders": len(p.line),
               "lead_power_w": float(np.sum(race.power_w[p.leader, s] * dt) / dur) if dur > 0 else math.nan,
               "speed_mps": (float(line.cell_end_m[p.c1 - 1] - line.cell_start_m[p.c0]) / dur) if dur > 0 else
               math.nan, "duration_s": dur}
        for i, n in enumerate(names):
            row[f"power_w_{n}"] = float(np.sum(race.power_w[i, s] * dt) / dur) if dur > 0 else math.nan
        for i, n in enumerate(names):
            row[f"energy_{n}"] = float(race.energy[i, p.c1 - 1]) if race.active[i, p.c1 - 1] else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def _rider_records(line, out, names):
    """Each rider: his time (the line's, or null once dropped), where he dropped, his hardest effort."""
    race, d = out.race, out.decisions
    records = []
    for i, n in enumerate(names):
        active = race.active[i]
        last = int(np.flatnonzero(active)[-1]) if active.any() else 0
        hard = hardest_effort(race.time_s[:last + 1], race.power_w[i, :last + 1], line.riders[i].fitted)
        dropped = math.isfinite(d.drop_m[i])
        records.append({
            "name": n, "finish_time_s": None if dropped else finite_or_none(race.finish_time_s),
            "dropped_at_m": float(line.cell_end_m[last]) if dropped else None,
            "within_curve": within_curve(hard), "hardest_effort": hard,
            "lowest_energy": float(race.energy[i, active].min()) if active.any() else 1.0,
            "pulls": sum(1 for p in race.pulls if p.leader == i and (p.c0 == 0 or race.pulls[race.pulls.index(p) - 1]
                                                                     .leader != i)),
            "mean_power_w": float(np.sum(race.power_w[i, :last + 1] * np.diff(race.time_s[:last + 1], prepend=0.0))
                                  / race.time_s[last]),
        })
    return records


def change_of_lead(line, lead, rules, out) -> dict:
    """What a change of lead costs: the swinging rider's extra work and the team's time, against
    the same decisions raced with changes that cost nothing (no time out of the draft)."""
    d = out.decisions
    free_line = replace_line(line, drift_back_mps=1e12)
    free = T.best_scale(free_line, lead_for(free_line, lead), d, rules, hint=out.scale)
    same_scale = free_line.race(out.race.pulls, lead.of(d, out.scale))
    dt = np.diff(out.race.time_s, prepend=0.0)
    dt_free = np.diff(same_scale.time_s, prepend=0.0)
    extra_j = float(np.sum(out.race.power_w * dt) - np.sum(same_scale.power_w * dt_free))
    changes = sum(1 for a, b in zip(out.race.pulls, out.race.pulls[1:]) if a.leader != b.leader)
    return {
        "changes": changes,
        "swing_off_s_line_of_team": swing_off_s(len(d.order), line.gap_m, line.drift_back_mps),
        "drift_back_mps": line.drift_back_mps,
        "extra_work_j_per_change": extra_j / changes if changes else None,
        "time_cost_s_per_change": ((out.finish_time_s - free.finish_time_s) / changes
                                   if changes and math.isfinite(free.finish_time_s) else None),
        "finish_time_s_free_changes": finite_or_none(free.finish_time_s),
        "model": "the leader who swings off rides beside the line out of the draft (drag fraction 1) while the "
                 "others pass him, (n - 1) x (1.85 m bike, the UCI's longest, + wheel gap) / drift_back_mps; the "
                 "speed he gives up and regains is not counted (eased off, then pedalled back)",
    }


def replace_line(line, **changes):
    """The same line with other change-of-lead numbers (its models kept: they do not depend on them)."""
    other = TeamLine.__new__(TeamLine)
    other.__dict__.update(line.__dict__)
    for k, v in changes.items():
        setattr(other, k, v)
    return other


def lead_for(line, lead):
    other = T.LeadPower.__new__(T.LeadPower)
    other.__dict__.update(lead.__dict__)
    other.line = line
    return other


def make_team_plan(course_path, team_path, riders_dir, cfg, params, segments_path=None, counted=None,
                   allow_drops=None, squad_parts=None):
    """Plan a team on a course: (plan table, JSON summary); ``counted``, ``allow_drops``: see
    :func:`read_team_inputs`; ``squad_parts``: the roster screen's parts (:func:`choose_team`)."""
    ti = read_team_inputs(course_path, team_path, riders_dir, cfg, params, segments_path, counted, allow_drops)
    names, squad = choose_team(ti, squad_parts)
    team, gap = ti.team, ti.gap_m
    line, lead, rules = line_of(ti, names)
    space = search_space(line, cfg)
    plan = R.plan(line, lead, rules, space, max_rounds=cfg.team.max_rounds, max_evaluations=cfg.team.max_evaluations,
                  time_budget_s=cfg.team.time_budget_s)
    best = plan.best
    if not math.isfinite(best.finish_time_s):
        raise InputError(team_path, "", f"no plan keeps every rider of {team.name} within his curve on "
                         f"{course_path} (the line stalls or a rider empties at every speed tried)")
    table = _pull_rows(line, best, names)
    d = best.decisions
    summary = {
        "team": names, "team_name": team.name, "counted": team.counted, "allow_drops": team.allow_drops,
        "finish_time_s": finite_or_none(best.finish_time_s),
        "riders": _rider_records(line, best, names),
        "baselines": {"equal_pulls_s": finite_or_none(plan.equal_pulls.finish_time_s),
                      "cp_proportional_s": finite_or_none(plan.cp_proportional.finish_time_s),
                      "equal_pulls_pull_m": list(plan.equal_pulls.decisions.pull_m),
                      "cp_proportional_pull_m": list(plan.cp_proportional.decisions.pull_m),
                      "equal_pulls_speed_mps": plan.equal_pulls.scale,
                      "cp_proportional_speed_mps": plan.cp_proportional.scale,
                      "saved_vs_equal_pulls_s": finite_or_none(plan.equal_pulls.finish_time_s - best.finish_time_s),
                      "saved_vs_cp_proportional_s": finite_or_none(plan.cp_proportional.finish_time_s
                                                                   - best.finish_time_s)},
        "decisions": {"order": [names[i] for i in d.order], "pull_m": dict(zip(names, d.pull_m)),
                      "drop_m": {n: finite_or_none(x) for n, x in zip(names, d.drop_m)},
                      "lead_power_shape": d.shape, "gain_per_percent_grade": d.gain, "scale": best.scale,
                      "scale_unit": "m/s" if d.shape == "speed" else "W",
                      "stretch_factors": [{"start_m": float(a), "end_m": float(b), "factor": float(f)} for a, b, f in
                                          zip(ti.segments["start_m"], ti.segments["end_m"], d.stretch)]},
        "change_of_lead": change_of_lead(line, lead, rules, best),
        "search": {"evaluations": plan.evaluations, "rounds": plan.rounds, "wall_time_s": plan.wall_time_s,
                   "history_s": plan.history, "stopped_by": plan.stopped_by,
                   "grid_best_s": finite_or_none(plan.grid_best.finish_time_s) if plan.grid_best else None,
                   "refine_moves": plan.refine_moves,
                   "scale_tolerance": T.SCALE_TOLERANCE},
        "drafting": {"gap_m": gap, "gap": cfg.team.gap, "fractions": {str(n): list(map(float, f)) for n, f in
                                                                       line.fractions.items()}},
        "squad": squad,
        "simulator_error": SIMULATOR_ERROR,
        "params": params_record(params), "settings": {"team": cfg.team.model_dump()},
        "inputs": input_record(ti.inputs),
    }
    return table, summary


def team_outputs(outdir) -> dict:
    out = Path(outdir)
    return {"-o (plan.csv)": out / "plan.csv", "-o (plan.json)": out / "plan.json"}


#: What ``ttpace team`` writes in its folder (and a FIT workout per rider, NAME.workout.fit).
TEAM_FOLDER_FILES = ("plan.csv", "plan.json", "plan.png", "plan.pdf")


def check_team_folder(outdir):
    """Refuse, before any work, an output folder the plan may not replace: a file, or a folder
    holding anything but a team plan's files (the plan replaces the whole folder)."""
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise InputError("-o", str(out), "is a file: a team plan is written as a folder")
    if out.is_dir():
        stray = sorted(f.name for f in out.iterdir()
                       if f.name not in TEAM_FOLDER_FILES and not f.name.endswith(".workout.fit"))
        if stray:
            raise InputError("-o", str(out), f"holds files that are not a team plan's ({stray[0]}): the plan "
                             "replaces the whole folder; give a new folder or an earlier team plan's")


@contextmanager
def atomic_folder(outdir):
    """A temporary folder beside ``outdir`` to write a plan's files into, renamed to ``outdir``
    only once every file is written: an error on the way leaves no folder, or the one there
    before as it was (the pipeline's rule declares the folder as its output)."""
    out = Path(outdir)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    try:
        with all_or_nothing():  # the files land in the temporary folder, not at the command's end
            yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    tmp.chmod(0o755)  # mkdtemp's is 0700: a results folder as any other
    old = out.with_name(f".{out.name}.old-{os.getpid()}") if out.exists() else None
    if old is not None:
        out.rename(old)
    tmp.rename(out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def write_team_plan(outdir, table, summary):
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_output(out / "plan.csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.10g")
    write_json(summary, out / "plan.json")

