"""Particle swarm optimization with inertia damping (thesis Table 2.3: c1 = c2 = 2, w = 1,
w_d = 0.99).

``v <- w v + c1 r1 (p_best - x) + c2 r2 (g_best - x)``, clamped to ``vmax = v_clamp (ub - lb)``
(ASSUMPTION: the thesis gives no clamp; default 0.2), ``x <- clip(x + v)``, ``w <- w_d w``.
Velocities start at zero.  Personal and global bests are kept greedily.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Optimizer, PopulationState, register, check_float

__all__ = ["PSO", "PSOState"]


@dataclass
class PSOState(PopulationState):
    """The swarm: positions ``x`` (costs ``f``), velocities, personal bests, the inertia weight."""

    v: np.ndarray = None  #: (M, P, D) velocities
    pb_x: np.ndarray = None  #: (M, P, D) each particle's best position
    pb_f: np.ndarray = None  #: (M, P) its cost
    w: float = 1.0  #: the inertia weight of the next iteration (w_damping^s w)


@register
class PSO(Optimizer):
    name = "PSO"

    def __init__(self, c1: float = 2.0, c2: float = 2.0, w: float = 1.0, w_damping: float = 0.99,
                 v_clamp: float = 0.2):
        self.c1 = check_float("c1", c1, 0.0, 10.0)
        self.c2 = check_float("c2", c2, 0.0, 10.0)
        self.w = check_float("w", w, 0.0, 2.0)
        self.w_damping = check_float("w_damping", w_damping, 0.0, 1.0, lo_open=True)
        self.v_clamp = check_float("v_clamp", v_clamp, 0.0, 1.0, lo_open=True)

    @staticmethod
    def draw_init(rng, M, P, D) -> np.ndarray:
        """The initialisation's random numbers (positions)."""
        return rng.random((M, P, D))

    @staticmethod
    def draw_iter(rng, M, P, D) -> tuple:
        """One iteration's random numbers, in order: r1, r2 (a compiled solver takes them as input)."""
        return rng.random((M, P, D)), rng.random((M, P, D))

    def init(self, rng, lower, upper, M, P, D, evaluate):
        lo, hi = lower[:, None, :], upper[:, None, :]
        x = lo + self.draw_init(rng, M, P, D) * (hi - lo)
        f = evaluate(x)
        st = PSOState(x=x, f=f, best_x=x[:, 0].copy(), best_f=np.full(M, np.inf), v=np.zeros_like(x), pb_x=x.copy(),
                      pb_f=f.copy(), w=self.w)
        st.keep_best()
        return st

    def evolve(self, st, it, iterations, rng, lower, upper, evaluate):
        M, P, D = st.x.shape
        vmax = (self.v_clamp * (upper - lower))[:, None, :]
        r1, r2 = self.draw_iter(rng, M, P, D)
        v = st.w * st.v + self.c1 * r1 * (st.pb_x - st.x) + self.c2 * r2 * (st.best_x[:, None] - st.x)
        v = np.clip(v, -vmax, vmax)
        x = np.clip(st.x + v, lower[:, None, :], upper[:, None, :])
        f = evaluate(x)
        imp = f < st.pb_f
        st.pb_x = np.where(imp[..., None], x, st.pb_x)
        st.pb_f = np.where(imp, f, st.pb_f)
        st.keep_best(st.pb_x, st.pb_f)
        st.x, st.f, st.v, st.w = x, f, v, st.w * self.w_damping
        return st
