"""Teaching-learning-based optimization (Rao, Savsani, Vakharia 2011).

Teacher phase: ``x' = x + r (teacher - T_F mean)``, T_F uniformly 1 or 2; learner phase: each
learner moves towards a better random partner or away from a worse one.  Both phases accept a
move only if it improves the learner (greedy), so each iteration costs 2P evaluations.
"""

from __future__ import annotations

import numpy as np

from .aoa import _other_index
from .base import Optimizer, PopulationState, register

__all__ = ["TLBO"]


@register
class TLBO(Optimizer):
    name = "TLBO"

    @staticmethod
    def draw_init(rng, M, P, D) -> np.ndarray:
        """The initialisation's random numbers (positions)."""
        return rng.random((M, P, D))

    @staticmethod
    def draw_iter(rng, M, P, D) -> dict:
        """One iteration's random numbers, in order (the evaluations between them draw none, so
        drawing them first gives the same stream): the teaching factors T_F in {1, 2} (M, P, 1),
        the teacher phase's r, the learners' partners, the learner phase's r."""
        return {"TF": rng.integers(1, 3, size=(M, P, 1)), "r_teacher": rng.random((M, P, D)),
                "partner": _other_index(rng, M, P), "r_learner": rng.random((M, P, D))}

    def init(self, rng, lower, upper, M, P, D, evaluate):
        lo, hi = lower[:, None, :], upper[:, None, :]
        x = lo + self.draw_init(rng, M, P, D) * (hi - lo)
        st = PopulationState(x=x, f=evaluate(x), best_x=x[:, 0].copy(), best_f=np.full(M, np.inf))
        st.keep_best()
        return st

    @staticmethod
    def _accept(st, x_new, f_new):
        imp = f_new < st.f
        st.x = np.where(imp[..., None], x_new, st.x)
        st.f = np.where(imp, f_new, st.f)

    def evolve(self, st, it, iterations, rng, lower, upper, evaluate):
        M, P, D = st.x.shape
        r = self.draw_iter(rng, M, P, D)
        lo, hi = lower[:, None, :], upper[:, None, :]
        x = st.x
        m = np.arange(M)
        teacher = x[m, np.argmin(st.f, axis=1)][:, None, :]
        mean = x.mean(axis=1, keepdims=True)
        x_new = np.clip(x + r["r_teacher"] * (teacher - r["TF"] * mean), lo, hi)         # teacher phase
        self._accept(st, x_new, evaluate(x_new))
        x, f = st.x, st.f
        partner = r["partner"]
        xp, fp = x[m[:, None], partner], f[m[:, None], partner]
        direction = np.where((f < fp)[..., None], x - xp, xp - x)
        x_new = np.clip(x + r["r_learner"] * direction, lo, hi)                          # learner phase
        self._accept(st, x_new, evaluate(x_new))
        st.keep_best()
        return st
