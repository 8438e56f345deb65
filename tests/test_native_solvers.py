"""AOA, PSO and TLBO solved in C (symctl.optim.native, issue 13) against the numpy
solvers of symctl.optim on the same problems and seeds: the same decisions bit for bit when both
evaluate with the compiled cost, within 1e-12 of the numpy solvers evaluating the numpy twin,
whatever the thread count."""

from __future__ import annotations

import numpy as np
import pytest

from symctl.mpc.problem import MPCProblem, MPCSettings
from symctl.mpc.solvers import MetaheuristicSolver
from symctl.mpc.native_cost import NativeCost
from symctl.optim.native import evaluations, solve_native
from symctl.errors import InputError, NonFiniteError, ShapeError
from symctl.optim import minimize_many

from helpers import mpc_params, subset_predictor

pytestmark = pytest.mark.skipif(not __import__("shutil").which("cc") and not __import__("shutil").which("gcc"),
                                reason="no C compiler")

METHODS = ["aoa", "pso", "tlbo"]


def chapter2():
    return MPCProblem(subset_predictor(n=2, hidden=20), MPCSettings(N2=4, R=4e-4), u_min=-np.array([15.0, 7.0]),
                      u_max=np.array([15.0, 7.0]))


def mico_prescribed():
    return MPCProblem(subset_predictor(n=4, hidden=5, seed=3), MPCSettings(N2=5, R=2e-6, prescribed=True),
                      u_min=-np.full(4, 2.0), u_max=np.full(4, 2.0))


def mico_terminal():
    return MPCProblem(subset_predictor(n=4, hidden=5, seed=4), MPCSettings(N2=5, Ns=2, nu=1.0, R=0.0018, Nu=2, du_max=0.5),
                      u_min=-np.full(4, 2.0), u_max=np.full(4, 2.0))


PROBLEMS = {"chapter 2, P = 8": (chapter2, 8, 10), "MICO prescribed, P = 40": (mico_prescribed, 40, 15),
            "MICO terminal, Nu = 2": (mico_terminal, 12, 6)}


def _setup(name, M=37):
    make, P, S = PROBLEMS[name]
    prob = make()
    p = mpc_params(prob, M, seed=9, bounds=False)
    lo, hi = prob.box(p)
    return prob, p, lo, hi, P, S


@pytest.mark.parametrize("name", list(PROBLEMS))
@pytest.mark.parametrize("method", METHODS)
def test_the_c_solve_is_the_numpy_solve_with_the_same_cost_bit_for_bit(name, method):
    prob, p, lo, hi, P, S = _setup(name)
    nc = NativeCost(prob)
    ref = minimize_many(lambda X: nc(X, p), lo, hi, problems=len(p), method=method, population=P, iterations=S,
                        seed=5, on_failure="ignore")
    x, f, n_nan, nfev = solve_native(method, nc, p, lo, hi, population=P, iterations=S, seed=5)
    assert np.array_equal(x, ref.x)
    assert np.array_equal(f, ref.fun)
    assert n_nan == ref.n_nan
    assert nfev == ref.nfev


@pytest.mark.parametrize("name", list(PROBLEMS))
@pytest.mark.parametrize("method", METHODS)
def test_the_c_solve_reproduces_the_numpy_solvers_decisions(name, method):
    prob, p, lo, hi, P, S = _setup(name)
    ref = minimize_many(lambda X: prob.cost_batch(X, p), lo, hi, problems=len(p), method=method, population=P,
                        iterations=S, seed=6, on_failure="ignore")
    x, f, _, _ = solve_native(method, NativeCost(prob), p, lo, hi, population=P, iterations=S, seed=6)
    scale = np.maximum(np.abs(ref.x), 1.0)
    assert float(np.max(np.abs(x - ref.x) / scale)) <= 1e-12
    assert float(np.max(np.abs(f - ref.fun) / np.abs(ref.fun))) <= 1e-12


@pytest.mark.parametrize("method", METHODS)
def test_the_result_does_not_depend_on_the_thread_count(method):
    prob, p, lo, hi, P, S = _setup("chapter 2, P = 8", M=101)
    nc = NativeCost(prob)
    runs = [solve_native(method, nc, p, lo, hi, population=P, iterations=S, seed=2, threads=t) for t in (1, 2, 3, 200)]
    assert all(np.array_equal(r[0], runs[0][0]) and np.array_equal(r[1], runs[0][1]) for r in runs[1:])


@pytest.mark.parametrize("method", METHODS)
def test_the_mpc_solver_backends_agree(method):
    prob, p, _, _, P, S = _setup("chapter 2, P = 8", M=20)
    got = [MetaheuristicSolver(method, P, S, seed=4, compiled=False, cost=c, backend=b).solve(prob, p)
           for c, b in (("native", "native"), ("native", "numpy"), ("numpy", "numpy"))]
    assert (np.array_equal(got[0].x, got[1].x), float(np.max(np.abs(got[0].x - got[2].x))) <= 1e-12,
            got[0].nfev.tolist() == got[2].nfev.tolist(), got[0].status == got[2].status) == (True,) * 4


def test_unreachable_references_give_no_finite_cost_in_both_backends():
    prob, p, _, _, P, S = _setup("chapter 2, P = 8", M=4)
    p = p.copy()
    p[2, prob.sizes["u_hist"] + prob.sizes["y_hist"]] = 1e200  # (1e200 - y)^2 overflows: every cost is inf
    a = MetaheuristicSolver("pso", P, S, compiled=False, backend="native").solve(prob, p)
    with np.errstate(over="ignore"):  # (the numpy twin overflows as it should)
        b = MetaheuristicSolver("pso", P, S, compiled=False, cost="numpy", backend="numpy").solve(prob, p)
    assert (a.status, a.info["n_nan"]) == (b.status, b.info["n_nan"]) == \
        (["ok", "ok", "no-finite-cost", "ok"], evaluations("pso", P, S))


def test_evaluation_counts():
    assert evaluations("aoa", 8, 10) == 88
    assert evaluations("pso", 8, 10) == 88
    assert evaluations("tlbo", 8, 10) == 168


@pytest.mark.parametrize("kw, field", [(dict(population=1), "population"), (dict(iterations=0), "iterations"),
                                       (dict(threads=0), "threads"), (dict(seed=-1), "seed")])
def test_bad_solver_settings_are_named(kw, field):
    prob, p, lo, hi, P, S = _setup("chapter 2, P = 8", M=3)
    args = dict(population=P, iterations=S, seed=0) | kw
    with pytest.raises(InputError) as e:
        solve_native("aoa", NativeCost(prob), p, lo, hi, **args)
    assert e.value.field == field


def test_bad_problems_are_named():
    prob, p, lo, hi, P, S = _setup("chapter 2, P = 8", M=3)
    nc = NativeCost(prob)
    bad = p.copy()
    bad[2, 0] = np.inf
    with pytest.raises(NonFiniteError) as raised:
        solve_native("pso", nc, bad, lo, hi, population=P, iterations=S, seed=0)
    assert raised.value.field == "p[2]"
    assert raised.value.value == "NaN / inf entries"
    fields = []
    for args in (("ga", nc, p, lo, hi), ("pso", prob.cost_batch, p, lo, hi), ("pso", nc, p, lo[:2], hi),
                 ("pso", nc, p, hi, lo - 1.0)):
        with pytest.raises(InputError) as e:
            solve_native(*args, population=P, iterations=S, seed=0)
        fields.append(e.value.field)
    assert fields == ["method", "cost", "bounds", "bounds"]


@pytest.mark.parametrize("kw, field", [(dict(backend="gpu"), "backend"), (dict(cost="numpy", backend="native"), "backend"),
                                       (dict(threads=0), "threads"), (dict(threads=True), "threads"),
                                       (dict(cost="fast"), "cost")])
def test_bad_mpc_solver_options_are_named(kw, field):
    with pytest.raises(InputError) as e:
        MetaheuristicSolver("aoa", **kw)
    assert e.value.field == field


@pytest.mark.parametrize("method, draws, rng", [("pso", "compiled", np.random.default_rng(0)), ("aoa", "compiled", None),
                                                ("aoa", "mersenne", None)])
def test_bad_draw_choices_are_named(method, draws, rng):
    prob, p, lo, hi, P, S = _setup("chapter 2, P = 8", M=2)
    with pytest.raises(InputError) as raised:
        solve_native(method, NativeCost(prob), p, lo, hi, population=P, iterations=S, draws=draws, rng=rng)
    assert raised.value.field == "draws"


def test_the_compiled_stream_is_the_compiled_aoas():
    """The compiled AOA's random numbers (pack_draws_fast) mapped to the C solve's layout: the C
    solve equals the CasADi graph's solve on them."""
    from symctl.optim import AOA
    from symctl.optim.aoa_compiled import aoa_solve_function, pack_draws_fast

    prob, p, lo, hi, _, _ = _setup("chapter 2, P = 8", M=3)
    f = aoa_solve_function(prob.cost_function(guarded=False), 5, 4, AOA())
    rand = pack_draws_fast(np.random.default_rng(21), 3, 5, prob.D, 4)
    ref = np.array([np.asarray(f(p[m], lo[m], hi[m], rand[m])[0]).ravel() for m in range(3)])
    x, _, _, _ = solve_native("aoa", NativeCost(prob), p, lo, hi, population=5, iterations=4, draws="compiled",
                              rng=np.random.default_rng(21))
    assert float(np.max(np.abs(x - ref))) <= 1e-12


@pytest.mark.parametrize("method, slot", [("aoa", 0), ("aoa", 2), ("aoa", 4), ("pso", 1), ("pso", 6), ("tlbo", 2)])
def test_a_wrong_draw_layout_is_refused_before_the_c_code_reads_it(monkeypatch, method, slot):
    import symctl.optim.native as ns

    real = ns._draws

    def bad(*args):
        arrays = list(real(*args))
        arrays[slot] = arrays[slot][..., :-1] if arrays[slot].ndim > 1 else arrays[slot][:-1]
        return tuple(arrays)

    monkeypatch.setattr(ns, "_draws", bad)
    prob, p, lo, hi, P, S = _setup("chapter 2, P = 8", M=3)
    with pytest.raises(ShapeError) as err:
        solve_native(method, NativeCost(prob), p, lo, hi, population=P, iterations=S, seed=0)
    assert err.value.field.startswith(f"{method} draws ")


def test_integer_draws_must_be_int64(monkeypatch):
    import symctl.optim.native as ns

    real = ns._draws
    monkeypatch.setattr(ns, "_draws", lambda *a: tuple(x.astype(np.int32) if i == 2 else x
                                                        for i, x in enumerate(real(*a))))
    prob, p, lo, hi, P, S = _setup("chapter 2, P = 8", M=3)
    with pytest.raises(ShapeError) as err:
        solve_native("tlbo", NativeCost(prob), p, lo, hi, population=P, iterations=S, seed=0)
    assert err.value.field == "tlbo draws iiter dtype"
    assert err.value.value == "int32"


def _stream_layout_by_numpy(U, M, P, D, S):
    """pack_draws_fast's uniforms (M, 4 P D + S (3 P D + 3 P)) in the C solve's AOA layout, by
    slicing: per problem r_x, den, vol, r_acc, then per iteration r_den, r_vol, the random
    object's uniforms, r_pos, the partner's uniforms, r_F (aoa_compiled.pack_draws_fast)."""
    from symctl.optim.aoa_compiled import other_index_from_uniform

    PD, n_it = P * D, 3 * P * D + 3 * P
    rinit = U[:, :4 * PD].reshape(M, 4, P, D).transpose(1, 0, 2, 3)
    it = U[:, 4 * PD:].reshape(M, S, n_it).transpose(1, 0, 2)       # (S, M, n_it)
    riter = np.stack([it[..., :PD], it[..., PD:2 * PD], it[..., 2 * PD + P:3 * PD + P]], axis=1).reshape(S, 3, M, P, D)
    iiter = np.stack([other_index_from_uniform(it[..., 2 * PD:2 * PD + P], P),
                      other_index_from_uniform(it[..., 3 * PD + P:3 * PD + 2 * P], P)], axis=1)
    return rinit, riter, iiter, it[..., 3 * PD + 2 * P:]


@pytest.mark.parametrize("M, P, D, S", [(1, 8, 2, 10), (3, 5, 4, 2), (2, 2, 1, 1), (4, 40, 4, 5)])
def test_the_c_layout_of_the_compiled_stream_is_pack_draws_fasts(M, P, D, S):
    from symctl.optim.native import metaheuristics_library

    U = np.random.default_rng(M + P).random((M, 4 * P * D + S * (3 * P * D + 3 * P)))
    U[0, 4 * P * D + 2 * P * D] = 1.0 - 2.0**-53  # the largest uniform: the index clamp at P - 2
    out = (np.empty((4, M, P, D)), np.empty((S, 3, M, P, D)), np.empty((S, 2, M, P), dtype=np.int64), np.empty((S, M, P)))
    metaheuristics_library().aoa_stream_layout(U.ctypes.data, M, P, D, S, *(a.ctypes.data for a in out))
    ref = _stream_layout_by_numpy(U, M, P, D, S)
    assert all(np.array_equal(a, r) for a, r in zip(out, ref))


def test_compiled_stream_solves_return_their_own_arrays_whatever_the_sizes_in_between():
    """The C solve's buffers are reused per size: a result must not change when later solves run
    (other sizes, thread counts, hyperparameters)."""
    prob, p, lo, hi, _, _ = _setup("chapter 2, P = 8", M=3)
    cost = NativeCost(prob)
    first = solve_native("aoa", cost, p[:1], lo[:1], hi[:1], population=8, iterations=5, draws="compiled",
                         rng=np.random.default_rng(3))
    keep = first[0].copy(), first[1].copy()
    for M, th, opts in ((3, 2, None), (1, 1, {"tf_switch": 0.2}), (2, 1, None)):
        solve_native("aoa", cost, p[:M], lo[:M], hi[:M], population=8, iterations=5, draws="compiled",
                     rng=np.random.default_rng(9), threads=th, options=opts)
    again = solve_native("aoa", cost, p[:1], lo[:1], hi[:1], population=8, iterations=5, draws="compiled",
                         rng=np.random.default_rng(3))
    assert (np.array_equal(first[0], keep[0]) and np.array_equal(first[1], keep[1])
            and np.array_equal(again[0], keep[0]) and np.array_equal(again[1], keep[1]))


def test_compiled_stream_hyperparameters_reach_the_c_solve():
    """Different AOA options on the same stream: a different decision (the options' constants are
    not stale from an earlier call with the same sizes)."""
    prob, p, lo, hi, _, _ = _setup("chapter 2, P = 8", M=2)
    cost = NativeCost(prob)
    xs = [solve_native("aoa", cost, p, lo, hi, population=8, iterations=6, draws="compiled",
                       rng=np.random.default_rng(5), options=o)[0] for o in (None, {"c2": 2.0}, None)]
    assert not np.array_equal(xs[0], xs[1]) and np.array_equal(xs[0], xs[2])
