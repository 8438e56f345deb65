"""Forward kinematics and frame Jacobians on CasADi SX.

Jacobian convention: ``LOCAL_WORLD_ALIGNED`` in Pinocchio's terms.  Column ``j`` maps
``dq[j]`` to the (linear velocity of the frame *origin*, angular velocity) of the frame, both
expressed in the base (world) axes; rows are ordered (vx, vy, vz, wx, wy, wz).
"""

from __future__ import annotations

import casadi as ca

from . import spatial as sp

__all__ = ["joint_world_poses", "frame_pose", "frame_jacobian", "frame_classical_acceleration", "homogeneous"]


def joint_world_poses(tree, q):
    """World pose (R, p) of every joint frame."""
    poses = []
    for i, joint in enumerate(tree.joints):
        X = sp.joint_pose(joint, q[i])
        poses.append(X if joint.parent < 0 else sp.compose(poses[joint.parent], X))
    return poses


def frame_pose(tree, q, frame, world=None):
    """World pose (R, p) of an operational frame."""
    world = world if world is not None else joint_world_poses(tree, q)
    local = (sp._dm(frame.R), sp._dm(frame.p))
    if frame.parent < 0:
        return local
    return sp.compose(world[frame.parent], local)


def homogeneous(pose) -> ca.SX:
    """4x4 homogeneous matrix of a pose."""
    R, p = pose
    bottom = ca.SX(1, 4)
    bottom[0, 3] = 1
    return ca.vertcat(ca.horzcat(R, p), bottom)


def _ancestors(tree, i):
    out = []
    while i >= 0:
        out.append(i)
        i = tree.joints[i].parent
    return out


def frame_jacobian(tree, q, frame):
    """6 x n LOCAL_WORLD_ALIGNED Jacobian of ``frame``."""
    world = joint_world_poses(tree, q)
    _, pf = frame_pose(tree, q, frame, world)
    J = ca.SX(6, tree.n)
    for j in _ancestors(tree, frame.parent):
        R, p = world[j]
        a = ca.mtimes(R, sp._dm(tree.joints[j].axis))
        if tree.joints[j].kind == "revolute":
            J[0:3, j] = ca.cross(a, pf - p)
            J[3:6, j] = a
        else:
            J[0:3, j] = a
    return J


def frame_classical_acceleration(tree, q, dq, ddq, frame):
    """(linear, angular) classical acceleration (6,) of ``frame``'s origin, world axes.

    ``d/dt (J(q) dq) = J ddq + (dJ/dt) dq`` with ``dJ/dt dq`` the directional derivative of
    ``J dq`` along ``dq`` (AD): the second time derivative of the origin's world position and the
    time derivative of the angular velocity (Pinocchio's ``getFrameClassicalAcceleration`` in
    LOCAL_WORLD_ALIGNED).  At ``ddq = 0`` it is the drift term of task-space control.
    """
    J = frame_jacobian(tree, q, frame)
    return ca.mtimes(J, ddq) + ca.jtimes(ca.mtimes(J, dq), q, dq)
