"""Compiled (numba) kernels of the controller's command: ``WholeBodyController``'s limits, and
the same after the sag compensation's offsets in one call.

The NumPy reference is ``WholeBodyController._apply_limits`` (the ``jit=False`` path) after
``SagCompensation.update``; tests compare both.
"""

from __future__ import annotations

import math

from wbc.kernels import njit as _njit
from wbc.sensing.compiled import lowpass_derivative

__all__ = ["apply_limits", "sag_and_limits"]


@_njit
def apply_limits(q, dq, lower, upper, q_prev, max_step, q_ref, dq_out):
    """The command limits of ``WholeBodyController._apply_limits``, in one call.

    ``d = q + Δq − q_prev``; if ``ρ = max |d_i| / step_i > 1`` the whole change is scaled by
    1/ρ (speed limits, keeping its direction); then ``q_ref = clip(q_prev + d, lower,
    upper)``. Copies Δq into ``dq_out`` and ``q_ref`` into ``q_prev``. Returns (number of
    joints clamped to their range, speed scale ≤ 1), or (−1, 1.0) with nothing written when Δq
    is not finite.
    """
    n = q.shape[0]
    for i in range(n):
        if not math.isfinite(dq[i]):
            return -1, 1.0
    ratio = -math.inf
    nan = False
    for i in range(n):
        dq_out[i] = dq[i]
        x = q[i] + dq[i]
        d = x - q_prev[i]
        q_ref[i] = d
        r = abs(d) / max_step[i]
        if r != r:
            nan = True  # np.max propagates NaN, and NaN > 1 is False: no scaling
        elif r > ratio:
            ratio = r
    scale = 1.0
    if ratio > 1.0 and not nan:
        scale = 1.0 / ratio
        for i in range(n):
            q_ref[i] /= ratio
    saturated = 0
    for i in range(n):
        x = q_ref[i] + q_prev[i]
        if x < lower[i] or x > upper[i]:
            saturated += 1
        x = min(max(x, lower[i]), upper[i])
        q_ref[i] = x
        q_prev[i] = x
    return saturated, scale


@_njit
def sag_and_limits(J, Jcom, com, R_ref, p_l, p_r, masks, weight, inv_k, max_offset, torque,
                   offset, shift, fixed_alpha, fixed_weight, accel_force, q, dq, total, lower,
                   upper, q_prev, max_step, q_ref, dq_out):
    """``sag_model`` (its arguments first), ``total = Δq + offset``, then
    ``apply_limits(q, total, ...)``: the tick's end with the model sag compensation, in one
    call. Returns (joints clamped, speed scale, the sag's left share α); (−2, 1.0, 0.5) with
    nothing written when Δq is not finite, (−1, 1.0, α) when Δq + offset is not (the sag's
    outputs then written, the command not)."""
    for i in range(dq.shape[0]):
        if not math.isfinite(dq[i]):
            return -2, 1.0, 0.5
    alpha = sag_model(J, Jcom, com, R_ref, p_l, p_r, masks, weight, inv_k, max_offset, torque,
                      offset, shift, fixed_alpha, fixed_weight, accel_force)
    for i in range(dq.shape[0]):
        total[i] = dq[i] + offset[i]
    saturated, scale = apply_limits(q, total, lower, upper, q_prev, max_step, q_ref, dq_out)
    return saturated, scale, alpha


@_njit
def paper_pd_update(error, p, s):
    """``PaperPD.update`` once its filters are initialised. p = [kp, kd, α_ε, α_ε̇, 1/dt];
    s = [output (2) | ε low-pass y, tmp (2 × 2) | derivative y, tmp, prev, d (4 × 2)]."""
    for i in range(2):
        t = error[i] - s[2 + i]
        t *= p[2]
        s[4 + i] = t
        s[2 + i] += t
    lowpass_derivative(s[2:4], s[6:8], s[8:10], s[10:12], s[12:14], p[3], p[4])
    for i in range(2):
        s[i] = p[0] * s[2 + i]
        s[i] += p[1] * s[12 + i]



@_njit
def delay_robust_damping_update(com, error, valid, dt, p, s):
    """``DelayRobustDamping.update`` after its first sample, in the NumPy path's order.
    p = [kv (2), α (2), ki (2), ℓ_max (2), dt/τ, 1/dt]; s = [output, ℓ, low-passed CoM,
    velocity (2 each)]."""
    for i in range(2):
        previous = s[4 + i]
        s[4 + i] = previous + p[2 + i] * (com[i] - previous)
        s[6 + i] = (s[4 + i] - previous) * p[9]
        v = s[2 + i]
        v -= v * p[8]
        if valid:
            v += p[4 + i] * error[i] * dt
        if v < -p[6 + i]:
            v = -p[6 + i]
        elif v > p[6 + i]:
            v = p[6 + i]
        s[2 + i] = v
        s[i] = -p[i] * s[6 + i] + v



@_njit
def sag_model(J, Jcom, com, R_ref, p_l, p_r, masks, weight, inv_k, max_offset, torque, offset,
              shift, fixed_alpha, fixed_weight, accel_force):
    """The model-based sag compensation (``SagCompensation``, ``forces="model"``) in one call.

    From Pinocchio's joint Jacobians ``J`` (6, nv, world frame), the CoM Jacobian ``Jcom``
    (3, nv) and CoM ``com`` of the same update, the reference sole's world rotation ``R_ref``
    (up = its z column) and the soles' origins ``p_l``, ``p_r``, their support ``masks``
    (2, n): ``torque = weight · J_comᵀ up − Σ_feet J_footᵀ w_foot`` (the generalized gravity
    of a floating base is ``−M J_comᵀ g``), ``offset = clip(torque · inv_k, ±max_offset)``,
    ``shift`` the CoP shift δ; returns the left share α (blended with weight
    ``fixed_weight`` ∈ [0, 1] toward ``fixed_alpha``: single support). ``accel_force`` (3,)
    [N], ``m a`` of a planned CoM acceleration ``a`` (world axes; zeros: static): the contact
    force is then ``F = weight · up + m a`` (a uniform acceleration is a change of gravity), at
    the CoP where the line through the CoM along ``F`` meets the sole plane (the ZMP), and
    ``J_comᵀ F`` replaces ``weight · J_comᵀ up``.
    """
    n = torque.shape[0]
    nv = J.shape[1]
    b = nv - n
    u0, u1, u2 = R_ref[0, 2], R_ref[1, 2], R_ref[2, 2]
    d0, d1, d2 = p_l[0] - p_r[0], p_l[1] - p_r[1], p_l[2] - p_r[2]
    s = d0 * u0 + d1 * u1 + d2 * u2
    d0 -= s * u0
    d1 -= s * u1
    d2 -= s * u2
    dd = d0 * d0 + d1 * d1 + d2 * d2
    f0 = weight * u0 + accel_force[0]
    f1 = weight * u1 + accel_force[1]
    f2 = weight * u2 + accel_force[2]
    # the CoP: the CoM moved along F onto the sole plane (through p_r, normal up)
    h = ((com[0] - p_r[0]) * u0 + (com[1] - p_r[1]) * u1 + (com[2] - p_r[2]) * u2) / (
        f0 * u0 + f1 * u1 + f2 * u2)
    q0, q1, q2 = com[0] - h * f0, com[1] - h * f1, com[2] - h * f2
    if dd < 1e-12:
        alpha = 0.5
    else:
        alpha = ((q0 - p_r[0]) * d0 + (q1 - p_r[1]) * d1 + (q2 - p_r[2]) * d2) / dd
        if 0.0 > alpha:
            alpha = 0.0
        if 1.0 < alpha:
            alpha = 1.0
    alpha += fixed_weight * (fixed_alpha - alpha)
    beta = 1.0 - alpha
    c0 = q0 - alpha * p_l[0] - beta * p_r[0]
    c1 = q1 - alpha * p_l[1] - beta * p_r[1]
    c2 = q2 - alpha * p_l[2] - beta * p_r[2]
    s = c0 * u0 + c1 * u1 + c2 * u2
    c0 -= s * u0
    c1 -= s * u1
    c2 -= s * u2
    shift[0], shift[1], shift[2] = c0, c1, c2
    m0 = c1 * f2 - c2 * f1
    m1 = c2 * f0 - c0 * f2
    m2 = c0 * f1 - c1 * f0
    # per foot: the force f and the moment about the world origin p × f + m (scaled by the share)
    pl0 = p_l[1] * f2 - p_l[2] * f1 + m0
    pl1 = p_l[2] * f0 - p_l[0] * f2 + m1
    pl2 = p_l[0] * f1 - p_l[1] * f0 + m2
    pr0 = p_r[1] * f2 - p_r[2] * f1 + m0
    pr1 = p_r[2] * f0 - p_r[0] * f2 + m1
    pr2 = p_r[0] * f1 - p_r[1] * f0 + m2
    for j in range(n):
        c = b + j
        v0, v1, v2 = J[0, c], J[1, c], J[2, c]
        w0, w1, w2 = J[3, c], J[4, c], J[5, c]
        tau = Jcom[0, c] * f0 + Jcom[1, c] * f1 + Jcom[2, c] * f2
        fv = f0 * v0 + f1 * v1 + f2 * v2
        if masks[0, j] != 0.0:
            tau -= alpha * (fv + pl0 * w0 + pl1 * w1 + pl2 * w2)
        if masks[1, j] != 0.0:
            tau -= beta * (fv + pr0 * w0 + pr1 * w1 + pr2 * w2)
        torque[j] = tau
        o = tau * inv_k[j]
        if o < -max_offset:
            o = -max_offset
        if o > max_offset:
            o = max_offset
        offset[j] = o
    return alpha



@_njit
def command_check(q_ref, q_prev, lower, upper, max_step, tol):
    """The scenario runner's check of one command, then ``q_prev[:] = q_ref``: returns
    (finite, beyond the joint range or the joint speeds by more than ``tol``)."""
    finite = True
    bad = False
    for i in range(q_ref.shape[0]):
        v = q_ref[i]
        if not math.isfinite(v):
            finite = False
        if v < lower[i] - tol or v > upper[i] + tol or abs(v - q_prev[i]) > max_step[i] + tol:
            bad = True
        q_prev[i] = v
    return finite, bad

