"""Study artifacts (datasets, trained predictors, cached references) reused only under the
configuration that built them.

A study writes ``predictor.npz`` once and reuses it on resume.  Reusing it under another preset
would silently mix configurations (a smoke-trained network under a "quick" title), so each
artifact gets a sidecar ``<name>.config.json`` holding the fingerprint of the configuration that
built it; :func:`cached_artifact` loads the file only when the fingerprint matches and the file
passes its loader's checks, and otherwise rebuilds it (saying why).  The sidecar is written after
the artifact (both atomically), so a crash between the two only costs a rebuild.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Callable

from symctl.errors import FileFormatError
from symctl.fileio import write_text_atomic

__all__ = ["fingerprint", "cached_artifact"]


def fingerprint(config) -> str:
    """Stable hash of a JSON-able configuration (sorted keys; non-JSON values by repr)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=repr).encode()).hexdigest()[:16]


def cached_artifact(path, config, build: Callable[[], object], load: Callable[[Path], object],
                    save: Callable[[object, Path], object], log: Callable[[str], None] = print):
    """``load(path)`` if it was built under ``config``, else ``build()``, ``save`` it and record why."""
    path = Path(path)
    side = path.with_name(path.name + ".config.json")
    fp = fingerprint(config)
    reason = "not built yet"
    if path.is_file():
        try:
            recorded = json.loads(side.read_text()).get("fingerprint") if side.is_file() else None
        except (json.JSONDecodeError, AttributeError, OSError):
            recorded = None
        if recorded == fp:
            try:
                return load(path)
            except FileFormatError as exc:
                reason = f"unreadable ({exc})"
        else:
            reason = ("built under another configuration" if recorded else "no record of its configuration")
    if path.is_file() or reason != "not built yet":
        log(f"{path}: {reason}: rebuilding it")
    obj = build()
    save(obj, path)
    write_text_atomic(side, json.dumps({"fingerprint": fp, "config": config}, sort_keys=True, default=repr,
                                        indent=1))
    return obj
