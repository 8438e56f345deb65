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

import casadi as ca
import numpy as np

from symctl.errors import InertiaError, InputError
from symctl.symbolic import floating as fl
from symctl.symbolic import spatial as sp
from symctl.symbolic.checked import CheckedFunction
from symctl.validate import real_array

__all__ = ["FloatingBaseRobot", "QUATERNION_TOL"]

#: |norm(quat) - 1| above which a numeric configuration is refused
QUATERNION_TOL = 1e-6
_OPTS = {"cse": True}


class FloatingBaseRobot:
    """A robot whose root body floats (6 unactuated DoF), built on a fixed-base :class:`Robot`.

    Attributes
    ----------
    name, urdf_path, n (actuated joints), nq = n + 7, nv = n + 6, joint_names, tree, base_inertia
    mass_matrix, rnea, gravity, nle, forward_dynamics, com, com_jacobian, kinetic_energy, potential_energy,
    integrate
        ``casadi.Function`` objects (see the module docstring for the conventions).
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
        self._bodies = fixed_base._fns.bodies(False)
        self._base = sp.as_sx_inertia(base_inertia)
        self.q = ca.SX.sym("q", self.nq)
        self.v = ca.SX.sym("v", self.nv)
        self.a = ca.SX.sym("a", self.nv)
        self.tau = ca.SX.sym("tau", self.nv)
        self._frames = {}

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

    # -- checked functions ---------------------------------------------------------------------
    def _check_quaternion(self, field, q):
        norm = np.linalg.norm(q[3:7], axis=0)
        bad = np.flatnonzero(np.abs(norm - 1.0) > QUATERNION_TOL)
        if bad.size:
            raise InputError(f"{field} base quaternion (x, y, z, w)", float(norm[bad[0]]),
                             f"a unit quaternion (|quat| = 1 within {QUATERNION_TOL:g}; normalise it)")

    def _function(self, name, inputs, outputs, in_names, out_names):
        f = ca.Function(name, inputs, [ca.densify(o) for o in outputs], in_names, out_names, _OPTS)
        return CheckedFunction(f, {"q": self._check_quaternion})

    @cached_property
    def mass_matrix(self):
        return self._function("mass_matrix", [self.q], [fl.crba_floating(self.tree, self._base, self._bodies, self.q,
                                                                         self.armature)], ["q"], ["M"])

    def _rnea(self, v, a):
        return fl.rnea_floating(self.tree, self._base, self._bodies, self.q, v, a, self.gravity_vector, self.armature)

    @cached_property
    def rnea(self):
        return self._function("rnea", [self.q, self.v, self.a], [self._rnea(self.v, self.a)], ["q", "v", "a"], ["tau"])

    @cached_property
    def gravity(self):
        z = ca.SX.zeros(self.nv)
        return self._function("gravity", [self.q], [self._rnea(z, z)], ["q"], ["G"])

    @cached_property
    def nle(self):
        return self._function("nle", [self.q, self.v], [self._rnea(self.v, ca.SX.zeros(self.nv))], ["q", "v"], ["h"])

    floating_base = True
    """The root floats (fixed-base-only tools refuse it by this, :func:`symctl.validate.refuse_floating_base`)."""

    singular_reason: str | None = None
    """Why forward dynamics is refused (the free-flyer's mass matrix is singular everywhere, found
    at load), else None."""

    @cached_property
    def forward_dynamics(self):
        if self.singular_reason is not None:
            raise InertiaError(self.singular_reason)
        self.fixed_base._regular()
        a = fl.aba_floating(self.tree, self._base, self._bodies, self.q, self.v, self.tau, self.gravity_vector,
                            self.armature)
        return self._function("forward_dynamics", [self.q, self.v, self.tau], [a], ["q", "v", "tau"], ["a"])

    @cached_property
    def com(self):
        return self._function("com", [self.q], [fl.com_floating(self.tree, self._base, self._bodies, self.q)],
                              ["q"], ["com"])

    @cached_property
    def com_jacobian(self):
        return self._function("com_jacobian", [self.q],
                              [fl.com_jacobian_floating(self.tree, self._base, self._bodies, self.q)], ["q"], ["J_com"])

    @cached_property
    def kinetic_energy(self):
        """``(q, v) -> T``: the base's and the bodies' kinetic energy plus the rotors' (armature)."""
        return self._function("kinetic_energy", [self.q, self.v], [fl.kinetic_energy_floating(
            self.tree, self._base, self._bodies, self.q, self.v, self.armature)], ["q", "v"], ["T"])

    @cached_property
    def potential_energy(self):
        """``q -> V = -g . sum_i m_i c_i`` (base included; zero at the world origin)."""
        return self._function("potential_energy", [self.q], [fl.potential_energy_floating(
            self.tree, self._base, self._bodies, self.q, self.gravity_vector)], ["q"], ["V"])

    @cached_property
    def integrate(self):
        """``(q, v, dt) -> q (+) v dt`` (SE(3) exponential for the base, Euler for the joints)."""
        dt = ca.SX.sym("dt")
        return self._function("integrate", [self.q, self.v, dt], [fl.integrate_floating(self.tree, self.q, self.v, dt)],
                              ["q", "v", "dt"], ["q_next"])

    def _frame(self, frame):
        return self.tree.frame(self.ee_frame if frame is None else frame)

    def fk_frame(self, frame: str | None = None):
        """``q -> T`` (4 x 4) world pose of ``frame``."""
        fr = self._frame(frame)
        key = ("fk", fr.name)
        if key not in self._frames:
            T = fl.homogeneous(fl.frame_pose_floating(self.tree, self.q, fr))
            self._frames[key] = self._function("fk", [self.q], [T], ["q"], ["T"])
        return self._frames[key]

    def jacobian_frame(self, frame: str | None = None):
        """``q -> J`` (6 x nv), LOCAL_WORLD_ALIGNED (linear velocity of the origin, angular)."""
        fr = self._frame(frame)
        key = ("jacobian", fr.name)
        if key not in self._frames:
            J = fl.frame_jacobian_floating(self.tree, self.q, fr)
            self._frames[key] = self._function("jacobian", [self.q], [J], ["q"], ["J"])
        return self._frames[key]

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
