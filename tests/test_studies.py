"""The study scripts end to end, at their smoke presets (issue 10): golden values, every thesis row
beside ours, no NaN cell, reuse of earlier results, and a SIGKILL midway that resumes to the same
tables.

Each study runs once per test session (a module fixture; the tests of one study share an xdist
group, so ``pytest -n 2 --dist loadgroup`` runs it on one worker).

Golden values: every number of every record in the study's results.jsonl (timing fields
excluded) is compared with tests/golden/studies.json to a relative 1e-6 (the runs are
deterministic on a given machine and library set; the tolerance absorbs libm differences).
After a deliberate change that moves them, regenerate and read the diff::

    SYMCTL_REGENERATE_GOLDEN=1 .venv/bin/python -m pytest tests/test_studies.py -k golden -p no:randomly
    git diff tests/golden/studies.json
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from symctl.study.thesis import load_tables
from helpers import RUNS, STUDIES, golden_values, records, run_study, snapshot, study_output

GOLDEN = Path(__file__).resolve().parent / "golden" / "studies.json"
REGENERATE = os.environ.get("SYMCTL_REGENERATE_GOLDEN") == "1"

#: (thesis table, our CSV, {thesis column: (our thesis column, our column)}) per study: every
#: published row must appear in our table (its value in the thesis column) with our cell beside it.
THESIS_COLUMNS = {
    # (the planar study has the PID and CTC rows of Table 2.6; its NNMPC rows are chapter 2's)
    "planar": [("2.6", "table_2_6.csv", {"MAE": ("MAE (thesis)", "MAE (ours)"), "MSE": ("MSE (thesis)", "MSE (ours)"),
                                         "RMSE": ("RMSE (thesis)", "RMSE (ours)")}, {"PID", "CTC"})],
    "puma": [(t, "table_4_6_4_7.csv", {"RMSE angles": ("RMSE angles (thesis)", "RMSE angles (ours)"),
                                       "RMSE positions": ("RMSE positions (thesis)", "RMSE positions (ours)")})
             for t in ("4.6", "4.7")],
    "chapter2": [("2.2", "table_2_2.csv", {"RMSE q1": ("RMSE q1 (thesis)", "RMSE q1 (ours)"),
                                           "RMSE q2": ("RMSE q2 (thesis)", "RMSE q2 (ours)")}),
                 ("2.6", "table_2_6_2_7.csv", {c: (f"{c} (thesis)", f"{c} (ours)") for c in ("MAE", "MSE", "RMSE")}),
                 ("2.7", "table_2_6_2_7.csv", {"time": ("ms/step (thesis, Table 2.7)", "ms/step (ours)")}),
                 ("2.8", "table_2_8.csv", {**{c: (f"{c} (thesis)", f"{c} (ours)") for c in ("MAE", "MSE", "RMSE")},
                                           "time": ("ms/step (thesis)", "ms/step (ours)")}),
                 ("2.9", "table_2_9.csv", {c: (f"{c} (thesis)", f"{c} (ours)") for c in ("MAE", "MSE", "RMSE")}),
                 ("2.10", "table_2_10.csv", {c: (f"{c} (thesis)", f"{c} (ours)") for c in ("MAE", "MSE", "RMSE")})],
    "mico": [*((t, "tables_3_6_3_11.csv", {c: (f"{c} (thesis)", f"{c} (ours)") for c in ("MAE", "MSE", "RMSE")})
               for t in ("3.6", "3.8", "3.10")),
             *((t, "tables_3_6_3_11.csv", {c: (f"ESO {c} (thesis)", f"ESO {c} (ours)") for c in ("MAE", "RMSE")})
               for t in ("3.7", "3.9", "3.11")),
             ("4.2", "table_4_2.csv", {"overshoot %": ("overshoot % (thesis)", "overshoot % (ours)"),
                                       "settling s": ("settling s (thesis)", "2 % settling s (ours)"),
                                       "MSE": ("MSE (thesis)", "MSE (ours)"), "MAE": ("MAE (thesis)", "MAE (ours)")})],
}
_MMR = {c: (f"{c} (thesis)", f"{c} (ours)") for c in ("MAE", "MSE", "RMSE")}
THESIS_COLUMNS["scara"] = [
    ("2.12", "table_2_12.csv", {"RMSE": ("RMSE (thesis)", "RMSE (ours)"), "R2": ("R2 (thesis)", "R2 (ours)")}),
    ("2.13", "table_2_13.csv", {f"{m} {o}": (f"{m} {o} (thesis)", f"{m} {o} (ours{u})")
                                for o, unit in (("q1", "deg"), ("q2", "deg"), ("z", "mm"))
                                for m, u in (("RMSE", f", {unit}"), ("R2", ""))}),
    ("2.15", "table_2_15.csv", {**_MMR, "time": ("ms/step (thesis)", "ms/step (ours)")}),
    ("2.17", "table_2_17.csv", {**_MMR, "time": ("ms/step (thesis)", "ms/step (ours)")}),
]
EXPLAINED = re.compile(r"^(diverged at sample \d+|\d+ of \d+ runs diverged|infeasible|not run: |not settled within the run)")


def csv_rows(files, name):
    return list(csv.DictReader(files[name].splitlines()))


def _close(a, b, rtol=1e-6, atol=1e-12):
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    return abs(a - b) <= atol + rtol * abs(b)


def _number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


#: Rows whose numbers depend on rounding outside symctl, compared at a looser relative tolerance.
#: MICO's ADRC with IPOPT (step disturbance): IPOPT's MUMPS factorisations run on CasADi's OpenBLAS, and
#: the closed loop amplifies their last-bit differences: the row moved with the BLAS thread count
#: (commit d10722a) and moves between CPUs (an AVX-512 machine's golden against an AVX2 machine: mean
#: error 0.3148 vs 0.3094, x3 compensation 10.96 vs 11.01, 0.5-1.7 %; its no-gravity twin by 2e-6 between
#: two runs on one machine; every row solved by a metaheuristic equal to 1e-6).
ROUNDING_SENSITIVE = {"mico": {"adrc/step/model/ipopt": 5e-2, "adrc/step/model/ipopt/no-gravity": 5e-2}}

STUDY_PARAMS = [pytest.param(n, marks=[pytest.mark.study, pytest.mark.xdist_group(f"study-{n}")]) for n in RUNS]


@pytest.mark.parametrize("name", STUDY_PARAMS)
def test_every_number_equals_the_golden_run(name, tmp_path_factory):
    got = golden_values(study_output(name, tmp_path_factory)["files"])
    if REGENERATE:
        data = json.loads(GOLDEN.read_text()) if GOLDEN.is_file() else {}
        data[name] = got
        GOLDEN.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        pytest.skip(f"regenerated the golden values of {name}")
    want = json.loads(GOLDEN.read_text())[name]
    rtol = ROUNDING_SENSITIVE.get(name, {})
    wrong = [f"{k}.{f}: {got[k].get(f)} != {v}" for k, fields in want.items() if k in got for f, v in fields.items()
             if f not in got[k] or not _close(got[k][f], v, rtol=rtol.get(k, 1e-6))]
    assert sorted(got) == sorted(want)
    assert [f for k in got if k in want for f in got[k] if f not in want[k]] == []
    assert wrong == []


@pytest.mark.parametrize("name", STUDY_PARAMS)
def test_every_thesis_row_has_ours_beside_it(name, tmp_path_factory):
    files = study_output(name, tmp_path_factory)["files"]
    tables = load_tables()
    missing = []
    for tid, fname, cols, *only in THESIS_COLUMNS[name]:
        rows = csv_rows(files, fname)
        for trow in tables[tid].rows:
            if only and trow["row"] not in only[0]:
                continue
            for c, v in zip(tables[tid].columns, trow["values"]):
                if c not in cols or not math.isfinite(v):
                    continue
                th_col, our_col = cols[c]
                beside = [r[our_col] for r in rows if _number(r.get(th_col)) is not None
                          and math.isclose(_number(r[th_col]), v, rel_tol=1e-3)]
                ok = [x for x in beside if (_number(x) is not None and math.isfinite(_number(x))) or EXPLAINED.match(x)]
                if not ok:
                    missing.append(f"{tid} {trow['group']}/{trow['row']} {c} = {v}: ours {beside or 'absent'}")
    assert missing == []


@pytest.mark.parametrize("name", STUDY_PARAMS)
def test_no_table_cell_is_nan_or_empty_without_a_reason(name, tmp_path_factory):
    files = study_output(name, tmp_path_factory)["files"]
    bad = []
    for fname, text in files.items():
        if fname.endswith(".md"):
            for line in text.splitlines():
                if line.startswith("|"):
                    bad += [f"{fname}: {c.strip()}" for c in line.split("|")[1:-1]
                            if c.strip().lower() in ("nan", "inf", "-inf", "") or c.strip() == "None"]
    assert bad == []


@pytest.mark.parametrize("name", STUDY_PARAMS)
def test_every_figure_the_report_names_is_a_png_image(name, tmp_path_factory):
    run = study_output(name, tmp_path_factory)
    names = re.findall(r"^!\[[^\]]*\]\(([^)]+\.png)\)$", run["files"]["REPORT.md"], flags=re.M)
    heads = [(run["out"] / f).read_bytes()[:8] if (run["out"] / f).is_file() else b"" for f in names]
    assert len(names) >= 2
    assert all(h == b"\x89PNG\r\n\x1a\n" for h in heads)


@pytest.mark.study
@pytest.mark.xdist_group("study-chapter2")
def test_chapter2_second_reading_reuses_the_first_and_sits_beside_it(tmp_path_factory):
    first = study_output("chapter2", tmp_path_factory)
    out = first["out"]
    run_study("chapter2_nnmpc.py", ["--out", str(out), "--preset", "smoke", "--only", "2.6", "compare",
                                    "--decomposition", "coupled", "per-joint", "--workers", "0", "--no-figures"])
    files = snapshot(out)
    rows = records(files)
    table = files["table_2_6_2_7.md"]
    before = records(first["files"])
    assert (rows["2.6/sinusoidal/aoa@per-joint"]["decomposition"] == "per-joint",
            rows["compare@per-joint"]["problems"] == 2 * rows["compare"]["problems"],
            "NNMPC-AOA [per-joint]" in table and "NNMPC-AOA [coupled]" in table, "**UNSTABLE**" in table,
            "- preset: `smoke`" in files["REPORT.md"], "17 of 26 jobs reused" in files["REPORT.md"],
            rows["2.6/multi-step/aoa"] == before["2.6/multi-step/aoa"]) == (True,) * 7


@pytest.mark.study
@pytest.mark.xdist_group("study-puma")
def test_puma_wide_bounds_reading_is_reported_beside_the_thesis_bounds(tmp_path_factory):
    files = study_output("puma", tmp_path_factory)["files"]
    t = records(files)["tune/spiral/FCTC@wide-4x2"]
    assert t["bounds"] == "wide"
    assert t["upper"] == [5000, 1000, 1000, 10000, 250]
    assert t["budget"] == [4, 2]
    assert "| wide | 4x2 |" in files["table_4_6_4_7.md"]
    assert "| thesis |" in files["table_4_6_4_7.md"]
    assert "wide bounds:" in files["REPORT.md"]


@pytest.mark.study
@pytest.mark.xdist_group("study-mico")
def test_mico_divergence_is_reported_with_its_sample(tmp_path_factory):
    """A run that diverges is a result: its cells say where, never NaN (the smoke network is tiny)."""
    files = study_output("mico", tmp_path_factory)["files"]
    recs = records(files)
    diverged = {k: r["diverged"] for k, r in recs.items() if any(d >= 0 for d in r.get("diverged", []))}
    text = files["tables_3_6_3_11.md"] + files["table_4_2.md"]
    assert all(f"diverged at sample {d[0]} (" in text for k, d in diverged.items() if not k.startswith("tune"))


# -- interrupted runs --------------------------------------------------------------------------


def _popen(out, **kw):
    # its default pool of 2 workers, the thesis bounds only (12 of the in-process reference run's 24 records)
    script = RUNS["puma"][0]
    return subprocess.Popen([sys.executable, str(STUDIES / script), "--quick", "--bounds", "thesis", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **kw)


def _lines(path):
    return path.read_text().splitlines() if path.is_file() else []


def _group_alive(pgid):
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


@pytest.mark.study
@pytest.mark.xdist_group("study-puma")
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals and process groups")
def test_sigkill_midway_then_resume_equals_an_uninterrupted_run(tmp_path, tmp_path_factory):
    """The PUMA study (thesis bounds) under its process pool, SIGKILLed after 2 of its 12 records,
    then resumed in this process: no orphaned worker, no file written after the kill, every record
    once, and its records and table rows equal to the same rows of the uninterrupted in-process
    run (so they depend neither on the interruption nor on how the jobs were split across
    processes)."""
    first = study_output("puma", tmp_path_factory)
    clean = first["files"]  # the uninterrupted run
    killed = tmp_path / "killed"
    killed.mkdir()
    for f in ("reference_spiral.npz", "reference_square.npz"):  # the IK references are reused (fingerprint-checked)
        for suffix in ("", ".config.json"):
            shutil.copy(first["out"] / (f + suffix), killed / (f + suffix))
    victim = _popen(killed, start_new_session=True)  # its own process group: the pool workers are in it
    t0 = time.time()
    while len(_lines(killed / "results.jsonl")) < 2 and victim.poll() is None and time.time() - t0 < 300:
        time.sleep(0.01)
    assert victim.poll() is None, "the study finished before it could be killed"
    victim.send_signal(signal.SIGKILL)  # the study process only, as `kill -9 <pid>` does
    victim.wait()
    t0 = time.time()
    while _group_alive(victim.pid) and time.time() - t0 < 10:
        time.sleep(0.05)
    orphans = _group_alive(victim.pid)
    files_after_kill = sorted(p.name for p in killed.iterdir())
    time.sleep(0.5)
    files_later = sorted(p.name for p in killed.iterdir())
    n_before = len(_lines(killed / "results.jsonl"))
    # resumed in this process (the pool's start-up was tested by the killed run)
    run_study(RUNS["puma"][0], ["--quick", "--bounds", "thesis", "--out", str(killed), "--workers", "0", "--no-figures"])
    lines = _lines(killed / "results.jsonl")
    keys = [json.loads(x)["key"] for x in lines]  # every line is valid JSON
    resumed = golden_values({"results.jsonl": "\n".join(lines)})
    reference = {k: v for k, v in golden_values(clean).items() if "@" not in k}  # the thesis-bounds records
    rows = list(csv.DictReader((killed / "table_4_6_4_7.csv").read_text().splitlines()))
    ref_rows = [r for r in csv_rows(clean, "table_4_6_4_7.csv") if r["bounds"] == "thesis"]
    assert (orphans, files_after_kill == files_later, 0 < n_before < len(lines), len(keys) == len(set(keys)),
            len(keys), resumed == reference, len(rows), rows == ref_rows, sorted(killed.glob("*.png"))) == \
        (False, True, True, True, 12, True, 6, True, [])  # (resumed with --no-figures)


@pytest.mark.study
@pytest.mark.xdist_group("study-scara")
def test_scara_rerun_reuses_every_job_and_writes_the_same_tables(tmp_path_factory):
    first = study_output("scara", tmp_path_factory)
    out = first["out"]  # (job keys fingerprint the output directory: the same one)
    run_study("scara_nnmpc.py", ["--out", str(out), "--preset", "smoke", "--workers", "0"])
    again = snapshot(out)
    tables = [f for f in first["files"] if f.startswith("table_") and f.endswith(".csv")]
    lines = again["results.jsonl"].splitlines()
    assert len(tables) == 4
    assert [again[f] == first["files"][f] for f in tables] == [True] * 4
    assert len(lines) == len(first["files"]["results.jsonl"].splitlines())
