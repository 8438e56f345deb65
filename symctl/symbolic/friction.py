"""Joint friction model F(dq) from the URDF ``<dynamics damping friction>`` values.

``F_i = damping_i * dq_i + friction_i * sgn(dq_i)``.  ``sgn`` is the exact sign (0 at rest) by
default; ``smooth=eps`` replaces it by ``tanh(dq / eps)``, which is differentiable and therefore
better suited to gradient-based solvers and stiff integrators.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["friction_torque"]


def friction_torque(tree, dq, smooth: float | None = None) -> ca.SX:
    terms = []
    for i, j in enumerate(tree.joints):
        t = ca.SX(0)
        if j.damping != 0.0:
            t = t + j.damping * dq[i]
        if j.friction != 0.0:
            sgn = ca.sign(dq[i]) if smooth is None else ca.tanh(dq[i] / smooth)
            t = t + j.friction * sgn
        terms.append(t)
    return ca.vertcat(*terms)


def _check_smooth(smooth):
    from symctl.errors import InputError

    if smooth is not None and not (np.isfinite(smooth) and smooth > 0):
        raise InputError("smooth", smooth, "a positive velocity scale (rad/s or m/s) or None")
