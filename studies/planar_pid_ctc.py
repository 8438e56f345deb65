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

    python studies/planar_pid_ctc.py --out results/planar_pid_ctc
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import symctl
from symctl.control import CTC, PID
from symctl.metrics import error_stats
from symctl.sim import MeasurementNoise, Scenario, simulate
from symctl.study import load_results, write_table
from symctl.study.plots import plot_joint_tracking, plot_torques
from symctl.traj import multi_step, sinusoid

TS = 0.01
THESIS = {  # Table 2.6 (MAE, MSE, RMSE)
    ("multi-step", "PID"): (2.415e-1, 2.698e-1, 7.066e-1), ("multi-step", "CTC"): (2.418e-1, 1.749e-1, 5.808e-1),
    ("sinusoidal", "PID"): (1.436e-2, 1.597e-4, 1.731e-2), ("sinusoidal", "CTC"): (8.638e-2, 1.196e-2, 1.467e-1),
}


def references(quick=False):
    scale = 0.25 if quick else 1.0
    ms = multi_step([[0.5, -0.5], [1.0, 0.5], [0.0, 1.0], [0.5, 0.0]], [2 * scale] * 4, TS, name="multi-step")
    sn = sinusoid([0.5, 0.5], 0.2, 10 * scale, TS, phase=[0.0, np.pi / 2], name="sinusoidal")
    return {"multi-step": (ms, np.zeros(2)), "sinusoidal": (sn, None)}


def controllers(robot):
    return {"PID": PID(2, [40, 50], [12, 20], [0.03, 0.01], TS, u_limit=robot.effort_limits),
            "CTC": CTC(robot, 651.4, 59.7)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="results/planar_pid_ctc")
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--noise", action="store_true", help="add section 2.4.4's measurement noise")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    robot = symctl.load_robot("planar2dof")
    scen = (Scenario(MeasurementNoise(mean=8.93e-4, variance=0.0026, clip=0.0873), name="noise")
            if args.noise else Scenario())
    rows, sims = [], {}
    done = load_results(out / "results.jsonl")
    import json

    for rname, (ref, q0) in references(args.quick).items():
        sims[rname] = {}
        for cname, ctrl in controllers(robot).items():
            res = simulate(robot, ctrl, ref, runs=args.runs, scenario=scen, seed=0, q0=q0)
            sims[rname][cname] = res
            key = f"{rname}/{cname}/{args.runs}/{args.noise}"
            if key not in done:
                st = error_stats(res.q_ref[None] - res.q)
                rec = {"key": key, "mae": float(st["mae"].mean()), "mse": float(st["mse"].mean()),
                       "rmse": float(st["rmse_thesis"].mean()), "rmse_overall": float(st["rmse_overall"].mean()),
                       "saturated_fraction": float(np.mean(np.abs(res.u_cmd) >= robot.effort_limits * (1 - 1e-12)))}
                with (out / "results.jsonl").open("a") as fh:
                    fh.write(json.dumps(rec) + "\n")
                done[key] = rec
            rec = done[key]
            th = THESIS[(rname, cname)]
            rows.append({"reference": rname, "controller": cname, "MAE (ours)": rec["mae"], "MAE (thesis)": th[0],
                         "MSE (ours)": rec["mse"], "MSE (thesis)": th[1], "RMSE (ours)": rec["rmse"],
                         "RMSE (thesis)": th[2], "saturated samples": f"{100 * rec['saturated_fraction']:.1f} %"})
        plot_joint_tracking(sims[rname], [0, 1], out / f"{rname}_joints.png", f"2-DoF arm, {rname} (run 0)")
        plot_torques(sims[rname], [0, 1], out / f"{rname}_torques.png", f"2-DoF arm, {rname}: torques")
    write_table(rows, list(rows[0]), out / "table_2_6.md", out / "table_2_6.csv",
                title="2-DoF arm: PID and CTC rows of thesis Table 2.6",
                notes=("RMSE = sqrt(sum_j MSE_j) (thesis convention, docs/metrics.md); errors in rad over all "
                       f"samples; {args.runs} run(s){' with measurement noise' if args.noise else ', nominal'}."))
    print((out / "table_2_6.md").read_text())


if __name__ == "__main__":
    main()
