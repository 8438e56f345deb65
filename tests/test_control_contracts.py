"""The control package by value where the mutation run found it unchecked (issue 10): Han's fhan in
each of its four zones, the exact centroid with membership functions of other widths, the SQP
solver and the |du| bounds of the gradient solvers, the compiled metaheuristic path, the
per-joint report merge, the PID without anti-windup, the end of a reference in the NNMPC
window, the funnel violation count, and every describe() field."""

import numpy as np
import pytest
from helpers import robot, small_params, small_problem

from symctl.control import PID, FuzzyCTC
from symctl.control.fuzzy import Mamdani
from symctl.mpc.problem import MPCSettings
from symctl.mpc.solvers import GradientSolver, MetaheuristicSolver, SolveReport
from symctl.control.nnmpc import NNMPC, _merge_reports, overshoot_bounds
from symctl.control.td import TrackingDifferentiator, fhan
from symctl.traj import multi_step
from symctl import errors


def fhan_by_cases(x1, x2, r, h):
    """Han (2009), eq. of fhan written by cases: the linear zone |y| <= d, the parabolic one beyond."""
    d = r * h * h
    a0 = h * x2
    y = x1 + a0
    a1 = np.sqrt(d * (d + 8 * abs(y)))
    a = a0 + y if abs(y) <= d else a0 + np.sign(y) * (a1 - d) / 2
    return -r * a / d if abs(a) <= d else -r * np.sign(a)


@pytest.mark.parametrize("x1, x2", [(1e-4, 0.0), (-3e-4, 0.01), (0.5, 0.0), (-0.2, 0.3), (2e-4, 0.2), (0.01, -0.5),
                                    (0.0, 0.0), (-1e-3, -1e-3)])
def test_fhan_equals_hans_definition_by_cases(x1, x2):
    r, h = 10.0, 0.01  # d = 1e-3: (1e-4, 0) has |y| < d, (0.5, 0) |y| > d; the list covers both zones of y and a
    assert abs(fhan(x1, x2, r, h) - fhan_by_cases(x1, x2, r, h)) <= 1e-12 * r


def test_exact_centroid_with_narrow_and_wide_terms_equals_brute_force():
    # widths other than 1 (the default terms' slopes are +-1, where a / and a * of the slopes agree)
    m = Mamdani(input_mf={"N": (-1.0, -0.7, 0.1), "Z": (-0.6, 0.05, 0.5), "P": (-0.2, 0.8, 1.0)},
                output_mf={"NB": (-1.0, -1.0, -0.45), "NS": (-0.9, -0.4, 0.05), "Z": (-0.3, 0.0, 0.35),
                           "PS": (-0.1, 0.45, 0.8), "PB": (0.5, 1.0, 1.0)})
    x = np.linspace(-1, 1, 400_001)
    worst = 0.0
    for a, b in [(0.13, -0.71), (-0.42, 0.33), (0.9, 0.05), (-0.05, 0.55), (0.6, 0.6)]:
        mu = m.aggregated(x, m.strengths(np.array(a), np.array(b))[None])
        worst = max(worst, float(np.max(np.abs(np.trapezoid(x * mu, x) / np.trapezoid(mu, x) - m(a, b)))))
    assert worst < 1e-9




def test_ipopt_succeeds_inside_the_box_and_sqp_reports_each_problem():
    prob = small_problem()
    p = small_params(prob)
    lo, hi = prob.box(p)
    a, b = GradientSolver("ipopt").solve(prob, p), GradientSolver("sqp").solve(prob, p)
    f = prob.cost_function()
    assert a.status == ["ok"] * 3
    assert np.all((a.x >= lo) & (a.x <= hi))
    assert np.all((b.x >= lo) & (b.x <= hi))
    assert len(b.status) == 3
    assert all(s == "ok" or "fallback" in s for s in b.status)
    assert np.allclose(b.J, [float(f(b.x[i], p[i])) for i in range(3)], rtol=1e-12)


@pytest.mark.parametrize("kind", ["ipopt", "sqp"])
def test_gradient_solvers_respect_the_move_limit_between_moves(kind):
    prob = small_problem(Nu=3, du_max=0.05)
    p = small_params(prob)
    rep = GradientSolver(kind).solve(prob, p)  # sqp: CasADi cannot report its stats here; a fallback, not a crash
    moves = rep.x.reshape(3, 3, 2)  # (B, Nu, n)
    lo, hi = prob.box(p)
    free = GradientSolver("ipopt").solve(small_problem(Nu=3), p).x.reshape(3, 3, 2)
    ok = [i for i, s in enumerate(rep.status) if s == "ok"]
    assert float(np.abs(np.diff(moves[ok], axis=1)).max(initial=0.0)) <= 0.05 + 1e-6
    assert np.all((rep.x >= lo) & (rep.x <= hi))
    assert float(np.abs(np.diff(free, axis=1)).max()) > 0.05
    assert (len(ok) == 3 if kind == "ipopt" else True)


def test_compiled_metaheuristic_solver_reports_the_cost_of_its_solution_inside_the_box():
    prob = small_problem()
    p = small_params(prob)
    lo, hi = prob.box(p)
    rep = MetaheuristicSolver("aoa", population=5, iterations=4, seed=11, compiled=True).solve(prob, p)
    J = prob.cost_batch(rep.x[:, None, :], p)[:, 0]
    assert rep.info == {"compiled": True}
    assert rep.status == ["ok"] * 3
    assert rep.nfev.tolist() == [25] * 3
    assert np.all((rep.x >= lo) & (rep.x <= hi))
    assert np.max(np.abs(rep.J - J)) < 1e-9 * max(1.0, np.max(np.abs(J)))


def test_metaheuristic_defaults_and_report_info():
    s = MetaheuristicSolver()
    rep = MetaheuristicSolver("pso", population=4, iterations=2, compiled=False).solve(small_problem(), small_params(small_problem()))
    assert s.method == "aoa"
    assert s.population == 8
    assert s.iterations == 10
    assert sorted(rep.info) == ["n_nan"]
    assert rep.x.shape == (3, 2)
    assert rep.J.shape == (3,)


def test_merged_per_joint_report_sums_counts_and_time_and_joins_failures():
    r1 = SolveReport(np.zeros((2, 1)), np.array([1.0, 2.0]), ["ok", "ok"], np.array([3, 4]), 0.5, {"a": 1})
    r2 = SolveReport(np.ones((2, 1)), np.array([5.0, 6.0]), ["ok", "fallback"], np.array([10, 20]), 0.25, {"b": 2})
    m = _merge_reports([r1, r2])
    assert m.x.tolist() == [[0.0, 1.0], [0.0, 1.0]]
    assert m.J.tolist() == [[1.0, 5.0], [2.0, 6.0]]
    assert m.status == ["ok", "ok;fallback"]
    assert m.nfev.tolist() == [13, 24]
    assert m.seconds == 0.75
    assert m.info == {"per_joint": [{"a": 1}, {"b": 2}]}


def test_pid_without_anti_windup_integrates_while_saturated():
    """e = +1 for 5 samples (u saturated at 0.5 from k = 1), then e = -1: with anti-windup the
    integral stopped growing at saturation and u leaves the limit at once; without it, the
    wound-up integral keeps u at +0.5."""
    ref = multi_step([[0.0]], [1.0], 0.01)
    us = {}
    for aw in (True, False):
        c = PID(1, 0.0, 100.0, 0.0, 0.01, u_limit=[0.5], anti_windup=aw)
        c.reset(1)
        us[aw] = [float(c.step(k, np.array([[-1.0 if k < 5 else 1.0]]), np.zeros((1, 1)), ref)[0, 0]) for k in range(7)]
    # (u(k) uses the integral up to k - 1: the switch shows at k = 6)
        assert (c.integral.dtype, np.asarray(c.step(7, np.array([[0.3]]), np.zeros((1, 1)), ref)).dtype) == \
            (np.float64, np.float64)  # (an object array of ones would give the same values)
    assert us[False][:6] == us[True][:6]
    assert us[True][6] == 0.0
    assert us[False][6] == 0.5


def test_overshoot_bounds_keep_fractional_values_of_an_integer_start():
    ref = multi_step([[1.0, -1.0], [2.0, 0.5]], [0.02, 0.02], 0.01)
    lo, hi = overshoot_bounds(ref, 0.1, q0=[0, 0])
    lo_f, hi_f = overshoot_bounds(ref, 0.1, q0=[0.0, 0.0])
    assert np.array_equal(lo, lo_f)
    assert np.array_equal(hi, hi_f)


def test_td_filter_records_its_parameters_in_the_reference_meta():
    ref = multi_step([[1.0]], [0.05], 0.01)
    out = TrackingDifferentiator([10.0], 0.01, h0=0.02).filter(ref, q0=[0.0])
    assert out.meta["td"] == {"r0": [10.0], "h0": 0.02}


def test_fuzzy_ctc_describe_lists_every_gain():
    r = robot("planar2dof")
    d = FuzzyCTC(r, 300.0, 30.0, ge=2.0, gde=3.0, gu=0.5).describe()
    assert d["ge"] == 2.0
    assert d["gde"] == 3.0
    assert d["gu"] == 0.5
    assert sorted(d["input_mf"]) == ["N", "P", "Z"]
    assert sorted(d["output_mf"]) == ["NB", "NS", "PB", "PS", "Z"]


def test_nnmpc_describe_names_every_setting_and_the_solver_budget():
    from helpers import random_predictor

    s = MPCSettings(N1=1, N2=3, Nu=2, Ns=1, nu=2.0)
    c = NNMPC(random_predictor(), s, "pso", u_min=[-1, -2], u_max=[1, 2], population=6, iterations=3, compiled=False)
    d = c.describe()
    assert ({k: d[k] for k in ("name", "decomposition", "N1", "N2", "Nu", "Ns", "nu", "prescribed", "funnel_violations",
                               "u_min", "u_max", "solver", "population", "iterations")} ==
            {"name": "NNMPC-PSO", "decomposition": "coupled", "N1": 1, "N2": 3, "Nu": 2, "Ns": 1, "nu": 2.0,
             "prescribed": False, "funnel_violations": 0, "u_min": [-1.0, -2.0], "u_max": [1.0, 2.0], "solver": "pso",
             "population": 6, "iterations": 3})


def test_solver_defaults_and_auto_compilation_follow_the_compiler(monkeypatch):
    import symctl.codegen.native as native

    g = GradientSolver()
    monkeypatch.setattr(native, "native_available", lambda: False)
    without = MetaheuristicSolver()
    monkeypatch.setattr(native, "native_available", lambda: True)
    with_cc = MetaheuristicSolver()
    assert g.kind == "ipopt"
    assert g.max_iter == 100
    assert g.tol == 1e-8
    assert g.name == "NNMPC-IPOPT"
    assert without.compiled == False
    assert with_cc.compiled == True
    assert MetaheuristicSolver("pso").compiled == False


def test_pid_first_command_is_a_float_array_with_the_derivative_term_zero():
    c = PID(2, [2.0, 3.0], 0.0, [5.0, 7.0], 0.01)
    c.reset(1)
    u = c.step(0, np.array([[0.1, -0.2]]), np.zeros((1, 2)), multi_step([[0.0, 0.0]], [1.0], 0.01))
    assert u.dtype == np.float64
    assert u.tolist() == [[-0.2, 0.6000000000000001]]


def test_a_failed_gradient_solve_keeps_the_cheaper_of_warm_start_and_clipped_iterate_and_says_which():
    prob = small_problem(Nu=3, du_max=0.05)  # sqp: CasADi reports no stats here, so every problem falls back
    p = small_params(prob)
    lo, hi = prob.box(p)
    x0 = 0.5 * (lo + hi)
    rep = GradientSolver("sqp").solve(prob, p)
    f = prob.cost_function()
    checks = []
    for b, st in enumerate(rep.status):
        warm = bool(np.array_equal(rep.x[b], x0[b]))
        checks.append(("fallback" in st, ("warm start" in st) == warm, rep.J[b] <= float(f(x0[b], p[b])) + 1e-12))
    assert checks == [(True, True, True)] * 3


def test_prepare_compiles_the_batch_it_is_told_and_small_batches_take_the_compiled_path():
    prob = small_problem()
    p = small_params(prob)
    s = MetaheuristicSolver("aoa", population=5, iterations=4, seed=11, compiled=True, compiled_max_batch=3,
                            backend="numpy")  # the CasADi-compiled AOA
    s.prepare(prob, 3)
    prepared = sorted(B for (_, B) in s._native)
    small = s.solve(prob, p)  # 3 problems <= compiled_max_batch, whatever the parameter vector's length
    big = MetaheuristicSolver("aoa", population=5, iterations=4, seed=11, compiled=True, compiled_max_batch=2,
                              backend="numpy").solve(prob, p)
    assert prepared == [3]
    assert small.info == {"compiled": True}
    assert sorted(big.info) == ["n_nan"]
    assert prob.n_p > 3


def test_the_c_solve_on_the_compiled_stream_replaces_the_casadi_compiled_aoa():
    """Small batches with the native backend: the compiled AOA's random numbers, solved in C with no
    per-problem compilation; the same decisions as the CasADi graph to the cost's rounding."""
    prob = small_problem()
    p = small_params(prob)
    casadi_aoa = MetaheuristicSolver("aoa", population=6, iterations=5, seed=8, compiled=True, backend="numpy")
    c_aoa = MetaheuristicSolver("aoa", population=6, iterations=5, seed=8, compiled=True, backend="native")
    c_aoa.prepare(prob, 3)
    a, b = casadi_aoa.solve(prob, p), c_aoa.solve(prob, p)
    a2, b2 = casadi_aoa.solve(prob, p), c_aoa.solve(prob, p)  # the generators advance alike
    assert c_aoa._native == {}
    assert float(np.max(np.abs(a.x - b.x))) <= 1e-12
    assert float(np.max(np.abs(a2.x - b2.x))) <= 1e-12
    assert float(np.max(np.abs(a.J - b.J) / np.abs(a.J))) <= 1e-12
    assert b.info == {"compiled": True}
    assert b.nfev.tolist() == [36, 36, 36]


def test_a_non_finite_gain_names_its_field():
    with pytest.raises(errors.InputError) as raised:
        PID(2, [np.nan, 1.0], 0.0, 0.0, 0.01).reset(1)
    assert raised.value.field == "kp"
    assert "finite gains" in raised.value.expected
