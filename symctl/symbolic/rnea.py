"""Recursive Newton-Euler algorithm (Featherstone 2008, Table 5.1) on CasADi SX.

``tau = M(q) ddq + C(q, dq) dq + G(q)`` with ``M`` including the armature, exactly as
``pinocchio.rnea``.  Friction is *not* included (Pinocchio's rnea has none either);
see :mod:`symctl.symbolic.friction`.
"""

from __future__ import annotations

import casadi as ca

from . import spatial as sp

__all__ = ["rnea"]


def rnea(tree, bodies, q, dq, ddq, gravity, armature=None):
    """Inverse dynamics.

    Parameters
    ----------
    tree : KinematicTree
    bodies : list of (m, h, Ibar)
        Spatial inertias per joint (numeric SX constants or symbolic).
    q, dq, ddq : SX (n, 1)
    gravity : array-like (3,)
        Gravity in the base frame (m/s^2).
    armature : array-like (n,), optional
        Rotor inertias added to the diagonal of M.

    Returns
    -------
    SX (n, 1)
    """
    n = tree.n
    poses = [sp.joint_pose(tree.joints[i], q[i]) for i in range(n)]
    v = [None] * n
    a = [None] * n
    f = [None] * n
    zero = ca.SX(3, 1)
    # Gravity enters as a fictitious upward acceleration of the base (a_0 = -g).
    a0 = (-sp._dm(gravity), zero)
    for i, joint in enumerate(tree.joints):
        S = sp.subspace(joint)
        X = poses[i]
        vj = sp.scale_motion(S, dq[i])
        if joint.parent < 0:
            vp, ap = (zero, zero), a0
        else:
            vp, ap = v[joint.parent], a[joint.parent]
        v[i] = sp.add(sp.motion_to_child(X, vp), vj)
        a[i] = sp.add(
            sp.add(sp.motion_to_child(X, ap), sp.scale_motion(S, ddq[i])),
            sp.cross_motion(v[i], vj),
        )
        Iv = sp.inertia_apply(bodies[i], v[i])
        f[i] = sp.add(sp.inertia_apply(bodies[i], a[i]), sp.cross_force(v[i], Iv))
    tau = [None] * n
    for i in range(n - 1, -1, -1):
        joint = tree.joints[i]
        tau[i] = sp.project(joint, f[i])
        if armature is not None and armature[i] != 0.0:
            tau[i] = tau[i] + armature[i] * ddq[i]
        if joint.parent >= 0:
            f[joint.parent] = sp.add(f[joint.parent], sp.force_to_parent(poses[i], f[i]))
    return ca.vertcat(*tau)
