"""The compiled-library cache: per user, private, and verified before anything is loaded.

Compiled libraries are code that this process will execute, so the cache must not let anyone
else plant one, and a damaged file must never reach ``dlopen`` (a truncated ``.so`` crashes the
process with SIGBUS / SIGSEGV, which no ``try`` catches).

* Location: ``$SYMCTL_CACHE`` if set, else ``$XDG_CACHE_HOME/symctl``, else ``~/.cache/symctl``;
  created with mode 0700.
* Refused (:class:`~symctl.errors.CacheError`): a cache path that is a file, a directory owned
  by another user, or one that group or others may write to (``chmod 700 DIR`` fixes it).
* Every library is stored with a ``.sha256`` record written after it; before loading, the file's
  SHA-256 is recomputed and compared.  A library without a matching record is deleted and
  rebuilt (under the same per-library file lock that serialises concurrent builds).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import stat
from pathlib import Path
from typing import Callable

from symctl.errors import CacheError
from symctl.fileio import write_text_atomic

__all__ = ["cache_dir", "cached_library", "file_sha256"]


def _default_dir() -> Path:
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "symctl"


def cache_dir() -> Path:
    """The checked cache directory (created 0700 if missing)."""
    env = os.environ.get("SYMCTL_CACHE")
    d = Path(env).expanduser() if env else _default_dir()
    field = "SYMCTL_CACHE" if env else "cache directory"
    if d.exists() and not d.is_dir():
        raise CacheError(field, str(d), "a directory (it is a file); point SYMCTL_CACHE at a directory")
    try:
        d.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as exc:
        raise CacheError(field, str(d), f"a directory this user can create ({exc.strerror})") from None
    st = d.stat()
    if st.st_uid != os.getuid():
        raise CacheError(field, str(d), f"a directory owned by this user (uid {os.getuid()}; it is owned by uid "
                                        f"{st.st_uid}: another user could plant libraries); set SYMCTL_CACHE to "
                                        "a private directory")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise CacheError(field, str(d), f"a directory only its owner can write (mode {stat.S_IMODE(st.st_mode):o}; "
                                        f"run: chmod 700 {d})")
    return d


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _record(so: Path) -> Path:
    return so.with_name(so.name + ".sha256")


def _verified(so: Path) -> bool:
    rec = _record(so)
    if not (so.is_file() and rec.is_file()):
        return False
    try:
        return rec.read_text().strip() == file_sha256(so)
    except OSError:
        return False


def cached_library(stem: str, build: Callable[[Path], None], log: Callable[[str], None] | None = None) -> Path:
    """Path of the verified library ``<cache>/<stem>.so``, building it with ``build(tmp_path)``
    when it is missing or fails verification."""
    d = cache_dir()
    so = d / f"{stem}.so"
    if _verified(so):
        return so
    with open(d / f"{stem}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one builder per library; the others wait, then reuse
        if _verified(so):
            return so
        if so.exists():
            if log:
                log(f"{so}: failed verification (damaged or unrecorded): rebuilding it")
            so.unlink()
        tmp = d / f"{stem}.{os.getpid()}.so"
        build(tmp)
        digest = file_sha256(tmp)
        os.replace(tmp, so)  # atomic: concurrent processes never see a partial library
        write_text_atomic(_record(so), digest + "\n")
    return so
