"""``load_robot``: URDF -> Pinocchio model -> kinematic tree -> CasADi functions."""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from symctl.errors import InertiaError, InertiaWarning, InputError, URDFError
from symctl.symbolic.function_table import FUNCTIONS
from symctl.symbolic.functions import PayloadSpec, RobotFunctions
from symctl.memo import Memo
from symctl.validate import check_float, vector

from .from_pinocchio import pin_inertia, to_pin_q, tree_from_pinocchio
from .model import FrameFunctions, install_functions
from .registry import resolve
from .tree import BodyInertia, KinematicTree
from .urdf_check import INERTIA_CHECKS, check_urdf, xml_link_masses
from .urdf_parse import build_model

__all__ = ["Robot", "load_robot"]


def _payload_from_urdf(root: ET.Element, link: str):
    """(mass, com in link frame, inertia about com) of the URDF payload link."""
    for el in root.findall("link"):
        if el.get("name") == link:
            inertial = el.find("inertial")
            if inertial is None:
                return 0.0, np.zeros(3), np.zeros((3, 3))
            mass = float(inertial.find("mass").get("value"))
            org = inertial.find("origin")
            xyz = np.array([float(t) for t in (org.get("xyz", "0 0 0") if org is not None else "0 0 0").split()])
            rpy = np.array([float(t) for t in (org.get("rpy", "0 0 0") if org is not None else "0 0 0").split()])
            it = inertial.find("inertia")
            g = (lambda k: float(it.get(k, "0"))) if it is not None else (lambda k: 0.0)
            Ic = np.array([[g("ixx"), g("ixy"), g("ixz")], [g("ixy"), g("iyy"), g("iyz")], [g("ixz"), g("iyz"), g("izz")]])
            R = pin.rpy.rpyToMatrix(*rpy)
            return mass, xyz, R @ Ic @ R.T
    raise URDFError(f"payload link '{link}' named in the metadata is not in the URDF")


class Robot(FrameFunctions):
    """A manipulator loaded from URDF with its symbolic dynamics (a :class:`~symctl.robots.model.RobotModel`).

    Attributes
    ----------
    name, urdf_path, nq, joint_names, ee_frame, armature, payload, gravity_vector
    mass_matrix, rnea, gravity, nle, coriolis, forward_dynamics, ...
        One checked ``casadi.Function`` per entry of
        :data:`~symctl.symbolic.function_table.FUNCTIONS` (generated from that table).
    friction, fk, jacobian
        ``casadi.Function`` objects: joint friction, the end-effector's pose and Jacobian
        (``fk_frame`` / ``jacobian_frame`` for another frame).
    functions
        The :class:`~symctl.symbolic.functions.RobotFunctions` they come from.
    parametric
        The same functions with a trailing parameter vector ``p`` (see ``parameter_names``).
    tree
        The :class:`~symctl.robots.tree.KinematicTree` the functions are built from.
    pin_model
        The Pinocchio model with the same payload, armature and gravity (numeric reference).
    """

    def __init__(self, name, urdf_path, tree, base_bodies, payload_spec, payload_mass,
                 armature, gravity, ee_frame, pin_model, meta):
        self.name = name
        self.memo = Memo()  # (symctl.memo: the caches' values for this robot: plants, helpers)
        self.urdf_path = Path(urdf_path)
        self.tree = tree
        self.nq = tree.n
        self.joint_names = [j.name for j in tree.joints]
        self.joint_types = ["continuous" if j.continuous else j.kind for j in tree.joints]
        self.ee_frame = ee_frame
        self.armature = np.asarray(armature, dtype=float)
        self.payload = float(payload_mass)
        self.gravity_vector = np.asarray(gravity, dtype=float)
        self.pin_model = pin_model
        self.meta = dict(meta)
        self.payload_spec = payload_spec
        self.base_bodies = tuple(base_bodies)
        self.functions = RobotFunctions(tree, base_bodies, payload_spec, payload_mass, armature, gravity,
                                        tree.frame(ee_frame))

    def __repr__(self):
        return (f"Robot({self.name!r}, nq={self.nq}, ee_frame={self.ee_frame!r}, "
                f"payload={self.payload} kg, total_mass={self.total_mass:.4g} kg)")

    @property
    def nv(self) -> int:
        """Velocity dimension (= nq: one angle per joint, continuous joints too)."""
        return self.nq

    # limits -----------------------------------------------------------------------------
    @property
    def effort_limits(self) -> np.ndarray:
        return np.array([j.effort_limit for j in self.tree.joints])

    @property
    def position_limits(self) -> np.ndarray:
        """(n, 2) lower / upper position limits (+-inf for continuous joints)."""
        return np.array([[j.lower, j.upper] for j in self.tree.joints])

    @property
    def velocity_limits(self) -> np.ndarray:
        return np.array([j.velocity_limit for j in self.tree.joints])

    @property
    def link_masses(self) -> np.ndarray:
        """Mass per moving body (fixed links merged), payload excluded."""
        return np.array([b.mass for b in self.base_bodies])

    @property
    def total_mass(self) -> float:
        return float(self.link_masses.sum() + self.payload)

    @property
    def parameter_names(self) -> list[str]:
        return self.functions.parameter_names

    @property
    def nominal_parameters(self) -> np.ndarray:
        return self.functions.nominal_parameters

    # functions -------------------------------------------------------------------------
    floating_base = False
    """The root is welded to the world (a :class:`~symctl.robots.floating.FloatingBaseRobot` has True)."""

    singular_reason: str | None = None
    """Why forward dynamics is refused (singular mass matrix found at load), else None."""

    def _regular(self):
        if self.singular_reason is not None:
            raise InertiaError(self.singular_reason)

    def _table_function(self, spec):
        if spec.regular:
            self._regular()
        return self.functions.function(spec.name)

    def inertial_parameters(self) -> np.ndarray:
        """The nominal model's 10 inertial parameters per body (payload merged into its body),
        in the order of :attr:`regressor`'s columns (``inertial_parameter_names``)."""
        return self.functions.inertial_parameters()

    @property
    def inertial_parameter_names(self) -> list[str]:
        from symctl.symbolic.regressor import PARAMETERS_PER_BODY

        return [f"{k}[{j}]" for j in self.joint_names for k in PARAMETERS_PER_BODY]

    def base_parameters(self, samples: int = 200, seed: int = 0, tol: float = 1e-8):
        """The identifiable (base) parameters: QR with column pivoting of the regressor stacked
        at ``samples`` seeded random states (:class:`symctl.symbolic.base_parameters.BaseParameters`)."""
        from symctl.symbolic.base_parameters import base_parameters

        return base_parameters(self, samples=samples, seed=seed, tol=tol)

    def frame_classical_acceleration(self, q, dq, ddq, frame: str | None = None):
        """Classical acceleration (linear of the origin, angular) (6,) of ``frame`` (default: the
        end-effector) in world axes; at ``ddq = 0`` the ``dJ/dt dq`` term of task-space control.
        Numeric or symbolic arguments; ``frame_classical_acceleration_function(frame)`` is the
        ``casadi.Function``."""
        return self.frame_classical_acceleration_function(frame)(q, dq, ddq)

    def frame_classical_acceleration_function(self, frame: str | None = None):
        return self.functions.classical_acceleration(frame)

    def linearize(self, q, dq, tau, Ts=None, method: str = "zoh", as_statespace: bool = False):
        """The plant ``x = (q, dq)`` with friction, linearised at ``(q, dq, tau)``
        (:func:`symctl.symbolic.linearize.linearize`)."""
        from symctl.symbolic.linearize import linearize

        return linearize(self, q, dq, tau, Ts=Ts, method=method, as_statespace=as_statespace)

    @cached_property
    def friction(self):
        return self.functions.friction()

    def friction_function(self, smooth: float | None = None):
        """Friction with ``sign`` replaced by ``tanh(dq / smooth)`` when ``smooth`` is given."""
        return self.functions.friction(smooth)

    @cached_property
    def parametric(self):
        """Functions with a trailing parameter input ``p`` (``robot.parameter_names``)."""
        return _Parametric(self)

    def pin_q(self, q) -> np.ndarray:
        """Our q (one angle per DoF) as a Pinocchio configuration vector."""
        return to_pin_q(self.pin_model, vector("q", q, self.nq, scalar_ok=False))


class _Parametric:
    """``robot.parametric.<function>``: the functions with a trailing parameter vector ``p``
    (one per entry of the table whose graph holds inertia)."""

    def __init__(self, robot: Robot):
        self._robot = robot

    def _table_function(self, spec):
        if spec.regular:
            self._robot._regular()
        return self._robot.functions.function(spec.name, True)


install_functions(Robot, FUNCTIONS.values(), Robot._table_function)
install_functions(_Parametric, [s for s in FUNCTIONS.values() if s.parametric], _Parametric._table_function)


def _cross_check_masses(root: ET.Element, model: "pin.Model", path) -> None:
    """Per-body mass Pinocchio parsed == sum of the XML masses of the links welded to that body.

    urdfdom silently drops an ``<inertial>`` it cannot read (it prints to stderr only); this
    catches every such loss, whatever its cause, and names the links of the body at fault.
    """
    xml = xml_link_masses(root)
    per_body: dict[int, list[str]] = {}
    for fr in model.frames:
        if fr.type == pin.FrameType.BODY and fr.parentJoint > 0 and fr.name in xml:
            per_body.setdefault(int(fr.parentJoint), []).append(fr.name)
    for jid in range(1, model.njoints):
        links = per_body.get(jid, [])
        want = sum(xml[ln] for ln in links)
        got = float(model.inertias[jid].mass)
        if abs(got - want) > 1e-9 * max(1.0, abs(want)):
            raise URDFError(
                f"URDF file '{path}'", f"links {links} of joint '{model.names[jid]}' have a total "
                f"<mass> of {want} kg in the XML but Pinocchio parsed {got} kg (urdfdom dropped an "
                "<inertial> it could not read; see its stderr), expected the two to agree")


def _singular_joints(model: "pin.Model", seed: int = 0) -> list[str] | None:
    """Joints whose subtree has no inertia about their axis (M_jj = 0), or None if M is regular.

    M (Pinocchio's CRBA, armature included) at two seeded configurations inside the position
    limits; ``[]`` when M is singular but no diagonal entry vanishes.
    """
    rng = np.random.default_rng(seed)
    lo, hi = np.full(model.nv, -np.pi), np.full(model.nv, np.pi)
    for jm in model.joints[1:]:
        if jm.nq == 1:  # bounded joint: sample inside its limits where they are finite
            a, b = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
            lo[jm.idx_v] = a if np.isfinite(a) else -np.pi
            hi[jm.idx_v] = b if np.isfinite(b) else np.pi
    data = model.createData()
    zero = np.ones(model.nv, bool)
    singular = True
    for _ in range(2):
        q = to_pin_q(model, rng.uniform(lo, hi))
        M = np.array(pin.crba(model, data, q))
        M = np.triu(M) + np.triu(M, 1).T
        ev = np.linalg.eigvalsh(M)
        scale = max(float(ev[-1]), 1e-300)
        singular &= bool(ev[0] <= 1e-12 * scale)
        zero &= np.diag(M) <= 1e-12 * scale
    if not singular:
        return None
    return [model.names[int(j) + 1] for j in np.flatnonzero(zero)]


def _friction_override(friction, n):
    """(viscous, coulomb) arrays (n,) replacing the URDF's friction, or (None, None) to keep it."""
    if friction is None:
        return None, None
    if friction is False:
        return np.zeros(n), np.zeros(n)
    if not isinstance(friction, (tuple, list)) or len(friction) != 2:
        raise InputError("friction", friction, "None (the URDF's), False (none) or (viscous, coulomb)")
    viscous, coulomb = vector("friction viscous", friction[0], n), vector("friction coulomb", friction[1], n)
    if np.any(viscous < 0) or np.any(coulomb < 0):
        raise InputError("friction", friction, "non-negative viscous and Coulomb coefficients")
    return viscous, coulomb


def load_robot(name_or_path, *, payload=None, armature=None, gravity=None, ee_frame=None,
               inertia_check="warn", floating_base=False, friction=None) -> Robot:
    """Load a robot and build its symbolic dynamics.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped robot (``planar2dof``, ``scara3dof``, ``mico4dof``, ``puma560``), an
        example-robot-data arm (``ur5``, ``panda``, ``kinova``, ...) or a path to a URDF file.
    payload : float, optional
        Tip payload mass in kg (point mass at the payload point: the URDF ``payload`` link
        when there is one, else the end-effector frame origin).  Default: the URDF value (0
        when the URDF has no payload link).
    armature : bool or array-like, optional
        Rotor inertias added to the diagonal of M.  ``None``: the robot's metadata (e.g.
        ``Jm G^2`` for the PUMA 560), ``False``: none, array: these values.
    gravity : float or array-like (3,), optional
        Gravity vector in the base frame in m/s^2; a scalar ``g`` means ``(0, 0, -g)``.
        Default ``(0, 0, -9.81)``.
    ee_frame : str, optional
        End-effector frame name.  Default: the robot's metadata, else the last body frame.
    inertia_check : {"warn", "error", "off"}
        What a physically impossible link inertia (indefinite tensor, violated triangle
        inequality, beyond round-off) or a singular mass matrix does: ``"warn"`` (default)
        loads the model as written, which then matches Pinocchio's, and names each link in an
        :class:`~symctl.errors.InertiaWarning`; ``"error"`` raises
        :class:`~symctl.errors.InertiaError`; ``"off"`` checks nothing.  With a singular mass
        matrix under "warn", ``forward_dynamics`` raises an InertiaError naming the joints
        whose subtree has no inertia (kinematics and inverse dynamics work).
    friction : None, False or (viscous, coulomb)
        Joint friction ``F = viscous dq + coulomb sign(dq)``: ``None`` (default) the URDF's
        ``<dynamics damping friction>``, ``False`` none, or a pair of non-negative coefficients
        (each a scalar or one per joint) replacing them; the Pinocchio reference model carries
        the same values.
    floating_base : bool
        ``True``: the URDF's root link floats (Pinocchio's ``JointModelFreeFlyer``): returns a
        :class:`~symctl.robots.floating.FloatingBaseRobot` (configuration base position,
        quaternion x y z w, joints; velocity in the base frame).  The URDF's root must not
        already carry a floating joint.

    Raises
    ------
    RobotNotFoundError, URDFError, UnsupportedJointError, InertiaError, InputError
    """
    if inertia_check not in INERTIA_CHECKS:
        raise InputError("inertia_check", inertia_check, f"one of {INERTIA_CHECKS}")
    if not isinstance(floating_base, bool):
        raise InputError("floating_base", floating_base, "True or False")
    name, path, meta = resolve(name_or_path)
    root = check_urdf(path, inertia_check, floating_base)
    model = build_model(path)
    _cross_check_masses(root, model, path)
    n = model.nv
    payload_link, ee = _payload_link(meta, model, name, ee_frame)
    m0, point, unit, body = _urdf_payload(root, model, payload_link, ee)
    mass = m0 if payload is None else check_float("payload", payload, 0.0, np.inf, hi_open=True)
    arm, g = _armature(armature, meta, n), _gravity(gravity)
    viscous, coulomb = _friction_override(friction, n)
    if viscous is not None:
        model.damping, model.friction = viscous, coulomb
    base_tree = tree_from_pinocchio(model, name)
    base_bodies = base_tree.inertias
    tree = KinematicTree(base_tree.name, base_tree.joints, base_bodies, base_tree.frames, g, arm)
    spec = PayloadSpec(body=body - 1, point=np.asarray(point, dtype=float), unit_inertia=unit)
    ref = _reference_model(model, body, mass, point, unit, arm, g)
    robot = Robot(name, path, tree, base_bodies, spec, mass, arm, g, ee, ref, meta)
    if inertia_check != "off":
        _check_fixed_base_singular(robot, ref, name, inertia_check)
    if not floating_base:
        return robot
    floating = _floating(robot, path, body, mass, point, unit, m0 if payload_link is not None else 0.0, arm, g)
    if inertia_check != "off":
        from .floating_check import floating_singular_reason

        why = floating_singular_reason(floating.pin_model, floating.name)
        if why is not None:
            _singular_at_load(floating, why, inertia_check)
    return floating


def _reference_model(model, body, mass, point, unit, arm, g):
    """Pinocchio's reference model with the same payload, armature and gravity."""
    ref = model.copy()
    if mass > 0:
        ref.inertias[body] = ref.inertias[body] + pin_inertia(BodyInertia.from_com(mass, point, unit * mass))
    ref.armature = arm
    ref.gravity = pin.Motion(g, np.zeros(3))
    return ref


def _payload_link(meta, model, name, ee_frame):
    """(the URDF's payload link or None, the end-effector frame): the metadata's, a link named
    'payload', and the last body frame by default."""
    payload_link = meta.get("payload_link")
    if payload_link is None and model.existFrame("payload"):
        payload_link = "payload"
    ee = ee_frame or meta.get("ee_frame")
    if ee is None:
        bodies = [f for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == model.njoints - 1]
        ee = bodies[-1].name if bodies else model.names[model.njoints - 1]
    if not isinstance(ee, str) or not model.existFrame(ee):
        raise InputError("ee_frame", ee, f"a frame of {name}: {[f.name for f in model.frames][1:]}")
    return payload_link, ee


def _urdf_payload(root, model, payload_link, ee):
    """(URDF payload mass, point, unit inertia, joint index): the payload link's inertia is taken
    out of the body it is welded to (the payload is symctl's parameter); without one, a zero mass
    at the end-effector frame."""
    if payload_link is not None:
        fr = model.frames[model.getFrameId(payload_link)]
        m0, c_link, Ic_link = _payload_from_urdf(root, payload_link)
        Rf, pf = fr.placement.rotation, fr.placement.translation
        point = Rf @ c_link + pf
        unit = (Rf @ Ic_link @ Rf.T) / m0 if m0 > 0 else np.zeros((3, 3))
        body = int(fr.parentJoint)
        if m0 > 0:
            urdf_payload = BodyInertia.from_com(m0, point, unit * m0)
            model.inertias[body] = model.inertias[body] - pin_inertia(urdf_payload)
    else:
        fr = model.frames[model.getFrameId(ee)]
        m0, point, unit, body = 0.0, np.array(fr.placement.translation), np.zeros((3, 3)), int(fr.parentJoint)
    if body == 0:
        raise InputError("payload frame", payload_link or ee, "a frame attached to a moving joint")
    return m0, point, unit, body


def _armature(armature, meta, n) -> np.ndarray:
    if armature is None or armature is True:
        arm = vector("armature (metadata)", meta.get("armature", 0.0), n)
    elif armature is False:
        arm = np.zeros(n)
    else:
        arm = vector("armature", armature, n)
    if np.any(arm < 0):
        raise InputError("armature", armature, "non-negative rotor inertias")
    return arm


def _gravity(gravity) -> np.ndarray:
    if gravity is None:
        return np.array([0.0, 0.0, -9.81])
    if np.ndim(gravity) == 0:
        return np.array([0.0, 0.0, -check_float("gravity", gravity, -np.inf, np.inf, True, True)])
    return vector("gravity", gravity, 3, scalar_ok=False)


def _check_fixed_base_singular(robot, ref, name, inertia_check) -> None:
    joints = _singular_joints(ref)
    if joints is not None:
        why = (f"robot '{name}': the mass matrix is singular"
               + (f"; joints {joints} carry no inertia about their axis (their subtree has no mass"
                  " or inertia)" if joints else "")
               + ", so forward dynamics is undefined; give those links an <inertial>, or pass "
               "armature=[...] (rotor inertia) to load_robot")
        _singular_at_load(robot, why, inertia_check)


def _singular_at_load(model, why, inertia_check):
    """A mass matrix singular everywhere: an InertiaError under "error", else an InertiaWarning at
    load, and ``forward_dynamics`` will raise ``why``."""
    if inertia_check == "error":
        raise InertiaError(why)
    warnings.warn(why + "; forward_dynamics will raise, kinematics and inverse dynamics work", InertiaWarning,
                  stacklevel=3)
    model.singular_reason = why


def _floating(robot, path, body, mass, point, unit, urdf_payload_mass, arm, g):
    """The floating-base robot on top of the fixed-base one (same tree, payload, armature,
    gravity); its Pinocchio reference has a free-flyer root (joint k + 1 of the fixed model is
    joint k + 2 here)."""
    from .floating import FloatingBaseRobot
    from .from_pinocchio import _body

    ff = build_model(path, pin.JointModelFreeFlyer())
    if urdf_payload_mass > 0:
        ff.inertias[body + 1] = ff.inertias[body + 1] - pin_inertia(
            BodyInertia.from_com(urdf_payload_mass, point, unit * urdf_payload_mass))
    if mass > 0:
        ff.inertias[body + 1] = ff.inertias[body + 1] + pin_inertia(BodyInertia.from_com(mass, point, unit * mass))
    ff.armature = np.concatenate([np.zeros(6), arm])
    ff.gravity = pin.Motion(g, np.zeros(3))
    return FloatingBaseRobot(robot, ff, _body(ff.inertias[1]))
