"""Atomic ``.npz`` writes and checked ``.npz`` reads.

Writes: an interrupted save never leaves a truncated file behind.
The arrays are written to a temporary file in the destination's directory, flushed to disk, and
moved over the destination with ``os.replace`` (atomic on POSIX and Windows): a reader sees the old
file or the new one, never half of one.  Like ``numpy.savez``, ".npz" is appended to a path without
that suffix.  Nothing is pickled (object arrays are refused).

Reads (:func:`read_npz`): every way a file can be wrong (missing, a directory, truncated, not a
zip, a pickle renamed .npz, missing arrays, strings where numbers belong, wrong ranks, NaN, a
``meta`` that is not a JSON object) is one :class:`~symctl.errors.FileFormatError` naming the
file and the defect.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
import zlib
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symctl.errors import FileFormatError, InputError

__all__ = ["save_npz_atomic", "write_text_atomic", "read_npz", "ArraySpec", "meta_field"]


@contextmanager
def _atomic(final: Path, mode: str):
    """An open temporary file next to ``final``; on success it is fsynced and moved over ``final``,
    on any error it is removed (a reader sees the old file or the new one, never part of one)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
    try:
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    path = Path(path)
    with _atomic(path, "w") as fh:
        fh.write(text)
    return path


def save_npz_atomic(path, compressed: bool = True, **arrays) -> Path:
    """Write ``arrays`` to ``path`` (.npz) atomically; returns the final path."""
    path = Path(path)
    final = path if path.suffix == ".npz" else path.with_name(path.name + ".npz")
    final.parent.mkdir(parents=True, exist_ok=True)
    with _atomic(final, "wb") as fh:
        for k, v in arrays.items():
            a = np.asanyarray(v)
            if a.dtype == object:
                raise InputError(f"array '{k}' of {final.name}", "an object array", "numeric or string arrays (no pickles)")
            arrays[k] = a
        (np.savez_compressed if compressed else np.savez)(fh, **arrays)
    return final


@dataclass(frozen=True)
class ArraySpec:
    """What an array of a symctl ``.npz`` must be: its rank(s), and whether NaN / inf may occur."""

    ndim: int | tuple[int, ...]
    allow_nonfinite: bool = False  #: e.g. trajectories of diverged runs are NaN from divergence on
    integer: bool = False  #: an index array (network output indices)


def _fail(path, problem):
    raise FileFormatError(path, problem)


def read_npz(path, required: dict[str, ArraySpec], optional: dict[str, ArraySpec] | None = None,
             what: str = "symctl .npz file", require_meta: bool = True) -> tuple[dict[str, np.ndarray], dict]:
    """Arrays and the JSON ``meta`` object of a symctl ``.npz``, every defect a FileFormatError.

    Checked: the path exists and is a file; it is a zip archive numpy can open without
    unpickling anything; every required array is present, readable (not truncated), numeric
    (no strings, no objects), of the expected rank and finite (unless the spec allows NaN);
    ``meta`` is a JSON object.  The loaders then check what the values mean (shapes agree,
    Ts > 0, ...) and raise FileFormatError for that too.
    """
    path = Path(path)
    optional = optional or {}
    if not path.exists():
        _fail(path, f"does not exist, expected a {what}")
    if not path.is_file():
        _fail(path, f"is a directory, expected a {what}")
    try:
        z = np.load(path, allow_pickle=False)
    except ValueError as exc:
        reason = "holds pickled data (never unpickled: it could run code)" if "pickle" in str(exc) else str(exc)
        _fail(path, f"{reason}, expected a {what}")
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        _fail(path, f"is not a readable .npz archive ({type(exc).__name__}: {exc}; truncated or another "
                    f"format?), expected a {what}")
    if not isinstance(z, np.lib.npyio.NpzFile):
        _fail(path, f"is a single .npy array, expected a {what} (an .npz archive)")
    out = {}
    with z:
        files = set(z.files)
        missing = [k for k in (*required, *(("meta",) if require_meta else ())) if k not in files]
        if missing:
            _fail(path, f"is missing arrays {missing} (it has {sorted(files)}), expected a {what}")
        for name, spec in {**required, **{k: v for k, v in optional.items() if k in files}}.items():
            try:
                a = z[name]
            except (ValueError, zipfile.BadZipFile, OSError, EOFError, zlib.error) as exc:
                _fail(path, f"array '{name}' is unreadable ({type(exc).__name__}: {exc}; truncated?)")
            kinds = "iu" if spec.integer else "fiu"
            if a.dtype.kind not in kinds:
                _fail(path, f"array '{name}' has dtype {a.dtype}, expected {'integers' if spec.integer else 'numbers'}")
            ndims = (spec.ndim,) if isinstance(spec.ndim, int) else spec.ndim
            if a.ndim not in ndims:
                _fail(path, f"array '{name}' has shape {a.shape}, expected rank {' or '.join(map(str, ndims))}")
            if not spec.allow_nonfinite and a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                _fail(path, f"array '{name}' holds {int(np.count_nonzero(~np.isfinite(a)))} NaN / inf values, "
                            "expected finite numbers")
            out[name] = a
        if not require_meta and "meta" not in files:
            return out, {}
        try:
            raw = z["meta"]
        except (ValueError, zipfile.BadZipFile, OSError, EOFError, zlib.error) as exc:
            _fail(path, f"array 'meta' is unreadable ({type(exc).__name__})")
    if raw.dtype.kind != "U" or raw.ndim != 0:
        _fail(path, f"'meta' has dtype {raw.dtype} and shape {raw.shape}, expected a JSON string")
    try:
        meta = json.loads(str(raw))
    except json.JSONDecodeError as exc:
        _fail(path, f"'meta' is not valid JSON ({exc})")
    if not isinstance(meta, dict):
        _fail(path, f"'meta' is a JSON {type(meta).__name__}, expected a JSON object")
    return out, meta


def meta_field(path, meta: dict, key: str, kind: str, default=...):
    """``meta[key]`` checked: kind "pos_float" (finite > 0), "pos_int" (>= 1), "nonneg_int", "dict", "list"."""
    if key not in meta:
        if default is not ...:
            return default
        _fail(path, f"'meta' has no '{key}' (it has {sorted(meta)})")
    v = meta[key]
    ok = {
        "pos_float": lambda x: isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x) and x > 0,
        "pos_int": lambda x: isinstance(x, int) and not isinstance(x, bool) and x >= 1,
        "nonneg_int": lambda x: isinstance(x, int) and not isinstance(x, bool) and x >= 0,
        "dict": lambda x: isinstance(x, dict),
        "list": lambda x: isinstance(x, list),
    }[kind]
    if not ok(v):
        expected = {"pos_float": "a positive number", "pos_int": "a positive integer",
                    "nonneg_int": "a non-negative integer", "dict": "a JSON object", "list": "a JSON list"}[kind]
        _fail(path, f"meta '{key}' = {v!r}, expected {expected}")
    return v
