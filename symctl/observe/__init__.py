"""Observers: linear / nonlinear extended state observers, Kalman disturbance observer."""

from .eso import LinearESO, NonlinearESO, fal
from .kalman import KalmanDisturbanceObserver

__all__ = ["LinearESO", "NonlinearESO", "fal", "KalmanDisturbanceObserver"]
