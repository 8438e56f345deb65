"""studies/solver_budget.py on the MICO problems (issue 14): the 4-DoF NNMPC problems logged by the
MICO smoke run's undisturbed NNMPC job, solved over a small grid; no closed loop (Table 2.6 is the
2-DoF arm's)."""

from __future__ import annotations

import csv
import json

import pytest

from symctl.errors import InputError

from helpers import solver_budget_module

pytestmark = [pytest.mark.study, pytest.mark.xdist_group("study-mico")]


@pytest.fixture(scope="module")
def mico_sweep(tmp_path_factory):
    from helpers import study_output

    src = study_output("mico", tmp_path_factory)["out"]
    out = tmp_path_factory.mktemp("budget-mico")
    solver_budget_module().main(["--source", str(src), "--source-kind", "mico", "--source-preset", "smoke", "--out", str(out),
                    "--preset", "smoke", "--workers", "0", "--no-figures"])
    return src, out, {r["key"]: r for r in map(json.loads, (out / "results.jsonl").read_text().splitlines())}


def test_the_mico_run_logs_its_undisturbed_nnmpc_problems(mico_sweep):
    src, _, _ = mico_sweep
    rec = [json.loads(x) for x in (src / "results.jsonl").read_text().splitlines() if '"mpc/none"' in x][-1]
    assert rec["problems_file"].startswith("problems_NNMPC_none_") and (src / rec["problems_file"]).is_file()


def test_the_mico_sweep_solves_four_dimensional_problems_on_every_cell(mico_sweep):
    from symctl.optim.native import evaluations

    _, out, recs = mico_sweep
    cells = sorted((r["method"], r["population"], c["iterations"], c["evaluations"])
                   for k, r in recs.items() if k.startswith("cell/") for c in r["rows"])
    fr = [c["within_1pct"] for k, r in recs.items() if k.startswith("cell/") for c in r["rows"]]
    cl = list(csv.DictReader((out / "budget_closed_loop.csv").read_text().splitlines()))
    assert (cells == sorted((m, P, S, evaluations(m, P, S)) for m in ("aoa", "pso", "tlbo") for P in (4, 8)
                            for S in (2, 4)))
    assert all(0.0 <= f <= 1.0 for f in fr)
    assert not any(k.startswith("closed-loop/") for k in recs)
    assert cl[0]["budget"] == "not run"


def test_ipopt_warm_is_at_the_best_known_cost_on_the_mico_problems(mico_sweep):
    _, _, recs = mico_sweep
    assert abs(recs["gradient/coupled/ipopt/warm"]["median_gap"]) <= 1e-6


def test_the_mico_problems_have_no_per_joint_reading(mico_sweep, tmp_path):
    src, _, _ = mico_sweep
    with pytest.raises(InputError, match="^--decomposition"):
        solver_budget_module().main(["--source", str(src), "--source-kind", "mico", "--decomposition", "per-joint",
                        "--out", str(tmp_path / "o"), "--preset", "smoke"])
    assert not (tmp_path / "o").exists()
