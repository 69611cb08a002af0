"""A plain reference kernel: the paper's step, blocked over races as the real kernel is.

The yardstick of issue 38: how fast the full model races against the simplest kernel that
does the same work (the same course's cells, the same strategies, the same fatigue rates)
in the same process, so that the ratio holds whatever the machine and its load.

Physics (the paper's, DESIGN.md): ``m v dv/ds = P - k v² - F_gr`` with ``k = ½ ρ CdA`` and
``F_gr = m g (sin θ + C_rr cos θ)`` taken from the full model's cells; no wind, no corners,
no braking, no wheel inertia, no coasting and no adaptive step. Each cell is one explicit
midpoint (RK2) step in road distance with its time by Simpson's rule on 1/v, the full
kernel's own fast step, so the ratio measures what the full model adds (its terms and its
error control), not a cheaper integrator. Fatigue: ``dE/dt = r_c + r_l (1 - E)`` with the
model's rates for each strategy's power, E clamped to [0, 1], at most the exhausted power
at E = 0. The speed never goes below the stall speed; the race starts rolling
(:data:`ROLLING_START_MPS`). Blocks of strategies as
:func:`ttpace.model.race_loop.block_size` gives, one thread's blocks after another's
(``prange``), each block's state in local arrays so that the loop over strategies vectorises.
"""

from __future__ import annotations

import numba
import numpy as np

from ttpace.base import jit as _jit  # noqa: F401  (the kernel's code generation options, before any compile)
from ttpace.model.kernel import C_FGR, C_H, C_K
from ttpace.model.race_loop import block_size


@numba.njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _paper_accel_per_m(v, inv_v, p, k, fgr, inv_m):
    """dv/ds of the paper's model [1/s]: (P/v - k v² - F_gr) / (m v)."""
    return (p * inv_v - k * v * v - fgr) * inv_m * inv_v


@numba.njit(cache=True, error_model="numpy", fastmath={"contract"})
def _race_block(cells, cell_seg, power, rc, rl, j0, lv, lt, le, inv_m, p_exh, v_stall):
    """Race one block (state lv, lt, le updated in place) over every cell."""
    m = lv.size
    for c in range(cell_seg.size):
        s = cell_seg[c]
        h, k, fgr = cells[c, C_H], cells[c, C_K], cells[c, C_FGR]
        ps = power[s, j0:j0 + m]
        rcs = rc[s, j0:j0 + m]
        rls = rl[s, j0:j0 + m]
        for j in range(m):
            v0, e0 = lv[j], le[j]
            p = min(ps[j], p_exh) if e0 <= 0.0 else ps[j]
            inv0 = 1.0 / v0
            f0 = _paper_accel_per_m(v0, inv0, p, k, fgr, inv_m)
            vm = max(v0 + 0.5 * h * f0, v_stall)
            inv_vm = 1.0 / vm
            v1 = max(v0 + h * _paper_accel_per_m(vm, inv_vm, p, k, fgr, inv_m), v_stall)
            dt = h * (inv0 + 4.0 * inv_vm + 1.0 / v1) * (1.0 / 6.0)
            r_c = max(rcs[j], 0.0) if e0 <= 0.0 else rcs[j]
            lv[j] = v1
            lt[j] += dt
            le[j] = min(max(e0 + dt * (r_c + rls[j] * (1.0 - e0)), 0.0), 1.0)


@numba.njit(cache=True, parallel=True, error_model="numpy")
def _race(cells, cell_seg, power, rc, rl, v, t, e, inv_m, p_exh, v_stall, block):
    n = v.size
    for b in numba.prange((n + block - 1) // block):
        j0 = b * block
        m = min(n, j0 + block) - j0
        lv, lt, le = v[j0:j0 + m].copy(), t[j0:j0 + m].copy(), e[j0:j0 + m].copy()
        _race_block(cells, cell_seg, power, rc, rl, j0, lv, lt, le, inv_m, p_exh, v_stall)
        v[j0:j0 + m] = lv
        t[j0:j0 + m] = lt
        e[j0:j0 + m] = le


#: The reference's start [m/s]. Without an adaptive step it cannot take the standing start (1 m/s)
#: in a 10 m cell: the first step's midpoint overshoots to some 26 m/s, whose drag throws the end
#: speed to the stall clamp, and the rider crawls on from there (a mean finish of 29,800 s on the
#: Tokyo batch). Rolling at 10 m/s it races the course (its mean finish near the full model's).
ROLLING_START_MPS = 10.0


class ReferenceKernel:
    """The reference kernel on a :class:`ttpace.model.race_model.RaceModel`'s course and rider."""

    def __init__(self, model):
        self.cells = np.ascontiguousarray(model.cells)
        self.cell_seg = model.cell_seg
        self.inv_m = 1.0 / model.resolved.moving_mass_kg  # the paper: no wheel inertia
        self.p_exh = float(model.exhausted_power_w)
        self.v_stall = float(model.params.stall_speed_mps)
        self.v_start = ROLLING_START_MPS
        self.rates = model.rates

    def finish_times_s(self, power_w):
        """Finishing times [s] of n strategies (n, segments) [W]; the rates are part of the work timed."""
        power = np.ascontiguousarray(np.asarray(power_w, float).T)
        rc, rl = (np.ascontiguousarray(r) for r in self.rates(power))
        n = power.shape[1]
        v, t, e = np.full(n, self.v_start), np.zeros(n), np.ones(n)
        _race(self.cells, self.cell_seg, power, rc, rl, v, t, e, self.inv_m, self.p_exh, self.v_stall,
              block_size(n, numba.get_num_threads()))
        return t
