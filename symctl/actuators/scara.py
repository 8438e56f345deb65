"""The SCARA arm's drives (thesis 2.5): the ratings the thesis gives and the values it does not.

Given (thesis section 2.5, Figure 2.13): joints 1 and 2 by "24 V, 12 RPM" DC gear motors, the
vertical joint by a "12 V, 170 RPM" DC motor, each through an H-bridge driven by PWM from a DSP
at Ts = 0.02 s.  Everything else is an ASSUMPTION (urdf/README.md lists each with its reason),
chosen so that the rated output speeds are the no-load speeds of the models:

* joints 1-2: motor no-load speed 3600 RPM at 24 V (a typical small brushed motor), so gear =
  3600 / 12 = 300 and Kb = Kt = 24 V / (3600 RPM) = 0.0637 V s/rad; stall current 3 A at 24 V, so
  R = 8 ohm; L = 2 mH; gearbox efficiency 0.7; rotor inertia 5e-6 kg m^2, no rotor damping;
* joint 3: a 170 RPM gear motor on a lead screw of 8 mm per revolution (a common T8 screw): motor
  no-load speed 6000 RPM at 12 V, so gear = 6000 / 170 and Kb = Kt = 12 V / (6000 RPM); stall
  current 5 A, R = 2.4 ohm; L = 1 mH; efficiency 0.5 (gearbox and screw); rotor inertia 2e-6;
* H-bridges: 24 V (joints 1-2) and 12 V (joint 3) supplies, 1000 PWM counts per unit duty, no
  dead zone.
"""

from __future__ import annotations

import numpy as np

from .dc_motor import DCMotor, LinearDCDrive
from .hbridge import HBridgePWM

__all__ = ["scara_motors", "scara_drives", "RATED"]

RPM = 2.0 * np.pi / 60.0
#: the thesis's ratings: (rated voltage V, rated output speed RPM) per joint
RATED = ((24.0, 12.0), (24.0, 12.0), (12.0, 170.0))
LEAD = 0.008  #: ASSUMPTION: joint 3's lead screw, m per revolution


def scara_motors() -> list[DCMotor]:
    """Joints 1, 2 (revolute) and 3 (prismatic, lead screw): see the module docstring."""
    m12 = DCMotor(R=24.0 / 3.0, L=2e-3, Kt=24.0 / (3600 * RPM), Kb=24.0 / (3600 * RPM), gear=3600.0 / 12.0,
                  V_max=24.0, efficiency=0.7, rotor_inertia=5e-6)
    kb3 = 12.0 / (6000 * RPM)
    m3 = LinearDCDrive(R=12.0 / 5.0, L=1e-3, Kt=kb3, Kb=kb3, lead=LEAD, V_max=12.0, gear=6000.0 / 170.0,
                       efficiency=0.5, rotor_inertia=2e-6)
    return [m12, m12, m3]


def scara_drives() -> list[HBridgePWM]:
    """The H-bridges: 24 V for joints 1-2, 12 V for joint 3, 1000 counts per unit duty."""
    return [HBridgePWM(24.0, resolution=1000), HBridgePWM(24.0, resolution=1000), HBridgePWM(12.0, resolution=1000)]
