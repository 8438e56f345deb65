"""The NNMPC solvers (symctl.mpc.solvers): the gradient solvers' acceptance and fallback, their |du|
constraints, a user solver object."""

from __future__ import annotations
import numpy as np
from helpers import random_predictor, robot, small_params, small_problem
from symctl.mpc.problem import MPCProblem, MPCSettings
from symctl.mpc.solvers import GradientSolver
from symctl.control.nnmpc import NNMPC
from symctl.traj import multi_step


class RecordingSolver:
    """A user's solver object: returns the warm start it is given and records it."""

    name = "recording"

    def __init__(self):
        self.x0 = []

    def solve(self, problem, p, x0=None):
        from symctl.mpc.solvers import SolveReport

        self.x0.append(None if x0 is None else np.array(x0))
        x = np.clip(x0, *problem.box(p)) + 0.01  # a new solution each step
        return SolveReport(x, problem.cost_batch(x[:, None], p)[:, 0], ["ok"] * len(p), np.ones(len(p)), 0.0)


def test_a_failed_ipopt_solve_keeps_the_cheaper_clipped_iterate_and_says_so():
    prob = small_problem(Nu=2)
    p = small_params(prob, B=4)
    lo, hi = prob.box(p)
    x0 = 0.5 * (lo + hi) + 0.3 * (hi - lo)
    rep = GradientSolver("ipopt", max_iter=3).solve(prob, p, x0)  # 3 iterations: not converged, but better
    f = prob.cost_function()
    warm = np.array([float(f(x0[b], p[b])) for b in range(4)])
    assert [s.endswith("; fallback: clipped last iterate") for s in rep.status] == [True] * 4
    assert bool(np.all(rep.J < warm))
    assert bool(np.all((rep.x >= lo) & (rep.x <= hi)))
    assert bool(np.all(np.abs(rep.x - x0).max(axis=1) > 1e-6))


def test_ipopt_moves_may_fall_in_either_direction_within_the_move_limit():
    """The du constraints are |u(k+i) - u(k+i-1)| <= du_max, not a fixed step."""
    prob = small_problem(Nu=3, du_max=0.5)
    p = small_params(prob, B=3)
    rep = GradientSolver("ipopt", max_iter=200).solve(prob, p)
    du = np.diff(rep.x.reshape(3, 3, 2), axis=1)  # (B, Nu - 1, m)
    assert rep.status == ["ok"] * 3
    assert bool(np.all(np.abs(du) <= 0.5 + 1e-7))
    assert bool(np.any(np.abs(np.abs(du) - 0.5) > 1e-3))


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
    assert c.solver is sol
    assert len(sol.x0) == 2
    assert np.array_equal(sol.x0[1], shifted)
    assert u0.shape == (1, 2)


def test_ipopt_with_one_joint_move_limited_leaves_the_other_free():
    """du_max = (0.2, inf): joint 1's moves are bounded, joint 2's constraint row is a 1e20 no-op."""
    lim = robot("planar2dof").effort_limits
    prob = MPCProblem(random_predictor(), MPCSettings(Nu=2, du_max=(0.2, np.inf)), u_min=-lim, u_max=lim)
    p = small_params(prob, B=3)
    rep = GradientSolver("ipopt", max_iter=200).solve(prob, p)
    du = np.diff(rep.x.reshape(3, 2, 2), axis=1)[:, 0]  # (B, joint)
    assert rep.status == ["ok"] * 3
    assert bool(np.all(np.abs(du[:, 0]) <= 0.2 + 1e-7))
    assert bool(np.any(np.abs(du[:, 1]) > 0.2 + 1e-3))
