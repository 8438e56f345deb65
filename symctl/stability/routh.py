"""Routh-Hurwitz test, numeric and on CasADi SX coefficients."""

from __future__ import annotations

import numpy as np

__all__ = ["routh_first_column", "is_hurwitz_routh"]


def routh_first_column(coeffs):
    """First column of the Routh array of a_0 s^n + a_1 s^(n-1) + ... + a_n.

    Works on floats or CasADi SX scalars (no pivoting: a zero in the first column means the
    test is inconclusive / not Hurwitz, which the caller reports).
    """
    c = list(coeffs)
    n = len(c) - 1
    r0 = c[0::2]
    r1 = c[1::2]
    if len(r1) < len(r0):
        r1 = r1 + [0 * c[0]]
    rows = [r0, r1]
    for _ in range(n - 1):
        a, b = rows[-2], rows[-1]
        new = []
        for j in range(len(a) - 1):  # every row has len(r0) entries (zero-padded), so b[j + 1] exists
            new.append((b[0] * a[j + 1] - a[0] * b[j + 1]) / b[0])
        new.append(0 * c[0])
        rows.append(new)
    return [row[0] for row in rows[: n + 1]]


def is_hurwitz_routh(coeffs) -> bool:
    """All roots in the open left half-plane (numeric coefficients, a_0 > 0 assumed after sign fix)."""
    c = np.asarray(coeffs, float)
    if c[0] < 0:
        c = -c
    if np.any(c <= 0):
        return False
    with np.errstate(divide="ignore", invalid="ignore"):
        # a zero first-column entry (a row of zeros: roots on the imaginary axis) gives 0 / 0:
        # such a polynomial is not Hurwitz, and NaN > 0 is False
        col = np.asarray(routh_first_column(list(c)), float)
    return bool(np.all(col > 0))
