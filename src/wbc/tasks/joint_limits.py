"""Task 3 of the paper: joint-limit avoidance, filling the remaining null space."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wbc.model.kinematics import Kinematics
from wbc.model.robot import RobotModel
from wbc.tasks import compiled
from wbc.tasks.task import Task, TickContext, check_gain


class JointLimitTask(Task):
    """``ε_Joints = −β ∇U`` with ``U(q) = Σ ((q_i − q_med,i)/(q_max,i − q_min,i))²``.

    The minus sign makes the step attract toward the comfort posture ``q_med`` (the paper
    writes ``β·∇U``; its own goal, moving away from the limits, needs ``−β ∇U``). The task's
    Jacobian is the identity (``None`` for the solver), so it must be the last of the stack.
    ``joints`` default to the robot's configured set (HOAP-3: the paper's 22 leg and arm joints).
    """

    unit = "rad"

    def __init__(
        self,
        robot: RobotModel,
        beta: float = 1e-3,
        joints: Sequence[str] | None = None,
        name: str = "joint_limits",
    ):
        super().__init__(name, robot.n, 1.0)
        names = robot.joint_limit_task_joints if joints is None else tuple(joints)
        self.joints = tuple(names)
        idx = np.array([robot.joint_index(j) for j in names], dtype=int)
        self.mask = np.zeros(robot.n)
        self.mask[idx] = 1.0
        span = robot.upper - robot.lower
        span = np.where(span > 0, span, 1.0)
        self.q_med = 0.5 * (robot.upper + robot.lower)
        self._scale = 2.0 * self.mask / span**2
        self.beta = beta

    @property
    def beta(self) -> float:
        """Step size β of the gradient descent [rad² per tick]."""
        return self._beta

    @beta.setter
    def beta(self, value: float) -> None:
        self._beta = float(check_gain(value, 1, f"beta of task {self.name!r}")[0])

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """``∇U(q)`` over the task's joints (zero on the others) [1/rad]."""
        return self._scale * (q - self.q_med)

    def potential(self, q: np.ndarray) -> float:
        """``U(q)`` over the task's joints."""
        return float(np.sum(self._scale * 0.5 * (q - self.q_med) ** 2))

    def jacobian(self, kin: Kinematics) -> None:
        return None

    def compute(self, kin: Kinematics, ctx: TickContext) -> tuple[None, np.ndarray]:
        if kin.jit:  # the same arithmetic in one compiled call
            compiled.joint_limit_error(kin.q, self.q_med, -self._beta, self._scale, self.error)
            return None, self.error
        np.subtract(kin.q, self.q_med, out=self.error)
        self.error *= -self._beta * self._scale
        return None, self.error
