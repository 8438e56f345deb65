"""The NNMPC problem (symctl.mpc.problem): parameter packing, the cost's histories, the box, the
settings' boundaries."""

from __future__ import annotations
import numpy as np
import pytest
from helpers import small_params, small_problem
from symctl import errors
from symctl.mpc.problem import MPCProblem, MPCSettings
from symctl.control.ppf import PPF


def test_infinite_soft_bounds_are_packed_as_the_finite_big_value():
    prob = small_problem()
    N2 = prob.settings.N2
    p = prob.pack(np.zeros((1, 2, 2)), np.zeros((1, 2, 2)), np.zeros((N2, 2)),
                  y_lo=np.full((N2, 2), -np.inf), y_hi=np.full((N2, 2), np.inf))
    assert bool(np.all(np.isfinite(p)))


def test_the_casadi_cost_shifts_a_two_lag_output_history():
    """n_y = 2: the output history keeps two past values (the previous history minus its oldest)."""
    from symctl.nn.narx import MLP, NARXPredictor

    rng = np.random.default_rng(4)
    I = 2 * 2 + 2 * 3  # n (n_u + 1) + n (n_y + 1), n = 2, n_u = 1, n_y = 2
    nets = [MLP(rng.normal(size=(5, I)), rng.normal(size=5), rng.normal(size=(1, 5)), rng.normal(size=1),
                rng.normal(size=I), rng.uniform(0.5, 2, I), rng.normal(size=1), rng.uniform(0.5, 2, 1), outputs=(j,))
            for j in range(2)]
    prob = MPCProblem(NARXPredictor(nets, 2, 1, 2, 0.01), MPCSettings(N2=4, Nu=2), u_min=-5.0, u_max=5.0)
    p = prob.pack(rng.normal(size=(3, 2, 2)), rng.normal(size=(3, 2, 3)), rng.normal(size=(4, 2)))
    X = rng.uniform(-2, 2, (3, 5, prob.D))
    f = prob.cost_function()
    Jc = np.array([[float(f(X[m, j], p[m])) for j in range(5)] for m in range(3)])
    assert float(np.abs(prob.cost_batch(X, p) - Jc).max()) <= 1e-12 * np.abs(Jc).max()


def test_the_box_of_one_problem_is_the_row_of_the_batch():
    prob = small_problem(Nu=2, du_max=0.3)
    p = small_params(prob, B=3)
    lo, hi = prob.box(p)
    lo1, hi1 = prob.box(p[1])
    assert lo1.shape == (prob.D,)
    assert np.array_equal(lo1, lo[1])
    assert np.array_equal(hi1, hi[1])


def test_a_penalty_below_one_and_a_funnel_start_just_above_its_end_are_accepted():
    s = MPCSettings(pp_penalty=0.5)
    f = PPF(eta0=[0.2], eta_inf=[0.1999], gamma=[1.0])
    with pytest.raises(errors.InputError) as raised:
        PPF(eta0=[0.1], eta_inf=[0.1], gamma=[1.0])
    assert raised.value.field == "PPF.eta0"
    assert raised.value.value == [0.1]
    assert "eta0 > eta_inf" in raised.value.expected
    assert s.pp_penalty == 0.5
    assert f.n == 1
