"""Checks on the URDF text that Pinocchio's parser would accept silently or crash on.

Pinocchio happily builds a model with negative masses, silently drops an ``<inertial>`` whose
origin urdfdom cannot parse, and turns a ``floating`` joint into a 7-coordinate free-flyer.
symctl models fixed-base chains and trees of revolute / continuous / prismatic joints, so we
refuse anything else here, naming the element at fault.  Non-physical inertia tensors are
common in published CAD exports: ``inertia_check`` chooses between a warning (default, the
model matches Pinocchio's), an error, or no check.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from symctl.errors import (InertiaError, InertiaWarning, InputError, RobotNotFoundError,
                           UnsupportedJointError, URDFError, URDFWarning)

__all__ = ["check_urdf", "check_inertial", "inertia_violation", "inertia_problem", "xml_link_masses", "SUPPORTED_JOINT_TYPES",
           "INERTIA_CHECKS"]

SUPPORTED_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")
_UNSUPPORTED = ("floating", "planar", "spherical", "ball", "universal", "screw")

INERTIA_CHECKS = ("warn", "error", "off")

# Tolerance of the eigenvalue / triangle-inequality checks, absolute (kg m^2) and relative to the
# largest principal moment.  It ignores round-off only: an exactly degenerate body (rod, point
# mass) written with 6-8 significant digits comes out a hair negative (eigenvalues of -2.4e-35 of
# an "all-zero" tensor, moments 1e-22 apart), which is not a physical violation.
INERTIA_ATOL = 1e-12
INERTIA_RTOL = 1e-6


def _floats(text: str | None, n: int, where: str) -> np.ndarray:
    try:
        vals = np.array([float(t) for t in (text or "").split()])
    except ValueError:
        raise URDFError(where, f"expected {n} numbers, got {text!r}") from None
    if vals.size != n:
        raise URDFError(where, f"expected {n} numbers, got {text!r}")
    if not np.all(np.isfinite(vals)):
        raise URDFError(where, f"expected finite numbers, got {text!r}")
    return vals


def _attr(el, key, where):
    """A finite float attribute of an element, or None when absent."""
    text = el.get(key)
    if text is None:
        return None
    return float(_floats(text, 1, f"{where} {key}")[0])


def _check_joint_numbers(joint, name: str, jtype: str) -> None:
    """<limit> and <dynamics> of a movable joint: lower <= upper, effort and velocity >= 0,
    damping and friction >= 0 (a negative damping makes a silently energy-injecting model)."""
    lim = joint.find("limit")
    if lim is not None:
        where = f"joint '{name}' <limit>"
        lo, hi = _attr(lim, "lower", where), _attr(lim, "upper", where)
        if jtype != "continuous" and lo is not None and hi is not None and lo > hi:
            raise URDFError(where, f"lower = {lo} > upper = {hi}, expected lower <= upper")
        for key in ("effort", "velocity"):
            v = _attr(lim, key, where)
            if v is not None and v < 0:
                raise URDFError(where, f"{key} = {v}, expected a positive limit (0 = none)")
            if v == 0.0:
                # Many published URDFs (example-robot-data's kinova, romeo, double pendulum) write
                # 0 for "not given"; taken literally it would clip every torque to zero.
                warnings.warn(f"{where}: {key} = 0 is read as 'no limit' (inf), as most URDF "
                              "tools do; write a positive limit to saturate", URDFWarning, stacklevel=4)
    dyn = joint.find("dynamics")
    if dyn is not None:
        where = f"joint '{name}' <dynamics>"
        for key in ("damping", "friction"):
            v = _attr(dyn, key, where)
            if v is not None and v < 0:
                raise URDFError(where, f"{key} = {v}, expected a non-negative coefficient")


def inertia_violation(link_name: str, mass: float, inertia: np.ndarray) -> str | None:
    """Why (mass, inertia about the CoM) is not a physical body (``"link '<name>': ..."``), or
    ``None`` when it is (:func:`inertia_problem`)."""
    problem = inertia_problem(mass, inertia)
    return None if problem is None else f"link '{link_name}': {problem}"


def inertia_problem(mass: float, inertia: np.ndarray) -> str | None:
    """What makes (mass, inertia about the CoM) not a physical body, or ``None`` when it is.

    Accepted: ``mass > 0`` (or ``mass == 0`` with a zero tensor: a massless link, which many
    published URDFs write instead of omitting ``<inertial>``); a symmetric tensor that is
    positive semi-definite and whose principal moments satisfy the triangle inequality
    ``I1 + I2 >= I3``, both up to ``INERTIA_ATOL + INERTIA_RTOL * max |I_k|`` (round-off).
    A point mass (zero tensor) and a rod (one zero principal moment) are accepted.
    """
    if mass == 0.0 and np.any(inertia != 0.0):
        return ("<mass value> = 0.0 with a non-zero inertia tensor, expected a positive mass in kg (a "
                "massless link has mass 0 and zero inertia, or no <inertial>)")
    if mass == 0.0:
        return None
    eig = np.linalg.eigvalsh(inertia)
    tol = INERTIA_ATOL + INERTIA_RTOL * float(np.max(np.abs(eig)))
    if eig.min() < -tol:
        return f"inertia tensor has eigenvalues {eig.tolist()}, expected a positive semi-definite tensor"
    a, b, c = eig
    if a + b < c - tol:
        return (f"principal moments {eig.tolist()} violate the triangle inequality I1 + I2 >= I3 by "
                f"{c - a - b:.3g} kg m^2, expected a physically realisable body")
    return None


def check_inertial(link_name: str, mass: float, inertia: np.ndarray, inertia_check: str = "error") -> None:
    """Apply :func:`inertia_violation` under ``inertia_check`` ("error" raises, "warn" warns).

    A negative or non-finite mass is always refused: no rigid body has one and Pinocchio's
    algorithms would silently produce garbage.
    """
    if not np.isfinite(mass) or mass < 0.0:
        raise InertiaError(f"link '{link_name}'", f"<mass value> = {mass!r}, expected a non-negative "
                           "mass in kg")
    if inertia_check == "off":
        return
    problem = inertia_problem(mass, inertia)
    if problem is None:
        return
    if inertia_check == "error":
        raise InertiaError(f"link '{link_name}'", problem + "; load_robot(..., inertia_check='warn') (CLI "
                           "--inertia-check warn) loads it anyway, as Pinocchio does")
    warnings.warn(f"link '{link_name}': {problem} (loaded as written, as Pinocchio does; inertia_check='error' "
                  "refuses it)", InertiaWarning, stacklevel=4)


def xml_link_masses(root: ET.Element) -> dict[str, float]:
    """Mass of every link that has an ``<inertial>`` in the XML (checked by :func:`check_urdf`)."""
    out = {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is not None and inertial.find("mass") is not None:
            out[link.get("name", "?")] = float(inertial.find("mass").get("value"))
    return out


def check_urdf(path: str | Path, inertia_check: str = "warn", floating_base: bool = False) -> ET.Element:
    """Validate a URDF file and return its parsed XML root.

    ``inertia_check`` ("warn", "error", "off") says what a non-physical inertia tensor does
    (see :func:`check_inertial`); malformed numbers and negative masses always raise.

    Raises
    ------
    RobotNotFoundError
        The file does not exist.
    URDFError
        Malformed XML, no ``<robot>`` root, no movable joint.
    UnsupportedJointError
        A floating / planar / other joint type (the message names the joint).
    InertiaError
        A non-positive mass or a non-physical inertia tensor (names the link).
    """
    if inertia_check not in INERTIA_CHECKS:
        raise InputError("inertia_check", inertia_check, f"one of {INERTIA_CHECKS}")
    path = Path(path)
    root = _parse_root(path)
    _check_joints(root, path, floating_base)
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is not None:
            lname = link.get("name", "?")
            mass, inertia = _link_inertial(inertial, lname)
            check_inertial(lname, mass, inertia, inertia_check)
    return root


def _parse_root(path: Path) -> ET.Element:
    """The file's XML root, a <robot>."""
    if path.is_dir():
        raise RobotNotFoundError(f"URDF file '{path}' is a directory, expected a URDF file")
    if not path.is_file():
        raise RobotNotFoundError(f"URDF file '{path}' does not exist")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise URDFError(f"URDF file '{path}'", f"malformed XML ({exc})") from None
    if root.tag != "robot":
        raise URDFError(f"URDF file '{path}'", f"root element is <{root.tag}>, expected <robot>")
    return root


def _check_joints(root, path: Path, floating_base: bool) -> None:
    """Every joint's type, numbers and axis; at least one movable joint."""
    movable = 0
    for joint in root.findall("joint"):
        name = joint.get("name", "?")
        jtype = joint.get("type")
        if jtype == "floating":  # the free-flyer root is symctl's to add (load_robot(floating_base=True))
            if floating_base:
                raise InputError("floating_base", True, f"a URDF whose root is not already floating: joint '{name}' "
                                 f"of '{path}' is a floating joint; remove it (floating_base=True adds the free-flyer root)")
            raise UnsupportedJointError(f"joint '{name}'", "type 'floating' is not supported in a URDF: remove it and "
                                        "load with floating_base=True (symctl adds the free-flyer root itself)")
        if jtype in _UNSUPPORTED or jtype not in SUPPORTED_JOINT_TYPES:
            raise UnsupportedJointError(
                f"joint '{name}'", f"type '{jtype}' is not supported, expected one of "
                f"{SUPPORTED_JOINT_TYPES} (symctl models fixed-base manipulators)"
            )
        if joint.find("mimic") is not None:
            # Pinocchio's default: a mimic joint is an independent DoF.  Say so, loudly.
            warnings.warn(
                f"joint '{name}': <mimic> is ignored, the joint is modelled as an independent DoF "
                "(as pinocchio.buildModelFromUrdf does by default)",
                stacklevel=4,  # (check_urdf's caller, as before this loop was its own function)
            )
        if jtype != "fixed":
            movable += 1
            _check_joint_numbers(joint, name, jtype)
            axis = joint.find("axis")
            if axis is not None:
                v = _floats(axis.get("xyz"), 3, f"joint '{name}' <axis xyz>")
                if np.linalg.norm(v) == 0.0:
                    raise URDFError(f"joint '{name}'", "<axis xyz> is the zero vector")
    if movable == 0:
        raise URDFError(
            f"URDF file '{path}'", "no movable joint (revolute, continuous or prismatic) found"
        )


def _link_inertial(inertial, lname: str) -> tuple[float, np.ndarray]:
    """(mass, 3 x 3 inertia tensor) of a link's <inertial>, every number checked."""
    origin = inertial.find("origin")
    if origin is not None:
        # urdfdom drops an <inertial> whose origin it cannot parse (printing to stderr only):
        # the model would silently lose the link's mass
        for key in ("xyz", "rpy"):
            if origin.get(key) is not None:
                _floats(origin.get(key), 3, f"link '{lname}' <inertial><origin {key}>")
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise InertiaError(f"link '{lname}'", "<inertial> has no <mass>")
    try:
        mass = float(mass_el.get("value"))
    except (TypeError, ValueError):
        raise InertiaError(
            f"link '{lname}'", f"<mass value> = {mass_el.get('value')!r}, expected a number"
        ) from None
    in_el = inertial.find("inertia")
    if in_el is None:
        return mass, np.zeros((3, 3))
    try:
        v = {k: float(in_el.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    except ValueError:
        raise InertiaError(f"link '{lname}'", "<inertia> has a non-numeric entry") from None
    inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    if not np.all(np.isfinite(inertia)):
        raise InertiaError(f"link '{lname}'", "<inertia> has a non-finite entry")
    return mass, inertia
