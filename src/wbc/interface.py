"""The robot interface the controller talks to: a simulated robot and a real one look the same.

The controller reads a `RobotState`, computes joint position references and sends them with
`RobotInterface.command`, then calls `RobotInterface.step` to wait for the next control period.
It never imports a simulator: only ``wbc.sim.mujoco_backend`` imports MuJoCo.

What a real HOAP-3 driver must provide to implement `RobotInterface`:

- **Timing**: `step` blocks until the next 1 kHz frame of the robot's real-time loop
  (``dt = 0.001`` s); a missed frame should be counted or raised, never silently absorbed.
- **Encoders**: `RobotState.q`, the 28 joint angles [rad] in ``robot.joint_names`` order, from
  the motor encoders (209 pulses per degree on the DC joints) converted with each joint's sign and
  zero offset; `RobotState.dq` [rad/s] a velocity estimate (e.g. a filtered finite difference of
  the encoders), finite everywhere.
- **Foot force sensors**: `RobotState.forces[side]`, the 4 normal forces of each sole [N]
  (calibrated from the sensor counts, zero-offset while the foot is in the air), in the order
  of ``robot.feet[side].sensor_frames`` (ch0 right-front, ch1 left-front, ch2 right-back,
  ch3 left-back).
- **IMU**: `RobotState.gyro` [rad/s] and `RobotState.accel` [m/s²] (specific force: +g upward
  at rest) in the IMU frame (x forward, y left, z up when the torso stands upright).
- **Position command**: `command` sends one joint position reference per joint [rad] to the
  joint servos; references outside the joint range are clipped to it, not rejected.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["RobotInterface", "RobotState"]


@dataclass
class RobotState:
    """One reading of the robot's sensors.

    ``t`` [s]; ``q`` (n,) [rad] encoder angles and ``dq`` (n,) [rad/s] their rates, in
    ``joint_names`` order; ``forces`` side → (4,) normal forces [N] in the order of
    ``robot.feet[side].sensor_frames``; ``gyro`` (3,) [rad/s] and ``accel`` (3,) [m/s²] in
    the IMU frame.
    """

    t: float
    q: np.ndarray
    dq: np.ndarray
    forces: dict[str, np.ndarray] = field(default_factory=dict)
    gyro: np.ndarray = field(default_factory=lambda: np.zeros(3))
    accel: np.ndarray = field(default_factory=lambda: np.zeros(3))


@runtime_checkable
class RobotInterface(Protocol):
    """What the controller needs from a robot, simulated or real (see the module docstring)."""

    @property
    def dt(self) -> float:
        """Control period [s]."""
        ...

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, the order of every joint vector."""
        ...

    def read(self) -> RobotState:
        """The latest sensor readings (the same until the next `step`).

        The returned state and its arrays belong to the caller, who may keep or modify them
        (`wbc.sim.faults.FaultyRobot` alters them in place): a driver refilling buffers hands
        out copies, as ``MujocoRobot`` does.
        """
        ...

    def command(self, q_ref: np.ndarray) -> None:
        """Send joint position references [rad], shape (n,), applied from the next `step`."""
        ...

    def step(self) -> None:
        """Advance one control period (simulation: integrate; real robot: wait for the frame)."""
        ...
