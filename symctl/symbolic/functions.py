"""Assemble the CasADi functions of a robot from its kinematic tree.

Two families are built from the *same* algorithm code:

* nominal: inputs are the state only, inertial parameters are numeric constants at their
  loaded values (``mass_matrix(q)``, ``rnea(q, dq, ddq)``, ...);
* parametric: the same graphs with a trailing parameter vector
  ``p = [payload_mass, s_1, ..., s_n]`` where ``s_i`` scales every inertial parameter of body
  ``i`` (mass, first moment and rotational inertia: a uniform density change).  Varying the
  payload or scaling link masses needs no rebuild.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from symctl.errors import InputError

from . import spatial as sp
from .checked import CheckedFunction
from .friction import _check_smooth, friction_torque
from .function_table import FUNCTIONS, christoffel_coriolis, spec_of
from .kinematics import frame_classical_acceleration, frame_jacobian, frame_pose, homogeneous
from .regressor import parameter_vector

__all__ = ["PayloadSpec", "RobotFunctions", "FUNCTIONS", "christoffel_coriolis", "spatial_bodies"]

_OPTS = {"cse": True}


@dataclass(frozen=True)
class PayloadSpec:
    """Where the tip payload sits and how its inertia scales with its mass."""

    body: int  #: joint index of the body carrying the payload
    point: np.ndarray  #: centre of mass of the payload in that joint frame (3,)
    unit_inertia: np.ndarray  #: rotational inertia about its CoM per kg (3, 3); zero = point mass


def _payload_inertia(spec: PayloadSpec, mass):
    """Dynamic parameters of the payload (symbolic or numeric mass) in the body frame."""
    c = spec.point
    cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    per_kg = spec.unit_inertia - cx @ cx
    return mass, sp._dm(c) * mass, sp._dm(per_kg) * mass


def spatial_bodies(tree, base, payload: PayloadSpec, p=None, payload_mass: float = 0.0):
    """Spatial inertias, numeric (p is None) or parametric in p."""
    out = []
    for i, b in enumerate(base):
        I = sp.as_sx_inertia(b)
        if p is not None:
            I = (I[0] * p[1 + i], I[1] * p[1 + i], I[2] * p[1 + i])
        out.append(I)
    m = p[0] if p is not None else payload_mass
    if p is not None or payload_mass != 0.0:
        out[payload.body] = sp.inertia_add(out[payload.body], _payload_inertia(payload, m))
    return out


def _numeric_bodies(base, payload: PayloadSpec, payload_mass: float):
    """BodyInertia per body with the payload merged into its body (numeric)."""
    from .tree import BodyInertia

    out = list(base)
    if payload_mass != 0.0:
        m, h, I = _payload_inertia(payload, payload_mass)
        out[payload.body] = out[payload.body] + BodyInertia(float(m), np.array(ca.DM(h)).ravel(),
                                                            np.array(ca.DM(I)))
    return out


class FunctionFamily:
    """What the fixed- and floating-base families share: the cache, the checked wrapper, the
    frame functions.  A family has symbols ``q, dq, ddq, tau`` (named ``_in_names``), a ``tree``
    and an end-effector frame ``_ee``."""

    _in_names: dict = {}  #: symbol -> its input name where it differs ({"dq": "v"} floating)
    _checks: dict | None = None  #: input name -> domain check of every function

    def _symbols(self, names):
        return [getattr(self, n) for n in names], [self._in_names.get(n, n) for n in names]

    def _cached(self, key, make):
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    def _checked(self, fname, ins, in_names, outs, out_names, checks=None) -> CheckedFunction:
        # dense outputs: a fixed column-major layout for generated C and numpy users
        f = ca.Function(fname, ins, [ca.densify(o) for o in outs], in_names, list(out_names), _OPTS)
        return CheckedFunction(f, checks if checks is not None else self._checks)

    def _frame(self, frame):
        return self._ee if frame is None else self.tree.frame(frame)

    def _frame_function(self, kind, frame, inputs, build, out_name):
        """``kind`` of ``frame`` (default: the end-effector): ``build(frame)`` on ``inputs``."""
        fr = self._frame(frame)
        ins, in_names = self._symbols(inputs)
        return self._cached((kind, fr.name), lambda: self._checked(kind, ins, in_names, [build(fr)], [out_name]))


class RobotFunctions(FunctionFamily):
    """Nominal and parametric CasADi functions of one fixed-base robot (built lazily, cached):
    ``function(name, parametric)`` for each of :data:`FUNCTIONS`, the frame functions, friction."""

    def __init__(self, tree, base_bodies, payload: PayloadSpec, payload_mass, armature, gravity, ee):
        self.tree = tree
        self.n = tree.n
        self.base_bodies = tuple(base_bodies)
        self.payload_spec = payload
        self._payload_mass = float(payload_mass)
        self.armature = np.asarray(armature, dtype=float)
        self.gravity = np.asarray(gravity, dtype=float)
        self._ee = ee
        self._cache = {}
        n = self.n
        self.q = ca.SX.sym("q", n)
        self.dq = ca.SX.sym("dq", n)
        self.ddq = ca.SX.sym("ddq", n)
        self.tau = ca.SX.sym("tau", n)
        self.p = ca.SX.sym("p", 1 + n)

    @property
    def parameter_names(self):
        return ["payload_mass"] + [f"scale_{j.name}" for j in self.tree.joints]

    @property
    def nominal_parameters(self):
        return np.concatenate([[self._payload_mass], np.ones(self.n)])

    def bodies(self, parametric: bool):
        if parametric:
            return spatial_bodies(self.tree, self.base_bodies, self.payload_spec, p=self.p)
        return spatial_bodies(self.tree, self.base_bodies, self.payload_spec, payload_mass=self._payload_mass)

    def function(self, name: str, parametric: bool = False) -> CheckedFunction:
        """The checked ``casadi.Function`` of robot function ``name`` (:data:`FUNCTIONS`); with
        ``parametric`` its inputs end with the parameter vector ``p``."""
        spec = spec_of(name)
        if parametric and not spec.parametric:
            raise InputError("parametric", parametric, f"False: no inertia enters '{name}'")

        def make():
            ins, in_names = self._symbols(spec.inputs)
            ins, in_names = ins + ([self.p] if parametric else []), in_names + (["p"] if parametric else [])
            out = spec.fixed(self, self.bodies(parametric))
            outs = list(out) if isinstance(out, tuple) else [out]
            checks = {"p": self._check_parameters} if parametric else None
            return self._checked(name + ("_p" if parametric else ""), ins, in_names, outs, spec.outputs, checks)
        return self._cached((name, bool(parametric)), make)

    def _check_parameters(self, field: str, p: np.ndarray) -> None:
        """p = [payload mass >= 0, one link scale > 0 per joint] (a column per sample)."""
        names = self.parameter_names
        bad_m = np.flatnonzero(p[0] < 0)
        if bad_m.size:
            raise InputError(f"{field} {names[0]}", float(p[0, bad_m[0]]), "a non-negative mass in kg")
        rows, cols = np.nonzero(p[1:] <= 0)
        if rows.size:
            raise InputError(f"{field} {names[1 + rows[0]]}", float(p[1 + rows[0], cols[0]]),
                             "a positive link scale (1 = nominal)")

    def inertial_parameters(self) -> np.ndarray:
        """pi (10 n,) of the nominal model (payload merged into its body), the regressor's order."""
        return parameter_vector(_numeric_bodies(self.base_bodies, self.payload_spec, self._payload_mass))

    def classical_acceleration(self, frame=None):
        return self._frame_function("frame_classical_acceleration", frame, ("q", "dq", "ddq"),
                                    lambda fr: frame_classical_acceleration(self.tree, self.q, self.dq, self.ddq, fr),
                                    "a")

    def friction(self, smooth: float | None = None):
        _check_smooth(smooth)
        name = "friction" if smooth is None else "friction_smooth"
        return self._cached(("friction", smooth), lambda: self._checked(
            name, [self.dq], ["dq"], [friction_torque(self.tree, self.dq, smooth)], ["F"]))

    def fk(self, frame=None):
        return self._frame_function("fk", frame, ("q",), lambda fr: homogeneous(frame_pose(self.tree, self.q, fr)), "T")

    def jacobian(self, frame=None):
        return self._frame_function("jacobian", frame, ("q",), lambda fr: frame_jacobian(self.tree, self.q, fr), "J")
