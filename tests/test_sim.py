"""Plant integration, batching, scenarios and results."""

import numpy as np
import pytest
from helpers import OneRow, robot

import symctl
from symctl import errors
from symctl.control import CTC, PID
from symctl.sim import (InputDisturbance, MeasurementNoise, OutputDisturbance, ParameterUncertainty, PayloadChange,
                        Plant, Scenario, SimResult, simulate)
from symctl.traj import point_to_point, sinusoid
from symctl.traj import multi_step


def _state(r, B, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (B, r.nq)), rng.normal(size=(B, r.nq)), rng.normal(scale=3, size=(B, r.nq))


def test_rk4_with_substeps_matches_cvodes():
    r = robot("mico4dof")
    q, dq, u = _state(r, 3)
    p = r.nominal_parameters
    # the VM backend: this checks the integrator (native == VM is its own test); a native build of
    # 20 unrolled RK4 substeps of the 4-DoF arm costs ~13 s of gcc
    a = Plant(r, 0.01, substeps=20, friction_smooth=1e-3, backend="vm").step(q, dq, u, p)
    b = Plant(r, 0.01, integrator="cvodes").step(q, dq, u, p)
    rel = max(np.abs(a[k] - b[k]).max() / max(1.0, np.abs(b[k]).max()) for k in (0, 1))
    assert rel < 1e-9


def test_native_and_vm_batches_agree_exactly_with_per_run_calls():
    r = robot("puma560")
    q, dq, u = _state(r, 5)
    P = np.tile(r.nominal_parameters, (5, 1))
    nat = Plant(r, 0.001, backend="native").step(q, dq, u, P)
    vm = Plant(r, 0.001, backend="vm").step(q, dq, u, P)
    single = Plant(r, 0.001, backend="vm")
    loop = np.array([single.step(q[b:b + 1], dq[b:b + 1], u[b:b + 1], P[b])[0][0] for b in range(5)])
    assert max(np.abs(nat[0] - vm[0]).max(), np.abs(nat[0] - loop).max()) < 1e-13


def test_torque_is_saturated_at_effort_limits():
    r = robot("planar2dof")
    q, dq, _ = _state(r, 4)
    u = np.array([[100.0, -100.0]] * 4)
    _, _, ua = Plant(r, 0.01).step(q, dq, u, r.nominal_parameters)
    assert np.allclose(ua, [[15.0, -7.0]] * 4)


def _ref(r, T=1.0, Ts=0.01):
    return sinusoid(0.2, 0.5, T, Ts, offset=np.zeros(r.nq))


def test_input_step_disturbance_is_added_only_in_its_interval():
    r = robot("planar2dof")
    ref = _ref(r)
    res = simulate(r, CTC(r, 100, 20), ref, scenario=Scenario(InputDisturbance(-0.2, "step", (0.3, 0.6),
                                                                               relative=True)))
    d = res.u[0] - np.clip(res.u_cmd[0], -r.effort_limits, r.effort_limits)
    inside = (ref.t[:-1] >= 0.3) & (ref.t[:-1] < 0.6)
    assert np.allclose(d[inside], [-3.0, -1.4])
    assert np.allclose(d[~inside], 0.0)


def test_sine_input_disturbance():
    r = robot("mico4dof")
    ref = _ref(r, 0.5)
    res = simulate(r, CTC(r, 100, 20), ref, scenario=Scenario(InputDisturbance(2.0, "sine", frequency=1.0)))
    assert np.allclose(res.u[0] - res.u_cmd[0], 2.0 * np.sin(ref.t[:-1])[:, None], atol=1e-12)


def test_output_disturbance_changes_measurement_not_plant():
    r = robot("planar2dof")
    ref = _ref(r)
    res = simulate(r, PID(2, 10, 0, 0, 0.01), ref, scenario=Scenario(OutputDisturbance(0.5, (0.2, 0.4),
                                                                                     relative=True)))
    k = np.flatnonzero((ref.t >= 0.2) & (ref.t < 0.4))
    assert np.allclose(res.y[0, k], 1.5 * res.q[0, k]) and np.allclose(res.y[0, :k[0]], res.q[0, :k[0]])


def test_measurement_noise_has_the_requested_mean_and_variance():
    r = robot("planar2dof")
    ref = _ref(r, 2.0)
    res = simulate(r, PID(2, 0, 0, 0, 0.01), ref, runs=200,
                   scenario=Scenario(MeasurementNoise(mean=8.93e-4, variance=0.0026)))
    w = res.y - res.q
    assert abs(w.mean() - 8.93e-4) < 5e-4
    assert abs(w.var() - 0.0026) < 5e-5


def test_scenarios_are_reproducible_and_components_independent():
    r = robot("planar2dof")
    ref = _ref(r, 0.2)
    a = simulate(r, PID(2, 1, 0, 0, 0.01), ref, runs=3, seed=5, scenario=Scenario(MeasurementNoise(0, 1e-4)))
    b = simulate(r, PID(2, 1, 0, 0, 0.01), ref, runs=3, seed=5, scenario=Scenario(MeasurementNoise(0, 1e-4)))
    c = simulate(r, PID(2, 1, 0, 0, 0.01), ref, runs=3, seed=5,
                 scenario=Scenario(MeasurementNoise(0, 1e-4), PayloadChange(0.3)))
    assert np.array_equal(a.y - a.q, b.y - b.q) and np.array_equal(a.y[:, 0] - a.q[:, 0], c.y[:, 0] - c.q[:, 0])


def test_payload_and_parameter_uncertainty_change_the_plant_only():
    r = robot("planar2dof")
    ref = point_to_point([0, 0], [0.5, 0.5], 0.5, 0.001, hold=0.2)
    base = simulate(r, CTC(r, 400, 40), ref)
    heavy = simulate(r, CTC(r, 400, 40), ref, scenario=Scenario(PayloadChange(0.567)))
    unc = simulate(r, CTC(r, 400, 40), ref, runs=4, scenario=Scenario(ParameterUncertainty(0.2)), seed=1)
    e = [np.abs(x.error).max() for x in (base, heavy, unc)]
    assert e[1] > 2 * e[0] and e[2] > e[0]


def test_negative_variance_is_an_error():
    r = robot("planar2dof")
    with pytest.raises(errors.InputError) as raised:
        simulate(r, PID(2, 1, 0, 0, 0.01), _ref(r), scenario=Scenario(MeasurementNoise(0, -1.0)))
    assert raised.value.field == "MeasurementNoise.variance"
    assert raised.value.value == -1.0


def test_controller_with_wrong_number_of_joints_is_an_error():
    r = robot("planar2dof")
    with pytest.raises(errors.ShapeError) as raised:
        simulate(r, CTC(robot("mico4dof"), 1, 1), _ref(r))
    assert raised.value.field == "controller"
    assert raised.value.value == "4 joints"


def test_result_save_load_roundtrip(tmp_path):
    r = robot("planar2dof")
    res = simulate(r, PID(2, 5, 1, 0, 0.01), _ref(r, 0.1), runs=2, scenario=Scenario(MeasurementNoise(0, 1e-4)))
    back = SimResult.load(res.save(tmp_path / "run.npz"))
    assert np.array_equal(back.q, res.q) and back.meta == res.meta


def test_diverging_runs_become_nan_in_tuning_mode():
    r = robot("planar2dof")
    gains = np.array([[10.0], [-1e6]])
    res = simulate(r, CTC(r, gains, 0.0), _ref(r, 0.5), runs=2, diverged="nan", max_speed=50.0)
    assert np.isfinite(res.q[0]).all() and np.isnan(res.q[1, -1]).all() and res.meta["diverged"][1] > 0


def test_auto_substeps_resolve_the_stiffest_mode_of_the_2dof_arm():
    """One RK4 step per 10 ms misrepresents the arm's joint-2 friction mode (lambda Ts = -2.2);
    'auto' picks enough substeps that the one-sample transition equals the exact ZOH matrix."""
    from symctl.sim.plant import stiffest_mode
    from symctl.stability import linearize_at, zoh

    r = symctl.load_robot("planar2dof", gravity=0.0)
    A, B, _ = linearize_at(r)
    Ad, _ = zoh(A, B, 0.01)

    def transition(plant):
        h = 1e-7
        E = np.eye(4) * h
        qn, dqn, _ = plant.step(E[:, :2], E[:, 2:], np.zeros((4, 2)), np.tile(r.nominal_parameters, (4, 1)))
        return np.concatenate([qn, dqn], axis=1).T / h

    auto, one = Plant(r, 0.01), Plant(r, 0.01, substeps=1)
    lam = stiffest_mode(r)
    assert (auto.substeps == int(np.ceil(lam * 0.01 / 0.5)) and auto.substeps > 1
            and np.abs(transition(auto) - Ad).max() < 1e-3 < np.abs(transition(one) - Ad).max()
            and Plant(symctl.load_robot("puma560"), 0.001).substeps == 1)


def test_bad_substeps_are_named():
    r = symctl.load_robot("planar2dof")
    for bad in (0, 1.5, "many", True):
        with pytest.raises(errors.InputError) as raised:
            Plant(r, 0.01, substeps=bad)
        assert raised.value.field == "substeps"


def test_the_repr_of_a_result_is_a_few_lines_of_sizes_and_names(tmp_path):
    from helpers import robot as _robot

    from symctl.control import PID
    from symctl.sim import SimResult, simulate
    from symctl.traj import multi_step

    res = simulate(_robot("planar2dof"), PID(2, 10.0, 0.0, 1.0, 0.01), multi_step([[0.1, 0.1]], [2.0], 0.01), runs=4)
    text = repr(res)
    loaded = repr(SimResult.load(res.save(tmp_path / "r.npz")))
    assert len(text.splitlines()) == 3
    assert len(text) < 400
    assert "runs=4, samples=201, joints=2" in text
    assert "u (4, 200, 2)" in text
    assert "controller='PID'" in text
    assert loaded == text


def test_the_plant_step_function_names_its_inputs_and_outputs():
    f = Plant(robot("planar2dof"), 0.01).step_function
    assert f.name_in() == ["q", "dq", "u", "p"]
    assert f.name_out() == ["q_next", "dq_next", "u_applied"]


def test_the_result_meta_records_the_sampling_time_and_the_robot():
    res = simulate(robot("planar2dof"), OneRow(2), multi_step([[0.0, 0.0]], [0.03], 0.01))
    assert res.meta["Ts"] == 0.01
    assert res.meta["robot"] == "planar2dof"
    assert res.meta["runs"] == 1
