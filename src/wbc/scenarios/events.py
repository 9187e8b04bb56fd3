"""What happens to a run while it goes, whatever the scenario: a push at the torso, a weight
shift of the CoM reference (faults are injected by `wbc.sim.faults.FaultyRobot`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class Push:
    """A horizontal force at the torso CoM.

    force [N] ≥ 0; direction [deg]: 0 = forward, 90 = to the robot's left; at [s] after the
    scenario's start; duration [s] > 0.
    """

    force: float = 0.0
    direction: float = 0.0
    at: float = 2.0
    duration: float = 0.1

    def vector(self) -> np.ndarray:
        """World-frame force [N] (the robot faces +x)."""
        a = math.radians(self.direction)
        return np.array([self.force * math.cos(a), self.force * math.sin(a), 0.0])

    @property
    def impulse(self) -> float:
        """Impulse [N s]."""
        return self.force * self.duration


class WeightShift:
    """A CoM reference moved by ``shift`` [m] along the right-to-left sole line, in 1 s from
    ``at`` [s] (smoothstep), on top of ``base`` (another reference, or the fixed ``desired``)."""

    def __init__(self, base: Any, desired: np.ndarray, kin: Any, shift: float, at: float):
        self.base = base
        self.desired = np.array(desired, dtype=float)
        d = kin.sole_pose("left")[1] - kin.sole_pose("right")[1]
        d[2] = 0.0
        self.direction = d / np.linalg.norm(d)
        self.shift = float(shift)
        self.at = float(at)
        self._pos = np.zeros(3)
        self._vel = np.zeros(3)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if self.base is not None:
            pos, vel = self.base(t)
        else:
            pos, vel = self.desired, np.zeros(3)
        s = min(max(t - self.at, 0.0), 1.0)
        w, dw = s * s * (3.0 - 2.0 * s), (6.0 * s * (1.0 - s) if 0.0 < t - self.at < 1.0 else 0.0)
        np.add(pos, (self.shift * w) * self.direction, out=self._pos)
        np.add(vel, (self.shift * dw) * self.direction, out=self._vel)
        return self._pos, self._vel


def schedule(loop: Any) -> None:
    """The scenario's weight shift (on the CoM reference) and push (on the simulation)."""
    sc = loop.scenario
    if sc.weight_shift:
        com = loop.ctrl.task("com")
        com.reference = WeightShift(com.reference, com.desired, loop.ctrl.kin,
                                    sc.weight_shift, sc.weight_shift_at)
    push = sc.push
    if push.force > 0:
        loop.sim.push(push.vector(), start=loop.t_start + push.at, duration=push.duration)
