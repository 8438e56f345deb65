"""The NNMPC machinery: the problem (a CasADi graph and its numpy twin), its solvers and its cost
compiled in C.

The path of a solve is one way: a controller (:class:`symctl.control.nnmpc.NNMPC`) builds an
:class:`MPCProblem`, a solver (:func:`make_solver`) minimises it, the metaheuristics of
:mod:`symctl.optim` (numpy, or whole in C through :func:`symctl.optim.native.solve_native`)
evaluating the populations with :class:`NativeCost` or the numpy twin, and IPOPT / SQP on the same
CasADi graph.
"""

from .native_cost import NativeCost
from .problem import BIG, MPCProblem, MPCSettings
from .solvers import GradientSolver, MetaheuristicSolver, SolveReport, make_solver

__all__ = ["MPCProblem", "MPCSettings", "BIG", "make_solver", "MetaheuristicSolver", "GradientSolver", "SolveReport",
           "NativeCost"]
