"""Floating-base robots: the fixed-base tree below a free-flying root body (legged robots,
humanoids), ``load_robot(..., floating_base=True)``.

Configuration ``q = (p, quat (x, y, z, w), q_j)`` (nq = n + 7), velocity ``v = (v_b, w_b, dq_j)``
in the base frame (nv = n + 6), as Pinocchio's ``JointModelFreeFlyer`` (see
:mod:`symctl.symbolic.floating` and docs/conventions.md).  Every function is a checked
``casadi.Function``; a numeric configuration whose quaternion is not unit (beyond 1e-6) is refused
with an :class:`~symctl.errors.InputError` (normalise it first: the graphs use the quaternion as
given, as Pinocchio does).  The simulator is fixed-base: ``simulate`` refuses these robots.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from symctl.errors import InertiaError, InputError
from symctl.symbolic.floating_functions import FloatingFunctions
from symctl.symbolic.function_table import FUNCTIONS
from symctl.validate import real_array

from .model import FrameFunctions, install_functions

__all__ = ["FloatingBaseRobot", "QUATERNION_TOL"]

#: |norm(quat) - 1| above which a numeric configuration is refused
QUATERNION_TOL = 1e-6


class FloatingBaseRobot(FrameFunctions):
    """A robot whose root body floats (6 unactuated DoF), built on a fixed-base :class:`Robot`
    (a :class:`~symctl.robots.model.RobotModel`).

    Attributes
    ----------
    name, urdf_path, n (actuated joints), nq = n + 7, nv = n + 6, joint_names, tree, base_inertia
    mass_matrix, rnea, gravity, nle, forward_dynamics, com, com_jacobian, kinetic_energy, potential_energy
        ``casadi.Function`` objects generated from the entries of
        :data:`~symctl.symbolic.function_table.FUNCTIONS` a floating base has (inputs named
        ``q, v, a, tau``; see the module docstring for the conventions).
    fk, jacobian, integrate
        The end-effector's pose and Jacobian (``fk_frame`` / ``jacobian_frame`` for another
        frame), the configuration update.
    functions
        The :class:`~symctl.symbolic.floating_functions.FloatingFunctions` they come from.
    fixed_base
        The same robot with its root welded to the world (the manipulator functions).
    pin_model
        Pinocchio's model with a ``JointModelFreeFlyer`` root (numeric reference).
    """

    def __init__(self, fixed_base, pin_model, base_inertia):
        self.fixed_base = fixed_base
        self.name = fixed_base.name
        self.urdf_path = fixed_base.urdf_path
        self.tree = fixed_base.tree
        self.n = fixed_base.nq
        self.nq, self.nv = self.n + 7, self.n + 6
        self.joint_names = list(fixed_base.joint_names)
        self.ee_frame = fixed_base.ee_frame
        self.pin_model = pin_model
        self.base_inertia = base_inertia
        self.gravity_vector = fixed_base.gravity_vector
        self.armature = fixed_base.armature
        self.functions = FloatingFunctions(self.tree, base_inertia, fixed_base.functions.bodies(False),
                                           self.armature, self.gravity_vector, self.tree.frame(self.ee_frame),
                                           {"q": self._check_quaternion})

    def __repr__(self):
        return f"FloatingBaseRobot({self.name!r}, n={self.n}, nq={self.nq}, nv={self.nv}, total_mass={self.total_mass:.4g} kg)"

    @property
    def total_mass(self) -> float:
        return float(self.base_inertia.mass + self.fixed_base.total_mass)

    def neutral(self) -> np.ndarray:
        """The configuration at the origin, identity orientation, joints at 0."""
        q = np.zeros(self.nq)
        q[6] = 1.0
        return q

    def _check_quaternion(self, field, q):
        norm = np.linalg.norm(q[3:7], axis=0)
        bad = np.flatnonzero(np.abs(norm - 1.0) > QUATERNION_TOL)
        if bad.size:
            raise InputError(f"{field} base quaternion (x, y, z, w)", float(norm[bad[0]]),
                             f"a unit quaternion (|quat| = 1 within {QUATERNION_TOL:g}; normalise it)")

    floating_base = True
    """The root floats (fixed-base-only tools refuse it by this, :func:`symctl.validate.refuse_floating_base`)."""

    singular_reason: str | None = None
    """Why forward dynamics is refused (the free-flyer's mass matrix is singular everywhere, found
    at load), else None."""

    def _table_function(self, spec):
        if spec.regular:
            if self.singular_reason is not None:
                raise InertiaError(self.singular_reason)
            self.fixed_base._regular()
        return self.functions.function(spec.name)

    @cached_property
    def integrate(self):
        """``(q, v, dt) -> q (+) v dt`` (SE(3) exponential for the base, Euler for the joints)."""
        return self.functions.integrate()

    def pin_q(self, q) -> np.ndarray:
        """Our configuration as Pinocchio's (continuous joints as cos, sin)."""
        q = real_array("q", q)
        if q.shape != (self.nq,):
            from symctl.errors import ShapeError

            raise ShapeError("q", q.shape, f"({self.nq},) = base position (3), quaternion (4), {self.n} joints")
        out = np.zeros(self.pin_model.nq)
        out[:7] = q[:7]
        for jid in range(2, self.pin_model.njoints):
            jm = self.pin_model.joints[jid]
            k = 7 + jm.idx_v - 6
            if jm.nq == 2:
                out[jm.idx_q], out[jm.idx_q + 1] = np.cos(q[k]), np.sin(q[k])
            else:
                out[jm.idx_q] = q[k]
        return out


install_functions(FloatingBaseRobot, [s for s in FUNCTIONS.values() if s.floating is not None],
                  FloatingBaseRobot._table_function)
