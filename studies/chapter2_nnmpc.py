"""Chapter 2 study on the 2-DoF arm: NNMPC solved by AOA / TLBO / PSO and by IPOPT on the same
problem, against PID and CTC (thesis section 2.4, Tables 2.2, 2.6-2.10), plus the
metaheuristic-vs-gradient comparison on the logged closed-loop problems.

    python studies/chapter2_nnmpc.py --preset quick --out results/chapter2_quick   # ~2 min (README main command)
    python studies/chapter2_nnmpc.py --preset full  --out results/chapter2         # 1000 runs (thesis)
    python studies/chapter2_nnmpc.py --preset smoke --out /tmp/ch2                  # seconds (tests)

MPC parameters of section 2.4.3: N1 = 1, N2 = 4, Nu = 1, R = 4e-4, P_s = 8, s_max = 10, AOA
Table 2.4, PSO Table 2.3, Ts = 10 ms, tau1 in [-15, 15], tau2 in [-7, 7] N m; the references are
those of studies/planar_pid_ctc.py.  Every job is appended to results.jsonl as it finishes; a
re-run resumes.  Assumptions: docs/studies.md.
"""

from __future__ import annotations

import os

# One BLAS / OpenMP thread per job: the parallelism is across jobs (--workers), and the tables must
# not depend on the machine's core count (IPOPT's MUMPS runs on CasADi's OpenMP OpenBLAS, whose
# last bits change with OMP_NUM_THREADS; a diverging run amplifies them).  Set before numpy loads;
# an explicit setting in the environment wins.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import time
import functools
import json
from pathlib import Path

import numpy as np

import symctl
from symctl.fileio import ArraySpec, read_npz, save_npz_atomic
from symctl.control import CTC, PID
from symctl.mpc.problem import MPCSettings
from symctl.control.nnmpc import NNMPC, overshoot_bounds
from symctl.metrics import error_stats
from symctl.nn import NARXDataset, NARXPredictor, generate_dataset, h_step_metrics, train_predictor
from symctl.sim import InputDisturbance, MeasurementNoise, OutputDisturbance, PayloadChange, Scenario, simulate
from symctl.study import write_table
from symctl.study.report import report_header
from symctl.study.thesis import check_tables, flag_notes, load_tables, thesis_row
from symctl.study.artifacts import cached_artifact
from symctl.study.chunks import chunked, merge_chunk_records, per_run_stats
from symctl.study.cluster import study_runner
from symctl.study.runner import reuse_summary
from symctl.study.plots import plot_joint_tracking
from symctl.study.solver_compare import SolverComparison, compare_solvers, merge_comparisons, plot_comparison

# (studies/ is on the path: Python puts a script's directory first, run_script_as_module does the same
# for an imported study, and worker processes inherit it; Dask workers elsewhere: docs/scaling.md)
from planar_pid_ctc import (CTC_GAINS, LABEL_PSO, LABEL_PSO_STABLE, LABEL_T25, PID_BOUNDS, TABLE_2_5, fmt_gains,
                            references, stability, stability_mark, table_2_5_max_ts, tune_pid)

PRESETS = {
    # smoke: the test-suite's preset (every table and code path, tiny sizes: seconds).  compiled_aoa:
    # AOA compiled to C ("auto": when a compiler exists) or numpy; smoke uses numpy, since every
    # network and batch size is a new C compile of ~5-10 s and the two implementations' equality is
    # a test of its own (tests/test_nn_and_nnmpc.py).  mpc_budget: the metaheuristics' (population,
    # iterations); the thesis's P_s = 8, s_max = 10 except in the smoke preset
    "smoke": {"data": (4, 10.0), "epochs": 4, "runs": 2, "runs_extra": 1, "ref_scale": 0.05, "compare_every": 10,
              "compare_grid": 21, "pid_budget": (4, 2), "compiled_aoa": False, "mpc_budget": (4, 3)},
    "quick": {"data": (12, 40.0), "epochs": 40, "runs": 5, "runs_extra": 3, "ref_scale": 1.0, "compare_every": 4,
              "compare_grid": 101, "pid_budget": (20, 30), "compiled_aoa": "auto", "mpc_budget": (8, 10)},
    "full": {"data": (20, 60.0), "epochs": 100, "runs": 1000, "runs_extra": 100, "ref_scale": 1.0,
             "compare_every": 1, "compare_grid": 101, "pid_budget": (20, 30), "compiled_aoa": "auto",
             "mpc_budget": (8, 10)},
}
SOLVERS = ("aoa", "tlbo", "pso", "ipopt")
# the thesis's columns come from studies/data/thesis_tables.toml (symctl.study.thesis); a row the
# consistency checker flags is marked in our tables ("thesis row check") and never used as evidence
_TABLES = load_tables()
_FINDINGS = check_tables(_TABLES)
_NAME = {"AOA": "NNMPC-AOA", "TLBO": "NNMPC-TLBO", "PSO": "NNMPC-PSO", "PID": "PID", "CTC": "CTC"}


def _published(table, group, row, cols=("MAE", "MSE", "RMSE")):
    r = thesis_row(table, group, row, _TABLES, _FINDINGS)
    FLAGS[(table, str(group), str(row))] = r["flag"]
    return tuple(r[c] for c in cols)


FLAGS = {}
THESIS_2_6 = {(g, k): _published("2.6", g, v) for g in ("multi-step", "sinusoidal") for k, v in _NAME.items()}
THESIS_2_7 = {(g, k): _published("2.7", g, _NAME[k], ("time",))[0] for g in ("multi-step", "sinusoidal")
              for k in ("AOA", "TLBO", "PSO")}
THESIS_2_8 = {k: _published("2.8", "multi-step", _NAME[k], ("MAE", "MSE", "RMSE", "time")) for k in ("AOA", "TLBO", "PSO")}
THESIS_2_9 = {(g, m): _published("2.9", g, str(m)) for g in ("multi-step", "sinusoidal")
              for m in (0.0, 0.15, 0.3, 0.43, 0.567)}
THESIS_2_10 = {(g, k): _published("2.10", g, k) for g in ("multi-step", "sinusoidal")
               for k in ("-20% input", "-50% input", "+50% output", "noise")}


def _with_flags(notes: str, tables) -> str:
    """A table's notes, then why each published row it marks "flagged" is flagged."""
    return " ".join(x for x in (notes, flag_notes(tables, _FINDINGS)) if x)


def thesis_check(table, group, row) -> str:
    """'ok' or the consistency checker's flag of a published row ('—' when there is none)."""
    key = (table, str(group), str(row))
    if key not in FLAGS:
        return "—"
    return f"**flagged: {FLAGS[key]}**" if FLAGS[key] else "ok"


@functools.cache
def arm():
    """The 2-DoF arm, one object per process (its linearisation and substep choice are cached on it)."""
    return symctl.load_robot("planar2dof")


def predictor(out: Path, preset: str) -> NARXPredictor:
    cfg = PRESETS[preset]
    data_cfg = {"robot": "planar2dof", "Ts": 0.01, "data": cfg["data"], "seed": 0, "q_low": [-0.8, -1.2],
                "q_high": [1.6, 1.6]}
    train_cfg = {"data": data_cfg, "n_u": 1, "n_y": 1, "hidden": 20, "per_output": True, "method": "lm",
                 "epochs": cfg["epochs"], "patience": 15, "seed": 0}

    def dataset():
        runs, dur = cfg["data"]
        return generate_dataset(arm(), 0.01, dur, runs, seed=0, q_low=data_cfg["q_low"],
                                q_high=data_cfg["q_high"])

    def train():
        ds = cached_artifact(out / "dataset.npz", data_cfg, dataset, NARXDataset.load, NARXDataset.save)
        return train_predictor(ds, n_u=1, n_y=1, hidden=20, per_output=True, method="lm", epochs=cfg["epochs"],
                               patience=15, seed=0, progress=True).predictor

    return cached_artifact(out / "predictor.npz", train_cfg, train, NARXPredictor.load, NARXPredictor.save)


def _refs(preset):
    return references(scale=PRESETS[preset]["ref_scale"])


DECOMPOSITIONS = MPCSettings.DECOMPOSITIONS


def suffix(decomposition):
    """Job-key / file suffix of a decomposition reading ('' for the default, coupled)."""
    return "" if decomposition == "coupled" else f"@{decomposition}"


def make_controller(name, robot, pred, eps=0.0, bounds=None, log=False, seed=0, decomposition="coupled", gains=None,
                    compiled="auto", budget=(8, 10)):
    lim = robot.effort_limits
    if name == "PID":
        g = gains or TABLE_2_5
        return PID(2, g["kp"], g["ki"], g["kd"], 0.01, u_limit=lim)
    if name == "CTC":
        return CTC(robot, CTC_GAINS["kp"], CTC_GAINS["kv"])
    s = MPCSettings(N1=1, N2=4, Nu=1, R=4e-4, eps=eps, decomposition=decomposition)
    kw = {"population": budget[0], "iterations": budget[1], "seed": seed} if name.lower() in ("aoa", "pso", "tlbo") else {}
    if name.lower() == "aoa":
        kw["compiled"] = compiled
    return NNMPC(pred, s, name.lower(), u_min=-lim, u_max=lim, output_bounds=bounds, log=log, **kw)


def pid_tuned_job(out, preset, ref_name, stable_only=False):
    """PSO-tune the PID on our plant (studies/planar_pid_ctc.py), then run it like the other rows."""
    robot = arm()
    ref, q0 = _refs(preset)[ref_name]
    pop, its = PRESETS[preset]["pid_budget"]
    g = tune_pid(robot, ref, np.zeros(2) if q0 is None else q0, pop, its, seed=0, stable_only=stable_only)
    rec = merge_closed_loop([closed_loop_job(out, preset, ref_name, "PID", 1, gains=g,
                                             tag_extra="_pso_stable" if stable_only else "_pso")])
    rec.update(gains={k: g[k] for k in ("kp", "ki", "kd")}, found=g["found"], tuning_budget=[pop, its])
    return rec


def row_runs(controller, runs, scenario=None):
    """A row's runs: one for a deterministic controller on a scenario without random draws (its
    runs would be identical), else ``runs``."""
    deterministic = controller in ("PID", "CTC", "ipopt") and not any(isinstance(c, MeasurementNoise)
                                                                      for c in scenario or [])
    return 1 if deterministic else runs


def summarise_runs(per):
    """Table fields from per-run arrays (every mean over runs of the per-run statistics)."""
    return {"mae": float(per["mae"].mean()), "mse": float(per["mse"].mean()), "rmse": float(per["rmse"].mean()),
            "mae_measured": float(per["mae_measured"].mean()), "rmse_std": float(per["rmse"].std())}


def merge_closed_loop(chunks):
    return merge_chunk_records(chunks, summarise_runs, timing=("ms_per_step_per_run", "ms_per_step_batch"))


def _run_stats(q_ref, q, y):
    st, sty = error_stats(q_ref - q), error_stats(q_ref - y)
    return {"mae": st["mae"], "mse": st["mse"], "rmse": st["rmse_thesis"], "mae_measured": sty["mae"]}


@chunked(merge_closed_loop)
def closed_loop_job(out, preset, ref_name, controller, runs, scenario=None, eps=0.0, payload=None, log=False,
                    seed=0, decomposition="coupled", gains=None, tag_extra="", first_run=0):
    """Simulate runs ``first_run .. first_run + runs - 1`` of one configuration; returns a JSON
    record with their per-run statistics (merged into the row's by :func:`merge_closed_loop`).
    Run 0's chunk saves run 0's simulation (and, with ``log``, its MPC problems)."""
    out = Path(out)
    robot = arm()
    pred = predictor(out, preset)
    ref, q0 = _refs(preset)[ref_name]
    bounds = overshoot_bounds(ref, 1.0, q0=np.zeros(2) if q0 is None else q0) if eps > 0 else None
    ctrl = make_controller(controller, robot, pred, eps, bounds, log, seed, decomposition, gains,
                           PRESETS[preset]["compiled_aoa"], PRESETS[preset]["mpc_budget"])
    comps = list(scenario or [])
    if payload is not None:
        comps.append(PayloadChange(payload))
    res = simulate(robot, ctrl, ref, runs=runs, first_run=first_run, scenario=Scenario(*comps), seed=seed, q0=q0)
    rec = {"reference": ref_name, "controller": controller, "decomposition": decomposition, "runs": runs,
           "first_run": first_run, "per_run": {k: v.tolist() for k, v in per_run_stats(_run_stats, np.broadcast_to(
               res.q_ref, res.q.shape), res.q, res.y).items()},
           "ms_per_step_per_run": 1e3 * float(np.nanmean(res.compute_time)) / runs,
           "ms_per_step_batch": 1e3 * float(np.nanmean(res.compute_time))}
    if controller in ("PID", "CTC") and not comps and eps == 0:
        g = gains or TABLE_2_5
        rec["stability"] = stability(robot, controller, g if controller == "PID" else CTC_GAINS, ref)
    tag = (f"{ref_name}_{controller}_eps{eps}_m{payload}_{len(comps)}{suffix(decomposition).replace('@', '_')}"
           f"{tag_extra}")
    if first_run == 0:  # run 0's trajectory (the figures) and problems (the solver replay), once per row
        from symctl.sim import SimResult

        res_small = SimResult(res.t, res.q[:1], res.dq[:1], res.y[:1], res.u[:1], res.u_cmd[:1], res.q_ref, res.dq_ref,
                              res.ddq_ref, res.x_ref, res.compute_time, res.meta)
        res_small.save(out / f"sim_{tag}.npz")
        rec["sim_file"] = f"sim_{tag}.npz"
        if log and hasattr(ctrl, "problem_log"):
            L = ctrl.problem_log()
            save_npz_atomic(out / f"problems_{tag}.npz", True, p=L["p"][:, 0], x0=L["x0"][:, 0], x=L["x"][:, 0],
                            J=L["J"][:, 0])
            rec["problems_file"] = f"problems_{tag}.npz"
    return rec


def compare_job(out, preset, problems_files, every, decomposition="coupled"):
    """Replay the logged closed-loop problems with every solver.  Per-joint reading: each sample
    logged one problem per joint (same p, joint j's slice of x0); the gaps are pooled."""
    out = Path(out)
    pred = predictor(out, preset)
    robot = arm()
    ctrl = make_controller("aoa", robot, pred, decomposition=decomposition)
    P, X0 = [], []
    for f in problems_files:
        z, _ = read_npz(out / f, {"p": ArraySpec(2), "x0": ArraySpec(2)}, what="logged MPC problems",
                        require_meta=False)
        P.append(z["p"][::every])
        X0.append(z["x0"][::every])
    p, x0 = np.concatenate(P), np.concatenate(X0)
    P, S = PRESETS[preset]["mpc_budget"]
    opts = {k: {"population": P, "iterations": S, "seed": 1} for k in ("aoa", "pso", "tlbo")}
    opts["aoa"]["compiled"] = PRESETS[preset]["compiled_aoa"]
    cmps, o = [], 0
    for prob in ctrl.problems:
        cmps.append(compare_solvers(prob, p, x0[:, o:o + prob.D], solvers=("aoa", "pso", "tlbo", "ipopt", "sqp"),
                                    solver_options=opts, grid=PRESETS[preset]["compare_grid"]))
        o += prob.D
    cmp = cmps[0] if len(cmps) == 1 else merge_comparisons(cmps)
    n_prob = len(p) * len(ctrl.problems)
    # the per-problem gaps go to a file (thousands of problems in a full run), the figure is drawn by main()
    gaps_file = f"solver_gaps{suffix(decomposition).replace('@', '_')}.npz"
    save_npz_atomic(out / gaps_file, True, **{f"gap_{i}": g for i, g in enumerate(cmp.gaps.values())})
    quant = {name: np.quantile(g, [0.1, 0.25, 0.5, 0.75, 0.9]).tolist() for name, g in cmp.gaps.items()}
    return {"problems": int(n_prob), "rows": cmp.rows, "decomposition": decomposition, "gap_quantiles": quant,
            "gaps_file": gaps_file}


def plot_compare_record(out, rec):
    """The solver-comparison figure of a compare job's record (its gaps file); returns the PNG name."""
    names = [r["solver"] for r in rec["rows"]]
    z, _ = read_npz(Path(out) / rec["gaps_file"], {f"gap_{i}": ArraySpec(1, allow_nonfinite=True) for i in range(len(names))},
                    what="solver comparison gaps", require_meta=False)
    cmp = SolverComparison(None, rec["rows"], {n: z[f"gap_{i}"] for i, n in enumerate(names)})
    png = rec["gaps_file"].replace("solver_gaps", "solver_comparison").replace(".npz", ".png")
    plot_comparison(cmp, Path(out) / png, f"NNMPC problems of the closed loop, {rec['decomposition']} "
                                          f"({rec['problems']} problems): cost gap and time")
    return png


def _shipped(kwargs):
    """The files of ``out`` a job reads (sent as bytes to workers without this filesystem)."""
    return ["predictor.npz", "predictor.npz.config.json", *kwargs.get("problems_files", [])]


REFS = ("multi-step", "sinusoidal")
MPC = ("aoa", "tlbo", "pso", "ipopt")
MASSES = (0.0, 0.15, 0.3, 0.43, 0.567)
SCENARIOS_2_10 = ("-20% input", "-50% input", "+50% output", "noise")
LABEL = {"aoa": "NNMPC-AOA", "tlbo": "NNMPC-TLBO", "pso": "NNMPC-PSO", "ipopt": "NNMPC-IPOPT", "PID": LABEL_T25,
         "PID-PSO": LABEL_PSO, "PID-PSO-stable": LABEL_PSO_STABLE, "CTC": "CTC"}
TH_KEY = {"aoa": "AOA", "tlbo": "TLBO", "pso": "PSO", "PID": "PID", "CTC": "CTC"}
THESIS_2_2 = {1: (0.0009728, 0.0007442), 2: (0.0025035, 0.0016849), 3: (0.0043639, 0.0028137),
              4: (0.0063865, 0.0041306), 6: (0.0106713, 0.0071915), 8: (0.0151694, 0.0106399),
              10: (0.0198856, 0.0144571), 15: (0.0324679, 0.0239938)}


def key(*parts, decomposition="coupled") -> str:
    """The results.jsonl key of a job (the only place keys are spelled): its table and row parts
    joined by '/', then the decomposition's suffix."""
    return "/".join(str(p) for p in parts) + suffix(decomposition)


def parse_args(argv=None):
    from symctl.study.script import check_out_dir, positive_int, study_parser

    ap = study_parser(__doc__, "results/chapter2_quick", presets=PRESETS)
    ap.add_argument("--runs", type=positive_int, help="runs for Tables 2.6-2.8 (preset default)")
    ap.add_argument("--only", nargs="+", choices=["2.6", "2.8", "2.9", "2.10", "compare"],
                    help="run only these tables (default: all)")
    ap.add_argument("--decomposition", nargs="+", choices=DECOMPOSITIONS, default=["coupled"],
                    help="NNMPC decision vector reading(s) of section 2.4.3: 'coupled' (both torques, D = 2) and/or "
                         "'per-joint' (D = N_u = 1 per joint, the other torque held at its previous value); several "
                         "are run and reported side by side")
    args = ap.parse_args(argv)
    check_out_dir(args.out)
    return args


def main(argv=None):
    t_start = time.perf_counter()
    args = parse_args(argv)
    with study_runner(args, ship=_shipped) as runner:
        return _run(args, runner, t_start)


def _prediction_table(out, pred):
    """Table 2.2 (h-step prediction RMSE and R2 of the networks on the test runs) beside the thesis's."""
    ds = NARXDataset.load(out / "dataset.npz")
    hm = h_step_metrics(pred, ds.test_u, ds.test_y)
    rows = [{"h": str(h), "RMSE q1 (ours)": float(v["rmse"][0]), "RMSE q1 (thesis)": THESIS_2_2[h][0],
             "R2 q1 (ours)": f"{v['r2'][0]:.7f}", "RMSE q2 (ours)": float(v["rmse"][1]),
             "RMSE q2 (thesis)": THESIS_2_2[h][1], "R2 q2 (ours)": f"{v['r2'][1]:.7f}"} for h, v in hm.items()]
    write_table(rows, list(rows[0]), out / "table_2_2.md", out / "table_2_2.csv",
                title="Table 2.2: h-step-ahead prediction of the two 8-20-1 networks (test runs)")


def _disturbances(r, scale):
    """Section 2.4.4's scenarios of Table 2.10 on reference ``r`` (intervals scaled with it)."""
    iv = (1.5, 2.5) if r == "multi-step" else (3.5, 6.5)
    iv = tuple(v * scale for v in iv)
    return {"-20% input": [InputDisturbance(-0.2, "step", iv, relative=True)],
            "-50% input": [InputDisturbance(-0.5, "step", iv, relative=True)],
            "+50% output": [OutputDisturbance(0.5, iv, relative=True)],
            "noise": [MeasurementNoise(8.93e-4, 0.0026, clip=0.0873)]}


def _jobs_2_6(base, runs, readings):
    jobs = []
    for r in REFS:
        for d in readings:
            jobs += [(key("2.6", r, c, decomposition=d), closed_loop_job,
                      dict(base, ref_name=r, controller=c, runs=row_runs(c, runs), log=(c == "aoa"), decomposition=d))
                     for c in MPC]
        jobs += [(key("2.6", r, c), closed_loop_job, dict(base, ref_name=r, controller=c, runs=row_runs(c, runs)))
                 for c in ("PID", "CTC")]
        jobs.append((key("2.6", r, "PID-PSO"), pid_tuned_job, dict(base, ref_name=r)))
        jobs.append((key("2.6", r, "PID-PSO-stable"), pid_tuned_job, dict(base, ref_name=r, stable_only=True)))
    return jobs


def _jobs_2_8_to_2_10(base, runs, readings, cfg):
    jobs = [(key("2.8", c, decomposition=d), closed_loop_job,
             dict(base, ref_name="multi-step", controller=c, runs=row_runs(c, runs), eps=100.0, decomposition=d))
            for d in readings for c in MPC]
    for r in REFS:
        for d in readings:
            jobs += [(key("2.9", r, m, decomposition=d), closed_loop_job,
                      dict(base, ref_name=r, controller="aoa", runs=cfg["runs_extra"], payload=m, decomposition=d))
                     for m in MASSES]
            jobs += [(key("2.10", r, name, decomposition=d), closed_loop_job,
                      dict(base, ref_name=r, controller="aoa", runs=cfg["runs_extra"], scenario=comps, decomposition=d))
                     for name, comps in _disturbances(r, cfg["ref_scale"]).items()]
    return jobs


def _selected(jobs, only):
    """The jobs of the tables ``--only`` names (the solver comparison needs Table 2.6's AOA rows)."""
    prefixes = tuple(f"{t}/" for t in (only or ("2.6", "2.8", "2.9", "2.10")) if t != "compare")
    if only and "compare" in only and "2.6/" not in prefixes:
        prefixes = prefixes + ("2.6/",)
    return [j for j in jobs if j[0].startswith(prefixes)]


def _run_compare(args, runner, base, cfg, readings, done, keys):
    """The solver comparison on run 0's logged problems (after the closed loops that log them)."""
    cjobs = [(key("compare", decomposition=d), compare_job,
              dict(base, problems_files=[done[key("2.6", r, "aoa", decomposition=d)]["problems_file"] for r in REFS],
                   every=cfg["compare_every"], decomposition=d)) for d in readings]
    cdone = runner.run_jobs(cjobs, Path(args.out) / "results.jsonl", max_workers=min(1, args.workers),
                            recompute=args.recompute, context={"preset": PRESETS[args.preset]})
    done.update({k: cdone[k] for k, _, _ in cjobs})  # (the other records were loaded back as "reused")
    keys += [j[0] for j in cjobs]


def _run(args, runner, t_start):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = dict(PRESETS[args.preset])
    runs = args.runs or cfg["runs"]
    readings = list(dict.fromkeys(args.decomposition))
    pred = predictor(out, args.preset)  # train once, before the workers start
    _prediction_table(out, pred)
    base = dict(out=str(out), preset=args.preset)
    jobs = _selected(_jobs_2_6(base, runs, readings) + _jobs_2_8_to_2_10(base, runs, readings, cfg), args.only)
    done = runner.run_jobs(jobs, out / "results.jsonl", recompute=args.recompute,
                           context={"preset": PRESETS[args.preset]})
    keys = [j[0] for j in jobs]
    want_compare = not args.only or "compare" in args.only
    if want_compare:
        _run_compare(args, runner, base, cfg, readings, done, keys)
    tables = Tables(out, done, readings)
    ts_note = "; ".join(f"{r}: Ts <= {1e3 * table_2_5_max_ts(arm(), _refs(args.preset)[r][0]):.1f} ms" for r in REFS)
    tables.closed_loop_tables(ts_note)
    if want_compare:
        tables.solver_table(cfg, args.no_figures)
    if tables.have("2.6/") and not args.no_figures:
        tables.tracking_figures()
    _write_report(args, tables, keys, runs, cfg, ts_note, time_since=t_start)
    print(reuse_summary(done, keys))
    print((out / "table_2_6_2_7.md").read_text() if (out / "table_2_6_2_7.md").is_file() else "")
    if want_compare:
        print((out / "solver_comparison.md").read_text())
    print(f"report: {out / 'REPORT.md'}")
    return None


class Tables:
    """The study's tables and figures from its records (``done``): each written if its jobs ran."""

    def __init__(self, out, done, readings):
        self.out, self.done, self.readings = out, done, readings
        self.multi = len(readings) > 1
        self.written, self.figures = [], []

    def have(self, prefix) -> bool:
        return any(k.startswith(prefix) for k in self.done)

    def label(self, c, d) -> str:
        return LABEL[c] + (f" [{d}]" if (self.multi or d != "coupled") and c in MPC else "")

    def emit(self, name, title, rows, notes=""):  # write a table if its jobs ran (--only) and list it in the report
        if rows:
            self.written.append(f"{name}.md")
            write_table(rows, list(rows[0]), self.out / f"{name}.md", self.out / f"{name}.csv", title=title,
                        notes=notes)

    def closed_loop_tables(self, ts_note):
        self.emit("table_2_6_2_7", "Tables 2.6 / 2.7: MAE, MSE, RMSE (rad, thesis RMSE convention) and compute time",
                  [self._row_2_6(r, c, d) for r in REFS for c, d in self._entries_2_6()] if self.have("2.6/") else [],
                  notes=_with_flags(_NOTES_2_6.format(ts_note=ts_note, readings="; ".join(
                      _READING_TEXT[d] for d in self.readings)), ("2.6", "2.7")))
        self.emit("table_2_8", "Table 2.8: multi-step with the 1 % overshoot soft constraint (eq. 2.11, epsilon = 100)",
                  [self._row_2_8(c, d) for d in (self.readings if self.have("2.8/") else ()) for c in MPC],
                  notes=_with_flags("", ("2.8",)))
        self.emit("table_2_9", "Table 2.9: NNMPC-AOA with plant loads different from the model's (0.2 kg)",
                  [self._row_2_9(r, d, m) for r in (REFS if self.have("2.9/") else ()) for d in self.readings
                   for m in MASSES], notes=_with_flags("", ("2.9",)))
        self.emit("table_2_10", "Table 2.10: NNMPC-AOA under disturbances and measurement noise (section 2.4.4)",
                  [self._row_2_10(r, d, n) for r in (REFS if self.have("2.10/") else ()) for d in self.readings
                   for n in SCENARIOS_2_10], notes=_with_flags("", ("2.10",)))

    def _entries_2_6(self):
        return [(c, d) for d in self.readings for c in MPC] + [(c, "coupled") for c in ("PID", "PID-PSO", "PID-PSO-stable",
                                                                                         "CTC")]

    def _row_2_6(self, r, c, d):
        e = self.done[key("2.6", r, c, decomposition=d if c in MPC else "coupled")]
        th = THESIS_2_6.get((r, TH_KEY.get(c)), (None, None, None))
        name = self.label(c, d) + ("" if e.get("found", True) else " (no stable candidate found)")
        return {"reference": r, "controller": name, "runs": str(e["runs"]), "MAE (ours)": e["mae"],
                "MAE sum_j (ours)": 2 * e["mae"], "MAE (thesis)": th[0], "MSE (ours)": e["mse"],
                "MSE (thesis)": th[1], "RMSE (ours)": e["rmse"],
                "RMSE (thesis)": th[2], "ms/step (ours)": f"{e['ms_per_step_per_run']:.3f}",
                "ms/step (thesis, Table 2.7)": (f"{THESIS_2_7[(r, TH_KEY[c])]:.3f}"
                                                if (r, TH_KEY.get(c)) in THESIS_2_7 else "—"),
                "thesis row check": thesis_check("2.6", r, _NAME.get(TH_KEY.get(c), "")),
                "linearised loop": stability_mark(e.get("stability")),
                "gains": fmt_gains(e.get("gains", TABLE_2_5 if c == "PID" else None),
                                   PID_BOUNDS if c.startswith("PID-PSO") else None)}

    def _row_2_8(self, c, d):
        e = self.done[key("2.8", c, decomposition=d)]
        th = THESIS_2_8.get(TH_KEY.get(c), (None,) * 4)
        return {"controller": self.label(c, d), "MAE (ours)": e["mae"], "MAE (thesis)": th[0], "MSE (ours)": e["mse"],
                "MSE (thesis)": th[1], "RMSE (ours)": e["rmse"], "RMSE (thesis)": th[2],
                "ms/step (ours)": f"{e['ms_per_step_per_run']:.3f}",
                "ms/step (thesis)": "—" if th[3] is None else f"{th[3]:.3f}",
                "thesis row check": thesis_check("2.8", "multi-step", _NAME.get(TH_KEY.get(c), ""))}

    def _row_2_9(self, r, d, m):
        e, th = self.done[key("2.9", r, m, decomposition=d)], THESIS_2_9[(r, m)]
        return {"reference": r, "reading": d, "m_L (kg)": f"{m:.3f}", "MAE (ours)": e["mae"],
                "MAE (thesis)": th[0], "MSE (ours)": e["mse"], "MSE (thesis)": th[1],
                "RMSE (ours)": e["rmse"], "RMSE (thesis)": th[2], "thesis row check": thesis_check("2.9", r, m)}

    def _row_2_10(self, r, d, name):
        e, th = self.done[key("2.10", r, name, decomposition=d)], THESIS_2_10[(r, name)]
        return {"reference": r, "reading": d, "scenario": name, "MAE (ours)": e["mae"],
                "MAE measured y (ours)": e["mae_measured"], "MAE (thesis)": th[0], "MSE (ours)": e["mse"],
                "MSE (thesis)": th[1], "RMSE (ours)": e["rmse"], "RMSE (thesis)": th[2],
                "thesis row check": thesis_check("2.10", r, name)}

    def solver_table(self, cfg, no_figures):
        rows = []
        for d in self.readings:
            cmp = self.done[key("compare", decomposition=d)]
            for r in cmp["rows"]:
                q = cmp.get("gap_quantiles", {}).get(r["solver"])
                rows.append({"reading": d, "problems": str(cmp["problems"]), "solver": r["solver"],
                             "median gap": r["median_gap"], "90 % gap": q[4] if q else None, "95 % gap": r["p95_gap"],
                             "within 1 %": f"{100 * r['within_1pct']:.1f} %", "bound violation": r["bound_violation"],
                             "evaluations / iterations": f"{r['mean_evaluations_or_iterations']:.1f}",
                             "ms per solve": f"{r['time_per_solve_ms']:.3f}",
                             "failures (fallback used)": str(r["failures"])})
            if not no_figures:
                self.figures.append(plot_compare_record(self.out, cmp))
        self.emit("solver_comparison", "Metaheuristics vs gradient on the logged NNMPC problems (same CasADi cost)",
                  rows, notes=_NOTES_COMPARE.format(grid=cfg["compare_grid"], P=cfg["mpc_budget"][0],
                                                    S=cfg["mpc_budget"][1]))

    def tracking_figures(self):
        from symctl.sim import SimResult

        for r in REFS:
            sims = {self.label(c, d): SimResult.load(self.out / self.done[key("2.6", r, c, decomposition=d)]["sim_file"])
                    for d in self.readings for c in MPC}
            for c in ("PID", "PID-PSO-stable", "CTC"):
                sims[LABEL[c]] = SimResult.load(self.out / self.done[key("2.6", r, c)]["sim_file"])
            groups = {f"NNMPC, {d}": [self.label(c, d) for c in MPC] for d in self.readings}
            groups["PID / CTC"] = [LABEL[c] for c in ("PID", "PID-PSO-stable", "CTC")]
            plot_joint_tracking(sims, [0, 1], self.out / f"{r}_joints.png", f"2-DoF arm, {r} (run 0)", groups=groups)
            self.figures.append(f"{r}_joints.png")

    def ranking(self) -> dict:
        """{(reading, reference): 'A < B < ...'} of every controller of Table 2.6 by MAE (the NNMPC rows
        of that reading, IPOPT included, with the PID and CTC rows), and {("overall", reference): best}
        across the readings."""
        rank, best = {}, {}
        for r in REFS:
            for d in self.readings:
                rows = {LABEL[c]: self.done[key("2.6", r, c, decomposition=d)]["mae"] for c in MPC
                        if key("2.6", r, c, decomposition=d) in self.done}
                rows.update({LABEL[c]: self.done[key("2.6", r, c)]["mae"] for c in ("PID", "PID-PSO", "PID-PSO-stable",
                                                                                    "CTC") if key("2.6", r, c) in self.done})
                if rows:
                    rank[(d, r)] = " < ".join(sorted(rows, key=rows.get))
                    best.update({(f"{k} [{d}]" if k.startswith("NNMPC") else k): v for k, v in rows.items()})
            if best:
                name = min(best, key=best.get)
                rank[("overall", r)] = f"best {name} (MAE {best[name]:.4e})"
                best = {}
        return rank


_NOTES_2_6 = ("ms/step (ours): controller wall time per sample and run (batched runs share one call). "
              "Linearised loop: worst spectral radius of the ZOH-sampled loop at the reference's set-points / "
              "8 sinusoid points (symctl.stability); NNMPC rows: not applicable (nonlinear MPC). "
              "MAE sum_j: the sum of the joints' MAEs, the thesis's MAE convention under the readings its "
              "Table 2.6 allows (no one reading makes every row possible: studies/thesis_consistency.py, "
              "docs/studies.md section 5). "
              "The Table 2.5 gains are stable for {ts_note}. Decomposition readings run: {readings}.")
#: what each decomposition reading is (a table's notes describe only the readings its run did)
_READING_TEXT = {"coupled": "coupled = both torques in one problem (D = 2)",
                 "per-joint": "per-joint = one problem per joint (D = N_u = 1), the other torque held at its previous "
                              "applied value"}
_NOTES_COMPARE = ("gap = (J - J*) / J*, J* = best of an IPOPT multistart and a {grid}-point-per-dimension grid "
                  "polished by IPOPT; metaheuristics: P = {P}, {S} iterations, all problems solved in one batch; "
                  "gradient solvers warm-started as in the closed loop. Per-joint reading: each sample has one "
                  "problem per joint; the gaps of both joints' problems are pooled.")


def _differences(tables, ts_note):
    diffs = [("Table 2.2", "prediction RMSE within a small factor of the thesis's (our data and training, docs/nnmpc.md)")]
    rank = tables.ranking()
    if rank:
        diffs.append(("Table 2.6 (ranking by MAE)", "; ".join(f"{d}, {r}: {v}" for (d, r), v in rank.items())
                      + " (thesis: AOA < TLBO < PSO); the solver-comparison table gives the cause (cost left on the "
                        "table per solver)"))
    diffs.append(("Table 2.6 PID", "the Table 2.5 gains give an unstable linearised sampled loop at Ts = 10 ms "
                                   f"(stable for {ts_note}), see the 'linearised loop' column"))
    diffs.append(("Tables 2.6-2.10", "our references are assumptions (the thesis's Figures 2.6 / 2.7 are missing); "
                                     "only orderings and orders of magnitude compare"))
    return diffs


def _write_report(args, tables, keys, runs, cfg, ts_note, time_since):
    out = tables.out
    header = report_header(f"Chapter 2 study ({args.preset})", preset=args.preset,
                           runs=f"{runs} (metaheuristic rows of Tables 2.6-2.8; thesis: 1000), {cfg['runs_extra']} "
                                f"(Tables 2.9 / 2.10; thesis: 1000); deterministic rows (IPOPT, PID, CTC) 1",
                           seeds="network data seed 0, training seed 0, closed-loop / solver seed 0 (run r draws "
                                 "from its own streams, keyed by the seed and r, in any chunk), replay solvers seed 1, PID tuning seed 0",
                           wall_seconds=time.perf_counter() - time_since, reuse=reuse_summary(tables.done, keys),
                           records={k: tables.done[k] for k in keys if k in tables.done},
                           differences=_differences(tables, ts_note), figures=tables.figures,
                           options=f"decomposition {', '.join(tables.readings)}")
    (out / "REPORT.md").write_text(header + "\n".join((out / f).read_text() for f in ["table_2_2.md"] + tables.written))


if __name__ == "__main__":
    from symctl.study.script import run_script_as_module

    run_script_as_module(__file__)
