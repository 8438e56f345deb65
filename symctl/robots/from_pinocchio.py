"""Convert a parsed ``pinocchio.Model`` into a :class:`~symctl.robots.tree.KinematicTree`.

Pinocchio is our URDF parser: it resolves fixed joints (merging their links' inertias into the
moving body), composes placements and reads limits, damping and friction.  We copy the result
into plain numpy dataclasses so that the symbolic algorithms never depend on Pinocchio.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from symctl.errors import UnsupportedJointError

from .tree import BodyInertia, Frame, Joint, KinematicTree, snap

__all__ = ["tree_from_pinocchio", "pin_inertia", "to_pin_q"]

_AXES = {"X": np.array([1.0, 0, 0]), "Y": np.array([0, 1.0, 0]), "Z": np.array([0, 0, 1.0])}


def _joint_kind(jmodel, name: str, model=None):
    """Return (kind, axis, continuous) for a Pinocchio 1-DoF joint model, or raise.

    One mechanism for every variant (revolute / prismatic / unbounded, aligned / unaligned): the
    kind and the axis come from the joint's motion subspace S = [v; w] (6 x 1) evaluated at the
    neutral configuration (revolute: v = 0, axis = w; prismatic: w = 0, axis = v), "continuous"
    from nq = 2 (Pinocchio's unbounded joints store cos / sin).  (The Python bindings of some
    variants, e.g. JointModelRevoluteUnboundedUnaligned, expose no ``axis``.)
    """
    short = jmodel.shortname()
    unsupported = UnsupportedJointError(
        f"joint '{name}'", f"Pinocchio joint model {short} is not supported, expected a "
        "revolute, continuous or prismatic joint")
    if jmodel.nv != 1 or jmodel.nq not in (1, 2):
        raise unsupported
    data = jmodel.createData()
    nq_total = (model.nq if model is not None else jmodel.idx_q + jmodel.nq)
    q = np.zeros(nq_total)
    if jmodel.nq == 2:
        q[jmodel.idx_q] = 1.0  # (cos 0, sin 0)
    jmodel.calc(data, q)
    S = np.asarray(data.S, dtype=float).reshape(6)
    v, w = S[:3], S[3:]
    nv_, nw_ = np.linalg.norm(v), np.linalg.norm(w)
    if nw_ > 1e-12 and nv_ <= 1e-12 * nw_:
        return "revolute", w / nw_, jmodel.nq == 2
    if nv_ > 1e-12 and nw_ <= 1e-12 * nv_ and jmodel.nq == 1:
        return "prismatic", v / nv_, False
    raise unsupported


def pin_inertia(b: BodyInertia) -> "pin.Inertia":
    """Pinocchio inertia with the same dynamic parameters as ``b``."""
    I = b.ibar
    return pin.Inertia.FromDynamicParameters(
        np.array([b.mass, *b.h, I[0, 0], I[0, 1], I[1, 1], I[0, 2], I[1, 2], I[2, 2]])
    )


def _body(inertia: "pin.Inertia") -> BodyInertia:
    d = np.asarray(inertia.toDynamicParameters(), dtype=float)
    ibar = np.array([[d[4], d[5], d[7]], [d[5], d[6], d[8]], [d[7], d[8], d[9]]])
    return BodyInertia(float(d[0]), d[1:4].copy(), ibar)


def tree_from_pinocchio(model: "pin.Model", name: str) -> KinematicTree:
    """Copy kinematics, inertias, limits, damping and friction out of a Pinocchio model.

    Joint ``k`` of the tree is Pinocchio joint ``k + 1`` (index 0 is the universe).  Its DoF
    index equals Pinocchio's ``idx_v``.
    """
    joints = []
    inertias = []
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        jname = model.names[jid]
        kind, axis, continuous = _joint_kind(jm, jname, model)
        if jm.idx_v != jid - 1:
            raise UnsupportedJointError(
                f"joint '{jname}'", f"velocity index {jm.idx_v} != {jid - 1}; expected one DoF per joint"
            )
        M = model.jointPlacements[jid]
        iv, iq = jm.idx_v, jm.idx_q
        joints.append(
            Joint(
                name=jname,
                kind=kind,
                axis=snap(axis / np.linalg.norm(axis)),
                parent=int(model.parents[jid]) - 1,
                placement_R=snap(M.rotation),
                placement_p=snap(M.translation),
                continuous=continuous,
                lower=-np.inf if continuous else float(model.lowerPositionLimit[iq]),
                upper=np.inf if continuous else float(model.upperPositionLimit[iq]),
                # 0 = "not given" in many URDFs (urdf_check warns): unlimited, not "clip to 0"
                velocity_limit=float(model.velocityLimit[iv]) or np.inf,
                effort_limit=float(model.effortLimit[iv]) or np.inf,
                damping=float(model.damping[iv]),
                friction=float(model.friction[iv]),
            )
        )
        inertias.append(_body(model.inertias[jid]))
    frames = []
    for fr in model.frames:
        if fr.parentJoint == 0 and fr.name == "universe":
            continue
        M = fr.placement
        frames.append(Frame(fr.name, int(fr.parentJoint) - 1, snap(M.rotation), snap(M.translation)))
    return KinematicTree(
        name=name,
        joints=tuple(joints),
        inertias=tuple(inertias),
        frames=tuple(frames),
        gravity=np.array(model.gravity.linear, dtype=float),
        armature=np.array(model.armature, dtype=float),
    )


def to_pin_q(model: "pin.Model", q) -> np.ndarray:
    """Map our one-angle-per-DoF vector to Pinocchio's configuration (cos, sin for continuous)."""
    q = np.asarray(q, dtype=float).reshape(-1)
    out = np.zeros(model.nq)
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        if jm.nq == 2:
            out[jm.idx_q] = np.cos(q[jm.idx_v])
            out[jm.idx_q + 1] = np.sin(q[jm.idx_v])
        else:
            out[jm.idx_q] = q[jm.idx_v]
    return out
