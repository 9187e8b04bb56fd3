"""The whole-body controller: measured joints and foot forces in, joint references out.

One tick (``step``): Kinematics once on the measured ``q``; the ZMP from the foot sensors;
each task's error and Jacobian; Siciliano's recursion over the stack; then
``q_ref = q + Δq`` clamped to the joint range and rate-limited to the joint speeds (relative
to the previous command). ``q_ref`` is built from the *measured* posture: integrating from the
previous ``q_ref`` winds the feet task up against the floor's closed chain (method page).

The stack can change while running (``add_task``, ``remove_task``, ``move_task``): for
``blend_time`` seconds the old and the new stacks are both solved and their ``Δq`` are blended
with a smooth ramp, so ``q_ref`` never jumps.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from wbc import kernels
from wbc.controller import compiled
from wbc.controller.fused import FusedPaperTick
from wbc.controller.fused_default import FusedDefaultTick
from wbc.controller.sag import SagCompensation
from wbc.controller.shadow import shadowing
from wbc.exceptions import InvalidConfiguration, SensorError, SolverError, TaskDefinitionError
from wbc.model.kinematics import Kinematics
from wbc.model.robot import SIDES, RobotModel
from wbc.sensing.zmp import ZmpEstimator, ZmpMeasurement
from wbc.solver.recursive import RecursiveSolver, StackLevel
from wbc.tasks.joint_limits import JointLimitTask
from wbc.tasks.posture import PostureTask
from wbc.tasks.regulator import RegulatorGate
from wbc.tasks.task import Task, TickContext

STAGES = ("kinematics", "tasks", "solve", "limits")
_now = time.perf_counter_ns
_Q_ABSURD = 1e4  # [rad] an encoder reading this large is a fault, not an angle


def _weighted(task: Task, level: tuple) -> tuple:
    """The level ``(J, e)`` of ``task`` scaled by its `Task.weight` (as is at weight 1)."""
    c = task.weight
    if c == 1.0 or level[0] is None:
        return level
    return StackLevel(c * level[0], c * level[1])


@dataclass
class TickInfo:
    """Diagnostics of the last tick, overwritten in place (copy what you keep).

    ``timings_ns``: duration of each stage of ``STAGES`` [ns] ("solve" includes the range
    check, "limits" the sag offsets, the start fade and the command limits; on the fused
    ticks, `wbc.controller.fused` and `fused_default`, "kinematics" is Pinocchio's pass alone,
    "tasks" the whole tick after it, "solve" and "limits" 0);
    ``saturated``: joints whose command was clamped by a position limit this tick;
    ``range_locked``: joints held at their range limit by a lock level of the solver this
    tick (``RecursiveSolver.solve_in_range``; a joint the step leaves its range by rounding
    only is set onto the limit without one and is not counted); ``speed_scale``
    (≤ 1): the factor the whole change of command was scaled by to respect the joint speeds;
    ``faults``: what went wrong (encoder NaN, solver failure), empty on a clean tick.
    ``zmp``: the ZMP measurement of
    the tick (None without forces); on a clean tick it is one object that the next tick
    overwrites in place (``ZmpEstimator.update_shared``), like the rest of this record.
    """

    t: float = 0.0
    zmp: ZmpMeasurement | None = None
    dq: np.ndarray = field(default_factory=lambda: np.zeros(0))
    timings_ns: dict[str, int] = field(default_factory=lambda: dict.fromkeys(STAGES, 0))
    saturated: int = 0
    range_locked: int = 0
    speed_scale: float = 1.0
    blending: bool = False
    faults: list[str] = field(default_factory=list)


class WholeBodyController:
    """Task-priority whole-body controller (tasks in priority order, highest first).

    dt [s]: control period. reference_foot: ``"left"`` or ``"right"``. damping/threshold:
    the solver's singularity-robust pseudo-inverse. blend_time [s]: default ramp for stack
    changes. zmp_estimator: defaults to one built from the robot's force-sensor positions.
    jit: the compiled kernels (numba; ``compiled`` beside each layer's NumPy code) for the
    kinematics, the tasks, the ZMP estimate, the solver and the limits, chosen here once (None:
    when numba is available); False is the plain NumPy path (the reference: both give the same
    commands to rounding) everywhere: a solver or a task's ZMP regulator (and its filters)
    given with the compiled path is switched to NumPy too (``jit`` set to False), here and in
    ``add_task``.
    """

    def __init__(
        self,
        robot: RobotModel,
        tasks: Sequence[Task],
        *,
        dt: float = 0.001,
        reference_foot: str = "left",
        zmp_estimator: ZmpEstimator | None = None,
        blend_time: float = 0.5,
        solver: RecursiveSolver | None = None,
        sag_compensation: SagCompensation | None = None,
        jit: bool | None = None,
    ):
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
            raise InvalidConfiguration(f"control period dt must be > 0 [s], got {dt!r}")
        self.robot = robot
        self.dt = float(dt)
        self.jit = kernels.resolve(jit)
        self.kin = Kinematics(robot, reference_foot, jit=self.jit)
        self.zmp_estimator = zmp_estimator or ZmpEstimator(
            robot.feet["left"].sensor_xy, robot.feet["right"].sensor_xy, jit=self.jit
        )
        self.solver = solver or RecursiveSolver(robot.n, jit=self.jit)
        if not self.jit:
            self.solver.jit = False
        self.blend_time = float(blend_time)
        self.sag_compensation = sag_compensation
        self._tasks: list[Task] = []
        self._check_stack(list(tasks))
        self._tasks = list(tasks)
        self._numpy_path(self._tasks)
        self._fused = FusedPaperTick.build(self) or FusedDefaultTick.build(self)
        self._old_tasks: list[Task] | None = None
        self._blend_start = 0.0
        self._blend_duration = 0.0
        self.q_ref = robot.posture()
        self._q_ref_prev = self.q_ref.copy()
        self._max_step = robot.velocity_limit * self.dt
        self._shape = (robot.n,)
        self._dq_total = np.zeros(robot.n)
        self._ctx = TickContext(dt=self.dt)
        self._started = False
        self._support: str | None = None
        self._start: tuple[float, float, np.ndarray | None] | None = None
        self.t = 0.0
        self.info = TickInfo(dq=np.zeros(robot.n))

    # ----- the stack -------------------------------------------------------------------
    @property
    def tasks(self) -> tuple[Task, ...]:
        """The current stack, highest priority first."""
        return tuple(self._tasks)

    def regulator_gate(self) -> RegulatorGate | None:
        """The gate of the first task with a ZMP regulator (`wbc.tasks.RegulatorGate`: a
        supervisor fades the injection with it), the same on every call; None if no task
        regulates the ZMP."""
        for t in self._tasks:
            gate = t.regulator_gate()
            if gate is not None:
                return gate
        return None

    def task(self, name: str) -> Task:
        """The task of that name; TaskDefinitionError lists the names otherwise."""
        for t in self._tasks:
            if t.name == name:
                return t
        names = ", ".join(t.name for t in self._tasks)
        raise TaskDefinitionError(f"no task named {name!r} in the stack; tasks: {names}")

    @staticmethod
    def _check_stack(tasks: list[Task]) -> None:
        if not tasks:
            raise SolverError("empty task stack: give at least one task")
        names = [t.name for t in tasks]
        if len(set(names)) != len(names):
            raise TaskDefinitionError(f"task names must be unique, got {names}")
        for t in tasks[:-1]:
            if isinstance(t, JointLimitTask):
                raise TaskDefinitionError(
                    f"task {t.name!r} fills the remaining null space (identity Jacobian) and "
                    "must be the last of the stack"
                )

    def _numpy_path(self, tasks: list[Task]) -> None:
        """On the NumPy path (``jit=False``) switch the tasks' ZMP regulators to it too."""
        if self.jit:
            return
        for task in tasks:
            regulator = getattr(task, "regulator", None)
            if regulator is not None and getattr(regulator, "jit", False):
                regulator.jit = False

    def _change_stack(self, new: list[Task], blend_time: float | None) -> None:
        self._check_stack(new)
        self._numpy_path(new)
        duration = self.blend_time if blend_time is None else float(blend_time)
        if self._started:
            for task in new:
                if task not in self._tasks:
                    task.reset(self.kin)
        if self._started and duration > 0:
            self._old_tasks = list(self._tasks)
            self._blend_start = self.t
            self._blend_duration = duration
        self._tasks = new
        self._fused = FusedPaperTick.build(self) or FusedDefaultTick.build(self)

    def _kinematics(self) -> Kinematics:
        """The kinematics of the last tick (before the first: at the robot's posture)."""
        if not self._started:
            self.kin.update(self.robot.posture())
        return self.kin

    def _default_index(self, task: Task) -> int:
        """Just above the lowest-priority posture task whose joints ``task`` moves (a hand
        task above the arms' posture: it takes the joints it needs from it), else just above
        the joint-limit task."""
        tasks = self._tasks
        J = task.jacobian(self._kinematics())
        for i in range(len(tasks) - 1, -1, -1):
            posture = tasks[i]
            if isinstance(posture, PostureTask) and (
                    J is None or np.abs(J[:, posture.index]).max() > 1e-9):
                return i
        return len(tasks) - 1 if tasks and isinstance(tasks[-1], JointLimitTask) else len(tasks)

    def shadowed_by(self, name: str) -> tuple[str, ...] | None:
        """The higher tasks that leave the task ``name`` no direction to act in (its
        projected Jacobian ``J P`` ≈ 0 at the last tick's posture), None if it can act."""
        task = self.task(name)
        kin = self._kinematics()
        i = self._tasks.index(task)
        higher = [(t.name, t.jacobian(kin)) for t in self._tasks[:i]]
        shadowed, takers = shadowing(task.jacobian(kin), higher, self.robot.n)
        return takers if shadowed else None

    def add_task(self, task: Task, index: int | None = None, blend_time: float | None = None) -> None:
        """Insert a task at priority ``index``, blended in over ``blend_time`` [s].

        Default index: just above the lowest posture task whose joints the task moves (in the
        default stack a hand task goes above the arms' posture, below the feet, CoM, pelvis
        and trunk), else just above the joint-limit task. A task the higher
        ones leave nothing to move (`shadowed_by`) is added with a warning naming them.
        """
        new = list(self._tasks)
        if index is None:
            index = self._default_index(task)
        new.insert(index, task)
        self._change_stack(new, blend_time)
        takers = self.shadowed_by(task.name)
        if takers is not None:
            warnings.warn(
                f"task {task.name!r} is shadowed: the higher-priority task(s) "
                f"{', '.join(takers) or '(none: its Jacobian is zero)'} leave it no joint "
                "motion to act with", stacklevel=2)

    def remove_task(self, name: str, blend_time: float | None = None) -> Task:
        """Remove the task of that name, blending it out; returns it."""
        task = self.task(name)
        self._change_stack([t for t in self._tasks if t is not task], blend_time)
        return task

    def set_stack(self, tasks: Sequence[Task], blend_time: float | None = None) -> None:
        """Replace the whole stack (highest priority first), blended as ``add_task``; tasks
        new to the stack are reset."""
        self._change_stack(list(tasks), blend_time)

    def move_task(self, name: str, index: int, blend_time: float | None = None) -> None:
        """Give a task another priority."""
        task = self.task(name)
        new = [t for t in self._tasks if t is not task]
        new.insert(index, task)
        self._change_stack(new, blend_time)

    @property
    def reference_foot(self) -> str:
        """The foot whose sole frame the tasks' references are in (``"left"``/``"right"``)."""
        return self.kin.reference_foot

    def set_reference_foot(self, side: str) -> None:
        """Make ``side`` the reference foot (walking: the stance foot), every task's
        reference re-expressed in its sole frame (`Task.reframe`) at the last measured
        posture, so that the command goes on without a jump: the feet task's reference is
        inverted, the CoM and frame targets move by the measured relative pose of the feet.
        A CoM ``reference`` callable is the caller's to switch."""
        if side == self.kin.reference_foot:
            return
        if side not in SIDES:
            raise InvalidConfiguration(f"reference foot must be 'left' or 'right', got {side!r}")
        kin = self._kinematics()
        R, p = (a.copy() for a in kin.relative_foot_pose())  # the new reference sole, in the old
        kin.set_reference_foot(side)
        tasks = set(map(id, self._tasks))
        for task in self._tasks + [t for t in (self._old_tasks or []) if id(t) not in tasks]:
            task.reframe(R, p)

    @property
    def support(self) -> str | None:
        """None (double support) or the foot standing alone (``"left"``/``"right"``)."""
        return self._support

    def set_support(self, side: str | None) -> None:
        """Single support on ``side`` (the other foot is lifted: it carries no weight, e.g.
        for the servo-sag compensation), or None: both feet on the floor."""
        if side not in (None, *SIDES):
            raise InvalidConfiguration(f"support must be None, 'left' or 'right', got {side!r}")
        self._support = side
        if self.sag_compensation is not None:
            self.sag_compensation.support = side

    def set_com_acceleration(self, acceleration: np.ndarray) -> None:
        """The planned CoM acceleration (3,) [m/s²] in the reference sole frame (a walk's):
        the servo-sag compensation then puts the contact force ``m (g + a)`` at the ZMP the
        motion needs instead of under the CoM (`SagCompensation`); zeros: static."""
        if self.sag_compensation is not None:
            self.sag_compensation.com_acceleration[:] = acceleration

    # ----- the tick --------------------------------------------------------------------
    def reset(
        self,
        q: np.ndarray,
        t: float = 0.0,
        q_command: np.ndarray | None = None,
        start_blend: float = 1.0,
    ) -> None:
        """Start from measured posture ``q``: capture every reference left unset.

        ``q_command`` [rad]: the posture the joint servos hold now (a robot that settled under
        a fixed command sags below it by ``τ/k``). Given, the first ``q_ref`` equals it and the
        difference between it and the controller's own command fades out over
        ``start_blend`` [s] (a smoothstep), so the command stays continuous instead of dropping
        at once to the sagged measured posture. Without it, the first command is built from
        ``q`` as every other.
        """
        self.kin.update(q)
        if q_command is None:
            held = self.kin.q
            self._start = None
        else:
            held = self.robot.check_q(q_command, "q_command")
            if not (isinstance(start_blend, (int, float)) and np.isfinite(start_blend)
                    and start_blend >= 0):
                raise InvalidConfiguration(f"start_blend must be >= 0 [s], got {start_blend!r}")
            self._start = (float(t), float(start_blend), None)
        self.q_ref[:] = held
        self._q_ref_prev[:] = held
        self.t = float(t)
        for task in self._tasks:
            task.reset(self.kin)
        reset_activation = getattr(self.solver, "reset_activation", None)  # a stand-in: none
        if reset_activation is not None:
            reset_activation()
        if self.sag_compensation is not None:
            self.sag_compensation.reset()
        self._old_tasks = None
        self._started = True

    def _start_fade(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``dq`` plus the fading offset from the command held at ``reset(q_command=...)``."""
        t0, duration, offset = self._start
        if offset is None:  # first tick: the offset that makes q + dq the held command
            offset = self._q_ref_prev - (q + dq)
            self._start = (t0, duration, offset)
        s = 1.0 if duration <= 0 else (t - t0) / duration
        if s >= 1.0:
            self._start = None
            return dq
        w = 1.0 if s <= 0 else 1.0 - s * s * (3.0 - 2.0 * s)
        return dq + w * offset

    def step(
        self,
        t: float,
        q: np.ndarray,
        forces: Mapping[str, np.ndarray] | None = None,
    ) -> np.ndarray:
        """One control tick at time ``t`` [s] from measured ``q`` [rad] and foot forces [N].

        ``forces``: ``{"left": (k,), "right": (k,)}`` normal forces in the robot's sensor
        order, or None (no ZMP feedback). Returns ``q_ref`` (n,) [rad] (an internal buffer,
        overwritten by the next tick). A NaN/inf encoder reading holds the previous command.
        """
        info = self.info
        info.faults.clear()
        info.t = t
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            raise InvalidConfiguration(
                f"measured q must be an array of {self.robot.n} floats, got {type(q).__name__}"
            ) from None
        if arr.shape != self._shape:
            raise InvalidConfiguration(
                f"measured q must have shape ({self.robot.n},), got {arr.shape}"
            )
        jit = self.jit
        if jit:  # the same test in one compiled call
            finite = kernels.all_within(arr, _Q_ABSURD)
        else:
            finite = bool(np.all(np.isfinite(arr)))
            # an absurd reading (|q| >= 1e4 rad) is handled like NaN: it would overflow the tick
            finite = finite and -_Q_ABSURD < arr.min() and arr.max() < _Q_ABSURD
        if not self._started:
            if not finite:
                raise InvalidConfiguration("the first measured q holds NaN, inf or |q| >= 1e4 rad")
            self.reset(arr, t)
        if not finite:
            info.faults.append("encoder_nonfinite")
            self.t = t
            return self.q_ref
        elapsed = t - self.t
        self.t = t
        ctx = self._ctx
        ctx.t = t
        # a late or missed tick: integrate over the real elapsed time (the period otherwise)
        ctx.dt = elapsed if 0.0 < elapsed <= 0.1 else self.dt
        fused = self._fused
        t0 = _now()
        if fused is not None and (t1 := fused.step(self, t, arr, forces)):  # one compiled call
            t2 = _now()
            timings = info.timings_ns
            timings["kinematics"] = t1 - t0
            timings["tasks"] = t2 - t1
            timings["solve"] = 0
            timings["limits"] = 0
            return self.q_ref
        self.kin.update_checked(arr)
        t1 = _now()
        ctx.zmp = info.zmp = self._measure_zmp(forces)
        kin = self.kin
        if self._old_tasks is None:  # no blend: each task once, no bookkeeping
            levels = [task.compute(kin, ctx) for task in self._tasks]
            if any(task.weight != 1.0 for task in self._tasks):
                levels = [_weighted(t, lvl) for t, lvl in zip(self._tasks, levels, strict=True)]
        else:
            computed: dict[int, StackLevel] = {}
            levels = self._levels(self._tasks, computed)
        t2 = _now()

        dq = self._solve_in_range(arr, levels)
        info.blending = False
        if self._old_tasks is not None:
            s = (t - self._blend_start) / self._blend_duration
            if s >= 1.0:
                self._old_tasks = None
            else:
                ramp = 0.0 if s <= 0 else s * s * (3.0 - 2.0 * s)
                dq_new = dq.copy()
                dq_old = self._solve_in_range(arr, self._levels(self._old_tasks, computed),
                                              keep_activation=True)
                dq = ramp * dq_new + (1.0 - ramp) * dq_old
                info.blending = True
        t3 = _now()

        self._finish(t, arr, dq, forces)
        t4 = _now()
        timings = info.timings_ns
        timings["kinematics"] = t1 - t0
        timings["tasks"] = t2 - t1
        timings["solve"] = t3 - t2
        timings["limits"] = t4 - t3
        return self.q_ref

    def _finish(self, t: float, q: np.ndarray, dq: np.ndarray,
                forces: Mapping[str, np.ndarray] | None) -> None:
        """The command from the solve's Δq: the sag offsets, the start fade and the limits
        (compiled; on the NumPy path, or for a Δq that is not finite, in NumPy)."""
        if self.jit and self._finish_jit(t, q, dq, forces):
            return
        if not np.all(np.isfinite(dq)):
            self.info.faults.append("solver_nonfinite")
            dq = np.zeros(self.robot.n)
        if self.sag_compensation is not None:
            dq = dq + self.sag_compensation.update(self.kin, forces)
        if self._start is not None:
            dq = self._start_fade(t, q, dq)
        self._apply_limits(q, dq)

    def _solve_in_range(self, q: np.ndarray, levels: list, keep_activation: bool = False
                        ) -> np.ndarray:
        """Solve the stack in the joint range (``RecursiveSolver.solve_in_range``: a joint
        that the step moves toward a limit is faded out of every task within the solver's
        ``limit_margin`` of it, continuously, docs/limits.md; joints the step would still drive
        past their range are held at their limit by a level above all tasks, which keeps the
        priority of the higher tasks). On the compiled path Δq is the solver's buffer, valid
        until its next solve. ``keep_activation``: the second stack of a blend, which leaves
        the solver's activation to the first."""
        if keep_activation:
            dq, self.info.range_locked = self.solver.solve_in_range(
                levels, q, self.robot.lower, self.robot.upper, keep_activation=True)
        else:
            dq, self.info.range_locked = self.solver.solve_in_range(
                levels, q, self.robot.lower, self.robot.upper)
        return dq

    def _levels(self, tasks: list[Task], computed: dict[int, StackLevel]) -> list[StackLevel]:
        levels = []
        kin, ctx = self.kin, self._ctx
        for task in tasks:
            level = computed.get(id(task))
            if level is None:
                level = _weighted(task, task.compute(kin, ctx))  # (J, e): what the solver takes
                computed[id(task)] = level
            levels.append(level)
        return levels

    def _measure_zmp(self, forces: Mapping[str, np.ndarray] | None) -> ZmpMeasurement | None:
        """The ZMP of this tick (``update_shared``: a measurement overwritten by the next)."""
        if forces is None:
            return None
        try:
            f_left, f_right = forces["left"], forces["right"]
        except (KeyError, TypeError, IndexError):
            if "left" not in forces or "right" not in forces:
                missing = [side for side in SIDES if side not in forces]
                raise SensorError(
                    f"foot forces missing for {', '.join(missing)}; give both feet") from None
            raise
        R_left, R_right = self.kin.sole_rotations()
        estimator = self.zmp_estimator
        update = getattr(estimator, "update_shared", None) or estimator.update  # a stand-in: update
        return update(f_left, f_right, R_left, R_right)

    def _finish_jit(self, t: float, q: np.ndarray, dq: np.ndarray,
                    forces: Mapping[str, np.ndarray] | None) -> bool:
        """Sag offset, start fade and limits with the compiled limits; False (nothing done)
        if Δq is not finite: the NumPy path then zeroes it and reports the fault."""
        sag = self.sag_compensation
        if self._start is None:
            if sag is None:
                return self._apply_limits_jit(q, dq)
            args = sag.compiled_args(self.kin)
            if args is not None:  # the sag offsets and the limits in one compiled call
                robot, info = self.robot, self.info
                saturated, scale, alpha = compiled.sag_and_limits(
                    *args, q, dq, self._dq_total, robot.lower, robot.upper, self._q_ref_prev,
                    self._max_step, self.q_ref, info.dq)
                if saturated < 0:
                    return False
                sag.alpha = alpha
                info.saturated = saturated
                info.speed_scale = scale
                return True
        if not kernels.all_within(dq, math.inf):
            return False
        out = self._dq_total
        if sag is None:
            out[:] = dq
        else:
            np.add(dq, sag.update(self.kin, forces), out=out)
        if self._start is not None:
            out = self._start_fade(t, q, out)
        return self._apply_limits_jit(q, out)

    def _apply_limits_jit(self, q: np.ndarray, dq: np.ndarray) -> bool:
        """``_apply_limits`` in one compiled call; False (nothing done) if Δq is not finite."""
        robot = self.robot
        saturated, scale = compiled.apply_limits(
            q, dq, robot.lower, robot.upper, self._q_ref_prev, self._max_step, self.q_ref,
            self.info.dq,
        )
        if saturated < 0:
            return False
        self.info.saturated = saturated
        self.info.speed_scale = scale
        return True

    def _apply_limits(self, q: np.ndarray, dq: np.ndarray) -> None:
        self.info.dq[:] = dq
        q_ref = self.q_ref
        np.add(q, dq, out=q_ref)
        # speed limit: scale the whole change of command, so that its direction (and with it
        # the priority of the higher tasks) is kept; then the position limits, joint by joint
        q_ref -= self._q_ref_prev
        ratio = float(np.max(np.abs(q_ref) / self._max_step))
        self.info.speed_scale = 1.0
        if ratio > 1.0:
            q_ref /= ratio
            self.info.speed_scale = 1.0 / ratio
        q_ref += self._q_ref_prev
        saturated = (q_ref < self.robot.lower) | (q_ref > self.robot.upper)
        np.clip(q_ref, self.robot.lower, self.robot.upper, out=q_ref)
        self.info.saturated = int(np.count_nonzero(saturated))
        self._q_ref_prev[:] = q_ref

    def status(self) -> str:
        """One line per task: priority, name, dimension, error norm and unit, and
        ``shadowed by ...`` for a task that cannot act (`shadowed_by`)."""
        width = max(18, *(len(t.name) for t in self._tasks))
        lines = []
        for i, task in enumerate(self._tasks):
            line = f"{i}: {task.status(width)}"
            takers = self.shadowed_by(task.name)
            if takers is not None:
                line += f"  shadowed by {', '.join(takers) or '(zero Jacobian)'}"
            lines.append(line)
        return "\n".join(lines)
