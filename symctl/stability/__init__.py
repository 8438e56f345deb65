"""Stability-condition checker: Lemma 1 (terminal-constraint NNMPC), Lemma 2 (ESO), sampled PID loops."""

from .checks import (ESOReport, Verdict, check_b0_mismatch, check_eso, check_terminal_constraint, eso_error_matrix,
                     required_ns)
from .routh import is_hurwitz_routh, routh_first_column
from .sampled_pid import (SampledLoopReport, check_sampled_ctc, check_sampled_pid, linearize_at,
                          max_stable_ts, zoh)

__all__ = ["required_ns", "check_terminal_constraint", "check_eso", "check_b0_mismatch", "eso_error_matrix",
           "ESOReport", "Verdict", "routh_first_column", "is_hurwitz_routh", "check_sampled_pid", "check_sampled_ctc", "max_stable_ts",
           "SampledLoopReport",
           "linearize_at", "zoh"]
