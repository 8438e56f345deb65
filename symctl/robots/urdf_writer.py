"""Write URDF text from explicit link data and Denavit-Hartenberg tables.

Used to generate the thesis robots shipped in ``urdf/`` (see :mod:`symctl.robots.thesis`) and
available to users who have a DH table and inertial data.  Numbers are written with ``repr``
(17 significant digits) so that regenerating a file reproduces it bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["LinkSpec", "write_urdf", "mdh_transform", "sdh_transform", "rot_x", "rot_z", "trans"]


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    T = np.eye(4)
    T[0:2, 0:2] = [[c, -s], [s, c]]
    return T


def trans(x=0.0, y=0.0, z=0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


def mdh_transform(alpha_prev: float, a_prev: float, d: float, theta: float = 0.0) -> np.ndarray:
    """Modified (Craig) DH: ``Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``."""
    return rot_x(alpha_prev) @ trans(x=a_prev) @ rot_z(theta) @ trans(z=d)


def sdh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH: ``Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``."""
    return rot_z(theta) @ trans(z=d) @ trans(x=a) @ rot_x(alpha)


def _clean(x: float) -> float:
    # cos(pi/2) = 6.1e-17: write the exact 0 the table means
    return 0.0 if abs(x) < 1e-15 else float(x)


def _fmt(v) -> str:
    return " ".join(repr(_clean(float(x))) for x in np.asarray(v).reshape(-1))


def _rpy(R: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r))."""
    sy = -R[2, 0]
    if abs(sy) < 1.0 - 1e-12:
        p = np.arcsin(sy)
        r = np.arctan2(R[2, 1], R[2, 2])
        y = np.arctan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: put everything in roll
        p = np.pi / 2 * np.sign(sy)
        r = np.arctan2(R[0, 1] * np.sign(sy), R[1, 1])
        y = 0.0
    return np.array([r, p, y])


@dataclass
class LinkSpec:
    """One link and the joint that connects it to its parent."""

    name: str
    parent: str
    joint_name: str
    joint_type: str  #: revolute, continuous, prismatic, fixed
    origin: np.ndarray  #: 4x4 pose of the joint frame in the parent link frame
    axis: tuple = (0.0, 0.0, 1.0)
    mass: float = 0.0
    com: tuple = (0.0, 0.0, 0.0)  #: centre of mass in the link frame
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  #: about the CoM, link axes
    lower: float = -np.pi
    upper: float = np.pi
    effort: float = 0.0
    velocity: float = 0.0
    damping: float = 0.0
    friction: float = 0.0
    inertial: bool = True  #: write an <inertial> element
    comment: str = ""


def write_urdf(robot_name: str, base: str, links: list[LinkSpec], header: str = "") -> str:
    out = ['<?xml version="1.0"?>']
    if header:
        out.append("<!--\n" + header.rstrip() + "\n-->")
    out.append(f'<robot name="{robot_name}">')
    out.append(f'  <link name="{base}"/>')
    for L in links:
        if L.comment:
            out.append(f"  <!-- {L.comment} -->")
        out.append(f'  <link name="{L.name}">')
        if L.inertial and L.mass > 0:
            I = np.asarray(L.inertia, dtype=float)
            out.append("    <inertial>")
            out.append(f'      <origin xyz="{_fmt(L.com)}" rpy="0.0 0.0 0.0"/>')
            out.append(f'      <mass value="{repr(float(L.mass))}"/>')
            out.append(
                f'      <inertia ixx="{repr(_clean(I[0, 0]))}" ixy="{repr(_clean(I[0, 1]))}" '
                f'ixz="{repr(_clean(I[0, 2]))}" iyy="{repr(_clean(I[1, 1]))}" '
                f'iyz="{repr(_clean(I[1, 2]))}" izz="{repr(_clean(I[2, 2]))}"/>'
            )
            out.append("    </inertial>")
        out.append("  </link>")
        T = np.asarray(L.origin, dtype=float)
        out.append(f'  <joint name="{L.joint_name}" type="{L.joint_type}">')
        out.append(f'    <parent link="{L.parent}"/>')
        out.append(f'    <child link="{L.name}"/>')
        out.append(f'    <origin xyz="{_fmt(T[:3, 3])}" rpy="{_fmt(_rpy(T[:3, :3]))}"/>')
        if L.joint_type != "fixed":
            out.append(f'    <axis xyz="{_fmt(L.axis)}"/>')
            lim = f'effort="{repr(float(L.effort))}" velocity="{repr(float(L.velocity))}"'
            if L.joint_type in ("revolute", "prismatic"):
                lim = f'lower="{repr(float(L.lower))}" upper="{repr(float(L.upper))}" ' + lim
            out.append(f"    <limit {lim}/>")
            if L.damping or L.friction:
                out.append(f'    <dynamics damping="{repr(float(L.damping))}" friction="{repr(float(L.friction))}"/>')
        out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"


def box_inertia(m: float, lx: float, ly: float, lz: float) -> np.ndarray:
    """Uniform cuboid about its centre."""
    return m / 12.0 * np.diag([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2])


def cylinder_inertia(m: float, r: float, length: float, axis: int) -> np.ndarray:
    """Uniform solid cylinder about its centre, long axis along ``axis`` (0, 1, 2)."""
    perp = m * (3 * r**2 + length**2) / 12.0
    d = np.full(3, perp)
    d[axis] = m * r**2 / 2.0
    return np.diag(d)
