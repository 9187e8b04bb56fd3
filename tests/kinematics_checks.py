"""Shared kinematic checks for the tests: finite-difference Jacobians and an independent CoM.

Imported by test_kinematics.py and test_talos.py (pytest puts this directory on sys.path).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from wbc.model.kinematics import Kinematics
from wbc.model.robot import RobotModel
from wbc.model.so3 import log3

H = 1e-6
FD_TOL = 1e-6


def fd_frame_jacobian(
    pose: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], q: np.ndarray, h: float = H
) -> np.ndarray:
    """Central differences of a pose map q -> (R, p): linear rows from p, angular rows through
    the log map, log(R(q + h e_i) R(q − h e_i)ᵀ) / 2h (angular velocity in the outer axes)."""
    J = np.empty((6, q.size))
    for i in range(q.size):
        dq = np.zeros(q.size)
        dq[i] = h
        Rp, pp = (a.copy() for a in pose(q + dq))
        Rm, pm = (a.copy() for a in pose(q - dq))
        J[:3, i] = (pp - pm) / (2 * h)
        J[3:, i] = log3(Rp @ Rm.T) / (2 * h)
    return J


def fd_point_jacobian(point: Callable[[np.ndarray], np.ndarray], q: np.ndarray, h: float = H):
    J = np.empty((3, q.size))
    for i in range(q.size):
        dq = np.zeros(q.size)
        dq[i] = h
        J[:, i] = (point(q + dq).copy() - point(q - dq).copy()) / (2 * h)
    return J


def pose_of(kin: Kinematics, name: str) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    def f(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        kin.update(q)
        return kin.frame_pose(name)

    return f


def com_of(kin: Kinematics) -> Callable[[np.ndarray], np.ndarray]:
    def f(q: np.ndarray) -> np.ndarray:
        kin.update(q)
        return kin.com()

    return f


def check_jacobians(robot: RobotModel, q: np.ndarray, side: str, frames: tuple[str, ...]) -> dict[str, float]:
    """Every Jacobian of ``Kinematics`` at ``q`` (reference foot ``side``) against FD (tolerance
    FD_TOL); returns the largest errors, by kind."""
    worst = {"linear": 0.0, "angular": 0.0, "relative_foot": 0.0, "com": 0.0}
    kin = Kinematics(robot, side)
    other = robot.feet["right" if side == "left" else "left"].sole_frame
    for name in (other, *frames):
        kin.update(q)
        J = kin.frame_jacobian(name).copy()
        J_fd = fd_frame_jacobian(pose_of(kin, name), q)
        err_v = float(np.max(np.abs(J[:3] - J_fd[:3])))
        err_w = float(np.max(np.abs(J[3:] - J_fd[3:])))
        worst["linear"] = max(worst["linear"], err_v)
        worst["angular"] = max(worst["angular"], err_w)
        assert err_v < FD_TOL, (side, name, err_v)
        assert err_w < FD_TOL, (side, name, err_w)
    kin.update(q)
    J_rel = kin.relative_foot_jacobian().copy()
    np.testing.assert_array_equal(J_rel, kin.frame_jacobian(other))
    J_fd = fd_frame_jacobian(lambda x: (kin.update(x), kin.relative_foot_pose())[1], q)
    err = float(np.max(np.abs(J_rel - J_fd)))
    worst["relative_foot"] = err
    assert err < FD_TOL, (side, err)
    kin.update(q)
    J_com = kin.com_jacobian().copy()
    err = float(np.max(np.abs(J_com - fd_point_jacobian(com_of(kin), q))))
    worst["com"] = err
    assert err < FD_TOL, (side, err)
    return worst


def independent_com(robot: RobotModel, q_full: np.ndarray, sole: str) -> np.ndarray:
    """Σ m_j c_j / Σ m_j from model.inertias and data.oMi, in the sole frame (no centerOfMass)."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q_full)
    pin.updateFramePlacements(model, data)
    mass, moment = 0.0, np.zeros(3)
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        mass += inertia.mass
        moment += inertia.mass * data.oMi[jid].act(inertia.lever)
    oMs = data.oMf[model.getFrameId(sole)]
    return oMs.actInv(moment / mass)
