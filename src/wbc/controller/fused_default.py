"""The default stack in one compiled call after Pinocchio's pass: `paper_tick`'s steps plus
the frame and posture tasks between the CoM and the joint limits, the solver's fade and the
model sag compensation.

For `default_stack` (feet ≻ CoM + ZMP ≻ pelvis orientation ≻ trunk posture ≻ arms posture ≻
joint limits, with the fade of ``limit_margin`` and ``SagCompensation(forces="model")``) and
any stack of that shape (frame tasks and posture tasks in any order between the CoM and the
joint limits: the hands stack too), `default_tick` (`wbc.controller.fused_default_kernel`)
does what the ordinary tick does in some twenty calls: `paper_tick`'s kinematics, ZMP, feet
and CoM task (with the support alignment's shift), each middle task's kernel
(``model.compiled.reference_frame`` and ``tasks.compiled.pose_task`` for a frame, the
posture error), the fade's activation (``solver.compiled.fade_activation``), the weighted
solve with the range lock (``solve_stack``), the fade's finish, the solver's direction, and
the sag offsets with the command limits (``controller.compiled.sag_and_limits``, or
``apply_limits`` without sag; with the start fade of ``reset(q_command=...)``,
``controller_kernels.sag_model``, the fade, then ``apply_limits``, as
``WholeBodyController._finish_jit``). The same kernels in the same order: the same values to
the last bit (the weighting by the activation multiplies every column, which leaves a column
of activation 1 and a zero column as they are, as the ordinary tick's choice of levels
does).

Why: the interpreter and numba's dispatch cost the default tick twice the paper's; the
arrays their objects assign once go to the kernel as addresses (`wbc.controller.fused`).
The start fade and the alignment are in it so that a run (one second of start fade, then
standing) never takes the ordinary tick: a fresh install then compiles this kernel instead
of the ordinary tick's, not both.

`FusedDefaultTick.step` runs it when every task is as built (weights 1, no step bound, no
frame reference, targets set, the model sag compensation or none, no blend), else returns
0 for the ordinary tick. A solve that needs the NumPy reference and a command the compiled
limits refuse are finished by the controller's own code from what the kernel wrote.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from wbc import kernels
from wbc.controller.fused import _F64, _ZERO2, FusedPaperTick
from wbc.controller.fused_default_kernel import (
    _NO_SAG,
    _NO_START,
    default_tick,
    work_size,
)
from wbc.controller.sag import SagCompensation
from wbc.controller.zmp_regulation import DelayRobustDamping
from wbc.solver.recursive import RecursiveSolver, StackLevel
from wbc.tasks.com import ComTask
from wbc.tasks.frame import FrameTask
from wbc.tasks.joint_limits import JointLimitTask
from wbc.tasks.posture import PostureTask
from wbc.tasks.regulator import RegulatorGate
from wbc.tasks.relative_foot_pose import RelativeFootPoseTask

if TYPE_CHECKING:
    from wbc.controller.controller import WholeBodyController

__all__ = ["FusedDefaultTick", "default_tick"]

def _refill(task: object, packed: tuple) -> bool:
    """A new target array of ``task`` (``set_target`` copies: a walk turning the pelvis sets
    one every tick) copied into the packed one, which the task then holds again, instead of a
    repack (≈ 150 µs); False if a new array is not of the packed one's shape and layout."""
    for name, old in packed:
        new = getattr(task, name)
        if new is not old and not (new.shape == old.shape and new.dtype == _F64
                                   and new.flags.c_contiguous):
            return False
    for name, old in packed:
        new = getattr(task, name)
        if new is not old:
            old[...] = new
            setattr(task, name, old)
    return True


class FusedDefaultTick(FusedPaperTick):
    """`default_tick` for a controller whose stack is a `RelativeFootPoseTask`, a `ComTask`
    with a compiled `DelayRobustDamping` (gated or not), frame and posture tasks, and a
    `JointLimitTask`, on a compiled `RecursiveSolver` (fade or not), with the model sag
    compensation or none (`build`, None for any other stack); `step` as
    `FusedPaperTick.step`, which it extends."""

    def __init__(self, ctrl: WholeBodyController, feet: RelativeFootPoseTask, com: ComTask,
                 middle: tuple, limits: JointLimitTask):
        super().__init__(ctrl, feet, com, limits)
        self.middle = middle
        table = [len(middle)]
        for task in middle:
            if type(task) is FrameTask:
                table += [0, task.dim, task.rows.start]
            else:
                table += [1, task.dim, 0, *task.index.tolist()]
        self._table = np.array(table, dtype=np.int64)
        self._leads = np.zeros(len(middle))
        rows = 9 + sum(task.dim for task in middle)
        n = ctrl.robot.n
        self._work = np.empty(work_size(n, rows))
        o = rows * n + rows + n * n + 3 * n
        self._dq = self._work[o : o + n]  # the solver state's Δq
        self._frames = tuple((task, None, None, None, None, None) for task in middle
                             if type(task) is FrameTask)  # what was packed (none yet)
        self._postures = tuple((task, None, None) for task in middle
                               if type(task) is PostureTask)
        self._sag: SagCompensation | None = None

    @classmethod
    def build(cls, ctrl: WholeBodyController) -> FusedDefaultTick | None:
        """The fused tick for ``ctrl``'s current stack, or None if it is not of that shape
        (or is the paper's three tasks: `FusedPaperTick`)."""
        tasks = ctrl._tasks
        if not (ctrl.jit and kernels.HAVE_NUMBA and len(tasks) >= 4
                and type(ctrl.solver) is RecursiveSolver and ctrl.kin.jit):
            return None
        feet, com, *middle, limits = tasks
        if not (type(feet) is RelativeFootPoseTask and type(com) is ComTask
                and type(limits) is JointLimitTask):
            return None
        sole_ids = set(ctrl.kin._sole_id.values())
        for task in middle:
            if type(task) is FrameTask:
                if ctrl.kin._fid(task.frame) in sole_ids:  # a sole's buffers are the update's
                    return None
            elif type(task) is not PostureTask:
                return None
        return cls(ctrl, feet, com, tuple(middle), limits)

    def _pack_default(self, ctrl: WholeBodyController, regulator: DelayRobustDamping,
                      estimator: object) -> tuple:
        """`FusedPaperTick._pack`'s addresses, then those of `_BASE`'s docstring."""
        self._pack(ctrl, regulator, estimator)
        solver, kin = ctrl.solver, ctrl.kin
        sag = ctrl.sag_compensation
        extra = [solver.activation, solver.direction, solver._fade_mask, solver._a,
                 solver._lo, solver._hi]
        if sag is None:
            extra += [*_NO_SAG[:6], ctrl._dq_total, _NO_SAG[7]]
        else:
            extra += [sag._masks, sag.inv_stiffness, sag.torque, sag.offset, sag.cop_shift,
                      sag._accel_force, ctrl._dq_total, sag.com_acceleration]
        extra.append(self.com._align_applied)
        column_major = set()
        for task in self.middle:
            if type(task) is FrameTask:
                fid = kin._fid(task.frame)
                out = kin._frame_out.get(fid)
                if out is None:  # Kinematics._frame_jit's buffers, made as there
                    out = ((np.empty((3, 3)), np.empty(3)), np.empty((6, ctrl.robot.n)))
                    kin._frame_out[fid] = out
                R_f, p_f, mask_f = kin._views(fid)
                (R, p), J = out
                column_major.add(21 + len(extra))
                extra += [R_f, p_f, mask_f, R, p, J, task.R_desired, task.p_desired,
                          task._gain, task.velocity, task.error, task._e]
            else:
                extra += [task.desired, task._gain, task.error, task._e]
        for k, a in enumerate(extra, start=21):
            if not (a.dtype == _F64 and (a.flags.f_contiguous if k in column_major
                                         else a.flags.c_contiguous)):
                raise TypeError("a fused default tick's array is not a contiguous float64 "
                                "array of the expected order")
        self._arrays = self._arrays + tuple(extra)
        self._sag = sag
        self._leads[:] = [task.lead if type(task) is FrameTask else 0.0
                          for task in self.middle]
        self._frames = tuple((task, task.R_desired, task.p_desired, task._gain, task.velocity,
                              task.lead) for task in self.middle if type(task) is FrameTask)
        self._postures = tuple((task, task.desired, task._gain) for task in self.middle
                               if type(task) is PostureTask)
        regulator, estimator, base = self._packed
        self._packed = (regulator, estimator, np.concatenate([base, np.array(
            [x for a in extra for x in (a.ctypes.data, a.size)], dtype=np.int64)]))
        return self._packed

    def _levels(self, kin: object) -> list:
        """The stack's levels as the ordinary tick hands them to the solver (this tick's)."""
        levels = [StackLevel(kin.relative_foot_jacobian(), self.feet._e),
                  StackLevel(kin.com_jacobian(), self.com._e)]
        for task in self.middle:
            if type(task) is FrameTask:
                J = kin._frame_out[kin._fid(task.frame)][1][task.rows]
            else:
                J = task.jacobian_rows
            levels.append(StackLevel(J, task._e))
        levels.append(StackLevel(None, self.limits.error))
        return levels

    def _ready(self, ctrl: WholeBodyController, t: float, regulator: object,
               estimator: object) -> bool | None:
        """None if a state this kernel does not handle holds (then the ordinary tick), else
        True; the arrays re-packed first if an object reassigned one the kernel takes by
        address."""
        sag = ctrl.sag_compensation
        packed = self._packed
        stale = packed[0] is not regulator or packed[1] is not estimator or self._sag is not sag
        for task, R_d, p_d, gain, velocity, lead in self._frames:
            if task._weight != 1.0 or task._max_step is not None or task.reference is not None:
                return None
            if (task.R_desired is not R_d or task.p_desired is not p_d
                    or task._gain is not gain or task.velocity is not velocity
                    or task.lead != lead):
                if task.p_desired is None or task.R_desired is None:
                    return None
                if not (task._gain is gain and task.lead == lead
                        and _refill(task, (("R_desired", R_d), ("p_desired", p_d),
                                           ("velocity", velocity)))):
                    stale = True
        for task, desired, gain in self._postures:
            if task._weight != 1.0 or task._max_step is not None:
                return None
            if task.desired is not desired or task._gain is not gain:
                if task.desired is None:
                    return None
                stale = True
        if sag is not None and not (type(sag) is SagCompensation and sag.forces == "model"):
            return None
        if stale:
            self._pack_default(ctrl, regulator, estimator)
        return True

    def _align(self, kin: object, t: float, pos: np.ndarray, reference: bool) -> tuple:
        """`ComTask._align_target` for `default_tick`: its ``align`` code, x, y, and whether
        the shift is whole after this tick (the first tick's offset from ``kin``, updated)."""
        com = self.com
        duration = com.align_to_support
        if duration is None:
            return 0, 0.0, 0.0, com._align_done
        state = com._align
        if state is None:
            desired = pos if reference else com.desired
            state = com._align = (t, com.support_centre(kin) - desired[:2])
        t0, offset = state
        if com._align_done and t - t0 >= duration:
            return (1 if reference else 0), offset[0], offset[1], True
        s = 1.0 if duration <= 0 else min(max((t - t0) / duration, 0.0), 1.0)
        k = s * s * (3.0 - 2.0 * s)
        return (3 if reference else 2), k * offset[0], k * offset[1], s >= 1.0

    def step(self, ctrl: WholeBodyController, t: float, q: np.ndarray,
             forces: Mapping[str, np.ndarray] | None) -> int:
        """`FusedPaperTick.step` for this stack: the time [ns] Pinocchio's pass ended, or 0
        (nothing done) for the ordinary tick; the middle tasks, the fade and the sag
        compensation as the ordinary tick leaves them."""
        feet, com, limits = self.feet, self.com, self.limits
        solver = ctrl.solver
        regulator = gate = com._active
        if type(gate) is RegulatorGate:
            regulator = gate.inner
        else:
            gate = None
        reference = com.reference
        if (ctrl._tasks is not self.stack or ctrl._old_tasks is not None or not solver.jit
                or type(regulator) is not DelayRobustDamping or not regulator.jit
                or com._rows != 3
                or feet._weight != 1.0 or com._weight != 1.0 or limits._weight != 1.0
                or feet.p_desired is None or feet.R_desired is None
                or (reference is None and com.desired is None)):
            return 0
        estimator = ctrl.zmp_estimator
        if self._ready(ctrl, t, regulator, estimator) is None:
            return 0
        ctx, info, kin = ctrl._ctx, ctrl.info, ctrl.kin
        (t_kin, kinematics, estimate, zmp, fl, fr, pos, vel, desired, velocity,
         copy) = self._inputs(ctrl, t, q, forces, reference, estimator)
        state = com._align
        had_align = state is not None
        duration = com.align_to_support
        if (duration is not None and had_align and com._align_done
                and t - state[0] >= duration):  # the usual: done
            offset = state[1]
            align, align_x, align_y, aligned = (0 if reference is None else 1, offset[0],
                                                offset[1], True)
        else:
            if not had_align and duration is not None and kinematics:
                kin.update_reference()  # the alignment's offset: from this tick's kinematics
                kinematics = False
            align, align_x, align_y, aligned = self._align(kin, t, pos, reference is not None)
        planned = com._planned
        first = planned is None
        if first:
            planned = np.empty(3)
        dt = ctx.dt
        robot = ctrl.robot
        limit = com.max_error
        neg_tol, f_limit, min_load, scale, gate_out = self._gate_and_estimate(
            gate, estimator, estimate, dt)
        sag = ctrl.sag_compensation
        packed = self._packed[2]
        if sag is None:
            fixed = None
            sag_weight = sag_max = fixed_alpha = fixed_weight = 0.0
        else:  # SagCompensation.compiled_args' Python part (m a: the kernel's if a = 0)
            fixed = sag._fixed
            fixed_alpha, fixed_weight = sag._blend()
            sag_weight, sag_max = sag.weight, sag.max_offset
        start = ctrl._start
        start_mode, start_w, start_offset, start_done = 0, 0.0, _NO_START, False
        if start is not None:  # WholeBodyController._start_fade's weight
            t0, duration, start_offset = start
            s = 1.0 if duration <= 0 else (t - t0) / duration
            start_done = s >= 1.0
            if not start_done:
                start_w = 1.0 if s <= 0 else 1.0 - s * s * (3.0 - 2.0 * s)
                start_mode = 1
                if start_offset is None:
                    start_offset, start_mode = np.empty(robot.n), 2
            else:
                start_offset = _NO_START
        accel = False
        while True:
            if estimate:
                zmp_error, zmp_valid = _ZERO2, False
            elif zmp is not None and zmp.valid:
                zmp_error, zmp_valid = zmp.error, True
            else:
                zmp_error, zmp_valid = _ZERO2, False
            status, code, held, saturated, speed, alpha = default_tick(
                kin._ref_index, kinematics, estimate, fl, fr, neg_tol, f_limit, min_load,
                zmp_error, zmp_valid, feet.R_desired, feet.p_desired, feet._gain,
                feet.velocity, dt + feet.lead, feet.error, copy, pos, vel, desired, velocity,
                align, align_x, align_y, planned, first, dt, regulator._started, scale,
                gate_out, com._gain, dt + com.lead, com.error, com.injection,
                0.0 if limit is None else limit, com._held, com._held_set, limits.q_med,
                -limits._beta, limits.error, solver.damping, solver.threshold,
                solver.rank_tol, solver.limit_margin, solver.limit_rate, fixed is not None,
                accel, sag_weight, sag_max, fixed_alpha, fixed_weight, start_mode, start_w,
                start_offset, q, robot.lower, robot.upper,
                ctrl.q_ref, info.dq, self._table, self._leads, packed)
            if status == 5:
                np.dot(kin._sole_views[2 * kin._ref_index], sag.com_acceleration,
                       out=sag._accel_force)
                sag._accel_force *= sag.mass
                accel = True
                continue
            if status != 3:
                break
            estimate = kinematics = False
            zmp = ctx.zmp = info.zmp = ctrl._measure_zmp(forces)
        if estimate:
            zmp = ctx.zmp = info.zmp = estimator.shared_measurement(code)
        if status == 2:
            if fixed is not None:
                sag._fixed = fixed
            if not had_align:
                com._align = None
            feet.compute(kin, ctx)
            com.set_target(pos, vel)
        com.desired, com.velocity = desired, velocity
        com._planned = planned
        regulator._started = True
        if gate is not None:
            gate.scale = scale
        if limit is not None:
            com._held_set = True
        info.blending = False
        com._align_done = aligned
        if status == 1 or status == 4:  # the controller's own solve and finish
            if fixed is not None:
                sag._fixed = fixed  # its finish takes the blend's step again
            if status == 1:
                dq = ctrl._solve_in_range(q, self._levels(kin))
            else:
                dq = self._dq
            ctrl._finish(t, q, dq, forces)
            return t_kin
        if fixed is not None:
            sag.alpha = alpha
        if start_done:
            ctrl._start = None
        elif start_mode == 2:
            ctrl._start = (start[0], start[1], start_offset)
        info.range_locked = held
        info.saturated = saturated
        info.speed_scale = speed
        return t_kin
