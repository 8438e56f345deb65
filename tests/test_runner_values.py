"""The study job runner by value (issue 10): the fingerprint's exact definition, the file's
exact lines, torn-tail repair, reuse accounting and messages, stale records, the worker pool's
parent watchdog (run in-process with a fake parent id), ResultLog."""

import hashlib
import json
import os
from concurrent.futures import ThreadPoolExecutor

import pytest

from symctl.study import runner
from symctl.study.runner import ResultLog, job_hash, load_results, reuse_summary, run_jobs


def square(x):
    return {"y": x * x}


def test_job_hash_is_the_sha256_of_the_sorted_json_of_name_kwargs_and_context():
    text = json.dumps({"fn": f"{__name__}.square", "kwargs": {"x": 3, "a": [1, 2]}, "context": {"p": 1}},
                      sort_keys=True, default=repr)
    plain = json.dumps({"fn": f"{__name__}.square", "kwargs": {"x": 3}}, sort_keys=True, default=repr)
    assert job_hash(square, {"a": [1, 2], "x": 3}, {"p": 1}) == hashlib.sha256(text.encode()).hexdigest()[:16]
    assert job_hash(square, {"x": 3}) == hashlib.sha256(plain.encode()).hexdigest()[:16]


def test_job_hash_of_a_callable_object_uses_its_repr_and_unjsonable_arguments_their_repr():
    class Obj:
        def __repr__(self):
            return "Obj()"

        def __call__(self):
            return {}

    fn = Obj()  # an instance has its class's __module__ but no __qualname__: repr(fn) names it
    text = json.dumps({"fn": f"{__name__}.Obj()", "kwargs": {"o": "Obj()"}}, sort_keys=True)
    assert job_hash(fn, {"o": Obj()}) == hashlib.sha256(text.encode()).hexdigest()[:16]


def test_run_jobs_writes_exact_lines_and_reports_reuse(tmp_path, capsys):
    path = tmp_path / "r.jsonl"
    jobs = [("a", square, {"x": 2}), ("b", square, {"x": 3})]
    with ThreadPoolExecutor(1) as ex:
        first = run_jobs(jobs, path, executor=ex, progress=False)
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    with ThreadPoolExecutor(1) as ex:
        again = run_jobs(jobs, path, executor=ex, progress=True)
    out = capsys.readouterr().out
    assert sorted(first) == ["a", "b"]
    assert [r["reused"] for r in first.values()] == [False, False]
    assert lines[0]["y"] + lines[1]["y"] == 13
    assert {tuple(sorted(r)) for r in lines} == {("job_hash", "job_seconds", "key", "y")}
    assert [again[k]["reused"] for k in "ab"] == [True, True]
    assert f"{path}: 2 of 2 jobs reused" in out


def test_a_stale_record_is_recomputed_and_said_so(tmp_path, capsys):
    path = tmp_path / "r.jsonl"
    with ThreadPoolExecutor(1) as ex:
        run_jobs([("a", square, {"x": 2})], path, executor=ex, progress=False)
        out = run_jobs([("a", square, {"x": 5})], path, executor=ex, progress=True)
    msg = capsys.readouterr().out
    assert out["a"]["y"] == 25
    assert out["a"]["reused"] == False
    assert len(path.read_text().splitlines()) == 2
    assert "1 earlier records have another configuration and are recomputed: a" in msg
    assert load_results(path)["a"]["y"] == 25


def test_recompute_ignores_earlier_records_and_keeps_the_file(tmp_path):
    path = tmp_path / "r.jsonl"
    with ThreadPoolExecutor(1) as ex:
        run_jobs([("a", square, {"x": 2})], path, executor=ex, progress=False)
        out = run_jobs([("a", square, {"x": 2})], path, executor=ex, progress=False, recompute=True)
    assert out["a"]["reused"] == False
    assert len(path.read_text().splitlines()) == 2


def test_a_returned_reused_flag_is_not_written(tmp_path):
    def flagged(x):
        return {"y": x, "reused": True}

    path = tmp_path / "r.jsonl"
    with ThreadPoolExecutor(1) as ex:
        out = run_jobs([("a", flagged, {"x": 1})], path, executor=ex, progress=False)
    assert not ("reused" in json.loads(path.read_text()))
    assert out["a"]["reused"] == False


@pytest.mark.parametrize("content, kept", [(b'{"key": "a"}\n{"key": "b"', b'{"key": "a"}\n'),
                                           (b'{"key": "a"}\n{"key": "b"}\n{"ke', b'{"key": "a"}\n{"key": "b"}\n'),
                                           (b'{"key": "a"}\n', b'{"key": "a"}\n'), (b"", b""), (b'{"ke', b"")])
def test_torn_tail_repair_cuts_only_the_last_unfinished_line(tmp_path, content, kept):
    p = tmp_path / "r.jsonl"
    p.write_bytes(content)
    runner._repair_torn_tail(p)
    runner._repair_torn_tail(tmp_path / "absent.jsonl")  # nothing to repair
    assert p.read_bytes() == kept
    assert not (tmp_path / "absent.jsonl").exists()


def test_reuse_summary_wording():
    done = {"a": {"reused": True}, "b": {"reused": False}, "c": {}}
    assert reuse_summary(done) == ("1 of 3 jobs reused from an earlier run's results.jsonl (same configuration); pass --recompute to "
         "recompute them")
    assert reuse_summary(done, ["b", "c", "zz"]) == "all 2 jobs computed in this run"
    assert reuse_summary({"a": {"reused": True}}) == ("1 of 1 jobs reused from an earlier run's results.jsonl (same configuration); pass --recompute to "
         "recompute them")


def test_worker_pool_has_the_parent_watchdog_initializer_and_two_workers_at_most():
    pool = runner.worker_pool()
    try:
        assert pool._initializer is runner._die_with_parent
        assert pool._initargs == (os.getpid(),)
        assert pool._max_workers == min(2, os.cpu_count() or 1)
        assert runner.worker_pool(3)._max_workers == 3
    finally:
        pool.shutdown()


def test_die_with_parent_exits_when_the_parent_is_not_the_expected_one(monkeypatch):
    exits = []
    monkeypatch.setattr(runner.os, "_exit", lambda code: exits.append(code) or (_ for _ in ()).throw(SystemExit))
    with pytest.raises(SystemExit):
        runner._die_with_parent(os.getppid() + 12345)  # a parent that is not ours: exit at once
    assert exits == [1]


def test_die_with_parent_starts_a_daemon_watchdog_for_the_right_parent(monkeypatch):
    started = []

    class FakeThread:
        def __init__(self, target, name, daemon):
            started.append((name, daemon))

        def start(self):
            started.append("started")

    monkeypatch.setattr(runner.threading, "Thread", FakeThread)
    runner._die_with_parent(os.getppid())
    assert started == [("symctl-parent-watchdog", True), "started"]


def test_result_log_reuses_the_same_config_recomputes_another_and_caches_in_memory(tmp_path):
    calls = []

    def make():
        calls.append(1)
        return {"v": len(calls)}

    path = tmp_path / "sub" / "r.jsonl"
    log = ResultLog(path)
    a = log.record("k", make, {"c": 1})
    a2 = log.record("k", make, {"c": 2})  # same key in this log: the in-memory record
    again = ResultLog(path).record("k", make, {"c": 1})
    other = ResultLog(path).record("k", make, {"c": 2})
    fresh = ResultLog(path, recompute=True).record("k", make, {"c": 1})
    assert a["v"] == 1
    assert a["reused"] == False
    assert a2 is a
    assert again["v"] == 1
    assert again["reused"] == True
    assert other["v"] == 2
    assert other["reused"] == False
    assert fresh["v"] == 3
    assert fresh["reused"] == False
    assert len(path.read_text().splitlines()) == 3


def test_duplicate_keys_are_named_in_the_error(tmp_path):
    from symctl import errors

    jobs = [("a", square, {"x": 1}), ("b", square, {"x": 1}), ("a", square, {"x": 2}), ("c", square, {"x": 1}),
            ("b", square, {"x": 3})]
    with pytest.raises(errors.InputError) as exc:
        run_jobs(jobs, tmp_path / "r.jsonl", progress=False)
    assert str(exc.value) == "jobs: got ['a', 'b'], expected distinct job keys"


def test_the_context_is_part_of_every_jobs_configuration(tmp_path):
    path = tmp_path / "deep" / "er" / "r.jsonl"  # parents are created
    with ThreadPoolExecutor(1) as ex:
        run_jobs([("a", square, {"x": 2})], path, executor=ex, progress=False, context={"preset": 1})
        same = run_jobs([("a", square, {"x": 2})], path, executor=ex, progress=False, context={"preset": 1})
        other = run_jobs([("a", square, {"x": 2})], path, executor=ex, progress=False, context={"preset": 2})
    assert same["a"]["reused"] == True
    assert other["a"]["reused"] == False
    assert len(path.read_text().splitlines()) == 2


@pytest.mark.parametrize("n, tail", [(5, "a0, a1, a2, a3, a4\n"), (7, "a0, a1, a2, a3, a4 ...\n")])
def test_stale_records_are_listed_five_at_most(tmp_path, capsys, n, tail):
    path = tmp_path / "r.jsonl"
    with ThreadPoolExecutor(1) as ex:
        run_jobs([(f"a{i}", square, {"x": i}) for i in range(n)], path, executor=ex, progress=False)
        capsys.readouterr()
        run_jobs([(f"a{i}", square, {"x": i + 1}) for i in range(n)], path, executor=ex)  # progress by default
    lines = [x for x in capsys.readouterr().out.splitlines() if "another configuration" in x]
    assert lines == [f"{path}: {n} earlier records have another configuration and are recomputed: " + tail[:-1]]


def test_max_workers_zero_runs_in_this_process_in_order_and_writes_each_record_as_it_finishes(tmp_path):
    path = tmp_path / "r.jsonl"
    seen = []  # (key being run, lines already in the file): each earlier record is on disk before the next job

    def job(x, key):
        seen.append((key, len(path.read_text().splitlines()) if path.exists() else 0, os.getpid()))
        return {"y": x * x}

    jobs = [("c", job, {"x": 4, "key": "c"}), ("a", job, {"x": 2, "key": "a"}), ("b", job, {"x": 3, "key": "b"})]
    out = run_jobs(jobs, path, max_workers=0, progress=False)
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    assert seen == [("c", 0, os.getpid()), ("a", 1, os.getpid()), ("b", 2, os.getpid())]
    assert [r["key"] for r in lines] == ["c", "a", "b"]
    assert [out[k]["y"] for k in "abc"] == [4, 9, 16]


def test_an_inline_job_that_raises_keeps_the_records_before_it(tmp_path):
    path = tmp_path / "r.jsonl"

    def boom(x):
        raise ValueError("job failed")

    jobs = [("a", square, {"x": 2}), ("b", boom, {"x": 3}), ("c", square, {"x": 4})]
    with pytest.raises(ValueError, match="job failed"):
        run_jobs(jobs, path, max_workers=0, progress=False)
    assert [json.loads(x)["key"] for x in path.read_text().splitlines()] == ["a"]


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2"])
def test_a_bad_worker_count_is_named(tmp_path, bad):
    from symctl.errors import InputError

    with pytest.raises(InputError) as raised:
        run_jobs([("a", square, {"x": 2})], tmp_path / "r.jsonl", max_workers=bad, progress=False)
    assert raised.value.field == "max_workers"


# -- the second mutation run's survivors ------------------------------------------------------

@pytest.mark.parametrize("bad", [-1, 2.5])
def test_a_bad_worker_count_message_is_exact(tmp_path, bad):
    from symctl.errors import InputError

    with pytest.raises(InputError) as exc:
        run_jobs([("a", square, {"x": 2})], tmp_path / "r.jsonl", max_workers=bad, progress=False)
    assert str(exc.value) == f"max_workers: got {bad}, expected a count of worker processes >= 1, or 0 to run in this process"


def _gone(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[-1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def worker_pid(x):
    return {"pid": os.getpid(), "x": x}


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="/proc")
def test_the_default_runs_jobs_in_a_pool_of_its_own_that_is_shut_down(tmp_path):
    out = run_jobs([("a", worker_pid, {"x": 1})], tmp_path / "r.jsonl", progress=False)
    pid = out["a"]["pid"]
    assert pid != os.getpid()
    assert _gone(pid) == True


def test_the_worker_count_reaches_the_pool(tmp_path, monkeypatch):
    asked = []

    def fake_pool(n=None):
        asked.append(n)
        return ThreadPoolExecutor(1)

    monkeypatch.setattr(runner, "worker_pool", fake_pool)
    run_jobs([("a", square, {"x": 1})], tmp_path / "r.jsonl", max_workers=3, progress=False)
    assert asked == [3]


@pytest.mark.parametrize("cores, workers", [(8, 2), (None, 1), (1, 1)])
def test_the_default_pool_size_is_two_workers_at_most_and_one_when_the_cores_are_unknown(monkeypatch, cores, workers):
    monkeypatch.setattr(runner.os, "cpu_count", lambda: cores)
    pool = runner.worker_pool()
    try:
        assert pool._max_workers == workers
    finally:
        pool.shutdown()


def test_the_progress_bar_names_the_records_already_done(tmp_path, capsys):
    path = tmp_path / "r.jsonl"
    run_jobs([("a", square, {"x": 1})], path, max_workers=0, progress=False)
    run_jobs([("a", square, {"x": 1}), ("b", square, {"x": 2})], path, max_workers=0)
    assert "jobs (1 already done)" in capsys.readouterr().err


def cube(x):
    return {"y": x ** 3}


def test_another_job_function_makes_a_record_stale(tmp_path):
    path = tmp_path / "r.jsonl"
    run_jobs([("a", square, {"x": 2})], path, max_workers=0, progress=False)
    out = run_jobs([("a", cube, {"x": 2})], path, max_workers=0, progress=False)
    assert out["a"]["y"] == 8
    assert (out["a"]["reused"] if "reused" in out["a"] else False) == False


def test_six_stale_records_are_listed_with_an_ellipsis(tmp_path, capsys):
    path = tmp_path / "r.jsonl"
    run_jobs([(f"a{i}", square, {"x": i}) for i in range(6)], path, max_workers=0, progress=False)
    capsys.readouterr()
    run_jobs([(f"a{i}", square, {"x": i + 1}) for i in range(6)], path, max_workers=0)
    lines = [x for x in capsys.readouterr().out.splitlines() if "another configuration" in x]
    assert lines == [f"{path}: 6 earlier records have another configuration and are recomputed: a0, a1, a2, a3, a4 ..."]


def test_result_log_recompute_ignores_a_record_of_the_same_configuration(tmp_path):
    path = tmp_path / "two" / "levels" / "r.jsonl"  # missing parents are created
    calls = []

    def make():
        calls.append(1)
        return {"v": len(calls)}

    ResultLog(path).record("k", make, {"c": 1})
    fresh = ResultLog(path, recompute=True).record("k", make, {"c": 1})
    assert fresh["v"] == 2
    assert fresh["reused"] == False
    assert len(calls) == 2


def test_result_log_fingerprints_a_record_as_job_hash_does(tmp_path):
    def make():
        return {"v": 1}

    rec = ResultLog(tmp_path / "r.jsonl").record("k", make, {"c": 1})
    assert rec["job_hash"] == job_hash(make, {}, {"c": 1})


# -- the last run_jobs mutants of issue 14 (run by hand, docs/testing.md) -------------------------


def test_the_reuse_line_counts_this_calls_jobs_only(tmp_path, capsys):
    """Records of other jobs in the same file are not this call's: 1 of 1 reused, not 1 of 3."""
    path = tmp_path / "r.jsonl"
    run_jobs([("a", square, {"x": 1}), ("b", square, {"x": 2}), ("c", square, {"x": 3})], path, max_workers=0,
             progress=False)
    run_jobs([("a", square, {"x": 1})], path, max_workers=0)
    lines = [x for x in capsys.readouterr().out.splitlines() if "reused" in x]
    assert lines == [f"{path}: 1 of 1 jobs reused from an earlier run's results.jsonl (same configuration); "
                     "pass --recompute to recompute them"]


def test_in_process_jobs_start_no_pool(tmp_path, monkeypatch):
    def no_pool(*a, **k):
        raise AssertionError("max_workers=0 must not create a process pool")

    monkeypatch.setattr(runner, "worker_pool", no_pool)
    assert run_jobs([("a", square, {"x": 3})], tmp_path / "r.jsonl", max_workers=0, progress=False)["a"]["y"] == 9


def test_a_run_without_chunked_rows_writes_no_chunk_file(tmp_path):
    path = tmp_path / "r.jsonl"
    run_jobs([("a", square, {"x": 3})], path, max_workers=0, progress=False, chunk_runs=2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.jsonl"]


def test_the_progress_bar_counts_tasks_one_by_one(tmp_path, capsys):
    run_jobs([(k, square, {"x": i}) for i, k in enumerate("abc")], tmp_path / "r.jsonl", max_workers=0)
    err = capsys.readouterr().err
    assert "3/3" in err
    assert "4/3" not in err and "6/3" not in err
    assert "task/s" in err


class _StandInDaskExecutor(ThreadPoolExecutor):
    """An executor that looks like Dask's (has ``_client``): run_jobs must check its workers first."""

    _client = object()


def test_a_dask_executor_has_its_workers_import_check_with_every_function(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(runner, "check_workers_import", lambda ex, fns: calls.append((ex, set(fns))))
    with _StandInDaskExecutor(1) as ex:
        run_jobs([("a", square, {"x": 2}), ("b", cube, {"x": 2})], tmp_path / "r.jsonl", executor=ex, progress=False)
    assert calls == [(ex, {square, cube, runner._call})]


def test_a_plain_executor_skips_the_workers_import_check(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(runner, "check_workers_import", lambda ex, fns: calls.append(ex))
    with ThreadPoolExecutor(1) as ex:
        run_jobs([("a", square, {"x": 2})], tmp_path / "r.jsonl", executor=ex, progress=False)
    assert calls == []


def write_square(out, x):
    return {"y": x * x}


def test_a_shipped_run_on_dask_checks_the_job_functions_and_the_shipping_wrapper(tmp_path, monkeypatch):
    """Shipped jobs are submitted as run_shipped(fn=...): the workers need both importable."""
    calls = []
    monkeypatch.setattr(runner, "check_workers_import", lambda ex, fns: calls.append(set(fns)))
    with _StandInDaskExecutor(1) as ex:
        run_jobs([("a", write_square, {"out": str(tmp_path), "x": 2})], tmp_path / "r.jsonl", executor=ex,
                 progress=False, ship=())
    assert calls == [{write_square, runner.run_shipped, runner._call}]


def test_a_reused_record_keeps_its_job_s_compute_time(tmp_path):
    from symctl.study.runner import compute_seconds

    path = tmp_path / "r.jsonl"
    first = run_jobs([("a", square, {"x": 2})], path, max_workers=0, progress=False)
    again = run_jobs([("a", square, {"x": 2})], path, max_workers=0, progress=False)
    secs = first["a"]["job_seconds"]
    assert secs >= 0
    assert again["a"]["reused"] == True
    assert again["a"]["job_seconds"] == secs
    assert compute_seconds(again) == (secs, 0)


def test_records_without_a_job_time_are_counted_apart():
    from symctl.study.runner import compute_seconds

    assert compute_seconds({"a": {"job_seconds": 1.5}, "b": {}, "c": {"job_seconds": 2.0}}) == (3.5, 1)
