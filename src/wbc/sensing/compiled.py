"""Compiled per-tick arithmetic of the supervisor's sensing monitors (numba, `wbc.kernels`).

Each kernel does what its NumPy or Python reference does, in the same order of operations
(bit for bit): `echo_lag` the history search of `LatencyMonitor.update`, `limit_cycle_track`
the filters of `LimitCycleMonitor.update`, `force_quiet` a tick of `ForcePlausibility.update`
with no fault open and nothing to report, `imu_up` the IMU filter of
`FallDetector._update_up`, `support_check` the support check of `FallDetector.update`,
`copy_finite` the supervisor's check of a command. They save the
per-call overhead of the dozen small NumPy calls or Python method calls a tick costs otherwise.
"""

from __future__ import annotations

import math

import numpy as np

from wbc.kernels import njit

__all__ = [
    "ENCODER_ROWS",
    "ENCODER_SLOTS",
    "FALL_SLOTS",
    "FORCE_PARAMS",
    "FORCE_SLOTS",
    "LATENCY_SLOTS",
    "LC_SLOTS",
    "copy_finite",
    "echo_lag",
    "fall_check",
    "force_quiet",
    "imu_up",
    "limit_cycle_tick",
    "limit_cycle_track",
    "support_check",
]

#: the slots of `ForcePlausibility`'s state array (counters and flags as floats, exact)
FORCE_SLOTS = ("has_prev", "has_total", "total_lp", "has_alpha", "alpha_lp", "alpha_kin_lp",
               "low", "high", "swap", "total_ok", "swap_ok", "zero_any", "runs", "invalid_open")
(_HAS_PREV, _HAS_TOTAL, _TOTAL, _HAS_ALPHA, _ALPHA, _ALPHA_KIN, _LOW, _HIGH, _SWAP, _TOTAL_OK,
 _SWAP_OK, _ZERO_ANY, _RUNS, _INVALID_OPEN) = range(len(FORCE_SLOTS))
#: the slots of `LimitCycleMonitor`'s state array: the low-passed signals (left ZMP x, y, right
#: x, y, load difference), their fast parts' mean squares, the judge's timers [s] and flag, then
#: its settings (`limit_cycle_tick`)
LC_SLOTS = ("slow", "slow1", "slow2", "slow3", "slow4", "ms", "ms1", "ms2", "ms3", "ms4",
            "above", "below", "active", "watch_loads", "a", "b", "zmp2", "load2", "min_load", "dt",
            "confirm", "clear")
(_LC_ABOVE, _LC_BELOW, _LC_ACTIVE, _LC_WATCH, _LC_A, _LC_B, _LC_ZMP2, _LC_LOAD2, _LC_MIN_LOAD,
 _LC_DT, _LC_CONFIRM, _LC_CLEAR) = range(10, len(LC_SLOTS))
#: the slots of `LatencyMonitor`'s state array: the ring of commands sent (its newest row, how
#: many were sent, its depth), the tick count, the last lag and the worst (each with a
#: has-value flag), the judge's counters, then its settings
LATENCY_SLOTS = ("head", "count", "depth", "tick", "lag", "has_lag", "worst", "has_worst", "late",
                 "lost", "ok", "expected", "excess", "tol", "every")
#: the slots of `EncoderPlausibility`'s state array: its counters and flags, then its settings
ENCODER_SLOTS = ("h", "ticks", "noisy", "quiet", "filtering", "rejecting", "spikes_open",
                 "started", "worst", "threshold", "clear", "scale", "margin", "sigmas", "every")
#: the rows of `EncoderPlausibility`'s array ``_rows`` (n columns: one per joint)
ENCODER_ROWS = ("accepted", "hist0", "hist1", "hist2", "since", "var", "band", "step", "filtered")
#: the slots of `FallDetector`'s state array: its tick count, how many ticks between checks, the
#: up vector, the IMU filter's step [s], gain and accepted norms, the tilt limit, the contact
#: tolerance, the tilt, the CoM outside the polygon [m], then `fall_check`'s inputs and outputs
FALL_SLOTS = ("tick", "every", "up0", "up1", "up2", "h", "kk", "lo", "hi", "max_tilt", "tol",
              "tilt", "com_outside", "rotate", "key_l", "key_r", "x", "y", "left", "right")
(_FA_UP, _FA_H, _FA_KK, _FA_LO, _FA_HI, _FA_MAX_TILT, _FA_TOL, _FA_TILT, _FA_OUTSIDE, _FA_ROTATE,
 _FA_KEY_L, _FA_KEY_R, _FA_X, _FA_Y, _FA_LEFT, _FA_RIGHT) = (
    FALL_SLOTS.index(name) for name in ("up0", "h", "kk", "lo", "hi", "max_tilt", "tol", "tilt",
                                        "com_outside", "rotate", "key_l", "key_r", "x", "y",
                                        "left", "right"))
#: the order of `force_quiet`'s parameter array
FORCE_PARAMS = ("negative_limit", "max_force", "a", "weight", "total_low", "total_high",
                "total_ticks", "swap_ticks")


@njit
def echo_lag(sent, head, k, echo, tol):
    """How many ticks back in the ring ``sent`` (depth, n), newest at ``head``, the command
    equal to ``echo`` within ``tol`` (each joint) was sent, among the ``k`` newest; -1: none.

    The newest also matches when exactly equal (infinities included, as ``np.array_equal``);
    a NaN difference never matches (as ``np.max`` propagates it)."""
    depth, n = sent.shape
    for j in range(k):
        row = (head - j) % depth
        worst = 0.0
        equal = True
        nan = False
        for i in range(n):
            a = sent[row, i]
            b = echo[i]
            if a != b:
                equal = False
            d = abs(a - b)
            if d > worst:
                worst = d
            elif d != d:
                nan = True
        if (j == 0 and equal) or (not nan and worst <= tol):
            return j
    return -1


@njit
def _track(slow, ms, i, x, a, b):
    if not math.isfinite(x):
        return
    s = slow[i]
    if s != s:  # first sample: no transient
        slow[i] = x
        return
    s += a * (x - s)
    slow[i] = s
    fast = x - s
    ms[i] += b * (fast * fast - ms[i])


@njit
def _drop(slow, ms, i, b):
    slow[i] = math.nan
    ms[i] -= b * ms[i]


@njit
def limit_cycle_track(slow, ms, zl, zr, use_l, use_r, w_diff, watch_loads, a, b, zmp2, load2):
    """One tick of `LimitCycleMonitor.update`'s filters on its state ``slow``, ``ms`` (5,):
    each foot's ZMP ``zl``, ``zr`` (2,) where ``use_l``/``use_r``, the load difference
    ``w_diff`` when ``watch_loads``; returns the level (1: the threshold)."""
    if use_l:
        _track(slow, ms, 0, zl[0], a, b)
        _track(slow, ms, 1, zl[1], a, b)
    else:
        _drop(slow, ms, 0, b)
        _drop(slow, ms, 1, b)
    if use_r:
        _track(slow, ms, 2, zr[0], a, b)
        _track(slow, ms, 3, zr[1], a, b)
    else:
        _drop(slow, ms, 2, b)
        _drop(slow, ms, 3, b)
    if watch_loads:
        _track(slow, ms, 4, w_diff, a, b)
    else:
        _drop(slow, ms, 4, b)
    m = ms[0]
    for i in range(1, 4):
        if ms[i] > m:
            m = ms[i]
    level = m / zmp2
    other = ms[4] / load2
    if other > level:
        level = other
    return level


@njit
def limit_cycle_tick(st, zl, zr, left_valid, right_valid, w_left, w_right):
    """`LimitCycleMonitor.update` on its state ``st`` (`LC_SLOTS`) for a measurement with each
    foot's ZMP ``zl``, ``zr`` (2,), validity and load [N]: the filters (`limit_cycle_track`)
    and the judge's timers and flag. Returns 1 when the fault opens now, 2 when it clears now
    (the caller reports either), 0 otherwise."""
    min_load = st[_LC_MIN_LOAD]
    level = limit_cycle_track(st[0:5], st[5:10], zl, zr, left_valid and w_left >= min_load,
                              right_valid and w_right >= min_load, w_left - w_right,
                              st[_LC_WATCH] != 0.0, st[_LC_A], st[_LC_B], st[_LC_ZMP2],
                              st[_LC_LOAD2])
    dt = st[_LC_DT]
    if level > 1.0:
        st[_LC_ABOVE] += dt
        st[_LC_BELOW] = 0.0
    else:
        st[_LC_ABOVE] = 0.0
        if level < 0.25:
            st[_LC_BELOW] += dt
    if st[_LC_ACTIVE] == 0.0 and st[_LC_ABOVE] >= st[_LC_CONFIRM]:
        st[_LC_ACTIVE] = 1.0
        return 1
    if st[_LC_ACTIVE] != 0.0 and st[_LC_BELOW] >= st[_LC_CLEAR]:
        st[_LC_ACTIVE] = 0.0
        return 2
    return 0


@njit
def force_quiet(fl, fr, prev, st, p, alpha_kin, upright):
    """A tick of `ForcePlausibility.update` (readings ``fl``, ``fr``; the previous ones
    ``prev``; the state ``st``, `FORCE_SLOTS`; the parameters ``p``, `FORCE_PARAMS`;
    ``alpha_kin`` NaN for None) when no fault is open and none opens, clears or needs a
    channel loop. Returns 0 with nothing changed when the tick is not such one (the reference
    must run it), 1 when it updated the state and ``prev``, 2 the same with a reading < 0 (to
    pass on as 0 N). The sums run left to right, as Python's ``sum``."""
    nl = fl.shape[0]
    nr = fr.shape[0]
    if nl + nr != prev.shape[0] or st[_INVALID_OPEN] != 0.0:
        return 0
    total = 0.0
    for i in range(nl):
        total += fl[i]
    for i in range(nr):
        total += fr[i]
    if not math.isfinite(total):
        return 0
    low = math.inf
    high = -math.inf
    for i in range(nl + nr):
        v = fl[i] if i < nl else fr[i - nl]
        low = min(low, v)
        high = max(high, v)
        if st[_HAS_PREV] != 0.0 and v == prev[i]:  # a repeated reading: the stuck check
            return 0
    if not (low >= p[0] and high <= p[1]) or st[_RUNS] != 0.0:
        return 0
    wl = 0.0
    wr = 0.0
    for i in range(nl):  # the positive readings (all of them when low > 0)
        if fl[i] > 0.0:
            wl += fl[i]
    for i in range(nr):
        if fr[i] > 0.0:
            wr += fr[i]
    w = wl + wr
    a = p[2]
    total_lp = w if st[_HAS_TOTAL] == 0.0 else st[_TOTAL] + a * (w - st[_TOTAL])
    n_low, n_high, total_ok = st[_LOW], st[_HIGH], st[_TOTAL_OK]
    has_alpha, am, ak = st[_HAS_ALPHA], st[_ALPHA], st[_ALPHA_KIN]
    swap, swap_ok = st[_SWAP], st[_SWAP_OK]
    if upright:
        weight, total_low, total_high = p[3], p[4], p[5]
        ratio = total_lp / weight
        n_low = n_low + 1.0 if ratio < total_low else 0.0
        n_high = n_high + 1.0 if ratio > total_high else 0.0
        if n_low != 0.0 or st[_ZERO_ANY] != 0.0 or n_high >= p[6]:
            return 0
        if abs(ratio - 1.0) < 0.5 * min(1.0 - total_low, total_high - 1.0):
            total_ok += 1.0
        else:
            total_ok = 0.0
        if math.isfinite(alpha_kin) and not (wl + wr < 0.2 * weight):
            alpha = wl / (wl + wr)
            if has_alpha == 0.0:
                am, ak = alpha, alpha_kin
                has_alpha = 1.0
            else:
                am += a * (alpha - am)
                ak += a * (alpha_kin - ak)
            off_centre = abs(ak - 0.5) > 0.12
            swapped = off_centre and abs(am - ak) > 0.2 and abs(1.0 - am - ak) < 0.5 * abs(am - ak)
            swap = swap + 1.0 if swapped else 0.0
            if swap >= p[7]:
                return 0
            swap_ok = swap_ok + 1.0 if off_centre and abs(am - ak) < 0.1 else 0.0
    for i in range(nl + nr):
        prev[i] = fl[i] if i < nl else fr[i - nl]
    st[_HAS_PREV] = 1.0
    st[_HAS_TOTAL] = 1.0
    st[_TOTAL] = total_lp
    st[_LOW], st[_HIGH], st[_TOTAL_OK] = n_low, n_high, total_ok
    st[_HAS_ALPHA], st[_ALPHA], st[_ALPHA_KIN] = has_alpha, am, ak
    st[_SWAP], st[_SWAP_OK] = swap, swap_ok
    return 2 if low < 0.0 else 1


@njit
def imu_up(u0, u1, u2, gyro, accel, h, kk, lo, hi):
    """`FallDetector._update_up` on the up vector ``(u0, u1, u2)`` with readings ``gyro``,
    ``accel`` (3,): the gyro's rotation over ``h`` [s], the accelerometer's pull of gain ``kk``
    when its norm is in (``lo``, ``hi``), normalised; returns the new up vector (the old one
    when the result has no finite, non-zero norm)."""
    v0, v1, v2 = u0, u1, u2
    w0, w1, w2 = gyro[0], gyro[1], gyro[2]
    if math.isfinite(w0 + w1 + w2):
        u0, u1, u2 = (u0 - h * (w1 * u2 - w2 * u1), u1 - h * (w2 * u0 - w0 * u2),
                      u2 - h * (w0 * u1 - w1 * u0))
    a0, a1, a2 = accel[0], accel[1], accel[2]
    n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    if math.isfinite(n) and lo < n < hi:
        k = kk / n
        u0 += k * a0 - kk * u0
        u1 += k * a1 - kk * u1
        u2 += k * a2 - kk * u2
    n = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    if math.isfinite(n) and n > 0:
        return u0 / n, u1 / n, u2 / n
    return v0, v1, v2


@njit
def copy_finite(src, dst):
    """``dst[:] = src`` when ``src.sum()`` is finite: 1; 0 when it is not (nothing copied);
    -1 when undecided (a finite value ≥ 1e300, whose sum may overflow: nothing copied)."""
    for i in range(src.shape[0]):
        v = src[i]
        if not abs(v) < 1e300:
            return -1 if math.isfinite(v) else 0
    for i in range(src.shape[0]):
        dst[i] = src[i]
    return 1


@njit
def support_check(R, rotate, R_f, R_ref, u0, u1, u2, com, R_l, p_l, R_r, p_r, corners, tol, edges,
                  key_l, key_r):
    """The support check of `FallDetector.update` in one call: the IMU's rotation ``R`` in the
    reference sole frame (``rotate``: ``R_refᵀ R_f``, as `wbc.model.compiled.reference_frame`
    computes it; else ``R_f`` itself), `wbc.sensing.compiled.fall_geometry`, and
    `wbc.sensing.compiled.polygon_outside` on ``edges`` when the soles found down are the ``key``
    those edges belong to (both when neither is down). Returns ``(code, x, y, left, right,
    outside)``: code 0 the sole plane too steep (nothing else computed), 1 ``outside`` not
    computed (another key: the caller takes its edges), 2 computed."""
    for i in range(3):
        for j in range(3):
            if rotate:
                R[i, j] = R_ref[0, i] * R_f[0, j] + R_ref[1, i] * R_f[1, j] + R_ref[2, i] * R_f[2, j]
            else:
                R[i, j] = R_f[i, j]
    _, _, g2, x, y, left, right = fall_geometry(R, u0, u1, u2, com, R_l, p_l, R_r, p_r, corners,
                                                tol)
    if not g2 > 0.2:
        return 0, x, y, left, right, 0.0
    kl, kr = (left, right) if (left or right) else (True, True)
    if edges.shape[0] == 0 or kl != key_l or kr != key_r:
        return 1, x, y, left, right, 0.0
    return 2, x, y, left, right, polygon_outside(edges, x, y)


@njit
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



@njit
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



@njit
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



@njit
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



@njit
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



@njit
def lowpass_toward(y, x, a):
    """``y += a · (x − y)`` in place (a first-order low-pass step)."""
    for i in range(y.shape[0]):
        y[i] += a * (x[i] - y[i])



@njit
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



@njit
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


@njit
def fall_check(st, gyro, accel, R_f, R_ref, com, R_l, p_l, R_r, p_r, corners, R, edges):
    """The check of `FallDetector.update` (every few ticks) on its state ``st`` (`FALL_SLOTS`):
    the IMU filter (`imu_up`), the tilt, and unless it exceeds the limit the support check
    (`support_check`, the rotation's ``rotate`` and the soles' ``key`` from ``st``). Returns 3
    when the tilt exceeds the limit, else `support_check`'s code; code 2 sets the CoM's
    distance outside the polygon, codes 1 and 2 ``x``, ``y`` and the soles down."""
    u0, u1, u2 = imu_up(st[_FA_UP], st[_FA_UP + 1], st[_FA_UP + 2], gyro, accel, st[_FA_H],
                        st[_FA_KK], st[_FA_LO], st[_FA_HI])
    st[_FA_UP] = u0
    st[_FA_UP + 1] = u1
    st[_FA_UP + 2] = u2
    c = u2 if u2 < 1.0 else 1.0  # Python's min(1.0, u2), then max(-1.0, .)
    tilt = math.acos(c if c > -1.0 else -1.0)
    st[_FA_TILT] = tilt
    if tilt > st[_FA_MAX_TILT]:
        return 3
    code, x, y, left, right, outside = support_check(
        R, st[_FA_ROTATE] != 0.0, R_f, R_ref, u0, u1, u2, com, R_l, p_l, R_r, p_r, corners,
        st[_FA_TOL], edges, st[_FA_KEY_L] != 0.0, st[_FA_KEY_R] != 0.0)
    if code != 0:
        st[_FA_X] = x
        st[_FA_Y] = y
        st[_FA_LEFT] = 1.0 if left else 0.0
        st[_FA_RIGHT] = 1.0 if right else 0.0
    if code == 2:
        st[_FA_OUTSIDE] = outside
    return code
