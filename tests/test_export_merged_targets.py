"""Fewer, coarser targets: neighbouring targets within the head unit's band merged where it
costs at most optimizer.targets.max_cost_s, the cost reported, the CSV, the FIT workout and the
page following the merged targets.

References: the same optimisation with merging off (its finish is what the cost is against);
``ttpace simulate`` racing the merged CSV; fitdecode decoding the FIT workout (not the Garmin SDK
that wrote it); and, for the greedy search, a made-up model whose race time is a closed form.
"""

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from test_export import decode

from ttpace.cli.main import main as cli
from ttpace.outputs.export import POWER_RANGE_FRACTION
from ttpace.params.targets_config import HEAD_UNIT_BAND_FRACTION
from ttpace.planning.merge_targets import merge_targets, within_band

REPO = __import__("pathlib").Path(__file__).resolve().parents[1]


def runs(power_w):
    """The targets a rider sees: runs of one power along the plan."""
    p = np.round(np.asarray(power_w, float), 6)
    return int(1 + np.count_nonzero(np.diff(p)))


@pytest.fixture(scope="module")
def flat_plans(tmp_path_factory):
    """Dygert on the flat demo course, planned with the targets merged (the default) and not."""
    d = tmp_path_factory.mktemp("merged")
    course, rider = d / "demo-flat-p2p.parquet", d / "dygert.json"
    assert cli(["course", str(REPO / "data/tracks/demo-flat-p2p.gpx"), "-o", str(course)]) == 0
    assert cli(["fit", str(REPO / "data/riders/dygert.mmp.csv"), "-o", str(rider)]) == 0
    settings = d / "unmerged.yaml"
    settings.write_text("optimizer:\n  targets:\n    merge: false\n")
    plans = {}
    for name, extra in (("merged", []), ("unmerged", ["--settings", str(settings)])):
        out = d / name / "calm.csv"
        assert cli(["optimize", "--course", str(course), "--rider", str(rider), "--rider-card",
                    str(REPO / "data/riders/dygert.yaml"), *extra, "-o", str(out)]) == 0
        plans[name] = (out, pd.read_csv(out, comment="#"), json.loads(out.with_suffix(".json").read_text()))
    return SimpleNamespace(dir=d, course=course, rider=rider, **plans)


def test_the_bands_are_the_head_units():
    """The config's default band is the FIT workout's (params cannot import outputs)."""
    assert HEAD_UNIT_BAND_FRACTION == POWER_RANGE_FRACTION


def test_a_flat_courses_targets_collapse_to_a_few(flat_plans):
    """The issue's flat course: 30+ targets a few watts apart (inside the +-3 % band) become a few."""
    _, unmerged, _ = flat_plans.unmerged
    _, merged, summary = flat_plans.merged
    assert len(unmerged) >= 30 and runs(unmerged["power_w"]) >= 20
    assert len(merged) == len(unmerged)  # the plan keeps its segments, one power over each group
    assert runs(merged["power_w"]) <= 3
    rec = summary["merged_targets"]
    assert rec["targets_before"] == runs(unmerged["power_w"]) and rec["targets_after"] == runs(merged["power_w"])
    # The groups cover the segments in order, each at one power in the CSV.
    groups = rec["merged"]
    assert groups[0][0] == 1 and groups[-1][1] == len(merged)
    assert all(b[0] == a[1] + 1 for a, b in zip(groups, groups[1:]))
    for a, b in groups:
        assert np.ptp(merged["power_w"].iloc[a - 1:b]) == 0


def test_the_reported_cost_is_the_simulated_difference_and_within_the_setting(flat_plans, capsys):
    """The cost is the merged plan's finish less the unmerged plan's, both raced by the simulator:
    against the same optimisation with merging off (same seed: the same targets before merging),
    and against `ttpace simulate` racing the merged CSV."""
    merged_csv, _, merged = flat_plans.merged
    _, _, unmerged = flat_plans.unmerged
    rec = merged["merged_targets"]
    # Both finishes are the simulator's floating point over the same cells: 1e-6 s is rounding.
    assert rec["unmerged_finish_time_s"] == pytest.approx(unmerged["finish_time_s"], abs=1e-6)
    assert rec["cost_s"] == pytest.approx(merged["finish_time_s"] - unmerged["finish_time_s"], abs=1e-6)
    assert rec["cost_s"] <= rec["max_cost_s"] == 1.0
    capsys.readouterr()
    assert cli(["simulate", "--course", str(flat_plans.course), "--rider", str(flat_plans.rider), "--rider-card",
                str(REPO / "data/riders/dygert.yaml"), "--plan", str(merged_csv), "--json"]) == 0
    raced = json.loads(capsys.readouterr().out)
    assert raced["finish_time_s"] == pytest.approx(merged["finish_time_s"], abs=1e-6)


def test_the_workout_follows_the_merged_targets(flat_plans):
    """The FIT workout of the merged plan has a step a target (and where the energy runs out),
    decoded by fitdecode; the unmerged plan's has one a segment."""
    counts = {}
    for name in ("merged", "unmerged"):
        csv, table, _ = getattr(flat_plans, name)
        out = flat_plans.dir / name / "calm.workout.fit"
        assert cli(["export", str(csv), "--course", str(flat_plans.course), "--format", "fit-workout",
                    "-o", str(out)]) == 0
        steps = decode(out)["workout_step"]
        counts[name] = len(steps)
        powers = {s["custom_target_power_low"] for s in steps}
        # Each target's band in the workout is the merged power's: as many distinct as targets,
        # plus the exhausted power where the plan empties before the line.
        assert len(powers) <= runs(table["power_w"]) + 1
    assert counts["merged"] <= 4 and counts["unmerged"] >= 30


def test_the_page_says_what_merging_cost(flat_plans):
    """The race-plan page: a row a target, and a line saying how many were merged and what it cost."""
    from ttpace.outputs.report import race_plan_figure

    csv, _, summary = flat_plans.merged
    fig = race_plan_figure(flat_plans.course, csv)
    (table,) = [t for ax in fig.axes for t in ax.tables]
    assert max(r for r, _ in table.get_celld()) == summary["merged_targets"]["targets_after"]
    said = " ".join(" ".join(t.get_text() for ax in fig.axes for t in ax.texts).split())
    rec = summary["merged_targets"]
    assert f"{rec['targets_before']} targets merged into {rec['targets_after']} within the head unit's ±3 % band" \
        in said
    import matplotlib.pyplot as plt

    plt.close(fig)


# ------------------------------------------------------------ the greedy search on a closed form

class ClosedFormModel:
    """Segments of grade g raced at constant power with no inertia: P = k v^3 + m g_n g v, solved
    for v by Cardano's formula (one real root for g >= 0), so a segment of L m takes L / v s; W'
    spent at (P - CP) per second above CP, and a plan that spends more than W' does not finish
    (inf). Vectorised over strategies like RaceModel.simulate."""

    def __init__(self, lengths_m, grades, k=0.25, mass_kg=85.0, cp_w=300.0, w_prime_j=20_000.0):
        self.lengths_m = np.asarray(lengths_m, float)
        self.weight_n = mass_kg * 9.80665 * np.asarray(grades, float)
        self.k, self.cp_w, self.w_prime_j = k, cp_w, w_prime_j
        self.n_segments = self.lengths_m.size

    def speed_mps(self, power_w):
        p, q = self.weight_n / self.k, power_w / self.k  # v^3 + p v - q = 0
        root = np.sqrt(q ** 2 / 4 + p ** 3 / 27)
        return np.cbrt(q / 2 + root) + np.cbrt(q / 2 - root)

    def simulate(self, power_w, splits=False):
        p = np.atleast_2d(np.asarray(power_w, float))
        seg_s = self.lengths_m / self.speed_mps(p)
        spent_j = np.sum(np.maximum(p - self.cp_w, 0.0) * seg_s, axis=1)
        finish = np.where(spent_j <= self.w_prime_j, seg_s.sum(axis=1), np.inf)
        return SimpleNamespace(finish_time_s=finish, split_times_s=np.cumsum(seg_s, axis=1) if splits else None)


def test_closed_form_speed_solves_the_power_balance():
    model = ClosedFormModel([1000.0, 1000.0], [0.0, 0.05])
    v = model.speed_mps(np.array([[350.0, 350.0]]))
    assert (model.k * v ** 3 + model.weight_n * v)[0] == pytest.approx([350.0, 350.0], rel=1e-12)


#: A band wide enough (+-6 %) that the cost, not the band, stops most merges here.
BAND = 0.06


@pytest.mark.parametrize("max_cost_s", [0.0, 0.3, 1.0, 3.0, 100.0])
def test_greedy_merge_keeps_the_cost_and_stops_only_when_no_merge_is_left(max_cost_s):
    """Twelve segments of 500-1500 m at targets 290-330 W: the merged plan's cost is its closed-form
    race less the optimiser's, at most max_cost_s; every merged target holds the work of its
    segments (time-weighted mean); and no two neighbouring merged targets could still be merged
    (each pair is outside the band or over the cost, tried by brute force)."""
    rng = np.random.default_rng(36)
    grades = rng.uniform(0.0, 0.06, 12)
    model = ClosedFormModel(rng.uniform(500.0, 1500.0, 12), grades, w_prime_j=60_000.0)
    power = 300.0 + 600.0 * grades  # harder on the climbs, as an optimiser paces them
    res = merge_targets(model, power, BAND, max_cost_s)
    base = model.simulate(power, splits=True)
    expanded = res.expanded_w(model.n_segments)
    finish = float(model.simulate(expanded).finish_time_s[0])
    assert res.unmerged_s == pytest.approx(float(base.finish_time_s[0]), rel=1e-12)
    assert res.cost_s == pytest.approx(finish - res.unmerged_s, abs=1e-9)
    assert res.cost_s <= max_cost_s + 1e-9
    seg_s = np.diff(np.r_[0.0, base.split_times_s[0]])
    for (a, b), p in zip(res.groups, res.power_w):
        assert p == pytest.approx(np.average(power[a:b + 1], weights=seg_s[a:b + 1]), rel=1e-12)
    for k in range(len(res.groups) - 1):
        (a, _), (_, b) = res.groups[k], res.groups[k + 1]
        if not within_band(res.power_w[k], res.power_w[k + 1], BAND):
            continue
        trial = expanded.copy()
        trial[a:b + 1] = np.average(power[a:b + 1], weights=seg_s[a:b + 1])
        assert float(model.simulate(trial).finish_time_s[0]) - res.unmerged_s > max_cost_s


def test_a_larger_allowance_merges_more():
    """The same twelve segments: with no time to lose none merges (each merge here costs time,
    the climbs' harder targets were worth it), with all the time in the world all twelve become one,
    and in between the count of targets falls as the allowance grows."""
    rng = np.random.default_rng(36)
    grades = rng.uniform(0.0, 0.06, 12)
    model = ClosedFormModel(rng.uniform(500.0, 1500.0, 12), grades, w_prime_j=60_000.0)
    power = 300.0 + 600.0 * grades
    counts = [len(merge_targets(model, power, BAND, c).groups) for c in (0.0, 0.3, 1.0, 3.0, 100.0)]
    assert counts[0] == 12 and counts[-1] == 1
    assert all(a >= b for a, b in zip(counts, counts[1:])) and len(set(counts)) >= 4, counts


def test_a_page_of_a_hand_edited_merge_record_gives_a_row_a_segment():
    """The page joins rows only where the record's groups cover the plan in order and each holds
    one power: a record in text, groups out of order, or a group whose powers were edited apart
    give a row a segment, and the cost line only from numbers."""
    from test_simulate import make_course

    from ttpace.outputs.race_plan_sheet import race_plan_sheet

    course = make_course(3000.0, lambda d: 0 * d)
    plan = pd.DataFrame({"segment_id": [1, 2, 3], "start_m": [0.0, 1000.0, 2000.0], "end_m": [1000.0, 2000.0, 3000.0],
                         "power_w": [400.0, 400.0, 300.0], "split_time_s": [100.0, 200.0, 300.0],
                         "energy_end": [0.5, 0.3, 0.0], "empty_at_m": np.nan})
    good = {"targets_before": 3, "targets_after": 2, "band_fraction": 0.03, "max_cost_s": 1.0, "cost_s": 0.25,
            "unmerged_finish_time_s": 299.75, "merged": [[1, 2], [3, 3]]}

    def sheet(record):
        return race_plan_sheet(course, plan, {"finish_time_s": 300.0, "merged_targets": record}, None, "A", "c",
                               "calm", {})

    joined = sheet(good)
    assert [row[0] for row in joined.rows] == ["1–2", "3"]
    assert joined.rows[0][1] == "0.0–2.0" and joined.rows[0][4] == f"{2000 / 200 * 3.6:.1f}"
    assert "3 targets merged into 2 within the head unit's ±3 % band: 0.2 s slower (at most 1 s allowed)" \
        in joined.notes
    for bad in ({**good, "merged": "1-2"}, {**good, "merged": [[2, 3], [1, 1]]}, {**good, "merged": [[1, 3]]},
                {**good, "cost_s": "0.25"}):
        page = sheet(bad)
        if bad["merged"] == good["merged"]:  # the groups hold: only the line needs numbers
            assert len(page.rows) == 2 and not any("merged into" in n for n in page.notes)
        else:
            assert [row[0] for row in page.rows] == ["1", "2", "3"]
