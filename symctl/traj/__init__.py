"""References: joint-space profiles, task-space paths and inverse kinematics."""

from .ik import IKError, NumericalIK, mico_ik, scara_ik, task_to_joint
from .joint import (cubic_coefficients, multi_step, point_to_point, polynomial, quintic_coefficients, sinusoid,
                    time_grid)
from .reference import Reference
from .task import TaskPath, circle, spiral_to_circle, square, time_law
from .trapezoidal import segment_time, trapezoidal

__all__ = ["Reference", "TaskPath", "multi_step", "sinusoid", "point_to_point", "cubic_coefficients",
           "quintic_coefficients", "polynomial", "time_grid", "circle", "spiral_to_circle", "square", "time_law",
           "scara_ik", "mico_ik", "NumericalIK", "task_to_joint", "IKError", "trapezoidal", "segment_time"]
