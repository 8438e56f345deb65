"""``symctl bench cost``: the NNMPC cost of many candidates: numpy twin vs the compiled kernel.

Problem: the Chapter 2 problem of ``symctl bench mpc`` (logged problems of
``results/chapter2_quick`` when present, else synthetic), ``batch`` problems x ``population``
candidates per call, as a metaheuristic's batched iteration evaluates them.  Rows: the numpy twin
(``MPCProblem.cost_batch``, the baseline of the ratios), the kernel with its polynomial
exponential and with libm's; every one timed in the same run (best of ``repeats``).  The roofline:
this core's measured time per multiply-add and per sigmoid in the kernel's own inner loops
(:func:`symctl.bench.roofline.roofline`) times the kernel's operation counts per candidate
(:func:`~symctl.mpc.native_cost.operation_counts`) is the lower bound the kernel row is
compared with.
"""

from __future__ import annotations

import json

import numpy as np

__all__ = ["run_cost_bench"]


def run_cost_bench(markdown=False, batch=1000, population=8, repeats=10, problems_dir="results/chapter2_quick",
                   as_json=False, seed=0):
    from symctl.mpc.native_cost import NativeCost, operation_counts

    from .roofline import roofline

    from .dynamics import _best
    from .mpc import bench_problem, logged_problem
    from .table import print_table

    logged = logged_problem(problems_dir) if problems_dir else None
    prob, P = logged if logged is not None else bench_problem()
    source = f"logged problems of {problems_dir}" if logged is not None else "synthetic problems, random-weight networks"
    rng = np.random.default_rng(seed)
    p = P[rng.integers(0, len(P), batch)]
    lo, hi = prob.box(p)
    X = lo[:, None] + (hi - lo)[:, None] * rng.random((batch, population, prob.D))
    lanes = batch * population
    t_np = _best(lambda: prob.cost_batch(X, p), max(2, repeats // 3))
    poly, libm = NativeCost(prob, "poly"), NativeCost(prob, "libm")
    poly(X, p)  # compile (once per machine) and warm up
    t_poly = _best(lambda: poly(X, p), repeats)
    t_libm = _best(lambda: libm(X, p), repeats)
    ops = operation_counts(prob)
    roof = roofline()
    bound = ops["madd"] * roof["ns_per_madd"] + ops["sigmoid"] * roof["ns_per_sigmoid"]
    err = float(np.max(np.abs(poly(X, p) - prob.cost_batch(X, p)) / np.abs(prob.cost_batch(X, p))))
    from .roofline import compile_seconds

    t_compile = compile_seconds()  # the one library of the cost and the three solvers, any P / network / horizon
    rows = [{"cost": "numpy twin (MPCProblem.cost_batch)", "ns_per_candidate": 1e9 * t_np / lanes, "ratio": 1.0},
            {"cost": "kernel, libm exp", "ns_per_candidate": 1e9 * t_libm / lanes, "ratio": t_libm / t_np},
            {"cost": "kernel, polynomial exp", "ns_per_candidate": 1e9 * t_poly / lanes, "ratio": t_poly / t_np},
            {"cost": "roofline bound (one core)", "ns_per_candidate": bound, "ratio": bound * lanes * 1e-9 / t_np}]
    info = {"problem": f"{source}; D = {prob.D}, N2 = {prob.settings.N2}, networks {prob.predictor.folded.W1.shape}",
            "lanes": lanes, "ops_per_candidate": ops, "roofline": roof,
            "kernel_over_bound": 1e9 * t_poly / lanes / bound, "max_relative_difference_to_numpy": err,
            "compile_seconds": t_compile}
    if as_json:
        print(json.dumps({"rows": rows, **info}, indent=1))
        return rows, info
    print(f"# symctl bench cost: {info['problem']}; {batch} problems x {population} candidates per call, one core; "
          f"per candidate {ops['madd']} multiply-adds and {ops['sigmoid']} sigmoids; measured "
          f"{roof['ns_per_madd']:.3f} ns / multiply-add, {roof['ns_per_sigmoid']:.3f} ns / sigmoid")
    print_table(["cost", "ns / candidate", "time / numpy twin"],
           [[r["cost"], f"{r['ns_per_candidate']:.1f}", f"{r['ratio']:.3f}"] for r in rows], markdown)
    print(f"kernel (polynomial exp) = {info['kernel_over_bound']:.2f} x the roofline bound; "
          f"largest relative difference to the numpy twin {err:.2g}; the library (cost + AOA / PSO / TLBO, any "
          f"population, network and horizon) compiles in {t_compile:.2f} s")
    return rows, info
