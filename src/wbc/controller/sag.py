"""Servo-sag compensation: the static joint torques over the servo stiffness.

A position servo of stiffness ``k`` holds its joint ``τ/k`` short of the reference under a
load torque ``τ``. The controller's ``q_ref = q + Δq`` acts on the measured ``q``, so that sag
would stay as a steady error of every task. Statically the joint torques are those of gravity
minus those of the measured contact forces,

    τ = g(q) − Σ_i J_iᵀ (f_i n)

with ``f_i`` the force-sensor readings (normal to the soles, ``n`` the sole normal) and
``J_i`` the linear Jacobians of the sensor points; gravity points along −z of the reference
sole (the reference foot is flat on the floor). Adding ``τ/k`` to ``q_ref`` cancels the sag.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from wbc.exceptions import InvalidGain
from wbc.model.kinematics import Kinematics
from wbc.model.robot import SIDES, RobotModel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class SagCompensation:
    """``offset(kin, forces)``: the joint offsets ``τ/k`` [rad] that cancel the servo sag.

    ``stiffness`` (n,) [N m/rad] > 0: the joint servos' proportional gains (the robot
    config's ``servo_stiffness``); ``max_offset`` [rad] bounds each offset.
    """

    def __init__(self, robot: RobotModel, stiffness: np.ndarray, max_offset: float = 0.1):
        k = np.asarray(stiffness, dtype=float)
        if k.shape != (robot.n,) or not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise InvalidGain(f"servo stiffness must be {robot.n} values > 0 [N m/rad], got {k}")
        self.robot = robot
        self.inv_stiffness = 1.0 / k
        self.max_offset = float(max_offset)
        self.model = robot.model.copy()
        self.data = self.model.createData()
        self._sensor_ids = {
            side: [robot.frame_id(f) for f in robot.feet[side].sensor_frames] for side in SIDES
        }
        self._sole_ids = {side: robot.frame_id(robot.feet[side].sole_frame) for side in SIDES}
        self.torque = np.zeros(robot.n)
        self.offset = np.zeros(robot.n)

    def update(self, kin: Kinematics, forces: Mapping[str, np.ndarray] | None) -> np.ndarray:
        """Offsets (n,) [rad] for the posture of ``kin`` (already updated) and the forces."""
        data = kin.data
        R_ref = data.oMf[self._sole_ids[kin.reference_foot]].rotation
        self.model.gravity.linear = -9.81 * R_ref[:, 2]
        tau = pin.computeGeneralizedGravity(self.model, self.data, kin.q_full)[6:].copy()
        if forces is not None:
            for side in SIDES:
                f = np.asarray(forces[side], dtype=float)
                if f.shape != (len(self._sensor_ids[side]),) or not np.all(np.isfinite(f)):
                    continue
                normal = data.oMf[self._sole_ids[side]].rotation[:, 2]
                for fid, fi in zip(self._sensor_ids[side], f, strict=True):
                    if fi > 0:
                        J = pin.getFrameJacobian(kin.model, data, fid, _LWA)
                        tau -= fi * (normal @ J[:3, 6:])
        self.torque[:] = tau
        np.multiply(tau, self.inv_stiffness, out=self.offset)
        np.clip(self.offset, -self.max_offset, self.max_offset, out=self.offset)
        return self.offset
