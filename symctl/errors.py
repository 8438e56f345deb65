"""Exceptions raised by symctl.

Every input check raises a subclass of :class:`SymctlError` whose message names the
offending field, the value received and what was expected.  They also subclass the
matching built-in (``ValueError``, ``FileNotFoundError``) so generic handlers work.
"""

from __future__ import annotations

__all__ = [
    "SymctlError",
    "InputError",
    "ShapeError",
    "NonFiniteError",
    "IKError",
    "SchedulerError",
    "RobotNotFoundError",
    "URDFError",
    "UnsupportedJointError",
    "InertiaError",
    "FloatingBaseError",
    "CompareSpecError",
    "CodegenError",
    "CacheError",
    "OptionalDependencyError",
    "FileFormatError",
    "OptimizationError",
    "SimulationDiverged",
    "SymctlWarning",
    "InertiaWarning",
    "OptimizationWarning",
    "URDFWarning",
    "show_warning_line",
]


class SymctlError(Exception):
    """Base class of every error symctl raises on purpose."""


class InputError(SymctlError, ValueError):
    """A user-supplied value is out of its admissible set."""

    def __init__(self, field: str, value, expected: str):
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"{field}: got {value!r}, expected {expected}")

    def __reduce__(self):
        # picklable across process pools (the default would call __init__ with the message only)
        return (type(self), (self.field, self.value, self.expected))


class ShapeError(InputError):
    """A vector or matrix has the wrong length or shape."""


class NonFiniteError(InputError):
    """A numeric input contains NaN or infinity."""


class RobotNotFoundError(SymctlError, FileNotFoundError):
    """A robot name is not shipped and is not an existing URDF path."""


class URDFError(SymctlError, ValueError):
    """A URDF file is malformed or describes something symctl cannot model.

    ``where`` names the file, link or joint at fault (``"joint 'shoulder' <limit>"``, ``"link
    'arm'"``, ``"URDF file 'x.urdf'"``; empty when the error has no single place) and ``problem``
    what is wrong with it; the message is ``"{where}: {problem}"``.
    """

    def __init__(self, where: str, problem: str | None = None):
        if problem is None:  # (one argument: a message naming no single place)
            where, problem = "", where
        self.where, self.problem = str(where), str(problem)
        super().__init__(f"{self.where}: {self.problem}" if self.where else self.problem)

    def __reduce__(self):
        return (type(self), (self.where, self.problem))


class UnsupportedJointError(URDFError):
    """A joint type symctl does not model (floating, planar, spherical, ...)."""


class InertiaError(URDFError):
    """A link has a non-physical mass or inertia tensor."""


class FloatingBaseError(InputError, UnsupportedJointError):
    """A floating-base robot given to a tool that supports fixed-base robots only (``field`` names
    the argument; ``robot.fixed_base`` is the same robot with its root welded to the world)."""


class CompareSpecError(SymctlError, ValueError):
    """A hand-derived model specification is malformed."""


class CodegenError(SymctlError, RuntimeError):
    """C code generation or compilation failed."""


class SchedulerError(InputError):
    """A study's ``--scheduler`` cannot be used (unreachable address, no worker within the timeout)."""


class OptionalDependencyError(SymctlError, ImportError):
    """A feature needs an optional package (e.g. torch for training: ``pip install 'symctl[nn]'``)."""


class CacheError(InputError):
    """The compiled-code cache directory is unusable or unsafe (a file, another user's, writable by others)."""


class FileFormatError(SymctlError, ValueError):
    """A weight, data or result file is missing, malformed or holds invalid values.

    The message names the file and what is wrong with it.
    """

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"file '{path}': {problem}")

    def __reduce__(self):
        return (type(self), (self.path, self.problem))


class OptimizationError(SymctlError, RuntimeError):
    """An optimizer could not produce a usable result (e.g. the cost is NaN everywhere)."""


class IKError(SymctlError, ValueError):
    """A task-space point cannot be reached (inverse kinematics without a solution): ``point`` its
    index along the path, ``position`` its coordinates (x, y[, z]) in m, ``problem`` why (the
    reachable range, or the best residual)."""

    def __init__(self, point: int, position, problem: str):
        self.point, self.position, self.problem = int(point), tuple(float(v) for v in position), str(problem)
        coords = ", ".join(f"{axis}={v:.6g}" for axis, v in zip("xyz", self.position))
        super().__init__(f"point {self.point} ({coords}) {self.problem}")

    def __reduce__(self):
        return (type(self), (self.point, self.position, self.problem))


class SimulationDiverged(SymctlError, RuntimeError):
    """The plant state became non-finite (``simulate(..., diverged="raise")``)."""

    def __init__(self, sample: int, runs: list, Ts: float):
        self.sample, self.runs, self.Ts = int(sample), list(runs), float(Ts)
        super().__init__(
            f"plant state: non-finite at sample {sample} (t = {sample * Ts:g} s) in runs {runs[:10]}, "
            "expected a finite trajectory (an unstable loop or a stiff plant: try smaller gains, more "
            "substeps, or diverged='nan' to flag the runs instead)")

    def __reduce__(self):
        return (type(self), (self.sample, self.runs, self.Ts))


class SymctlWarning(UserWarning):
    """Base class of the warnings symctl emits on purpose."""


class InertiaWarning(SymctlWarning):
    """A link's inertia is not physical but was loaded as written (``inertia_check="warn"``)."""


class URDFWarning(SymctlWarning):
    """A URDF value was read with a documented interpretation (e.g. effort = 0 as unlimited)."""


class OptimizationWarning(SymctlWarning):
    """An optimizer failed on some problem (``on_failure="warn"``); ``result.message`` says which."""


def show_warning_line(message, category, filename, lineno, file=None, line=None):
    """``warnings.showwarning`` for command lines: ``warning: MESSAGE`` on one line (not Python's
    ``file:line: Category`` and the source line), the category named unless it is symctl's or
    a plain UserWarning."""
    import sys

    text = " ".join(str(message).split())
    kind = "" if issubclass(category, SymctlWarning) or category is UserWarning else f" ({category.__name__})"
    print(f"warning: {text}{kind}", file=sys.stderr if file is None else file)
