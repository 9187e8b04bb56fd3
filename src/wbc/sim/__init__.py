"""The robot interface (`wbc.interface`, re-exported) and its MuJoCo simulation (`wbc.sim.mujoco_backend`).

Importing `wbc.sim` does not import MuJoCo: only ``wbc.sim.mujoco_backend`` does.
"""

from wbc.interface import RobotInterface, RobotState

__all__ = ["RobotInterface", "RobotState"]
