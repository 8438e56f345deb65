"""The NNMPC cost (eq. 2.11-2.13) against a value computed by hand on a linear stub predictor
(N1 = 2, N2 = 3, Nu = 2, soft output constraints active, a |du| violation), issue 10."""

import casadi as ca
import numpy as np
import pytest

from symctl.mpc.problem import BIG, MPCProblem, MPCSettings


class LinearStub:
    """y(k+1) = 0.5 y(k) + 2 u(k): one output, n_u = n_y = 0 (regressor chi = [u(k), y(k)])."""

    n, n_u, n_y, Ts = 1, 0, 0, 0.01

    def regressor(self, uh, yh):
        return np.concatenate([uh.reshape(uh.shape[:-2] + (-1,)), yh.reshape(yh.shape[:-2] + (-1,))], axis=-1)

    def predict(self, chi):
        return 0.5 * chi[..., 1:2] + 2.0 * chi[..., 0:1]

    def casadi_step(self, kind="SX", guarded=True):
        chi = ca.SX.sym("chi", 2)
        return ca.Function("stub", [chi], [0.5 * chi[1] + 2.0 * chi[0]])


def _problem():
    s = MPCSettings(N1=2, N2=3, Nu=2, Q=1.5, R=0.1, eps=0.5, du_max=0.3, rho=100.0)
    prob = MPCProblem(LinearStub(), s, u_min=-10.0, u_max=10.0)
    p = prob.pack(np.array([[[0.2]]]), np.array([[[1.0]]]), np.array([[1.2], [1.5], [1.1]]),
                  y_lo=np.array([[-BIG], [-BIG], [4.0]]), y_hi=np.array([[BIG], [1.0], [BIG]]))
    return prob, p


def _by_hand():
    u_prev, y0, u0, u1 = 0.2, 1.0, 0.5, 1.0
    y1 = 0.5 * y0 + 2 * u0            # 1.5   (i = 1 < N1: not in the cost)
    y2 = 0.5 * y1 + 2 * u1            # 2.75  above y_hi = 1.0: Gamma = Q (1 + eps (y2 - 1)^2)
    y3 = 0.5 * y2 + 2 * u1            # 3.375 below y_lo = 4.0 (u held at u1 beyond Nu)
    track = (1.5 * (1 + 0.5 * (y2 - 1.0) ** 2) * (1.5 - y2) ** 2
             + 1.5 * (1 + 0.5 * (y3 - 4.0) ** 2) * (1.1 - y3) ** 2)
    moves = 0.1 * (u0 - u_prev) ** 2 + 0.1 * (u1 - u0) ** 2
    penalty = 100.0 * max(0.0, abs(u1 - u0) - 0.3) ** 2   # the second move exceeds du_max by 0.2
    return track + moves + penalty       # = 5.9326171875 + 9.27973388671875 + 0.034 + 4.0


def test_casadi_cost_equals_the_hand_computation():
    prob, p = _problem()
    J = float(prob.cost_function()(np.array([0.5, 1.0]), p[0]))
    assert J == pytest.approx(_by_hand(), rel=1e-14) and _by_hand() == pytest.approx(19.24635107421875, rel=1e-14)


def test_numpy_cost_equals_the_hand_computation():
    prob, p = _problem()
    J = prob.cost_batch(np.array([[[0.5, 1.0]]]), p)[0, 0]
    assert J == pytest.approx(_by_hand(), rel=1e-14)


def test_first_move_box_is_the_du_limit_around_the_previous_input():
    prob, p = _problem()
    lo, hi = prob.box(p)
    assert np.allclose(lo, [[0.2 - 0.3, -10.0]]) and np.allclose(hi, [[0.2 + 0.3, 10.0]])
