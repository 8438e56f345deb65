"""``symctl bench dynamics``: graph size and evaluation time of our functions vs Pinocchio.

For each robot and each of ``mass_matrix``, ``rnea``, ``forward_dynamics``, the derivatives
(``forward_dynamics_derivatives``, ``rnea_derivatives``; and, for comparison, the derivatives of
forward dynamics by direct AD through the ABA graph, the variant we did not ship) and the
``regressor``, we measure, in the same process and interleaved so machine noise hits all columns
alike:

* SX node count of the graph (``Function.n_nodes``);
* Python call time: one numeric call of the plain ``casadi.Function`` (VM) from Python;
* batched VM time per state: ``Function.map(N)`` over N states, divided by N;
* generated C time per state: the same map code-generated, compiled with ``-O3`` and called
  once over N states (``casadi.external``), divided by N; inputs are pre-converted to
  ``casadi.DM`` because CasADi 3.8 converts numpy arrays at about 1 us per column, which would
  swamp the evaluation -- that conversion cost is reported in its own column;
* native batch time per state: :class:`symctl.codegen.native.BatchFunction` (the generated C
  with a C loop over the states, symctl's own hot-loop path) writing into preallocated numpy
  outputs: the kernel without CasADi's allocation of a fresh output matrix per call, which costs
  more than the evaluation for functions with many outputs (the regressor: 810 per state on
  the panda);
* Pinocchio time per state: a Python loop calling the C++ algorithm (crba / rnea / aba /
  computeABADerivatives / computeRNEADerivatives / computeJointTorqueRegressor) over
  the same N states, divided by N (this includes Python's call overhead, which is what a
  Python user pays);
* ratios ours / Pinocchio for the batched VM and generated C columns.

Each timing is the minimum over ``repeats`` runs (the least-disturbed run on a noisy machine).
"""

from __future__ import annotations

import platform
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from .table import print_table
import pinocchio as pin

from symctl.codegen.export import compile_c

__all__ = ["run_dynamics_bench", "bench_robot"]

FUNCTIONS = ("mass_matrix", "rnea", "forward_dynamics", "forward_dynamics_derivatives", "rnea_derivatives",
             "forward_dynamics_derivatives (AD through ABA)", "regressor")
_INPUTS = {"mass_matrix": "q", "rnea": "ddq", "forward_dynamics": "tau", "forward_dynamics_derivatives": "tau",
           "rnea_derivatives": "ddq", "forward_dynamics_derivatives (AD through ABA)": "tau", "regressor": "ddq"}
_PINOCCHIO = {"mass_matrix": lambda m, d, qp, dq, x: pin.crba(m, d, qp),
              "rnea": lambda m, d, qp, dq, x: pin.rnea(m, d, qp, dq, x),
              "forward_dynamics": lambda m, d, qp, dq, x: pin.aba(m, d, qp, dq, x),
              "forward_dynamics_derivatives": lambda m, d, qp, dq, x: pin.computeABADerivatives(m, d, qp, dq, x),
              "rnea_derivatives": lambda m, d, qp, dq, x: pin.computeRNEADerivatives(m, d, qp, dq, x),
              "forward_dynamics_derivatives (AD through ABA)":
                  lambda m, d, qp, dq, x: pin.computeABADerivatives(m, d, qp, dq, x),
              "regressor": lambda m, d, qp, dq, x: pin.computeJointTorqueRegressor(m, d, qp, dq, x)}


def _function(robot, fname) -> ca.Function:
    """The plain casadi.Function (no input checks) measured in a row."""
    if fname == "forward_dynamics_derivatives (AD through ABA)":
        from symctl.symbolic.aba import aba

        F = robot.functions
        ddq = aba(F.tree, F.bodies(False), F.q, F.dq, F.tau, F.gravity, F.armature)
        J = ca.jacobian(ddq, ca.vertcat(F.q, F.dq, F.tau))
        n = robot.nq
        return ca.Function("fd_derivatives_ad", [F.q, F.dq, F.tau], [J[:, :n], J[:, n:2 * n], J[:, 2 * n:]],
                           {"cse": True})
    return ca.Function(getattr(robot, fname))


def _best(fn, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _compiled_map(f: ca.Function, n: int, tmp: Path) -> ca.Function:
    ins = f.sx_in()
    plain = ca.Function(f.name() + "_plain", ins, f.call(ins), {"cse": True})
    mapped = plain.map(n)
    name = f"bench_{f.name()}_{n}"
    mx = mapped.mx_in()
    g = ca.Function(name, mx, mapped.call(mx))
    c_file = tmp / f"{name}.c"
    g.generate(str(c_file.name), {"with_header": False})
    Path(c_file.name).replace(c_file)
    so = compile_c(c_file, tmp / f"{name}.so")
    return ca.external(name, str(so))


def bench_robot(name: str, n_states: int = 1000, repeats: int = 5, seed: int = 0) -> list[dict]:
    """Rows of one robot; example-robot-data's legged robots and humanoids (``ERD_FLOATING``) are
    measured with their floating base (M, RNEA and ABA only)."""
    from symctl.robots import ERD_FLOATING, load_robot
    from symctl.robots.verify import random_floating_states, random_states

    floating = name in ERD_FLOATING
    robot = load_robot(name, floating_base=floating)
    model, data = robot.pin_model, robot.pin_model.createData()
    rng = np.random.default_rng(seed)
    Q, DQ, DDQ, TAU = (random_floating_states if floating else random_states)(robot, n_states, rng)
    QP = np.array([robot.pin_q(q) for q in Q])
    rows = []
    functions = ("mass_matrix", "rnea", "forward_dynamics") if floating else FUNCTIONS
    with tempfile.TemporaryDirectory() as tmpd:
        tmp = Path(tmpd)
        for fname in functions:
            f = _function(robot, fname)
            last = {"q": None, "ddq": DDQ, "tau": TAU}[_INPUTS[fname]]
            args_b = (Q.T,) if last is None else (Q.T, DQ.T, last.T)
            args_1 = tuple(ca.DM(a[:, 0]) for a in args_b)
            # CasADi 3.8 converts numpy arrays to DM at ~1 us per column, which would swamp
            # the evaluation itself: time with pre-converted DM inputs (as a simulation loop
            # that keeps its state in DM would) and report the numpy-input time separately.
            args_np = args_b
            args_b = tuple(ca.DM(a) for a in args_b)
            fm = f.map(n_states)
            fc = _compiled_map(f, n_states, tmp)
            call = _PINOCCHIO[fname]
            X = Q if last is None else last

            def ref():
                for qp, dq, x in zip(QP, DQ, X):
                    call(model, data, qp, dq, x)
            # correctness of the compiled map before timing it (every output)
            out_c, out_v = fc(*args_b), fm(*args_b)
            out_c, out_v = (o if isinstance(o, (tuple, list)) else (o,) for o in (out_c, out_v))
            if not all(np.allclose(np.asarray(a), np.asarray(b), rtol=1e-10, atol=1e-10) for a, b in zip(out_c, out_v)):
                raise RuntimeError(f"{name}.{fname}: compiled map differs from the VM")
            from symctl.codegen.native import BatchFunction

            bf = BatchFunction(f, n_states, "native")
            args_rows = tuple(np.ascontiguousarray(a.T) for a in args_np)  # (N, size) rows
            outs = [np.empty((n_states, f.size1_out(k) * f.size2_out(k))) for k in range(f.n_out())]
            out_arg = outs if len(outs) > 1 else outs[0]
            t_call, t_vm, t_c, t_pin, t_cnp, t_nat = (np.inf,) * 6
            for _ in range(repeats):  # interleave the columns
                t_call = min(t_call, _best(lambda: [f(*args_1) for _ in range(200)], 1) / 200)
                t_vm = min(t_vm, _best(lambda: fm(*args_b), 1) / n_states)
                t_c = min(t_c, _best(lambda: fc(*args_b), 1) / n_states)
                t_pin = min(t_pin, _best(ref, 1) / n_states)
                t_cnp = min(t_cnp, _best(lambda: fc(*args_np), 1) / n_states)
                t_nat = min(t_nat, _best(lambda: bf(*args_rows, out=out_arg), 1) / n_states)
            rows.append({"robot": name + (" (floating)" if floating else ""), "nq": robot.nq, "function": fname,
                         "sx_nodes": f.n_nodes(),
                         "python_call_us": t_call * 1e6, "vm_batched_us": t_vm * 1e6, "c_batched_us": t_c * 1e6, "c_numpy_us": t_cnp * 1e6,
                         "native_us": t_nat * 1e6, "pinocchio_us": t_pin * 1e6, "vm_ratio": t_vm / t_pin,
                         "c_ratio": t_c / t_pin, "native_ratio": t_nat / t_pin})
    return rows


def run_dynamics_bench(robots, n_states=1000, repeats=5, markdown=False, seed=0):
    """Run the benchmark and print a table (markdown if asked)."""
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        def tqdm(x, **k):
            return x
    rows = []
    for name in tqdm(list(robots), desc="bench dynamics", unit="robot"):
        rows += bench_robot(name, n_states, repeats, seed)
    cols = ["robot", "function", "sx_nodes", "python_call_us", "vm_batched_us", "c_batched_us", "c_numpy_us",
            "native_us", "pinocchio_us", "vm_ratio", "c_ratio", "native_ratio"]
    heads = ["robot", "function", "SX nodes", "Python call (us)", "batched VM (us/state)",
             "generated C (us/state)", "generated C, numpy in (us/state)", "native batch, out= (us/state)",
             "Pinocchio (us/state)", "VM / Pin", "C / Pin", "native / Pin"]
    print(f"# symctl bench dynamics: {n_states} states, min of {repeats} runs, casadi {ca.__version__}, "
          f"pinocchio {pin.__version__}, {platform.processor() or platform.machine()}")
    def fmt(r, c):
        v = r[c]
        return f"{v:.3g}" if isinstance(v, float) else str(v)
    print_table(heads, [[fmt(r, c) for c in cols] for r in rows], markdown)
    sizes = graph_sizes(robots)
    print("\n# SX graph sizes (nodes) of every function")
    if markdown:
        for rob, sz in sizes.items():
            print(f"\n| {rob} | " + " | ".join(sz) + " |")
            print("|" + "---|" * (len(sz) + 1))
            print("| SX nodes | " + " | ".join(str(v) for v in sz.values()) + " |")
    else:
        for rob, sz in sizes.items():
            print(f"{rob}: " + ", ".join(f"{k} {v}" for k, v in sz.items()))
    return rows


#: every function of a robot whose graph size ``graph_sizes`` reports (M and ABA for scale)
SIZED = ("mass_matrix", "forward_dynamics", "forward_dynamics_derivatives", "rnea_derivatives", "regressor", "com",
         "com_jacobian", "kinetic_energy", "potential_energy", "frame_classical_acceleration")


#: the floating-base robots' functions (``FloatingBaseRobot``)
SIZED_FLOATING = ("mass_matrix", "rnea", "forward_dynamics", "com", "com_jacobian", "kinetic_energy", "potential_energy",
                  "jacobian_frame", "integrate")


def graph_sizes(robots) -> dict:
    """{robot: {function: SX nodes}} (``Function.n_nodes``); a legged robot / humanoid
    (``ERD_FLOATING``) appears twice: fixed base (every manipulator function) and floating."""
    from symctl.robots import ERD_FLOATING, load_robot

    out = {}
    for name in robots:
        r = load_robot(name)
        label = f"{name} (fixed base)" if name in ERD_FLOATING else name
        out[label] = {k: (r.frame_classical_acceleration_function() if k == "frame_classical_acceleration"
                          else getattr(r, k)).n_nodes() for k in SIZED}
        if name in ERD_FLOATING:
            f = load_robot(name, floating_base=True)
            out[f"{name} (floating)"] = {k: (f.jacobian_frame() if k == "jacobian_frame" else getattr(f, k)).n_nodes()
                                         for k in SIZED_FLOATING}
    return out
