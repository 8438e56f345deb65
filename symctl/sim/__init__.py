"""Batch closed-loop simulation: plant, scenarios, results."""

from .plant import Plant
from .result import SimResult
from .scenario import (InputDisturbance, InputLimit, MeasurementNoise, OutputDisturbance, ParameterUncertainty,
                       PayloadChange, Scenario)
from .simulate import simulate

__all__ = ["Plant", "SimResult", "Scenario", "PayloadChange", "ParameterUncertainty", "InputDisturbance",
           "InputLimit", "OutputDisturbance", "MeasurementNoise", "simulate"]
