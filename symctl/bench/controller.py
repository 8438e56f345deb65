"""``symctl bench controller``: the exported step's latency on this machine (issue 29).

The controller is exported (:func:`symctl.codegen.export_controller`) into a temporary directory
with a C harness that steps it ``steps`` times on a deterministic trajectory (the measurement
follows a sinusoidal reference with a small offset) and times every call with
``clock_gettime(CLOCK_MONOTONIC)``; the harness is compiled with ``-O2`` and run on one core
(``taskset -c 0`` where available).  A PID of the same size, exported and timed in the same run, is
the baseline: the table gives each percentile and its ratio to the PID's.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
from pathlib import Path

from symctl.errors import CodegenError

__all__ = ["run_controller_bench", "time_export"]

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


def time_export(controller, steps: int = 100_000, precision: str = "double") -> dict:
    """Latency percentiles (ns) of ``controller``'s exported step and its state's size (bytes)."""
    from symctl.codegen.controller import export_controller

    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        raise CodegenError("no C compiler found (looked for cc, gcc, clang) for the latency bench")
    with tempfile.TemporaryDirectory(prefix="symctl-bench-") as tmp:
        out = export_controller(controller, Path(tmp) / "export", precision=precision, name="bench")
        harness = Path(tmp) / "harness.c"
        harness.write_text(_HARNESS.replace("UPPER", "BENCH").replace("NAME", "bench"))
        exe = Path(tmp) / "harness"
        build = subprocess.run([cc, "-O2", "-std=c99", f"-I{out}", str(harness), str(out / "bench.c"), "-lm", "-o",
                                str(exe)], capture_output=True, text=True)
        if build.returncode != 0:
            raise CodegenError(f"the latency harness does not compile: {build.stderr[-2000:]}")
        pin = ["taskset", "-c", "0"] if shutil.which("taskset") else []
        run = subprocess.run([*pin, str(exe), str(int(steps))], capture_output=True, text=True)
        if run.returncode != 0:
            raise CodegenError(f"the latency harness failed (exit {run.returncode}): {run.stderr[-500:]}")
    return json.loads(run.stdout)


def run_controller_bench(controller, label: str, steps: int = 100_000, markdown: bool = False,
                         as_json: bool = False, precision: str = "double") -> dict:
    """Print the exported step's latency beside a PID baseline of the same size (same run)."""
    from symctl.control import PID

    from .table import print_table

    baseline = time_export(PID(controller.n, 1.0, 0.1, 0.01, 0.01), steps, precision)
    measured = time_export(controller, steps, precision)
    result = {"controller": label, "precision": precision, "steps": int(steps), "measured": measured,
              "baseline_pid": baseline}
    if as_json:
        print(json.dumps(result, indent=2))
        return result
    keys = ("median_ns", "p99_ns", "p999_ns", "worst_ns")
    print(f"# symctl bench controller: {label}, {precision} precision, {steps} steps on one core; baseline: an "
          f"exported PID of the same {controller.n} joints in the same run")
    rows = [[name, *(f"{r[k] / 1e3:.3f}" for k in keys), str(r["state_bytes"])]
            for name, r in ((label, measured), ("PID (baseline)", baseline))]
    rows.append(["ratio", *(f"{measured[k] / max(baseline[k], 1.0):.1f}" for k in keys), ""])
    print_table(["step", "median (us)", "99th (us)", "99.9th (us)", "worst (us)", "state (bytes)"], rows, markdown)
    return result
