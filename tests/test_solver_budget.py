"""studies/solver_budget.py (issue 14): the budget sweep on the logged problems of the Chapter 2
smoke run: its bookkeeping against the solver definitions, the nesting of PSO's and TLBO's
iterations (a longer run of the same seed extends the shorter one, so no gap may grow), the
gradient reference points, and named errors for bad grids and sources."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from symctl.errors import InputError
from helpers import solver_budget_module

pytestmark = [pytest.mark.study, pytest.mark.xdist_group("study-chapter2")]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    from helpers import study_output

    src = study_output("chapter2", tmp_path_factory)["out"]
    out = tmp_path_factory.mktemp("budget")
    solver_budget_module().main(["--source", str(src), "--out", str(out), "--preset", "smoke", "--workers", "0",
                    "--iterations", "2", "4", "7", "--no-figures", "--source-preset", "smoke"])
    recs = {r["key"]: r for r in map(json.loads, (out / "results.jsonl").read_text().splitlines())}
    return out, recs


def test_every_cell_counts_the_evaluations_of_its_solver(sweep):
    from symctl.optim.native import evaluations

    _, recs = sweep
    got = sorted((r["method"], r["population"], c["iterations"], c["evaluations"])
                 for k, r in recs.items() if k.startswith("cell/") for c in r["rows"])
    want = sorted((m, P, S, evaluations(m, P, S)) for m in ("aoa", "pso", "tlbo") for P in (4, 8) for S in (2, 4, 7))
    assert got == want


@pytest.mark.parametrize("method", ["pso", "tlbo"])
def test_more_iterations_of_the_same_seed_never_lose_ground(sweep, method):
    """PSO's and TLBO's draws do not depend on s_max: the 7-iteration run extends the 4- and
    2-iteration runs of each seed, so every quantile of the gap is non-increasing."""
    _, recs = sweep
    for P in (4, 8):
        rows = recs[f"cell/coupled/{method}/P{P}"]["rows"]
        q = np.array([r["quantiles"] + [r["p95_gap"]] for r in rows])
        assert np.all(np.diff(q, axis=0) <= 1e-12)


def test_fractions_are_fractions_and_the_grid_table_has_every_cell(sweep):
    out, recs = sweep
    fr = [c[f] for r in recs.values() if "rows" in r and "method" in r for c in r["rows"]
          for f in ("within_1pct", "within_10pct")]
    table = list(csv.DictReader((out / "budget_grid.csv").read_text().splitlines()))
    assert min(fr) >= 0.0
    assert max(fr) <= 1.0
    assert len(table) == 3 * 2 * 3 + 4


def test_ipopt_warm_is_at_the_best_known_cost(sweep):
    """J* includes IPOPT polished from the same warm start: the warm IPOPT gap is ~0."""
    _, recs = sweep
    assert abs(recs["gradient/coupled/ipopt/warm"]["median_gap"]) <= 1e-6


def test_the_smallest_budget_is_the_cheapest_cell_reaching_95_percent():
    sb = solver_budget_module().smallest_budget
    cells = {("aoa", 4): {"rows": [{"iterations": 5, "evaluations": 24, "ms_per_solve": 0.1, "within_1pct": 0.9},
                                   {"iterations": 10, "evaluations": 44, "ms_per_solve": 0.2, "within_1pct": 0.96}]},
             ("aoa", 8): {"rows": [{"iterations": 5, "evaluations": 48, "ms_per_solve": 0.15, "within_1pct": 0.97}]},
             ("pso", 4): {"rows": [{"iterations": 5, "evaluations": 24, "ms_per_solve": 0.1, "within_1pct": 0.5}]}}
    got = sb(cells)
    assert got["aoa"]["by_evaluations"]["evaluations"] == 44
    assert got["aoa"]["by_evaluations"]["population"] == 4
    assert got["aoa"]["by_time"]["ms_per_solve"] == 0.15
    assert got["aoa"]["by_time"]["population"] == 8
    assert got["pso"] == None
    assert got["tlbo"] == None


@pytest.mark.parametrize("argv, field", [(["--populations", "0"], "--populations"),
                                         (["--populations", "1"], "--populations"),
                                         (["--iterations", "-3"], "--iterations"), (["--seeds", "0"], "--seeds")])
def test_bad_grids_are_named_and_nothing_is_written(tmp_path, argv, field, capsys):
    from symctl.study.script import run_study_script

    out = tmp_path / "o"
    src = tmp_path / "src"
    with pytest.raises(SystemExit) as exc:
        run_study_script(solver_budget_module().main, ["--source", str(src), "--out", str(out), "--preset", "smoke", *argv])
    assert exc.value.code == 2
    assert field in capsys.readouterr().err
    assert not out.exists()


def test_a_source_without_logged_problems_is_named(tmp_path):
    with pytest.raises(InputError, match="^--source"):
        solver_budget_module().main(["--source", str(tmp_path), "--out", str(tmp_path / "o"), "--preset", "smoke"])
    assert not (tmp_path / "o").exists()


def test_the_closed_loop_rows_are_run_at_each_methods_budgets(sweep):
    """Table 2.6's sinusoidal row per metaheuristic at the thesis's budget and at the cell closest
    to IPOPT's time (the smoke grid has no 95 % cell), plus the IPOPT row, with finite errors."""
    out, recs = sweep
    cl = {k: r for k, r in recs.items() if k.startswith("closed-loop/")}
    rows = list(csv.DictReader((out / "budget_closed_loop.csv").read_text().splitlines()))
    assert {"aoa", "pso", "tlbo", "ipopt"} == {r["method"] for r in cl.values()}
    assert any(r["population"] == 8 and r["iterations"] == 10 for r in cl.values() if r["method"] == "aoa")
    assert all(np.isfinite(r["mae"]) and r["mae"] > 0 for r in cl.values())
    assert {r["budget"] for r in rows} >= {"thesis (8 x 10)", "IPOPT's time per solve", "—"}
