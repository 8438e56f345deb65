"""AOA as one compiled CasADi function: the whole solve (init + s_max iterations) in C.

For small problems solved at every sampling instant (NNMPC), numpy's per-call overhead dominates
the Python :class:`~symctl.optim.aoa.AOA` (a few ms per solve for P = 8, s_max = 10).  Here the
same equations (2.14-2.23), the same phase schedule and the same random numbers (drawn by
:meth:`AOA.draw_init` / :meth:`AOA.draw_iter` and passed in as one vector) are built into an MX
graph around the problem's cost function (``cost.map(P)``), code-generated and compiled once;
one call then solves one problem (or, mapped, one per run).  Given the same seed it returns the
same solution as ``minimize_many(..., method=AOA(...))`` (tested).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .aoa import AOA

__all__ = ["aoa_solve_function", "pack_draws", "pack_draws_fast", "other_index_from_uniform", "n_random"]


def n_random(P: int, D: int, S: int) -> int:
    return 4 * P * D + S * (3 * P * D + 2 * P * P + P)


def _onehot(idx: np.ndarray, P: int) -> np.ndarray:
    """(M, P) indices -> (M, P, P) with [m, i, j] = 1 if idx[m, j] == i (column j selects row idx_j)."""
    M = idx.shape[0]
    out = np.zeros((M, P, P))
    out[np.arange(M)[:, None], idx, np.arange(P)[None, :]] = 1.0
    return out


def pack_draws(rng: np.random.Generator, M: int, P: int, D: int, S: int) -> np.ndarray:
    """The random numbers of M solves, (M, n_random), in the order AOA.solve draws them.

    Matrices are stored column-major with objects as columns (D x P), as the graph expects.
    """
    def dp(a):  # (M, P, D) row-major == (M, D x P column-major): object j is column j
        return a.reshape(M, -1)

    init = AOA.draw_init(rng, M, P, D)
    parts = [dp(init[k]) for k in ("r_x", "den", "vol", "r_acc")]
    for _ in range(S):
        r = AOA.draw_iter(rng, M, P, D)
        parts += [dp(r["r_den"]), dp(r["r_vol"]), _onehot(r["mr"], P).transpose(0, 2, 1).reshape(M, -1),
                  dp(r["r_pos"]), _onehot(r["pr"], P).transpose(0, 2, 1).reshape(M, -1), r["r_F"].reshape(M, -1)]
    return np.concatenate(parts, axis=1)


def aoa_solve_function(cost: ca.Function, P: int, S: int, aoa: AOA | None = None) -> ca.Function:
    """solve(p, lo, hi, rand) -> (x_best, f_best) for ``cost(x (D), p (n_p)) -> J``."""
    aoa = aoa or AOA()
    D, n_p = cost.size1_in(0), cost.size1_in(1)
    p = ca.MX.sym("p", n_p)
    lo = ca.MX.sym("lo", D)
    hi = ca.MX.sym("hi", D)
    rand = ca.MX.sym("rand", n_random(P, D, S))
    o = [0]

    def take(rows, cols):
        m = rows * cols
        # numpy (P, D) row-major blocks read as D x P column-major: object j is column j
        blk = ca.reshape(rand[o[0]:o[0] + m], rows, cols)
        o[0] += m
        return blk

    Jmap = cost.map(P)
    P_rep = ca.repmat(p, 1, P)
    LO, HI = ca.repmat(lo, 1, P), ca.repmat(hi, 1, P)

    def evaluate(X):
        return Jmap(X, P_rep)  # (1, P)

    def best_update(best, X, den, vol, acc, f):
        bf, bx, bden, bvol, bacc = best
        for j in range(P):
            c = f[j] < bf
            bx = ca.if_else(c, X[:, j], bx)
            bden = ca.if_else(c, den[:, j], bden)
            bvol = ca.if_else(c, vol[:, j], bvol)
            bacc = ca.if_else(c, acc[:, j], bacc)
            bf = ca.if_else(c, f[j], bf)
        return bf, bx, bden, bvol, bacc

    r_x, den, vol, r_acc = (take(D, P) for _ in range(4))
    X = LO + r_x * (HI - LO)                               # eq. 2.14
    acc = LO + r_acc * (HI - LO)                           # eq. 2.14
    f = evaluate(X)
    best = best_update((ca.MX(np.inf), X[:, 0], den[:, 0], vol[:, 0], acc[:, 0]), X, den, vol, acc, f)
    for s in range(1, S + 1):
        r_den, r_vol = take(D, P), take(D, P)
        Smr = take(P, P)
        r_pos = take(D, P)
        Spr = take(P, P)
        r_F = take(1, P)
        TF, d = AOA.phase_constants(s, S)                  # eq. 2.16, 2.17
        bf, bx, bden, bvol, bacc = best
        BX, BDEN, BVOL, BACC = (ca.repmat(v, 1, P) for v in (bx, bden, bvol, bacc))
        den_new = den + r_den * (BDEN - den)               # eq. 2.15
        vol_new = vol + r_vol * (BVOL - vol)               # eq. 2.15
        explore = TF <= aoa.tf_switch
        if explore:
            a = (ca.mtimes(den, Smr) + ca.mtimes(vol, Smr) * ca.mtimes(acc, Smr)) / (den_new * vol_new)  # eq. 2.18
        else:
            a = (BDEN + BVOL * BACC) / (den_new * vol_new)                                              # eq. 2.19
        amin = ca.vertcat(*[ca.mmin(a[k, :]) for k in range(D)])
        amax = ca.vertcat(*[ca.mmax(a[k, :]) for k in range(D)])
        span = ca.if_else(amax > amin, amax - amin, 1.0)
        acc_n = aoa.acc_high * (a - ca.repmat(amin, 1, P)) / ca.repmat(span, 1, P) + aoa.acc_low     # eq. 2.20
        if explore:
            X_new = X + aoa.c1 * r_pos * acc_n * d * (ca.mtimes(X, Spr) - X)                           # eq. 2.21
        else:
            F = ca.if_else(2 * r_F - aoa.c4 <= 0.5, 1.0, -1.0)                                          # eq. 2.23
            X_new = BX + ca.repmat(F, D, 1) * aoa.c2 * r_pos * acc_n * d * (aoa.c3 * TF * BX - X)     # eq. 2.22
        X = ca.fmin(ca.fmax(X_new, LO), HI)
        den, vol, acc = den_new, vol_new, acc_n
        f = evaluate(X)
        best = best_update(best, X, den, vol, acc, f)
    return ca.Function("aoa_solve", [p, lo, hi, rand], [best[1], best[0]], ["p", "lo", "hi", "rand"], ["x", "f"])


def other_index_from_uniform(u: np.ndarray, P: int) -> np.ndarray:
    """A random index != j (the last axis is j) from uniforms u in [0, 1): the fast stream's partner."""
    r = np.minimum((u * (P - 1)).astype(np.int64), P - 2)
    return r + (r >= np.arange(P))


def pack_draws_fast(rng: np.random.Generator, M: int, P: int, D: int, S: int) -> np.ndarray:
    """Same layout and distributions as :func:`pack_draws` from one vectorised draw (a different
    stream: use :func:`pack_draws` to reproduce ``minimize_many`` exactly)."""
    PD = P * D
    n_it = 3 * PD + 2 * P + P
    U = rng.random((M, 4 * PD + S * n_it))
    out = np.empty((M, n_random(P, D, S)))
    out[:, :4 * PD] = U[:, :4 * PD]
    it = U[:, 4 * PD:].reshape(M, S, n_it)
    o = 4 * PD
    cols = np.arange(P)

    def onehot(u):  # u (M, S, P) uniform -> one-hot of a random other index, (M, S, P*P) column-major
        idx = other_index_from_uniform(u, P)
        oh = (idx[..., None, :] == cols[:, None]).astype(float)  # (M, S, i, j)
        return oh.transpose(0, 1, 3, 2).reshape(M, S, P * P)

    blocks = [it[..., :PD], it[..., PD:2 * PD], onehot(it[..., 2 * PD:2 * PD + P]), it[..., 2 * PD + P:3 * PD + P],
              onehot(it[..., 3 * PD + P:3 * PD + 2 * P]), it[..., 3 * PD + 2 * P:]]
    per_it = np.concatenate(blocks, axis=-1)
    out[:, o:] = per_it.reshape(M, -1)
    return out
