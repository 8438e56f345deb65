"""Stability-condition checker: Lemma 1 (terminal-constraint NNMPC) and Lemma 2 (ESO)."""

from .checks import (ESOReport, Verdict, check_b0_mismatch, check_eso, check_terminal_constraint, eso_error_matrix,
                     required_ns)
from .routh import is_hurwitz_routh, routh_first_column

__all__ = ["required_ns", "check_terminal_constraint", "check_eso", "check_b0_mismatch", "eso_error_matrix",
           "ESOReport", "Verdict", "routh_first_column", "is_hurwitz_routh"]
