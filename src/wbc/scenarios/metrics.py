"""Honest measures of a run: limit cycles, per-foot ZMP recovery, tracking targets, lift-off.

Pure functions of per-tick arrays (time [s], each foot's ZMP in its own sole frame [m] with NaN
where the foot's ZMP is not valid, each foot's load [N]), so that they are tested on synthetic
logs; `wbc.scenarios.runner` feeds them the arrays of a run. The thresholds are the module
constants below.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

__all__ = [
    "COM_RMS_TARGET",
    "FEET_ORI_TARGET",
    "FEET_POS_TARGET",
    "GRAVITY",
    "LIFT_OFF_LOAD",
    "OSCILLATION_AFTER_PUSH",
    "OSCILLATION_DECAY",
    "OSCILLATION_LOAD_PTP",
    "OSCILLATION_MIN_SWINGS",
    "OSCILLATION_MIN_WINDOW",
    "OSCILLATION_WINDOW",
    "OSCILLATION_ZMP_STD",
    "RECOVERY_BAND",
    "RECOVERY_END_MARGIN",
    "LiftOff",
    "Oscillation",
    "lift_off",
    "oscillation",
    "targets_of",
    "tracking_targets",
    "zmp_recovery_time",
]

GRAVITY = 9.81
"""[m/s²] the body weight of the thresholds is the model's total mass × this."""

OSCILLATION_WINDOW = 1.0
"""[s] a limit cycle is looked for over this last stretch of a run (all of a shorter run)."""
OSCILLATION_ZMP_STD = 0.003
"""[m] oscillating when either foot's ZMP (x or y, valid samples) has a larger std over the
window: a quiet stance stays well under 1 mm, a rocking one reaches 10–20 mm."""
OSCILLATION_LOAD_PTP = 0.20
"""[fraction of the body weight] oscillating when W_left − W_right swings by more than this
peak to peak over the window: the weight rocks from foot to foot. Measured as the std of a sine
of that peak to peak (ptp / 2√2), so that sensor noise and the jitter of a standing robot, whose
extreme samples over a second reach 5–7 std, are not read as rocking."""
OSCILLATION_MIN_SHARE = 0.15
"""[fraction of the body weight] a foot's ZMP is judged only while the foot carries this
much (an unloaded foot's ZMP is sensor noise: a foot being unloaded, lifted, set down)."""

OSCILLATION_AFTER_PUSH = 1.0
"""[s] after a push ends, this long is recovery, not a limit cycle: the window starts later
(the unregulated stand, the slowest, sways back in ≈ 1 s after a 1 N·s push)."""
OSCILLATION_DECAY = 0.5
"""A rocking whose second half-window is below this fraction of its first (its excess over the
thresholds) is decaying (a time constant under ≈ 0.7 s): not sustained."""
OSCILLATION_MIN_SWINGS = 2
"""A signal must swing this many times across a band about its linear trend over the window
(± half the amplitude of a sine at the signal's threshold) to count as oscillating."""
OSCILLATION_MIN_WINDOW = 0.5
"""[s] a shorter window (a run ending soon after a push) is not judged: not oscillating."""

RECOVERY_BAND = 0.01
"""[m] after a push, each foot's ZMP must be back within this distance of its sole centre."""
RECOVERY_END_MARGIN = 0.2
"""[s] a return within this last stretch of the run is not a recovery (it may not last)."""

FEET_POS_TARGET = 0.001
"""[m] target on the max relative feet position error (the feet must not slide or lift)."""
FEET_ORI_TARGET = 0.01
"""[rad] target on the max relative feet orientation error."""
COM_RMS_TARGET = 0.005
"""[m] target on the CoM tracking error RMS (set for the squat; held for every scenario)."""

LIFT_OFF_LOAD = 0.05
"""[fraction of the body weight] a foot whose load is below this, in double support, lifted."""


class Oscillation(NamedTuple):
    """The limit-cycle check over the last `OSCILLATION_WINDOW` (see `oscillation`).

    oscillating; zmp_std_left / zmp_std_right: (x, y) std [m] of each foot's valid ZMP over the
    window (NaN without 2 valid samples, or when not judged); load_ptp: peak to peak of
    W_left − W_right [N]; window_s: the stretch judged [s].
    """

    oscillating: bool
    zmp_std_left: tuple[float, float]
    zmp_std_right: tuple[float, float]
    load_ptp: float
    window_s: float


class LiftOff(NamedTuple):
    """How long a foot carried less than `LIFT_OFF_LOAD` of the weight while it should not.

    total_s: all such time [s]; longest_s: the longest unbroken stretch [s].
    """

    total_s: float
    longest_s: float


def _std_xy(zmp: np.ndarray) -> tuple[float, float]:
    ok = np.all(np.isfinite(zmp), axis=1)
    if np.count_nonzero(ok) < 2:
        return (float("nan"), float("nan"))
    s = np.std(zmp[ok], axis=0)
    return (float(s[0]), float(s[1]))


def _swings(x: np.ndarray, h: float) -> int:
    """Swings of ``x`` about its linear trend between above +h and below −h (with hysteresis):
    0 or 1 for a drift or a slow return, 2 and more for an oscillation."""
    x = x[np.isfinite(x)]
    if x.size < 3:
        return 0
    i = np.arange(x.size, dtype=float)
    x = x - np.polyval(np.polyfit(i, x, 1), i)
    side = np.where(x > h, 1, np.where(x < -h, -1, 0))
    side = side[side != 0]
    return int(np.count_nonzero(np.diff(side))) if side.size > 1 else 0


def _signals(zl: np.ndarray, zr: np.ndarray, diff: np.ndarray, weight: float
             ) -> list[tuple[np.ndarray, float, bool]]:
    """(samples, std threshold, False) of each watched signal: four ZMP coordinates and the
    load difference (the std of a sine of `OSCILLATION_LOAD_PTP` × weight peak to peak)."""
    out = [(z[:, a], OSCILLATION_ZMP_STD, False) for z in (zl, zr) for a in (0, 1)]
    out.append((diff, OSCILLATION_LOAD_PTP * weight / (2.0 * math.sqrt(2.0)), False))
    return out


def _score(signals: list[tuple[np.ndarray, float, bool]], swinging: list[bool],
           sl: slice) -> float:
    """The largest excess over its threshold (> 1: rocking) of the swinging signals in ``sl``."""
    best = 0.0
    for (x, threshold, ptp), ok in zip(signals, swinging, strict=True):
        x = x[sl]
        x = x[np.isfinite(x)]
        if ok and x.size >= 2:
            best = max(best, float(np.ptp(x) if ptp else np.std(x)) / threshold)
    return best


def oscillation(
    t: np.ndarray,
    zmp_left: np.ndarray,
    zmp_right: np.ndarray,
    w_left: np.ndarray,
    w_right: np.ndarray,
    weight: float,
    dt: float,
    start: float | None = None,
) -> Oscillation:
    """Does the run end in a sustained limit cycle?

    ``t`` (k,) [s] tick times; ``zmp_*`` (k, 2) [m], NaN where not valid; ``w_*`` (k,) [N];
    ``weight`` [N] the body weight; ``dt`` [s] the tick; ``start`` [s]: the window never begins
    before it (the runner passes a push's end + `OSCILLATION_AFTER_PUSH`: a push and the
    recovery from it are no limit cycle). Over the last `OSCILLATION_WINDOW`: rocking when
    either foot's ZMP std (x or y) > `OSCILLATION_ZMP_STD` or the load difference's std > that
    of a sine of `OSCILLATION_LOAD_PTP` × weight peak to peak, counting only a signal that
    swings back and forth (`OSCILLATION_MIN_SWINGS`; a foot's ZMP only while it carries
    `OSCILLATION_MIN_SHARE` of the weight; a drift, a weight shift or a slow return
    does not); sustained when the window's second half rocks and has not decayed below
    `OSCILLATION_DECAY` of the first half's excess (a dying transient is no limit cycle; a
    growing one is). A window shorter than `OSCILLATION_MIN_WINDOW` is not judged (False).
    """
    t = np.asarray(t, dtype=float)
    nan2 = (float("nan"), float("nan"))
    if t.size == 0:
        return Oscillation(False, nan2, nan2, float("nan"), 0.0)
    end = float(t[-1]) + dt
    begin = max(end - OSCILLATION_WINDOW, float(t[0]), -math.inf if start is None else start)
    sel = t >= begin - 1e-9
    if end - begin < OSCILLATION_MIN_WINDOW - 1e-9 or np.count_nonzero(sel) < 4:
        return Oscillation(False, nan2, nan2, float("nan"), max(end - begin, 0.0))
    zl = np.array(zmp_left, dtype=float)[sel]
    zr = np.array(zmp_right, dtype=float)[sel]
    # a foot under OSCILLATION_MIN_SHARE of the weight does not count: its ZMP is the noise of
    # a few newtons (a foot being unloaded, lifted or set down)
    zl[~(np.asarray(w_left, dtype=float)[sel] >= OSCILLATION_MIN_SHARE * weight)] = np.nan
    zr[~(np.asarray(w_right, dtype=float)[sel] >= OSCILLATION_MIN_SHARE * weight)] = np.nan
    diff = (np.asarray(w_left, dtype=float) - np.asarray(w_right, dtype=float))[sel]
    std_l, std_r = _std_xy(zl), _std_xy(zr)
    finite = diff[np.isfinite(diff)]
    ptp = float(np.ptp(finite)) if finite.size else float("nan")
    signals = _signals(zl, zr, diff, weight)
    # hysteresis band: ± half the amplitude of a sine at the threshold (std σ: σ/√2; peak to
    # peak p: p/4)
    swinging = [_swings(x, threshold / 4.0 if is_ptp else threshold / math.sqrt(2.0))
                >= OSCILLATION_MIN_SWINGS for x, threshold, is_ptp in signals]
    h = zl.shape[0] // 2
    first = _score(signals, swinging, slice(0, h))
    second = _score(signals, swinging, slice(h, None))
    sustained = second > 1.0 and second >= OSCILLATION_DECAY * first
    return Oscillation(bool(sustained), std_l, std_r, ptp, end - begin)


def zmp_recovery_time(
    t: np.ndarray, zmp_left: np.ndarray, zmp_right: np.ndarray, push_end: float, dt: float
) -> float | None:
    """Time [s] from the end of a push until both feet's ZMP are back for good.

    Back: both feet's ZMP valid (in double support an unloaded foot is not back) and within
    `RECOVERY_BAND` of their sole centres, from then to the end of the run. None (no recovery)
    when the last sample outside lies within the final `RECOVERY_END_MARGIN` of the run (the
    run ended before the return was shown to last); 0.0 when no sample after the push is out.
    """
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return None
    with np.errstate(invalid="ignore"):
        d_l = np.hypot(*np.asarray(zmp_left, dtype=float).T)
        d_r = np.hypot(*np.asarray(zmp_right, dtype=float).T)
        inside = (d_l <= RECOVERY_BAND) & (d_r <= RECOVERY_BAND)  # NaN (not valid) is outside
    outside = (t >= push_end - 1e-9) & ~inside
    if not np.any(outside):
        return 0.0
    back = float(t[np.flatnonzero(outside)[-1]]) + dt
    if float(t[-1]) + dt - back < RECOVERY_END_MARGIN - 1e-9:
        return None
    return back - push_end


def lift_off(w: np.ndarray, weight: float, dt: float, expected: np.ndarray | None = None) -> LiftOff:
    """Time a foot's load ``w`` [N] (per tick) was below `LIFT_OFF_LOAD` × ``weight`` while
    ``expected`` (per tick, default always) says it should be in contact."""
    w = np.asarray(w, dtype=float)
    low = ~(w >= LIFT_OFF_LOAD * weight)  # NaN counts as lifted
    if expected is not None:
        low &= np.asarray(expected, dtype=bool)
    if not np.any(low):
        return LiftOff(0.0, 0.0)
    edges = np.diff(np.concatenate([[0], low.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return LiftOff(float(np.count_nonzero(low) * dt), float(np.max(stops - starts) * dt))


def tracking_targets(feet_pos_max: float, feet_ori_max: float, com_rms: float) -> dict[str, Any]:
    """The run's tracking errors against the stated targets: {name: {value, target, met}}
    (a NaN value does not meet its target)."""
    return targets_of([("feet_pos_err_max_m", feet_pos_max, FEET_POS_TARGET),
                       ("feet_ori_err_max_rad", feet_ori_max, FEET_ORI_TARGET),
                       ("com_err_rms_m", com_rms, COM_RMS_TARGET)])


def targets_of(items: list[tuple[str, float | None, float]], at_least: tuple[str, ...] = ()
               ) -> dict[str, Any]:
    """{name: {value, target, met}} of (name, value, target): met when value ≤ target (≥ for
    the names in ``at_least``); a None or NaN value meets nothing."""
    out = {}
    for name, value, target in items:
        v = math.nan if value is None else float(value)
        met = v >= target if name in at_least else v <= target
        out[name] = {"value": v, "target": target, "met": bool(met)}
    return out
