"""Every error a user can provoke in the numerical core, pinned by its structure (issue 10, issue 30):
for each case the exception type and its structured fields (``field``; ``where`` of a URDF error,
the file of a FileFormatError, the point of an IKError), in tests/golden/error_fields.json; and the
whole message (field, value, what was expected) of a short list of representative cases, the
texts a person reads, in tests/golden/errors.json.  After a deliberate change, regenerate both
and read the diff:

    .venv/bin/python tests/test_golden_errors.py --regenerate
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

GOLDEN = Path(__file__).with_name("golden") / "errors.json"
FIELDS = Path(__file__).with_name("golden") / "error_fields.json"

#: the cases whose whole message is pinned: one or two per area and kind of message
REPRESENTATIVE = (
    "check_ts(0)", "multi_step durations count", "Reference t non-uniform", "circle normal 0", "trapezoidal v_max 2-D",
    "scara_ik out of reach", "mico_ik out of reach", "LinearESO w0 < 0", "Kalman q length", "check_eso w0 and gains",
    "terminal lambda inf", "AOA acc_low below 0", "minimize cost shape", "minimize options type",
    "settling_time r1 == r0", "tracking_metrics output", "simulate diverged", "simulate reference",
    "SimResult.load dq shape", "Plant substeps", "MPCSettings N1 > N2", "PID n 0", "FuzzyCTC gu NaN",
    "Mamdani triangle", "NARXPredictor outputs twice", "MLP x_std 0", "RunStreams runs repeated",
    "run_jobs chunk_runs 0", "mapped mass_matrix symbolic of another size", "TD step before reset",
)


def _cases():
    from helpers import robot

    from symctl.control import CTC, PID, FuzzyCTC
    from symctl.control.fuzzy import Mamdani
    from symctl.control.nnmpc import NNMPC
    from symctl.control.adrc import ADRC, PDAcceleration
    from symctl.mpc.problem import MPCProblem, MPCSettings
    from symctl.mpc.solvers import GradientSolver, make_solver
    from symctl.control.ppf import PPF, transformed_error
    from symctl.control.td import TrackingDifferentiator
    from symctl.metrics import overshoot, settling_time, tracking_metrics
    from symctl.nn import generate_dataset
    from symctl.nn.narx import MLP
    from symctl.nn.train import train_mlp
    from symctl.observe import KalmanDisturbanceObserver, LinearESO, NonlinearESO
    from symctl.optim import AOA, PSO, minimize
    from symctl.sim import (InputDisturbance, MeasurementNoise, OutputDisturbance, ParameterUncertainty, PayloadChange,
                            Scenario, simulate)
    from symctl.sim.plant import Plant
    from symctl.stability import (check_b0_mismatch, check_eso, check_sampled_ctc, check_sampled_pid,
                                  check_terminal_constraint)
    from symctl.traj import (Reference, circle, mico_ik, multi_step, scara_ik, sinusoid, spiral_to_circle, square,
                             trapezoidal)
    from symctl.traj.ik import NumericalIK
    from symctl.traj.joint import cubic_coefficients, point_to_point, quintic_coefficients, time_grid
    from symctl.traj.reference import check_ts
    from symctl.traj.task import time_law

    arm = robot("planar2dof")
    ref = multi_step([[0.1, 0.2]], [0.05], 0.01)
    t = np.arange(5) * 0.1
    z = np.zeros((5, 2))

    def pred():
        from helpers import random_predictor
        return random_predictor()

    return {
        # traj
        "check_ts(0)": lambda: check_ts(0.0),
        "check_ts('a')": lambda: check_ts("a"),
        "time_grid duration 0": lambda: time_grid(0.0, 0.01),
        "multi_step ragged": lambda: multi_step([[0.1, 0.2], [0.3]], [1.0, 1.0], 0.01),
        "multi_step durations count": lambda: multi_step([[0.1], [0.2]], [1.0], 0.01),
        "multi_step negative duration": lambda: multi_step([[0.1], [0.2]], [1.0, -1.0], 0.01),
        "sinusoid negative frequency": lambda: sinusoid([1.0], -1.0, 1.0, 0.01),
        "cubic tf <= t0": lambda: cubic_coefficients(1.0, 1.0, 0.0, 1.0),
        "quintic tf <= t0": lambda: quintic_coefficients(2.0, 1.0, 0.0, 1.0),
        "point_to_point kind": lambda: point_to_point([0.0], [1.0], 1.0, 0.01, kind="septic"),
        "Reference t 2-D": lambda: Reference(np.zeros((3, 2)), z[:3], z[:3], z[:3]),
        "Reference t non-uniform": lambda: Reference(np.array([0.0, 0.1, 0.3, 0.4, 0.5]), z, z, z),
        "Reference q rows": lambda: Reference(t, z[:4], z, z),
        "Reference dq NaN": lambda: Reference(t, z, np.full((5, 2), np.nan), z),
        "Reference x shape": lambda: Reference(t, z, z, z, np.zeros((5, 2))),
        "Reference window horizon": lambda: ref.window(0, 99),
        "time_law kind": lambda: time_law(np.linspace(0, 1, 3), "septic"),
        "circle radius 0": lambda: circle([0, 0, 0], 0.0, 1.0, 0.01),
        "circle normal 0": lambda: circle([0, 0, 0], 0.1, 1.0, 0.01, normal=(0, 0, 0)),
        "spiral r_start < 0": lambda: spiral_to_circle([0, 0, 0], -0.1, 0.1, 1.0, 1.0, 0.01),
        "square side 0": lambda: square([0, 0, 0], 0.0, 1.0, 0.01),
        "scara_ik out of reach": lambda: scara_ik(np.array([5.0]), np.array([0.0]), 1.0, 1.0),
        "mico_ik out of reach": lambda: mico_ik(np.array([5.0]), np.array([0.0]), np.array([0.0]), 0.3, 0.3, 0.3, 0.1),
        "NumericalIK joints": lambda: NumericalIK(arm, joints=[0, 5]),
        "NumericalIK method": lambda: NumericalIK(arm, method="bfgs"),
        # stability
        "check_eso order 1": lambda: check_eso(1, w0=10.0),
        "check_eso order 13": lambda: check_eso(13, w0=10.0),
        "check_eso discretization": lambda: check_eso(3, w0=10.0, Ts=0.01, discretization="tustin"),
        "check_eso w0 and gains": lambda: check_eso(3, w0=10.0, gains=[1, 2, 3]),
        "check_eso w0 negative": lambda: check_eso(3, w0=-1.0),
        "check_eso gains NaN": lambda: check_eso(3, gains=[1.0, np.nan, 1.0]),
        "check_eso gains count": lambda: check_eso(3, gains=[1.0, 2.0]),
        "check_eso w0 list": lambda: check_eso(3, w0=[20.0, 30.0]),
        "check_eso gains strings": lambda: check_eso(3, gains=["a", 1.0, 2.0]),
        "sampled CTC kp shape": lambda: check_sampled_ctc(arm, [1.0, 2.0, 3.0], 1.0, 0.01),
        "sampled CTC kv NaN": lambda: check_sampled_ctc(arm, 1.0, [1.0, np.nan], 0.01),
        "sampled CTC q shape": lambda: check_sampled_ctc(arm, 1.0, 1.0, 0.01, q=[0.1, 0.2, 0.3]),
        "sampled PID ki shape": lambda: check_sampled_pid(arm, 1.0, [1.0, 2.0, 3.0], 0.0, 0.01),
        "sampled PID dq NaN": lambda: check_sampled_pid(arm, 1.0, 0.0, 0.0, 0.01, dq=[np.nan, 0.0]),
        "b0 mismatch lengths": lambda: check_b0_mismatch([1.0, 2.0], [1.0, 2.0, 3.0]),
        "b0 mismatch NaN": lambda: check_b0_mismatch([1.0, 2.0], [1.0, np.nan]),
        "b0 mismatch scalar NaN": lambda: check_b0_mismatch([1.0, 2.0], np.nan),
        "b0 mismatch scalar negative": lambda: check_b0_mismatch([1.0, 2.0], -1.0),
        "b0 mismatch string": lambda: check_b0_mismatch(["a", 2.0], [1.0, 2.0]),
        "check_eso Ts 0": lambda: check_eso(3, w0=10.0, Ts=0.0),
        "terminal N_u > N_2": lambda: check_terminal_constraint(1, 1, 5, 4),
        "terminal lambda inf": lambda: check_terminal_constraint(1, 1, 1, 4, N_s=2, lam=np.inf),
        "terminal n_y -1": lambda: check_terminal_constraint(-1, 1, 1, 4),
        "terminal N_s -1": lambda: check_terminal_constraint(1, 1, 1, 4, N_s=-1),
        "b0 mismatch negative b0": lambda: check_b0_mismatch([1.0, 2.0], [1.0, -2.0]),
        "sampled PID Ts 0": lambda: check_sampled_pid(arm, [1, 1], [0, 0], [0, 0], 0.0),
        # observe
        "LinearESO w0 < 0": lambda: LinearESO([-1.0, 1.0], [1.0, 1.0], 0.01),
        "LinearESO b0 0": lambda: LinearESO([1.0, 1.0], [0.0, 1.0], 0.01),
        "LinearESO Ts 0": lambda: LinearESO([1.0, 1.0], [1.0, 1.0], 0.0),
        "LinearESO discretization": lambda: LinearESO([1.0, 1.0], [1.0, 1.0], 0.01, discretization="tustin"),
        "LinearESO zoh per-run w0": lambda: LinearESO(np.ones((3, 2)), [1.0, 1.0], 0.01, discretization="zoh"),
        "LinearESO reset runs": lambda: LinearESO(np.ones((3, 2)), [1.0, 1.0], 0.01).reset(2, np.zeros((2, 2))),
        "NonlinearESO alpha": lambda: NonlinearESO([1.0], [1.0], 0.01, alpha=(1.0, 1.5, 0.25)),
        "NonlinearESO d": lambda: NonlinearESO([1.0], [1.0], 0.01, d=0.0),
        "Kalman b0": lambda: KalmanDisturbanceObserver([0.0], 0.01),
        "Kalman Ts": lambda: KalmanDisturbanceObserver([1.0], -0.01),
        "Kalman r": lambda: KalmanDisturbanceObserver([1.0], 0.01, r_meas=0.0),
        "Kalman Ts 0": lambda: KalmanDisturbanceObserver([1.0], 0.0),
        "Kalman q < 0": lambda: KalmanDisturbanceObserver([1.0], 0.01, q_process=(1e-8, -1e-6, 1.0)),
        "Kalman q text": lambda: KalmanDisturbanceObserver([1.0], 0.01, q_process="ab"),
        "Kalman q length": lambda: KalmanDisturbanceObserver([1.0], 0.01, q_process=(1e-8, 1.0)),
        "Kalman q never corrects f": lambda: KalmanDisturbanceObserver([1.0], 0.01, q_process=(1.0, 0.0, 0.0)),
        # symbolic
        "mass_matrix q as a 2x3 matrix": lambda: robot("ur5").mass_matrix(np.zeros((2, 3))),
        "mass_matrix q NaN": lambda: robot("ur5").mass_matrix([np.nan] * 6),
        "mapped mass_matrix symbolic of another size": lambda: robot("ur5").mass_matrix.map(3)(__import__("casadi").SX.sym("q", 5, 1)),
        "base_parameters tol 0.5": lambda: arm.base_parameters(tol=0.5),
        "linearize scalar q": lambda: arm.linearize(0.1, [0.0, 0.0], [0.0, 0.0]),
        # optim
        "minimize cost not callable": lambda: minimize(3, [0], [1], "aoa"),
        "Optimizer.solve cost not callable": lambda: AOA().solve(3, [0.0], [1.0], problems=1, population=4, iterations=2,
                                                                 seed=0),
        "minimize options with an instance": lambda: minimize(lambda X: X.sum(-1), [0], [1], AOA(), options={"c1": 2}),
        "AOA tf_switch above 1": lambda: AOA(tf_switch=1.5),
        "AOA acc_low below 0": lambda: AOA(acc_low=-0.1),
        "PSO v_clamp 0": lambda: PSO(v_clamp=0.0),
        "minimize bounds empty": lambda: minimize(lambda X: X.sum(-1), [], [], "aoa"),
        "minimize bounds shapes": lambda: minimize(lambda X: X.sum(-1), [0, 0], [1], "aoa"),
        "minimize bounds inf": lambda: minimize(lambda X: X.sum(-1), [0, -np.inf], [1, 1], "aoa"),
        "minimize lower > upper": lambda: minimize(lambda X: X.sum(-1), [0, 2], [1, 1], "aoa"),
        "minimize method": lambda: minimize(lambda X: X.sum(-1), [0], [1], "ga"),
        "minimize options type": lambda: minimize(lambda X: X.sum(-1), [0], [1], "aoa", options=[1]),
        "minimize unknown option": lambda: minimize(lambda X: X.sum(-1), [0], [1], "pso", options={"c9": 1.0}),
        "minimize cost shape": lambda: minimize(lambda X: X.sum(), [0], [1], "pso", population=4, iterations=1),
        "minimize cost -inf": lambda: minimize(lambda X: np.full(X.shape[:-1], -np.inf), [0], [1], "pso",
                                               population=4, iterations=1),
        "minimize cost complex": lambda: minimize(lambda X: X.sum(-1) + 1j, [0], [1], "pso", population=4,
                                                  iterations=1),
        "minimize population 1": lambda: minimize(lambda X: X.sum(-1), [0], [1], "pso", population=1),
        "minimize on_failure": lambda: minimize(lambda X: X.sum(-1), [0], [1], "pso", on_failure="explode"),
        # metrics
        "tracking_metrics output": lambda: tracking_metrics(None, output="z"),
        "overshoot r1 == r0": lambda: overshoot(t, t, 1.0, 1.0),
        "settling_time r1 == r0": lambda: settling_time(t, t, 1.0, 1.0),
        # sim
        "simulate diverged": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref, diverged="ignore"),
        "simulate runs 0": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref, runs=0),
        "simulate max_speed 0": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref, max_speed=0.0),
        "simulate robot": lambda: simulate("planar2dof", PID(2, 1, 0, 0, 0.01), ref),
        "simulate reference of 1 sample": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), Reference(
            np.array([0.0]), np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)))),
        "simulate plant Ts": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref, plant=Plant(arm, 0.02)),
        "multi_step setpoints text": lambda: multi_step("ab", [0.1], 0.01),
        "trapezoidal one via point": lambda: trapezoidal([[0.0, 0.0]], 1.0, 1.0, 0.01),
        "trapezoidal via points text": lambda: trapezoidal("ab", 1.0, 1.0, 0.01),
        "trapezoidal v_max 0": lambda: trapezoidal([[0.0], [1.0]], 0.0, 1.0, 0.01),
        "trapezoidal v_max 2-D": lambda: trapezoidal([[0.0], [1.0]], [[1.0]], 1.0, 0.01),
        "trapezoidal a_max of 2 for 3 joints": lambda: trapezoidal([[0.0] * 3, [1.0] * 3], 1.0, [1.0, 2.0], 0.01),
        "trapezoidal a_max text": lambda: trapezoidal([[0.0], [1.0]], 1.0, "fast", 0.01),
        "trapezoidal dwell inf": lambda: trapezoidal([[0.0], [1.0]], 1.0, 1.0, 0.01, dwell=np.inf),
        "multi_step setpoints 3-D": lambda: multi_step(np.zeros((2, 1, 2)), [0.1, 0.1], 0.01),
        "simulate controller": lambda: simulate(arm, object(), ref),
        "simulate reference": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), [0.1, 0.2]),
        "simulate scenario": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref, scenario=[PayloadChange(0.1)]),
        "simulate reference joints": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), multi_step([[0.1]], [0.05], 0.01)),
        "simulate controller joints": lambda: simulate(arm, PID(3, 1, 0, 0, 0.01), ref),
        "simulate controller Ts": lambda: simulate(arm, PID(2, 1, 0, 0, 0.02), ref),
        "Plant substeps": lambda: Plant(arm, 0.01, substeps=0),
        "Plant substeps string": lambda: Plant(arm, 0.01, substeps="many"),
        "Plant backend": lambda: Plant(arm, 0.01, backend="gpu"),
        "Plant integrator": lambda: Plant(arm, 0.01, integrator="euler"),
        "Plant.cached Ts string": lambda: Plant.cached(arm, "ten ms"),
        "Plant.cached substeps list": lambda: Plant.cached(arm, 0.01, substeps=[1]),
        "Plant.cached backend": lambda: Plant.cached(arm, 0.01, backend="gpu"),
        "PayloadChange negative": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref, scenario=Scenario(PayloadChange(-1.0))),
        "ParameterUncertainty spread 1": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref,
                                                          scenario=Scenario(ParameterUncertainty(spread=1.0))),
        "ParameterUncertainty scales shape": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref, runs=2,
                                                              scenario=Scenario(ParameterUncertainty(scales=[1, 2, 3]))),
        "ParameterUncertainty scales 0": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref,
                                                          scenario=Scenario(ParameterUncertainty(scales=[1.0, 0.0]))),
        "ParameterUncertainty scales NaN": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref,
                                                            scenario=Scenario(ParameterUncertainty(scales=np.nan))),
        "PayloadChange 2-D": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref, runs=2,
                                              scenario=Scenario(PayloadChange([[0.1, 0.2]]))),
        "PayloadChange per-run count": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref, runs=2,
                                                        scenario=Scenario(PayloadChange([0.1, 0.2, 0.3]))),
        "PayloadChange string": lambda: simulate(arm, PID(2, 1, 0, 0, 0.01), ref, scenario=Scenario(PayloadChange("a"))),
        "InputDisturbance interval string": lambda: InputDisturbance(1.0, "step", ("a", 1.0)),
        "InputDisturbance kind": lambda: InputDisturbance(1.0, "ramp"),
        "InputDisturbance interval": lambda: InputDisturbance(1.0, "step", (2.0, 1.0)),
        "OutputDisturbance interval": lambda: OutputDisturbance(0.5, (2.0, 1.0)),
        "MeasurementNoise variance": lambda: MeasurementNoise(0.0, -1.0),
        "MeasurementNoise clip inf": lambda: MeasurementNoise(0.0, 1.0, clip=np.inf),
        "MeasurementNoise clip < 0": lambda: MeasurementNoise(0.0, 1.0, clip=-0.1),
        "InputDisturbance frequency inf": lambda: InputDisturbance(1.0, "sine", frequency=np.inf),
        "InputDisturbance phase NaN": lambda: InputDisturbance(1.0, "sine", phase=np.nan),
        "InputDisturbance changed after construction": lambda: _changed(InputDisturbance(1.0), arm, ref),
        "Scenario component": lambda: Scenario(PayloadChange(0.1), "noise"),
        **{f"SimResult.load {what}": (lambda what=what: _damaged_result(arm, ref, what)) for what in (
            "t decreasing", "t repeated", "q missing", "dq shape", "y shape", "u shape", "u_cmd shape", "q_ref shape", "dq_ref shape",
            "ddq_ref shape", "compute_time shape", "x_ref 3-D", "t NaN", "q_ref NaN", "Ts negative", "Ts string")},
        "SimResult.load NaN compute_time (allowed)": lambda: _damaged_result(arm, ref, "compute_time NaN"),
        "SimResult.load two samples, t decreasing": lambda: _damaged_result(arm, multi_step([[0.1, 0.2]], [0.01], 0.01),
                                                                           "t decreasing"),
        # control
        "PID n 0": lambda: PID(0, 1, 0, 0, 0.01),
        "PID gains shape": lambda: PID(2, [1, 2, 3], 0, 0, 0.01).reset(1),
        "PID gains NaN": lambda: PID(2, [1, np.nan], 0, 0, 0.01).reset(1),
        "CTC model_parameters": lambda: CTC(arm, 100.0, 20.0, model_parameters=[1.0]),
        "TD r0": lambda: TrackingDifferentiator([-1.0], 0.01),
        "TD Ts": lambda: TrackingDifferentiator([1.0], 0.0),
        "TD step before reset": lambda: TrackingDifferentiator([1.0], 0.01).step(np.zeros((1, 1))),
        "PPF lengths": lambda: PPF([1.0, 1.0], [0.1], [1.0, 1.0]),
        "PPF eta_inf": lambda: PPF([1.0], [0.0], [1.0]),
        "PPF eta0 <= eta_inf": lambda: PPF([0.1], [0.2], [1.0]),
        "PPF gamma": lambda: PPF([1.0], [0.1], [0.0]),
        "transformed_error outside": lambda: transformed_error(np.array([2.0]), np.array([1.0])),
        "MPCSettings decomposition": lambda: MPCSettings(decomposition="diagonal"),
        "MPCSettings N2 0": lambda: MPCSettings(N2=0),
        "MPCSettings Ns -1": lambda: MPCSettings(Ns=-1),
        "MPCSettings nu -1": lambda: MPCSettings(nu=-1.0),
        "MPCSettings N1 > N2": lambda: MPCSettings(N1=5, N2=4),
        "MPCSettings Nu > N2": lambda: MPCSettings(Nu=5, N2=4),
        "MPCSettings R < 0": lambda: MPCSettings(R=-1.0),
        "MPCProblem joint": lambda: MPCProblem(pred(), MPCSettings(decomposition="per-joint"), u_min=[-1, -1],
                                               u_max=[1, 1], joint=5),
        "MPCProblem u_min > u_max": lambda: MPCProblem(pred(), MPCSettings(), u_min=[2, -1], u_max=[1, 1]),
        "GradientSolver kind": lambda: GradientSolver("newton"),
        "make_solver": lambda: make_solver("de"),
        "ADRC inner_output": lambda: ADRC(PDAcceleration(2, 1.0, 1.0), LinearESO([1.0, 1.0], [1.0, 1.0], 0.01),
                                          inner_output="jerk"),
        "ADRC velocity": lambda: ADRC(PDAcceleration(2, 1.0, 1.0), LinearESO([1.0, 1.0], [1.0, 1.0], 0.01),
                                      velocity="guessed"),
        "ADRC joints": lambda: ADRC(PDAcceleration(3, 1.0, 1.0), LinearESO([1.0, 1.0], [1.0, 1.0], 0.01)),
        "ADRC model_disturbance": lambda: ADRC(PDAcceleration(2, 1.0, 1.0), LinearESO([1.0, 1.0], [1.0, 1.0], 0.01),
                                               model_disturbance=3),
        "CTC kp NaN": lambda: CTC(arm, [np.nan, 1.0], 20.0).reset(1),
        "FuzzyCTC gu NaN": lambda: FuzzyCTC(arm, 1.0, 1.0, ge=1.0, gde=1.0, gu=np.nan).reset(1),
        "Mamdani triangle": lambda: Mamdani(input_mf={"N": (1.0, 0.0, -1.0), "Z": (-1.0, 0.0, 1.0), "P": (0.0, 1.0, 2.0)}),
        "TD h0": lambda: TrackingDifferentiator([1.0], 0.01, h0=-1.0),
        "MPCSettings Q length": lambda: MPCProblem(pred(), MPCSettings(Q=[1.0, 2.0, 3.0]), u_min=[-1, -1], u_max=[1, 1]),
        "NNMPC prescribed without ppf": lambda: NNMPC(pred(), MPCSettings(prescribed=True), "aoa", u_min=[-1, -1],
                                                      u_max=[1, 1]),
        "NNMPC ppf joints": lambda: NNMPC(pred(), MPCSettings(prescribed=True), "aoa", u_min=[-1, -1], u_max=[1, 1],
                                          ppf=PPF([1.0], [0.1], [1.0])),
        "NNMPC measurement shape": lambda: _nnmpc_step(pred(), ref),
        # nn
        "generate_dataset runs 2": lambda: generate_dataset(arm, 0.01, 1.0, 2),
        "generate_dataset split": lambda: generate_dataset(arm, 0.01, 1.0, 3, split=(0.5, 0.5, 0.5)),
        "MLP shapes": lambda: MLP(np.zeros((3, 2)), np.zeros(2), np.zeros((1, 3)), np.zeros(1), np.zeros(2),
                                  np.ones(2), np.zeros(1), np.ones(1), (0,)),
        "MLP outputs count": lambda: MLP(np.zeros((3, 2)), np.zeros(3), np.zeros((1, 3)), np.zeros(1), np.zeros(2),
                                         np.ones(2), np.zeros(1), np.ones(1), (0, 1)),
        "MLP x_std 0": lambda: MLP(np.zeros((3, 2)), np.zeros(3), np.zeros((1, 3)), np.zeros(1), np.zeros(2),
                                   np.array([1.0, 0.0]), np.zeros(1), np.ones(1), (0,)),
        "MLP y_std negative": lambda: MLP(np.zeros((3, 2)), np.zeros(3), np.zeros((1, 3)), np.zeros(1), np.zeros(2),
                                          np.ones(2), np.zeros(1), -np.ones(1), (0,)),
        "NARXPredictor outputs twice": lambda: _narx_twice(),
        "train_mlp method": lambda: train_mlp(np.zeros((10, 2)), np.zeros((10, 1)), np.zeros((4, 2)), np.zeros((4, 1)),
                                              hidden=2, method="sgd"),
        # run streams and chunked rows (issue 14)
        **_chunk_cases(arm, ref),
    }


def _chunk_cases(arm, ref):
    import tempfile

    from symctl.control import PID
    from symctl.mpc.solvers import MetaheuristicSolver
    from symctl.sim import simulate
    from symctl.streams import RunStreams
    from symctl.study.chunks import check_chunk_runs, chunk_spans, concat_runs, merge_chunk_records
    from symctl.study.runner import run_jobs

    s = RunStreams(0, 2)
    a = {"first_run": 0, "runs": 2, "per_run": {"x": [1.0, 2.0]}}
    pid = PID(2, 1.0, 0.0, 0.0, 0.01)
    return {
        "RunStreams runs 0": lambda: RunStreams(0, 0),
        "RunStreams runs bool": lambda: RunStreams(0, True),
        "RunStreams runs dict": lambda: RunStreams(0, {"a": 1}),
        "RunStreams runs repeated": lambda: RunStreams(0, [1, 1]),
        "RunStreams runs float": lambda: RunStreams(0, [0.5]),
        "RunStreams runs 19 floats": lambda: RunStreams(0, [0.5] * 19),
        "RunStreams runs 20 floats": lambda: RunStreams(0, [0.5] * 20),
        "RunStreams runs 19 repeated": lambda: RunStreams(0, [1] * 19),
        "RunStreams runs 20 repeated": lambda: RunStreams(0, [1] * 20),
        "RunStreams seed negative": lambda: RunStreams(-1, 2),
        "RunStreams family negative": lambda: RunStreams(0, 2, (-1,)),
        "RunStreams size None": lambda: s.random(),
        "RunStreams size first axis": lambda: s.standard_normal((3, 2)),
        "RunStreams integers empty range": lambda: s.integers(3, 3, size=(2, 1)),
        "RunStreams integers float bound": lambda: s.integers(0.5, 3, size=(2, 1)),
        "RunStreams spawn negative": lambda: s.spawn(-1),
        "RunStreams dtype": lambda: s.random((2, 1), dtype=np.float32),
        "RunStreams out float32": lambda: s.random(out=np.empty((2, 2), dtype=np.float32)),
        "RunStreams out list": lambda: s.random(out=[[0.0], [0.0]]),
        "RunStreams out batch": lambda: s.random(out=np.empty((3, 2))),
        "RunStreams uniform size": lambda: s.uniform(0.0, 1.0, size=(1, 2)),
        "RunStreams integers size": lambda: s.integers(0, 3, size=None),
        "RunStreams normal size": lambda: s.normal(0.0, 1.0, size=(4,)),
        "simulate first_run negative": lambda: simulate(arm, pid, ref, runs=2, first_run=-1),
        "solver rng of another batch": lambda: _solve_with_streams(MetaheuristicSolver),
        "chunk_spans runs 0": lambda: chunk_spans(0, 5),
        "chunk_spans runs float": lambda: chunk_spans(2.5, 1),
        "chunk_spans chunk 0": lambda: chunk_spans(5, 0),
        "check_chunk_runs bool": lambda: check_chunk_runs(True),
        "merge_chunk_records gap": lambda: merge_chunk_records([a, dict(a, first_run=3)], lambda per: {}),
        "merge_chunk_records not from 0": lambda: merge_chunk_records([dict(a, first_run=1)], lambda per: {}),
        "concat_runs other fields": lambda: concat_runs([a, {"first_run": 2, "runs": 1, "per_run": {"y": [1.0]}}]),
        "run_jobs chunk_runs 0": lambda: run_jobs([], Path(tempfile.gettempdir()) / "symctl-never-written" / "r.jsonl",
                                                 chunk_runs=0, progress=False),
    }


def _solve_with_streams(cls):
    from helpers import random_predictor

    from symctl.mpc.problem import MPCProblem, MPCSettings

    prob = MPCProblem(random_predictor(), MPCSettings(), u_min=-np.ones(2), u_max=np.ones(2))
    sol = cls("pso", population=4, iterations=2)
    sol.bind_runs(range(3))
    return sol.solve(prob, np.zeros((2, prob.n_p)))


def _narx_twice():
    """Two networks that both predict output 0 of a 2-output plant."""
    from symctl.nn.narx import MLP, NARXPredictor

    net = MLP(np.zeros((3, 8)), np.zeros(3), np.zeros((1, 3)), np.zeros(1), np.zeros(8), np.ones(8), np.zeros(1),
              np.ones(1), (0,))
    return NARXPredictor([net, net], 2, 1, 1, 0.01)


def _nnmpc_step(predictor, ref):
    from symctl.mpc.problem import MPCSettings
    from symctl.control.nnmpc import NNMPC

    c = NNMPC(predictor, MPCSettings(), "aoa", u_min=[-1, -1], u_max=[1, 1], compiled=False)
    c.reset(1)
    return c.step(0, np.zeros((1, 3)), np.zeros((1, 2)), ref)


def _changed(component, arm, ref):
    """A field set to a bad value after construction is caught when the run starts."""
    from symctl.control import PID
    from symctl.sim import Scenario, simulate

    component.kind = "ramp"
    simulate(arm, PID(2, 1, 0, 0, 0.01), ref, scenario=Scenario(component))


_TMP = None


def _damaged_result(arm, ref, what):
    """Save a valid result, damage one array or meta field, load it back (NO ERROR where the
    damage is allowed, e.g. NaN compute times after every run diverged)."""
    import tempfile

    from symctl.control import PID
    from symctl.sim import simulate

    global _TMP
    res = simulate(arm, PID(2, 1, 0, 0, 0.01), ref)
    with tempfile.TemporaryDirectory(prefix="symctl-golden-") as tmp:  # removed even when the load raises
        _TMP = tmp
        _load_damaged(res.save(Path(tmp) / "r.npz"), what)


def _load_damaged(path, what):
    from symctl.sim import SimResult

    z = dict(np.load(path))
    meta = json.loads(str(z["meta"]))
    key, _, kind = what.partition(" ")
    if kind == "shape":
        z[key] = z[key][..., :-1] if z[key].ndim > 1 else z[key][:-1]
    elif kind == "decreasing":
        z[key] = z[key][::-1].copy()
    elif kind == "repeated":
        z[key] = z[key].copy()
        z[key][2] = z[key][1]
    elif kind == "missing":
        del z[key]
    elif kind == "NaN":
        z[key] = z[key].copy()
        z[key].flat[1] = np.nan
    elif kind == "3-D":
        z[key] = np.zeros((2, 2, 2))
    elif key == "Ts":
        meta["Ts"] = -0.01 if kind == "negative" else "ten ms"
    z["meta"] = np.array(json.dumps(meta))
    np.savez(path, **z)
    SimResult.load(path)


def _raised(fn):
    """What ``fn()`` raised (None when nothing)."""
    try:
        fn()
    except Exception as exc:  # noqa: BLE001 - recorded, so the test shows what leaked
        return exc
    return None


def _text(fn):
    from symctl.errors import SymctlError

    exc = _raised(fn)
    if exc is None:
        return "NO ERROR"
    if not isinstance(exc, SymctlError):
        return f"NOT A SYMCTL ERROR {type(exc).__name__}: {exc}"
    text = f"{type(exc).__name__}: {exc}"  # temporary paths replaced: the text is the same on every run
    return text.replace(str(_TMP), "<tmp>") if _TMP else text


def _fields(fn) -> dict:
    """The type and structured fields of what ``fn()`` raised."""
    from symctl.errors import SymctlError

    exc = _raised(fn)
    if exc is None:
        return {"type": "NO ERROR"}
    if not isinstance(exc, SymctlError):
        return {"type": f"NOT A SYMCTL ERROR {type(exc).__name__}"}
    out = {"type": type(exc).__name__}
    for name in ("field", "where", "point", "sample"):
        if hasattr(exc, name):
            out[name] = getattr(exc, name)
    if hasattr(exc, "path"):
        out["file"] = Path(exc.path).name
    return out


@pytest.mark.parametrize("name", list(json.loads(GOLDEN.read_text())) if GOLDEN.is_file() else [])
def test_a_representative_error_text_equals_its_golden_text(name):
    assert _text(_cases()[name]) == json.loads(GOLDEN.read_text())[name]


@pytest.mark.parametrize("name", list(json.loads(FIELDS.read_text())) if FIELDS.is_file() else [])
def test_an_error_s_type_and_fields_equal_their_golden_values(name):
    assert _fields(_cases()[name]) == json.loads(FIELDS.read_text())[name]


def test_every_case_is_a_symctl_error_with_golden_fields():
    golden = json.loads(FIELDS.read_text())
    assert sorted(golden) == sorted(_cases())
    bad = [k for k, v in golden.items() if v["type"].startswith("NOT A SYMCTL ERROR")
           or (v["type"] == "NO ERROR") != k.endswith("(allowed)")]
    assert bad == []


def test_the_golden_texts_are_the_representative_cases():
    assert sorted(json.loads(GOLDEN.read_text())) == sorted(REPRESENTATIVE)


if __name__ == "__main__" and "--regenerate" in sys.argv:
    sys.path.insert(0, str(Path(__file__).parent))
    import warnings

    warnings.simplefilter("ignore")
    cases = _cases()
    FIELDS.write_text(json.dumps({k: _fields(f) for k, f in cases.items()}, indent=1, sort_keys=True) + "\n")
    GOLDEN.write_text(json.dumps({k: _text(cases[k]) for k in REPRESENTATIVE}, indent=1, sort_keys=True) + "\n")
    print(f"wrote {FIELDS} and {GOLDEN}")


def test_a_damaged_result_case_leaves_no_temporary_directory():
    case = next(k for k in json.loads(FIELDS.read_text()) if k.startswith("SimResult.load"))
    _text(_cases()[case])
    assert _TMP is not None and Path(_TMP).name.startswith("symctl-golden-")
    assert not Path(_TMP).exists()
