"""Task 2 of the paper: the centre of mass (3-D), with ZMP regulation injected on x and y."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from wbc.model.kinematics import Kinematics
from wbc.tasks.task import Task, TickContext, check_vector

if TYPE_CHECKING:
    from wbc.controller.zmp_regulation import ZmpRegulator

#: A CoM reference: ``t [s] -> (position (3,) [m], velocity (3,) [m/s])``, reference sole frame.
ComReference = Callable[[float], tuple[np.ndarray, np.ndarray]]


class ComTask(Task):
    """``ε_CoM&ZMP = CoM_d − CoM + [injection_x, injection_y, 0]`` in the reference sole frame.

    The injection comes from a ZMP regulator (``wbc.controller.zmp_regulation``) fed by the
    foot force sensors; ``regulator=None`` is the plain CoM task. ``error`` holds the pure
    CoM error ``CoM_d − CoM`` (what a user wants to see), ``injection`` the regulator's part.
    """

    unit = "m"

    def __init__(
        self,
        gain: float | np.ndarray = 1.0,
        regulator: ZmpRegulator | None = None,
        name: str = "com",
    ):
        super().__init__(name, 3, gain)
        self.regulator = regulator
        self.desired: np.ndarray | None = None
        self.velocity = np.zeros(3)
        self.reference: ComReference | None = None
        self.injection = np.zeros(3)

    def set_target(self, position: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """A fixed CoM target [m] (and its velocity [m/s]) in the reference sole frame."""
        self.desired = check_vector(position, (3,), "CoM reference").copy()
        self.velocity = (
            np.zeros(3) if velocity is None
            else check_vector(velocity, (3,), "CoM velocity reference").copy()
        )

    def reset(self, kin: Kinematics) -> None:
        if self.desired is None:
            self.set_target(kin.com())
        if self.regulator is not None:
            self.regulator.reset()

    def compute(self, kin: Kinematics, ctx: TickContext) -> tuple[np.ndarray, np.ndarray]:
        if self.reference is not None:
            pos, vel = self.reference(ctx.t)
            self.set_target(pos, vel)
        elif self.desired is None:
            self.reset(kin)
        com = kin.com()
        np.subtract(self.desired, com, out=self.error)
        if self.regulator is not None:
            self.injection[:2] = self.regulator.update(ctx.zmp, com, ctx.dt)
        np.multiply(self.gain, self.error + self.injection, out=self._e)
        self._e += self.velocity * ctx.dt
        return kin.com_jacobian(), self._e
