"""The machinery under the study spec's dataclasses: typed fields, key-path errors, dict round trips.

A spec class is a frozen dataclass whose fields are declared with :func:`spec_field`, each with a
*converter* ``conv(value, path) -> clean value`` that checks the value and normalises it (lists
become tuples, ints become floats where a real is expected), so that a spec built from TOML and
one built in Python compare equal, and a converted value converts to itself.  Every check names
the key path of the offending value (``controllers.pid.gains.kp``): :func:`from_dict` sets the path
for the construction it runs (a context variable), and a class built directly in Python uses its
``WHERE`` name.  Unknown keys are errors (a typo never falls back to a default).
"""

from __future__ import annotations

import contextvars
import dataclasses
import math
from contextlib import contextmanager
from dataclasses import MISSING, field, fields

from symctl.errors import InputError

__all__ = ["spec_field", "from_dict", "to_dict", "require", "check_fields", "here", "join", "at", "text", "choice", "count", "real",
           "flag", "reals", "real_rows", "optional", "names", "interval", "nested", "pair"]

_PATH = contextvars.ContextVar("symctl_spec_path", default=None)


def spec_field(default=MISSING, conv=None, doc: str = ""):
    """A dataclass field with a converter and a one-line docstring (shown by ``symctl study show``)."""
    kw = {"metadata": {"conv": conv, "doc": doc}}
    if isinstance(default, (list, dict)):
        raise TypeError("spec defaults are immutable (tuples)")
    return field(default=default, **kw)


@contextmanager
def at(path: str):
    """Construct spec objects under the key path ``path`` (their errors name it)."""
    token = _PATH.set(path)
    try:
        yield
    finally:
        _PATH.reset(token)


def here(obj) -> str:
    """The key path an object is being constructed at (``from_dict``'s, else the class's WHERE)."""
    path = _PATH.get()
    return getattr(type(obj), "WHERE", type(obj).__name__) if path is None else path


def join(base: str, name: str) -> str:
    """``base.name`` (``name`` alone at the top level, whose path is empty)."""
    return f"{base}.{name}" if base else name


def require(obj, *names) -> None:
    """The required fields (``names``; by default every field declared with default ``...``)
    are given, then every field is converted (:func:`check_fields`): what every spec class's
    ``__post_init__`` starts with."""
    for name in names or [f.name for f in fields(obj) if f.default is ...]:
        if getattr(obj, name) is ...:
            raise InputError(join(here(obj), name), "nothing", f"a value for the required key '{name}'")
    check_fields(obj)


def check_fields(obj) -> None:
    """Run every field's converter on its value (in ``__post_init__`` of a frozen spec class)."""
    base = here(obj)
    for f in fields(obj):
        conv = f.metadata.get("conv")
        v = getattr(obj, f.name)
        if conv is not None and v is not None:
            object.__setattr__(obj, f.name, conv(v, join(base, f.name)))


def from_dict(cls, data, path: str):
    """``cls(**data)`` with unknown and missing keys named by their key path."""
    if isinstance(data, cls):
        return data
    if not isinstance(data, dict):
        raise InputError(path or "study", data, f"a table of {', '.join(f.name for f in fields(cls))}")
    known = [f.name for f in fields(cls)]
    for k in data:
        if k not in known:
            raise InputError(join(path, k), data[k], f"a key of {path or 'the study'}: one of {known} (unknown key)")
    for f in fields(cls):
        if f.name not in data and f.default is MISSING and f.default_factory is MISSING:
            raise InputError(join(path, f.name), "nothing", f"a value for the required key '{f.name}'")
    with at(path):
        return cls(**data)


def _plain(v):
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return to_dict(v)
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def to_dict(obj) -> dict:
    """The spec as plain data (tables, lists, scalars); ``None`` fields are left out."""
    return {f.name: _plain(getattr(obj, f.name)) for f in fields(obj) if getattr(obj, f.name) is not None}


# -- converters: conv(value, path) -> clean value ------------------------------------------------


def text(v, path):
    if not isinstance(v, str) or not v.strip():
        raise InputError(path, v, "a non-empty string")
    return v


def choice(*options):
    def conv(v, path):
        if not isinstance(v, str) or v not in options:
            raise InputError(path, v, f"one of {list(options)}")
        return v

    return conv


def count(lo: int = 0, hi: int | None = None):
    def conv(v, path):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo or (hi is not None and v > hi):
            raise InputError(path, v, f"an integer in [{lo}, {hi if hi is not None else 'inf'}]")
        return int(v)

    return conv


def _number(v, path, what="a number"):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(path, v, what)
    x = float(v)
    if not math.isfinite(x):
        raise InputError(path, v, f"{what} (finite)")
    return x


def real(lo=-math.inf, hi=math.inf, lo_open=False):
    def conv(v, path):
        x = _number(v, path)
        if x < lo or x > hi or (lo_open and x == lo):
            raise InputError(path, v, f"a number in {'(' if lo_open else '['}{lo}, {hi}]")
        return x

    return conv


def flag(v, path):
    if not isinstance(v, bool):
        raise InputError(path, v, "true or false")
    return v


def reals(lo=-math.inf, lo_open=False):
    """A number, or a list of numbers (one per joint), each >= lo (> lo when lo_open)."""

    def conv(v, path):
        items = v if isinstance(v, (list, tuple)) else [v]
        if isinstance(v, (list, tuple)) and not v:
            raise InputError(path, v, "a number or a non-empty list of numbers")
        out = tuple(_number(x, path, "a number or a list of numbers") for x in items)
        if any(x < lo or (lo_open and x == lo) for x in out):
            raise InputError(path, v, f"values {'>' if lo_open else '>='} {lo}")
        return out if isinstance(v, (list, tuple)) else out[0]

    return conv


def real_rows(v, path):
    """A non-empty list of equally long, non-empty lists of numbers (e.g. set-points, via points)."""
    if not isinstance(v, (list, tuple)) or not v or not all(isinstance(r, (list, tuple)) and r for r in v):
        raise InputError(path, v, "a non-empty list of lists of numbers (one row per point)")
    if len({len(r) for r in v}) != 1:
        raise InputError(path, v, "rows of one length (one value per joint)")
    return tuple(tuple(_number(x, path, "numbers") for x in r) for r in v)


def pair(v, path):
    """Two numbers (lo, hi) with lo <= hi."""
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise InputError(path, v, "two numbers [low, high]")
    a, b = (_number(x, path, "two numbers [low, high]") for x in v)
    if b < a:
        raise InputError(path, v, "[low, high] with low <= high")
    return (a, b)


def interval(v, path):
    """A time interval [t_start, t_end] in s."""
    return pair(v, path)


def names(v, path):
    """A list of distinct non-empty strings."""
    if not isinstance(v, (list, tuple)) or not all(isinstance(x, str) and x for x in v):
        raise InputError(path, v, "a list of names")
    if len(set(v)) != len(v):
        raise InputError(path, v, "distinct names")
    return tuple(v)


def optional(conv):
    return lambda v, path: None if v is None else conv(v, path)


def nested(cls):
    """A sub-table converted to ``cls`` at its key path."""
    return lambda v, path: from_dict(cls, v, path)
