"""symctl.study.cluster without starting Dask (runs in mutation runs too): the study options'
defaults and types, the StudyRunner's choice of executor and shipping, the workers' import check
against a stand-in client, the missing-extra error and run_script_as_module."""

from __future__ import annotations

import argparse
import json
import sys

import pytest

from symctl.errors import InputError, OptionalDependencyError, SchedulerError
from symctl.study import cluster
from symctl.study.chunks import DEFAULT_CHUNK_RUNS
from symctl.study.runner import load_results, worker_pool

import cluster_jobs
from helpers import toy_row


def _parse(argv):
    ap = argparse.ArgumentParser()
    cluster.add_cluster_arguments(ap)
    return ap.parse_args(argv)


def test_the_options_default_to_the_process_pool_ten_seconds_and_100_runs_per_task():
    a = _parse([])
    assert a.scheduler == "none"
    assert a.scheduler_timeout == 10.0
    assert a.chunk_runs == 100
    assert DEFAULT_CHUNK_RUNS == 100


def test_the_options_parse_their_types():
    a = _parse(["--scheduler", "tcp://h:1", "--scheduler-timeout", "2.5", "--chunk-runs", "7"])
    assert a.scheduler == "tcp://h:1"
    assert a.scheduler_timeout == 2.5
    assert a.chunk_runs == 7


def test_every_option_is_documented_in_the_help():
    ap = argparse.ArgumentParser()
    cluster.add_cluster_arguments(ap)
    text = " ".join(ap.format_help().split())
    assert all(s in text for s in ("--scheduler none|local|ADDRESS", "--scheduler-timeout SECONDS",
                                   "--chunk-runs N", "LocalCluster", "tcp://host:8786", "ceil(R / N)", "default 100",
                                   "seconds to reach the scheduler and its first worker (default 10)"))


def _args(**kw):
    return argparse.Namespace(**{"scheduler": "none", "scheduler_timeout": 10.0, "chunk_runs": 100, "workers": 0,
                                 **kw})


@pytest.mark.parametrize("bad", [0, -1, True, 2.5])
def test_a_bad_chunk_size_is_refused_before_any_executor(bad):
    with pytest.raises(InputError) as raised:
        with cluster.study_runner(_args(chunk_runs=bad)):
            pass
    assert raised.value.field == "--chunk-runs"


def test_the_runner_of_no_scheduler_runs_in_process_with_its_chunk_size(tmp_path):
    with cluster.study_runner(_args(chunk_runs=2)) as runner:
        done = runner.run_jobs([("r", toy_row, {"seed": 3, "runs": 5})], tmp_path / "results.jsonl", progress=False)
    assert (runner.executor, runner.remote, runner.workers, runner.chunk_runs, done["r"]["runs"],
            sorted(load_results(tmp_path / "results.chunks.jsonl"))) == \
        (None, False, 0, 2, 5, ["r#runs0-2", "r#runs2-4", "r#runs4-5"])


class _CountingPool:
    """A process pool that counts what is submitted to it (the runner must use the given executor)."""

    def __init__(self):
        self.pool, self.submitted = worker_pool(1), 0

    def submit(self, *a, **kw):
        self.submitted += 1
        return self.pool.submit(*a, **kw)

    def shutdown(self, *a, **kw):
        self.pool.shutdown(*a, **kw)


def test_a_remote_runner_ships_the_files_its_jobs_name(tmp_path):
    (tmp_path / "input.txt").write_text("hi")
    pool = _CountingPool()
    try:
        runner = cluster.StudyRunner(pool, True, 1, lambda kw: [kw["name"].replace("o.txt", "input.txt")])
        done = runner.run_jobs([("j", cluster_jobs.read_and_write, {"out": str(tmp_path), "name": "o.txt", "value": 1})],
                               tmp_path / "results.jsonl", progress=False)
    finally:
        pool.shutdown()
    assert (tmp_path / "o.txt").read_text() == "hi:1"
    assert done["j"]["ran_in"] != str(tmp_path)
    assert runner.ship({"name": "o.txt"}) == ["input.txt"]
    assert pool.submitted == 1


@pytest.mark.parametrize("remote", [False, True])
def test_a_runner_passes_its_chunk_size_and_options_to_run_jobs(tmp_path, remote, capsys):
    pool = _CountingPool()
    try:
        runner = cluster.StudyRunner(pool, remote, 1, [], chunk_runs=2)
        runner.run_jobs([("r", toy_row, {"seed": 3, "runs": 3, "out": str(tmp_path)})], tmp_path / "results.jsonl",
                        progress=False)
    finally:
        pool.shutdown()
    assert (sorted(load_results(tmp_path / "results.chunks.jsonl")), pool.submitted, capsys.readouterr().out) == \
        (["r#runs0-2", "r#runs2-3"], 2, "")


def test_a_local_executor_runner_does_not_ship(tmp_path):
    (tmp_path / "input.txt").write_text("hi")
    pool = _CountingPool()
    try:
        runner = cluster.StudyRunner(pool, False, 1, ["input.txt"])
        done = runner.run_jobs([("j", cluster_jobs.read_and_write, {"out": str(tmp_path), "name": "o.txt", "value": 2})],
                               tmp_path / "results.jsonl", progress=False)
    finally:
        pool.shutdown()
    assert done["j"]["ran_in"] == str(tmp_path)
    assert runner.ship({"x": 1}) == ["input.txt"]
    assert pool.submitted == 1


def test_the_runner_s_pool_size_is_its_workers_unless_given(tmp_path, monkeypatch):
    asked = []
    monkeypatch.setattr("symctl.study.runner.run_jobs", lambda jobs, path, **kw: asked.append(kw) or {})
    runner = cluster.StudyRunner(None, False, 3, ())
    runner.run_jobs([], tmp_path / "r.jsonl")
    runner.run_jobs([], tmp_path / "r.jsonl", max_workers=1, chunk_runs=5)
    assert [(k["max_workers"], k["chunk_runs"]) for k in asked] == [(3, None), (1, 5)]


class _Client:
    """Stands in for a Dask client: ``run`` imports the module here, or fails for ``missing``."""

    def __init__(self, missing=()):
        self.missing, self.ran = set(missing), []

    def run(self, fn, name):
        self.ran.append(name)
        if name in self.missing:
            raise ImportError(f"No module named '{name}'")
        return fn(name)


class _Executor:
    def __init__(self, client):
        self._client = client


def test_the_import_check_asks_every_module_once_and_names_the_one_that_fails():
    ok = _Client()
    cluster.check_workers_import(_Executor(ok), [cluster_jobs.read_and_write, cluster_jobs.die_once, json.dumps])
    bad = _Client(missing={"cluster_jobs"})
    with pytest.raises(SchedulerError) as e:
        cluster.check_workers_import(_Executor(bad), [cluster_jobs.read_and_write])
    assert ok.ran == ["cluster_jobs", "json"]
    assert (str(e.value).startswith(
        "job function module: got 'cluster_jobs', expected importable on every worker (No module named "
        "'cluster_jobs'): put the checkout's studies/ directory on the workers' PYTHONPATH"))


def test_a_job_defined_in_main_is_refused_by_the_import_check():
    def job():
        return {}

    job.__module__ = "__main__"
    with pytest.raises(SchedulerError) as e:
        cluster.check_workers_import(_Executor(_Client()), [job])
    assert str(e.value) == ("job function module: got '__main__', expected functions of an importable module (a study "
                            "run as a script hands its jobs to its importable twin; see docs/scaling.md)")


def test_an_executor_without_a_client_needs_no_import_check():
    assert cluster.check_workers_import(object(), [cluster_jobs.read_and_write]) is None


def test_without_dask_a_scheduler_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(OptionalDependencyError) as e:
        with cluster.study_executor("local", 1, announce=None):
            pass
    assert str(e.value) == "--scheduler needs dask.distributed: pip install 'symctl[cluster]'"
