"""Han's tracking differentiator (TD), the first component of ADRC (thesis section 3.4.2).

The TD "constructs the reference input and manages the transient": it turns a (possibly
discontinuous) reference r into a smooth v1 that reaches r as fast as an acceleration bound r0
allows, with v2 its derivative.  Discrete form (Han 2009, eq. of the discrete time-optimal
synthesis function ``fhan``)::

    v1(k+1) = v1(k) + Ts v2(k)
    v2(k+1) = v2(k) + Ts fhan(v1(k) - r(k), v2(k), r0, h0)

``fhan(x1, x2, r0, h0)``: d = r0 h0^2, a0 = h0 x2, y = x1 + a0, a1 = sqrt(d (d + 8|y|)),
a2 = a0 + sgn(y) (a1 - d) / 2, a = (a0 + y - a2) fsg(y, d) + a2,
fhan = -r0 (a / d - sgn(a)) fsg(a, d) - r0 sgn(a), with fsg(x, d) = (sgn(x + d) - sgn(x - d)) / 2.

For a step of height R from rest it approximates the continuous time-optimal (bang-bang)
transition: v1 = r0 t^2 / 2 up to T/2, R - r0 (T - t)^2 / 2 up to T = 2 sqrt(R / r0), then R
(tested).  The thesis names the TD but gives neither its form nor its parameters, and its NNMPC
takes the reference directly (Algorithm 2), so the studies do not use it by default.
"""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError
from symctl.validate import check_float, check_sampling_time

__all__ = ["fhan", "TrackingDifferentiator"]


def fhan(x1, x2, r0, h0):
    """Han's discrete time-optimal synthesis function (vectorised)."""
    x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
    d = r0 * h0 * h0
    a0 = h0 * x2
    y = x1 + a0
    a1 = np.sqrt(d * (d + 8.0 * np.abs(y)))
    a2 = a0 + np.sign(y) * (a1 - d) / 2.0
    sy = (np.sign(y + d) - np.sign(y - d)) / 2.0
    a = (a0 + y - a2) * sy + a2
    sa = (np.sign(a + d) - np.sign(a - d)) / 2.0
    return -r0 * (a / d - np.sign(a)) * sa - r0 * np.sign(a)


class TrackingDifferentiator:
    """Per-joint TD with acceleration bound ``r0`` (units of the signal / s^2) and filter factor
    ``h0`` (s, default Ts; larger h0 smooths more)."""

    def __init__(self, r0, Ts: float, h0: float | None = None):
        self.r0 = np.atleast_1d(np.asarray(r0, float))
        if not np.all(np.isfinite(self.r0)) or np.any(self.r0 <= 0):
            raise InputError("r0", np.asarray(r0).tolist(), "positive acceleration bounds")
        Ts = check_sampling_time(Ts)
        self.Ts = float(Ts)
        self.h0 = self.Ts if h0 is None else check_float("h0", h0, -np.inf, np.inf)
        if self.h0 <= 0:
            raise InputError("h0", h0, "a positive filter factor (s)")
        self.v1 = self.v2 = None

    def reset(self, v1, v2=None):
        self.v1 = np.array(v1, float)
        self.v2 = np.zeros_like(self.v1) if v2 is None else np.array(v2, float)

    def step(self, r):
        """Advance one sample towards r; returns (v1, v2, acceleration) *before* the update."""
        if self.v1 is None:
            raise InputError("TrackingDifferentiator", "not reset", "reset(v1) before step()")
        acc = fhan(self.v1 - np.asarray(r, float), self.v2, self.r0, self.h0)
        out = (self.v1.copy(), self.v2.copy(), acc)
        self.v1 = self.v1 + self.Ts * self.v2
        self.v2 = self.v2 + self.Ts * acc
        return out

    def filter(self, reference, q0=None):
        """A new :class:`~symctl.traj.Reference` (q = v1, dq = v2, ddq = fhan) shaped from ``reference``,
        starting at ``q0`` (default the reference's first sample) at rest."""
        from symctl.traj import Reference

        q = np.asarray(reference.q, float)
        self.reset(q[0] if q0 is None else q0)
        V1, V2, A = (np.empty_like(q) for _ in range(3))
        for k in range(len(q)):
            V1[k], V2[k], A[k] = self.step(q[k])
        return Reference(reference.t.copy(), V1, V2, A, None, name=f"TD({reference.name})",
                         meta=dict(getattr(reference, "meta", {}) or {}, td={"r0": self.r0.tolist(), "h0": self.h0}))
