"""The robot interface, re-exported where it used to live: it is `wbc.interface` (a layer
below both the controller and the simulator, so neither imports the other)."""

from wbc.interface import RobotInterface, RobotState

__all__ = ["RobotInterface", "RobotState"]
