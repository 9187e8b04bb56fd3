"""Kinematics in the reference-sole frame: Jacobians against finite differences, the orientation
error convention, the CoM, independence from the base pose, and switching the reference foot.

Tolerances: Jacobians against central differences with h = 1e-6: 1e-6 (they agree to ~1e-9);
identities that hold exactly in exact arithmetic (CoM sums, base-pose independence, switching
the reference foot): 1e-12.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from kinematics_checks import (
    FD_TOL,
    check_jacobians,
    fd_frame_jacobian,
    fd_point_jacobian,
    independent_com,
)

from wbc.model.kinematics import Kinematics
from wbc.model.robot import RobotModel
from wbc.model.so3 import log3, orientation_error, skew

SIDES = ("left", "right")
HOAP3_FRAMES = ("l_hand_tip", "r_hand_tip", "head_top", "imu")


def random_base(rng: np.random.Generator) -> np.ndarray:
    """A random free-flyer pose [x y z qx qy qz qw] (Pinocchio's xyzw quaternion)."""
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    return np.concatenate([rng.uniform(-2.0, 2.0, size=3), quat])


def mirror_q(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Swap left and right legs; joints about x (roll) and z (yaw) change sign."""
    out = q.copy()
    for joint in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"):
        sign = -1.0 if joint.endswith(("roll", "yaw")) else 1.0
        il, ir = robot.joint_index(f"l_{joint}"), robot.joint_index(f"r_{joint}")
        out[il], out[ir] = sign * q[ir], sign * q[il]
    return out


# --- Jacobians against finite differences ----------------------------------------------------


@pytest.mark.parametrize("side", SIDES)
def test_jacobians_against_finite_differences(robot: RobotModel, random_postures, side: str):
    postures = [robot.posture("stance"), *random_postures(robot, 6, seed=1)]
    for q in postures:
        check_jacobians(robot, q, side, HOAP3_FRAMES)


def test_reference_sole_is_the_origin(robot: RobotModel, random_postures) -> None:
    for side in SIDES:
        kin = Kinematics(robot, side)
        for q in random_postures(robot, 3, seed=2):
            kin.update(q)
            R, p = kin.sole_pose(side)
            np.testing.assert_allclose(R, np.eye(3), atol=1e-12)
            np.testing.assert_allclose(p, 0.0, atol=1e-12)
            np.testing.assert_allclose(kin.frame_jacobian(robot.feet[side].sole_frame), 0.0, atol=1e-12)


def test_update_invalidates_cached_queries(robot: RobotModel, random_postures) -> None:
    q1, q2 = random_postures(robot, 2, seed=3)
    kin, fresh = Kinematics(robot), Kinematics(robot)
    kin.update(q1)
    J1, p1, c1 = (
        kin.frame_jacobian("l_hand_tip").copy(),
        kin.frame_pose("l_hand_tip")[1].copy(),
        kin.com().copy(),
    )
    kin.update(q2)
    fresh.update(q2)
    assert np.max(np.abs(kin.frame_jacobian("l_hand_tip") - J1)) > 1e-3
    assert np.max(np.abs(kin.frame_pose("l_hand_tip")[1] - p1)) > 1e-3
    assert np.max(np.abs(kin.com() - c1)) > 1e-4
    np.testing.assert_array_equal(kin.frame_jacobian("l_hand_tip"), fresh.frame_jacobian("l_hand_tip"))
    np.testing.assert_array_equal(kin.com_jacobian(), fresh.com_jacobian())


# --- the orientation error convention --------------------------------------------------------


def gauss_newton_residual(
    robot: RobotModel, q: np.ndarray, size: float, convention: str
) -> tuple[float, float]:
    """One step q + J⁺ e toward a relative-foot target ``size`` rad / m away; (|e0|, |e1|)."""
    kin = Kinematics(robot)
    kin.update(q)
    R0, p0 = (a.copy() for a in kin.relative_foot_pose())
    rng = np.random.default_rng(9)
    d_rot, d_pos = rng.normal(size=3), rng.normal(size=3)
    R_d = R0 @ pin.exp3(size * d_rot / np.linalg.norm(d_rot))
    p_d = p0 + size * d_pos / np.linalg.norm(d_pos)

    def error(R: np.ndarray, p: np.ndarray) -> np.ndarray:
        if convention == "outer":  # the method's: R_c log(R_cᵀ R_d), outer (reference) axes
            e_ori = orientation_error(R, R_d)
        else:  # a wrong one for this Jacobian: the same vector in the moving frame's axes
            e_ori = log3(R.T @ R_d)
        return np.concatenate([p_d - p, e_ori])

    e0 = error(R0, p0)
    q1 = q + np.linalg.pinv(kin.relative_foot_jacobian()) @ e0
    kin.update(q1)
    e1 = error(*kin.relative_foot_pose())
    return float(np.linalg.norm(e0)), float(np.linalg.norm(e1))


def test_orientation_error_gauss_newton_converges_quadratically(robot: RobotModel, random_postures):
    for q in [robot.posture("stance"), *random_postures(robot, 3, seed=4, margin=0.2)]:
        _, e1_a = gauss_newton_residual(robot, q, 1e-2, "outer")
        e0_b, e1_b = gauss_newton_residual(robot, q, 1e-3, "outer")
        assert e1_b < 0.02 * e0_b, (e0_b, e1_b)
        # Quadratic: a 10x smaller error leaves a ~100x smaller residual (linear would be 10x);
        # measured |e1| / |e0|² ≈ 1.6 to 5.7 at these postures.
        assert e1_b < 0.02 * e1_a, (e1_a, e1_b)
        assert e1_b < 20.0 * e0_b**2, (e0_b, e1_b)


def test_wrong_orientation_convention_does_not_converge_quadratically(robot: RobotModel):
    """The test above can fail: the body-axes error with the outer-axes Jacobian is only linear."""
    q = robot.posture("stance")  # the right sole is yawed 20° relative to the left
    _, e1_a = gauss_newton_residual(robot, q, 1e-2, "body")
    _, e1_b = gauss_newton_residual(robot, q, 1e-3, "body")
    assert e1_b > 0.05 * e1_a


# --- CoM ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("side", SIDES)
def test_com_is_mass_weighted_sum_of_links(robot: RobotModel, random_postures, side: str) -> None:
    kin = Kinematics(robot, side)
    for q in [np.zeros(robot.n), *random_postures(robot, 5, seed=5)]:
        kin.update(q)
        expected = independent_com(robot, robot.full_configuration(q), robot.feet[side].sole_frame)
        np.testing.assert_allclose(kin.com(), expected, atol=1e-12)


# --- independence from the base pose ------------------------------------------------------------


@pytest.mark.parametrize("side", SIDES)
def test_relative_quantities_do_not_depend_on_base_pose(robot: RobotModel, random_postures, side: str):
    rng = np.random.default_rng(6)
    model = robot.model
    data = model.createData()
    sole = robot.feet[side].sole_frame
    kin = Kinematics(robot, side)
    names = [robot.feet[s].sole_frame for s in SIDES] + list(HOAP3_FRAMES)
    for q in random_postures(robot, 4, seed=6):
        q_full = np.concatenate([random_base(rng), q])
        pin.framesForwardKinematics(model, data, q_full)
        oMs = data.oMf[model.getFrameId(sole)]
        assert np.linalg.norm(oMs.translation) > 0.05  # the base really moved the sole
        kin.update(q)
        for name in names:
            sMf = oMs.actInv(data.oMf[model.getFrameId(name)])
            R, p = kin.frame_pose(name)
            np.testing.assert_allclose(R, sMf.rotation, atol=1e-12)
            np.testing.assert_allclose(p, sMf.translation, atol=1e-12)
        np.testing.assert_allclose(kin.com(), independent_com(robot, q_full, sole), atol=1e-12)
        np.testing.assert_allclose(
            kin.com(), oMs.actInv(pin.centerOfMass(model, model.createData(), q_full)), atol=1e-12
        )

    # Jacobians: FD of the relative pose computed at a random base pose.
    base = random_base(rng)
    q = random_postures(robot, 1, seed=7)[0]

    def pose_with_base(name: str):
        def f(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            pin.framesForwardKinematics(model, data, np.concatenate([base, x]))
            sMf = data.oMf[model.getFrameId(sole)].actInv(data.oMf[model.getFrameId(name)])
            return sMf.rotation.copy(), sMf.translation.copy()

        return f

    kin.update(q)
    for name in ("l_sole" if side == "right" else "r_sole", "r_hand_tip", "head_top"):
        J_fd = fd_frame_jacobian(pose_with_base(name), q)
        np.testing.assert_allclose(kin.frame_jacobian(name), J_fd, atol=FD_TOL)

    def com_with_base(x: np.ndarray) -> np.ndarray:
        return independent_com(robot, np.concatenate([base, x]), sole)

    np.testing.assert_allclose(kin.com_jacobian(), fd_point_jacobian(com_with_base, q), atol=FD_TOL)


# --- switching the reference foot ---------------------------------------------------------------


def test_switching_reference_foot_is_consistent(robot: RobotModel, random_postures) -> None:
    kl, kr = Kinematics(robot, "left"), Kinematics(robot, "right")
    for q in [robot.posture("stance"), *random_postures(robot, 5, seed=8)]:
        kl.update(q)
        kr.update(q)
        R_lr, p_lr = kl.relative_foot_pose()  # right sole in the left frame
        R_rl, p_rl = kr.relative_foot_pose()  # left sole in the right frame
        np.testing.assert_allclose(R_rl, R_lr.T, atol=1e-12)
        np.testing.assert_allclose(p_rl, -R_lr.T @ p_lr, atol=1e-12)
        # Relative twists: ω_RL = −R_LRᵀ ω_LR, v_RL = −R_LRᵀ (v_LR + [p_LR]× ω_LR).
        J_lr, J_rl = kl.relative_foot_jacobian(), kr.relative_foot_jacobian()
        np.testing.assert_allclose(J_rl[3:], -R_lr.T @ J_lr[3:], atol=1e-12)
        np.testing.assert_allclose(J_rl[:3], -R_lr.T @ (J_lr[:3] + skew(p_lr) @ J_lr[3:]), atol=1e-12)
        # The CoM and any frame: x_R = R_LRᵀ (x_L − p_LR).
        np.testing.assert_allclose(kr.com(), R_lr.T @ (kl.com() - p_lr), atol=1e-12)
        np.testing.assert_allclose(
            kr.com_jacobian(),
            R_lr.T @ (kl.com_jacobian() - J_lr[:3] + skew(kl.com() - p_lr) @ J_lr[3:]),
            atol=1e-12,
        )
        for name in HOAP3_FRAMES:
            np.testing.assert_allclose(
                kr.frame_pose(name)[1], R_lr.T @ (kl.frame_pose(name)[1] - p_lr), atol=1e-12
            )
            np.testing.assert_allclose(kr.frame_pose(name)[0], R_lr.T @ kl.frame_pose(name)[0], atol=1e-12)


def test_set_reference_foot_after_update(robot: RobotModel, random_postures) -> None:
    q = random_postures(robot, 1, seed=9)[0]
    kin, fresh = Kinematics(robot, "left"), Kinematics(robot, "right")
    kin.update(q)
    kin.com_jacobian()
    kin.frame_jacobian("imu")
    kin.set_reference_foot("right")
    fresh.update(q)
    assert kin.reference_foot == "right" and kin.other_foot == "left"
    np.testing.assert_array_equal(kin.relative_foot_jacobian(), fresh.relative_foot_jacobian())
    np.testing.assert_array_equal(kin.frame_jacobian("imu"), fresh.frame_jacobian("imu"))
    np.testing.assert_array_equal(kin.com(), fresh.com())
    np.testing.assert_array_equal(kin.com_jacobian(), fresh.com_jacobian())
    for a, b in zip(kin.relative_foot_pose(), fresh.relative_foot_pose(), strict=True):
        np.testing.assert_array_equal(a, b)


def test_mirrored_legs_mirror_the_relative_foot(robot: RobotModel, random_postures) -> None:
    """HOAP-3's legs are mirror images: mirroring the leg joints and switching the reference foot
    mirrors the other foot's pose through the sagittal plane (y -> −y)."""
    M = np.diag([1.0, -1.0, 1.0])
    kl, kr = Kinematics(robot, "left"), Kinematics(robot, "right")
    for q in random_postures(robot, 5, seed=10):
        kl.update(q)
        kr.update(mirror_q(robot, q))
        R_lr, p_lr = kl.relative_foot_pose()
        R_rl, p_rl = kr.relative_foot_pose()
        np.testing.assert_allclose(p_rl, M @ p_lr, atol=1e-12)
        np.testing.assert_allclose(R_rl, M @ R_lr @ M, atol=1e-12)
