"""Articulated body algorithm (Featherstone 2008, Table 7.1) on CasADi SX.

``ddq = M(q)^-1 (tau - C(q, dq) dq - G(q))`` in O(n), equal to ``pinocchio.aba`` (armature
included in the joint-space inertia, no friction).  Articulated inertias are general symmetric
6x6 blocks, stored as three 3x3 blocks ``[[A, B], [B^T, D]]`` in (linear, angular) order.
"""

from __future__ import annotations

import casadi as ca

from . import spatial as sp

__all__ = ["aba", "aba_accelerations", "aba_passes"]


def _from_params(I):
    """10-parameter inertia -> 6x6 blocks (A, B, D): f = A v + B w, n = B^T v + D w."""
    m, h, Ibar = I
    H = sp.skew(h)
    return m * ca.SX.eye(3), -H, Ibar  # f = m v - h x w = m v + [h]^T... see inertia_apply


def _apply(IA, mo):
    A, B, D = IA
    v, w = mo
    return ca.mtimes(A, v) + ca.mtimes(B, w), ca.mtimes(B.T, v) + ca.mtimes(D, w)


def _sym(Mx):
    out = ca.SX(3, 3)
    for i in range(3):
        for j in range(i, 3):
            out[i, j] = Mx[i, j]
            out[j, i] = Mx[i, j]
    return out


def _to_parent(X, IA):
    """X^T IA X for the motion transform of pose X (child in parent): inertia in parent frame.

    Child motion from parent motion: v_c = R^T v - R^T [p] w, w_c = R^T w.
    """
    R, p = X
    A, B, D = IA
    P = sp.skew(p)
    # Rotate the blocks into parent axes (same origin): A' = R A R^T, B' = R B R^T, D' = R D R^T
    Ar = _sym(ca.mtimes(ca.mtimes(R, A), R.T))
    Br = ca.mtimes(ca.mtimes(R, B), R.T)
    Dr = _sym(ca.mtimes(ca.mtimes(R, D), R.T))
    # Shift the origin: with T = [[I, -P], [0, I]] (v_c' = v - P w), IA' = T^T IA_r T
    A2 = Ar
    B2 = Br - ca.mtimes(Ar, P)
    D2 = _sym(Dr + ca.mtimes(P, Br) - ca.mtimes(Br.T, P) - ca.mtimes(ca.mtimes(P, Ar), P))
    return A2, B2, D2


def _rank1_update(IA, U, Dinv):
    """IA - U U^T / D, U = (Uf, Un)."""
    A, B, D = IA
    Uf, Un = U
    return (
        _sym(A - ca.mtimes(Uf, Uf.T) * Dinv),
        B - ca.mtimes(Uf, Un.T) * Dinv,
        _sym(D - ca.mtimes(Un, Un.T) * Dinv),
    )


def aba(tree, bodies, q, dq, tau, gravity, armature=None):
    """Forward dynamics ddq = FD(q, dq, tau).

    Parameters are as in :func:`symctl.symbolic.rnea.rnea` with ``tau`` (n, 1) in place of ``ddq``.
    """
    zero = ca.SX(3, 1)
    st = aba_passes(tree, bodies, q, dq, tau, (zero, zero), armature)
    return ca.vertcat(*aba_accelerations(tree, st, (-sp._dm(gravity), zero)))


def aba_passes(tree, bodies, q, dq, tau, v_root, armature=None):
    """Passes 1 and 2 below a root body moving with ``v_root``: per-joint quantities and the
    articulated inertia / bias force the root's children add to the root (its frame), which a
    floating base adds to its own (:mod:`symctl.symbolic.floating`)."""
    n = tree.n
    zero = ca.SX(3, 1)
    poses = [sp.joint_pose(tree.joints[i], q[i]) for i in range(n)]
    v, c, IA, pA = [None] * n, [None] * n, [None] * n, [None] * n
    for i, joint in enumerate(tree.joints):
        S = sp.subspace(joint)
        vj = sp.scale_motion(S, dq[i])
        vp = v_root if joint.parent < 0 else v[joint.parent]
        v[i] = sp.add(sp.motion_to_child(poses[i], vp), vj)
        c[i] = sp.cross_motion(v[i], vj)
        IA[i] = _from_params(bodies[i])
        pA[i] = sp.cross_force(v[i], sp.inertia_apply(bodies[i], v[i]))
    U, Dinv, u = [None] * n, [None] * n, [None] * n
    IA_root = (ca.SX(3, 3), ca.SX(3, 3), ca.SX(3, 3))
    pA_root = (zero, zero)
    for i in range(n - 1, -1, -1):
        joint = tree.joints[i]
        S = sp.subspace(joint)
        U[i] = _apply(IA[i], S)
        Di = sp.project(joint, U[i])
        if armature is not None and armature[i] != 0.0:
            Di = Di + armature[i]
        Dinv[i] = 1.0 / Di
        u[i] = tau[i] - sp.project(joint, pA[i])
        Ia = _rank1_update(IA[i], U[i], Dinv[i])
        Ic = _apply(Ia, c[i])
        pa = (
            pA[i][0] + Ic[0] + U[i][0] * (u[i] * Dinv[i]),
            pA[i][1] + Ic[1] + U[i][1] * (u[i] * Dinv[i]),
        )
        T = _to_parent(poses[i], Ia)
        pp = sp.force_to_parent(poses[i], pa)
        if joint.parent >= 0:
            par = joint.parent
            IA[par] = tuple(IA[par][k] + T[k] for k in range(3))
            pA[par] = sp.add(pA[par], pp)
        else:
            IA_root = tuple(IA_root[k] + T[k] for k in range(3))
            pA_root = sp.add(pA_root, pp)
    return {"poses": poses, "c": c, "U": U, "Dinv": Dinv, "u": u, "IA_root": IA_root, "pA_root": pA_root}


def aba_accelerations(tree, st, a_root):
    """Pass 3: joint accelerations below a root accelerating with ``a_root`` (its frame,
    fictitious gravity included)."""
    n = tree.n
    a = [None] * n
    ddq = [None] * n
    poses, c, U, Dinv, u = st["poses"], st["c"], st["U"], st["Dinv"], st["u"]
    for i, joint in enumerate(tree.joints):
        ap = a_root if joint.parent < 0 else a[joint.parent]
        ai = sp.add(sp.motion_to_child(poses[i], ap), c[i])
        ddq[i] = (u[i] - (ca.dot(U[i][0], ai[0]) + ca.dot(U[i][1], ai[1]))) * Dinv[i]
        a[i] = sp.add(ai, sp.scale_motion(sp.subspace(joint), ddq[i]))
    return ddq
