"""References: boundary conditions, derivatives, task paths, inverse kinematics."""

import numpy as np
import pytest
from helpers import robot

from symctl import errors
from symctl.robots import thesis
from symctl.traj import (IKError, NumericalIK, circle, cubic_coefficients, mico_ik, multi_step, point_to_point,
                         polynomial, quintic_coefficients, scara_ik, sinusoid, spiral_to_circle, square,
                         task_to_joint)
import symctl


def test_cubic_meets_eq_3_12_boundary_conditions():
    c = cubic_coefficients(0.5, 2.0, [0.1, -1.0], [1.2, 0.3], v0=[0.2, 0.0], vf=[-0.1, 0.4])
    q, dq, _ = polynomial(c, np.array([0.5, 2.0]))
    assert np.allclose(np.vstack([q, dq]), [[0.1, -1.0], [1.2, 0.3], [0.2, 0.0], [-0.1, 0.4]], atol=1e-12)


def test_quintic_meets_eq_3_14_boundary_conditions():
    c = quintic_coefficients(0.0, 1.5, 0.3, -0.7, v0=0.1, vf=0.2, a0=-1.0, af=0.5)
    q, dq, ddq = polynomial(c, np.array([0.0, 1.5]))
    assert np.allclose(np.concatenate([q[:, 0], dq[:, 0], ddq[:, 0]]), [0.3, -0.7, 0.1, 0.2, -1.0, 0.5], atol=1e-12)


def test_polynomial_derivatives_match_finite_differences():
    ref = point_to_point([0.0, 1.0], [1.0, -0.5], 2.0, 1e-3)
    fd = np.gradient(ref.q, ref.t, axis=0)
    fdd = np.gradient(ref.dq, ref.t, axis=0)
    assert max(np.abs(fd - ref.dq)[1:-1].max(), np.abs(fdd - ref.ddq)[1:-1].max()) < 1e-4


def test_multi_step_holds_each_setpoint_for_its_duration():
    ref = multi_step([[1.0], [2.0], [3.0]], [0.5, 0.25, 0.25], 0.05)
    assert ref.q[:, 0].tolist() == [1.0] * 10 + [2.0] * 5 + [3.0] * 6


def test_sinusoid_derivatives_are_exact():
    ref = sinusoid(0.4, 0.5, 2.0, 1e-3, offset=0.1, phase=0.3)
    w = 2 * np.pi * 0.5
    assert np.allclose(ref.ddq[:, 0], -w**2 * (ref.q[:, 0] - 0.1), atol=1e-12)


@pytest.mark.parametrize("make", [
    lambda: circle([0.3, 0.1, 0.2], 0.1, 2.0, 1e-3, timing="cubic"),
    lambda: spiral_to_circle([0.3, 0.1, 0.2], 0.0, 0.1, 1.0, 1.0, 1e-3),
    lambda: square([0.3, 0.1, 0.2], 0.2, 0.5, 1e-3),
])
def test_task_paths_have_consistent_analytic_derivatives(make):
    p = make()
    v = np.gradient(p.x, p.t, axis=0)
    a = np.gradient(p.dx, p.t, axis=0)
    assert max(np.abs(v - p.dx)[1:-1].max(), np.abs(a - p.ddx)[2:-2].max() * 1e-2) < 1e-3


def test_spiral_ends_on_the_circle():
    p = spiral_to_circle([0, 0, 0], 0.0, 0.1, 1.0, 1.0, 1e-3)
    r = np.linalg.norm(p.x[:, :2], axis=1)
    assert abs(r[0]) < 1e-12
    assert np.allclose(r[p.t >= 1.0], 0.1, atol=1e-12)


def test_square_visits_its_four_corners():
    p = square([0, 0, 0], 0.2, 0.5, 1e-2)
    idx = [0, 50, 100, 150, 200]
    assert np.allclose(np.abs(p.x[idx, :2]), 0.1, atol=1e-12)


def test_scara_ik_out_of_reach_names_the_point():
    with pytest.raises(IKError) as raised:
        scara_ik([0.2, 0.5], [0.0, 0.0], thesis.SCARA["l1"], thesis.SCARA["l2"])
    assert raised.value.point == 1
    assert raised.value.position == (0.5, 0.0)


def test_mico_eq_3_5_inverts_the_urdf_forward_kinematics():
    r = robot("mico4dof")
    p = thesis.MICO
    rng = np.random.default_rng(4)
    worst = 0.0
    for _ in range(50):
        q = np.array([rng.uniform(-3, 3), rng.uniform(-1.5, 0.0), rng.uniform(-1.4, 1.4), 0.0])
        x = np.array(r.fk(q))[:3, 3]
        qi = mico_ik(*x, p["l1"], p["l2"], p["l3"], p["l4"])
        worst = max(worst, float(np.linalg.norm(np.array(r.fk([*qi, 0.0]))[:3, 3] - x)))
    assert worst < 1e-12


def test_mico_ik_out_of_reach():
    p = thesis.MICO
    with pytest.raises(IKError) as raised:
        mico_ik(2.0, 0.0, 0.3, p["l1"], p["l2"], p["l3"], p["l4"])
    assert raised.value.position == (2.0, 0.0, 0.3)
    assert raised.value.problem.startswith("is out of reach")


@pytest.mark.parametrize("method", ["ipopt", "newton"])
def test_numerical_ik_reaches_points_on_a_path(method):
    r = robot("puma560")
    path = circle([0.45, 0.15, 0.25], 0.05, 1.0, 0.05)
    q = NumericalIK(r, joints=[0, 1, 2], method=method).solve(path.x, q_start=[0, 0.43, -0.25, 0, 0, 0])
    x = np.array([np.array(r.fk(qk))[:3, 3] for qk in q])
    assert np.abs(x - path.x).max() < 1e-6


def test_numerical_ik_unreachable_point_is_named():
    with pytest.raises(IKError) as raised:
        NumericalIK(robot("puma560"), joints=[0, 1, 2]).solve([[0.45, 0.15, 0.25], [3.0, 0.0, 0.0]],
                                                                q_start=[0, 0.43, -0.25, 0, 0, 0])
    assert raised.value.point == 1
    assert raised.value.position == (3.0, 0.0, 0.0)


def test_task_to_joint_velocities_map_to_task_velocities():
    r = robot("puma560")
    path = circle([0.45, 0.15, 0.25], 0.05, 1.0, 0.01)
    q = NumericalIK(r, joints=[0, 1, 2], method="newton").solve(path.x, q_start=[0, 0.43, -0.25, 0, 0, 0])
    ref = task_to_joint(r, path, q, joints=[0, 1, 2])
    v = np.array([np.array(r.jacobian(ref.q[k]))[:3] @ ref.dq[k] for k in range(len(ref))])
    fd = np.gradient(ref.dq, ref.t, axis=0)
    assert np.abs(v - path.dx).max() < 1e-9
    assert np.abs(fd - ref.ddq)[2:-2].max() < 1e-2


def test_window_longer_than_reference_is_an_error():
    ref = sinusoid(0.1, 1.0, 0.05, 0.01)
    with pytest.raises(errors.InputError) as raised:
        ref.window(0, 10)
    assert raised.value.field == "horizon"
    assert raised.value.value == 10


@pytest.mark.parametrize("Ts", [0.0, -0.01, float("nan")])
def test_non_positive_sampling_time(Ts):
    with pytest.raises(errors.InputError) as raised:
        sinusoid(0.1, 1.0, 1.0, Ts)
    assert raised.value.field == "Ts"


def test_the_ik_stops_at_a_finite_lower_joint_limit():
    """The 2-DoF arm's joint limits are +-pi: the nearest solution to fk(-3.3, 0.4) from a start at
    (-3.1, 0.4) lies past joint 1's lower limit; the solver returns the elbow-mirrored one inside."""
    r = symctl.load_robot("planar2dof")
    ik = NumericalIK(r)
    target = np.asarray(r.fk([-3.3, 0.4]))[:3, 3]
    q = ik.solve(target[None], q_start=[-3.1, 0.4])[0]
    lo = r.position_limits[:, 0]
    assert bool(np.all(q >= lo - 1e-9))
    assert float(np.linalg.norm(np.asarray(r.fk(q))[:3, 3] - target)) < 1e-6


def test_the_ik_starts_from_the_given_configuration():
    """Two solutions (elbow up / down) reach the same point: the one near q_start is returned."""
    r = symctl.load_robot("planar2dof")
    ik = NumericalIK(r)
    q_true = np.array([0.3, 0.9])
    target = np.asarray(r.fk(q_true))[:3, 3]
    mirrored = ik.solve(target[None], q_start=[0.3 + 0.9, -0.9])[0]
    near = ik.solve(target[None], q_start=[0.35, 0.85])[0]
    assert np.allclose(near, q_true, atol=1e-5)
    assert bool(mirrored[1] < 0)


def test_the_window_past_the_end_holds_the_last_sample():
    from symctl.traj import sinusoid

    ref = sinusoid(0.5, 1.0, 0.1, 0.01, offset=[0.0])  # consecutive samples differ
    K = len(ref.t)
    w = ref.window(K - 2, 3)
    assert w[:, 0].tolist() == [float(ref.q[-1, 0])] * 3
    assert float(ref.q[-1, 0]) != float(ref.q[-2, 0])
