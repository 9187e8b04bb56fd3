"""MuJoCo simulation of a robot behind `wbc.interface.RobotInterface`.

The only module of wbc that imports MuJoCo. `MujocoRobot` builds a scene around the robot's
MJCF (a floor plane, a light, tracking cameras), holds joint position references, reads the
sole force sensors from the contacts, applies scheduled pushes to the torso and offers ground
truth (base pose, torso height and tilt, CoM) for logs and fall detection. `VideoRecorder`
writes an MP4 (imageio + imageio-ffmpeg); `launch_viewer` opens the
interactive viewer where a display exists.

Servo model (from the MJCF, simulation only): each DC joint is a MuJoCo position actuator,
``τ = kp (q_ref − q)`` with kp = 50 N·m/rad, plus joint damping 2 N·m·s/rad and rotor
armature 0.005 kg·m², the torque limited to the manual's peak torque (``actuatorfrcrange``);
the RC-servo joints (neck, wrists, grippers) get kp = 5, damping 0.2 and armature 0.0005,
sized to their ten times smaller torques. Why: a first simulation with kp = 30 and low damping
swayed as a whole at ≈ 0.8 Hz with a damping ratio ≈ 0.06; kp = 50 with damping 2 removed that
(``shared/docs/method.md``). A position servo with a finite kp sags under gravity: the encoders
lag the command by ``τ_gravity / kp`` (a few mrad at the stance).

Contact model: each sole touches the floor through four 4 mm sphere pads, one under each force
sensor, so the sensor reading of a pad is the sum of the normal forces of its floor contacts
(``mj_contactForce``; the first axis of a contact frame is the normal). Readings of one `step`
are the forces of the last physics step's constraint solve; ``q``/``dq`` are the state after it.
The robot's other geoms collide with the floor only (never with each other) so that a fall
lands on the floor; the feet's own geoms never touch it, so every foot load goes through a pad.
"""

from __future__ import annotations

import os
import sys

if sys.platform.startswith("linux") and not (
    os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
):
    os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering without a display

import math
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from wbc import kernels
from wbc.exceptions import ModelError, WbcError
from wbc.interface import RobotState
from wbc.model.robot import SIDES, RobotModel
from wbc.sim.plant import PlantProfile, force_bias, lag_gain, perturb_bodies, sensor_errors
from wbc.validation import real

__all__ = [
    "FALL_HEIGHT_RATIO",
    "FALL_TILT",
    "MujocoRobot",
    "Push",
    "SimulationError",
    "VideoRecorder",
    "build_scene",
    "launch_viewer",
]

FALL_HEIGHT_RATIO = 0.6
"""`MujocoRobot.fell`: fallen when the torso CoM is below this fraction of its initial height."""
FALL_TILT = 0.8
"""`MujocoRobot.fell`: fallen when the torso z-axis is further than this from vertical [rad]."""

_FLOOR = "floor"
_CLIP_TOL = 1e-9  # [rad] a command this close to a limit is not counted as clipped
_OFFSCREEN = (1920, 1080)  # largest offscreen frame [px]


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
    pads = _pad_names(robot)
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

    spec.visual.global_.offwidth = _OFFSCREEN[0]
    spec.visual.global_.offheight = _OFFSCREEN[1]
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
        name=_FLOOR,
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


def _pad_names(robot: RobotModel) -> set[str]:
    names: set[str] = set()
    for side in SIDES:
        names.update(_side_pads(robot, side))
    return names


def _side_pads(robot: RobotModel, side: str) -> tuple[str, ...]:
    frames = robot.feet[side].sensor_frames
    if not frames:
        raise ModelError(
            f"foot {side!r} of {robot.name} gives sensor positions, not frames: the simulation "
            "needs sensor frame names to find the contact pads"
        )
    return tuple(name.replace("fsr", "pad") for name in frames)


def _view_or_index(array: np.ndarray, index: np.ndarray) -> np.ndarray | None:
    """``array[index]`` as a view when ``index`` is a contiguous ascending range, else None."""
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return array[int(index[0]) : int(index[0]) + index.size]
    return None


class MujocoRobot:
    """A simulated robot implementing `wbc.interface.RobotInterface`.

    ``friction``: floor sliding friction; ``plant``: how the simulated robot departs from the
    ideal plant (`wbc.sim.plant.PlantProfile`; None: ideal): model error applied to the
    simulated bodies before compiling (from ``model_error_seed``, default ``seed``), command
    delay, encoder quantisation, force lag, bias and noise; ``force_noise_std`` [N] and
    ``encoder_noise_std`` [rad]: Gaussian noise on each force reading and encoder angle, from
    ``seed``, added to the profile's (independent: the force noise stds add in quadrature);
    ``physics_dt`` ≤ 1 ms: the physics step [s]; ``control_dt``: the control period [s], a
    whole multiple of ``physics_dt``. Starts at the keyframe ``robot.default_posture`` if the
    model has it (else the model's first keyframe): call `settle` before measuring anything.
    ``jit``: read the pad forces and write the command with the compiled kernels of
    ``wbc.kernels`` (None: when numba is available); False is the reference path
    (``mj_contactForce`` per contact, NumPy): both give the same readings bit for bit.

    Per tick the sensors are read once into preallocated buffers (through views into
    ``mjData``, built once) and `read` hands out copies of them, so a `RobotState` is the
    caller's to keep or modify. Ground truth (`true_forces`, `com_world`, ...) is the simulated
    robot's, without the profile's sensor errors.
    """

    def __init__(
        self,
        robot: RobotModel,
        *,
        friction: float = 0.8,
        force_noise_std: float = 0.0,
        encoder_noise_std: float = 0.0,
        seed: int = 0,
        physics_dt: float = 0.001,
        control_dt: float = 0.001,
        jit: bool | None = None,
        plant: PlantProfile | None = None,
        model_error_seed: int | None = None,
    ) -> None:
        friction = real(friction, "friction", SimulationError, minimum=0.0, strict=True)
        physics_dt = real(physics_dt, "physics_dt", SimulationError)
        control_dt = real(control_dt, "control_dt", SimulationError)
        self._force_noise = real(force_noise_std, "force_noise_std", SimulationError, minimum=0.0, unit="N")
        self._encoder_noise = real(encoder_noise_std, "encoder_noise_std", SimulationError, minimum=0.0,
                                   unit="rad")
        if plant is None:
            plant = PlantProfile.ideal()
        elif not isinstance(plant, PlantProfile):
            raise SimulationError(f"plant must be a wbc.sim.plant.PlantProfile, got {plant!r:.60}")
        self.plant = plant
        self._force_noise = math.hypot(self._force_noise, plant.force_noise_std)
        if not 0 < physics_dt <= 0.001 + 1e-12:
            raise SimulationError(f"physics_dt must be in (0, 0.001] s, got {physics_dt}")
        n_sub = round(control_dt / physics_dt)
        if n_sub < 1 or abs(n_sub * physics_dt - control_dt) > 1e-9:
            raise SimulationError(
                f"control_dt ({control_dt} s) must be a whole multiple of physics_dt ({physics_dt} s)"
            )
        self.robot = robot
        self.seed = int(seed)
        self.friction = friction
        self.spec = build_scene(robot, friction)
        self.model_error_seed = int(seed if model_error_seed is None else model_error_seed)
        #: per body, the model error applied to the simulated robot (empty: none)
        self.model_changes = perturb_bodies(self.spec, plant.model_error, self.model_error_seed)
        try:
            self.model: mujoco.MjModel = self.spec.compile()
        except Exception as exc:
            raise ModelError(f"MuJoCo cannot compile the scene of {robot.model_path}: {exc}") from None
        self.model.opt.timestep = physics_dt
        self.data = mujoco.MjData(self.model)
        self._physics_dt = physics_dt
        self._n_sub = n_sub
        self._dt = n_sub * physics_dt
        m = self.model

        def obj_id(kind: mujoco.mjtObj, name: str, what: str) -> int:
            i = mujoco.mj_name2id(m, kind, name)
            if i < 0:
                raise ModelError(f"{what} {name!r} is not in the MuJoCo model {robot.model_path}")
            return i

        jids = [obj_id(mujoco.mjtObj.mjOBJ_JOINT, j, "joint") for j in robot.joint_names]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jids])
        self._vadr = np.array([m.jnt_dofadr[j] for j in jids])
        act_of_joint = {
            int(m.actuator_trnid[a, 0]): a
            for a in range(m.nu)
            if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
        }
        missing = [robot.joint_names[k] for k, j in enumerate(jids) if j not in act_of_joint]
        if missing:
            raise ModelError(f"joints without a position actuator in the MJCF: {', '.join(missing)}")
        self._act = np.array([act_of_joint[j] for j in jids])
        lo, hi = m.actuator_ctrlrange[self._act].T
        limited = m.actuator_ctrllimited[self._act].astype(bool)
        self._ctrl_lo = np.where(limited, lo, -np.inf)
        self._ctrl_hi = np.where(limited, hi, np.inf)

        self._floor = obj_id(mujoco.mjtObj.mjOBJ_GEOM, _FLOOR, "geom")
        # _pad_slot[geom] = index of the pad in the flat (left sensors, right sensors) vector,
        # -1 for other geoms; the extra last entry maps "no pad" (-1) to -1.
        self._pad_slot = np.full(m.ngeom + 1, -1, dtype=int)
        self._side_slices: dict[str, slice] = {}
        slot = 0
        for side in SIDES:
            pads = _side_pads(robot, side)
            for pad in pads:
                self._pad_slot[obj_id(mujoco.mjtObj.mjOBJ_GEOM, pad, "pad geom")] = slot
                slot += 1
            self._side_slices[side] = slice(slot - len(pads), slot)
        self._n_pads = slot
        self._force_buf = np.zeros(6)
        self._jit = kernels.resolve(jit)
        self._pyramidal = bool(m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL)

        torso = robot.torso_frame or "torso"
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, torso)
        if body < 0:
            site = obj_id(mujoco.mjtObj.mjOBJ_SITE, torso, "torso body or site")
            body = int(m.site_bodyid[site])
        self._torso = body
        self._imu_gyro = self._imu_sensor(mujoco.mjtSensor.mjSENS_GYRO)
        self._imu_accel = self._imu_sensor(mujoco.mjtSensor.mjSENS_ACCELEROMETER)
        self._base_free = m.njnt > 0 and m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
        self._init_buffers()

        keys = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_KEY, k) for k in range(m.nkey)]
        self._default_key = robot.default_posture if robot.default_posture in keys else None
        if self._default_key is None and keys:
            self._default_key = keys[0]
        self.reset(self._default_key)

    def _init_buffers(self) -> None:
        """The per-tick buffers and the views into ``mjData`` they are filled from (stable:
        MjData never reallocates its arrays)."""
        d = self.data
        n = self.robot.n
        self._qpos_view = _view_or_index(d.qpos, self._qadr)
        self._qvel_view = _view_or_index(d.qvel, self._vadr)
        self._ctrl_view = _view_or_index(d.ctrl, self._act)
        self._ctrl = d.ctrl
        sd = d.sensordata
        self._gyro_view = None if self._imu_gyro is None else sd[self._imu_gyro]
        self._accel_view = None if self._imu_accel is None else sd[self._imu_accel]
        self._torso_xipos = d.xipos[self._torso]
        self._torso_xmat = d.xmat[self._torso]
        self._torso_xfrc = d.xfrc_applied[self._torso]
        self._q = np.zeros(n)
        self._dq = np.zeros(n)
        self._flat = np.zeros(self._n_pads)
        self._sides = tuple((side, self._flat[sl]) for side, sl in self._side_slices.items())
        self._truth = np.zeros(self._n_pads)
        self._truth_sides = tuple((side, self._truth[sl]) for side, sl in self._side_slices.items())
        self._gyro = np.zeros(3)
        self._accel = np.zeros(3)
        self._t = 0.0
        self._fresh = False
        scale = []  # the noise std of each noisy reading, in the order they are drawn
        if self._encoder_noise > 0:
            scale += [self._encoder_noise] * n
        self._noise_q = len(scale)
        if self._force_noise > 0:
            scale += [self._force_noise] * self._n_pads
        self._noise_scale = np.array(scale)
        self._noise = np.zeros(len(scale)) if scale else None
        plant = self.plant
        self._delay = plant.command_delay
        self._fifo = np.zeros((self._delay, n))  # the commands on their way to the servos
        self._fifo_head = 0
        self._fifo_filled = 0
        self._pending = np.zeros(n)
        self._identity = np.arange(n)
        self._quantum = plant.encoder_resolution
        self._lag_a = lag_gain(plant.force_lag, self._dt)
        self._lag_y = np.zeros(self._n_pads)
        self._lag_tmp = np.zeros(self._n_pads)
        self._lag_started = False
        self._bias = force_bias(plant.force_bias_std, self._n_pads, self.seed)
        self._has_bias = plant.force_bias_std > 0
        # a lagged reading depends on every tick's force, so it is sampled after every step
        self._eager = self._lag_a < 1.0
        self._noise_or_empty = np.zeros(0) if self._noise is None else self._noise
        self._plant_kernel = self._jit and (
            self._lag_a < 1.0 or self._has_bias or self._quantum > 0.0)

    def _imu_sensor(self, kind: mujoco.mjtSensor) -> slice | None:
        m = self.model
        site = -1
        if self.robot.imu_frame:
            site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, self.robot.imu_frame)
        for s in range(m.nsensor):
            if m.sensor_type[s] == kind and (site < 0 or m.sensor_objid[s] == site):
                adr = int(m.sensor_adr[s])
                return slice(adr, adr + 3)
        return None

    # --- RobotInterface -------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Control period [s]."""
        return self._dt

    @property
    def physics_dt(self) -> float:
        """Physics step [s]."""
        return self._physics_dt

    @property
    def n_substeps(self) -> int:
        """Physics steps per control period."""
        return self._n_sub

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, the order of every joint vector."""
        return self.robot.joint_names

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    @property
    def q_ref(self) -> np.ndarray:
        """The reference the servos hold now [rad], after clipping (a copy)."""
        if self._ctrl_view is not None:
            return self._ctrl_view.copy()
        return self.data.ctrl[self._act].copy()

    @property
    def clipped_commands(self) -> int:
        """Number of `command` calls in which at least one joint was outside its range."""
        return self._clipped_commands

    @property
    def clipped_per_joint(self) -> np.ndarray:
        """Per joint, how many `command` calls clipped it."""
        return self._clipped_per_joint.copy()

    def read(self) -> RobotState:
        """Sensor readings after the last step; the same (noise included) until the next step.

        Every call returns fresh copies (the caller may keep or modify them). ``dq`` is the
        simulated joint velocity (exact; a real driver estimates it).
        """
        if not self._fresh:
            self._sample()
        (left, fl), (right, fr) = self._sides
        return RobotState(
            self._t, self._q.copy(), self._dq.copy(), {left: fl.copy(), right: fr.copy()},
            self._gyro.copy(), self._accel.copy(),
        )  # fmt: skip

    def _sample(self) -> None:
        """Fill the reading buffers from the state after the last step (once per step)."""
        d = self.data
        q = self._q
        if self._qpos_view is not None:
            np.copyto(q, self._qpos_view)
        else:
            np.take(d.qpos, self._qadr, out=q)
        flat = self._flat
        self._pad_forces(flat)
        noise = self._noise
        if noise is not None:
            # one draw, encoders then pads: the same stream as one draw per vector and per foot
            self._rng.standard_normal(out=noise)
            noise *= self._noise_scale
        if self._plant_kernel:  # the plant's sensor errors in one compiled call
            sensor_errors(flat, self._lag_y, self._lag_started, self._lag_a, self._bias,
                          self._noise_or_empty, self._noise_q, q, self._quantum)
            self._lag_started = True
        else:
            self._sensor_errors(flat, q, noise)
        if self._qvel_view is not None:
            np.copyto(self._dq, self._qvel_view)
        else:
            np.take(d.qvel, self._vadr, out=self._dq)
        if self._gyro_view is not None:
            np.copyto(self._gyro, self._gyro_view)
        if self._accel_view is not None:
            np.copyto(self._accel, self._accel_view)
        self._t = float(d.time)
        self._fresh = True

    def _sensor_errors(self, flat: np.ndarray, q: np.ndarray, noise: np.ndarray | None) -> None:
        """Force lag, bias and noise, encoder noise and quantisation (NumPy, the reference of
        `wbc.sim.plant.sensor_errors`)."""
        if self._lag_a < 1.0:
            y = self._lag_y
            if self._lag_started:
                np.subtract(flat, y, out=self._lag_tmp)
                self._lag_tmp *= self._lag_a
                y += self._lag_tmp
            else:  # the first reading after a reset: the sensor starts settled
                np.copyto(y, flat)
                self._lag_started = True
            np.copyto(flat, y)
        if self._has_bias:
            flat += self._bias
        if noise is not None:
            k = self._noise_q
            if k:
                q += noise[:k]
            if k < noise.size:
                flat += noise[k:]
        if self._quantum > 0.0:  # the encoder counts whole steps (after the encoder noise)
            q /= self._quantum
            np.rint(q, out=q)
            q *= self._quantum

    def command(self, q_ref: ArrayLike) -> None:
        """Joint position references [rad], shape (n,); outside the range they are clipped.

        With the plant's command delay d > 0 the reference reaches the servos d ticks later
        (a FIFO; until it fills the servos hold what they held); it is checked and clipped now.
        """
        if self._delay:
            self._command_delayed(q_ref)
            return
        if (
            self._jit and type(q_ref) is np.ndarray and q_ref.dtype == np.float64
            and q_ref.shape == self._q.shape
        ):
            out = kernels.command_clip(q_ref, self._ctrl_lo, self._ctrl_hi, _CLIP_TOL, self._ctrl,
                                       self._act, self._clipped_per_joint)
            if out >= 0:
                if out:
                    self._clipped_commands += 1
                return
        q = self.robot.check_q(q_ref, "q_ref")  # raises on a wrong shape or NaN/inf
        out_mask = (q < self._ctrl_lo - _CLIP_TOL) | (q > self._ctrl_hi + _CLIP_TOL)
        if out_mask.any():
            self._clipped_commands += 1
            self._clipped_per_joint += out_mask
        self.data.ctrl[self._act] = np.clip(q, self._ctrl_lo, self._ctrl_hi)

    def _command_delayed(self, q_ref: ArrayLike) -> None:
        """`command` through the FIFO of the command delay: clip into ``_pending``, then send
        the oldest queued reference to the servos once the FIFO is full."""
        pending = self._pending
        out = -1
        if (
            self._jit and type(q_ref) is np.ndarray and q_ref.dtype == np.float64
            and q_ref.shape == pending.shape
        ):
            out = kernels.command_clip(q_ref, self._ctrl_lo, self._ctrl_hi, _CLIP_TOL, pending,
                                       self._identity, self._clipped_per_joint)
        if out < 0:
            q = self.robot.check_q(q_ref, "q_ref")
            out_mask = (q < self._ctrl_lo - _CLIP_TOL) | (q > self._ctrl_hi + _CLIP_TOL)
            out = int(np.count_nonzero(out_mask))
            self._clipped_per_joint += out_mask
            np.clip(q, self._ctrl_lo, self._ctrl_hi, out=pending)
        if out:
            self._clipped_commands += 1
        slot = self._fifo[self._fifo_head]
        if self._fifo_filled == self._delay:  # the oldest reference reaches the servos now
            if self._ctrl_view is not None:
                np.copyto(self._ctrl_view, slot)
            else:
                self.data.ctrl[self._act] = slot
        else:
            self._fifo_filled += 1
        np.copyto(slot, pending)
        self._fifo_head = (self._fifo_head + 1) % self._delay

    def step(self) -> None:
        """Advance one control period (``n_substeps`` physics steps), applying due pushes."""
        m, d = self.model, self.data
        if self._n_sub == 1 and not self._pushes:
            mujoco.mj_step(m, d)
        else:
            for _ in range(self._n_sub):
                if self._pushes:
                    self._apply_pushes()
                mujoco.mj_step(m, d)
        self._fresh = False
        if self._eager:
            self._sample()

    # --- scenario helpers -------------------------------------------------------------------
    def reset(self, posture: str | None = "stance") -> None:
        """Put the robot at keyframe ``posture`` (soles on the floor), at rest, t = 0.

        Clears pushes, clip counters and the noise generator (re-seeded). The servos hold the
        keyframe's joint angles.
        """
        m, d = self.model, self.data
        key = self._default_key if posture is None else posture
        kid = -1 if key is None else mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, key)
        if kid < 0:
            keys = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_KEY, k) for k in range(m.nkey)]
            raise ModelError(
                f"unknown keyframe {posture!r} in {self.robot.model_path}; "
                f"keyframes: {', '.join(keys) or 'none'}"
            )
        mujoco.mj_resetDataKeyframe(m, d, kid)
        d.qvel[:] = 0.0
        d.xfrc_applied[:] = 0.0
        ctrl = np.zeros(m.nu)
        for a in range(m.nu):
            if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
                ctrl[a] = d.qpos[m.jnt_qposadr[m.actuator_trnid[a, 0]]]
        d.ctrl[:] = np.clip(ctrl, m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1])
        mujoco.mj_forward(m, d)
        self._posture_key = key
        self._posture = d.qpos[self._qadr].copy()
        self._pushes: list[Push] = []
        self._clipped_commands = 0
        self._clipped_per_joint = np.zeros(self.robot.n, dtype=int)
        self._rng = np.random.default_rng(self.seed)
        self._fresh = False
        self._fifo_head = 0
        self._fifo_filled = 0
        self._lag_started = False
        self.initial_torso_height = self.torso_height()

    def posture(self) -> np.ndarray:
        """Joint angles of the keyframe of the last `reset` [rad] (a copy)."""
        return self._posture.copy()

    def settle(self, seconds: float = 1.0, *, base_damping: float = 5.0) -> None:
        """Hold the reset posture for ``seconds`` [s] so the robot comes to rest on its pads.

        While settling, the floating base gets viscous damping ``base_damping`` [N·s/m and
        N·m·s/rad, against the world], removed afterwards: it calms the ≈ 1 Hz whole-body
        sway that the drop onto the pads excites (damping ratio ≈ 0.3 without it) and cannot
        change the rest posture, which is static. 0 settles on the servos alone.
        """
        base_damping = real(base_damping, "base_damping", SimulationError, minimum=0.0)
        self.command(self._posture)
        saved = self.model.dof_damping[:6].copy()
        if self._base_free:
            self.model.dof_damping[:6] = base_damping
        try:
            self.run(seconds)
        finally:
            if self._base_free:
                self.model.dof_damping[:6] = saved

    def run(self, seconds: float) -> None:
        """Step for ``seconds`` [s] with the current command."""
        seconds = real(seconds, "seconds", SimulationError, minimum=0.0, unit="s")
        for _ in range(round(seconds / self._dt)):
            self.step()

    def push(self, force_xyz: ArrayLike, start: float | None = None, duration: float = 0.1) -> Push:
        """Schedule a force [N] (world frame) at the torso CoM from ``start`` [s, sim time;
        default now] for ``duration`` [s]. Pushes add up; `reset` clears them."""
        try:
            force = np.array(force_xyz, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise SimulationError(f"push force must be 3 numbers [N], got {force_xyz!r}") from None
        if force.shape == (2,):
            force = np.append(force, 0.0)
        if force.shape != (3,) or not np.isfinite(force).all():
            raise SimulationError(f"push force must be 3 finite numbers [N], got {force_xyz!r}")
        t0 = self.time if start is None else real(start, "push start", SimulationError, unit="s")
        duration = real(duration, "push duration", SimulationError, minimum=0.0, strict=True, unit="s")
        if t0 + duration <= self.time:
            raise SimulationError(f"push ends at {t0 + duration} s, before now ({self.time} s)")
        p = Push(force, t0, duration)
        self._pushes.append(p)
        return p

    def _apply_pushes(self) -> None:
        t = self.data.time + 0.5 * self._physics_dt  # mid-step: whole physics steps count
        total = np.zeros(3)
        for p in self._pushes:
            if p.start <= t < p.end:
                total += p.force
        self._pushes = [p for p in self._pushes if p.end > t]
        self.data.xfrc_applied[self._torso, :3] = total
        self.data.xfrc_applied[self._torso, 3:] = 0.0

    def pushing(self) -> np.ndarray:
        """The push force applied during the last physics step [N] (world frame)."""
        return self._torso_xfrc[:3].copy()

    # --- ground truth -------------------------------------------------------------------------
    def _pad_contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """Indices of the pad-floor contacts and their pads' slots."""
        d = self.data
        if d.ncon == 0:
            empty = np.zeros(0, dtype=int)
            return empty, empty
        geom = d.contact.geom
        other = np.where(
            geom[:, 0] == self._floor, geom[:, 1], np.where(geom[:, 1] == self._floor, geom[:, 0], -1)
        )
        slots = self._pad_slot[other]
        idx = np.flatnonzero(slots >= 0)
        return idx, slots[idx]

    def _split(self, flat: np.ndarray) -> dict[str, np.ndarray]:
        return {side: flat[sl].copy() for side, sl in self._side_slices.items()}

    def _pad_forces(self, flat: np.ndarray) -> None:
        """Noise-free pad normal forces [N] into ``flat`` (all pads: left, then right)."""
        d = self.data
        if self._jit:
            con = d.contact
            kernels.pad_forces(con.geom, con.efc_address, con.dim, d.efc_force, self._floor,
                               self._pad_slot, self._pyramidal, flat)
            return
        flat[:] = 0.0
        buf = self._force_buf
        for i, slot in zip(*self._pad_contacts(), strict=True):
            mujoco.mj_contactForce(self.model, d, int(i), buf)
            flat[slot] += max(buf[0], 0.0)

    def true_forces(self) -> dict[str, np.ndarray]:
        """Noise-free pad normal forces [N], side → (4,), sensor order; never negative."""
        flat = np.zeros(self._n_pads)
        self._pad_forces(flat)
        return self._split(flat)

    def foot_loads(self) -> tuple[float, float]:
        """Noise-free total normal force [N] on the left and the right sole (ground truth)."""
        flat = self._truth
        self._pad_forces(flat)
        (_, fl), (_, fr) = self._truth_sides
        return float(fl.sum()), float(fr.sum())

    def pad_penetration(self) -> dict[str, np.ndarray]:
        """Depth of each pad into the floor [m] (≥ 0; 0 when it does not touch), sensor order."""
        flat = np.zeros(self._n_pads)
        idx, slots = self._pad_contacts()
        if idx.size:
            np.maximum.at(flat, slots, -self.data.contact.dist[idx])
        return self._split(flat)

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Floating-base position [m] and orientation quaternion (w, x, y, z), world frame."""
        if not self._base_free:
            return np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
        return self.data.qpos[:3].copy(), self.data.qpos[3:7].copy()

    def torso_height(self) -> float:
        """Height of the torso body's CoM above the floor [m]."""
        return float(self._torso_xipos[2])

    def torso_tilt(self) -> float:
        """Angle of the torso's z-axis from vertical [rad]."""
        return float(math.acos(min(1.0, max(-1.0, self._torso_xmat[8]))))

    def com_world(self) -> np.ndarray:
        """Whole-robot CoM in the world frame [m]."""
        return self.data.subtree_com[0].copy()

    def fell(
        self, height_ratio: float = FALL_HEIGHT_RATIO, max_tilt: float = FALL_TILT
    ) -> bool:
        """Fallen: torso CoM below ``height_ratio`` × its height at `reset`, or tilt >
        ``max_tilt`` [rad]."""
        return (
            self.torso_height() < height_ratio * self.initial_torso_height
            or self.torso_tilt() > max_tilt
        )

    def render(self, renderer: mujoco.Renderer, camera: str | int = "track") -> np.ndarray:
        """One RGB frame (height, width, 3) of the current state from ``camera``."""
        renderer.update_scene(self.data, camera=camera)
        return renderer.render()


def _has_display() -> bool:
    return not sys.platform.startswith("linux") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )


def _ensure_offscreen_gl() -> None:
    """Without a display, make MuJoCo's Renderer use EGL even if mujoco was imported before
    this module set MUJOCO_GL (its GL backend is chosen at import time)."""
    if _has_display() or os.environ.get("MUJOCO_GL", "egl").lower() not in ("egl", ""):
        return
    try:
        from mujoco.rendering.classic import gl_context

        if getattr(gl_context.GLContext, "__module__", "").startswith("mujoco.egl"):
            return
        from mujoco.egl import GLContext

        gl_context.GLContext = GLContext
    except (ImportError, RuntimeError, AttributeError):  # leave it; Renderer will say why
        pass


class VideoRecorder:
    """Record a `MujocoRobot` at ``fps`` frames per simulated second: call `capture` every step.

    Writes an H.264 MP4 with imageio + imageio-ffmpeg (dependencies of wbc; SimulationError
    naming what to install when they are missing). A context manager; `close` finishes the file.
    """

    def __init__(
        self,
        sim: MujocoRobot,
        path: str | Path,
        fps: int = 30,
        width: int = 640,
        height: int = 480,
        camera: str | int = "track",
    ) -> None:
        if not (isinstance(fps, int | float) and 0 < fps <= 1000):
            raise SimulationError(f"fps must be in (0, 1000], got {fps!r}")
        if not (0 < width <= _OFFSCREEN[0] and 0 < height <= _OFFSCREEN[1]):
            raise SimulationError(f"frame size must be at most {_OFFSCREEN[0]}x{_OFFSCREEN[1]} px")
        if width % 2 or height % 2:
            raise SimulationError("frame width and height must be even (H.264 needs it)")
        self.sim = sim
        self.path = Path(path)
        self.fps = float(fps)
        self.camera = camera
        _ensure_offscreen_gl()
        try:
            self._renderer = mujoco.Renderer(sim.model, height=height, width=width)
        except Exception as exc:
            raise SimulationError(
                f"cannot create a MuJoCo renderer ({exc}); without a display set MUJOCO_GL=egl "
                "before importing mujoco (wbc.sim.mujoco_backend does when DISPLAY is unset)"
            ) from None
        try:
            self._writer = _mp4_writer(self.path, self.fps)
        except SimulationError:
            self._renderer.close()
            raise
        self.output = self.path
        self.frames = 0
        self._next_t = sim.time
        self._closed = False

    def capture(self, force: bool = False) -> bool:
        """Render a frame if one is due (or ``force``); True when a frame was written."""
        if self._closed:
            raise SimulationError("this VideoRecorder is closed")
        if not force and self.sim.time < self._next_t - 1e-9:
            return False
        self._writer.append_data(self.sim.render(self._renderer, self.camera))
        self.frames += 1
        self._next_t += 1.0 / self.fps
        return True

    def close(self) -> Path:
        """Finish the video; returns its path."""
        if not self._closed:
            self._closed = True
            self._writer.close()
            self._renderer.close()
        return self.output

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def check_video_path(path: str | Path) -> None:
    """Raise SimulationError (one line: what is wrong, what to install) unless an MP4 can be
    written at ``path``: it ends in ``.mp4``, and imageio and imageio-ffmpeg with its ffmpeg
    binary are there. Cheap: call it before a long run."""
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise SimulationError(f"the video file must end in .mp4, got {path}")
    try:
        import imageio.v2  # noqa: F401
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as exc:
        raise SimulationError(
            f"writing {path.name} needs imageio and imageio-ffmpeg ({_one_line(exc)}): "
            "pip install imageio imageio-ffmpeg"
        ) from None


def _mp4_writer(path: Path, fps: float) -> Any:
    """An imageio writer of an H.264 MP4 at ``path``; SimulationError (one line) when it
    cannot write one."""
    check_video_path(path)
    import imageio.v2 as imageio

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb"):
            pass
        return imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=2)
    except (OSError, ValueError, RuntimeError) as exc:
        raise SimulationError(f"cannot write the video {path}: {_one_line(exc)}") from None


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def check_display() -> None:
    """Raise SimulationError (one line, naming what to do instead) when there is no display for
    the interactive viewer."""
    if not _has_display():
        raise SimulationError(
            "no display (DISPLAY/WAYLAND_DISPLAY unset): the viewer needs one; record a video "
            "instead: wbc run ... --video FILE.mp4"
        )


def launch_viewer(sim: MujocoRobot) -> Any:
    """Open MuJoCo's passive viewer on ``sim``; returns its handle.

    Use: ``with launch_viewer(sim) as v: while v.is_running(): sim.step(); v.sync()``.
    Raises SimulationError without a display (`check_display`).
    """
    check_display()
    import mujoco.viewer

    return mujoco.viewer.launch_passive(sim.model, sim.data)
