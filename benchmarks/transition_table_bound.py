#!/usr/bin/env python3
"""What tabulated cell transitions could give the discrete-level optimiser (issue 38), measured.

    python benchmarks/transition_table_bound.py [--shared ../shared/data] [--nodes 64,256]

The optimisers race a few discrete power levels, so each cell's transition (speed out and time
taken, as functions of the speed in) could be tabulated once per course, level and weather and
interpolated in the race loop. This measures the race loop's side of that idea on the reference
kernel's physics (benchmarks/reference_kernel.py: the paper's step, no wind, corners, inertia or
coasting), where the table is easy to fill exactly (the step itself from each node):

- speed: races/s of a blocked kernel whose step is a linear interpolation in a per-cell table
  (speed out and time, at ``nodes`` speeds for each level), against the reference kernel's own
  step, alternated in one process (the same course, batch, fatigue and blocks);
- error: the finishing times of the table kernel against the reference kernel's (the step the
  table was filled from), so the error is the interpolation's alone.

As compiled by numba 0.68 (LLVM 22), on AVX2 and AVX-512 alike, the table loop stays scalar (no
gathers in its machine code): it measures a scalar table against the vectorised paper step.

An upper bound on what the full model would gain: its tables would be filled by its own
integrator (a few hundred strategies a cell, a second or so a course), but its
race loop would also handle what a table of one speed cannot: the energy running out inside a
cell, a strategy's own wind, the start of a cell at the braking envelope (then a second index).
Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numba
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))
sys.path.insert(0, str(REPO / "benchmarks"))

from reference_kernel import ReferenceKernel  # noqa: E402
from run import ROUNDS, alternate, cpu_features, simulator_batch  # noqa: E402

from ttpace.model.kernel import C_FGR, C_H, C_K  # noqa: E402
from ttpace.model.race_loop import block_size  # noqa: E402

#: Speeds the tables span [m/s]: the reference kernel's stall speed to above any speed it reaches on Tokyo.
V_LO_MPS, V_HI_MPS = 0.5, 30.0


def fill_tables(cells, levels_w, inv_m, v_stall, nodes):
    """(speed out [m/s], time [s]) of the reference step, (cells, levels, nodes), from each node's speed."""
    v = np.linspace(V_LO_MPS, V_HI_MPS, nodes)[None, None, :]
    p = np.asarray(levels_w, float)[None, :, None]
    h, k, fgr = (cells[:, c][:, None, None] for c in (C_H, C_K, C_FGR))

    def dv_ds(u):
        return (p / u - k * u * u - fgr) * inv_m / u

    vm = np.maximum(v + 0.5 * h * dv_ds(v), v_stall)
    v1 = np.maximum(v + h * dv_ds(vm), v_stall)
    dt = h * (1.0 / v + 4.0 / vm + 1.0 / v1) / 6.0
    return np.ascontiguousarray(v1), np.ascontiguousarray(dt)


@numba.njit(cache=True, error_model="numpy", fastmath={"contract"})
def _table_block(v_out, dt_of, cell_seg, offset, offset_exhausted, rc, rl, j0, lv, lt, le, inv_dv, x_last):
    """One block over every cell. The tables are flat, (cells, levels x nodes), and each strategy's
    level is its offset into a row (``offset``, and ``offset_exhausted`` at E = 0: the exhausted
    power's table, the last, for a level above it), so the loop is loads at computed indices and
    arithmetic, which LLVM vectorises (with gathers) or not as its cost model for the CPU says.
    ``x_last``: the highest node position a speed is clamped to, just under the last node (so that
    the interval's upper node is in the level's row)."""
    m = lv.size
    for c in range(cell_seg.size):
        s = cell_seg[c]
        ofs = offset[s, j0:j0 + m]
        ofx = offset_exhausted[s, j0:j0 + m]
        rcs = rc[s, j0:j0 + m]
        rls = rl[s, j0:j0 + m]
        vt = v_out[c]
        tt = dt_of[c]
        for j in range(m):
            x = min(max((lv[j] - V_LO_MPS) * inv_dv, 0.0), x_last)
            i = int(x)
            f = x - i
            e0 = le[j]
            k = (ofx[j] if e0 <= 0.0 else ofs[j]) + i
            v0, v1 = vt[k], vt[k + 1]
            t0, t1 = tt[k], tt[k + 1]
            dt = t0 + f * (t1 - t0)
            r_c = max(rcs[j], 0.0) if e0 <= 0.0 else rcs[j]
            lv[j] = v0 + f * (v1 - v0)
            lt[j] += dt
            le[j] = min(max(e0 + dt * (r_c + rls[j] * (1.0 - e0)), 0.0), 1.0)


@numba.njit(cache=True, parallel=True, error_model="numpy")
def _table_race(v_out, dt_of, cell_seg, offset, offset_exhausted, rc, rl, v, t, e, inv_dv, x_last, block):
    n = v.size
    for b in numba.prange((n + block - 1) // block):
        j0 = b * block
        m = min(n, j0 + block) - j0
        lv, lt, le = v[j0:j0 + m].copy(), t[j0:j0 + m].copy(), e[j0:j0 + m].copy()
        _table_block(v_out, dt_of, cell_seg, offset, offset_exhausted, rc, rl, j0, lv, lt, le, inv_dv, x_last)
        v[j0:j0 + m] = lv
        t[j0:j0 + m] = lt
        e[j0:j0 + m] = le


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", default=os.environ.get("TTPACE_SHARED_DATA", str(REPO.parent / "shared" / "data")))
    ap.add_argument("--nodes", default="64,256,1024")
    args = ap.parse_args(argv)
    model, _, _, p, _ = simulator_batch(args.shared)
    ref = ReferenceKernel(model)
    levels_w, level = np.unique(p, return_inverse=True)
    above_exhausted = levels_w > ref.p_exh  # these ride the exhausted power at E = 0: one more table, the last
    levels_w = np.append(levels_w, ref.p_exh)
    level = level.reshape(p.shape).T.astype(np.int64)
    exhausted_level = np.where(above_exhausted[level], levels_w.size - 1, level)
    n = p.shape[0]
    block = block_size(n, numba.get_num_threads())
    t_ref = ref.finish_times_s(p)
    print(f"CPU {numba.config.CPU_NAME or 'host'}, features {cpu_features()}, threads {numba.get_num_threads()}, "
          f"load average {os.getloadavg()[0]:.2f}; {time.strftime('%Y-%m-%d %H:%M')} UTC\n")
    print("| nodes | table kernel races/s | reference races/s | table / reference | finish vs reference: "
          "worst, mean |\n| --- | --- | --- | --- | --- |")
    for nodes in (int(x) for x in args.nodes.split(",")):
        v_out, dt_of = (a.reshape(a.shape[0], -1) for a in fill_tables(ref.cells, levels_w, ref.inv_m, ref.v_stall,
                                                                          nodes))
        inv_dv = (nodes - 1) / (V_HI_MPS - V_LO_MPS)
        offset, offset_exhausted = (np.ascontiguousarray(lv * nodes) for lv in (level, exhausted_level))
        x_last = (nodes - 1) * (1.0 - 1e-12)

        def table(v_out=v_out, dt_of=dt_of, inv_dv=inv_dv, offset=offset, offset_exhausted=offset_exhausted,
                  x_last=x_last):
            rc, rl = (np.ascontiguousarray(r) for r in model.rates(np.ascontiguousarray(p.T)))  # as the reference
            v, t, e = np.full(n, ref.v_start), np.zeros(n), np.ones(n)
            _table_race(v_out, dt_of, ref.cell_seg, offset, offset_exhausted, rc, rl, v, t, e, inv_dv, x_last, block)
            return t

        err = np.abs(table() / t_ref - 1.0)
        a, b, ratio = alternate(table, lambda: ref.finish_times_s(p), ROUNDS)
        print(f"| {nodes} | {n * np.median(a):,.0f} | {n * np.median(b):,.0f} | {np.median(ratio):.2f} "
              f"({min(ratio):.2f}-{max(ratio):.2f}) | {err.max():.1e}, {err.mean():.1e} |")


if __name__ == "__main__":
    main()
