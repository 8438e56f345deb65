"""Closed-loop batch simulation: B runs advance in lockstep, one native call per step."""

from __future__ import annotations

import json
import time

import numpy as np

from symctl.control.base import reset_controller
from symctl.errors import InputError, ShapeError, SimulationDiverged
from symctl.traj.reference import Reference
from symctl.validate import check_choice, check_float, check_int, per_run, refuse_floating_base
from symctl.streams import check_first_run

from .drives import MotorDrive, TorqueDrive
from .plant import Plant
from .result import SimResult
from .scenario import Scenario

__all__ = ["simulate", "controller_ts"]


def controller_ts(controller) -> float | None:
    """The sampling time a controller was built for (its own, its observer's or its predictor's)."""
    fn = getattr(controller, "sampling_time", None)  # Controller.sampling_time; duck-typed ones may lack it
    return fn() if callable(fn) else None


def _plant_of(robot, Ts, plant, actuators, drives, command, substeps, integrator, backend):
    """(plant, actuated plant or None) of simulate's options: the given plant, the robot's, or the
    plant driven through ``actuators`` (refusing drives / a command without them)."""
    if actuators is None and (drives is not None or command is not None):
        raise InputError("actuators", None, f"DC motors (one symctl.actuators.DCMotor per joint) for "
                                            f"{'drives=' if drives is not None else f'command={command!r}'}: without "
                                            "them the controller's outputs are joint torques")
    if actuators is None:  # the robot's plant for these options, built once (Plant.cached checks them)
        return (plant if plant is not None else
                Plant.cached(robot, Ts, substeps=substeps, integrator=integrator, backend=backend)), None
    from .actuated import ActuatedPlant

    if plant is not None:
        raise InputError("plant", type(plant).__name__, "None with actuators (the actuated plant is built from them)")
    if integrator != "rk4":
        raise InputError("integrator", integrator, "'rk4' with actuators")
    act = ActuatedPlant.cached(robot, Ts, actuators, drives, "duty" if command is None else command, substeps, backend)
    return act, act


def simulate(robot, controller, reference, *, runs: int = 1, scenario: Scenario | None = None, seed: int = 0,
             first_run: int = 0, substeps: int | str = "auto", integrator: str = "rk4", q0=None, dq0=None, plant: Plant | None = None,
             backend: str = "auto", velocity: str = "true", progress: bool = False,
             diverged: str = "raise", max_speed: float = 1e4, actuators=None, drives=None,
             command: str | None = None) -> SimResult:
    """Simulate ``controller`` tracking ``reference`` on ``robot`` for ``runs`` runs.

    At every sample k: the measurement ``y = q + output disturbance + noise``; the controller
    computes ``u = controller.step(k, y, dy, reference)`` for the whole batch (timed); the input
    disturbance is added, the torque saturated, and the plant advanced by one ZOH period.

    Parameters
    ----------
    runs
        number of independent runs B (Monte Carlo draws of the scenario)
    scenario
        payload, disturbances, noise, parameter uncertainty (default nominal)
    seed
        seeds every random draw of the scenario
    first_run
        index of the batch's first run in a larger study: the batch is runs
        ``first_run .. first_run + runs - 1``.  Every run draws its scenario (and a controller
        with random draws, e.g. a metaheuristic MPC, its solver's numbers) from its own stream
        keyed by (seed, run index) (:class:`symctl.streams.RunStreams`), so run r's trajectory is
        bit for bit the same whether it is simulated alone, in one batch or in any chunk.
    q0, dq0
        initial state (n,) or (B, n); default the reference's first sample, at rest
    velocity
        ``"true"`` (controllers see the plant velocity) or ``"difference"`` (backward
        difference of the measured output)
    diverged
        ``"raise"``: a non-finite torque (InputError) or plant state
        (:class:`~symctl.errors.SimulationDiverged`) is an error naming the sample; ``"nan"``: runs
        whose torque or state becomes non-finite (or |dq| > max_speed) are frozen and reported
        as NaN from that sample on (used by gain tuning, where unstable candidates are expected).
        ``result.meta["diverged"]`` lists the sample index of divergence per run (-1: none).
        Once every run has diverged the simulation stops: the remaining samples, commands and
        ``compute_time`` entries are NaN (use ``np.nanmean`` for timing statistics).
    actuators, drives, command
        DC motors (one :class:`~symctl.actuators.DCMotor` per joint)
        between the controller and the joints (:class:`~symctl.sim.actuated.ActuatedPlant`): the
        controller then commands duty cycles through ``drives`` (an
        :class:`~symctl.actuators.HBridgePWM`, or one per joint) or, with ``command="voltage"``,
        armature voltages; an input disturbance adds to that command. The result's ``u`` is the
        joint torque at the start of each sample, ``voltage`` the applied voltages and
        ``current`` the armature currents of the motors with an inductance (the others' current
        is static). ``command`` defaults to ``"duty"`` with actuators; ``drives`` or ``command``
        without ``actuators`` is an error (the outputs would be applied as torques), and so are
        ``drives`` with ``command="voltage"``.
    """
    B, seed, first_run = _check_call(robot, controller, reference, scenario, runs, seed, first_run, max_speed,
                                     diverged, velocity)
    n, K, Ts = robot.nq, len(reference), reference.Ts
    plant, act = _plant_of(robot, Ts, plant, actuators, drives, command, substeps, integrator, backend)
    _check_sampling(plant, controller, Ts)
    scenario = _scenario_for(scenario, act)
    P = scenario.prepare(B, n, Ts, robot.effort_limits, robot.nominal_parameters, seed, first_run, samples=K)
    q = per_run("q0", reference.q[0] if q0 is None else q0, B, n)
    dq = per_run("dq0", np.zeros(n) if dq0 is None else dq0, B, n)
    rec = _Recording(B, K, n, q, dq)
    reset_controller(controller, B, first_run)
    batch = plant.batch(B)
    drive = TorqueDrive(batch, scenario) if act is None else MotorDrive(batch, scenario, act, B, K, n)
    steps = range(K - 1)
    if progress:
        from tqdm import tqdm

        steps = tqdm(steps, desc=f"simulate {getattr(controller, 'name', type(controller).__name__)}", unit="step")
    q = _loop(steps, controller, reference, scenario, P, rec, drive, q, dq, velocity, diverged, max_speed)
    rec.Y[:, K - 1] = scenario.measure(K - 1, reference.t[-1], q)
    meta = {"robot": robot.name, "Ts": Ts, "runs": B, "first_run": first_run, "seed": seed, "substeps": plant.substeps,
            "integrator": plant.integrator, "velocity": velocity, "reference": reference.name,
            "reference_meta": reference.meta, "scenario": scenario.describe(), "controller": _described(controller),
            "backend": batch.backend, "diverged": rec.div_at.tolist()}
    return rec.result(reference, drive, meta)


def _loop(steps, controller, reference, scenario, P, rec, drive, q, dq, velocity, diverged, max_speed):
    """The samples: measure, command, drive the plant one period; returns the final state q."""
    B, n = q.shape
    Ts = reference.Ts
    y_prev = None
    for k in steps:
        t = reference.t[k]
        y = rec.Y[:, k] = scenario.measure(k, t, q)
        dy = dq if velocity == "true" else (np.zeros_like(y) if y_prev is None else (y - y_prev) / Ts)
        y_prev = y
        u, finite = _command(controller, k, y, dy, reference, rec, B, n, diverged)
        q_new, dq_new, ua = drive.step(k, t, q, dq, u, scenario.plant_parameters(k, t, P))
        q, dq = rec.advance(k, q, dq, q_new, dq_new, ua, finite, drive, diverged, max_speed, Ts)
        if diverged == "nan" and not rec.alive.any():  # every run diverged: nothing is left to simulate
            rec.UC[:, k + 1:] = np.nan
            rec.CT[k + 1:] = np.nan
            break
    return q


def _described(controller):
    return controller.describe() if hasattr(controller, "describe") else type(controller).__name__


def _check_call(robot, controller, reference, scenario, runs, seed, first_run, max_speed, diverged, velocity):
    """simulate's arguments checked: (runs, seed, first run)."""
    check_choice("diverged", diverged, ("raise", "nan"))
    check_choice("velocity", velocity, ("true", "difference"))
    B = check_int("runs", runs, 1)
    check_float("max_speed", max_speed, 0.0, np.inf, lo_open=True, hi_open=False)
    seed = check_int("seed", seed, 0)
    first_run = check_first_run(first_run, B)
    from symctl.robots.robot import Robot

    refuse_floating_base(robot, "simulate (fixed-base for now: contacts are not modelled)")
    if not isinstance(robot, Robot):
        raise InputError("robot", type(robot).__name__, "a symctl Robot (symctl.load_robot(...))")
    if not (callable(getattr(controller, "step", None)) and callable(getattr(controller, "reset", None))):
        raise InputError("controller", type(controller).__name__,
                         "a controller with reset(runs) and step(k, y, dy, reference) (symctl.control.Controller)")
    if not isinstance(reference, Reference):
        raise InputError("reference", type(reference).__name__, "a symctl.traj.Reference")
    if scenario is not None and not isinstance(scenario, Scenario):
        raise InputError("scenario", type(scenario).__name__,
                         "a Scenario (wrap the components: Scenario(InputDisturbance(...), ...))")
    n = robot.nq
    if reference.n != n:
        raise ShapeError("reference", f"{reference.n} joints", f"{n} joints of {robot.name}")
    if getattr(controller, "n", n) != n:
        raise ShapeError("controller", f"{controller.n} joints", f"{n} joints of {robot.name}")
    if len(reference) < 2:
        raise InputError("reference", f"{len(reference)} samples", "at least 2 samples")
    return B, seed, first_run


def _scenario_for(scenario, act):
    scenario = scenario or Scenario()
    if act is not None and scenario.limits_input:
        raise InputError("scenario", scenario.name, "no InputLimit with actuators= (the command is a voltage or a "
                                                    "duty cycle, not a torque to saturate)")
    return scenario


def _check_sampling(plant, controller, Ts) -> None:
    if abs(plant.Ts - Ts) > 1e-12 * Ts:
        raise InputError("plant.Ts", plant.Ts, f"the reference's sampling time {Ts}")
    cts = controller_ts(controller)
    if cts is not None and abs(cts - Ts) > 1e-9 * Ts:
        raise InputError(f"{type(controller).__name__} sampling time", cts,
                         f"the reference's sampling time {Ts} s (build the controller with Ts={Ts})")


def _command(controller, k, y, dy, reference, rec, B, n, diverged):
    """The controller's (B, n) command at sample k (timed into rec.CT, recorded in rec.UC) and
    which runs' commands are finite (a non-finite one is an error, or with diverged="nan" zero)."""
    t0 = time.perf_counter()
    u = controller.step(k, y, dy, reference)
    rec.CT[k] = time.perf_counter() - t0
    u = np.asarray(u, dtype=float)
    if u.shape != (B, n):
        u = np.broadcast_to(u, (B, n)) if u.shape in ((n,), (1, n)) else u
        if u.shape != (B, n):
            raise ShapeError(f"{type(controller).__name__}.step output", u.shape, f"({B}, {n})")
    finite = np.all(np.isfinite(u), axis=1)
    if not finite.all():
        if diverged == "raise":
            raise InputError(f"{type(controller).__name__}.step output at sample {k}", "non-finite torque",
                             "finite torques")
        u = np.where(finite[:, None], u, 0.0)
    rec.UC[:, k] = u
    return u, finite


class _Recording:
    """The batch's trajectories (B runs x K samples), the divergence bookkeeping, the result."""

    def __init__(self, B, K, n, q, dq):
        self.Q, self.DQ, self.Y = np.empty((B, K, n)), np.empty((B, K, n)), np.empty((B, K, n))
        self.U, self.UC, self.CT = np.empty((B, K - 1, n)), np.empty((B, K - 1, n)), np.empty(K - 1)
        self.Q[:, 0], self.DQ[:, 0] = q, dq
        self.div_at = np.full(B, -1)
        self.alive = np.ones(B, dtype=bool)

    def advance(self, k, q, dq, q_new, dq_new, ua, finite, drive, diverged, max_speed, Ts):
        """The state after sample k: the new one, or (diverged="nan") the last finite one of runs
        that diverged now or before (frozen, at rest)."""
        # fast path: a sum is finite iff no entry is NaN / inf (barring overflow of huge finite
        # values, which the exact per-run test below then sorts out)
        if diverged == "raise" and not np.isfinite(q_new.sum() + dq_new.sum()):
            bad = ~(np.all(np.isfinite(q_new), axis=1) & np.all(np.isfinite(dq_new), axis=1))
            if bad.any():
                raise SimulationDiverged(k + 1, np.flatnonzero(bad).tolist(), Ts)
        if diverged == "nan":
            ok = (finite & np.all(np.isfinite(q_new), axis=1) & np.all(np.isfinite(dq_new), axis=1)
                  & np.all(np.abs(dq_new) <= max_speed, axis=1))
            newly = self.alive & ~ok
            self.div_at[newly] = k + 1
            self.alive &= ok
            q = np.where(self.alive[:, None], q_new, q)
            dq = np.where(self.alive[:, None], dq_new, 0.0 * dq)
            drive.commit(self.alive)
        else:
            q, dq = q_new, dq_new
            drive.commit(None)
        self.U[:, k] = ua
        self.Q[:, k + 1], self.DQ[:, k + 1] = q, dq
        drive.record(k)
        return q, dq

    def result(self, reference, drive, meta) -> SimResult:
        for b in np.flatnonzero(self.div_at >= 0):
            self.Q[b, self.div_at[b]:] = np.nan
            self.DQ[b, self.div_at[b]:] = np.nan
            self.Y[b, self.div_at[b]:] = np.nan
            self.U[b, self.div_at[b] - 1:] = np.nan
        meta.update(drive.meta())
        from .result import _jsonable

        meta = json.loads(json.dumps(meta, default=_jsonable))  # exactly what save/load round-trips
        res = SimResult(reference.t.copy(), self.Q, self.DQ, self.Y, self.U, self.UC, reference.q.copy(),
                        reference.dq.copy(), reference.ddq.copy(), None if reference.x is None else reference.x.copy(),
                        self.CT, meta)
        drive.finish(res, self.div_at, meta)
        return res
