"""The control package where the second mutation run found it unchecked (issue 10): the exact
centroid at many seeded inputs and with an output term reaching past the universe (a defect: the
integral ran past [-1, 1]), the gradient solvers' fallback when the last iterate is the cheaper
candidate, a user solver object and the warm start it receives, the du constraints of IPOPT, the
packing of infinite bounds, a predictor with two output lags, the box of one problem, and the
validators' boundaries."""

import numpy as np
import pytest
from conftest import robot
from test_control_contracts import _params, _problem
from test_nn_and_nnmpc import random_predictor

from symctl import errors
from symctl.control import PID
from symctl.control.fuzzy import Mamdani
from symctl.control.mpc_problem import MPCProblem, MPCSettings
from symctl.control.mpc_solvers import GradientSolver
from symctl.control.nnmpc import NNMPC
from symctl.control.ppf import PPF
from symctl.traj import multi_step

NARROW_WIDE = dict(input_mf={"N": (-1.0, -0.7, 0.1), "Z": (-0.6, 0.05, 0.5), "P": (-0.2, 0.8, 1.0)},
                   output_mf={"NB": (-1.0, -1.0, -0.45), "NS": (-0.9, -0.4, 0.05), "Z": (-0.3, 0.0, 0.35),
                              "PS": (-0.1, 0.45, 0.8), "PB": (0.5, 1.0, 1.0)})


def _brute_centroid(m, e, de, n=100_001):
    """Centroid of the aggregated output set by the trapezoid rule on a dense grid of [-1, 1]."""
    x = np.linspace(-1.0, 1.0, n)
    mu = m.aggregated(x[None, :], m.strengths(e, de))
    return np.trapezoid(x * mu, x, axis=1) / np.trapezoid(mu, x, axis=1)


@pytest.mark.parametrize("mfs", ["narrow/wide", "past the universe"])
def test_exact_centroid_equals_brute_force_at_forty_seeded_inputs(mfs):
    kw = dict(NARROW_WIDE)
    if mfs == "past the universe":  # no vertex at -1 or +1: the universe's ends must still bound the integral
        kw["output_mf"] = dict(kw["output_mf"], NB=(-1.4, -0.95, -0.45), PB=(0.5, 1.1, 1.6))
    m = Mamdani(**kw)
    rng = np.random.default_rng(7)
    e, de = rng.uniform(-1, 1, 40), rng.uniform(-1, 1, 40)
    assert float(np.max(np.abs(m(e, de) - _brute_centroid(m, e, de)))) < 1e-8


def test_a_failed_ipopt_solve_keeps_the_cheaper_clipped_iterate_and_says_so():
    prob = _problem(Nu=2)
    p = _params(prob, B=4)
    lo, hi = prob.box(p)
    x0 = 0.5 * (lo + hi) + 0.3 * (hi - lo)
    rep = GradientSolver("ipopt", max_iter=3).solve(prob, p, x0)  # 3 iterations: not converged, but better
    f = prob.cost_function()
    warm = np.array([float(f(x0[b], p[b])) for b in range(4)])
    assert ([s.endswith("; fallback: clipped last iterate") for s in rep.status], bool(np.all(rep.J < warm)),
            bool(np.all((rep.x >= lo) & (rep.x <= hi))), bool(np.all(np.abs(rep.x - x0).max(axis=1) > 1e-6))) == \
        ([True] * 4, True, True, True)


def test_ipopt_moves_may_fall_in_either_direction_within_the_move_limit():
    """The du constraints are |u(k+i) - u(k+i-1)| <= du_max, not a fixed step."""
    prob = _problem(Nu=3, du_max=0.5)
    p = _params(prob, B=3)
    rep = GradientSolver("ipopt", max_iter=200).solve(prob, p)
    du = np.diff(rep.x.reshape(3, 3, 2), axis=1)  # (B, Nu - 1, m)
    assert (rep.status == ["ok"] * 3, bool(np.all(np.abs(du) <= 0.5 + 1e-7)),
            bool(np.any(np.abs(np.abs(du) - 0.5) > 1e-3))) == (True, True, True)


class RecordingSolver:
    """A user's solver object: returns the warm start it is given and records it."""

    name = "recording"

    def __init__(self):
        self.x0 = []

    def solve(self, problem, p, x0=None):
        from symctl.control.mpc_solvers import SolveReport

        self.x0.append(None if x0 is None else np.array(x0))
        x = np.clip(x0, *problem.box(p)) + 0.01  # a new solution each step
        return SolveReport(x, problem.cost_batch(x[:, None], p)[:, 0], ["ok"] * len(p), np.ones(len(p)), 0.0)


def test_a_solver_object_is_used_as_given_and_receives_the_shifted_previous_solution():
    r = robot("planar2dof")
    sol = RecordingSolver()
    c = NNMPC(random_predictor(), MPCSettings(N2=3, Nu=2), sol, u_min=-r.effort_limits, u_max=r.effort_limits)
    c.reset(1)
    ref = multi_step([[0.1, 0.2]], [0.1], 0.01)
    y = np.zeros((1, 2))
    u0 = c.step(0, y, y, ref)
    x_first = c.x_prev.copy()
    c.step(1, y, y, ref)
    shifted = np.concatenate([x_first[:, 2:], x_first[:, -2:]], axis=1)
    assert (c.solver is sol, len(sol.x0), np.array_equal(sol.x0[1], shifted), u0.shape) == (True, 2, True, (1, 2))


def test_infinite_soft_bounds_are_packed_as_the_finite_big_value():
    prob = _problem()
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
    prob = _problem(Nu=2, du_max=0.3)
    p = _params(prob, B=3)
    lo, hi = prob.box(p)
    lo1, hi1 = prob.box(p[1])
    assert (lo1.shape, np.array_equal(lo1, lo[1]), np.array_equal(hi1, hi[1])) == ((prob.D,), True, True)


def test_a_penalty_below_one_and_a_funnel_start_just_above_its_end_are_accepted():
    s = MPCSettings(pp_penalty=0.5)
    f = PPF(eta0=[0.2], eta_inf=[0.1999], gamma=[1.0])
    with pytest.raises(errors.InputError, match=r"^PPF\.eta0: got \[0\.1\], expected eta0 > eta_inf"):
        PPF(eta0=[0.1], eta_inf=[0.1], gamma=[1.0])
    assert (s.pp_penalty, f.n) == (0.5, 1)


def test_a_non_finite_gain_names_its_field():
    with pytest.raises(errors.InputError, match=r"^kp: got \[nan, 1\.0\], expected finite gains"):
        PID(2, [np.nan, 1.0], 0.0, 0.0, 0.01).reset(1)


def test_ipopt_with_one_joint_move_limited_leaves_the_other_free():
    """du_max = (0.2, inf): joint 1's moves are bounded, joint 2's constraint row is a 1e20 no-op."""
    lim = robot("planar2dof").effort_limits
    prob = MPCProblem(random_predictor(), MPCSettings(Nu=2, du_max=(0.2, np.inf)), u_min=-lim, u_max=lim)
    p = _params(prob, B=3)
    rep = GradientSolver("ipopt", max_iter=200).solve(prob, p)
    du = np.diff(rep.x.reshape(3, 2, 2), axis=1)[:, 0]  # (B, joint)
    assert (rep.status == ["ok"] * 3, bool(np.all(np.abs(du[:, 0]) <= 0.2 + 1e-7)),
            bool(np.any(np.abs(du[:, 1]) > 0.2 + 1e-3))) == (True, True, True)
