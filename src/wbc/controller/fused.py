"""The paper's stack in one compiled call after Pinocchio's pass: kinematics, ZMP, tasks,
solve and limits.

For the three tasks of `paper_stack` (relative feet pose ≻ CoM with the damping ZMP
regulator ≻ joint-limit gradient), `paper_tick` does in one kernel what the controller's
tick does in about ten calls and the Python between them: the CoM and soles in the reference
sole frame, the ZMP estimate, the feet task's error, the CoM target from its reference, the
regulator's update and the CoM task's error (with the reference governor), the joint-limit
task's error, their rows stacked, the recursive solve with the range lock, and the command
limits. Each step is the kernel the ordinary tick calls (``wbc.model.compiled``,
``kernels``, ``wbc.tasks.compiled``, ``wbc.solver.compiled.solve_stack``,
``wbc.controller.compiled.apply_limits``), in the same order on the same inputs: the same
values to the last bit, and the kinematics, the estimator's shared measurement, the tasks
and the regulator are left as their own code leaves them (the solver's own buffers are not
used: the fused tick has its own).

Why: the interpreter and numba's dispatch (≈ 0.08 µs per array argument) between those
calls cost more than the arithmetic (README, "Speed"); the arrays that their objects assign
once go to the kernel as addresses in one int64 array.

`FusedPaperTick.step` runs it when the stack is that one as built; every check of the
ordinary path that can fail is made before the kernel, in Python, or by the kernel before it
writes anything (faulty foot forces go to the estimator's own analysis, a raising reference
leaves the kinematics, the ZMP and the feet error of this tick, as there); otherwise it
returns 0 and the controller runs the ordinary tick. A solve that needs the NumPy reference
(a status of the kernels) is finished by the controller from the task rows the kernel wrote.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from wbc import kernels
from wbc.controller import compiled
from wbc.controller import compiled as controller_kernels
from wbc.controller.references import TIME_ONLY
from wbc.controller.zmp_regulation import DelayRobustDamping
from wbc.kernels import njit
from wbc.model import compiled as model_compiled
from wbc.sensing import compiled as sensing_kernels
from wbc.sensing.zmp import ZmpEstimator
from wbc.solver import compiled as solver_compiled
from wbc.solver.recursive import RecursiveSolver, StackLevel, solve_in_range
from wbc.tasks import compiled as task_compiled
from wbc.tasks.com import ComTask
from wbc.tasks.joint_limits import JointLimitTask
from wbc.tasks.regulator import RegulatorGate
from wbc.tasks.relative_foot_pose import RelativeFootPoseTask

if TYPE_CHECKING:
    from wbc.controller.controller import WholeBodyController

__all__ = ["PACKED", "FusedPaperTick", "paper_tick", "work_size"]

_F64 = np.dtype(np.float64)
_ZERO2 = np.zeros(2)
_ZERO2.flags.writeable = False  # as the estimator's (one compiled signature)
_NO_FORCES = np.zeros(0)
_GATE_OUT = np.zeros(2)  # the injection's scratch without a gate
_NO_SENSORS = np.zeros((0, 2))
_NO_SENSORS.flags.writeable = False
_NO_ZMP = (_NO_SENSORS, _NO_SENSORS, 0.0, 0.0, 0.0, np.zeros(9))
_SHAPE3 = (3,)
_now = time.perf_counter_ns


PACKED = ("kinematics buffer", "left sensors", "right sensors", "ZMP buffer", "feet e",
          "CoM relative", "CoM e", "regulator parameters", "regulator state",
          "joint-limit scale", "work", "previous command", "max step",
          "Pinocchio's joint Jacobians", "its CoM Jacobian", "its CoM", "left sole R",
          "left sole p", "right sole R", "right sole p", "support masks")
"""The arrays `paper_tick` takes by address, in order."""
_COLUMN_MAJOR = (13, 14, 16, 18)  # Pinocchio's Eigen matrices: Fortran order

if kernels.HAVE_NUMBA:
    from numba import carray, types
    from numba.core import cgutils
    from numba.extending import intrinsic

    @intrinsic
    def _voidptr(typingctx, address):
        """An int64 address as a pointer (for ``carray``)."""

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], cgutils.voidptr_t)

        return types.voidptr(types.int64), codegen

    @njit
    def _view(packed, k):
        """The float64 array number ``k`` of ``packed`` ([address, size] pairs)."""
        return carray(_voidptr(packed[2 * k]), packed[2 * k + 1], np.float64)

else:  # pragma: no cover - exercised only where numba is absent (the fused tick is off)
    def _view(packed, k):
        raise NotImplementedError


@njit
def paper_tick(ref, kinematics, estimate, fl, fr, neg_tol, f_limit, min_load, zmp_error, zmp_valid,
               feet_Rd, feet_pd, feet_gain, feet_velocity, feet_dt, feet_error, copy, pos, vel,
               desired, velocity, planned, first, dt, started, gate_scale, gate_out,
               com_gain, com_dt, com_error,
               injection, limit, held, held_set, q_med, minus_beta, jl_error, damping,
               threshold, rank_tol, q, lower, upper, q_ref, dq_out, packed):
    """One tick of the paper's stack after Pinocchio's pass: with ``kinematics``, first the
    kinematics' compiled update (``Kinematics.update_reference``) into its buffer
    (``kin_buf``: [CoM, J_com, per sole R, p, J]; ``ref`` the reference sole's index).
    Returns (status, ZMP code, joints held, joints clamped, speed scale):

    - status 3: the foot forces ``fl``, ``fr`` need the estimator's fault analysis
      (``sensing_kernels.zmp_estimate`` returned −1, its buffer ``zmp_buf`` written); nothing else
      but the kinematics.
    - status 2: the CoM reference ``pos``, ``vel`` (copied into ``desired``, ``velocity``
      if ``copy``) is not finite; nothing but the kinematics and the ZMP estimate written.
    - status 1: the task outputs are written (as each task's ``compute`` writes them; the
      new target in ``desired``, ``velocity``) and the solve needs the reference.
    - status 0: the whole tick: the command in ``q_ref``, Δq in ``dq_out`` (as
      ``apply_limits``).

    ``packed``: the addresses and sizes of the arrays that their objects assign once
    (`FusedPaperTick._pack`, in `PACKED` order); ``work`` among them: the stacked rows and
    the solver's state and scratch (`work_size`).

    ``estimate``: the ZMP from ``fl``, ``fr`` into ``zmp_buf`` (its code returned), else
    the given ``zmp_error`` and ``zmp_valid``. ``first``: ``planned`` starts at the target
    (the CoM task's first tick), else it moves by ``velocity · dt``; ``started`` False: the
    regulator's first sample (it initialises its velocity filter); ``gate_scale``,
    ``gate_out``: a `RegulatorGate`'s scale this tick and its output (the injection: the
    regulator's output times the scale; 1.0 and any (2,) array without a gate, x · 1.0 = x);
    ``limit`` ≤ 0: no reference governor.
    """
    n = q.shape[0]
    kin_buf, pos_l, pos_r, zmp_buf = (_view(packed, 0), _view(packed, 1), _view(packed, 2),
                                      _view(packed, 3))
    pos_l = pos_l.reshape((pos_l.shape[0] // 2, 2))
    pos_r = pos_r.reshape((pos_r.shape[0] // 2, 2))
    feet_e, relative, com_e = _view(packed, 4), _view(packed, 5), _view(packed, 6)
    reg_p, reg_s, scale, work = (_view(packed, 7), _view(packed, 8), _view(packed, 9),
                                 _view(packed, 10))
    q_prev, max_step = _view(packed, 11), _view(packed, 12)
    if kinematics:
        nv = n + 6
        J_w = _view(packed, 13).reshape((nv, 6)).T  # Pinocchio's (column-major) matrices
        Jcom_w = _view(packed, 14).reshape((nv, 3)).T
        R_l = _view(packed, 16).reshape((3, 3)).T
        R_r = _view(packed, 18).reshape((3, 3)).T
        masks = _view(packed, 20).reshape((2, n))
        model_compiled.reference_update(J_w, Jcom_w, _view(packed, 15), R_l, _view(packed, 17),
                                        R_r, _view(packed, 19), masks, ref, kin_buf)
    code = 0
    if estimate:
        o = 3 + 3 * n
        R_l = kin_buf[o : o + 9].reshape((3, 3))
        R_r = kin_buf[o + 12 + 6 * n : o + 21 + 6 * n].reshape((3, 3))
        code = sensing_kernels.zmp_estimate(fl, fr, pos_l, pos_r, R_l, R_r, neg_tol, f_limit, min_load,
                                    zmp_buf)
        if code < 0:
            return 3, code, 0, 0, 1.0
        zmp_valid = code != 0
    err = np.empty(2)  # the regulator's input (the estimator's error views are read-only)
    for i in range(2):
        err[i] = zmp_buf[7 + i] if estimate else zmp_error[i]
    if copy and not kernels.copy_finite(pos, vel, desired, velocity):
        return 2, code, 0, 0, 1.0
    com = kin_buf[0:3]
    Jcom = kin_buf[3 : 3 + 3 * n].reshape((3, n))
    o = 3 + 3 * n + (1 - ref) * (12 + 6 * n)  # the other sole, relative to the reference
    R = kin_buf[o : o + 9].reshape((3, 3))
    p = kin_buf[o + 9 : o + 12]
    Jfeet = kin_buf[o + 12 : o + 12 + 6 * n].reshape((6, n))
    task_compiled.pose_task(R, p, feet_Rd, feet_pd, feet_gain, feet_velocity, feet_dt, 0, 6,
                            feet_error, feet_e)
    for i in range(3):  # ComTask._relative_com
        if first:
            planned[i] = desired[i]
        else:
            planned[i] += velocity[i] * dt
        relative[i] = com[i] - planned[i]
    if not started:
        reg_s[4] = relative[0]
        reg_s[5] = relative[1]
    controller_kernels.delay_robust_damping_update(relative, err, zmp_valid, dt, reg_p, reg_s)
    for i in range(2):  # RegulatorGate.update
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
    task_compiled.joint_limit_error(q, q_med, minus_beta, scale, jl_error)
    rows = 9 + n  # the task rows and a lock level of up to n
    J = work[: 9 * n].reshape((9, n))
    e = work[9 * n : 9 * n + 9]
    o = 9 * n + 9
    lock = work[o : o + n * n + 2 * n]
    state = work[o + n * n + 2 * n :]
    offsets = np.empty(3, np.int64)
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
    status, nheld = solver_compiled.solve_stack(
        J, e, offsets, jl_error, True, state, rows, damping, threshold, rank_tol, True, q,
        lower, upper, lock)
    if status != 0:
        return 1, code, 0, 0, 1.0
    saturated, speed = compiled.apply_limits(q, state[:n], lower, upper, q_prev, max_step,
                                             q_ref, dq_out)
    return 0, code, nheld, saturated, speed


def work_size(n: int) -> int:
    """The length of `paper_tick`'s ``work``: 9 task rows (n,) and their errors, the range
    lock's scratch (n² + 2n), the solver's state for 9 + n rows in levels of up to n rows
    (`RecursiveSolver`'s layout: Δq, the two row stacks, the level scratch)."""
    rows = 9 + n
    return 9 * n + 9 + n * n + 2 * n + n + 2 * rows * n + max(
        n * (rows + 4 * n) + 1, 2 * n + rows)


class FusedPaperTick:
    """`paper_tick` for a controller whose stack is the paper's three tasks (a
    `RelativeFootPoseTask`, a `ComTask` with a compiled `DelayRobustDamping`, gated or not,
    a `JointLimitTask`) on a compiled `RecursiveSolver` with the range lock alone.

    Built for a stack (`build`, None for any other); `step` checks on each tick what may
    have changed since (weights, targets, the regulator, the support alignment, the
    solver's fade, a blend, the start fade, the sag compensation) and runs the kernel, or
    returns 0 (nothing done) for the ordinary tick.
    """

    def __init__(self, ctrl: WholeBodyController, feet: RelativeFootPoseTask, com: ComTask,
                 limits: JointLimitTask):
        self.stack = ctrl._tasks
        self.feet, self.com, self.limits = feet, com, limits
        self._work = np.empty(work_size(ctrl.robot.n))
        self._arrays: tuple = ()
        self._packed: tuple = (None, None, None)

    def _pack(self, ctrl: WholeBodyController, regulator: DelayRobustDamping,
              estimator: object) -> tuple:
        """``(regulator, estimator, addresses)``: the kernel's ``packed``, the addresses and
        sizes of the arrays that their objects assign once, when built (private), for this
        regulator and ZMP estimator (a stand-in's: placeholders, never read)."""
        pos_l, pos_r, _, _, _, zmp_buf = (estimator.shared_inputs()
                                          if type(estimator) is ZmpEstimator else _NO_ZMP)
        J_w, Jcom_w, com_w, R_l, p_l, R_r, p_r, masks, buf = ctrl.kin.reference_arrays()
        arrays = (buf, pos_l, pos_r, zmp_buf, self.feet._e, self.com._relative, self.com._e,
                  regulator._params, regulator._state, self.limits._scale, self._work,
                  ctrl._q_ref_prev, ctrl._max_step, J_w, Jcom_w, com_w, R_l, p_l, R_r, p_r,
                  masks)
        for k, a in enumerate(arrays):  # what the kernel's views assume
            if not (a.dtype == _F64 and (a.flags.f_contiguous if k in _COLUMN_MAJOR
                                         else a.flags.c_contiguous)):
                raise TypeError(f"the fused tick's {PACKED[k]} is not a contiguous float64 "
                                "array of the expected order")
        # numba unboxes each array argument (≈ 0.08 µs); the addresses go in one array. The
        # arrays stay alive with this fused tick, and their objects never reassign them.
        self._arrays = arrays
        self._packed = (regulator, estimator, np.array(
            [x for a in arrays for x in (a.ctypes.data, a.size)], dtype=np.int64))
        return self._packed

    @classmethod
    def build(cls, ctrl: WholeBodyController) -> FusedPaperTick | None:
        """The fused tick for ``ctrl``'s current stack, or None if it is not the paper's."""
        tasks = ctrl._tasks
        if not (ctrl.jit and kernels.HAVE_NUMBA and len(tasks) == 3
                and type(ctrl.solver) is RecursiveSolver and ctrl.kin.jit):
            return None
        feet, com, limits = tasks
        if not (type(feet) is RelativeFootPoseTask and type(com) is ComTask
                and type(limits) is JointLimitTask):
            return None
        return cls(ctrl, feet, com, limits)

    def _inputs(self, ctrl: WholeBodyController, t: float, q: np.ndarray,
                forces: Mapping[str, np.ndarray] | None, reference: object,
                estimator: object) -> tuple:
        """The tick's inputs, shared by the fused ticks: the kinematics (Pinocchio's pass; the
        reference-frame update left to the kernel for a `TIME_ONLY` CoM reference), whether
        the kernel estimates the ZMP from ``forces`` (else the ordinary estimate, here), and
        the CoM target from its reference. Returns ``(t_kin, kinematics, estimate, zmp, fl,
        fr, pos, vel, desired, velocity, copy)``."""
        feet, com = self.feet, self.com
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
            if not estimate:  # the ordinary estimate (conversions, checks, a stand-in)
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
                    com.set_target(pos, vel)  # converts, or raises as the ordinary tick does
                    pos = desired = com.desired
                    vel = velocity = com.velocity
                else:
                    desired, velocity, copy = np.empty(3), np.empty(3), True
            except Exception:  # the kinematics, ZMP and feet error are this tick's, as there
                if kinematics:
                    kin.update_reference()
                if estimate:
                    ctx.zmp = info.zmp = ctrl._measure_zmp(forces)
                feet.compute(kin, ctx)
                raise
        return t_kin, kinematics, estimate, zmp, fl, fr, pos, vel, desired, velocity, copy

    @staticmethod
    def _gate_and_estimate(gate: RegulatorGate | None, estimator: object, estimate: bool,
                           dt: float) -> tuple:
        """``(neg_tol, f_limit, min_load)`` of the kernel's ZMP estimate (zeros without it) and
        ``(scale, gate_out)`` of the supervisor's gate: `RegulatorGate.update`'s ramp (it does
        not read the regulator's output), or 1 and a dummy without a gate."""
        if estimate:
            neg_tol, f_limit = estimator.negative_tolerance, estimator._limit
            min_load = estimator.min_load
        else:
            neg_tol = f_limit = min_load = 0.0
        if gate is None:
            return neg_tol, f_limit, min_load, 1.0, _GATE_OUT
        scale, target, gate_out = gate.scale, gate.target, gate.output
        if scale != target:
            step = dt / gate.ramp if gate.ramp > 0 else 1.0
            scale = min(target, scale + step) if target > scale else max(target, scale - step)
        return neg_tol, f_limit, min_load, scale, gate_out

    def step(self, ctrl: WholeBodyController, t: float, q: np.ndarray,
             forces: Mapping[str, np.ndarray] | None) -> int:
        """The tick from the kinematics on, into ``ctrl`` (its kinematics, ZMP measurement,
        command, `TickInfo`); returns the time [ns] Pinocchio's pass ended, or 0 (nothing
        done) if this tick cannot be fused: the stack is not the one built for, or a blend,
        the start fade, the sag compensation, the solver's fade, a NumPy regulator,
        the CoM task on x, y only or with the support alignment, a weight below 1, a target
        not set. (Checked each tick: each can change between ticks.)

        A CoM reference of a `TIME_ONLY` kind (or none) is called before the kinematics'
        reference-frame update and the ZMP estimate, which the kernel then runs; any other
        is called after both, as in the ordinary tick (it may read them)."""
        feet, com, limits = self.feet, self.com, self.limits
        solver = ctrl.solver
        regulator = gate = com._active
        if type(gate) is RegulatorGate:
            regulator = gate.inner
        else:
            gate = None
        reference = com.reference
        if (ctrl._tasks is not self.stack or ctrl._old_tasks is not None
                or ctrl._start is not None or ctrl.sag_compensation is not None
                or solver.limit_margin > 0.0 or not solver.jit
                or type(regulator) is not DelayRobustDamping or not regulator.jit
                or com.align_to_support is not None or com._rows != 3
                or feet._weight != 1.0 or com._weight != 1.0 or limits._weight != 1.0
                or feet.p_desired is None or feet.R_desired is None
                or (reference is None and com.desired is None)):
            return 0
        estimator = ctrl.zmp_estimator
        ctx, info, kin = ctrl._ctx, ctrl.info, ctrl.kin
        (t_kin, kinematics, estimate, zmp, fl, fr, pos, vel, desired, velocity,
         copy) = self._inputs(ctrl, t, q, forces, reference, estimator)
        planned = com._planned
        first = planned is None
        if first:
            planned = np.empty(3)
        dt = ctx.dt
        robot = ctrl.robot
        limit = com.max_error
        neg_tol, f_limit, min_load, scale, gate_out = self._gate_and_estimate(
            gate, estimator, estimate, dt)
        packed = self._packed
        if packed[0] is not regulator or packed[1] is not estimator:
            packed = self._pack(ctrl, regulator, estimator)
        while True:
            if estimate:
                zmp_error, zmp_valid = _ZERO2, False
            elif zmp is not None and zmp.valid:
                zmp_error, zmp_valid = zmp.error, True
            else:
                zmp_error, zmp_valid = _ZERO2, False
            status, code, held, saturated, speed = paper_tick(
                kin._ref_index, kinematics, estimate, fl, fr, neg_tol, f_limit, min_load, zmp_error,
                zmp_valid, feet.R_desired, feet.p_desired, feet._gain, feet.velocity,
                dt + feet.lead, feet.error, copy, pos, vel, desired, velocity, planned, first,
                dt, regulator._started, scale, gate_out, com._gain, dt + com.lead, com.error, com.injection,
                0.0 if limit is None else limit, com._held, com._held_set, limits.q_med,
                -limits._beta, limits.error, solver.damping, solver.threshold,
                solver.rank_tol, q, robot.lower, robot.upper, ctrl.q_ref, info.dq,
                packed[2])
            if status != 3:
                break
            # faulty readings: the estimator's own analysis, then the kernel without it
            estimate = kinematics = False
            zmp = ctx.zmp = info.zmp = ctrl._measure_zmp(forces)
        if estimate:
            zmp = ctx.zmp = info.zmp = estimator.shared_measurement(code)
        if status == 2:
            feet.compute(kin, ctx)
            com.set_target(pos, vel)  # raises the ordinary tick's error
        com.desired, com.velocity = desired, velocity
        com._planned = planned
        regulator._started = True
        if gate is not None:
            gate.scale = scale
        if limit is not None:
            com._held_set = True
        info.blending = False
        if status == 1:  # the reference solve (the compiled one gave up), the ordinary finish
            levels = [StackLevel(kin.relative_foot_jacobian(), feet._e),
                      StackLevel(kin.com_jacobian(), com._e), StackLevel(None, limits.error)]
            dq, info.range_locked = solve_in_range(
                levels, solver.n, q, robot.lower, robot.upper, solver.damping,
                solver.threshold, solver.rank_tol)
            ctrl._finish(t, q, dq, forces)
            return t_kin
        info.range_locked = held
        info.saturated = saturated
        info.speed_scale = speed
        return t_kin
