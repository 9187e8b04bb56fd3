"""MuJoCo simulation of a robot behind `wbc.interface.RobotInterface`.

The only module of wbc that imports MuJoCo. `MujocoRobot` builds a scene around the robot's
MJCF (a floor plane, a light, tracking cameras), holds joint position references, reads the
sole force sensors from the contacts, applies scheduled pushes to the torso and offers ground
truth (base pose, torso height and tilt, CoM) for logs and fall detection. `VideoRecorder`
writes an MP4 (imageio + imageio-ffmpeg); `launch_viewer` opens the
interactive viewer where a display exists.

Servo model (from the MJCF, simulation only): each DC joint is a MuJoCo position actuator,
``τ = kp (q_ref − q) − kv q̇`` (kp = 50 N·m/rad, kv = 1.7 N·m·s/rad) limited to the manual's
peak torque (``actuatorfrcrange``), passive joint damping 0.3 N·m·s/rad, armature 0.005 kg·m²;
the RC-servo joints (neck, wrists, grippers) a tenth of each. Why (docs/model.md): with kp = 30
and low damping the robot swayed at ≈ 0.8 Hz (damping ratio ≈ 0.06), kp = 50 with a total
damping of 2 removed it; the velocity gain is inside the torque limit (a servo's velocity
loop), so a saturated joint is not slowed below the manual's velocity register. A position
servo with a finite kp sags under gravity: the encoders lag the command by ``τ_gravity / kp``
(a few mrad at the stance).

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

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from wbc import kernels
from wbc.exceptions import ModelError
from wbc.interface import RobotState
from wbc.model.robot import RobotModel
from wbc.sim import compiled as sim_kernels
from wbc.sim.plant import PlantProfile, delay_command, force_bias, lag_gain, perturb_bodies, sensor_errors
from wbc.sim.scene import Push, SimulationError, build_scene, scene_index
from wbc.sim.video import VideoRecorder, check_display, check_video_path, launch_viewer
from wbc.validation import real

__all__ = ["FALL_HEIGHT_RATIO", "FALL_TILT", "MujocoRobot", "Push", "SimulationError", "VideoRecorder",
           "build_scene", "check_display", "check_video_path", "launch_viewer"]

FALL_HEIGHT_RATIO = 0.6
"""`MujocoRobot.fell`: fallen when the torso CoM is below this fraction of its initial height."""
FALL_TILT = 0.8
"""`MujocoRobot.fell`: fallen when the torso z-axis is further than this from vertical [rad]."""


_CLIP_TOL = 1e-9  # [rad] a command this close to a limit is not counted as clipped
_NOISE_BLOCK = 64  # sensor readings whose noise is drawn in one call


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
            raise SimulationError(f"control_dt ({control_dt} s) must be a whole multiple of "
                                  f"physics_dt ({physics_dt} s)")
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
        ix = scene_index(m, robot)
        self._qadr, self._vadr, self._act = ix.qadr, ix.vadr, ix.act
        self._ctrl_lo, self._ctrl_hi = ix.ctrl_lo, ix.ctrl_hi
        self._floor, self._pad_slot = ix.floor, ix.pad_slot
        self._side_slices, self._n_pads = ix.side_slices, ix.n_pads
        self._force_buf = np.zeros(6)
        self._jit = kernels.resolve(jit)
        self._pyramidal = bool(m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL)

        self._torso, self._imu_gyro, self._imu_accel = ix.torso, ix.imu_gyro, ix.imu_accel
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
        self._fresh = self._truth_fresh = False
        scale = []  # the noise std of each noisy reading, in the order they are drawn
        if self._encoder_noise > 0:
            scale += [self._encoder_noise] * n
        self._noise_q = len(scale)
        if self._force_noise > 0:
            scale += [self._force_noise] * self._n_pads
        self._noise_scale = np.array(scale)
        # the noise of _NOISE_BLOCK readings drawn at once (the same stream as one draw each)
        self._noise = np.zeros((_NOISE_BLOCK, len(scale))) if scale else None
        self._noise_next = _NOISE_BLOCK  # the block's next row (the block size: draw anew)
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
        self._no_noise = np.zeros(0)
        self._plant_kernel = self._jit and (
            self._lag_a < 1.0 or self._has_bias or self._quantum > 0.0)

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
        return RobotState(self._t, self._q.copy(), self._dq.copy(), {left: fl.copy(), right: fr.copy()},
                          self._gyro.copy(), self._accel.copy())

    def _sample(self) -> None:
        """Fill the reading buffers from the state after the last step (once per step)."""
        d = self.data
        q = self._q
        if self._qpos_view is not None:
            np.copyto(q, self._qpos_view)
        else:
            np.take(d.qpos, self._qadr, out=q)
        flat = self._flat
        self._pad_forces(self._truth)  # kept: `foot_loads` of this step reuses it
        self._truth_fresh = True
        noise = self._noise
        if noise is not None:  # encoders then pads: one row of the block per reading
            i = self._noise_next
            if i == _NOISE_BLOCK:
                self._rng.standard_normal(out=noise)
                i = 0
            self._noise_next = i + 1
            noise = noise[i]
        if self._plant_kernel:  # the copy, the noise's scale, the sensor errors in one call
            sensor_errors(self._truth, flat, self._lag_y, self._lag_started, self._lag_a,
                          self._bias, self._no_noise if noise is None else noise,
                          self._noise_scale, self._noise_q, q, self._quantum)
            self._lag_started = True
        else:
            np.copyto(flat, self._truth)
            if noise is not None:
                noise *= self._noise_scale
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
        if (self._jit and type(q_ref) is np.ndarray and q_ref.dtype == np.float64
                and q_ref.shape == self._q.shape):
            out = sim_kernels.command_clip(q_ref, self._ctrl_lo, self._ctrl_hi, _CLIP_TOL, self._ctrl,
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
        the oldest queued reference to the servos once the FIFO is full (compiled: one call)."""
        pending, send = self._pending, self._fifo_filled == self._delay
        out = -1
        if (self._jit and type(q_ref) is np.ndarray and q_ref.dtype == np.float64
                and q_ref.shape == pending.shape and self._ctrl_view is not None):
            out = delay_command(q_ref, self._ctrl_lo, self._ctrl_hi, _CLIP_TOL, pending,
                                self._identity, self._clipped_per_joint, self._fifo,
                                self._fifo_head, send, self._ctrl_view)
        queued = out >= 0
        if not queued:
            q = self.robot.check_q(q_ref, "q_ref")
            out_mask = (q < self._ctrl_lo - _CLIP_TOL) | (q > self._ctrl_hi + _CLIP_TOL)
            out = int(np.count_nonzero(out_mask))
            self._clipped_per_joint += out_mask
            np.clip(q, self._ctrl_lo, self._ctrl_hi, out=pending)
            slot = self._fifo[self._fifo_head]
            if send:  # the oldest reference reaches the servos now
                if self._ctrl_view is not None:
                    np.copyto(self._ctrl_view, slot)
                else:
                    self.data.ctrl[self._act] = slot
            np.copyto(slot, pending)
        if out:
            self._clipped_commands += 1
        if not send:
            self._fifo_filled += 1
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
        self._fresh = self._truth_fresh = False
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
            raise ModelError(f"unknown keyframe {posture!r} in {self.robot.model_path}; "
                             f"keyframes: {', '.join(keys) or 'none'}")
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
        self._noise_next = _NOISE_BLOCK
        self._fresh = self._truth_fresh = False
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
        other = np.where(geom[:, 0] == self._floor, geom[:, 1],
                         np.where(geom[:, 1] == self._floor, geom[:, 0], -1))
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
            sim_kernels.pad_forces(con.geom, con.efc_address, con.dim, d.efc_force, self._floor,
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
        self.pad_loads(None)
        (_, fl), (_, fr) = self._truth_sides
        return float(fl.sum()), float(fr.sum())

    def pad_loads(self, out: np.ndarray | None) -> None:
        """Noise-free normal force [N] of every pad, the left sole's then the right's, into
        ``out`` without allocating (each sole's sum is its `foot_loads`)."""
        if not self._truth_fresh:
            self._pad_forces(self._truth)
            self._truth_fresh = True
        if out is not None:
            np.copyto(out, self._truth)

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

    def site_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World rotation (3, 3), position (3,) [m] of a site (a sole), copies: ground truth."""
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise SimulationError(f"no site named {name!r} in {self.robot.model_path}")
        return self.data.site_xmat[sid].reshape(3, 3).copy(), self.data.site_xpos[sid].copy()

    def torso_height(self) -> float:
        """Height of the torso body's CoM above the floor [m]."""
        return self._torso_xipos.item(2)

    def torso_tilt(self) -> float:
        """Angle of the torso's z-axis from vertical [rad]."""
        return math.acos(min(1.0, max(-1.0, self._torso_xmat.item(8))))

    def com_world(self) -> np.ndarray:
        """Whole-robot CoM in the world frame [m]."""
        return self.data.subtree_com[0].copy()

    def fell(self, height_ratio: float = FALL_HEIGHT_RATIO, max_tilt: float = FALL_TILT) -> bool:
        """Fallen: torso CoM below ``height_ratio`` × its height at `reset`, or tilt >
        ``max_tilt`` [rad]."""
        return (self._torso_xipos.item(2) < height_ratio * self.initial_torso_height
                or math.acos(min(1.0, max(-1.0, self._torso_xmat.item(8)))) > max_tilt)

    def render(self, renderer: mujoco.Renderer, camera: str | int = "track") -> np.ndarray:
        """One RGB frame (height, width, 3) of the current state from ``camera``."""
        renderer.update_scene(self.data, camera=camera)
        return renderer.render()
