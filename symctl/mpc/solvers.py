"""Solvers for :class:`~symctl.mpc.problem.MPCProblem`: metaheuristics and gradient.

All solvers take a batch of problems ``p`` (B, n_p) with warm starts ``x0`` (B, D) and return a
:class:`SolveReport` (x, J, per-problem status, evaluations, wall time).

* ``MetaheuristicSolver(method)``: AOA / PSO / TLBO from :mod:`symctl.optim`, the B problems in
  lockstep (``minimize_many``), the whole population of every problem evaluated in one call.
* ``GradientSolver("ipopt" | "sqp")``: ``nlpsol`` on the *same* CasADi cost with exact
  derivatives: IPOPT, or ``sqpmethod`` with the ``qrqp`` QP solver (the fast option).  Problems
  are solved one by one, warm-started.  A failed solve (infeasible, iteration limit, non-finite)
  is recorded in ``status``; the returned x is then the better of the solver's last iterate (if
  finite and within bounds) and the warm start, so the torque is never silently wrong.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from symctl.errors import InputError
from symctl.optim import minimize_many
from symctl.streams import FAMILY_SOLVER, RunStreams

__all__ = ["SolveReport", "MetaheuristicSolver", "GradientSolver", "make_solver"]


@dataclass
class SolveReport:
    x: np.ndarray  #: (B, D)
    J: np.ndarray  #: (B,)
    status: list  #: per problem: "ok" or the failure and the fallback used
    nfev: np.ndarray  #: cost evaluations (metaheuristics) or solver iterations (gradient), (B,)
    seconds: float  #: wall time for the whole batch
    info: dict = field(default_factory=dict)


class MetaheuristicSolver:
    """AOA / PSO / TLBO on a batch of MPC problems.

    ``compiled``: for AOA, solve batches of at most ``compiled_max_batch`` problems with the
    compiled AOA's random stream (``symctl.optim.aoa_compiled.pack_draws_fast``, drawn from this
    solver's generator): with ``backend="native"`` by the C solve (no per-problem compilation),
    with ``backend="numpy"`` by the CasADi graph of :mod:`symctl.optim.aoa_compiled` compiled per
    problem, population and batch size (the same random numbers and equations: the two agree to the
    cost's rounding, tested).  Larger batches use the numpy solvers' stream.  ``"auto"``: when a C
    compiler exists.

    ``cost``: how the numpy implementation evaluates its populations: ``"native"`` the compiled
    kernel (:class:`~symctl.mpc.native_cost.NativeCost`, equal to the numpy twin to ~1e-15
    relative), ``"numpy"`` the twin (:meth:`MPCProblem.cost_batch`), ``"auto"`` native when a C
    compiler exists.

    ``backend``: where the solver's loops run when the compiled AOA is not used: ``"native"`` the
    whole solve in C (:func:`~symctl.optim.native.solve_native`: the same random
    numbers and arithmetic as the numpy loops with the native cost, so the same decisions bit for
    bit, on ``threads`` OpenMP threads), ``"numpy"`` the numpy loops, ``"auto"`` native when the
    cost is native.
    """

    def __init__(self, method="aoa", population=8, iterations=10, options=None, seed=0, compiled="auto",
                 compiled_max_batch=64, cost="auto", backend="auto", threads=1):
        self.method, self.population, self.iterations = method, population, iterations
        self.options = options or {}
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.name = f"NNMPC-{method.upper()}"
        literal = method == "aoa" and self.options.get("density_updates", 1) != 1
        if literal and (compiled is True or backend == "native"):
            raise InputError("compiled" if compiled is True else "backend", True if compiled is True else backend,
                             "the numpy AOA for density_updates = 2 (the compiled and C solvers follow the paper)")
        if compiled == "auto":
            from symctl.codegen.native import native_available

            compiled = native_available()
        self.compiled = bool(compiled) and method == "aoa" and not literal
        self.compiled_max_batch = compiled_max_batch
        if cost not in ("auto", "numpy", "native"):
            raise InputError("cost", cost, "'auto', 'numpy' (MPCProblem.cost_batch) or 'native' (the compiled kernel)")
        if cost == "auto":
            from symctl.codegen.native import native_available

            cost = "native" if native_available() else "numpy"
        self.cost = cost
        if backend not in ("auto", "numpy", "native"):
            raise InputError("backend", backend, "'auto', 'numpy' (numpy loops) or 'native' (the solve in C)")
        if backend == "native" and cost != "native":
            raise InputError("backend", backend, "'numpy' with cost='numpy' (the native solve uses the native cost)")
        self.backend = ("native" if cost == "native" and not literal else "numpy") if backend == "auto" else backend
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise InputError("threads", threads, "a positive number of threads")
        self.threads = int(threads)
        self._native = {}
        self._costs = {}

    def bind_runs(self, run_ids):
        """Draw from per-run streams from now on: row b of a batch is run ``run_ids[b]``, whose
        numbers come from ``RunStreams(seed, ...)`` whatever the batch (the closed loop of
        :func:`symctl.sim.simulate` calls this through ``NNMPC.reset``).  Every solve must then
        be of ``len(run_ids)`` problems, and the random stream is chosen by the options alone
        (the compiled AOA's whenever ``compiled``), never by the batch size."""
        self.rng = RunStreams(self.seed, run_ids, (FAMILY_SOLVER,))

    def _per_run(self) -> bool:
        return isinstance(self.rng, RunStreams)

    def cost_of(self, problem):
        """The batched cost ``(X (M, P, D), p (M, n_p)) -> (M, P)`` this solver evaluates."""
        if self.cost == "numpy":
            return problem.cost_batch
        key = id(problem)
        if key not in self._costs:
            from .native_cost import NativeCost

            self._costs[key] = (problem, NativeCost(problem))  # (the problem kept alive: its id stays unique)
        return self._costs[key][1]

    def prepare(self, problem, runs: int):
        """Compile / build everything a batch of ``runs`` problems needs (outside timed steps)."""
        if self.compiled and (runs <= self.compiled_max_batch or self._per_run()) and self.backend == "numpy":
            self._native_for(problem, runs)
        else:
            self.cost_of(problem)

    def _native_for(self, problem, B):
        from symctl.codegen.native import BatchFunction
        from symctl.optim import AOA
        from symctl.optim.aoa_compiled import aoa_solve_function

        key = (id(problem), B)
        if key not in self._native:
            # derivative-free: the unguarded graph (same values, see MPCProblem.cost_function)
            f = aoa_solve_function(problem.cost_function(guarded=False), self.population, self.iterations,
                                   AOA(**self.options))
            self._native[key] = BatchFunction(f, B, "native", flags=("-O3",))
        return self._native[key]

    def _compiled_solve(self, problem, p, lo, hi):
        if self.backend == "native":  # the C solve on the compiled AOA's stream: no per-problem compilation
            from symctl.optim.native import solve_native

            x, J, _, _ = solve_native("aoa", self.cost_of(problem), p, lo, hi, population=self.population,
                                      iterations=self.iterations, options=self.options, threads=self.threads,
                                      draws="compiled", rng=self.rng)
            return x, J
        from symctl.optim.aoa_compiled import pack_draws_fast

        B = p.shape[0]
        rand = pack_draws_fast(self.rng, B, self.population, problem.D, self.iterations)
        x, J = self._native_for(problem, B)(p, lo, hi, rand)
        return x, J.reshape(-1)

    def solve(self, problem, p, x0=None) -> SolveReport:
        lo, hi = problem.box(p)
        if self.compiled and (p.shape[0] <= self.compiled_max_batch or self._per_run()):
            t0 = time.perf_counter()
            x, J = self._compiled_solve(problem, p, lo, hi)
            el = time.perf_counter() - t0
            nfev = self.population * (self.iterations + 1)
            return SolveReport(x, J, ["ok"] * p.shape[0], np.full(p.shape[0], nfev), el, {"compiled": True})
        t0 = time.perf_counter()
        cost = self.cost_of(problem)
        if self.backend == "native":
            from symctl.optim.native import solve_native

            kw = {"rng": self.rng} if self._per_run() else {"seed": int(self.rng.integers(2**63))}
            x, fun, n_nan, nfev = solve_native(self.method, cost, p, lo, hi, population=self.population,
                                               iterations=self.iterations, options=self.options,
                                               threads=self.threads, **kw)
            el = time.perf_counter() - t0
            status = ["no-finite-cost" if not np.isfinite(J) else "ok" for J in fun]
            return SolveReport(x, fun, status, np.full(p.shape[0], nfev), el, {"n_nan": n_nan})
        kw = {"rng": self.rng} if self._per_run() else {"seed": int(self.rng.integers(2**63))}
        res = minimize_many(lambda X: cost(X, p), lo, hi, problems=p.shape[0], method=self.method,
                            population=self.population, iterations=self.iterations, options=self.options,
                            on_failure="ignore", **kw)
        el = time.perf_counter() - t0
        status = ["no-finite-cost" if not np.isfinite(J) else "ok" for J in res.fun]
        return SolveReport(res.x, res.fun, status, np.full(p.shape[0], res.nfev), el, {"n_nan": res.n_nan})


class GradientSolver:
    def __init__(self, kind="ipopt", max_iter=100, tol=1e-8):
        if kind not in ("ipopt", "sqp"):
            raise InputError("kind", kind, "'ipopt' or 'sqp'")
        self.kind, self.max_iter, self.tol = kind, max_iter, tol
        self.name = "NNMPC-IPOPT" if kind == "ipopt" else "NNMPC-SQP"
        self._solvers = {}

    def prepare(self, problem, runs: int):
        self._solver(problem)

    def _solver(self, problem):
        key = id(problem)
        if key not in self._solvers:
            x = ca.SX.sym("x", problem.D)
            p = ca.SX.sym("p", problem.n_p)
            f = problem.cost_function()(x, p)
            g = problem.du_constraints(x) if (problem.settings.Nu > 1 and np.any(np.isfinite(problem.du_max))) else ca.SX(0, 1)
            nlp = {"x": x, "p": p, "f": f, "g": g}
            if self.kind == "ipopt":
                opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": self.tol,
                        "ipopt.max_iter": self.max_iter, "ipopt.acceptable_tol": 1e-8,
                        "ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-9,
                        "ipopt.warm_start_mult_bound_push": 1e-9, "ipopt.mu_init": 1e-6, "error_on_fail": False}
                S = ca.nlpsol("mpc_ipopt", "ipopt", nlp, opts)
            else:
                opts = {"qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False,
                                                           "error_on_fail": False},
                        "print_header": False, "print_iteration": False, "print_time": False, "print_status": False,
                        "max_iter": self.max_iter, "tol_pr": 1e-10, "tol_du": 1e-10, "error_on_fail": False,
                        # the exact Hessian of the NN cost is indefinite: qrqp needs a convex QP (an
                        # indefinite one made CasADi 3.8 abort with heap corruption on a D = 1 problem)
                        "convexify_strategy": "eigen-clip"}
                S = ca.nlpsol("mpc_sqp", "sqpmethod", nlp, opts)
            dm = np.where(np.isfinite(problem.du_max_decided), problem.du_max_decided, 1e20)
            glim = np.tile(dm, problem.settings.Nu - 1) if g.shape[0] else np.zeros(0)
            self._solvers[key] = (S, -glim, glim)
        return self._solvers[key]

    def solve(self, problem, p, x0=None) -> SolveReport:
        S, lbg, ubg = self._solver(problem)
        lo, hi = problem.box(p)
        B = p.shape[0]
        x0 = 0.5 * (lo + hi) if x0 is None else np.clip(x0, lo, hi)
        X = np.empty((B, problem.D))
        iters = np.zeros(B, dtype=int)
        status = []
        f = problem.cost_function()
        t0 = time.perf_counter()
        for b in range(B):
            sol = S(x0=x0[b], p=p[b], lbx=lo[b], ubx=hi[b], lbg=lbg, ubg=ubg)
            try:
                st = S.stats()
            except RuntimeError:  # CasADi 3.8's sqpmethod with constraints g fails to report its stats
                st = {"return_status": "solver stats unavailable (CasADi)"}
            x = np.asarray(sol["x"]).ravel()
            iters[b] = st.get("iter_count", 0)
            ok = bool(st.get("success", False)) and np.all(np.isfinite(x))
            # IPOPT relaxes every bound by bound_relax_factor = 1e-8 (times max(1, |bound|)): an iterate
            # that close to the box is a success, clipped onto it
            inside = (np.all(x >= lo[b] - 1e-8 * np.maximum(1.0, np.abs(lo[b])) - 1e-12)
                      and np.all(x <= hi[b] + 1e-8 * np.maximum(1.0, np.abs(hi[b])) + 1e-12))
            if ok and inside:
                X[b] = np.clip(x, lo[b], hi[b])
                status.append("ok")
            else:
                cand = [x0[b]] + ([np.clip(x, lo[b], hi[b])] if np.all(np.isfinite(x)) else [])
                Js = [float(f(c, p[b])) for c in cand]
                X[b] = cand[int(np.argmin(Js))]
                status.append(f"{st.get('return_status', 'failed')}; fallback: "
                              f"{'warm start' if int(np.argmin(Js)) == 0 else 'clipped last iterate'}")
        el = time.perf_counter() - t0
        J = np.array([float(f(X[b], p[b])) for b in range(B)])
        return SolveReport(X, J, status, iters, el)


def make_solver(name: str, **kw):
    """'aoa' | 'pso' | 'tlbo' | 'ipopt' | 'sqp'."""
    key = name.lower()
    if key in ("aoa", "pso", "tlbo"):
        return MetaheuristicSolver(key, **kw)
    if key in ("ipopt", "sqp"):
        return GradientSolver(key, **kw)
    raise InputError("solver", name, "'aoa', 'pso', 'tlbo', 'ipopt' or 'sqp'")
