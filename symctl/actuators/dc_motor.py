"""Brushed DC motor behind a gearbox (revolute joint) or a lead screw (prismatic joint).

Armature circuit and torque, with ``w_m = gear dq`` the motor speed (``gear``: motor radians per
joint radian, or per metre for a lead screw):

    L di/dt = V - R i - Kb gear dq                          (L = 0: i = (V - Kb gear dq) / R)
    tau     = gear efficiency Kt i - gear^2 b_r dq          (joint side)

The rotor's inertia ``J_r`` appears on the joint as the armature ``gear^2 J_r`` (added to M) and
its viscous damping ``b_r`` as ``gear^2 b_r``.  Closed forms at constant voltage (L plays no
role in steady state):

    stall torque     tau_s = gear efficiency Kt V / R                          (dq = 0)
    no-load speed    dq_0  = efficiency Kt V / (gear (R b_r + efficiency Kt Kb)) (tau_load = 0)

which is ``V / (gear Kb)`` without rotor damping.  Power: ``V i = R i^2 + d/dt(L i^2 / 2) + Kb
w_m i`` and the shaft receives ``Kt w_m i``; with ``Kt = Kb`` (SI units, an ideal motor) the
joint power is ``tau dq = efficiency Kb gear dq i - gear^2 b_r dq^2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symctl.validate import check_float

__all__ = ["DCMotor", "LinearDCDrive"]


@dataclass(frozen=True)
class DCMotor:
    """A brushed DC motor with a gearbox on a revolute joint (SI units).

    Parameters
    ----------
    R : float
        Armature resistance (ohm), > 0.
    L : float
        Armature inductance (H), >= 0; 0: the current follows the voltage at once.
    Kt : float
        Torque constant (N m / A), > 0.
    Kb : float
        Back-EMF constant (V s / rad), > 0 (= Kt for an ideal motor in SI units).
    gear : float
        Reduction: motor radians per joint radian, > 0.
    V_max : float
        The largest armature voltage (V), > 0: commands are clipped to [-V_max, V_max].
    efficiency : float
        Gearbox efficiency in (0, 1] (applied to the torque in both directions).
    rotor_inertia : float
        Rotor inertia on the motor side (kg m^2), >= 0; on the joint: ``gear^2 rotor_inertia``.
    rotor_damping : float
        Rotor viscous damping on the motor side (N m s / rad), >= 0.
    """

    R: float
    L: float
    Kt: float
    Kb: float
    gear: float
    V_max: float
    efficiency: float = 1.0
    rotor_inertia: float = 0.0
    rotor_damping: float = 0.0

    def __post_init__(self):
        pos = dict(lo_open=True, hi_open=True)
        for name in ("R", "Kt", "Kb", "gear", "V_max"):
            object.__setattr__(self, name, check_float(f"{type(self).__name__}.{name}", getattr(self, name), 0.0,
                                                       np.inf, **pos))
        for name in ("L", "rotor_inertia", "rotor_damping"):
            object.__setattr__(self, name, check_float(f"{type(self).__name__}.{name}", getattr(self, name), 0.0,
                                                       np.inf, hi_open=True))
        object.__setattr__(self, "efficiency", check_float(f"{type(self).__name__}.efficiency", self.efficiency, 0.0,
                                                           1.0, lo_open=True))

    # -- joint-side quantities ---------------------------------------------------------------
    @property
    def armature(self) -> float:
        """Reflected rotor inertia ``gear^2 J_r`` (added to the joint's diagonal of M)."""
        return self.gear ** 2 * self.rotor_inertia

    @property
    def joint_damping(self) -> float:
        """Reflected rotor damping ``gear^2 b_r`` (joint side)."""
        return self.gear ** 2 * self.rotor_damping

    def voltage(self, V):
        """The applied voltage: the command clipped to [-V_max, V_max]."""
        return np.clip(V, -self.V_max, self.V_max)

    # (the applied voltage V, see :meth:`voltage`; numbers, arrays or CasADi expressions: the
    # simulator's plant is built from these three methods)
    def current_rate(self, i, V, dq):
        """di/dt = (V - R i - Kb gear dq) / L (L > 0) at the applied voltage V."""
        return (V - self.R * i - self.Kb * self.gear * dq) / self.L

    def static_current(self, V, dq):
        """The current of the L = 0 model, (V - Kb gear dq) / R, at the applied voltage V."""
        return (V - self.Kb * self.gear * dq) / self.R

    def torque(self, i, dq):
        """Joint torque ``gear efficiency Kt i - gear^2 b_r dq``."""
        return self.gear * self.efficiency * self.Kt * i - self.joint_damping * dq

    # -- closed forms (used by the tests) ------------------------------------------------------
    def stall_torque(self, V) -> float:
        """Joint torque at dq = 0 in steady state, ``gear efficiency Kt V / R``."""
        return self.gear * self.efficiency * self.Kt * float(self.voltage(V)) / self.R

    def no_load_speed(self, V) -> float:
        """Steady joint speed without load, ``efficiency Kt V / (gear (R b_r + efficiency Kt Kb))``."""
        ek = self.efficiency * self.Kt
        return ek * float(self.voltage(V)) / (self.gear * (self.R * self.rotor_damping + ek * self.Kb))

    def describe(self) -> dict:
        return {"type": type(self).__name__, **{k: getattr(self, k) for k in (
            "R", "L", "Kt", "Kb", "gear", "V_max", "efficiency", "rotor_inertia", "rotor_damping")}}


def LinearDCDrive(R, L, Kt, Kb, lead, V_max, gear=1.0, efficiency=1.0, rotor_inertia=0.0, rotor_damping=0.0):
    """A DC motor driving a prismatic joint through a gearbox (``gear``) and a lead screw.

    ``lead``: the screw's travel per *revolution* of the screw (m/rev), > 0.  The motor turns
    ``gear * 2 pi / lead`` radians per metre of joint travel, so this is a :class:`DCMotor` whose
    ``gear`` is that ratio (joint force in N, speed in m/s; efficiency covers gearbox and screw).
    """
    lead = check_float("LinearDCDrive.lead", lead, 0.0, np.inf, lo_open=True, hi_open=True)
    gear = check_float("LinearDCDrive.gear", gear, 0.0, np.inf, lo_open=True, hi_open=True)
    return DCMotor(R, L, Kt, Kb, gear * 2.0 * np.pi / lead, V_max, efficiency, rotor_inertia, rotor_damping)
