"""The NNMPC cost in compiled C for many candidates of many problems (issue 13).

:class:`NativeCost` evaluates :meth:`MPCProblem.cost_batch` (the numpy twin of the CasADi cost)
with one hand-written C kernel, ``kernels/nnmpc_cost.c``, whose problem description (network
weights, horizons, weights, bounds) is passed as *data* at call time: the library is compiled
once per machine (about two seconds; cached and verified like every symctl library, see
:mod:`symctl.codegen.cache`, and keyed by the CPU's instruction-set flags, since ``-march=native``
code may not run on another CPU sharing the cache) and serves every predictor, horizon and
population, so compile time and code size do not grow with P, the network or the horizon.

Candidates are evaluated in blocks of 32 lanes (the rest in blocks of 8) stored ``[feature][lane]``,
so the compiler vectorises across lanes (``-O3 -march=native``) without reassociating any sum
(``-ffp-contract=off``, no fast-math; multiply-adds are explicit ``fma()``): a lane's value is the
same whatever the vector width.  ``exp="poly"`` (default) uses
the kernel's vectorisable exponential (Cody-Waite reduction and a degree-13 polynomial, error
measured in tests/test_native_cost.py); ``exp="libm"`` calls libm's ``exp`` per lane (not
vectorised), the reference.
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np

from symctl.codegen.kernels import KERNEL_BOUND, KERNEL_FLAGS, kernel_library, kernel_source
from symctl.errors import CodegenError, InputError, NonFiniteError, ShapeError

from .problem import BIG

__all__ = ["NativeCost", "NNMPCProblem", "native_cost_library", "kernel_exp", "operation_counts", "MAXF"]

MAXF = 512  #: the kernel's bound on regressor entries, hidden neurons and history entries


class NNMPCProblem(ctypes.Structure):
    """``nnmpc_problem`` of kernels/nnmpc_cost.c: the cost's description (sizes and options
    ``iv``, weights ``dv``, the folded networks, Q, R, eps, the |du| limits)."""

    _fields_ = [(name, ctypes.c_void_p) for name in ("iv", "dv", "W1", "b1", "W2", "b2", "Q", "R", "eps", "dmax")]


@functools.cache
def native_cost_library() -> ctypes.CDLL:
    """The compiled kernel (built into the symctl cache on first use, verified before loading)."""
    lib = kernel_library("nnmpc_cost", kernel_source("symctl.mpc", "nnmpc_cost.c"), KERNEL_FLAGS)
    lib.nnmpc_cost.restype = ctypes.c_int
    lib.nnmpc_cost.argtypes = [ctypes.c_void_p] * 13 + [ctypes.c_int64, ctypes.c_int64]
    lib.nnmpc_cost_call.restype = ctypes.c_int
    lib.nnmpc_cost_call.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int64] * 2
    lib.nnmpc_exp.restype = None
    lib.nnmpc_exp.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int64]
    lib.nnmpc_probe_madd.restype = ctypes.c_double
    lib.nnmpc_probe_madd.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64]
    lib.nnmpc_probe_sigmoid.restype = None
    lib.nnmpc_probe_sigmoid.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int64, ctypes.c_int64]
    return lib


def kernel_exp(x) -> np.ndarray:
    """The kernel's polynomial exponential of ``x`` (inputs clamped to [-708, 709]), for its
    error measurement against libm (``np.exp``)."""
    x = np.ascontiguousarray(x, dtype=float)
    y = np.empty_like(x)
    native_cost_library().nnmpc_exp(x.ctypes.data, y.ctypes.data, x.size)
    return y


def operation_counts(problem) -> dict:
    """Per candidate: the multiply-adds and sigmoids the kernel performs (its zero weights
    skipped, as the kernel skips them)."""
    pred = problem.predictor
    macs = int(np.count_nonzero(pred.folded.W1) + np.count_nonzero(pred.folded.W2)) * problem.Nh
    return {"madd": macs, "sigmoid": int(pred.folded.W1.shape[0]) * problem.Nh}


class NativeCost:
    """``J = cost(X, p)``: candidates X (M, P, D) of problems p (M, n_p) -> (M, P), in C.

    Parameters
    ----------
    problem : MPCProblem
        The problem whose cost this is (coupled or per-joint, any horizons, soft bounds,
        prescribed-performance funnels).
    exp : {"poly", "libm"}
        The kernel's vectorised exponential, or libm's (the reference).
    """

    def __init__(self, problem, exp: str = "poly"):
        if exp not in ("poly", "libm"):
            raise InputError("exp", exp, "'poly' (vectorised) or 'libm' (libm's exp per lane)")
        pred, s = problem.predictor, problem.settings
        n, nu, ny = problem.n, problem.nu, problem.ny
        I, H = pred.folded.W1.shape[1], pred.folded.W1.shape[0]
        for name, size in (("regressor entries", I), ("hidden neurons", H), ("input-history entries", n * (nu + 1)),
                           ("output-history entries", n * (ny + 1)), ("inputs per move", n * s.Nu)):
            if size > MAXF:
                raise ShapeError(f"NativeCost {name}", size, f"at most {MAXF} (the kernel's buffers)")
        jj = problem.joints
        soft = bool(np.any(problem.eps[jj] != 0))
        self.problem, self.exp, self.D, self.n_p = problem, exp, problem.D, problem.n_p
        self._iv = np.array([n, nu, ny, I, H, problem.Nh, s.N1, s.N2, s.Nu, problem.m,
                             -1 if problem.joint is None else problem.joint, int(soft), int(bool(s.prescribed)),
                             problem.n_p, 1 if exp == "poly" else 0], dtype=np.int64)
        self._dv = np.array([s.nu, s.rho, 1.0 - s.pp_margin, s.pp_penalty], dtype=float)
        self._arrays = [np.ascontiguousarray(a, dtype=float) for a in
                        (pred.folded.W1, pred.folded.b1, pred.folded.W2, pred.folded.b2, problem.Q, problem.R, problem.eps,
                         np.where(np.isfinite(problem.du_max), problem.du_max, BIG))]
        self._desc = NNMPCProblem(self._iv.ctypes.data, self._dv.ctypes.data, *(a.ctypes.data for a in self._arrays))
        self._fn = native_cost_library().nnmpc_cost_call

    def c_callback(self) -> tuple:
        """``(function, context)`` addresses of this cost as a ``batch_cost`` of the compiled
        metaheuristics (:func:`symctl.optim.native.solve_native`): valid while this object lives."""
        return ctypes.cast(self._fn, ctypes.c_void_p).value, ctypes.addressof(self._desc)

    def check_parameters(self, p: np.ndarray) -> np.ndarray:
        """p as a C-contiguous (M, n_p) float array, refusing non-finite entries (named)."""
        p = np.ascontiguousarray(p, dtype=float)
        if p.ndim != 2 or p.shape[1] != self.n_p:
            raise ShapeError("p", p.shape, f"(M, {self.n_p}): one parameter row per problem")
        if not np.all(np.isfinite(p)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(p), axis=1))[0])
            raise NonFiniteError(f"p[{bad}]", "NaN / inf entries", "finite problem parameters (an absent bound is "
                                 f"{BIG:g}, not inf: MPCProblem.pack)")
        return p

    def __call__(self, X: np.ndarray, p: np.ndarray) -> np.ndarray:
        X = np.ascontiguousarray(X, dtype=float)
        p = np.ascontiguousarray(p, dtype=float)
        if X.ndim != 3 or X.shape[2] != self.D:
            raise ShapeError("X", X.shape, f"(M, P, {self.D}) candidates")
        if p.shape != (X.shape[0], self.n_p):
            raise ShapeError("p", p.shape, f"({X.shape[0]}, {self.n_p}): one parameter row per problem of X")
        p = self.check_parameters(p)
        M, P = X.shape[:2]
        J = np.empty((M, P))
        if M * P == 0:
            return J
        if self._fn(ctypes.addressof(self._desc), p.ctypes.data, X.ctypes.data, J.ctypes.data, M, P):
            # (unreachable: __init__ checked every buffer bound)
            raise CodegenError(KERNEL_BOUND)
        return J
