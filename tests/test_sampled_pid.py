"""Sampled-loop PID check: closed-form discrete characteristic polynomial, simulated growth rates."""

import json

import numpy as np
import pytest

import symctl
from symctl import errors
from symctl.control import PID
from symctl.sim import simulate
from symctl.stability import check_sampled_pid
from symctl.traj import multi_step


def _one_dof(tmp_path, izz=0.1, damping=0.0):
    text = f"""<?xml version="1.0"?><robot name="inertia"><link name="base"/>
<link name="arm"><inertial><origin xyz="0 0 0"/><mass value="1.0"/>
<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="{izz}"/></inertial></link>
<joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
<limit lower="-3" upper="3" effort="100" velocity="10"/><dynamics damping="{damping}" friction="0"/></joint></robot>"""
    p = tmp_path / "inertia.urdf"
    p.write_text(text)
    return symctl.load_robot(p, armature=False)


@pytest.mark.parametrize("kp, kd, Ts", [(40.0, 0.5, 0.01), (400.0, 3.0, 0.01), (40.0, 0.0, 0.05), (5.0, 2.0, 0.02)])
def test_pd_on_a_pure_inertia_matches_the_closed_form_polynomial(tmp_path, kp, kd, Ts):
    """1-DoF inertia m, ZOH: x+ = [[1, Ts], [0, 1]] x + [Ts^2/2m, Ts/m] u; u = -(kp + kd/Ts) q + kd/Ts q_prev.
    By hand (state (q, dq, q_prev)): det(zI - Acl) = z^3 + (aK - 2) z^2 + (1 + aK - a Kd') z - a Kd',
    a = Ts^2 / 2m, K = kp + Kd', Kd' = kd / Ts (the z-factor of the e_prev state drops when kd = 0)."""
    r = _one_dof(tmp_path)
    m = float(r.mass_matrix(np.zeros(1)))
    a, Kd = Ts**2 / (2 * m), kd / Ts
    K = kp + Kd
    expect = np.roots([1, a * K - 2, 1 + a * K - a * Kd, -a * Kd])
    if kd == 0:
        expect = expect[np.abs(expect) > 1e-12]
    rep = check_sampled_pid(r, kp, 0.0, kd, Ts)
    assert np.allclose(np.sort_complex(rep.poles), np.sort_complex(expect), atol=1e-9)


def test_viscous_damping_enters_the_continuous_model(tmp_path):
    r = _one_dof(tmp_path, izz=0.15, damping=0.3)
    m = float(r.mass_matrix(np.zeros(1)))
    rep = check_sampled_pid(r, 10.0, 0.0, 0.0, 0.01)
    assert np.allclose(rep.A, [[0, 1], [0, -0.3 / m]], atol=1e-12) and np.allclose(rep.B, [[0], [1 / m]], atol=1e-12)


def test_zoh_is_exact_for_a_double_integrator(tmp_path):
    r = _one_dof(tmp_path)
    m = float(r.mass_matrix(np.zeros(1)))
    rep = check_sampled_pid(r, 1.0, 0.0, 0.0, 0.05)
    assert np.allclose(rep.Ad, [[1, 0.05], [0, 1]], atol=1e-12) and np.allclose(rep.Bd, [[0.05**2 / (2 * m)], [0.05 / m]])


def _growth(robot, kp, ki, kd, Ts, dur=4.0, amp=1e-4):
    ref = multi_step([[0.0, 0.0]], [dur], Ts)
    res = simulate(robot, PID(2, kp, ki, kd, Ts, u_limit=robot.effort_limits), ref, q0=[amp, -amp])
    e = np.abs(res.q[0, :, :]).max(axis=1)
    k = int(round(0.5 / Ts))  # envelope over half-second windows
    w1, w2 = e[int(1 / Ts):int(1 / Ts) + k].max(), e[int(3 / Ts):int(3 / Ts) + k].max()
    return np.log(w2 / w1) / 2.0, res


def test_growth_rate_of_the_unstable_table_2_5_loop_matches_the_nonlinear_simulation():
    r = symctl.load_robot("planar2dof", gravity=0.0)  # no gravity: the PID starts at its equilibrium
    gains = ([40, 50], [12, 20], [0.03, 0.01])
    rep = check_sampled_pid(r, *gains, 0.01)
    rate, res = _growth(r, *gains, 0.01)
    e = res.q[0, int(1 / 0.01):, 0]
    f_sim = np.sum(np.diff(np.sign(e)) != 0) / 2 / (len(e) * 0.01)  # zero crossings per second / 2
    assert (not rep.stable and abs(rate - rep.growth_rate) < 0.1 * abs(rep.growth_rate)
            and abs(f_sim - rep.dominant_frequency_hz) < 0.1 * rep.dominant_frequency_hz)


def test_the_same_gains_are_stable_at_1_ms_and_the_simulation_decays():
    r = symctl.load_robot("planar2dof", gravity=0.0)
    gains = ([40, 50], [12, 20], [0.03, 0.01])
    rep = check_sampled_pid(r, *gains, 0.001)
    rate, _ = _growth(r, *gains, 0.001)
    assert rep.stable and rate < 0


def test_bad_inputs_name_the_field():
    r = symctl.load_robot("planar2dof")
    with pytest.raises(errors.InputError) as raised:
        check_sampled_pid(r, 1, 1, 1, 0.0)
    assert raised.value.field == "Ts"
    assert raised.value.value == 0.0
    with pytest.raises(errors.ShapeError) as raised:
        check_sampled_pid(r, [1, 2, 3], 1, 1, 0.01)
    assert raised.value.field == "kp"
    assert raised.value.value == (3,)
    with pytest.raises(errors.InputError) as raised:
        check_sampled_pid(r, 1, 1, 1, 0.01, q=[np.nan, 0])
    assert raised.value.field == "q"


def test_cli_check_pid_json_and_strict(capsys):
    from symctl.cli.main import main

    rc = main(["check", "pid", "planar2dof", "--kp", "40", "50", "--ki", "12", "20", "--kd", "0.03", "0.01",
               "--Ts", "0.01", "--json", "--strict"])
    out = json.loads(capsys.readouterr().out)
    with pytest.raises(SystemExit) as missing:
        main(["check", "pid", "planar2dof", "--kp", "40"])
    err = capsys.readouterr().err.splitlines()[-1]
    assert rc == 1 and out["stable"] is False and out["spectral_radius"] > 1 and missing.value.code == 2
    assert err == "symctl check pid: error: the following arguments are required: --ki, --kd, --Ts"


def test_cli_check_pid_help_lists_its_own_options(capsys):
    from symctl.cli.main import main

    with pytest.raises(SystemExit):
        main(["check", "pid", "--help"])
    out = capsys.readouterr().out
    assert out.startswith("usage: symctl check pid")
    assert "--kp" in out
    assert "--derivative-filter" in out
    assert not ("--w0" in out)
    assert not ("--N2" in out)


def test_cli_check_pid_unknown_option_shows_its_usage(capsys):
    from symctl.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(["check", "pid", "planar2dof", "--kp", "1", "--ki", "1", "--kd", "1", "--Ts", "0.01", "--bogus"])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert err.startswith("usage: symctl check pid")
    assert err.splitlines()[-1] == "symctl check pid: error: unrecognized arguments: --bogus"


@pytest.mark.parametrize("kp, kv, Ts", [(651.4, 59.7, 0.01), (1000.0, 112.5, 0.001), (400.0, 10.0, 0.05)])
def test_ctc_on_a_pure_inertia_is_the_sampled_double_integrator_loop(tmp_path, kp, kv, Ts):
    """Exact-model CTC held over Ts on m ddq = tau: ddq = -Kp q - Kv dq over the period, so by hand
    Acl = [[1 - Ts^2 Kp / 2, Ts - Ts^2 Kv / 2], [-Ts Kp, 1 - Ts Kv]] (independent of m)."""
    from symctl.stability import check_sampled_ctc

    rep = check_sampled_ctc(_one_dof(tmp_path, izz=0.15), kp, kv, Ts)
    expect = np.array([[1 - Ts**2 * kp / 2, Ts - Ts**2 * kv / 2], [-Ts * kp, 1 - Ts * kv]])
    assert np.allclose(rep.Acl, expect, atol=1e-9) and rep.stable == bool(np.max(np.abs(np.linalg.eigvals(expect))) < 1)


# -- every PID law: the check's closed loop against the law written out on the linear plant --------


def _by_hand_linear_loop(Ad, Bd, n, kp, ki, kd, Ts, law, x0, K):
    """Deviations from a constant reference on the ZOH plant, the law written out (no saturation)."""
    form, integrator, derivative, tf = law
    if form == "ideal":
        kp, ki, kd = kp, kp * ki, kp * kd
    elif form == "series":
        kp, ki, kd = kp * (1 + ki * kd), kp * ki, kp * kd
    x, I, d_prev = x0.copy(), np.zeros(n), np.zeros(n)
    s_prev, out = None, []
    for _ in range(K):
        e, y = -x[:n], x[:n]
        s = e if derivative == "error" else -y
        s_prev = s if s_prev is None else s_prev
        d = (s - s_prev) / Ts if tf == 0 else (tf * d_prev + s - s_prev) / (tf + Ts)
        u = kp * e + ki * (I + Ts * e if integrator == "backward" else I) + kd * d
        I, s_prev, d_prev = I + Ts * e, s, d
        x = Ad @ x + Bd @ u
        out.append(x.copy())
    return np.array(out)


PID_LAWS = [("parallel", "forward", "error", 0.0), ("ideal", "forward", "error", 0.0), ("series", "forward", "error", 0.0),
            ("parallel", "backward", "error", 0.0), ("parallel", "forward", "measurement", 0.0),
            ("parallel", "forward", "error", 0.004), ("series", "backward", "measurement", 0.01)]


@pytest.mark.parametrize("law", PID_LAWS, ids=["-".join(map(str, law)) for law in PID_LAWS])
def test_the_closed_loop_of_every_pid_law_propagates_as_the_law_written_out(law):
    robot = symctl.load_robot("planar2dof")
    kp, ki, kd, Ts = np.array([40.0, 50.0]), np.array([12.0, 20.0]), np.array([0.03, 0.01]), 0.002
    form = dict(zip(("form", "integrator", "derivative", "filter"), law))
    rep = check_sampled_pid(robot, kp, ki, kd, Ts, q=[0.3, -0.4], form=form)
    x0 = np.array([0.01, -0.02, 0.0, 0.0])
    want = _by_hand_linear_loop(rep.Ad, rep.Bd, 2, kp, ki, kd, Ts, law, x0, 40)
    z = np.concatenate([x0, np.zeros(rep.Acl.shape[0] - 4)])
    z[6:8] = -x0[:2]  # after x and both integrators: s_prev = s_0 (-q_0 in deviations, e or -y alike); d_prev = 0
    got = []
    for _ in range(40):
        z = rep.Acl @ z
        got.append(z[:4].copy())
    np.testing.assert_allclose(np.array(got), want, rtol=1e-9, atol=1e-14, err_msg="x_k")


def test_the_ideal_form_is_the_parallel_form_with_scaled_gains():
    robot = symctl.load_robot("planar2dof")
    a = check_sampled_pid(robot, [40.0, 50.0], [12.0, 20.0], [0.03, 0.01], 0.01, form="ideal")
    b = check_sampled_pid(robot, [40.0, 50.0], [480.0, 1000.0], [1.2, 0.5], 0.01)
    assert a.spectral_radius == pytest.approx(b.spectral_radius, rel=1e-12)


def test_the_derivative_of_the_measurement_is_the_same_small_signal_loop():
    robot = symctl.load_robot("planar2dof")
    a = check_sampled_pid(robot, [40.0, 50.0], [12.0, 20.0], [0.03, 0.01], 0.01, form={"derivative": "measurement"})
    b = check_sampled_pid(robot, [40.0, 50.0], [12.0, 20.0], [0.03, 0.01], 0.01)
    assert a.spectral_radius == pytest.approx(b.spectral_radius, rel=1e-12)


def test_a_derivative_filter_adds_one_state_per_derivative_joint():
    robot = symctl.load_robot("planar2dof")
    a = check_sampled_pid(robot, [40.0, 50.0], [12.0, 20.0], [0.03, 0.0], 0.01, form={"filter": 0.005})
    assert a.Acl.shape == (4 + 2 + 1 + 1, 4 + 2 + 1 + 1)


@pytest.mark.parametrize("extra", [["--pid-form", "ideal"], ["--integrator", "backward"], ["--derivative", "measurement"],
                                   ["--derivative-filter", "0.004"]])
def test_cli_check_pid_takes_the_law(capsys, extra):
    from symctl.cli.main import main

    args = ["check", "pid", "planar2dof", "--kp", "40", "50", "--ki", "12", "20", "--kd", "0.03", "0.01", "--Ts", "0.01"]
    main(args + extra + ["--json"])
    got = json.loads(capsys.readouterr().out)["spectral_radius"]
    key = extra[0].lstrip("-").replace("pid-form", "form").replace("derivative-filter", "filter")
    value = float(extra[1]) if key == "filter" else extra[1]
    want = check_sampled_pid(symctl.load_robot("planar2dof"), [40.0, 50.0], [12.0, 20.0], [0.03, 0.01], 0.01,
                             form={key: value}).spectral_radius
    assert got == pytest.approx(want, rel=1e-12)


def test_cli_check_pid_refuses_a_negative_filter(capsys):
    from symctl.cli.main import main

    rc = main(["check", "pid", "planar2dof", "--kp", "40", "--ki", "1", "--kd", "0.1", "--Ts", "0.01",
               "--derivative-filter", "-1"])
    assert rc == 2
    assert "--derivative-filter: got -1.0" in capsys.readouterr().err


def test_the_report_names_the_law_and_its_parallel_gains():
    robot = symctl.load_robot("planar2dof")
    rep = check_sampled_pid(robot, [40.123456789, 50.0], [12.0, 20.0], [0.03, 0.01], 0.01, form="ideal")
    note = next(n for n in rep.notes if n.startswith("PID law"))
    assert note == ("PID law: {'form': 'ideal', 'integrator': 'forward', 'derivative': 'error', 'filter': 0.0} "
                    "(parallel gains Kp = [40.123457, 50.0], Ki = [481.481481, 1000.0], Kd = [1.203704, 0.5])")


def test_the_default_law_adds_no_note():
    rep = check_sampled_pid(symctl.load_robot("planar2dof"), 40.0, 12.0, 0.03, 0.01)
    assert [n for n in rep.notes if n.startswith("PID law")] == []


def test_the_report_text_rounds_the_operating_point_to_6_digits():
    rep = check_sampled_pid(symctl.load_robot("planar2dof"), 40.0, 12.0, 0.03, 0.01, q=[0.123456789, 0.0])
    assert "at q = [0.123457, 0.0]" in str(rep)
