"""The robot functions are declared once (symctl.symbolic.function_table, issue 30): every entry of
the table is an attribute of a fixed-base robot (and of ``robot.parametric`` / a floating-base
robot where the entry says so), the attribute is the family's function with the table's input
and output names, the parametric twin equals the nominal function at the nominal parameters
(an identity), both robot kinds follow the documented RobotModel protocol, and the frame
functions have one spelling (``fk_frame()`` defaults to the end-effector, ``fk``)."""

import typing
from collections.abc import Callable

import numpy as np
import pytest
from helpers import robot

import symctl
from symctl.errors import InputError
from symctl.robots.floating import FloatingBaseRobot
from symctl.robots.model import RobotModel
from symctl.robots.robot import Robot
from symctl.symbolic.function_table import FLOATING_NAMES, FUNCTIONS, spec_of

NAMES = list(FUNCTIONS)
PARAMETRIC = [n for n, s in FUNCTIONS.items() if s.parametric]
FLOATING = [n for n, s in FUNCTIONS.items() if s.floating is not None]
_FLOATING = {}


def floating():
    if "r" not in _FLOATING:
        _FLOATING["r"] = symctl.load_robot("solo12", floating_base=True)
    return _FLOATING["r"]


def _states(r, seed, k=3):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1.5, 1.5, (3, r.nq)) for _ in range(k)]


def _args(r, spec, x):
    return [x[["q", "dq", "ddq", "tau"].index(name) % 3] for name in spec.inputs]


@pytest.mark.parametrize("name", NAMES)
def test_a_robot_attribute_is_the_families_function(name):
    r = robot("scara3dof")
    assert getattr(r, name) is r.functions.function(name)


@pytest.mark.parametrize("name", NAMES)
def test_a_function_carries_the_tables_input_names(name):
    assert getattr(robot("scara3dof"), name).name_in() == list(FUNCTIONS[name].inputs)


@pytest.mark.parametrize("name", NAMES)
def test_a_function_carries_the_tables_output_names(name):
    assert getattr(robot("scara3dof"), name).name_out() == list(FUNCTIONS[name].outputs)


@pytest.mark.parametrize("name", NAMES)
def test_a_robot_attribute_is_documented_by_its_spec(name):
    assert getattr(Robot, name).__doc__ == FUNCTIONS[name].doc


@pytest.mark.parametrize("name", PARAMETRIC)
def test_the_parametric_twin_equals_the_nominal_function_at_nominal_parameters(name):
    r = robot("scara3dof", payload=0.7)
    spec, worst = FUNCTIONS[name], 0.0
    for x in _states(r, seed=sum(map(ord, name))):
        nominal = getattr(r, name)(*_args(r, spec, x))
        twin = getattr(r.parametric, name)(*_args(r, spec, x), r.nominal_parameters)
        pairs = zip(nominal, twin) if isinstance(nominal, tuple) else [(nominal, twin)]
        worst = max(worst, max(float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) for a, b in pairs))
    assert worst < 1e-12


@pytest.mark.parametrize("name", PARAMETRIC)
def test_the_parametric_twin_takes_p_last(name):
    assert getattr(robot("scara3dof").parametric, name).name_in()[-1] == "p"


def test_a_function_without_inertia_has_no_parametric_twin():
    assert not hasattr(robot("scara3dof").parametric, "regressor")


def test_asking_the_regressor_parametric_names_the_field():
    with pytest.raises(InputError) as err:
        robot("scara3dof").functions.function("regressor", parametric=True)
    assert err.value.field == "parametric"


def test_an_unknown_function_names_the_field_and_value():
    with pytest.raises(InputError) as err:
        spec_of("mass_matrx")
    assert err.value.field == "function"
    assert err.value.value == "mass_matrx"


def test_an_unknown_function_lists_the_table_as_expected():
    with pytest.raises(InputError) as err:
        robot("scara3dof").functions.function("mass_matrx")
    assert "mass_matrix" in err.value.expected


@pytest.mark.parametrize("name", FLOATING)
def test_a_floating_robot_attribute_is_the_floating_familys_function(name):
    f = floating()
    assert getattr(f, name) is f.functions.function(name)


@pytest.mark.parametrize("name", FLOATING)
def test_a_floating_function_names_its_inputs_v_and_a(name):
    want = [FLOATING_NAMES.get(i, i) for i in FUNCTIONS[name].inputs]
    assert getattr(floating(), name).name_in() == want


@pytest.mark.parametrize("name", sorted(set(NAMES) - set(FLOATING)))
def test_a_floating_robot_has_no_fixed_base_only_function(name):
    assert not hasattr(FloatingBaseRobot, name)


def test_a_fixed_base_only_function_asked_of_a_floating_family_names_the_field():
    with pytest.raises(InputError) as err:
        floating().functions.function("coriolis")
    assert err.value.field == "function"
    assert err.value.value == "coriolis"


def test_a_floating_family_refuses_parametric():
    with pytest.raises(InputError) as err:
        floating().functions.function("mass_matrix", parametric=True)
    assert err.value.field == "parametric"


def _protocol_members():
    return set(typing.get_type_hints(RobotModel)) | {
        k for k, v in vars(RobotModel).items() if not k.startswith("_") and (callable(v) or isinstance(v, property))}


@pytest.mark.parametrize("cls", [Robot, FloatingBaseRobot], ids=["fixed", "floating"])
def test_both_robot_kinds_have_every_protocol_member(cls):
    r = robot("planar2dof") if cls is Robot else floating()
    missing = sorted(m for m in _protocol_members() if not hasattr(type(r), m) and m not in vars(r))
    assert missing == []


def test_the_protocol_declares_exactly_the_functions_both_kinds_share():
    declared = {k for k, v in typing.get_type_hints(RobotModel).items() if v is Callable}
    assert declared == set(FLOATING)


@pytest.mark.parametrize("kind", ["fixed", "floating"])
def test_fk_frame_defaults_to_the_end_effector(kind):
    r = robot("planar2dof") if kind == "fixed" else floating()
    q = np.random.default_rng(5).uniform(-1, 1, r.nq) if kind == "fixed" else r.neutral()
    np.testing.assert_array_equal(np.asarray(r.fk_frame()(q)), np.asarray(r.fk(q)), err_msg="T of the EE")


@pytest.mark.parametrize("kind", ["fixed", "floating"])
def test_jacobian_frame_defaults_to_the_end_effector(kind):
    r = robot("planar2dof") if kind == "fixed" else floating()
    q = np.random.default_rng(6).uniform(-1, 1, r.nq) if kind == "fixed" else r.neutral()
    np.testing.assert_array_equal(np.asarray(r.jacobian_frame()(q)), np.asarray(r.jacobian(q)), err_msg="J")
