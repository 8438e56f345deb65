"""What every robot model offers (:class:`RobotModel`), and the robot functions' attributes
generated from the one table of :data:`~symctl.symbolic.function_table.FUNCTIONS`.

A :class:`~symctl.robots.robot.Robot` (fixed base) and a
:class:`~symctl.robots.floating.FloatingBaseRobot` both follow :class:`RobotModel`; a fixed-base
robot adds what needs a welded root (``coriolis``, the derivatives, the regressor, friction,
``parametric``, the simulator).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from functools import cached_property
from typing import Protocol

import numpy as np

from symctl.symbolic.function_table import FunctionSpec

__all__ = ["RobotModel", "FrameFunctions", "install_functions"]


class RobotModel(Protocol):
    """The attributes and functions every robot model has (fixed or floating base).

    Dimensions: ``nq`` configuration, ``nv`` velocity (equal on a fixed base; ``n + 7`` and
    ``n + 6`` on a floating one, ``n`` actuated joints).  Every function is a checked
    ``casadi.Function`` (numeric inputs validated, symbolic ones composed).
    """

    name: str
    nq: int
    nv: int
    joint_names: list[str]
    ee_frame: str
    armature: np.ndarray
    gravity_vector: np.ndarray
    floating_base: bool
    singular_reason: str | None

    @property
    def tree(self):
        """The :class:`~symctl.robots.tree.KinematicTree` the functions are built from."""

    @property
    def pin_model(self):
        """Pinocchio's model with the same payload, armature and gravity (numeric reference)."""

    @property
    def total_mass(self) -> float: ...

    # the functions of the table that both bases have (FunctionSpec.floating is set)
    mass_matrix: Callable
    rnea: Callable
    gravity: Callable
    nle: Callable
    forward_dynamics: Callable
    com: Callable
    com_jacobian: Callable
    kinetic_energy: Callable
    potential_energy: Callable

    @property
    def fk(self):
        """``q -> T`` (4 x 4): world pose of the end-effector frame."""

    @property
    def jacobian(self):
        """``q -> J`` (6 x nv): the end-effector's frame Jacobian."""

    def fk_frame(self, frame: str | None = None):
        """``q -> T`` of ``frame`` (default: the end-effector)."""

    def jacobian_frame(self, frame: str | None = None):
        """``q -> J`` of ``frame`` (default: the end-effector)."""

    def pin_q(self, q) -> np.ndarray:
        """Our configuration as Pinocchio's configuration vector."""


def install_functions(cls, specs: Iterable[FunctionSpec], get: Callable) -> type:
    """Give ``cls`` one cached property per spec: ``obj.<spec.name> = get(obj, spec)``,
    documented by ``spec.doc`` (the attributes are generated, never listed by hand)."""
    for spec in specs:
        prop = cached_property(_getter(cls, spec, get))
        prop.__set_name__(cls, spec.name)
        setattr(cls, spec.name, prop)
    return cls


def _getter(cls, spec: FunctionSpec, get: Callable):
    """``get(obj, spec)`` as a method of ``cls`` named and documented by the spec (so that help()
    and the API pages show it as the class's own member)."""
    def getter(self):
        return get(self, spec)

    getter.__name__ = spec.name
    getter.__qualname__ = f"{cls.__qualname__}.{spec.name}"
    getter.__module__ = cls.__module__
    getter.__doc__ = spec.doc
    getter.function_spec = spec  # (the documentation site's griffe extension lists these members)
    return getter


class FrameFunctions:
    """The frame functions of a robot model whose ``functions`` family has ``fk(frame)`` and
    ``jacobian(frame)``: one spelling for both robot kinds (a fixed base's world is its base frame)."""

    @cached_property
    def fk(self):
        """``q -> T`` (4 x 4): the end-effector's world pose (``fk_frame()``)."""
        return self.functions.fk()

    @cached_property
    def jacobian(self):
        """``q -> J`` (6 x nv), LOCAL_WORLD_ALIGNED: the end-effector's Jacobian (``jacobian_frame()``)."""
        return self.functions.jacobian()

    def fk_frame(self, frame: str | None = None):
        """``q -> T`` (4 x 4) world pose of ``frame`` (default: the end-effector)."""
        return self.functions.fk(frame)

    def jacobian_frame(self, frame: str | None = None):
        """``q -> J`` (6 x nv), LOCAL_WORLD_ALIGNED (linear velocity of the origin, angular), of
        ``frame`` (default: the end-effector)."""
        return self.functions.jacobian(frame)
