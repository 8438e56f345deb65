"""Pinocchio's URDF parser with its C++ messages captured: urdfdom writes its complaints straight
to file descriptor 2, before Pinocchio raises; they belong in the :class:`~symctl.errors.URDFError`
(or, when the model still loads, in a :class:`~symctl.errors.URDFWarning`), not loose on stderr."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import warnings

import pinocchio as pin

from symctl.errors import URDFError, URDFWarning

__all__ = ["build_model"]


@contextlib.contextmanager
def _captured_fd2():
    """Everything written to file descriptor 2 inside the block, as a list of one string."""
    sys.stderr.flush()
    saved = os.dup(2)
    out = [""]
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            out[0] = sink.read().decode("utf-8", "replace")


def parser_messages(text: str) -> str:
    """urdfdom's lines without their source locations (``at line N in .../joint.cpp``), joined."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.strip().startswith("at line ")]
    return "; ".join(ln.removeprefix("Error:").strip() for ln in lines)


def build_model(path, *root_joint) -> "pin.Model":
    """``pin.buildModelFromUrdf(path, *root_joint)``; a failure is a URDFError carrying the parser's
    own messages, and messages of a model that loads anyway become one URDFWarning."""
    with _captured_fd2() as text:
        try:
            model = pin.buildModelFromUrdf(str(path), *root_joint)
            error = None
        except (RuntimeError, ValueError) as exc:
            model, error = None, exc
    said = parser_messages(text[0])
    if error is not None:
        detail = f"{said} ({error})" if said else str(error)
        raise URDFError(f"URDF file '{path}'", f"Pinocchio could not parse it: {detail}")
    if said:
        warnings.warn(f"URDF file '{path}': the URDF parser reported: {said}", URDFWarning, stacklevel=3)
    return model
