"""Inverse kinematics: closed forms eq. (2.27) (SCARA) and eq. (3.5) (MICO), a generic numerical IK
(CasADi + IPOPT, warm-started with the previous solution), and task -> joint references."""

from __future__ import annotations

import casadi as ca
import numpy as np

from symctl.errors import IKError, InputError
from symctl.validate import refuse_floating_base

from .reference import Reference

__all__ = ["IKError", "scara_ik", "mico_ik", "NumericalIK", "task_to_joint"]


def scara_ik(x, y, l1, l2, elbow: int = 1):
    """Eq. (2.27): planar 2-link IK (q2 = elbow * acos(...)); raises IKError naming the point."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    c2 = (x**2 + y**2 - (l1**2 + l2**2)) / (2 * l1 * l2)
    bad = np.flatnonzero(np.abs(c2) > 1 + 1e-12)
    if bad.size:
        k = int(bad[0])
        raise IKError(k, (np.ravel(x)[k], np.ravel(y)[k]),
                      f"is out of reach (|x,y| must lie in [{abs(l1 - l2):.6g}, {l1 + l2:.6g}] m)")
    q2 = elbow * np.arccos(np.clip(c2, -1, 1))
    q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return q1, q2


def mico_ik(x, y, z, l1, l2, l3, l4):
    """Eq. (3.5)-(3.6): MICO position IK for q1..q3 (q4 does not move the end-effector).

    ``tan^-1(y/x)`` of eq. (3.5) is evaluated as ``atan2(y, x)`` (the quadrant-correct form);
    R is the shoulder-to-wrist distance sqrt(r^2 + (z - l1)^2) with r = sqrt(x^2 + y^2)
    (eq. 3.6 writes r through q2, q3, which equals the radial distance of eq. 3.4).
    """
    x, y, z = (np.asarray(v, float) for v in (x, y, z))
    L = l3 + l4
    r = np.sqrt(x**2 + y**2)
    R = np.sqrt(r**2 + (z - l1) ** 2)
    s3 = (l2**2 + L**2 - R**2) / (2 * l2 * L)
    cphi = (R**2 + l2**2 - L**2) / (2 * l2 * np.maximum(R, 1e-300))
    bad = np.flatnonzero((np.abs(s3) > 1 + 1e-12) | (np.abs(cphi) > 1 + 1e-12))
    if bad.size:
        k = int(bad[0])
        raise IKError(k, (np.ravel(x)[k], np.ravel(y)[k], np.ravel(z)[k]),
                      f"is out of reach (distance from the shoulder must lie in [{abs(l2 - L):.6g}, {l2 + L:.6g}] m)")
    q1 = np.arctan2(y, x)
    psi = np.arctan2(z - l1, r)
    phi = np.arccos(np.clip(cphi, -1, 1))
    q2 = -(psi + phi)
    q3 = np.arcsin(np.clip(s3, -1, 1))
    return q1, q2, q3


class NumericalIK:
    """Position IK of any URDF by IPOPT on the CasADi forward kinematics.

    Minimises ``|fk(q) - x|^2 + reg |q - q_prev|^2`` over the ``joints`` that move (the others
    stay at ``q_fixed``), within the joint limits, warm-started at the previous solution.  A
    solution whose position residual exceeds ``tol`` raises :class:`IKError` naming the point.

    ``method="newton"`` first tries a few damped Gauss-Newton steps from the previous solution
    (about 10x faster along a smooth path) and falls back to IPOPT for any point where they do
    not reach ``tol`` within the joint limits.
    """

    def __init__(self, robot, joints=None, q_fixed=None, reg=1e-8, tol=1e-6, frame=None, method="ipopt"):
        n = refuse_floating_base(robot, "NumericalIK").nq
        self.robot = robot
        self.joints = list(range(n)) if joints is None else list(joints)
        if not self.joints or any(j < 0 or j >= n for j in self.joints):
            raise InputError("joints", joints, f"indices in [0, {n - 1}]")
        self.q_fixed = np.zeros(n) if q_fixed is None else np.asarray(q_fixed, float).reshape(n)
        self.tol = float(tol)
        m = len(self.joints)
        z = ca.SX.sym("z", m)
        target = ca.SX.sym("target", 3)
        prev = ca.SX.sym("prev", m)
        fixed = ca.SX.sym("fixed", n)
        q = ca.SX(fixed)
        for k, j in enumerate(self.joints):
            q[j] = z[k]
        fk = robot.fk if frame is None else robot.fk_frame(frame)
        pos = fk(q)[0:3, 3]
        obj = ca.sumsqr(pos - target) + reg * ca.sumsqr(z - prev)
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-14,
                "ipopt.acceptable_tol": 1e-12, "ipopt.max_iter": 200, "ipopt.sb": "yes"}
        self._solver = ca.nlpsol("ik", "ipopt", {"x": z, "p": ca.vertcat(target, prev, fixed), "f": obj}, opts)
        self._pos = ca.Function("pos", [z, fixed], [pos])
        if method not in ("ipopt", "newton"):
            raise InputError("method", method, "'ipopt' or 'newton'")
        self.method = method
        self._resjac = ca.Function("rj", [z, fixed, target], [pos - target, ca.jacobian(pos, z)])
        lim = robot.position_limits[self.joints]
        self._lbx = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -1e20)
        self._ubx = np.where(np.isfinite(lim[:, 1]), lim[:, 1], 1e20)

    def solve(self, points, q_start=None) -> np.ndarray:
        """Solve for every row of ``points`` (K, 3); returns full joint vectors (K, n)."""
        pts = np.atleast_2d(np.asarray(points, float))
        zprev = (self.q_fixed[self.joints] if q_start is None
                 else np.asarray(q_start, float).reshape(-1)[self.joints] if np.size(q_start) == self.robot.nq
                 else np.asarray(q_start, float).reshape(-1))
        out = np.tile(self.q_fixed, (len(pts), 1))
        for k, p in enumerate(pts):
            if self.method == "newton":
                z = self._newton(zprev, p)
                if z is not None:
                    out[k, self.joints] = z
                    zprev = z
                    continue
            sol = self._solver(x0=zprev, p=np.concatenate([p, zprev, self.q_fixed]), lbx=self._lbx, ubx=self._ubx)
            z = np.asarray(sol["x"]).ravel()
            res = float(np.linalg.norm(np.asarray(self._pos(z, self.q_fixed)).ravel() - p))
            if not res <= self.tol:
                raise IKError(k, p[:3], f"is not reachable: best position residual {res:.3g} m > tol {self.tol:g} m")
            out[k, self.joints] = z
            zprev = z
        return out

    def _newton(self, z0, p, iters=8):
        z = np.array(z0, float)
        for _ in range(iters):
            r, J = self._resjac(z, self.q_fixed, p)
            r, J = np.asarray(r).ravel(), np.asarray(J)
            if np.linalg.norm(r) <= 0.1 * self.tol:
                break
            z = z - np.linalg.lstsq(J, r, rcond=None)[0]
        r = np.asarray(self._resjac(z, self.q_fixed, p)[0]).ravel()
        inside = np.all(z >= self._lbx) and np.all(z <= self._ubx)
        return z if (np.linalg.norm(r) <= self.tol and inside and np.all(np.isfinite(z))) else None


def task_to_joint(robot, path, q, joints=None, frame=None, name=None) -> Reference:
    """Joint reference from a task path and its IK solution ``q`` (K, n).

    ``dq = J^+ dx`` and ``ddq = J^+ (ddx - Jdot dq)`` with the position rows of the frame
    Jacobian restricted to the moving ``joints`` (pseudo-inverse when not square); the bias
    ``Jdot dq`` is computed by CasADi AD.
    """
    n = refuse_floating_base(robot, "task_to_joint").nq
    joints = list(range(n)) if joints is None else list(joints)
    qs = ca.SX.sym("q", n)
    dqs = ca.SX.sym("dq", n)
    J = (robot.jacobian if frame is None else robot.jacobian_frame(frame))(qs)[0:3, :]
    Jm = J[:, joints]
    bias = ca.jtimes(ca.mtimes(J, dqs), qs, dqs)
    f = ca.Function("jb", [qs, dqs], [Jm, bias])
    K = len(path.t)
    dq = np.zeros((K, n))
    ddq = np.zeros((K, n))
    for k in range(K):
        Jk = np.asarray(f(q[k], np.zeros(n))[0])
        v = np.linalg.lstsq(Jk, path.dx[k], rcond=None)[0]
        dq[k, joints] = v
        b = np.asarray(f(q[k], dq[k])[1]).ravel()
        ddq[k, joints] = np.linalg.lstsq(Jk, path.ddx[k] - b, rcond=None)[0]
    return Reference(path.t, np.asarray(q, float), dq, ddq, x=path.x, name=name or path.name,
                     meta=dict(path.meta, joints=joints))
