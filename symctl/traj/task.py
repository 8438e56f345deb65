"""Task-space paths with analytic velocity and acceleration: circle, spiral ending in a circle,
square (thesis section 4.3.4; the MICO circle of section 3.6 uses a cubic time law)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from symctl.errors import InputError

from .joint import time_grid

__all__ = ["TaskPath", "circle", "spiral_to_circle", "square", "time_law"]


@dataclass(frozen=True)
class TaskPath:
    """Sampled Cartesian path: x, dx, ddx (K, 3) at times t (K,)."""

    t: np.ndarray
    x: np.ndarray
    dx: np.ndarray
    ddx: np.ndarray
    name: str = "path"
    meta: dict = field(default_factory=dict)


def time_law(tau: np.ndarray, kind: str):
    """Normalised time law s(tau) on [0, 1] with s', s'' (rest-to-rest for cubic/quintic)."""
    tau = np.clip(tau, 0.0, 1.0)
    if kind == "linear":
        return tau, np.ones_like(tau), np.zeros_like(tau)
    if kind == "cubic":  # eq. 3.10-3.12 with zero end velocities
        return 3 * tau**2 - 2 * tau**3, 6 * tau - 6 * tau**2, 6 - 12 * tau
    if kind == "quintic":  # eq. 3.13-3.14 with zero end velocities and accelerations
        return (10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4,
                60 * tau - 180 * tau**2 + 120 * tau**3)
    raise InputError("timing", kind, "'linear', 'cubic' or 'quintic'")


def _plane(normal):
    nrm = np.asarray(normal, dtype=float)
    if nrm.shape != (3,) or np.linalg.norm(nrm) == 0:
        raise InputError("normal", normal, "a non-zero 3-vector")
    nrm = nrm / np.linalg.norm(nrm)
    a = np.array([1.0, 0, 0]) if abs(nrm[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(nrm, a)
    u /= np.linalg.norm(u)
    return u, np.cross(nrm, u)


def _check_pos(name, v):
    if not np.isfinite(v) or v <= 0:
        raise InputError(name, v, "a positive number")


def circle(center, radius, duration, Ts, turns=1.0, normal=(0, 0, 1), phase=0.0, timing="linear",
           name="circle") -> TaskPath:
    """``turns`` revolutions of a circle in the plane normal to ``normal`` in ``duration`` s."""
    _check_pos("radius", radius)
    t = time_grid(duration, Ts)
    u, v = _plane(normal)
    s, ds, dds = time_law(t / duration, timing)
    th = 2 * np.pi * turns * s + phase
    dth = 2 * np.pi * turns * ds / duration
    ddth = 2 * np.pi * turns * dds / duration**2
    c, sn = np.cos(th)[:, None], np.sin(th)[:, None]
    x = np.asarray(center, float) + radius * (c * u + sn * v)
    dx = radius * dth[:, None] * (-sn * u + c * v)
    ddx = radius * (ddth[:, None] * (-sn * u + c * v) - dth[:, None] ** 2 * (c * u + sn * v))
    return TaskPath(t, x, dx, ddx, name, {"kind": "circle", "center": list(map(float, center)),
                                          "radius": radius, "turns": turns, "duration": duration,
                                          "normal": list(map(float, normal)), "timing": timing})


def spiral_to_circle(center, r_start, radius, spiral_time, circle_time, Ts, turns_per_second=0.25,
                     normal=(0, 0, 1), name="spiral-to-circle") -> TaskPath:
    """Spiral whose radius grows smoothly (quintic law) from ``r_start`` to ``radius`` during
    ``spiral_time`` s, then a circle of that radius for ``circle_time`` s, at a constant angular
    rate of ``turns_per_second``.  Position, velocity and acceleration are continuous."""
    _check_pos("radius", radius)
    if r_start < 0:
        raise InputError("r_start", r_start, "a non-negative radius")
    t = time_grid(spiral_time + circle_time, Ts)
    u, v = _plane(normal)
    w = 2 * np.pi * turns_per_second
    sg, dsg, ddsg = time_law(t / spiral_time, "quintic")
    r = r_start + (radius - r_start) * sg
    dr = (radius - r_start) * dsg / spiral_time
    ddr = (radius - r_start) * ddsg / spiral_time**2
    th = w * t
    c, sn = np.cos(th)[:, None], np.sin(th)[:, None]
    e_r, e_t = c * u + sn * v, -sn * u + c * v
    x = np.asarray(center, float) + r[:, None] * e_r
    dx = dr[:, None] * e_r + (r * w)[:, None] * e_t
    ddx = (ddr - r * w**2)[:, None] * e_r + (2 * dr * w)[:, None] * e_t
    return TaskPath(t, x, dx, ddx, name, {"kind": "spiral_to_circle", "center": list(map(float, center)),
                                          "r_start": r_start, "radius": radius, "spiral_time": spiral_time,
                                          "circle_time": circle_time, "turns_per_second": turns_per_second,
                                          "normal": list(map(float, normal))})


def square(center, side, side_time, Ts, normal=(0, 0, 1), timing="quintic", name="square") -> TaskPath:
    """Square of side ``side`` centred at ``center``; each side takes ``side_time`` s with a
    rest-to-rest time law (the end-effector stops at the corners, so velocity is continuous)."""
    _check_pos("side", side)
    u, v = _plane(normal)
    h = side / 2
    corners = [np.asarray(center, float) + h * (a * u + b * v) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))]
    t = time_grid(4 * side_time, Ts)
    seg = np.minimum((t // side_time).astype(int), 3)
    tau = (t - seg * side_time) / side_time
    tau[-1] = 1.0
    s, ds, dds = time_law(tau, timing)
    P0 = np.array([corners[i] for i in seg])
    D = np.array([corners[i + 1] - corners[i] for i in seg])
    x = P0 + s[:, None] * D
    dx = (ds / side_time)[:, None] * D
    ddx = (dds / side_time**2)[:, None] * D
    return TaskPath(t, x, dx, ddx, name, {"kind": "square", "center": list(map(float, center)), "side": side,
                                          "side_time": side_time, "normal": list(map(float, normal)),
                                          "timing": timing})
