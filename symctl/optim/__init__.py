"""Population metaheuristics (AOA, PSO, TLBO) with batched cost evaluation."""

from .aoa import AOA
from .base import OptimizeResult, Optimizer, minimize, minimize_many
from .pso import PSO
from .tlbo import TLBO

__all__ = ["minimize", "minimize_many", "OptimizeResult", "Optimizer", "AOA", "PSO", "TLBO"]
