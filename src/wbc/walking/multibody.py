"""The multibody ZMP of a planned walk: the second stage of Kajita et al. (2003)'s preview control.

The cart-table plan ignores the legs' and the trunk's own dynamics: a swinging leg moves the
ZMP of the real robot away from the cart-table's. `multibody_zmp` runs the whole-body inverse
kinematics along the plan on a coarse grid (first level: both soles on their planned poses and
the CoM's horizontal position on its plan; second, damped, in what is left: the base turned
with the walk's heading and the CoM at the initial height; the other joints held, the legs'
inside their limits), differentiates the configurations and computes the ZMP of the contact
wrench the motion needs from Pinocchio's centroidal dynamics (``dh_G / dt``). `WalkPattern`
then passes its error against the reference through the same preview controller and adds the
resulting CoM correction to the plan (Kajita 2003, section 3.3).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from wbc.exceptions import WalkingError
from wbc.model.robot import RobotModel

__all__ = ["multibody_zmp"]

#: [s] the inverse kinematics' grid (interpolated onto the plan's): the legs move at a few Hz
IK_PERIOD = 0.01
#: [rad] the leg joints stay this far inside their limits (a knee this much bent at least)
LIMIT_MARGIN = 0.02
#: damping of the second level's least squares: bounded steps where the legs do not reach
IK_DAMPING = 1e-2
#: [m, rad] the soles' and the CoM's largest miss that the ZMP is still computed from (an ankle
#: roll at its limit in a wide sideways step misses by a few mrad)
IK_TOLERANCE = 0.01
#: Newton iterations per grid point at most (each starts from the last point's solution)
IK_ITERATIONS = 20


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _chain_columns(model: pin.Model, frame: int) -> list[int]:
    """Velocity columns of the actuated joints from the base to ``frame``."""
    cols = []
    for j in model.supports[model.frames[frame].parentJoint][2:]:  # skip universe and base
        cols.extend(range(model.joints[j].idx_v, model.joints[j].idx_v + model.joints[j].nv))
    return cols


def multibody_zmp(robot: RobotModel, q: np.ndarray, t: np.ndarray, com: np.ndarray,
                  feet: dict[str, tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """The ZMP (N, 2) [m] of the whole-body motion that realises a plan on the grid ``t`` (N,).

    ``q`` (n,): the joints at the start (the legs move, the others are held); ``com`` (N, 2):
    the planned CoM (its height stays the start's); ``feet``: side -> (sole-centre positions
    (N, 3), yaws (N,)) in the plan's frame, the floor at z = 0. Raises WalkingError if the
    inverse kinematics does not reach the plan.
    """
    model = robot.model
    data = model.createData()
    frames = {side: model.getFrameId(robot.feet[side].sole_frame) for side in ("left", "right")}
    x = robot.full_configuration(robot.check_q(q))
    pin.framesForwardKinematics(model, data, x)
    # place the base so that the left sole lies flat on its planned pose
    pos, yaw = feet["left"]
    target = pin.SE3(_rz(float(yaw[0])), np.array([pos[0, 0], pos[0, 1], 0.0]))
    base = target * data.oMf[frames["left"]].inverse()
    x[:3] = base.translation
    x[3:7] = pin.Quaternion(base.rotation).coeffs()
    heading0 = 0.5 * (float(feet["left"][1][0]) + float(feet["right"][1][0]))
    R_base = _rz(-heading0) @ base.rotation
    c_z = float(pin.centerOfMass(model, data, x)[2])
    cols = list(range(6)) + _chain_columns(model, frames["left"]) + _chain_columns(model, frames["right"])
    legs = np.array([model.joints[j].idx_q for j in range(model.njoints)
                     if model.joints[j].idx_v in cols[6:]])
    low = robot.lower[legs - 7] + LIMIT_MARGIN
    high = robot.upper[legs - 7] - LIMIT_MARGIN
    dt = float(t[1] - t[0]) if t.shape[0] > 1 else IK_PERIOD
    step = max(1, round(IK_PERIOD / dt))
    grid = np.unique(np.append(np.arange(0, t.shape[0], step), t.shape[0] - 1))
    configs = np.empty((grid.shape[0], model.nq))
    J = np.zeros((18, model.nv))
    J[15:18, 3:6] = np.eye(3)
    e = np.zeros(18)
    dx = np.zeros(model.nv)
    for k, i in enumerate(grid):
        goals = [pin.SE3(_rz(float(feet[s][1][i])), np.asarray(feet[s][0][i], float))
                 for s in ("left", "right")]
        heading = 0.5 * (float(feet["left"][1][i]) + float(feet["right"][1][i]))
        R_goal = _rz(heading) @ R_base
        c_goal = np.array([com[i, 0], com[i, 1], c_z])
        for it in range(IK_ITERATIONS):
            pin.computeJointJacobians(model, data, x)
            pin.updateFramePlacements(model, data)
            for row, side in ((0, "left"), (6, "right")):
                f = frames[side]
                e[row:row + 6] = pin.log6(data.oMf[f].actInv(goals[row // 6])).vector
                J[row:row + 6] = pin.getFrameJacobian(model, data, f, pin.LOCAL)
            e[12:15] = c_goal - pin.centerOfMass(model, data, x, False)
            J[12:15] = pin.jacobianCenterOfMass(model, data, x, False)
            e[15:18] = pin.log3(data.oMi[1].rotation.T @ R_goal)
            second = it < IK_ITERATIONS // 2  # then the first level alone
            if np.max(np.abs(e[:14])) < 1e-7 and (np.max(np.abs(e[14:])) < 1e-7 or not second):
                break
            dx[cols] = _two_levels(J[:, cols], e, second)
            x = pin.integrate(model, x, dx)
            x[legs] = np.clip(x[legs], low, high)
        if not np.max(np.abs(e[:14])) < IK_TOLERANCE:
            raise WalkingError(f"the plan's whole-body motion is out of the legs' reach at "
                               f"t = {t[i]:.3f} s (inverse-kinematics error {np.max(np.abs(e)):.2g})")
        configs[k] = x
    zmp = _centroidal_zmp(model, data, configs, t[grid], robot.total_mass)
    return np.stack([np.interp(t, t[grid], zmp[:, a]) for a in range(2)], axis=1)


def _two_levels(J: np.ndarray, e: np.ndarray, second: bool) -> np.ndarray:
    """The step that meets the soles and the CoM's horizontal position (the first 14 rows) and,
    with ``second``, in the motion they leave, the base's orientation and the CoM's height (the
    last 4, damped: as far as the legs reach), the priorities of the controller's stack."""
    J1, J2 = J[:14], J[14:]
    J1_pinv = np.linalg.pinv(J1, rcond=1e-8)
    step = J1_pinv @ e[:14]
    if not second:
        return step
    J2n = J2 @ (np.eye(J.shape[1]) - J1_pinv @ J1)
    rest = e[14:] - J2 @ step
    return step + J2n.T @ np.linalg.solve(J2n @ J2n.T + IK_DAMPING**2 * np.eye(4), rest)


def _centroidal_zmp(model: pin.Model, data: pin.Data, configs: np.ndarray, t: np.ndarray,
                    mass: float, g: float = 9.81) -> np.ndarray:
    """ZMP on the floor z = 0 of the configurations ``configs`` (K, nq) at times ``t`` (K,):
    velocities and accelerations by finite differences (at rest at both ends)."""
    n = configs.shape[0]
    v = np.zeros((n, model.nv))
    a = np.zeros((n, model.nv))
    for k in range(1, n - 1):
        back = pin.difference(model, configs[k - 1], configs[k]) / (t[k] - t[k - 1])
        ahead = pin.difference(model, configs[k], configs[k + 1]) / (t[k + 1] - t[k])
        v[k] = 0.5 * (back + ahead)
        a[k] = (ahead - back) / (0.5 * (t[k + 1] - t[k - 1]))
    out = np.empty((n, 2))
    for k in range(n):
        pin.computeCentroidalMomentumTimeVariation(model, data, configs[k], v[k], a[k])
        f = data.dhg.linear + np.array([0.0, 0.0, mass * g])
        moment = data.dhg.angular
        c = data.com[0]
        out[k, 0] = c[0] - (c[2] * f[0] + moment[1]) / f[2]
        out[k, 1] = c[1] - (c[2] * f[1] - moment[0]) / f[2]
    return out
