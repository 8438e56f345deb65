"""Sampled reference trajectories: q, dq, ddq on a uniform time grid (plus task-space data)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from symctl.errors import InputError, ShapeError
from symctl.validate import check_sampling_time

__all__ = ["Reference", "check_ts"]


def check_ts(Ts) -> float:
    """A positive, finite sampling time: any real number (numpy scalars too, np.int64 included);
    strings, bools and complex numbers are refused rather than converted
    (:func:`symctl.validate.check_sampling_time`)."""
    return check_sampling_time(Ts)


@dataclass(frozen=True)
class Reference:
    """Joint-space reference sampled at ``t = k Ts``, k = 0..K-1.

    Attributes
    ----------
    t : (K,) time in s
    q, dq, ddq
        (K, n) position, velocity, acceleration (CTC needs all three)
    x
        (K, 3) or None, task-space position the joint reference was computed from
    name : str
    meta
        dict, how the reference was built (for the result files)
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    x: np.ndarray | None = None
    name: str = "reference"
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        t = np.asarray(self.t)
        if t.ndim != 1 or t.dtype.kind not in "fiu" or not np.all(np.isfinite(t)):
            raise InputError("Reference.t", getattr(t, "shape", t), "a 1-D array of finite times in s")
        K = len(t)
        if K >= 2:
            dt = np.diff(t)
            Ts = dt[0]
            if Ts <= 0 or np.max(np.abs(dt - Ts)) > 1e-9 * max(Ts, 1e-300) + 1e-12 * np.max(np.abs(t)):
                k = int(np.argmax(np.abs(dt - Ts)))
                raise InputError("Reference.t", f"a step of {dt[k]:.6g} s at sample {k} (first step {Ts:.6g} s)",
                                 "a uniform, increasing time grid t = t0 + k Ts (the controllers and the "
                                 "plant run at one sampling time)")
        for nm in ("q", "dq", "ddq"):
            a = getattr(self, nm)
            if a.ndim != 2 or a.shape[0] != K:
                raise ShapeError(f"Reference.{nm}", a.shape, f"({K}, n) matching t")
            if not np.all(np.isfinite(a)):
                raise InputError(f"Reference.{nm}", "non-finite values", "finite numbers")
        if self.x is not None and (np.ndim(self.x) != 2 or np.shape(self.x) != (K, 3)):
            raise ShapeError("Reference.x", self.x.shape, f"({K}, 3)")

    @property
    def n(self) -> int:
        return self.q.shape[1]

    @property
    def Ts(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    def __len__(self):
        return len(self.t)

    def window(self, k: int, horizon: int, start: int = 1):
        """q at samples k+start .. k+horizon (MPC prediction window), (horizon-start+1, n).

        Past the end the last sample is held.  A reference shorter than the horizon is an
        error (the prediction would be meaningless).
        """
        if horizon > len(self.t) - 1:
            raise InputError("horizon", horizon, f"at most len(reference) - 1 = {len(self.t) - 1} samples")
        idx = np.minimum(np.arange(k + start, k + horizon + 1), len(self.t) - 1)
        return self.q[idx]

    def with_joints(self, n_total: int, joints, hold) -> "Reference":
        """Embed a reference of the moving ``joints`` into ``n_total`` joints, others held at ``hold``."""
        q = np.tile(np.asarray(hold, dtype=float), (len(self.t), 1))
        dq = np.zeros_like(q)
        ddq = np.zeros_like(q)
        q[:, joints] = self.q
        dq[:, joints] = self.dq
        ddq[:, joints] = self.ddq
        return Reference(self.t, q, dq, ddq, self.x, self.name, dict(self.meta, joints=list(joints)))
