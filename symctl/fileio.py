"""Atomic ``.npz`` writes: an interrupted save never leaves a truncated file behind.

The arrays are written to a temporary file in the destination's directory, flushed to disk, and
moved over the destination with ``os.replace`` (atomic on POSIX and Windows): a reader sees the old
file or the new one, never half of one.  Like ``numpy.savez``, ".npz" is appended to a path without
that suffix.  Nothing is pickled (object arrays are refused).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from symctl.errors import InputError

__all__ = ["save_npz_atomic"]


def save_npz_atomic(path, compressed: bool = True, **arrays) -> Path:
    """Write ``arrays`` to ``path`` (.npz) atomically; returns the final path."""
    path = Path(path)
    final = path if path.suffix == ".npz" else path.with_name(path.name + ".npz")
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            for k, v in arrays.items():
                a = np.asanyarray(v)
                if a.dtype == object:
                    raise InputError(f"array '{k}' of {final.name}", "an object array", "numeric or string arrays (no pickles)")
                arrays[k] = a
            (np.savez_compressed if compressed else np.savez)(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return final
