"""Robot models: URDF parsing (via Pinocchio), validation, the shipped thesis robots."""

from .floating import FloatingBaseRobot
from .registry import ERD_ARMS, ERD_FLOATING, SHIPPED
from .robot import Robot, load_robot
from .tree import BodyInertia, Frame, Joint, KinematicTree

__all__ = ["Robot", "FloatingBaseRobot", "load_robot", "SHIPPED", "ERD_ARMS", "ERD_FLOATING", "KinematicTree", "Joint", "BodyInertia", "Frame"]
