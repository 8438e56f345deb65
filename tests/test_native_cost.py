"""The compiled NNMPC cost kernel (symctl.mpc.native_cost, issue 13) against the CasADi graph
(the problem's single definition, an independent code path: SX graph, per-network normalisation)
at random candidates and problems, for every kind of problem the controllers build."""

from __future__ import annotations

import numpy as np
import pytest

from symctl.mpc.problem import MPCProblem, MPCSettings
from symctl.mpc.native_cost import NativeCost, kernel_exp
from symctl.errors import InputError, NonFiniteError, ShapeError
from symctl.nn.narx import regressor_indices
from helpers import mpc_params, subset_predictor

pytestmark = pytest.mark.skipif(not __import__("shutil").which("cc") and not __import__("shutil").which("gcc"),
                                reason="no C compiler")


CASES = {
    "chapter-2 coupled": dict(pred=dict(n=2, hidden=20), s=dict(N1=1, N2=4, Nu=1, R=4e-4)),
    "chapter-2 per-joint, joint 1": dict(pred=dict(n=2, hidden=20), s=dict(N2=4, R=4e-4, decomposition="per-joint"),
                                         joint=1),
    "soft output bounds, eps = 100": dict(pred=dict(n=2), s=dict(N2=4, eps=100.0)),
    "Nu = 3 with |du| limits": dict(pred=dict(n=2), s=dict(N2=5, Nu=3, R=0.1, eps=10.0, du_max=2.0)),
    "terminal horizon (MICO, eq. 3.34)": dict(pred=dict(n=4, hidden=5), s=dict(N2=5, Ns=2, nu=1.0, R=0.0018)),
    "prescribed performance (eq. 4.8)": dict(pred=dict(n=4, hidden=5), s=dict(N2=5, prescribed=True, R=2e-6)),
    "SCARA subsets, per-joint z": dict(pred=dict(n=3, hidden=[7, 7, 4], subsets="scara"),
                                       s=dict(N2=3, R=0.0, eps=100.0, decomposition="per-joint"), joint=2),
    "lags n_u = n_y = 2": dict(pred=dict(n=2, n_u=2, n_y=2), s=dict(N2=4, Nu=2)),
}


def build(case):
    c = CASES[case]
    kw = dict(c["pred"])
    if kw.get("subsets") == "scara":
        q12, z = regressor_indices(3, 1, 1, [0, 1]), regressor_indices(3, 1, 1, [2])
        kw["subsets"] = [q12, q12, z]
    pred = subset_predictor(**kw)
    s = MPCSettings(**c["s"])
    n = pred.n
    return MPCProblem(pred, s, u_min=-np.full(n, 3.0), u_max=np.full(n, 3.0), joint=c.get("joint"))


def casadi_costs(prob, X, p):
    f = prob.cost_function()
    return np.array([[float(f(X[m, k], p[m])) for k in range(X.shape[1])] for m in range(X.shape[0])])


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("exp", ["poly", "libm"])
def test_kernel_equals_the_casadi_cost(case, exp):
    prob = build(case)
    p = mpc_params(prob, 9, seed=len(case))
    X = np.random.default_rng(1).uniform(-3, 3, (9, 5, prob.D))  # 45 lanes: one full block and a partial one
    Jc = casadi_costs(prob, X, p)
    J = NativeCost(prob, exp=exp)(X, p)
    assert float(np.max(np.abs(J - Jc) / np.maximum(np.abs(Jc), 1e-300))) <= 1e-12


@pytest.mark.parametrize("case", list(CASES))
def test_kernel_equals_the_numpy_twin_on_a_large_batch(case):
    prob = build(case)
    p = mpc_params(prob, 200, seed=3)
    X = np.random.default_rng(2).uniform(-3, 3, (200, 8, prob.D))
    J, Jn = NativeCost(prob)(X, p), prob.cost_batch(X, p)
    assert float(np.max(np.abs(J - Jn) / np.abs(Jn))) <= 1e-12


def test_the_kernel_exponential_is_within_two_ulp_of_libm():
    x = np.concatenate([np.linspace(-708, 709, 200_001), np.random.default_rng(0).uniform(-40, 40, 100_000)])
    rel = np.abs(kernel_exp(x) - np.exp(x)) / np.exp(x)
    assert float(rel.max()) <= 2 * np.finfo(float).eps


def test_the_kernel_exponential_clamps_outside_the_normal_range():
    y = kernel_exp(np.array([-800.0, 800.0, -708.0, 709.0]))
    assert y[0] == kernel_exp(np.array([-708.0]))[0]
    assert y[1] == kernel_exp(np.array([709.0]))[0]
    assert bool(np.all(np.isfinite(y)) and np.all(y > 0))


def test_one_lane_per_problem_and_lanes_independent_of_their_block():
    """A candidate's cost does not depend on which block (or which other candidates) it is
    evaluated with: the same candidate alone and inside a batch of 1000 give the same bits."""
    prob = build("chapter-2 coupled")
    p = mpc_params(prob, 1000, seed=5)
    X = np.random.default_rng(4).uniform(-3, 3, (1000, 3, prob.D))
    nc = NativeCost(prob)
    J = nc(X, p)
    alone = np.array([nc(X[m:m + 1, k:k + 1], p[m:m + 1])[0, 0] for m, k in ((0, 0), (517, 2), (999, 1))])
    assert np.array_equal(alone, J[[0, 517, 999], [0, 2, 1]])


def test_bad_shapes_and_values_are_named():
    prob = build("chapter-2 coupled")
    nc = NativeCost(prob)
    p = mpc_params(prob, 2, seed=0)
    errs = []
    for X, pp in ((np.zeros((2, 3)), p), (np.zeros((2, 3, 5)), p), (np.zeros((2, 3, 2)), p[:1])):
        with pytest.raises(ShapeError) as e:
            nc(X, pp)
        errs.append(e.value.field)
    bad = p.copy()
    bad[1, 3] = np.nan
    with pytest.raises(NonFiniteError) as raised:
        nc(np.zeros((2, 3, 2)), bad)
    assert raised.value.field == "p[1]"
    assert raised.value.value == "NaN / inf entries"
    assert "finite problem parameters" in raised.value.expected
    with pytest.raises(InputError) as raised:
        NativeCost(prob, exp="fast")
    assert raised.value.field == "exp"
    assert raised.value.value == "fast"
    assert "'poly'" in raised.value.expected
    assert errs == ["X", "X", "p"]


def test_an_empty_batch_costs_nothing():
    prob = build("chapter-2 coupled")
    assert NativeCost(prob)(np.zeros((0, 4, 2)), np.zeros((0, prob.n_p))).shape == (0, 4)


def test_bench_cost_reports_the_kernel_beside_its_baseline_and_roofline(capsys):
    import json

    from symctl.cli.main import main

    assert main(["bench", "cost", "--problems", "", "--batch", "20", "--population", "4", "--repeats", "2",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    names = [r["cost"] for r in out["rows"]]
    assert names[0].startswith("numpy twin")
    assert out["rows"][0]["ratio"] == 1.0
    assert len(names) == 4
    assert out["lanes"] == 80
    assert out["ops_per_candidate"] == {"madd": 1440, "sigmoid": 160}
    assert out["max_relative_difference_to_numpy"] <= 1e-12
    assert out["compile_seconds"] > 0


# ---------------------------------------------------------------- against the survivors of mutation testing
def test_integer_candidates_and_parameters_are_read_as_numbers():
    prob = build("chapter-2 coupled")
    p = np.round(mpc_params(prob, 3, seed=1) * 3)
    X = np.random.default_rng(0).integers(-3, 4, (3, 4, prob.D))
    nc = NativeCost(prob)
    assert np.array_equal(nc(X, p.astype(np.int64)), nc(X.astype(float), p))


def test_the_kernel_exponential_of_integers():
    assert np.array_equal(kernel_exp(np.array([0, 1, -3])), kernel_exp(np.array([0.0, 1.0, -3.0])))


def test_the_shape_errors_say_what_was_expected():
    prob = build("chapter-2 coupled")
    nc = NativeCost(prob)
    p = mpc_params(prob, 2, seed=0)
    msgs = []
    for X, pp in ((np.zeros((2, 3)), p), (np.zeros((2, 3, 2)), p[:1])):
        with pytest.raises(ShapeError) as e:
            nc(X, pp)
        msgs.append(str(e.value))
    assert msgs == ["X: got (2, 3), expected (M, P, 2) candidates",
                    f"p: got (1, {prob.n_p}), expected (2, {prob.n_p}): one parameter row per problem of X"]


def test_one_candidate_per_problem_and_one_problem():
    prob = build("soft output bounds, eps = 100")
    p = mpc_params(prob, 5, seed=2)
    X = np.random.default_rng(1).uniform(-3, 3, (5, 1, prob.D))
    J1, Jc = NativeCost(prob)(X, p), casadi_costs(prob, X, p)
    J2 = NativeCost(prob)(X[:1].repeat(7, axis=1), p[:1])
    assert float(np.max(np.abs(J1 - Jc) / Jc)) <= 1e-12
    assert bool(np.all(J2 == J2[0, 0]))
    assert J2.shape == (1, 7)


def test_no_candidates_cost_nothing():
    prob = build("chapter-2 coupled")
    assert NativeCost(prob)(np.zeros((2, 0, 2)), mpc_params(prob, 2, seed=0)).shape == (2, 0)


def test_the_library_is_keyed_by_the_cpu(monkeypatch):
    """-march=native code must not be loaded on another CPU sharing the cache: the library's name
    changes with the CPU's flags (and with the source)."""
    import symctl.codegen.kernels as kernels

    names = []
    for flags in ("fpu sse2 avx2", "fpu sse2 avx2 avx512f", "fpu sse2 avx2"):
        monkeypatch.setattr(kernels, "cpu_tag", lambda f=flags: f)
        names.append(kernels.library_stem("k", "int x;", kernels.KERNEL_FLAGS))
    assert names[0] != names[1], "another CPU's flags, the same name"
    assert names[0] == names[2], "the same CPU, another name"
    assert kernels.library_stem("k", "int y;", kernels.KERNEL_FLAGS) != names[2], "another source, the same name"
    assert kernels.library_stem("k", "int x;", ("-O2",)) != names[2], "other compiler flags, the same name"


def test_the_cpu_tag_is_the_flags_line_of_proc_cpuinfo():
    import re
    from pathlib import Path

    from symctl.codegen.kernels import cpu_tag

    info = Path("/proc/cpuinfo")
    if not info.is_file():
        pytest.skip("no /proc/cpuinfo")
    m = re.search(r"^(?:flags|Features)\s*:\s*(.*)$", info.read_text(), flags=re.M)
    assert cpu_tag() == m.group(1).strip()
