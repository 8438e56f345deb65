"""sim and traj where the seeded mutation samples found them unchecked (issue 10): the plant
step function's names, a controller's one-row command broadcast to every run, the last sample's
output disturbance, the result's meta, the IK's joint limits and start, the window at the end of
a reference."""

import numpy as np
import pytest
from conftest import robot

import symctl
from symctl import errors
from symctl.control import Controller
from symctl.sim import OutputDisturbance, Scenario, simulate
from symctl.sim.plant import Plant
from symctl.traj import multi_step
from symctl.traj.ik import NumericalIK


def test_the_plant_step_function_names_its_inputs_and_outputs():
    f = Plant(robot("planar2dof"), 0.01).step_function
    assert (f.name_in(), f.name_out()) == (["q", "dq", "u", "p"], ["q_next", "dq_next", "u_applied"])


class OneRow(Controller):
    """Returns the same (n,) command for every run."""

    name = "one row"

    def step(self, k, y, dy, reference):
        return np.array([0.5, -0.25])


def test_a_command_of_one_row_is_applied_to_every_run():
    r = symctl.load_robot("planar2dof")
    res = simulate(r, OneRow(2), multi_step([[0.0, 0.0]], [0.05], 0.01), runs=3)
    assert (res.u.shape, bool(np.all(res.u == np.array([0.5, -0.25])))) == ((3, 5, 2), True)


def test_an_output_disturbance_at_the_end_reaches_the_last_measurement():
    r = robot("planar2dof")
    ref = multi_step([[0.0, 0.0]], [0.05], 0.01)  # t = 0 .. 0.05
    res = simulate(r, OneRow(2), ref, scenario=Scenario(OutputDisturbance([0.1, 0.0], (0.045, 1.0))))
    d = res.y[0] - res.q[0]
    assert (np.allclose(d[-1], [0.1, 0.0]), np.allclose(d[:-1], 0.0)) == (True, True)


def test_the_result_meta_records_the_sampling_time_and_the_robot():
    res = simulate(robot("planar2dof"), OneRow(2), multi_step([[0.0, 0.0]], [0.03], 0.01))
    assert (res.meta["Ts"], res.meta["robot"], res.meta["runs"]) == (0.01, "planar2dof", 1)


def test_the_ik_stops_at_a_finite_lower_joint_limit():
    """The 2-DoF arm's joint limits are +-pi: the nearest solution to fk(-3.3, 0.4) from a start at
    (-3.1, 0.4) lies past joint 1's lower limit; the solver returns the elbow-mirrored one inside."""
    r = symctl.load_robot("planar2dof")
    ik = NumericalIK(r)
    target = np.asarray(r.fk([-3.3, 0.4]))[:3, 3]
    q = ik.solve(target[None], q_start=[-3.1, 0.4])[0]
    lo = r.position_limits[:, 0]
    assert (bool(np.all(q >= lo - 1e-9)), float(np.linalg.norm(np.asarray(r.fk(q))[:3, 3] - target)) < 1e-6) == (True, True)


def test_the_ik_starts_from_the_given_configuration():
    """Two solutions (elbow up / down) reach the same point: the one near q_start is returned."""
    r = symctl.load_robot("planar2dof")
    ik = NumericalIK(r)
    q_true = np.array([0.3, 0.9])
    target = np.asarray(r.fk(q_true))[:3, 3]
    mirrored = ik.solve(target[None], q_start=[0.3 + 0.9, -0.9])[0]
    near = ik.solve(target[None], q_start=[0.35, 0.85])[0]
    assert (np.allclose(near, q_true, atol=1e-5), bool(mirrored[1] < 0)) == (True, True)


def test_the_window_past_the_end_holds_the_last_sample():
    from symctl.traj import sinusoid

    ref = sinusoid(0.5, 1.0, 0.1, 0.01, offset=[0.0])  # consecutive samples differ
    K = len(ref.t)
    w = ref.window(K - 2, 3)
    assert (w[:, 0].tolist(), float(ref.q[-1, 0]) != float(ref.q[-2, 0])) == ([float(ref.q[-1, 0])] * 3, True)
