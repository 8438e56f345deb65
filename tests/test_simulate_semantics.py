"""simulate() semantics by value (issue 10): what each diverged run records and from which
sample, the all-diverged early stop, the measured-velocity backward difference, torque
saturation at the limits, and the controller seeing the measured (noisy) output."""

import numpy as np
import pytest
from helpers import OneRow, robot

from symctl.control.base import Controller
from symctl.sim import MeasurementNoise, Scenario, simulate
from symctl.traj import multi_step
import symctl
from symctl.sim import OutputDisturbance


class Script(Controller):
    """Returns a scripted torque per (sample, run); records what it was given."""

    name = "script"

    def __init__(self, n, torques):
        super().__init__(n)
        self.torques = torques  # callable (k, runs) -> (runs, n)
        self.seen = []

    def step(self, k, y, dy, reference):
        self.seen.append((k, y.copy(), dy.copy()))
        return self.torques(k, y.shape[0])


@pytest.fixture(scope="module")
def arm():
    return robot("planar2dof")


@pytest.fixture(scope="module")
def ref():
    return multi_step([[0.0, 0.0]], [0.1], 0.01)  # 11 samples, 10 steps


def test_a_nan_torque_freezes_that_run_from_the_next_sample_and_the_others_go_on(arm, ref):
    def tq(k, B):
        u = np.zeros((B, 2))
        if k >= 3:
            u[1] = np.nan  # run 1 fails at step 3
        return u

    res = simulate(arm, Script(2, tq), ref, runs=3, diverged="nan", backend="vm")
    assert res.meta["diverged"] == [-1, 4, -1]
    assert bool(np.isnan(res.q[1, 4:]).all())
    assert bool(np.isfinite(res.q[1, :4]).all())
    assert bool(np.isnan(res.u[1, 3:]).all())
    assert bool(np.isfinite(res.u[1, :3]).all())
    assert bool(np.isfinite(res.q[[0, 2]]).all())
    assert bool(np.isfinite(res.compute_time).all())


def test_a_speed_beyond_max_speed_is_a_divergence_at_that_sample(arm, ref):
    big = np.array([[0.0, 0.0], [1e3, 1e3]])
    res = simulate(arm, Script(2, lambda k, B: big), ref, runs=2, diverged="nan", max_speed=10.0, backend="vm")
    d = res.meta["diverged"][1]
    speeds = np.abs(res.dq[1, :d])
    assert res.meta["diverged"][0] == -1
    assert 1 <= d <= 10
    assert bool(np.all(speeds <= 10.0))
    assert bool(np.isnan(res.dq[1, d:]).all())


def test_when_every_run_has_diverged_the_simulation_stops_and_the_rest_is_nan(arm, ref):
    ctrl = Script(2, lambda k, B: np.full((B, 2), np.nan) if k >= 2 else np.zeros((B, 2)))
    res = simulate(arm, ctrl, ref, runs=2, diverged="nan", backend="vm")
    assert res.meta["diverged"] == [3, 3]
    assert [k for k, _, _ in ctrl.seen] == [0, 1, 2]
    assert bool(np.isnan(res.compute_time[3:]).all())
    assert bool(np.isfinite(res.compute_time[:3]).all())
    assert bool(np.isnan(res.u_cmd[:, 3:]).all())
    assert res.q.shape == (2, 11, 2)


def test_raise_mode_names_the_sample_of_a_nan_torque(arm, ref):
    from symctl import errors

    with pytest.raises(errors.InputError) as raised:
        simulate(arm, Script(2, lambda k, B: np.full((B, 2), np.nan) if k == 3 else np.zeros((B, 2))), ref,
                 backend="vm")
    assert raised.value.field == "Script.step output at sample 3"
    assert raised.value.value == "non-finite torque"


def test_difference_velocity_is_the_backward_difference_of_the_measurement(arm, ref):
    ctrl = Script(2, lambda k, B: np.tile([5.0, -3.0], (B, 1)))
    res = simulate(arm, ctrl, ref, velocity="difference", backend="vm")
    dy = np.array([s[2][0] for s in ctrl.seen])
    want = np.vstack([np.zeros(2), np.diff(res.y[0, :10], axis=0) / 0.01])
    assert float(np.abs(dy - want).max()) < 1e-12


def test_true_velocity_is_the_plant_velocity(arm, ref):
    ctrl = Script(2, lambda k, B: np.tile([5.0, -3.0], (B, 1)))
    res = simulate(arm, ctrl, ref, backend="vm")
    dy = np.array([s[2][0] for s in ctrl.seen])
    assert float(np.abs(dy - res.dq[0, :10]).max()) == 0.0


def test_controller_sees_the_noisy_measurement_and_the_torque_is_saturated(arm, ref):
    lim = np.asarray(arm.effort_limits, float)
    ctrl = Script(2, lambda k, B: np.tile(3 * lim, (B, 1)))
    res = simulate(arm, ctrl, ref, scenario=Scenario(MeasurementNoise(0.0, 1e-4)), seed=4, backend="vm")
    y_seen = np.array([s[1][0] for s in ctrl.seen])
    assert float(np.abs(y_seen - res.y[0, :10]).max()) == 0.0
    assert bool(np.any(res.y[0] != res.q[0]))
    assert np.allclose(res.u[0], lim)
    assert np.allclose(res.u_cmd[0], 3 * lim)


def test_plant_without_saturation_applies_the_commanded_torque(arm):
    from symctl.sim import Plant

    lim = np.asarray(arm.effort_limits, float)
    q, dq = np.zeros((1, 2)), np.zeros((1, 2))
    u = (3 * lim)[None]
    _, _, ua_sat = Plant(arm, 0.01, backend="vm").step(q, dq, u, arm.nominal_parameters)
    q2, _, ua = Plant(arm, 0.01, saturate=False, backend="vm").step(q, dq, u, arm.nominal_parameters)
    q1, _, _ = Plant(arm, 0.01, backend="vm").step(q, dq, u, arm.nominal_parameters)
    assert ua.tolist() == (3 * lim)[None].tolist()
    assert ua_sat.tolist() == lim[None].tolist()
    assert bool(np.all(np.abs(q2) > np.abs(q1)))


def test_auto_substeps_follow_the_stiffest_mode_and_are_capped(arm):
    from symctl.sim.plant import AUTO_LAMBDA_H, AUTO_MAX_SUBSTEPS, Plant, stiffest_mode

    lam = stiffest_mode(arm)
    p = Plant(arm, 0.01)
    big = Plant(arm, 50.0)  # a long sample: the rule would ask for more than the cap
    assert p.substeps == int(np.ceil(lam * 0.01 / AUTO_LAMBDA_H - 1e-9))
    assert p.stiffest == lam
    assert big.substeps == AUTO_MAX_SUBSTEPS
    assert lam * 0.01 / p.substeps <= AUTO_LAMBDA_H
    assert (lam * 0.01 / (p.substeps - 1) > AUTO_LAMBDA_H if p.substeps > 1 else True)


def test_the_cached_plant_is_reused_per_robot_and_options(arm):
    from symctl.sim import Plant

    a = Plant.cached(arm, 0.01)
    assert Plant.cached(arm, 0.01) is a
    assert not (Plant.cached(arm, 0.02) is a)
    assert not (Plant.cached(arm, 0.01, substeps=2) is a)
    assert not (Plant.cached(arm, 0.01, backend="vm") is a)


def test_a_command_of_one_row_is_applied_to_every_run():
    r = symctl.load_robot("planar2dof")
    res = simulate(r, OneRow(2), multi_step([[0.0, 0.0]], [0.05], 0.01), runs=3)
    assert res.u.shape == (3, 5, 2)
    assert bool(np.all(res.u == np.array([0.5, -0.25])))


def test_an_output_disturbance_at_the_end_reaches_the_last_measurement():
    r = robot("planar2dof")
    ref = multi_step([[0.0, 0.0]], [0.05], 0.01)  # t = 0 .. 0.05
    res = simulate(r, OneRow(2), ref, scenario=Scenario(OutputDisturbance([0.1, 0.0], (0.045, 1.0))))
    d = res.y[0] - res.q[0]
    assert np.allclose(d[-1], [0.1, 0.0])
    assert np.allclose(d[:-1], 0.0)


# --- the drive protocol -------------------------------------------------------------------------------

def test_both_drives_offer_every_member_of_the_drive_protocol():
    import typing

    from symctl.sim.drives import MotorDrive, PlantDrive, TorqueDrive

    members = [m for m in vars(PlantDrive) if not m.startswith("_")]
    assert sorted(members) == ["commit", "finish", "meta", "record", "step"]
    for cls in (TorqueDrive, MotorDrive):
        missing = [m for m in members if vars(cls).get(m) is None]
        assert missing == [], cls.__name__
    assert typing.get_type_hints(PlantDrive.commit)["return"] is type(None)
