"""Joint-space references: multi-step, sinusoid, cubic and quintic point-to-point (eq. 3.10-3.14)."""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError
from symctl.validate import real_array

from .reference import Reference, check_ts

__all__ = ["time_grid", "multi_step", "sinusoid", "cubic_coefficients", "quintic_coefficients",
           "polynomial", "point_to_point"]


def time_grid(duration, Ts) -> np.ndarray:
    Ts = check_ts(Ts)
    if not np.isfinite(duration) or duration <= 0:
        raise InputError("duration", duration, "a positive duration in seconds")
    K = int(round(duration / Ts)) + 1
    return np.arange(K) * Ts


def multi_step(setpoints, durations, Ts, name="multi-step") -> Reference:
    """Piecewise-constant set-points: ``setpoints[i]`` (n,) held for ``durations[i]`` seconds.

    Velocity and acceleration are zero (a step has no finite derivative; controllers see the
    jump in the position error).
    """
    sp = np.atleast_2d(real_array("setpoints", setpoints, "set-points (one row of n joint values each)"))
    dur = real_array("durations", durations, "durations in s").reshape(-1)
    if sp.ndim != 2:
        raise InputError("setpoints", f"an array of shape {sp.shape}", "a list of set-points, each with one value per joint")
    if sp.shape[0] != dur.size:
        raise InputError("durations", durations, f"one duration per set-point ({sp.shape[0]})")
    if np.any(dur <= 0):
        raise InputError("durations", durations, "positive durations")
    t = time_grid(dur.sum(), Ts)
    edges = np.concatenate([[0.0], np.cumsum(dur)])
    idx = np.clip(np.searchsorted(edges, t + 1e-12 * Ts, side="right") - 1, 0, sp.shape[0] - 1)
    q = sp[idx]
    z = np.zeros_like(q)
    return Reference(t, q, z, z.copy(), name=name,
                     meta={"kind": "multi_step", "setpoints": sp.tolist(), "durations": dur.tolist()})


def sinusoid(amplitude, frequency, duration, Ts, offset=0.0, phase=0.0, name="sinusoid") -> Reference:
    """``q_i(t) = offset_i + A_i sin(2 pi f_i t + phase_i)`` with exact derivatives (f in Hz)."""
    t = time_grid(duration, Ts)
    A, f, o, ph = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (amplitude, frequency, offset, phase))
    n = max(A.size, f.size, o.size, ph.size)
    A, f, o, ph = (np.broadcast_to(v, (n,)) for v in (A, f, o, ph))
    if np.any(f < 0):
        raise InputError("frequency", frequency, "non-negative frequencies in Hz")
    w = 2 * np.pi * f
    arg = np.outer(t, w) + ph
    q = o + A * np.sin(arg)
    dq = A * w * np.cos(arg)
    ddq = -A * w**2 * np.sin(arg)
    return Reference(t, q, dq, ddq, name=name,
                     meta={"kind": "sinusoid", "amplitude": A.tolist(), "frequency_hz": f.tolist(),
                           "offset": o.tolist(), "phase": ph.tolist()})


def cubic_coefficients(t0, tf, q0, qf, v0=0.0, vf=0.0) -> np.ndarray:
    """Solve eq. (3.12) for a_0..a_3 (one column per joint)."""
    if not tf > t0:
        raise InputError("tf", tf, f"a final time greater than t0 = {t0}")
    A = np.array([[1, t0, t0**2, t0**3], [0, 1, 2 * t0, 3 * t0**2],
                  [1, tf, tf**2, tf**3], [0, 1, 2 * tf, 3 * tf**2]], dtype=float)
    b = np.vstack(np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float)) for v in (q0, v0, qf, vf))))
    return np.linalg.solve(A, b)


def quintic_coefficients(t0, tf, q0, qf, v0=0.0, vf=0.0, a0=0.0, af=0.0) -> np.ndarray:
    """Solve eq. (3.14) for a_0..a_5 (one column per joint)."""
    if not tf > t0:
        raise InputError("tf", tf, f"a final time greater than t0 = {t0}")
    def rows(t):
        return [[1, t, t**2, t**3, t**4, t**5], [0, 1, 2 * t, 3 * t**2, 4 * t**3, 5 * t**4],
                [0, 0, 2, 6 * t, 12 * t**2, 20 * t**3]]
    r0, rf = rows(t0), rows(tf)
    A = np.array([r0[0], r0[1], r0[2], rf[0], rf[1], rf[2]], dtype=float)
    b = np.vstack(np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float)) for v in (q0, v0, a0, qf, vf, af))))
    return np.linalg.solve(A, b)


def polynomial(coeffs: np.ndarray, t: np.ndarray):
    """Evaluate q, dq, ddq (eq. 3.10/3.11/3.13) of coefficient columns at times t."""
    deg = coeffs.shape[0] - 1
    P = np.vander(t, deg + 1, increasing=True)
    k = np.arange(deg + 1)
    dP = np.zeros_like(P)
    dP[:, 1:] = P[:, :-1] * k[1:]
    ddP = np.zeros_like(P)
    ddP[:, 2:] = P[:, :-2] * (k[2:] * (k[2:] - 1))
    return P @ coeffs, dP @ coeffs, ddP @ coeffs


def point_to_point(q0, qf, duration, Ts, kind="quintic", hold=0.0, name=None) -> Reference:
    """Cubic (eq. 3.10-3.12) or quintic (eq. 3.13-3.14) move from rest to rest, then ``hold`` s."""
    t = time_grid(duration + hold, Ts)
    if kind == "cubic":
        c = cubic_coefficients(0.0, duration, q0, qf)
    elif kind == "quintic":
        c = quintic_coefficients(0.0, duration, q0, qf)
    else:
        raise InputError("kind", kind, "'cubic' or 'quintic'")
    q, dq, ddq = polynomial(c, np.minimum(t, duration))
    moving = t <= duration
    dq[~moving] = 0.0
    ddq[~moving] = 0.0
    return Reference(t, q, dq, ddq, name=name or f"{kind} point-to-point",
                     meta={"kind": kind, "q0": np.atleast_1d(q0).tolist(), "qf": np.atleast_1d(qf).tolist(),
                           "duration": duration, "hold": hold})
