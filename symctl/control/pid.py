"""Discrete PID per joint with anti-windup (thesis Table 2.5 gains for the 2-DoF arm).

``u_k = Kp e_k + Ki I_k + Kd (e_k - e_{k-1}) / Ts`` with ``e = q_ref - y`` and
``I_{k+1} = I_k + Ts e_k``.  Anti-windup by conditional integration: the integrator is frozen
while the output is saturated and the error would drive it further into saturation.
"""

from __future__ import annotations

import numpy as np

from .base import Controller, batch_gain

__all__ = ["PID"]


class PID(Controller):
    """PID controller; gains scalars, (n,) or (B, n) per run."""

    name = "PID"

    def __init__(self, n, kp, ki, kd, Ts, u_limit=None, anti_windup: bool = True):
        from symctl.traj.reference import check_ts

        super().__init__(n)
        self.Ts = check_ts(Ts)
        self._gains = (kp, ki, kd)
        self.u_limit = None if u_limit is None else np.broadcast_to(np.asarray(u_limit, float), (n,))
        self.anti_windup = anti_windup

    def reset(self, runs, first_run=0):
        super().reset(runs, first_run)
        self.kp, self.ki, self.kd = (batch_gain(nm, g, runs, self.n) for nm, g in zip(("kp", "ki", "kd"), self._gains))
        self.integral = np.zeros((runs, self.n))
        self.e_prev = None

    def step(self, k, y, dy, reference):
        e = reference.q[k] - y
        de = np.zeros_like(e) if self.e_prev is None else (e - self.e_prev) / self.Ts
        self.e_prev = e
        u = self.kp * e + self.ki * self.integral + self.kd * de
        if self.u_limit is not None:
            sat = np.abs(u) >= self.u_limit
            u = np.clip(u, -self.u_limit, self.u_limit)
            grow = ~(sat & (np.sign(e) == np.sign(u))) if self.anti_windup else np.ones_like(sat)
            self.integral = self.integral + self.Ts * e * grow
        else:
            self.integral = self.integral + self.Ts * e
        return u

    def describe(self):
        return {"name": self.name, "kp": np.asarray(self._gains[0]).tolist(), "ki": np.asarray(self._gains[1]).tolist(),
                "kd": np.asarray(self._gains[2]).tolist(), "Ts": self.Ts, "anti_windup": self.anti_windup}
