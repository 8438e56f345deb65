"""symctl: symbolic robot modelling and honest controller comparison."""

from . import errors
from .robots import Robot, load_robot

__version__ = "0.1.0"
__all__ = ["load_robot", "Robot", "errors", "__version__"]
