"""How :func:`~symctl.sim.simulate.simulate` advances a plant one sample: the drive protocol and
its two drives (joint torques; DC motors with their currents as extra states).

``simulate`` is a loop over a :class:`PlantDrive` and its recording: per sample the drive steps
every run (``step``), the loop decides which runs are still alive, the drive keeps its extra states
for those (``commit``) and records them (``record``); at the end it contributes its entries of the
result's meta (``meta``) and its own arrays (``finish``).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

__all__ = ["PlantDrive", "TorqueDrive", "MotorDrive"]


class PlantDrive(Protocol):
    """What ``simulate`` asks of the plant it drives (B runs in lockstep, n joints)."""

    def step(self, k: int, t: float, q: np.ndarray, dq: np.ndarray, u: np.ndarray, params) -> tuple:
        """Sample ``k`` at time ``t``: command ``u`` (B, n) -> ``(q, dq, applied torque)`` of the
        next sample, the drive's own extra states kept pending."""

    def commit(self, alive: np.ndarray | None) -> None:
        """Keep the pending extra states of the runs ``alive`` (B,) (None: every run)."""

    def record(self, k: int) -> None:
        """Record the extra states of sample ``k + 1``."""

    def meta(self) -> dict:
        """The drive's entries of the result's meta."""

    def finish(self, res, div_at: np.ndarray, meta: dict) -> None:
        """Put the recorded arrays into the result ``res`` (NaN from each run's divergence
        sample ``div_at`` (B,), -1 for none)."""


class TorqueDrive(PlantDrive):
    """The plant driven by joint torques: the scenario's input disturbance and limit, then one
    ZOH period (:class:`~symctl.sim.plant.Plant`); no extra states."""

    def __init__(self, batch, scenario):
        self.batch, self.scenario = batch, scenario

    def step(self, k, t, q, dq, u, params):
        return self.batch(q, dq, self.scenario.drive(k, t, q, u), params)

    def commit(self, alive) -> None:
        pass

    def record(self, k) -> None:
        pass

    def meta(self) -> dict:
        return {}

    def finish(self, res, div_at, meta) -> None:
        pass


class MotorDrive(PlantDrive):
    """The plant driven through DC motors (:class:`~symctl.sim.actuated.ActuatedPlant`): the
    command becomes armature voltages; the motors' currents are extra states, recorded with the
    voltages (``result.current``, ``result.voltage``)."""

    def __init__(self, batch, scenario, act, B, K, n):
        self.batch, self.scenario, self.act = batch, scenario, act
        self.cur = np.zeros((B, act.n_current))
        self.CUR = np.zeros((B, K, act.n_current))
        self.VOLT = np.empty((B, K - 1, n))
        self._pending = None

    def step(self, k, t, q, dq, u, params):
        self.VOLT[:, k] = volts = self.act.voltage(u + self.scenario.input(k, t, q))
        q_new, dq_new, self._pending, ua = self.batch(q, dq, self.cur, volts, params)
        return q_new, dq_new, ua

    def commit(self, alive) -> None:
        self.cur = self._pending if alive is None else np.where(alive[:, None], self._pending, self.cur)

    def record(self, k) -> None:
        self.CUR[:, k + 1] = self.cur

    def meta(self) -> dict:
        return {"actuators": self.act.describe()}

    def finish(self, res, div_at, meta) -> None:
        for b in np.flatnonzero(div_at >= 0):
            self.CUR[b, div_at[b]:] = np.nan
            self.VOLT[b, div_at[b] - 1:] = np.nan
        res.current, res.voltage = self.CUR, self.VOLT
