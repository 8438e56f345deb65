"""The robot functions, declared once: one :class:`FunctionSpec` per function.

The table generates everything a robot offers per function: the ``casadi.Function`` (its name,
input and output names, the algorithm building its graph) in :class:`~symctl.symbolic.functions.RobotFunctions`
and :class:`~symctl.symbolic.floating_functions.FloatingFunctions`, and the attributes of a
robot model (``robot.<name>``, ``robot.parametric.<name>``; :mod:`symctl.robots.robot`).

A builder takes the family (its symbols ``q, dq, ddq, tau``, ``tree``, ``gravity``,
``armature``; a floating family also ``base``) and the bodies' spatial inertias, and returns
the output expression(s).  A floating-base family names ``dq`` / ``ddq`` ``v`` / ``a``
(:data:`FLOATING_NAMES`): its velocity is in the base frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca

from symctl.errors import InputError

from . import floating as fl
from .aba import aba
from .crba import crba
from .derivatives import aba_derivatives, rnea_derivatives
from .energy import center_of_mass, kinetic_energy, potential_energy
from .regressor import regressor
from .rnea import rnea

__all__ = ["FunctionSpec", "FUNCTIONS", "FLOATING_NAMES", "spec_of", "christoffel_coriolis"]

FLOATING_NAMES = {"dq": "v", "ddq": "a"}
"""How a floating-base family names the fixed-base symbols (base-frame velocity, acceleration)."""


@dataclass(frozen=True)
class FunctionSpec:
    """One robot function: what it takes, what it returns, and how its graph is built."""

    name: str
    """Attribute and ``casadi.Function`` name (``robot.mass_matrix``)."""
    inputs: tuple[str, ...]
    """Input names, of ``q, dq, ddq, tau`` (a parametric function appends ``p``)."""
    outputs: tuple[str, ...]
    """Output names (``M``; a tuple of three for the derivatives)."""
    fixed: Callable
    """``fixed(family, bodies)`` -> the output expression(s) of a fixed-base robot."""
    doc: str
    """The docstring of ``robot.<name>``."""
    floating: Callable | None = None
    """``floating(family, bodies)`` for a floating-base robot, or None when it has no such function."""
    parametric: bool = True
    """Whether ``robot.parametric.<name>`` exists (False where no inertia enters the graph)."""
    regular: bool = False
    """Refused (InertiaError) when the mass matrix was found singular at load."""


def christoffel_coriolis(M: ca.SX, q: ca.SX, dq: ca.SX) -> ca.SX:
    """C(q, dq) from Christoffel symbols of the first kind.

    ``C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) dq_k = 1/2 (Mdot + J - J^T)``
    with ``J = d(M dq)/dq``.  With this choice ``Mdot - 2C`` is skew-symmetric.
    """
    Mdot = ca.jtimes(M, q, dq)
    J = ca.jacobian(ca.mtimes(M, dq), q)
    return 0.5 * (Mdot + J - J.T)


def _zeros(F):
    return ca.SX(F.dq.numel(), 1)


def _coriolis(F, B):
    return christoffel_coriolis(crba(F.tree, B, F.q, F.armature), F.q, F.dq)


_SPECS = (
    FunctionSpec("mass_matrix", ("q",), ("M",), lambda F, B: crba(F.tree, B, F.q, F.armature),
                 "``q -> M`` (n, n): the joint-space inertia matrix, armature on its diagonal.",
                 floating=lambda F, B: fl.crba_floating(F.tree, F.base, B, F.q, F.armature)),
    FunctionSpec("rnea", ("q", "dq", "ddq"), ("tau",),
                 lambda F, B: rnea(F.tree, B, F.q, F.dq, F.ddq, F.gravity, F.armature),
                 "``(q, dq, ddq) -> tau``: inverse dynamics (recursive Newton-Euler), friction excluded.",
                 floating=lambda F, B: fl.rnea_floating(F.tree, F.base, B, F.q, F.dq, F.ddq, F.gravity,
                                                        F.armature)),
    FunctionSpec("gravity", ("q",), ("G",),
                 lambda F, B: rnea(F.tree, B, F.q, _zeros(F), _zeros(F), F.gravity, None),
                 "``q -> G``: the generalised gravity force (``rnea`` at rest).",
                 floating=lambda F, B: fl.rnea_floating(F.tree, F.base, B, F.q, _zeros(F), _zeros(F), F.gravity,
                                                        F.armature)),
    FunctionSpec("nle", ("q", "dq"), ("h",),
                 lambda F, B: rnea(F.tree, B, F.q, F.dq, _zeros(F), F.gravity, None),
                 "``(q, dq) -> h = C dq + G``: the nonlinear effects (``rnea`` at zero acceleration).",
                 floating=lambda F, B: fl.rnea_floating(F.tree, F.base, B, F.q, F.dq, _zeros(F), F.gravity,
                                                        F.armature)),
    FunctionSpec("coriolis", ("q", "dq"), ("C",), _coriolis,
                 "``(q, dq) -> C`` (n, n) from Christoffel symbols (``Mdot - 2 C`` skew-symmetric)."),
    FunctionSpec("forward_dynamics", ("q", "dq", "tau"), ("ddq",),
                 lambda F, B: aba(F.tree, B, F.q, F.dq, F.tau, F.gravity, F.armature),
                 "``(q, dq, tau) -> ddq``: forward dynamics (articulated-body algorithm), friction excluded.",
                 floating=lambda F, B: fl.aba_floating(F.tree, F.base, B, F.q, F.dq, F.tau, F.gravity, F.armature),
                 regular=True),
    FunctionSpec("forward_dynamics_derivatives", ("q", "dq", "tau"), ("d_ddq_dq", "d_ddq_ddq", "d_ddq_dtau"),
                 lambda F, B: aba_derivatives(F.tree, B, F.q, F.dq, F.tau, F.gravity, F.armature),
                 "``(q, dq, tau) -> (d ddq/dq, d ddq/d dq, d ddq/d tau = M^-1)`` (friction excluded, as in "
                 "``forward_dynamics``; ``linearize`` adds it).", regular=True),
    FunctionSpec("rnea_derivatives", ("q", "dq", "ddq"), ("d_tau_dq", "d_tau_ddq", "d_tau_dddq"),
                 lambda F, B: rnea_derivatives(F.tree, B, F.q, F.dq, F.ddq, F.gravity, F.armature),
                 "``(q, dq, ddq) -> (d tau/dq, d tau/d dq, d tau/d ddq = M)``."),
    FunctionSpec("regressor", ("q", "dq", "ddq"), ("Y",),
                 lambda F, B: regressor(F.tree, F.q, F.dq, F.ddq, F.gravity),
                 "``(q, dq, ddq) -> Y`` (n, 10 n): ``rnea = Y @ inertial_parameters() + armature * ddq`` "
                 "(Pinocchio's parameter order per body, docs/conventions.md).", parametric=False),
    FunctionSpec("com", ("q",), ("com",), lambda F, B: center_of_mass(F.tree, B, F.q),
                 "``q -> com`` (3,): centre of mass of the moving bodies (payload included), world axes.",
                 floating=lambda F, B: fl.com_floating(F.tree, F.base, B, F.q)),
    FunctionSpec("com_jacobian", ("q",), ("J_com",),
                 lambda F, B: ca.jacobian(center_of_mass(F.tree, B, F.q), F.q),
                 "``q -> J_com`` (3, nv).",
                 floating=lambda F, B: fl.com_jacobian_floating(F.tree, F.base, B, F.q)),
    FunctionSpec("kinetic_energy", ("q", "dq"), ("T",),
                 lambda F, B: kinetic_energy(F.tree, B, F.q, F.dq, F.armature),
                 "``(q, dq) -> T``: the bodies' kinetic energy plus the rotors' (armature).",
                 floating=lambda F, B: fl.kinetic_energy_floating(F.tree, F.base, B, F.q, F.dq, F.armature)),
    FunctionSpec("potential_energy", ("q",), ("V",),
                 lambda F, B: potential_energy(F.tree, B, F.q, F.gravity),
                 "``q -> V = -g . sum_i m_i c_i`` (zero at the base origin).",
                 floating=lambda F, B: fl.potential_energy_floating(F.tree, F.base, B, F.q, F.gravity)),
)

FUNCTIONS: dict[str, FunctionSpec] = {s.name: s for s in _SPECS}
"""Every robot function by name, in declaration order: the one table robots' functions and
attributes are generated from."""


def spec_of(name: str) -> FunctionSpec:
    """The spec of robot function ``name``, or an InputError listing the names."""
    spec = FUNCTIONS.get(name) if isinstance(name, str) else None
    if spec is None:
        raise InputError("function", name, f"one of {list(FUNCTIONS)}")
    return spec
