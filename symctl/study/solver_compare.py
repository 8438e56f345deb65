"""Metaheuristic vs gradient: replay logged NNMPC problems with every solver.

For each logged problem (parameters p, warm start x0) we compute the best known solution: the
best of an IPOPT multistart (the warm start, the box centre and random points) and, for D <= 2,
a dense grid polished by IPOPT.  Then each solver solves every problem and we report the cost gap
to the best known value ``(J - J*) / max(J*, 1e-12)``, the fraction of problems within 1 %, the
worst bound violation, evaluations / iterations and time per solve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symctl.mpc.solvers import GradientSolver, make_solver

__all__ = ["SolverComparison", "best_known", "compare_solvers", "merge_comparisons", "plot_comparison"]


@dataclass
class SolverComparison:
    J_best: np.ndarray  #: (N,)
    rows: list  #: one dict per solver
    gaps: dict  #: solver -> (N,) relative gaps
    raw: dict = None  #: solver -> per-problem arrays (gap, violation, nfev, failed) and the batch seconds


def _summary(name, raw):
    gap = raw["gap"]
    return {"solver": name, "median_gap": float(np.median(gap)), "p95_gap": float(np.quantile(gap, 0.95)),
            "max_gap": float(np.max(gap)), "within_1pct": float(np.mean(gap <= 0.01)),
            "bound_violation": float(np.max(raw["violation"])),
            "mean_evaluations_or_iterations": float(np.mean(raw["nfev"])),
            "time_per_solve_ms": 1e3 * raw["seconds"] / len(gap), "failures": int(np.sum(raw["failed"])),
            "below_best_known": int(np.sum(gap < -1e-9))}


def merge_comparisons(cmps) -> SolverComparison:
    """Pool comparisons of different problem sets (e.g. the per-joint problems of one loop)."""
    names = list(cmps[0].gaps)
    raw = {}
    for name in names:
        parts = [c.raw[name] for c in cmps]
        raw[name] = {k: np.concatenate([r[k] for r in parts]) for k in ("gap", "violation", "nfev", "failed")}
        raw[name]["seconds"] = float(sum(r["seconds"] for r in parts))
    return SolverComparison(np.concatenate([c.J_best for c in cmps]), [_summary(n, raw[n]) for n in names],
                            {n: raw[n]["gap"] for n in names}, raw)


def best_known(problem, p, x0=None, multistart=4, grid=101, seed=0, chunk=200):
    """J* and x* per problem (N,), (N, D)."""
    rng = np.random.default_rng(seed)
    N = p.shape[0]
    lo, hi = problem.box(p)
    ip = GradientSolver("ipopt", max_iter=300, tol=1e-12)
    starts = [0.5 * (lo + hi)] + ([np.clip(x0, lo, hi)] if x0 is not None else [])
    starts += [lo + rng.random(lo.shape) * (hi - lo) for _ in range(max(0, multistart - len(starts)))]
    if problem.D <= 2:
        g = np.linspace(0, 1, grid)
        mesh = np.stack(np.meshgrid(*([g] * problem.D), indexing="ij"), axis=-1).reshape(-1, problem.D)
        best_grid = np.empty_like(lo)
        for a in range(0, N, chunk):
            sl = slice(a, min(N, a + chunk))
            X = lo[sl, None] + mesh[None] * (hi[sl] - lo[sl])[:, None]
            J = problem.cost_batch(X, p[sl])
            best_grid[sl] = X[np.arange(X.shape[0]), np.argmin(J, axis=1)]
        starts.append(best_grid)
    Jb = np.full(N, np.inf)
    Xb = np.zeros_like(lo)
    for s in starts:
        rep = ip.solve(problem, p, s)
        better = rep.J < Jb
        Jb[better], Xb[better] = rep.J[better], rep.x[better]
        Js = problem.cost_batch(s[:, None], p)[:, 0]  # the start itself (e.g. a grid point) counts too
        better = Js < Jb
        Jb[better], Xb[better] = Js[better], s[better]
    return Jb, Xb


def compare_solvers(problem, p, x0, solvers=("aoa", "pso", "tlbo", "ipopt", "sqp"), solver_options=None,
                    multistart=4, grid=101, seed=0) -> SolverComparison:
    solver_options = solver_options or {}
    Jb, _ = best_known(problem, p, x0, multistart, grid, seed)
    lo, hi = problem.box(p)
    rows, gaps, raws = [], {}, {}
    for name in solvers:
        sol = make_solver(name, **solver_options.get(name, {}))
        if hasattr(sol, "prepare"):  # compile / build outside the timed solve
            sol.prepare(problem, p.shape[0])
        rep = sol.solve(problem, p, x0)
        gap = (rep.J - Jb) / np.maximum(Jb, 1e-12)
        raw = {"gap": gap, "violation": np.max(np.maximum(lo - rep.x, 0) + np.maximum(rep.x - hi, 0), axis=1),
               "nfev": np.asarray(rep.nfev, float), "failed": np.array([s != "ok" for s in rep.status]),
               "seconds": float(rep.seconds)}
        gaps[sol.name], raws[sol.name] = gap, raw
        rows.append(_summary(sol.name, raw))
    return SolverComparison(Jb, rows, gaps, raws)


def plot_comparison(cmp: SolverComparison, path, title=""):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    for name, g in cmp.gaps.items():
        x = np.sort(np.maximum(g, 1e-16))
        a.plot(x, np.arange(1, len(x) + 1) / len(x), label=name)
    a.set_xscale("log")
    a.set_xlabel("relative cost gap to the best known solution")
    a.set_ylabel("fraction of problems")
    a.axvline(0.01, color="k", ls=":", lw=1)
    a.annotate("1 % gap", (0.01, 0.02), xytext=(3, 0), textcoords="offset points", fontsize=8)
    a.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    a.grid(True, alpha=0.3)
    names = [r["solver"] for r in cmp.rows]
    b.bar(names, [r["time_per_solve_ms"] for r in cmp.rows])
    b.set_ylabel("time per solve (ms)")
    b.tick_params(axis="x", rotation=30)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
