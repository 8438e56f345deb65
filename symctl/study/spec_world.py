"""What a study's controllers face: the robot, the references, the scenarios (spec classes).

Each class is a frozen dataclass validated at construction (:mod:`symctl.study.spec_fields`);
robot-dependent checks (lengths per joint, reachability) are made by
:func:`symctl.study.build_control.check_study` once the robot is loaded.
"""

from __future__ import annotations

from dataclasses import dataclass

from symctl.errors import InputError

from .spec_fields import (check_fields, choice, count, flag, from_dict, here, interval, nested, optional, pair, real,
                          real_rows, reals, require, spec_field, text)

__all__ = ["FrictionSpec", "MotorSpec", "DriveSpec", "ActuatorSpec", "RobotSpec", "REFERENCE_KINDS",
           "reference_from_dict", "MultiStep", "Sinusoid", "PointToPoint", "Trapezoidal", "Circle", "Spiral", "Square",
           "COMPONENT_TYPES", "component_from_dict", "Noise", "InputDisturbanceSpec", "OutputDisturbanceSpec",
           "PayloadSpec", "UncertaintySpec", "scenario_from_list"]

_POS = real(0.0, lo_open=True)
_NONNEG = real(0.0)


@dataclass(frozen=True)
class FrictionSpec:
    """Joint friction replacing the URDF's ``<dynamics>``: ``viscous * dq + coulomb * sign(dq)``."""

    WHERE = "robot.friction"
    viscous: float | tuple = spec_field(0.0, reals(0.0), "viscous coefficient(s), N m s / rad (one or per joint)")
    coulomb: float | tuple = spec_field(0.0, reals(0.0), "Coulomb friction torque(s), N m (one or per joint)")

    def __post_init__(self):
        check_fields(self)


def _friction(v, path):
    if isinstance(v, str):
        return choice("urdf", "none")(v, path)
    return from_dict(FrictionSpec, v, path)


@dataclass(frozen=True)
class MotorSpec:
    """A brushed DC motor with a gearbox (:class:`symctl.actuators.DCMotor`, SI units)."""

    WHERE = "robot.actuators.motors"
    R: float = spec_field(..., _POS, "armature resistance, ohm")
    L: float = spec_field(0.0, _NONNEG, "armature inductance, H")
    Kt: float = spec_field(..., _POS, "torque constant, N m / A")
    Kb: float = spec_field(..., _POS, "back-EMF constant, V s / rad")
    gear: float = spec_field(1.0, _POS, "reduction, motor rad per joint rad")
    V_max: float = spec_field(..., _POS, "largest armature voltage, V")
    efficiency: float = spec_field(1.0, real(0.0, 1.0, lo_open=True), "gearbox efficiency in (0, 1]")
    rotor_inertia: float = spec_field(0.0, _NONNEG, "rotor inertia, kg m^2 (motor side)")
    rotor_damping: float = spec_field(0.0, _NONNEG, "rotor viscous damping, N m s / rad (motor side)")

    def __post_init__(self):
        require(self, "R", "Kt", "Kb", "V_max")


@dataclass(frozen=True)
class DriveSpec:
    """A PWM H-bridge (:class:`symctl.actuators.HBridgePWM`): the controllers command duty cycles."""

    WHERE = "robot.actuators.drive"
    V_supply: float = spec_field(..., _POS, "supply voltage, V")
    resolution: int | None = spec_field(None, optional(count(1)), "PWM counts per unit duty (absent: continuous)")
    deadband: float = spec_field(0.0, real(0.0, 0.999999), "dead zone of the duty cycle in [0, 1)")

    def __post_init__(self):
        require(self, "V_supply")


def _motors(v, path):
    if not isinstance(v, (list, tuple)) or not v:
        raise InputError(path, v, "a list of motor tables, one per joint")
    return tuple(from_dict(MotorSpec, m, f"{path}[{i}]") for i, m in enumerate(v))


@dataclass(frozen=True)
class ActuatorSpec:
    """DC motors between the controllers and the joints, driven through one kind of H-bridge."""

    WHERE = "robot.actuators"
    motors: tuple | None = spec_field(None, optional(_motors), "one motor per joint")
    drive: DriveSpec | None = spec_field(None, optional(nested(DriveSpec)), "the H-bridge of every motor")
    preset: str | None = spec_field(None, optional(choice("scara")),
                                    "'scara': the thesis SCARA's motors, lead screw and bridges (symctl.actuators)")

    def __post_init__(self):
        check_fields(self)
        if (self.preset is None) == (self.drive is None and self.motors is None):
            raise InputError(f"{here(self)}.preset" if self.preset else f"{here(self)}.drive", self.preset,
                             "either a preset or motors and a drive (one of the two)")
        if self.preset is None and (self.drive is None or self.motors is None):
            raise InputError(f"{here(self)}.drive", self.drive, "motors and a drive")


@dataclass(frozen=True)
class RobotSpec:
    """The robot: a shipped name (planar2dof, scara3dof, mico4dof, puma560), an example-robot-data
    arm (ur5, panda, ...) or a URDF path, and how it is loaded (:func:`symctl.load_robot`)."""

    WHERE = "robot"
    name: str = spec_field(..., text, "shipped name, example-robot-data name or URDF path")
    payload: float | None = spec_field(None, optional(_NONNEG), "tip payload in kg (absent: the URDF's)")
    armature: bool | tuple = spec_field(True, lambda v, p: flag(v, p) if isinstance(v, bool) else reals(0.0)(v, p),
                                        "true: the robot's rotor inertias, false: none, or values per joint")
    gravity: float | tuple = spec_field(9.81, reals(), "g in m/s^2 (along -z), or the gravity vector [gx, gy, gz]")
    inertia_check: str = spec_field("warn", choice("warn", "error", "off"), "non-physical link inertias")
    friction: str | FrictionSpec = spec_field("urdf", _friction, "'urdf', 'none' or {viscous, coulomb}")
    ee_frame: str | None = spec_field(None, optional(text), "end-effector frame (absent: the robot's)")
    actuators: ActuatorSpec | None = spec_field(None, optional(nested(ActuatorSpec)), "DC motors and drives")

    def __post_init__(self):
        require(self, "name")
        if isinstance(self.gravity, tuple) and len(self.gravity) != 3:
            raise InputError(f"{here(self)}.gravity", list(self.gravity), "a number g or a vector of 3 numbers")


# -- references ----------------------------------------------------------------------------------

def _joint_indices(v, path):
    """One joint index (0-based) or a list of them, as a tuple."""
    return tuple(count(0)(j, path) for j in (v if isinstance(v, (list, tuple)) else [v]))


_Q0 = spec_field(None, optional(reals()), "initial plant position (absent: the reference's first sample)")


class _Checked:
    """A reference or scenario component: its kind or type names its class, and its required
    fields (default ``...``) are given."""

    def __post_init__(self):
        _check_required(self)


def _check_required(obj, *names):
    kinds, tag = (COMPONENT_TYPES, "type") if hasattr(obj, "type") else (REFERENCE_KINDS, "kind")
    mine = [k for k, cls in kinds.items() if cls is type(obj)]
    if getattr(obj, tag) not in mine:
        raise InputError(f"{here(obj)}.{tag}", getattr(obj, tag), f"one of {mine}")
    require(obj, *names)


@dataclass(frozen=True)
class MultiStep:
    """Set-points held in turn (:func:`symctl.traj.multi_step`)."""

    kind: str = "multistep"
    setpoints: tuple = spec_field(..., real_rows, "set-points, one row of joint values each (rad or m)")
    durations: float | tuple = spec_field(..., reals(0.0, lo_open=True), "hold time(s) in s, one or per set-point")
    q0: tuple | None = _Q0

    def __post_init__(self):
        _check_required(self)
        if isinstance(self.durations, tuple) and len(self.durations) != len(self.setpoints):
            raise InputError(f"{here(self)}.durations", list(self.durations),
                             f"one duration or {len(self.setpoints)} (one per set-point)")


@dataclass(frozen=True)
class Sinusoid(_Checked):
    """``offset + amplitude sin(2 pi frequency t + phase)`` per joint (:func:`symctl.traj.sinusoid`)."""

    kind: str = "sinusoid"
    amplitude: float | tuple = spec_field(..., reals(), "amplitude(s), rad or m")
    frequency: float | tuple = spec_field(..., reals(0.0, lo_open=True), "frequency(ies), Hz")
    duration: float = spec_field(..., _POS, "s")
    offset: float | tuple = spec_field(0.0, reals(), "offset(s)")
    phase: float | tuple = spec_field(0.0, reals(), "phase(s), rad")
    q0: tuple | None = _Q0


@dataclass(frozen=True)
class PointToPoint(_Checked):
    """Rest-to-rest cubic or quintic move from ``start`` to ``goal`` (:func:`symctl.traj.point_to_point`)."""

    kind: str = "quintic"
    start: tuple = spec_field(..., reals(), "start position per joint")
    goal: tuple = spec_field(..., reals(), "goal position per joint")
    duration: float = spec_field(..., _POS, "duration of the move, s")
    hold: float = spec_field(0.0, _NONNEG, "time held at the goal afterwards, s")
    q0: tuple | None = _Q0


@dataclass(frozen=True)
class Trapezoidal(_Checked):
    """Trapezoidal-velocity segments through via points (:func:`symctl.traj.trapezoidal`)."""

    kind: str = "trapezoidal"
    via_points: tuple = spec_field(..., real_rows, "via points, one row of joint values each")
    v_max: float | tuple = spec_field(..., reals(0.0, lo_open=True), "velocity limit(s) per joint")
    a_max: float | tuple = spec_field(..., reals(0.0, lo_open=True), "acceleration limit(s) per joint")
    dwell: float = spec_field(0.0, _NONNEG, "rest at every via point, s")
    q0: tuple | None = _Q0


_TASK_DOC = "joint guess for the IK of the first point, and the held joints' positions (absent: zeros)"
#: closed-form IK instead of the numerical one: "mico" is the thesis's eq. (3.5)-(3.6) for the 4-DoF
#: MICO (robot mico4dof, joints [0, 1, 2]; the result is checked against the robot's FK)
_IK = spec_field(None, optional(choice("mico")), "closed-form IK instead of NumericalIK: 'mico' (thesis eq. "
                 "3.5-3.6; robot mico4dof, moving joints [0, 1, 2])")
_MOVING = spec_field(None, optional(_joint_indices), "the joints the IK moves (absent: all; the others stay at q_guess)")


@dataclass(frozen=True)
class _TaskSpace(_Checked):
    """What every task-space reference has besides its shape: the centre and plane of its path,
    the IK and the start."""

    center: tuple = spec_field(..., reals(), "centre [x, y, z] in m (base frame)")
    normal: tuple = spec_field((0.0, 0.0, 1.0), reals(), "plane normal")
    q_guess: tuple | None = spec_field(None, optional(reals()), _TASK_DOC)
    ik: str | None = _IK
    joints: tuple | None = _MOVING
    q0: tuple | None = _Q0


@dataclass(frozen=True)
class Circle(_TaskSpace):
    """A circle of the end effector in task space, followed through numerical IK."""

    kind: str = "circle"
    radius: float = spec_field(..., _POS, "m")
    duration: float = spec_field(..., _POS, "s")
    turns: float = spec_field(1.0, _POS, "revolutions")
    timing: str = spec_field("linear", choice("linear", "cubic", "quintic"), "time law along the path")


@dataclass(frozen=True)
class Spiral(_TaskSpace):
    """A spiral growing to a circle in task space (:func:`symctl.traj.spiral_to_circle`), through IK."""

    kind: str = "spiral"
    r_start: float = spec_field(..., _NONNEG, "starting radius, m")
    radius: float = spec_field(..., _POS, "final radius, m")
    spiral_time: float = spec_field(..., _POS, "s")
    circle_time: float = spec_field(..., _NONNEG, "s")
    turns_per_second: float = spec_field(0.25, _POS, "angular rate, turns / s")


@dataclass(frozen=True)
class Square(_TaskSpace):
    """A square of the end effector in task space (:func:`symctl.traj.square`), through IK."""

    kind: str = "square"
    side: float = spec_field(..., _POS, "side length, m")
    side_time: float = spec_field(..., _POS, "time per side, s")
    timing: str = spec_field("quintic", choice("linear", "cubic", "quintic"), "time law per side")


REFERENCE_KINDS = {"multistep": MultiStep, "sinusoid": Sinusoid, "cubic": PointToPoint, "quintic": PointToPoint,
                   "trapezoidal": Trapezoidal, "circle": Circle, "spiral": Spiral, "square": Square}


def _tagged_from_dict(classes: dict, tag: str, what: str, v, path):
    """The spec of the class a table's ``tag`` key names (``classes``: tag value -> class)."""
    if type(v) in classes.values():
        return v
    if not isinstance(v, dict) or tag not in v:
        raise InputError(f"{path}.{tag}", v.get(tag) if isinstance(v, dict) else v,
                         f"a {what} table with a {tag}: one of {sorted(classes)}")
    name = choice(*classes)(v[tag], f"{path}.{tag}")
    return from_dict(classes[name], v, path)


def reference_from_dict(v, path):
    """A reference spec of the kind its ``kind`` key names."""
    return _tagged_from_dict(REFERENCE_KINDS, "kind", "reference", v, path)


# -- scenarios -----------------------------------------------------------------------------------

_JOINTS = spec_field(None, optional(_joint_indices), "joint indices (0-based) it acts on (absent: all)")


@dataclass(frozen=True)
class Noise:
    """Measurement noise on the positions (:class:`symctl.sim.MeasurementNoise`): Gaussian of a
    variance (optionally clipped), or uniform in [mean - clip, mean + clip]."""

    type: str = "noise"
    mean: float | tuple = spec_field(0.0, reals(), "mean(s), rad or m")
    variance: float | tuple | None = spec_field(None, optional(reals(0.0)), "gaussian: variance(s), rad^2 or m^2")
    clip: float | None = spec_field(None, optional(_POS), "gaussian: bound of |noise - mean| (absent: none); "
                                                          "uniform: the half-width")
    joints: tuple | None = _JOINTS
    # (absent = gaussian: the rows of specs written before it keep their fingerprints)
    distribution: str | None = spec_field(None, optional(choice("gaussian", "uniform")), "gaussian (absent) or uniform")

    def __post_init__(self):
        _check_required(self)
        if self.distribution == "uniform" and self.clip is None:
            raise InputError(f"{here(self)}.clip", "nothing", "the half-width of the uniform noise (rad or m)")
        if self.distribution == "uniform" and self.variance is not None:
            raise InputError(f"{here(self)}.variance", self.variance,
                             "no variance for uniform noise (its variance is clip^2 / 3)")
        if self.distribution != "uniform" and self.variance is None:
            raise InputError(f"{here(self)}.variance", "nothing", "a value for the required key 'variance'")

    @property
    def random(self) -> bool:
        if self.distribution == "uniform":
            return True
        return any(v > 0 for v in (self.variance if isinstance(self.variance, tuple) else (self.variance,)))


@dataclass(frozen=True)
class InputDisturbanceSpec(_Checked):
    """Additive torque disturbance (:class:`symctl.sim.InputDisturbance`)."""

    type: str = "input"
    amplitude: float | tuple = spec_field(..., reals(), "N m, or a fraction of the effort limit with relative")
    kind: str = spec_field("step", choice("constant", "step", "sine"), "time profile")
    interval: tuple | None = spec_field(None, optional(interval), "[t_start, t_end] in s (absent: always)")
    frequency: float = spec_field(1.0, real(), "rad/s (sine)")
    phase: float = spec_field(0.0, real(), "rad (sine)")
    relative: bool = spec_field(False, flag, "amplitude as a fraction of each joint's effort limit")
    joints: tuple | None = _JOINTS
    random = False


@dataclass(frozen=True)
class InputLimitSpec(_Checked):
    """The effort limits lowered to ``scale`` times their value (:class:`symctl.sim.InputLimit`)."""

    type: str = "limit"
    scale: float = spec_field(..., real(0.0, 1.0, lo_open=True), "fraction of each joint's effort limit, (0, 1]")
    interval: tuple | None = spec_field(None, optional(interval), "[t_start, t_end] in s (absent: always)")
    joints: tuple | None = _JOINTS
    random = False


@dataclass(frozen=True)
class OutputDisturbanceSpec(_Checked):
    """Additive disturbance on the measured output (:class:`symctl.sim.OutputDisturbance`)."""

    type: str = "output"
    amplitude: float | tuple = spec_field(..., reals(), "rad or m, or a fraction of the output with relative")
    interval: tuple | None = spec_field(None, optional(interval), "[t_start, t_end] in s (absent: always)")
    relative: bool = spec_field(False, flag, "amplitude as a fraction of the current output")
    joints: tuple | None = _JOINTS
    random = False


def _during(v, path):
    if not isinstance(v, (list, tuple)) or not v:
        raise InputError(path, v, "a list of [t_on, t_off] intervals in s")
    iv = tuple(pair(x, f"{path}[{i}]") for i, x in enumerate(v))
    if any(b[0] < a[1] for a, b in zip(iv, iv[1:])):
        raise InputError(path, v, "sorted intervals that do not overlap")
    return iv


@dataclass(frozen=True)
class PayloadSpec(_Checked):
    """The plant's payload (kg), for the whole run or during intervals (:class:`symctl.sim.PayloadChange`)."""

    type: str = "payload"
    mass: float = spec_field(..., _NONNEG, "kg")
    during: tuple | None = spec_field(None, optional(_during), "[[t_on, t_off], ...] in s (absent: the whole run)")
    random = False


@dataclass(frozen=True)
class UncertaintySpec:
    """Every link's inertial parameters scaled by U[1 - spread, 1 + spread] per run
    (:class:`symctl.sim.ParameterUncertainty`)."""

    type: str = "uncertainty"
    spread: float = spec_field(0.1, real(0.0, 0.999999), "relative spread in [0, 1)")

    def __post_init__(self):
        check_fields(self)

    @property
    def random(self) -> bool:
        return self.spread > 0


COMPONENT_TYPES = {"noise": Noise, "input": InputDisturbanceSpec, "limit": InputLimitSpec, "output": OutputDisturbanceSpec,
                   "payload": PayloadSpec, "uncertainty": UncertaintySpec}


def component_from_dict(v, path):
    """A scenario component of the type its ``type`` key names."""
    return _tagged_from_dict(COMPONENT_TYPES, "type", "component", v, path)


def scenario_from_list(v, path):
    """A scenario: a (possibly empty) list of components."""
    if isinstance(v, tuple) and all(type(c) in COMPONENT_TYPES.values() for c in v):
        return v
    if not isinstance(v, (list, tuple)):
        raise InputError(path, v, f"a list of components (tables with a type: {sorted(COMPONENT_TYPES)}); [] is nominal")
    return tuple(c if type(c) in COMPONENT_TYPES.values() else component_from_dict(c, f"{path}[{i}]")
                 for i, c in enumerate(v))
