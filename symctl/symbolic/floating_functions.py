"""The CasADi functions of a floating-base robot (free-flying root body above a fixed-base tree),
generated from the same :data:`~symctl.symbolic.function_table.FUNCTIONS` table as the
fixed-base ones.

Configuration ``q = (p, quat (x, y, z, w), q_j)`` (nq = n + 7), velocity ``v`` and acceleration
``a`` in the base frame (nv = n + 6), as Pinocchio's ``JointModelFreeFlyer``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symctl.errors import InputError

from . import floating as fl
from . import spatial as sp
from .checked import CheckedFunction
from .function_table import FLOATING_NAMES, spec_of
from .functions import FunctionFamily

__all__ = ["FloatingFunctions"]


class FloatingFunctions(FunctionFamily):
    """``function(name)`` for each floating-base function of the table, ``fk`` / ``jacobian`` of
    a frame and ``integrate``; ``checks`` maps an input name to its domain check (the quaternion)."""

    _in_names = FLOATING_NAMES

    def __init__(self, tree, base_inertia, bodies, armature, gravity, ee, checks=None):
        self.tree = tree
        self.base = sp.as_sx_inertia(base_inertia)
        self.bodies = list(bodies)
        self.armature = np.asarray(armature, dtype=float)
        self.gravity = np.asarray(gravity, dtype=float)
        self._ee = ee
        self._checks = dict(checks or {})
        self._cache = {}
        self.nq, self.nv = tree.n + 7, tree.n + 6
        self.q = ca.SX.sym("q", self.nq)
        self.dq = ca.SX.sym("v", self.nv)
        self.ddq = ca.SX.sym("a", self.nv)
        self.tau = ca.SX.sym("tau", self.nv)

    def function(self, name: str, parametric: bool = False) -> CheckedFunction:
        """The checked ``casadi.Function`` of ``name`` (inputs named ``q, v, a, tau``)."""
        spec = spec_of(name)
        if spec.floating is None:
            raise InputError("function", name, "a function a floating-base robot offers")
        if parametric:
            raise InputError("parametric", parametric, "False: floating-base functions are nominal")

        def make():
            ins, in_names = self._symbols(spec.inputs)
            out = spec.floating(self, self.bodies)
            outs = list(out) if isinstance(out, tuple) else [out]
            return self._checked(name, ins, in_names, outs, [FLOATING_NAMES.get(o, o) for o in spec.outputs])
        return self._cached((name, False), make)

    def fk(self, frame=None):
        """``q -> T`` (4 x 4) world pose of ``frame`` (default: the end-effector)."""
        return self._frame_function("fk", frame, ("q",),
                                    lambda fr: fl.homogeneous(fl.frame_pose_floating(self.tree, self.q, fr)), "T")

    def jacobian(self, frame=None):
        """``q -> J`` (6 x nv), LOCAL_WORLD_ALIGNED (linear velocity of the origin, angular)."""
        return self._frame_function("jacobian", frame, ("q",),
                                    lambda fr: fl.frame_jacobian_floating(self.tree, self.q, fr), "J")

    def integrate(self):
        """``(q, v, dt) -> q (+) v dt`` (SE(3) exponential for the base, Euler for the joints)."""
        dt = ca.SX.sym("dt")
        return self._cached(("integrate",), lambda: self._checked(
            "integrate", [self.q, self.dq, dt], ["q", "v", "dt"],
            [fl.integrate_floating(self.tree, self.q, self.dq, dt)], ["q_next"]))
