"""simulate(..., actuators=...) (issue 12): a DC motor on a rotor against the same ODE written out
here and integrated by scipy (static and inductive current, reflected rotor inertia and damping),
the no-load speed and the stall torque from simulation against their closed forms, the L -> 0
limit, the result's currents and voltages, and the refused inputs."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import symctl
from symctl import errors
from symctl.actuators import DCMotor, HBridgePWM
from symctl.control import Controller
from symctl.sim import SimResult, simulate
from symctl.traj import multi_step

ROTOR = """<?xml version="1.0"?><robot name="rotor"><link name="base"/>
<link name="disc"><inertial><origin xyz="0 0 0"/><mass value="1.0"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="{izz}"/></inertial></link>
<joint name="j" type="continuous"><parent link="base"/><child link="disc"/><axis xyz="0 0 1"/>
<limit effort="100" velocity="100"/></joint></robot>"""

MOTOR = dict(R=2.0, Kt=0.05, Kb=0.05, gear=20.0, V_max=24.0, efficiency=0.9, rotor_inertia=1e-6, rotor_damping=1e-5)


def rotor(tmp_path, izz=0.01):
    p = tmp_path / f"rotor_{izz:g}.urdf"
    p.write_text(ROTOR.format(izz=izz))
    return symctl.load_robot(p)


class Constant(Controller):
    name = "constant"

    def __init__(self, n, value):
        super().__init__(n)
        self.value = value

    def step(self, k, y, dy, reference):
        return np.full((self.runs, self.n), self.value)


def _reference_ode(m, V, J, T, izz_only=True):
    """The rotor ODE written out: J_tot w' = g eff Kt i - g^2 b w, with i static or L di/dt = V - R i - Kb g w."""
    J_tot = J + m.gear ** 2 * m.rotor_inertia

    def f(t, x):
        w, i = x[0], (x[1] if m.L > 0 else (V - m.Kb * m.gear * x[0]) / m.R)
        dw = (m.gear * m.efficiency * m.Kt * i - m.gear ** 2 * m.rotor_damping * w) / J_tot
        return [dw] + ([(V - m.R * x[1] - m.Kb * m.gear * w) / m.L] if m.L > 0 else [])
    x0 = [0.0, 0.0] if m.L > 0 else [0.0]
    return solve_ivp(f, (0, T), x0, method="LSODA", rtol=1e-11, atol=1e-13, dense_output=True)


@pytest.mark.parametrize("L", [0.0, 1e-3], ids=["static current", "inductive"])
def test_the_simulated_rotor_follows_the_motor_ode_and_settles_at_the_no_load_speed(tmp_path, L):
    r = rotor(tmp_path)
    m = DCMotor(L=L, **MOTOR)
    ref = multi_step([[0.0]], [0.4], 0.01)
    # 40 RK4 substeps per sample: the model is what is compared, not the "auto" accuracy (5e-4 per step)
    res = simulate(r, Constant(1, 0.5), ref, actuators=[m], drives=HBridgePWM(24.0), substeps=40, backend="vm")
    sol = _reference_ode(m, 12.0, 0.01, 0.4)
    w_ref = sol.sol(res.t)[0]
    assert float(np.max(np.abs(res.dq[0, :, 0] - w_ref))) < 1e-7 * m.no_load_speed(12.0)
    assert abs(res.dq[0, -1, 0] - m.no_load_speed(12.0)) < 1e-6 * m.no_load_speed(12.0)


def test_a_rotor_too_heavy_to_move_sees_the_stall_torque(tmp_path):
    r = rotor(tmp_path, izz=1e6)
    m = DCMotor(L=1e-3, **MOTOR)
    res = simulate(r, Constant(1, 12.0), multi_step([[0.0]], [0.05], 0.01), actuators=[m], command="voltage", backend="vm")
    assert abs(res.u[0, -1, 0] - m.stall_torque(12.0)) < 1e-6 * m.stall_torque(12.0)


def test_a_vanishing_inductance_converges_to_the_static_motor(tmp_path):
    r = rotor(tmp_path)
    ref = multi_step([[0.0]], [0.2], 0.01)
    kw = dict(drives=HBridgePWM(24.0), backend="vm")  # (the arm test below runs the generated C)
    static = simulate(r, Constant(1, 0.7), ref, actuators=[DCMotor(L=0.0, **MOTOR)], **kw)
    errs = [float(np.max(np.abs(simulate(r, Constant(1, 0.7), ref, actuators=[DCMotor(L=L, **MOTOR)], **kw).q
                                - static.q))) for L in (1e-2, 3e-3, 1e-3)]
    assert errs[0] > errs[1] > errs[2]


def test_an_arm_driven_through_h_bridges_keeps_its_currents_and_voltages(tmp_path):
    from symctl.control import PID

    arm = symctl.load_robot("planar2dof")
    motors = [DCMotor(L=2e-3, **MOTOR), DCMotor(L=0.0, **dict(MOTOR, gear=10.0))]
    ref = multi_step([[0.2, -0.1]], [0.1], 0.01)
    res = simulate(arm, PID(2, 2.0, 0.0, 0.1, 0.01), ref, runs=2, actuators=motors, drives=HBridgePWM(24.0, resolution=1000),
                   backend="native")
    path = res.save(tmp_path / "r.npz")
    back = SimResult.load(path)
    assert res.current.shape == (2, 11, 1)
    assert res.voltage.shape == (2, 10, 2)
    assert bool(np.all(np.abs(res.voltage) <= 24.0))
    assert np.array_equal(back.current, res.current)
    assert np.array_equal(back.voltage, res.voltage)
    assert res.meta["actuators"]["command"] == "duty"


def test_actuator_inputs_are_checked(tmp_path):
    r = rotor(tmp_path)
    ref = multi_step([[0.0]], [0.05], 0.01)
    c = Constant(1, 0.5)
    m = DCMotor(L=0.0, **MOTOR)
    cases = [(dict(actuators=[m, m]), errors.ShapeError, r"^actuators: got '2 motors', expected one DCMotor per joint \(1"),
             (dict(actuators=["motor"]), errors.InputError, r"^actuators\[0\]: got 'str', expected a symctl\.actuators\.DCMotor"),
             (dict(actuators=[m]), errors.InputError, r"^drives: got None, expected an HBridgePWM"),
             (dict(actuators=[m], command="current"), errors.InputError, r"^command: got 'current'"),
             (dict(actuators=[m], drives=HBridgePWM(12.0), integrator="cvodes"), errors.InputError, r"^integrator: got")]
    got = []
    for kw, err, pattern in cases:
        with pytest.raises(err, match=pattern):
            simulate(r, c, ref, **kw)
        got.append(True)
    assert got == [True] * len(cases)


def test_identification_data_through_the_scara_drives_records_the_applied_duty_cycles():
    """The SCARA (issue 12): APRBS duty cycles through its H-bridges at Ts = 20 ms; the recorded
    input is the bridges' applied duty (clipped to [-1, 1], on the 1/1000 grid)."""
    from symctl.actuators import scara_drives, scara_motors
    from symctl.nn import generate_dataset

    r = symctl.load_robot("scara3dof")
    ds = generate_dataset(r, 0.02, 2.0, 3, seed=0, q_low=[-1.0, -1.0, 0.02], q_high=[1.0, 1.0, 0.14],
                          actuators=scara_motors(), drives=scara_drives())
    u = np.concatenate([ds.train_u, ds.val_u, ds.test_u])
    assert ds.meta["input"] == "duty cycle"
    assert float(np.abs(u).max()) <= 1.0
    assert bool(np.allclose(u * 1000, np.round(u * 1000), atol=1e-9))
    assert ds.train_u.shape == (1, 101, 3)
    assert len(ds.meta["actuators"]["motors"]) == 3


def _rotor_A(m, J):
    """The linear rotor ODE's matrix: x = (q, w, i) (inductive) or (q, w) (static current)."""
    Jt = J + m.gear ** 2 * m.rotor_inertia
    if m.L > 0:
        return np.array([[0, 1, 0], [0, -m.gear ** 2 * m.rotor_damping / Jt, m.gear * m.efficiency * m.Kt / Jt],
                         [0, -m.Kb * m.gear / m.L, -m.R / m.L]])
    return np.array([[0, 1], [0, -(m.gear ** 2 * m.rotor_damping + m.gear ** 2 * m.efficiency * m.Kt * m.Kb / m.R) / Jt]])


@pytest.mark.parametrize("L", [0.0, 1e-3], ids=["static", "inductive"])
def test_the_auto_substeps_follow_the_rotor_odes_eigenvalues(tmp_path, L):
    """The rotor is linear: the stiffest mode is the largest |eigenvalue| of its matrix, written out."""
    from symctl.sim.actuated import ActuatedPlant

    r = rotor(tmp_path)
    m = DCMotor(L=L, **MOTOR)
    plant = ActuatedPlant(r, 0.01, [m], HBridgePWM(24.0), backend="vm")
    lam = float(np.max(np.abs(np.linalg.eigvals(_rotor_A(m, 0.01)))))
    assert abs(plant.stiffest - lam) < 1e-9 * lam
    assert plant.substeps == max(1, int(np.ceil(lam * 0.01 / 0.5 - 1e-9)))
    assert plant.n_current == (1 if L else 0)


def test_the_plant_of_a_configuration_is_built_once_and_another_gets_its_own(tmp_path):
    from symctl.sim.actuated import ActuatedPlant

    r = rotor(tmp_path)
    a = ActuatedPlant.cached(r, 0.01, [DCMotor(L=0.0, **MOTOR)], HBridgePWM(24.0), backend="vm")
    b = ActuatedPlant.cached(r, 0.01, [DCMotor(L=0.0, **MOTOR)], HBridgePWM(24.0), backend="vm")
    c = ActuatedPlant.cached(r, 0.01, [DCMotor(L=0.0, **dict(MOTOR, gear=30.0))], HBridgePWM(24.0), backend="vm")
    d = ActuatedPlant.cached(r, 0.01, [DCMotor(L=0.0, **MOTOR)], HBridgePWM(12.0), backend="vm")
    e = ActuatedPlant.cached(r, 0.02, [DCMotor(L=0.0, **MOTOR)], HBridgePWM(24.0), backend="vm")
    f = ActuatedPlant.cached(r, 0.01, [DCMotor(L=0.0, **MOTOR)], None, command="voltage", backend="vm")
    assert a is b
    assert len({id(x) for x in (a, c, d, e, f)}) == 5


def test_per_joint_bridges_and_voltage_commands_reach_each_motor():
    from symctl.sim.actuated import ActuatedPlant

    arm = symctl.load_robot("planar2dof")
    motors = [DCMotor(L=0.0, **MOTOR), DCMotor(L=0.0, **dict(MOTOR, V_max=6.0))]
    duty = ActuatedPlant(arm, 0.01, motors, [HBridgePWM(24.0), HBridgePWM(12.0, deadband=0.1)], backend="vm")
    volts = ActuatedPlant(arm, 0.01, motors, command="voltage", backend="vm")
    u = np.array([[0.5, 0.05], [-2.0, 0.5]])
    assert duty.voltage(u).tolist() == [[12.0, 0.0], [-24.0, 6.0]]
    assert volts.voltage(np.array([[30.0, 10.0], [-1.0, -7.0]])).tolist() == [[24.0, 6.0], [-1.0, -6.0]]
    assert duty.describe()["drives"][1] == {"V_supply": 12.0, "resolution": None, "deadband": 0.1}
    assert volts.describe()["drives"] == None
    assert volts.describe()["command"] == "voltage"


@pytest.mark.parametrize("kw, err, pattern", [
    (dict(backend="gpu"), errors.InputError, r"^backend: got 'gpu', expected 'native', 'vm' or 'auto'"),
    (dict(substeps="fast"), errors.InputError, r"^substeps: got 'fast', expected a positive integer or 'auto'"),
    (dict(substeps=0), errors.InputError, r"^substeps: got 0, expected a positive integer or 'auto'"),
    (dict(drives=[HBridgePWM(24.0)] * 2), errors.InputError, r"^drives: got \[.*expected an HBridgePWM, or one per joint \(1\)"),
    (dict(drives="bridge"), errors.InputError, r"^drives: got 'bridge', expected an HBridgePWM"),
])
def test_actuated_plant_options_are_checked(tmp_path, kw, err, pattern):
    from symctl.sim.actuated import ActuatedPlant

    args = dict(drives=HBridgePWM(24.0), backend="vm")
    args.update(kw)
    with pytest.raises(err, match=pattern):
        ActuatedPlant(rotor(tmp_path), 0.01, [DCMotor(L=0.0, **MOTOR)], **args)


def test_a_single_motor_not_in_a_list_is_named(tmp_path):
    from symctl.sim.actuated import ActuatedPlant

    with pytest.raises(errors.ShapeError) as raised:
        ActuatedPlant(rotor(tmp_path), 0.01, DCMotor(L=0.0, **MOTOR), HBridgePWM(24.0))
    assert raised.value.field == "actuators"
    assert raised.value.value == "not a list"
    assert "one DCMotor per joint (1 for rotor" in raised.value.expected


# -- combinations of actuators / drives / command (issue 28): supported or refused before the run ----

@pytest.mark.parametrize("kw, field", [({"drives": "bridge"}, "actuators"), ({"command": "voltage"}, "actuators"),
                                       ({"command": "duty"}, "actuators")])
def test_drives_or_a_command_without_actuators_are_refused_before_the_run(tmp_path, kw, field):
    r = rotor(tmp_path)
    kw = {k: (HBridgePWM(24.0) if v == "bridge" else v) for k, v in kw.items()}
    with pytest.raises(errors.InputError) as exc:
        simulate(r, Constant(1, 0.5), multi_step([[0.0]], [0.05], 0.01), **kw)
    assert exc.value.field == field
    assert exc.value.value == None


def test_drives_with_voltage_commands_are_refused(tmp_path):
    r = rotor(tmp_path)
    with pytest.raises(errors.InputError) as exc:
        simulate(r, Constant(1, 0.5), multi_step([[0.0]], [0.05], 0.01), actuators=[DCMotor(L=0.0, **MOTOR)],
                 drives=HBridgePWM(24.0), command="voltage", backend="vm")
    assert exc.value.field == "drives"
    assert exc.value.value == "HBridgePWM"


def test_actuators_default_to_duty_commands_through_their_drives(tmp_path):
    r = rotor(tmp_path)
    m = DCMotor(L=0.0, **MOTOR)
    ref = multi_step([[0.0]], [0.05], 0.01)
    a = simulate(r, Constant(1, 0.5), ref, actuators=[m], drives=HBridgePWM(24.0), backend="vm")
    b = simulate(r, Constant(1, 0.5), ref, actuators=[m], drives=HBridgePWM(24.0), command="duty", backend="vm")
    assert np.array_equal(a.q, b.q)


@pytest.mark.parametrize("command", ["torque", "pwm", 3])
def test_an_unknown_command_with_actuators_is_named(tmp_path, command):
    r = rotor(tmp_path)
    with pytest.raises(errors.InputError) as exc:
        simulate(r, Constant(1, 0.5), multi_step([[0.0]], [0.05], 0.01), actuators=[DCMotor(L=0.0, **MOTOR)],
                 command=command, backend="vm")
    assert exc.value.field == "command"
    assert exc.value.value == command


class _Counting(Controller):
    """A constant command that counts its steps (a refusal must come before the first)."""

    def __init__(self, n, u):
        super().__init__(n)
        self.u, self.steps = u, 0

    def step(self, k, y, dy, reference):
        self.steps += 1
        return np.full((self.runs, self.n), self.u)


_MOTORS = {"none": None, "list": "list", "tuple": "tuple"}
_DRIVES = {"none": None, "one": "one", "list": "list", "tuple": "tuple"}
_COMMANDS = {"default": None, "duty": "duty", "voltage": "voltage"}


def _combination(motors, drives, n):
    m = [DCMotor(L=0.0, **MOTOR) for _ in range(n)]
    d = [HBridgePWM(24.0) for _ in range(n)]
    return ({"list": m, "tuple": tuple(m)}.get(motors), {"one": d[0], "list": d, "tuple": tuple(d)}.get(drives))


@pytest.mark.parametrize("command", sorted(_COMMANDS))
@pytest.mark.parametrize("drives", sorted(_DRIVES))
@pytest.mark.parametrize("motors", sorted(_MOTORS))
def test_every_combination_of_actuators_drives_and_command_runs_or_is_refused_before_the_first_step(
        tmp_path, motors, drives, command):
    """Supported: actuators with duty commands (default) through drives, or voltage commands
    without drives; no actuators with neither. Every other combination: a named InputError."""
    r = rotor(tmp_path)
    m, d = _combination(_MOTORS[motors], _DRIVES[drives], r.nq)
    cmd = _COMMANDS[command]
    kw = {k: v for k, v in (("actuators", m), ("drives", d), ("command", cmd)) if v is not None}
    ctrl = _Counting(1, 0.5)
    supported = (m is None and d is None and cmd is None) or (m is not None and (
        (cmd in (None, "duty") and d is not None) or (cmd == "voltage" and d is None)))
    try:
        res = simulate(r, ctrl, multi_step([[0.0]], [0.05], 0.01), backend="vm", **kw)
    except errors.InputError as exc:
        assert supported == False
        assert ctrl.steps == 0
        assert exc.field in ("actuators", "drives", "command")
        return
    saved = SimResult.load(res.save(tmp_path / "r.npz"))
    assert supported == True
    assert ctrl.steps == 5
    assert saved.meta == res.meta
    assert ("actuators" in res.meta) == (m is not None)
