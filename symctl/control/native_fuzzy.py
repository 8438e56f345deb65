"""The Mamdani inference of :class:`~symctl.control.fuzzy.Mamdani` in compiled C (issue 13).

:class:`NativeMamdani` evaluates ``fis(e, de)`` with ``kernels/mamdani.c`` (compiled once per machine by
:mod:`symctl.codegen.kernels`): the same memberships, rule strengths, cut points, sorting
and numpy's pairwise summation of the trapezoids, so its output equals the numpy inference bit for
bit (tests/test_native_fuzzy.py), for every membership shape and rule table ``Mamdani`` accepts.
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np

from symctl.codegen.kernels import KERNEL_BOUND, KERNEL_FLAGS, kernel_library, kernel_source
from symctl.errors import CodegenError, ShapeError

from .fuzzy import INPUT_TERMS, OUTPUT_TERMS, Mamdani

__all__ = ["closed_form_tables", "NativeMamdani", "sorting_network", "mamdani_tables", "mamdani_library"]


@functools.cache
def mamdani_library() -> ctypes.CDLL:
    """The compiled inference (built into the symctl cache on first use, verified before loading)."""
    lib = kernel_library("mamdani", kernel_source("symctl.control", "mamdani.c"), KERNEL_FLAGS)
    fn = lib.mamdani_eval
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.c_void_p] * 4 + [ctypes.c_int64, ctypes.c_void_p, ctypes.c_int64] + \
        [ctypes.c_void_p] * 3 + [ctypes.c_int64, ctypes.c_void_p, ctypes.c_int64]
    return lib


def sorting_network(n: int) -> np.ndarray:
    """Comparators (i, j), i < j, of Batcher's odd-even merge sort for n values (the network for
    the next power of two with the comparators that touch its +inf padding dropped, which leaves
    the first n values sorted), (ncomp, 2) int64."""
    N = 1
    while N < n:
        N *= 2
    comps = []
    p = 1
    while p < N:
        k = p
        while k >= 1:
            for j in range(k % p, N - k, 2 * k):
                for i in range(min(k, N - j - k)):
                    if (i + j) // (2 * p) == (i + j + k) // (2 * p):
                        comps.append((i + j, i + j + k))
            k //= 2
        p *= 2
    return np.array([c for c in comps if c[1] < n], dtype=np.int64).reshape(-1, 2)


def closed_form_tables(fis: Mamdani) -> dict:
    """The pieces of ``kernels/mamdani_closed.c``: the universe cut at the output terms' vertices
    and edge intersections (``fis._fixed``), and per piece each term that is non-zero there with
    its membership's values at the piece's ends, read as the linear extension of two interior
    points (exact for a linear piece; a shoulder's jump at a cut is a piece's end, not inside)."""
    from .fuzzy import trimf

    cuts = np.asarray(fis._fixed, float)
    K = len(cuts) - 1
    terms, v0, v1, inv, na = (np.zeros((K, 5), dtype=np.int64), np.zeros((K, 5)), np.zeros((K, 5)), np.zeros((K, 5)),
                              np.zeros(K, dtype=np.int64))
    for i in range(K):
        x0, x1 = cuts[i], cuts[i + 1]
        for t, term in enumerate(OUTPUT_TERMS):
            m1, m2 = (float(trimf(x0 + f * (x1 - x0), fis.output_mf[term])) for f in (1 / 3, 2 / 3))
            a, b = 2 * m1 - m2, 2 * m2 - m1
            if max(m1, m2, a, b) <= 0:
                continue
            k = na[i]
            terms[i, k], v0[i, k], v1[i, k] = t, a, b
            inv[i, k] = 0.0 if b == a else 1.0 / (b - a)
            na[i] += 1
    # of a two-term piece, the lower line (they do not cross inside a piece: compared at its middle)
    low = np.array([int(0.5 * (v0[i, 1] + v1[i, 1]) < 0.5 * (v0[i, 0] + v1[i, 0])) if na[i] == 2 else 0
                    for i in range(K)], dtype=np.int64)
    return {"cuts": cuts, "K": K, "na": na, "terms": terms, "v0": v0, "v1": v1, "inv": inv, "low": low}


def mamdani_tables(fis: Mamdani) -> dict:
    """The arrays the C inference reads (``kernels/mamdani.c`` and, one evaluation at a time,
    ``kernels/mamdani_one.c``): memberships, rule outputs, edges, fixed cut points and the sorting
    network of the cut points."""
    t = {"mf_in": np.array([fis.input_mf[k] for k in INPUT_TERMS], dtype=float),
         "mf_out": np.array([fis.output_mf[k] for k in OUTPUT_TERMS], dtype=float),
         "rules": np.ascontiguousarray(fis._rule_out, dtype=np.int64),
         "edges": np.ascontiguousarray(fis._edges, dtype=float),
         "fixed": np.ascontiguousarray(fis._fixed, dtype=float)}
    t["n_points"] = len(t["fixed"]) + 5 * len(t["edges"])
    if t["n_points"] > 256:
        raise ShapeError("Mamdani cut points", t["n_points"], "at most 256 (the kernel's buffers)")
    t["net"] = sorting_network(t["n_points"])
    return t


class NativeMamdani:
    """``fis(e, de)`` of a :class:`Mamdani` system (any equal shapes), in C."""

    def __init__(self, fis: Mamdani):
        self.fis = fis
        t = mamdani_tables(fis)
        self._mf_in, self._mf_out, self._rules = t["mf_in"], t["mf_out"], t["rules"]
        self._edges, self._fixed, self._net = t["edges"], t["fixed"], t["net"]
        self._fn = mamdani_library().mamdani_eval

    def __call__(self, e, de) -> np.ndarray:
        e, de = np.asarray(e, dtype=float), np.asarray(de, dtype=float)
        if e.shape != de.shape:
            raise ShapeError("de", de.shape, f"the shape of e, {e.shape}")
        shape = e.shape
        e, de = np.ascontiguousarray(e.ravel()), np.ascontiguousarray(de.ravel())
        out = np.empty(e.shape)
        if e.size and self._fn(self._mf_in.ctypes.data, self._mf_out.ctypes.data, self._rules.ctypes.data,
                               self._edges.ctypes.data, len(self._edges), self._fixed.ctypes.data,
                               len(self._fixed), e.ctypes.data, de.ctypes.data, out.ctypes.data, e.size,
                               self._net.ctypes.data, len(self._net)):
            raise CodegenError(KERNEL_BOUND)  # (unreachable: __init__ checked the point count)
        return out.reshape(shape)
