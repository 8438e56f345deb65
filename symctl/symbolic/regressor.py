"""Joint-torque regressor: ``tau_rigid(q, dq, ddq) = Y(q, dq, ddq) pi``.

RNEA is linear in the inertial parameters.  ``pi`` stacks 10 per body, in Pinocchio's order
(``Inertia.toDynamicParameters``) about the body's joint frame::

    m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz

with ``I`` the rotational inertia about the joint-frame origin (``Ibar = I_c - m [c]x^2``).
``Y`` is the Jacobian of the RNEA graph built on symbolic parameters (exact, since RNEA is
linear in them); armature and friction are not in ``Y``: ``tau = Y pi + armature * ddq +
friction(dq)``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .rnea import rnea

__all__ = ["PARAMETERS_PER_BODY", "parameter_vector", "regressor", "symbolic_bodies"]

#: the names of a body's 10 inertial parameters, in the order of pi
PARAMETERS_PER_BODY = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")


def symbolic_bodies(n: int):
    """(pi (10 n) SX symbol, [(m, h, Ibar)] per body built on it)."""
    pi = ca.SX.sym("pi", 10 * n)
    bodies = []
    for i in range(n):
        m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = (pi[10 * i + k] for k in range(10))
        Ibar = ca.vertcat(ca.horzcat(ixx, ixy, ixz), ca.horzcat(ixy, iyy, iyz), ca.horzcat(ixz, iyz, izz))
        bodies.append((m, ca.vertcat(hx, hy, hz), Ibar))
    return pi, bodies


def parameter_vector(bodies) -> np.ndarray:
    """pi (10 n,) of numeric BodyInertia objects (payload merged where the caller merged it)."""
    out = []
    for b in bodies:
        I = np.asarray(b.ibar, float)
        out += [float(b.mass), *np.asarray(b.h, float), I[0, 0], I[0, 1], I[1, 1], I[0, 2], I[1, 2], I[2, 2]]
    return np.array(out)


def regressor(tree, q, dq, ddq, gravity) -> ca.SX:
    """Y (n, 10 n) with ``rnea(q, dq, ddq) - armature ddq = Y pi``."""
    pi, bodies = symbolic_bodies(tree.n)
    # (free of pi: a casadi.Function of (q, dq, ddq) would refuse a free pi symbol)
    return ca.jacobian(rnea(tree, bodies, q, dq, ddq, gravity, None), pi)
