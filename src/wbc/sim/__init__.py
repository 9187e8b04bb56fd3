"""The robot interface (`wbc.sim.interface`) and its MuJoCo simulation (`wbc.sim.mujoco_backend`).

Importing `wbc.sim` does not import MuJoCo: only ``wbc.sim.mujoco_backend`` does.
"""

from wbc.sim.interface import RobotInterface, RobotState

__all__ = ["RobotInterface", "RobotState"]
