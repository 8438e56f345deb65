"""symctl.study.run end to end: ``symctl study init`` on a URDF no other test uses, the files of a run,
resume, chunk and common-random-number invariance, the predictor's cache key, tuning, every
controller kind, and bad specs that write nothing."""

from __future__ import annotations

import copy
import csv
import json

import numpy as np
import pytest

from symctl import errors

import symctl
from symctl.cli.main import main
from symctl.errors import InputError
from symctl.study import Study, run
from symctl.study import build as study_build
from helpers import PLANAR

pytestmark = pytest.mark.xdist_group("study-spec")

ARM3 = """<?xml version="1.0"?>
<robot name="arm3_test">
  <link name="base"/>
  {links}
</robot>
"""


def _link(i, parent, axis, xyz, mass, length, effort):
    return f"""
  <joint name="j{i}" type="revolute">
    <parent link="{parent}"/><child link="l{i}"/>
    <origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>
    <limit lower="-2.5" upper="2.5" effort="{effort}" velocity="4.0"/>
    <dynamics damping="0.05" friction="0.0"/>
  </joint>
  <link name="l{i}">
    <inertial><origin xyz="{length / 2} 0 0" rpy="0 0 0"/><mass value="{mass}"/>
      <inertia ixx="{mass * 1e-3}" ixy="0" ixz="0" iyy="{mass * length**2 / 12}" iyz="0" izz="{mass * length**2 / 12}"/>
    </inertial>
  </link>"""


@pytest.fixture(scope="module")
def arm3(tmp_path_factory):
    d = tmp_path_factory.mktemp("arm3")
    links = (_link(1, "base", "0 0 1", "0 0 0.1", 2.0, 0.3, 40) + _link(2, "l1", "0 1 0", "0.3 0 0", 1.5, 0.25, 30)
             + _link(3, "l2", "0 1 0", "0.25 0 0", 0.5, 0.15, 10))
    p = d / "arm3.urdf"
    p.write_text(ARM3.format(links=links))
    return p


def _small(text: str) -> str:
    """The init template at test sizes (the predictor's data and epochs, the reference's length)."""
    return (text.replace("runs = 8\nduration = 20.0", "runs = 4\nduration = 6.0").replace("epochs = 40", "epochs = 4")
            .replace("duration = 4.0", "duration = 1.0"))


@pytest.fixture(scope="module")
def init_run(arm3, tmp_path_factory, capsys_module=None):
    from symctl.study.template import template

    text = _small(template(str(arm3), ["pid", "ctc", "nnmpc-aoa", "nnmpc-ipopt"], runs=6))
    out = tmp_path_factory.mktemp("init_run")
    (out / "spec.in.toml").write_text(text)
    res = run(Study.from_toml_text(text), out / "res", workers=0, progress=False)
    return res, out / "res"


def test_init_prints_a_spec_that_validates(arm3, capsys):
    assert main(["study", "init", "--robot", str(arm3), "--controllers", "pid", "ctc", "nnmpc-aoa", "nnmpc-ipopt",
                 "--runs", "8"]) == 0
    s = Study.from_toml_text(capsys.readouterr().out)
    assert s.runs == 8
    assert list(s.controllers) == ["pid", "ctc", "nnmpc-aoa", "nnmpc-ipopt"]


def test_init_refuses_an_unknown_controller(arm3):
    from symctl.study.template import template

    with pytest.raises(InputError) as e:
        template(str(arm3), ["pid", "lqr"])
    assert e.value.field == "--controllers"
    assert e.value.value == "lqr"


def test_run_writes_every_file(init_run):
    _, out = init_run
    names = {"REPORT.md", "runs.csv", "spec.toml", "results.jsonl", "predictor.npz", "tables/sine-noise.csv",
             "tables/sine-noise.md", "tables/sine-nominal.csv", "figures/sine-noise_rmse.png",
             "figures/sine-noise_joints.png"}
    assert {n for n in names if not (out / n).is_file()} == set()


def test_runs_csv_has_a_line_per_table_controller_and_run(init_run):
    _, out = init_run
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert len(rows) == 2 * 4 * 6


def test_table_csv_columns(init_run):
    _, out = init_run
    head = next(csv.reader((out / "tables" / "sine-noise.csv").open()))
    assert {"controller", "rmse_mean", "rmse_ci_low", "rmse_ci_high", "rmse_n_runs", "p_value", "median_diff",
            "median_diff_ci_low", "median_diff_ci_high"} <= set(head)


def test_noise_table_has_intervals_and_the_report_a_sentence_per_table(init_run):
    res, out = init_run
    t = res.table("sine-noise")
    report = (out / "REPORT.md").read_text()
    assert t.stats.kind == "monte carlo"
    assert t.stats.row("pid").metrics["rmse"].low is not None
    assert sum(line.startswith("- Table ") for line in report.splitlines()) == 2


def test_deterministic_rows_are_simulated_once(init_run):
    res, _ = init_run
    assert [res.records[f"row/{c}/sine/nominal"]["runs"] for c in ("pid", "ctc", "nnmpc-aoa", "nnmpc-ipopt")] == \
        [1, 1, 6, 1]


def test_the_spec_file_of_the_results_is_the_validated_spec(init_run):
    res, out = init_run
    assert Study.from_toml(out / "spec.toml") == res.study


def test_a_rerun_reuses_every_record_and_gives_the_same_tables(init_run):
    res, out = init_run
    again = run(res.study, out, workers=0, progress=False, figures=False)
    assert all(r.get("reused") for r in again.records.values())
    assert again.table("sine-noise").per_run["pid"]["rmse"].tolist() == res.table("sine-noise").per_run["pid"]["rmse"].tolist()


def test_common_random_numbers_every_controller_sees_run_0s_noise(init_run):
    _, out = init_run
    from symctl.sim import SimResult

    noise = [SimResult.load(out / f"sims/row__{c}__sine__noise.npz") for c in ("pid", "ctc")]
    w = [r.y[0] - r.q[0] for r in noise]
    assert np.allclose(w[0], w[1], rtol=0, atol=1e-12) and np.abs(w[0]).max() > 1e-4  # (y - q: q's rounding)


# -- a cheap study on the 2-DoF arm for the invariances ------------------------------------------

def test_records_do_not_depend_on_the_chunk_size(tmp_path):
    s = Study.from_dict(PLANAR)
    a = run(s, tmp_path / "a", workers=0, progress=False, figures=False)
    b = run(s, tmp_path / "b", workers=0, progress=False, figures=False, chunk_runs=2)
    key = "row/ctc/s/noise"
    assert a.records[key]["per_run"] == b.records[key]["per_run"]


def test_records_do_not_depend_on_the_pool(tmp_path):
    s = Study.from_dict(PLANAR)
    a = run(s, tmp_path / "a", workers=0, progress=False, figures=False)
    b = run(s, tmp_path / "b", workers=2, progress=False, figures=False, chunk_runs=2)
    assert all(a.records[k]["per_run"] == b.records[k]["per_run"] for k in a.records)


def test_editing_one_controller_recomputes_only_its_rows(tmp_path):
    s = Study.from_dict(PLANAR)
    run(s, tmp_path, workers=0, progress=False, figures=False)
    d = copy.deepcopy(PLANAR)
    d["controllers"]["ctc"]["gains"]["kp"] = 300
    again = run(Study.from_dict(d), tmp_path, workers=0, progress=False, figures=False)
    assert {k: bool(r.get("reused")) for k, r in again.records.items()} == \
        {"row/pid/s/nominal": True, "row/ctc/s/nominal": False, "row/pid/s/noise": True, "row/ctc/s/noise": False}


def test_only_and_runs_override(tmp_path):
    res = run(Study.from_dict(PLANAR), tmp_path, workers=0, progress=False, figures=False, only=["ctc"], runs=3)
    assert list(res.study.controllers) == ["ctc"]
    assert res.study.runs == 3
    assert len(res.table("s-noise").per_run["ctc"]["rmse"]) == 3


def test_show_lists_the_jobs(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(Study.from_dict(PLANAR).to_toml())
    assert main(["study", "show", str(p)]) == 0
    out = capsys.readouterr().out
    assert "row/ctc/s/noise: 5 run(s)" in out
    assert "row/ctc/s/nominal: 1 run(s)" in out


def test_tuned_gains_are_within_the_bounds_and_used(tmp_path):
    d = copy.deepcopy(PLANAR)
    d["controllers"]["pid"] = {"kind": "pid", "tune": {"bounds": {"kp": [[10, 60], [10, 60]], "kd": [0, 0.05]},
                                                       "population": 4, "iterations": 2}}
    res = run(Study.from_dict(d), tmp_path, workers=0, progress=False, figures=False)
    g = res.records["tune/pid"]["gains"]
    ok = all(10 <= v <= 60 for v in g["kp"]) and g["kd"][0] == g["kd"][1] and 0 <= g["kd"][0] <= 0.05
    from symctl.control import PID
    from symctl.sim import simulate

    robot = symctl.load_robot("planar2dof")
    ref = study_build.reference(res.study.references["s"], robot, 0.01, "s")[0]
    sim = simulate(robot, PID(2, g["kp"], g["ki"], g["kd"], 0.01, u_limit=robot.effort_limits), ref)
    from symctl.metrics import error_stats

    rmse = error_stats(sim.q_ref[None] - sim.q)["rmse_overall"][0]
    assert ok == True
    assert res.table("s-nominal").per_run["pid"]["rmse"][0] == rmse


def test_every_controller_kind_runs_one_closed_loop(tmp_path):
    from helpers import ALL_CONTROLLERS

    d = copy.deepcopy(PLANAR)
    d["controllers"] = {k: v for k, v in ALL_CONTROLLERS.items() if k != "pidt"}
    d["controllers"]["aoa"]["mpc"]["eps"] = 0.0
    d["predictor"] = {"data": {"runs": 3, "duration": 3.0}, "network": {"hidden": 4, "epochs": 2}}
    d["runs"] = 2
    d["scenarios"] = {"nominal": []}
    res = run(Study.from_dict(d), tmp_path, workers=0, progress=False, figures=False)
    assert sorted(res.table("s-nominal").per_run) == sorted(d["controllers"])


# -- the predictor: one object is the cache key and the calls' arguments --------------------------


@pytest.fixture
def counted(monkeypatch):
    import symctl.nn as nn

    calls = {"data": [], "train": []}
    real_data, real_train = nn.generate_dataset, nn.train_predictor

    def data(robot, **kw):
        calls["data"].append(kw)
        return real_data(robot, **kw)

    def train(ds, **kw):
        calls["train"].append(kw)
        return real_train(ds, **kw)

    monkeypatch.setattr(nn, "generate_dataset", data)
    monkeypatch.setattr(nn, "train_predictor", train)
    return calls


PRED = dict(PLANAR, controllers={"ip": {"kind": "nnmpc", "solver": "ipopt"}},
            predictor={"data": {"runs": 3, "duration": 2.0}, "network": {"hidden": 3, "epochs": 2}})


def _train(d, out):
    s = Study.from_dict(d)
    robot = study_build.load(s.robot)
    return study_build.trained_predictor(s, robot, out, log=lambda m: None), study_build.predictor_calls(s, robot)


def test_the_cache_key_is_the_calls_arguments(counted, tmp_path):
    _, (data, net) = _train(PRED, tmp_path)
    got_data = {k: v for k, v in counted["data"][0].items() if k not in ("actuators", "drives")}
    got_net = {k: v for k, v in counted["train"][0].items() if k != "progress"}
    key = json.loads((tmp_path / "predictor.npz.config.json").read_text())["config"]
    assert got_data == data
    assert got_net == net
    assert key["data"] == data
    assert key["network"] == net


@pytest.mark.parametrize("path, value, retrain, regenerate", [
    (("network", "epochs"), 3, 1, 0), (("network", "seed"), 1, 1, 0), (("network", "hidden"), 4, 1, 0),
    (("network", "method"), "adam", 1, 0), (("network", "patience"), 2, 1, 0), (("network", "n_y"), 2, 1, 0),
    (("data", "seed"), 1, 1, 1), (("data", "runs"), 4, 1, 1), (("data", "duration"), 2.5, 1, 1),
    (("data", "q_low"), [-0.5, -0.5], 1, 1),
])
def test_changing_a_training_argument_recomputes(counted, tmp_path, path, value, retrain, regenerate):
    _train(PRED, tmp_path)
    d = copy.deepcopy(PRED)
    d["predictor"][path[0]][path[1]] = value
    _train(d, tmp_path)
    assert len(counted["train"]) - 1 == retrain
    assert len(counted["data"]) - 1 == regenerate


@pytest.mark.parametrize("key, value", [("runs", 3), ("seed", 5), ("name", "other"), ("metrics", ["mae"])])
def test_nothing_else_recomputes(counted, tmp_path, key, value):
    _train(PRED, tmp_path)
    _train(dict(PRED, **{key: value}), tmp_path)
    assert len(counted["train"]) == 1
    assert len(counted["data"]) == 1


def test_a_new_sampling_time_is_a_new_data_set(counted, tmp_path):
    _train(PRED, tmp_path)
    _train(dict(PRED, Ts=0.005), tmp_path)
    assert len(counted["train"]) == 2
    assert len(counted["data"]) == 2


# -- bad specs: named errors, nothing written ------------------------------------------------------


def _bad(tmp_path, **changes):
    d = copy.deepcopy(PLANAR)
    for path, v in changes.items():
        node = d
        keys = path.split("__")
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = v
    return d


@pytest.mark.parametrize("changes, field", [
    ({"controllers__pid__gains__kp": [1, 2, 3]}, "controllers.pid.gains.kp"),
    ({"references__s__amplitude": [0.1, 0.1, 0.1]}, "references.s.amplitude"),
    ({"references": {"c": {"kind": "circle", "center": [5.0, 0.0, 0.0], "radius": 0.1, "duration": 1.0}}},
     "references.c"),
    ({"scenarios__noise": [{"type": "noise", "variance": [1e-6, 1e-6, 1e-6]}]}, "scenarios.noise[0].variance"),
    ({"scenarios__noise": [{"type": "noise", "variance": 1e-6, "joints": [4]}]}, "scenarios.noise[0].joints"),
    ({"controllers__pid": {"kind": "pid", "tune": {"bounds": {"kv": [0, 1]}}}}, "controllers.pid.tune.bounds.kv"),
    ({"controllers__ctc__kind": "lqr"}, "controllers.ctc.kind"),
    ({"runs": -2}, "runs"),
    ({"controllers__pid__spin": 1}, "controllers.pid.spin"),
    ({"metrics": ["mae_q3"]}, "metrics"),
    ({"metrics": ["mae_q2"], "metric_joints": [0]}, "metrics"),
    ({"references": {"c": {"kind": "circle", "center": [0.3, 0.0, 0.0], "radius": 0.05, "duration": 1.0,
                           "ik": "mico"}}}, "references.c.ik"),
])
def test_bad_specs_are_named_and_write_nothing(tmp_path, changes, field):
    out = tmp_path / "out"
    with pytest.raises(InputError) as e:
        run(Study.from_dict(_bad(tmp_path, **changes)), out, workers=0, progress=False)
    assert e.value.field == field
    assert not out.exists()


@pytest.mark.parametrize("reference, field", [
    ({"kind": "sinusoid", "amplitude": [3.0, 0.1, 0.1], "frequency": 0.25, "duration": 2.0}, "references.r"),
    ({"kind": "sinusoid", "amplitude": [1.0, 0.1, 0.1], "frequency": 2.0, "duration": 1.0}, "references.r"),
    ({"kind": "multistep", "setpoints": [[0, 0, 0], [0, 2.6, 0]], "durations": 1.0}, "references.r"),
    ({"kind": "circle", "center": [5.0, 0.0, 0.0], "radius": 0.1, "duration": 1.0}, "references.r"),
])
def test_a_reference_the_robot_cannot_follow_is_refused(arm3, tmp_path, reference, field):
    d = {"name": "x", "robot": str(arm3), "references": {"r": reference},
         "controllers": {"c": {"kind": "ctc", "gains": {"kp": 100, "kv": 20}}}}
    out = tmp_path / "out"
    with pytest.raises(InputError) as e:
        run(Study.from_dict(d), out, workers=0, progress=False)
    assert e.value.field == field
    assert not out.exists()


def test_wrong_gain_count_names_the_robot(tmp_path):
    with pytest.raises(InputError) as e:
        run(Study.from_dict(_bad(tmp_path, controllers__pid__gains__kp=[1, 2, 3])), tmp_path / "o", workers=0)
    assert e.value.value == "3 values"
    assert e.value.expected == "2 (robot 'planar2dof' has 2 joints)"


def test_cli_bad_spec_exits_2_and_writes_nothing(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(Study.from_dict(PLANAR).to_toml().replace("runs = 5", "runs = -1"))
    out = tmp_path / "out"
    code = main(["study", "run", str(p), "--out", str(out), "--workers", "0"])
    assert code == 2
    assert not out.exists()
    assert "runs: got -1" in capsys.readouterr().err


@pytest.mark.parametrize("limits, warns", [("warn", True), ("off", False)])
def test_limits_warn_or_off_runs_a_reference_beyond_the_limits(arm3, tmp_path, limits, warns):
    import warnings

    from symctl.errors import SymctlWarning

    d = {"name": "x", "robot": str(arm3), "limits": limits, "runs": 1,
         "references": {"r": {"kind": "sinusoid", "amplitude": [1.0, 0.1, 0.1], "frequency": 2.0, "duration": 0.2}},
         "controllers": {"c": {"kind": "ctc", "gains": {"kp": 100, "kv": 20}}}}
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        res = run(Study.from_dict(d), tmp_path, workers=0, progress=False, figures=False)
    hit = [x for x in w if issubclass(x.category, SymctlWarning) and "references.r" in str(x.message)]
    assert bool(hit) == warns
    assert "row/c/r/nominal" in res.records


def test_several_specs_run_into_their_own_directories(tmp_path, capsys):
    for name in ("a", "b"):
        (tmp_path / f"{name}.toml").write_text(Study.from_dict(dict(PLANAR, name=name, runs=2)).to_toml())
    code = main(["study", "run", str(tmp_path / "a.toml"), str(tmp_path / "b.toml"), "--out", str(tmp_path / "out"),
                 "--workers", "0", "--no-figures"])
    assert code == 0
    assert [Study.from_toml(tmp_path / "out" / n / "spec.toml").name for n in ("a", "b")] == ["a", "b"]


def test_a_bad_second_spec_stops_before_the_first_runs(tmp_path):
    (tmp_path / "a.toml").write_text(Study.from_dict(PLANAR).to_toml())
    (tmp_path / "b.toml").write_text('name = "b"\nrobot = "planar2dof"\nrunz = 3\n')
    code = main(["study", "run", str(tmp_path / "a.toml"), str(tmp_path / "b.toml"), "--out", str(tmp_path / "out")])
    assert code == 2
    assert not (tmp_path / "out").exists()


def test_a_killed_run_resumes_and_equals_an_uninterrupted_one(tmp_path):
    """SIGKILL mid-run (once two chunks of runs are recorded), resume from the kept chunks: every
    record equals an uninterrupted run's."""
    import os
    import signal
    import subprocess
    import sys
    import time

    d = copy.deepcopy(PLANAR)
    d["runs"] = 40
    d["chunk_runs"] = 4
    d["references"]["s"]["duration"] = 2.0
    spec = tmp_path / "s.toml"
    spec.write_text(Study.from_dict(d).to_toml())
    out = tmp_path / "killed"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "symctl.cli.main", "study", "run", str(spec), "--out", str(out),
                             "--workers", "0", "--no-figures"], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    chunks = out / "results.chunks.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if chunks.is_file() and len(chunks.read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    killed = proc.poll() is None
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    resumed = run(Study.from_dict(d), out, workers=0, progress=False, figures=False)
    fresh = run(Study.from_dict(d), tmp_path / "fresh", workers=0, progress=False, figures=False)
    assert killed == True
    assert all(resumed.records[k]["per_run"] == fresh.records[k]["per_run"] for k in fresh.records)


def test_per_joint_metrics_equal_numpy_on_the_saved_run(tmp_path):
    import numpy as np

    from symctl.sim import SimResult

    d = dict(copy.deepcopy(PLANAR), metrics=["mae_q2", "mse_q1", "rmse_q2", "mae"])
    r = run(Study.from_dict(d), tmp_path / "o", workers=0, progress=False, figures=False)
    rec = r.records["row/pid/s/nominal"]
    e = SimResult.load(tmp_path / "o" / rec["sim_file"]).error[0]
    want = {"mae_q2": np.mean(np.abs(e[:, 1])), "mse_q1": np.mean(e[:, 0] ** 2), "rmse_q2": np.sqrt(np.mean(e[:, 1] ** 2))}
    assert {m: rec["per_run"][m][0] for m in want} == pytest.approx(want, rel=1e-12)


def test_per_joint_metrics_follow_metric_joints_and_scale(tmp_path):
    import numpy as np

    from symctl.sim import SimResult

    d = dict(copy.deepcopy(PLANAR), metrics=["mae_q2"], metric_joints=[1], metric_scale=[2.0])
    r = run(Study.from_dict(d), tmp_path / "o", workers=0, progress=False, figures=False)
    rec = r.records["row/ctc/s/nominal"]
    e = SimResult.load(tmp_path / "o" / rec["sim_file"]).error[0]
    assert rec["per_run"]["mae_q2"][0] == pytest.approx(2.0 * np.mean(np.abs(e[:, 1])), rel=1e-12)


@pytest.mark.parametrize("model, value", [({"closed_form": "scara3dof"}, "scara3dof"),
                                          ({"closed_form": "planar2dof", "parameters": {"m_L": 0.0}}, "planar2dof")])
def test_a_closed_form_model_that_does_not_fit_is_refused_before_any_run(tmp_path, model, value):
    d = copy.deepcopy(PLANAR)
    d["controllers"]["ctc"]["model"] = model
    with pytest.raises(errors.InputError) as exc:
        run(Study.from_dict(d), tmp_path / "o", workers=0, progress=False, figures=False)
    assert exc.value.field == "controllers.ctc.model.closed_form"
    assert exc.value.value == value
    assert not (tmp_path / "o" / "results.jsonl").exists()


def test_a_ctc_whose_model_lacks_the_payload_is_a_different_row(tmp_path):
    d = copy.deepcopy(PLANAR)
    d["controllers"]["ctc0"] = {"kind": "ctc", "gains": {"kp": 400, "kv": 40}, "model": {"payload": 0.0}}
    r = run(Study.from_dict(d), tmp_path / "o", workers=0, progress=False, figures=False)
    a, b = (r.records[f"row/{c}/s/nominal"]["per_run"]["mae"][0] for c in ("ctc", "ctc0"))
    assert b > 2 * a


def test_a_summed_metric_table_changes_only_its_own_rows_fingerprints():
    from symctl.study.comparison import row_config

    d = copy.deepcopy(PLANAR)
    d["tables"] = [{"name": "plain", "reference": "s", "controllers": ["pid", "ctc"]},
                   {"name": "summed", "reference": "s", "controllers": ["ctc"], "metrics": ["mse_sum"]}]
    plain, summed = Study.from_dict(PLANAR), Study.from_dict(d)
    assert row_config(summed, "pid", "s", "nominal") == row_config(plain, "pid", "s", "nominal")
    assert row_config(summed, "ctc", "s", "nominal").get("metrics") == ["mse_sum"]


def test_notes_reach_the_report_and_no_fingerprint(tmp_path):
    from symctl.study.comparison import row_config

    d = dict(copy.deepcopy(PLANAR), notes=["the thesis ran 1000 runs per row; 5 here"])
    r = run(Study.from_dict(d), tmp_path / "o", workers=0, progress=False, figures=False)
    report = (tmp_path / "o" / "REPORT.md").read_text()
    assert "- note: the thesis ran 1000 runs per row; 5 here" in report
    assert (row_config(Study.from_dict(d), "pid", "s", "nominal") == row_config(Study.from_dict(PLANAR), "pid", "s",
                                                                                 "nominal"))
    assert len(r.records) > 0


def test_summed_metrics_equal_numpy_on_the_saved_run(tmp_path):
    import numpy as np

    from symctl.sim import SimResult

    d = dict(copy.deepcopy(PLANAR), metrics=["mse_sum", "rmse_sum_joints", "mse_sum_measured", "mae"])
    r = run(Study.from_dict(d), tmp_path / "o", workers=0, progress=False, figures=False)
    rec = r.records["row/pid/s/nominal"]
    res = SimResult.load(tmp_path / "o" / rec["sim_file"])
    e, e_y = res.error[0], res.q_ref - res.y[0]
    want = {"mse_sum": np.sum(np.mean(e**2, axis=0)), "rmse_sum_joints": np.sum(np.sqrt(np.mean(e**2, axis=0))),
            "mse_sum_measured": np.sum(np.mean(e_y**2, axis=0))}
    assert {m: rec["per_run"][m][0] for m in want} == pytest.approx(want, rel=1e-12)


def test_summed_metrics_enter_the_fingerprint_only_when_a_table_shows_one():
    from symctl.study.comparison import row_config

    plain = Study.from_dict(copy.deepcopy(PLANAR))
    summed = Study.from_dict(dict(copy.deepcopy(PLANAR), metrics=["mae", "mse_sum"]))
    assert "metrics" not in row_config(plain, "pid", "s", "nominal")
    assert row_config(summed, "pid", "s", "nominal").get("metrics") == ["mse_sum"]


def test_the_mico_closed_form_ik_puts_pinocchio_s_end_effector_on_the_circle():
    import numpy as np
    import pinocchio as pin

    import symctl
    from symctl.study.build import reference
    from symctl.study.spec_world import reference_from_dict

    robot = symctl.load_robot("mico4dof")
    spec = reference_from_dict({"kind": "circle", "center": [0.25, 0.0, 0.3], "radius": 0.05, "duration": 2.0,
                                "joints": [0, 1, 2], "ik": "mico"}, "references.c")
    ref, _ = reference(spec, robot, 0.02, "c")
    model = pin.buildModelFromUrdf(str(robot.urdf_path))
    data = model.createData()
    frame = model.getFrameId(robot.ee_frame) if model.existFrame(robot.ee_frame) else model.nframes - 1
    gaps = []
    for q, x in zip(ref.q[::10], ref.x[::10]):
        pin.framesForwardKinematics(model, data, q)
        gaps.append(np.linalg.norm(data.oMf[frame].translation - x))
    assert max(gaps) < 1e-9


_SPEC = "studies/specs/planar_pid_laws.toml"


def test_study_run_onto_an_existing_file_is_a_named_error_and_writes_nothing(tmp_path, capsys):
    from pathlib import Path

    spec = Path(__file__).resolve().parents[1] / _SPEC
    taken = tmp_path / "taken"
    taken.write_text("x")
    code = main(["study", "run", str(spec), "--out", str(taken)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("symctl: error: --out: got")
    assert taken.read_text() == "x"
    assert sorted(tmp_path.iterdir()) == [taken]


def test_the_library_run_names_its_out_argument(tmp_path):
    from pathlib import Path

    taken = tmp_path / "taken"
    taken.write_text("x")
    with pytest.raises(InputError) as exc:
        run(Study.from_toml(Path(__file__).resolve().parents[1] / _SPEC), taken, workers=0, progress=False)
    assert exc.value.field == "out"
    assert exc.value.value == str(taken)
