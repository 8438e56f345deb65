"""Archimedes optimization algorithm (Hashim et al. 2021), as written in thesis eq. (2.14)-(2.23).

Constants default to thesis Table 2.4 (C1 = 2, C2 = 6, C3 = 2, C4 = 0.5, l = 0.1, u = 0.9, the
values Hashim et al. suggest for engineering problems).  Faithfulness notes:

* TF = exp((s - s_max) / s_max) (eq. 2.16): TF <= 0.5 for s <= s_max (1 - ln 2), so the
  exploration phase really runs in the first ~31 % of the iterations (an implementation with
  TF = exp(s / s_max) >= 1 never explores).
* Initial densities and volumes are uniform in [0, 1] (eq. 2.14), not in the search bounds.
* Positions are replaced unconditionally (no greedy selection, as in the paper); the best
  object so far (position, density, volume, acceleration) is kept.
* The normalised acceleration (eq. 2.20) is stored and used in the next iteration's eq. 2.18 /
  2.19, as in Hashim et al.'s reference code; min / max in eq. 2.20 are taken over the
  population per dimension.
* Algorithm 1 of the thesis lists eq. 2.15 twice per iteration (lines 15 and 24); the paper and
  the thesis's flowchart update densities and volumes once, our default.  ``density_updates=2``
  runs the listing literally: the second update (fresh random numbers, drawn after the
  iteration's others) follows the acceleration's normalisation, and its densities and volumes
  are the ones kept for the next iteration (numpy only: the compiled and C solvers follow the
  paper).
* New positions are clipped to the bounds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from symctl.errors import InputError

from .base import Optimizer, PopulationState, register, check_float

__all__ = ["AOA", "AOAState"]


#: the object's properties whose values the best object carries with it
_CARRIED = ("den", "vol", "acc")


def _other_index(rng, M, P):
    """A random index != j for every (problem, object j)."""
    r = rng.integers(0, P - 1, size=(M, P))
    return r + (r >= np.arange(P))


@dataclass
class AOAState(PopulationState):
    """The objects: positions ``x`` (costs ``f``), densities, volumes, normalised accelerations,
    those of the best object, and the phase of every iteration so far."""

    den: np.ndarray = None  #: (M, P, D) densities (eq. 2.14, 2.15)
    vol: np.ndarray = None  #: (M, P, D) volumes
    acc: np.ndarray = None  #: (M, P, D) normalised accelerations (eq. 2.20)
    best_den: np.ndarray = None  #: (M, D) the best object's density
    best_vol: np.ndarray = None  #: (M, D) its volume
    best_acc: np.ndarray = None  #: (M, D) its acceleration
    phases: list = field(default_factory=list)  #: "exploration" / "exploitation" per iteration (eq. 2.16)

    def traces(self) -> dict:
        return {"phases": list(self.phases)}


@register
class AOA(Optimizer):
    name = "AOA"

    def __init__(self, c1: float = 2.0, c2: float = 6.0, c3: float = 2.0, c4: float = 0.5,
                 acc_low: float = 0.1, acc_high: float = 0.9, tf_switch: float = 0.5, density_updates: int = 1):
        self.c1 = check_float("c1", c1, 0.0, 10.0, lo_open=True)
        self.c2 = check_float("c2", c2, 0.0, 20.0, lo_open=True)
        self.c3 = check_float("c3", c3, 0.0, 10.0, lo_open=True)
        self.c4 = check_float("c4", c4, 0.0, 1.0)
        self.acc_low = check_float("acc_low (l)", acc_low, 0.0, 1.0)
        self.acc_high = check_float("acc_high (u)", acc_high, 0.0, 1.0, lo_open=True)
        self.tf_switch = check_float("tf_switch", tf_switch, 0.0, 1.0, lo_open=True)
        if isinstance(density_updates, bool) or density_updates not in (1, 2):
            raise InputError("density_updates", density_updates,
                             "1 (eq. 2.15 once per iteration, the paper) or 2 (Algorithm 1's listing, lines 15 and 24)")
        self.density_updates = int(density_updates)

    @staticmethod
    def phase_constants(s, s_max) -> tuple:
        """(TF, d) of iteration s: the transfer operator (eq. 2.16) and the density decreasing factor
        (eq. 2.17), as every AOA implementation here computes them."""
        return np.exp((s - s_max) / s_max), np.exp((s_max - s) / s_max) - s / s_max

    @staticmethod
    def draw_init(rng, M, P, D) -> dict:
        """Every random number of the initialisation (eq. 2.14), in a fixed order."""
        return {"r_x": rng.random((M, P, D)), "den": rng.random((M, P, D)), "vol": rng.random((M, P, D)),
                "r_acc": rng.random((M, P, D))}

    @staticmethod
    def draw_iter(rng, M, P, D) -> dict:
        """Every random number of one iteration, in a fixed order (both phases draw all, so the
        stream does not depend on the phase, and a compiled solver can take them as input)."""
        return {"r_den": rng.random((M, P, D)), "r_vol": rng.random((M, P, D)), "mr": _other_index(rng, M, P),
                "r_pos": rng.random((M, P, D)), "pr": _other_index(rng, M, P), "r_F": rng.random((M, P, 1))}

    def init(self, rng, lower, upper, M, P, D, evaluate, draws=None):
        r = draws or self.draw_init(rng, M, P, D)
        lo, hi = lower[:, None, :], upper[:, None, :]
        x = lo + r["r_x"] * (hi - lo)                        # eq. 2.14
        den = r["den"].copy()                                # eq. 2.14
        vol = r["vol"].copy()                                # eq. 2.14
        acc = lo + r["r_acc"] * (hi - lo)                    # eq. 2.14
        f = evaluate(x)
        # start from object 0 so the best is a member of the population even if every cost is inf
        st = AOAState(x=x, f=f, best_x=x[:, 0].copy(), best_f=np.full(M, np.inf), den=den, vol=vol, acc=acc,
                      best_den=den[:, 0].copy(), best_vol=vol[:, 0].copy(), best_acc=acc[:, 0].copy())
        st.keep_best(carried=_CARRIED)
        return st

    def evolve(self, st, s, s_max, rng, lower, upper, evaluate, draws=None):
        M, P, D = st.x.shape
        if draws is not None and self.density_updates != 1:
            raise InputError("density_updates", self.density_updates, "1 with precomputed draws (the compiled stream)")
        r = draws or self.draw_iter(rng, M, P, D)
        TF, d = self.phase_constants(s, s_max)                              # eq. 2.16, 2.17
        bden, bvol, bacc, bx = (a[:, None, :] for a in (st.best_den, st.best_vol, st.best_acc, st.best_x))
        den = st.den + r["r_den"] * (bden - st.den)                         # eq. 2.15
        vol = st.vol + r["r_vol"] * (bvol - st.vol)                         # eq. 2.15
        explore = TF <= self.tf_switch
        m = np.arange(M)[:, None]
        if explore:
            mr = r["mr"]
            acc = (st.den[m, mr] + st.vol[m, mr] * st.acc[m, mr]) / (den * vol)            # eq. 2.18
        else:
            acc = (bden + bvol * bacc) / (den * vol)                                       # eq. 2.19
        amin = acc.min(axis=1, keepdims=True)
        amax = acc.max(axis=1, keepdims=True)
        span = np.where(amax > amin, amax - amin, 1.0)
        acc_n = self.acc_high * (acc - amin) / span + self.acc_low                          # eq. 2.20
        if self.density_updates == 2:  # Algorithm 1, line 24: eq. 2.15 again, before the positions
            den = den + rng.random((M, P, D)) * (bden - den)                                # eq. 2.15
            vol = vol + rng.random((M, P, D)) * (bvol - vol)                                # eq. 2.15
        x = st.x
        if explore:
            pr = st.x[m, r["pr"]]
            x_new = x + self.c1 * r["r_pos"] * acc_n * d * (pr - x)                        # eq. 2.21
        else:
            F = np.where(2 * r["r_F"] - self.c4 <= 0.5, 1.0, -1.0)                         # eq. 2.23
            x_new = bx + F * self.c2 * r["r_pos"] * acc_n * d * (self.c3 * TF * bx - x)    # eq. 2.22
        x_new = np.clip(x_new, lower[:, None, :], upper[:, None, :])
        st.x, st.den, st.vol, st.acc, st.f = x_new, den, vol, acc_n, evaluate(x_new)
        st.phases.append("exploration" if explore else "exploitation")
        st.keep_best(carried=_CARRIED)
        return st
