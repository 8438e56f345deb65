"""Partial derivatives of inverse and forward dynamics on CasADi SX.

Inverse dynamics ``tau = RNEA(q, dq, ddq)``: ``d tau / dq`` and ``d tau / d dq`` by automatic
differentiation of the RNEA graph; ``d tau / d ddq = M(q)`` from the CRBA (exactly symmetric).

Forward dynamics ``ddq = ABA(q, dq, tau)``: differentiating the identity
``RNEA(q, dq, ABA(q, dq, tau)) = tau`` gives (Carpentier & Mansard, RSS 2018, eq. 6)

    d ddq / dx = -M^-1 d RNEA / dx  at ddq = ABA(q, dq, tau),  x = q or dq,
    d ddq / d tau = M^-1,

with ``M^-1`` the Jacobian of the ABA graph in ``tau`` (ABA is linear in tau, so this is M^-1
itself).  This graph is about half the size of the direct AD of ABA in (q, dq) (measured in
``symctl bench dynamics``: UR5 6835 against 14402 SX nodes, its generated C 2.6x faster) and
evaluates the same values
(to 1e-14).  Armature is included as in :func:`~symctl.symbolic.rnea.rnea` and
:func:`~symctl.symbolic.aba.aba`; friction is not (add ``-M^-1 dF/d dq`` for it, as
:func:`symctl.symbolic.linearize.linearize` does).
"""

from __future__ import annotations

import casadi as ca

from .aba import aba
from .crba import crba
from .rnea import rnea

__all__ = ["aba_derivatives", "rnea_derivatives"]


def rnea_derivatives(tree, bodies, q, dq, ddq, gravity, armature=None):
    """``(d tau/dq, d tau/d dq, d tau/d ddq = M)``, each SX (n, n)."""
    tau = rnea(tree, bodies, q, dq, ddq, gravity, armature)
    return ca.jacobian(tau, q), ca.jacobian(tau, dq), crba(tree, bodies, q, armature)


def aba_derivatives(tree, bodies, q, dq, tau, gravity, armature=None):
    """``(d ddq/dq, d ddq/d dq, d ddq/d tau = M^-1)``, each SX (n, n) (see the module docstring)."""
    n = tree.n
    ddq = aba(tree, bodies, q, dq, tau, gravity, armature)
    minv = ca.jacobian(ddq, tau)
    a = ca.SX.sym("a", n)  # RNEA's acceleration input, replaced by the ABA solution below
    d_tau = ca.jacobian(rnea(tree, bodies, q, dq, a, gravity, armature), ca.vertcat(q, dq))
    d_ddq = -ca.mtimes(minv, ca.substitute(d_tau, a, ddq))
    return d_ddq[:, :n], d_ddq[:, n:], minv
