"""Safety around the whole-body controller: input plausibility, fall detection, a safe state,
a watchdog.

`SafetySupervisor(controller)` runs one tick as:

1. **clock**: the time since the previous tick; more than 1.5 periods is a ``tick_late``
   fault (a missed or late tick, jitter). The controller then integrates over the real
   elapsed time (``TickContext.dt``: the ZMP integral, the reference feedforward) while the
   command stays rate-limited per tick.
2. **command latency** (when the robot reads back the reference its servos hold):
   `wbc.sensing.plausibility.LatencyMonitor`, ``control_delay``.
   The plant's nominal delay (``nominal_delay``, from its profile) is expected; a delay
   beyond it is reported, and the ZMP regulator is faded out only when the delay also exceeds
   the regulator's ``delay_margin`` (the delay its gains were designed to stand).
3. **encoders**: `EncoderPlausibility` (non-finite readings, spikes beyond the joint speed
   limits, noise). Under encoder noise the readings are low-passed and the ZMP regulator is
   faded out (its CoM-velocity damping would differentiate the noise; docs/robustness.md).
4. **force sensors**: `ForcePlausibility` (invalid, stuck, zero while loaded, dead foot, totals
   inconsistent with the robot's weight, swapped feet) → the implausible feet's ZMP term is
   dropped.
5. the controller's own tick on the checked inputs; a non-finite command (never seen) holds
   the previous one. Its ZMP measurement feeds `wbc.sensing.limit_cycle.LimitCycleMonitor`:
   sustained rocking is a ``limit_cycle`` fault, and the ZMP regulator is faded out.
6. **fall detection** (`FallDetector`): the torso tilt from the IMU (accelerometer and gyro,
   complementary filter), and the CoM projected along gravity onto the sole plane against the
   support polygon of the soles. A fall puts the supervisor in its **safe state**: the task
   controller stops and ``q_ref`` is held at the last command sent, for good (the servos
   stiffly hold the posture; a position-servoed robot has no "limp" mode, and holding is what
   keeps the joint limits and speeds trivially satisfied). `safe_state` says when and why.
7. **watchdog**: the wall time of the whole tick against its budget (the control period);
   every overrun is counted (`Watchdog`), never acted on.

Every detected fault is a `FaultEvent` in ``faults`` (a `FaultLog`): time, kind, source,
detail and the fallback taken.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from wbc import kernels
from wbc.controller.controller import WholeBodyController
from wbc.controller.safety_tick import (
    FALL_SLOTS,
    POST_FALL_CHECK,
    POST_LC_CLEAR,
    POST_LC_OPEN,
    SIZE,
    offsets,
    post_tick,
)
from wbc.controller.support import _edges, _outside, support_polygon
from wbc.exceptions import SafetyConfigError, WbcError
from wbc.interface import RobotState
from wbc.model.robot import SIDES
from wbc.sensing import compiled as sensing_kernels
from wbc.sensing.compiled import copy_finite, imu_up, support_check
from wbc.sensing.limit_cycle import LimitCycleMonitor
from wbc.sensing.plausibility import (
    EncoderPlausibility,
    FaultLog,
    ForcePlausibility,
    LatencyMonitor,
)
from wbc.sensing.state import Slot, rebind
from wbc.tasks.regulator import RegulatorGate

__all__ = ["FallDetector", "SafetySupervisor", "Watchdog", "support_polygon"]

GRAVITY = 9.81
SAFE_STATE_ACTION = "controller stopped; q_ref held at the last command"
_SHAPE3 = (3,)
_F8 = np.dtype(np.float64)
_NO_EDGES = np.zeros((0, 5))  # `support_check` without a cached polygon


#: faults during which the ZMP regulator is faded out (a command delay only beyond the
#: regulator's delay margin: `LatencyMonitor.beyond_margin`)
REGULATOR_OFF_FAULTS = ("encoder_noise", "limit_cycle")


class Watchdog:
    """Counts the ticks that took longer than ``budget`` [s]; keeps the first ``keep`` times."""

    def __init__(self, budget: float = 0.001, keep: int = 100):
        if not (isinstance(budget, int | float) and math.isfinite(budget) and budget > 0):
            raise SafetyConfigError(f"watchdog budget must be > 0 s, got {budget!r}")
        self.budget = float(budget)
        self.keep = int(keep)
        self.overruns = 0
        self.ticks = 0
        self.worst = 0.0
        self.times: list[float] = []

    def note(self, t: float, seconds: float) -> bool:
        """Record one tick of ``seconds`` [s] at time ``t``; True when it overran."""
        self.ticks += 1
        if seconds > self.worst:
            self.worst = seconds
        if seconds > self.budget:
            self.overruns += 1
            if len(self.times) < self.keep:
                self.times.append(round(float(t), 6))
            return True
        return False

    def summary(self) -> dict[str, Any]:
        return {
            "budget_us": self.budget * 1e6,
            "overruns": self.overruns,
            "ticks": self.ticks,
            "worst_us": self.worst * 1e6,
            "first_overruns_s": list(self.times),
        }


class FallDetector:
    """Detects a fall from the IMU and the kinematics of the measured posture.

    The "up" direction in the IMU frame is tracked by a complementary filter: the gyro rotates
    it every tick, the accelerometer (specific force, +g upward at rest) pulls it back with time
    constant ``tau`` [s] when its norm is within 30 % of g. Fallen: the torso tilt (IMU z from
    up) above ``max_tilt`` [rad] (with ``relative_tilt``: above the tilt the posture explains),
    or the CoM, projected along up onto the sole plane, more than
    ``com_margin`` [m] outside the support polygon of the soles on the floor, either for
    ``confirm`` [s]. Which soles are on the floor comes from the kinematics and the IMU alone
    (the soles whose lowest corner along gravity is within 2 cm of the lowest), never from the
    force sensors, which may be the faulty part. jit: the geometry in compiled calls
    (``wbc.sensing.compiled.fall_geometry``, ``polygon_outside``; None: when numba is available), the
    same to rounding, and the IMU filter (``wbc.sensing.compiled.imu_up``), bit for bit. The
    tick count lives in the state array ``_st`` (`FALL_SLOTS`: the supervisor's compiled tick
    counts it).
    """

    _tick = Slot(FALL_SLOTS.index("tick"), int)

    def __init__(
        self,
        robot,
        dt: float = 0.001,
        *,
        max_tilt: float = 0.5,
        com_margin: float = 0.02,
        confirm: float = 0.02,
        tau: float = 1.0,
        jit: bool | None = None,
    ):
        for name, v in (("max_tilt", max_tilt), ("com_margin", com_margin), ("confirm", confirm),
                        ("tau", tau), ("dt", dt)):
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise SafetyConfigError(f"fall detector {name} must be finite and >= 0, got {v!r}")
        self.robot = robot
        self.dt = float(dt)
        self.max_tilt = float(max_tilt)
        #: judge the IMU tilt beyond the tilt the measured posture gives the IMU frame on flat
        #: soles (a whole-body reach bends the trunk on purpose); False: the IMU tilt itself
        self.relative_tilt = False
        self.com_margin = float(com_margin)
        self.contact_tol = 0.02
        self.confirm_ticks = max(1, round(confirm / self.dt))
        self.k = min(1.0, self.dt / tau) if tau > 0 else 1.0
        length, width = robot.sole_size
        self._corners = np.array(
            [[0.5 * length, 0.5 * width], [0.5 * length, -0.5 * width],
             [-0.5 * length, -0.5 * width], [-0.5 * length, 0.5 * width]]
        )
        self._imu = robot.imu_frame
        self._R = np.zeros((3, 3))  # the IMU's rotation in the reference sole frame
        self._st = np.zeros(len(FALL_SLOTS))
        self._st[FALL_SLOTS.index("every")] = self.EVERY
        self._jit = kernels.resolve(jit)
        self.reset()

    def reset(self, accel: np.ndarray | None = None) -> None:
        """Start with up = the accelerometer direction (or IMU z)."""
        self.up = [0.0, 0.0, 1.0]
        if accel is not None:
            a = [float(v) for v in accel]
            n = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
            if math.isfinite(n) and n > 0.5 * GRAVITY:
                self.up = [a[0] / n, a[1] / n, a[2] / n]
        self.tilt = math.acos(max(-1.0, min(1.0, self.up[2])))
        self.com_outside = -math.inf
        self._count = 0
        self._tick = 0
        self._hull: dict[tuple[bool, bool], np.ndarray] = {}
        self._edges: dict[tuple[bool, bool], np.ndarray] = {}
        self._hull_age = 0
        self._key: tuple[bool, bool] = (True, True)  # the soles of the last support check
        self.reason: str | None = None

    #: the tilt and support checks run every this many ticks (the IMU filter every tick)
    EVERY = 5

    def _update_up(self, gyro: np.ndarray | None, accel: np.ndarray | None) -> None:
        u0, u1, u2 = self.up
        if (self._jit and type(gyro) is np.ndarray and type(accel) is np.ndarray
                and gyro.shape == _SHAPE3 == accel.shape and gyro.dtype == accel.dtype == _F8):
            self.up = list(imu_up(u0, u1, u2, gyro, accel, self.dt * self.EVERY,
                                  min(1.0, self.k * self.EVERY), 0.7 * GRAVITY, 1.3 * GRAVITY))
            return
        if gyro is not None:
            w0, w1, w2 = gyro.tolist() if type(gyro) is np.ndarray else (float(v) for v in gyro)
            if math.isfinite(w0 + w1 + w2):
                h = self.dt * self.EVERY  # d(up)/dt = -ω × up (a world vector in the IMU frame)
                u0, u1, u2 = (u0 - h * (w1 * u2 - w2 * u1), u1 - h * (w2 * u0 - w0 * u2),
                              u2 - h * (w0 * u1 - w1 * u0))
        if accel is not None:
            a0, a1, a2 = accel.tolist() if type(accel) is np.ndarray else (float(v) for v in accel)
            n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            if math.isfinite(n) and 0.7 * GRAVITY < n < 1.3 * GRAVITY:
                kk = min(1.0, self.k * self.EVERY)
                k = kk / n
                u0 += k * a0 - kk * u0
                u1 += k * a1 - kk * u1
                u2 += k * a2 - kk * u2
        n = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        if math.isfinite(n) and n > 0:
            self.up = [u0 / n, u1 / n, u2 / n]

    def _feet_down(self, kin, up: np.ndarray) -> tuple[bool, bool]:
        """Which soles are on the floor, from the kinematics and the IMU alone: the ones whose
        lowest corner (along gravity) is within ``contact_tol`` of the lowest corner of both."""
        lows = []
        for side in SIDES:
            R, p = kin.sole_pose(side)
            heights = (self._corners @ R[:, :2].T + p) @ up  # the corners along gravity
            lows.append(float(heights.min()))
        low = min(lows)
        return (lows[0] - low < self.contact_tol, lows[1] - low < self.contact_tol)

    def _support(self, kin, loaded: tuple[bool, bool]) -> np.ndarray:
        """The support polygon of the ``loaded`` soles (cached, rebuilt every 100 ticks)."""
        if not any(loaded):
            loaded = (True, True)
        hull = self._hull.get(loaded)
        if hull is None or self._hull_age >= 100:
            if self._hull_age >= 100:
                self._hull.clear()
                self._edges.clear()
                self._hull_age = 0
            pts = []
            for side, use in zip(SIDES, loaded, strict=True):
                if use:
                    R, p = kin.sole_pose(side)
                    pts.append(self._corners @ R[:2, :2].T + p[:2])
            hull = support_polygon(np.vstack(pts))
            self._hull[loaded] = hull
        return hull

    def _support_edges(self, kin, loaded: tuple[bool, bool]) -> np.ndarray:
        """The edges ``(ax, ay, ex, ey, |e|)`` of `_support`'s polygon (`polygon_outside`)."""
        hull = self._support(kin, loaded)
        key = loaded if any(loaded) else (True, True)
        edges = self._edges.get(key)
        if edges is None:
            edges = _edges(hull)
            self._edges[key] = edges
        return edges

    def update(
        self,
        kin,
        gyro: np.ndarray | None,
        accel: np.ndarray | None,
        loaded: Any = None,
    ) -> str | None:
        """One tick (after the controller's kinematics update); the fall reason or None.

        Every `EVERY` ticks the IMU filter advances by ``EVERY · dt`` (the gyro held over that
        time) and the tilt and the support polygon are checked. loaded: which soles carry load,
        ``(left, right)`` or a callable returning it; None: from the kinematics and the IMU."""
        self._tick += 1
        if self._tick % self.EVERY:
            return None
        return self.check(kin, gyro, accel, loaded)

    def check(self, kin, gyro: np.ndarray | None, accel: np.ndarray | None,
              loaded: Any = None) -> str | None:
        """The check `update` runs every `EVERY` ticks (the tick already counted)."""
        self._update_up(gyro, accel)
        self._hull_age += self.EVERY
        up = self.up
        self.tilt = math.acos(max(-1.0, min(1.0, up[2])))
        reason = None
        excess = self.tilt
        if self.relative_tilt and self._imu is not None:  # beyond what the posture explains
            excess -= math.acos(max(-1.0, min(1.0, float(kin.frame_pose(self._imu)[0][2, 2]))))
        if excess > self.max_tilt:
            reason = (f"torso tilt {self.tilt:.2f} rad > {self.max_tilt:.2f} rad (IMU)"
                      + (" beyond the posture's" if self.relative_tilt else ""))
        elif self._imu is not None and self._jit:
            reason = self._check_support(kin, loaded)
        elif self._imu is not None:
            R_imu = kin.frame_pose(self._imu)[0]
            g = R_imu @ np.array(up)  # up in the reference sole frame
            c = kin.com()
            if g[2] > 0.2:
                s = c[2] / g[2]
                x, y = c[0] - s * g[0], c[1] - s * g[1]
                if loaded is None:
                    feet = self._feet_down(kin, g)
                else:
                    feet = tuple(loaded() if callable(loaded) else loaded)
                self.com_outside = _outside(self._support(kin, feet), x, y)
                if self.com_outside > self.com_margin:
                    reason = (f"CoM {100 * self.com_outside:.1f} cm outside the support polygon "
                              "(projected along gravity)")
            else:
                reason = "the sole plane is more than 78 deg from horizontal"
        self._count = self._count + self.EVERY if reason else 0
        if self._count >= self.confirm_ticks:
            self.reason = reason
            return reason
        return None

    def _check_support(self, kin, loaded: Any) -> str | None:
        """The support check of `update` with the compiled geometry, in one call
        (`wbc.sensing.compiled.support_check`) while the soles down keep their polygon."""
        ops = kin.rotation_operands(self._imu)
        R_l, p_l = kin.sole_pose("left")
        R_r, p_r = kin.sole_pose("right")
        R_f, R_ref = (kin.frame_pose(self._imu)[0], R_l) if ops is None else ops
        key = self._key
        edges = self._edges.get(key) if loaded is None and self._hull_age < 100 else None
        if edges is None:
            edges, key = _NO_EDGES, (False, False)
        u0, u1, u2 = self.up
        code, x, y, left, right, outside = support_check(
            self._R, ops is not None, R_f, R_ref, u0, u1, u2, kin.com(), R_l, p_l, R_r, p_r, self._corners,
            self.contact_tol, edges, key[0], key[1])
        if code == 0:
            return "the sole plane is more than 78 deg from horizontal"
        if code == 1:
            if loaded is None:
                feet = (bool(left), bool(right))
            else:
                feet = tuple(loaded() if callable(loaded) else loaded)
            outside = sensing_kernels.polygon_outside(self._support_edges(kin, feet), x, y)
            self._key = feet if any(feet) else (True, True)
        self.com_outside = outside
        if self.com_outside > self.com_margin:
            return (f"CoM {100 * self.com_outside:.1f} cm outside the support polygon "
                    "(projected along gravity)")
        return None


class SafetySupervisor:
    """The controller with its inputs checked, a fall detector, a safe state and a watchdog.

    controller: a `WholeBodyController`; weight [N]: the robot's weight for the force checks
    (default: model mass × 9.81); budget [s]: the watchdog's tick budget (default: the control
    period); force/encoder/fall: keyword options of `ForcePlausibility`, `EncoderPlausibility`,
    `FallDetector`; checks: False turns every plausibility check off (the controller gets the
    raw readings; fall detection and the watchdog stay). nominal_delay [ticks]: the plant's
    known command delay (its profile's ``command_delay``), expected by the latency check.
    """

    def __init__(
        self,
        controller: WholeBodyController,
        *,
        weight: float | None = None,
        budget: float | None = None,
        force: Mapping[str, Any] | None = None,
        encoder: Mapping[str, Any] | None = None,
        fall: Mapping[str, Any] | None = None,
        latency: Mapping[str, Any] | None = None,
        checks: bool = True,
        nominal_delay: int = 0,
    ):
        self.controller = controller
        robot = controller.robot
        self.robot = robot
        self.dt = controller.dt
        self.checks = bool(checks)
        self.faults = FaultLog()
        w = robot.total_mass * GRAVITY if weight is None else weight
        k = (len(robot.feet["left"].sensor_xy), len(robot.feet["right"].sensor_xy))
        jit = {"jit": controller.jit}  # the checks take the controller's path by default
        self.forces = ForcePlausibility(w, *k, dt=self.dt, log=self.faults,
                                        **(jit | dict(force or {})))
        self.gate: RegulatorGate | None = controller.regulator_gate()
        self.off_faults = REGULATOR_OFF_FAULTS
        self.encoders = EncoderPlausibility(robot.velocity_limit, self.dt, robot.joint_names,
                                            log=self.faults, **(jit | dict(encoder or {})))
        if not (isinstance(nominal_delay, int | np.integer) and nominal_delay >= 0):
            raise SafetyConfigError(f"nominal_delay must be an int >= 0 [ticks], got "
                                       f"{nominal_delay!r}")
        margin = 0 if self.gate is None else self.gate.delay_margin
        self.latency = LatencyMonitor(robot.n, log=self.faults,
                                      **(jit | {"expected": int(nominal_delay), "tolerated": margin}
                                         | dict(latency or {})))
        self.fall = FallDetector(robot, self.dt, **(jit | dict(fall or {})))
        self.limit_cycle = LimitCycleMonitor(w, self.dt, log=self.faults, **jit)
        self.watchdog = Watchdog(self.dt if budget is None else budget)
        self.q_ref = robot.posture()
        self._jit = kernels.resolve(controller.jit)
        # the monitors' state packed in one array (`wbc.controller.safety_tick`)
        self._S = np.zeros(SIZE)
        for name, part in offsets().items():
            rebind(getattr(self, name), self._S[part])
        self._fused = self._jit and self.limit_cycle._jit
        self.safe_state: dict[str, Any] | None = None
        self.t_prev: float | None = None
        self.elapsed = self.dt
        self.late_ticks = 0
        self._on_time = 0
        self.last_tick_s = 0.0
        self.last_controller_s = 0.0
        self._alpha: float | None = None
        self._alpha_age = 0

    # ------------------------------------------------------------------------------------
    def reset(self, state: RobotState, t: float | None = None, **controller_reset: Any) -> None:
        """Start from a trusted reading; the controller is reset too (``controller_reset``:
        further keyword arguments of `WholeBodyController.reset`, e.g. ``q_command``)."""
        t = state.t if t is None else t
        self.controller.reset(state.q, t=t, **controller_reset)
        self.q_ref[:] = self.controller.q_ref
        self.encoders.reset(state.q)
        self.forces.reset()
        self.fall.reset(state.accel)
        self.limit_cycle.reset()
        if self.gate is not None:
            self.gate.scale = self.gate.target = 1.0
        self.safe_state = None
        self.t_prev = float(t)
        self.late_ticks = 0
        self._alpha = None

    @property
    def in_safe_state(self) -> bool:
        return self.safe_state is not None

    def _alpha_kin(self) -> float | None:
        """The left foot's load share the CoM position predicts (refreshed every 5 ticks)."""
        self._alpha_age += 1
        if self._alpha_age < 5 and self._alpha is not None:
            return self._alpha
        self._alpha_age = 0
        self._alpha = self._alpha_now()
        return self._alpha

    def _alpha_now(self) -> float | None:
        kin = self.controller.kin
        try:  # Python floats: NumPy's arithmetic on them, sooner than on its scalars
            c = kin.com().tolist()
            pl = kin.sole_pose("left")[1].tolist()
            pr = kin.sole_pose("right")[1].tolist()
        except WbcError:  # kinematics not updated yet
            return None
        dx, dy = pl[0] - pr[0], pl[1] - pr[1]
        n2 = dx * dx + dy * dy
        if n2 <= 0:
            return None
        s = ((c[0] - pr[0]) * dx + (c[1] - pr[1]) * dy) / n2
        return min(1.0, max(0.0, float(s)))

    def step(self, state: RobotState, t: float | None = None, echo: np.ndarray | None = None) -> np.ndarray:
        """One safe tick from a sensor reading; returns ``q_ref`` (an internal buffer).

        t [s]: the tick's time (default ``state.t``); echo: the reference the servos hold now,
        if the robot reads it back (``MujocoRobot.q_ref``).
        """
        c0 = time.perf_counter()
        t = state.t if t is None else float(t)
        if self.t_prev is None:
            self.reset(state, t)
        log = self.faults
        # 1. the clock
        elapsed = t - self.t_prev
        self.elapsed = elapsed
        self.t_prev = t
        if elapsed > 1.5 * self.dt:
            self.late_ticks += 1
            self._on_time = 0
            log.report(t, "tick_late", "clock",
                       f"tick {1000 * elapsed:.1f} ms after the previous one "
                       f"({round(elapsed / self.dt) - 1} periods missed)",
                       "the controller integrates over the real elapsed time; the command "
                       "stays rate-limited per tick")
        else:
            self._on_time += 1
            if self._on_time == 1000:
                log.clear(t, "tick_late", "clock")
        if self.safe_state is not None:
            self._finish(t, c0)
            return self.q_ref
        # 2.-4. inputs
        q, forces = state.q, state.forces
        if self.checks:
            if echo is not None:
                self.latency.update(t, echo)
            q = self.encoders.update(t, q)
            forces = self.forces.update(t, forces, self._alpha_kin(), upright=self.fall.tilt < 0.3)
        if self.gate is not None:
            off_faults = self.off_faults
            off = bool(log.active) and any(
                kind in off_faults or (kind == "control_delay" and self.latency.beyond_margin)
                for kind, _ in log.active)
            self.gate.target = 0.0 if off else 1.0
        # 5. the controller
        c1 = time.perf_counter()
        q_ref = self.controller.step(t, q, forces)
        self.last_controller_s = time.perf_counter() - c1
        info = self.controller.info
        zmp = info.zmp
        plain = (self._jit and type(q_ref) is np.ndarray and q_ref.dtype == _F8
                 and q_ref.ndim == 1 and q_ref.shape == self.q_ref.shape)
        post = 0
        if plain and self._fused and self.checks and zmp is not None and (
                type(zmp.zmp_left) is np.ndarray and type(zmp.zmp_right) is np.ndarray):
            # the command check, the limit cycle, the fall detector's count and the command
            # sent, in one call (`post_tick`); what it returns 0 for, the reference path does
            post = post_tick(self._S, q_ref, self.q_ref, self.latency._sent, zmp.zmp_left,
                             zmp.zmp_right, zmp.left_valid, zmp.right_valid, zmp.w_left,
                             zmp.w_right)
        if post:
            for code in info.faults:
                self._controller_fault(t, code)
            if post & (POST_LC_OPEN | POST_LC_CLEAR):
                self.limit_cycle.note(t, 1 if post & POST_LC_OPEN else 2)
            reason = (self.fall.check(self.controller.kin, state.gyro, state.accel)
                      if post & POST_FALL_CHECK else None)
        else:
            reason = self._post_reference(t, q_ref, plain, state)
        if reason is not None:
            self.safe_state = {"time_s": round(t, 6), "reason": reason, "action": SAFE_STATE_ACTION}
            log.report(t, "fall_detected", "robot", reason, SAFE_STATE_ACTION)
        if self.checks and not post:
            self.latency.sent(self.q_ref)
        self._finish(t, c0)
        return self.q_ref

    def _controller_fault(self, t: float, code: str) -> None:
        self.faults.report(t, code, "controller", "reported by WholeBodyController.step",
                           "previous command held" if code.startswith("encoder") else "Δq = 0")

    def _post_reference(self, t: float, q_ref: np.ndarray, plain: bool, state: RobotState
                        ) -> str | None:
        """What `post_tick` does, by the monitors' own methods: the command check, the
        controller's faults, the limit cycle, the fall detector; returns the fall's reason."""
        copied = copy_finite(q_ref, self.q_ref) if plain else -1
        if copied < 0:  # the reference check
            copied = math.isfinite(q_ref.sum())
            if copied:
                self.q_ref[:] = q_ref
        if not copied:
            self.faults.report(t, "command_nonfinite", "controller",
                               "the controller produced NaN/inf", "previous command held")
        for code in self.controller.info.faults:
            self._controller_fault(t, code)
        if self.checks:
            self.limit_cycle.update(t, self.controller.info.zmp)
        # 6. falls
        return self.fall.update(self.controller.kin, state.gyro, state.accel)

    def _finish(self, t: float, c0: float) -> None:
        self.last_tick_s = time.perf_counter() - c0
        self.watchdog.note(t, self.last_tick_s)

    def summary(self) -> dict[str, Any]:
        """JSON-ready: faults, safe state, watchdog."""
        return {
            "faults": self.faults.to_list(),
            "faults_dropped": self.faults.dropped,
            "safe_state": self.safe_state,
            "late_ticks": self.late_ticks,
            "watchdog": self.watchdog.summary(),
        }
