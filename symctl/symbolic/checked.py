"""``casadi.Function`` subclass that validates numeric inputs before evaluating.

Symbolic arguments (SX / MX) pass straight through, so the functions compose into larger graphs
exactly like plain CasADi functions; numeric arguments are checked for shape and finiteness and
raise :mod:`symctl.errors` exceptions that name the input; a non-finite output from finite numeric
inputs (an overflow inside the graph) raises ``NonFiniteError`` naming the function and output.  ``map``, ``jacobian``, code
generation etc. are inherited unchanged.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symctl.errors import NonFiniteError, ShapeError

__all__ = ["CheckedFunction"]

_SYMBOLIC = (ca.SX, ca.MX)


class CheckedFunction(ca.Function):
    """A CasADi function whose numeric calls are validated (names the bad input)."""

    def __init__(self, f: ca.Function):
        super().__init__(f)

    def _check(self, k: int, value):
        if isinstance(value, _SYMBOLIC):
            return value
        name = self.name_in(k)
        shape = (self.size1_in(k), self.size2_in(k))
        try:
            arr = np.asarray(value.full() if isinstance(value, ca.DM) else value, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError(
                f"{self.name()}({name})", value, f"a numeric array of shape {shape}"
            ) from None
        if arr.size != shape[0] * shape[1] or (arr.ndim == 2 and shape[1] == 1 and arr.shape[1] != 1):
            raise ShapeError(
                f"{self.name()}({name})", arr.shape, f"{shape[0] * shape[1]} values (shape {shape})"
            )
        if not np.all(np.isfinite(arr)):
            raise NonFiniteError(
                f"{self.name()}({name})", arr.reshape(-1).tolist(), "finite numbers (no NaN / inf)"
            )
        return arr.reshape(shape, order="F") if arr.ndim == 2 else arr.reshape(shape[0], shape[1], order="F")

    def __call__(self, *args, **kwargs):
        if args:
            if len(args) != self.n_in():
                raise ShapeError(
                    f"{self.name()} arguments", len(args), f"{self.n_in()} inputs {self.name_in()}"
                )
            args = [self._check(k, a) for k, a in enumerate(args)]
        if kwargs:
            names = self.name_in()
            for key in kwargs:
                if key not in names:
                    raise ShapeError(f"{self.name()} keyword", key, f"one of {names}")
            kwargs = {k: self._check(names.index(k), v) for k, v in kwargs.items()}
        out = super().__call__(*args, **kwargs)
        numeric = not any(isinstance(a, _SYMBOLIC) for a in (*args, *kwargs.values()))
        if numeric:  # finite inputs (checked above) must give finite outputs
            items = out.items() if isinstance(out, dict) else enumerate(out if isinstance(out, tuple) else (out,))
            for key, val in items:
                arr = np.asarray(val.full() if isinstance(val, ca.DM) else val, dtype=float)
                if not np.all(np.isfinite(arr)):
                    oname = key if isinstance(key, str) else self.name_out(key)
                    raise NonFiniteError(
                        f"{self.name()} output {oname}", "non-finite values from finite inputs",
                        "finite outputs (an overflow inside the graph: inputs far outside the physical range?)")
        return out
