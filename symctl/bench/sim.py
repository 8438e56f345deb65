"""``symctl bench sim`` and ``symctl bench optim``.

sim: closed-loop CTC (Kp = 1000, Kv = 112.5) on the PUMA 560, Ts = 1 ms, 1000 steps of a
sinusoidal reference, batch sizes 1, 100, 1000 (``symctl.sim.simulate``: one native call per
step for the controller and one for the plant), against a plain per-run Python loop that calls
the same CasADi functions (the CTC law and the RK4 plant step, unbatched ``casadi.Function``)
on a subset of runs, all in the same process.  Reports run-steps per second and the ratio.

optim: per-solve wall time of AOA / PSO / TLBO with P = 8, 10 iterations, D = 2 on the sphere
(the cost is negligible: this is the optimizer's own overhead), as single solves and as 1000
problems solved at once with ``minimize_many``.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .table import print_table

__all__ = ["run_sim_bench", "run_optim_bench"]


def run_sim_bench(batches=(1, 100, 1000), steps=1000, loop_runs=5, markdown=False):
    from symctl.control import CTC
    from symctl.robots import load_robot
    from symctl.sim import Plant, simulate
    from symctl.traj import sinusoid

    robot = load_robot("puma560")
    Ts = 1e-3
    ref = sinusoid(0.3, 0.5, steps * Ts, Ts, offset=[0.0, 0.4, -0.3, 0.0, 0.0, 0.0])
    plant = Plant(robot, Ts)
    rows = []
    # warm-up: compile the native functions for every batch size outside the timing
    for B in batches:
        simulate(robot, CTC(robot, 1000.0, 112.5), ref, runs=B, plant=plant)
    for B in batches:
        t0 = time.perf_counter()
        res = simulate(robot, CTC(robot, 1000.0, 112.5), ref, runs=B, plant=plant)
        el = time.perf_counter() - t0
        rows.append({"batch": B, "seconds": el, "run_steps_per_s": B * (len(ref) - 1) / el,
                     "max_error_rad": float(np.nanmax(np.abs(res.error)))})
    # baseline: per-run Python loop over plain casadi.Function calls
    from symctl.control.ctc import ctc_law_function

    law = ctc_law_function(robot)
    step = plant.step_function
    p = robot.nominal_parameters
    kp, kv = np.full(6, 1000.0), np.full(6, 112.5)
    t0 = time.perf_counter()
    for _ in range(loop_runs):
        q, dq = ref.q[0].copy(), np.zeros(6)
        for k in range(len(ref) - 1):
            u = law(q, dq, ref.q[k], ref.dq[k], ref.ddq[k], kp, kv, p)
            q, dq, _ = step(q, dq, u, p)
            q, dq = np.asarray(q).ravel(), np.asarray(dq).ravel()
    loop_rate = loop_runs * (len(ref) - 1) / (time.perf_counter() - t0)
    print(f"# symctl bench sim: CTC on puma560, Ts = 1 ms, {steps} steps, casadi {ca.__version__}; "
          f"baseline: per-run Python loop over casadi.Function calls ({loop_runs} runs): {loop_rate:.4g} run-steps/s")
    head = ["batch B", "wall time (s)", "run-steps / s", "ratio to per-run loop", "time for 1000 x 1000 (s)"]
    lines = []
    for r in rows:
        lines.append([str(r["batch"]), f"{r['seconds']:.3f}", f"{r['run_steps_per_s']:.4g}",
                      f"{r['run_steps_per_s'] / loop_rate:.1f}", f"{1e6 / r['run_steps_per_s']:.1f}"])
    print_table(head, lines, markdown)
    _simulate_overhead(markdown)
    _controller_costs(markdown)
    return rows, loop_rate


def _controller_costs(markdown, batch=1000, steps=200):
    """Controller time per run-step inside ``simulate`` (its timed ``step`` calls) on the PUMA 560
    at B = ``batch``: CTC (the baseline of the ratios), the fuzzy CTC with the numpy inference and
    with the compiled one (:class:`~symctl.control.native_fuzzy.NativeMamdani`), in one run."""
    from symctl.control import CTC, FuzzyCTC
    from symctl.robots import load_robot
    from symctl.sim import simulate
    from symctl.traj import sinusoid

    robot = load_robot("puma560")
    Ts = 1e-3
    ref = sinusoid(0.3, 0.5, steps * Ts, Ts, offset=[0.0, 0.4, -0.3, 0.0, 0.0, 0.0])
    ctrls = {"CTC": lambda: CTC(robot, 1000.0, 112.5),
             "FCTC, numpy inference": lambda: FuzzyCTC(robot, 1000.0, 107.0, ge=5.0, gde=50.0, gu=20.0, native=False),
             "FCTC, compiled inference": lambda: FuzzyCTC(robot, 1000.0, 107.0, ge=5.0, gde=50.0, gu=20.0, native=True)}
    per = {}
    for name, make in ctrls.items():
        simulate(robot, make(), ref, runs=batch)  # warm-up
        res = simulate(robot, make(), ref, runs=batch)
        per[name] = float(np.nansum(res.compute_time)) / (batch * (len(ref) - 1))
    print(f"# controller time per run-step in simulate (puma560, B = {batch}, {steps} steps), ratio to CTC")
    print_table(["controller", "us / run-step", "ratio to CTC"],
           [[k, f"{v * 1e6:.2f}", f"{v / per['CTC']:.2f}"] for k, v in per.items()], markdown)
    return per


def _simulate_overhead(markdown, calls=20):
    """Fixed cost of one ``simulate`` call on a 3-sample reference: the plant of the robot object
    reused (the default since Plant.cached) against a new Plant per call (the baseline, what every
    call paid before: graph construction and loading the compiled step), in the same run."""
    from symctl.control import CTC
    from symctl.robots import load_robot
    from symctl.sim import Plant, simulate
    from symctl.traj import multi_step

    lines = []
    for name, Ts in (("planar2dof", 0.01), ("puma560", 0.002)):
        robot = load_robot(name)
        ref = multi_step([[0.1] * robot.nq], [2 * Ts], Ts)
        ctrl = CTC(robot, 100.0, 20.0)
        simulate(robot, ctrl, ref)  # warm: compiled libraries on disk
        t0 = time.perf_counter()
        for _ in range(calls):
            simulate(robot, ctrl, ref, plant=Plant(robot, Ts))
        fresh = (time.perf_counter() - t0) / calls
        t0 = time.perf_counter()
        for _ in range(calls):
            simulate(robot, ctrl, ref)
        cached = (time.perf_counter() - t0) / calls
        lines.append([name, f"{fresh * 1e3:.1f}", f"{cached * 1e3:.2f}", f"{fresh / cached:.0f}"])
    print(f"# simulate() fixed cost per call (3-sample reference, {calls} calls): new Plant per call (baseline) "
          "vs the robot's cached plant")
    print_table(["robot", "new plant (ms)", "cached plant (ms)", "ratio"], lines, markdown)


def run_optim_bench(repeats=200, markdown=False, seed=0):
    from symctl.optim import minimize, minimize_many

    def sphere(X):
        return np.sum(X**2, axis=-1)

    lines = []
    for m in ("aoa", "pso", "tlbo"):
        t0 = time.perf_counter()
        for s in range(repeats):
            minimize(sphere, [-5, -5], [5, 5], m, population=8, iterations=10, seed=seed + s)
        single = (time.perf_counter() - t0) / repeats
        t0 = time.perf_counter()
        minimize_many(sphere, [-5, -5], [5, 5], problems=1000, method=m, population=8, iterations=10, seed=seed)
        many = (time.perf_counter() - t0) / 1000
        lines.append([m.upper(), f"{single * 1e3:.3f}", f"{many * 1e6:.2f}", f"{single / many:.0f}"])
    print(f"# symctl bench optim: P = 8, 10 iterations, D = 2, sphere, {repeats} single solves; "
          "1000 problems in one minimize_many")
    print_table(["method", "single solve (ms)", "per problem in a batch of 1000 (us)", "batch speed-up"], lines, markdown)
    return lines


def run_plant_bench(robots=("planar2dof", "puma560"), batch=1000, repeats=200, markdown=False, seed=0):
    """Plant step with ``substeps="auto"`` against one RK4 step (the baseline, same run): time per
    run-step of a batch, and the error of one sample from seeded states against a 64-substep
    reference (what the extra substeps buy)."""
    from symctl.robots import load_robot
    from symctl.sim import Plant

    periods = {"planar2dof": 0.01, "puma560": 0.001, "mico4dof": 0.02, "scara3dof": 0.02}
    rng = np.random.default_rng(seed)
    lines = []
    for name in robots:
        robot = load_robot(name)
        Ts = periods.get(name, 0.001)
        n = robot.nq
        lim = np.asarray(robot.position_limits, float)
        lo, hi = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -np.pi), np.where(np.isfinite(lim[:, 1]), lim[:, 1], np.pi)
        q = lo + rng.random((batch, n)) * (hi - lo)
        dq = rng.uniform(-1, 1, (batch, n))
        u = rng.uniform(-0.3, 0.3, (batch, n)) * np.where(np.isfinite(robot.effort_limits), robot.effort_limits, 10.0)
        p = np.tile(robot.nominal_parameters, (batch, 1))
        ref = Plant(robot, Ts, substeps=64, backend="vm").step(q, dq, u, p)  # (generated C of 64 unrolled steps: minutes of gcc)
        res = {}
        for label, sub in (("1 substep", 1), ("auto", "auto")):
            plant = Plant(robot, Ts, substeps=sub)
            f = plant.batch(batch)
            out = f(q, dq, u, p)  # compile / warm up
            t0 = time.perf_counter()
            for _ in range(repeats):
                f(q, dq, u, p)
            el = (time.perf_counter() - t0) / repeats / batch
            err = max(float(np.max(np.abs(out[0] - ref[0]))), float(np.max(np.abs(out[1] - ref[1])) * Ts))
            res[label] = (plant.substeps, el, err)
        (s1, t1, e1), (sa, ta, ea) = res["1 substep"], res["auto"]
        lines.append([name, f"{Ts:g}", str(sa), f"{t1 * 1e6:.3f}", f"{ta * 1e6:.3f}", f"{ta / t1:.2f}", f"{e1:.2e}",
                      f"{ea:.2e}"])
    print(f"# symctl bench plant: one sample of the RK4 plant, batch of {batch} seeded states, {repeats} calls; "
          "error = max(|q - q_ref|, Ts |dq - dq_ref|) against 64 substeps")
    print_table(["robot", "Ts (s)", "auto substeps", "1 substep (us / run-step)", "auto (us / run-step)",
            "time ratio auto / 1", "error, 1 substep", "error, auto"], lines, markdown)
    return lines
