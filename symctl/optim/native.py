"""AOA, PSO and TLBO solving batches of problems in compiled C (issue 13).

:func:`solve_native` runs the whole solve (initialisation, every iteration, the cost of every
population) in ``kernels/metaheuristics.c``, calling the cost through a C function pointer: any
:class:`CompiledCost` (the NNMPC cost kernel, :class:`symctl.mpc.NativeCost`, is one).  The library
is compiled once per machine whatever the population, cost or horizon.  Its random numbers are drawn by numpy in the numpy solvers'
order (``AOA.draw_init`` / ``draw_iter``, PSO's and TLBO's draws), from
``numpy.random.default_rng(seed)``, and its arithmetic is theirs operation for operation, so a
native solve returns the decision of ``minimize_many(..., method, seed=seed)`` whose cost is the
same kernel, bit for bit (tests/test_native_solvers.py), and that of the numpy-cost solve up to
the ~1e-15 relative difference of the two cost implementations.  ``threads``: problems are split
into contiguous blocks, one OpenMP thread each; the result does not depend on the count.
"""

from __future__ import annotations

import ctypes
import functools
import threading
from typing import Protocol, runtime_checkable

import numpy as np

from symctl.codegen.kernels import KERNEL_FLAGS, kernel_library, kernel_source
from symctl.errors import InputError, ShapeError
from symctl.memo import BoundedCache
from symctl.streams import RunStreams
from symctl.validate import check_int

from .aoa import AOA
from .base import make_optimizer
from .pso import PSO
from .tlbo import TLBO

__all__ = ["solve_native", "evaluations", "CompiledCost", "MetaheuristicCall", "metaheuristics_library",
           "aoa_schedule", "aoa_hyperparameters", "checked_optimizer"]


_METHODS = {"aoa": 0, "pso": 1, "tlbo": 2}


@runtime_checkable
class CompiledCost(Protocol):
    """A cost the compiled metaheuristics can call: ``D`` decision variables, ``n_p`` parameters
    per problem, and a C ``batch_cost`` (kernels/metaheuristics.c) with its context."""

    D: int
    n_p: int

    def check_parameters(self, p) -> np.ndarray:
        """p as a C-contiguous (M, n_p) float array, or a symctl.errors exception."""

    def c_callback(self) -> tuple:
        """``(function address, context address)``, valid while the cost lives."""


class MetaheuristicCall(ctypes.Structure):
    """``metaheuristic_call`` of kernels/metaheuristics.c: one solve's arrays (problems, bounds,
    draws, schedules, hyperparameters, outputs; NULL where the method reads none) and sizes."""

    _fields_ = ([(name, ctypes.c_void_p) for name in ("p", "lo", "hi", "rinit", "riter", "iiter", "fiter", "sched",
                                                      "explore", "hyper")]
                + [(name, ctypes.c_int64) for name in ("method", "M", "P", "D", "S", "threads", "n_p")]
                + [(name, ctypes.c_void_p) for name in ("bx", "bf", "n_nan")])


@functools.cache
def metaheuristics_library() -> ctypes.CDLL:
    """The compiled solvers (built into the symctl cache on first use, verified before loading)."""
    lib = kernel_library("metaheuristics", kernel_source("symctl.optim", "metaheuristics.c"), KERNEL_FLAGS)
    lib.metaheuristic_solve.restype = ctypes.c_int
    lib.metaheuristic_solve.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(MetaheuristicCall)]
    lib.aoa_stream_layout.restype = None
    lib.aoa_stream_layout.argtypes = [ctypes.c_void_p] + [ctypes.c_int64] * 4 + [ctypes.c_void_p] * 4
    return lib


def evaluations(method: str, population: int, iterations: int) -> int:
    """Cost evaluations per problem of one solve (as ``OptimizeResult.nfev``)."""
    return population * (2 * iterations + 1) if method == "tlbo" else population * (iterations + 1)


def _draws(method, opt, rng, M, P, D, S):
    """Every random number of the solve, in the numpy solver's order, plus its schedules."""
    if method == "aoa":
        r0 = AOA.draw_init(rng, M, P, D)
        rinit = np.stack([r0[k] for k in ("r_x", "den", "vol", "r_acc")])
        riter = np.empty((S, 3, M, P, D))
        iiter = np.empty((S, 2, M, P), dtype=np.int64)
        fiter = np.empty((S, M, P))
        for s in range(1, S + 1):
            r = AOA.draw_iter(rng, M, P, D)
            riter[s - 1] = (r["r_den"], r["r_vol"], r["r_pos"])
            iiter[s - 1] = (r["mr"], r["pr"])
            fiter[s - 1] = r["r_F"][..., 0]
        sched, explore = aoa_schedule(S, opt.tf_switch)
        return rinit, riter, iiter, fiter, sched, explore, aoa_hyperparameters(opt)
    if method == "pso":
        rinit = PSO.draw_init(rng, M, P, D)
        riter = np.empty((S, 2, M, P, D))
        w, ws = np.empty(S), opt.w
        for s in range(S):
            riter[s] = PSO.draw_iter(rng, M, P, D)
            w[s] = ws
            ws = ws * opt.w_damping                         # (PSOState.w, as PSO.evolve damps it)
        return rinit, riter, None, None, w, None, np.array([opt.c1, opt.c2, opt.v_clamp])
    rinit = TLBO.draw_init(rng, M, P, D)
    riter = np.empty((S, 2, M, P, D))
    iiter = np.empty((S, 2, M, P), dtype=np.int64)
    for s in range(S):
        r = TLBO.draw_iter(rng, M, P, D)
        iiter[s] = (r["TF"][..., 0], r["partner"])
        riter[s] = (r["r_teacher"], r["r_learner"])
    return rinit, riter, iiter, None, None, None, None


_SCHEDULES = {}
_OPTIMIZERS = {}


def checked_optimizer(key, options):
    """The method's checked hyperparameters (symctl.optim's validation), cached per options."""
    if not options:
        if key not in _OPTIMIZERS:
            _OPTIMIZERS[key] = make_optimizer(key, None)
        return _OPTIMIZERS[key]
    return make_optimizer(key, options)


def aoa_schedule(S, tf_switch):
    """TF, d (eq. 2.16 / 2.17) and the phase per iteration, computed as AOA.evolve computes them
    (scalar numpy exp of Python floats), once per (S, tf_switch)."""
    key = (S, tf_switch)
    if key not in _SCHEDULES:
        tf, dd = (np.array(v) for v in zip(*(AOA.phase_constants(s, S) for s in range(1, S + 1))))
        _SCHEDULES[key] = (np.concatenate([tf, dd]), (tf <= tf_switch).astype(np.int64))
    return _SCHEDULES[key]


def aoa_hyperparameters(opt):
    """AOA's hyperparameters in metaheuristic_solve's order."""
    return np.array([opt.c1, opt.c2, opt.c3, opt.c4, opt.acc_low, opt.acc_high])


class _StreamWorkspace:
    """The buffers of compiled-stream AOA solves of one size and their addresses.

    A solve of one problem is ~90 us of C: numpy's per-array overhead (an address costs ~2.5 us,
    the stream's layout in numpy ~40 us) would double it, so the uniforms are drawn into a fixed
    buffer, laid out by C (``aoa_stream_layout``, tested against a numpy layout of
    ``pack_draws_fast``'s uniforms) and the call's arguments are built once.  One workspace per
    thread and size (:func:`_workspace`)."""

    def __init__(self, M, P, D, S, n_p, threads):
        PD = P * D
        self.U = np.empty((M, 4 * PD + S * (3 * PD + 3 * P)))
        self.rinit, self.riter = np.empty((4, M, P, D)), np.empty((S, 3, M, P, D))
        self.iiter, self.fiter = np.empty((S, 2, M, P), dtype=np.int64), np.empty((S, M, P))
        self.p, self.lo, self.hi = np.empty((M, n_p)), np.empty((M, D)), np.empty((M, D))
        self.bx, self.bf = np.empty((M, D)), np.empty(M)
        self.nn = np.zeros(max(1, min(threads, M)), dtype=np.int64)
        a = lambda x: x.ctypes.data  # noqa: E731
        self.layout_args = (a(self.U), M, P, D, S, a(self.rinit), a(self.riter), a(self.iiter), a(self.fiter))
        self.addr = {k: a(getattr(self, k)) for k in ("p", "lo", "hi", "rinit", "riter", "iiter", "fiter", "bx", "bf",
                                                      "nn")}
        self.S = S
        self._constants = {}

    def constants(self, opt):
        """Addresses of the schedule (TF, d), the phases and the hyperparameters for ``opt``."""
        key = (opt.tf_switch, opt.c1, opt.c2, opt.c3, opt.c4, opt.acc_low, opt.acc_high)
        if key not in self._constants:
            sched, explore = aoa_schedule(self.S, opt.tf_switch)
            arrays = (sched, explore, aoa_hyperparameters(opt))
            self._constants[key] = (arrays, tuple(x.ctypes.data for x in arrays))  # (arrays kept alive)
        return self._constants[key][1]


_WORKSPACES = threading.local()


def _workspace(M, P, D, S, n_p, threads):
    cache = getattr(_WORKSPACES, "by_size", None)
    if cache is None:  # (sizes of a study are few; a sweep over many keeps the 32 last used)
        cache = _WORKSPACES.by_size = BoundedCache("compiled-stream AOA workspaces by size", 32)
    key = (M, P, D, S, n_p, threads)
    return cache.get(key, lambda: _StreamWorkspace(*key))


def solve_native(method: str, cost: CompiledCost, p, lower, upper, *, population: int, iterations: int, seed: int = 0,
                 options: dict | None = None, threads: int = 1, draws: str = "numpy", rng=None):
    """Solve the M problems ``p`` (M, n_p) of ``cost``'s problem in the box [lower, upper] (M, D).

    ``draws="numpy"``: the numpy solvers' stream from ``default_rng(seed)``, or from ``rng`` when
    given (the decisions of ``minimize_many(..., seed=seed)`` / ``(..., rng=rng)``); ``"compiled"``
    (AOA only): the CasADi-compiled AOA's stream, drawn from the generator ``rng`` (``seed``
    unused), so this solve replaces that AOA (same random numbers, the cost to ~1e-15) without its
    per-problem compilation.  ``rng`` may be a :class:`symctl.streams.RunStreams` of M streams
    (problem m's numbers from stream m).
    Returns ``(x (M, D), f (M,), n_nan, nfev)`` as ``minimize_many`` would (``nfev`` per problem).
    """
    key = str(method).lower()
    if key not in _METHODS:
        raise InputError("method", method, f"one of {sorted(_METHODS)}")
    if not isinstance(cost, CompiledCost):
        raise InputError("cost", type(cost).__name__, "a compiled cost (D, n_p, check_parameters, c_callback), "
                         "e.g. symctl.mpc.NativeCost")
    P = check_int("population", population, 2)
    S = check_int("iterations", iterations, 1)
    seed = check_int("seed", seed, 0)
    threads = check_int("threads", threads, 1)
    opt = checked_optimizer(key, options)
    p = cost.check_parameters(p)
    lo = np.ascontiguousarray(lower, dtype=float)
    hi = np.ascontiguousarray(upper, dtype=float)
    M, D = p.shape[0], cost.D
    if lo.shape != (M, D) or hi.shape != (M, D):
        raise InputError("bounds", (lo.shape, hi.shape), f"({M}, {D}) lower and upper bounds, one row per problem")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))) or np.any(lo > hi):
        raise InputError("bounds", "non-finite or lower > upper", "finite bounds with lower <= upper")
    lib = metaheuristics_library()
    if rng is not None and not isinstance(rng, (np.random.Generator, RunStreams)):
        raise InputError("rng", type(rng).__name__, "None, a numpy Generator or a symctl.streams.RunStreams")
    if isinstance(rng, RunStreams) and rng.runs != M:
        raise ShapeError("rng", f"RunStreams of {rng.runs} runs", f"one stream per problem ({M})")
    if draws == "compiled":
        if key != "aoa" or rng is None:
            raise InputError("draws", draws, "'compiled' for AOA with a numpy Generator or RunStreams rng (the "
                             "compiled AOA's stream)")
        ws = _workspace(M, P, D, S, cost.n_p, threads)
        rng.random(out=ws.U)
        lib.aoa_stream_layout(*ws.layout_args)
        np.copyto(ws.p, p)
        np.copyto(ws.lo, lo)
        np.copyto(ws.hi, hi)
        consts = ws.constants(opt)
        ws.nn[:] = 0
        a = ws.addr
        call = MetaheuristicCall(a["p"], a["lo"], a["hi"], a["rinit"], a["riter"], a["iiter"], a["fiter"], *consts,
                                 0, M, P, D, S, threads, cost.n_p, a["bx"], a["bf"], a["nn"])
        rc = lib.metaheuristic_solve(*cost.c_callback(), ctypes.byref(call))
        _check_rc(rc)
        return ws.bx.copy(), ws.bf.copy(), int(ws.nn.sum()), evaluations(key, P, S)
    if draws == "numpy":
        arrays = _draws(key, opt, np.random.default_rng(seed) if rng is None else rng, M, P, D, S)
    else:
        raise InputError("draws", draws, "'numpy' (the numpy solvers' stream) or 'compiled' (the compiled AOA's)")
    arrays = [None if a is None else np.ascontiguousarray(a) for a in arrays]
    _check_draws(key, arrays, M, P, D, S)
    bx, bf = np.empty((M, D)), np.empty(M)
    nn = np.zeros(max(1, min(threads, M)), dtype=np.int64)
    call = MetaheuristicCall(*(None if x is None else x.ctypes.data for x in (p, lo, hi, *arrays)),
                             _METHODS[key], M, P, D, S, threads, cost.n_p, bx.ctypes.data, bf.ctypes.data, nn.ctypes.data)
    rc = lib.metaheuristic_solve(*cost.c_callback(), ctypes.byref(call))
    _check_rc(rc)
    return bx, bf, int(nn.sum()), evaluations(key, P, S)


def _check_draws(key, arrays, M, P, D, S):
    """The C code reads these sizes blindly: a wrong draw layout must fail here, not read past a
    buffer (None: an array the method does not read)."""
    want = {"aoa": ((4, M, P, D), (S, 3, M, P, D), (S, 2, M, P), (S, M, P), (2 * S,), (S,), (6,)),
            "pso": ((M, P, D), (S, 2, M, P, D), None, None, (S,), None, (3,)),
            "tlbo": ((M, P, D), (S, 2, M, P, D), (S, 2, M, P), None, None, None, None)}[key]
    names = ("rinit", "riter", "iiter", "fiter", "sched", "explore", "hyper")
    for name, a, shape in zip(names, arrays, want):
        if (a is None) != (shape is None) or (shape is not None and a.shape != shape):
            raise ShapeError(f"{key} draws {name}", None if a is None else a.shape, f"{shape}")
    for name, a in zip(names, arrays):
        if name in ("iiter", "explore") and a is not None and a.dtype != np.int64:
            raise ShapeError(f"{key} draws {name} dtype", str(a.dtype), "int64")


def _check_rc(rc):
    if rc == 2:
        raise InputError("cost(X) result", "-inf", "costs bounded below (a -inf cost makes every candidate "
                         "comparison meaningless; clip it to a finite value)")
    if rc:
        raise MemoryError(f"metaheuristic_solve: return code {rc} (1: the cost function failed, 3: out of memory)")
