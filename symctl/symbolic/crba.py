"""Composite rigid body algorithm (Featherstone 2008, Table 6.2) on CasADi SX.

Returns the joint-space inertia matrix ``M(q)`` (armature on the diagonal), equal to
``pinocchio.crba``.  Composite inertias are propagated as 10 dynamic parameters rather than
6x6 matrices, and each off-diagonal entry is computed once and mirrored, so ``M`` is exactly
symmetric by construction.
"""

from __future__ import annotations

import casadi as ca

from . import spatial as sp

__all__ = ["crba", "crba_pass"]


def crba(tree, bodies, q, armature=None):
    """Joint-space inertia matrix.

    Parameters
    ----------
    tree : KinematicTree
    bodies : list of (m, h, Ibar)
    q : SX (n, 1)
    armature : array-like (n,), optional

    Returns
    -------
    SX (n, n)
    """
    return crba_pass(tree, bodies, q, armature)[0]


def crba_pass(tree, bodies, q, armature=None):
    """(M (n, n), the force column of each joint in the root frame (a list of (f, n)), the
    composite inertia of the root's children in the root frame): the floating base's blocks
    (:mod:`symctl.symbolic.floating`)."""
    n = tree.n
    poses = [sp.joint_pose(tree.joints[i], q[i]) for i in range(n)]
    Ic = list(bodies)
    M = ca.SX(n, n)
    F_root = [None] * n
    Ic_root = (ca.SX(0), ca.SX(3, 1), ca.SX(3, 3))
    for i in range(n - 1, -1, -1):
        joint = tree.joints[i]
        F = sp.inertia_apply(Ic[i], sp.subspace(joint))
        mii = sp.project(joint, F)
        if armature is not None and armature[i] != 0.0:
            mii = mii + armature[i]
        M[i, i] = mii
        j = i
        while tree.joints[j].parent >= 0:
            F = sp.force_to_parent(poses[j], F)
            j = tree.joints[j].parent
            mij = sp.project(tree.joints[j], F)
            M[i, j] = mij
            M[j, i] = mij
        F_root[i] = sp.force_to_parent(poses[j], F)
        if joint.parent >= 0:
            Ic[joint.parent] = sp.inertia_add(Ic[joint.parent], sp.inertia_to_parent(poses[i], Ic[i]))
        else:
            Ic_root = sp.inertia_add(Ic_root, sp.inertia_to_parent(poses[i], Ic[i]))
    return M, F_root, Ic_root
