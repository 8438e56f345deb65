"""References against values written out in the test (issue 10): sample-by-sample set-points,
the sinusoid's closed form, polynomial moves at their symmetric midpoint, circle / spiral /
square geometry (radius, plane, angle swept, speed, corners), windows and embedding."""

import numpy as np
import pytest

from symctl.traj import Reference, circle, multi_step, point_to_point, sinusoid, spiral_to_circle, square
from symctl.traj.joint import time_grid
from symctl.traj.task import time_law

TS = 0.125  # exact in binary: sample times are exact, so a < / <= slip at an edge is visible


def test_time_grid_has_duration_over_ts_plus_one_samples_and_ends_at_the_duration():
    t = time_grid(1.0, TS)
    assert len(t) == 9
    assert t[0] == 0.0
    assert t[-1] == 1.0
    assert float(np.max(np.abs(np.diff(t) - TS))) == 0.0


def test_multi_step_values_sample_by_sample():
    ref = multi_step([[1.0, -1.0], [2.0, 0.5], [3.0, 0.0]], [0.25, 0.5, 0.25], TS)
    # edges at 0.25 and 0.75 s: the new set-point starts exactly at its edge
    want = [[1.0, -1.0], [1.0, -1.0], [2.0, 0.5], [2.0, 0.5], [2.0, 0.5], [2.0, 0.5], [3.0, 0.0], [3.0, 0.0],
            [3.0, 0.0]]
    assert ref.q.tolist() == want
    assert float(np.abs(ref.dq).max()) == 0.0
    assert float(np.abs(ref.ddq).max()) == 0.0
    assert ref.name == "multi-step"
    assert ref.Ts == TS
    assert ref.meta["durations"] == [0.25, 0.5, 0.25]


def test_sinusoid_equals_its_closed_form_per_joint():
    A, f, off, ph = np.array([0.5, 2.0]), np.array([0.5, 2.0]), np.array([0.1, -0.2]), np.array([0.0, 0.7])
    ref = sinusoid(A, f, 2.0, TS, offset=off, phase=ph)
    t = np.arange(17) * TS
    q = np.stack([off[j] + A[j] * np.sin(2 * np.pi * f[j] * t + ph[j]) for j in range(2)], axis=1)
    dq = np.stack([A[j] * 2 * np.pi * f[j] * np.cos(2 * np.pi * f[j] * t + ph[j]) for j in range(2)], axis=1)
    ddq = np.stack([-A[j] * (2 * np.pi * f[j]) ** 2 * np.sin(2 * np.pi * f[j] * t + ph[j]) for j in range(2)], axis=1)
    err = max(np.abs(ref.q - q).max(), np.abs(ref.dq - dq).max(), np.abs(ref.ddq - ddq).max())
    assert ref.q.shape == (17, 2)
    assert err < 1e-12


def test_sinusoid_broadcasts_a_scalar_amplitude_over_the_joints_of_the_offset():
    ref = sinusoid(1.0, 0.25, 1.0, TS, offset=[0.0, 1.0, 2.0])
    assert ref.n == 3
    assert float(ref.q[2, 2]) == 2.0 + np.sin(2 * np.pi * 0.25 * 0.25)
    assert float(ref.q[2, 0]) == np.sin(2 * np.pi * 0.25 * 0.25)


@pytest.mark.parametrize("kind, peak_speed", [("cubic", 1.5), ("quintic", 1.875)])
def test_point_to_point_midpoint_peak_speed_and_hold(kind, peak_speed):
    """Rest to rest from 0 to 1 in 1 s: q(0.5) = 0.5 by symmetry; peak speed 3/2 (cubic) or 15/8
    (quintic) at the midpoint; after the move the position is held at qf with zero derivatives."""
    ref = point_to_point([0.0], [1.0], 1.0, TS, kind=kind, hold=0.5)
    mid = 4  # t = 0.5
    assert len(ref) == 13
    assert abs(ref.q[mid, 0] - 0.5) < 1e-15
    assert abs(ref.dq[mid, 0] - peak_speed) < 1e-12
    assert ref.q[0, 0] == 0.0
    assert ref.dq[0, 0] == 0.0
    assert abs(ref.q[8, 0] - 1.0) < 1e-14
    assert ref.q[-1, 0] == ref.q[8, 0]
    assert float(np.abs(ref.dq[9:]).max()) == 0.0
    assert float(np.abs(ref.ddq[9:]).max()) == 0.0


@pytest.mark.parametrize("kind", ["linear", "cubic", "quintic"])
def test_time_laws_go_from_0_to_1_and_their_derivatives_are_those_of_the_polynomial(kind):
    tau = np.linspace(0, 1, 11)
    s, ds, dds = time_law(tau, kind)
    poly = {"linear": [0, 1], "cubic": [0, 0, 3, -2], "quintic": [0, 0, 0, 10, -15, 6]}[kind]
    P = np.polynomial.Polynomial(poly)
    assert s[0] == 0.0
    assert s[-1] == 1.0
    assert np.allclose(s, P(tau), atol=1e-15)
    assert np.allclose(ds, P.deriv()(tau), atol=1e-13)
    assert np.allclose(dds, P.deriv(2)(tau), atol=1e-12)


def test_time_law_clips_outside_the_unit_interval():
    s, _, _ = time_law(np.array([-0.5, 1.5]), "cubic")
    assert s.tolist() == [0.0, 1.0]


def test_circle_radius_plane_angle_and_speed():
    c, r, T, turns = np.array([0.3, -0.1, 0.5]), 0.2, 2.0, 1.5
    path = circle(c, r, T, TS, turns=turns, normal=(0, 1, 1), phase=0.3)
    n = np.array([0, 1, 1]) / np.sqrt(2)
    rel = path.x - c
    speed = np.linalg.norm(path.dx, axis=1)
    # the angle swept between consecutive samples, summed: 2 pi turns (linear time law)
    cosang = np.sum(rel[1:] * rel[:-1], axis=1) / r**2
    swept = float(np.sum(np.arccos(np.clip(cosang, -1, 1))))
    assert (float(np.abs(np.linalg.norm(rel, axis=1) - r).max()) < 1e-15, float(np.abs(rel @ n).max()) < 1e-15,
            abs(swept - 2 * np.pi * turns) < 1e-12, float(np.abs(speed - 2 * np.pi * turns * r / T).max()) < 1e-13,
            float(np.abs(path.ddx @ n).max()) < 1e-12, path.meta["turns"]) == (True,) * 5 + (1.5,)


def test_circle_phase_sets_the_starting_point_and_cubic_timing_starts_and_stops_at_rest():
    a = circle([0, 0, 0], 1.0, 1.0, TS, phase=0.0)
    b = circle([0, 0, 0], 1.0, 1.0, TS, phase=np.pi, timing="cubic")
    assert np.allclose(a.x[0], -b.x[0], atol=1e-15)
    assert float(np.abs(b.dx[[0, -1]]).max()) < 1e-15
    assert float(np.abs(a.dx[0]).max()) > 1.0


def test_spiral_radius_follows_the_quintic_law_then_stays_and_the_angle_rate_is_constant():
    c, r0, r1, Tsp, Tc, tps = np.zeros(3), 0.05, 0.15, 1.0, 1.0, 0.5
    path = spiral_to_circle(c, r0, r1, Tsp, Tc, TS, turns_per_second=tps)
    t = path.t
    s = np.clip(t / Tsp, 0, 1)
    radius = r0 + (r1 - r0) * (10 * s**3 - 15 * s**4 + 6 * s**5)
    ang = np.unwrap(np.arctan2(path.x[:, 1], path.x[:, 0]) - np.arctan2(path.x[0, 1], path.x[0, 0]))
    assert float(np.abs(np.linalg.norm(path.x, axis=1) - radius).max()) < 1e-15
    assert float(np.abs(ang - 2 * np.pi * tps * t).max()) < 1e-12
    assert float(np.abs(path.x[:, 2]).max()) == 0.0
    assert len(t) == 17


def test_spiral_velocity_is_the_derivative_of_its_position():
    path = spiral_to_circle([0.1, 0.2, 0.3], 0.03, 0.1, 0.5, 0.5, 1e-4, turns_per_second=1.0)
    fd = (path.x[2:] - path.x[:-2]) / 2e-4
    fdd = (path.x[2:] - 2 * path.x[1:-1] + path.x[:-2]) / 1e-8
    assert float(np.abs(fd - path.dx[1:-1]).max()) < 1e-6
    assert float(np.abs(fdd - path.ddx[1:-1]).max()) < 1e-3


def test_square_corners_side_lengths_and_stops():
    c, side, T = np.array([0.5, 0.0, 0.2]), 0.4, 0.5
    path = square(c, side, T, TS)
    k = [0, 4, 8, 12, 16]  # corners every side_time = 4 samples
    corners = path.x[k] - c
    sides = np.linalg.norm(np.diff(path.x[k], axis=0), axis=1)
    assert (np.allclose(np.abs(corners[:, :2]), side / 2, atol=1e-15), np.allclose(sides, side, atol=1e-15),
            np.allclose(path.x[0], path.x[-1], atol=1e-15), float(np.abs(path.dx[k]).max()) < 1e-15,
            float(np.abs(path.x[:, 2] - c[2]).max()) < 1e-15,
            abs(np.linalg.norm(path.dx[2]) - 1.875 * side / T) < 1e-12) == (True,) * 6


def test_window_holds_the_last_sample_past_the_end_and_starts_after_k():
    ref = multi_step([[1.0], [2.0], [3.0]], [0.25, 0.25, 0.25], TS)  # 7 samples
    assert ref.window(0, 3).ravel().tolist() == [1.0, 2.0, 2.0]
    assert ref.window(4, 4).ravel().tolist() == [3.0, 3.0, 3.0, 3.0]
    assert ref.window(2, 3, start=0).ravel().tolist() == [2.0, 2.0, 3.0, 3.0]


def test_with_joints_embeds_the_moving_joints_and_holds_the_others():
    ref = sinusoid([1.0, 2.0], 1.0, 0.5, TS)
    big = ref.with_joints(4, [1, 3], [0.1, 0.2, 0.3, 0.4])
    assert big.n == 4
    assert np.array_equal(big.q[:, [1, 3]], ref.q)
    assert np.array_equal(big.dq[:, [1, 3]], ref.dq)
    assert np.array_equal(big.ddq[:, [1, 3]], ref.ddq)
    assert big.q[:, 0].tolist() == [0.1] * 5
    assert big.q[:, 2].tolist() == [0.3] * 5
    assert float(np.abs(big.dq[:, [0, 2]]).max()) == 0.0
    assert big.meta["joints"] == [1, 3]


def test_reference_properties():
    ref = Reference(np.arange(4) * 0.5 + 1.0, np.zeros((4, 2)), np.zeros((4, 2)), np.zeros((4, 2)))
    one = Reference(np.array([0.0]), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)))
    assert ref.n == 2
    assert ref.Ts == 0.5
    assert len(ref) == 4
    assert one.Ts == 0.0


@pytest.mark.parametrize("elbow", [1, -1])
def test_scara_ik_is_inverted_by_the_planar_forward_kinematics_written_out(elbow):
    """x = l1 cos q1 + l2 cos(q1 + q2), y = l1 sin q1 + l2 sin(q1 + q2); q2 has the elbow's sign."""
    from symctl.traj import scara_ik

    l1, l2 = 0.4, 0.3
    rng = np.random.default_rng(0)
    rad = rng.uniform(0.15, 0.65, 20)
    ang = rng.uniform(-np.pi, np.pi, 20)
    x, y = rad * np.cos(ang), rad * np.sin(ang)
    q1, q2 = scara_ik(x, y, l1, l2, elbow=elbow)
    fx, fy = l1 * np.cos(q1) + l2 * np.cos(q1 + q2), l1 * np.sin(q1) + l2 * np.sin(q1 + q2)
    assert max(np.abs(fx - x).max(), np.abs(fy - y).max()) < 1e-12
    assert bool(np.all(np.sign(q2) == elbow))


def test_scara_ik_reaches_the_workspace_boundary_without_error():
    from symctl.traj import scara_ik

    q1, q2 = scara_ik(np.array([0.7, 0.0]), np.array([0.0, 0.1]), 0.4, 0.3)
    assert abs(float(q2[0])) < 1e-7
    assert abs(float(q1[0])) < 1e-7
    assert abs(abs(float(q2[1])) - np.pi) < 1e-7


def test_task_to_joint_velocity_and_acceleration_of_the_planar_arm_by_hand():
    """2-link planar arm (the URDF's link lengths): dq = J^-1 dx and ddq = J^-1 (ddx - Jdot dq)
    with J and Jdot written out."""
    from helpers import robot

    from symctl.traj import TaskPath, task_to_joint

    arm = robot("planar2dof")
    q = np.array([[0.3, 0.8], [0.35, 0.75]])
    dq_true = np.array([[0.5, -0.4], [0.2, 0.1]])
    ddq_true = np.array([[1.0, 2.0], [-0.5, 0.3]])
    fk = np.array([np.asarray(arm.fk(qk))[:3, 3] for qk in q])  # end-effector position
    J = np.asarray(arm.jacobian(q[0]))[0:3, :]
    # a consistent path at q: dx = J dq, ddx = J ddq + Jdot dq (Jdot by central differences in time)
    path_dx = np.array([np.asarray(arm.jacobian(qk))[0:3, :] @ v for qk, v in zip(q, dq_true)])
    h = 1e-6
    Jd = [(np.asarray(arm.jacobian(qk + h * v))[0:3, :] - np.asarray(arm.jacobian(qk - h * v))[0:3, :]) / (2 * h)
          for qk, v in zip(q, dq_true)]
    path_ddx = np.array([np.asarray(arm.jacobian(qk))[0:3, :] @ a + Jdk @ v
                         for qk, a, v, Jdk in zip(q, ddq_true, dq_true, Jd)])
    path = TaskPath(np.array([0.0, 0.01]), fk, path_dx, path_ddx, name="by hand", meta={"kind": "test"})
    ref = task_to_joint(arm, path, q)
    named = task_to_joint(arm, path, q, frame=arm.ee_frame, name="renamed")
    assert J.shape == (3, 2)
    assert float(np.abs(ref.dq - dq_true).max()) < 1e-9
    assert float(np.abs(ref.ddq - ddq_true).max()) < 1e-6
    assert ref.meta == {"kind": "test", "joints": [0, 1]}
    assert ref.name == "by hand"
    assert ref.x is path.x or np.array_equal(ref.x, path.x)
    assert named.name == "renamed"
    assert float(np.abs(named.ddq - ref.ddq).max()) < 1e-12


def test_circle_starts_where_its_documented_plane_basis_says():
    """In-plane basis: u = n x e_x / |n x e_x| (n x e_y when |n_x| >= 0.9), v = n x u; the circle
    starts at center + r (cos(phase) u + sin(phase) v) and moves along -sin u + cos v."""
    c = np.array([1.0, 2.0, 3.0])
    z = circle(c, 0.5, 1.0, TS, normal=(0, 0, 2))                    # u = e_y, v = -e_x
    zp = circle(c, 0.5, 1.0, TS, normal=(0, 0, 1), phase=np.pi / 2)  # starts at c + r v
    x = circle(c, 0.5, 1.0, TS, normal=(3, 0, 0))                    # u = e_z, v = -e_y
    assert (np.allclose(z.x[0], c + [0, 0.5, 0], atol=1e-15), np.allclose(zp.x[0], c + [-0.5, 0, 0], atol=1e-15),
            np.allclose(x.x[0], c + [0, 0, 0.5], atol=1e-15), bool(z.dx[0] @ [-1, 0, 0] > 0),
            bool(x.dx[0] @ [0, -1, 0] > 0)) == (True,) * 5


def test_default_names_and_meta_of_every_reference():
    from symctl.traj import point_to_point

    c, s, sq = circle([0, 0, 0], 0.1, 1.0, TS, turns=2.0), spiral_to_circle([0, 0, 0], 0.0, 0.1, 0.5, 0.5, TS), \
        square([0, 0, 0], 0.1, 0.25, TS)
    ms, sn = multi_step([[0.0]], [0.5], TS), sinusoid([0.5], [1.0], 0.5, TS, offset=[0.1], phase=[0.2])
    p2p = point_to_point([0.0], [1.0], 0.5, TS, kind="cubic", hold=0.25)
    assert c.name == "circle"
    assert c.meta["kind"] == "circle"
    assert c.meta["radius"] == 0.1
    assert c.meta["turns"] == 2.0
    assert c.meta["timing"] == "linear"
    assert c.meta["normal"] == [0.0, 0.0, 1.0]
    assert s.name == "spiral-to-circle"
    assert s.meta["kind"] == "spiral_to_circle"
    assert s.meta["r_start"] == 0.0
    assert s.meta["turns_per_second"] == 0.25
    assert sq.name == "square"
    assert sq.meta["kind"] == "square"
    assert sq.meta["side"] == 0.1
    assert sq.meta["timing"] == "quintic"
    assert ms.name == "multi-step"
    assert ms.meta["kind"] == "multi_step"
    assert ms.meta["setpoints"] == [[0.0]]
    assert sn.name == "sinusoid"
    assert sn.meta["kind"] == "sinusoid"
    assert sn.meta["amplitude"] == [0.5]
    assert sn.meta["frequency_hz"] == [1.0]
    assert sn.meta["offset"] == [0.1]
    assert sn.meta["phase"] == [0.2]
    assert p2p.name == "cubic point-to-point"
    assert p2p.meta["kind"] == "cubic"
    assert p2p.meta["q0"] == [0.0]
    assert p2p.meta["qf"] == [1.0]
    assert p2p.meta["duration"] == 0.5
    assert p2p.meta["hold"] == 0.25


def test_numerical_ik_holds_the_fixed_joints_reaches_a_named_frame_and_prints_nothing(capfd):
    """The joints that do not move stay at q_fixed (the FK is evaluated with them); a named frame
    is reached instead of the end-effector; IPOPT's banner and iteration log stay silent."""
    from helpers import robot

    from symctl.traj.ik import NumericalIK

    r = robot("puma560")
    q_fixed = np.array([0.0, 0.0, 0.0, 0.3, -0.4, 0.5])
    q_goal = np.array([0.2, 0.5, -0.3, 0.3, -0.4, 0.5])
    x = np.array(r.fk(q_goal))[:3, 3]
    x5 = np.array(r.fk_frame("link5")(q_goal))[:3, 3]
    capfd.readouterr()
    q = NumericalIK(r, joints=[0, 1, 2], q_fixed=q_fixed).solve([x], q_start=[0.1, 0.4, -0.2, 0, 0, 0])
    q5 = NumericalIK(r, joints=[0, 1, 2], q_fixed=q_fixed, frame="link5").solve([x5], q_start=[0.1, 0.4, -0.2, 0, 0, 0])
    out = capfd.readouterr()
    assert q[0, 3:].tolist() == [0.3, -0.4, 0.5]
    assert float(np.abs(np.array(r.fk(q[0]))[:3, 3] - x).max()) < 1e-6
    assert float(np.abs(np.array(r.fk_frame("link5")(q5[0]))[:3, 3] - x5).max()) < 1e-6
    assert out.out == ""
    assert out.err == ""


def test_numerical_ik_refuses_a_joint_index_equal_to_the_joint_count():
    from helpers import robot

    from symctl import errors
    from symctl.traj.ik import NumericalIK

    with pytest.raises(errors.InputError) as raised:
        NumericalIK(robot("planar2dof"), joints=[0, 2])
    assert raised.value.field == "joints"
    assert raised.value.value == [0, 2]
    assert "indices in [0, 1]" in raised.value.expected


def test_newton_ik_solves_a_smooth_path_without_ipopt_and_ipopt_ik_calls_it_per_point():
    """method="newton": damped Gauss-Newton from the previous solution, IPOPT only where it fails
    (the speed-up the docstring promises); method="ipopt": one IPOPT solve per point."""
    from helpers import robot

    from symctl.traj.ik import NumericalIK

    r = robot("puma560")
    path = circle([0.45, 0.15, 0.25], 0.05, 1.0, 0.05)
    start = [0.0, 0.43, -0.25, 0.0, 0.0, 0.0]
    counts = {}
    for method in ("newton", "ipopt"):
        ik = NumericalIK(r, joints=[0, 1, 2], method=method)
        inner, n = ik._solver, [0]

        def counted(*a, _inner=inner, _n=n, **kw):
            _n[0] += 1
            return _inner(*a, **kw)

        ik._solver = counted
        first = ik.solve(path.x[:1], q_start=start)  # from afar: may need IPOPT
        n[0] = 0
        q = ik.solve(path.x, q_start=first[0])         # along the path: the counted solves
        x = np.array([np.array(r.fk(qk))[:3, 3] for qk in q])
        counts[method] = (n[0], float(np.abs(x - path.x).max()) < 1e-6)
    assert counts["newton"][1] == True
    assert counts["ipopt"][1] == True
    assert counts["ipopt"][0] == len(path.x)
    assert counts["newton"][0] == 0


def test_ik_start_may_be_the_moving_joints_only_or_a_full_configuration():
    from helpers import robot

    from symctl.traj.ik import NumericalIK

    r = robot("puma560")
    x = np.array(r.fk(np.array([0.2, 0.5, -0.3, 0, 0, 0])))[:3, 3]
    ik = NumericalIK(r, joints=[0, 1, 2])
    a = ik.solve([x], q_start=[0.1, 0.4, -0.2, 0, 0, 0])
    b = ik.solve([x], q_start=[0.1, 0.4, -0.2])
    assert float(np.abs(a - b).max()) < 1e-9


def test_mico_ik_on_the_workspace_boundary_is_finite_and_exact():
    """Fully stretched (R = l2 + l3 + l4) and folded (R = |l2 - l3 - l4|) arms: the acos / asin
    arguments are +-1 up to rounding, which the clipping absorbs."""
    from symctl.traj import mico_ik

    l1, l2, l3, l4 = 0.2755, 0.41, 0.2073, 0.1038
    L = l3 + l4
    ang = np.array([0.3, 1.1, -0.7])
    pts = []
    for R in (l2 + L, abs(l2 - L)):
        for a in ang:
            pts.append([R * np.cos(a) * np.cos(0.4), R * np.cos(a) * np.sin(0.4), l1 + R * np.sin(a)])
    pts = np.array(pts)
    q1, q2, q3 = mico_ik(pts[:, 0], pts[:, 1], pts[:, 2], l1, l2, l3, l4)
    assert bool(np.all(np.isfinite(np.concatenate([q1, q2, q3]))))
    assert np.allclose(np.abs(q3[:3]), np.pi / 2, atol=1e-6)
    assert np.allclose(np.abs(q3[3:]), np.pi / 2, atol=1e-6)


def test_square_every_sample_and_its_acceleration_by_the_quintic_law():
    c, side, T = np.array([0.5, 0.0, 0.2]), 0.4, 0.5
    path = square(c, side, T, TS)
    h = side / 2
    # normal z: u = e_y, v = -e_x, so (a, b) = (-1, -1) is c + h (-e_y + e_x)
    corners = np.array([c + h * (a * np.array([0, 1, 0]) + b * np.array([-1, 0, 0]))
                        for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))])
    want_x, want_ddx = [], []
    for t in path.t:
        seg = min(int(t // T), 3)
        tau = min((t - seg * T) / T, 1.0)
        s_, dds = 10 * tau**3 - 15 * tau**4 + 6 * tau**5, 60 * tau - 180 * tau**2 + 120 * tau**3
        D = corners[seg + 1] - corners[seg]
        want_x.append(corners[seg] + s_ * D)
        want_ddx.append(dds / T**2 * D)
    assert len(path.t) == 17
    assert float(np.abs(path.x - want_x).max()) < 1e-15
    assert float(np.abs(path.ddx - want_ddx).max()) < 1e-12


def test_circle_in_an_oblique_plane_keeps_its_radius():
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    path = circle([0.0, 0.0, 0.0], 0.3, 1.0, TS, normal=(1, 2, 2))
    assert float(np.abs(np.linalg.norm(path.x, axis=1) - 0.3).max()) < 1e-15
    assert float(np.abs(path.x @ n).max()) < 1e-15


def test_sinusoid_defaults_per_joint_frequencies_and_zero_frequency():
    a = sinusoid(1.0, 1.0, 1.0, TS)                       # offset 0, phase 0: starts at 0
    b = sinusoid(1.0, [0.5, 1.0], 1.0, TS)                # two joints from the frequencies
    c = sinusoid([0.3], 0.0, 1.0, TS, offset=[0.2], phase=[np.pi / 2])  # f = 0: constant
    assert a.q[0, 0] == 0.0
    assert b.n == 2
    assert float(b.q[2, 0]) == np.sin(2 * np.pi * 0.5 * 0.25)
    assert float(b.q[2, 1]) == np.sin(2 * np.pi * 1.0 * 0.25)
    assert float(np.ptp(c.q)) == 0.0
    assert float(c.q[0, 0]) == 0.5


def test_cubic_move_keeps_its_acceleration_at_the_final_sample_of_the_move():
    """The cubic's acceleration at t = T is -6 (qf - q0) / T^2 (it is zero only after the move)."""
    ref = point_to_point([0.0], [1.0], 1.0, TS, kind="cubic", hold=0.25)
    assert abs(ref.ddq[8, 0] + 6.0) < 1e-12
    assert ref.ddq[9, 0] == 0.0
    assert ref.ddq[0, 0] == 6.0


def test_circle_with_a_cubic_time_law_has_the_acceleration_of_its_position():
    path = circle([0.1, 0.2, 0.3], 0.2, 1.0, 1e-4, turns=2.0, timing="cubic", normal=(1, 2, 2))
    fdd = (path.x[2:] - 2 * path.x[1:-1] + path.x[:-2]) / 1e-8
    fd = (path.x[2:] - path.x[:-2]) / 2e-4
    assert float(np.abs(fd - path.dx[1:-1]).max()) < 1e-5
    assert float(np.abs(fdd - path.ddx[1:-1]).max()) < 1e-2


def test_every_path_records_its_whole_definition():
    c = circle([1, 2, 3], 0.1, 1.0, TS, turns=2.0, normal=(0, 1, 0), timing="cubic")
    s = spiral_to_circle([1, 2, 3], 0.02, 0.1, 0.5, 0.5, TS, turns_per_second=0.5, normal=(0, 0, 2))
    q = square([1, 2, 3], 0.2, 0.25, TS, normal=(1, 0, 0), timing="cubic")
    p = sinusoid(1.0, 0.5, 1.0, TS, phase=[0.0, 0.5, 1.0])  # the joint count from the phases alone
    assert c.meta == ({"kind": "circle", "center": [1.0, 2.0, 3.0], "radius": 0.1, "turns": 2.0, "duration": 1.0,
         "normal": [0.0, 1.0, 0.0], "timing": "cubic"})
    assert s.meta == ({"kind": "spiral_to_circle", "center": [1.0, 2.0, 3.0], "r_start": 0.02, "radius": 0.1, "spiral_time": 0.5,
         "circle_time": 0.5, "turns_per_second": 0.5, "normal": [0.0, 0.0, 2.0]})
    assert q.meta == ({"kind": "square", "center": [1.0, 2.0, 3.0], "side": 0.2, "side_time": 0.25, "normal": [1.0, 0.0, 0.0],
         "timing": "cubic"})
    assert p.n == 3


@pytest.mark.parametrize("scale, reachable", [(1 + 1e-13, True), (1 + 1e-6, False)])
def test_closed_form_iks_round_off_at_the_boundary_and_refuse_just_beyond_it(scale, reachable):
    """A point 1e-13 beyond full stretch is round-off (accepted, finite angles); 1e-6 beyond is
    out of reach (IKError naming the point)."""
    from symctl.traj import IKError, mico_ik, scara_ik

    l1, l2 = 0.4, 0.3
    x = np.array([(l1 + l2) * scale])
    L1, L2, L3, L4 = 0.2755, 0.41, 0.2073, 0.1038
    R = (L2 + L3 + L4) * scale
    calls = [lambda: scara_ik(x, np.zeros(1), l1, l2),
             lambda: mico_ik(np.array([R]), np.zeros(1), np.array([L1]), L1, L2, L3, L4)]
    out = []
    for call in calls:
        try:
            out.append(bool(np.all(np.isfinite(np.concatenate(call())))))
        except IKError as exc:
            out.append("point 0" in str(exc) and "out of reach" in str(exc) and "refused")
    assert out == ([True, True] if reachable else ["refused", "refused"])


def test_task_to_joint_of_the_first_joint_only_and_of_another_frame():
    from helpers import robot

    from symctl.traj import TaskPath, task_to_joint

    arm = robot("planar2dof")
    q = np.array([[0.3, 0.8], [0.32, 0.8]])
    J = np.asarray(arm.jacobian_frame("link2")(q[0]))[0:3, :]
    dx = np.array([J[:, 0] * 0.7, J[:, 0] * 0.7])  # only joint 1 moves
    path = TaskPath(np.array([0.0, 0.01]), np.zeros((2, 3)), dx, np.zeros((2, 3)))
    ref = task_to_joint(arm, path, q, joints=[0], frame="link2")
    assert np.allclose(ref.dq[0], [0.7, 0.0], atol=1e-12)
    assert ref.meta["joints"] == [0]
    assert float(np.abs(ref.dq[:, 1]).max()) == 0.0
