"""MICO studies (thesis chapter 3 and section 4.2): NNMPC vs NNMPC-ADRC with the terminal-constraint
cost, and PP-NNMPC vs NNMPC, on the simulated 4-DoF MICO.

    python studies/mico_adrc_pp.py --preset quick --out results/mico_quick
    python studies/mico_adrc_pp.py --preset smoke --out /tmp/mico        # seconds (tests)

The thesis's MICO results are experimental (a real arm through QUARC); ours are simulated on our
URDF with the assumptions of docs/studies.md, so only orderings and orders of magnitude compare.
Every job is appended to results.jsonl as it finishes; a re-run resumes.
"""

from __future__ import annotations

import os

# One BLAS / OpenMP thread per job: the parallelism is across jobs (--workers), and the tables must
# not depend on the machine's core count (IPOPT's MUMPS runs on CasADi's OpenMP OpenBLAS, whose
# last bits change with OMP_NUM_THREADS; a diverging run amplifies them).  Set before numpy loads;
# an explicit setting in the environment wins.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import contextlib
import functools
import io
from pathlib import Path

import numpy as np

import symctl
from symctl.control.adrc import ADRC
from symctl.mpc.problem import MPCSettings
from symctl.control.nnmpc import NNMPC
from symctl.control.ppf import THESIS_4_10
from symctl.metrics import error_stats
from symctl.nn import NARXDataset, NARXPredictor, generate_dataset, h_step_metrics, train_predictor
from symctl.observe import LinearESO
from symctl.robots import thesis
from symctl.sim import InputDisturbance, Scenario, simulate
from symctl.errors import InputError
from symctl.fileio import save_npz_atomic
from symctl.study import write_table
from symctl.study.chunks import chunked, merge_chunk_records, per_run_stats
from symctl.study.cluster import study_runner
from symctl.study.report import diverged_cell, fmt, metric_cell
from symctl.study.runner import reuse_summary
from symctl.study.artifacts import cached_artifact
from symctl.study.thesis import check_tables, flag_notes, load_tables, thesis_row
from symctl.study.plots import plot_joint_tracking
from symctl.traj import Reference, circle, mico_ik, task_to_joint

TS = 0.02
#: ASSUMPTION: geared actuators.  The rigid-body MICO of urdf/ has a 9.8e-6 kg m^2 wrist inertia,
#: whose dynamics are far faster than Ts = 20 ms; the real joints are 100:1-class geared motors.
#: We add a reflected rotor inertia of 0.05 kg m^2 to every joint (not given in the thesis).
ARMATURE = [0.05, 0.05, 0.05, 0.05]
W0_THESIS = [30.0, 30.0, 50.0, 50.0]
B0_THESIS = [0.4, 0.00002, 0.0001, 0.001]
#: Readings of the ADRC input gain (issue: the thesis's b0 destabilises u = tau0 - x3/b0):
#: "thesis": b0 = B0_THESIS as the ESO input gain, u = tau0 - x3 / b0 (torque units);
#: "thesis-literal": eq. 3.18 literally, u = (tau0 - x3) / b0 with the NNMPC torque as u0;
#: "thesis-inertia": B0_THESIS read as inertias (kg m^2): input gain 1 / b0, u = tau0 - b0 x3;
#: "model": b0 = 1 / M_jj(q_ref(0)) of our model (the physical input gain).
B0_READINGS = ("thesis", "thesis-literal", "thesis-inertia", "model")
CENTER, RADIUS = [0.25, 0.0, 0.30], 0.05  # ASSUMPTION: circle in a horizontal plane, reachable
Q0_DEG = [-0.53, -0.46, -0.26, -0.5]      # Table 4.2 / Figure 4.3 initial joint position, printed "(deg)"
#: Readings of Table 4.2's units (issue: the printed "(deg)" against the metrics' magnitudes):
#: "rad": q0 = Q0_DEG's numbers in rad, the funnel eq. 4.10 in rad, metrics in rad;
#: "deg": q0 in deg, the funnel eq. 4.10 in deg (eta in rad = pi/180 eq. 4.10), metrics in deg;
#: "mixed": q0 in deg, funnel and metrics in rad (this study's first reading, kept for comparison).
Q0_READINGS = ("rad", "deg", "mixed")
#: compiled_aoa: AOA compiled to C ("auto": when a compiler exists) or numpy.  The smoke preset (the
#: test-suite's) uses numpy: every network and batch size is a new C compile of ~5-10 s, and the
#: two implementations' equality is a test of its own (tests/test_nn_and_nnmpc.py).
PRESETS = {"smoke": {"data": (3, 20.0), "epochs": 4, "duration": 1.2, "P": 4, "S": 3, "runs": 1,
                     "compiled_aoa": False},  # tests: seconds
           "quick": {"data": (12, 120.0), "epochs": 60, "duration": 60.0, "P": 40, "S": 15, "runs": 1,
                     "compiled_aoa": "auto"},
           "full": {"data": (20, 200.0), "epochs": 150, "duration": 60.0, "P": 40, "S": 15, "runs": 10,
                    "compiled_aoa": "auto"}}
_TABLES = load_tables()  # studies/data/thesis_tables.toml
_FINDINGS = check_tables(_TABLES)
_BY_SCENARIO = {"none": "3.6", "step": "3.8", "sine": "3.10"}
_ESO_BY_SCENARIO = {"none": "3.7", "step": "3.9", "sine": "3.11"}  # the ESO's estimation error


def thesis_cells(scenario, controller, joint):
    """((MAE, MSE, RMSE), flag) of Tables 3.6 / 3.8 / 3.10 for "NNMPC" or "ADRC", joint 0..2."""
    r = thesis_row(_BY_SCENARIO[scenario], f"q{joint + 1}", "NNMPC" if controller == "NNMPC" else "NNMPC-ADRC",
                   _TABLES, _FINDINGS)
    return (r["MAE"], r["MSE"], r["RMSE"]), r["flag"]


@functools.cache
def robot():
    """The study's arm, one object per process (its linearisation and substep choice are cached on it)."""
    return symctl.load_robot("mico4dof", armature=ARMATURE)


def predictor(out: Path, preset: str) -> NARXPredictor:
    cfg = PRESETS[preset]
    excite = dict(q_low=[-0.6, -1.2, -0.6, -0.6], q_high=[0.6, 0.2, 1.2, 0.6], u_amplitude=[2.0, 2.0, 1.0, 0.5],
                  kp=[20, 20, 10, 5], kd=[4, 4, 2, 1])
    data_cfg = {"robot": "mico4dof", "armature": ARMATURE, "Ts": TS, "data": cfg["data"], "seed": 0, **excite}
    train_cfg = {"data": data_cfg, "n_u": 1, "n_y": 1, "hidden": 5, "per_output": False, "method": "lm",
                 "epochs": cfg["epochs"], "patience": 20, "seed": 0}

    def dataset():
        runs, dur = cfg["data"]
        return generate_dataset(robot(), TS, dur, runs, seed=0, **excite)

    def train():
        ds = cached_artifact(out / "dataset.npz", data_cfg, dataset, NARXDataset.load, NARXDataset.save)
        # section 3.6.2: one network, 5 hidden sigmoid neurons, n_y = n_u = 1, outputs = the joint angles
        return train_predictor(ds, n_u=1, n_y=1, hidden=5, per_output=False, method="lm", epochs=cfg["epochs"],
                               patience=20, seed=0, progress=True).predictor

    return cached_artifact(out / "predictor.npz", train_cfg, train, NARXPredictor.load, NARXPredictor.save)


@functools.cache
def reference(preset: str) -> Reference:
    dur = PRESETS[preset]["duration"]
    path = circle(CENTER, RADIUS, dur, TS, turns=max(1.0, dur / 20.0), timing="cubic")  # cubic time law (3.3.2)
    p = thesis.MICO
    q1, q2, q3 = mico_ik(path.x[:, 0], path.x[:, 1], path.x[:, 2], p["l1"], p["l2"], p["l3"], p["l4"])
    q = np.stack([q1, q2, q3, np.zeros_like(q1)], axis=1)
    return task_to_joint(robot(), path, q, joints=[0, 1, 2], name="circle")


def tune_w0(out, preset, sim_file, b0, noise_std=1e-3, seed=0):
    """Observer tuning run: AOA over w0 (per joint, within the checker's Euler bound 2/Ts) on the
    logged (u, q) of a closed-loop run, minimising the RMS error of the total-disturbance estimate
    x3_hat - f with f = (dq(k+1) - dq(k)) / Ts - b0 u(k), on measurements with sigma = 1 mrad of
    noise (without noise, the largest admissible w0 would always win)."""
    from symctl.optim import minimize
    from symctl.sim import SimResult

    res = SimResult.load(Path(out) / sim_file)
    q, dq, u = res.q[0], res.dq[0], res.u[0]
    finite = np.isfinite(q).all(axis=1) & np.isfinite(dq).all(axis=1)
    K = int(np.argmin(finite)) if not finite.all() else len(q)  # a diverged run: the samples before it
    if K < 20:
        return {"skipped": f"the logged run diverged at sample {K}: too few samples to tune w0 on"}
    q, dq, u = q[:K], dq[:K], u[:K - 1]
    b0 = np.asarray(b0, float)
    f_true = (dq[1:] - dq[:-1]) / TS - b0 * u
    y = q[:-1] + np.random.default_rng(seed).normal(scale=noise_std, size=q[:-1].shape)

    def cost(W):  # (P, 4) candidate bandwidths -> (P,)
        eso = LinearESO(W, b0, TS)
        eso.reset(W.shape[0], np.tile(y[0], (W.shape[0], 1)))
        err = np.zeros(W.shape[0])
        for k in range(len(u)):
            err += np.sum((eso.disturbance - f_true[k]) ** 2 * b0**-2, axis=1)  # in torque units
            eso.update(np.tile(y[k], (W.shape[0], 1)), np.tile(u[k], (W.shape[0], 1)))
        return np.sqrt(err / len(u))

    hi = 0.95 * 2 / TS
    r = minimize(cost, [5.0] * 4, [hi] * 4, "aoa", population=10, iterations=10, seed=seed)
    thesis = float(cost(np.array([W0_THESIS]))[0])
    return {"w0": r.x.tolist(), "cost": float(r.fun), "cost_thesis_w0": thesis, "nfev": r.nfev,
            "bound": hi}


def eso_cells(scenario, joint):
    """((MAE, MSE, RMSE), flag) of the ESO estimation-error Tables 3.7 / 3.9 / 3.11, joint 0..2."""
    r = thesis_row(_ESO_BY_SCENARIO[scenario], f"q{joint + 1}", "ESO", _TABLES, _FINDINGS)
    return (r["MAE"], r["MSE"], r["RMSE"]), r["flag"]


def cell(rec, key, j):
    """Joint j's value of a record's per-joint metric, or why it has none (its runs diverged)."""
    if key not in rec:
        return None
    return metric_cell(rec[key][j], rec.get("diverged"), TS)


def symctl_check(args) -> str:
    """What ``symctl check ARGS`` prints (the CLI run in this process: no interpreter start-up)."""
    from symctl.cli.main import main as cli

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = cli(["check", *args])
    if code not in (0, 1):
        raise RuntimeError(f"symctl check {' '.join(args)} exited with {code}")
    return buf.getvalue()


def gravity_acceleration(b0):
    """y -> -b0 G(y): the gravity part of the ESO's total disturbance, which the network (trained on
    the plant with gravity) already predicts (diagnostic of the joint-2 bias)."""
    r = robot()
    b0 = np.asarray(b0, float)

    def f(y):
        return -b0 * np.stack([np.asarray(r.gravity(q)).ravel() for q in y])

    return f


def controller(kind, pred, preset, b0=None, lam=0.0018, solver="aoa", w0=None, observer="eso", ppf=THESIS_4_10,
               law="torque", exclude_gravity=False, log=False):
    cfg = PRESETS[preset]
    lim = robot().effort_limits
    prescribed = kind == "PP"
    s = MPCSettings(N1=1, N2=5, Nu=1, R=lam, Ns=2, nu=1.0, prescribed=prescribed)  # Table 3.3, eq. 3.34
    kw = ({"population": cfg["P"], "iterations": cfg["S"], "seed": 0, "compiled": cfg["compiled_aoa"]}
          if solver == "aoa" else {})
    mpc = NNMPC(pred, s, solver, u_min=-lim, u_max=lim, ppf=ppf if prescribed else None, log=log, **kw)
    if kind == "ADRC":
        if observer == "kalman":
            from symctl.observe import KalmanDisturbanceObserver

            obs = KalmanDisturbanceObserver(b0, TS)
        else:
            obs = LinearESO(W0_THESIS if w0 is None else w0, b0, TS)
        return ADRC(mpc, obs, inner_output=law, velocity="measured", u_limit=lim,
                    model_disturbance=gravity_acceleration(b0) if exclude_gravity else None)
    return mpc


def q0_reading(reading):
    """(q0 in rad, funnel PPF, metric scale) of a Table 4.2 units reading (see Q0_READINGS)."""
    from symctl.control.ppf import PPF

    if reading == "rad":
        return np.array(Q0_DEG, float), THESIS_4_10, 1.0
    k = np.pi / 180
    if reading == "deg":
        f = THESIS_4_10
        return np.deg2rad(Q0_DEG), PPF(tuple(k * np.asarray(f.eta0)), tuple(k * np.asarray(f.eta_inf)), f.gamma), 1 / k
    if reading == "mixed":
        return np.deg2rad(Q0_DEG), THESIS_4_10, 1.0
    raise InputError("q0 reading", reading, f"one of {Q0_READINGS}")


def b0_reading(name, r, ref):
    """(ESO input gain b0, ADRC law) of a b0 reading (see B0_READINGS)."""
    if name == "thesis":
        return list(B0_THESIS), "torque"
    if name == "thesis-literal":
        return list(B0_THESIS), "torque-literal"
    if name == "thesis-inertia":
        return (1 / np.asarray(B0_THESIS)).tolist(), "torque"
    if name == "model":
        return (1 / np.diag(np.array(r.mass_matrix(ref.q[0])))).tolist(), "torque"
    raise InputError("b0 reading", name, f"one of {B0_READINGS}")


def _nanmean_runs(a):
    """Mean over runs of per-run values, runs whose value is NaN (diverged) left out; NaN if all are."""
    a = np.asarray(a, float)
    ok = np.isfinite(a)
    n = ok.sum(axis=0)
    s = np.where(ok, a, 0.0).sum(axis=0)
    return np.where(n > 0, s / np.maximum(n, 1), np.nan)


def _summarise(per):
    out = {k: _nanmean_runs(per[k]).tolist() for k in ("mae", "mse", "rmse", "eso_mae", "eso_mse", "eso_rmse")
           if k in per}
    out["diverged"] = per["diverged"].astype(int).tolist()
    if "funnel_violations" in per:
        out["funnel_violations"] = int(per["funnel_violations"].sum())
    cnt = per["error_count"].sum(axis=0)  # mean error over every finite sample of every run
    out["mean_error"] = np.where(cnt > 0, per["error_sum"].sum(axis=0) / np.maximum(cnt, 1), np.nan).tolist()
    return out


def merge_rows(chunks):
    """A row's record from its chunks: infeasible rows as they are, funnel violations summed."""
    if chunks[0].get("infeasible"):
        return {k: v for k, v in chunks[0].items() if k != "first_run"}
    return merge_chunk_records(chunks, _summarise, timing=("ms_per_step",))


def _joint_stats(e):
    st = error_stats(e)
    return {"mae": st["mae_joint"], "mse": st["mse_joint"], "rmse": st["rmse_joint"]}


def _error_sums(e):
    ok = np.isfinite(e)
    return {"error_sum": np.where(ok, e, 0.0).sum(axis=0), "error_count": ok.sum(axis=0)}


def mpc_key(scenario) -> str:
    """Key of an NNMPC row of Tables 3.6-3.11 (each key's spelling lives in one of these functions)."""
    return f"mpc/{scenario}"


def adrc_key(scenario, b0="model", *variants) -> str:
    """Key of an NNMPC-ADRC row: its scenario, b0 reading and variants (ipopt, no-gravity, kalman, tuned)."""
    return "/".join(("adrc", scenario, b0, *variants))


def pp_key(reading, baseline=False) -> str:
    """Key of a Table 4.2 row: PP-NNMPC or its NNMPC baseline under a q0 units reading (the first
    reading, mixed, without a suffix)."""
    return ("pp-baseline" if baseline else "pp") + ("" if reading == "mixed" else f"@q0-{reading}")


TUNE_W0 = "tune_w0"
_SCENARIOS = {"step": lambda T: Scenario(InputDisturbance(2.0, "step", (0.25 * T, 0.75 * T))),
              "sine": lambda T: Scenario(InputDisturbance(2.0, "sine", frequency=1.0))}


def _scenario(name, T):
    """The disturbance of a row: none, a 2 N m step over the middle half of the run, or a 1 rad/s sine."""
    return Scenario() if name == "none" else _SCENARIOS[name](T)


def _pp_infeasible(ppf, ref, q0, scale):
    """Why a PP reading cannot run (its funnel does not contain e(0)), or None."""
    e0 = ref.q[0] - np.asarray(q0, float)
    eta0 = ppf(np.zeros(1))[0]
    if not np.any(np.abs(e0) >= eta0):
        return None
    return (f"|e(0)| = {np.round(np.abs(e0) * scale, 4).tolist()} >= eta(0) = "
            f"{np.round(eta0 * scale, 4).tolist()} ({'deg' if scale != 1 else 'rad'}): the initial "
            "error lies outside the prescribed funnel, eq. 4.8 is undefined at k = 0")


@chunked(merge_rows)
def job(out, preset, kind, scenario, runs, b0_name=None, solver="aoa", lam=0.0018, q0=None, w0=None, observer="eso",
        q0_reading_name=None, exclude_gravity=False, first_run=0):
    """Runs ``first_run .. first_run + runs - 1`` of one row (per-run statistics, merged by
    :func:`merge_rows`); run 0's chunk writes the row's run-0 diagnostics and files."""
    out = Path(out)
    r = robot()
    ppf, scale = THESIS_4_10, 1.0
    if q0_reading_name is not None:
        q0, ppf, scale = q0_reading(q0_reading_name)
    ref = reference(preset)
    b0, law = b0_reading(b0_name, r, ref) if kind == "ADRC" else (None, "torque")
    # the undisturbed NNMPC run logs its MPC problems (studies/solver_budget.py --source-kind mico)
    log = kind == "NNMPC" and scenario == "none" and q0_reading_name is None and solver == "aoa"
    ctrl = controller(kind, predictor(out, preset), preset, b0, lam, solver, w0, observer, ppf, law, exclude_gravity,
                      log=log)
    why = _pp_infeasible(ppf, ref, q0, scale) if kind == "PP" else None
    if why is not None:  # a reading whose funnel cannot contain e(0) is a result, not a crash
        return {"kind": kind, "scenario": scenario, "infeasible": True, "runs": runs, "first_run": first_run,
                "reason": why}
    res = simulate(r, ctrl, ref, runs=runs, first_run=first_run, scenario=_scenario(scenario, ref.t[-1]), seed=0,
                   q0=q0, diverged="nan")
    e = res.q_ref[None] - res.q
    per = {**per_run_stats(_joint_stats, e[..., :3]), **per_run_stats(_error_sums, e[..., :3]),
           "diverged": np.asarray(res.meta["diverged"])}
    rec = {"kind": kind, "scenario": scenario, "b0": b0, "solver": solver, "runs": runs, "first_run": first_run,
           "ms_per_step": 1e3 * float(np.nanmean(res.compute_time)) / res.runs}
    est = _eso_estimates(ctrl, res, r.nq) if kind == "ADRC" else None
    if est is not None:
        ee = per_run_stats(_joint_stats, res.q[:, :-1, :3] - est[..., :3, 0].transpose(1, 0, 2))
        per.update({f"eso_{k}": v for k, v in ee.items()})
    rec["per_run"] = {k: np.asarray(v).tolist() for k, v in per.items()}
    transient = kind in ("PP", "NNMPC-PP-baseline") or q0 is not None
    if kind == "PP":  # measured |e| >= eta per run, up to its divergence (the controller's own count
        # goes on over a diverged run's frozen output while the batch's others run: batch-dependent)
        eta = ppf(res.t[:-1] - res.t[0])
        rec["per_run"]["funnel_violations"] = [int(np.sum(np.abs(res.q_ref[:-1] - y[:-1]) >= eta)) for y in res.y]
    elif transient:
        rec["funnel_violations"] = getattr(ctrl, "funnel_violations", None)  # 0 or None: nothing to count
    if first_run != 0:  # run 0's diagnostics and files come from the row's first chunk
        return rec
    if est is not None:
        rec["x3_vs_gravity"] = _x3_vs_gravity(r, ctrl, res, est)
    if transient:
        rec.update(transient=_transient(res, e, scale), unit="deg" if scale != 1.0 else "rad")
        if kind == "PP":
            rec["outside_funnel_samples"] = int(np.sum(np.abs(e[0]) >= ppf(res.t - res.t[0])))
    tag = (f"{kind}_{scenario}_{b0_name}_{solver}_{lam}_{q0 is not None}_{observer}_{w0 is not None}"
           f"{'' if q0_reading_name is None else '_q0' + q0_reading_name}{'_nog' if exclude_gravity else ''}")
    _save_run0(out, tag, res, ctrl if log else None, rec)
    return rec


def _eso_estimates(ctrl, res, nq):
    """The observer's state estimates, (K-1, B, n, 3); NaN where the simulation stopped (all diverged)."""
    est = np.full((len(res.t) - 1, res.runs, nq, 3), np.nan)
    est[:len(ctrl.estimates)] = np.array(ctrl.estimates)
    return est


def _x3_vs_gravity(r, ctrl, res, est):
    """Joint-2 bias diagnostic of run 0: how much of the compensation x3 / b0 is gravity."""
    comp = est[:, 0, :, 2] / np.asarray(ctrl.observer.b0)  # (K-1, n) torque units
    G = np.stack([np.asarray(r.gravity(q)).ravel() if np.all(np.isfinite(q)) else np.full(r.nq, np.nan)
                  for q in res.q[0, :-1]])  # NaN after a divergence
    return {"mean_comp": np.nanmean(comp, axis=0).tolist(), "mean_gravity": np.nanmean(G, axis=0).tolist()}


def _transient(res, e, scale):
    """Run 0's transient metrics per joint, in the reading's unit (``scale``)."""
    from symctl.metrics import settling_time

    rows = []
    k_div = int(res.meta["diverged"][0])
    for j in range(4):
        ej = e[0, :, j] * scale  # in the reading's metric unit
        if k_div >= 0:  # run 0 diverged: no transient metric is defined (NaN samples after k_div)
            rows.append({"e0": float(ej[0]), "diverged_at": k_div})
            continue
        e0 = ej[0]
        over = 100 * max(0.0, float(np.max(-np.sign(e0) * ej))) / abs(e0) if e0 != 0 else 0.0
        ts = settling_time(res.t, ej, e0, 0.0) if e0 != 0 else 0.0
        late = res.t - res.t[0] >= 2.0
        rows.append({"overshoot_pct": over, "settling_time": ts, "mse": float(np.mean(ej**2)),
                     "mae": float(np.mean(np.abs(ej))), "e0": float(e0), "max_abs": float(np.max(np.abs(ej))),
                     # None when the run ends before 2 s (a smoke preset): no sample to average
                     "mae_after_2s": float(np.mean(np.abs(ej[late]))) if np.any(late) else None,
                     "duration": float(res.t[-1] - res.t[0])})
    return rows


def _save_run0(out, tag, res, logging_ctrl, rec):
    """Run 0's simulation (the figures, the w0 tuning) and, for the logging row, its MPC problems."""
    res.save(out / f"sim_{tag}.npz")
    rec["sim_file"] = f"sim_{tag}.npz"
    if logging_ctrl is not None:
        L = logging_ctrl.problem_log()
        save_npz_atomic(out / f"problems_{tag}.npz", True, p=L["p"][:, 0], x0=L["x0"][:, 0], x=L["x"][:, 0],
                        J=L["J"][:, 0])
        rec["problems_file"] = f"problems_{tag}.npz"


def _shipped(kwargs):
    """The files of ``out`` a job reads (sent as bytes to workers without this filesystem)."""
    return ["predictor.npz", "predictor.npz.config.json", *([kwargs["sim_file"]] if "sim_file" in kwargs else [])]


def parse_args(argv=None):
    from symctl.study.script import check_out_dir, study_parser

    args = study_parser(__doc__, "results/mico_quick", presets=PRESETS).parse_args(argv)
    check_out_dir(args.out)
    return args


def main(argv=None):
    args = parse_args(argv)
    with study_runner(args, ship=_shipped) as runner:
        return _run(args, runner)


#: rows of Tables 3.6-3.11 per scenario: (key, label)
def _main_rows(sc):
    return ((mpc_key(sc), "NNMPC"), (adrc_key(sc, "thesis"), "NNMPC-ADRC (thesis b0, u = tau0 - x3/b0)"),
            (adrc_key(sc, "thesis-literal"), "NNMPC-ADRC (thesis b0, eq. 3.18 literal)"),
            (adrc_key(sc, "thesis-inertia"), "NNMPC-ADRC (thesis b0 as inertia, u = tau0 - b0 x3)"),
            (adrc_key(sc, "model"), "NNMPC-ADRC (model b0)"))


#: the variants beside Tables 3.6-3.11: (key, scenario, label)
_VARIANT_ROWS = (
    (adrc_key("none", "model", "no-gravity"), "none", "NNMPC-ADRC (model b0, gravity left to the network)"),
    (adrc_key("step", "model", "no-gravity"), "step", "NNMPC-ADRC (model b0, gravity left to the network)"),
    (adrc_key("step", "model", "kalman"), "step", "NNMPC-ADRC (model b0, Kalman observer)"),
    (adrc_key("step", "model", "tuned"), "step", "NNMPC-ADRC (model b0, tuned w0)"),
    (adrc_key("step", "model", "ipopt"), "step", "NNMPC-ADRC (model b0, IPOPT)"),
    (adrc_key("step", "model", "ipopt", "no-gravity"), "step",
     "NNMPC-ADRC (model b0, IPOPT, gravity left to the network)"))


def _prediction_table(out, pred):
    ds = NARXDataset.load(out / "dataset.npz")
    hm = h_step_metrics(pred, ds.test_u, ds.test_y, horizons=(1, 2, 3, 4, 5, 7, 10, 15))
    rows = [{"h": str(h), **{f"RMSE q{j + 1}": float(v["rmse"][j]) for j in range(4)},
             **{f"R2 q{j + 1}": f"{v['r2'][j]:.6f}" for j in range(4)}} for h, v in hm.items()]
    write_table(rows, list(rows[0]), out / "table_3_4_4_1.md", out / "table_3_4_4_1.csv",
                title="Tables 3.4 / 4.1: h-step prediction of the 16-5-4 network (simulated test runs)",
                notes="Thesis Table 3.4 (experimental, q1..q3): RMSE h=1 6.3e-4 / 5.2e-4 / 6.2e-4, h=15 4.0e-2 / 2.9e-2 / 3.6e-2.")


def _jobs(out, preset):
    """Every closed-loop row but the tuned-w0 one (which needs the w0 tuning's result)."""
    base = dict(out=str(out), preset=preset)
    jobs = []
    for sc in ("none", "step", "sine"):
        jobs.append((mpc_key(sc), job, dict(base, kind="NNMPC", scenario=sc)))
        jobs += [(adrc_key(sc, b0n), job, dict(base, kind="ADRC", scenario=sc, b0_name=b0n)) for b0n in B0_READINGS]
    jobs.append((adrc_key("step", "model", "ipopt"), job, dict(base, kind="ADRC", scenario="step", b0_name="model",
                                                               solver="ipopt")))
    for rd in Q0_READINGS:
        jobs.append((pp_key(rd), job, dict(base, kind="PP", scenario="none", lam=2e-6, q0_reading_name=rd)))
        jobs.append((pp_key(rd, baseline=True), job, dict(base, kind="NNMPC", scenario="none", lam=2e-6,
                                                          q0_reading_name=rd)))
    for sc in ("none", "step"):  # joint-2 bias: the ESO's gravity part left to the network
        jobs.append((adrc_key(sc, "model", "no-gravity"), job, dict(base, kind="ADRC", scenario=sc, b0_name="model",
                                                                    exclude_gravity=True)))
    jobs.append((adrc_key("step", "model", "ipopt", "no-gravity"), job,
                 dict(base, kind="ADRC", scenario="step", b0_name="model", solver="ipopt", exclude_gravity=True)))
    jobs.append((adrc_key("step", "model", "kalman"), job, dict(base, kind="ADRC", scenario="step", b0_name="model",
                                                                observer="kalman")))
    return [(k, fn, dict(kw, runs=PRESETS[preset]["runs"])) for k, fn, kw in jobs]


def _run(args, runner):
    import time

    t_start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _prediction_table(out, predictor(out, args.preset))
    ctx = {"preset": PRESETS[args.preset], "armature": ARMATURE}
    jobs = _jobs(out, args.preset)
    done = runner.run_jobs(jobs, out / "results.jsonl", recompute=args.recompute, context=ctx)
    done = {k: done[k] for k, _, _ in jobs}
    b_model = (1 / np.diag(np.array(robot().mass_matrix(reference(args.preset).q[0])))).tolist()
    _run_tuned_w0(args, runner, out, done, b_model, ctx)
    _table_3_6_3_11(out, done)
    _bias_diagnostic(out, done)
    _table_4_2(out, done)
    rep, rep_json = _stability_report(done[TUNE_W0], b_model)
    (out / "stability_check.txt").write_text(rep)
    (out / "stability_check.json").write_text(rep_json)
    if not args.no_figures:
        _figures(out, done)
    text = "\n".join((out / f).read_text() for f in ("table_3_4_4_1.md", "tables_3_6_3_11.md", "adrc_bias_diagnostic.md",
                                                     "table_4_2.md"))
    _write_report(args, out, done, text, rep, time.perf_counter() - t_start)
    print(reuse_summary(done))
    print(text)


def _run_tuned_w0(args, runner, out, done, b_model, ctx):
    """Tune w0 on the logged step run (model b0), then run that row with it (or say why not)."""
    tuning = runner.run_jobs([(TUNE_W0, tune_w0, dict(out=str(out), preset=args.preset,
                                                      sim_file=done[adrc_key("step", "model")]["sim_file"],
                                                      b0=b_model))],
                             out / "results.jsonl", max_workers=min(1, args.workers), recompute=args.recompute,
                             context=ctx)
    tw = done[TUNE_W0] = tuning[TUNE_W0]
    tuned = adrc_key("step", "model", "tuned")
    if "skipped" in tw:  # nothing to tune on: the row says why instead of a run with made-up gains
        done[tuned] = {"skipped": tw["skipped"]}
        return
    row = runner.run_jobs([(tuned, job, dict(out=str(out), preset=args.preset, kind="ADRC", scenario="step",
                                             b0_name="model", w0=tw["w0"], runs=PRESETS[args.preset]["runs"]))],
                          out / "results.jsonl", max_workers=min(1, args.workers), recompute=args.recompute,
                          context=ctx)
    done[tuned] = row[tuned]


def _n_diverged(e) -> str:
    return str(sum(d >= 0 for d in e["diverged"]))


def _row_3_6(sc, label, e, j):
    th, flag = thesis_cells(sc, "NNMPC" if label == "NNMPC" else "ADRC", j)
    eso = eso_cells(sc, j) if label != "NNMPC" else ((None,) * 3, None)
    return {"disturbance": sc, "controller": label, "joint": f"q{j + 1}", "MAE (ours)": cell(e, "mae", j),
            "MAE (thesis)": th[0], "MSE (ours)": cell(e, "mse", j), "MSE (thesis)": th[1],
            "RMSE (ours)": cell(e, "rmse", j), "RMSE (thesis)": th[2],
            "thesis row check": f"**flagged: {flag}**" if flag else "ok",
            "ESO MAE (ours)": cell(e, "eso_mae", j), "ESO MAE (thesis)": eso[0][0],
            "ESO RMSE (ours)": cell(e, "eso_rmse", j), "ESO RMSE (thesis)": eso[0][2],
            "ESO row check": "—" if eso[0][0] is None else (f"**flagged: {eso[1]}**" if eso[1] else "ok"),
            "diverged runs": _n_diverged(e)}


def _variant_row(sc, label, e, j):
    if "skipped" in e:
        return {"disturbance": sc, "controller": label, "joint": f"q{j + 1}", "MAE (ours)": "not run: " + e["skipped"],
                "thesis row check": "—"}
    return {"disturbance": sc, "controller": label, "joint": f"q{j + 1}",
            "MAE (ours)": cell(e, "mae", j), "MAE (thesis)": None, "MSE (ours)": cell(e, "mse", j),
            "RMSE (ours)": cell(e, "rmse", j), "RMSE (thesis)": None, "thesis row check": "—",
            "ESO MAE (ours)": cell(e, "eso_mae", j), "ESO RMSE (ours)": cell(e, "eso_rmse", j),
            "diverged runs": _n_diverged(e)}


def _table_3_6_3_11(out, done):
    rows = [_row_3_6(sc, label, done[k], j) for sc in ("none", "step", "sine") for k, label in _main_rows(sc)
            for j in range(3)]
    rows += [_variant_row(sc, label, done[k], j) for k, sc, label in _VARIANT_ROWS for j in range(3)]
    tw = done[TUNE_W0]
    tuned = ("the step run diverged before w0 could be tuned on it" if "skipped" in tw else
             f"{np.round(tw['w0'], 2).tolist()}, disturbance-estimate RMS {tw['cost']:.4g} N m vs "
             f"{tw['cost_thesis_w0']:.4g} with the thesis's w0")
    write_table(rows, list(rows[0]), out / "tables_3_6_3_11.md", out / "tables_3_6_3_11.csv",
                title="Tables 3.6-3.11: circle tracking, NNMPC vs NNMPC-ADRC (terminal-constraint cost, AOA P_s = 40, s_max = 15)",
                notes=(f"thesis b0 = {B0_THESIS}; model b0 = 1 / diag M(q_ref(0)) of our URDF with armature {ARMATURE}; "
                       f"w0 = {W0_THESIS}. Step: 2 N m on every joint over the middle half of the run; sine: 2 N m, "
                       "1 rad/s throughout. ESO MAE: |q - x1_hat|. Tuned w0 (AOA on the logged step run, noise "
                       f"1 mrad, within the Euler bound {0.95 * 2 / TS:.1f}): {tuned}. "
                       + flag_notes(("3.6", "3.7", "3.8", "3.9", "3.10", "3.11"), _FINDINGS)))


def _bias_row(label, e, j):
    xg = e.get("x3_vs_gravity")
    if any(d >= 0 for d in e["diverged"]):  # means over a run cut short would not compare
        why = diverged_cell(e["diverged"], TS)
        return {"controller": label, "joint": f"q{j + 1}", "mean error (bias, rad)": why, "MAE": why,
                "mean x3/b0 (N m)": why if xg else None, "mean G (N m)": why if xg else None,
                "mean x3/b0 + mean G (N m)": why if xg else None}
    return {"controller": label, "joint": f"q{j + 1}", "mean error (bias, rad)": e["mean_error"][j]
            if "mean_error" in e else None, "MAE": e["mae"][j],
            "mean x3/b0 (N m)": xg["mean_comp"][j] if xg else None,
            "mean G (N m)": xg["mean_gravity"][j] if xg else None,
            "mean x3/b0 + mean G (N m)": (xg["mean_comp"][j] + xg["mean_gravity"][j]) if xg else None}


def _bias_diagnostic(out, done):
    diag = [_bias_row(label, done[k], j) for k, label in (
        (adrc_key("none", "model"), "NNMPC-ADRC (model b0)"),
        (adrc_key("none", "model", "no-gravity"), "NNMPC-ADRC (model b0, gravity left to the network)"),
        (mpc_key("none"), "NNMPC")) for j in range(3)]
    write_table(diag, list(diag[0]), out / "adrc_bias_diagnostic.md", out / "adrc_bias_diagnostic.csv",
                title="NNMPC-ADRC without disturbance: is the ESO compensating gravity the network already predicts?",
                notes=("x3/b0: the ESO's total-disturbance estimate in torque units (the compensation u = tau0 - x3/b0); "
                       "G: the gravity torque of the model along the run (nearly constant on the circle, so a "
                       "correlation would say nothing: the means are the evidence). mean x3/b0 = -mean G means the ESO "
                       "cancels gravity, which the network (trained on the plant with gravity) also compensates through "
                       "tau0: a double compensation. 'Gravity left to the network' removes -b0 G(y) from x3 before "
                       "compensating."))


_READING_TEXT = {"rad": "q0, funnel, metrics in rad", "deg": "q0, funnel, metrics in deg",
                 "mixed": "q0 deg; funnel, metrics rad"}


def _row_4_2(rd, label, rec, j, th):
    """One joint's Table 4.2 row of a reading: infeasible, diverged or its transient metrics."""
    head = {"reading": _READING_TEXT[rd], "controller": label, "joint": str(j + 1)}
    thesis = {"overshoot % (thesis)": f"{th[0]:.2f}", "settling s (thesis)": f"{th[1]:.2f}", "MSE (thesis)": th[2],
              "MAE (thesis)": th[3], "MSE/MAE (thesis)": th[2] / th[3]}
    if rec.get("infeasible"):
        return {**head, "e(0)": "infeasible: " + rec["reason"] if j == 0 else "infeasible", **thesis}
    t = rec["transient"][j]
    if "diverged_at" in t:
        why = diverged_cell([t["diverged_at"]], TS)
        return {**head, "e(0)": f"{t['e0']:.4g}", "overshoot % (ours)": why, "overshoot % (thesis)": thesis[
                "overshoot % (thesis)"], "2 % settling s (ours)": why, "settling s (thesis)": thesis["settling s (thesis)"],
                "MSE (ours)": why, "MSE (thesis)": th[2], "MAE (ours)": why, "MAE (thesis)": th[3],
                "MAE after 2 s (ours)": why, "MSE/MAE (ours)": why, "MSE/MAE (thesis)": th[2] / th[3]}
    return {**head, "e(0)": f"{t['e0']:.4g}",
            "overshoot % (ours)": f"{t['overshoot_pct']:.2f}", "overshoot % (thesis)": f"{th[0]:.2f}",
            # settling_time is inf when the error never stays inside the band before the end
            "2 % settling s (ours)": (f"{t['settling_time']:.2f}" if np.isfinite(t["settling_time"])
                                      else f"not settled within the run (t = {t.get('duration', 0.0):.3g} s)"),
            "settling s (thesis)": f"{th[1]:.2f}",
            "MSE (ours)": t["mse"], "MSE (thesis)": th[2], "MAE (ours)": t["mae"], "MAE (thesis)": th[3],
            "MAE after 2 s (ours)": (t["mae_after_2s"] if t.get("mae_after_2s") is not None else
                                     f"not run: the run ends at t = {t.get('duration', 0.0):.3g} s"),
            "MSE/MAE (ours)": t["mse"] / t["mae"], "MSE/MAE (thesis)": th[2] / th[3]}


def _table_4_2(out, done):
    t42 = {(r["group"], r["row"]): r["values"] for r in load_tables()["4.2"].rows}
    rows = [_row_4_2(rd, label, done[pp_key(rd, baseline)], j, t42[(str(j + 1), label)])
            for rd in Q0_READINGS for label, baseline in (("PP-NNMPC", False), ("NNMPC", True)) for j in range(4)]
    pp, ip = done[pp_key("rad")], done[adrc_key("step", "model", "ipopt")]
    rows = [dict({c: None for c in max(rows, key=len)}, **r) for r in rows]  # same columns for infeasible rows
    write_table(rows, list(rows[0]), out / "table_4_2.md", out / "table_4_2.csv",
                title="Table 4.2: PP-NNMPC vs NNMPC from q0 = [-0.53, -0.46, -0.26, -0.5] under each units reading "
                      "(lambda = 2e-6)",
                notes=("Transient of the error e = q_ref - q from its initial value e(0) (in the reading's unit): "
                       "overshoot = largest opposite-sign error / |e(0)|, settling = time to stay within 2 % of "
                       "|e(0)|; MSE / MAE in the reading's unit. MSE / MAE <= max|e| for any error signal, so the "
                       "thesis's MSE / MAE (0.25-0.47) is a lower bound on its peak error in its unit. PP-NNMPC funnel "
                       "eq. 4.10 in the reading's unit; measured samples outside the funnel (rad reading): "
                       f"{pp.get('outside_funnel_samples')}"
                       + (f" (before the run diverged at sample {pp['diverged'][0]})"
                          if pp.get("diverged") and pp["diverged"][0] >= 0 else "")
                       + ". NNMPC-ADRC (model b0) solved by IPOPT, step case: "
                       f"MAE {[fmt(cell(ip, 'mae', j)) for j in range(3)]}."))


def _stability_report(tw, b_model):
    """``symctl check`` of every configuration used: (text with the commands, JSON of the first)."""
    chk = ["check", "--N2", "5", "--Nu", "1", "--Ns", "2", "--lambda", "0.0018", "--w0", *map(str, W0_THESIS),
           "--Ts", str(TS)]
    rep = "$ symctl " + " ".join(chk) + "\n" + symctl_check(chk[1:])
    rep_json = symctl_check(chk[1:] + ["--json"])
    extra = ([] if "skipped" in tw else [["check", "--w0", *map(str, tw["w0"]), "--Ts", str(TS)]]) + [
             ["check", "--N2", "5", "--Nu", "1", "--Ns", "2", "--lambda", "2e-6"],
             ["check", "--b", *map(str, b_model), "--b0", *map(str, B0_THESIS)],
             ["check", "--b", *map(str, b_model), "--b0", *map(str, b_model)]]
    for cmd in extra:
        rep += "\n$ symctl " + " ".join(cmd) + "\n" + symctl_check(cmd[1:])
    return rep, rep_json


def _figures(out, done):
    from symctl.sim import SimResult

    sims = {"NNMPC": SimResult.load(out / done[mpc_key("step")]["sim_file"]),
            "NNMPC-ADRC (model b0)": SimResult.load(out / done[adrc_key("step", "model")]["sim_file"])}
    plot_joint_tracking(sims, [0, 1, 2], out / "circle_step_joints.png", "MICO, circle with a step disturbance")
    _plot_funnel(SimResult.load(out / done[pp_key("rad")]["sim_file"]),
                 SimResult.load(out / done[pp_key("rad", baseline=True)]["sim_file"]), out / "pp_funnel.png")


def _differences(done):
    def row_mae(key, j):
        v = cell(done[key], "mae", j)
        return v if isinstance(v, str) else f"{v:.3g}"

    def n_div(key):
        return sum(d >= 0 for d in done[key]["diverged"])

    th_q1 = thesis_cells("step", "ADRC", 0)[0][0]
    step_model = adrc_key("step", "model")
    return [("Tables 3.6-3.11 magnitude", "simulated arm with assumed actuators and circle vs the thesis's experiments; "
                                          f"step case q1 MAE: AOA-solved NNMPC-ADRC (model b0) {row_mae(step_model, 0)}, "
                                          f"IPOPT-solved {row_mae(adrc_key('step', 'model', 'ipopt'), 0)}, thesis {th_q1:.3g}"),
            ("Tables 3.6-3.11 b0 readings", "; ".join(
                f"{b}: {n_div(adrc_key('step', b))} of {len(done[adrc_key('step', b)]['diverged'])} step runs diverge, "
                f"q1 MAE {row_mae(adrc_key('step', b), 0)}" for b in B0_READINGS)),
            ("Table 3.6 joint-2 bias", f"NNMPC-ADRC (model b0) q2 MAE {row_mae(adrc_key('none', 'model'), 1)} vs NNMPC "
                                       f"{row_mae(mpc_key('none'), 1)}; with the gravity part left to the network "
                                       f"{row_mae(adrc_key('none', 'model', 'no-gravity'), 1)} (adrc_bias_diagnostic.md)"),
            ("Table 3.10", "q2 NNMPC and q3 NNMPC-ADRC share their MSE and RMSE: flagged by the consistency checker"),
            ("Table 4.2", "run under the rad / deg / mixed readings of q0; the deg reading's funnel cannot contain our "
                          "initial error (reported, not run)")]


def _write_report(args, out, done, text, rep, wall_seconds):
    from symctl.study.report import report_header

    header = report_header(f"MICO study ({args.preset})", preset=args.preset,
                           runs=f"{PRESETS[args.preset]['runs']} per stochastic row (the thesis: one experiment per row)",
                           seeds="network data seed 0, training seed 0, AOA seed 0, w0 tuning seed 0",
                           wall_seconds=wall_seconds, reuse=reuse_summary(done), records=done,
                           differences=_differences(done),
                           figures=[] if args.no_figures else ["circle_step_joints.png", "pp_funnel.png"])
    (out / "REPORT.md").write_text(header + text + "\n## symctl check\n\n```text\n" + rep + "```\n")


def _plot_funnel(pp, base, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    eta = THESIS_4_10(pp.t - pp.t[0])
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for j, ax in enumerate(axes):
        ax.fill_between(pp.t, -eta[:, j], eta[:, j], color="0.9", label="funnel eq. 4.10")
        ax.plot(pp.t, pp.error[0, :, j], label="PP-NNMPC")
        ax.plot(base.t, base.error[0, :, j], "--", label="NNMPC")
        ax.set_ylabel(f"e{j + 1} (rad)")
        ax.set_ylim(-1.5 * eta[-1, j] - abs(pp.error[0, 0, j]), 1.5 * eta[-1, j] + abs(pp.error[0, 0, j]))
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    from symctl.study.script import run_script_as_module

    run_script_as_module(__file__)
