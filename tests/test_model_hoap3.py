"""The HOAP-3 model (hoap3.xml + hoap3.yaml) against the facts sheet, and Pinocchio against MuJoCo.

The facts compared against are our test data, tests/data/hoap3_facts.yaml (the facts sheet's
numbers the tests need, unchanged), so no test depends on a folder outside the repository.

Tolerances:
- numbers copied from the facts (origins, axes, limits, torques, masses, CoMs, inertias): 1e-12;
  the three massless links of the facts carry a 1e-6 kg / 1e-10 kg m² placeholder in the MJCF;
- whole-body CoM against the facts' postures (given to 6 significant digits): 5e-7 m, without the
  two assumed 10 g fingers, which the facts' postures leave out (with them: 1 mm);
- Pinocchio against MuJoCo (the same file, two parsers): 1e-6 m, as asked, though they agree to
  ~1e-15 m;
- sole flatness at the stance keyframe: 1e-9 rad.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import yaml

from wbc.model.kinematics import Kinematics
from wbc.model.robot import RobotModel

FACTS_PATH = Path(__file__).resolve().parent / "data" / "hoap3_facts.yaml"
EXPECTED_JOINTS = (
    "l_hip_yaw l_hip_roll l_hip_pitch l_knee l_ankle_pitch l_ankle_roll "
    "r_hip_yaw r_hip_roll r_hip_pitch r_knee r_ankle_pitch r_ankle_roll "
    "waist_pitch neck_yaw neck_pitch neck_roll "
    "l_shoulder_pitch l_shoulder_roll l_shoulder_yaw l_elbow l_wrist_yaw l_gripper "
    "r_shoulder_pitch r_shoulder_roll r_shoulder_yaw r_elbow r_wrist_yaw r_gripper"
).split()
FINGER_JOINTS = ("l_gripper", "r_gripper")
PLACEHOLDER_MASS = 1e-6  # [kg] on the facts' massless links (neck_pitch_link, l_hand, r_hand)
POINT_SITES = ("l_sole", "r_sole", "l_hand_tip", "r_hand_tip", "head_top")


@pytest.fixture(scope="module")
def facts() -> dict:
    return yaml.safe_load(FACTS_PATH.read_text())


@pytest.fixture(scope="module")
def mj(robot: RobotModel) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(robot.model_path))
    return model, mujoco.MjData(model)


def com_without_fingers(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Whole-body CoM [m] in the pelvis frame (base at identity) with the finger links left out."""
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, robot.full_configuration(q))
    mass, moment = 0.0, np.zeros(3)
    for jid in range(1, model.njoints):
        if model.names[jid] in FINGER_JOINTS:
            continue
        inertia = model.inertias[jid]
        mass += inertia.mass
        moment += inertia.mass * data.oMi[jid].act(inertia.lever)
    return moment / mass


def facts_q(robot: RobotModel, facts: dict, posture: str) -> np.ndarray:
    return np.array([float(facts["postures"][posture]["q"][name]) for name in robot.joint_names])


def inertia_matrix(d: dict) -> np.ndarray:
    return np.array(
        [
            [d["ixx"], d["ixy"], d["ixz"]],
            [d["ixy"], d["iyy"], d["iyz"]],
            [d["ixz"], d["iyz"], d["izz"]],
        ]
    )


# --- structure, mass, size -------------------------------------------------------------------


def test_28_joints_in_documented_order(robot: RobotModel) -> None:
    assert robot.n == 28
    assert list(robot.joint_names) == EXPECTED_JOINTS
    assert robot.model.nq == 7 + 28 and robot.model.nv == 6 + 28
    assert robot.model.joints[1].shortname() == "JointModelFreeFlyer"


def test_mujoco_joint_order_matches_pinocchio(robot: RobotModel, mj) -> None:
    model, _ = mj
    assert model.nq == 7 + 28
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    for i, name in enumerate(robot.joint_names):
        assert model.joint(name).qposadr[0] == 7 + i, name


def test_total_mass(robot: RobotModel, facts: dict) -> None:
    assert robot.total_mass == pytest.approx(8.8, rel=0.01)
    # 8.8224 = the manual's 8.8024 + two assumed 10 g fingers; the MJCF adds 3 x 1e-6 kg placeholders.
    assert abs(robot.total_mass - facts["summary"]["total_mass_with_assumed_fingers"]) < 1e-5
    without_fingers = robot.total_mass - sum(
        robot.model.inertias[robot.model.getJointId(j)].mass for j in FINGER_JOINTS
    )
    assert abs(without_fingers - facts["summary"]["total_mass_from_manual_table"]) < 1e-5


def test_mujoco_total_mass_matches(robot: RobotModel, mj) -> None:
    model, _ = mj
    assert float(np.sum(model.body_mass)) == pytest.approx(robot.total_mass, abs=1e-12)


def test_standing_height(robot: RobotModel, facts: dict) -> None:
    kin = Kinematics(robot)
    kin.update(np.zeros(robot.n))
    head = kin.world_pose("head_top")[1]
    soles = [kin.world_pose(s)[1] for s in ("l_sole", "r_sole")]
    height = head[2] - soles[0][2]
    assert height == pytest.approx(facts["summary"]["height_zero_pose"], abs=1e-9)
    assert height == pytest.approx(0.603, abs=1e-9)
    assert soles[0][2] == pytest.approx(soles[1][2], abs=1e-12)


# --- CoM at the zero pose and at the stance --------------------------------------------------


def test_com_zero_pose_matches_facts(robot: RobotModel, facts: dict) -> None:
    zero = facts["postures"]["zero"]
    c = com_without_fingers(robot, np.zeros(robot.n))
    np.testing.assert_allclose(c, zero["com_from_root"], atol=5e-7)
    kin = Kinematics(robot)
    kin.update(np.zeros(robot.n))
    mid = 0.5 * (kin.world_pose("l_sole")[1] + kin.world_pose("r_sole")[1])
    np.testing.assert_allclose(c - mid, zero["com_from_sole_midpoint"], atol=5e-7)
    # With the fingers (what the controller uses): within 1 mm of the facts.
    np.testing.assert_allclose(kin.world_com() - mid, zero["com_from_sole_midpoint"], atol=1e-3)


def test_com_facts_stance_matches_facts(robot: RobotModel, facts: dict) -> None:
    """The facts' own stance (ankle roll 6°, soles rolled 1°): tight agreement."""
    stance = facts["postures"]["stance"]
    q = facts_q(robot, facts, "stance")
    np.testing.assert_allclose(com_without_fingers(robot, q), stance["com_from_root"], atol=5e-7)
    kin = Kinematics(robot)
    kin.update(q)
    pl, pr = kin.world_pose("l_sole")[1], kin.world_pose("r_sole")[1]
    np.testing.assert_allclose(pl, stance["l_sole_from_root"], atol=5e-7)
    np.testing.assert_allclose(pr, stance["r_sole_from_root"], atol=5e-7)
    mid = 0.5 * (pl + pr)
    np.testing.assert_allclose(
        com_without_fingers(robot, q) - mid, stance["com_from_sole_midpoint"], atol=5e-7
    )
    # With the two assumed fingers.
    assert kin.world_com()[2] - mid[2] == pytest.approx(
        facts["verification"]["stance_com_height_with_fingers"], abs=5e-7
    )
    # The facts' stance leaves each sole rolled by 1°.
    for side in ("l_sole", "r_sole"):
        tilt = np.arccos(np.clip(kin.world_pose(side)[0][2, 2], -1.0, 1.0))
        assert np.degrees(tilt) == pytest.approx(1.0, abs=1e-6)


def test_model_stance_is_facts_stance_with_flat_soles(robot: RobotModel, facts: dict) -> None:
    """The keyframe differs from the facts' stance only by ankle roll = -hip roll."""
    q_model, q_facts = robot.posture("stance"), facts_q(robot, facts, "stance")
    differ = [robot.joint_names[i] for i in np.flatnonzero(np.abs(q_model - q_facts) > 1e-12)]
    assert differ == ["l_ankle_roll", "r_ankle_roll"]
    for side in ("l", "r"):
        i_hip, i_ankle = robot.joint_index(f"{side}_hip_roll"), robot.joint_index(f"{side}_ankle_roll")
        assert q_model[i_ankle] == pytest.approx(-q_model[i_hip], abs=1e-12)


def test_com_model_stance_close_to_facts(robot: RobotModel, facts: dict) -> None:
    """The keyframe (flat soles, with fingers) moves the CoM by less than 2 mm from the facts'."""
    kin = Kinematics(robot)
    kin.update(robot.posture("stance"))
    mid = 0.5 * (kin.world_pose("l_sole")[1] + kin.world_pose("r_sole")[1])
    np.testing.assert_allclose(
        kin.world_com() - mid, facts["postures"]["stance"]["com_from_sole_midpoint"], atol=2e-3
    )


def test_stance_keyframe_soles_flat_and_level(robot: RobotModel) -> None:
    kin = Kinematics(robot)
    kin.update(robot.posture("stance"))
    for side in ("l_sole", "r_sole"):
        R = kin.world_pose(side)[0]
        tilt = np.arccos(np.clip(R[2, 2], -1.0, 1.0))  # angle between the sole normal and world z
        assert tilt < 1e-9, (side, tilt)
    zl, zr = kin.world_pose("l_sole")[1][2], kin.world_pose("r_sole")[1][2]
    assert zl == pytest.approx(zr, abs=1e-12)
    R_rel, p_rel = kin.relative_foot_pose()
    assert abs(p_rel[2]) < 1e-12
    assert np.hypot(R_rel[2, 0], R_rel[2, 1]) < 1e-9


def test_stance_keyframe_rests_on_the_floor(robot: RobotModel, mj) -> None:
    """With the keyframe's base pose in MuJoCo, both soles are at z = 0 and centred on the origin."""
    model, data = mj
    mujoco.mj_resetDataKeyframe(model, data, model.key("stance").id)
    mujoco.mj_kinematics(model, data)
    pl, pr = data.site("l_sole").xpos, data.site("r_sole").xpos
    assert abs(pl[2]) < 1e-6 and abs(pr[2]) < 1e-6
    np.testing.assert_allclose(0.5 * (pl + pr)[:2], [0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(data.qpos[7:], robot.posture("stance"), atol=1e-12)


# --- joint by joint against the facts --------------------------------------------------------


def test_facts_joint_order(robot: RobotModel, facts: dict) -> None:
    assert [j["name"] for j in facts["joints"]] == list(robot.joint_names)
    assert [j["index"] for j in facts["joints"]] == list(range(28))


def test_root_link_matches_facts(robot: RobotModel, facts: dict) -> None:
    root = facts["root"]
    inertia = robot.model.inertias[1]
    assert inertia.mass == pytest.approx(root["mass"], abs=1e-12)
    np.testing.assert_allclose(inertia.lever, root["com"], atol=1e-12)
    np.testing.assert_allclose(inertia.inertia, inertia_matrix(root["inertia"]), atol=1e-12)


@pytest.mark.parametrize("index", range(28))
def test_joint_matches_facts(robot: RobotModel, facts: dict, index: int) -> None:
    fj = facts["joints"][index]
    model = robot.model
    name = fj["name"]
    jid = model.getJointId(name)
    assert jid < model.njoints, name
    # parent
    parent = model.names[model.parents[jid]]  # the MJCF's free joint is named "root", as the facts' root
    assert parent == fj["parent"], name
    # origin: a plain offset, no rotation
    placement = model.jointPlacements[jid]
    np.testing.assert_allclose(placement.translation, fj["origin"], atol=1e-12, err_msg=name)
    np.testing.assert_allclose(placement.rotation, np.eye(3), atol=1e-12, err_msg=name)
    # axis: the joint's motion subspace is a pure rotation about it
    jdata = model.joints[jid].createData()
    model.joints[jid].calc(jdata, pin.neutral(model))
    S = np.asarray(jdata.S).reshape(6)
    np.testing.assert_allclose(S[:3], 0.0, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(S[3:], fj["axis"], atol=1e-12, err_msg=name)
    # limits, torque (effort = the manual's peak torque), velocity
    i = robot.joint_index(name)
    assert robot.lower[i] == pytest.approx(fj["limits"][0], abs=1e-9), name
    assert robot.upper[i] == pytest.approx(fj["limits"][1], abs=1e-9), name
    assert robot.effort_limit[i] == pytest.approx(fj["effort"]["peak"], abs=1e-12), name
    if fj.get("velocity") is not None:
        assert robot.velocity_limit[i] == pytest.approx(fj["velocity"], abs=1e-12), name
    # position at the zero pose (facts' world origin = sole midpoint; pelvis at root_origin)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    root_origin = np.array(facts["conventions"]["root_origin_in_world_at_zero_pose"])
    pos = data.oMi[jid].translation + root_origin
    np.testing.assert_allclose(pos, fj["position_zero_pose"], atol=1e-12, err_msg=name)
    # link: mass, CoM, inertia (the body frame of the link hangs on this joint)
    link = fj["link"]
    assert model.existFrame(link["name"]), link["name"]
    assert model.frames[model.getFrameId(link["name"])].parentJoint == jid
    inertia = model.inertias[jid]
    if link["mass"] > 0:
        assert inertia.mass == pytest.approx(link["mass"], abs=1e-12), name
        np.testing.assert_allclose(inertia.lever, link["com"], atol=1e-12, err_msg=name)
        np.testing.assert_allclose(inertia.inertia, inertia_matrix(link["inertia"]), atol=1e-12, err_msg=name)
    else:  # a massless link of the facts: MuJoCo needs a negligible placeholder
        assert 0 < inertia.mass <= PLACEHOLDER_MASS, name
        assert np.max(np.abs(inertia.inertia)) <= 1e-9, name


def test_frames_match_facts(robot: RobotModel, facts: dict) -> None:
    """Every site of the facts that the model carries sits on the right link at the right offset."""
    model = robot.model
    link_joint = {j["link"]["name"]: j["name"] for j in facts["joints"]}
    link_joint[facts["root"]["name"]] = "root"
    required = {"l_sole", "r_sole", "l_hand_tip", "r_hand_tip", "head_top", "imu"}
    required |= set(facts["contact"]["force_sensors"]["frames"])
    checked = set()
    for f in facts["frames"]:
        if not model.existFrame(f["name"]):
            continue
        frame = model.frames[model.getFrameId(f["name"])]
        assert model.names[frame.parentJoint] == link_joint[f["link"]], f["name"]
        np.testing.assert_allclose(frame.placement.translation, f["pos"], atol=1e-12, err_msg=f["name"])
        np.testing.assert_allclose(frame.placement.rotation, np.eye(3), atol=1e-12, err_msg=f["name"])
        checked.add(f["name"])
    assert required <= checked, required - checked


def test_feet_config_matches_facts(robot: RobotModel, facts: dict) -> None:
    sole = facts["contact"]["sole"]
    assert robot.sole_size == pytest.approx((sole["length"], sole["width"]), abs=1e-12)
    expected = np.array([[0.0415, -0.0235], [0.0415, 0.0235], [-0.0415, -0.0235], [-0.0415, 0.0235]])
    for side in ("left", "right"):
        np.testing.assert_allclose(robot.feet[side].sensor_xy, expected, atol=1e-12)
    assert robot.imu_frame == "imu"


# --- Pinocchio against MuJoCo ----------------------------------------------------------------


def mujoco_points(mj, q: np.ndarray) -> dict[str, np.ndarray]:
    model, data = mj
    data.qpos[:] = 0.0
    data.qpos[3] = 1.0  # free joint at the identity: MuJoCo quaternion wxyz = (1, 0, 0, 0)
    data.qpos[7:] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    out = {name: data.site(name).xpos.copy() for name in POINT_SITES}
    out |= {name + "_R": data.site(name).xmat.reshape(3, 3).copy() for name in POINT_SITES}
    # subtree_com[0] belongs to the world body: take the pelvis subtree (the whole robot).
    out["com"] = data.subtree_com[model.body("pelvis").id].copy()
    mass = model.body_mass
    out["com_xipos"] = (mass[:, None] * data.xipos).sum(axis=0) / mass.sum()
    return out


def test_pinocchio_mujoco_agree(robot: RobotModel, mj, random_postures) -> None:
    kin = Kinematics(robot)
    postures = [np.zeros(robot.n), robot.posture("stance"), *random_postures(robot, 10, seed=7)]
    worst = 0.0
    for q in postures:
        kin.update(q)
        ref = mujoco_points(mj, q)
        for name in POINT_SITES:
            R, p = kin.world_pose(name)
            err = float(np.max(np.abs(p - ref[name])))
            worst = max(worst, err)
            assert err < 1e-6, (name, err)
            np.testing.assert_allclose(R, ref[name + "_R"], atol=1e-9, err_msg=name)
        for key in ("com", "com_xipos"):
            err = float(np.max(np.abs(kin.world_com() - ref[key])))
            worst = max(worst, err)
            assert err < 1e-6, (key, err)
    print(f"max Pinocchio-MuJoCo disagreement: {worst:.3e} m")


def test_pinocchio_mujoco_quaternion_orders(robot: RobotModel, mj) -> None:
    """A non-identity base in both conventions (Pinocchio xyzw, MuJoCo wxyz) gives the same feet."""
    model, data = mj
    rng = np.random.default_rng(3)
    base = pin.SE3.Random()
    quat_xyzw = pin.Quaternion(base.rotation).coeffs()  # x, y, z, w
    q = rng.uniform(robot.lower, robot.upper)
    q_pin = np.concatenate([base.translation, quat_xyzw, q])
    pdata = robot.model.createData()
    pin.framesForwardKinematics(robot.model, pdata, q_pin)
    data.qpos[:3] = base.translation
    data.qpos[3:7] = [quat_xyzw[3], quat_xyzw[0], quat_xyzw[1], quat_xyzw[2]]
    data.qpos[7:] = q
    mujoco.mj_kinematics(model, data)
    for name in POINT_SITES:
        np.testing.assert_allclose(
            pdata.oMf[robot.model.getFrameId(name)].translation, data.site(name).xpos, atol=1e-9
        )
