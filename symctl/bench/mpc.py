"""``symctl bench mpc``: time per NNMPC solve on the 2-DoF problem (thesis section 2.4.3).

Problem: N1 = 1, N2 = 4, Nu = 1, R = 4e-4, two 8-20-1 networks, torque bounds of the planar arm.
By default the trained predictor and the first 200 logged closed-loop problems of
``results/chapter2_quick`` (written by the README's main command) are used; without them,
random-weight networks and synthetic problems.  The problems are solved by AOA, PSO, TLBO
(P_s = 8, s_max = 10) one problem per call ("single-run") and by 1000 copies solved at once
("batched", time per run-step), and by IPOPT cold (box centre) and warm (previous solution) and
SQP (qrqp) warm, all in the same process.
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["run_mpc_bench", "bench_problem"]


def bench_problem(seed=0):
    from symctl.mpc.problem import MPCProblem, MPCSettings
    from symctl.nn import MLP, NARXPredictor
    from symctl.robots import load_robot

    rng = np.random.default_rng(seed)
    nets = [MLP(rng.normal(scale=0.5, size=(20, 8)), rng.normal(size=20), rng.normal(scale=0.3, size=(1, 20)),
                rng.normal(size=1), np.zeros(8), np.r_[np.full(4, 5.0), np.ones(4)], np.zeros(1), np.ones(1),
                outputs=(j,)) for j in range(2)]
    pred = NARXPredictor(nets, 2, 1, 1, 0.01)
    lim = load_robot("planar2dof").effort_limits
    prob = MPCProblem(pred, MPCSettings(N1=1, N2=4, Nu=1, R=4e-4), u_min=-lim, u_max=lim)
    t = np.arange(200) * 0.01
    y = 0.5 * np.sin(2 * np.pi * 0.2 * t)
    p = []
    for k in range(len(t)):
        u_hist = np.full((1, 2, 2), np.sin(t[k]))
        y_hist = np.array([[[y[k], y[k - 1] if k else y[0]]] * 2])
        ref = np.stack([0.5 * np.sin(2 * np.pi * 0.2 * (t[k] + 0.01 * i)) for i in range(1, 5)])[:, None].repeat(2, 1)
        p.append(prob.pack(u_hist, y_hist, ref)[0])
    return prob, np.array(p)


def logged_problem(directory):
    """The trained predictor and the logged closed-loop problems of a Chapter 2 study run."""
    from pathlib import Path

    from symctl.mpc.problem import MPCProblem, MPCSettings
    from symctl.nn import NARXPredictor
    from symctl.robots import load_robot

    d = Path(directory)
    files = sorted(d.glob("problems_sinusoidal_aoa_*.npz"))
    if not (d / "predictor.npz").is_file() or not files:
        return None
    lim = load_robot("planar2dof").effort_limits
    prob = MPCProblem(NARXPredictor.load(d / "predictor.npz"), MPCSettings(N1=1, N2=4, Nu=1, R=4e-4),
                      u_min=-lim, u_max=lim)
    from symctl.fileio import ArraySpec, read_npz

    z, _ = read_npz(files[0], {"p": ArraySpec(2)}, what="logged MPC problems", require_meta=False)
    return prob, z["p"][:200]


def run_mpc_bench(markdown=False, batch=1000, repeats=200, problems_dir="results/chapter2_quick",
                  decomposition="coupled", as_json=False):
    """``decomposition="per-joint"``: every sample is the two D = 1 problems of the per-joint reading
    (same parameters p), and the times are per sample (both problems).  ``as_json``: print
    ``{"rows": [{"solver", "single_ms", "batched_ms", "threads", "backend"}], "roofline": ...,
    "lower_bound_ms_per_run_step": {solver: ms}}`` instead of the table: the lower bound is the
    solve's cost evaluations per run-step times the cost kernel's roofline bound per candidate
    (``symctl bench cost``), shared by two cores."""
    logged = logged_problem(problems_dir) if problems_dir else None
    prob, P = logged if logged is not None else bench_problem()
    source = f"logged sinusoidal closed-loop problems of {problems_dir}" if logged is not None else \
        "synthetic problems, random-weight networks"
    probs = _problems(prob, decomposition)
    rows, jrows = [], []
    for m in ("aoa", "pso", "tlbo"):
        _time_metaheuristic(m, probs, P, repeats, batch, rows, jrows)
    for kind, warm in (("ipopt", False), ("ipopt", True), ("sqp", True)):
        _time_gradient(kind, warm, probs, P, rows, jrows)
    if as_json:
        _print_json(probs, source, decomposition, batch, jrows)
        return jrows
    print(f"# symctl bench mpc: 2-DoF NNMPC (N2 = 4, Nu = 1, two 8-20-1 nets), {decomposition} "
          f"({len(probs)} problem(s) of D = {probs[0].D} per sample), P_s = 8, s_max = 10; "
          f"{repeats} single samples, batch of {batch} runs; {source}")
    from .table import print_table

    print_table(["solver", "single-run (ms / sample)", f"batched, numpy (ms / run-step, {batch} runs)",
            "batched, numpy loops + C cost", "batched, C solve, 1 thread", "batched, C solve, 2 threads",
            "C solve 2 threads / single-run"], rows, markdown)
    return rows


def _problems(prob, decomposition):
    """The sample's problems: the coupled one, or one per joint (the per-joint reading)."""
    from dataclasses import replace

    from symctl.mpc.problem import MPCProblem

    if decomposition != "per-joint":
        return [prob]
    s = replace(prob.settings, decomposition="per-joint")
    return [MPCProblem(prob.predictor, s, u_min=prob.u_min, u_max=prob.u_max, joint=j) for j in range(prob.n)]


def _time_metaheuristic(m, probs, P, repeats, batch, rows, jrows):
    """One metaheuristic: single-run solves, then a batch under each backend (rows appended)."""
    from symctl.mpc.solvers import MetaheuristicSolver

    sol = MetaheuristicSolver(m, population=8, iterations=10, seed=0)
    for pr in probs:
        sol.solve(pr, P[:1])  # warm-up (and compile)
    t0 = time.perf_counter()
    for k in range(repeats):
        for pr in probs:
            sol.solve(pr, P[k % len(P)][None])
    single = (time.perf_counter() - t0) / repeats
    pb = np.repeat(P[:1], batch, axis=0)
    batched = {}
    # numpy loops with the numpy / the compiled cost; the whole solve in C on 1 and 2 threads
    for key, kw in (("numpy", dict(cost="numpy", backend="numpy")), ("cost", dict(cost="native", backend="numpy")),
                    ("c1", dict(cost="native", backend="native", threads=1)),
                    ("c2", dict(cost="native", backend="native", threads=2))):
        bs = MetaheuristicSolver(m, population=8, iterations=10, seed=0, **kw)
        for pr in probs:
            bs.solve(pr, pb[:2])  # warm-up (and compile)
        t0 = time.perf_counter()
        for pr in probs:
            bs.solve(pr, pb)
        batched[key] = (time.perf_counter() - t0) / batch
    for key, th, be in (("numpy", 1, "numpy"), ("cost", 1, "numpy loops, C cost"), ("c1", 1, "C"), ("c2", 2, "C")):
        jrows.append({"solver": f"NNMPC-{m.upper()}", "single_ms": single * 1e3, "batched_ms": batched[key] * 1e3,
                      "threads": th, "backend": be})
    rows.append([f"NNMPC-{m.upper()}", f"{single * 1e3:.3f}", f"{batched['numpy'] * 1e3:.4f}",
                 f"{batched['cost'] * 1e3:.4f}", f"{batched['c1'] * 1e3:.4f}", f"{batched['c2'] * 1e3:.4f}",
                 f"{batched['c2'] / single:.3f}"])


def _time_gradient(kind, warm, probs, P, rows, jrows):
    """A gradient solver over the logged problems, warm-started from the previous solution or cold."""
    from symctl.mpc.solvers import GradientSolver

    sol = GradientSolver(kind)
    for pr in probs:
        sol.solve(pr, P[:1])
    xs = [None] * len(probs)
    t0 = time.perf_counter()
    for k in range(len(P)):
        for i, pr in enumerate(probs):
            xs[i] = sol.solve(pr, P[k][None], xs[i] if warm else None).x
    el = (time.perf_counter() - t0) / len(P)
    rows.append([f"NNMPC-{kind.upper()} {'warm' if warm else 'cold'}", f"{el * 1e3:.3f}", "—", "—", "—", "—", "—"])
    jrows.append({"solver": f"NNMPC-{kind.upper()} {'warm' if warm else 'cold'}", "single_ms": el * 1e3,
                  "batched_ms": None, "threads": 1, "backend": "CasADi nlpsol"})


def _print_json(probs, source, decomposition, batch, jrows):
    """The JSON form, with the roofline lower bound per run-step of each metaheuristic."""
    import json

    from symctl.mpc.native_cost import operation_counts
    from symctl.optim.native import evaluations

    from .roofline import roofline

    roof = roofline()
    per_candidate = sum(operation_counts(pr)["madd"] * roof["ns_per_madd"]
                        + operation_counts(pr)["sigmoid"] * roof["ns_per_sigmoid"] for pr in probs)
    bound = {f"NNMPC-{m.upper()}": evaluations(m, 8, 10) * per_candidate * 1e-6 / 2 for m in ("aoa", "pso", "tlbo")}
    print(json.dumps({"problem": source, "decomposition": decomposition, "batch": batch, "rows": jrows,
                      "roofline": roof, "lower_bound_ms_per_run_step": bound}, indent=1))
