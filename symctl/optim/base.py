"""Population optimizers with one API and a solve / evolve split (after mealpy).

``cost`` receives a whole population at once and returns one value per member:

* :func:`minimize`: ``cost(X)`` with X (P, D) -> (P,);
* :func:`minimize_many`: M independent problems advanced in lockstep (one per Monte Carlo run
  or per MPC instance), ``cost(X)`` with X (M, P, D) -> (M, P).

A NaN (or any non-finite value but -inf) returned by the cost is treated as +inf and counted in
``n_nan``.  Every random draw comes from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from symctl.errors import InputError, ShapeError
from symctl.validate import check_float, check_int

__all__ = ["OptimizeResult", "Optimizer", "minimize", "minimize_many", "check_int", "check_float"]


@dataclass
class OptimizeResult:
    """Result of one problem (``minimize``) or of M problems (``minimize_many``: x (M, D), fun (M,))."""

    x: np.ndarray
    fun: np.ndarray | float
    nfev: int  #: cost evaluations per problem (population members evaluated)
    nit: int
    history: np.ndarray  #: best cost after each iteration (iterations + 1,) or (iterations + 1, M)
    n_nan: int = 0  #: non-finite costs replaced by +inf (all problems)
    method: str = ""
    seed: int | None = None
    info: dict = field(default_factory=dict)  #: method-specific traces (e.g. AOA phases)


class Optimizer:
    """Base class: subclasses implement :meth:`init` and :meth:`evolve` on batched arrays."""

    name = "optimizer"

    def init(self, rng, lower, upper, M, P, D, evaluate):  # pragma: no cover
        raise NotImplementedError

    def evolve(self, state, it, iterations, rng, lower, upper, evaluate):  # pragma: no cover
        raise NotImplementedError

    def solve(self, cost, lower, upper, *, problems, population, iterations, seed):
        P = check_int("population", population, 2)
        S = check_int("iterations", iterations, 1)
        M = check_int("problems", problems, 1)
        lower, upper = _bounds(lower, upper, M)
        D = lower.shape[1]
        rng = np.random.default_rng(seed)
        counter = {"nfev": 0, "nan": 0}

        def evaluate(X):
            f = np.asarray(cost(X), dtype=float)
            if f.shape != X.shape[:2]:
                raise ShapeError("cost(X) result", f.shape, f"{X.shape[:2]} (one value per member of each problem)")
            bad = np.isnan(f) | (f == np.inf)
            counter["nan"] += int(np.count_nonzero(np.isnan(f)))
            counter["nfev"] += X.shape[1]
            return np.where(bad, np.inf, f)

        state = self.init(rng, lower, upper, M, P, D, evaluate)
        hist = [state["best_f"].copy()]
        for it in range(1, S + 1):
            state = self.evolve(state, it, S, rng, lower, upper, evaluate)
            hist.append(state["best_f"].copy())
        return OptimizeResult(x=state["best_x"], fun=state["best_f"], nfev=counter["nfev"], nit=S,
                              history=np.array(hist), n_nan=counter["nan"], method=self.name, seed=seed,
                              info={k: v for k, v in state.items() if k.startswith("trace_")})


def _bounds(lower, upper, M):
    lo = np.atleast_1d(np.asarray(lower, float))
    hi = np.atleast_1d(np.asarray(upper, float))
    if lo.shape != hi.shape:
        raise ShapeError("bounds", (lo.shape, hi.shape), "lower and upper of the same shape")
    if lo.ndim == 1:
        lo, hi = np.tile(lo, (M, 1)), np.tile(hi, (M, 1))
    if lo.shape[0] != M or lo.ndim != 2:
        raise ShapeError("bounds", lo.shape, f"(D,) or ({M}, D)")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise InputError("bounds", "non-finite", "finite lower and upper bounds")
    bad = np.argwhere(lo > hi)
    if bad.size:
        m, d = bad[0]
        raise InputError(f"bounds[{d}]" + (f" of problem {m}" if M > 1 else ""), (lo[m, d], hi[m, d]),
                         "lower <= upper")
    return lo, hi


def _method(method, options):
    from .aoa import AOA
    from .pso import PSO
    from .tlbo import TLBO

    table = {"aoa": AOA, "pso": PSO, "tlbo": TLBO}
    if isinstance(method, Optimizer):
        if options:
            raise InputError("options", options, "no options when an Optimizer instance is given")
        return method
    key = str(method).lower()
    if key not in table:
        raise InputError("method", method, f"one of {sorted(table)} or an Optimizer instance")
    return table[key](**(options or {}))


def minimize(cost, lower, upper, method="aoa", population=8, iterations=10, seed=None, options=None):
    """Minimise ``cost`` over the box [lower, upper] (D,); ``cost(X (P, D)) -> (P,)``."""
    opt = _method(method, options)
    res = opt.solve(lambda X: np.asarray(cost(X[0]), dtype=float)[None], lower, upper, problems=1,
                    population=population, iterations=iterations, seed=seed)
    res.x, res.fun, res.history = res.x[0], float(res.fun[0]), res.history[:, 0]
    return res


def minimize_many(cost, lower, upper, problems, method="aoa", population=8, iterations=10, seed=None,
                  options=None):
    """Minimise M independent problems in lockstep; ``cost(X (M, P, D)) -> (M, P)``."""
    opt = _method(method, options)
    return opt.solve(cost, lower, upper, problems=problems, population=population, iterations=iterations, seed=seed)
