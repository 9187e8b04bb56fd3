"""Robot models and their kinematics in the reference-foot frame."""

from wbc.model.kinematics import Kinematics
from wbc.model.robot import SIDES, Foot, RobotModel, load_robot, robot_from_config

__all__ = ["SIDES", "Foot", "Kinematics", "RobotModel", "load_robot", "robot_from_config"]
