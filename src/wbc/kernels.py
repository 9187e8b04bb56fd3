"""Compiled kernels of the 1 kHz tick (numba), and the switch between them and plain NumPy.

In Python a control tick costs what its *calls* cost: each NumPy or Pinocchio call is about a
microsecond of overhead, whatever the (tiny) arithmetic of a 6 × 28 Jacobian. These kernels
fuse the small linear algebra of one tick into a handful of calls. The kinematics, task,
solver and command-limit kernels live beside their NumPy references (``wbc.model.compiled``,
``wbc.tasks.compiled``, ``wbc.solver.compiled``, ``wbc.controller.compiled``); this module
holds the switch (``ENABLED``, ``resolve``, ``njit``), shared helpers and the kernels not yet
moved beside their layers (ZMP estimate, filters, regulator, sag compensation, safety,
simulator).

Why numba: it compiles these loops to machine code from the Python source, ships wheels for
every platform Pinocchio and MuJoCo ship for, and caches the compiled code on disk
(``cache=True``), so only the very first run on a machine pays the compile (a few seconds).
A C extension would need a compiler in every install; Cython the same; JAX and PyTorch are
far heavier and their per-call dispatch costs more than the arithmetic saved.

The plain NumPy implementation stays, as the reference and as the fallback: every user of
these kernels (``Kinematics``, ``RecursiveSolver``, the tasks, ``WholeBodyController``) takes
``jit=False`` to use it, and ``ENABLED`` is False when numba is missing or the environment
variable ``WBC_NO_JIT`` is set (to anything but ``0``/empty). The kernels return a status
instead of raising; on anything unusual (NaN, inf, values so extreme that the NumPy path
rescales them) the caller redoes the step with the NumPy path, which raises the documented
errors. So the two paths agree to rounding (tests check 1e-10) and fail the same way.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from wbc.kernel_cache import invalidate_stale

try:  # numba is a runtime dependency, but the package stays usable without it
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is absent
    numba = None
    HAVE_NUMBA = False

ENABLED: bool = HAVE_NUMBA and os.environ.get("WBC_NO_JIT", "") in ("", "0")
"""True when the compiled kernels are used by default."""

if HAVE_NUMBA:  # before any kernel is loaded: no cached caller outlives a changed callee
    invalidate_stale(numba.__version__)

__all__ = ["ENABLED", "HAVE_NUMBA", "disabled", "resolve"]


def resolve(jit: bool | None) -> bool:
    """The effective switch for a ``jit`` argument: None = the default (``ENABLED``)."""
    if jit is None:
        return ENABLED
    return bool(jit) and HAVE_NUMBA


@contextmanager
def disabled() -> Iterator[None]:
    """Within this block ``ENABLED`` is False: objects built here default to the NumPy path
    (each object chooses its backend once, when it is built: ``jit=None`` resolves to
    ``ENABLED`` then). For reference runs and tests."""
    global ENABLED
    saved = ENABLED
    ENABLED = False
    try:
        yield
    finally:
        ENABLED = saved


def _njit(fn):
    if not HAVE_NUMBA:
        return fn
    return numba.njit(cache=True, error_model="numpy")(fn)


njit = _njit
"""Compile a kernel (cached on disk, NumPy's error model); the plain function without numba."""


# ----- shared helpers ------------------------------------------------------------------------


@_njit
def all_within(x, bound):
    """True if every entry of the 1-D array is finite and in (−bound, bound)."""
    for i in range(x.shape[0]):
        v = x[i]
        if not (-bound < v < bound):  # False for NaN too
            return False
    return True


@_njit
def copy_finite(a, b, a_out, b_out):
    """Copy a, b (same length) into a_out, b_out if all finite; False (nothing copied) if not."""
    for i in range(a.shape[0]):
        if not (math.isfinite(a[i]) and math.isfinite(b[i])):
            return False
    for i in range(a.shape[0]):
        a_out[i] = a[i]
        b_out[i] = b[i]
    return True


# ----- filters and the ZMP regulator -----------------------------------------------------------


@_njit
def lowpass_derivative(x, y, tmp, prev, d, alpha, inv_dt):
    """One step of ``FilteredDerivative`` (initialised): ``prev = y``,
    ``y += α (x − y)``, ``d = (y − prev) / dt``."""
    for i in range(x.shape[0]):
        prev[i] = y[i]
        tmp[i] = x[i] - y[i]
        tmp[i] *= alpha
        y[i] += tmp[i]
        d[i] = y[i] - prev[i]
        d[i] *= inv_dt


# ----- the ZMP estimator -----------------------------------------------------------------------


@_njit
def _zmp_foot(f, pos, neg_tol, limit, min_load, out, o):
    """One foot of ``ZmpEstimator._foot``: out[o:o+3] = ZMP x, y, W. Returns 1 valid, 0
    unloaded, −1 when a reading needs the fault analysis (the caller's Python path)."""
    k = f.shape[0]
    total = 0.0
    lo = math.inf
    hi = -math.inf
    for i in range(k):
        v = f[i]
        total += v
        lo = min(lo, v)
        hi = max(hi, v)
    if not (math.isfinite(total) and lo >= -neg_tol and hi <= limit):
        return -1
    w = 0.0
    sx = 0.0
    sy = 0.0
    for i in range(k):
        v = f[i]
        if not v > 0.0:
            v = 0.0
        w += v
        sx += v * pos[i, 0]
        sy += v * pos[i, 1]
    out[o + 2] = w
    if not w >= min_load:
        out[o] = 0.0
        out[o + 1] = 0.0
        return 0
    out[o] = sx / w
    out[o + 1] = sy / w
    return 1


@_njit
def zmp_estimate(fl, fr, pos_l, pos_r, R_l, R_r, neg_tol, limit, min_load, out):
    """``ZmpEstimator.update`` for fault-free readings and finite rotations.

    out = [x_L, y_L, W_L, x_R, y_R, W_R, α, ε_x, ε_y]; returns valid_L + 2 valid_R, or −1
    when the caller must take its Python path (a faulty reading, a non-finite rotation).
    """
    if not math.isfinite(R_l[0, 0] + R_l[0, 1] + R_l[1, 0] + R_l[1, 1]):
        return -1
    if not math.isfinite(R_r[0, 0] + R_r[0, 1] + R_r[1, 0] + R_r[1, 1]):
        return -1
    o = np.int64(0)  # the offsets as int64, not literals: one compiled _zmp_foot
    vl = _zmp_foot(fl, pos_l, neg_tol, limit, min_load, out, o)
    if vl < 0:
        return -1
    vr = _zmp_foot(fr, pos_r, neg_tol, limit, min_load, out, o + 3)
    if vr < 0:
        return -1
    wl = out[2]
    wr = out[5]
    if vl and vr:
        alpha = 1.0 / (1.0 + wr / wl)
    elif vl:
        alpha = 1.0
    elif vr:
        alpha = 0.0
    else:
        alpha = 0.5
    ex = 0.0
    ey = 0.0
    if vl:
        x = -out[0]
        y = -out[1]
        ex += alpha * (R_l[0, 0] * x + R_l[0, 1] * y)
        ey += alpha * (R_l[1, 0] * x + R_l[1, 1] * y)
    if vr:
        x = -out[3]
        y = -out[4]
        ex += (1.0 - alpha) * (R_r[0, 0] * x + R_r[0, 1] * y)
        ey += (1.0 - alpha) * (R_r[1, 0] * x + R_r[1, 1] * y)
    out[6] = alpha
    out[7] = ex
    out[8] = ey
    return vl + 2 * vr


# ----- the ZMP regulators (compiled updates) ----------------------------------------------------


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


# ----- sag compensation, posture tasks, safety ---------------------------------------------------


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
def pad_forces(geom, efc_address, dim, efc_force, floor, pad_slot, pyramidal, out):
    """Per force-sensor pad, the sum of the normal forces of its floor contacts (negative
    normals count 0), as ``mj_contactForce`` gives them: ``out`` (pads,) is overwritten.

    ``geom`` (ncon, 2), ``efc_address``, ``dim``: the contacts; ``efc_force``: the constraint
    forces; ``pad_slot[geom]``: the pad's index in ``out`` or −1; ``pyramidal``: the friction
    cone (the normal force is then the sum of the ``2 (dim − 1)`` pyramid edges).
    """
    for i in range(out.shape[0]):
        out[i] = 0.0
    for i in range(geom.shape[0]):
        g0 = geom[i, 0]
        g1 = geom[i, 1]
        if g0 == floor:
            other = g1
        elif g1 == floor:
            other = g0
        else:
            continue
        slot = pad_slot[other]
        if slot < 0:
            continue
        adr = efc_address[i]
        f = 0.0
        if adr >= 0:
            if pyramidal and dim[i] > 1:
                for k in range(2 * (dim[i] - 1)):
                    f += efc_force[adr + k]
            else:
                f = efc_force[adr]
        if not 0.0 > f:
            out[slot] += f


@_njit
def command_clip(q, lo, hi, tol, ctrl, act, clipped):
    """``ctrl[act] = clip(q, lo, hi)`` and ``clipped += (q beyond [lo, hi] by more than tol)``;
    returns how many joints were beyond, or −1 (nothing written) if ``q`` is not finite."""
    n = q.shape[0]
    for i in range(n):
        if not math.isfinite(q[i]):
            return -1
    out = 0
    for i in range(n):
        v = q[i]
        if v < lo[i] - tol or v > hi[i] + tol:
            clipped[i] += 1
            out += 1
        if v < lo[i]:
            v = lo[i]
        if v > hi[i]:
            v = hi[i]
        ctrl[act[i]] = v
    return out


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


@_njit
def encoder_accept(q, accepted, band, ok, hist, h):
    """``ok = |q − accepted| ≤ band`` (NaN: not ok); when every joint is ok, ``accepted = q``
    and ``hist[h] = accepted``. Returns whether every joint was ok (`EncoderPlausibility`)."""
    good = True
    for i in range(q.shape[0]):
        v = abs(q[i] - accepted[i]) <= band[i]
        ok[i] = v
        if not v:
            good = False
    if good:
        for i in range(q.shape[0]):
            accepted[i] = q[i]
            hist[h, i] = q[i]
    return good


@_njit
def encoder_noise(hist, h, var, scale, step, since, margin, sigmas, band):
    """One noise update of `EncoderPlausibility`: the EWMA ``var`` of the squared second
    difference of the readings ``hist[h − 2..h]`` (step ``scale``), then the spike band
    ``step · since + margin + sigmas √(var / 6)``; returns ``max(var)`` (NaN propagates)."""
    h1 = (h + 2) % 3
    h2 = (h + 1) % 3
    for i in range(var.shape[0]):
        x = hist[h, i] - hist[h1, i]
        x -= hist[h1, i]
        x += hist[h2, i]
        x *= x
        x -= var[i]
        x *= scale
        v = var[i] + x
        var[i] = v
        b = step[i] * since[i]
        b += margin
        b += sigmas * math.sqrt(v / 6.0)
        band[i] = b
    worst = var[0]
    for i in range(1, var.shape[0]):
        if worst != worst:
            break
        if var[i] > worst or var[i] != var[i]:
            worst = var[i]
    return worst


@_njit
def lowpass_toward(y, x, a):
    """``y += a · (x − y)`` in place (a first-order low-pass step)."""
    for i in range(y.shape[0]):
        y[i] += a * (x[i] - y[i])


@_njit
def fall_geometry(R_imu, u0, u1, u2, com, R_l, p_l, R_r, p_r, corners, tol):
    """The fall detector's geometry (`FallDetector.update`): ``g = R_imu up`` (up in the
    reference sole frame), the CoM projected along it onto the sole plane, and which soles
    are down (lowest corner along ``g`` within ``tol`` of the lowest of both). Returns
    ``(g0, g1, g2, x, y, left_down, right_down)``; x, y and the feet only when g2 > 0.2."""
    g0 = R_imu[0, 0] * u0 + R_imu[0, 1] * u1 + R_imu[0, 2] * u2
    g1 = R_imu[1, 0] * u0 + R_imu[1, 1] * u1 + R_imu[1, 2] * u2
    g2 = R_imu[2, 0] * u0 + R_imu[2, 1] * u1 + R_imu[2, 2] * u2
    if not g2 > 0.2:
        return g0, g1, g2, 0.0, 0.0, False, False
    s = com[2] / g2
    x = com[0] - s * g0
    y = com[1] - s * g1
    low_l = math.inf
    low_r = math.inf
    for k in range(corners.shape[0]):
        cx, cy = corners[k, 0], corners[k, 1]
        hl = ((cx * R_l[0, 0] + cy * R_l[0, 1] + p_l[0]) * g0
              + (cx * R_l[1, 0] + cy * R_l[1, 1] + p_l[1]) * g1
              + (cx * R_l[2, 0] + cy * R_l[2, 1] + p_l[2]) * g2)
        hr = ((cx * R_r[0, 0] + cy * R_r[0, 1] + p_r[0]) * g0
              + (cx * R_r[1, 0] + cy * R_r[1, 1] + p_r[1]) * g1
              + (cx * R_r[2, 0] + cy * R_r[2, 1] + p_r[2]) * g2)
        if hl < low_l:
            low_l = hl
        if hr < low_r:
            low_r = hr
    low = min(low_l, low_r)
    return g0, g1, g2, x, y, low_l - low < tol, low_r - low < tol


@_njit
def polygon_outside(edges, x, y):
    """How far (x, y) lies outside a convex polygon given by its edges ``(ax, ay, ex, ey,
    |e|)`` (rows, counter-clockwise; zero-length edges skipped): the largest half-plane
    distance, ≤ 0 inside, −inf without edges (`wbc.controller.safety`)."""
    worst = -math.inf
    for i in range(edges.shape[0]):
        norm = edges[i, 4]
        if norm == 0.0:
            continue
        d = ((x - edges[i, 0]) * edges[i, 3] - (y - edges[i, 1]) * edges[i, 2]) / norm
        if d > worst:
            worst = d
    return worst
