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
    assert (got, rec["evaluations"], rec["cost"]) == (pytest.approx({k: want[k] for k in got}, rel=1e-12),
                                                      want["evaluations"], pytest.approx(want["tuning_rmse"], rel=1e-12))
