"""symctl.actuators (issue 12): the DC motor's closed forms against an independent integration of
its circuit and a rotor, the energy balance, the L -> 0 limit, the lead screw's ratio, the
H-bridge's clipping / quantisation / dead zone, and the refused parameters."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from symctl import errors
from symctl.actuators import DCMotor, HBridgePWM, LinearDCDrive

MOTOR = dict(R=2.0, L=2e-3, Kt=0.05, Kb=0.05, gear=50.0, V_max=24.0, efficiency=0.8, rotor_inertia=2e-6,
             rotor_damping=1e-5)
J_LOAD = 0.02  # joint-side load inertia (kg m^2)


def _spin(m, V, T=3.0, J=J_LOAD, tau_load=0.0):
    """[i, dq] of the motor on a free inertia, integrated by scipy (the circuit written out here)."""
    def f(t, x):
        i, w = x
        di = (V - m.R * i - m.Kb * m.gear * w) / m.L
        tau = m.gear * m.efficiency * m.Kt * i - m.gear ** 2 * m.rotor_damping * w - tau_load
        return [di, tau / (J + m.gear ** 2 * m.rotor_inertia)]
    return solve_ivp(f, (0, T), [0.0, 0.0], method="LSODA", rtol=1e-10, atol=1e-12, dense_output=True)


def test_the_no_load_speed_is_where_the_simulated_motor_settles():
    m = DCMotor(**MOTOR)
    sol = _spin(m, 12.0)
    # written out: eta Kt V / (gear (R b + eta Kt Kb))
    closed = 0.8 * 0.05 * 12.0 / (50.0 * (2.0 * 1e-5 + 0.8 * 0.05 * 0.05))
    assert abs(sol.y[1, -1] - m.no_load_speed(12.0)) < 1e-6 * closed
    assert abs(m.no_load_speed(12.0) - closed) < 1e-12


def test_the_stall_torque_is_the_torque_at_zero_speed_in_steady_state():
    m = DCMotor(**MOTOR)
    i_ss = 12.0 / m.R  # dq = 0: V = R i
    assert abs(m.torque(i_ss, 0.0) - m.stall_torque(12.0)) < 1e-12 and abs(m.stall_torque(12.0) - 50 * 0.8 * 0.05 * 6.0) < 1e-12


def test_the_electrical_power_balances_resistance_inductance_and_shaft_power():
    """V i = R i^2 + d/dt(L i^2 / 2) + Kb w_m i, and the joint receives eta Kt w_m i - gear^2 b dq^2
    (with Kt = Kb), integrated over the first 5 ms (the electrical transient, L / R = 1 ms, where
    the inductance holds 7 % of the energy put in)."""
    m = DCMotor(**MOTOR)
    V = 12.0
    sol = _spin(m, V, T=0.005)
    t = np.linspace(0, 0.005, 50001)
    i, w = sol.sol(t)
    p_in = V * i
    p_r, p_emf = m.R * i ** 2, m.Kb * m.gear * w * i
    E_L = 0.5 * m.L * i[-1] ** 2
    balance = np.trapezoid(p_in - p_r - p_emf, t) - E_L
    joint = np.trapezoid(m.torque(i, w) * w, t)
    expect_joint = np.trapezoid(m.efficiency * p_emf - m.joint_damping * w ** 2, t)
    assert abs(balance) < 1e-6 * E_L
    assert abs(joint - expect_joint) < 1e-9 * abs(expect_joint)


def test_a_vanishing_inductance_converges_to_the_static_current_model():
    m0 = DCMotor(**dict(MOTOR, L=0.0))
    errs = []
    for L in (1e-2, 1e-3, 1e-4):
        m = DCMotor(**dict(MOTOR, L=L))
        sol = _spin(m, 12.0, T=0.3)
        t = np.linspace(0.1, 0.3, 50)  # past the electrical transient (L / R)
        i, w = sol.sol(t)
        errs.append(float(np.max(np.abs(i - m0.static_current(12.0, w)))))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-3 * 6.0


def test_the_rotor_is_reflected_through_the_square_of_the_gear():
    m = DCMotor(**MOTOR)
    assert (m.armature, m.joint_damping) == pytest.approx((50.0 ** 2 * 2e-6, 50.0 ** 2 * 1e-5), rel=1e-15)


def test_a_lead_screw_turns_the_motor_two_pi_over_the_lead_per_metre():
    d = LinearDCDrive(R=1.0, L=0.0, Kt=0.02, Kb=0.02, lead=0.005, V_max=12.0, gear=3.0)
    # no-load speed in m/s: V / (Kb * gear * 2 pi / lead)
    assert (d.gear, d.no_load_speed(12.0)) == pytest.approx((3.0 * 2 * np.pi / 0.005, 12.0 / (0.02 * 3.0 * 2 * np.pi / 0.005)),
                                                            rel=1e-14)


def test_the_voltage_command_is_clipped_to_the_motor_rating():
    m = DCMotor(**MOTOR)
    assert m.stall_torque(100.0) == m.stall_torque(24.0)
    assert float(m.voltage(-30.0)) == -24.0


def test_the_h_bridge_clips_quantises_and_has_a_dead_zone():
    hb = HBridgePWM(24.0, resolution=100, deadband=0.05)
    got = hb.voltage([0.03, 0.05, 0.056, 0.5, 2.0, -0.456, -1.7])  # 0.056 -> 0.06 counts, past the dead zone
    assert got.tolist() == pytest.approx([0.0, 0.0, 24 * 0.06, 12.0, 24.0, -24 * 0.46, -24.0], abs=1e-12) and \
        HBridgePWM(12.0).voltage(0.123).tolist() == pytest.approx(12 * 0.123)


@pytest.mark.parametrize("field, kw", [("R", {"R": 0.0}), ("Kt", {"Kt": -1.0}), ("Kb", {"Kb": 0.0}), ("gear", {"gear": 0.0}),
                                       ("V_max", {"V_max": -24.0}), ("efficiency", {"efficiency": 1.2}),
                                       ("efficiency", {"efficiency": 0.0}), ("L", {"L": -1e-3}),
                                       ("rotor_inertia", {"rotor_inertia": -1.0}), ("R", {"R": float("nan")})])
def test_motor_parameters_out_of_range_are_named(field, kw):
    with pytest.raises(errors.InputError, match=rf"^DCMotor\.{field}: got "):
        DCMotor(**dict(MOTOR, **kw))


@pytest.mark.parametrize("bad", [[np.nan], [np.inf, 0.0], "ab"])
def test_duty_cycles_that_are_not_finite_numbers_are_refused(bad):
    with pytest.raises(errors.InputError) as raised:
        HBridgePWM(12.0).voltage(bad)
    assert raised.value.field == "duty cycle"


@pytest.mark.parametrize("kw, field", [({"V_supply": 0.0}, "V_supply"), ({"V_supply": 12.0, "resolution": 0}, "resolution"),
                                       ({"V_supply": 12.0, "deadband": 1.0}, "deadband")])
def test_h_bridge_settings_out_of_range_are_named(kw, field):
    with pytest.raises(errors.InputError, match=rf"^HBridgePWM\.{field}: got "):
        HBridgePWM(**kw)


def test_a_lead_that_is_not_positive_is_named():
    with pytest.raises(errors.InputError) as raised:
        LinearDCDrive(R=1.0, L=0.0, Kt=0.02, Kb=0.02, lead=0.0, V_max=12.0)
    assert raised.value.field == "LinearDCDrive.lead"
    assert raised.value.value == 0.0


def test_the_scara_drives_reach_the_thesis_ratings_as_no_load_speeds():
    """24 V -> 12 RPM at joints 1-2; 12 V -> 170 RPM of the screw, i.e. 170 / 60 * 8 mm/s at joint 3."""
    from symctl.actuators import scara_drives, scara_motors

    m = scara_motors()
    rpm = 2 * np.pi / 60
    got = [m[0].no_load_speed(24.0) / rpm, m[1].no_load_speed(24.0) / rpm, m[2].no_load_speed(12.0)]
    assert got == pytest.approx([12.0, 12.0, 170.0 / 60.0 * 0.008], rel=1e-12)
    assert [d.V_supply for d in scara_drives()] == [24.0, 24.0, 12.0]


def test_the_scara_motor_parameters_are_the_ones_urdf_readme_lists():
    """urdf/README.md, "scara3dof drives": every value written out here."""
    from symctl.actuators import scara_motors

    m12, _, m3 = scara_motors()
    rpm = 2 * np.pi / 60
    got = [(m.R, m.L, m.Kt, m.Kb, m.gear, m.V_max, m.efficiency, m.rotor_inertia, m.rotor_damping) for m in (m12, m3)]
    assert got == [pytest.approx((8.0, 2e-3, 24 / (3600 * rpm), 24 / (3600 * rpm), 300.0, 24.0, 0.7, 5e-6, 0.0), rel=1e-14),
                   pytest.approx((2.4, 1e-3, 12 / (6000 * rpm), 12 / (6000 * rpm), 6000 / 170 * 2 * np.pi / 0.008, 12.0, 0.5,
                                  2e-6, 0.0), rel=1e-14)]


def test_a_lead_screw_drive_passes_its_rotor_through_and_defaults_to_no_gearbox():
    d = LinearDCDrive(R=1.0, L=0.0, Kt=0.02, Kb=0.02, lead=0.004, V_max=12.0, rotor_inertia=3e-6, rotor_damping=2e-5)
    g = 2 * np.pi / 0.004
    assert (d.gear, d.armature, d.joint_damping, d.efficiency) == pytest.approx((g, g * g * 3e-6, g * g * 2e-5, 1.0), rel=1e-14)


@pytest.mark.parametrize("kw, field", [({"lead": np.inf}, "lead"), ({"gear": 0.0}, "gear"), ({"gear": np.inf}, "gear")])
def test_lead_screw_settings_out_of_range_are_named(kw, field):
    args = dict(R=1.0, L=0.0, Kt=0.02, Kb=0.02, lead=0.004, V_max=12.0)
    args.update(kw)
    with pytest.raises(errors.InputError, match=rf"^LinearDCDrive\.{field}: got "):
        LinearDCDrive(**args)



def test_integer_parameters_are_stored_as_floats_and_described_with_the_type():
    m = DCMotor(R=2, L=0, Kt=1, Kb=1, gear=10, V_max=24, efficiency=1, rotor_inertia=0, rotor_damping=0)
    d = m.describe()
    hb = HBridgePWM(12, resolution=1, deadband=0)
    assert d["type"] == "DCMotor"
    assert {type(v) for k, v in d.items() if k != "type"} == {float}
    assert type(hb.V_supply) == float
    assert hb.resolution == 1
    assert type(hb.deadband) == float


def test_a_low_supply_voltage_and_a_one_count_resolution_are_accepted():
    hb = HBridgePWM(0.5, resolution=1)
    assert hb.voltage([0.4, 0.6, -0.6]).tolist() == [0.0, 0.5, -0.5]


def test_a_duty_cycle_that_is_text_is_named_with_what_was_expected():
    with pytest.raises(errors.InputError) as exc:
        HBridgePWM(12.0).voltage("ab")
    assert str(exc.value) == "duty cycle: got 'ab', expected real duty cycles"


def test_a_lead_screw_drive_has_no_rotor_by_default():
    d = LinearDCDrive(R=1.0, L=0.0, Kt=0.02, Kb=0.02, lead=0.004, V_max=12.0)
    assert d.armature == 0.0
    assert d.joint_damping == 0.0
