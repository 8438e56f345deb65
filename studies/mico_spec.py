"""The MICO study (thesis chapter 3, Tables 3.6 / 3.8 / 3.10, and section 4.2's Table 4.2 errors) as a
study spec.

What is thesis-specific is taken from studies/mico_adrc_pp.py's definitions and written into the
spec as numbers: the circle (eq. 3.5-3.6's closed-form IK, ``ik = "mico"``), the step interval
(the middle half of the run), the b0 readings of the ADRC (thesis b0 with u = tau0 - x3/b0, eq. 3.18
literally, b0 read as inertias, the model's 1 / M_jj; and Algorithm 2 read literally, the ESO's
estimate in the NNMPC's prediction with u(k) applied directly), the funnel of eq. 4.10 and Table 4.2's initial
positions under the rad and mixed units readings.  The spec's rows are the script's NNMPC and
NNMPC-ADRC rows of Tables 3.6-3.11 (MAE / MSE / RMSE per joint q1..q3) and the PP-NNMPC / NNMPC
rows of Table 4.2 (their MAE / MSE / RMSE per joint); what stays in the script: the ESO's own
estimation errors (Tables 3.7 / 3.9 / 3.11), the Kalman observer, the gravity-exclusion and
tuned-w0 variants, the joint-2 bias diagnostic, Table 4.2's transient metrics (overshoot,
settling), its deg reading (whose funnel cannot contain e(0): not a run) and the ``symctl check``
reports.

    python studies/mico_spec.py --preset full > studies/specs/mico_adrc.toml
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import mico_adrc_pp as mico

__all__ = ["spec_dict", "ROWS_3_6", "ROWS_4_2"]

#: the script's record key -> the spec's controller, per Tables 3.6-3.11 row
ROWS_3_6 = {"mpc": "nnmpc", "adrc/thesis": "adrc-thesis", "adrc/thesis-literal": "adrc-thesis-literal",
            "adrc/thesis-inertia": "adrc-thesis-inertia", "adrc/model": "adrc-model"}
#: Table 4.2: (the script's key, the spec's controller) per row
ROWS_4_2 = {"pp": "pp-nnmpc", "pp-baseline": "nnmpc-lambda-2e-6"}
#: Table 4.2's units readings run by the spec (the deg reading is infeasible: script only)
Q0_READINGS = ("rad", "mixed")
METRICS = [f"{m}_q{j}" for m in ("mae", "mse", "rmse") for j in (1, 2, 3)]


def _floats(a) -> list:
    return np.asarray(a, float).tolist()


def _nnmpc(preset, solver="aoa", lam=0.0018, ppf=False) -> dict:
    cfg = mico.PRESETS[preset]
    c = {"kind": "nnmpc", "solver": solver, "mpc": {"N1": 1, "N2": 5, "Nu": 1, "R": lam, "Ns": 2, "nu": 1.0}}
    if solver == "aoa":  # the script's AOA budget (its presets' 40 x 15; the smoke preset's 4 x 3)
        c["budget"] = {"population": cfg["P"], "iterations": cfg["S"], "compiled": cfg["compiled_aoa"]}
    if ppf:
        f = mico.THESIS_4_10
        c["ppf"] = {"eta0": _floats(f.eta0), "eta_inf": _floats(f.eta_inf), "gamma": _floats(f.gamma)}
    return c


def _adrc(inner, b0, inner_output="torque") -> dict:
    return {"kind": "adrc", "inner": inner, "observer": {"w0": _floats(mico.W0_THESIS), "b0": b0,
                                                         "inner_output": inner_output}}


def _controllers(preset) -> dict:
    return {"nnmpc": _nnmpc(preset), "nnmpc-ipopt": _nnmpc(preset, "ipopt"),
            "adrc-thesis": _adrc("nnmpc", _floats(mico.B0_THESIS)),
            "adrc-thesis-literal": _adrc("nnmpc", _floats(mico.B0_THESIS), "torque-literal"),
            "adrc-thesis-inertia": _adrc("nnmpc", _floats(1 / np.asarray(mico.B0_THESIS))),
            "adrc-model": _adrc("nnmpc", "model"), "adrc-model-ipopt": _adrc("nnmpc-ipopt", "model"),
            "pp-nnmpc": _nnmpc(preset, lam=2e-6, ppf=True), "nnmpc-lambda-2e-6": _nnmpc(preset, lam=2e-6),
            # Algorithm 2 read literally (issue 27): u(k) applied directly, the ESO's estimate in the prediction
            "adrc-thesis-prediction": _adrc("nnmpc", _floats(mico.B0_THESIS), "prediction"),
            "adrc-model-prediction": _adrc("nnmpc", "model", "prediction")}


def _references(preset) -> dict:
    dur = mico.PRESETS[preset]["duration"]
    circle = {"kind": "circle", "center": _floats(mico.CENTER), "radius": mico.RADIUS, "duration": dur,
              "turns": max(1.0, dur / 20.0), "timing": "cubic", "joints": [0, 1, 2], "ik": "mico"}
    refs = {"circle": circle}
    for rd in Q0_READINGS:
        refs[f"circle-from-q0-{rd}"] = dict(circle, q0=_floats(mico.q0_reading(rd)[0]))
    return refs


def _scenarios(preset) -> dict:
    T = float(mico.reference(preset).t[-1])  # the script's step interval: the middle half of its reference
    return {"nominal": [], "step": [{"type": "input", "amplitude": 2.0, "kind": "step", "interval": [0.25 * T, 0.75 * T]}],
            "sine": [{"type": "input", "amplitude": 2.0, "kind": "sine", "frequency": 1.0}]}


def _predictor(preset) -> dict:
    runs, duration = mico.PRESETS[preset]["data"]
    return {"data": {"runs": runs, "duration": duration, "seed": 0, "q_low": [-0.6, -1.2, -0.6, -0.6],
                     "q_high": [0.6, 0.2, 1.2, 0.6], "u_amplitude": [2.0, 2.0, 1.0, 0.5], "kp": [20.0, 20.0, 10.0, 5.0],
                     "kd": [4.0, 4.0, 2.0, 1.0]},
            "network": {"n_u": 1, "n_y": 1, "hidden": 5, "per_output": False, "method": "lm",
                        "epochs": mico.PRESETS[preset]["epochs"], "patience": 20, "seed": 0}}


def _tables() -> list:
    rows = list(ROWS_3_6.values())
    tables = [{"name": f"table_{t}", "reference": "circle", "scenario": s,
               "controllers": rows + (["adrc-model-ipopt"] if s == "step" else [])}
              for t, s in (("3_6", "nominal"), ("3_8", "step"), ("3_10", "sine"))]
    tables += [{"name": f"table_{t}-algorithm-2", "reference": "circle", "scenario": s,
                "controllers": ["nnmpc", "adrc-model", "adrc-thesis-prediction", "adrc-model-prediction"]}
               for t, s in (("3_6", "nominal"), ("3_8", "step"), ("3_10", "sine"))]
    tables += [{"name": f"table_4_2_{rd}", "reference": f"circle-from-q0-{rd}", "scenario": "nominal",
                "controllers": list(ROWS_4_2.values())} for rd in Q0_READINGS]
    return tables


def spec_dict(preset: str = "full") -> dict:
    """The study spec of the MICO study at one of studies/mico_adrc_pp.py's presets."""
    return {"name": f"MICO: NNMPC vs NNMPC-ADRC and PP-NNMPC (thesis Tables 3.6-3.11, 4.2; preset {preset})",
            "Ts": mico.TS, "runs": mico.PRESETS[preset]["runs"], "seed": 0, "metrics": METRICS,
            "metric_joints": [0, 1, 2], "robot": {"name": "mico4dof", "armature": _floats(mico.ARMATURE)},
            "references": _references(preset), "scenarios": _scenarios(preset), "predictor": _predictor(preset),
            "controllers": _controllers(preset), "tables": _tables()}


def main(argv=None):
    from symctl.study import Study

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--preset", choices=sorted(mico.PRESETS), default="full")
    args = ap.parse_args(argv)
    header = (f"generated by: python studies/mico_spec.py --preset {args.preset}\n"
              "(the circle, b0 readings, funnel and q0 readings come from studies/mico_adrc_pp.py; do not edit by hand)")
    sys.stdout.write(Study.from_dict(spec_dict(args.preset)).to_toml(header=header))


if __name__ == "__main__":
    from symctl.study.script import run_study_script

    run_study_script(main)
