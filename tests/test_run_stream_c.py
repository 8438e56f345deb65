"""symctl/control/kernels/run_stream.c (the run streams in C99, for exported controllers that draw)
against symctl.streams.RunStreams: the same uniform doubles, bit for bit, for any seed, family and
run index (64-bit ones included), over several of RunStreams' 4096-value blocks."""

from __future__ import annotations

import ctypes
import shutil
from pathlib import Path

import numpy as np
import pytest

from symctl.codegen.controller import STRICT_FLAGS
from symctl.codegen.export import compile_c
from symctl.streams import BLOCK, RunStreams

KERNEL = Path(__file__).resolve().parents[1] / "symctl" / "control" / "kernels" / "run_stream.c"
pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")

_WRAPPER = """
#include "KERNEL"
void draws(sym_u64 seed, const sym_u64* family, int nfamily, sym_u64 run, int n, double* out);
void draws(sym_u64 seed, const sym_u64* family, int nfamily, sym_u64 run, int n, double* out) {
  sym_stream s;
  int i;
  sym_stream_seed(&s, seed, family, nfamily, run);
  for (i = 0; i < n; ++i) out[i] = sym_uniform(&s);
}
"""


@pytest.fixture(scope="module")
def draws(tmp_path_factory):
    d = tmp_path_factory.mktemp("stream")
    (d / "w.c").write_text(_WRAPPER.replace("KERNEL", str(KERNEL)))
    lib = ctypes.CDLL(str(compile_c(d / "w.c", d / "w.so", (*STRICT_FLAGS, "-O2"))))

    def call(seed, family, run, n):
        fam = (ctypes.c_ulonglong * max(len(family), 1))(*family)
        out = np.zeros(n)
        lib.draws(ctypes.c_ulonglong(seed), fam, len(family), ctypes.c_ulonglong(run), n, out.ctypes.data_as(ctypes.c_void_p))
        return out
    return call


CASES = [(0, (), 0), (0, (1,), 3), (12345, (0, 2), 7), (2**40 + 5, (1,), 2**35 + 9), (7, (1, 2, 3, 4, 5), 1000),
         (2**63 - 1, (0,), 2**63 - 1), (3, (2**33,), 0)]


@pytest.mark.parametrize("seed, family, run", CASES, ids=[f"{s}-{f}-{r}" for s, f, r in CASES])
def test_the_c_stream_draws_the_run_streams_uniform_doubles(draws, seed, family, run):
    n = 2 * BLOCK + 17
    np.testing.assert_array_equal(draws(seed, family, run, n), RunStreams(seed, [run], family).random((1, n))[0])


@pytest.mark.parametrize("seed", range(20))
def test_the_c_stream_of_every_run_of_a_batch_is_that_run_s(draws, seed):
    batch = RunStreams(seed, range(5, 9), (1,)).random((4, 100))
    np.testing.assert_array_equal(np.array([draws(seed, (1,), r, 100) for r in range(5, 9)]), batch)
