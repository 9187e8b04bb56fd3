"""Bad models, bad configurations and bad joint vectors raise wbc's own exceptions, with a
message that names the problem."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from wbc.exceptions import (
    FrameNotFound,
    InvalidConfiguration,
    JointNotFound,
    ModelError,
    WbcError,
)
from wbc.model.kinematics import Kinematics
from wbc.model.robot import ASSETS, RobotModel, load_robot, robot_from_config

HOAP3_DIR = ASSETS / "hoap3"


@pytest.fixture
def hoap3_config() -> dict:
    """A fresh copy of HOAP-3's configuration, with the model path made absolute."""
    config = yaml.safe_load((HOAP3_DIR / "hoap3.yaml").read_text())
    config["model"] = str(HOAP3_DIR / config["model"])
    return copy.deepcopy(config)


def test_valid_config_dict_loads(hoap3_config: dict) -> None:
    """The baseline the other tests break: the same dict, untouched, loads."""
    robot = robot_from_config(hoap3_config)
    assert robot.n == 28


# --- model files -----------------------------------------------------------------------------


def test_missing_model_file(hoap3_config: dict, tmp_path: Path) -> None:
    hoap3_config["model"] = str(tmp_path / "nowhere.xml")
    with pytest.raises(ModelError, match=r"model file not found: .*nowhere\.xml"):
        robot_from_config(hoap3_config)


def test_missing_config_file(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match=r"robot configuration file not found: .*absent\.yaml"):
        load_robot(tmp_path / "absent.yaml")


@pytest.mark.parametrize("suffix", [".xml", ".urdf"])
def test_malformed_model_file(hoap3_config: dict, tmp_path: Path, suffix: str) -> None:
    bad = tmp_path / f"garbage{suffix}"
    bad.write_text("this is <not a robot model <<< at all")
    hoap3_config["model"] = str(bad)
    with pytest.raises(ModelError, match=rf"cannot load model file .*garbage\{suffix}"):
        robot_from_config(hoap3_config)


def test_urdf_with_broken_joint(hoap3_config: dict, tmp_path: Path) -> None:
    bad = tmp_path / "broken.urdf"
    bad.write_text(
        '<robot name="x"><link name="a"/>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="missing"/></joint></robot>'
    )
    hoap3_config["model"] = str(bad)
    with pytest.raises(ModelError, match=r"cannot load model file .*broken\.urdf"):
        robot_from_config(hoap3_config)


def test_unsupported_model_suffix(hoap3_config: dict, tmp_path: Path) -> None:
    bad = tmp_path / "robot.sdf"
    bad.write_text("<sdf/>")
    hoap3_config["model"] = str(bad)
    with pytest.raises(ModelError, match=r"must be \.urdf or \.xml.*'\.sdf'"):
        robot_from_config(hoap3_config)


def test_mjcf_without_free_joint_gets_one(hoap3_config: dict, tmp_path: Path) -> None:
    """An MJCF whose root body has no <freejoint/> is given a free-flyer base by wbc."""
    path = tmp_path / "legs.xml"
    path.write_text(
        """<mujoco><worldbody><body name="base" pos="0 0 0.3">
        <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
        <body name="l_leg" pos="0 0.05 0"><joint name="l_hip" axis="0 1 0" range="-1 1"/>
          <inertial pos="0 0 -0.1" mass="0.5" diaginertia="0.001 0.001 0.001"/>
          <site name="lf" pos="0 0 -0.3"/><site name="lf1" pos="0.05 0.02 -0.3"/>
          <site name="lf2" pos="0.05 -0.02 -0.3"/><site name="lf3" pos="-0.05 0 -0.3"/></body>
        <body name="r_leg" pos="0 -0.05 0"><joint name="r_hip" axis="0 1 0" range="-1 1"/>
          <inertial pos="0 0 -0.1" mass="0.5" diaginertia="0.001 0.001 0.001"/>
          <site name="rf" pos="0 0 -0.3"/></body>
        </body></worldbody></mujoco>"""
    )
    config = {
        "name": "legs",
        "model": str(path),
        "feet": {
            "left": {"sole": "lf", "sensors": ["lf1", "lf2", "lf3"]},
            "right": {"sole": "rf", "sensors": [[0.05, 0.02], [0.05, -0.02], [-0.05, 0.0]]},
        },
    }
    robot = robot_from_config(config)
    assert robot.model.joints[1].shortname() == "JointModelFreeFlyer"
    assert robot.joint_names == ("l_hip", "r_hip")
    np.testing.assert_allclose(robot.feet["left"].sensor_xy, robot.feet["right"].sensor_xy, atol=1e-12)


def test_mjcf_jointed_to_the_world_is_rejected(hoap3_config: dict, tmp_path: Path) -> None:
    """A root body hinged to the world cannot float: a clear ModelError, not a crash."""
    path = tmp_path / "arm.xml"
    path.write_text(
        '<mujoco><worldbody><body name="b"><joint name="j" axis="0 0 1" range="-1 1"/>'
        '<geom size="0.1"/></body></worldbody></mujoco>'
    )
    hoap3_config["model"] = str(path)
    with pytest.raises(ModelError, match=r"needs a free-flyer base"):
        robot_from_config(hoap3_config)


def test_config_file_not_yaml(tmp_path: Path) -> None:
    path = tmp_path / "robot.yaml"
    path.write_text("name: [unclosed\n  - :")
    with pytest.raises(ModelError, match=r"not valid YAML"):
        load_robot(path)


def test_config_file_not_a_mapping(tmp_path: Path) -> None:
    path = tmp_path / "robot.yaml"
    path.write_text("- just\n- a list\n")
    with pytest.raises(ModelError, match=r"must be a mapping, got list"):
        load_robot(path)


# --- configuration fields --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("path", "pattern"),
    [
        (("feet",), r"missing field 'feet' in the top level"),
        (("model",), r"missing field 'model' in the top level"),
        (("name",), r"missing field 'name' in the top level"),
        (("feet", "right"), r"missing field 'right' in feet"),
        (("feet", "left", "sole"), r"missing field 'sole' in feet\.left"),
        (("feet", "left", "sensors"), r"missing field 'sensors' in feet\.left"),
    ],
)
def test_config_missing_field(hoap3_config: dict, path: tuple[str, ...], pattern: str) -> None:
    node = hoap3_config
    for key in path[:-1]:
        node = node[key]
    del node[path[-1]]
    with pytest.raises(ModelError, match=pattern):
        robot_from_config(hoap3_config)


def test_config_too_few_sensors(hoap3_config: dict) -> None:
    hoap3_config["feet"]["left"]["sensors"] = [[0.0, 0.0], [0.1, 0.0]]
    with pytest.raises(ModelError, match=r"feet\.left\.sensors must list at least 3"):
        robot_from_config(hoap3_config)


def test_config_bad_sensor_entry(hoap3_config: dict) -> None:
    hoap3_config["feet"]["right"]["sensors"][0] = [0.1, 0.2, 0.3]
    with pytest.raises(ModelError, match=r"feet\.right\.sensors: expected a frame name or \[x, y\]"):
        robot_from_config(hoap3_config)


def test_config_sensor_frame_off_the_sole(hoap3_config: dict) -> None:
    hoap3_config["feet"]["left"]["sensors"][0] = "l_hand_tip"
    with pytest.raises(ModelError, match=r"'l_hand_tip' is not in the plane of sole 'l_sole'"):
        robot_from_config(hoap3_config)


def test_config_unknown_sole_frame(hoap3_config: dict) -> None:
    hoap3_config["feet"]["left"]["sole"] = "l_foot_bottom"
    with pytest.raises(FrameNotFound, match=r"unknown frame 'l_foot_bottom'.*known frames: .*l_sole"):
        robot_from_config(hoap3_config)


def test_config_unknown_controlled_joint(hoap3_config: dict) -> None:
    hoap3_config["controlled_joints"] = ["l_hip_yaw", "l_tail"]
    with pytest.raises(JointNotFound, match=r"unknown joint 'l_tail'; known joints: l_hip_yaw, "):
        robot_from_config(hoap3_config)


def test_config_unknown_joint_limit_task_joint(hoap3_config: dict) -> None:
    hoap3_config["joint_limit_task_joints"] = ["l_knee", "tail"]
    with pytest.raises(JointNotFound, match=r"unknown joint 'tail'"):
        robot_from_config(hoap3_config)


def test_config_unknown_default_posture(hoap3_config: dict) -> None:
    hoap3_config["default_posture"] = "crouch"
    with pytest.raises(ModelError, match=r"default_posture 'crouch' is not a posture"):
        robot_from_config(hoap3_config)


def test_config_bad_velocity_limit(hoap3_config: dict) -> None:
    hoap3_config["velocity_limit"] = -1.0
    with pytest.raises(ModelError, match=r"velocity limits must be positive"):
        robot_from_config(hoap3_config)


def test_config_bad_sole_size(hoap3_config: dict) -> None:
    hoap3_config["sole_size"] = [0.1, 0.0]
    with pytest.raises(ModelError, match=r"sole_size must be \[length, width\] > 0"):
        robot_from_config(hoap3_config)


def test_unknown_builtin_robot() -> None:
    with pytest.raises(ModelError, match=r"unknown robot 'asimo'; built-in robots: .*hoap3"):
        load_robot("asimo")


# --- names at run time -----------------------------------------------------------------------


def test_unknown_frame_lists_valid_names(robot: RobotModel) -> None:
    message = r"unknown frame 'l_foot'; (did you mean .*\? )?known frames: "
    with pytest.raises(FrameNotFound, match=message) as info:
        robot.frame_id("l_foot")
    # The message shows the first 40 names (HOAP-3 has 80 frames), the exception holds them all.
    assert "l_sole" in str(info.value) and f"({len(robot.frame_names)} in all)" in str(info.value)
    assert info.value.name == "l_foot"
    assert set(info.value.available) == set(robot.frame_names)
    kin = Kinematics(robot)
    kin.update(robot.posture())
    with pytest.raises(FrameNotFound, match=r"unknown frame 'l_foot'"):
        kin.frame_pose("l_foot")
    with pytest.raises(FrameNotFound, match=r"unknown frame 'l_foot'"):
        kin.frame_jacobian("l_foot")


def test_unknown_joint_lists_valid_names(robot: RobotModel) -> None:
    with pytest.raises(JointNotFound, match=r"unknown joint 'l_toe'; known joints: l_hip_yaw, ") as info:
        robot.joint_index("l_toe")
    assert info.value.available == list(robot.joint_names)
    with pytest.raises(JointNotFound, match=r"unknown joint 'l_toe'"):
        robot.q_from_dict({"l_knee": 0.3, "l_toe": 0.1})


def test_unknown_posture(robot: RobotModel) -> None:
    with pytest.raises(ModelError, match=r"unknown posture 'yoga'; known postures: .*stance"):
        robot.posture("yoga")


def test_bad_reference_foot(robot: RobotModel) -> None:
    with pytest.raises(WbcError, match=r"reference foot must be 'left' or 'right', got 'middle'"):
        Kinematics(robot, "middle")
    kin = Kinematics(robot)
    with pytest.raises(WbcError, match=r"got 'both'"):
        kin.set_reference_foot("both")
    assert kin.reference_foot == "left"


# --- joint vectors ---------------------------------------------------------------------------


@pytest.mark.parametrize("length", [0, 27, 29, 35])
def test_q_wrong_length(robot: RobotModel, length: int) -> None:
    kin = Kinematics(robot)
    with pytest.raises(InvalidConfiguration, match=rf"must have shape \(28,\) for hoap3, got \({length},\)"):
        kin.update(np.zeros(length))


def test_q_wrong_shape_and_type(robot: RobotModel) -> None:
    kin = Kinematics(robot)
    with pytest.raises(InvalidConfiguration, match=r"got \(28, 1\)"):
        kin.update(np.zeros((28, 1)))
    with pytest.raises(InvalidConfiguration, match=r"must be an array of 28 floats"):
        kin.update(["a"] * 28)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("joint", ["l_knee", "r_gripper", "waist_pitch"])
def test_q_not_finite_names_the_joint(robot: RobotModel, bad: float, joint: str) -> None:
    kin = Kinematics(robot)
    q = robot.posture()
    q[robot.joint_index(joint)] = bad
    with pytest.raises(InvalidConfiguration, match=rf"NaN or inf at joints {re.escape(joint)}$"):
        kin.update(q)
    # the failed update left no half-updated state behind
    with pytest.raises(WbcError, match=r"update\(q\) must be called before"):
        kin.com()


def test_q_not_finite_names_every_bad_joint(robot: RobotModel) -> None:
    q = robot.posture()
    q[robot.joint_index("l_knee")] = np.nan
    q[robot.joint_index("r_elbow")] = np.inf
    with pytest.raises(InvalidConfiguration, match=r"at joints l_knee, r_elbow"):
        robot.check_q(q)


# --- querying before update ------------------------------------------------------------------


@pytest.mark.parametrize(
    "query",
    [
        lambda k: k.com(),
        lambda k: k.com_jacobian(),
        lambda k: k.frame_pose("head_top"),
        lambda k: k.frame_jacobian("head_top"),
        lambda k: k.relative_foot_pose(),
        lambda k: k.relative_foot_jacobian(),
        lambda k: k.sole_pose("right"),
        lambda k: k.world_pose("imu"),
        lambda k: k.world_com(),
    ],
)
def test_query_before_update(robot: RobotModel, query) -> None:
    kin = Kinematics(robot)
    with pytest.raises(WbcError, match=r"Kinematics\.update\(q\) must be called before querying"):
        query(kin)
    kin.set_reference_foot("right")  # switching feet before any update is allowed
    with pytest.raises(WbcError, match=r"must be called before"):
        query(kin)
