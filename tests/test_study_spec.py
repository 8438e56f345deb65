"""symctl.study.Study: TOML round trips, defaults, and named errors for bad specs (structure here;
robot-dependent checks in tests/test_study_run.py)."""

from __future__ import annotations

import copy

import pytest

from symctl.errors import FileFormatError, InputError
from symctl.study import Study
from symctl.study import toml_io
from symctl.study.spec_control import ControllerSpec, PIDGains
from symctl.study.spec_world import MultiStep, Noise, RobotSpec
from helpers import ALL_CONTROLLERS

BASE = {
    "name": "t",
    "robot": {"name": "planar2dof"},
    "references": {"steps": {"kind": "multistep", "setpoints": [[0.5, -0.5], [1.0, 0.5]], "durations": 1.0}},
    "scenarios": {"nominal": [], "noise": [{"type": "noise", "variance": 1e-6}]},
    "controllers": {"pid": {"kind": "pid", "gains": {"kp": [40, 50], "ki": 1, "kd": 0.1}},
                    "ctc": {"kind": "ctc", "gains": {"kp": 100, "kv": 20}}},
}


def spec(**changes):
    d = copy.deepcopy(BASE)
    for path, value in changes.items():
        keys = path.split("__")
        node = d
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        if value is KeyError:
            del node[keys[-1]]
        else:
            node[keys[-1]] = value
    return d


def error_of(data) -> InputError:
    with pytest.raises(InputError) as e:
        Study.from_dict(data)
    return e.value


ALL_KINDS = {
    "ms": {"kind": "multistep", "setpoints": [[0.1, 0.2]], "durations": [1.5], "q0": [0, 0]},
    "sn": {"kind": "sinusoid", "amplitude": [0.2, 0.1], "frequency": 0.5, "duration": 2.0, "phase": [0, 1.5]},
    "cu": {"kind": "cubic", "start": [0, 0], "goal": [0.5, 0.2], "duration": 1.0, "hold": 0.5},
    "qu": {"kind": "quintic", "start": 0.0, "goal": 0.3, "duration": 1.0},
    "tr": {"kind": "trapezoidal", "via_points": [[0, 0], [0.5, 0.5]], "v_max": 1.0, "a_max": [2.0, 3.0]},
    "ci": {"kind": "circle", "center": [0.3, 0.1, 0.0], "radius": 0.05, "duration": 2.0, "q_guess": [0.5, 0.5]},
    "sp": {"kind": "spiral", "center": [0.3, 0.1, 0.0], "r_start": 0.0, "radius": 0.05, "spiral_time": 1.0,
           "circle_time": 1.0},
    "sq": {"kind": "square", "center": [0.3, 0.1, 0.0], "side": 0.05, "side_time": 0.5, "timing": "cubic"},
}
ALL_COMPONENTS = [{"type": "noise", "mean": 1e-4, "variance": [1e-6, 2e-6], "clip": 0.01, "joints": [1]},
                  {"type": "input", "amplitude": -0.2, "relative": True, "interval": [0.5, 1.0]},
                  {"type": "input", "amplitude": [0.5, 0.1], "kind": "sine", "frequency": 3.0, "phase": 0.5},
                  {"type": "output", "amplitude": 0.5, "relative": True, "interval": [1, 2], "joints": 0},
                  {"type": "payload", "mass": 0.3, "during": [[0.5, 1.0], [1.5, 2.0]]},
                  {"type": "uncertainty", "spread": 0.1}]


def full_spec():
    return spec(references=ALL_KINDS, scenarios={"nominal": [], "all": ALL_COMPONENTS}, controllers=ALL_CONTROLLERS,
                predictor={"data": {"runs": 5, "q_low": [-1, -1]}, "network": {"hidden": [5, 6], "epochs": 3}},
                tables=[{"name": "a", "reference": "ms", "scenario": "all", "controllers": ["pid", "ctc"],
                         "metrics": ["mae", "task_rmse"]}], ci="bootstrap", runs=3)


def test_every_kind_round_trips_through_toml_exactly():
    s = Study.from_dict(full_spec())
    assert Study.from_toml_text(s.to_toml()) == s


def test_round_trip_text_is_a_fixed_point():
    text = Study.from_dict(full_spec()).to_toml()
    assert Study.from_toml_text(text).to_toml() == text


def test_from_toml_reads_a_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(Study.from_dict(BASE).to_toml())
    assert Study.from_toml(p) == Study.from_dict(BASE)


def test_python_construction_equals_the_parsed_spec():
    made = Study(name="t", robot=RobotSpec("planar2dof"),
                 references={"steps": MultiStep(setpoints=((0.5, -0.5), (1.0, 0.5)), durations=1.0)},
                 scenarios={"nominal": (), "noise": (Noise(variance=1e-6),)},
                 controllers={"pid": ControllerSpec("pid", gains=PIDGains(kp=(40, 50), ki=1, kd=0.1)),
                              "ctc": ControllerSpec("ctc", gains={"kp": 100, "kv": 20})})
    assert made == Study.from_dict(BASE)


def test_defaults_are_filled_in():
    d = Study.from_dict(spec(controllers={"a": {"kind": "nnmpc", "solver": "pso"}}, predictor={})).to_dict()
    assert d["runs"] == 8
    assert d["controllers"]["a"]["budget"] == {"population": 8, "iterations": 10, "compiled": "auto"}
    assert d["controllers"]["a"]["mpc"]["N2"] == 4
    assert d["predictor"]["network"]["method"] == "lm"


def test_default_tables_are_one_per_reference_and_scenario():
    names = [t.name for t in Study.from_dict(BASE).resolved_tables()]
    assert names == ["steps-nominal", "steps-noise"]


def test_randomness_of_rows():
    s = Study.from_dict(full_spec())
    assert [s.is_random("ctc", "nominal"), s.is_random("ctc", "all"), s.is_random("aoa", "nominal"),
            s.is_random("ipopt-ts", "nominal")] == [False, True, True, False]


def test_zero_variance_noise_is_not_random():
    s = Study.from_dict(spec(scenarios={"n0": [{"type": "noise", "variance": 0.0}]}))
    assert not s.is_random("pid", "n0")


@pytest.mark.parametrize("path, value, field", [
    ("controllers__pid__gains__kq", 1.0, "controllers.pid.gains.kq"),
    ("controllers__pid__gain", 1.0, "controllers.pid.gain"),
    ("robot__payloud", 1.0, "robot.payloud"),
    ("runz", 3, "runz"),
    ("references__steps__duration", 1.0, "references.steps.duration"),
    ("scenarios__noise", [{"type": "noise", "variance": 1e-6, "sigma": 1}], "scenarios.noise[0].sigma"),
])
def test_unknown_keys_are_named(path, value, field):
    assert error_of(spec(**{path: value})).field == field


@pytest.mark.parametrize("path, value, field", [
    ("runs", -1, "runs"), ("runs", 0, "runs"), ("runs", 2.5, "runs"), ("runs", True, "runs"),
    ("Ts", 0.0, "Ts"), ("ci", "wald", "ci"),
    ("controllers__pid__kind", "lqr", "controllers.pid.kind"),
    ("controllers__pid", {"kind": "nnmpc", "solver": "newton"}, "controllers.pid.solver"),
    ("controllers__pid", {"kind": "nnmpc"}, "controllers.pid.solver"),
    ("controllers__pid__gains__kp", "big", "controllers.pid.gains.kp"),
    ("controllers__pid__gains", KeyError, "controllers.pid.gains"),
    ("controllers__ctc__gains__kv", KeyError, "controllers.ctc.gains.kv"),
    ("controllers__ctc__model", {"payload": -0.1}, "controllers.ctc.model.payload"),
    ("controllers__ctc__model", {"closed_form": "planar2dof", "payload": 0.0}, "controllers.ctc.model.payload"),
    ("controllers__ctc__model", {"parameters": {"mL": 0.0}}, "controllers.ctc.model.parameters"),
    ("controllers__ctc__model", {"closed_form": "planar2dof", "parameters": {"mL": "none"}},
     "controllers.ctc.model.parameters.mL"),
    ("controllers__ctc__model", {"closed_form": "planar2dof", "parameters": {}}, "controllers.ctc.model.parameters"),
    ("controllers__ctc__model", {"mass": 1.0}, "controllers.ctc.model.mass"),
    ("controllers__pid__model", {"payload": 0.0}, "controllers.pid.model"),
    ("controllers__pid", {"kind": "nnmpc", "solver": "pso", "budget": {"density_updates": 2}},
     "controllers.pid.budget.density_updates"),
    ("controllers__pid", {"kind": "nnmpc", "solver": "aoa", "budget": {"density_updates": 3}},
     "controllers.pid.budget.density_updates"),
    ("controllers__pid", {"kind": "nnmpc", "solver": "aoa", "budget": {"density_updates": 2, "compiled": True}},
     "controllers.pid.budget.compiled"),
    ("controllers__pid", {"kind": "nnmpc", "solver": "aoa", "mpc": {"overshoot_of": "range"}},
     "controllers.pid.mpc.overshoot_of"),
    ("references__steps__kind", "zigzag", "references.steps.kind"),
    ("references__steps__setpoints", [[0, 1], [1]], "references.steps.setpoints"),
    ("references__steps__durations", [1.0, 2.0, 3.0], "references.steps.durations"),
    ("scenarios__noise", [{"type": "noise", "variance": -1.0}], "scenarios.noise[0].variance"),
    ("scenarios__noise", [{"type": "wind"}], "scenarios.noise[0].type"),
    ("scenarios__noise", [{"type": "noise", "distribution": "uniform"}], "scenarios.noise[0].clip"),
    ("scenarios__noise", [{"type": "noise", "distribution": "uniform", "clip": 0.1, "variance": 0.01}],
     "scenarios.noise[0].variance"),
    ("scenarios__noise", [{"type": "noise", "distribution": "cauchy", "variance": 0.01}],
     "scenarios.noise[0].distribution"),
    ("scenarios__noise", [{"type": "noise"}], "scenarios.noise[0].variance"),
    ("scenarios__noise", [{"type": "limit", "scale": 1.5}], "scenarios.noise[0].scale"),
    ("scenarios__noise", [{"type": "limit"}], "scenarios.noise[0].scale"),
    ("scenarios__noise", [{"type": "limit", "scale": 0.8, "interval": [2.0, 1.0]}], "scenarios.noise[0].interval"),
    ("robot__inertia_check", "maybe", "robot.inertia_check"),
    ("robot__gravity", [0, 9.81], "robot.gravity"),
    ("name", KeyError, "name"),
    ("notes", "one string", "notes"), ("notes", ["ok", ""], "notes"), ("notes", [3], "notes"),
    ("robot", KeyError, "robot"),
    ("metrics", ["mae_q0"], "metrics"), ("metrics", ["mae_x1"], "metrics"), ("metrics", ["max_abs_q1"], "metrics"),
    ("references__steps", {"kind": "circle", "center": [0.3, 0, 0], "radius": 0.1, "duration": 1, "ik": "ur"},
     "references.steps.ik"),
])
def test_bad_values_are_named(path, value, field):
    assert error_of(spec(**{path: value})).field == field


def test_nnmpc_without_a_predictor_table_is_an_error():
    assert error_of(spec(controllers={"a": {"kind": "nnmpc", "solver": "ipopt"}})).field == "predictor"


def test_adrc_must_wrap_a_controller_of_the_study():
    e = error_of(spec(controllers={"a": {"kind": "adrc", "inner": "nope", "observer": {"w0": 10}}}))
    assert e.field == "controllers.a.inner"
    assert e.value == "nope"


def test_gains_and_tune_are_exclusive():
    c = {"kind": "pid", "gains": {"kp": 1}, "tune": {"bounds": {"kp": [0, 1]}}}
    assert error_of(spec(controllers={"p": c})).field == "controllers.p.gains"


def test_a_table_of_another_kind_is_refused():
    e = error_of(spec(controllers={"p": {"kind": "pid", "gains": {"kp": 1}, "solver": "aoa"}}))
    assert e.field == "controllers.p.solver"


def test_a_budget_for_a_gradient_solver_is_refused():
    c = {"kind": "nnmpc", "solver": "ipopt", "budget": {"population": 4}}
    assert error_of(spec(controllers={"p": c}, predictor={})).field == "controllers.p.budget"


@pytest.mark.parametrize("table, field", [
    ({"name": "x", "reference": "nope"}, "tables[0].reference"),
    ({"name": "x", "reference": "steps", "scenario": "nope"}, "tables[0].scenario"),
    ({"name": "x", "reference": "steps", "controllers": ["pid", "lqr"]}, "tables[0].controllers"),
    ({"name": "x", "reference": "steps", "metrics": ["rmse", "itae"]}, "tables[0].metrics"),
    ({"name": "../x", "reference": "steps"}, "tables[0].name"),
    ({"reference": "steps"}, "tables[0].name"),
])
def test_bad_tables_are_named(table, field):
    assert error_of(spec(tables=[table])).field == field


def test_tune_must_name_a_scenario_of_the_study():
    c = {"kind": "pid", "tune": {"bounds": {"kp": [0, 1]}, "scenario": "windy"}}
    assert error_of(spec(controllers={"p": c})).field == "controllers.p.tune.scenario"


def test_a_toml_syntax_error_names_the_file_and_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('name = "x"\n[robot\nname = "planar2dof"\n')
    with pytest.raises(FileFormatError) as e:
        Study.from_toml(p)
    assert e.value.path == str(p)
    assert "line 2" in e.value.problem


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(FileFormatError) as e:
        Study.from_toml(tmp_path / "none.toml")
    assert e.value.path == str(tmp_path / "none.toml")


def test_writer_round_trips_awkward_strings_and_floats():
    d = {"a": 'q"uo\\te\nx', "b": 1e-300, "c": [0.1, 2.0, -3.5e17], "d": {"e f": {"g": True}}, "h": [{"i": 1}]}
    assert toml_io.loads(toml_io.dumps(d)) == d


def test_writer_refuses_objects():
    with pytest.raises(InputError) as e:
        toml_io.dumps({"a": object()})
    assert e.value.field == "a"


def test_the_reference_page_spec_is_a_valid_study():
    """docs/study_specs.md's annotated spec (a data block, never executed) parses and validates."""
    import re
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "study_specs.md").read_text(encoding="utf-8")
    block = re.search(r"```toml\n(.*?)```", page, re.S).group(1)
    s = Study.from_toml_text(block, "docs/study_specs.md")
    assert sorted(s.controllers) == ["adrc", "aoa", "ctc", "pid", "pid-tuned"]
    assert [t.name for t in s.resolved_tables()] == ["steps-noisy"]


@pytest.mark.parametrize("name, joint", [("mae_q1", 0), ("mse_q2", 1), ("rmse_q12", 11), ("mae", None), ("rmse_sum", None)])
def test_metric_joint_reads_the_1_based_joint_of_per_joint_metrics(name, joint):
    from symctl.study.spec import metric_joint

    assert metric_joint(name) == joint


def test_per_joint_metrics_are_table_columns():
    s = Study.from_dict(spec(metrics=["mae_q2", "rmse"]))
    assert s.resolved_tables()[0].metrics == ("mae_q2", "rmse")


def test_per_joint_metrics_are_described_in_the_report():
    from symctl.study.spec import metric_description

    assert metric_description("mse_q3") == "mean_k e_kj^2 of joint j = 3 (1-based)"


def test_the_literal_eq_3_18_inner_output_is_an_adrc_reading():
    d = spec(controllers__adrc={"kind": "adrc", "inner": "pid", "observer": {"w0": 30.0, "inner_output": "torque-literal"}})
    assert Study.from_dict(d).controllers["adrc"].observer.inner_output == "torque-literal"


def test_an_unknown_inner_output_is_named():
    d = spec(controllers__adrc={"kind": "adrc", "inner": "pid", "observer": {"w0": 30.0, "inner_output": "voltage"}})
    assert error_of(d).field == "controllers.adrc.observer.inner_output"


def test_row_fingerprints_carry_per_joint_metrics_only_when_a_table_shows_one():
    from symctl.study.comparison import row_config

    plain = row_config(Study.from_dict(spec()), "pid", "steps", "nominal")
    joint = row_config(Study.from_dict(spec(metrics=["rmse", "mae_q1"])), "pid", "steps", "nominal")
    assert not ("metrics" in plain)
    assert joint.get("metrics") == ["mae_q1"]


def test_a_pid_law_is_read_with_its_defaults():
    s = Study.from_dict(spec(controllers__pid__law={"form": "series"}))
    law = s.controllers["pid"].law
    assert law.form == "series"
    assert law.integrator == "forward"
    assert law.derivative == "error"
    assert law.filter == 0.0


@pytest.mark.parametrize("law, field", [({"form": "isa"}, "controllers.pid.law.form"),
                                        ({"filter": -1.0}, "controllers.pid.law.filter"),
                                        ({"integrator": "tustin"}, "controllers.pid.law.integrator"),
                                        ({"derivtive": "error"}, "controllers.pid.law.derivtive")])
def test_a_bad_pid_law_is_named(law, field):
    assert error_of(spec(controllers__pid__law=law)).field == field


def test_a_law_is_only_for_pid_controllers():
    assert error_of(spec(controllers__ctc__law={"form": "ideal"})).field == "controllers.ctc.law"
