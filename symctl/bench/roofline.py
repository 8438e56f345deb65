"""Roofline probes and compile time of the compiled NNMPC library (``symctl bench cost`` / ``mpc``).

Measurement code (excluded from mutation testing with the rest of symctl.bench): the kernel's two
inner patterns timed alone, and one compilation of the library in a temporary directory.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from symctl.codegen.kernels import KERNEL_FLAGS, kernel_source
from symctl.mpc.native_cost import native_cost_library

__all__ = ["roofline", "compile_seconds"]


def roofline(repeats: int = 7) -> dict:
    """This CPU's throughput of the kernel's two inner patterns on one core (from L1): ns per
    multiply-add (the hidden layer's pass: two neurons' z = fma(w, chi, z) over 32 lanes) and per
    sigmoid (1 / (1 + exp_poly(-x))),
    each the best of ``repeats`` timings of ~20 ms (the machine's noise only slows a timing)."""
    import time

    lib = native_cost_library()
    w = np.linspace(0.1, 1.0, 64)
    x = np.linspace(-20, 20, 512)  # 8 KB in and out: in L1, as the kernel's 32-lane blocks are
    y = np.empty_like(x)
    reps, n_rep = 20000, 8000
    madd = sig = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        lib.nnmpc_probe_madd(w.ctypes.data, 64, reps)
        madd = min(madd, (time.perf_counter() - t0) / (reps * 64 * 32 * 2) * 1e9)
        t0 = time.perf_counter()
        lib.nnmpc_probe_sigmoid(x.ctypes.data, y.ctypes.data, x.size, n_rep)
        sig = min(sig, (time.perf_counter() - t0) / (n_rep * x.size) * 1e9)
    return {"ns_per_madd": madd, "ns_per_sigmoid": sig}


def compile_seconds() -> float:
    """Wall time of one compilation of the cost kernel and the metaheuristics (one file, in a
    temporary directory, not the cache)."""
    import tempfile
    import time

    from symctl.codegen.export import compile_c

    with tempfile.TemporaryDirectory() as tmp:
        c_file = Path(tmp) / "nnmpc.c"
        c_file.write_text(kernel_source("symctl.mpc", "nnmpc_cost.c") + "\n" + kernel_source("symctl.optim", "metaheuristics.c"))
        t0 = time.perf_counter()
        compile_c(c_file, Path(tmp) / "nnmpc.so", KERNEL_FLAGS)
        return time.perf_counter() - t0
