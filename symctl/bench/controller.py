"""``symctl bench controller``: the exported step's latency and operation count (issue 29).

The controller is exported (:func:`symctl.codegen.export_controller`) into a temporary directory
with a C harness that steps it ``steps`` times on a deterministic trajectory (the measurement
follows a sinusoidal reference with a small offset) and times every call with
``clock_gettime(CLOCK_MONOTONIC)``; the harness is compiled with ``-O2`` and run on one core
(``taskset -c 0`` where available).  A PID of the same size, exported and timed in the same run, is
the baseline: the table gives each percentile and its ratio to the PID's.  The operation count
(:func:`count_operations`) rebuilds the same export as C++ with ``real`` a class whose arithmetic
counts, and averages over the bench's trajectory (data-dependent branches: limits, fuzzy rules).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
from pathlib import Path

from symctl.errors import CodegenError

__all__ = ["run_controller_bench", "time_export", "count_operations"]

#: the harness's builds: ``portable`` what the export's Makefile snippet builds on any x86-64;
#: ``native`` this CPU's vector and FMA instructions, still without contraction or fast-math (the
#: same results bit for bit: every fma is written in the source)
BUILDS = {"portable": ("-O2",), "native": ("-O3", "-march=native", "-ffp-contract=off")}

_HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "NAME.h"

static int cmp(const void* a, const void* b) {
  const double x = *(const double*) a, y = *(const double*) b;
  return (x > y) - (x < y);
}

int main(int argc, char** argv) {
  long steps = argc > 1 ? atol(argv[1]) : 100000, k;
  int j;
  double* ns = malloc(sizeof(double) * (size_t) steps);
  NAME_state s;
  NAME_real y[UPPER_NY], ref[UPPER_NREF], u[UPPER_NU], sink = 0;
  struct timespec t0, t1;
  if (!ns) return 2;
  NAME_init(&s, 0);
  for (k = 0; k < steps; ++k) {
    const double t = 0.001 * (double) (k % 10000);
    for (j = 0; j < UPPER_NREF; ++j) ref[j] = (NAME_real) (0.3 * sin(t + j));
    for (j = 0; j < UPPER_NY; ++j) y[j] = (NAME_real) (0.29 * sin(t + j));
    clock_gettime(CLOCK_MONOTONIC, &t0);
    if (NAME_step(&s, y, ref, u)) return 3;
    clock_gettime(CLOCK_MONOTONIC, &t1);
    ns[k] = 1e9 * (double) (t1.tv_sec - t0.tv_sec) + (double) (t1.tv_nsec - t0.tv_nsec);
    sink += u[0];
  }
  qsort(ns, (size_t) steps, sizeof(double), cmp);
  printf("{\"median_ns\": %.1f, \"p99_ns\": %.1f, \"p999_ns\": %.1f, \"worst_ns\": %.1f, \"state_bytes\": %lu, "
         "\"sink\": %g}\n", ns[steps / 2], ns[(long) (0.99 * (double) (steps - 1))],
         ns[(long) (0.999 * (double) (steps - 1))], ns[steps - 1], NAME_state_size(), (double) sink);
  free(ns);
  return 0;
}
"""


def _export(controller, directory: Path, precision: str) -> Path:
    from symctl.codegen.controller import export_controller

    return export_controller(controller, directory, precision=precision, name="bench")


def _time_dir(out: Path, steps: int, build: str = "portable") -> dict:
    """Latency percentiles of the export in ``out`` (named ``bench``), its harness built beside it."""
    from symctl.codegen.export import c_compiler

    harness, exe = out / "harness.c", out / "harness"
    harness.write_text(_HARNESS.replace("UPPER", "BENCH").replace("NAME", "bench"))
    made = subprocess.run([c_compiler("for the latency bench"), *BUILDS[build], "-std=c99", f"-I{out}", str(harness),
                            str(out / "bench.c"), "-lm", "-o", str(exe)], capture_output=True, text=True)
    if made.returncode != 0:
        raise CodegenError(f"the latency harness does not compile: {made.stderr[-2000:]}")
    pin = ["taskset", "-c", "0"] if shutil.which("taskset") else []
    run = subprocess.run([*pin, str(exe), str(int(steps))], capture_output=True, text=True)
    if run.returncode != 0:
        raise CodegenError(f"the latency harness failed (exit {run.returncode}): {run.stderr[-500:]}")
    return json.loads(run.stdout)


def time_export(controller, steps: int = 100_000, precision: str = "double", build: str = "portable") -> dict:
    """Latency percentiles (ns) of ``controller``'s exported step and its state's size (bytes),
    the harness built as ``build`` (:data:`BUILDS`)."""
    with tempfile.TemporaryDirectory(prefix="symctl-bench-") as tmp:
        return _time_dir(_export(controller, Path(tmp) / "export", precision), steps, build)


_COUNTING = r"""
// the exported C built as C++ with `real` a class whose arithmetic counts (symctl bench controller)
#include <cmath>
#include <cstdio>
#include <cstdlib>
struct OpCount { long add, mul, div, cmp, fabs_, sqrt_, pow_, trig, exp_, fma_; };
static OpCount ops = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
struct R {
  double v;
  R() : v(0) {}
  R(double x) : v(x) {}
  explicit operator double() const { return v; }
};
inline R operator-(R a) { return R(-a.v); }
inline int isinf(R a) { return std::isinf(a.v); }
inline int isnan(R a) { return std::isnan(a.v); }
inline R fma(R a, R b, R c) { ++ops.fma_; return R(std::fma(a.v, b.v, c.v)); }
inline R exp_poly(R a) { ++ops.exp_; return R(std::exp(a.v)); }  // (an NNMPC's exponential: one exp)
@COUNTED@
#include "bench_cnt.h"
#include "bench_body.inc"
int main(int argc, char** argv) {
  long steps = argc > 1 ? std::atol(argv[1]) : 1000, k;
  int j;
  bench_state s;
  R y[BENCH_NY], ref[BENCH_NREF], u[BENCH_NU];
  bench_init(&s, 0);
  ops = OpCount{0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  for (k = 0; k < steps; ++k) {
    const double t = 0.001 * (double) (k % 10000);
    for (j = 0; j < BENCH_NREF; ++j) ref[j] = R(0.3 * std::sin(t + j));
    for (j = 0; j < BENCH_NY; ++j) y[j] = R(0.29 * std::sin(t + j));
    if (bench_step(&s, y, ref, u)) return 3;
  }
  const double n = (double) steps;
  std::printf("{\"add\": %.2f, \"mul\": %.2f, \"div\": %.2f, \"compare\": %.2f, \"fabs\": %.2f, \"sqrt\": %.2f, "
              "\"pow\": %.2f, \"trig\": %.2f, \"exp_log\": %.2f, \"fma\": %.2f}\n", ops.add / n, ops.mul / n, ops.div / n,
              ops.cmp / n, ops.fabs_ / n, ops.sqrt_ / n, ops.pow_ / n, ops.trig / n, ops.exp_ / n, ops.fma_ / n);
  return 0;
}
"""


#: the counted operations of the C++ rebuild: operator -> counter (arithmetic, compound assignment,
#: comparison), function -> counter (None: not counted) for one and two arguments
_ARITHMETIC = {"+": "add", "-": "add", "*": "mul", "/": "div"}
_COMPARISONS = ("<", ">", "<=", ">=", "==", "!=")
_UNARY = {"fabs": "fabs_", "sqrt": "sqrt_", "sin": "trig", "cos": "trig", "tan": "trig", "asin": "trig",
          "acos": "trig", "atan": "trig", "exp": "exp_", "log": "exp_", "atanh": "exp_", "sinh": "exp_", "cosh": "exp_",
          "tanh": "exp_", "log1p": "exp_", "expm1": "exp_", "floor": None, "ceil": None}
_BINARY = {"pow": "pow_", "atan2": "trig", "fmin": "cmp", "fmax": "cmp", "copysign": None}


def _counted_functions() -> str:
    """The C++ overloads of the counting ``R``, from the tables above."""
    count = lambda c: f"++ops.{c}; " if c else ""  # noqa: E731
    out = [f"inline R operator{o}(R a, R b) {{ {count(c)}return R(a.v {o} b.v); }}" for o, c in _ARITHMETIC.items()]
    out += [f"inline R& operator{o}=(R& a, R b) {{ {count(c)}a.v {o}= b.v; return a; }}" for o, c in _ARITHMETIC.items()]
    out += [f"inline bool operator{o}(R a, R b) {{ {count('cmp')}return a.v {o} b.v; }}" for o in _COMPARISONS]
    out += [f"inline R {f}(R a) {{ {count(c)}return R(std::{f}(a.v)); }}" for f, c in _UNARY.items()]
    out += [f"inline R {f}(R a, R b) {{ {count(c)}return R(std::{f}(a.v, b.v)); }}" for f, c in _BINARY.items()]
    return "\n".join(out)


def _cxx():
    return shutil.which("c++") or shutil.which("g++") or shutil.which("clang++")


def _count_dir(out: Path, steps: int) -> dict:
    """Operations per step of the double export in ``out`` (named ``bench``), rebuilt beside it."""
    header = (out / "bench.h").read_text().replace("typedef double bench_real;", "typedef struct R bench_real;")
    body = (out / "bench.c").read_text().replace('#include "bench.h"', "").replace("#include <math.h>", "")
    (out / "bench_cnt.h").write_text(header)
    (out / "bench_body.inc").write_text(body)
    (out / "count.cpp").write_text(_COUNTING.replace("@COUNTED@", _counted_functions()))
    exe = out / "count"
    build = subprocess.run([_cxx(), "-O1", "-std=c++17", f"-I{out}", str(out / "count.cpp"), "-o", str(exe)],
                           capture_output=True, text=True)
    if build.returncode != 0:
        raise CodegenError(f"the operation-counting build failed: {build.stderr[-2000:]}")
    run = subprocess.run([str(exe), str(int(steps))], capture_output=True, text=True)
    if run.returncode != 0:
        raise CodegenError(f"the operation-counting run failed (exit {run.returncode})")
    return json.loads(run.stdout)


def count_operations(controller, steps: int = 1000) -> dict | None:
    """Floating-point operations per step of the exported (double) code, averaged over ``steps``
    steps of the bench's trajectory: the export rebuilt as C++ with ``real`` a counting class
    (adds include subtractions; compare: every comparison of reals).  None without a C++ compiler."""
    if _cxx() is None:
        return None
    with tempfile.TemporaryDirectory(prefix="symctl-count-") as tmp:
        return _count_dir(_export(controller, Path(tmp) / "export", "double"), steps)


def run_controller_bench(controller, label: str, steps: int = 100_000, markdown: bool = False,
                         as_json: bool = False, precision: str = "double", build: str = "portable") -> dict:
    """Print the exported step's latency beside a PID baseline of the same size (same run)."""
    from symctl.control import PID

    from .table import print_table

    if build not in BUILDS:
        from symctl.errors import InputError

        raise InputError("build", build, f"one of {sorted(BUILDS)}")
    baseline = time_export(PID(controller.n, 1.0, 0.1, 0.01, 0.01), steps, precision, build)
    with tempfile.TemporaryDirectory(prefix="symctl-bench-") as tmp:
        out = _export(controller, Path(tmp) / "export", precision)  # one export timed and counted
        measured = _time_dir(out, steps, build)
        ops = None
        if _cxx() is not None:
            counted = out if precision == "double" else _export(controller, Path(tmp) / "double", "double")
            ops = _count_dir(counted, min(int(steps), 2000))
    result = {"controller": label, "precision": precision, "steps": int(steps), "build": list(BUILDS[build]),
              "measured": measured, "baseline_pid": baseline, "operations": ops}
    # a metaheuristic NNMPC: its candidates have a roofline (an SQP's iterations have no fixed count)
    nnmpc = hasattr(controller, "problem") and hasattr(getattr(controller, "solver", None), "population")
    if nnmpc:  # an NNMPC: its candidate evaluations' roofline on this machine
        result["roofline"] = nnmpc_roofline(controller)
        result["roofline"]["median_over_roofline"] = measured["median_ns"] / 1e3 / result["roofline"]["us_per_step"]
    if ops is not None:
        sv = controller.solver if nnmpc else None
        result["dsp"] = dsp_estimate(ops, result["roofline"]["evaluations"] if nnmpc else None,
                                     sv.method if nnmpc else None, sv.population if nnmpc else None)
    if as_json:
        print(json.dumps(result, indent=2))
        return result
    keys = ("median_ns", "p99_ns", "p999_ns", "worst_ns")
    print(f"# symctl bench controller: {label}, {precision} precision, {steps} steps on one core, built "
          f"{' '.join(BUILDS[build])}; baseline: an exported PID of the same {controller.n} joints in the same run")
    rows = [[name, *(f"{r[k] / 1e3:.3f}" for k in keys), str(r["state_bytes"])]
            for name, r in ((label, measured), ("PID (baseline)", baseline))]
    rows.append(["ratio", *(f"{measured[k] / max(baseline[k], 1.0):.1f}" for k in keys), ""])
    print_table(["step", "median (us)", "99th (us)", "99.9th (us)", "worst (us)", "state (bytes)"], rows, markdown)
    ops = result["operations"]
    if ops is not None:
        print(f"# floating-point operations per step (the double export rebuilt as C++ with a counting real, "
              f"mean over {min(int(steps), 2000)} steps)")
        print_table(list(ops), [[f"{v:g}" for v in ops.values()]], markdown)
    _print_dsp(result.get("dsp"), markdown)
    roof = result.get("roofline")
    if roof is not None:
        print(f"# roofline of the step's candidate evaluations on this core: {roof['evaluations']} candidates x "
              f"({roof['madd']} multiply-adds x {roof['ns_per_madd']:.4f} ns + {roof['sigmoid']} sigmoids x "
              f"{roof['ns_per_sigmoid']:.3f} ns) = {roof['us_per_step']:.2f} us; median / roofline = "
              f"{roof['median_over_roofline']:.2f}")
    return result


#: the DSP cycle model (the issue's example): one FPU operation per cycle at 150 MHz, the
#: TMS320F28335's clock; a multiply-add is 2 operations.  TI's cycle counts of its division and
#: expf routines could not be read here, so every operation costs 1 cycle: a lower bound of the
#: DSP's time (the margins below are upper bounds), not a prediction.
DSP_CLOCK_HZ = 150e6
DSP_CYCLES = {"add": 1, "mul": 1, "div": 1, "compare": 1, "fabs": 1, "sqrt": 1, "pow": 1, "trig": 1, "exp_log": 1,
              "fma": 2}
#: the thesis's sampling times the DSP estimate is set against (SCARA, 2-DoF arm)
DSP_BUDGETS = {"SCARA, Ts = 20 ms": 0.020, "2-DoF arm, Ts = 10 ms": 0.010}


def _print_dsp(dsp, markdown):
    from .table import print_table

    if dsp is None:
        return
    print(f"# DSP estimate (TMS320F28335 at {dsp['clock_hz'] / 1e6:g} MHz, one cycle per operation, two per "
          f"multiply-add: a lower bound, TI's division / expf cycles not used): {dsp['cycles_per_step']:.0f} cycles = "
          f"{1e3 * dsp['seconds_per_step']:.3f} ms per step")
    rows = [[label, f"{1e3 * b['Ts']:g}", f"{b['margin']:.1f}",
             "" if "max_iterations" not in b else f"P = {b['population']}: s_max <= {b['max_iterations']}"]
            for label, b in dsp["budgets"].items()]
    print_table(["budget", "Ts (ms)", "margin (Ts / step)", "largest budget that fits"], rows, markdown)


def dsp_estimate(ops: dict, evaluations: int | None = None, method: str | None = None, population: int | None = None,
                 clock_hz: float = DSP_CLOCK_HZ, cycles: dict | None = None) -> dict:
    """The cycle model's time per step (:data:`DSP_CYCLES` at ``clock_hz``), its margin against
    each budget of :data:`DSP_BUDGETS` and, for an NNMPC (``evaluations`` candidates per step), the
    largest iteration count at ``population`` whose evaluations fit (the step's time scaled by the
    evaluations: its fixed part is counted in every candidate, so this errs low)."""
    from symctl.optim.native import evaluations as count_evaluations

    cyc = {**DSP_CYCLES, **(cycles or {})}
    total = sum(ops.get(k, 0.0) * c for k, c in cyc.items())
    seconds = total / clock_hz
    out = {"cycles_per_step": total, "seconds_per_step": seconds, "clock_hz": clock_hz, "cycle_model": cyc,
           "budgets": {}}
    for label, Ts in DSP_BUDGETS.items():
        row = {"Ts": Ts, "margin": Ts / seconds if seconds > 0 else float("inf")}
        if evaluations:
            per = total / evaluations
            fits = int(Ts * clock_hz // per)
            iters = 0
            while count_evaluations(method, population, iters + 1) <= fits:
                iters += 1
            row.update(max_evaluations=fits, max_iterations=iters, population=population)
        out["budgets"][label] = row
    return out


def nnmpc_roofline(controller) -> dict:
    """The step's candidate evaluations at the cost kernel's vectorised throughput on this core
    (:func:`symctl.bench.roofline.roofline`): the bound no evaluation order can beat."""
    from symctl.mpc.native_cost import operation_counts
    from symctl.optim.native import evaluations

    from .roofline import roofline

    solver = controller.solver
    ev = evaluations(solver.method, solver.population, solver.iterations) * len(controller.problems)
    ops = operation_counts(controller.problem)
    roof = roofline()
    per = ops["madd"] * roof["ns_per_madd"] + ops["sigmoid"] * roof["ns_per_sigmoid"]
    return {"evaluations": ev, **ops, **roof, "us_per_step": ev * per / 1e3}
