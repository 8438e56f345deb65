"""The thesis specs' full-preset numbers against the scripts' published tables.

``make thesis`` writes ``results/thesis/<spec>/``; the scripts' full runs are published in
``docs/studies/<run>/`` (5 significant digits).  Every cell the two share is compared at the
published precision; the summary goes to ``docs/studies/thesis_specs_vs_scripts.txt``.

    python tools/compare_spec_results.py [--results results/thesis]
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PUBLISHED = ROOT / "docs" / "studies"


def records(results: Path, spec: str) -> dict:
    out = {}
    for line in (results / spec / "results.jsonl").read_text().splitlines():
        rec = json.loads(line)
        out[rec["key"]] = rec
    return out


def md_rows(path: Path) -> list[dict]:
    lines = [line for line in path.read_text().splitlines() if line.startswith("|")]
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    return [dict(zip(head, [c.strip() for c in line.strip("|").split("|")])) for line in lines[2:]]


class Comparison:
    def __init__(self):
        self.n, self.differ = 0, []

    def check(self, tag: str, ours: float, published: str) -> None:
        self.n += 1
        if float(f"{ours:.4e}") != float(published):
            self.differ.append(f"{tag}: spec {ours:.6e} vs published {published}")


def _rows(results, spec, table, names, key, cols, cmp, skip=lambda row: False):
    recs = records(results, spec)
    for row in md_rows(PUBLISHED / table):
        c = names(row)
        if c is None or skip(row):
            continue
        per = recs[key(row, c)]["per_run"]
        for col, metric in cols:
            cmp.check(f"{spec} {key(row, c)} {col}", float(np.mean(per[metric])), row[col])


def compare(results: Path) -> Comparison:
    cmp = Comparison()
    err = (("MAE (ours)", "mae"), ("MSE (ours)", "mse"), ("RMSE (ours)", "rmse_sum"))
    planar = {"PID (Table 2.5 gains)": "pid-table-2-5", "CTC": "ctc", "PID (PSO-tuned on our plant)": "pid-pso-{ref}"}
    ch2 = dict(planar, **{f"NNMPC-{s.upper()} [coupled]": f"nnmpc-{s}" for s in ("aoa", "tlbo", "pso", "ipopt")})
    nominal = lambda row, c: f"row/{c.format(ref=row['reference'])}/{row['reference']}/nominal"  # noqa: E731
    _rows(results, "planar_pid_ctc", "planar_pid_ctc/table_2_6.md", lambda r: planar.get(r["controller"]), nominal,
          err, cmp)
    _rows(results, "chapter2_nnmpc", "chapter2_full/table_2_6_2_7.md", lambda r: ch2.get(r["controller"]), nominal,
          err, cmp)
    _rows(results, "puma_fctc", "puma_fctc/table_4_6_4_7.md", lambda r: r["controller"].lower(),
          lambda r, c: f"row/{c}-{r['trajectory']}/{r['trajectory']}/noise-uncertainty",
          (("RMSE angles (ours)", "rmse_sum"), ("RMSE positions (ours)", "task_rmse_sum")), cmp,
          skip=lambda r: r["bounds"] != "thesis")  # (the published wide rows used another budget)
    scara = (("MAE (ours)", "mae_measured"), ("MAE sum_j (ours)", "mae_sum_measured"), ("MSE (ours)", "mse_measured"),
             ("RMSE (ours)", "rmse_sum_measured"), ("MAE true outputs (ours)", "mae"))
    for table, ref, scen, pp in (("table_2_15", "sinusoid", "output-disturbance", ""),
                                 ("table_2_17", "pick-and-place", "electromagnet", "-pp")):
        def name(row, pp=pp):
            m = re.fullmatch(r"NNMPC-(\w+) \[(coupled|per-joint)\]", row["controller"])
            return None if m is None else (f"nnmpc-{m.group(1).lower()}"
                                           + ("-per-joint" if m.group(2) == "per-joint" else "") + pp)
        _rows(results, "scara_nnmpc", f"scara_full/{table}.md", name, lambda r, c, ref=ref, scen=scen:
              f"row/{c}/{ref}/{scen}", scara, cmp, skip=lambda r: r.get("load 2 reading", "published") != "published")
    _mico(results, cmp)
    return cmp


#: the MICO script's row labels -> the spec's controllers (studies/mico_spec.py)
MICO_3_6 = {"NNMPC": "nnmpc", "NNMPC-ADRC (thesis b0, u = tau0 - x3/b0)": "adrc-thesis",
            "NNMPC-ADRC (thesis b0, eq. 3.18 literal)": "adrc-thesis-literal",
            "NNMPC-ADRC (thesis b0 as inertia, u = tau0 - b0 x3)": "adrc-thesis-inertia",
            "NNMPC-ADRC (model b0)": "adrc-model", "NNMPC-ADRC (model b0, IPOPT)": "adrc-model-ipopt"}
MICO_4_2 = {"PP-NNMPC": "pp-nnmpc", "NNMPC": "nnmpc-lambda-2e-6"}
MICO_READINGS = {"q0, funnel, metrics in rad": "rad", "q0 deg; funnel, metrics rad": "mixed"}


def _is_number(text: str) -> bool:
    return re.fullmatch(r"-?\d\.\d+e[+-]\d+", text) is not None


def _mico(results: Path, cmp: Comparison) -> None:
    """Tables 3.6-3.11 (means over the finite runs, as the script's cells) and Table 4.2 (run 0's
    errors: the script's transient columns) of the MICO spec against the script's full run."""
    recs = records(results, "mico_adrc")
    scen = {"none": "nominal", "step": "step", "sine": "sine"}
    for row in md_rows(PUBLISHED / "mico_full" / "tables_3_6_3_11.md"):
        c = MICO_3_6.get(row["controller"])
        if c is None:
            continue
        per = recs[f"row/{c}/circle/{scen[row['disturbance']]}"]["per_run"]
        for col, m in (("MAE (ours)", "mae"), ("MSE (ours)", "mse"), ("RMSE (ours)", "rmse")):
            if _is_number(row[col]):
                v = np.asarray(per[f"{m}_{row['joint']}"], float)
                cmp.check(f"mico {c} {row['disturbance']} {row['joint']} {col}", float(v[np.isfinite(v)].mean()), row[col])
    for row in md_rows(PUBLISHED / "mico_full" / "table_4_2.md"):
        rd = MICO_READINGS.get(row["reading"])
        if rd is None or int(row["joint"]) > 3:  # (the deg reading is infeasible; q4 is not a metric joint)
            continue
        per = recs[f"row/{MICO_4_2[row['controller']]}/circle-from-q0-{rd}/nominal"]["per_run"]
        for col, m in (("MAE (ours)", "mae"), ("MSE (ours)", "mse")):
            if _is_number(row[col]):
                cmp.check(f"mico {row['controller']} {rd} q{row['joint']} {col} (run 0)",
                          float(per[f"{m}_q{row['joint']}"][0]), row[col])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", default=str(ROOT / "results" / "thesis"), help="the make thesis output directory")
    args = ap.parse_args(argv)
    cmp = compare(Path(args.results))
    text = (f"{cmp.n} published numbers compared, {len(cmp.differ)} differ at 5 significant digits\n"
            + "".join(f"{d}\n" for d in cmp.differ))
    (PUBLISHED / "thesis_specs_vs_scripts.txt").write_text(text)
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
