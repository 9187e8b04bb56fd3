"""The paper's stack in one compiled call after the kinematics: tasks, solve and limits.

For the three tasks of `paper_stack` (relative feet pose ≻ CoM with the damping ZMP
regulator ≻ joint-limit gradient), `paper_tick` does in one kernel what the controller's
tick does in about ten calls and the Python between them: the feet task's error, the CoM
target from its reference, the regulator's update and the CoM task's error (with the
reference governor), the joint-limit task's error, their rows stacked into the solver's
buffers, the recursive solve with the range lock, and the command limits. Each step is the
kernel the ordinary tick calls (``wbc.tasks.compiled``, ``kernels``,
``wbc.solver.compiled.solve_stack``, ``wbc.controller.compiled.apply_limits``), in the same
order on the same buffers: the same values to the last bit, and the tasks, the regulator
and the solver are left as their own code leaves them.

Why: the interpreter and numba's dispatch (≈ 0.1 µs per array argument) between those calls
cost more than the arithmetic (README, "Speed").

`FusedPaperTick.step` runs it when the stack is that one as built (every check of the
ordinary path that can fail is made before the kernel, in Python, or by the kernel before it
writes anything); otherwise it returns False and the controller runs the ordinary tick. A
solve that needs the NumPy reference (a status of the kernels) is finished by the
controller from the task rows the kernel wrote.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from wbc import kernels
from wbc.controller import compiled
from wbc.controller.zmp_regulation import DelayRobustDamping
from wbc.kernels import njit
from wbc.solver import compiled as solver_compiled
from wbc.solver.recursive import RecursiveSolver, StackLevel, solve_in_range
from wbc.solver.stacked import stacked_buffers
from wbc.tasks import compiled as task_compiled
from wbc.tasks.com import ComTask
from wbc.tasks.joint_limits import JointLimitTask
from wbc.tasks.relative_foot_pose import RelativeFootPoseTask

if TYPE_CHECKING:
    from wbc.controller.controller import WholeBodyController
    from wbc.sensing.zmp import ZmpMeasurement

__all__ = ["FusedPaperTick", "paper_tick"]

_F64 = np.dtype(np.float64)
_ZERO2 = np.zeros(2)
_SHAPE3 = (3,)


@njit
def paper_tick(kin_buf, ref, feet_Rd, feet_pd, feet_gain, feet_velocity, feet_dt, feet_error,
               feet_e, copy, pos, vel, desired, velocity, planned, first, relative, zmp_error,
               zmp_valid, dt, started, reg_p, reg_s, com_gain, com_dt, com_error, injection, com_e,
               limit, held, held_set, q_med, minus_beta, scale, jl_error, J, e, offsets, state,
               rows, damping, threshold, rank_tol, q, lower, upper, lock, q_prev, max_step,
               q_ref, dq_out):
    """One tick of the paper's stack after the kinematics (``kin_buf``: the buffer of
    ``Kinematics``' compiled update, [CoM, J_com, per sole R, p, J]; ``ref`` the reference
    sole's index). Returns (status, joints held, joints clamped, speed scale):

    - status 2: the CoM reference ``pos``, ``vel`` (copied into ``desired``, ``velocity``
      if ``copy``) is not finite; nothing written.
    - status 1: the task outputs are written (as each task's ``compute`` writes them; the
      new target in ``desired``, ``velocity``) and the solve needs the reference.
    - status 0: the whole tick: Δq in ``state[:n]``, the command in ``q_ref`` (as
      ``apply_limits``).

    ``first``: ``planned`` starts at the target (the CoM task's first tick), else it moves by
    ``velocity · dt``; ``started`` False: the regulator's first sample (it initialises its
    velocity filter); ``limit`` ≤ 0: no reference governor.
    """
    if copy and not kernels.copy_finite(pos, vel, desired, velocity):
        return 2, 0, 0, 1.0
    n = q.shape[0]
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
    kernels.delay_robust_damping_update(relative, zmp_error, zmp_valid, dt, reg_p, reg_s)
    task_compiled.com_task(desired, com, reg_s[0:2], True, com_gain, velocity, com_dt,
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
        J[:9], e[:9], offsets[:3], jl_error, True, state, rows, damping, threshold, rank_tol,
        True, q, lower, upper, lock)
    if status != 0:
        return 1, 0, 0, 1.0
    saturated, speed = compiled.apply_limits(q, state[:n], lower, upper, q_prev, max_step,
                                             q_ref, dq_out)
    return 0, nheld, saturated, speed


class FusedPaperTick:
    """`paper_tick` for a controller whose stack is the paper's three tasks (a
    `RelativeFootPoseTask`, a `ComTask` with a compiled `DelayRobustDamping`, a
    `JointLimitTask`) on a compiled `RecursiveSolver` with the range lock alone.

    Built for a stack (`build`, None for any other); `step` checks on each tick what may
    have changed since (weights, targets, the regulator's gate, the support alignment, the
    solver's fade, a blend, the start fade, the sag compensation) and runs the kernel, or
    returns False (nothing done) for the ordinary tick.
    """

    def __init__(self, ctrl: WholeBodyController, feet: RelativeFootPoseTask, com: ComTask,
                 limits: JointLimitTask):
        self.stack = ctrl._tasks
        self.feet, self.com, self.limits = feet, com, limits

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

    def step(self, ctrl: WholeBodyController, t: float, q: np.ndarray,
             zmp: ZmpMeasurement | None, forces: Mapping[str, np.ndarray] | None) -> bool:
        """The tick after the kinematics and the ZMP estimate, into ``ctrl`` (its command, its
        `TickInfo`); False if this stack or state needs the ordinary tick (nothing done)."""
        feet, com, limits = self.feet, self.com, self.limits
        solver = ctrl.solver
        regulator = com._active
        if (ctrl._tasks is not self.stack or ctrl._old_tasks is not None
                or ctrl._start is not None or ctrl.sag_compensation is not None
                or solver.limit_margin > 0.0 or not solver.jit
                or type(regulator) is not DelayRobustDamping or not regulator.jit
                or com.align_to_support is not None or com._rows != 3
                or feet._weight != 1.0 or com._weight != 1.0 or limits._weight != 1.0
                or feet.p_desired is None or feet.R_desired is None):
            return False
        reference = com.reference
        copy = False
        if reference is None:
            if com.desired is None:
                return False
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
            except Exception:
                feet.compute(ctrl.kin, ctrl._ctx)  # its error is this tick's, as there
                raise
        planned = com._planned
        first = planned is None
        if first:
            planned = np.empty(3)
        if zmp is not None and zmp.valid:
            zmp_error, zmp_valid = zmp.error, True
        else:
            zmp_error, zmp_valid = _ZERO2, False
        ctx = ctrl._ctx
        dt = ctx.dt
        robot, info, kin = ctrl.robot, ctrl.info, ctrl.kin
        J, e, offsets, state, rows, lock = stacked_buffers(solver, 9, 2)
        limit = com.max_error
        status, held, saturated, speed = paper_tick(
            kin._buf, kin._ref_index, feet.R_desired, feet.p_desired, feet._gain,
            feet.velocity, dt + feet.lead, feet.error, feet._e, copy, pos, vel, desired,
            velocity, planned, first, com._relative, zmp_error, zmp_valid, dt,
            regulator._started, regulator._params,
            regulator._state, com._gain, dt + com.lead, com.error, com.injection, com._e,
            0.0 if limit is None else limit, com._held, com._held_set, limits.q_med,
            -limits._beta, limits._scale, limits.error, J, e, offsets, state, rows,
            solver.damping, solver.threshold, solver.rank_tol, q, robot.lower, robot.upper,
            lock, ctrl._q_ref_prev, ctrl._max_step, ctrl.q_ref, info.dq)
        if status == 2:
            feet.compute(kin, ctx)
            com.set_target(pos, vel)  # raises the ordinary tick's error
            return False  # pragma: no cover - set_target raised
        com.desired, com.velocity = desired, velocity
        com._planned = planned
        regulator._started = True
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
            return True
        info.range_locked = held
        info.saturated = saturated
        info.speed_scale = speed
        return True
