"""A Monte Carlo run is the same bits whatever batch it is simulated in (issue 14, --chunk-runs):
simulate(first_run=...) with every solver path of the metaheuristic MPC, the per-joint reading,
an ADRC around an MPC, measurement noise and parameter uncertainty; and the chunked job runner
(symctl.study.chunks) merging rows identically for every chunk size and executor."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import CALLS, merge_toy_chunks, random_predictor, robot, toy_row

from symctl.control import PID
from symctl.control.adrc import ADRC
from symctl.mpc.problem import MPCSettings
from symctl.control.nnmpc import NNMPC
from symctl.errors import InputError
from symctl.observe import LinearESO
from symctl.sim import MeasurementNoise, ParameterUncertainty, Scenario, simulate
from symctl.study.chunks import chunk_spans, check_chunk_runs, chunked, merge_chunk_records
from symctl.study.runner import chunks_file, load_results, run_jobs, worker_pool
from symctl.traj import sinusoid


ARM = robot("planar2dof")
PRED = random_predictor()
REF = sinusoid([0.3, 0.2], 0.5, 0.25, 0.01)


def _scenario():
    return Scenario(MeasurementNoise(variance=1e-5), ParameterUncertainty(0.1))


def _mpc(**kw):
    return NNMPC(PRED, kw.pop("settings", None), u_min=-ARM.effort_limits, u_max=ARM.effort_limits, population=4,
                 iterations=3, **kw)


CONTROLLERS = {
    "aoa compiled stream, C solve": lambda: _mpc(solver="aoa"),
    "aoa numpy stream, C solve": lambda: _mpc(solver="aoa", compiled=False),
    "aoa compiled stream, CasADi graph": lambda: _mpc(solver="aoa", cost="numpy"),
    "pso, C solve": lambda: _mpc(solver="pso"),
    "tlbo, C solve": lambda: _mpc(solver="tlbo"),
    "pso, numpy loops": lambda: _mpc(solver="pso", cost="numpy"),
    "tlbo, numpy loops, native cost": lambda: _mpc(solver="tlbo", backend="numpy"),
    "aoa per-joint": lambda: _mpc(solver="aoa", settings=MPCSettings(decomposition="per-joint")),
    "pso per-joint": lambda: _mpc(solver="pso", settings=MPCSettings(decomposition="per-joint")),
    "ADRC around an AOA MPC": lambda: ADRC(_mpc(solver="aoa"), LinearESO([40.0, 40.0], [1.0, 1.0], 0.01),
                                           inner_output="torque"),
    "PID (deterministic)": lambda: PID(2, [40.0, 30.0], [1.0, 1.0], [2.0, 2.0], 0.01),
}


def _q(make, runs, first_run):
    return simulate(ARM, make(), REF, runs=runs, first_run=first_run, scenario=_scenario(), seed=3).q


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_runs_are_the_same_in_one_batch_in_chunks_and_alone(name):
    make = CONTROLLERS[name]
    whole = _q(make, 5, 0)
    chunks = np.concatenate([_q(make, 2, 0), _q(make, 3, 2)])
    alone = _q(make, 1, 3)
    assert np.array_equal(whole, chunks)
    assert np.array_equal(whole[3], alone[0])
    assert bool(np.all(np.isfinite(whole)))


def test_runs_of_a_noisy_batch_differ_from_each_other():
    q = _q(CONTROLLERS["aoa compiled stream, C solve"], 3, 0)
    assert not np.allclose(q[0], q[1]) and not np.allclose(q[1], q[2])


def test_the_result_names_its_first_run():
    res = simulate(ARM, CONTROLLERS["PID (deterministic)"](), REF, runs=2, first_run=7)
    assert res.meta["first_run"] == 7
    assert res.meta["runs"] == 2


@pytest.mark.parametrize("bad", [-1, 1.5, True, "0"])
def test_a_bad_first_run_is_named(bad):
    with pytest.raises(InputError) as raised:
        simulate(ARM, CONTROLLERS["PID (deterministic)"](), REF, runs=2, first_run=bad)
    assert raised.value.field == "first_run"


class _DuckPD:
    """A controller with only reset(runs): no random draws, so it needs no run index."""

    n = 2

    def reset(self, runs):
        self.runs = runs

    def step(self, k, y, dy, reference):
        return 30.0 * (reference.q[k] - y) - 2.0 * dy


def test_a_duck_typed_controller_without_first_run_still_simulates():
    res = simulate(ARM, _DuckPD(), REF, runs=2, first_run=4)
    assert res.q.shape == (2, len(REF), 2) and bool(np.all(np.isfinite(res.q)))


def test_a_solver_bound_to_runs_refuses_a_batch_of_another_size():
    from symctl.mpc.solvers import MetaheuristicSolver
    from symctl.errors import ShapeError

    ctrl = _mpc(solver="pso")
    ctrl.reset(3, first_run=0)
    p = np.zeros((2, ctrl.problem.n_p))
    with pytest.raises(ShapeError) as raised:
        MetaheuristicSolver.solve(ctrl.solver, ctrl.problem, p)
    assert raised.value.field == "rng"
    assert raised.value.value == "RunStreams of 3 runs"


# ------------------------------------------------------------------ the chunked job runner

def plain_job(x):
    return {"x": x}


JOBS = [("row/a", toy_row, {"seed": 1, "runs": 7}), ("row/b", toy_row, {"seed": 2, "runs": 3, "label": "b"}),
        ("plain", plain_job, {"x": 3})]


def _rows(path):
    return {k: {f: v for f, v in r.items() if f not in ("job_hash", "key", "reused", "seconds", "job_seconds")}
            for k, r in load_results(path).items()}


@pytest.mark.parametrize("chunk", [None, 1, 2, 3, 7, 100])
def test_a_row_s_record_is_the_same_for_every_chunk_size(tmp_path, chunk):
    ref = tmp_path / "ref.jsonl"
    run_jobs(JOBS, ref, max_workers=0, progress=False)
    got = tmp_path / "got.jsonl"
    run_jobs(JOBS, got, max_workers=0, progress=False, chunk_runs=chunk)
    assert _rows(got) == _rows(ref)
    assert sorted(load_results(got)) == ["plain", "row/a", "row/b"]


def test_the_chunks_of_a_row_are_recorded_beside_the_results(tmp_path):
    path = tmp_path / "results.jsonl"
    run_jobs(JOBS, path, max_workers=0, progress=False, chunk_runs=3)
    assert sorted(load_results(chunks_file(path))) == ["row/a#runs0-3", "row/a#runs3-6", "row/a#runs6-7",
                                                       "row/b#runs0-3"]


def test_the_merged_record_has_the_total_runs_and_the_run_weighted_timing(tmp_path):
    # chunks of 3, 3 and 1 runs whose "seconds" are 0.1 x their runs: weighted by runs
    path = tmp_path / "results.jsonl"
    rec = run_jobs(JOBS, path, max_workers=0, progress=False, chunk_runs=3)["row/a"]
    assert rec["runs"] == 7
    assert rec["seconds"] == pytest.approx(0.1 * (3 * 3 + 3 * 3 + 1 * 1) / 7)
    assert not ("per_run" in rec)
    assert not ("first_run" in rec)


def test_chunks_on_a_process_pool_merge_to_the_in_process_records(tmp_path):
    ref = tmp_path / "ref.jsonl"
    run_jobs(JOBS, ref, max_workers=0, progress=False)
    with worker_pool(2) as pool:
        run_jobs(JOBS, tmp_path / "pool.jsonl", executor=pool, progress=False, chunk_runs=2)
    assert _rows(tmp_path / "pool.jsonl") == _rows(ref)


def _interrupt(path, keep):
    """Keep the first ``keep`` chunk records (and tear the next one), drop every row record."""
    lines = chunks_file(path).read_text().splitlines()
    chunks_file(path).write_text("".join(x + "\n" for x in lines[:keep]) + (lines[keep][:10] if keep < len(lines) else ""))
    path.write_text("")


def test_an_interrupted_row_resumes_from_its_finished_chunks(tmp_path):
    path = tmp_path / "results.jsonl"
    job = [("row/a", toy_row, {"seed": 1, "runs": 7})]
    run_jobs(job, path, max_workers=0, progress=False, chunk_runs=3)
    _interrupt(path, 2)  # two chunks kept, the third torn
    CALLS.clear()
    again = run_jobs(job, path, max_workers=0, progress=False, chunk_runs=3)
    ref = run_jobs(job, tmp_path / "ref.jsonl", max_workers=0, progress=False)
    strip = lambda r: {k: v for k, v in r.items() if k not in ("reused", "seconds", "job_seconds")}  # noqa: E731
    assert CALLS[:1] == [(1, 6, 1)]
    assert strip(again["row/a"]) == strip(ref["row/a"])
    assert again["row/a"]["reused"] == False
    assert [json.loads(x)["key"] for x in path.read_text().splitlines()] == ["row/a"]


def test_a_row_whose_every_chunk_is_recorded_is_merged_without_running_anything(tmp_path, capsys):
    path = tmp_path / "results.jsonl"
    job = [("row/a", toy_row, {"seed": 1, "runs": 7})]
    first = run_jobs(job, path, max_workers=0, progress=False, chunk_runs=3)
    _interrupt(path, 3)
    CALLS.clear()
    again = run_jobs(job, path, max_workers=2, chunk_runs=3)  # (a pool that is never used)
    out = capsys.readouterr().out
    assert CALLS == []
    assert again["row/a"]["reused"] == True
    assert again["row/a"]["mean"] == first["row/a"]["mean"]
    assert "3 chunks of unfinished rows reused from an earlier run" in out


def test_recompute_recomputes_the_chunks_too(tmp_path):
    path = tmp_path / "results.jsonl"
    job = [("row/a", toy_row, {"seed": 1, "runs": 4})]
    run_jobs(job, path, max_workers=0, progress=False, chunk_runs=2)
    _interrupt(path, 2)
    CALLS.clear()
    run_jobs(job, path, max_workers=0, progress=False, chunk_runs=2, recompute=True)
    assert CALLS == [(1, 0, 2), (1, 2, 2)]


@pytest.mark.parametrize("change", ["kwargs", "context"])
def test_chunks_of_another_configuration_are_never_reused(tmp_path, change):
    path = tmp_path / "results.jsonl"
    run_jobs([("row/a", toy_row, {"seed": 1, "runs": 4})], path, max_workers=0, progress=False, chunk_runs=2,
             context={"c": 1})
    _interrupt(path, 2)
    CALLS.clear()
    kw = {"seed": 2 if change == "kwargs" else 1, "runs": 4}
    rec = run_jobs([("row/a", toy_row, kw)], path, max_workers=0, progress=False, chunk_runs=2,
                   context={"c": 2 if change == "context" else 1})["row/a"]
    ref = run_jobs([("row/a", toy_row, kw)], tmp_path / "ref.jsonl", max_workers=0, progress=False)["row/a"]
    assert (len(CALLS) - 1, rec["mean"] == ref["mean"]) == (2, True)  # (the reference run is one call)


@chunked(merge_toy_chunks)
def toy_row_2(seed, runs, first_run=0, label="a"):
    """Another chunked job with toy_row's arguments (its chunks must never be taken for toy_row's)."""
    rec = toy_row(seed + 100, runs, first_run, label)
    return rec


def test_chunks_of_another_function_under_the_same_key_are_never_reused(tmp_path):
    path = tmp_path / "results.jsonl"
    run_jobs([("row/a", toy_row, {"seed": 1, "runs": 4})], path, max_workers=0, progress=False, chunk_runs=2)
    _interrupt(path, 2)
    want = merge_toy_chunks([toy_row(101, 4)])["mean"]
    CALLS.clear()
    rec = run_jobs([("row/a", toy_row_2, {"seed": 1, "runs": 4})], path, max_workers=0, progress=False,
                   chunk_runs=2)["row/a"]
    assert CALLS == [(101, 0, 2), (101, 2, 2)]
    assert rec["mean"] == want


def runs_but_not_chunked(runs):
    return {"runs": runs}


def test_a_job_that_is_not_chunked_stays_one_task_whatever_its_runs(tmp_path):
    path = tmp_path / "results.jsonl"
    done = run_jobs([("j", runs_but_not_chunked, {"runs": 5})], path, max_workers=0, progress=False, chunk_runs=2)
    assert done["j"]["runs"] == 5
    assert load_results(chunks_file(path)) == {}


def test_no_progress_means_no_output(tmp_path, capsys):
    run_jobs(JOBS, tmp_path / "r.jsonl", max_workers=0, progress=False, chunk_runs=2)
    run_jobs(JOBS, tmp_path / "r.jsonl", max_workers=0, progress=False, chunk_runs=2)
    assert capsys.readouterr() == ("", "")


def test_a_finished_row_is_reused_without_running_a_chunk(tmp_path):
    path = tmp_path / "results.jsonl"
    run_jobs(JOBS, path, max_workers=0, progress=False, chunk_runs=3)
    again = run_jobs(JOBS, path, max_workers=0, progress=False, chunk_runs=2)
    assert {k: r["reused"] for k, r in again.items()} == {"plain": True, "row/a": True, "row/b": True}
    assert len(path.read_text().splitlines()) == 3


@pytest.mark.parametrize("bad", [0, -3, True, 2.5, "10"])
def test_a_bad_chunk_size_is_named_and_nothing_is_written(tmp_path, bad):
    with pytest.raises(InputError) as raised:
        run_jobs(JOBS, tmp_path / "r" / "results.jsonl", max_workers=0, progress=False, chunk_runs=bad)
    assert raised.value.field == "chunk_runs"
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("runs, chunk, spans", [(7, 3, [(0, 3), (3, 6), (6, 7)]), (3, None, [(0, 3)]),
                                                (1, 5, [(0, 1)]), (4, 4, [(0, 4)]), (4, 1, [(0, 1), (1, 2), (2, 3), (3, 4)])])
def test_chunk_spans_cover_the_runs_in_order(runs, chunk, spans):
    assert chunk_spans(runs, chunk) == spans


def test_check_chunk_runs_names_the_option():
    with pytest.raises(InputError) as raised:
        check_chunk_runs(0)
    assert raised.value.field == "--chunk-runs"
    assert raised.value.value == 0


def test_chunks_that_do_not_tile_the_runs_are_refused():
    a = {"first_run": 0, "runs": 2, "per_run": {"x": [1.0, 2.0]}}
    c = {"first_run": 3, "runs": 1, "per_run": {"x": [3.0]}}
    with pytest.raises(InputError) as raised:
        merge_chunk_records([a, c], lambda per: {})
    assert raised.value.field == "chunks"
    assert raised.value.value == [(0, 2), (3, 4)]


def test_a_study_refuses_a_bad_chunk_size_before_writing(tmp_path, capsys):
    import runpy
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "studies" / "chapter2_nnmpc.py"
    argv = sys.argv
    sys.argv = [str(script), "--preset", "smoke", "--out", str(tmp_path / "o"), "--chunk-runs", "0"]
    old_path = list(sys.path)
    sys.path.insert(0, str(script.parent))  # as `python SCRIPT` does
    try:
        with pytest.raises(SystemExit) as exit_info:
            runpy.run_path(str(script), run_name="__main__")
    finally:
        sys.argv, sys.path[:] = argv, old_path
    assert exit_info.value.code == 2
    assert "error: argument --chunk-runs: got 0, expected an integer >= 1" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.study
def test_the_in_process_planar_study_gives_the_same_table_for_every_chunk_size(tmp_path):
    """planar_pid_ctc.py simulates its noisy runs in batches of --chunk-runs in its own process."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "studies"))
    try:
        import planar_pid_ctc
    finally:
        sys.path.pop(0)
    tables = []
    for chunk in (1, 3):
        out = tmp_path / f"c{chunk}"
        planar_pid_ctc.main(["--quick", "--runs", "3", "--noise", "--no-figures", "--out", str(out),
                             "--chunk-runs", str(chunk), "--tune-budget", "4", "2"])
        tables.append((out / "table_2_6.csv").read_text())
    assert tables[0] == tables[1] and "PID" in tables[0]


@pytest.mark.parametrize("results, chunks", [("a/results.jsonl", "a/results.chunks.jsonl"), ("a/r", "a/r.chunks"),
                                             ("x.tar.gz", "x.tar.chunks.gz")])
def test_the_chunk_file_sits_beside_the_results_file(results, chunks):
    from pathlib import Path

    assert chunks_file(results) == Path(chunks)
