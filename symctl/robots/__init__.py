"""Robot models: URDF parsing (via Pinocchio), validation, the shipped thesis robots."""

from .registry import ERD_ARMS, SHIPPED
from .robot import Robot, load_robot
from .tree import BodyInertia, Frame, Joint, KinematicTree

__all__ = ["Robot", "load_robot", "SHIPPED", "ERD_ARMS", "KinematicTree", "Joint", "BodyInertia", "Frame"]
