"""Actuator models (issue 12): brushed DC motors with gearboxes or lead screws, PWM H-bridges.

``DCMotor`` (revolute joints) and ``LinearDCDrive`` (a motor on a lead screw, prismatic joints)
turn an armature voltage into a joint torque / force through the circuit ``L di/dt = V - R i -
Kb w_m``; ``HBridgePWM`` turns a duty-cycle command into the average voltage.  Conventions and
closed forms: docs/actuators.md.
"""

from .dc_motor import DCMotor, LinearDCDrive
from .hbridge import HBridgePWM
from .scara import scara_drives, scara_motors

__all__ = ["DCMotor", "LinearDCDrive", "HBridgePWM", "scara_motors", "scara_drives"]
