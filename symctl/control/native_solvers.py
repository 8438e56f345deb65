"""AOA, PSO and TLBO solving batches of NNMPC problems in compiled C (issue 13).

:func:`solve_native` runs the whole solve (initialisation, every iteration, the cost of every
population) in ``kernels/metaheuristics.c`` on top of the cost kernel of
:mod:`symctl.control.native_cost`: one library, compiled once per machine whatever the
population, network or horizon.  Its random numbers are drawn by numpy in the numpy solvers'
order (``AOA.draw_init`` / ``draw_iter``, PSO's and TLBO's draws), from
``numpy.random.default_rng(seed)``, and its arithmetic is theirs operation for operation, so a
native solve returns the decision of ``minimize_many(..., method, seed=seed)`` whose cost is the
same kernel, bit for bit (tests/test_native_solvers.py), and that of the numpy-cost solve up to
the ~1e-15 relative difference of the two cost implementations.  ``threads``: problems are split
into contiguous blocks, one OpenMP thread each; the result does not depend on the count.
"""

from __future__ import annotations

import numpy as np

from symctl.errors import InputError
from symctl.optim.aoa import AOA, _other_index
from symctl.optim.base import _method
from symctl.validate import check_int

from .native_cost import NativeCost, native_cost_library

__all__ = ["solve_native", "evaluations"]

_METHODS = {"aoa": 0, "pso": 1, "tlbo": 2}


def evaluations(method: str, population: int, iterations: int) -> int:
    """Cost evaluations per problem of one solve (as ``OptimizeResult.nfev``)."""
    return population * (2 * iterations + 1) if method == "tlbo" else population * (iterations + 1)


def _draws(method, opt, rng, M, P, D, S):
    """Every random number of the solve, in the numpy solver's order, plus its schedules."""
    z = np.zeros(1)
    zi = np.zeros(1, dtype=np.int64)
    if method == "aoa":
        r0 = AOA.draw_init(rng, M, P, D)
        rinit = np.stack([r0[k] for k in ("r_x", "den", "vol", "r_acc")])
        riter = np.empty((S, 3, M, P, D))
        iiter = np.empty((S, 2, M, P), dtype=np.int64)
        fiter = np.empty((S, M, P))
        tf, dd = np.empty(S), np.empty(S)
        for s in range(1, S + 1):
            r = AOA.draw_iter(rng, M, P, D)
            riter[s - 1] = (r["r_den"], r["r_vol"], r["r_pos"])
            iiter[s - 1] = (r["mr"], r["pr"])
            fiter[s - 1] = r["r_F"][..., 0]
            tf[s - 1] = np.exp((s - S) / S)                 # eq. 2.16, as AOA.evolve computes it
            dd[s - 1] = np.exp((S - s) / S) - s / S         # eq. 2.17
        explore = (tf <= opt.tf_switch).astype(np.int64)
        hyper = np.array([opt.c1, opt.c2, opt.c3, opt.c4, opt.acc_low, opt.acc_high])
        return rinit, riter, iiter, fiter, np.concatenate([tf, dd]), explore, hyper
    if method == "pso":
        rinit = rng.random((M, P, D))
        riter = np.empty((S, 2, M, P, D))
        w, ws = np.empty(S), opt.w
        for s in range(S):
            riter[s, 0] = rng.random((M, P, D))
            riter[s, 1] = rng.random((M, P, D))
            w[s] = ws
            ws = ws * opt.w_damping                         # (PSO.evolve's st["w"] update)
        return rinit, riter, zi, z, w, zi, np.array([opt.c1, opt.c2, opt.v_clamp])
    rinit = rng.random((M, P, D))
    riter = np.empty((S, 2, M, P, D))
    iiter = np.empty((S, 2, M, P), dtype=np.int64)
    for s in range(S):
        iiter[s, 0] = rng.integers(1, 3, size=(M, P, 1))[..., 0]   # T_F
        riter[s, 0] = rng.random((M, P, D))
        iiter[s, 1] = _other_index(rng, M, P)
        riter[s, 1] = rng.random((M, P, D))
    return rinit, riter, iiter, z, z, zi, z


def solve_native(method: str, cost: NativeCost, p, lower, upper, *, population: int, iterations: int, seed: int,
                 options: dict | None = None, threads: int = 1):
    """Solve the M problems ``p`` (M, n_p) of ``cost``'s problem in the box [lower, upper] (M, D).

    Returns ``(x (M, D), f (M,), n_nan, nfev)`` as ``minimize_many`` would (``nfev`` per problem).
    """
    key = str(method).lower()
    if key not in _METHODS:
        raise InputError("method", method, f"one of {sorted(_METHODS)}")
    if not isinstance(cost, NativeCost):
        raise InputError("cost", type(cost).__name__, "a symctl.control.native_cost.NativeCost")
    P = check_int("population", population, 2)
    S = check_int("iterations", iterations, 1)
    seed = check_int("seed", seed, 0)
    threads = check_int("threads", threads, 1)
    opt = _method(key, options)
    p = cost.check_parameters(p)
    lo = np.ascontiguousarray(lower, dtype=float)
    hi = np.ascontiguousarray(upper, dtype=float)
    M, D = p.shape[0], cost.D
    if lo.shape != (M, D) or hi.shape != (M, D):
        raise InputError("bounds", (lo.shape, hi.shape), f"({M}, {D}) lower and upper bounds, one row per problem")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))) or np.any(lo > hi):
        raise InputError("bounds", "non-finite or lower > upper", "finite bounds with lower <= upper")
    rng = np.random.default_rng(seed)
    rinit, riter, iiter, fiter, sched, explore, hyper = (np.ascontiguousarray(a) for a in
                                                         _draws(key, opt, rng, M, P, D, S))
    bx, bf = np.empty((M, D)), np.empty(M)
    nn = np.zeros(max(1, min(threads, M)), dtype=np.int64)
    lib = native_cost_library()
    rc = lib.metaheuristic_solve(_METHODS[key], *cost.pointers(), p.ctypes.data, lo.ctypes.data, hi.ctypes.data,
                                 rinit.ctypes.data, riter.ctypes.data, iiter.ctypes.data, fiter.ctypes.data,
                                 sched.ctypes.data, explore.ctypes.data, hyper.ctypes.data, M, P, D, S, threads,
                                 bx.ctypes.data, bf.ctypes.data, nn.ctypes.data)
    if rc == 2:
        raise InputError("cost(X) result", "-inf", "costs bounded below (a -inf cost makes every candidate "
                         "comparison meaningless; clip it to a finite value)")
    if rc:
        raise MemoryError(f"metaheuristic_solve: return code {rc} (1: kernel buffer bound, 3: out of memory)")
    return bx, bf, int(nn.sum()), evaluations(key, P, S)

