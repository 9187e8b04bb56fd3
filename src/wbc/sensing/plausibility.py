"""Plausibility checks of the controller's inputs: foot force sensors, encoders, command latency.

The force checks are here; the encoder checks in `wbc.sensing.encoders`, the latency monitor in
`wbc.sensing.latency`, the log they share in `wbc.sensing.faultlog` (all re-exported here).

These run on the controller side, every tick, on nothing but what a real robot delivers (the
readings, the kinematics of the measured posture, the robot's mass, the clock); they never look
at the simulator or at the list of injected faults. Each check opens a `FaultEvent` in a shared
`FaultLog` when a fault appears, counts it while it lasts, and closes it once the input has
been plausible again for a while (``cleared_s``).

Force sensors (`ForcePlausibility`), per channel and per foot:

- **invalid**: NaN, inf, below −``negative_limit`` (2 N) or above ``max_force`` → the foot is
  dropped at once. Readings in [−2 N, 0) are noise around an unloaded sensor and passed on as
  0 N (the ZMP estimator would drop the foot for a reading below −0.5 N).
- **stuck**: a loaded channel (> 0.5 N) repeats exactly the same value for ``stuck_time`` while
  the other channels of its foot move (a real load cell always fluctuates a little).
- **zero while loaded / foot dead**: the total normal force, low-passed at 2 Hz, stays below
  ``total_low`` × the robot's weight (the mean vertical ground reaction of a robot that does not
  fall is its weight) while a channel of a loaded foot reads 0 (or all four channels of a foot
  read 0): that channel's foot is dropped. A zeroed channel that carried less than
  ``1 − total_low`` of the weight (≈ 10 N on HOAP-3) is not detected: it moves the ZMP by a
  few millimetres at most.
- **total implausible**: the low-passed total stays outside [``total_low``, ``total_high``] ×
  weight with no channel to blame → both feet are dropped.
- **feet swapped**: the load share of the left foot α = W_L / (W_L + W_R) (low-passed) matches
  ``1 − α_kin`` instead of ``α_kin``, the share the kinematics predict from where the CoM is
  between the two soles. Only visible when the CoM is clearly off the middle (a weight shift):
  while it is centred a swap changes nothing, and an external sideways force shifts the load
  without moving the CoM, so a sideways push is never mistaken for a swap. Both feet are
  dropped.

The *fallback* of a dropped foot: its readings are replaced by zeros before the ZMP estimator,
which then treats it as unloaded (the other foot's ZMP alone drives the regulator); with both
feet dropped the controller gets no forces at all (no ZMP term; the damping regulator keeps its
CoM-velocity damping from the encoders and its ZMP integral leaks away).

Encoders (`EncoderPlausibility`):

- **non-finite** reading → the joint keeps its last accepted value.
- **spike**: a reading further from the last accepted one than the joint could have moved at
  ``speed_factor`` × its speed limit (plus a noise margin) is rejected and replaced by the last
  accepted value. The band grows with every rejected tick, so a genuine jump is accepted again
  after ``jump / (speed_factor · v_max)`` seconds.
- **noise**: the noise std of each joint is estimated from the second difference of its readings
  (``var(Δ²q) = 6σ²`` for white noise; real motion contributes ``q̈ dt²``, ~1e-7 rad). Above
  ``noise_threshold`` it is reported, and the readings fed to the controller are low-passed at
  ``filter_hz`` (None: passed on unfiltered). The supervisor low-passes them and fades the ZMP
  regulator out (its CoM-velocity damping would differentiate the noise): see
  `wbc.controller.safety`.

Command latency (`LatencyMonitor`): the position reference the servo boards hold (``q_ref`` of
the robot, read back like an echo) is matched against the commands sent in the last ticks; a
match more than ``2`` ticks older than expected (the plant's nominal delay), for 20 ticks in a
row, is a ``control_delay``; it needs a fallback only beyond the regulator's delay margin.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from wbc import kernels
from wbc.exceptions import SafetyConfigError
from wbc.sensing.compiled import FORCE_PARAMS, FORCE_SLOTS, force_quiet
from wbc.sensing.encoders import EncoderPlausibility
from wbc.sensing.faultlog import FaultEvent, FaultLog
from wbc.sensing.latency import LatencyMonitor
from wbc.validation import real

__all__ = [
    "EncoderPlausibility",
    "FaultEvent",
    "FaultLog",
    "ForcePlausibility",
    "LatencyMonitor",
]

SIDES = ("left", "right")


_DROP_FOOT = "ZMP term of this foot dropped (the other foot's ZMP only)"
_DROP_BOTH = "ZMP term dropped (CoM-velocity damping from the encoders only)"


class _Slot:
    """A counter (``cast`` int) or flag (bool) kept in the state array ``_st``, which the
    compiled tick `force_quiet` shares."""

    def __init__(self, name: str, cast: type):
        self.i, self.cast = FORCE_SLOTS.index(name), cast

    def __get__(self, obj: Any, cls: Any = None) -> Any:
        return self if obj is None else self.cast(obj._st[self.i])

    def __set__(self, obj: Any, value: Any) -> None:
        obj._st[self.i] = value


class _Optional:
    """A float or None in the state array ``_st`` (its value slot and a has-value slot)."""

    def __init__(self, name: str, has: str):
        self.i, self.has = FORCE_SLOTS.index(name), FORCE_SLOTS.index(has)

    def __get__(self, obj: Any, cls: Any = None) -> Any:
        if obj is None:
            return self
        return float(obj._st[self.i]) if obj._st[self.has] else None

    def __set__(self, obj: Any, value: float | None) -> None:
        obj._st[self.has] = value is not None
        if value is not None:
            obj._st[self.i] = value


_F8 = np.dtype(np.float64)
_HAS_PREV = FORCE_SLOTS.index("has_prev")


def _floats(values: Any) -> list[float]:
    try:
        return values.tolist()
    except AttributeError:
        return [float(v) for v in values]


class ForcePlausibility:
    """Checks the sole force sensors every tick and drops the feet whose readings are implausible.

    weight [N]: the robot's weight (total mass × g); n_left, n_right: sensors per foot; dt [s];
    log: the `FaultLog` to report to. See the module docstring for the checks. `update` returns
    the forces to give the controller: the same arrays, zeros for a dropped foot, or None when
    both are dropped. jit: a tick with no fault open and nothing to report in one compiled call
    (`wbc.sensing.compiled.force_quiet`; None: when numba is available), the same results.
    """

    total_lp = _Optional("total_lp", "has_total")
    alpha_lp = _Optional("alpha_lp", "has_alpha")
    alpha_kin_lp = _Optional("alpha_kin_lp", "has_alpha")
    _low = _Slot("low", int)
    _high = _Slot("high", int)
    _swap = _Slot("swap", int)
    _total_ok = _Slot("total_ok", int)
    _swap_ok = _Slot("swap_ok", int)
    _zero_any = _Slot("zero_any", bool)
    _runs = _Slot("runs", int)
    _invalid_open = _Slot("invalid_open", bool)

    def __init__(
        self,
        weight: float,
        n_left: int = 4,
        n_right: int = 4,
        dt: float = 0.001,
        *,
        log: FaultLog | None = None,
        max_force: float | None = None,
        negative_limit: float = 2.0,
        zero_level: float = 0.05,
        stuck_time: float = 0.1,
        stuck_min: float = 0.5,
        stuck_others: float = 0.05,
        total_low: float = 0.88,
        total_high: float = 1.2,
        total_cutoff_hz: float = 2.0,
        total_time: float = 0.1,
        swap_time: float = 0.3,
        recover_time: float = 1.0,
        invalid_hold: float = 0.5,
        jit: bool | None = None,
    ):
        self.weight = real(weight, "robot weight [N]", SafetyConfigError, minimum=0.0, strict=True)
        self.dt = real(dt, "dt [s]", SafetyConfigError, minimum=0.0, strict=True)
        self.n = (int(n_left), int(n_right))
        self.log = log if log is not None else FaultLog()
        self.max_force = (math.inf if max_force is None
                          else real(max_force, "max_force [N]", SafetyConfigError, minimum=0.0, strict=True))
        self.negative_limit = -real(negative_limit, "negative_limit [N]", SafetyConfigError, minimum=0.0)
        self.zero_level = real(zero_level, "zero_level [N]", SafetyConfigError, minimum=0.0, strict=True)
        stuck_time = real(stuck_time, "stuck_time [s]", SafetyConfigError, minimum=0.0, strict=True)
        self.stuck_ticks = max(2, round(stuck_time / self.dt))
        self.stuck_min = real(stuck_min, "stuck_min [N]", SafetyConfigError, minimum=0.0)
        self.stuck_others = real(stuck_others, "stuck_others [N]", SafetyConfigError, minimum=0.0)
        self.total_low = real(total_low, "total_low", SafetyConfigError, minimum=0.0, strict=True)
        self.total_high = real(total_high, "total_high", SafetyConfigError, minimum=0.0, strict=True)
        if not self.total_low < 1.0 < self.total_high:
            raise SafetyConfigError("total_low must be < 1 < total_high (fractions of the weight)")
        cutoff = real(total_cutoff_hz, "total_cutoff_hz", SafetyConfigError, minimum=0.0, strict=True)
        self._a = -math.expm1(-2.0 * math.pi * cutoff * self.dt)
        total_time = real(total_time, "total_time [s]", SafetyConfigError, minimum=0.0, strict=True)
        swap_time = real(swap_time, "swap_time [s]", SafetyConfigError, minimum=0.0, strict=True)
        recover_time = real(recover_time, "recover_time [s]", SafetyConfigError, minimum=0.0, strict=True)
        invalid_hold = real(invalid_hold, "invalid_hold [s]", SafetyConfigError, minimum=0.0, strict=True)
        self.total_ticks = max(1, round(total_time / self.dt))
        self.swap_ticks = max(1, round(swap_time / self.dt))
        self.recover_ticks = max(1, round(recover_time / self.dt))
        self.invalid_ticks = max(1, round(invalid_hold / self.dt))
        self._zeros = {side: np.zeros(k) for side, k in zip(SIDES, self.n, strict=True)}
        self._jit = kernels.resolve(jit)
        self._st = np.zeros(len(FORCE_SLOTS))
        self._prev_a = np.zeros(sum(self.n))
        values = {"negative_limit": self.negative_limit, "max_force": self.max_force, "a": self._a,
                  "weight": self.weight, "total_low": self.total_low,
                  "total_high": self.total_high, "total_ticks": self.total_ticks,
                  "swap_ticks": self.swap_ticks}
        self._p = np.array([values[name] for name in FORCE_PARAMS], dtype=float)
        self.reset()

    def reset(self) -> None:
        """Forget the history (all feet trusted again)."""
        k = sum(self.n)
        self._st[:] = 0.0
        self._prev = None
        self._runs = 0
        self._invalid_open = False
        self._zero_run = [0] * k
        self._zero_any = False
        self._run = [0] * k
        self._others = [0.0] * k
        self._good = [0] * k  # ticks since the channel was last implausible
        self.total_lp: float | None = None
        self.alpha_lp: float | None = None
        self.alpha_kin_lp: float | None = None
        self._low = self._high = self._swap = 0
        self._total_ok = 0
        self._swap_ok = 0
        self.dropped = {side: False for side in SIDES}
        self._causes: dict[tuple[str, str], str] = {}  # (kind, source) -> side or "both"

    @property
    def _prev(self) -> list[float] | None:
        """The previous tick's readings (kept in ``_prev_a`` for the compiled tick)."""
        return self._prev_a.tolist() if self._st[_HAS_PREV] else None

    @_prev.setter
    def _prev(self, vals: list[float] | None) -> None:
        self._st[_HAS_PREV] = vals is not None
        if vals is not None:
            self._prev_a[:] = vals

    def quiet_result(self, forces: dict[str, np.ndarray], code: int) -> Mapping[str, np.ndarray]:
        """What `update` returns after the compiled quiet tick (`force_quiet`'s nonzero
        ``code``): both feet kept; the readings, those below 0 N passed on as 0 N."""
        dropped = self.dropped
        dropped["left"] = dropped["right"] = False
        if code == 1:
            return forces
        fl, fr = forces["left"], forces["right"]
        return {"left": np.maximum(fl, 0.0) if fl.min() < 0.0 else fl,
                "right": np.maximum(fr, 0.0) if fr.min() < 0.0 else fr}

    # -- helpers ---------------------------------------------------------------------------
    def _channel(self, i: int) -> str:
        side = SIDES[0] if i < self.n[0] else SIDES[1]
        return f"{side} ch{i if i < self.n[0] else i - self.n[0]}"

    def _open(self, t: float, kind: str, source: str, where: str, detail: str) -> None:
        fallback = _DROP_BOTH if where == "both" else _DROP_FOOT
        self.log.report(t, kind, source, detail, fallback)
        self._causes[(kind, source)] = where

    def _close(self, t: float, kind: str, source: str) -> None:
        if (kind, source) in self._causes:
            del self._causes[(kind, source)]
            self.log.clear(t, kind, source)

    # -- the tick --------------------------------------------------------------------------
    def update(
        self,
        t: float,
        forces: Mapping[str, np.ndarray] | None,
        alpha_kin: float | None = None,
        *,
        upright: bool = True,
    ) -> Mapping[str, np.ndarray] | None:
        """Check one sample; return the forces to use (see the class docstring).

        alpha_kin: the left foot's load share predicted by the kinematics (CoM between the
        soles, in [0, 1]) or None; upright: False while a fall is detected (the load checks,
        which assume the robot stands, then pause).
        """
        if forces is None:
            return None
        if self._jit and not self._causes and type(forces) is dict:
            fl, fr = forces.get("left"), forces.get("right")
            if (type(fl) is np.ndarray and type(fr) is np.ndarray and fl.dtype is _F8
                    and fr.dtype is _F8 and fl.ndim == 1 and fr.ndim == 1):
                code = force_quiet(fl, fr, self._prev_a, self._st, self._p,
                                   math.nan if alpha_kin is None else alpha_kin, upright)
                if code:
                    return self.quiet_result(forces, code)
        try:
            fl, fr = forces["left"], forces["right"]
            vl, vr = _floats(fl), _floats(fr)
        except (KeyError, TypeError, ValueError):
            return forces  # wrong shapes: the controller raises SensorError
        nl = self.n[0]
        vals = vl + vr
        if len(vals) != nl + self.n[1]:
            return forces
        if len(vl) != nl:  # the channels split as the configured counts say
            vl, vr = vals[:nl], vals[nl:]
        log_t = t
        # 1. invalid values (per foot); the per-channel loop only when something is wrong
        invalid = [False, False]
        total = sum(vals)
        low = min(vals)
        neg = self.negative_limit
        if not (math.isfinite(total) and low >= neg and max(vals) <= self.max_force) or (
            self._invalid_open
        ):
            for i, v in enumerate(vals):
                if not (math.isfinite(v) and neg <= v <= self.max_force):
                    invalid[0 if i < nl else 1] = True
                    self._good[i] = 0
                    self._open(log_t, "force_invalid", self._channel(i), SIDES[0 if i < nl else 1],
                               f"reading {v!r} N")
                else:
                    self._good[i] += 1
                    if self._good[i] >= self.invalid_ticks:
                        self._close(log_t, "force_invalid", self._channel(i))
            self._invalid_open = any(kind == "force_invalid" for kind, _ in self._causes)
        # 2. stuck channels: the loop only when a reading repeated exactly
        prev = self._prev
        if prev is not None and (self._runs or any(map(float.__eq__, vals, prev))):
            self._stuck(log_t, vals, prev)
        self._prev = vals
        # 3. totals, zero channels, dead feet
        if not (invalid[0] or invalid[1]):
            if low > 0.0:  # every reading loaded (the usual case): the same sums, cheaper
                wl = sum(vl)
                wr = sum(vr)
            else:
                wl = sum(v for v in vl if v > 0.0)
                wr = sum(v for v in vr if v > 0.0)
            w = wl + wr
            if self.total_lp is None:
                self.total_lp = w
            else:
                self.total_lp += self._a * (w - self.total_lp)
            if upright:
                self._check_totals(log_t, vals, wl, wr)
                self._check_swap(log_t, wl, wr, alpha_kin)
        # 4. which feet are dropped
        drop_l = invalid[0]
        drop_r = invalid[1]
        if self._causes:
            for where in self._causes.values():
                if where == "both":
                    drop_l = drop_r = True
                elif where == "left":
                    drop_l = True
                else:
                    drop_r = True
        dropped = self.dropped
        dropped["left"] = drop_l
        dropped["right"] = drop_r
        if drop_l and drop_r:
            return None
        if low < 0.0 or low != low:  # noise around an unloaded sensor: a reading of 0 N
            if not drop_l and min(vl) < 0.0:
                fl = np.maximum(fl, 0.0)
            if not drop_r and min(vr) < 0.0:
                fr = np.maximum(fr, 0.0)
            forces = {"left": fl, "right": fr}
        if drop_l:
            return {"left": self._zeros["left"], "right": fr}
        if drop_r:
            return {"left": fl, "right": self._zeros["right"]}
        return forces

    def _stuck(self, t: float, vals: list[float], prev: list[float]) -> None:
        nl = self.n[0]
        runs = 0
        for lo, hi in ((0, nl), (nl, len(vals))):
            dv = []
            for i in range(lo, hi):
                d = abs(vals[i] - prev[i])
                if not d <= 1e300:  # NaN or inf on either side: a change
                    d = 1.0
                dv.append(d)
            var = sum(dv)
            for j, i in enumerate(range(lo, hi)):
                v = vals[i]
                if dv[j] == 0.0 and v > self.stuck_min:
                    self._run[i] += 1
                    runs += 1
                    self._others[i] += var
                    if self._run[i] >= self.stuck_ticks and self._others[i] >= self.stuck_others:
                        self._open(t, "force_stuck", self._channel(i), SIDES[0 if i < nl else 1],
                                   f"constant at {v:.3f} N for {self._run[i] * self.dt:.3f} s "
                                   "while the foot's other sensors changed")
                else:
                    if self._run[i] < self.stuck_ticks // 5 + 1:
                        self._close(t, "force_stuck", self._channel(i))
                    self._run[i] = 0
                    self._others[i] = 0.0
        self._runs = runs

    def _check_totals(self, t: float, vals: list[float], wl: float, wr: float) -> None:
        nl = self.n[0]
        ratio = self.total_lp / self.weight
        self._low = self._low + 1 if ratio < self.total_low else 0
        self._high = self._high + 1 if ratio > self.total_high else 0
        zero_run = self._zero_run
        if self._low:  # how long each channel has read 0 during this low-total episode
            for i, v in enumerate(vals):
                zero_run[i] = zero_run[i] + 1 if abs(v) < self.zero_level else 0
        elif self._zero_any:
            zero_run[:] = [0] * len(zero_run)
        self._zero_any = self._low > 0
        # with a foot already dropped the total cannot be checked: blame no one else
        blame = not self._causes or all(where == "both" for where in self._causes.values())
        if blame and self._low >= self.total_ticks:
            blamed = False
            for side, lo, hi, w in (("left", 0, nl, wl), ("right", nl, len(vals), wr)):
                zeros = [i for i in range(lo, hi) if zero_run[i] >= self.total_ticks]
                if len(zeros) == hi - lo:
                    self._open(t, "foot_dead", side, side,
                               f"all sensors read 0 N while the total is {100 * ratio:.0f} % of "
                               "the weight")
                    blamed = True
                elif zeros and w > 0.1 * self.weight:
                    for i in zeros:
                        self._open(t, "force_zero", self._channel(i), side,
                                   f"reads 0 N in a loaded foot ({w:.1f} N) while the total is "
                                   f"{100 * ratio:.0f} % of the weight")
                    blamed = True
            if not blamed:
                self._open(t, "force_total_low", "feet", "both",
                           f"total {self.total_lp:.1f} N is {100 * ratio:.0f} % of the weight")
        if blame and self._high >= self.total_ticks:
            self._open(t, "force_total_high", "feet", "both",
                       f"total {self.total_lp:.1f} N is {100 * ratio:.0f} % of the weight")
        # clearing: a plausible total for recover_time, and the blamed channel reads a load
        if abs(ratio - 1.0) < 0.5 * min(1.0 - self.total_low, self.total_high - 1.0):
            self._total_ok += 1
        else:
            self._total_ok = 0
        if self._total_ok >= self.recover_ticks:
            for kind, source in list(self._causes):
                if kind in ("force_total_low", "force_total_high"):
                    self._close(t, kind, source)
                elif kind == "force_zero":
                    side, ch = source.split(" ch")
                    i = int(ch) + (0 if side == "left" else nl)
                    if vals[i] > self.stuck_min:
                        self._close(t, kind, source)
                elif kind == "foot_dead":
                    w = wl if source == "left" else wr
                    if w > 0.1 * self.weight:
                        self._close(t, kind, source)

    def _check_swap(self, t: float, wl: float, wr: float, alpha_kin: float | None) -> None:
        if alpha_kin is None or not math.isfinite(alpha_kin):
            return
        w = wl + wr
        if w < 0.2 * self.weight:
            return
        alpha = wl / w
        if self.alpha_lp is None or self.alpha_kin_lp is None:
            self.alpha_lp, self.alpha_kin_lp = alpha, alpha_kin
        else:
            self.alpha_lp += self._a * (alpha - self.alpha_lp)
            self.alpha_kin_lp += self._a * (alpha_kin - self.alpha_kin_lp)
        am, ak = self.alpha_lp, self.alpha_kin_lp
        off_centre = abs(ak - 0.5) > 0.12
        swapped = off_centre and abs(am - ak) > 0.2 and abs(1.0 - am - ak) < 0.5 * abs(am - ak)
        self._swap = self._swap + 1 if swapped else 0
        if self._swap >= self.swap_ticks:
            self._open(t, "feet_swapped", "feet", "both",
                       f"left load share {am:.2f} but the CoM predicts {ak:.2f} "
                       f"(swapped: {1 - ak:.2f})")
        consistent = off_centre and abs(am - ak) < 0.1
        self._swap_ok = self._swap_ok + 1 if consistent else 0
        if self._swap_ok >= self.recover_ticks // 2:
            self._close(t, "feet_swapped", "feet")
