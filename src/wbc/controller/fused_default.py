"""The default stack in one compiled call after Pinocchio's pass: `paper_tick`'s steps plus
the frame and posture tasks between the CoM and the joint limits, the solver's fade and the
model sag compensation.

For `default_stack` (feet ≻ CoM + ZMP ≻ pelvis orientation ≻ trunk posture ≻ arms posture ≻
joint limits, with the fade of ``limit_margin`` and ``SagCompensation(forces="model")``) and
any stack of that shape (frame tasks and posture tasks in any order between the CoM and the
joint limits: the hands stack too), `default_tick` does what the ordinary tick does in some
twenty calls: `paper_tick`'s kinematics, ZMP, feet and CoM task (the support alignment's
finished shift included), each middle task's kernel (``model.compiled.reference_frame`` and
``tasks.compiled.pose_task`` for a frame, the posture error), the fade's activation
(``solver.compiled.fade_activation``), the weighted solve with the range lock
(``solve_stack``), the fade's finish, the solver's direction, and the sag offsets with the
command limits (``controller.compiled.sag_and_limits``, or ``apply_limits`` without sag).
The same kernels in the same order: the same values to the last bit (the weighting by the
activation multiplies every column, which leaves a column of activation 1 and a zero
column as they are, as the ordinary tick's choice of levels does).

Why: the interpreter and numba's dispatch cost the default tick twice the paper's; the
arrays their objects assign once go to the kernel as addresses (`wbc.controller.fused`).

`FusedDefaultTick.step` runs it when every task is as built (weights 1, no step bound, no
frame reference, targets set, the support alignment not started or finished), else returns
0 for the ordinary tick. A solve that needs the NumPy reference and a command the compiled
limits refuse are finished by the controller's own code from what the kernel wrote.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from wbc import kernels
from wbc.controller import compiled
from wbc.controller.fused import _F64, _GATE_OUT, _NO_FORCES, _SHAPE3, _ZERO2, FusedPaperTick, _now, _view
from wbc.controller.references import TIME_ONLY
from wbc.controller.sag import SagCompensation
from wbc.controller.zmp_regulation import DelayRobustDamping
from wbc.kernels import njit
from wbc.model import compiled as model_compiled
from wbc.sensing.zmp import ZmpEstimator
from wbc.solver import compiled as solver_compiled
from wbc.solver.recursive import RecursiveSolver, StackLevel
from wbc.tasks import compiled as task_compiled
from wbc.tasks.com import ComTask
from wbc.tasks.frame import FrameTask
from wbc.tasks.joint_limits import JointLimitTask
from wbc.tasks.posture import PostureTask
from wbc.tasks.regulator import RegulatorGate
from wbc.tasks.relative_foot_pose import RelativeFootPoseTask

if TYPE_CHECKING:
    from wbc.controller.controller import WholeBodyController

__all__ = ["FusedDefaultTick", "default_tick"]

_BASE = 35
"""`paper_tick`'s 21 packed arrays, then the fade's (activation, direction, mask, a, lo,
hi), the sag's (masks, 1/k, torque, offset, CoP shift, m a, Δq + offset, the planned CoM
acceleration), then the middle tasks' (`_FRAME` or `_POSTURE` each)."""
_FRAME = 12  # world R (column-major), p, mask, R, p, J out, R_d, p_d, gain, velocity, error, e
_POSTURE = 4  # desired, gain, error, e
_NO_SAG = tuple(np.zeros(1) for _ in range(8))


@njit
def default_tick(ref, kinematics, estimate, fl, fr, neg_tol, f_limit, min_load, zmp_error,
                 zmp_valid, feet_Rd, feet_pd, feet_gain, feet_velocity, feet_dt, feet_error,
                 copy, pos, vel, desired, velocity, align, align_x, align_y, planned, first, dt,
                 started, gate_scale, gate_out, com_gain, com_dt, com_error, injection, limit,
                 held, held_set, q_med, minus_beta, jl_error, damping, threshold, rank_tol,
                 margin, rate, sag, accel, sag_weight, sag_max, fixed_alpha, fixed_weight, q,
                 lower, upper, q_ref, dq_out, table, leads, packed):
    """One tick of a default-shaped stack after Pinocchio's pass; the arguments and the
    first statuses are `paper_tick`'s (3: the forces need the estimator's analysis, 2: the
    CoM reference is not finite, 1: the task outputs written, the solve needs the reference,
    the fade's activation left as it was), and 4: Δq in ``work``'s state (and the solver's
    direction written), the command refused by the compiled limits (not finite); 5, with
    nothing written: the sag's planned CoM acceleration is not zero, its force ``m a`` is
    the caller's (``SagCompensation.compiled_args``; ``accel`` True: given). Returns
    (status, ZMP code, joints held, joints clamped, speed scale, the sag's α).

    ``align``: the support alignment's finished shift (``align_x``, ``align_y``) added to
    the target a reference wrote; ``margin`` > 0: the fade (``rate``: its rise per tick);
    ``sag``: the model sag compensation (its weight, largest offset and blend) before the
    limits. ``table`` (int64): the number of middle tasks, then per task its kind (0 frame,
    1 posture), rows, first row of the frame's 6, then for a posture its joints' indices;
    ``leads``: each middle task's lead [s]. ``packed``: `paper_tick`'s arrays, then those
    of `_BASE`'s docstring."""
    n = q.shape[0]
    nv = n + 6
    if sag and not accel:  # a zero acceleration's force: zero (np.dot's, but for its sign)
        a_com, force = _view(packed, 34), _view(packed, 32)
        for i in range(3):
            if a_com[i] != 0.0:
                return 5, 0, 0, 0, 1.0, 0.5
        for i in range(3):
            force[i] = 0.0
    kin_buf, pos_l, pos_r, zmp_buf = (_view(packed, 0), _view(packed, 1), _view(packed, 2),
                                      _view(packed, 3))
    pos_l = pos_l.reshape((pos_l.shape[0] // 2, 2))
    pos_r = pos_r.reshape((pos_r.shape[0] // 2, 2))
    feet_e, relative, com_e = _view(packed, 4), _view(packed, 5), _view(packed, 6)
    reg_p, reg_s, scale, work = (_view(packed, 7), _view(packed, 8), _view(packed, 9),
                                 _view(packed, 10))
    q_prev, max_step = _view(packed, 11), _view(packed, 12)
    J_w = _view(packed, 13).reshape((nv, 6)).T  # Pinocchio's (column-major) matrices
    Jcom_w = _view(packed, 14).reshape((nv, 3)).T
    com_w = _view(packed, 15)
    R_wl = _view(packed, 16).reshape((3, 3)).T
    R_wr = _view(packed, 18).reshape((3, 3)).T
    p_wl, p_wr = _view(packed, 17), _view(packed, 19)
    masks = _view(packed, 20).reshape((2, n))
    if kinematics:
        model_compiled.reference_update(J_w, Jcom_w, com_w, R_wl, p_wl, R_wr, p_wr, masks,
                                        ref, kin_buf)
    code = 0
    if estimate:
        o = 3 + 3 * n
        R_l = kin_buf[o : o + 9].reshape((3, 3))
        R_r = kin_buf[o + 12 + 6 * n : o + 21 + 6 * n].reshape((3, 3))
        code = kernels.zmp_estimate(fl, fr, pos_l, pos_r, R_l, R_r, neg_tol, f_limit, min_load,
                                    zmp_buf)
        if code < 0:
            return 3, code, 0, 0, 1.0, 0.5
        zmp_valid = code != 0
    err = np.empty(2)
    for i in range(2):
        err[i] = zmp_buf[7 + i] if estimate else zmp_error[i]
    if copy and not kernels.copy_finite(pos, vel, desired, velocity):
        return 2, code, 0, 0, 1.0, 0.5
    if align:  # ComTask._align_target, the shift applied: on top of the reference's target
        desired[0] += align_x
        desired[1] += align_y
    com = kin_buf[0:3]
    Jcom = kin_buf[3 : 3 + 3 * n].reshape((3, n))
    o = 3 + 3 * n + (1 - ref) * (12 + 6 * n)
    R = kin_buf[o : o + 9].reshape((3, 3))
    p = kin_buf[o + 9 : o + 12]
    Jfeet = kin_buf[o + 12 : o + 12 + 6 * n].reshape((6, n))
    task_compiled.pose_task(R, p, feet_Rd, feet_pd, feet_gain, feet_velocity, feet_dt,
                            np.int64(0), np.int64(6), feet_error, feet_e)
    for i in range(3):  # ComTask._relative_com
        if first:
            planned[i] = desired[i]
        else:
            planned[i] += velocity[i] * dt
        relative[i] = com[i] - planned[i]
    if not started:
        reg_s[4] = relative[0]
        reg_s[5] = relative[1]
    kernels.delay_robust_damping_update(relative, err, zmp_valid, dt, reg_p, reg_s)
    for i in range(2):
        gate_out[i] = reg_s[i] * gate_scale
    task_compiled.com_task(desired, com, gate_out, True, com_gain, velocity, com_dt,
                           com_error, injection, com_e)
    if limit > 0.0:  # ComTask._clip_error
        if abs(com_error[0]) <= limit and abs(com_error[1]) <= limit and abs(
                com_error[2]) <= limit:
            for i in range(3):
                held[i] = desired[i]
        else:
            task_compiled.com_governor(com_error, desired, injection, com_gain, velocity,
                                       com_dt, limit, held, held_set, com_e)
    # the middle tasks, then the stacked rows: feet, CoM, each middle task
    count = table[0]
    rows = np.int64(9)
    t = np.int64(1)
    for _k in range(count):
        rows += table[t + 1]
        t += 3 + (table[t + 1] if table[t] == 1 else 0)
    J = work[: rows * n].reshape((rows, n))
    e = work[rows * n : rows * n + rows]
    o = rows * n + rows
    lock = work[o : o + n * n + 2 * n]
    saved = work[o + n * n + 2 * n : o + n * n + 3 * n]
    state = work[o + n * n + 3 * n :]
    offsets = np.empty(count + 3, np.int64)
    offsets[0] = 0
    offsets[1] = 6
    offsets[2] = 9
    for c in range(n):
        for i in range(6):
            J[i, c] = Jfeet[i, c]
        for i in range(3):
            J[6 + i, c] = Jcom[i, c]
    for i in range(6):
        e[i] = feet_e[i]
    for i in range(3):
        e[6 + i] = com_e[i]
    mask_ref = masks[ref]
    R_ref = R_wl if ref == 0 else R_wr
    p_ref = p_wl if ref == 0 else p_wr
    r = np.int64(9)
    t = np.int64(1)
    b = np.int64(_BASE)
    for k in range(count):
        kind, m, r0 = table[t], table[t + 1], table[t + 2]
        if kind == 0:  # FrameTask.compute: the frame's kinematics, then its error
            R_f = _view(packed, b).reshape((3, 3)).T
            R_o = _view(packed, b + 3).reshape((3, 3))
            p_o = _view(packed, b + 4)
            J_o = _view(packed, b + 5).reshape((6, n))
            model_compiled.reference_frame(J_w, _view(packed, b + 2), mask_ref, R_f,
                                           _view(packed, b + 1), R_ref, p_ref, R_o, p_o, J_o)
            ek = _view(packed, b + 11)
            task_compiled.pose_task(R_o, p_o, _view(packed, b + 6).reshape((3, 3)),
                                    _view(packed, b + 7), _view(packed, b + 8),
                                    _view(packed, b + 9), dt + leads[k], r0, r0 + m,
                                    _view(packed, b + 10), ek)
            for c in range(n):
                for i in range(m):
                    J[r + i, c] = J_o[r0 + i, c]
            b += _FRAME
            t += 3
        else:  # PostureTask.compute (tasks.compiled.posture_error) and its selection rows
            qd, gain = _view(packed, b), _view(packed, b + 1)
            error, ek = _view(packed, b + 2), _view(packed, b + 3)
            for i in range(m):
                j = table[t + 3 + i]
                error[i] = qd[i] - q[j]
                ek[i] = gain[i] * error[i]
                for c in range(n):
                    J[r + i, c] = 0.0
                J[r + i, j] = 1.0
            b += _POSTURE
            t += 3 + m
        for i in range(m):
            e[r + i] = ek[i]
        r += m
        offsets[k + 3] = r
    task_compiled.joint_limit_error(q, q_med, minus_beta, scale, jl_error)
    total_rows = rows + n
    activation, direction = _view(packed, 21), _view(packed, 22)
    a, lo, hi = _view(packed, 24), _view(packed, 25), _view(packed, 26)
    amin = 1.0
    if margin > 0.0:  # RecursiveSolver.solve_in_range's fade
        for i in range(n):
            saved[i] = activation[i]
        amin = solver_compiled.fade_activation(q, direction, lower, upper, margin, activation,
                                               rate, a, lo, hi)
    bound_lo, bound_hi = lower, upper
    if amin != 1.0:  # the stack in y of Δq = a ⊙ y
        for i in range(rows):
            for c in range(n):
                J[i, c] = J[i, c] * a[c]
        bound_lo, bound_hi = lo, hi
    status, nheld = solver_compiled.solve_stack(  # one call site: one copy of the solver
        J, e, offsets, jl_error, True, state, total_rows, damping, threshold, rank_tol, True,
        q, bound_lo, bound_hi, lock)
    dq = state[:n]
    if status != 0:
        if margin > 0.0:
            for i in range(n):
                activation[i] = saved[i]
        return 1, code, 0, 0, 1.0, 0.5
    if amin != 1.0:
        solver_compiled.fade_finish(dq, q, lower, upper, a)
    if margin > 0.0:
        fade_mask = _view(packed, 23)
        for i in range(n):
            direction[i] = dq[i] * fade_mask[i]
    if sag:
        saturated, speed, alpha = compiled.sag_and_limits(
            J_w, Jcom_w, com_w, R_ref, p_wl, p_wr, _view(packed, 27).reshape((2, n)),
            sag_weight, _view(packed, 28), sag_max, _view(packed, 29), _view(packed, 30),
            _view(packed, 31), fixed_alpha, fixed_weight, _view(packed, 32), q, dq,
            _view(packed, 33), lower, upper, q_prev, max_step, q_ref, dq_out)
    else:
        saturated, speed = compiled.apply_limits(q, dq, lower, upper, q_prev, max_step, q_ref,
                                                 dq_out)
        alpha = 0.5
    if saturated < 0:
        return 4, code, nheld, 0, 1.0, alpha
    return 0, code, nheld, saturated, speed, alpha


def _work_size(n: int, rows: int) -> int:
    """The length of `default_tick`'s ``work``: the task rows (rows × n) and errors, the range
    lock's scratch (n² + 2n), the saved activation (n), the solver's state for rows + n rows
    in levels of up to n rows (`wbc.controller.fused.work_size`'s layout)."""
    total = rows + n
    return rows * n + rows + n * n + 3 * n + n + 2 * total * n + max(
        n * (total + 4 * n) + 1, 2 * n + total)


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
        self._work = np.empty(_work_size(n, rows))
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
            extra += list(_NO_SAG)
        else:
            extra += [sag._masks, sag.inv_stiffness, sag.torque, sag.offset, sag.cop_shift,
                      sag._accel_force, ctrl._dq_total, sag.com_acceleration]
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
        whether the support alignment's finished shift is to be added (`default_tick`); the
        arrays re-packed first if an object reassigned one the kernel takes by address."""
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
        com = self.com
        duration = com.align_to_support
        if duration is None:
            align = False
        else:
            state = com._align
            if state is None or not com._align_done or t - state[0] < duration:
                return None
            align = com.reference is not None
        if stale:
            self._pack_default(ctrl, regulator, estimator)
        return align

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
        if (ctrl._tasks is not self.stack or ctrl._old_tasks is not None
                or ctrl._start is not None or not solver.jit
                or type(regulator) is not DelayRobustDamping or not regulator.jit
                or com._rows != 3
                or feet._weight != 1.0 or com._weight != 1.0 or limits._weight != 1.0
                or feet.p_desired is None or feet.R_desired is None
                or (reference is None and com.desired is None)):
            return 0
        estimator = ctrl.zmp_estimator
        align = self._ready(ctrl, t, regulator, estimator)
        if align is None:
            return 0
        ctx, info, kin = ctrl._ctx, ctrl.info, ctrl.kin
        early = reference is None or type(reference) in TIME_ONLY
        kin.update_checked(q, reference=not early)
        t_kin = _now()
        kinematics = early
        zmp = None
        estimate = False
        fl = fr = _NO_FORCES
        if forces is not None:
            if (early and type(forces) is dict and type(estimator) is ZmpEstimator
                    and estimator.jit):
                fl, fr = forces.get("left"), forces.get("right")
                k_l, k_r = estimator._k_l, estimator._k_r
                estimate = (type(fl) is np.ndarray and fl.dtype is _F64 and fl.shape == (k_l,)
                            and type(fr) is np.ndarray and fr.dtype is _F64
                            and fr.shape == (k_r,) and fl.flags.carray and fr.flags.carray)
            if not estimate:
                if kinematics:
                    kin.update_reference()
                    kinematics = False
                fl = fr = _NO_FORCES
                zmp = ctx.zmp = info.zmp = ctrl._measure_zmp(forces)
        else:
            ctx.zmp = info.zmp = None
        copy = False
        if reference is None:
            pos = desired = com.desired
            vel = velocity = com.velocity
        else:
            try:
                pos, vel = reference(t)
                if not (type(pos) is np.ndarray and type(vel) is np.ndarray
                        and pos.shape == _SHAPE3 and vel.shape == _SHAPE3
                        and pos.dtype == _F64 and vel.dtype == _F64):
                    com.set_target(pos, vel)
                    pos = desired = com.desired
                    vel = velocity = com.velocity
                else:
                    desired, velocity, copy = np.empty(3), np.empty(3), True
            except Exception:
                if kinematics:
                    kin.update_reference()
                if estimate:
                    ctx.zmp = info.zmp = ctrl._measure_zmp(forces)
                feet.compute(kin, ctx)
                raise
        align_x = align_y = 0.0
        if align:
            offset = com._align[1]
            align_x, align_y = offset[0], offset[1]
        planned = com._planned
        first = planned is None
        if first:
            planned = np.empty(3)
        dt = ctx.dt
        robot = ctrl.robot
        limit = com.max_error
        if estimate:
            neg_tol, f_limit = estimator.negative_tolerance, estimator._limit
            min_load = estimator.min_load
        else:
            neg_tol = f_limit = min_load = 0.0
        if gate is None:
            scale, gate_out = 1.0, _GATE_OUT
        else:
            scale, target, gate_out = gate.scale, gate.target, gate.output
            if scale != target:
                step = dt / gate.ramp if gate.ramp > 0 else 1.0
                scale = min(target, scale + step) if target > scale else max(target,
                                                                             scale - step)
        sag = ctrl.sag_compensation
        packed = self._packed[2]
        if sag is None:
            fixed = None
            sag_weight = sag_max = fixed_alpha = fixed_weight = 0.0
        else:  # SagCompensation.compiled_args' Python part (m a: the kernel's if a = 0)
            fixed = sag._fixed
            fixed_alpha, fixed_weight = sag._blend()
            sag_weight, sag_max = sag.weight, sag.max_offset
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
                accel, sag_weight, sag_max, fixed_alpha, fixed_weight, q, robot.lower, robot.upper,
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
        info.range_locked = held
        info.saturated = saturated
        info.speed_scale = speed
        return t_kin
