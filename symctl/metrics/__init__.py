"""Tracking metrics: MAE / MSE / RMSE (per joint, overall, thesis convention), task space,
overshoot, settling time, control energy, compute time."""

from .tracking import (control_energy, error_stats, overshoot, settling_time, step_metrics, task_space_positions,
                       tracking_metrics)

__all__ = ["error_stats", "tracking_metrics", "task_space_positions", "overshoot", "settling_time",
           "control_energy", "step_metrics"]
