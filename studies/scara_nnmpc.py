"""Chapter 2 SCARA study (thesis section 2.5, Tables 2.12-2.17): three per-output networks of the
3-DoF RRP arm driven by DC motors through PWM H-bridges, and NNMPC solved by AOA / TLBO / PSO and
IPOPT on the same problem, on the sinusoid-with-disturbance and the pick-and-place experiments.

    python studies/scara_nnmpc.py --preset quick --out results/scara_quick   # minutes on 2 cores
    python studies/scara_nnmpc.py --preset full  --out results/scara         # thesis data sizes, 20 runs
    python studies/scara_nnmpc.py --preset smoke --out /tmp/scara             # seconds (tests)

The thesis measured a real arm (TMS320F28335 DSP, Ts = 0.02 s); this study simulates
urdf/scara3dof with the drives of symctl.actuators.scara_motors() / scara_drives(): the
controllers command duty cycles in [-1, 1].  Table 2.14: N1 = 1, N2 = 3, Nu = 1, R = 0,
s_max = 5, P_s = 4.  Every assumption (references, heights, speeds, the electromagnet's timing,
the units of the thesis's metrics) is in docs/studies.md.  Every job is appended to
results.jsonl as it finishes; a re-run resumes.
"""

from __future__ import annotations

import os

# One BLAS / OpenMP thread per job (see studies/chapter2_nnmpc.py): tables must not depend on the
# machine's core count.  Set before numpy loads; an explicit setting in the environment wins.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import functools
import time
from pathlib import Path

import numpy as np

import symctl
from symctl.actuators import scara_drives, scara_motors
from symctl.mpc.problem import MPCSettings
from symctl.control.nnmpc import NNMPC, overshoot_bounds
from symctl.errors import InputError
from symctl.metrics import error_stats
from symctl.nn import NARXDataset, NARXPredictor, generate_dataset, h_step_metrics, train_predictor
from symctl.nn.narx import regressor_indices
from symctl.sim import OutputDisturbance, PayloadChange, Scenario, SimResult, simulate
from symctl.study import write_table
from symctl.study.artifacts import cached_artifact
from symctl.study.plots import plot_joint_tracking
from symctl.study.report import report_header
from symctl.study.chunks import chunked, merge_chunk_records, per_run_stats
from symctl.study.cluster import study_runner
from symctl.study.runner import reuse_summary
from symctl.study.thesis import check_tables, load_tables, thesis_row
from symctl.traj import scara_ik, sinusoid, trapezoidal

TS = 0.02  #: thesis section 2.5.3
DEG = np.pi / 180.0
#: thesis units of the three outputs (degrees, degrees, millimetres; docs/studies.md says why)
UNITS = np.array([1.0 / DEG, 1.0 / DEG, 1e3])
UNIT_NAMES = ("deg", "deg", "mm")
L1, L2 = 0.1380, 0.1965  #: Table 2.11, the planar link lengths of eq. (2.27)
#: Table 2.16: weight (kg), initial (x, y), final (x, y) in m
TABLE_2_16 = ((0.3, (0.2, -0.25), (0.2, 0.25)),
              (0.4, (0.2, -0.15), (0.2, -0.15)),
              (1.4, (0.25, -0.1), (0.25, 0.1)))
#: readings of load 2's final position: as printed (equal to its initial position, a pick and a
#: place at the same point), or mirrored in y like loads 1 and 3 (a likely typo of (0.2, 0.15))
LOAD2_READINGS = ("published", "mirrored")
SOLVERS = ("aoa", "tlbo", "pso", "ipopt")
DECOMPOSITIONS = MPCSettings.DECOMPOSITIONS
#: data excitation of the arm (duty cycles): set-points in this range, PD in duty per rad / per m
Q_LOW, Q_HIGH = (-1.4, -1.4, 0.005), (1.4, 1.4, 0.16)
KP, KD = (1.0, 1.0, 30.0), (0.1, 0.1, 1.0)

PRESETS = {
    # data: (runs, duration s) of the excitation, split (0.7, 0.1, 0.2) by run: the full preset's
    # training + validation runs hold 37160 samples and its test runs 9290 (thesis: 37153 / 9288);
    # runs: runs per metaheuristic row (solver seeds); scale: the sinusoid experiment's durations
    # and amplitudes (1 = the thesis's 40 s with the disturbance in [9, 29] s); loads: Table 2.16
    # rows; lift: the electromagnet's travel height above the pick / place height (m); speed: the
    # trapezoidal limits' factor (1 = half the motors' no-load speeds); dwell: hold at every via point
    "smoke": {"data": (4, 10.0), "epochs": 4, "runs": 1, "scale": 0.03, "loads": (0,), "lift": 0.004,
              "speed": 6.0, "dwell": 0.06},
    "quick": {"data": (10, 40.0), "epochs": 60, "runs": 3, "scale": 1.0, "loads": (0, 1, 2), "lift": 0.04,
              "speed": 1.0, "dwell": 1.0},
    "full": {"data": (50, 18.6), "epochs": 100, "runs": 20, "scale": 1.0, "loads": (0, 1, 2), "lift": 0.06,
             "speed": 1.0, "dwell": 1.0},
}
Z_PICK = 0.02  #: ASSUMPTION: height of the electromagnet when it touches a load (m above the base plane)

_TABLES = load_tables()
_FINDINGS = check_tables(_TABLES)
_NAME = {"aoa": "NNMPC-AOA", "tlbo": "NNMPC-TLBO", "pso": "NNMPC-PSO", "ipopt": "NNMPC-IPOPT"}


@functools.cache
def arm():
    """The SCARA, one object per process (its actuated plant is cached on it)."""
    return symctl.load_robot("scara3dof")


def suffix(decomposition):
    return "" if decomposition == "coupled" else f"@{decomposition}"


# ---------------------------------------------------------------- networks (section 2.5.2)
def data_config(preset):
    runs, dur = PRESETS[preset]["data"]
    return {"robot": "scara3dof", "Ts": TS, "runs": runs, "duration": dur, "seed": 0, "q_low": list(Q_LOW),
            "q_high": list(Q_HIGH), "kp": list(KP), "kd": list(KD), "split": [0.7, 0.1, 0.2],
            "setpoint_hold": [1.0, 4.0], "drives": "scara_drives()", "motors": "scara_motors()"}


def predictor(out: Path, preset: str) -> NARXPredictor:
    """Three networks: q1 and q2 on (q1, q2, u1, u2 at k, k-1), 7 neurons; z on (z, u3), 4 neurons."""
    cfg = PRESETS[preset]
    dcfg = data_config(preset)
    q12, z = regressor_indices(3, 1, 1, [0, 1]), regressor_indices(3, 1, 1, [2])
    tcfg = {"data": dcfg, "n_u": 1, "n_y": 1, "hidden": [7, 7, 4], "inputs": [list(q12), list(q12), list(z)],
            "method": "lm", "epochs": cfg["epochs"], "patience": 15, "seed": 0}

    def dataset():
        return generate_dataset(arm(), TS, dcfg["duration"], dcfg["runs"], seed=0, q_low=Q_LOW, q_high=Q_HIGH,
                                kp=KP, kd=KD, split=(0.7, 0.1, 0.2), setpoint_hold=(1.0, 4.0),
                                actuators=scara_motors(), drives=scara_drives())

    def train():
        ds = cached_artifact(out / "dataset.npz", dcfg, dataset, NARXDataset.load, NARXDataset.save)
        return train_predictor(ds, n_u=1, n_y=1, hidden=[7, 7, 4], per_output=True, inputs=[q12, q12, z],
                               method="lm", epochs=cfg["epochs"], patience=15, seed=0, progress=True).predictor

    return cached_artifact(out / "predictor.npz", tcfg, train, NARXPredictor.load, NARXPredictor.save)


def samples(U) -> int:
    """One-step training / test samples of runs U (R, K, n): the regressor needs k-1, the target k+1."""
    return int(U.shape[0] * (U.shape[1] - 2))


# ---------------------------------------------------------------- references (2.5.4, 2.5.5)
def sinusoid_experiment(preset):
    """Reference and disturbance of section 2.5.4.  ASSUMPTION (Figure 2.16 is missing): q1 =
    40 deg sin(2 pi t / 20 s), q2 = 40 deg cos(.), z = 80 mm + 40 mm sin(.), 40 s; the thesis's
    disturbance: -30 deg on q1, q2 and +30 mm on z, added to the measured outputs in [9, 29] s.
    ``scale`` shrinks durations and amplitudes alike (the smoke preset), keeping the speeds."""
    s = PRESETS[preset]["scale"]
    ref = sinusoid([40 * DEG * s, 40 * DEG * s, 0.04 * s], 0.05 / s, 40.0 * s, TS, offset=[0.0, 0.0, 0.08],
                   phase=[0.0, np.pi / 2, 0.0], name="sinusoid")
    dist = OutputDisturbance([-30 * DEG * s, -30 * DEG * s, 0.03 * s], (9.0 * s, 29.0 * s))
    return ref, [dist]


def load_positions(reading):
    """Table 2.16 under one reading of load 2's final position."""
    if reading not in LOAD2_READINGS:
        raise InputError("load-2 reading", reading, f"one of {LOAD2_READINGS}")
    rows = [list(r) for r in TABLE_2_16]
    if reading == "mirrored":
        rows[1][2] = (rows[1][2][0], -rows[1][1][1])
    return [tuple(r) for r in rows]


def joint_point(x, y, z):
    """(q1, q2, z) of an end-effector position by eq. (2.27) (elbow q2 >= 0); IKError when out of reach."""
    q1, q2 = scara_ik(x, y, L1, L2, elbow=1)
    return np.array([float(q1), float(q2), float(z)])


def pick_and_place(preset, reading):
    """Reference and payload of section 2.5.5: for each load, from above its initial position:
    down, grip, up, to above its final position, down, release, up; trapezoidal moves (thesis
    3.3.2a) between the via points with a dwell at each.  The load hangs on the electromagnet from
    the end of the dwell at the pick (when the arm starts lifting) to the arrival at the place.
    Returns (reference, [PayloadChange per load], via points, events)."""
    cfg = PRESETS[preset]
    loads = [load_positions(reading)[i] for i in cfg["loads"]]
    up = Z_PICK + cfg["lift"]
    via, pick_idx, place_idx = [], [], []
    for mass, (xi, yi), (xf, yf) in loads:
        qi, qf = joint_point(xi, yi, up), joint_point(xf, yf, up)
        via.append(qi)
        pick_idx.append(len(via))
        via.append(np.array([qi[0], qi[1], Z_PICK]))
        via.append(qi)
        via.append(qf)
        place_idx.append(len(via))
        via.append(np.array([qf[0], qf[1], Z_PICK]))
        via.append(qf)
    # half the no-load speeds of the drives (1.26 rad/s, 22.7 mm/s), accelerations reached in ~0.6 s
    v_max = cfg["speed"] * np.array([0.63, 0.63, 0.0113])
    a_max = cfg["speed"] * np.array([1.0, 1.0, 0.02])
    ref = trapezoidal(np.array(via), v_max, a_max, TS, dwell=cfg["dwell"], name="pick-and-place")
    arr = ref.meta["arrival"]
    events = []
    comps = []
    for (mass, _, _), a, b in zip(loads, pick_idx, place_idx):
        on, off = arr[a] + cfg["dwell"], arr[b]
        comps.append(PayloadChange(mass, during=[(on, off)]))
        events.append({"mass": mass, "grip": on, "release": off})
    return ref, comps, np.array(via), events


# ---------------------------------------------------------------- closed loop (2.5.3-2.5.5)
def make_controller(solver, pred, decomposition, bounds, eps, seed, budget=(4, 5)):
    s = MPCSettings(N1=1, N2=3, Nu=1, R=0.0, eps=eps, decomposition=decomposition)  # Table 2.14
    kw = {"population": budget[0], "iterations": budget[1], "seed": seed} if solver != "ipopt" else {}
    if solver == "aoa":
        kw["compiled"] = False  # numpy (one code path for the three metaheuristics' timings)
    return NNMPC(pred, s, solver, u_min=-np.ones(3), u_max=np.ones(3), output_bounds=bounds, **kw)


def _run_metrics(e):
    """One run's thesis-unit statistics of its errors e (K, n)."""
    st = error_stats(e)
    return {"mae": st["mae"], "mae_sum": st["mae_joint"].sum(-1), "mse": st["mse"], "rmse": st["rmse_thesis"],
            "mae_joint": st["mae_joint"]}


def per_run_metrics(res: SimResult, which: str) -> dict:
    """Per-run thesis-unit metrics (deg, deg, mm) of the measured (``y``) or true (``q``) outputs."""
    x = res.y if which == "y" else res.q
    return {k: v.tolist() for k, v in per_run_stats(_run_metrics, (res.q_ref[None] - x) * UNITS).items()}


def metrics(res: SimResult, which: str) -> dict:
    """Thesis-unit metrics of run-batched results, averaged over runs (the table's fields)."""
    return summarise_metrics({k: np.asarray(v, float) for k, v in per_run_metrics(res, which).items()})


def summarise_metrics(per) -> dict:
    """The table's metrics, averaged over runs, from per-run arrays (of :func:`per_run_metrics`)."""
    return {"mae": float(per["mae"].mean()), "mae_sum": float(per["mae_sum"].mean()), "mse": float(per["mse"].mean()),
            "rmse": float(per["rmse"].mean()), "mae_joint": per["mae_joint"].mean(0).tolist(),
            "rmse_std": float(per["rmse"].std())}


def _summarise(per):
    out = {w: summarise_metrics({k[len(w) + 1:]: v for k, v in per.items() if k.startswith(w + ":")})
           for w in ("measured", "true")}
    if "bound_excess" in per:
        out["bound_excess"] = float(per["bound_excess"].max())
    return out


def merge_closed_loop(chunks):
    return merge_chunk_records(chunks, _summarise, timing=("ms_per_step_per_run",))


@chunked(merge_closed_loop)
def closed_loop_job(out, preset, experiment, solver, decomposition, runs, reading="published", first_run=0):
    """One table row's runs ``first_run .. first_run + runs - 1``: the experiment under one solver
    and decision-vector reading (per-run statistics, merged by :func:`merge_closed_loop`)."""
    out = Path(out)
    robot = arm()
    pred = predictor(out, preset)
    if experiment == "sinusoid":
        ref, comps = sinusoid_experiment(preset)
        bounds, eps, events = None, 0.0, []
    elif experiment == "pick-and-place":
        ref, comps, _, events = pick_and_place(preset, reading)
        bounds, eps = overshoot_bounds(ref, 5.0, q0=ref.q[0]), 100.0  # 5 % overshoot, eq. (2.11)
    else:
        raise InputError("experiment", experiment, "'sinusoid' or 'pick-and-place'")
    ctrl = make_controller(solver, pred, decomposition, bounds, eps, seed=0)
    res = simulate(robot, ctrl, ref, runs=runs, first_run=first_run, scenario=Scenario(*comps), seed=0, q0=ref.q[0],
                   actuators=scara_motors(), drives=scara_drives())
    per = {f"{w}:{k}": v for w, which in (("measured", "y"), ("true", "q"))
           for k, v in per_run_metrics(res, which).items()}
    rec = {"experiment": experiment, "solver": solver, "decomposition": decomposition, "reading": reading,
           "runs": runs, "first_run": first_run, "per_run": per,
           "ms_per_step_per_run": 1e3 * float(np.nanmean(res.compute_time)) / runs, "events": events}
    if bounds is not None:  # overshoot beyond the 5 % bounds (thesis units), worst over runs and samples
        lo, hi = bounds
        over = np.maximum(res.q - hi[None], lo[None] - res.q) * UNITS
        per["bound_excess"] = [float(np.max(np.where(np.isfinite(o), o, -np.inf))) for o in over]
    if first_run == 0:
        tag = f"{experiment}_{solver}_{decomposition}" + (f"_{reading}" if experiment == "pick-and-place" else "")
        SimResult(res.t, res.q[:1], res.dq[:1], res.y[:1], res.u[:1], res.u_cmd[:1], res.q_ref, res.dq_ref,
                  res.ddq_ref, None, res.compute_time, res.meta).save(out / f"sim_{tag}.npz")
        rec["sim_file"] = f"sim_{tag}.npz"
    return rec


# ---------------------------------------------------------------- tables and figures
def published(table, row, group):
    r = thesis_row(table, group, row, _TABLES, _FINDINGS)
    return r, ("ok" if not r["flag"] else f"**flagged: {r['flag']}**")


def plot_validation(pred, ds, path):
    """Figure 2.15: the test runs' measured outputs against the networks' one-step predictions."""
    from symctl.study.plots import _finish, _plt

    plt = _plt()
    u, y = ds.test_u[0], ds.test_y[0]
    ks = np.arange(2, len(y) - 1)  # as symctl.nn.h_step_metrics (n_u = n_y = 1), h = 1
    yhat = pred.rollout(np.stack([u[ks - 1], u[ks - 2]], -1), np.stack([y[ks], y[ks - 1]], -1), u[ks][:, None])[:, 0]
    t = ks * ds.Ts + ds.Ts
    fig, axes = plt.subplots(3, 2, figsize=(11, 7), squeeze=False)
    for j, name in enumerate(("q1", "q2", "z")):
        axes[j, 0].plot(t, y[ks + 1, j] * UNITS[j], "k-", lw=1.2, label="measured (simulated arm)")
        axes[j, 0].plot(t, yhat[:, j] * UNITS[j], "r--", lw=1, label="network, one step ahead")
        axes[j, 0].set_ylabel(f"{name} ({UNIT_NAMES[j]})")
        axes[j, 1].plot(t, (y[ks + 1, j] - yhat[:, j]) * UNITS[j], lw=1)
        axes[j, 1].set_ylabel(f"error ({UNIT_NAMES[j]})")
        for a in axes[j]:
            a.grid(True, alpha=0.3)
    for a in axes[-1]:
        a.set_xlabel("t (s)")
    return _finish(plt, fig, path, "Figure 2.15: the three networks on test run 0", legend_ax=axes[0, 0])


def key(table, solver, decomposition="coupled", reading=None) -> str:
    """The results.jsonl key of a closed-loop job (the only place it is spelled): Table 2.15's
    '2.15/SOLVER', Table 2.17's '2.17/LOAD2-READING/SOLVER', then the decomposition's suffix."""
    return "/".join([table] + ([reading] if reading is not None else []) + [solver]) + suffix(decomposition)


def parse_args(argv=None):
    from symctl.study.script import check_out_dir, study_parser

    ap = study_parser(__doc__, "results/scara_quick", presets=PRESETS)
    ap.add_argument("--only", nargs="+", choices=["2.15", "2.17"], help="run only these closed-loop tables")
    ap.add_argument("--solvers", nargs="+", choices=SOLVERS, default=list(SOLVERS))
    ap.add_argument("--decomposition", nargs="+", choices=DECOMPOSITIONS, default=list(DECOMPOSITIONS),
                    help="NNMPC decision vector reading(s): 'coupled' (the three duty cycles in one problem, D = 3) "
                         "and/or 'per-joint' (one problem per output, D = N_u = 1, the natural reading with one "
                         "network per output); all given are run and reported side by side")
    ap.add_argument("--load2", nargs="+", choices=LOAD2_READINGS, default=list(LOAD2_READINGS),
                    help="reading(s) of Table 2.16's load 2, whose printed final position equals its initial one")
    args = ap.parse_args(argv)
    check_out_dir(args.out)
    return args


def main(argv=None):
    t_start = time.perf_counter()
    args = parse_args(argv)
    with study_runner(args, ship=("predictor.npz", "predictor.npz.config.json")) as runner:
        return _run(args, runner, t_start)


class _Emitter:
    """Writes the tables that have rows and lists them (and the figures) for the report."""

    def __init__(self, out):
        self.out, self.tables, self.figures = out, [], []

    def __call__(self, name, title, rows, notes=""):
        if rows:
            self.tables.append(f"{name}.md")
            write_table(rows, list(rows[0]), self.out / f"{name}.md", self.out / f"{name}.csv", title=title, notes=notes)


def _prediction_tables(emit, pred, ds):
    """Tables 2.12 (one step) and 2.13 (h steps) beside the thesis's, with the spreads its numbers imply."""
    n_train, n_test = samples(ds.train_u) + samples(ds.val_u), samples(ds.test_u)
    hm = h_step_metrics(pred, ds.test_u, ds.test_y, horizons=(1, 2, 3, 4, 6, 8, 10))
    spread = (ds.test_y.reshape(-1, 3).std(0) * UNITS).tolist()
    rows = []
    for j, net in enumerate(("q1 NN model", "q2 NN model", "z NN model")):
        th, check = published("2.12", net, "one-step")
        rows.append({"network": net, "inputs": "q1, q2, u1, u2 (k, k-1)" if j < 2 else "z, u3 (k, k-1)",
                     "hidden": str(pred.nets[j].W1.shape[0]), "unit": UNIT_NAMES[j], "RMSE (ours)": float(hm[1]["rmse"][j] * UNITS[j]),
                     "RMSE (thesis)": th["RMSE"], "R2 (ours)": f"{hm[1]['r2'][j]:.11f}", "R2 (thesis)": f"{th['R2']:.11f}",
                     "std of the test outputs (ours)": f"{spread[j]:.4g}", "thesis row check": check})
    # the spreads the thesis's own numbers imply (R^2 = 1 - RMSE^2 / var: std = RMSE / sqrt(1 - R^2))
    t12, t13 = _TABLES["2.12"], _TABLES["2.13"]
    implied = [t12.value("one-step", net, "RMSE") / np.sqrt(1 - t12.value("one-step", net, "R2"))
               for net in ("q1 NN model", "q2 NN model", "z NN model")]
    r1, r10, q10 = t13.value("h", "1", "RMSE q1"), t13.value("h", "10", "RMSE q1"), t13.value("h", "10", "R2 q1")
    rounded_h1 = (r1 / np.sqrt(1.5e-4), r1 / np.sqrt(0.5e-4))  # R^2 = 0.9999 rounded: 1 - R^2 in [0.5e-4, 1.5e-4]
    emit("table_2_12", "Table 2.12: one-step-ahead prediction of the three networks (test runs)", rows,
         notes=(f"Samples: {n_train} training + validation, {n_test} test (thesis: 37153 / 9288). "
                "Units: the thesis's RMSE and R^2 imply a test-output spread RMSE / sqrt(1 - R^2) of "
                f"{implied[0]:.1f} / {implied[1]:.1f} for q1 / q2 and {implied[2]:.1f} for z "
                "(studies/thesis_consistency.py --all): possible in degrees and "
                "millimetres, impossible in radians (a joint in [-pi, pi] has a spread below pi), so ours are "
                "converted to deg and mm. Our arm is simulated without measurement noise, friction or backlash, "
                "so ours are smaller than the experiment's."))
    emit("table_2_13", "Table 2.13: h-step-ahead prediction (predictions fed back), test runs",
         [_row_2_13(h, hm) for h in (1, 2, 3, 4, 6, 8, 10)],
         notes=("The thesis's h = 1 row repeats Table 2.12 with R^2 printed as 0.9999: read as rounded, that R^2 "
                f"implies a test-output spread of {rounded_h1[0]:.1f}-{rounded_h1[1]:.1f} (q1), contradicting Table "
                f"2.12's {implied[0]:.1f}; read as truncated (R^2 >= 0.9999) it is consistent, as is h = 10 ({r10}, "
                f"{q10}: spread {r10 / np.sqrt(1 - q10):.1f}). So Table 2.13's R^2 are truncated, and below h = 8 "
                "they carry no information."))


def _row_2_13(h, hm):
    th, check = published("2.13", str(h), "h")
    row = {"h": str(h)}
    for j, name in enumerate(("q1", "q2", "z")):
        row[f"RMSE {name} (ours, {UNIT_NAMES[j]})"] = float(hm[h]["rmse"][j] * UNITS[j])
        row[f"RMSE {name} (thesis)"] = th[f"RMSE {name}"]
        row[f"R2 {name} (ours)"] = f"{hm[h]['r2'][j]:.10f}"
        row[f"R2 {name} (thesis)"] = f"{th[f'R2 {name}']:.4f}"
    row["thesis row check"] = check
    return row


def _jobs(base, cfg, solvers, readings, load2, only):
    jobs = []
    for d in readings:
        for s in solvers:
            runs = 1 if s == "ipopt" else cfg["runs"]  # IPOPT is deterministic
            jobs.append((key("2.15", s, d), closed_loop_job, dict(base, experiment="sinusoid", solver=s,
                                                                  decomposition=d, runs=runs)))
            jobs += [(key("2.17", s, d, r), closed_loop_job,
                      dict(base, experiment="pick-and-place", solver=s, decomposition=d, reading=r, runs=runs))
                     for r in load2]
    return [j for j in jobs if j[0].split("/")[0] in only] if only else jobs


def _run(args, runner, t_start):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = PRESETS[args.preset]
    solvers, readings = list(dict.fromkeys(args.solvers)), list(dict.fromkeys(args.decomposition))
    load2 = list(dict.fromkeys(args.load2)) if 1 in cfg["loads"] else ["published"]  # without load 2 they agree
    pred = predictor(out, args.preset)  # data and training once, before the workers start
    ds = NARXDataset.load(out / "dataset.npz")
    emit = _Emitter(out)
    _prediction_tables(emit, pred, ds)
    if not args.no_figures:
        emit.figures.append(plot_validation(pred, ds, out / "figure_2_15_networks.png").name)
    jobs = _jobs(dict(out=str(out), preset=args.preset), cfg, solvers, readings, load2, args.only)
    done = runner.run_jobs(jobs, out / "results.jsonl", recompute=args.recompute,
                           context={"preset": {k: list(v) if isinstance(v, tuple) else v for k, v in cfg.items()},
                                    "z_pick": Z_PICK})
    keys = [j[0] for j in jobs]
    recs = {t: [done[k] for k in keys if k.startswith(t + "/")] for t in ("2.15", "2.17")}
    label = functools.partial(_label, len(readings) > 1)
    _closed_loop_tables(emit, recs, label)
    if not args.no_figures:
        _tracking_figures(emit, out, recs, label, solvers, readings, load2)
    _write_report(args, emit, done, keys, recs, cfg, readings, load2, solvers, time.perf_counter() - t_start)
    print(reuse_summary(done, keys))
    for f in ("table_2_15.md", "table_2_17.md"):
        if (out / f).is_file():
            print((out / f).read_text())
    print(f"report: {out / 'REPORT.md'}")


def _label(multi, s, d):
    return _NAME[s] + (f" [{d}]" if multi or d != "coupled" else "")


def _row_of(label, e, table, group):
    th, check = published(table, _NAME[e["solver"]], group) if e["solver"] != "ipopt" else ({}, "—")
    m, tq = e["measured"], e["true"]
    return {"controller": label(e["solver"], e["decomposition"]), "runs": str(e["runs"]),
            "MAE (ours)": m["mae"], "MAE sum_j (ours)": m["mae_sum"], "MAE (thesis)": th.get("MAE"),
            "MSE (ours)": m["mse"], "MSE (thesis)": th.get("MSE"), "RMSE (ours)": m["rmse"],
            "RMSE (thesis)": th.get("RMSE"),
            "MAE q1 / q2 / z (ours)": " / ".join(f"{v:.3g}" for v in m["mae_joint"]),
            "MAE true outputs (ours)": tq["mae"], "ms/step (ours)": f"{e['ms_per_step_per_run']:.3f}",
            "ms/step (thesis)": "—" if th.get("time") is None else f"{th['time']:.3f}", "thesis row check": check}


def _closed_loop_tables(emit, recs, label):
    emit("table_2_15", "Table 2.15: sinusoidal references, output disturbance in [9, 29] s (deg, deg, mm)",
         [_row_of(label, e, "2.15", "sinusoidal") for e in recs["2.15"]],
         notes=("Errors of the measured outputs (what the experiment's encoders gave, disturbance included) in "
                "the thesis's units: MAE and MSE are means over the three outputs, MAE sum_j their sum, RMSE = "
                "sqrt(sum_j MSE_j) (the readings under which the thesis's rows are possible, "
                "studies/thesis_consistency.py); 'MAE true outputs' uses the arm's true positions. Mixing degrees "
                "and millimetres in one number is the thesis's convention, kept for comparison. ms/step: controller "
                "wall time per sample and run (numpy solvers on a PC; the thesis's are a DSP's)."))
    rows = [{"load 2 reading": e["reading"], **_row_of(label, e, "2.17", "pick-and-place"),
             "overshoot beyond 5 % (ours)": e.get("bound_excess")} for e in recs["2.17"]]
    emit("table_2_17", "Table 2.17: picking up the loads of Table 2.16, overshoot limited to 5 % (eq. 2.11, eps = 100)",
         rows, notes=("Loads not in the networks (the electromagnet's payload is a timed PayloadChange of the plant). "
                      "'overshoot beyond 5 %': the largest excess of the true outputs over the soft bounds of eq. "
                      "(2.11) (deg / mm; <= 0: never beyond). Load 2 readings: 'published' = Table 2.16 as printed "
                      "(its initial and final positions are equal: the arm lifts it and puts it back); 'mirrored' = "
                      "final (0.2, 0.15), the pattern of loads 1 and 3."))


def _tracking_figures(emit, out, recs, label, solvers, readings, load2):
    for table, exp, fig in (("2.15", "sinusoid", "figure_2_16_sinusoid.png"),
                            ("2.17", "pick-and-place", "figure_2_17_pick_and_place.png")):
        es = [e for e in recs[table] if table == "2.15" or e["reading"] == load2[-1]]
        if not es:
            continue
        sims = {label(e["solver"], e["decomposition"]): SimResult.load(out / e["sim_file"]) for e in es}
        groups = {f"NNMPC, {d}": [label(s, d) for s in solvers] for d in readings}
        plot_joint_tracking(sims, [0, 1, 2], out / fig,
                            f"SCARA, {exp}" + (f" (load 2 {load2[-1]})" if table == "2.17" else "")
                            + " (run 0, measured outputs as in the table)",
                            groups=groups, units=["rad", "rad", "m"], output="y")
        emit.figures.append(fig)


def _ranking(recs, readings, load2) -> dict:
    """{(table, reading): 'A < B < C'} of the solvers by measured MAE."""
    rank = {}
    for d in readings:
        for table in ("2.15", "2.17"):
            es = [e for e in recs[table] if e["decomposition"] == d
                  and e["reading"] == (load2[-1] if table == "2.17" else "published")]
            if es:
                rank[(table, d)] = " < ".join(_NAME[e["solver"]] for e in sorted(es, key=lambda e: e["measured"]["mae"]))
    for table in ("2.15", "2.17"):  # the overall best of a table across the decomposition readings
        es = [e for e in recs.get(table, []) if e["decomposition"] in readings
              and e["reading"] == (load2[-1] if table == "2.17" else "published")]
        if es:
            b = min(es, key=lambda e: e["measured"]["mae"])
            rank[(table, "overall")] = f"best {_NAME[b['solver']]} [{b['decomposition']}] (MAE {b['measured']['mae']:.4g})"
    return rank


def _write_report(args, emit, done, keys, recs, cfg, readings, load2, solvers, wall_seconds):
    diffs = [("Tables 2.12 / 2.13", "simulated arm without measurement noise: our prediction errors are smaller; units "
                                    "deg / mm inferred from the thesis's RMSE and R^2 (table notes)"),
             ("Tables 2.15 / 2.17", "our references, heights and speeds are assumptions (Figures 2.16 / 2.17 are "
                                    "missing); the experiment's friction, backlash and sensor noise are not simulated"),
             ("Table 2.16", "load 2's printed initial and final positions are equal; both readings are run")]
    rank = _ranking(recs, readings, load2)
    if rank:
        diffs.append(("ranking by MAE", "; ".join(f"Table {t}, {d}: {v}" for (t, d), v in rank.items())
                      + " (thesis: AOA < TLBO < PSO in both)"))
    header = report_header(f"SCARA study ({args.preset})", preset=args.preset,
                           runs=f"{cfg['runs']} per metaheuristic row (solver seeds, batched); IPOPT 1 (deterministic); "
                                "thesis: one experiment per row",
                           seeds="data seed 0, training seed 0, solver seed 0 (run r draws from its own "
                                 "streams, keyed by the seed and r, in any chunk)",
                           wall_seconds=wall_seconds, reuse=reuse_summary(done, keys),
                           records={k: done[k] for k in keys if k in done},
                           differences=diffs, figures=emit.figures,
                           options=f"decomposition {', '.join(readings)}; load 2 {', '.join(load2)}; solvers "
                                   f"{', '.join(solvers)}")
    (emit.out / "REPORT.md").write_text(header + "\n".join((emit.out / f).read_text() for f in emit.tables))


if __name__ == "__main__":
    from symctl.study.script import run_script_as_module

    run_script_as_module(__file__)
