"""``casadi.Function`` subclass that validates numeric inputs before evaluating.

Symbolic arguments (SX / MX) pass through once their shape is checked, so the functions compose
into larger graphs exactly like plain CasADi functions.  Numeric arguments are checked for type
(real numbers: complex arrays, strings and torch tensors that require grad are refused), shape
and finiteness, and against an optional domain per input (e.g. a payload mass >= 0); a
non-finite output from finite numeric inputs (an overflow inside the graph) raises
``NonFiniteError`` naming the function and output.

``f.map(N)`` returns a checked batched function: each input may be given in CasADi's layout
``(n, N)`` (one column per sample), in numpy's ``(N, n)`` (one row per sample), or as a single
``(n,)`` vector shared by every sample; when ``n == N`` the CasADi layout is taken.  Outputs keep
CasADi's layout (``(m, N)``; matrices side by side).
"""

from __future__ import annotations

from typing import Callable

import casadi as ca
import numpy as np

from symctl.errors import InputError, NonFiniteError, ShapeError
from symctl.validate import to_real

__all__ = ["CheckedFunction", "as_real_array"]

_SYMBOLIC = (ca.SX, ca.MX)

#: ``domain(field, values (rows, cols))`` raises InputError for values outside the input's domain
Domain = Callable[[str, np.ndarray], None]


def as_real_array(field: str, value, expected: str) -> np.ndarray:
    """``value`` as a float ndarray, or a ShapeError / InputError naming ``field``.

    Refused: strings, complex numbers (numpy would silently drop the imaginary part), objects
    that are not numbers, torch tensors that require grad (detach them first).
    """
    if isinstance(value, ca.DM):
        return np.asarray(value.full(), dtype=float)
    if type(value).__module__.startswith("torch"):
        if getattr(value, "requires_grad", False):
            raise InputError(field, "a torch tensor with requires_grad=True",
                             f"{expected} (call .detach() first: symctl functions are not part of the torch graph)")
        value = value.detach().cpu().numpy()
    return to_real(field, value, expected, error=ShapeError)


class CheckedFunction(ca.Function):
    """A CasADi function whose numeric calls are validated (names the bad input).

    Parameters
    ----------
    f : casadi.Function
    domains : dict, optional
        ``{input name: domain(field, values)}`` extra value checks (values have the input's
        2-D shape, one column per sample for batched calls).
    batch : int, optional
        Set by :meth:`map`: the number of samples of a batched function.
    """

    def __init__(self, f: ca.Function, domains: dict[str, Domain] | None = None, batch: int | None = None):
        super().__init__(f)
        self._domains = dict(domains or {})
        self._batch = batch

    # -- input checks -------------------------------------------------------------------------
    def _shape(self, k):
        return self.size1_in(k), self.size2_in(k)

    def _check_symbolic(self, k, value):
        r, c = self._shape(k)
        s = value.shape
        ok = s == (r, c) or (c == 1 and s == (1, r)) or (self._batch and s == (r, 1))
        if not ok:
            raise ShapeError(f"{self.name()}({self.name_in(k)})", f"a symbolic {s[0]}x{s[1]}",
                             f"a symbolic {r}x{c}")
        return value

    def _check(self, k: int, value):
        if isinstance(value, _SYMBOLIC):
            return self._check_symbolic(k, value)
        name = self.name_in(k)
        field = f"{self.name()}({name})"
        r, c = self._shape(k)
        arr = as_real_array(field, value, f"numbers in an array of shape {(r, c)}")
        if self._batch:
            arr = self._batch_layout(field, arr, r, c)
        else:
            if arr.size != r * c or (arr.ndim == 2 and c == 1 and arr.shape[1] != 1) or arr.ndim > 2:
                raise ShapeError(field, arr.shape, f"{r * c} values (shape {(r, c)})")
            arr = arr.reshape((r, c), order="F")
        if not np.all(np.isfinite(arr)):
            raise NonFiniteError(field, arr.reshape(-1).tolist()[:20], "finite numbers (no NaN / inf)")
        if name in self._domains:
            self._domains[name](field, arr)
        return arr

    def _batch_layout(self, field, arr, r, c):
        """(r, N) as is, (N, r) transposed, (r,) / (r, 1) broadcast; else a ShapeError."""
        N, rows = self._batch, r
        expected = (f"shape ({rows}, {c}) (one column per sample), ({c}, {rows}) (one row per sample) "
                    f"or ({rows},) (shared by all {N} samples)")
        if c != N:  # an input that is not batched (mapped functions batch every input here)
            if arr.size != r * c:
                raise ShapeError(field, arr.shape, f"{r * c} values (shape {(r, c)})")
            return arr.reshape((r, c), order="F")
        if arr.ndim == 1 and arr.size == rows:
            return np.repeat(arr.reshape(rows, 1), N, axis=1)
        if arr.ndim == 2 and arr.shape == (rows, 1):
            return np.repeat(arr, N, axis=1)
        if arr.ndim == 2 and arr.shape == (rows, N):
            return arr
        if arr.ndim == 2 and arr.shape == (N, rows):
            return arr.T
        raise ShapeError(field, arr.shape, expected)

    # -- calls ----------------------------------------------------------------------------------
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

    def map(self, *args, **kwargs):
        """``casadi.Function.map`` returning a checked batched function (see the module docstring)."""
        named = len(args) >= 3 and isinstance(args[0], str)  # map(name, parallelization, n, ...)
        if args and not named:
            N = args[0]
            if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 1:
                raise InputError(f"{self.name()}.map(n)", N, "a positive integer number of samples")
        mapped = ca.Function.map(self, *args, **kwargs)
        N = mapped.size2_in(0) // max(self.size2_in(0), 1) if self.n_in() else 1
        return CheckedFunction(mapped, self._domains, batch=N)
