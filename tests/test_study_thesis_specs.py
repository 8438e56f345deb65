"""The thesis studies' specs (studies/specs/) give the published numbers of their scripts: each spec,
at the sizes of the script's golden run, against tests/golden/studies.json."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from symctl.study import Study, run

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = json.loads((ROOT / "tests" / "golden" / "studies.json").read_text())
pytestmark = pytest.mark.xdist_group("study-spec")


def _quick_planar() -> Study:
    """studies/specs/planar_pid_ctc.toml at the golden run's sizes (``--quick``: durations x 0.25,
    PSO 6 x 3)."""
    d = Study.from_toml(ROOT / "studies" / "specs" / "planar_pid_ctc.toml").to_dict()
    d["references"]["multi-step"]["durations"] = 0.5
    d["references"]["sinusoidal"]["duration"] = 2.5
    for c in ("pid-pso-multi-step", "pid-pso-sinusoidal"):
        d["controllers"][c]["tune"].update(population=6, iterations=3)
    return Study.from_dict(d)


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    return run(_quick_planar(), tmp_path_factory.mktemp("planar_spec"), workers=0, progress=False, figures=False)


ROWS = [("pid-table-2-5", "multi-step", "PID (Table 2.5 gains)"), ("ctc", "multi-step", "CTC"),
        ("pid-pso-multi-step", "multi-step", "PID (PSO-tuned on our plant)"),
        ("pid-table-2-5", "sinusoidal", "PID (Table 2.5 gains)"), ("ctc", "sinusoidal", "CTC"),
        ("pid-pso-sinusoidal", "sinusoidal", "PID (PSO-tuned on our plant)")]
#: spec metric -> the script's record field
FIELDS = {"mae": "mae", "mse": "mse", "rmse_sum": "rmse", "rmse": "rmse_overall", "saturation": "saturated_fraction"}


@pytest.mark.parametrize("controller, reference, label", ROWS)
def test_planar_spec_rows_equal_the_scripts_golden_numbers(planar, controller, reference, label):
    want = GOLDEN["planar"][f"{reference}/{label}/1/False/6x3"]
    per = planar.records[f"row/{controller}/{reference}/nominal"]["per_run"]
    got = {FIELDS[m]: per[m][0] for m in FIELDS}
    assert got == pytest.approx({f: want[f] for f in FIELDS.values()}, rel=1e-12, abs=0)


@pytest.mark.parametrize("reference", ["multi-step", "sinusoidal"])
def test_planar_spec_tuning_finds_the_scripts_gains(planar, reference):
    want = GOLDEN["planar"][f"tune/{reference}/6x3/True"]
    rec = planar.records[f"tune/pid-pso-{reference}"]
    got = {f"{g}.{j}": rec["gains"][g][j] for g in ("kp", "ki", "kd") for j in (0, 1)}
    assert got == pytest.approx({k: want[k] for k in got}, rel=1e-12)
    assert rec["evaluations"] == want["evaluations"]
    assert rec["cost"] == pytest.approx(want["tuning_rmse"], rel=1e-12)


# -- the PID laws: studies/specs/planar_pid_laws.toml at the planar script's --quick sizes ----------

PID_LAWS = {"parallel": "parallel (ours)", "ideal": "ideal (ISA)", "series": "series",
            "parallel-backward": "parallel, backward-Euler integrator",
            "parallel-measurement": "parallel, derivative of the measurement",
            "parallel-filter": "parallel, derivative filter Tf = Ts", "ideal-backward": "ideal, backward-Euler integrator",
            "series-backward": "series, backward-Euler integrator"}


@pytest.fixture(scope="module")
def pid_laws(tmp_path_factory):
    d = Study.from_toml(ROOT / "studies" / "specs" / "planar_pid_laws.toml").to_dict()
    d["references"]["multi-step"]["durations"] = 0.5
    d["references"]["sinusoidal"]["duration"] = 2.5
    return run(Study.from_dict(d), tmp_path_factory.mktemp("pid_laws"), workers=0, progress=False, figures=False)


@pytest.mark.parametrize("controller", sorted(PID_LAWS))
@pytest.mark.parametrize("reference", ["multi-step", "sinusoidal"])
def test_pid_law_spec_rows_equal_the_scripts_golden_numbers(pid_laws, controller, reference):
    want = GOLDEN["planar"][f"law/{reference}/{PID_LAWS[controller]}/1/False"]
    per = pid_laws.records[f"row/{controller}/{reference}/nominal"]["per_run"]
    got = {"mae": per["mae"][0], "mse": per["mse"][0], "rmse": per["rmse_sum"][0],
           "saturated_fraction": per["saturation"][0]}
    assert got == pytest.approx({k: want[k] for k in got}, rel=1e-12, abs=0)


# -- Chapter 2: studies/specs/chapter2_nnmpc.toml and chapter2_disturbances.toml at the smoke preset

SMOKE = {"data": (4, 10.0), "epochs": 4, "runs": 2, "runs_extra": 1, "ref_scale": 0.05, "pid_budget": (4, 2),
         "mpc_budget": (4, 3)}  # studies/chapter2_nnmpc.py's PRESETS["smoke"] (compiled_aoa False)


def _smoke(name: str, runs: int) -> Study:
    d = Study.from_toml(ROOT / "studies" / "specs" / name).to_dict()
    scale = SMOKE["ref_scale"]
    d["runs"] = runs
    d["references"]["multi-step"]["durations"] = 2 * scale
    d["references"]["sinusoidal"]["duration"] = 10 * scale
    d["predictor"]["data"].update(runs=SMOKE["data"][0], duration=SMOKE["data"][1])
    d["predictor"]["network"]["epochs"] = SMOKE["epochs"]
    for c in d["controllers"].values():
        if "budget" in c:
            c["budget"].update(population=SMOKE["mpc_budget"][0], iterations=SMOKE["mpc_budget"][1])
            if c["solver"] == "aoa":
                c["budget"]["compiled"] = False
        if "tune" in c:
            c["tune"].update(population=SMOKE["pid_budget"][0], iterations=SMOKE["pid_budget"][1])
    for comps in d["scenarios"].values():
        for comp in comps:
            if "interval" in comp:
                comp["interval"] = [v * scale for v in comp["interval"]]
    return Study.from_dict(d)


@pytest.fixture(scope="module")
def chapter2(tmp_path_factory):
    a = run(_smoke("chapter2_nnmpc.toml", SMOKE["runs"]), tmp_path_factory.mktemp("ch2"), workers=0, progress=False,
            figures=False)
    b = run(_smoke("chapter2_disturbances.toml", SMOKE["runs_extra"]), tmp_path_factory.mktemp("ch2d"), workers=0,
            progress=False, figures=False)
    return {**a.records, **{f"dist:{k}": v for k, v in b.records.items()}}


def _fields(per):
    import numpy as np

    rmse = np.asarray(per["rmse_sum"], float)
    return {"mae": float(np.mean(per["mae"])), "mse": float(np.mean(per["mse"])), "rmse": float(rmse.mean()),
            "mae_measured": float(np.mean(per["mae_measured"])), "rmse_std": float(rmse.std()), "runs": len(rmse)}


CH2_ROWS = ([(f"row/nnmpc-{c}/{r}/nominal", f"2.6/{r}/{c}") for r in ("multi-step", "sinusoidal")
             for c in ("aoa", "tlbo", "pso", "ipopt")]
            + [(f"row/pid-table-2-5/{r}/nominal", f"2.6/{r}/PID") for r in ("multi-step", "sinusoidal")]
            + [(f"row/ctc/{r}/nominal", f"2.6/{r}/CTC") for r in ("multi-step", "sinusoidal")]
            + [(f"row/pid-pso-{r}/{r}/nominal", f"2.6/{r}/PID-PSO") for r in ("multi-step", "sinusoidal")]
            + [(f"row/nnmpc-{c}-eps/multi-step/nominal", f"2.8/{c}") for c in ("aoa", "tlbo", "pso", "ipopt")]
            + [(f"dist:row/nnmpc-aoa/{r}/payload-{m}", f"2.9/{r}/{m}") for r in ("multi-step", "sinusoidal")
               for m in ("0.0", "0.15", "0.3", "0.43", "0.567")]
            + [(f"dist:row/nnmpc-aoa/{r}/{tag}-{r}", f"2.10/{r}/{name}") for r in ("multi-step", "sinusoidal")
               for tag, name in (("input-20", "-20% input"), ("input-50", "-50% input"), ("output-50", "+50% output"))]
            + [(f"dist:row/nnmpc-aoa/{r}/noise", f"2.10/{r}/noise") for r in ("multi-step", "sinusoidal")])


@pytest.mark.parametrize("ours, golden", CH2_ROWS, ids=[g for _, g in CH2_ROWS])
def test_chapter2_spec_rows_equal_the_scripts_golden_numbers(chapter2, ours, golden):
    want = GOLDEN["chapter2"][golden]
    got = _fields(chapter2[ours]["per_run"])
    assert got == pytest.approx({k: want[k] for k in got}, rel=1e-9, abs=0)


# -- PUMA 560: studies/specs/puma_fctc.toml at the script's --quick sizes ------------------------------


def _quick_puma() -> Study:
    d = Study.from_toml(ROOT / "studies" / "specs" / "puma_fctc.toml").to_dict()
    d.update(Ts=0.002, runs=2, limits="warn")  # (a 0.2 m side in 0.05 s: beyond joint 1's 8 rad/s)
    d["references"]["spiral"].update(spiral_time=0.1, circle_time=0.1)
    d["references"]["square"]["side_time"] = 0.05
    for c in d["controllers"].values():
        c["tune"].update(population=4, iterations=2)
    return Study.from_dict(d)


@pytest.fixture(scope="module")
def puma(tmp_path_factory):
    return run(_quick_puma(), tmp_path_factory.mktemp("puma_spec"), workers=0, progress=False, figures=False)


PUMA_ROWS = [(f"{c.lower()}-{k}{'' if b == 'thesis' else '-wide'}", k, f"{c}{'' if b == 'thesis' else '@wide-4x2'}")
             for b in ("thesis", "wide") for k in ("spiral", "square") for c in ("PID", "CTC", "FCTC")]
PUMA_GAINS = {"pid": ("kp", "ki", "kd"), "ctc": ("kp", "kv"), "fctc": ("kp", "kv", "ge", "gde", "gu")}


@pytest.mark.parametrize("ours, kind, golden", PUMA_ROWS, ids=[f"{k}/{g}" for _, k, g in PUMA_ROWS])
def test_puma_spec_rows_equal_the_scripts_golden_numbers(puma, ours, kind, golden):
    import numpy as np

    want = GOLDEN["puma"][f"eval/{kind}/{golden}"]
    per = puma.records[f"row/{ours}/{kind}/noise-uncertainty"]["per_run"]
    a, p = np.asarray(per["rmse_sum"]), np.asarray(per["task_rmse_sum"])
    got = {"rmse_angles": a.mean(), "rmse_angles_std": a.std(), "rmse_positions": p.mean(),
           "rmse_positions_std": p.std(), "runs": len(a)}
    assert got == pytest.approx({k: want[k] for k in got}, rel=1e-9, abs=0)


@pytest.mark.parametrize("ours, kind, golden", PUMA_ROWS, ids=[f"{k}/{g}" for _, k, g in PUMA_ROWS])
def test_puma_spec_tuning_finds_the_scripts_gains(puma, ours, kind, golden):
    want = GOLDEN["puma"][f"tune/{kind}/{golden}"]
    g = puma.records[f"tune/{ours}"]["gains"]
    names = PUMA_GAINS[ours.split("-")[0]]
    assert [g[n][0] for n in names] == pytest.approx([want[f"gains.{i}"] for i in range(len(names))], rel=1e-12)


# -- SCARA: studies/scara_spec.py's spec at the script's smoke preset ----------------------------------


def _generator(name: str):
    """A spec generator of studies/ (it reads its study script's definitions, next to it)."""
    import importlib
    import sys

    sys.path.insert(0, str(ROOT / "studies"))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(ROOT / "studies"))


@pytest.fixture(scope="module")
def scara(tmp_path_factory):
    d = dict(_generator("scara_spec").spec_dict("smoke"), limits="warn")  # (the smoke preset moves 6x faster)
    return run(Study.from_dict(d), tmp_path_factory.mktemp("scara_spec"), workers=0, progress=False, figures=False)


SCARA_ROWS = [(f"nnmpc-{s}{'-per-joint' if d == 'per-joint' else ''}{'-pp' if pick else ''}", pick,
               f"{'2.17/published' if pick else '2.15'}/{s}{'@per-joint' if d == 'per-joint' else ''}")
              for pick in (False, True) for d in ("coupled", "per-joint") for s in ("aoa", "tlbo", "pso", "ipopt")]


@pytest.mark.parametrize("ours, pick, golden", SCARA_ROWS, ids=[g for _, _, g in SCARA_ROWS])
def test_scara_spec_rows_equal_the_scripts_golden_numbers(scara, ours, pick, golden):
    import numpy as np

    want = GOLDEN["scara"][golden]
    key = f"row/{ours}/{'pick-and-place/electromagnet' if pick else 'sinusoid/output-disturbance'}"
    per = scara.records[key]["per_run"]
    got = {}
    for side, sfx in (("true", ""), ("measured", "_measured")):
        r = np.asarray(per[f"rmse_sum{sfx}"])
        got.update({f"{side}.mae": np.mean(per[f"mae{sfx}"]), f"{side}.mae_sum": np.mean(per[f"mae_sum{sfx}"]),
                    f"{side}.mse": np.mean(per[f"mse{sfx}"]), f"{side}.rmse": r.mean(), f"{side}.rmse_std": r.std()})
    got["runs"] = len(per["mae"])
    assert got == pytest.approx({k: want[k] for k in got}, rel=1e-9, abs=0)


def test_the_committed_scara_spec_is_what_its_generator_writes():
    spec = _generator("scara_spec").spec_dict("full")
    assert Study.from_toml(ROOT / "studies" / "specs" / "scara_nnmpc.toml") == Study.from_dict(spec)


# -- MICO: studies/mico_spec.py's spec at the script's smoke preset ----------------------------------


@pytest.fixture(scope="module")
def mico(tmp_path_factory):
    d = dict(_generator("mico_spec").spec_dict("smoke"), limits="warn")  # (the 1.2 s circle is beyond joint 3's speed limit)
    return run(Study.from_dict(d), tmp_path_factory.mktemp("mico_spec"), workers=0, progress=False, figures=False)


MICO_ROWS = ([(f"row/{c}/circle/{s}", f"mpc/{sc}" if k == "mpc" else f"adrc/{sc}/{k.split('/')[1]}")
              for sc, s in (("none", "nominal"), ("step", "step"), ("sine", "sine"))
              for k, c in (("mpc", "nnmpc"), ("adrc/thesis", "adrc-thesis"), ("adrc/thesis-literal", "adrc-thesis-literal"),
                           ("adrc/thesis-inertia", "adrc-thesis-inertia"), ("adrc/model", "adrc-model"))]
             + [("row/adrc-model-ipopt/circle/step", "adrc/step/model/ipopt")]
             + [(f"row/{c}/circle-from-q0-{rd}/nominal", k + ("" if rd == "mixed" else f"@q0-{rd}"))
                for rd in ("rad", "mixed") for k, c in (("pp", "pp-nnmpc"), ("pp-baseline", "nnmpc-lambda-2e-6"))])


def _finite_mean(values):
    """The script's mean over runs: diverged (NaN) runs left out, 'nan' when every run diverged."""
    import numpy as np

    v = np.asarray(values, float)
    return float(v[np.isfinite(v)].mean()) if np.isfinite(v).any() else "nan"


@pytest.mark.parametrize("ours, golden", MICO_ROWS, ids=[g for _, g in MICO_ROWS])
def test_mico_spec_rows_equal_the_scripts_golden_numbers(mico, ours, golden):
    want = GOLDEN["mico"][golden]
    rec = mico.records[ours]
    got = {f"{m}.{j}": _finite_mean(rec["per_run"][f"{m}_q{j + 1}"]) for m in ("mae", "mse", "rmse") for j in range(3)}
    got.update({f"diverged.{i}": d for i, d in enumerate(rec["diverged"])}, runs=len(rec["diverged"]))
    assert got == {k: pytest.approx(want[k], rel=1e-12, abs=0) if isinstance(want[k], float) else want[k] for k in got}


def test_the_algorithm_2_row_with_the_model_b0_differs_from_eq_3_18_s_and_stays_finite(mico):
    rec = mico.records["row/adrc-model-prediction/circle/step"]["per_run"]
    other = mico.records["row/adrc-model/circle/step"]["per_run"]
    assert all(x == x for x in rec["mae_q1"])
    assert rec["mae_q1"] != other["mae_q1"]


def test_the_committed_mico_spec_is_what_its_generator_writes():
    spec = _generator("mico_spec").spec_dict("full")
    assert Study.from_toml(ROOT / "studies" / "specs" / "mico_adrc.toml") == Study.from_dict(spec)


# -- what the README and docs/study_specs.md say of the make thesis run, read from its published files


def _wall_times() -> dict:
    import re

    text = (ROOT / "docs" / "studies" / "thesis_wall_time.txt").read_text()
    runs = {m.group(1): float(m.group(2)) for m in re.finditer(r"^  (\w+): ([\d.]+) s$", text, re.M)}
    mm, ss = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\d+):([\d.]+)", text).groups()
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", text).group(1))
    return {"runs": runs, "elapsed": 60 * int(mm) + float(ss), "rss_gb": rss / 1e6}


def test_the_readme_quotes_the_published_thesis_wall_times():
    w = _wall_times()
    r = w["runs"]
    quoted = (f"{w['elapsed']:.0f} s wall", f"{sum(r.values()):.0f} s in the seven runs",
              f"chapter 2 {r['chapter2_nnmpc'] + r['chapter2_disturbances']:.0f} s", f"PUMA {r['puma_fctc']:.0f} s",
              f"SCARA {r['scara_nnmpc']:.0f} s", f"planar {r['planar_pid_ctc']:.0f} s",
              f"MICO spec {r['mico_adrc']:.0f} s", f"MICO {r['mico_adrc_pp']:.0f} s",
              f"RSS {w['rss_gb']:.1f} GB", f"({w['elapsed'] / 60:.0f} min on 2 cores)")
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert [q for q in quoted if q not in readme] == []


def test_the_docs_quote_the_published_spec_vs_script_comparison():
    import re

    lines = (ROOT / "docs" / "studies" / "thesis_specs_vs_scripts.txt").read_text().splitlines()
    n, bad = map(int, re.match(r"(\d+) published numbers compared, (\d+) differ", lines[0]).groups())
    readme = " ".join((ROOT / "README.md").read_text().split())
    specs = " ".join((ROOT / "docs" / "study_specs.md").read_text().split())
    said = f"all {n} cells compared" if bad == 0 else f"{n - bad} of {n} cells"
    assert said in readme
    assert said in specs
    assert len(lines) - 1 == bad


def test_the_docs_state_the_one_difference_and_that_threads_do_not_explain_it():
    lines = (ROOT / "docs" / "studies" / "thesis_specs_vs_scripts.txt").read_text().splitlines()
    rows = [line.split() for line in (ROOT / "docs" / "studies" / "thesis_threads_check.txt").read_text().splitlines()
            if line.startswith(("multi-step ", "sinusoidal "))]
    tlbo = next(r for r in rows if r[:2] == ["multi-step", "tlbo"])
    specs = " ".join((ROOT / "docs" / "study_specs.md").read_text().split())
    differs = [line for line in lines[1:] if "nnmpc-tlbo/multi-step" in line]
    assert len(differs) == 1
    assert f"{float(tlbo[3])!r}" in specs
    assert "refute that cause" in specs


def test_the_readme_quotes_the_published_pid_law_table():
    import re

    text = (ROOT / "docs" / "studies" / "planar_pid_ctc" / "table_2_6_pid_laws.md").read_text()
    lines = [line for line in text.splitlines() if line.startswith("| multi-step |")]
    row = {line.split("|")[2].strip(): [c.strip() for c in line.split("|")[1:-1]] for line in lines}
    rho = {k: re.search(r"rho = ([\d.]+)", v[10]).group(1) for k, v in row.items()}
    readme = " ".join((ROOT / "README.md").read_text().split())
    quoted = (f"spectral radius {rho['parallel (ours)']}", f"ρ = {rho['ideal (ISA)']} / {rho['series']}",
              f"{row['ideal (ISA)'][3]} / {row['series'][3]} against its {row['ideal (ISA)'][4]}")
    unstable = [k for k, v in row.items() if "UNSTABLE" in v[10]]
    assert [q for q in quoted if q not in readme] == []
    assert sorted(unstable) == (sorted(["parallel (ours)", "parallel, backward-Euler integrator", "parallel, derivative of the measurement",
                     "parallel, derivative filter Tf = Ts", "series, backward-Euler integrator"]))


def test_docs_quote_the_published_thesis_gain_puma_run():
    import re

    text = (ROOT / "docs" / "studies" / "spec_puma_thesis_gains" / "tables" / "spiral-noise-uncertainty.md").read_text()
    mean = {line.split("|")[1].strip().split(" ")[0]: float(line.split("|")[2].split("[")[0])
            for line in text.splitlines() if line.startswith("| ") and "(mean [" not in line}
    doc = " ".join((ROOT / "docs" / "studies.md").read_text().split())
    ratio = {c: mean[c] / mean["ctc"] for c in ("pid-parallel", "pid-series", "pid-ideal")}
    claims = re.search(r"the parallel PID is (\d+)x worse than the CTC, the series one (\d+)x, the ideal one "
                       r"\(Ki = kp ki = 1e6\) over (\d+)x", doc).groups()
    assert f"angles is {mean['ctc']} rad" in doc
    assert min(mean, key=mean.get) == "ctc"
    assert int(claims[0]) == round(ratio["pid-parallel"])
    assert int(claims[1]) == round(ratio["pid-series"])
    assert ratio["pid-ideal"] > int(claims[2])
    assert mean["fctc-unit-scalings"] == mean["fctc-no-fuzzy"]


def test_the_readme_quotes_the_later_specs_wall_times():
    import re

    readme = " ".join((ROOT / "README.md").read_text().split())
    for run, spec in (("spec_planar_pid_laws", "planar_pid_laws.toml"), ("spec_puma_thesis_gains", "puma_thesis_gains.toml"),
                      ("spec_chapter2_nnmpc", "chapter2_nnmpc.toml")):
        wall = re.search(r"wall time of this invocation: ([\d.]+) s",
                         (ROOT / "docs" / "studies" / run / "REPORT.md").read_text()).group(1)
        assert re.search(rf"`{re.escape(spec)}` [^`]*?\b{re.escape(wall)} s", readme), (spec, wall)


@pytest.mark.parametrize("path", sorted((ROOT / "studies" / "specs").glob("*.toml")), ids=lambda p: p.name)
def test_every_thesis_spec_is_a_valid_study(path):
    assert Study.from_toml(path).name


@pytest.mark.parametrize("reference", ["multi-step", "sinusoidal"])
def test_docs_state_the_published_equal_evaluation_ordering(reference):
    path = ROOT / "docs" / "studies" / "spec_chapter2_nnmpc" / "tables" / f"table_2_6-equal-evaluations-{reference}.md"
    mean = {line.split("|")[1].strip().split(" ")[0]: float(line.split("|")[2].split("[")[0])
            for line in path.read_text().splitlines() if line.startswith("| ") and "(mean [" not in line}
    doc = " ".join((ROOT / "docs" / "studies.md").read_text().split())
    order = sorted(["nnmpc-tlbo-4x10", "nnmpc-pso", "nnmpc-tlbo-8x5", "nnmpc-aoa"], key=mean.get)
    assert order == ["nnmpc-tlbo-4x10", "nnmpc-pso", "nnmpc-tlbo-8x5", "nnmpc-aoa"]
    assert "TLBO 4 x 10 stays ahead of PSO and AOA" in doc
    assert ("TLBO 8 x 5 falls behind PSO but stays ahead of AOA"
            in doc)


# -- CTC model readings: studies/specs/planar_ctc_models.toml at the planar script's --quick sizes --

@pytest.fixture(scope="module")
def ctc_models(tmp_path_factory):
    d = Study.from_toml(ROOT / "studies" / "specs" / "planar_ctc_models.toml").to_dict()
    d["references"]["multi-step"]["durations"] = 0.5
    d["references"]["sinusoidal"]["duration"] = 2.5
    d["runs"] = 2
    d["tables"] = [t for t in d["tables"] if t["name"] in ("table_2_6-multi-step", "table_2_6-sinusoidal",
                                                          "table_2_9-sinusoidal-0.0")]
    return run(Study.from_dict(d), tmp_path_factory.mktemp("ctc_models"), workers=0, progress=False, figures=False)


@pytest.mark.parametrize("reference", ["multi-step", "sinusoidal"])
def test_the_urdf_model_ctc_row_is_the_planar_script_s_ctc(ctc_models, reference):
    want = GOLDEN["planar"][f"{reference}/CTC/1/False/6x3"]
    per = ctc_models.records[f"row/ctc-urdf/{reference}/nominal"]["per_run"]
    assert (per["mae"][0], per["rmse_sum"][0]) == pytest.approx((want["mae"], want["rmse"]), rel=1e-12)


def test_eq_2_24_without_its_payload_is_the_urdf_model_without_it(ctc_models):
    # with m_L = 0 eq. 2.24's G2 (m2 + mL) g r2 cos(q1 + q2) is right: the two models are one
    a = ctc_models.records["row/ctc-eq-2-24-no-payload/sinusoidal/nominal"]["per_run"]
    b = ctc_models.records["row/ctc-no-payload/sinusoidal/nominal"]["per_run"]
    assert a["mae_sum"][0] == pytest.approx(b["mae_sum"][0], rel=1e-9)


def test_eq_2_24_as_printed_is_a_different_model_from_the_urdf_one(ctc_models):
    a = ctc_models.records["row/ctc-eq-2-24/sinusoidal/nominal"]["per_run"]["mae_sum"][0]
    b = ctc_models.records["row/ctc-urdf/sinusoidal/nominal"]["per_run"]["mae_sum"][0]
    assert a > 10 * b


def test_without_a_plant_payload_the_no_payload_model_is_exact_and_best(ctc_models):
    rows = {c: ctc_models.records[f"row/{c}/sinusoidal/payload-0.0"]["per_run"]["mae_sum"][0]
            for c in ("ctc-urdf", "ctc-eq-2-24", "ctc-no-payload")}
    assert min(rows, key=rows.get) == "ctc-no-payload"


# -- Chapter 4's network: studies/mico_networks.py at its smoke preset --------------------------------

@pytest.fixture(scope="module")
def networks(tmp_path_factory):
    mod = _generator("mico_networks")
    out = tmp_path_factory.mktemp("mico_networks")
    rows = []
    findings = []
    for reading in mod.READINGS:
        pred, ds = mod.network(out, "smoke", reading)
        rows += mod.spread_rows(pred, ds, reading, findings)
        rows[-1]["_ds"] = ds
    return mod, rows


def test_the_reported_spread_is_the_test_outputs_standard_deviation(networks):
    import numpy as np

    _, rows = networks
    ds = rows[3]["_ds"]
    std = np.asarray(ds.test_y, float).reshape(-1, 4).std(axis=0)
    assert [float(r["std of test outputs (rad)"]) for r in rows[:4]] == pytest.approx(std.tolist(), rel=1e-3)


def test_the_wide_excitation_spreads_the_outputs_several_times_wider(networks):
    _, rows = networks
    narrow = [float(r["std of test outputs (rad)"]) for r in rows[:4]]
    wide = [float(r["std of test outputs (rad)"]) for r in rows[4:]]
    assert min(w / n for w, n in zip(wide, narrow)) > 2.0
