"""2-DoF planar arm, thesis section 2.4.3: PID (Table 2.5) and CTC (Kp = 651.4, Kv = 59.7) on a
multi-step and a sinusoidal reference, Ts = 10 ms, tau1 in [-15, 15], tau2 in [-7, 7] N m:
the PID and CTC rows of Table 2.6 (MAE, MSE, RMSE).

The thesis's Figures 2.6 / 2.7 (the references) are missing from the text; ours (ASSUMPTION,
also in docs/studies.md):

* multi-step: start at rest at q = (0, 0); set-points (0.5, -0.5), (1.0, 0.5), (0.0, 1.0),
  (0.5, 0.0) rad held 2 s each (8 s);
* sinusoidal: q1 = 0.5 sin(2 pi 0.2 t), q2 = 0.5 sin(2 pi 0.2 t + pi/2) rad for 10 s, starting
  on the reference.

The nominal simulation is deterministic, so the thesis's "average over a thousand runs" equals
one run; ``--runs N --noise`` repeats it with seeded measurement noise (section 2.4.4's noise).

Rows: "PID (Table 2.5 gains)", "PID (PSO-tuned on our plant)" (the thesis tuned its PID by PSO on
the RMSE: we do the same on our plant and reference, Table 2.3's PSO, per-joint gains, bounds
kp, ki in [0, 500], kd in [0, 0.5]; the tuned gains are part of the record), and CTC.  Every row
carries the verdict of the linearised sampled loop (``symctl.stability.check_sampled_pid`` /
``check_sampled_ctc``) at every set-point of the reference (multi-step) or at 8 points of the
sinusoid, and the table notes give the largest Ts at which the Table 2.5 gains are stable.

    python studies/planar_pid_ctc.py --out results/planar_pid_ctc
"""

from __future__ import annotations

import os

# One BLAS / OpenMP thread per job: the parallelism is across jobs (--workers), and the tables must
# not depend on the machine's core count (IPOPT's MUMPS runs on CasADi's OpenMP OpenBLAS, whose
# last bits change with OMP_NUM_THREADS; a diverging run amplifies them).  Set before numpy loads;
# an explicit setting in the environment wins.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from pathlib import Path

import numpy as np

import symctl
from symctl.control import CTC, PID
from symctl.metrics import error_stats
from symctl.sim import MeasurementNoise, Scenario, simulate
from symctl.study.chunks import DEFAULT_CHUNK_RUNS, check_chunk_runs, chunk_spans, per_run_stats
from symctl.stability import check_sampled_ctc, check_sampled_pid, max_stable_ts
from symctl.study import tune_gains, write_table
from symctl.study.plots import plot_joint_tracking, plot_torques
from symctl.study.runner import ResultLog
from symctl.traj import multi_step, sinusoid

TS = 0.01
def _thesis_2_6():
    """Table 2.6's PID / CTC rows (MAE, MSE, RMSE) from studies/data/thesis_tables.toml, with flags."""
    from symctl.study.thesis import thesis_row

    out = {}
    for g in ("multi-step", "sinusoidal"):
        for c in ("PID", "CTC"):
            r = thesis_row("2.6", g, c)
            out[(g, c)] = (r["MAE"], r["MSE"], r["RMSE"], r["flag"])
    return out


THESIS = _thesis_2_6()


def references(quick=False, scale=None):
    """The two references; ``quick``: every duration x 0.25 (``scale`` sets another factor)."""
    scale = (0.25 if quick else 1.0) if scale is None else scale
    ms = multi_step([[0.5, -0.5], [1.0, 0.5], [0.0, 1.0], [0.5, 0.0]], [2 * scale] * 4, TS, name="multi-step")
    sn = sinusoid([0.5, 0.5], 0.2, 10 * scale, TS, phase=[0.0, np.pi / 2], name="sinusoidal")
    return {"multi-step": (ms, np.zeros(2)), "sinusoidal": (sn, None)}


TABLE_2_5 = {"kp": [40.0, 50.0], "ki": [12.0, 20.0], "kd": [0.03, 0.01]}
CTC_GAINS = {"kp": 651.4, "kv": 59.7}
PID_BOUNDS = ([0, 0, 0, 0, 0, 0], [500, 500, 500, 500, 0.5, 0.5])  # kp1 kp2 ki1 ki2 kd1 kd2 (kd: 17x Table 2.5)
LABEL_T25, LABEL_PSO = "PID (Table 2.5 gains)", "PID (PSO-tuned on our plant)"
LABEL_PSO_STABLE = "PID (PSO-tuned, stable linearised loop)"


def operating_points(ref, points=8):
    """Where the loop is linearised: the distinct set-points (steps) or `points` samples (smooth)."""
    q = ref.q
    distinct = np.unique(np.round(q, 12), axis=0)
    if len(distinct) <= points:
        return distinct
    return q[np.linspace(0, len(q) - 1, points).astype(int)]


def stability(robot, controller, gains, ref, Ts=TS, form=None):
    """Worst spectral radius of the linearised sampled loop over the reference's operating points
    (``form``: the PID law, symctl.control.PIDForm's fields)."""
    pts = operating_points(ref)
    if controller == "CTC":
        reps = [check_sampled_ctc(robot, gains["kp"], gains["kv"], Ts, q=q) for q in pts]
    else:
        reps = [check_sampled_pid(robot, gains["kp"], gains["ki"], gains["kd"], Ts, q=q, form=form) for q in pts]
    worst = max(reps, key=lambda r: r.spectral_radius)
    return {"spectral_radius": worst.spectral_radius, "stable": bool(all(r.stable for r in reps)),
            "frequency_hz": worst.dominant_frequency_hz, "q_worst": worst.q.tolist(), "points": len(pts)}


def stability_mark(st) -> str:
    if st is None:
        return "—"
    return (f"stable (rho = {st['spectral_radius']:.4f})" if st["stable"]
            else f"**UNSTABLE** (rho = {st['spectral_radius']:.4f}, {st['frequency_hz']:.1f} Hz)")


def table_2_5_max_ts(robot, ref, form=None):
    """Largest Ts (s) at which the Table 2.5 gains give a stable linearised loop at every point
    (under the PID law ``form``; with a derivative filter Tf = Ts, the filter follows Ts)."""
    pts = operating_points(ref)
    g = TABLE_2_5

    def chk(T):
        f = None if form is None else {k: (T if v == "Ts" else v) for k, v in form.items()}
        return all(check_sampled_pid(robot, g["kp"], g["ki"], g["kd"], T, q=q, form=f).stable for q in pts)

    return max_stable_ts(chk, np.round(np.arange(0.0005, 0.0201, 0.0005), 6))


def tune_pid(robot, ref, q0, population=20, iterations=30, seed=0, stable_only=False):
    """PSO (Table 2.3) on the RMSE of our plant: per-joint (kp, ki, kd), the whole swarm one batch.
    ``stable_only``: candidates whose linearised sampled loop is unstable at any operating point
    cost +inf (the thesis's tuning is on the RMSE alone; this is the second reading)."""
    from symctl.study import rmse_cost

    last = {}

    def mk(G):
        last["G"] = G
        return PID(2, G[:, 0:2], G[:, 2:4], G[:, 4:6], TS, u_limit=robot.effort_limits)

    def cost(res):
        c = rmse_cost(res)
        if stable_only:
            for i, g in enumerate(last["G"]):
                st = stability(robot, "PID", {"kp": g[0:2], "ki": g[2:4], "kd": g[4:6]}, ref)
                c[i] = c[i] if st["stable"] else np.inf
        return c

    res = tune_gains(robot, ref, mk, *PID_BOUNDS, method="pso", population=population, iterations=iterations,
                     seed=seed, sim_kwargs={"q0": q0}, cost=cost)
    g = res.gains
    return {"kp": g[0:2].tolist(), "ki": g[2:4].tolist(), "kd": g[4:6].tolist(), "tuning_rmse": res.cost,
            "found": bool(np.isfinite(res.cost)),  # False: no candidate met the constraint (gains meaningless)
            "evaluations": int(population * (iterations + 1))}


def controllers(robot, tuned=None):
    """{label: controller}; ``tuned`` = {label: gains} of the PSO-tuned PIDs."""
    out = {LABEL_T25: PID(2, TABLE_2_5["kp"], TABLE_2_5["ki"], TABLE_2_5["kd"], TS, u_limit=robot.effort_limits)}
    for label, g in (tuned or {}).items():
        out[label] = PID(2, g["kp"], g["ki"], g["kd"], TS, u_limit=robot.effort_limits)
    out["CTC"] = CTC(robot, CTC_GAINS["kp"], CTC_GAINS["kv"])
    return out


def gains_of(label, tuned=None):
    return CTC_GAINS if label == "CTC" else (TABLE_2_5 if label == LABEL_T25 else tuned[label])


def fmt_gains(g, bounds=None):
    """'kp = [..], ...'; with ``bounds`` (PID_BOUNDS, per-joint kp, ki, kd) a gain within 0.1 % of a
    search bound is marked '(at bound)': the optimum may lie beyond the box."""
    if g is None:
        return "—"
    lo, hi = (np.asarray(b, float) for b in bounds) if bounds else (None, None)
    out = []
    for i, k in enumerate(k for k in ("kp", "ki", "kd", "kv") if k in g):
        v = np.atleast_1d(np.asarray(g[k], float))
        text = f"{k} = {np.round(v, 3).tolist() if v.size > 1 else round(float(v[0]), 3)}"
        if bounds:
            l, h = lo[2 * i:2 * i + 2], hi[2 * i:2 * i + 2]
            mark = [j + 1 for j in range(v.size) if v[j] <= l[j] + 1e-3 * (h[j] - l[j]) or v[j] >= h[j] - 1e-3 * (h[j] - l[j])]
            text += f" (joint {mark} at bound)" if mark else ""
        out.append(text)
    return ", ".join(out)


def _run_stats(q_ref, q, u_cmd, limits):
    st = error_stats(q_ref - q)
    return {"mae": st["mae"], "mse": st["mse"], "rmse": st["rmse_thesis"], "rmse_overall": st["rmse_overall"],
            "saturated": np.count_nonzero(np.abs(u_cmd) >= limits * (1 - 1e-12))}


def simulate_in_chunks(robot, ctrl, ref, runs, scen, q0, chunk_runs):
    """Runs 0 .. runs-1 simulated in batches of at most ``chunk_runs`` (each run's own random
    streams: the same trajectories for every chunk size); returns the first batch's result (the
    figures show run 0) and every run's statistics, computed run by run."""
    first, parts = None, []
    for a, b in chunk_spans(runs, chunk_runs):
        res = simulate(robot, ctrl, ref, runs=b - a, first_run=a, scenario=scen, seed=0, q0=q0)
        if first is None:
            first = res
        parts.append(per_run_stats(_run_stats, np.broadcast_to(res.q_ref, res.q.shape), res.q, res.u_cmd,
                                   np.broadcast_to(robot.effort_limits, (b - a, robot.nq))))
    return first, {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


#: the readings of the PID law behind Table 2.5's gains (the thesis gives gains, never the law):
#: symctl.control.PIDForm's fields; "Ts" stands for the sampling time (a filter at the sample rate)
PID_LAWS = {"parallel (ours)": {}, "ideal (ISA)": {"form": "ideal"}, "series": {"form": "series"},
            "parallel, backward-Euler integrator": {"integrator": "backward"},
            "parallel, derivative of the measurement": {"derivative": "measurement"},
            "parallel, derivative filter Tf = Ts": {"filter": "Ts"},
            "ideal, backward-Euler integrator": {"form": "ideal", "integrator": "backward"},
            "series, backward-Euler integrator": {"form": "series", "integrator": "backward"}}


def _law(label, Ts=TS) -> dict:
    return {k: (Ts if v == "Ts" else v) for k, v in PID_LAWS[label].items()}


def law_key(rname, label, runs, noise) -> str:
    """The results.jsonl key of the Table 2.5 gains under one PID law on one reference."""
    return f"law/{rname}/{label}/{runs}/{noise}"


def _law_rows(robot, rname, ref, q0, args, scen, record):
    """Table 2.5's gains under every PID law on one reference: errors, linearised loop, largest Ts."""
    rows = []
    for label in PID_LAWS:
        g, form = TABLE_2_5, _law(label)

        def make():
            ctrl = PID(2, g["kp"], g["ki"], g["kd"], TS, u_limit=robot.effort_limits, form=form)
            res, per = simulate_in_chunks(robot, ctrl, ref, args.runs, scen, q0, args.chunk_runs)
            return {"mae": float(per["mae"].mean()), "mse": float(per["mse"].mean()), "rmse": float(per["rmse"].mean()),
                    "saturated_fraction": float(per["saturated"].sum() / (args.runs * res.u_cmd[0].size)),
                    "stability": stability(robot, "PID", g, ref, form=form),
                    "max_stable_ts": table_2_5_max_ts(robot, ref, PID_LAWS[label] or None)}
        rec = record(law_key(rname, label, args.runs, args.noise), make, law=form)
        th = THESIS[(rname, "PID")]
        rows.append({"reference": rname, "PID law": label, "MAE (ours)": rec["mae"], "MAE sum_j (ours)": 2 * rec["mae"],
                     "MAE (thesis)": th[0], "MSE (ours)": rec["mse"], "MSE (thesis)": th[1], "RMSE (ours)": rec["rmse"],
                     "RMSE (thesis)": th[2], "saturated samples": f"{100 * rec['saturated_fraction']:.1f} %",
                     "linearised loop (Ts = 10 ms)": stability_mark(rec["stability"]),
                     "stable for Ts <=": (f"{1e3 * rec['max_stable_ts']:.1f} ms" if rec["max_stable_ts"]
                                          else "no Ts of the 0.5-20 ms grid")})
    return rows


def row_key(rname, cname, runs, noise, budget) -> str:
    """The results.jsonl key of one (reference, controller) row (the only place it is spelled)."""
    return f"{rname}/{cname}/{runs}/{noise}/{budget[0]}x{budget[1]}"


def tune_key(rname, budget, quick, stable_only=False) -> str:
    """The results.jsonl key of one PSO tuning of the PID."""
    return f"tune{'-stable' if stable_only else ''}/{rname}/{budget[0]}x{budget[1]}/{quick}"


def parse_args(argv=None):
    from symctl.study.script import check_out_dir, positive_int, study_parser

    ap = study_parser(__doc__, "results/planar_pid_ctc", cluster=False, workers=False)
    ap.add_argument("--runs", type=positive_int, default=1)
    ap.add_argument("--noise", action="store_true", help="add section 2.4.4's measurement noise")
    ap.add_argument("--chunk-runs", type=positive_int, default=DEFAULT_CHUNK_RUNS, metavar="N",
                    help=f"simulate the runs in batches of at most N (in this process; every number is the same "
                         f"for every N; default {DEFAULT_CHUNK_RUNS})")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--tune-budget", type=positive_int, nargs=2, metavar=("POPULATION", "ITERATIONS"),
                    help="PSO budget of the PID tuning (default 20 30; --quick 6 3)")
    args = ap.parse_args(argv)
    check_chunk_runs(args.chunk_runs)  # before anything is written
    check_out_dir(args.out)
    args.budget = tuple(args.tune_budget or ((6, 3) if args.quick else (20, 30)))
    return args


def _gain_lists(g) -> dict:
    return {k: np.asarray(v, float).tolist() for k, v in g.items() if k in ("kp", "ki", "kd", "kv")}


def _table_row(rname, cname, rec, tuned) -> dict:
    """One row of table_2_6: our record beside the thesis's row (where it has one)."""
    th = THESIS[(rname, "CTC" if cname == "CTC" else "PID")] if cname in ("CTC", LABEL_T25) else (None,) * 4
    shown = cname + " (no stable candidate found)" if cname in tuned and not tuned[cname]["found"] else cname
    return {"reference": rname, "controller": shown, "MAE (ours)": rec["mae"],
            "MAE sum_j (ours)": 2 * rec["mae"], "MAE (thesis)": th[0],
            "MSE (ours)": rec["mse"], "MSE (thesis)": th[1], "RMSE (ours)": rec["rmse"],
            "RMSE (thesis)": th[2], "saturated samples": f"{100 * rec['saturated_fraction']:.1f} %",
            "thesis row check": "—" if th[3] is None else (f"**flagged: {th[3]}**" if th[3] else "ok"),
            "linearised loop (Ts = 10 ms)": stability_mark(rec["stability"]),
            "gains": fmt_gains(rec["gains"], PID_BOUNDS if cname in tuned else None)}


def _reference_rows(robot, rname, ref, q0, args, scen, record):
    """Tune the PIDs on one reference, simulate every controller; (table rows, {label: SimResult})."""
    q0v = np.zeros(2) if q0 is None else q0
    pop, its = args.budget
    tuned = {LABEL_PSO: record(tune_key(rname, args.budget, args.quick),
                               lambda: tune_pid(robot, ref, q0v, pop, its, seed=0)),
             LABEL_PSO_STABLE: record(tune_key(rname, args.budget, args.quick, stable_only=True),
                                      lambda: tune_pid(robot, ref, q0v, pop, its, seed=0, stable_only=True))}
    rows, sims = [], {}
    for cname, ctrl in controllers(robot, tuned).items():
        res, per = simulate_in_chunks(robot, ctrl, ref, args.runs, scen, q0, args.chunk_runs)
        sims[cname] = res
        g = gains_of(cname, tuned)

        def make():
            return {"mae": float(per["mae"].mean()), "mse": float(per["mse"].mean()),
                    "rmse": float(per["rmse"].mean()), "rmse_overall": float(per["rmse_overall"].mean()),
                    "saturated_fraction": float(per["saturated"].sum() / (args.runs * res.u_cmd[0].size)),
                    "stability": stability(robot, "CTC" if cname == "CTC" else "PID", g, ref),
                    "gains": _gain_lists(g)}
        rec = record(row_key(rname, cname, args.runs, args.noise, args.budget), make, gains=_gain_lists(g))
        rows.append(_table_row(rname, cname, rec, tuned))
    return rows, sims


def _table_notes(args, ts_note) -> str:
    pop, its = args.budget
    return ("RMSE = sqrt(sum_j MSE_j) (thesis convention, docs/metrics.md); MAE sum_j = the sum of the "
            "joints' MAEs, the only reading under which every row of Table 2.6 is possible "
            "(studies/thesis_consistency.py); errors in rad over all "
            f"samples; {args.runs} run(s){' with measurement noise' if args.noise else ', nominal'}. "
            "Linearised loop: worst spectral radius of the ZOH-sampled loop linearised at the reference's "
            "set-points / 8 sinusoid points (symctl.stability.check_sampled_pid / check_sampled_ctc). "
            f"The Table 2.5 gains give a stable linearised loop for {ts_note} (0.5 ms grid). "
            f"PSO-tuned PID: Table 2.3 PSO, {pop} particles x {its} iterations on the RMSE, bounds "
            "kp, ki in [0, 500], kd in [0, 0.5]; the 'stable' variant rejects candidates whose "
            "linearised loop is unstable.")


def _write_report(out, args, done, used, ts_note, wall_seconds):
    from symctl.study.report import report_header

    pop, its = args.budget
    n_re = sum(bool(done[k].get("reused")) for k in used)
    reuse = (f"{n_re} of {len(used)} records reused from an earlier run's results.jsonl (keys carry runs, noise, "
             "tuning budget); pass --recompute to recompute them" if n_re else f"all {len(used)} records computed")
    ratios = ", ".join(f"{r}: {THESIS[(r, 'CTC')][0] / done[row_key(r, 'CTC', args.runs, args.noise, args.budget)]['mae']:.0f}x"
                       for r in references(args.quick))
    diffs = [("Table 2.6 PID (Table 2.5 gains)", "unstable sampled loop at Ts = 10 ms (linearised loop column), "
                                                  f"stable for {ts_note}: the growing 5 Hz oscillation of the figures"),
             ("Table 2.6 PID (PSO-tuned)", "the thesis tuned its PID by PSO on the RMSE; on our plant the same "
                                           "procedure gives a stable PID that tracks better than the thesis's"),
             ("Table 2.6 CTC", "our CTC's model equals the plant; the thesis's CTC MAE is " + ratios
                               + " ours (unexplained by the text)"),
             ("references", "ours are assumptions (Figures 2.6 / 2.7 are missing): orders of magnitude compare")]
    figs = [] if args.no_figures else [f"{r}_{kind}.png" for r in references(args.quick) for kind in ("joints", "torques")]
    header = report_header("2-DoF arm: PID and CTC (thesis Table 2.6 rows)", preset="quick" if args.quick else "default",
                           runs=f"{args.runs} (thesis: 1000; the nominal loop is deterministic)",
                           seeds="scenario seed 0, PSO tuning seed 0", wall_seconds=wall_seconds,
                           reuse=reuse, differences=diffs, figures=figs,
                           options=f"noise {args.noise}, tuning budget {pop} x {its}")
    print(reuse)
    (out / "REPORT.md").write_text(header + (out / "table_2_6.md").read_text() + "\n"
                                   + (out / "table_2_6_pid_laws.md").read_text())
    print((out / "table_2_6.md").read_text())


def main(argv=None):
    import time

    args = parse_args(argv)
    t_start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    robot = symctl.load_robot("planar2dof")
    scen = (Scenario(MeasurementNoise(mean=8.93e-4, variance=0.0026, clip=0.0873), name="noise")
            if args.noise else Scenario())
    log = ResultLog(out / "results.jsonl", recompute=args.recompute)
    used = []
    study_cfg = {"quick": args.quick, "runs": args.runs, "noise": args.noise, "budget": list(args.budget)}

    def record(key, make, **config):  # append-only, resumable, reused only under the same configuration
        used.append(key)
        return log.record(key, make, {**study_cfg, **config})

    rows, max_ts, law_rows = [], {}, []
    for rname, (ref, q0) in references(args.quick).items():
        ref_rows, sims = _reference_rows(robot, rname, ref, q0, args, scen, record)
        rows += ref_rows
        law_rows += _law_rows(robot, rname, ref, q0, args, scen, record)
        max_ts[rname] = table_2_5_max_ts(robot, ref)
        if not args.no_figures:
            plot_joint_tracking(sims, [0, 1], out / f"{rname}_joints.png", f"2-DoF arm, {rname} (run 0)")
            plot_torques(sims, [0, 1], out / f"{rname}_torques.png", f"2-DoF arm, {rname}: torques")
    ts_note = "; ".join(f"{r}: Ts <= {1e3 * v:.1f} ms" for r, v in max_ts.items())
    write_table(rows, list(rows[0]), out / "table_2_6.md", out / "table_2_6.csv",
                title="2-DoF arm: PID and CTC rows of thesis Table 2.6", notes=_table_notes(args, ts_note))
    write_table(law_rows, list(law_rows[0]), out / "table_2_6_pid_laws.md", out / "table_2_6_pid_laws.csv",
                title="2-DoF arm: Table 2.5's PID gains under each reading of the PID law (Table 2.6 rows)",
                notes=("The thesis gives the gains, never the law (symctl.control.PIDForm): parallel kp e + ki int e + "
                       "kd de/dt (our other tables); ideal kp (e + ki int e + kd de/dt); series kp (1 + ki/s)(1 + kd s); "
                       "integrator by forward Euler (u_k uses the sum up to k-1) or backward Euler (up to k); the "
                       "derivative of the error or of the measurement (the same small-signal loop for a constant "
                       "reference); a first-order derivative filter with Tf = Ts (our choice of the one filter value "
                       "run, not the thesis's). Linearised loop and largest stable Ts as in table_2_6.md, per law."))
    _write_report(out, args, log.records, used, ts_note, time.perf_counter() - t_start)


if __name__ == "__main__":
    from symctl.study.script import run_study_script

    run_study_script(main)
