"""Linearisation of the robot plant with friction, and exact zero-order-hold discretisation.

``ddq = FD(q, dq, tau - F(dq))`` is differentiated by AD at (q0, dq0, tau0 = nle(q0, dq0) +
F(dq0)); with x = (q, dq): A = [[0, I], [d ddq/dq, d ddq/d dq]], B = [[0], [M(q0)^-1]].  Gravity
enters through -M^-1 dG/dq, viscous friction through d ddq / d dq; Coulomb friction (sign(dq))
adds no linear term.  Used by the sampled-loop stability checks and by the plant's choice of RK4
substeps.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.linalg import expm

from symctl.errors import ShapeError
from symctl.validate import real_array

__all__ = ["linearize_at", "zoh"]


def _vector(name, value, n):
    """(n,) finite floats from a scalar, a 1-vector or n values (a named error otherwise)."""
    a = real_array(name, value, "values")
    if a.ndim > 1 or (a.ndim == 1 and a.shape[0] not in (1, n)):
        raise ShapeError(name, a.shape, f"a scalar or ({n},)")
    return np.broadcast_to(a, (n,)).astype(float)


def _jacobian_function(robot) -> ca.Function:
    """``(q, dq, tau) -> (d ddq / d(q, dq), d ddq / d tau)``, built once per robot object (the AD
    graph costs ~10 ms; the plant's substep choice linearises at 17 states per simulation)."""
    fn = robot.__dict__.get("_linearization_jacobians")
    if fn is None:
        n = robot.nq
        qs, dqs, taus = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("tau", n)
        ddq = robot.forward_dynamics(qs, dqs, taus - robot.friction(dqs))
        fn = ca.Function("lin", [qs, dqs, taus], [ca.jacobian(ddq, ca.vertcat(qs, dqs)), ca.jacobian(ddq, taus)])
        robot.__dict__["_linearization_jacobians"] = fn
    return fn


def linearize_at(robot, q=None, dq=None):
    """Continuous (A, B, tau0) of ``x = (q, dq)`` at (q, dq), friction included (see module doc)."""
    n = robot.nq
    q0 = np.zeros(n) if q is None else _vector("q", q, n)
    dq0 = np.zeros(n) if dq is None else _vector("dq", dq, n)
    tau0 = np.asarray(robot.nle(q0, dq0)).ravel() + np.asarray(robot.friction(dq0)).ravel()
    Jx, Ju = (np.asarray(v) for v in _jacobian_function(robot)(q0, dq0, tau0))
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:] = Jx
    B = np.zeros((2 * n, n))
    B[n:] = Ju
    return A, B, tau0


def zoh(A, B, Ts):
    """Exact zero-order-hold discretisation: expm([[A, B], [0, 0]] Ts) = [[Ad, Bd], [0, I]]."""
    nx, nu = B.shape
    Maug = np.zeros((nx + nu, nx + nu))
    Maug[:nx, :nx], Maug[:nx, nx:] = A, B
    E = expm(Maug * Ts)
    return E[:nx, :nx], E[:nx, nx:]
