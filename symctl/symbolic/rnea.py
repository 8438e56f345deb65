"""Recursive Newton-Euler algorithm (Featherstone 2008, Table 5.1) on CasADi SX.

``tau = M(q) ddq + C(q, dq) dq + G(q)`` with ``M`` including the armature, exactly as
``pinocchio.rnea``.  Friction is *not* included (Pinocchio's rnea has none either);
see :mod:`symctl.symbolic.friction`.
"""

from __future__ import annotations

import casadi as ca

from . import spatial as sp

__all__ = ["rnea", "rnea_pass"]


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
    zero = ca.SX(3, 1)
    # Gravity enters as a fictitious upward acceleration of the base (a_0 = -g).
    tau, _ = rnea_pass(tree, bodies, q, dq, ddq, (zero, zero), (-sp._dm(gravity), zero), armature)
    return ca.vertcat(*tau)


def rnea_pass(tree, bodies, q, dq, ddq, v_root, a_root, armature=None):
    """The recursion below a root body moving with (v_root, a_root) (its own frame; a_root
    includes the fictitious gravity acceleration).  Returns (joint torques, the root's children's
    forces summed in the root frame): a fixed base ignores the latter, a floating base adds them
    to its own (:mod:`symctl.symbolic.floating`)."""
    n = tree.n
    poses = [sp.joint_pose(tree.joints[i], q[i]) for i in range(n)]
    v = [None] * n
    a = [None] * n
    f = [None] * n
    zero = ca.SX(3, 1)
    for i, joint in enumerate(tree.joints):
        S = sp.subspace(joint)
        X = poses[i]
        vj = sp.scale_motion(S, dq[i])
        if joint.parent < 0:
            vp, ap = v_root, a_root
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
    f_root = (zero, zero)
    for i in range(n - 1, -1, -1):
        joint = tree.joints[i]
        tau[i] = sp.project(joint, f[i])
        if armature is not None and armature[i] != 0.0:
            tau[i] = tau[i] + armature[i] * ddq[i]
        if joint.parent >= 0:
            f[joint.parent] = sp.add(f[joint.parent], sp.force_to_parent(poses[i], f[i]))
        else:
            f_root = sp.add(f_root, sp.force_to_parent(poses[i], f[i]))
    return tau, f_root
