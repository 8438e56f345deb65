"""Hand-written C kernels compiled once per machine and loaded with ctypes.

A kernel library is C source text (one or more files of a package's ``kernels/`` directory)
compiled with fixed flags into the symctl cache (:mod:`symctl.codegen.cache`: per user, verified
before it is loaded).  Its name hashes the source, the flags and, because ``-march=native`` code
may not run on another CPU sharing the cache, this CPU's instruction-set flags.  Each library is
built and loaded once per process (:func:`kernel_library`); the caller declares the prototypes.
"""

from __future__ import annotations

import ctypes
import hashlib
import platform
import threading
from importlib import resources
from pathlib import Path

from .cache import cache_dir, cached_library
from .export import compile_c

__all__ = ["kernel_source", "cpu_tag", "library_stem", "kernel_library", "KERNEL_FLAGS", "KERNEL_BOUND"]

#: compiler flags of the kernels: vectorised for this CPU, no FMA contraction and no fast-math, so
#: every lane computes exactly the C source's operations in its order
KERNEL_FLAGS = ("-O3", "-march=native", "-ffp-contract=off", "-fopenmp")
#: a kernel's nonzero return code for a buffer bound (the Python side checks every bound first)
KERNEL_BOUND = "a compiled kernel refused its sizes (a buffer bound the Python side should have checked)"

_LOADED: dict = {}
_LOCK = threading.Lock()


def kernel_source(package: str, *files: str) -> str:
    """The text of ``files`` of ``package``'s ``kernels/`` directory, joined in order."""
    k = resources.files(package).joinpath("kernels")
    return "\n".join(k.joinpath(f).read_text() for f in files)


def cpu_tag() -> str:
    """This CPU's instruction-set flags (``-march=native`` code is only valid where they match)."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith(("flags", "Features")):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return f"{platform.machine()} {platform.processor()}"


def library_stem(prefix: str, src: str, flags) -> str:
    """The cached library's name: ``prefix`` and a hash of the source, the flags and the CPU's flags."""
    return prefix + "_" + hashlib.sha256((src + " ".join(flags) + cpu_tag()).encode()).hexdigest()[:20]


def kernel_library(prefix: str, src: str, flags) -> ctypes.CDLL:
    """The library compiled from ``src`` with ``flags`` (built into the cache on first use), loaded
    once per process and source."""
    stem = library_stem(prefix, src, flags)
    with _LOCK:
        if stem not in _LOADED:
            def build(tmp_so: Path) -> None:
                c_file = cache_dir() / f"{stem}.c"
                c_file.write_text(src)
                compile_c(c_file, tmp_so, tuple(flags))

            _LOADED[stem] = ctypes.CDLL(str(cached_library(stem, build)))
        return _LOADED[stem]
