"""Population optimizers with one API and a solve / evolve split (after mealpy).

``cost`` receives a whole population at once and returns one value per member:

* :func:`minimize`: ``cost(X)`` with X (P, D) -> (P,);
* :func:`minimize_many`: M independent problems advanced in lockstep (one per Monte Carlo run
  or per MPC instance), ``cost(X)`` with X (M, P, D) -> (M, P).

A NaN (or +inf) returned by the cost is treated as +inf and counted in ``n_nan``; ``-inf``,
complex or non-numeric costs are errors.  A problem on which no candidate had a finite cost has
failed: ``result.success`` is False, ``result.message`` says which problems, and
``minimize`` / ``minimize_many`` warn (default), raise :class:`~symctl.errors.OptimizationError`
or stay silent per ``on_failure``.  Every random draw comes from
``numpy.random.default_rng(seed)`` with an explicit integer seed (default 0).
"""

from __future__ import annotations

import copy
import inspect
import warnings
from dataclasses import dataclass, field

import numpy as np

from symctl.errors import InputError, OptimizationError, OptimizationWarning, ShapeError
from symctl.validate import check_choice, check_float, check_int, real_array

FAILURE_POLICIES = ("warn", "raise", "ignore")

__all__ = ["OptimizeResult", "PopulationState", "Optimizer", "minimize", "minimize_many", "make_optimizer", "register", "REGISTRY", "check_int", "check_float"]


@dataclass
class OptimizeResult:
    """Result of one problem (``minimize``) or of M problems (``minimize_many``: x (M, D), fun (M,))."""

    x: np.ndarray
    fun: np.ndarray | float
    nfev: int  #: cost evaluations per problem (population members evaluated)
    nit: int
    history: np.ndarray  #: best cost after each iteration (iterations + 1,) or (iterations + 1, M)
    n_nan: int = 0  #: NaN and +inf costs (NaN replaced by +inf), all problems
    method: str = ""
    seed: int | None = None
    info: dict = field(default_factory=dict)  #: method-specific traces (e.g. AOA phases)
    success: bool = True  #: every problem found at least one candidate with a finite cost
    message: str = ""  #: why not, naming the failed problems


@dataclass
class PopulationState:
    """An optimizer's state between iterations: M problems of P members in D variables.

    Each algorithm extends it with its own fields (AOA's densities, PSO's velocities); what an
    algorithm records per iteration for :attr:`OptimizeResult.info` is :meth:`traces`.
    """

    x: np.ndarray  #: (M, P, D) the population
    f: np.ndarray  #: (M, P) its costs
    best_x: np.ndarray  #: (M, D) the best member found so far per problem
    best_f: np.ndarray  #: (M,) its cost (+inf until a finite cost is found)

    def traces(self) -> dict:
        """What the method recorded per iteration, for ``OptimizeResult.info`` (none here)."""
        return {}

    def copy(self):
        """An independent copy (arrays and lists copied)."""
        return copy.deepcopy(self)

    def keep_best(self, x=None, f=None, carried=()) -> None:
        """Take each problem's best member of (x, f) (default: the population) where it beats
        ``best_f``; ``carried``: names ``a`` whose ``best_a`` follows the member (AOA's den, vol, acc)."""
        x, f = (self.x if x is None else x), (self.f if f is None else f)
        j = np.argmin(f, axis=1)
        m = np.arange(f.shape[0])
        better = f[m, j] < self.best_f
        self.best_x[better] = x[m, j][better]
        for name in carried:
            getattr(self, "best_" + name)[better] = getattr(self, name)[m, j][better]
        self.best_f[better] = f[m, j][better]


class Optimizer:
    """Base class: subclasses implement :meth:`init` and :meth:`evolve` on batched arrays (a
    :class:`PopulationState` in, the next one out)."""

    name = "optimizer"

    def init(self, rng, lower, upper, M, P, D, evaluate):  # pragma: no cover
        raise NotImplementedError

    def evolve(self, state, it, iterations, rng, lower, upper, evaluate):  # pragma: no cover
        raise NotImplementedError

    def solve(self, cost, lower, upper, *, problems, population, iterations, seed, rng=None):
        """``rng``: draw from this generator instead of ``default_rng(seed)`` (e.g. a
        :class:`symctl.streams.RunStreams`, one stream per problem; ``seed`` is then only recorded)."""
        P = check_int("population", population, 2)
        S = check_int("iterations", iterations, 1)
        M = check_int("problems", problems, 1)
        seed = check_int("seed", seed, 0)
        if not callable(cost):
            raise InputError("cost", type(cost).__name__, "a callable cost(X) -> one value per member")
        lower, upper = _bounds(lower, upper, M)
        D = lower.shape[1]
        rng = _generator(rng, seed, M)
        counter = {"nfev": 0, "nan": 0}

        def evaluate(X):
            raw = cost(X)  # the user's own exceptions propagate unchanged
            if np.iscomplexobj(raw):
                raise InputError("cost(X) result", "complex values", "real costs")
            try:
                f = np.asarray(raw, dtype=float)
            except (TypeError, ValueError):
                raise InputError("cost(X) result", type(raw).__name__, "real numbers, one per member") from None
            if f.shape != X.shape[:2]:
                raise ShapeError("cost(X) result", f.shape, f"{X.shape[:2]} (one value per member of each problem)")
            if np.any(f == -np.inf):
                raise InputError("cost(X) result", "-inf", "costs bounded below (a -inf cost makes every "
                                 "candidate comparison meaningless; clip it to a finite value)")
            bad = np.isnan(f) | (f == np.inf)
            counter["nan"] += int(np.count_nonzero(bad))
            counter["nfev"] += X.shape[1]
            return np.where(bad, np.inf, f)

        state = self.init(rng, lower, upper, M, P, D, evaluate)
        hist = [state.best_f.copy()]
        for it in range(1, S + 1):
            state = self.evolve(state, it, S, rng, lower, upper, evaluate)
            hist.append(state.best_f.copy())
        failed = np.flatnonzero(~np.isfinite(state.best_f))
        message = ("" if not failed.size else
                   f"{self.name}: no candidate had a finite cost in problems {failed[:10].tolist()}"
                   f"{' ...' if failed.size > 10 else ''} of {M} ({counter['nan']} NaN / inf costs in "
                   f"{counter['nfev'] * M} evaluations): x is a random point of the box, not a solution")
        info = {**state.traces(), "failed": failed.tolist()}
        return OptimizeResult(x=state.best_x, fun=state.best_f, nfev=counter["nfev"], nit=S,
                              history=np.array(hist), n_nan=counter["nan"], method=self.name, seed=seed,
                              info=info, success=not failed.size, message=message)


def _generator(rng, seed, M):
    """``default_rng(seed)``, or the given numpy Generator / RunStreams of M streams."""
    if rng is None:
        return np.random.default_rng(seed)
    from symctl.streams import RunStreams

    if isinstance(rng, RunStreams):
        if rng.runs != M:
            raise ShapeError("rng", f"RunStreams of {rng.runs} runs", f"one stream per problem ({M})")
        return rng
    if not isinstance(rng, np.random.Generator):
        raise InputError("rng", type(rng).__name__, "None, a numpy Generator or a symctl.streams.RunStreams")
    return rng


def _bounds(lower, upper, M):
    lo = np.atleast_1d(real_array("bounds (lower)", lower, "bounds"))
    hi = np.atleast_1d(real_array("bounds (upper)", upper, "bounds"))
    if lo.size == 0 or hi.size == 0:
        raise ShapeError("bounds", (lo.shape, hi.shape), "at least one decision variable (D >= 1)")
    if lo.shape != hi.shape:
        raise ShapeError("bounds", (lo.shape, hi.shape), "lower and upper of the same shape")
    if lo.ndim == 1:
        lo, hi = np.tile(lo, (M, 1)), np.tile(hi, (M, 1))
    if lo.shape[0] != M or lo.ndim != 2:
        raise ShapeError("bounds", lo.shape, f"(D,) or ({M}, D)")
    # (finite: real_array refuses NaN / inf)
    bad = np.argwhere(lo > hi)
    if bad.size:
        m, d = bad[0]
        raise InputError(f"bounds[{d}]" + (f" of problem {m}" if M > 1 else ""), (lo[m, d], hi[m, d]),
                         "lower <= upper")
    return lo, hi


#: the optimizers by name, filled by :func:`register` as each algorithm's module is imported
#: (symctl.optim imports them all): the base imports none of them
REGISTRY: dict[str, type] = {}


def register(cls):
    """Class decorator: make an :class:`Optimizer` subclass known by its lower-cased ``name``."""
    REGISTRY[cls.name.lower()] = cls
    return cls


def make_optimizer(method, options):
    """The checked optimizer of ``method`` (a name of :data:`REGISTRY` with its options, or an
    Optimizer instance as given)."""
    table = REGISTRY
    if isinstance(method, Optimizer):
        if options:
            raise InputError("options", options, "no options when an Optimizer instance is given")
        return method
    key = str(method).lower()
    if key not in table:
        raise InputError("method", method, f"one of {sorted(table)} or an Optimizer instance")
    options = {} if options is None else options
    if not isinstance(options, dict):
        raise InputError("options", options, "a dict of hyperparameters")
    valid = [k for k in inspect.signature(table[key].__init__).parameters if k != "self"]
    unknown = [k for k in options if k not in valid]
    if unknown:
        raise InputError(f"options of {key}", unknown, f"hyperparameters among {valid}")
    return table[key](**options)


def _on_failure(res, on_failure):
    if res.success or on_failure == "ignore":
        return res
    if on_failure == "raise":
        raise OptimizationError(res.message)
    warnings.warn(res.message, OptimizationWarning, stacklevel=3)
    return res


def minimize(cost, lower, upper, method="aoa", population=8, iterations=10, seed=0, options=None,
             on_failure="warn"):
    """Minimise ``cost`` over the box [lower, upper] (D,); ``cost(X (P, D)) -> (P,)``.

    ``on_failure`` ("warn", "raise", "ignore"): what happens when no candidate had a finite cost
    (``result.success`` is False either way).  ``options``: the method's hyperparameters (an
    unknown name is an error listing the valid ones).
    """
    check_choice("on_failure", on_failure, FAILURE_POLICIES)
    opt = make_optimizer(method, options)
    if not callable(cost):
        raise InputError("cost", type(cost).__name__, "a callable cost(X) -> one value per member")

    def one(X):
        raw = cost(X[0])
        return raw[None] if isinstance(raw, np.ndarray) else np.asarray(raw, dtype=object)[None]

    res = opt.solve(one, lower, upper, problems=1, population=population, iterations=iterations, seed=seed)
    res.x, res.fun, res.history = res.x[0], float(res.fun[0]), res.history[:, 0]
    return _on_failure(res, on_failure)


def minimize_many(cost, lower, upper, problems, method="aoa", population=8, iterations=10, seed=0,
                  options=None, on_failure="warn", rng=None):
    """Minimise M independent problems in lockstep; ``cost(X (M, P, D)) -> (M, P)`` (see :func:`minimize`).

    ``rng``: the random draws' source instead of ``default_rng(seed)``: a numpy Generator, or a
    :class:`symctl.streams.RunStreams` of M streams (problem m's numbers from stream m, whatever
    the other problems of the batch)."""
    check_choice("on_failure", on_failure, FAILURE_POLICIES)
    opt = make_optimizer(method, options)
    res = opt.solve(cost, lower, upper, problems=problems, population=population, iterations=iterations, seed=seed,
                    rng=rng)
    return _on_failure(res, on_failure)
