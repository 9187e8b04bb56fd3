"""The MuJoCo scene of a robot (floor, light, cameras, sole pads) and the small types the
simulation shares: `SimulationError`, `Push`."""

from __future__ import annotations

import os
import sys

if sys.platform.startswith("linux") and not (
    os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
):
    os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering without a display

from dataclasses import dataclass

import mujoco
import numpy as np

from wbc.exceptions import ModelError, WbcError
from wbc.model.robot import SIDES, RobotModel

OFFSCREEN_MAX = (1920, 1080)  # largest offscreen frame [px]
FLOOR_GEOM = "floor"  # the floor geom's name


class SimulationError(WbcError):
    """A simulation request is wrong (bad push, bad time step, no display, no renderer)."""


@dataclass(frozen=True)
class Push:
    """A constant force [N] (world frame) at the torso CoM from ``start`` for ``duration`` [s]."""

    force: np.ndarray
    start: float
    duration: float

    @property
    def end(self) -> float:
        """End time [s]."""
        return self.start + self.duration

    @property
    def impulse(self) -> np.ndarray:
        """Impulse [N·s]."""
        return self.force * self.duration


def _lookat_quat(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) of a camera at ``eye`` looking at ``target``, z up."""
    back = eye - target
    back = back / np.linalg.norm(back)
    right = np.cross([0.0, 0.0, 1.0], back)
    right = right / np.linalg.norm(right)
    up = np.cross(back, right)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([right, up, back]).ravel())
    return quat


def build_scene(robot: RobotModel, friction: float = 0.8) -> mujoco.MjSpec:
    """The robot's MJCF with a floor (sliding friction ``friction``), a light and cameras.

    Cameras: ``track`` (3/4 front view) and ``side`` (from the robot's right, x forward to the
    right of the image), both following the robot's CoM.
    """
    try:
        spec = mujoco.MjSpec.from_file(str(robot.model_path))
    except Exception as exc:  # MuJoCo raises a bare ValueError/Exception on a bad file
        raise ModelError(f"MuJoCo cannot load {robot.model_path}: {exc}") from None
    pads = pad_names(robot)
    foot_bodies = set()
    for geom in spec.geoms:
        if geom.name in pads:
            foot_bodies.add(geom.parent.name)
    # Every non-foot geom collides with the floor only (contype 2 against the floor's
    # conaffinity 2, conaffinity 0 so no self-collision); pads keep contype 1.
    for geom in spec.geoms:
        if geom.name not in pads and geom.parent.name not in foot_bodies and geom.contype == 0:
            geom.contype = 2
            geom.conaffinity = 0

    spec.visual.global_.offwidth = OFFSCREEN_MAX[0]
    spec.visual.global_.offheight = OFFSCREEN_MAX[1]
    spec.visual.headlight.ambient = [0.3, 0.3, 0.3]
    spec.add_texture(
        name="floor_grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        width=256,
        height=256,
        rgb1=[0.55, 0.6, 0.65],
        rgb2=[0.4, 0.45, 0.5],
    )
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        width=64,
        height=64,
        rgb1=[0.6, 0.75, 0.9],
        rgb2=[0.1, 0.15, 0.2],
    )
    material = spec.add_material(name="floor_grid", texrepeat=[10, 10], texuniform=True)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor_grid"

    world = spec.worldbody
    world.add_geom(
        name=FLOOR_GEOM,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 0.05],
        contype=0,
        conaffinity=3,  # pads (contype 1) and the rest of the robot (contype 2)
        condim=3,
        priority=1,  # the floor's friction wins over the pads' in every contact
        friction=[friction, 0.005, 0.0001],
        material="floor_grid",
    )
    world.add_light(
        name="sun",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        pos=[0.5, -0.5, 2.0],
        dir=[-0.3, 0.3, -1.0],
        diffuse=[0.7, 0.7, 0.7],
        castshadow=True,
    )
    base = spec.bodies[1] if len(spec.bodies) > 1 else world
    target = np.array([0.0, 0.0, -0.05])
    for name, eye in (("track", [0.75, -0.6, 0.12]), ("side", [0.0, -1.0, 0.0])):
        eye_arr = np.array(eye)
        base.add_camera(
            name=name,
            mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
            pos=eye_arr,
            quat=_lookat_quat(eye_arr, target),
            fovy=45.0,
        )
    return spec


def pad_names(robot: RobotModel) -> set[str]:
    names: set[str] = set()
    for side in SIDES:
        names.update(side_pads(robot, side))
    return names


def side_pads(robot: RobotModel, side: str) -> tuple[str, ...]:
    frames = robot.feet[side].sensor_frames
    if not frames:
        raise ModelError(
            f"foot {side!r} of {robot.name} gives sensor positions, not frames: the simulation "
            "needs sensor frame names to find the contact pads"
        )
    return tuple(name.replace("fsr", "pad") for name in frames)


@dataclass(frozen=True)
class SceneIndex:
    """Where a robot's parts are in its compiled MuJoCo model: joint position/velocity
    addresses and actuators (``robot.joint_names`` order) with their control ranges, the floor
    geom, the pad slot of every geom (-1: not a pad; one extra last entry, -1), each side's
    slice of the pad vector, the torso body and the IMU sensors' data slices (None: absent)."""

    qadr: np.ndarray
    vadr: np.ndarray
    act: np.ndarray
    ctrl_lo: np.ndarray
    ctrl_hi: np.ndarray
    floor: int
    pad_slot: np.ndarray
    side_slices: dict[str, slice]
    n_pads: int
    torso: int
    imu_gyro: slice | None
    imu_accel: slice | None


def scene_index(m: mujoco.MjModel, robot: RobotModel) -> SceneIndex:
    """The `SceneIndex` of ``robot`` in ``m``; ModelError names a part that is missing."""

    def obj_id(kind: mujoco.mjtObj, name: str, what: str) -> int:
        i = mujoco.mj_name2id(m, kind, name)
        if i < 0:
            raise ModelError(f"{what} {name!r} is not in the MuJoCo model {robot.model_path}")
        return i

    jids = [obj_id(mujoco.mjtObj.mjOBJ_JOINT, j, "joint") for j in robot.joint_names]
    qadr = np.array([m.jnt_qposadr[j] for j in jids])
    vadr = np.array([m.jnt_dofadr[j] for j in jids])
    act_of_joint = {
        int(m.actuator_trnid[a, 0]): a
        for a in range(m.nu)
        if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
    }
    missing = [robot.joint_names[k] for k, j in enumerate(jids) if j not in act_of_joint]
    if missing:
        raise ModelError(f"joints without a position actuator in the MJCF: {', '.join(missing)}")
    act = np.array([act_of_joint[j] for j in jids])
    lo, hi = m.actuator_ctrlrange[act].T
    limited = m.actuator_ctrllimited[act].astype(bool)

    floor = obj_id(mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM, "geom")
    pad_slot = np.full(m.ngeom + 1, -1, dtype=int)
    side_slices: dict[str, slice] = {}
    slot = 0
    for side in SIDES:
        pads = side_pads(robot, side)
        for pad in pads:
            pad_slot[obj_id(mujoco.mjtObj.mjOBJ_GEOM, pad, "pad geom")] = slot
            slot += 1
        side_slices[side] = slice(slot - len(pads), slot)

    torso = robot.torso_frame or "torso"
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, torso)
    if body < 0:
        site = obj_id(mujoco.mjtObj.mjOBJ_SITE, torso, "torso body or site")
        body = int(m.site_bodyid[site])
    return SceneIndex(qadr, vadr, act, np.where(limited, lo, -np.inf), np.where(limited, hi, np.inf),
                      floor, pad_slot, side_slices, slot, body,
                      _imu_sensor(m, robot, mujoco.mjtSensor.mjSENS_GYRO),
                      _imu_sensor(m, robot, mujoco.mjtSensor.mjSENS_ACCELEROMETER))


def _imu_sensor(m: mujoco.MjModel, robot: RobotModel, kind: mujoco.mjtSensor) -> slice | None:
    site = -1
    if robot.imu_frame:
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, robot.imu_frame)
    for s in range(m.nsensor):
        if m.sensor_type[s] == kind and (site < 0 or m.sensor_objid[s] == site):
            adr = int(m.sensor_adr[s])
            return slice(adr, adr + 3)
    return None
