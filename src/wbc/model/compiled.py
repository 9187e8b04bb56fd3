"""Compiled (numba) kernels of the kinematics: Pinocchio's robust SO(3) log and the CoM and
frame Jacobians in the reference sole frame, straight from Pinocchio's joint Jacobians.

Their NumPy references are ``wbc.model.so3`` (``pin.log3``) and the NumPy path of
``wbc.model.kinematics.Kinematics`` (``jit=False``); tests compare both to 1e-14.
"""

from __future__ import annotations

import math

import numpy as np

from wbc.kernels import njit as _njit

__all__ = ["copy_q", "log3", "orientation_error", "reference_com", "reference_frame",
           "reference_update"]


# ----- SO(3) -----------------------------------------------------------------------------------

_EPS = float(np.finfo(float).eps)
_PREC2 = _EPS ** (1.0 / 3.0)  # Pinocchio's TaylorSeriesExpansion<double>::precision<2>()


@_njit
def _theta_axis(i0, val, R, axis):
    """Pinocchio's ``internal::compute_theta_axis`` (the θ ≈ π branch of log3)."""
    i1 = (i0 + 1) % 3
    i2 = (i0 + 2) % 3
    sign = 1.0 if R[i2, i1] >= R[i1, i2] else -1.0
    s = math.sqrt(val + _EPS + _EPS * _EPS) * sign
    axis[i0] = s / 2.0
    axis[i1] = 1.0 / (2.0 * s) * (R[i1, i0] + R[i0, i1])
    axis[i2] = 1.0 / (2.0 * s) * (R[i2, i0] + R[i0, i2])
    w = 1.0 / (2.0 * s) * (R[i2, i1] - R[i1, i2])
    norm = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    angle = 2.0 * math.atan2(norm, w)
    axis[0] /= norm
    axis[1] /= norm
    axis[2] /= norm
    return angle


@_njit
def log3(R, out):
    """``out = log(R)^∨`` (3,): a port of Pinocchio's ``log3`` (renormalised R, Taylor series
    near θ = 0, the axis from the symmetric part near θ = π)."""
    Rn = np.empty((3, 3))
    # renormalize_rotation_matrix: columns 0, 1 normalised, 2 = 0 × 1, 0 = 1 × 2
    n0 = math.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2 + R[2, 0] ** 2)
    n1 = math.sqrt(R[0, 1] ** 2 + R[1, 1] ** 2 + R[2, 1] ** 2)
    for i in range(3):
        Rn[i, 0] = R[i, 0] / n0
        Rn[i, 1] = R[i, 1] / n1
    Rn[0, 2] = Rn[1, 0] * Rn[2, 1] - Rn[2, 0] * Rn[1, 1]
    Rn[1, 2] = Rn[2, 0] * Rn[0, 1] - Rn[0, 0] * Rn[2, 1]
    Rn[2, 2] = Rn[0, 0] * Rn[1, 1] - Rn[1, 0] * Rn[0, 1]
    Rn[0, 0] = Rn[1, 1] * Rn[2, 2] - Rn[2, 1] * Rn[1, 2]
    Rn[1, 0] = Rn[2, 1] * Rn[0, 2] - Rn[0, 1] * Rn[2, 2]
    Rn[2, 0] = Rn[0, 1] * Rn[1, 2] - Rn[1, 1] * Rn[0, 2]
    tr = Rn[0, 0] + Rn[1, 1] + Rn[2, 2]
    cos_value = (tr - 1.0) / 2.0
    prec = _PREC2
    if cos_value >= -1.0 + prec:
        acos_expansion = math.sqrt(2.0 * (1.0 - cos_value) + _EPS * _EPS)
        if tr <= 3.0 - prec:
            theta = math.acos(cos_value)  # tr ≥ -1 + prec holds here
        else:
            theta = acos_expansion
        a0 = 0.5 * (Rn[2, 1] - Rn[1, 2])
        a1 = 0.5 * (Rn[0, 2] - Rn[2, 0])
        a2 = 0.5 * (Rn[1, 0] - Rn[0, 1])
        if theta >= prec:
            t = theta / math.sin(theta)
        else:
            n2 = a0 * a0 + a1 * a1 + a2 * a2
            t = 1.0 + n2 / 6.0 + n2 * n2 * 3.0 / 40.0
        out[0] = t * a0
        out[1] = t * a1
        out[2] = t * a2
        return
    v0 = 2.0 * Rn[0, 0] - tr + 1.0
    v1 = 2.0 * Rn[1, 1] - tr + 1.0
    v2 = 2.0 * Rn[2, 2] - tr + 1.0
    axis = np.empty(3)
    i0 = np.int64(2)  # the largest of v0, v1, v2 (first on ties); one compiled _theta_axis
    val = v2
    if v0 >= v1:
        if v0 >= v2:
            i0 = np.int64(0)
            val = v0
    elif v1 >= v2:
        i0 = np.int64(1)
        val = v1
    theta = _theta_axis(i0, val, Rn, axis)
    out[0] = theta * axis[0]
    out[1] = theta * axis[1]
    out[2] = theta * axis[2]


@_njit
def orientation_error(R, Rd, out):
    """``out = R log(Rᵀ R_d)^∨``, like ``wbc.model.so3.orientation_error``."""
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = R[0, i] * Rd[0, j] + R[1, i] * Rd[1, j] + R[2, i] * Rd[2, j]
    w = np.empty(3)
    log3(M, w)
    for i in range(3):
        out[i] = R[i, 0] * w[0] + R[i, 1] * w[1] + R[i, 2] * w[2]


# ----- kinematics in the reference sole frame --------------------------------------------------


@_njit
def reference_com(Jall, Jcom_w, com_w, R_ref, p_ref, mask_ref, com, Jcom):
    """CoM and its Jacobian relative to the reference sole, in its axes.

    ``Jall`` (6, nv): Pinocchio's joint Jacobians (``data.J``, world frame: rows 0-2 the
    velocity of the point at the world origin, 3-5 the angular velocity); ``mask_ref`` (n,):
    1 for the joint columns that move the reference sole. Per joint column c (after the 6
    base columns) ``J_com,L = R_Lᵀ (J_com − m_L (v + ω × c))``: the base drops out.
    """
    n = Jcom.shape[1]
    d0 = com_w[0] - p_ref[0]
    d1 = com_w[1] - p_ref[1]
    d2 = com_w[2] - p_ref[2]
    for i in range(3):
        com[i] = R_ref[0, i] * d0 + R_ref[1, i] * d1 + R_ref[2, i] * d2
    c0, c1, c2 = com_w[0], com_w[1], com_w[2]
    for j in range(n):
        c = j + 6
        x0, x1, x2 = Jcom_w[0, c], Jcom_w[1, c], Jcom_w[2, c]
        m = mask_ref[j]
        if m != 0.0:
            w0, w1, w2 = Jall[3, c], Jall[4, c], Jall[5, c]
            x0 -= Jall[0, c] + (w1 * c2 - w2 * c1)
            x1 -= Jall[1, c] + (w2 * c0 - w0 * c2)
            x2 -= Jall[2, c] + (w0 * c1 - w1 * c0)
        for i in range(3):
            Jcom[i, j] = R_ref[0, i] * x0 + R_ref[1, i] * x1 + R_ref[2, i] * x2


@_njit
def reference_frame(Jall, mask_f, mask_ref, R_f, p_f, R_ref, p_ref, R, p, J):
    """Pose ``(R, p)`` and Jacobian ``J`` (6, n) of a frame relative to the reference sole.

    ``R = R_Lᵀ R_F``, ``p = R_Lᵀ (p_F − p_L)``; per joint column
    ``J = R_Lᵀ (m_F − m_L) [v + ω × p_F; ω]`` (the columns shared by both chains cancel).
    """
    for i in range(3):
        for j in range(3):
            R[i, j] = R_ref[0, i] * R_f[0, j] + R_ref[1, i] * R_f[1, j] + R_ref[2, i] * R_f[2, j]
    d0 = p_f[0] - p_ref[0]
    d1 = p_f[1] - p_ref[1]
    d2 = p_f[2] - p_ref[2]
    for i in range(3):
        p[i] = R_ref[0, i] * d0 + R_ref[1, i] * d1 + R_ref[2, i] * d2
    x0, x1, x2 = p_f[0], p_f[1], p_f[2]
    n = J.shape[1]
    for j in range(n):
        c = j + 6
        m = mask_f[j] - mask_ref[j]
        if m == 0.0:
            for i in range(6):
                J[i, j] = 0.0
            continue
        w0, w1, w2 = Jall[3, c], Jall[4, c], Jall[5, c]
        v0 = m * (Jall[0, c] + (w1 * x2 - w2 * x1))
        v1 = m * (Jall[1, c] + (w2 * x0 - w0 * x2))
        v2 = m * (Jall[2, c] + (w0 * x1 - w1 * x0))
        w0 *= m
        w1 *= m
        w2 *= m
        for i in range(3):
            J[i, j] = R_ref[0, i] * v0 + R_ref[1, i] * v1 + R_ref[2, i] * v2
            J[3 + i, j] = R_ref[0, i] * w0 + R_ref[1, i] * w1 + R_ref[2, i] * w2


@_njit
def reference_update(Jall, Jcom_w, com_w, R_l, p_l, R_r, p_r, masks, ref, buf):
    """CoM and both soles relative to the reference sole (``ref``: 0 left, 1 right), in one
    call, into ``buf``: [CoM (3), J_com (3n), then per sole R (9), p (3), J (6n)]."""
    n = masks.shape[1]
    R_ref = R_l if ref == 0 else R_r
    p_ref = p_l if ref == 0 else p_r
    mask_ref = masks[ref]
    reference_com(Jall, Jcom_w, com_w, R_ref, p_ref, mask_ref, buf[0:3],
                  buf[3 : 3 + 3 * n].reshape((3, n)))
    o = 3 + 3 * n
    for side in range(2):
        R_f = R_l if side == 0 else R_r
        p_f = p_l if side == 0 else p_r
        R = buf[o : o + 9].reshape((3, 3))
        p = buf[o + 9 : o + 12]
        J = buf[o + 12 : o + 12 + 6 * n].reshape((6, n))
        reference_frame(Jall, masks[side], mask_ref, R_f, p_f, R_ref, p_ref, R, p, J)
        o += 12 + 6 * n


@_njit
def copy_q(q, q_out, q_full):
    """``q_out[:] = q`` and ``q_full[7:] = q``."""
    for i in range(q.shape[0]):
        q_out[i] = q[i]
        q_full[7 + i] = q[i]
