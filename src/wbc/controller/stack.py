"""The paper's three-task controller, ready to use."""

from __future__ import annotations

from wbc.controller.controller import WholeBodyController
from wbc.controller.sag import SagCompensation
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
    sag_compensation: bool = False,
) -> WholeBodyController:
    """Feet relative pose ≻ CoM with ZMP regulation (``zmp`` mode) ≻ joint-limit avoidance.

    With ``sag_compensation`` (and the robot's ``servo_stiffness`` known) the static servo sag
    is added to ``q_ref`` (``wbc.controller.sag``). Off by default: in simulation it does not
    help yet (the FSRs measure no tangential force, which the splayed stance carries, and the
    waist rests on its joint stop), see the README's "Known limitations".
    """
    regulator = make_regulator(zmp, dt=dt, **(zmp_gains or {}))
    tasks = [
        RelativeFootPoseTask(gain=feet_gain),
        ComTask(gain=com_gain, regulator=regulator),
        JointLimitTask(robot, beta=beta),
    ]
    sag = None
    if sag_compensation and robot.servo_stiffness is not None:
        sag = SagCompensation(robot, robot.servo_stiffness)
    return WholeBodyController(
        robot, tasks, dt=dt, reference_foot=reference_foot, sag_compensation=sag
    )
