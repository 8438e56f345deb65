"""How much budget a metaheuristic needs to match IPOPT on the Chapter 2 NNMPC problems (issue 14).

    python studies/solver_budget.py --source results/chapter2_quick --preset quick --out results/solver_budget

The logged closed-loop problems of a Chapter 2 study run (``--source``: its ``predictor.npz`` and
``problems_*_aoa_*.npz``, written by ``studies/chapter2_nnmpc.py`` with its default coupled
reading; a per-joint run's problems are used with ``--decomposition per-joint``) are solved by
AOA, PSO and TLBO over a grid of populations P_s x iterations s_max with several seeds, all
problems of a (method, P_s, s_max, seed) in one batched C solve.  For every cell: the relative
cost gap to the best known solution J* (the best of an IPOPT multistart and, for D <= 2, a grid
polished by IPOPT: symctl.study.solver_compare.best_known), its quantiles, the fraction of
(problem, seed) solves within 1 % and 10 % of J*, the cost evaluations per solve and the wall time
per solve (the batch's time / its problems).  IPOPT and SQP, warm (the logged warm start) and
cold (the box centre), are the reference points.  The answer per metaheuristic: the smallest
budget (evaluations, and time) within 1 % of J* on 95 % of the solves, or that no cell of the grid
reaches it.  Jobs run through symctl.study.run_jobs (``--scheduler`` for a Dask cluster).
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np


from symctl.errors import InputError
from symctl.fileio import ArraySpec, read_npz, save_npz_atomic
from symctl.metrics import error_stats
from symctl.study import write_table
from symctl.study.chunks import chunked, merge_chunk_records, per_run_stats
from symctl.study.cluster import study_runner
from symctl.study.runner import reuse_summary

METHODS = ("aoa", "pso", "tlbo")
#: grid per preset: populations, iterations, seeds, every k-th logged problem, best-known grid points
PRESETS = {
    "smoke": {"P": (4, 8), "S": (2, 4), "seeds": 2, "every": 20, "grid": 21, "multistart": 2, "cl_runs": 1},
    "quick": {"P": (4, 8, 16, 32, 64), "S": (5, 10, 20, 40, 80), "seeds": 5, "every": 4, "grid": 101,
              "multistart": 4, "cl_runs": 5},
    "full": {"P": (4, 8, 16, 32, 64), "S": (5, 10, 20, 40, 80), "seeds": 20, "every": 1, "grid": 101,
             "multistart": 4, "cl_runs": 100},
}
THESIS_BUDGET = (8, 10)  #: P_s = 8, s_max = 10 (thesis section 2.4.3)
#: the budget each source study solves with (Chapter 2: the thesis's; MICO: its presets' 40 x 15)
STUDY_BUDGET = {"chapter2": THESIS_BUDGET, "mico": (40, 15)}
#: the source run's predictor and logged problems, copied into the results directory: the jobs read
#: them there, so they travel to workers that do not share this filesystem (run_jobs' ship)
SOURCE = "source"


def _positive_ints(name, values):
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0:
            raise InputError(name, list(values), "positive integers")
        out.append(int(v))
    if not out:
        raise InputError(name, list(values), "at least one positive integer")
    return tuple(out)


#: the logged problem files of each source study (chapter2_nnmpc.closed_loop_job: its Table 2.6
#: AOA rows, ``problems_<reference>_aoa_eps0.0_mNone_0[_per-joint].npz``; mico_adrc_pp.job: its
#: undisturbed NNMPC run, ``problems_NNMPC_none_...npz``)
SOURCE_GLOB = {"chapter2": "problems_*_aoa_*.npz", "mico": "problems_NNMPC_none_*.npz"}


def source_files(source: Path, decomposition: str, kind: str = "chapter2") -> list:
    """The logged problem files of ``decomposition`` in a results directory of study ``kind``."""
    if kind not in SOURCE_GLOB:
        raise InputError("--source-kind", kind, f"one of {sorted(SOURCE_GLOB)}")
    if kind == "mico" and decomposition != "coupled":
        raise InputError("--decomposition", decomposition, "'coupled' for the MICO problems (its NNMPC is coupled)")
    files = sorted(f.name for f in Path(source).glob(SOURCE_GLOB[kind])
                   if f.stem.endswith("_per-joint") == (decomposition == "per-joint"))
    if not (Path(source) / "predictor.npz").is_file() or not files:
        script = "chapter2_nnmpc.py" if kind == "chapter2" else "mico_adrc_pp.py"
        raise InputError("--source", str(source), f"a {kind} results directory with predictor.npz and "
                         f"{SOURCE_GLOB[kind]} of the {decomposition} reading (python studies/{script} --out "
                         f"{source})")
    return files


def problems(source: Path, decomposition: str, kind: str = "chapter2", preset: str = "quick"):
    """The source run's MPC problems (one per decided joint set) and the logged (p, x0)."""
    from symctl.nn import NARXPredictor

    files = source_files(source, decomposition, kind)
    pred = NARXPredictor.load(Path(source) / "predictor.npz")
    if kind == "chapter2":
        import chapter2_nnmpc as ch2

        ctrl = ch2.make_controller("aoa", ch2.arm(), pred, decomposition=decomposition)
    else:
        import mico_adrc_pp as mico

        ctrl = mico.controller("NNMPC", pred, preset)
    P, X0 = [], []
    for f in files:
        z, _ = read_npz(Path(source) / f, {"p": ArraySpec(2), "x0": ArraySpec(2)}, what="logged MPC problems",
                        require_meta=False)
        P.append(z["p"])
        X0.append(z["x0"])
    return ctrl.problems, np.concatenate(P), np.concatenate(X0), files


def _select(p, x0, every):
    return p[::every], x0[::every]


def _gap(J, Jb):
    return (J - Jb) / np.maximum(Jb, 1e-12)


def best_known_job(out, preset, decomposition, logged, source_kind, source_preset):
    """J* of every selected problem (written to ``best_known<reading>.npz``)."""
    from symctl.study.solver_compare import best_known

    cfg = PRESETS[preset]
    probs, p, x0, _ = problems(Path(out) / SOURCE, decomposition, source_kind, source_preset)
    p, x0 = _select(p, x0, cfg["every"])
    t0 = time.perf_counter()
    arrays, o = {}, 0
    for j, prob in enumerate(probs):
        Jb, _ = best_known(prob, p, x0[:, o:o + prob.D], multistart=cfg["multistart"], grid=cfg["grid"])
        arrays[f"J_{j}"] = Jb
        o += prob.D
    name = f"best_known_{decomposition}.npz"
    save_npz_atomic(Path(out) / name, True, **arrays)
    return {"problems": int(len(p)), "subproblems": len(probs), "file": name, "seconds": time.perf_counter() - t0}


def _load_best(out, decomposition, n):
    z, _ = read_npz(Path(out) / f"best_known_{decomposition}.npz", {f"J_{j}": ArraySpec(1) for j in range(n)},
                    what="best known costs", require_meta=False)
    return [z[f"J_{j}"] for j in range(n)]


def cell_job(out, preset, decomposition, logged, source_kind, source_preset, method, population, iterations_grid, seeds):
    """Every (iterations, seed) of one (method, population): gap statistics per iterations."""
    from symctl.mpc.solvers import MetaheuristicSolver

    cfg = PRESETS[preset]
    probs, p, x0, _ = problems(Path(out) / SOURCE, decomposition, source_kind, source_preset)
    p, _ = _select(p, x0, cfg["every"])
    best = _load_best(out, decomposition, len(probs))
    rows = []
    for S in iterations_grid:
        gaps, seconds, nfev = [], 0.0, 0
        for seed in range(seeds):
            # compiled=False: every method on the numpy solvers' stream, solved in C (the compiled AOA's
            # own stream is only for batches of <= 64 problems)
            sol = MetaheuristicSolver(method, population=population, iterations=S, seed=1000 + seed, compiled=False)
            for prob, Jb in zip(probs, best):
                sol.prepare(prob, len(p))
                rep = sol.solve(prob, p)
                gaps.append(_gap(rep.J, Jb))
                seconds += rep.seconds
                nfev = int(rep.nfev[0])
        g = np.concatenate(gaps)
        n_solves = len(g) / len(probs)  # a sample of the per-joint reading is one solve per joint
        rows.append({"iterations": S, "evaluations": nfev * len(probs), "solves": int(len(g)),
                     "median_gap": float(np.median(g)), "p90_gap": float(np.quantile(g, 0.9)),
                     "p95_gap": float(np.quantile(g, 0.95)), "within_1pct": float(np.mean(g <= 0.01)),
                     "within_10pct": float(np.mean(g <= 0.10)), "ms_per_solve": 1e3 * seconds / n_solves,
                     "quantiles": np.quantile(g, [0.1, 0.25, 0.5, 0.75, 0.9]).tolist()})
    return {"method": method, "population": population, "decomposition": decomposition, "rows": rows}


def gradient_job(out, preset, decomposition, logged, source_kind, source_preset, kind, warm):
    """IPOPT / SQP from the logged warm start or the box centre: the reference points."""
    from symctl.mpc.solvers import GradientSolver

    cfg = PRESETS[preset]
    probs, p, x0, _ = problems(Path(out) / SOURCE, decomposition, source_kind, source_preset)
    p, x0 = _select(p, x0, cfg["every"])
    best = _load_best(out, decomposition, len(probs))
    sol = GradientSolver(kind)
    gaps, seconds, iters, o = [], 0.0, [], 0
    for prob, Jb in zip(probs, best):
        sol.prepare(prob, len(p))
        rep = sol.solve(prob, p, x0[:, o:o + prob.D] if warm else None)
        gaps.append(_gap(rep.J, Jb))
        seconds += rep.seconds
        iters.append(np.asarray(rep.nfev, float))
        o += prob.D
    g = np.concatenate(gaps)
    return {"solver": f"{kind.upper()} {'warm' if warm else 'cold'}", "median_gap": float(np.median(g)),
            "p90_gap": float(np.quantile(g, 0.9)), "p95_gap": float(np.quantile(g, 0.95)),
            "within_1pct": float(np.mean(g <= 0.01)), "within_10pct": float(np.mean(g <= 0.10)),
            "ms_per_solve": 1e3 * seconds / len(p), "iterations": float(np.mean(np.concatenate(iters)))}


def _summarise_closed_loop(per):
    return {"mae": float(per["mae"].mean()), "rmse": float(per["rmse"].mean())}


def merge_closed_loop(chunks):
    return merge_chunk_records(chunks, _summarise_closed_loop, timing=("ms_per_step_per_run",))


def _run_errors(q_ref, q):
    st = error_stats(q_ref - q)
    return {"mae": st["mae"], "rmse": st["rmse_thesis"]}


@chunked(merge_closed_loop)
def closed_loop_job(out, preset, decomposition, logged, source_kind, source_preset, method, population, iterations,
                    runs, first_run=0):
    """Runs ``first_run ..`` of Table 2.6's sinusoidal row of ``method`` (NNMPC on the source run's
    predictor) at one budget; ``population = 0``: IPOPT instead (the reference row)."""
    import chapter2_nnmpc as ch2
    from symctl.nn import NARXPredictor
    from symctl.sim import simulate

    pred = NARXPredictor.load(Path(out) / SOURCE / "predictor.npz")
    ref, q0 = ch2._refs(source_preset)["sinusoidal"]
    robot = ch2.arm()
    name = "ipopt" if population == 0 else method
    ctrl = ch2.make_controller(name, robot, pred, decomposition=decomposition, compiled=False,
                               budget=(population, iterations))
    res = simulate(robot, ctrl, ref, runs=runs, first_run=first_run, seed=0, q0=q0)
    per = per_run_stats(_run_errors, np.broadcast_to(res.q_ref, res.q.shape), res.q)
    return {"method": name, "population": population, "iterations": iterations, "runs": runs, "first_run": first_run,
            "per_run": {k: v.tolist() for k, v in per.items()},
            "ms_per_step_per_run": 1e3 * float(np.nanmean(res.compute_time)) / runs}


def budgets_to_try(cells, best, grads):
    """Per metaheuristic: the thesis's budget, its 95 % budget (fewest evaluations), and the cell
    whose batched time per solve is closest to warm IPOPT's one-problem time."""
    ip = next(g for g in grads if g["solver"] == "IPOPT warm")["ms_per_solve"]
    out = {}
    for m in METHODS:
        cand = {"thesis (8 x 10)": THESIS_BUDGET}
        if best[m] is not None:
            b = best[m]["by_evaluations"]
            cand["95 % within 1 %"] = (b["population"], b["iterations"])
        mine = [(abs(np.log(c["ms_per_solve"] / ip)), P, c["iterations"]) for (mm, P), rec in cells.items() if mm == m
                for c in rec["rows"]]
        if mine:
            _, P, S = min(mine)
            cand["IPOPT's time per solve"] = (P, S)
        out[m] = cand
    return out


def smallest_budget(cells, target=0.95, gap="within_1pct"):
    """Per method: the cell of fewest evaluations (ties: least time) reaching ``target``, and the
    cell of least time reaching it; None when no cell does."""
    out = {}
    for m in METHODS:
        ok = [dict(c, population=P) for (mm, P), rec in cells.items() if mm == m for c in rec["rows"]
              if c[gap] >= target]
        out[m] = None if not ok else {"by_evaluations": min(ok, key=lambda c: (c["evaluations"], c["ms_per_solve"])),
                                      "by_time": min(ok, key=lambda c: (c["ms_per_solve"], c["evaluations"]))}
    return out


def plot_sweep(cells, grads, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.5))
    colors = {"aoa": "C0", "pso": "C1", "tlbo": "C2"}
    pts = []
    for (m, P), rec in sorted(cells.items()):
        ev = [c["evaluations"] for c in rec["rows"]]
        med = [max(c["median_gap"], 1e-16) for c in rec["rows"]]
        p90 = [max(c["p90_gap"], 1e-16) for c in rec["rows"]]
        a.plot(ev, med, "-o", color=colors[m], ms=3, alpha=0.4 + 0.6 * P / 64,
               label=f"{m.upper()} P={P} (median; dotted: 90 %)")
        a.plot(ev, p90, ":", color=colors[m], alpha=0.4 + 0.6 * P / 64)
        pts += [(c["ms_per_solve"], max(c["p90_gap"], 1e-16), m) for c in rec["rows"]]
    a.set_xscale("log")
    a.set_yscale("log")
    a.axhline(0.01, color="k", ls=":", lw=1)
    a.set_xlabel("cost evaluations per solve")
    a.set_ylabel("relative cost gap to the best known")
    a.legend(fontsize=6, ncol=2)
    a.grid(True, alpha=0.3)
    for m in METHODS:
        mp = sorted((t, g) for t, g, mm in pts if mm == m)
        front, best = [], np.inf
        for t, g in mp:  # Pareto front: no cheaper cell has a smaller gap
            if g < best:
                front.append((t, g))
                best = g
        b.scatter([t for t, _, mm in pts if mm == m], [g for _, g, mm in pts if mm == m], s=8, color=colors[m],
                  alpha=0.3)
        if front:
            b.plot(*zip(*front), "-", color=colors[m], label=f"{m.upper()} Pareto front (90 % gap)")
    for g, mk in zip(grads, ("*", "P", "X", "D")):  # black: not one of the metaheuristics' colours
        b.scatter([g["ms_per_solve"]], [max(g["p90_gap"], 1e-16)], marker=mk, s=90, color="k", alpha=0.7,
                  label=g["solver"])
    b.set_xscale("log")
    b.set_yscale("log")
    b.set_xlabel("time per solve (ms; metaheuristics batched, gradient one by one)")
    b.set_ylabel("90 % quantile of the gap")
    b.legend(fontsize=7)
    b.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _shipped(kwargs):
    d = kwargs["decomposition"]
    names = [f"{SOURCE}/{f}" for f in ["predictor.npz", *kwargs["logged"]]]
    return names + ([f"best_known_{d}.npz"] if "method" in kwargs or "kind" in kwargs else [])


def key(kind, decomposition, *parts) -> str:
    """The results.jsonl key of a job (the only place keys are spelled): best / cell / gradient /
    closed-loop, the decomposition reading, then the job's own parts."""
    return "/".join((kind, decomposition, *map(str, parts)))


def parse_args(argv=None):
    from symctl.study.script import check_out_dir, positive_int, study_parser

    ap = study_parser(__doc__, "results/solver_budget", presets=PRESETS)
    ap.add_argument("--source", default="results/chapter2_quick", help="a Chapter 2 results directory")
    ap.add_argument("--decomposition", choices=("coupled", "per-joint"), default="coupled")
    ap.add_argument("--source-kind", choices=sorted(SOURCE_GLOB), default="chapter2",
                    help="the study that wrote --source: chapter2 (2-DoF, Table 2.6 problems) or mico (4-DoF)")
    ap.add_argument("--source-preset", choices=("smoke", "quick", "full"), default="quick",
                    help="the preset of the run in --source (the Chapter 2 reference scale of the closed loops; the "
                         "MICO problem's settings)")
    ap.add_argument("--populations", type=positive_int, nargs="+", help="P_s grid (preset default)")
    ap.add_argument("--iterations", type=positive_int, nargs="+", help="s_max grid (preset default)")
    ap.add_argument("--seeds", type=positive_int, help="seeds per cell (preset default)")
    args = ap.parse_args(argv)
    check_out_dir(args.out)
    return args


def main(argv=None):
    t_start = time.perf_counter()
    args = parse_args(argv)
    cfg = PRESETS[args.preset]
    Ps = _positive_ints("--populations", args.populations or cfg["P"])
    Ss = _positive_ints("--iterations", args.iterations or cfg["S"])
    seeds = _positive_ints("--seeds", [args.seeds if args.seeds is not None else cfg["seeds"]])[0]
    if min(Ps) < 2:
        raise InputError("--populations", list(Ps), "populations of at least 2 (every algorithm's minimum)")
    source = Path(args.source).resolve()
    source_files(source, args.decomposition, args.source_kind)  # a wrong source fails here, before anything is written
    with study_runner(args, ship=_shipped) as runner:
        return _run(args, runner, cfg, Ps, Ss, seeds, source, t_start)


def _copy_source(source, out, files):
    """The source run's predictor and logged problems into ``out/source`` (the jobs read them there)."""
    (out / SOURCE).mkdir(exist_ok=True)
    for f in ["predictor.npz", *files]:
        if source.resolve() != (out / SOURCE).resolve():
            shutil.copyfile(source / f, out / SOURCE / f)


def _run(args, runner, cfg, Ps, Ss, seeds, source, t_start):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    d = args.decomposition
    files = source_files(source, d, args.source_kind)
    _copy_source(source, out, files)
    base = dict(out=str(out.resolve()), preset=args.preset, decomposition=d, logged=files, source_kind=args.source_kind,
                source_preset=args.source_preset)
    ctx = {"preset": cfg, "source_files": _source_fingerprint(out / SOURCE, d, args.source_kind)}
    bk = runner.run_jobs([(key("best", d), best_known_job, base)], out / "results.jsonl", recompute=args.recompute,
                         context=ctx)[key("best", d)]
    jobs = [(key("cell", d, m, f"P{P}"), cell_job, dict(base, method=m, population=P, iterations_grid=list(Ss),
                                                         seeds=seeds)) for m in METHODS for P in Ps]
    jobs += [(key("gradient", d, k, "warm" if w else "cold"), gradient_job, dict(base, kind=k, warm=w))
             for k in ("ipopt", "sqp") for w in (True, False)]
    # the best-known costs are part of every later job's configuration
    ctx = dict(ctx, best_known=bk["job_hash"])
    done = runner.run_jobs(jobs, out / "results.jsonl", recompute=args.recompute, context=ctx)
    cells = {(done[k]["method"], done[k]["population"]): done[k] for k, fn, _ in jobs if fn is cell_job}
    grads = [done[k] for k, fn, _ in jobs if fn is gradient_job]
    _grid_table(out, d, cells, grads, bk["problems"], seeds)
    best = smallest_budget(cells)
    tries = budgets_to_try(cells, best, grads) if args.source_kind == "chapter2" else {}
    _closed_loop_table(args, runner, out, base, ctx, tries)
    _answer_table(args, out, cells, grads, best)
    if not args.no_figures:
        plot_sweep(cells, grads, out / "budget_sweep.png",
                   f"Metaheuristic budget vs gap, {d} reading ({bk['problems']} problems)")
    (out / "REPORT.md").write_text(
        f"# Solver budget sweep ({args.preset})\n\n- source: {source} ({', '.join(ctx['source_files'])})\n"
        f"- grid: P_s {list(Ps)} x s_max {list(Ss)}, {seeds} seeds\n- {reuse_summary(done)}\n"
        f"- wall time of this invocation: {time.perf_counter() - t_start:.1f} s\n\n"
        + (out / "budget_answer.md").read_text() + "\n" + (out / "budget_closed_loop.md").read_text() + "\n"
        + (out / "budget_grid.md").read_text())
    print(f"report: {out / 'REPORT.md'}")
    return done


def _grid_table(out, d, cells, grads, n, seeds):
    rows = [{"method": m.upper(), "P_s": str(P), "s_max": str(c["iterations"]), "evaluations": str(c["evaluations"]),
             "median gap": c["median_gap"], "90 % gap": c["p90_gap"], "within 1 %": f"{100 * c['within_1pct']:.1f} %",
             "within 10 %": f"{100 * c['within_10pct']:.1f} %", "ms per solve": f"{c['ms_per_solve']:.4f}"}
            for (m, P), rec in sorted(cells.items()) for c in rec["rows"]]
    rows += [{"method": g["solver"], "P_s": "—", "s_max": "—", "evaluations": f"{g['iterations']:.1f} iterations",
              "median gap": g["median_gap"], "90 % gap": g["p90_gap"], "within 1 %": f"{100 * g['within_1pct']:.1f} %",
              "within 10 %": f"{100 * g['within_10pct']:.1f} %", "ms per solve": f"{g['ms_per_solve']:.4f}"}
             for g in grads]
    write_table(rows, list(rows[0]), out / "budget_grid.md", out / "budget_grid.csv",
                title=f"Budget sweep, {d} reading: {n} logged closed-loop problems x {seeds} seeds per cell",
                notes="gap = (J - J*) / J*, J* the best of an IPOPT multistart and a grid polished by IPOPT; "
                      "within x %: fraction of (problem, seed) solves with gap <= x %; metaheuristics batched in C "
                      "(time per solve = the batch's time / its problems), gradient solvers one problem at a time.")


def _closed_loop_table(args, runner, out, base, ctx, tries):
    """Table 2.6's sinusoidal row re-run at each metaheuristic's candidate budgets, beside IPOPT."""
    d = args.decomposition
    cl_jobs = {}
    for m, cand in tries.items():
        for P, S in cand.values():
            k = key("closed-loop", d, m, f"P{P}xS{S}")
            cl_jobs.setdefault(k, (k, closed_loop_job, dict(base, method=m, population=P, iterations=S,
                                                            runs=PRESETS[args.preset]["cl_runs"])))
    if tries:
        k = key("closed-loop", d, "ipopt")
        cl_jobs[k] = (k, closed_loop_job, dict(base, method="ipopt", population=0, iterations=0, runs=1))
    cl = runner.run_jobs(list(cl_jobs.values()), out / "results.jsonl", recompute=args.recompute, context=ctx)
    rows = []
    for m, cand in tries.items():
        for label, (P, S) in cand.items():
            r = cl[key("closed-loop", d, m, f"P{P}xS{S}")]
            rows.append({"method": m.upper(), "budget": label, "P_s x s_max": f"{P} x {S}",
                         "MAE (sinusoidal, ours)": r["mae"], "RMSE": r["rmse"], "runs": str(r["runs"])})
    if tries:
        ipr = cl[key("closed-loop", d, "ipopt")]
        rows.append({"method": "IPOPT", "budget": "—", "P_s x s_max": "—", "MAE (sinusoidal, ours)": ipr["mae"],
                     "RMSE": ipr["rmse"], "runs": str(ipr["runs"])})
    else:
        rows.append({"method": "—", "budget": "not run", "P_s x s_max": "—", "MAE (sinusoidal, ours)": "—",
                     "RMSE": "—", "runs": "not run: the closed loops are Table 2.6's (--source-kind chapter2)"})
    write_table(rows, list(rows[0]), out / "budget_closed_loop.md", out / "budget_closed_loop.csv",
                title=f"Table 2.6's sinusoidal row at three budgets per metaheuristic ({d} reading)",
                notes="the thesis's budget; the fewest evaluations with 95 % of the logged problems within 1 %; the "
                      "cell whose batched time per solve is closest to warm IPOPT's one-problem time (a batched time "
                      "against a single-problem one: the metaheuristics' per-call overhead is shared in the sweep)")


def _answer_table(args, out, cells, grads, best):
    rows = []
    SP, SS = STUDY_BUDGET[args.source_kind]
    for m in METHODS:
        b = best[m]
        thesis = next((c for c in cells.get((m, SP), {"rows": []})["rows"] if c["iterations"] == SS), None)
        rows.append({"method": m.upper(),
                     "95 % within 1 %: fewest evaluations": "no cell of the grid" if b is None else
                     f"{b['by_evaluations']['evaluations']} (P_s = {b['by_evaluations']['population']}, "
                     f"s_max = {b['by_evaluations']['iterations']})",
                     "95 % within 1 %: least time (ms)": "no cell of the grid" if b is None else
                     f"{b['by_time']['ms_per_solve']:.4f} (P_s = {b['by_time']['population']}, "
                     f"s_max = {b['by_time']['iterations']})",
                     f"the {args.source_kind} study's budget ({SP} x {SS}): within 1 %": "not in the grid"
                     if thesis is None else f"{100 * thesis['within_1pct']:.1f} %"})
    write_table(rows, list(rows[0]), out / "budget_answer.md", out / "budget_answer.csv",
                title="Smallest budget within 1 % of the best known cost on 95 % of the solves",
                notes="; ".join(f"{g['solver']}: {100 * g['within_1pct']:.1f} % within 1 %, {g['ms_per_solve']:.3f} ms"
                                for g in grads))


def _source_fingerprint(source: Path, decomposition: str, kind: str) -> dict:
    """{file: sha256} of the problems and predictor a sweep reads (a changed source is a new configuration)."""
    import hashlib

    files = source_files(source, decomposition, kind)
    return {f: hashlib.sha256((source / f).read_bytes()).hexdigest()[:16] for f in ["predictor.npz", *files]}


if __name__ == "__main__":
    from symctl.study.script import run_script_as_module

    run_script_as_module(__file__)
