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
from wbc.controller.fall import GRAVITY, FallDetector, support_polygon
from wbc.controller.fall import _edges as _edges  # re-exported (tests)
from wbc.controller.fall import _outside as _outside  # re-exported (tests)
from wbc.controller.safety_tick import (
    CLOCK_SLOTS,
    LAYOUT,
    POST_FALL_CHECK,
    POST_LC_CLEAR,
    POST_LC_OPEN,
    PRE_CLOCK_CLEAR,
    PRE_FORCE_NEGATIVE,
    PRE_LATENCY_CLEAR,
    PRE_NOISE_CHECK,
    load_share,
    offsets,
    post_tick,
    pre_tick,
)
from wbc.exceptions import SafetyConfigError, WbcError
from wbc.interface import RobotState
from wbc.sensing.compiled import FALL_SLOTS, copy_finite
from wbc.sensing.limit_cycle import LimitCycleMonitor
from wbc.sensing.plausibility import (
    EncoderPlausibility,
    FaultLog,
    ForcePlausibility,
    LatencyMonitor,
)
from wbc.sensing.state import OptionalSlot, Slot, pack
from wbc.tasks.regulator import RegulatorGate

__all__ = ["FallDetector", "SafetySupervisor", "Watchdog", "support_polygon"]

SAFE_STATE_ACTION = "controller stopped; q_ref held at the last command"
_F8 = np.dtype(np.float64)
_UNSET = object()  # `step`: the load share not computed yet this tick
_HAS_T_PREV = CLOCK_SLOTS.index("has_t_prev")
_OFF = offsets()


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


class SafetySupervisor:
    """The controller with its inputs checked, a fall detector, a safe state and a watchdog.

    controller: a `WholeBodyController`; weight [N]: the robot's weight for the force checks
    (default: model mass × 9.81); budget [s]: the watchdog's tick budget (default: the control
    period); force/encoder/fall: keyword options of `ForcePlausibility`, `EncoderPlausibility`,
    `FallDetector`; checks: False turns every plausibility check off (the controller gets the
    raw readings; fall detection and the watchdog stay). nominal_delay [ticks]: the plant's
    known command delay (its profile's ``command_delay``), expected by the latency check.
    The clock and the monitors keep their state in one packed array
    (`wbc.controller.safety_tick.LAYOUT`): a tick with nothing to report is two compiled calls.
    """

    t_prev = OptionalSlot(CLOCK_SLOTS.index("t_prev"), CLOCK_SLOTS.index("has_t_prev"))
    elapsed = Slot(CLOCK_SLOTS.index("elapsed"))
    _on_time = Slot(CLOCK_SLOTS.index("on_time"), int)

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
        self._st = np.zeros(len(CLOCK_SLOTS))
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
        self._st[CLOCK_SLOTS.index("dt")] = self.dt
        self._st[CLOCK_SLOTS.index("n")] = robot.n
        self._st[CLOCK_SLOTS.index("channels")] = self.forces._prev_a.size
        self.safe_state: dict[str, Any] | None = None
        self.t_prev: float | None = None
        self.elapsed = self.dt
        self.late_ticks = 0
        self._on_time = 0
        self.last_tick_s = 0.0
        self.last_controller_s = 0.0
        self._alpha: float | None = None
        self._alpha_age = 0
        # the clock's and the monitors' state packed in one array (`safety_tick.LAYOUT`)
        self._S = pack([(getattr(self, owner) if owner else self, name) for owner, name in LAYOUT])
        self._fused = self._jit and all(m._jit for m in (
            self.limit_cycle, self.latency, self.encoders, self.forces))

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

    def packed_state(self) -> tuple[np.ndarray, dict[str, int]]:
        """The packed state (`safety_tick.LAYOUT`, read-only for callers) and where in it the
        clock's elapsed time [s], the fall detector's tilt [rad] and CoM outside [m] are."""
        at = {"elapsed": _OFF[("", "_st")] + CLOCK_SLOTS.index("elapsed")}
        for name in ("tilt", "com_outside"):
            at[name] = _OFF[("fall", "_st")] + FALL_SLOTS.index(name)
        return self._S, at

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
        try:
            c = kin.com()
            pl = kin.sole_pose("left")[1]
            pr = kin.sole_pose("right")[1]
        except WbcError:  # kinematics not updated yet
            return None
        if self._jit and c.dtype is _F8 and pl.dtype is _F8 and pr.dtype is _F8:
            share = load_share(c, pl, pr)  # the same arithmetic in one call
            return None if share < 0.0 else share
        # Python floats: NumPy's arithmetic on them, sooner than on its scalars
        c, pl, pr = c.tolist(), pl.tolist(), pr.tolist()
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
        if not self._st[_HAS_T_PREV]:  # `t_prev` is None
            self.reset(state, t)
        log = self.faults
        q, forces = state.q, state.forces
        alpha: Any = _UNSET
        pre = 0
        if (self._fused and self.checks and self.safe_state is None and type(echo) is np.ndarray
                and type(q) is np.ndarray and type(forces) is dict and not self.forces._causes):
            fl, fr = forces.get("left"), forces.get("right")
            if (type(fl) is np.ndarray and type(fr) is np.ndarray and fl.dtype is _F8
                    and fr.dtype is _F8 and q.dtype is _F8 and echo.dtype is _F8 and fl.ndim == 1
                    and fr.ndim == 1 and q.ndim == 1 and echo.ndim == 1):
                # 1.-4. in one call (`pre_tick`) when nothing is to report; else the reference
                age, alpha = self._alpha_age + 1, self._alpha  # `_alpha_kin`, inline
                if age < 5 and alpha is not None:
                    self._alpha_age = age
                else:
                    self._alpha_age = 0
                    alpha = self._alpha = self._alpha_now()
                pre = pre_tick(self._S, t, q, echo, fl, fr, math.nan if alpha is None else alpha)
        if pre:
            if pre & PRE_CLOCK_CLEAR:
                log.clear(t, "tick_late", "clock")
            if pre & PRE_LATENCY_CLEAR and log.active:
                log.clear(t, "control_delay", "command")
                log.clear(t, "command_mismatch", "command")
            encoders = self.encoders
            if pre & PRE_NOISE_CHECK:
                encoders._check_noise(t, encoders.noise_worst)
            q = encoders.output() if pre & PRE_NOISE_CHECK else encoders.accepted  # not filtering
            forces = self.forces.quiet_result(forces, 2 if pre & PRE_FORCE_NEGATIVE else 1)
        else:
            if not self._inputs_reference(t, c0):
                return self.q_ref
            if self.checks:
                if echo is not None:
                    self.latency.update(t, echo)
                q = self.encoders.update(t, q)
                if alpha is _UNSET:
                    alpha = self._alpha_kin()
                forces = self.forces.update(t, forces, alpha, upright=self.fall.tilt < 0.3)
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
        self.last_tick_s = elapsed = time.perf_counter() - c0  # `_finish`, inline
        self.watchdog.note(t, elapsed)
        return self.q_ref

    def _inputs_reference(self, t: float, c0: float) -> bool:
        """The clock of `step` (what `pre_tick` does for it); False in the safe state (the
        tick is over)."""
        log = self.faults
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
            return False
        return True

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
