"""Centre of mass, its Jacobian, kinetic and potential energy on CasADi SX.

With body i's dynamic parameters ``(m_i, h_i = m_i c_i, Ibar_i)`` in its joint frame and the
joint frame's world pose ``(R_i, p_i)``, the body's first moment in the world is
``m_i p_i + R_i h_i``, so

    com(q) = sum_i (m_i p_i + R_i h_i) / sum_i m_i,
    V(q)   = -g . sum_i (m_i p_i + R_i h_i)          (zero at the base origin, as Pinocchio),
    T(q, dq) = sum_i 1/2 v_i' I_i v_i + 1/2 sum_j armature_j dq_j^2,

with ``v_i`` the spatial velocity of body i (the RNEA's forward recursion), so that the tests'
identity ``M = d^2 T / d dq^2`` compares two different algorithms (CRBA and this one).

The sums run over the moving bodies: what is welded to the fixed base neither moves nor changes
V's gradient.  ``com_jacobian`` is the AD Jacobian of ``com``.
"""

from __future__ import annotations

import casadi as ca

from . import spatial as sp
from .kinematics import joint_world_poses

__all__ = ["center_of_mass", "first_moment", "kinetic_energy", "potential_energy"]


def first_moment(tree, bodies, q):
    """(sum_i m_i c_i in world axes (3,), total moving mass)."""
    world = joint_world_poses(tree, q)
    moment = ca.SX(3, 1)
    mass = 0
    for (R, p), (m, h, _) in zip(world, bodies):
        moment = moment + m * p + ca.mtimes(R, h)
        mass = mass + m
    return moment, mass


def center_of_mass(tree, bodies, q) -> ca.SX:
    moment, mass = first_moment(tree, bodies, q)
    return moment / mass


def potential_energy(tree, bodies, q, gravity) -> ca.SX:
    moment, _ = first_moment(tree, bodies, q)
    return -ca.dot(sp._dm(gravity), moment)


def kinetic_energy(tree, bodies, q, dq, armature=None, v_root=None) -> ca.SX:
    """T of the bodies below a root moving with ``v_root`` (its frame; default: fixed)."""
    v = [None] * tree.n
    T = 0
    for i, joint in enumerate(tree.joints):
        vj = sp.scale_motion(sp.subspace(joint), dq[i])
        vp = v_root if joint.parent < 0 else v[joint.parent]
        if vp is None:
            v[i] = vj
        else:
            v[i] = sp.add(sp.motion_to_child(sp.joint_pose(joint, q[i]), vp), vj)
        f = sp.inertia_apply(bodies[i], v[i])
        T = T + 0.5 * (ca.dot(v[i][0], f[0]) + ca.dot(v[i][1], f[1]))
        if armature is not None and armature[i] != 0.0:
            T = T + 0.5 * armature[i] * dq[i] ** 2
    return T
