"""`default_tick`: the kernel of `wbc.controller.fused_default` (the default stack's tick
after Pinocchio's pass in one compiled call), and the layout of what it takes.

Each step is the kernel the ordinary tick calls, in its order (see `fused_default`'s
docstring); the arrays their objects assign once come as addresses (`wbc.controller.fused`).
"""

from __future__ import annotations

import math

import numpy as np

from wbc import kernels
from wbc.controller import compiled
from wbc.controller import compiled as controller_kernels
from wbc.controller.fused import _view
from wbc.kernels import njit
from wbc.model import compiled as model_compiled
from wbc.sensing import compiled as sensing_kernels
from wbc.solver import compiled as solver_compiled
from wbc.tasks import compiled as task_compiled

__all__ = ["default_tick", "work_size"]

_BASE = 36
"""`paper_tick`'s 21 packed arrays, then the fade's (activation, direction, mask, a, lo,
hi), the sag's (masks, 1/k, torque, offset, CoP shift, m a, Δq + offset, the planned CoM
acceleration), the support alignment's applied shift, then the middle tasks' (`_FRAME` or `_POSTURE` each)."""
_FRAME = 12  # world R (column-major), p, mask, R, p, J out, R_d, p_d, gain, velocity, error, e
_POSTURE = 4  # desired, gain, error, e
_NO_SAG = tuple(np.zeros(1) for _ in range(8))
_NO_START = np.zeros(0)  # the start fade's offset when there is none


@njit
def default_tick(ref, kinematics, estimate, fl, fr, neg_tol, f_limit, min_load, zmp_error,
                 zmp_valid, feet_Rd, feet_pd, feet_gain, feet_velocity, feet_dt, feet_error,
                 copy, pos, vel, desired, velocity, align, align_x, align_y, planned, first, dt,
                 started, gate_scale, gate_out, com_gain, com_dt, com_error, injection, limit,
                 held, held_set, q_med, minus_beta, jl_error, damping, threshold, rank_tol,
                 margin, rate, sag, accel, sag_weight, sag_max, fixed_alpha, fixed_weight,
                 start, start_w, start_offset, q, lower, upper, q_ref, dq_out, table, leads,
                 packed):
    """One tick of a default-shaped stack after Pinocchio's pass; the arguments and the
    first statuses are `paper_tick`'s (3: the forces need the estimator's analysis, 2: the
    CoM reference is not finite, 1: the task outputs written, the solve needs the reference,
    the fade's activation left as it was), and 4: Δq in ``work``'s state (and the solver's
    direction written), the command refused by the compiled limits (not finite); 5, with
    nothing written: the sag's planned CoM acceleration is not zero, its force ``m a`` is
    the caller's (``SagCompensation.compiled_args``; ``accel`` True: given). Returns
    (status, ZMP code, joints held, joints clamped, speed scale, the sag's α).

    ``align`` (`ComTask._align_target`): 0 none, 1 its finished shift (``align_x``,
    ``align_y``) added to the target a reference wrote, 2 the shift so far (x, y) replacing
    the one applied (packed), 3 the same on a target a reference wrote; ``start``
    (`WholeBodyController._start_fade`): 0 none, 1 Δq + ``start_w`` · ``start_offset``,
    2 the same with the offset made first (the command held minus this one); ``margin`` >
    0: the fade (``rate``: its rise per tick);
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
        code = sensing_kernels.zmp_estimate(fl, fr, pos_l, pos_r, R_l, R_r, neg_tol, f_limit, min_load,
                                    zmp_buf)
        if code < 0:
            return 3, code, 0, 0, 1.0, 0.5
        zmp_valid = code != 0
    err = np.empty(2)
    for i in range(2):
        err[i] = zmp_buf[7 + i] if estimate else zmp_error[i]
    if copy and not kernels.copy_finite(pos, vel, desired, velocity):
        return 2, code, 0, 0, 1.0, 0.5
    if align == 1:  # ComTask._align_target, the shift applied: on top of the reference's target
        desired[0] += align_x
        desired[1] += align_y
    elif align >= 2:  # the shift so far, for the one applied
        applied = _view(packed, 35)
        if align == 3:
            applied[0] = 0.0
            applied[1] = 0.0
        desired[0] += align_x - applied[0]
        desired[1] += align_y - applied[1]
        applied[0] = align_x
        applied[1] = align_y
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
    controller_kernels.delay_robust_damping_update(relative, err, zmp_valid, dt, reg_p, reg_s)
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
    if start != 0:  # WholeBodyController._finish_jit with the start fade
        for i in range(n):
            if not math.isfinite(dq[i]):
                return 4, code, nheld, 0, 1.0, 0.5
        total = _view(packed, 33)
        alpha = 0.5
        if sag:
            offset = _view(packed, 30)
            alpha = controller_kernels.sag_model(
                J_w, Jcom_w, com_w, R_ref, p_wl, p_wr, _view(packed, 27).reshape((2, n)),
                sag_weight, _view(packed, 28), sag_max, _view(packed, 29), offset,
                _view(packed, 31), fixed_alpha, fixed_weight, _view(packed, 32))
            for i in range(n):
                total[i] = dq[i] + offset[i]
        else:
            for i in range(n):
                total[i] = dq[i]
        for i in range(n):
            if start == 2:
                start_offset[i] = q_prev[i] - (q[i] + total[i])
            total[i] = total[i] + start_w * start_offset[i]
        saturated, speed = compiled.apply_limits(q, total, lower, upper, q_prev, max_step,
                                                 q_ref, dq_out)
    elif sag:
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


def work_size(n: int, rows: int) -> int:
    """The length of `default_tick`'s ``work``: the task rows (rows × n) and errors, the range
    lock's scratch (n² + 2n), the saved activation (n), the solver's state for rows + n rows
    in levels of up to n rows (`wbc.controller.fused.work_size`'s layout)."""
    total = rows + n
    return rows * n + rows + n * n + 3 * n + n + 2 * total * n + max(
        n * (total + 4 * n) + 1, 2 * n + total)
