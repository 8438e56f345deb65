"""MICO networks of Chapters 3 and 4: is Table 4.1's network the one of Table 3.4? (issue 27)

The thesis calls Chapter 4's predictor "the same" 16-5-4 network as Chapter 3's, but R^2 = 1 -
RMSE^2 / var(y) makes Table 4.1 imply a test-output spread RMSE / sqrt(1 - R^2) of 1.3-1.9 rad
per joint against Table 3.4's 0.2-0.4 rad (studies/thesis_consistency.py).  This study trains
the network twice under two readings of the excitation and reports, per reading, the test
outputs' standard deviation (the spread the tables imply) and the h-step RMSE / R^2 at the
tables' horizons beside the published values:

* ``chapter-3``: the MICO study's excitation (studies/mico_adrc_pp.py: set-points in q_low ..
  q_high = [-0.6 .. 0.6, -1.2 .. 0.2, -0.6 .. 1.2, -0.6 .. 0.6] rad);
* ``wide``: a separately trained network on a wider excitation, set-points over +-2.5 rad on every
  joint (a uniform range of +-2.5 rad has a standard deviation of 1.44 rad, Table 4.1's order).

Our data are simulated (Table 3.4's validation data were experimental), so the spreads, not the
RMSEs, are what compares.

    python studies/mico_networks.py --preset quick --out results/mico_networks
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import time
from pathlib import Path

import numpy as np

from symctl.nn import NARXDataset, NARXPredictor, generate_dataset, h_step_metrics, train_predictor
from symctl.study import write_table
from symctl.study.artifacts import cached_artifact
from symctl.fileio import write_text_atomic
from symctl.study.report import report_header
from symctl.study.script import check_out_dir, run_study_script, study_parser
from symctl.study.thesis import check_tables, load_tables

import mico_adrc_pp as mico

#: excitation readings: set-point ranges (rad) and the excitation torques of studies/mico_adrc_pp.py
READINGS = {
    "chapter-3": {"q_low": [-0.6, -1.2, -0.6, -0.6], "q_high": [0.6, 0.2, 1.2, 0.6]},
    "wide": {"q_low": [-2.5, -2.5, -2.5, -2.5], "q_high": [2.5, 2.5, 2.5, 2.5]},
}
EXCITE = {"u_amplitude": [2.0, 2.0, 1.0, 0.5], "kp": [20.0, 20.0, 10.0, 5.0], "kd": [4.0, 4.0, 2.0, 1.0]}
HORIZONS = (1, 2, 3, 4, 5, 7, 10, 15)  # Table 3.4's 1, 2, 4, 7, 10, 15 and Table 4.1's 1, 2, 3, 5, 10
PRESETS = {"smoke": {"data": (3, 20.0), "epochs": 4}, "quick": {"data": (12, 120.0), "epochs": 60},
           "full": {"data": (20, 200.0), "epochs": 150}}


def network(out: Path, preset: str, reading: str) -> tuple[NARXPredictor, NARXDataset]:
    """The reading's 16-5-4 network (n_u = n_y = 1, 5 hidden neurons, LM) and its data, cached."""
    runs, dur = PRESETS[preset]["data"]
    excite = {**READINGS[reading], **EXCITE}
    data_cfg = {"robot": "mico4dof", "armature": mico.ARMATURE, "Ts": mico.TS, "data": [runs, dur], "seed": 0,
                **excite}
    train_cfg = {"data": data_cfg, "n_u": 1, "n_y": 1, "hidden": 5, "per_output": False, "method": "lm",
                 "epochs": PRESETS[preset]["epochs"], "patience": 20, "seed": 0}
    d = out / reading
    d.mkdir(parents=True, exist_ok=True)
    ds = cached_artifact(d / "dataset.npz", data_cfg,
                         lambda: generate_dataset(mico.robot(), mico.TS, dur, runs, seed=0, **excite),
                         NARXDataset.load, NARXDataset.save)

    def train():
        return train_predictor(ds, n_u=1, n_y=1, hidden=5, per_output=False, method="lm",
                               epochs=PRESETS[preset]["epochs"], patience=20, seed=0, progress=True).predictor

    return cached_artifact(d / "predictor.npz", train_cfg, train, NARXPredictor.load, NARXPredictor.save), ds


def _thesis_spread(findings, table: str, h: str, joint: int):
    """The published row's implied spread (R^2 read as rounded): the checker's interval, as text."""
    for f in findings:
        if f.table == table and f.row == h and f.check == "implied output spread" and \
                f.message.startswith(f"RMSE q{joint}:"):
            return f.message.split("R^2 rounded: ")[1].split(";")[0]
    return "—"


def spread_rows(pred, ds, reading: str, findings) -> list[dict]:
    """Per joint: the test outputs' std, and the spread RMSE / sqrt(1 - R^2) at h = 1 and 10."""
    hm = h_step_metrics(pred, ds.test_u, ds.test_y, horizons=HORIZONS)
    std = np.asarray(ds.test_y, float).reshape(-1, ds.test_y.shape[-1]).std(axis=0)
    rows = []
    for j in range(4):
        implied = {h: float(hm[h]["rmse"][j] / np.sqrt(max(1.0 - hm[h]["r2"][j], 1e-300))) for h in (1, 10)}
        rows.append({"reading": reading, "joint": f"q{j + 1}", "std of test outputs (rad)": f"{std[j]:.4g}",
                     "RMSE / sqrt(1 - R^2), h = 10": f"{implied[10]:.4g}",
                     "RMSE h = 1": f"{hm[1]['rmse'][j]:.4g}", "RMSE h = 10": f"{hm[10]['rmse'][j]:.4g}",
                     "R^2 h = 10": f"{hm[10]['r2'][j]:.6f}",
                     "Table 3.4 implied, h = 10": _thesis_spread(findings, "3.4", "10", j + 1) if j < 3 else "—",
                     "Table 4.1 implied, h = 10": _thesis_spread(findings, "4.1", "10", j + 1)})
    return rows


def main(argv=None):
    ap = study_parser(__doc__, "results/mico_networks", PRESETS, cluster=False, workers=False)
    args = ap.parse_args(argv)
    out = check_out_dir(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    findings = check_tables(load_tables())
    rows = []
    for reading in READINGS:
        pred, ds = network(out, args.preset, reading)
        rows += spread_rows(pred, ds, reading, findings)
    write_table(rows, list(rows[0]), out / "network_spreads.md", out / "network_spreads.csv",
                title="Chapter 3 / 4 networks: test-output spread and h-step accuracy per excitation reading",
                notes="Thesis columns: the interval of RMSE / sqrt(1 - R^2) the printed row leaves with R^2 read "
                      "as rounded (studies/thesis_consistency.py); ours from simulated test runs.")
    diffs = [("Tables 3.4 / 4.1", "our test data are simulated runs of each excitation reading (the thesis's "
                                  "Table 3.4 data were experimental); compare the spreads, not the RMSEs"),
             ("Table 4.1", "the thesis names one network for both chapters; its implied spread is several times "
                           "Table 3.4's: the 'wide' reading is a separately trained network that tests that reading")]
    header = report_header(f"MICO networks ({args.preset})", preset=args.preset, runs="no closed loop",
                           seeds="data seed 0, training seed 0", wall_seconds=time.perf_counter() - t0,
                           reuse="datasets and networks cached beside this report (re-trained on a changed "
                                 "configuration)", differences=diffs)
    write_text_atomic(out / "REPORT.md", header + (out / "network_spreads.md").read_text())
    print(f"wrote {out / 'REPORT.md'}")


if __name__ == "__main__":
    raise SystemExit(run_study_script(main, argv=None))
