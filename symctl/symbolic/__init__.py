"""Featherstone algorithms (RNEA, CRBA, ABA, kinematics) on CasADi SX."""

from .aba import aba
from .crba import crba
from .functions import RobotFunctions, christoffel_coriolis
from .kinematics import frame_jacobian, frame_pose
from .rnea import rnea

__all__ = ["aba", "crba", "rnea", "frame_pose", "frame_jacobian", "christoffel_coriolis", "RobotFunctions"]
