"""The supervisor's per-tick checks in two compiled calls (numba, `wbc.kernels`) with few
arguments: `pre_tick` before the controller's tick, `post_tick` after it, on the supervisor's
packed state (`LAYOUT`).

`wbc.controller.safety.SafetySupervisor` keeps the state of its clock and of its monitors in
one float array, each monitor's arrays views of their part (`wbc.sensing.state.pack`), so that
one call does what their separate methods do for a tick with nothing to report (their NumPy
and Python code is the reference, which the supervisor runs whenever a call does not apply,
and which the tests compare with it):

- `pre_tick`: the clock, `LatencyMonitor.update`, `EncoderPlausibility.update` (accepting the
  reading, the noise estimate) and `ForcePlausibility.update` (`force_quiet`); it returns 0,
  with nothing changed, when any of them has something to report or a fault open (a late
  tick, a lag beyond the expected one, a rejected reading, noise being filtered, ...);
- `post_tick`: the command check (`copy_finite`), `LimitCycleMonitor.update`
  (`limit_cycle_tick`), the fall detector's tick count and `LatencyMonitor.sent`.

What remains for Python (a fault to log, the noise check beyond the threshold, the fall
detector's geometric check every few ticks) is returned as flags.
"""

from __future__ import annotations

import math

from wbc.kernels import njit
from wbc.sensing.compiled import (
    ENCODER_ROWS,
    ENCODER_SLOTS,
    FALL_SLOTS,
    FORCE_PARAMS,
    FORCE_SLOTS,
    LATENCY_SLOTS,
    LC_SLOTS,
    copy_finite,
    echo_lag,
    encoder_noise,
    force_quiet,
    limit_cycle_tick,
)

__all__ = ["CLOCK_SLOTS", "LAYOUT", "POST_FALL_CHECK", "POST_LC_CLEAR",
           "POST_LC_OPEN", "PRE_CLOCK_CLEAR", "PRE_FORCE_NEGATIVE", "PRE_LATENCY_CLEAR",
           "PRE_NOISE_CHECK", "load_share", "offsets", "post_tick", "pre_tick"]

#: the slots of the supervisor's own state array: the clock (the previous tick's time, with a
#: has-value flag, the time since it, the ticks on time in a row, the period), the joints and
#: the force channels the layout holds
CLOCK_SLOTS = ("t_prev", "has_t_prev", "elapsed", "on_time", "dt", "n", "channels")

#: the parts of the supervisor's packed state, in order: (owner, array attribute), the owner
#: ``""`` the supervisor, else its attribute; the fixed-size parts first, then the force
#: channels' previous readings, the encoders' rows (n each) and the latency ring (depth × n)
LAYOUT = (("limit_cycle", "_st"), ("latency", "_st"), ("fall", "_st"), ("", "_st"),
          ("encoders", "_st"), ("forces", "_st"), ("forces", "_p"), ("forces", "_prev_a"),
          ("encoders", "_rows"), ("latency", "_sent"))
_FIXED = (len(LC_SLOTS), len(LATENCY_SLOTS), len(FALL_SLOTS), len(CLOCK_SLOTS),
          len(ENCODER_SLOTS), len(FORCE_SLOTS), len(FORCE_PARAMS))


def offsets() -> dict[tuple[str, str], int]:
    """Where each fixed-size part of `LAYOUT` starts in the packed state; ``"var"``: where
    the others start."""
    out, o = {}, 0
    for part, size in zip(LAYOUT, _FIXED, strict=False):
        out[part] = o
        o += size
    out[("var", "")] = o
    return out


_OFF = offsets()
_LC0 = _OFF[("limit_cycle", "_st")]
_LC1 = _LC0 + len(LC_SLOTS)
_LAT0 = _OFF[("latency", "_st")]
_FALL0 = _OFF[("fall", "_st")]
_CLK0 = _OFF[("", "_st")]
_ENC0 = _OFF[("encoders", "_st")]
_F_ST0 = _OFF[("forces", "_st")]
_F_ST1 = _F_ST0 + len(FORCE_SLOTS)
_F_P0 = _OFF[("forces", "_p")]
_F_P1 = _F_P0 + len(FORCE_PARAMS)
_VAR0 = _OFF[("var", "")]


_HEAD = _LAT0 + LATENCY_SLOTS.index("head")
_COUNT = _LAT0 + LATENCY_SLOTS.index("count")
_DEPTH = _LAT0 + LATENCY_SLOTS.index("depth")
_TICK = _FALL0 + FALL_SLOTS.index("tick")
_TILT = _FALL0 + FALL_SLOTS.index("tilt")
_EVERY = _FALL0 + FALL_SLOTS.index("every")

_L_TICK, _L_LAG, _L_HAS_LAG, _L_HAS_WORST, _L_LATE, _L_LOST, _L_OK, _L_EXPECTED, _L_EXCESS, \
    _L_TOL, _L_EVERY = (_LAT0 + LATENCY_SLOTS.index(name) for name in (
        "tick", "lag", "has_lag", "has_worst", "late", "lost", "ok", "expected", "excess", "tol",
        "every"))
_T_PREV, _HAS_T_PREV, _ELAPSED, _ON_TIME, _DT, _N, _CHANNELS = (
    _CLK0 + CLOCK_SLOTS.index(name) for name in CLOCK_SLOTS)
_E_H, _E_TICKS, _E_NOISY, _E_QUIET, _E_FILTERING, _E_REJECTING, _E_SPIKES, _E_STARTED, \
    _E_WORST, _E_THRESHOLD, _E_CLEAR, _E_SCALE, _E_MARGIN, _E_SIGMAS, _E_EVERY = (
        _ENC0 + ENCODER_SLOTS.index(name) for name in ENCODER_SLOTS)
_ROWS = len(ENCODER_ROWS)
_R_ACCEPTED, _R_SINCE, _R_VAR, _R_BAND, _R_STEP = (
    ENCODER_ROWS.index(name) for name in ("accepted", "since", "var", "band", "step"))

#: `pre_tick`'s flags: the clock's late-tick fault to clear (1000 ticks on time), the latency
#: faults to clear (200 ticks without delay), the noise check beyond its threshold for the
#: caller (`EncoderPlausibility._check_noise` with the worst noise in the encoders' ``worst``
#: slot), a force reading below 0 N to pass on as 0 N
PRE_CLOCK_CLEAR, PRE_LATENCY_CLEAR, PRE_NOISE_CHECK, PRE_FORCE_NEGATIVE = 2, 4, 8, 16


@njit
def pre_tick(S, t, q, echo, fl, fr, alpha_kin):
    """Before the controller's tick at ``t`` [s]: the clock, the latency monitor on the servos'
    ``echo``, the encoders on ``q``, the force sensors on ``fl``, ``fr`` (``alpha_kin`` NaN for
    None; upright: the fall detector's tilt below 0.3 rad, as the supervisor gives
    `ForcePlausibility.update`). Returns 0 with nothing changed when the tick needs a
    monitor's own code, else 1 with the `PRE_*` flags."""
    n = int(S[_N])
    k = int(S[_CHANNELS])
    if q.shape[0] != n or echo.shape[0] != n or S[_HAS_T_PREV] == 0.0:
        return 0
    elapsed = t - S[_T_PREV]
    if elapsed > 1.5 * S[_DT]:
        return 0
    # the encoders: started, nothing rejected or filtered, every joint within its band
    if (S[_E_STARTED] == 0.0 or S[_E_REJECTING] != 0.0 or S[_E_SPIKES] != 0.0
            or S[_E_FILTERING] != 0.0):
        return 0
    o = _VAR0 + k
    rows = S[o : o + _ROWS * n].reshape((_ROWS, n))
    accepted = rows[_R_ACCEPTED]
    band = rows[_R_BAND]
    for i in range(n):
        if not abs(q[i] - accepted[i]) <= band[i]:
            return 0
    # the latency: a comparison within the expected lag
    every = S[_L_EVERY]
    lat_tick = S[_L_TICK] + 1.0
    count = S[_COUNT]
    check = count != 0.0 and lat_tick % every == 0.0
    lag = -1
    if check:
        depth = int(S[_DEPTH])
        o = _VAR0 + k + _ROWS * n
        ring = S[o : o + depth * n].reshape((depth, n))
        lag = echo_lag(ring, int(S[_HEAD]), min(int(count), depth), echo, S[_L_TOL])
        if lag < 0 or lag >= S[_L_EXPECTED] + S[_L_EXCESS]:
            return 0
    # the forces (changes their state only when quiet: the last check)
    code_f = force_quiet(fl, fr, S[_VAR0 : _VAR0 + k], S[_F_ST0:_F_ST1], S[_F_P0:_F_P1],
                         alpha_kin, S[_TILT] < 0.3)
    if code_f == 0:
        return 0
    code = 1 if code_f == 1 else 1 | PRE_FORCE_NEGATIVE
    # the tick is quiet: the state advances
    S[_T_PREV] = t
    S[_ELAPSED] = elapsed
    on_time = S[_ON_TIME] + 1.0
    S[_ON_TIME] = on_time
    if on_time == 1000.0:
        code |= PRE_CLOCK_CLEAR
    S[_L_TICK] = lat_tick
    if check:
        S[_L_LAG] = lag
        S[_L_HAS_LAG] = 1.0
        S[_L_LATE] = 0.0
        S[_L_LOST] = 0.0
        ok = S[_L_OK] + every
        S[_L_OK] = ok
        if ok >= 200.0:
            S[_L_HAS_WORST] = 0.0
            code |= PRE_LATENCY_CLEAR
    h = (int(S[_E_H]) + 1) % 3
    for i in range(n):
        accepted[i] = q[i]
        rows[1 + h, i] = q[i]
    ticks = S[_E_TICKS] + 1.0
    S[_E_TICKS] = ticks
    S[_E_H] = h
    every = S[_E_EVERY]
    if ticks % every == 0.0:
        worst_var = encoder_noise(rows[1:4], h, rows[_R_VAR], S[_E_SCALE], rows[_R_STEP],
                                  rows[_R_SINCE], S[_E_MARGIN], S[_E_SIGMAS], band)
        if ticks > 10.0 * every:
            worst = math.sqrt(worst_var / 6.0) if worst_var >= 0 else math.nan
            if worst > S[_E_THRESHOLD]:
                S[_E_WORST] = worst
                code |= PRE_NOISE_CHECK
            else:
                S[_E_NOISY] = 0.0
                if worst < S[_E_CLEAR]:
                    S[_E_QUIET] += every
                else:
                    S[_E_QUIET] = 0.0
    return code


#: `post_tick`'s flags: the limit cycle opens, clears; the fall detector's check is due
POST_LC_OPEN, POST_LC_CLEAR, POST_FALL_CHECK = 2, 4, 8


@njit
def post_tick(S, q_ref, dst, sent, zl, zr, left_valid, right_valid, w_left, w_right):
    """After the controller's tick: ``dst[:] = q_ref`` when finite (`copy_finite`), the limit
    cycle monitor on the measurement (each foot's ZMP ``zl``, ``zr``, validity, load [N]),
    the fall detector's tick count, and ``dst`` into the latency ring ``sent``. Returns 0
    when ``q_ref`` was not copied (nothing else done: the caller's reference path runs), else
    1 with the flags `POST_LC_OPEN`, `POST_LC_CLEAR`, `POST_FALL_CHECK`."""
    if copy_finite(q_ref, dst) != 1:
        return 0
    code = 1
    lc = limit_cycle_tick(S[_LC0:_LC1], zl, zr, left_valid, right_valid, w_left, w_right)
    if lc == 1:
        code |= POST_LC_OPEN
    elif lc == 2:
        code |= POST_LC_CLEAR
    tick = S[_TICK] + 1.0
    S[_TICK] = tick
    if tick % S[_EVERY] == 0.0:
        code |= POST_FALL_CHECK
    depth = int(S[_DEPTH])
    head = (int(S[_HEAD]) + 1) % depth
    S[_HEAD] = head
    for i in range(dst.shape[0]):
        sent[head, i] = dst[i]
    S[_COUNT] += 1.0
    return code


@njit
def load_share(com, p_l, p_r):
    """The left foot's load share the CoM predicts (`SafetySupervisor._alpha_now`'s
    arithmetic: the CoM projected on the line from the right sole to the left, in [0, 1]);
    -1 for None (both soles at one point)."""
    dx = p_l[0] - p_r[0]
    dy = p_l[1] - p_r[1]
    n2 = dx * dx + dy * dy
    if n2 <= 0.0:
        return -1.0
    s = ((com[0] - p_r[0]) * dx + (com[1] - p_r[1]) * dy) / n2
    s = s if s > 0.0 else 0.0  # Python's max(0.0, s), then min(1.0, .)
    return s if s < 1.0 else 1.0
