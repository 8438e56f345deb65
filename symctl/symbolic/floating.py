"""Floating-base dynamics and kinematics on CasADi SX (Pinocchio's ``JointModelFreeFlyer`` root).

Conventions (Pinocchio's):

* configuration ``q = (p, quat, q_j)``, ``nq = n + 7``: the base position in the world ``p``, its
  orientation as a unit quaternion ``quat = (x, y, z, w)``, the joint angles / displacements;
* velocity ``v = (v_b, w_b, dq_j)``, ``nv = n + 6``: the linear velocity of the base origin and
  the angular velocity, both in the *base* frame, then the joint rates; accelerations likewise
  (the time derivative of ``v``, i.e. the base's spatial acceleration in its own frame);
* generalised forces ``tau = (f_b, n_b, tau_j)``: the wrench applied on the base, in the base
  frame, then the joint torques (a legged robot's unactuated base has ``f_b = n_b = 0``).

The algorithms are the fixed-base ones (:mod:`rnea`, :mod:`crba`, :mod:`aba`) run below a root
body that moves (their ``*_pass`` functions), plus the root's own 6-DoF terms (Featherstone 2008,
sections 9.3 and 9.4; the ABA inverts the base's 6x6 articulated inertia by a symbolic Cholesky
factorisation).  Gravity is the fictitious acceleration ``-R^T g`` of the base.  The quaternion
is used as given (as Pinocchio does); :class:`symctl.robots.floating.FloatingBaseRobot` refuses a
numeric one that is not unit.
"""

from __future__ import annotations

import casadi as ca

from . import spatial as sp
from .aba import _from_params, aba_accelerations, aba_passes
from .crba import crba_pass
from .kinematics import homogeneous
from .rnea import rnea_pass

__all__ = ["quat_to_rotation", "rnea_floating", "crba_floating", "aba_floating", "world_poses_floating",
           "frame_pose_floating", "frame_jacobian_floating", "com_floating", "com_jacobian_floating",
           "integrate_floating", "kinetic_energy_floating", "potential_energy_floating", "homogeneous"]


def quat_to_rotation(quat) -> ca.SX:
    """R of a unit quaternion (x, y, z, w)."""
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        ca.horzcat(2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        ca.horzcat(2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def _split(tree, q):
    return q[0:3], quat_to_rotation(q[3:7]), q[7:7 + tree.n]


def _inertia_matrix(I) -> ca.SX:
    """6x6 (linear, angular) matrix of dynamic parameters (m, h, Ibar): [[m 1, -[h]], [[h], Ibar]]."""
    m, h, Ibar = I
    H = sp.skew(h)
    return ca.vertcat(ca.horzcat(m * ca.SX.eye(3), -H), ca.horzcat(H, Ibar))


def _blocks_matrix(IA) -> ca.SX:
    A, B, D = IA
    return ca.vertcat(ca.horzcat(A, B), ca.horzcat(B.T, D))


def _spd_solve(A, b) -> ca.SX:
    """x = A^-1 b for a symmetric positive definite SX matrix by Cholesky (no pivoting needed)."""
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        s = A[j, j] - sum((L[j][k] * L[j][k] for k in range(j)), ca.SX(0))
        L[j][j] = ca.sqrt(s)
        for i in range(j + 1, n):
            L[i][j] = (A[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), ca.SX(0))) / L[j][j]
    y = [None] * n
    for i in range(n):
        y[i] = (b[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))) / L[i][i]
    x = [None] * n
    for i in range(n - 1, -1, -1):
        x[i] = (y[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))) / L[i][i]
    return ca.vertcat(*x)


def rnea_floating(tree, base, bodies, q, v, a, gravity, armature=None) -> ca.SX:
    """tau (n + 6) = (base wrench in the base frame, joint torques) for (q, v, a)."""
    _, R, qj = _split(tree, q)
    n = tree.n
    g0 = ca.mtimes(R.T, sp._dm(gravity))
    v0 = (v[0:3], v[3:6])
    a0 = (a[0:3] - g0, a[3:6])
    tau, f_children = rnea_pass(tree, bodies, qj, v[6:6 + n], a[6:6 + n], v0, a0, armature)
    f0 = sp.add(sp.add(sp.inertia_apply(base, a0), sp.cross_force(v0, sp.inertia_apply(base, v0))), f_children)
    return ca.vertcat(f0[0], f0[1], *tau)


def crba_floating(tree, base, bodies, q, armature=None) -> ca.SX:
    """M (n + 6, n + 6): [[composite inertia of the whole robot in the base frame, F^T], [F, M_j]]."""
    n = tree.n
    Mj, F_root, Ic_root = crba_pass(tree, bodies, q[7:7 + n], armature)
    M = ca.SX(n + 6, n + 6)
    M[6:, 6:] = Mj
    M[0:6, 0:6] = _inertia_matrix(sp.inertia_add(base, Ic_root))
    for i in range(n):
        col = ca.vertcat(F_root[i][0], F_root[i][1])
        M[0:6, 6 + i] = col
        M[6 + i, 0:6] = col.T
    return M


def aba_floating(tree, base, bodies, q, v, tau, gravity, armature=None) -> ca.SX:
    """a (n + 6): the base's spatial acceleration in its frame, then the joint accelerations."""
    _, R, qj = _split(tree, q)
    n = tree.n
    g0 = ca.mtimes(R.T, sp._dm(gravity))
    v0 = (v[0:3], v[3:6])
    st = aba_passes(tree, bodies, qj, v[6:6 + n], tau[6:6 + n], v0, armature)
    IA0 = tuple(b + r for b, r in zip(_from_params(base), st["IA_root"]))
    p0 = sp.add(sp.cross_force(v0, sp.inertia_apply(base, v0)), st["pA_root"])
    rhs = ca.vertcat(tau[0:3] - p0[0], tau[3:6] - p0[1])
    a0r = _spd_solve(_blocks_matrix(IA0), rhs)  # the base acceleration relative to free fall
    ddq = aba_accelerations(tree, st, (a0r[0:3], a0r[3:6]))
    return ca.vertcat(a0r[0:3] + g0, a0r[3:6], *ddq)


def world_poses_floating(tree, q):
    """World pose (R, p) of the base and of every joint frame."""
    p0, R0, qj = _split(tree, q)
    base = (R0, p0)
    poses = []
    for i, joint in enumerate(tree.joints):
        X = sp.joint_pose(joint, qj[i])
        poses.append(sp.compose(base if joint.parent < 0 else poses[joint.parent], X))
    return base, poses


def frame_pose_floating(tree, q, frame, world=None):
    base, poses = world if world is not None else world_poses_floating(tree, q)
    local = (sp._dm(frame.R), sp._dm(frame.p))
    return sp.compose(base if frame.parent < 0 else poses[frame.parent], local)


def frame_jacobian_floating(tree, q, frame) -> ca.SX:
    """6 x (n + 6) LOCAL_WORLD_ALIGNED Jacobian: base columns [[R0, -[p_f - p0] R0], [0, R0]],
    then the joint columns of the fixed-base Jacobian (world axes)."""
    base, poses = world_poses_floating(tree, q)
    R0, p0 = base
    _, pf = frame_pose_floating(tree, q, frame, (base, poses))
    J = ca.SX(6, tree.n + 6)
    J[0:3, 0:3] = R0
    J[0:3, 3:6] = -ca.mtimes(sp.skew(pf - p0), R0)
    J[3:6, 3:6] = R0
    j = frame.parent
    while j >= 0:
        R, p = poses[j]
        ax = ca.mtimes(R, sp._dm(tree.joints[j].axis))
        if tree.joints[j].kind == "revolute":
            J[0:3, 6 + j] = ca.cross(ax, pf - p)
            J[3:6, 6 + j] = ax
        else:
            J[0:3, 6 + j] = ax
        j = tree.joints[j].parent
    return J


def _first_moment(tree, base_body, bodies, base, poses):
    R0, p0 = base
    m0, h0, _ = base_body
    moment = m0 * p0 + ca.mtimes(R0, h0)
    mass = m0
    for (R, p), (m, h, _) in zip(poses, bodies):
        moment = moment + m * p + ca.mtimes(R, h)
        mass = mass + m
    return moment, mass


def com_floating(tree, base_body, bodies, q) -> ca.SX:
    moment, mass = _first_moment(tree, base_body, bodies, *world_poses_floating(tree, q))
    return moment / mass


def potential_energy_floating(tree, base_body, bodies, q, gravity) -> ca.SX:
    """V = -g . sum_i m_i c_i over the base and every body (world frame)."""
    moment, _ = _first_moment(tree, base_body, bodies, *world_poses_floating(tree, q))
    return -ca.dot(sp._dm(gravity), moment)


def kinetic_energy_floating(tree, base_body, bodies, q, v, armature=None) -> ca.SX:
    """T = sum_i 1/2 v_i' I_i v_i (+ the rotors'), the bodies' spatial velocities from the base's."""
    from .energy import kinetic_energy

    v0 = (v[0:3], v[3:6])
    f0 = sp.inertia_apply(base_body, v0)
    T0 = 0.5 * (ca.dot(v0[0], f0[0]) + ca.dot(v0[1], f0[1]))
    return T0 + kinetic_energy(tree, bodies, q[7:7 + tree.n], v[6:6 + tree.n], armature, v_root=v0)


def com_jacobian_floating(tree, base_body, bodies, q) -> ca.SX:
    """3 x (n + 6): d com / d(v dt).  The base moves along the tangent direction
    ``p + R0 d_lin, R0 (I + [d_ang]x)``, exact to first order, so the Jacobian at d = 0 is exact."""
    n = tree.n
    d = ca.SX.sym("d", n + 6)
    p0, R0, qj = _split(tree, q)
    Rd = ca.mtimes(R0, ca.SX.eye(3) + sp.skew(d[3:6]))
    base = (Rd, p0 + ca.mtimes(R0, d[0:3]))
    poses = []
    for i, joint in enumerate(tree.joints):
        X = sp.joint_pose(joint, qj[i] + d[6 + i])
        poses.append(sp.compose(base if joint.parent < 0 else poses[joint.parent], X))
    moment, mass = _first_moment(tree, base_body, bodies, base, poses)
    J = ca.jacobian(moment / mass, d)
    return ca.substitute(J, d, ca.SX.zeros(n + 6))


def _quat_mul(a, b):
    """Hamilton product of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a[0], a[1], a[2], a[3]
    bx, by, bz, bw = b[0], b[1], b[2], b[3]
    return ca.vertcat(aw * bx + ax * bw + ay * bz - az * by,
                      aw * by - ax * bz + ay * bw + az * bx,
                      aw * bz + ax * by - ay * bx + az * bw,
                      aw * bw - ax * bx - ay * by - az * bz)


def integrate_floating(tree, q, v, dt) -> ca.SX:
    """q (+) v dt: the base by SE(3)'s exponential of the body twist ``(v_b, w_b) dt`` (Pinocchio's
    ``integrate``), the joints by ``q_j + dq_j dt``.  Small angles use the series of sin / cos."""
    n = tree.n
    p0, R0, qj = _split(tree, q)
    vl, w = v[0:3] * dt, v[3:6] * dt
    th2 = ca.dot(w, w)
    th = ca.sqrt(th2)
    small = th2 < 1e-8
    # exp3 as a quaternion: (sin(th/2) w / th, cos(th/2))
    s_half = ca.if_else(small, 0.5 - th2 / 48.0, ca.sin(th / 2) / ca.if_else(small, 1.0, th))
    dq_rot = ca.vertcat(s_half * w, ca.cos(th / 2))
    quat = _quat_mul(q[3:7], dq_rot)
    # V = I + (1 - cos th)/th^2 [w] + (th - sin th)/th^3 [w]^2 (left Jacobian of SO(3))
    safe = ca.if_else(small, 1.0, th)
    c1 = ca.if_else(small, 0.5 - th2 / 24.0, (1 - ca.cos(th)) / (safe * safe))
    c2 = ca.if_else(small, 1.0 / 6.0 - th2 / 120.0, (th - ca.sin(th)) / (safe * safe * safe))
    W = sp.skew(w)
    V = ca.SX.eye(3) + c1 * W + c2 * ca.mtimes(W, W)
    p = p0 + ca.mtimes(R0, ca.mtimes(V, vl))
    return ca.vertcat(p, quat, qj + v[6:6 + n] * dt)
