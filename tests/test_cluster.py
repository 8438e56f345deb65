"""Studies on Dask (symctl.study.cluster, issue 14): a LocalCluster executor, files shipped to
workers that share no filesystem with the client, a worker killed mid-task, an unreachable
scheduler, and a study's records under a cluster equal to the process pool's."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

from symctl.errors import InputError, SchedulerError
from symctl.study.cluster import study_executor
from symctl.study.runner import _safe_name, load_results, run_jobs, run_shipped, worker_pool

import cluster_jobs

distributed = pytest.importorskip("distributed")
dask = pytest.importorskip("dask")
pytestmark = pytest.mark.xdist_group("dask")
#: the tests that start Dask workers or clients (excluded from mutation runs, pyproject [tool.mutmut])
dask_workers = pytest.mark.cluster
TESTS = Path(__file__).resolve().parent
STUDIES = TESTS.parent / "studies"


def _lines(path):
    return [json.loads(x) for x in Path(path).read_text().splitlines()]


def test_run_shipped_runs_in_a_private_directory_and_returns_what_the_job_wrote(tmp_path):
    res = run_shipped(cluster_jobs.read_and_write, {"out": str(tmp_path), "name": "a.txt", "value": 3}, "out",
                      {"input.txt": b"in"})
    ran = Path(res["record"]["ran_in"])
    assert ran != tmp_path
    assert not ran.exists()
    assert res["files"] == {"a.txt": b"in:3", "sub/a.txt.log": b"log"}
    assert list(tmp_path.iterdir()) == []


def test_shipped_inputs_may_lie_several_directories_deep(tmp_path):
    res = run_shipped(cluster_jobs.read_nested, {"out": str(tmp_path)}, "out", {"a/b/input.txt": b"deep"})
    assert res["record"] == {"text": "deep"}
    assert res["files"] == {}


def test_a_job_that_removes_its_own_directory_still_returns_its_record(tmp_path):
    res = run_shipped(cluster_jobs.remove_own_directory, {"out": str(tmp_path)}, "out", {"x.txt": b"1"})
    assert res["record"] == {"value": 1}
    assert res["files"] == {}


@pytest.mark.parametrize("name", ["../x", "/etc/passwd", "", ".", "a/../../b"])
def test_shipped_file_names_never_leave_the_results_directory(name):
    with pytest.raises(InputError) as raised:
        _safe_name(name)
    assert raised.value.field == "shipped file name"


def test_shipping_through_a_process_pool_writes_the_files_on_the_client(tmp_path):
    (tmp_path / "input.txt").write_text("hello")
    jobs = [(f"j{i}", cluster_jobs.read_and_write, {"out": str(tmp_path), "name": f"f{i}.txt", "value": i})
            for i in range(3)]
    with worker_pool(2) as pool:
        done = run_jobs(jobs, tmp_path / "results.jsonl", executor=pool, ship=["input.txt"], progress=False)
    assert [(tmp_path / f"f{i}.txt").read_text() for i in range(3)] == ["hello:0", "hello:1", "hello:2"]
    assert (tmp_path / "sub" / "f2.txt.log").read_text() == "log"
    assert sorted(done) == ["j0", "j1", "j2"]
    assert len(_lines(tmp_path / "results.jsonl")) == 3
    assert {done[k]["ran_in"] == str(tmp_path) for k in done} == {False}


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """Two worker processes whose SYMCTL_CACHE and working directory differ from the client's and
    which find the study scripts on their path, as a checkout's workers would."""
    cache = tmp_path_factory.mktemp("worker-cache")
    elsewhere = tmp_path_factory.mktemp("worker-cwd")
    env = {"SYMCTL_CACHE": str(cache)}
    # spawned workers start with this process's sys.path (a worker on another machine: PYTHONPATH)
    sys.path.insert(0, str(STUDIES))
    scratch = str(tmp_path_factory.mktemp("scratch"))
    with dask.config.set({"temporary-directory": scratch}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                     env=env, local_directory=scratch) as lc, distributed.Client(lc, set_as_default=False) as client:
        client.run(os.chdir, str(elsewhere))
        yield {"address": lc.scheduler_address, "cache": cache, "cwd": elsewhere}
    sys.path.remove(str(STUDIES))


@dask_workers
def test_jobs_on_the_cluster_run_with_the_workers_own_cache_and_directory(cluster, tmp_path):
    (tmp_path / "input.txt").write_text("x")
    jobs = [(f"j{i}", cluster_jobs.read_and_write, {"out": str(tmp_path), "name": f"f{i}.txt", "value": i})
            for i in range(4)]
    with study_executor(cluster["address"], timeout=20, announce=None) as (ex, remote):
        done = run_jobs(jobs, tmp_path / "results.jsonl", executor=ex, ship=["input.txt"], progress=False)
    assert remote == True
    assert {done[k]["cache"] for k in done} == {str(cluster["cache"])}
    assert {done[k]["cwd"] for k in done} == {str(cluster["cwd"])}
    assert sorted(p.name for p in tmp_path.glob("f*.txt")) == ["f0.txt", "f1.txt", "f2.txt", "f3.txt"]


@dask_workers
def test_a_worker_killed_mid_task_is_replaced_and_nothing_is_written_twice(tmp_path):
    marker = tmp_path / "marker"
    jobs = [("dies", cluster_jobs.die_once, {"out": str(tmp_path), "marker": str(marker), "value": 1}),
            *((f"ok{i}", cluster_jobs.die_once, {"out": str(tmp_path), "marker": str(tmp_path), "value": i})
              for i in range(3))]
    with study_executor("local", workers=2, timeout=30, announce=None) as (ex, _):
        done = run_jobs(jobs, tmp_path / "results.jsonl", executor=ex, progress=False)
    lines = _lines(tmp_path / "results.jsonl")
    assert marker.read_text() == "killed"
    assert sorted(r["key"] for r in lines) == ["dies", "ok0", "ok1", "ok2"]
    assert done["dies"]["value"] == 1


@dask_workers
def test_an_unreachable_scheduler_is_a_named_error_and_nothing_is_written(tmp_path):
    out = tmp_path / "study"
    sys.path.insert(0, str(STUDIES))
    try:
        import chapter2_nnmpc
    finally:
        sys.path.remove(str(STUDIES))
    with pytest.raises(SchedulerError) as raised:
        chapter2_nnmpc.main(["--preset", "smoke", "--out", str(out), "--scheduler", "tcp://127.0.0.1:9",
                             "--scheduler-timeout", "1"])
    assert raised.value.field == "--scheduler"
    assert raised.value.value == "tcp://127.0.0.1:9"
    assert not out.exists()


@pytest.mark.parametrize("scheduler, workers, field", [("", 2, "--scheduler"), ("host:8786", 2, "--scheduler"),
                                                       ("local", 0, "--workers"), ("local", True, "--workers")])
def test_bad_scheduler_choices_are_named(scheduler, workers, field):
    with pytest.raises(SchedulerError, match=f"^{field}"):
        with study_executor(scheduler, workers, timeout=1, announce=None):
            pass


def test_a_bad_timeout_is_named():
    with pytest.raises(SchedulerError) as raised:
        with study_executor("local", 1, timeout=0, announce=None):
            pass
    assert raised.value.field == "--scheduler-timeout"
    assert raised.value.value == 0


#: the tables' columns that are measured times (they differ between any two runs)
TIMING_COLUMNS = ("ms/step (ours)", "ms per solve")


def _tables(files):
    """Every CSV table of a study's output, timing columns left out."""
    import csv

    return {name: [{k: v for k, v in row.items() if k not in TIMING_COLUMNS}
                   for row in csv.DictReader(text.splitlines())]
            for name, text in files.items() if name.endswith(".csv")}


@dask_workers
def test_a_study_on_the_cluster_in_chunks_gives_the_in_process_records_and_tables_exactly(cluster,
                                                                                             tmp_path_factory):
    """The Chapter 2 smoke preset with its jobs on two Dask workers (own cache, own working
    directory, the predictor sent as bytes, the logged problems and simulations sent back), each
    2-run row split into tasks of one run, against the same preset on the process pool with one
    task per row: every number of every record and every table cell equal, timing excluded."""
    from helpers import golden_values, records, run_study, snapshot, study_output

    here = study_output("chapter2", tmp_path_factory)["files"]
    out = tmp_path_factory.mktemp("chapter2-dask")
    run_study("chapter2_nnmpc.py", ["--out", str(out), "--preset", "smoke", "--scheduler", cluster["address"],
                                    "--no-figures", "--chunk-runs", "1"])
    there = snapshot(out)
    files = sorted(p.name for p in out.iterdir() if p.name.startswith(("sim_", "problems_")))
    listed = sorted({r[f] for r in records(there).values() for f in ("sim_file", "problems_file") if f in r})
    split = [k for k in load_results(out / "results.chunks.jsonl") if k.startswith("2.6/multi-step/aoa#")]
    tables = _tables(there)
    assert (golden_values(there) == golden_values(here), tables == _tables(here), len(tables) >= 5, files == listed,
            sorted(split), any(cluster["cache"].iterdir())) == \
        (True, True, True, True, ["2.6/multi-step/aoa#runs0-1", "2.6/multi-step/aoa#runs1-2"], True)


def _unimportable_job(module_name):
    """A job function whose module exists only in this process (no worker can import it)."""
    import types

    mod = types.ModuleType(module_name)
    exec("def job(out):\n    return {}", mod.__dict__)
    return mod.job


@dask_workers
def test_a_job_module_the_workers_cannot_import_is_a_named_error_not_a_hang(tmp_path):
    """(A worker that cannot unpickle a task drops it silently: the client would wait forever.)"""
    from symctl.study.cluster import check_workers_import

    job = _unimportable_job("symctl_no_such_study")
    with study_executor("local", workers=1, timeout=30, announce=None) as (ex, _):
        with pytest.raises(SchedulerError) as raised:
            check_workers_import(ex, [job])
        assert raised.value.field == "job function module"
        assert raised.value.value == "symctl_no_such_study"


@dask_workers
def test_run_jobs_on_a_dask_executor_refuses_a_job_module_the_workers_cannot_import(tmp_path):
    """The check runs inside run_jobs, whoever built the executor."""
    job = _unimportable_job("symctl_no_such_study_2")
    with study_executor("local", workers=1, timeout=30, announce=None) as (ex, _):
        with pytest.raises(SchedulerError) as raised:
            run_jobs([("j", job, {"out": str(tmp_path)})], tmp_path / "results.jsonl", executor=ex, progress=False)
        assert raised.value.field == "job function module"
        assert raised.value.value == "symctl_no_such_study_2"
    assert not (tmp_path / "results.jsonl").read_text()


@pytest.mark.study
def test_a_study_on_the_process_pool_in_chunks_gives_the_in_process_records_and_tables(tmp_path_factory):
    """The same preset on the local process pool (two workers), rows in one-run tasks: the
    in-process run's numbers and table cells exactly (timing excluded)."""
    from helpers import golden_values, run_study, snapshot, study_output

    here = study_output("chapter2", tmp_path_factory)["files"]
    out = tmp_path_factory.mktemp("chapter2-pool")
    run_study("chapter2_nnmpc.py", ["--out", str(out), "--preset", "smoke", "--workers", "2", "--no-figures",
                                    "--chunk-runs", "1"])
    there = snapshot(out)
    assert golden_values(there) == golden_values(here)
    assert _tables(there) == _tables(here)


@dask_workers
def test_a_spec_study_on_the_cluster_gives_the_in_process_records(cluster, tmp_path):
    """symctl.study.run on a scheduler: the predictor travels to the workers as bytes, run 0's
    trajectories come back, and every record equals the in-process run's for any chunk size."""
    from helpers import PLANAR

    from symctl.study import Study, run

    d = dict(PLANAR, controllers={**PLANAR["controllers"], "ip": {"kind": "nnmpc", "solver": "ipopt"}},
             predictor={"data": {"runs": 3, "duration": 2.0}, "network": {"hidden": 3, "epochs": 2}})
    s = Study.from_dict(d)
    a = run(s, tmp_path / "a", workers=0, progress=False, figures=False)
    b = run(s, tmp_path / "b", scheduler=cluster["address"], progress=False, figures=False, chunk_runs=2,
            scheduler_timeout=20)
    sims = sorted(p.name for p in (tmp_path / "b" / "sims").glob("*.npz"))
    assert [k for k in a.records if a.records[k]["per_run"] != b.records[k]["per_run"]] == []
    assert len(sims) == 6


def _worker_directory():
    return distributed.get_worker().local_directory


@dask_workers
def test_a_local_cluster_s_scratch_space_is_a_directory_of_the_run_removed_after_it():
    import tempfile

    with study_executor("local", workers=1, timeout=30, announce=None) as (ex, _):
        where = Path(ex.submit(_worker_directory).result())
        during = where.exists()
    scratch = next(p for p in (where, *where.parents) if p.name.startswith("symctl-dask-"))
    assert during == True
    assert scratch.parent == Path(tempfile.gettempdir())
    assert not scratch.exists()
