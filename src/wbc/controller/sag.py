"""Servo-sag compensation: the static joint torques over the servo stiffness.

A position servo of stiffness ``k`` holds its joint ``τ/k`` short of the reference under a
load torque ``τ``. The controller's ``q_ref = q + Δq`` acts on the measured ``q``, so that sag
would stay as a steady error of every task (a few mm of CoM and, through the closed chain of
the feet, a relative-foot error that the floor's compliance lets grow). Statically the joint
torques are those of gravity minus those of the contact forces,

    τ = g(q) − Σ_feet J_footᵀ w_foot

with gravity along −z of the reference sole (the reference foot is flat on the floor). Adding
``τ/k`` to ``q_ref`` cancels the sag. Two sources of contact wrenches ``w_foot``:

- ``forces="model"`` (default): a statically consistent distribution computed from the
  kinematics alone. The weight ``m g`` is shared between the feet and placed so that the
  centre of pressure is under the CoM: the CoM's ground projection ``c`` is split along the
  segment between the sole centres (``α`` on the left, ``1 − α`` on the right, the closest
  point of the segment), and the remainder ``δ = c − (α p_L + (1 − α) p_R)`` shifts both
  feet's centres of pressure equally. No tangential force, no yaw moment: the distribution
  with no internal force. Because the servo then delivers exactly these torques, the robot
  settles at the commanded posture *with* these contact forces, whatever the tangential
  forces were before (statically the internal forces of a closed chain are set by how the
  command pre-stresses it). The measured forces are not used, so this adds no force
  feedback loop.
  In single support (``support``, set by `WholeBodyController.set_support`) the stance foot
  carries the whole weight and the lifted one nothing.
- ``forces="measured"``: the sole sensors' normal forces at their points. The sensors measure
  no tangential force, which the splayed stance carries (≈ 2 N per foot sideways in the
  HOAP-3 stance), and feeding measured forces into the command is a positive force feedback
  (more load on the toes → more ankle torque → more load on the toes): in simulation it made
  things worse (docs/experiments.md).

The model distribution also has a compiled path (``wbc.controller.compiled.sag_model``, taken when the
kinematics are compiled, ``kin.jit``): the same torques in one call, straight from the joint and
CoM Jacobians of the kinematics' own update, with no Pinocchio call of its own, because the
generalized gravity of a floating base is ``g(q) = −M J_comᵀ g`` and a sole's
LOCAL_WORLD_ALIGNED Jacobian column is ``[v + ω × p; ω]`` of the joint's world column
``[v; ω]``. It agrees with the NumPy path (``computeGeneralizedGravity`` and
``getFrameJacobian``) to rounding.

A joint held by its mechanical stop (HOAP-3's waist rests on its lower stop at 0 in the
stance) gets a compensation that lifts it off the stop to the commanded angle: the joint is
then servo-held again.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from wbc.controller import compiled as controller_kernels
from wbc.exceptions import InvalidGain
from wbc.model.kinematics import Kinematics, support_mask
from wbc.model.robot import SIDES, RobotModel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
FORCE_SOURCES = ("model", "measured")
#: [s] the model distribution goes over to (or back from) single support in this long
SUPPORT_RAMP = 0.05


class SagCompensation:
    """``update(kin, forces)``: the joint offsets ``τ/k`` [rad] that cancel the servo sag.

    ``stiffness`` (n,) [N m/rad] > 0: the joint servos' proportional gains (the robot
    config's ``servo_stiffness``); ``max_offset`` [rad] bounds each offset; ``forces``:
    ``"model"`` (weight distributed from the kinematics, the default) or ``"measured"`` (the
    sole sensors' normal forces), see the module docstring. ``joints``: the joints that get
    an offset (default all; e.g. only the legs); ``dt`` [s]: the control period (one update
    per tick).
    """

    def __init__(
        self,
        robot: RobotModel,
        stiffness: np.ndarray,
        max_offset: float = 0.1,
        forces: str = "model",
        joints: tuple[str, ...] | None = None,
        dt: float = 0.001,
    ):
        k = np.asarray(stiffness, dtype=float)
        if k.shape != (robot.n,) or not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise InvalidGain(f"servo stiffness must be {robot.n} values > 0 [N m/rad], got {k}")
        if forces not in FORCE_SOURCES:
            raise InvalidGain(
                f"sag compensation forces must be one of {', '.join(FORCE_SOURCES)}, got {forces!r}"
            )
        max_offset = float(max_offset)
        if not np.isfinite(max_offset) or max_offset < 0:
            raise InvalidGain(f"sag compensation max_offset must be >= 0 [rad], got {max_offset}")
        self.robot = robot
        self.forces = forces
        self.stiffness = k.copy()
        self.inv_stiffness = 1.0 / k
        if joints is not None:
            mask = np.zeros(robot.n)
            mask[[robot.joint_index(j) for j in joints]] = 1.0
            self.inv_stiffness = self.inv_stiffness * mask
        self.max_offset = max_offset
        self.model = robot.model.copy()
        self.data = self.model.createData()
        self.mass = float(pin.computeTotalMass(self.model))
        self.weight = self.mass * 9.81
        self._sensor_ids = {
            side: [robot.frame_id(f) for f in robot.feet[side].sensor_frames] for side in SIDES
        }
        self._sole_ids = {side: robot.frame_id(robot.feet[side].sole_frame) for side in SIDES}
        self.torque = np.zeros(robot.n)
        self.offset = np.zeros(robot.n)
        #: the model distribution of the last update: left share α and CoP shift δ (world, m)
        self.alpha = 0.5
        self.cop_shift = np.zeros(3)
        self._unit = np.zeros(6)
        self._masks = np.stack([support_mask(robot, self._sole_ids[side]) for side in SIDES])
        #: None: the weight shared from the CoM position; ``"left"``/``"right"``: single
        #: support, that foot carries it all and the lifted one nothing
        #: (`WholeBodyController.set_support`), reached over `SUPPORT_RAMP`
        self.support: str | None = None
        self._fixed = (0.5, 0.0)  # the single-support share and its blend weight
        #: [m/s²] the planned CoM acceleration, reference sole frame (zeros: static)
        self.com_acceleration = np.zeros(3)
        self._accel_force = np.zeros(3)  # m a in Pinocchio's world axes
        self._dt = float(dt)  # [s] the control period: one update per tick
        self._views_key: tuple[int, str] | None = None
        self._views: tuple[np.ndarray, ...] = ()

    def _compiled_views(self, kin: Kinematics) -> tuple[np.ndarray, ...]:
        """Views into the kinematics' Pinocchio data (stable: Data never reallocates): the joint
        and CoM Jacobians, the CoM, the reference sole's rotation and both soles' origins."""
        key = (id(kin.data), kin.reference_foot)
        if key != self._views_key:
            data = kin.data
            oMf = data.oMf
            self._views = (
                data.J, data.Jcom, data.com[0], oMf[self._sole_ids[kin.reference_foot]].rotation,
                oMf[self._sole_ids["left"]].translation, oMf[self._sole_ids["right"]].translation,
            )
            self._views_key = key
        return self._views

    def compiled_args(self, kin: Kinematics) -> tuple | None:
        """The arguments of ``controller_kernels.sag_model`` for ``kin`` (already updated) when `update`
        takes that compiled call (compiled kinematics, ``forces="model"``), else None: for a
        caller that fuses it with its own kernel (`WholeBodyController`), which then sets
        ``alpha`` to what the kernel returns."""
        if not (kin.jit and self.forces == "model"):
            return None
        views = self._compiled_views(kin)
        np.dot(views[3], self.com_acceleration, out=self._accel_force)
        self._accel_force *= self.mass
        return (*views, self._masks, self.weight, self.inv_stiffness, self.max_offset,
                self.torque, self.offset, self.cop_shift, *self._blend(), self._accel_force)

    def reset(self) -> None:
        """Forget the last offset and the single support's blend."""
        self.offset[:] = 0.0
        self.torque[:] = 0.0
        self._fixed = (0.5, 0.0)

    def foot_wrenches(self, kin: Kinematics, torque: np.ndarray) -> dict[str, np.ndarray]:
        """The sole wrenches ``[f; m]`` (world axes, at each sole origin) that, with gravity,
        give the joint torques ``torque`` (n,) on each leg's joints (least squares per leg).

        Each leg's joints carry only gravity and their own foot's wrench, so the six torques
        of a leg determine its foot's wrench, tangential force and yaw moment included: what
        the sole sensors cannot measure."""
        g = self.gravity_torque(kin)
        out = {}
        for side in SIDES:
            J = pin.getFrameJacobian(kin.model, kin.data, self._sole_ids[side], _LWA)[:, 6:]
            cols = np.flatnonzero(np.abs(J).sum(axis=0) > 1e-12)
            out[side] = np.linalg.lstsq(J[:, cols].T, g[cols] - torque[cols], rcond=None)[0]
        return out

    def _force(self, R_ref: np.ndarray) -> np.ndarray:
        """The contact force the model distributes [N] (Pinocchio's world axes): the weight
        along the reference sole's up, plus ``m a`` of the planned CoM acceleration."""
        return self.weight * R_ref[:, 2] + self.mass * (R_ref @ self.com_acceleration)

    def gravity_torque(self, kin: Kinematics) -> np.ndarray:
        """``g(q)`` (n,) [N m] for the posture of ``kin``: gravity along −z of the reference
        sole, less the planned CoM acceleration (a uniform acceleration is a change of gravity)."""
        R_ref = kin.data.oMf[self._sole_ids[kin.reference_foot]].rotation
        self.model.gravity.linear = -self._force(R_ref) / self.mass
        return pin.computeGeneralizedGravity(self.model, self.data, kin.q_full)[6:]

    def update(self, kin: Kinematics, forces: Mapping[str, np.ndarray] | None) -> np.ndarray:
        """Offsets (n,) [rad] for the posture of ``kin`` (already updated) and the forces.

        Returns an internal buffer, overwritten by the next update."""
        if kin.jit and self.forces == "model":  # the same arithmetic in one compiled call
            J, Jcom, com, R_ref, p_l, p_r = self._compiled_views(kin)
            np.dot(R_ref, self.com_acceleration, out=self._accel_force)
            self._accel_force *= self.mass
            self.alpha = controller_kernels.sag_model(
                J, Jcom, com, R_ref, p_l, p_r, self._masks, self.weight, self.inv_stiffness,
                self.max_offset, self.torque, self.offset, self.cop_shift, *self._blend(),
                self._accel_force,
            )
            return self.offset
        tau = self.torque
        tau[:] = self.gravity_torque(kin)
        if self.forces == "model":
            self._subtract_model_contacts(kin, tau)
        elif forces is not None:
            self._subtract_measured_contacts(kin, forces, tau)
        np.multiply(tau, self.inv_stiffness, out=self.offset)
        np.clip(self.offset, -self.max_offset, self.max_offset, out=self.offset)
        return self.offset

    def _blend(self) -> tuple[float, float]:
        """(the single-support left share, its weight): the weight moves toward 1 in single
        support, toward 0 in double support, by ``dt / SUPPORT_RAMP`` per update, so that the
        offsets change smoothly when a foot lifts off or lands."""
        share, weight = self._fixed
        step = self._dt / SUPPORT_RAMP
        if self.support is None:
            weight = max(0.0, weight - step)
        else:
            share = 1.0 if self.support == "left" else 0.0
            weight = min(1.0, weight + step)
        self._fixed = (share, weight)
        return self._fixed

    def _model_wrenches(self, kin: Kinematics) -> dict[str, np.ndarray]:
        """The model distribution's sole wrenches ``[f; m]`` (world axes, at the soles)."""
        data = kin.data
        R_ref = data.oMf[self._sole_ids[kin.reference_foot]].rotation
        up = R_ref[:, 2]
        F = self._force(R_ref)
        p_l = data.oMf[self._sole_ids["left"]].translation
        p_r = data.oMf[self._sole_ids["right"]].translation
        c = data.com[0] - (float((data.com[0] - p_r) @ up) / float(F @ up)) * F  # the CoP
        d = p_l - p_r
        d -= (d @ up) * up
        dd = float(d @ d)
        alpha = 0.5 if dd < 1e-12 else min(max(float((c - p_r) @ d) / dd, 0.0), 1.0)
        share, weight = self._blend()
        alpha += weight * (share - alpha)
        shift = c - alpha * p_l - (1.0 - alpha) * p_r
        shift -= (shift @ up) * up
        self.alpha = alpha
        self.cop_shift[:] = shift
        unit = self._unit
        unit[:3] = F
        f = unit[:3]  # the whole contact force and its moment about the shifted CoP
        unit[3] = shift[1] * f[2] - shift[2] * f[1]
        unit[4] = shift[2] * f[0] - shift[0] * f[2]
        unit[5] = shift[0] * f[1] - shift[1] * f[0]
        return {"left": alpha * unit, "right": (1.0 - alpha) * unit}

    def _subtract_model_contacts(self, kin: Kinematics, tau: np.ndarray) -> None:
        data = kin.data
        for side, w in self._model_wrenches(kin).items():
            J = pin.getFrameJacobian(kin.model, data, self._sole_ids[side], _LWA)
            tau -= w @ J[:, 6:]

    def _subtract_measured_contacts(
        self, kin: Kinematics, forces: Mapping[str, np.ndarray], tau: np.ndarray
    ) -> None:
        data = kin.data
        for side in SIDES:
            f = np.asarray(forces[side], dtype=float)
            if f.shape != (len(self._sensor_ids[side]),) or not np.all(np.isfinite(f)):
                continue
            normal = data.oMf[self._sole_ids[side]].rotation[:, 2]
            for fid, fi in zip(self._sensor_ids[side], f, strict=True):
                if fi > 0:
                    J = pin.getFrameJacobian(kin.model, data, fid, _LWA)
                    tau -= fi * (normal @ J[:3, 6:])
