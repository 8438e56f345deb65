"""Simulation results: arrays over (run, sample, joint), saved as a self-describing ``.npz``."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from symctl.errors import FileFormatError

__all__ = ["SimResult"]

_ARRAYS = ("t", "q", "dq", "y", "u", "u_cmd", "q_ref", "dq_ref", "ddq_ref", "x_ref", "compute_time", "current",
           "voltage")


@dataclass
class SimResult:
    """Closed-loop simulation of B runs over K samples (K - 1 control steps).

    Attributes
    ----------
    t : (K,) time (s)
    q, dq
        (B, K, n) true joint positions and velocities
    y
        (B, K, n) measured output seen by the controller (noise and output disturbances added)
    u
        (B, K-1, n) torque applied to the plant (after input disturbance and saturation)
    u_cmd
        (B, K-1, n) torque the controller commanded
    q_ref, dq_ref, ddq_ref
        (K, n) the reference; x_ref (K, 3) task-space reference or None
    compute_time
        (K-1,) wall time of the controller's step for the whole batch (s)
    meta
        dict (robot, controller, scenario, Ts, seed, ...), JSON-serialisable
    current
        (B, K, n_L) armature currents of the motors with an inductance, or None (no actuators)
    voltage
        (B, K-1, n) applied armature voltages, or None
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    y: np.ndarray
    u: np.ndarray
    u_cmd: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    ddq_ref: np.ndarray
    x_ref: np.ndarray | None = None
    compute_time: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    current: np.ndarray | None = None
    voltage: np.ndarray | None = None

    def __repr__(self) -> str:
        """A few lines: the sizes, the names and the arrays' shapes (not their 10^5 values)."""
        B, K, n = self.q.shape
        m = self.meta or {}
        scenario = m.get("scenario")
        scen = scenario.get("name") if isinstance(scenario, dict) else scenario
        ctrl = m.get("controller")
        ctrl = ctrl.get("name", ctrl.get("type")) if isinstance(ctrl, dict) else ctrl
        arrays = ", ".join(f"{k} {tuple(getattr(self, k).shape)}" for k in ("q", "dq", "y", "u", "u_cmd")
                           + tuple(k for k in ("current", "voltage", "x_ref") if getattr(self, k) is not None))
        return (f"SimResult(robot={m.get('robot')!r}, controller={ctrl!r}, scenario={scen!r},\n"
                f"          runs={B}, samples={K}, joints={n}, Ts={m.get('Ts')}, t = {self.t[0]:g} .. {self.t[-1]:g} s,\n"
                f"          arrays: {arrays})")

    @property
    def runs(self) -> int:
        return self.q.shape[0]

    @property
    def error(self) -> np.ndarray:
        """Tracking error of the true output, q_ref - q, (B, K, n)."""
        return self.q_ref[None] - self.q

    @property
    def compute_time_per_run(self) -> np.ndarray:
        """Controller time per step divided by the batch size (s)."""
        return self.compute_time / self.runs

    def save(self, path) -> Path:
        path = Path(path)
        arrays = {k: getattr(self, k) for k in _ARRAYS if getattr(self, k) is not None}
        from symctl.fileio import save_npz_atomic

        return save_npz_atomic(path, True, **arrays, meta=np.array(json.dumps(self.meta, default=_jsonable)))

    @classmethod
    def load(cls, path) -> "SimResult":
        """Read a result saved by :meth:`save`; any defect is a FileFormatError naming the file.

        NaN is allowed in the trajectories (runs that diverged under ``diverged="nan"``) and in
        ``compute_time`` (after every run diverged), not in
        the time grid or the reference.
        """
        from symctl.fileio import ArraySpec, meta_field, read_npz

        traj = ArraySpec(3, allow_nonfinite=True)
        required = {"t": ArraySpec(1), "q": traj, "dq": traj, "y": traj, "u": traj, "u_cmd": traj,
                    "q_ref": ArraySpec(2), "dq_ref": ArraySpec(2), "ddq_ref": ArraySpec(2)}
        kw, meta = read_npz(path, required, {"x_ref": ArraySpec(2), "compute_time": ArraySpec(1, allow_nonfinite=True),
                                             "current": traj, "voltage": traj},
                            what="symctl simulation result")
        B, K, n = kw["q"].shape
        expect = {"t": (K,), "dq": (B, K, n), "y": (B, K, n), "u": (B, K - 1, n), "u_cmd": (B, K - 1, n),
                  "q_ref": (K, n), "dq_ref": (K, n), "ddq_ref": (K, n), "compute_time": (K - 1,),
                  "voltage": (B, K - 1, n)}
        if "current" in kw and kw["current"].shape[:2] != (B, K):
            raise FileFormatError(path, f"array 'current' has shape {kw['current'].shape}, expected ({B}, {K}, n_L)")
        for k, shape in expect.items():
            if k in kw and kw[k].shape != shape:
                raise FileFormatError(path, f"array '{k}' has shape {kw[k].shape}, expected {shape} (q is {(B, K, n)})")
        if K >= 2 and not np.all(np.diff(kw["t"]) > 0):
            raise FileFormatError(path, "array 't' is not increasing, expected a time grid")
        if "Ts" in meta:
            meta_field(path, meta, "Ts", "pos_float")
        return cls(**kw, meta=meta)


def _jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return str(o)
