"""argparse types of the study command lines: a bad count or duration is refused while parsing,
named by its option (``argument --runs: got '0', expected an integer >= 1``), before any work."""

from __future__ import annotations

import argparse
import math

__all__ = ["positive_int", "non_negative_int", "positive_float"]


def _count(text: str, lowest: int, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"got {text!r}, expected {what}") from None
    if value < lowest:
        raise argparse.ArgumentTypeError(f"got {value}, expected {what}")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1 (``--runs 0`` is refused, never replaced by a preset default)."""
    return _count(text, 1, "an integer >= 1")


def non_negative_int(text: str) -> int:
    """An integer >= 0 (``--workers 0``: every job in this process)."""
    return _count(text, 0, "an integer >= 0")


def positive_float(text: str) -> float:
    """A finite number > 0 (a duration in seconds: 'nan', 'inf', 0 and negatives refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"got {text!r}, expected a positive number") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"got {text!r}, expected a finite positive number")
    return value
