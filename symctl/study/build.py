"""A study spec turned into the objects it names: robot, references, scenarios, predictor calls,
controllers; and the checks that need the robot (:func:`check_study`).

Every builder takes the spec object and returns a fresh object; the robot is loaded once per
process per robot spec (workers of a pool or a cluster rebuild it from the spec's data).
"""

from __future__ import annotations

import functools
import json

import numpy as np

from symctl.errors import InputError, IKError, ShapeError

from .spec_fields import to_dict
from .spec_world import Circle, FrictionSpec, MultiStep, PointToPoint, Sinusoid, Spiral, Square, Trapezoidal

__all__ = ["load", "reference", "scenario", "predictor_calls", "predictor_key", "predictor_fingerprint",
           "trained_predictor", "effort_limits", "actuators"]


def _robot_kwargs(spec) -> dict:
    fr = spec.friction
    friction = None if fr == "urdf" else False if fr == "none" else (fr.viscous, fr.coulomb)
    g = spec.gravity if isinstance(spec.gravity, float) else list(spec.gravity)
    arm = spec.armature if isinstance(spec.armature, bool) else list(spec.armature)
    return {"payload": spec.payload, "armature": None if arm is True else arm, "gravity": g,
            "inertia_check": spec.inertia_check, "ee_frame": spec.ee_frame, "friction": friction}


@functools.lru_cache(maxsize=8)
def _load(text: str):
    from symctl.robots import load_robot
    from .spec_world import RobotSpec
    from .spec_fields import from_dict

    spec = from_dict(RobotSpec, json.loads(text), "robot")
    return load_robot(spec.name, **_robot_kwargs(spec))


def load(spec):
    """The robot of a :class:`~symctl.study.spec_world.RobotSpec` (one object per process and spec)."""
    return _load(json.dumps(to_dict(spec), sort_keys=True))


def actuators(spec, robot):
    """``(motors, drives)`` of the robot spec's actuators, or ``(None, None)``."""
    if spec.actuators is None:
        return None, None
    from symctl.actuators import DCMotor, HBridgePWM, scara_drives, scara_motors

    a = spec.actuators
    if a.preset == "scara":
        if robot.nq != 3:
            raise ShapeError("robot.actuators.preset", f"robot '{robot.name}' with {robot.nq} joints",
                             "the 3-joint SCARA the 'scara' drives were written for")
        return scara_motors(), scara_drives()
    if len(a.motors) != robot.nq:  # (a spec without a preset has motors and a drive)
        raise ShapeError("robot.actuators.motors", len(a.motors), f"{robot.nq} motors (robot '{robot.name}' has "
                                                                  f"{robot.nq} joints)")
    motors = [DCMotor(**to_dict(m)) for m in a.motors]
    return motors, HBridgePWM(**to_dict(a.drive))


def effort_limits(spec, robot) -> np.ndarray:
    """What the controllers command at most: joint torques, or duty cycles (1) with actuators."""
    return np.ones(robot.nq) if spec.actuators is not None else np.asarray(robot.effort_limits, float)


def _vec(value, n, path, robot, scalar_ok=True):
    a = np.atleast_1d(np.asarray(value, float))
    if a.size == 1 and scalar_ok:
        return np.full(n, float(a[0]))
    if a.shape != (n,):
        raise ShapeError(path, f"{a.size} values", f"{n} (robot '{robot.name}' has {n} joints)")
    return a


def _task_path(spec, Ts):
    from symctl.traj import circle, spiral_to_circle, square

    if isinstance(spec, Circle):
        return circle(spec.center, spec.radius, spec.duration, Ts, turns=spec.turns, normal=spec.normal,
                      timing=spec.timing)
    if isinstance(spec, Spiral):
        return spiral_to_circle(spec.center, spec.r_start, spec.radius, spec.spiral_time, spec.circle_time, Ts,
                                turns_per_second=spec.turns_per_second, normal=spec.normal)
    return square(spec.center, spec.side, spec.side_time, Ts, normal=spec.normal, timing=spec.timing)


def _through_ik(spec, robot, Ts, name, path):
    from symctl.traj import NumericalIK, task_to_joint

    if len(spec.center) != 3:
        raise ShapeError(f"{path}.center", f"{len(spec.center)} values", "[x, y, z] (3 values, m)")
    task = _task_path(spec, Ts)
    guess = np.zeros(robot.nq) if spec.q_guess is None else _vec(spec.q_guess, robot.nq, f"{path}.q_guess", robot)
    joints = None if spec.joints is None else list(spec.joints)
    if joints is not None and (max(joints) >= robot.nq or len(set(joints)) != len(joints)):
        raise InputError(f"{path}.joints", list(spec.joints), f"distinct joint indices in [0, {robot.nq - 1}]")
    try:
        if spec.ik == "mico":
            q = _mico_ik(robot, task, guess, joints, path)
        else:
            q = NumericalIK(robot, joints=joints, q_fixed=guess, method="newton").solve(task.x, q_start=guess)
    except IKError as exc:
        raise InputError(f"{path}", name, f"a path robot '{robot.name}' can reach ({exc})") from None
    return task_to_joint(robot, task, q, joints=joints, name=name)


#: largest end-effector distance (m) between a closed-form IK solution's FK and the path
IK_TOLERANCE = 1e-6


def _mico_ik(robot, task, guess, joints, path):
    """The thesis's closed-form MICO IK (eq. 3.5-3.6) of q1..q3, the other joints held at ``guess``;
    refused unless the robot's own FK puts the end effector on the path (a silently different
    model would otherwise follow another trajectory)."""
    from symctl.metrics import task_space_positions
    from symctl.robots import thesis
    from symctl.traj import mico_ik

    if robot.nq != 4 or joints != [0, 1, 2]:
        raise InputError(f"{path}.ik", "mico", f"a 4-joint MICO with joints = [0, 1, 2] (robot '{robot.name}' has "
                                               f"{robot.nq} joints, joints = {joints})")
    p = thesis.MICO
    q = np.tile(guess, (len(task.t), 1))
    q[:, 0], q[:, 1], q[:, 2] = mico_ik(task.x[:, 0], task.x[:, 1], task.x[:, 2], p["l1"], p["l2"], p["l3"], p["l4"])
    every = max(1, len(q) // 50)  # 50 points along the path suffice to see another model
    gap = float(np.max(np.linalg.norm(task_space_positions(robot, q[::every]) - task.x[::every], axis=1)))
    if gap > IK_TOLERANCE:
        raise InputError(f"{path}.ik", "mico", f"a robot whose FK matches the thesis's MICO link lengths (the "
                                               f"closed-form solution is {gap:.3g} m off the path on robot '{robot.name}')")
    return q


def _joint_reference(spec, robot, Ts, name, path):
    from symctl.traj import multi_step, point_to_point, sinusoid, trapezoidal

    n = robot.nq
    if isinstance(spec, MultiStep):
        sp = np.asarray(spec.setpoints)
        if sp.shape[1] != n:
            raise ShapeError(f"{path}.setpoints", f"rows of {sp.shape[1]} values", f"{n} (robot '{robot.name}' has {n} joints)")
        dur = np.broadcast_to(np.asarray(spec.durations, float), (sp.shape[0],))
        return multi_step(sp, dur, Ts, name=name)
    if isinstance(spec, Sinusoid):
        a, f, o, ph = (_vec(getattr(spec, k), n, f"{path}.{k}", robot)
                       for k in ("amplitude", "frequency", "offset", "phase"))
        return sinusoid(a, f, spec.duration, Ts, offset=o, phase=ph, name=name)
    if isinstance(spec, PointToPoint):
        return point_to_point(_vec(spec.start, n, f"{path}.start", robot), _vec(spec.goal, n, f"{path}.goal", robot),
                              spec.duration, Ts, kind=spec.kind, hold=spec.hold, name=name)
    if isinstance(spec, Trapezoidal):
        P = np.asarray(spec.via_points)
        if P.shape[1] != n:
            raise ShapeError(f"{path}.via_points", f"rows of {P.shape[1]} values", f"{n} (robot '{robot.name}' has {n} joints)")
        return trapezoidal(P, _vec(spec.v_max, n, f"{path}.v_max", robot), _vec(spec.a_max, n, f"{path}.a_max", robot),
                           Ts, dwell=spec.dwell, name=name)
    return _through_ik(spec, robot, Ts, name, path)


def reference(spec, robot, Ts: float, name: str):
    """``(Reference, q0)`` of a reference spec (``q0``: the initial plant position, or None)."""
    path = f"references.{name}"
    ref = _joint_reference(spec, robot, Ts, name, path)
    q0 = None if spec.q0 is None else _vec(spec.q0, robot.nq, f"{path}.q0", robot)
    return ref, q0


def _component(c, robot, path):
    from symctl.sim import (InputDisturbance, InputLimit, MeasurementNoise, OutputDisturbance, ParameterUncertainty,
                            PayloadChange)

    kw = {k: (list(v) if isinstance(v, tuple) else v) for k, v in to_dict(c).items() if k != "type"}
    for key in ("mean", "variance", "amplitude"):
        if isinstance(kw.get(key), list):
            kw[key] = _vec(kw[key], robot.nq, f"{path}.{key}", robot, scalar_ok=False)
    for j in kw.get("joints") or ():
        if j >= robot.nq:
            raise InputError(f"{path}.joints", list(c.joints), f"joint indices in [0, {robot.nq - 1}] (robot "
                                                               f"'{robot.name}' has {robot.nq} joints)")
    cls = {"noise": MeasurementNoise, "input": InputDisturbance, "limit": InputLimit, "output": OutputDisturbance,
           "payload": PayloadChange, "uncertainty": ParameterUncertainty}[c.type]
    if c.type == "payload" and kw.get("during") is not None:
        kw["during"] = [list(x) for x in c.during]
    return cls(**kw)


def scenario(components, robot, name: str):
    """The :class:`symctl.sim.Scenario` of a scenario spec (a tuple of components)."""
    from symctl.sim import Scenario

    return Scenario(*(_component(c, robot, f"scenarios.{name}[{i}]") for i, c in enumerate(components)), name=name)


def predictor_calls(study, robot) -> tuple[dict, dict]:
    """The keyword arguments of :func:`symctl.nn.generate_dataset` (after the robot) and of
    :func:`symctl.nn.train_predictor` (after the data set) that the spec's predictor makes.  These
    two dictionaries, with the robot's spec, are *the* cache key of the trained predictor: what is
    not in them cannot change the network, and everything in them is passed to the calls."""
    d, w = study.predictor.data, study.predictor.network
    n = robot.nq
    vec = lambda v, k: None if v is None else _vec(v, n, f"predictor.data.{k}", robot).tolist()  # noqa: E731
    data = {"Ts": study.Ts, "duration": d.duration, "runs": d.runs, "seed": d.seed, "q_low": vec(d.q_low, "q_low"),
            "q_high": vec(d.q_high, "q_high"), "u_amplitude": vec(d.u_amplitude, "u_amplitude"),
            "kp": vec(d.kp, "kp"), "kd": vec(d.kd, "kd"), "split": list(d.split), "hold": list(d.hold),
            "setpoint_hold": list(d.setpoint_hold)}
    hidden = list(w.hidden) if isinstance(w.hidden, tuple) else w.hidden
    net = {"n_u": w.n_u, "n_y": w.n_y, "hidden": hidden, "per_output": w.per_output, "method": w.method,
           "epochs": w.epochs, "patience": w.patience, "seed": w.seed}
    if w.inputs is not None:  # the joints each network sees, as regressor indices (the training call's form)
        from symctl.nn.narx import regressor_indices

        for i, js in enumerate(w.inputs):
            if max(js) >= n:
                raise InputError(f"predictor.network.inputs[{i}]", list(js), f"joint indices in [0, {n - 1}]")
        net["inputs"] = [list(regressor_indices(n, w.n_u, w.n_y, js)) for js in w.inputs]
    return data, net


def predictor_key(study, robot) -> dict:
    """The cache key of the study's predictor: the robot's spec and the two calls' arguments."""
    data, net = predictor_calls(study, robot)
    return {"robot": to_dict(study.robot), "data": data, "network": net}


def predictor_fingerprint(study, robot) -> str:
    from .artifacts import fingerprint

    return fingerprint(predictor_key(study, robot))


def trained_predictor(study, robot, out, log=print):
    """The study's predictor from ``out/predictor.npz`` when it was trained under the same key,
    else generated and trained now (data set ``out/dataset.npz``, cached the same way)."""
    from pathlib import Path

    from symctl.nn import NARXDataset, NARXPredictor, generate_dataset, train_predictor

    from .artifacts import cached_artifact

    out = Path(out)
    key = predictor_key(study, robot)
    data, net = key["data"], key["network"]
    motors, drives = actuators(study.robot, robot)

    def dataset():
        from symctl.errors import SimulationDiverged

        try:
            return generate_dataset(robot, actuators=motors, drives=drives, **data)
        except SimulationDiverged as exc:
            raise InputError("predictor.data", {k: data[k] for k in ("u_amplitude", "kp", "kd")},
                             f"an excitation robot '{robot.name}' survives (the data set's simulation diverged: "
                             f"{exc}); give smaller u_amplitude / kp / kd, scaled to the joints' inertias") from None

    def train():
        ds = cached_artifact(out / "dataset.npz", {"robot": key["robot"], "data": data}, dataset, NARXDataset.load,
                             NARXDataset.save, log=log)
        return train_predictor(ds, progress=True, **net).predictor

    return cached_artifact(out / "predictor.npz", key, train, NARXPredictor.load, NARXPredictor.save, log=log)
