"""``symctl bench dynamics``: graph size and evaluation time of our functions vs Pinocchio.

For each robot and each of ``mass_matrix``, ``rnea``, ``forward_dynamics`` we measure, in the
same process and interleaved so machine noise hits all columns alike:

* SX node count of the graph (``Function.n_nodes``);
* Python call time: one numeric call of the plain ``casadi.Function`` (VM) from Python;
* batched VM time per state: ``Function.map(N)`` over N states, divided by N;
* generated C time per state: the same map code-generated, compiled with ``-O3`` and called
  once over N states (``casadi.external``), divided by N; inputs are pre-converted to
  ``casadi.DM`` because CasADi 3.8 converts numpy arrays at about 1 us per column, which would
  swamp the evaluation -- that conversion cost is reported in its own column;
* Pinocchio time per state: a Python loop calling the C++ algorithm (crba / rnea / aba) over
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
import pinocchio as pin

from symctl.codegen.export import compile_c

__all__ = ["run_dynamics_bench", "bench_robot"]

FUNCTIONS = ("mass_matrix", "rnea", "forward_dynamics")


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
    from symctl.robots import load_robot
    from symctl.robots.verify import random_states

    robot = load_robot(name)
    model, data = robot.pin_model, robot.pin_model.createData()
    rng = np.random.default_rng(seed)
    Q, DQ, DDQ, TAU = random_states(robot, n_states, rng)
    QP = np.array([robot.pin_q(q) for q in Q])
    rows = []
    with tempfile.TemporaryDirectory() as tmpd:
        tmp = Path(tmpd)
        for fname in FUNCTIONS:
            f = ca.Function(getattr(robot, fname))  # plain casadi.Function, no input checks
            args_b = {"mass_matrix": (Q.T,), "rnea": (Q.T, DQ.T, DDQ.T), "forward_dynamics": (Q.T, DQ.T, TAU.T)}[fname]
            args_1 = tuple(ca.DM(a[:, 0]) for a in args_b)
            # CasADi 3.8 converts numpy arrays to DM at ~1 us per column, which would swamp
            # the evaluation itself: time with pre-converted DM inputs (as a simulation loop
            # that keeps its state in DM would) and report the numpy-input time separately.
            args_np = args_b
            args_b = tuple(ca.DM(a) for a in args_b)
            fm = f.map(n_states)
            fc = _compiled_map(f, n_states, tmp)
            if fname == "mass_matrix":
                def ref():
                    for qp in QP:
                        pin.crba(model, data, qp)
            elif fname == "rnea":
                def ref():
                    for qp, dq, ddq in zip(QP, DQ, DDQ):
                        pin.rnea(model, data, qp, dq, ddq)
            else:
                def ref():
                    for qp, dq, tau in zip(QP, DQ, TAU):
                        pin.aba(model, data, qp, dq, tau)
            # correctness of the compiled map before timing it
            out_c = np.asarray(fc(*args_b)[0] if fc.n_out() > 1 else fc(*args_b))
            out_v = np.asarray(fm(*args_b))
            if not np.allclose(out_c, out_v, rtol=1e-10, atol=1e-10):
                raise RuntimeError(f"{name}.{fname}: compiled map differs from the VM")
            t_call, t_vm, t_c, t_pin, t_cnp = (np.inf,) * 5
            for _ in range(repeats):  # interleave the columns
                t_call = min(t_call, _best(lambda: [f(*args_1) for _ in range(200)], 1) / 200)
                t_vm = min(t_vm, _best(lambda: fm(*args_b), 1) / n_states)
                t_c = min(t_c, _best(lambda: fc(*args_b), 1) / n_states)
                t_pin = min(t_pin, _best(ref, 1) / n_states)
                t_cnp = min(t_cnp, _best(lambda: fc(*args_np), 1) / n_states)
            rows.append({"robot": name, "nq": robot.nq, "function": fname, "sx_nodes": f.n_nodes(),
                         "python_call_us": t_call * 1e6, "vm_batched_us": t_vm * 1e6, "c_batched_us": t_c * 1e6, "c_numpy_us": t_cnp * 1e6,
                         "pinocchio_us": t_pin * 1e6, "vm_ratio": t_vm / t_pin, "c_ratio": t_c / t_pin})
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
            "pinocchio_us", "vm_ratio", "c_ratio"]
    heads = ["robot", "function", "SX nodes", "Python call (us)", "batched VM (us/state)",
             "generated C (us/state)", "generated C, numpy in (us/state)", "Pinocchio (us/state)",
             "VM / Pin", "C / Pin"]
    print(f"# symctl bench dynamics: {n_states} states, min of {repeats} runs, casadi {ca.__version__}, "
          f"pinocchio {pin.__version__}, {platform.processor() or platform.machine()}")
    def fmt(r, c):
        v = r[c]
        return f"{v:.3g}" if isinstance(v, float) else str(v)
    if markdown:
        print("| " + " | ".join(heads) + " |")
        print("|" + "---|" * len(heads))
        for r in rows:
            print("| " + " | ".join(fmt(r, c) for c in cols) + " |")
    else:
        print("  ".join(f"{h:>14}" for h in heads))
        for r in rows:
            print("  ".join(f"{fmt(r, c):>14}" for c in cols))
    return rows
