"""Trapezoidal velocity profiles through via points (thesis 3.3.2a; the SCARA pick-and-place).

Each segment between consecutive via points is a rest-to-rest move of every joint with three
phases: constant acceleration ``a``, cruise at ``v``, constant deceleration ``-a``.  A joint
alone covers ``d`` in the least time

    T = |d| / v_max + v_max / a_max     if |d| >= v_max^2 / a_max   (it reaches v_max),
    T = 2 sqrt(|d| / a_max)             otherwise                    (a triangle, peak sqrt(a |d|));

the joints are synchronised on the slowest one (the segment's duration, rounded up to a whole
number of samples so that every via point falls on a sample) and each keeps its ``a_max`` with
the cruise speed that fits the common duration, ``v = (a T - sqrt(a^2 T^2 - 4 a |d|)) / 2`` (at
most its ``v_max``).  A ``dwell`` holds each via point (the pick and the place).
"""

from __future__ import annotations

import warnings

import numpy as np

from symctl.errors import InputError, ShapeError, SymctlWarning
from symctl.validate import check_float, real_array

from .reference import Reference, check_ts

__all__ = ["trapezoidal", "segment_time"]


def segment_time(distance, v_max, a_max) -> np.ndarray:
    """The least time of a rest-to-rest trapezoidal move of ``distance`` (elementwise)."""
    d = np.abs(np.asarray(distance, float))
    full = d >= v_max ** 2 / a_max
    return np.where(full, d / v_max + v_max / a_max, 2.0 * np.sqrt(d / a_max))


def _limits(name, value, n):
    a = real_array(name, value, "limits")
    if a.ndim > 1 or (a.ndim == 1 and a.size not in (1, n)):
        raise ShapeError(name, a.shape, f"a scalar or ({n},) (one limit per joint)")
    a = np.broadcast_to(a, (n,)).astype(float)
    if np.any(a <= 0):
        raise InputError(name, a.tolist(), "positive limits")
    return a


def trapezoidal(via_points, v_max, a_max, Ts, dwell: float = 0.0, name: str = "trapezoidal") -> Reference:
    """Joint reference through ``via_points`` (P >= 2, n) with per-joint speed / acceleration limits.

    Returns a :class:`Reference` sampled at ``Ts``: position, velocity and the piecewise
    constant acceleration (the value of the phase a sample starts).  ``dwell`` (s, >= 0) holds
    each via point after it is reached (and the first one before the first move).
    ``meta["arrival"]``: the time each via point is reached (0 for the first; sample times);
    ``meta["segments"][k]["start"]``: when move k leaves via point k.
    """
    Ts = check_ts(Ts)
    P = np.atleast_2d(real_array("via_points", via_points, "via points (one row of n joint values each)"))
    if P.ndim != 2 or P.shape[0] < 2:
        raise ShapeError("via_points", P.shape, "(P, n) with at least 2 via points")
    n = P.shape[1]
    vm, am = _limits("v_max", v_max, n), _limits("a_max", a_max, n)
    dwell = check_float("dwell", dwell, 0.0, np.inf, hi_open=True)
    n_dwell = int(round(dwell / Ts))
    if dwell > 0 and n_dwell == 0:
        warnings.warn(f"trapezoidal: dwell = {dwell:g} s rounds to no sample at Ts = {Ts:g} s: the reference does "
                      "not dwell", SymctlWarning, stacklevel=2)
    # per segment: (its samples, per-joint acceleration and cruise speed, signs)
    pieces_q, pieces_dq, pieces_ddq = [np.tile(P[0], (n_dwell, 1))], [np.zeros((n_dwell, n))], [np.zeros((n_dwell, n))]
    segments = []
    arrival, start = [0.0], n_dwell * Ts  # when each via point is reached; when the current move starts
    for k in range(P.shape[0] - 1):
        d = P[k + 1] - P[k]
        T_min = float(np.max(segment_time(d, vm, am)))
        N = max(1, int(np.ceil(T_min / Ts - 1e-9)))  # samples of the move (the via point at sample N)
        if T_min > 0 and T_min < Ts:
            warnings.warn(f"trapezoidal: move {k} takes {T_min:g} s, less than Ts = {Ts:g} s: it becomes a one-sample "
                          "step whose velocity and acceleration exceed v_max / a_max", SymctlWarning, stacklevel=2)
        T = N * Ts
        ad = np.abs(d)
        # the cruise speed that covers |d| in T with acceleration a_max: the smaller root of
        # v^2 - a T v + a |d| = 0, written 2 a |d| / (a T + sqrt(.)) (no cancellation)
        disc = np.maximum(am ** 2 * T ** 2 - 4.0 * am * ad, 0.0)
        v = 2.0 * am * ad / (am * T + np.sqrt(disc))
        ta = np.where(ad > 0, v / am, 0.0)
        t = np.arange(N) * Ts  # samples of this move, the via point k+1 is the next move's first sample
        acc = t[:, None] < ta
        dec = t[:, None] >= T - ta
        pos = np.where(acc, 0.5 * am * t[:, None] ** 2,
                       np.where(dec, ad - 0.5 * am * (T - t[:, None]) ** 2, 0.5 * am * ta ** 2 + v * (t[:, None] - ta)))
        vel = np.where(acc, am * t[:, None], np.where(dec, am * (T - t[:, None]), v))
        accel = np.where(acc, am, np.where(dec, -am, 0.0))
        s = np.sign(d)
        pieces_q.append(P[k] + s * pos)
        pieces_dq.append(s * vel)
        pieces_ddq.append(s * accel)
        # the dwell at via point k+1 (the last via point is appended below)
        if k < P.shape[0] - 2:
            pieces_q.append(np.tile(P[k + 1], (n_dwell, 1)))
            pieces_dq.append(np.zeros((n_dwell, n)))
            pieces_ddq.append(np.zeros((n_dwell, n)))
        segments.append({"duration": T, "minimum": T_min, "cruise": v.tolist(), "start": start})
        arrival.append(start + T)
        start = start + T + n_dwell * Ts
    last = n_dwell + 1  # the final via point, held for the dwell
    pieces_q.append(np.tile(P[-1], (last, 1)))
    pieces_dq.append(np.zeros((last, n)))
    pieces_ddq.append(np.zeros((last, n)))
    q, dq, ddq = (np.vstack(p) for p in (pieces_q, pieces_dq, pieces_ddq))
    t = np.arange(q.shape[0]) * Ts
    return Reference(t, q, dq, ddq, name=name,
                     meta={"kind": "trapezoidal", "via_points": P.tolist(), "v_max": vm.tolist(), "a_max": am.tolist(),
                           "dwell": dwell, "segments": segments, "arrival": arrival})
