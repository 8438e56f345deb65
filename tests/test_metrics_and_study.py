"""Metrics definitions, the incremental job runner, gain tuning and the study scripts."""

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from helpers import robot

from symctl import errors
from symctl.control import PID
from symctl.metrics import control_energy, error_stats, overshoot, settling_time
from symctl.sim import simulate
from symctl.study import run_jobs, tune_gains
from symctl.traj import multi_step

STUDIES = Path(__file__).resolve().parents[1] / "studies"


def test_error_stats_definitions():
    e = np.array([[[1.0, -2.0], [3.0, 0.0]]])  # 1 run, 2 samples, 2 joints
    s = error_stats(e)
    assert s["mae_joint"].tolist() == [[2.0, 1.0]]
    assert s["mse_joint"].tolist() == [[5.0, 2.0]]
    assert float(s["rmse_thesis"][0]) == np.sqrt(7.0)
    assert float(s["rmse_overall"][0]) == np.sqrt(3.5)


def test_overshoot_of_a_second_order_step_matches_the_closed_form():
    zeta, wn = 0.3, 5.0
    t = np.linspace(0, 5, 200001)
    wd = wn * np.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    assert overshoot(t, y, 0.0, 1.0) == pytest.approx(100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)), rel=1e-6)


def test_settling_time_of_a_first_order_step():
    t = np.linspace(0, 10, 100001)
    y = 1 - np.exp(-t)
    assert settling_time(t, y, 0.0, 1.0) == pytest.approx(np.log(50.0), abs=1e-3)


def test_control_energy():
    assert control_energy(np.ones((1, 10, 2)) * 2.0, 0.1).tolist() == [[4.0, 4.0]]


CALLS = []


def _job(x):
    CALLS.append(x)
    return {"y": x * x}


def test_run_jobs_writes_incrementally_and_resumes(tmp_path):
    path = tmp_path / "r.jsonl"
    jobs = [(f"j{i}", _job, {"x": i}) for i in range(3)]
    with ThreadPoolExecutor(2) as ex:
        run_jobs(jobs[:2], path, executor=ex, progress=False)
    path.write_text(path.read_text() + '{"key": "broken')  # an interrupted write
    CALLS.clear()
    with ThreadPoolExecutor(2) as ex:
        done = run_jobs(jobs, path, executor=ex, progress=False)
    assert CALLS == [2] and {k: v["y"] for k, v in done.items()} == {"j0": 0, "j1": 1, "j2": 4} \
        and [done[k]["reused"] for k in ("j0", "j1", "j2")] == [True, True, False]


def test_a_torn_last_line_is_cut_before_appending(tmp_path):
    path = tmp_path / "r.jsonl"
    with ThreadPoolExecutor(1) as ex:
        run_jobs([("a", _job, {"x": 1})], path, executor=ex, progress=False)
        path.write_text(path.read_text() + '{"key": "b", "y"')  # crash mid-write
        run_jobs([("a", _job, {"x": 1}), ("c", _job, {"x": 3})], path, executor=ex, progress=False)
    lines = path.read_text().splitlines()
    assert [json.loads(x)["key"] for x in lines] == ["a", "c"]


def test_run_jobs_never_reuses_a_record_of_another_configuration(tmp_path):
    from symctl.study.runner import load_results

    path = tmp_path / "r.jsonl"
    with ThreadPoolExecutor(1) as ex:
        run_jobs([("j", _job, {"x": 2})], path, executor=ex, progress=False)
        CALLS.clear()
        done = run_jobs([("j", _job, {"x": 3})], path, executor=ex, progress=False)  # same key, other kwargs
        again = run_jobs([("j", _job, {"x": 3})], path, executor=ex, progress=False, recompute=True)
    assert CALLS == [3, 3] and done["j"]["y"] == 9 and again["j"]["y"] == 9 and load_results(path)["j"]["y"] == 9


def test_tuning_returns_the_best_simulated_candidate_and_its_true_cost():
    # (the old "history[-1] <= history[0]" could not fail: the history is best-so-far)
    r = robot("planar2dof")
    ref = multi_step([[0.3, -0.2], [0.6, 0.2]], [0.5, 0.5], 0.01)
    mk = lambda G: PID(2, G[:, 0:1], G[:, 1:2], G[:, 2:3], 0.01, u_limit=r.effort_limits)  # noqa: E731
    seen = []

    def cost(res):  # record every candidate's RMSE, computed here from the definition
        e = res.q_ref[None] - res.q
        c = np.sqrt(np.mean(e ** 2, axis=1).sum(axis=-1))
        seen.extend(c.tolist())
        return c

    res = tune_gains(r, ref, mk, [0, 0, 0], [500, 200, 10], method="pso", population=6, iterations=4, seed=0,
                     cost=cost)
    again = simulate(r, mk(np.asarray(res.gains)[None]), ref, diverged="nan")
    e = again.q_ref[None] - again.q
    true_cost = float(np.sqrt(np.mean(e ** 2, axis=1).sum(axis=-1))[0])
    finite = [c for c in seen if np.isfinite(c)]
    assert len(seen) == 6 * 5
    assert res.cost == min(finite)
    assert abs(true_cost - res.cost) < 1e-12
    assert min(finite) < max(finite)


def test_run_jobs_returns_only_the_jobs_asked_for(tmp_path):
    path = tmp_path / "r.jsonl"
    with ThreadPoolExecutor(1) as ex:
        run_jobs([("a", _job, {"x": 1}), ("b", _job, {"x": 2})], path, executor=ex, progress=False)
        done = run_jobs([("a", _job, {"x": 1})], path, executor=ex, progress=False)  # "b" of another run stays out
    assert list(done) == ["a"] and done["a"]["reused"] is True


def test_run_jobs_refuses_duplicate_keys(tmp_path):
    with pytest.raises(errors.InputError) as raised:
        run_jobs([("a", _job, {"x": 1}), ("a", _job, {"x": 2})], tmp_path / "r.jsonl", progress=False)
    assert raised.value.field == "jobs"
    assert raised.value.value == ['a']


def test_results_lines_without_a_key_are_ignored(tmp_path):
    from symctl.study.runner import load_results

    p = tmp_path / "r.jsonl"
    p.write_text('{"key": "a", "y": 1}\n[1, 2]\n{"y": 3}\n"text"\n')
    assert list(load_results(p)) == ["a"]


def test_cached_artifact_is_reused_only_under_its_configuration(tmp_path):
    from symctl.nn.data import NARXDataset
    from symctl.study.artifacts import cached_artifact

    built, logs = [], []

    def build(seed):
        def f():
            built.append(seed)
            a = [np.random.default_rng(seed).normal(size=(1, 5, 1)) for _ in range(6)]
            return NARXDataset(*a, 0.01, {})
        return f

    path = tmp_path / "dataset.npz"
    get = lambda cfg: cached_artifact(path, cfg, build(cfg["seed"]), NARXDataset.load,  # noqa: E731
                                      NARXDataset.save, log=logs.append)
    a = get({"seed": 1})
    b = get({"seed": 1})                 # reused
    c = get({"seed": 2})                 # another configuration: rebuilt
    path.write_bytes(b"garbage")
    d = get({"seed": 2})                 # damaged: rebuilt
    (tmp_path / "dataset.npz.config.json").unlink()
    get({"seed": 2})                     # no record of its configuration: rebuilt
    assert built == [1, 2, 2, 2]
    assert np.array_equal(a.train_u, b.train_u)
    assert np.array_equal(c.train_u, d.train_u)
    assert ["another configuration" in logs[0], "unreadable" in logs[1], "no record" in logs[2]] == [True, True, True]


def test_result_log_reuses_only_the_same_configuration_and_repairs_a_torn_tail(tmp_path):
    from symctl.study.runner import ResultLog, load_results

    path = tmp_path / "r.jsonl"
    calls = []
    mk = lambda v: (lambda: calls.append(v) or {"v": v})  # noqa: E731
    ResultLog(path).record("a", mk(1), {"runs": 1})
    path.write_text(path.read_text() + '{"key": "b", "v"')  # a crash mid-write
    log = ResultLog(path)
    same = log.record("a", mk(1), {"runs": 1})
    other = ResultLog(path).record("a", mk(2), {"runs": 50})
    b = log.record("b", mk(3), {})
    lines = path.read_text().splitlines()
    assert calls == [1, 2, 3]
    assert same["reused"] == True
    assert other["v"] == 2
    assert b["v"] == 3
    assert len(lines) == 3
    assert load_results(path)["a"]["v"] == 2
