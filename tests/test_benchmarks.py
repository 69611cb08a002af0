"""benchmarks/run.py builds its courses with the settings it says (no timings are checked here)."""

import importlib.util
import math

import numpy as np
from conftest import REPO

from ttpace.inputs.course import CourseSettings, build_course
from ttpace.inputs.rider import read_card
from ttpace.model.race_model import RaceModel
from ttpace.params.model_params import ModelParams


def bench_module():
    spec = importlib.util.spec_from_file_location("ttpace_benchmarks", REPO / "benchmarks" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_raw_path_model_of_the_physics_terms_is_built_from_the_raw_path(tmp_path):
    """The row 'corners from the raw GPS path' races a course gridded with no path smoothing.

    ``tmp_path`` has no shared data, so the benchmark takes the demo course (its corners are
    tight enough, 30-40 m, for the smoothing to move their radius)."""
    bench = bench_module()
    raw, rider, f = bench.race_model(tmp_path, path_smoothing_m=0.0)
    smoothed, _, _ = bench.race_model(tmp_path)
    # Against the course stage and the simulator called directly with the same settings: the same caps.
    course, segments, _ = build_course(f, CourseSettings(min_segment_length_m=600.0, path_smoothing_m=0.0))
    by_hand = RaceModel(course, segments, rider, ModelParams(), read_card(REPO / "data/riders/ganna.yaml"))
    np.testing.assert_array_equal(raw.corner_cap_mps, by_hand.corner_cap_mps)
    # Smoothing raises the radius of the tightest corners, so the caps must differ somewhere.
    assert not np.array_equal(raw.corner_cap_mps, smoothed.corner_cap_mps)


def test_radius_figure_is_drawn(tmp_path):
    bench = bench_module()
    out = bench.radius_figure(tmp_path, tmp_path / "radius.png")
    assert out.stat().st_size > 10_000  # a drawn 990 x 605 PNG with two panels, not an empty file


def test_speed_bounds_step_is_the_kernels_step():
    """benchmarks/speed_bounds.py times a stand-alone copy of the fast loop's step: in double
    precision it must give the kernel's numbers (speed, time, energy, work), or the ratio it
    reports is of some other loop. Single precision agrees to float32's resolution."""
    import math

    spec = importlib.util.spec_from_file_location("speed_bounds", REPO / "benchmarks" / "speed_bounds.py")
    sb = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sb)
    from ttpace.model.kernel import CellNumbers, RaceScalars, _step_inv

    k, fgr, inv_mi, eta, h, b_mid, b_end, v_stall, tol = 0.17, 20.0, 1 / 80.0, 0.976, 10.0, 1e9, 1e9, 0.5, 1e-2
    v0, p, rc, wa, wc2 = 12.0, 450.0, -1e-4, 2.0, 9.0
    race = RaceScalars(rest_rate_const_per_s=0.0, rest_rate_lin_per_s=0.0, exhausted_power_w=1e9, tuck_cda_factor=1.0,
                       crosswind_factor=1.0, inv_inertial_mass_per_kg=inv_mi, drivetrain_efficiency=eta,
                       max_pedalling_speed_mps=math.inf, stall_speed_mps=v_stall, step_tolerance=tol, substeps=1)
    cell = CellNumbers(length_m=h, drag_k_kgpm=k, heading_cos=1.0, heading_sin=0.0, resistance_n=fgr, cap_mps=b_end,
                       next_entry_sq_m2ps2=math.inf, brake_2a_mps2=0.0, entry_mps=b_end)
    v1, dt, e1, w, *_ = _step_inv(race, cell, v0, 1 / v0, 1.0 - 1e-3, p, rc, 0.0, wa, wc2, h, b_mid, b_end, True,
                                  False)
    for real, rel in ((np.float64, 0.0), (np.float32, 1e-6)):
        state = [np.array([v0], real), np.array([1 / v0], real), np.zeros(1), np.array([1.0 - 1e-3]), np.zeros(1),
                 np.array([p], real), np.array([rc]), np.zeros(1), np.array([wa], real), np.array([wc2], real)]
        assert sb.step_loop(real)(1, *state, *[real(x) for x in (k, fgr, inv_mi, eta, h, b_mid, b_end, v_stall,
                                                                  tol)]) == 0
        got = (float(state[0][0]), state[2][0], state[3][0], state[4][0])
        np.testing.assert_allclose(got, (v1, dt, e1, w), rtol=rel, err_msg=str(real))


def test_reference_kernel_races_the_papers_ode():
    """benchmarks/reference_kernel.py (issue 38's yardstick) races the paper's equation of motion:
    constant power on a constant grade, against scipy's solve_ivp of ``m v dv/ds = P - k v² - F_gr``,
    ``dt/ds = 1/v``, and its energy as ``dE/dt = r_c`` sums it exactly while E > 0.

    Tolerance 2e-5: one explicit midpoint step a 10 m cell, whose global error on this smooth ride
    from 8 m/s to the equilibrium speed (9.76 m/s) measured 6.1e-6 of the time (3.5e-13 of the end
    speed, reached); 2e-5 leaves a factor of 3, and a wrong term is far outside it (the grade's force
    halved moves the time by 16 %)."""
    import sys

    from scipy.integrate import solve_ivp

    sys.path.insert(0, str(REPO / "benchmarks"))
    from reference_kernel import _race

    from ttpace.model.kernel import C_FGR, C_H, C_K, N_COLS

    mass, power, k, grade = 80.0, 400.0, 0.15, 0.03
    fgr = mass * 9.80665 * (math.sin(math.atan(grade)) + 0.004 * math.cos(math.atan(grade)))
    n_cells, h, rc = 500, 10.0, -1e-4
    cells = np.zeros((n_cells, N_COLS))
    cells[:, C_H], cells[:, C_K], cells[:, C_FGR] = h, k, fgr
    power_w = np.full((1, 3), power)
    v, t, e = np.full(3, 8.0), np.zeros(3), np.ones(3)
    _race(cells, np.zeros(n_cells, dtype=np.int64), power_w, np.full((1, 3), rc), np.zeros((1, 3)), v, t, e,
          1.0 / mass, 1e9, 0.5, 2)

    def rhs(_, y):
        return [(power / y[0] - k * y[0] ** 2 - fgr) / (mass * y[0]), 1.0 / y[0]]

    ref = solve_ivp(rhs, (0.0, n_cells * h), [8.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(t, ref.y[1, -1], rtol=2e-5)
    np.testing.assert_allclose(v, ref.y[0, -1], rtol=2e-5)
    np.testing.assert_allclose(e, 1.0 + rc * t, rtol=1e-12)  # sums of dt times a constant rate
