"""The plant driven through DC motors (issue 12): the commanded duty cycle (or voltage) is held
over a sample, the motors turn it into joint torques, and the armature currents of the motors
with an inductance are part of the state.

Per sample: ``V = drive.voltage(u)`` (an :class:`~symctl.actuators.HBridgePWM` per joint; duty
cycles in [-1, 1]) or ``V = motor.voltage(u)`` (``command="voltage"``: volts, clipped to V_max),
held constant; then RK4 substeps of

    di/dt = (V - R i - Kb gear dq) / L                   (motors with L > 0; else i static)
    ddq   = FD(q, dq, gear eff Kt i - gear^2 b_r dq - F(dq))   with M + diag(gear^2 J_r)

(:mod:`symctl.actuators.dc_motor`).  The rotor inertias enter the mass matrix as extra armature
(the forward dynamics is rebuilt with it), so the model's own ``robot.forward_dynamics`` is not
the plant's.  ``substeps="auto"`` bounds |lambda| h by 0.5 over the stiffest linearised mode of
this whole ODE (mechanical, electrical R / L and the motors' back-EMF damping), estimated at the
same states as :func:`symctl.sim.plant.stiffest_mode`.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symctl.codegen.native import BatchFunction
from symctl.errors import InputError, ShapeError
from symctl.memo import PerObjectCache

from .plant import AUTO_LAMBDA_H, AUTO_MAX_SUBSTEPS, probe_states

__all__ = ["ActuatedPlant"]

_ACTUATED_PLANTS = PerObjectCache("actuated plants per robot")


def _checked_motors(motors, robot) -> list:
    """One DCMotor per joint, as a list."""
    from symctl.actuators import DCMotor

    motors = list(motors) if isinstance(motors, (list, tuple)) else None
    if motors is None or len(motors) != robot.nq:
        raise ShapeError("actuators", "not a list" if motors is None else f"{len(motors)} motors",
                         f"one DCMotor per joint ({robot.nq} for {robot.name})")
    for k, m in enumerate(motors):
        if not isinstance(m, DCMotor):
            raise InputError(f"actuators[{k}]", type(m).__name__, "a symctl.actuators.DCMotor")
    return motors


def _checked_drives(drives, command, n):
    """The drives of a command: one HBridgePWM per joint for duty cycles, none for voltages."""
    from symctl.actuators import HBridgePWM

    if command not in ("duty", "voltage"):
        raise InputError("command", command, "'duty' (through the H-bridges) or 'voltage'")
    if command == "voltage":
        if drives is not None:
            raise InputError("drives", type(drives).__name__, "None with command='voltage' (the controller commands "
                                                              "armature voltages: no H-bridge between)")
        return None
    drives = [drives] * n if isinstance(drives, HBridgePWM) else (list(drives) if isinstance(drives, (list, tuple))
                                                                  else drives)
    if not isinstance(drives, list) or len(drives) != n or not all(isinstance(d, HBridgePWM) for d in drives):
        raise InputError("drives", drives, f"an HBridgePWM, or one per joint ({n}), for duty-cycle commands")
    return drives


class ActuatedPlant:
    """Discrete-time plant ``(q, dq, i, V, p) -> (q+, dq+, i+, tau)`` over a batch of runs.

    Parameters
    ----------
    robot, Ts, substeps, backend
        As for :class:`~symctl.sim.plant.Plant` (the stiffness estimate includes the motors).
    motors : list of DCMotor
        One per joint (``LinearDCDrive`` for a prismatic joint).
    drives : HBridgePWM or list of HBridgePWM, optional
        The bridges turning duty cycles into voltages (one for all joints or one per joint);
        None with ``command="voltage"``.
    command : {"duty", "voltage"}
        What the controller commands.

    Notes
    -----
    ``tau`` is the joint torque at the start of the sample (the motors' torque varies within it).
    Friction, payload and parameter scales are the robot's (``p`` as for :class:`Plant`).
    """

    def __init__(self, robot, Ts, motors, drives=None, command="duty", substeps="auto", backend="auto"):
        from symctl.symbolic.aba import aba
        from symctl.symbolic.functions import spatial_bodies
        from symctl.traj.reference import check_ts

        n = robot.nq
        self.robot, self.Ts, self.n = robot, check_ts(Ts), n
        motors = _checked_motors(motors, robot)
        drives = _checked_drives(drives, command, n)
        self.motors, self.drives, self.command = motors, drives, command
        if backend not in ("native", "vm", "auto"):
            raise InputError("backend", backend, "'native', 'vm' or 'auto'")
        self.backend = backend
        self.inductive = [k for k, m in enumerate(motors) if m.L > 0]
        ne = len(self.inductive)
        self.n_current = ne
        F = robot.functions
        arm = np.asarray(robot.armature, float) + np.array([m.armature for m in motors])
        q, dq, V = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("V", n)
        i = ca.SX.sym("i", ne)
        p = ca.SX.sym("p", len(robot.parameter_names))
        bodies = spatial_bodies(F.tree, F.base_bodies, F.payload_spec, p=p)
        fric = robot.friction_function(None)

        def currents(ii, vv):
            """Every motor's current: the state for inductive motors, static for the others."""
            out, e = [], 0
            for k, m in enumerate(motors):
                if m.L > 0:
                    out.append(ii[e])
                    e += 1
                else:
                    out.append(m.static_current(V[k], vv[k]))
            return out

        def torques(ii, vv):
            cur = currents(ii, vv)
            return ca.vertcat(*[m.torque(cur[k], vv[k]) for k, m in enumerate(motors)])

        def f(qq, vv, ii):
            ddq = aba(F.tree, bodies, qq, vv, torques(ii, vv) - fric(vv), F.gravity, arm)
            di = ca.vertcat(*[motors[k].current_rate(ii[e], V[k], vv[k]) for e, k in enumerate(self.inductive)]) \
                if ne else ca.SX(0, 1)
            return vv, ddq, di

        self.stiffest = None
        if isinstance(substeps, str):
            if substeps != "auto":
                raise InputError("substeps", substeps, "a positive integer or 'auto'")
            self.stiffest = self._stiffest(q, dq, i, V, p, f)
            substeps = min(AUTO_MAX_SUBSTEPS, max(1, int(np.ceil(self.stiffest * self.Ts / AUTO_LAMBDA_H - 1e-9))))
        if isinstance(substeps, bool) or int(substeps) != substeps or int(substeps) < 1:
            raise InputError("substeps", substeps, "a positive integer or 'auto'")
        self.substeps = int(substeps)
        self.integrator = "rk4"
        h = self.Ts / self.substeps
        # one RK4 substep as a function folded over the substeps: the generated C has one body and a
        # loop, so its size and gcc's time do not grow with the substeps (an inductive motor needs
        # |lambda| h <= 0.5 with lambda = R / L: 96 substeps for the SCARA's joint 3 at Ts = 20 ms)
        x = ca.vertcat(q, dq, i)
        par = ca.vertcat(V, p)
        k1 = f(q, dq, i)
        k2 = f(q + h / 2 * k1[0], dq + h / 2 * k1[1], i + h / 2 * k1[2])
        k3 = f(q + h / 2 * k2[0], dq + h / 2 * k2[1], i + h / 2 * k2[2])
        k4 = f(q + h * k3[0], dq + h * k3[1], i + h * k3[2])
        x_next = ca.vertcat(*[s0 + h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]) for j, s0 in enumerate((q, dq, i))])
        substep = ca.Function("actuated_substep", [x, par], [x_next], {"cse": True})
        X = ca.MX.sym("x", x.shape[0])
        Pm = ca.MX.sym("par", par.shape[0])
        XN = substep.fold(self.substeps)(X, ca.repmat(Pm, 1, self.substeps))
        tau_f = ca.Function("tau0", [q, dq, i, V], [torques(i, dq)])
        Qm, DQm, Im, Vm, PPm = (ca.MX.sym(nm, sz) for nm, sz in (("q", n), ("dq", n), ("i", ne), ("V", n),
                                                                 ("p", p.shape[0])))
        xn = ca.Function("fold", [X, Pm], [XN])(ca.vertcat(Qm, DQm, Im), ca.vertcat(Vm, PPm))
        self.step_function = ca.Function("actuated_step", [Qm, DQm, Im, Vm, PPm],
                                         [xn[:n], xn[n:2 * n], xn[2 * n:], tau_f(Qm, DQm, Im, Vm)],
                                         ["q", "dq", "i", "V", "p"], ["q_next", "dq_next", "i_next", "tau"])
        self._batch = {}

    def _stiffest(self, q, dq, i, V, p, f):
        """Largest |eigenvalue| of the linearised actuated ODE at V = 0 and zero currents, over the
        states of :func:`symctl.sim.plant.probe_states`."""
        J = ca.Function("J", [q, dq, i, V, p], [ca.jacobian(ca.vertcat(*f(q, dq, i)), ca.vertcat(q, dq, i))])
        z_i, z_v, p0 = np.zeros(self.n_current), np.zeros(self.n), self.robot.nominal_parameters
        return max(float(np.max(np.abs(np.linalg.eigvals(np.asarray(J(qq, vv, z_i, z_v, p0))))))
                   for qq, vv in probe_states(self.robot))

    @classmethod
    def cached(cls, robot, Ts, motors, drives=None, command="duty", substeps="auto", backend="auto"):
        """The actuated plant of ``robot`` for these motors and options, built once per robot
        object (keyed by the motors' and drives' parameters)."""
        import json

        from symctl.actuators import HBridgePWM

        ds = [drives] if isinstance(drives, HBridgePWM) else (list(drives) if isinstance(drives, (list, tuple)) else drives)
        key = json.dumps({"Ts": float(Ts), "motors": [m.describe() if hasattr(m, "describe") else repr(m)
                                                      for m in (motors if isinstance(motors, (list, tuple)) else [motors])],
                          "drives": None if ds is None else [repr(d) for d in ds], "command": command,
                          "substeps": substeps if isinstance(substeps, str) else repr(substeps), "backend": backend},
                         sort_keys=True, default=repr)
        return _ACTUATED_PLANTS.get(robot, (cls, key), lambda: cls(robot, Ts, motors, drives, command, substeps,
                                                                    backend))

    def voltage(self, u) -> np.ndarray:
        """The voltages (B, n) of commands u (B, n): through the bridges, or clipped to V_max."""
        u = np.asarray(u, float)
        if self.command == "duty":
            return np.stack([self.drives[k].voltage(u[:, k]) for k in range(self.n)], axis=1)
        return np.stack([self.motors[k].voltage(u[:, k]) for k in range(self.n)], axis=1)

    def batch(self, runs: int) -> BatchFunction:
        if runs not in self._batch:
            self._batch[runs] = BatchFunction(self.step_function, runs, self.backend)
        return self._batch[runs]

    def describe(self) -> dict:
        return {"command": self.command, "motors": [m.describe() for m in self.motors],
                "drives": None if self.drives is None else [{"V_supply": d.V_supply, "resolution": d.resolution,
                                                             "deadband": d.deadband} for d in self.drives]}
