"""A second humanoid through the same API: Talos (example-robot-data's talos_reduced.urdf).

Config: tests/data/talos.yaml (legs + torso controlled, arms, grippers and head locked at the
SRDF's half-sitting posture, sensors at the corners of the 0.21 x 0.13 m foot box). Pinocchio
reads only the kinematic and inertial data of the URDF, so the meshes are never needed.

Tolerances: Jacobians against central differences (h = 1e-6): 1e-6; exact identities: 1e-12.
"""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from kinematics_checks import check_jacobians, independent_com

from wbc.model.kinematics import Kinematics
from wbc.model.robot import RobotModel, robot_from_config

CONFIG = Path(__file__).parent / "data" / "talos.yaml"
TALOS_FRAMES = ("torso_2_link", "imu_link", "gripper_left_base_link", "head_2_link")
LEGS_AND_TORSO = tuple(
    [f"leg_{side}_{i}_joint" for side in ("left", "right") for i in range(1, 7)]
    + ["torso_1_joint", "torso_2_joint"]
)


def robots_dir() -> Path:
    """example-robot-data's ``robots`` directory (installed by the cmeel wheel), or skip."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    path = Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))
    if not (path / "talos_data" / "robots" / "talos_reduced.urdf").is_file():
        pytest.skip(f"talos_reduced.urdf not found under {path}")
    return path


@pytest.fixture(scope="module")
def config() -> dict:
    return yaml.safe_load(CONFIG.read_text())


@pytest.fixture(scope="module")
def talos(config: dict) -> RobotModel:
    return robot_from_config(config, base_dir=robots_dir())


@pytest.fixture(scope="module")
def talos_full(talos: RobotModel) -> pin.Model:
    """The whole URDF (every joint free), loaded independently of wbc."""
    return pin.buildModelFromUrdf(str(talos.model_path), pin.JointModelFreeFlyer())


def full_half_sitting(config: dict, full: pin.Model) -> np.ndarray:
    q = pin.neutral(full)
    for name, value in config["postures"]["half_sitting"].items():
        q[full.idx_qs[full.getJointId(name)]] = value
    return q


def test_talos_loads_with_legs_and_torso(talos: RobotModel) -> None:
    assert talos.name == "talos"
    assert talos.joint_names == LEGS_AND_TORSO
    assert talos.n == 14 and talos.model.nq == 7 + 14
    assert talos.feet["left"].sole_frame == "left_sole_link"
    assert talos.feet["right"].sole_frame == "right_sole_link"
    np.testing.assert_allclose(
        talos.feet["left"].sensor_xy,
        [[0.105, -0.065], [0.105, 0.065], [-0.105, -0.065], [-0.105, 0.065]],
        atol=0.0,
    )
    assert talos.sole_size == (0.21, 0.13)
    assert talos.imu_frame == "imu_link" and talos.torso_frame == "torso_2_link"
    assert np.all(talos.lower < talos.upper)
    np.testing.assert_allclose(talos.velocity_limit, 1.0)


def test_talos_locking_keeps_mass_and_locked_posture(talos: RobotModel, talos_full, config) -> None:
    """Locked joints keep their links' masses and sit at the half-sitting posture."""
    assert talos.total_mass == pytest.approx(pin.computeTotalMass(talos_full), abs=1e-9)
    assert 80.0 < talos.total_mass < 110.0
    q_full = full_half_sitting(config, talos_full)
    data = talos_full.createData()
    pin.framesForwardKinematics(talos_full, data, q_full)
    kin = Kinematics(talos)
    kin.update(talos.posture("half_sitting"))
    oMs = data.oMf[talos_full.getFrameId("left_sole_link")]
    for name in ("right_sole_link", *TALOS_FRAMES, "arm_right_7_link"):
        expected = oMs.actInv(data.oMf[talos_full.getFrameId(name)])
        R, p = kin.frame_pose(name)
        np.testing.assert_allclose(p, expected.translation, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(R, expected.rotation, atol=1e-12, err_msg=name)
    c_full = oMs.actInv(pin.centerOfMass(talos_full, talos_full.createData(), q_full))
    np.testing.assert_allclose(kin.com(), c_full, atol=1e-12)


def test_talos_half_sitting_feet(talos: RobotModel) -> None:
    """Half sitting: soles parallel, about 0.17 m apart sideways, CoM about 0.88 m above them."""
    kin = Kinematics(talos)
    kin.update(talos.posture())
    R, p = kin.relative_foot_pose()
    np.testing.assert_allclose(R, np.eye(3), atol=1e-9)
    assert p[1] == pytest.approx(-0.17, abs=1e-3)
    assert abs(p[0]) < 1e-3 and abs(p[2]) < 1e-3
    c = kin.com()
    assert 0.8 < c[2] < 0.95
    assert abs(c[1] - p[1] / 2) < 0.01  # laterally between the feet


@pytest.mark.parametrize("side", ["left", "right"])
def test_talos_jacobians_against_finite_differences(talos: RobotModel, random_postures, side: str):
    for q in [talos.posture(), *random_postures(talos, 4, seed=31)]:
        check_jacobians(talos, q, side, TALOS_FRAMES)


@pytest.mark.parametrize("side", ["left", "right"])
def test_talos_com_is_mass_weighted_sum(talos: RobotModel, random_postures, side: str) -> None:
    kin = Kinematics(talos, side)
    for q in [talos.posture(), *random_postures(talos, 4, seed=32)]:
        kin.update(q)
        expected = independent_com(talos, talos.full_configuration(q), talos.feet[side].sole_frame)
        np.testing.assert_allclose(kin.com(), expected, atol=1e-12)
