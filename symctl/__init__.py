"""symctl: symbolic robot modelling and honest controller comparison.

``import symctl`` is cheap; the sub-packages (``symctl.optim``, ``symctl.sim``, ``symctl.control``,
...) are imported on first attribute access, so ``symctl.optim.minimize(...)`` works after a
bare ``import symctl``.
"""

from __future__ import annotations

import importlib

from . import errors
from .robots import Robot, load_robot

__version__ = "0.1.0"

#: sub-packages reachable as attributes of ``symctl`` (imported lazily)
SUBPACKAGES = ("actuators", "bench", "cli", "codegen", "compare", "control", "metrics", "mpc", "nn", "observe", "optim",
               "robots", "sim", "stability", "study", "symbolic", "traj", "validate", "fileio", "streams", "memo")

__all__ = ["load_robot", "Robot", "errors", "__version__", *SUBPACKAGES]


def __getattr__(name: str):
    if name in SUBPACKAGES:
        module = importlib.import_module(f"{__name__}.{name}")
        globals()[name] = module
        return module
    raise AttributeError(f"module 'symctl' has no attribute {name!r} (sub-packages: {', '.join(SUBPACKAGES)})")


def __dir__():
    return sorted(set(globals()) | set(SUBPACKAGES))
