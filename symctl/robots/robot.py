"""``load_robot``: URDF -> Pinocchio model -> kinematic tree -> CasADi functions."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from symctl.errors import InputError, URDFError
from symctl.symbolic.functions import PayloadSpec, RobotFunctions

from .from_pinocchio import pin_inertia, to_pin_q, tree_from_pinocchio
from .registry import resolve
from .tree import BodyInertia, KinematicTree
from .urdf_check import check_urdf

__all__ = ["Robot", "load_robot"]


def _vec(name, value, n):
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(name, value, f"{n} numbers") from None
    if arr.size == 1 and n > 1:
        arr = np.full(n, float(arr[0]))
    if arr.size != n:
        raise InputError(name, value, f"{n} numbers (one per joint)")
    if not np.all(np.isfinite(arr)):
        raise InputError(name, value, "finite numbers")
    return arr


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


class Robot:
    """A manipulator loaded from URDF with its symbolic dynamics.

    Attributes
    ----------
    name, urdf_path, nq, joint_names, ee_frame, armature, payload, gravity_vector
    mass_matrix, rnea, gravity, coriolis, forward_dynamics, friction, fk, jacobian, nle
        ``casadi.Function`` objects (see the package docstring for signatures).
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
        self._fns = RobotFunctions(tree, base_bodies, payload_spec, payload_mass, armature, gravity,
                                   tree.frame(ee_frame))

    def __repr__(self):
        return (f"Robot({self.name!r}, nq={self.nq}, ee_frame={self.ee_frame!r}, "
                f"payload={self.payload} kg, total_mass={self.total_mass:.4g} kg)")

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
        return self._fns.parameter_names

    @property
    def nominal_parameters(self) -> np.ndarray:
        return self._fns.nominal_parameters

    # functions -------------------------------------------------------------------------
    @cached_property
    def mass_matrix(self):
        return self._fns.mass_matrix()

    @cached_property
    def rnea(self):
        return self._fns.rnea()

    @cached_property
    def gravity(self):
        return self._fns.gravity()

    @cached_property
    def nle(self):
        return self._fns.nle()

    @cached_property
    def coriolis(self):
        return self._fns.coriolis()

    @cached_property
    def forward_dynamics(self):
        return self._fns.forward_dynamics()

    @cached_property
    def friction(self):
        return self._fns.friction()

    def friction_function(self, smooth: float | None = None):
        """Friction with ``sign`` replaced by ``tanh(dq / smooth)`` when ``smooth`` is given."""
        return self._fns.friction(smooth)

    @cached_property
    def fk(self):
        return self._fns.fk()

    @cached_property
    def jacobian(self):
        return self._fns.jacobian()

    def fk_frame(self, frame: str):
        return self._fns.fk(frame)

    def jacobian_frame(self, frame: str):
        return self._fns.jacobian(frame)

    @cached_property
    def parametric(self):
        """Functions with a trailing parameter input ``p`` (``robot.parameter_names``)."""
        f = self._fns

        class _P:
            mass_matrix = f.mass_matrix(True)
            rnea = f.rnea(True)
            gravity = f.gravity(True)
            nle = f.nle(True)
            coriolis = f.coriolis(True)
            forward_dynamics = f.forward_dynamics(True)

        return _P()

    def pin_q(self, q) -> np.ndarray:
        """Our q (one angle per DoF) as a Pinocchio configuration vector."""
        return to_pin_q(self.pin_model, q)


def _scalar(field, value, expected) -> float:
    """A real number from a user value (bool, strings and complex refused) or InputError."""
    if isinstance(value, (bool, str, bytes, complex)):
        raise InputError(field, value, expected)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(field, value, expected) from None


def load_robot(name_or_path, *, payload=None, armature=None, gravity=None, ee_frame=None) -> Robot:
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
    """
    name, path, meta = resolve(name_or_path)
    root = check_urdf(path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise URDFError(f"URDF file '{path}': Pinocchio could not parse it ({exc})") from None
    n = model.nv

    # payload: separate the URDF payload link from the body it is welded to
    payload_link = meta.get("payload_link")
    if payload_link is None and model.existFrame("payload"):
        payload_link = "payload"
    ee = ee_frame or meta.get("ee_frame")
    if ee is None:
        bodies = [f for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == model.njoints - 1]
        ee = bodies[-1].name if bodies else model.names[model.njoints - 1]
    if not model.existFrame(ee):
        raise InputError("ee_frame", ee, f"a frame of {name}: {[f.name for f in model.frames][1:]}")

    if payload_link is not None:
        fid = model.getFrameId(payload_link)
        fr = model.frames[fid]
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
    mass = m0 if payload is None else _scalar("payload", payload, "a non-negative mass in kg")
    if not np.isfinite(mass) or mass < 0:
        raise InputError("payload", payload, "a non-negative mass in kg")

    if armature is None:
        arm = _vec("armature (metadata)", meta.get("armature", 0.0), n)
    elif armature is False:
        arm = np.zeros(n)
    elif armature is True:
        arm = _vec("armature (metadata)", meta.get("armature", 0.0), n)
    else:
        arm = _vec("armature", armature, n)
    if np.any(arm < 0):
        raise InputError("armature", armature, "non-negative rotor inertias")

    if gravity is None:
        g = np.array([0.0, 0.0, -9.81])
    elif np.ndim(gravity) == 0:
        g = np.array([0.0, 0.0, -_scalar("gravity", gravity, "a scalar g or a 3-vector in m/s^2")])
    else:
        try:
            g = np.asarray(gravity, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InputError("gravity", gravity, "a scalar g or a 3-vector in m/s^2") from None
        if g.size != 3:
            raise InputError("gravity", gravity, "a scalar g or a 3-vector in m/s^2")
    if not np.all(np.isfinite(g)):
        raise InputError("gravity", gravity, "finite values")

    base_tree = tree_from_pinocchio(model, name)
    base_bodies = base_tree.inertias
    tree = KinematicTree(base_tree.name, base_tree.joints, base_bodies, base_tree.frames, g, arm)
    spec = PayloadSpec(body=body - 1, point=np.asarray(point, dtype=float), unit_inertia=unit)

    # Pinocchio reference with the same payload, armature and gravity
    ref = model.copy()
    if mass > 0:
        ref.inertias[body] = ref.inertias[body] + pin_inertia(BodyInertia.from_com(mass, point, unit * mass))
    ref.armature = arm
    ref.gravity = pin.Motion(g, np.zeros(3))
    return Robot(name, path, tree, base_bodies, spec, mass, arm, g, ee, ref, meta)
