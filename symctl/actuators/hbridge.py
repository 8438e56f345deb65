"""PWM H-bridge: a duty-cycle command in [-1, 1] to the average armature voltage."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symctl.validate import check_float, check_int, real_array

__all__ = ["HBridgePWM"]


@dataclass(frozen=True)
class HBridgePWM:
    """Average output voltage ``V_supply * d`` of a duty cycle ``d``.

    The command is clipped to [-1, 1]; with ``resolution`` (PWM counts per full duty, e.g. 1000
    for a 10-bit-ish timer) it is rounded to the nearest multiple of ``1 / resolution``; a
    command with ``|d| <= deadband`` gives 0 V (the bridge's dead zone: drivers that cannot
    switch for very short pulses).

    Parameters
    ----------
    V_supply : float
        Supply voltage (V), > 0.
    resolution : int, optional
        Counts per unit duty cycle (>= 1); None: continuous.
    deadband : float
        Dead zone of the duty cycle in [0, 1).
    """

    V_supply: float
    resolution: int | None = None
    deadband: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "V_supply", check_float("HBridgePWM.V_supply", self.V_supply, 0.0, np.inf,
                                                         lo_open=True, hi_open=True))
        if self.resolution is not None:
            object.__setattr__(self, "resolution", check_int("HBridgePWM.resolution", self.resolution, 1))
        object.__setattr__(self, "deadband", check_float("HBridgePWM.deadband", self.deadband, 0.0, 1.0, hi_open=True))

    def duty(self, d) -> np.ndarray:
        """The duty cycle the bridge applies (clipped, quantised, dead zone)."""
        a = np.clip(real_array("duty cycle", d, "duty cycles"), -1.0, 1.0)  # (NaN / inf refused)
        if self.resolution is not None:
            a = np.round(a * self.resolution) / self.resolution
        return np.where(np.abs(a) <= self.deadband, 0.0, a)

    def voltage(self, d) -> np.ndarray:
        """Average armature voltage ``V_supply * duty(d)``."""
        return self.V_supply * self.duty(d)
