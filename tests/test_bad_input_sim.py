"""simulate / Scenario / Reference inputs give named errors; divergence is never silent (issue 9)."""

import numpy as np
import pytest
from helpers import robot

from symctl import errors
from symctl.control import CTC, PID
from symctl.sim import (InputDisturbance, MeasurementNoise, OutputDisturbance, ParameterUncertainty, PayloadChange,
                        Scenario, simulate)
from symctl.traj import Reference, sinusoid


@pytest.fixture(scope="module")
def arm():
    return robot("planar2dof")


@pytest.fixture(scope="module")
def ref(arm):
    return sinusoid(0.2, 0.5, 0.2, 0.01, offset=np.zeros(arm.nq))


def _sim(arm, ref, **kw):
    ctrl = kw.pop("controller", None) or CTC(arm, 100, 20)
    return simulate(arm, ctrl, ref, backend="vm", **kw)


@pytest.mark.parametrize("runs", [2.7, 0, -1, True, "3", None])
def test_runs_must_be_a_positive_int(arm, ref, runs):
    with pytest.raises(errors.InputError) as raised:
        _sim(arm, ref, runs=runs)
    assert raised.value.field == "runs"


@pytest.mark.parametrize("field, value", [("q0", np.zeros(3)), ("q0", np.zeros((3, 2))), ("dq0", np.zeros((2, 3))),
                                          ("q0", [0.0, np.nan]), ("dq0", "abc")])
def test_initial_state_shapes_and_values(arm, ref, field, value):
    with pytest.raises(errors.InputError) as raised:
        _sim(arm, ref, runs=2, **{field: value})
    assert raised.value.field == field


def test_initial_state_per_run_is_accepted(arm, ref):
    q0 = np.array([[0.0, 0.0], [0.1, -0.1]])
    res = _sim(arm, ref, runs=2, q0=q0)
    assert np.array_equal(res.q[:, 0], q0)


@pytest.mark.parametrize("value", [np.nan, -1.0, 0.0, "fast"])
def test_max_speed_must_be_positive(arm, ref, value):
    with pytest.raises(errors.InputError) as raised:
        _sim(arm, ref, max_speed=value, diverged="nan")
    assert raised.value.field == "max_speed"


def test_non_integer_seed_is_refused(arm, ref):
    with pytest.raises(errors.InputError) as raised:
        _sim(arm, ref, seed=1.5)
    assert raised.value.field == "seed"
    assert raised.value.value == 1.5


def test_non_uniform_time_grid_is_refused(ref):
    t = ref.t.copy()
    t[5:] += 0.003
    with pytest.raises(errors.InputError) as raised:
        Reference(t, ref.q, ref.dq, ref.ddq)
    assert raised.value.field == "Reference.t"
    assert raised.value.value == "a step of 0.013 s at sample 4 (first step 0.01 s)"


def test_decreasing_time_grid_is_refused(ref):
    with pytest.raises(errors.InputError) as raised:
        Reference(ref.t[::-1].copy(), ref.q, ref.dq, ref.ddq)
    assert raised.value.field == "Reference.t"
    assert raised.value.value == "a step of -0.01 s at sample 2 (first step -0.01 s)"


def test_controller_sampling_time_must_match_the_reference(arm, ref):
    with pytest.raises(errors.InputError) as raised:
        _sim(arm, ref, controller=PID(2, 10, 1, 1, Ts=0.005))
    assert raised.value.field == "PID sampling time"
    assert raised.value.value == 0.005


def test_scenario_as_a_plain_list_is_refused(arm, ref):
    with pytest.raises(errors.InputError) as raised:
        _sim(arm, ref, scenario=[InputDisturbance(1.0)])
    assert raised.value.field == "scenario"
    assert raised.value.value == "list"
    with pytest.raises(errors.InputError) as raised:
        Scenario([InputDisturbance(1.0)])
    assert raised.value.field == "Scenario component 0"
    assert raised.value.value == "list"


@pytest.mark.parametrize("component, field", [
    (lambda: InputDisturbance(np.nan), "InputDisturbance.amplitude"),
    (lambda: InputDisturbance([1.0, 2.0, 3.0]), "InputDisturbance.amplitude"),
    (lambda: InputDisturbance(1.0, joints=[2]), "InputDisturbance.joints"),
    (lambda: InputDisturbance(1.0, joints=[0, 0]), "InputDisturbance.joints"),
    (lambda: InputDisturbance(1.0, joints=[0.5]), "InputDisturbance.joints"),
    (lambda: InputDisturbance(1.0, kind="ramp"), "InputDisturbance.kind"),
    (lambda: InputDisturbance(1.0, interval=(0.5,)), "InputDisturbance.interval"),
    (lambda: InputDisturbance(1.0, kind="sine", frequency=np.inf), "InputDisturbance.frequency"),
    (lambda: OutputDisturbance(np.inf), "OutputDisturbance.amplitude"),
    (lambda: OutputDisturbance(0.1, joints=[-1]), "OutputDisturbance.joints"),
    (lambda: MeasurementNoise(variance=np.nan), "MeasurementNoise.variance"),
    (lambda: MeasurementNoise(variance=1e-4, mean=[0.0, np.nan]), "MeasurementNoise.mean"),
    (lambda: MeasurementNoise(variance=1e-4, clip=-1.0), "MeasurementNoise.clip"),
    (lambda: PayloadChange(np.nan), "PayloadChange.mass"),
    (lambda: PayloadChange([1.0, 2.0, 3.0]), "PayloadChange.mass"),
    (lambda: ParameterUncertainty(spread=1.5), "ParameterUncertainty.spread"),
    (lambda: ParameterUncertainty(scales=[1.0, np.nan]), "ParameterUncertainty.scales"),
])
def test_scenario_components_name_their_field(arm, ref, component, field):
    """Where it is written (the robot-independent checks) or, at the latest, when the run starts."""
    with pytest.raises(errors.InputError, match=field.replace(".", r"\.")):
        _sim(arm, ref, runs=2, scenario=Scenario(component()))


def test_relative_disturbance_on_an_unlimited_joint_is_refused(tmp_path, ref):
    import symctl

    p = tmp_path / "u.urdf"
    p.write_text("""<?xml version="1.0"?><robot name="u"><link name="base"/>
<link name="a"><inertial><origin xyz="0.5 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="j" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/></joint></robot>""")
    r = symctl.load_robot(p)
    one = sinusoid(0.2, 0.5, 0.2, 0.01, offset=np.zeros(1))
    with pytest.raises(errors.InputError) as raised:
        simulate(r, CTC(r, 100, 20), one, scenario=Scenario(InputDisturbance(-0.2, relative=True)), backend="vm")
    assert raised.value.field == "InputDisturbance.relative"


class _Kick(PID):
    """A finite but absurd constant torque: the unsaturated plant's state overflows to inf / NaN
    (dq^2 in the Coriolis terms) within a few samples while every torque stays finite."""

    def step(self, k, y, dy, reference):
        return np.full(y.shape, 1e200)


def _wild(arm):
    from symctl.sim import Plant
    return _Kick(arm.nq, 0, 0, 0, Ts=0.01), Plant(arm, 0.01, substeps=1, saturate=False, backend="vm")


def test_non_finite_plant_state_raises_by_default(arm, ref):
    wild, plant = _wild(arm)
    with pytest.raises(errors.SimulationDiverged, match="plant state: non-finite at sample"):
        _sim(arm, ref, controller=wild, q0=[1.0, -1.0], plant=plant)


def test_non_finite_plant_state_is_flagged_under_nan(arm, ref):
    wild, plant = _wild(arm)
    res = _sim(arm, ref, controller=wild, q0=[1.0, -1.0], plant=plant, diverged="nan", max_speed=1e300)
    k = res.meta["diverged"][0]
    assert k > 0 and np.isnan(res.q[0, k:]).all() and np.isfinite(res.q[0, :k]).all()


@pytest.mark.parametrize("make", [lambda arm: PID(0, 1, 0, 0, 0.01), lambda arm: PID(2.5, 1, 0, 0, 0.01)])
def test_controller_joint_count(arm, make):
    with pytest.raises(errors.InputError) as raised:
        make(arm)
    assert raised.value.field == "n (joints)"


def test_non_numeric_gains(arm, ref):
    with pytest.raises(errors.InputError) as raised:
        _sim(arm, ref, controller=CTC(arm, "a", 1))
    assert raised.value.field == "kp"
    assert raised.value.value == "a"


def test_robot_and_controller_types(arm, ref):
    with pytest.raises(errors.InputError) as raised:
        simulate(None, CTC(arm, 1, 1), ref)
    assert raised.value.field == "robot"
    assert raised.value.value == "NoneType"
    with pytest.raises(errors.InputError) as raised:
        simulate(arm, None, ref)
    assert raised.value.field == "controller"
    assert raised.value.value == "NoneType"


def test_plant_backend_is_checked_at_construction(arm):
    from symctl.sim import Plant
    with pytest.raises(errors.InputError) as raised:
        Plant(arm, 0.01, backend="gpu")
    assert raised.value.field == "backend"
    assert raised.value.value == "gpu"


def test_ragged_setpoints(arm):
    from symctl.traj import multi_step
    with pytest.raises(errors.InputError) as raised:
        multi_step([[0, 1], [1]], [1, 1], 0.01)
    assert raised.value.field == "setpoints"
    assert raised.value.value == [[0, 1], [1]]
