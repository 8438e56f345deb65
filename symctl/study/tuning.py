"""Gain tuning by a population optimizer on simulated runs (thesis Table 2.5, section 4.3.4).

The whole population of gain vectors is simulated as *one* batch: candidate i is run i of a
B = P batch simulation, so one optimizer iteration costs one batched simulation.  Diverging
candidates get cost +inf (counted by the optimizer).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symctl.errors import InputError
from symctl.metrics import error_stats
from symctl.optim import minimize
from symctl.sim import simulate

__all__ = ["TuningResult", "tune_gains", "rmse_cost"]


@dataclass
class TuningResult:
    gains: np.ndarray
    cost: float
    optimizer: object  #: the OptimizeResult
    names: list


def rmse_cost(result) -> np.ndarray:
    """Per-run RMSE (thesis convention) of the joint error; NaN for diverged runs."""
    return error_stats(result.q_ref[None] - result.q)["rmse_thesis"]


def tune_gains(robot, reference, make_controller, lower, upper, *, names=None, method="aoa", population=20,
               iterations=15, seed=0, options=None, scenario=None, cost=rmse_cost, sim_kwargs=None,
               progress=False) -> TuningResult:
    """Minimise ``cost(simulate(...))`` over gain vectors in [lower, upper].

    ``make_controller(G)`` receives the population G (P, D) and returns a controller whose gains
    are per-run arrays (run i uses row i).
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if lower.shape != upper.shape or lower.ndim != 1:
        raise InputError("bounds", (lower.shape, upper.shape), "two (D,) arrays")
    sim_kwargs = dict(sim_kwargs or {})
    calls = {"n": 0}

    def evaluate(G):
        calls["n"] += 1
        ctrl = make_controller(G)
        res = simulate(robot, ctrl, reference, runs=G.shape[0], scenario=scenario, seed=seed,
                       diverged="nan", **sim_kwargs)
        c = np.asarray(cost(res), float)
        if progress:
            print(f"  tuning evaluation {calls['n']}: best {np.nanmin(c):.6g}", flush=True)
        return c

    res = minimize(evaluate, lower, upper, method=method, population=population, iterations=iterations,
                   seed=seed, options=options)
    return TuningResult(res.x, float(res.fun), res, list(names) if names else [f"g{i}" for i in range(len(lower))])
