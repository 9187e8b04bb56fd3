"""The paper's three-task controller, ready to use."""

from __future__ import annotations

from wbc.controller.controller import WholeBodyController
from wbc.controller.zmp_regulation import make_regulator
from wbc.model.robot import RobotModel
from wbc.tasks import ComTask, JointLimitTask, RelativeFootPoseTask


def paper_stack(
    robot: RobotModel,
    *,
    zmp: str = "damping",
    dt: float = 0.001,
    reference_foot: str = "left",
    feet_gain: float = 1.0,
    com_gain: float = 1.0,
    beta: float = 1e-3,
    zmp_gains: dict[str, float] | None = None,
) -> WholeBodyController:
    """Feet relative pose ≻ CoM with ZMP regulation (``zmp`` mode) ≻ joint-limit avoidance."""
    regulator = make_regulator(zmp, dt=dt, **(zmp_gains or {}))
    tasks = [
        RelativeFootPoseTask(gain=feet_gain),
        ComTask(gain=com_gain, regulator=regulator),
        JointLimitTask(robot, beta=beta),
    ]
    return WholeBodyController(robot, tasks, dt=dt, reference_foot=reference_foot)
