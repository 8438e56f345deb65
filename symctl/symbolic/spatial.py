"""Spatial algebra on CasADi SX for the Featherstone algorithms.

Motions are pairs ``(v, w)`` (linear at the frame origin, angular), forces are pairs
``(f, n)``, both as 3x1 SX.  A pose ``(R, p)`` is the child frame expressed in its parent.
Spatial inertias are dynamic parameters ``(m, h, Ibar)`` about the frame origin
(see :mod:`symctl.robots.tree`).  Working with 3-vectors instead of 6x6 matrices keeps the
graphs small: CasADi SX drops products with the structural 0 and 1 entries of the numeric
placements, so an axis-aligned joint costs only the terms that are really there.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = [
    "Motion",
    "Force",
    "Inertia",
    "joint_pose",
    "compose",
    "motion_to_child",
    "force_to_parent",
    "cross_motion",
    "cross_force",
    "inertia_apply",
    "inertia_to_parent",
    "skew",
]

Motion = tuple  # (v, w)
Force = tuple  # (f, n)
Inertia = tuple  # (m, h, Ibar)


def _dm(a) -> ca.SX:
    """Numeric array -> SX constant with structural zeros dropped (so SX can skip them)."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        a = a.reshape(-1, 1)
    out = ca.SX(a.shape[0], a.shape[1])
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if a[i, j] != 0.0:
                out[i, j] = a[i, j]
    return out


def skew(v) -> ca.SX:
    """[v]x for a 3x1 SX."""
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def _axis_rotation(axis: np.ndarray, q) -> ca.SX:
    """Rotation matrix about a unit axis by angle q: Rodrigues, R = c I + s [a]x + (1 - c) a a^T.

    With the axis as structurally sparse constants, SX simplification leaves a coordinate axis
    with exactly the structured matrix (e.g. z: [[c, -s, 0], [s, c, 0], [0, 0, 1]], since
    c + (1 - c) folds to 1), so one formula serves every axis at no graph cost."""
    c, s = ca.cos(q), ca.sin(q)
    A = _dm(np.outer(axis, axis))
    return c * ca.SX.eye(3) + s * _dm(_skew_np(axis)) + (1 - c) * A


def _skew_np(a):
    x, y, z = a
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def joint_pose(joint, qi):
    """Pose (R, p) of joint frame i in its parent joint frame: placement * XJ(q_i)."""
    Rp = _dm(joint.placement_R)
    pp = _dm(joint.placement_p)
    if joint.kind == "revolute":
        return ca.mtimes(Rp, _axis_rotation(joint.axis, qi)), pp
    return Rp, pp + ca.mtimes(Rp, _dm(joint.axis) * qi)


def compose(A, B):
    """Pose composition A * B."""
    RA, pA = A
    RB, pB = B
    return ca.mtimes(RA, RB), pA + ca.mtimes(RA, pB)


def motion_to_child(X, m: Motion) -> Motion:
    """Express a parent-frame motion in the child frame of pose X = (R, p)."""
    R, p = X
    v, w = m
    return ca.mtimes(R.T, v + ca.cross(w, p)), ca.mtimes(R.T, w)


def force_to_parent(X, f: Force) -> Force:
    """Express a child-frame force in the parent frame."""
    R, p = X
    fl, n = f
    fp = ca.mtimes(R, fl)
    return fp, ca.mtimes(R, n) + ca.cross(p, fp)


def cross_motion(a: Motion, b: Motion) -> Motion:
    """Spatial motion cross product a x b."""
    v, w = a
    bv, bw = b
    return ca.cross(w, bv) + ca.cross(v, bw), ca.cross(w, bw)


def cross_force(a: Motion, f: Force) -> Force:
    """Spatial force cross product a x* f."""
    v, w = a
    fl, n = f
    return ca.cross(w, fl), ca.cross(w, n) + ca.cross(v, fl)


def inertia_apply(I: Inertia, m: Motion) -> Force:
    """Spatial inertia times motion: f = m v - h x w, n = Ibar w + h x v."""
    mass, h, Ibar = I
    v, w = m
    return mass * v - ca.cross(h, w), ca.mtimes(Ibar, w) + ca.cross(h, v)


def inertia_to_parent(X, I: Inertia) -> Inertia:
    """Express a child-frame inertia in the parent frame (X = child pose in parent).

    ``h' = R h + m p`` and ``Ibar' = R Ibar R^T - [Rh][p] - [p][Rh] - m [p]^2`` (parallel
    axis theorem in dynamic-parameter form).  Only the upper triangle is computed; the lower
    is mirrored so the result is exactly symmetric.
    """
    R, p = X
    mass, h, Ibar = I
    hr = ca.mtimes(R, h)
    P = skew(p)
    Hr = skew(hr)
    full = ca.mtimes(ca.mtimes(R, Ibar), R.T) - ca.mtimes(Hr, P) - ca.mtimes(P, Hr) - mass * ca.mtimes(P, P)
    sym = ca.SX(3, 3)
    for i in range(3):
        for j in range(i, 3):
            sym[i, j] = full[i, j]
            sym[j, i] = full[i, j]
    return mass, hr + mass * p, sym


def as_sx_inertia(b) -> Inertia:
    """Numeric BodyInertia -> SX constants with structural zeros."""
    return ca.SX(b.mass), _dm(b.h), _dm(b.ibar)


def inertia_add(A: Inertia, B: Inertia) -> Inertia:
    return A[0] + B[0], A[1] + B[1], A[2] + B[2]


def subspace(joint) -> Motion:
    """Motion subspace S of a 1-DoF joint in its own frame."""
    a = _dm(joint.axis)
    z = ca.SX(3, 1)
    return (z, a) if joint.kind == "revolute" else (a, z)


def project(joint, f: Force):
    """S^T f (scalar)."""
    a = _dm(joint.axis)
    vec = f[1] if joint.kind == "revolute" else f[0]
    return ca.dot(a, vec)


def scale_motion(m: Motion, s) -> Motion:
    return m[0] * s, m[1] * s


def add(a, b):
    return a[0] + b[0], a[1] + b[1]
