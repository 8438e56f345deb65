"""Why a floating-base robot's mass matrix is singular at every configuration, found at load.

A free-flying root adds six velocities.  When the root link carries no inertia along the motion of
a joint attached to it (a massless ``base_link``, the usual case for a manipulator's URDF), turning
the root one way and that joint the other moves no mass: the kinetic energy has a null direction and
``M(q)`` is singular everywhere, so forward dynamics is undefined.  The check evaluates Pinocchio's
CRBA (the numeric reference) at two seeded configurations and names the null direction.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["floating_singular_reason"]

#: eigenvalue ratio below which M counts as singular (as the fixed-base check)
_SINGULAR = 1e-12
#: |component| of the unit null vector that counts as taking part in it
_PART = 1e-6


def _random_configuration(model: "pin.Model", rng) -> np.ndarray:
    """A free-flyer configuration: origin, a random unit quaternion, joints uniform in +-pi
    (inside finite position limits)."""
    q = pin.neutral(model)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    for jm in model.joints[2:]:
        a, b = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        angle = rng.uniform(a if np.isfinite(a) else -np.pi, b if np.isfinite(b) else np.pi)
        if jm.nq == 2:
            q[jm.idx_q:jm.idx_q + 2] = np.cos(angle), np.sin(angle)
        else:
            q[jm.idx_q] = angle
    return q


def _null_vector(model: "pin.Model", seed: int) -> np.ndarray | None:
    """The smallest-eigenvalue eigenvector of M at the first of two seeded configurations, or None
    when M is regular at either."""
    rng = np.random.default_rng(seed)
    data = model.createData()
    first = None
    for _ in range(2):
        M = np.array(pin.crba(model, data, _random_configuration(model, rng)))
        M = np.triu(M) + np.triu(M, 1).T
        ev, V = np.linalg.eigh(M)
        if ev[0] > _SINGULAR * max(float(ev[-1]), 1e-300):
            return None
        first = V[:, 0] if first is None else first
    return first


def floating_singular_reason(model: "pin.Model", name: str, seed: int = 0) -> str | None:
    """A sentence saying why the free-flyer model's mass matrix is singular, or None if it is
    regular (``model``: Pinocchio's model with a ``JointModelFreeFlyer`` root)."""
    v = _null_vector(model, seed)
    if v is None:
        return None
    joints = [model.names[jid] for jid in range(2, model.njoints)
              if np.any(np.abs(v[model.joints[jid].idx_v:model.joints[jid].idx_v + model.joints[jid].nv]) > _PART)]
    mass = float(model.inertias[1].mass)
    if np.any(np.abs(v[:6]) > _PART) and joints:
        root_part = f"the free-flying root body (mass {mass:.4g} kg) has no inertia along the motion of joints {joints}"
        return (f"robot '{name}' with a floating base: the mass matrix is singular at every configuration; "
                f"{root_part}, so turning the root one way and those joints the other moves no mass and "
                "forward dynamics is undefined; give the root link an <inertial>, or load it with "
                "floating_base=False")
    what = f"joints {joints}" if joints else "the root's six velocities"
    return (f"robot '{name}' with a floating base: the mass matrix is singular at every configuration "
            f"(its null direction moves {what} and no mass), so forward dynamics is undefined; give those "
            "links an <inertial>")
