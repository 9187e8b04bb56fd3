"""Plausibility checks of the controller's inputs: foot force sensors, encoders, command latency.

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
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from wbc import kernels
from wbc.exceptions import SafetyConfigError
from wbc.validation import real

__all__ = [
    "EncoderPlausibility",
    "FaultEvent",
    "FaultLog",
    "ForcePlausibility",
    "LatencyMonitor",
]

SIDES = ("left", "right")


@dataclass
class FaultEvent:
    """One detected fault: when it began, what it is, what the controller does about it.

    time_s [s]: first detection; kind: what was detected (e.g. ``force_stuck``); source: where
    (``left ch1``, ``l_knee``, ``feet``, ``clock``, ``command``); detail: numbers; fallback:
    what the controller does; count: ticks it was seen while active; cleared_s: when it was
    last seen plausible again (None while still active).
    """

    time_s: float
    kind: str
    source: str
    detail: str
    fallback: str
    count: int = 1
    cleared_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["time_s"] = round(self.time_s, 6)
        if self.cleared_s is not None:
            d["cleared_s"] = round(self.cleared_s, 6)
        return d


class FaultLog:
    """Active faults keyed by (kind, source); each appearance opens one `FaultEvent`.

    ``events`` keeps at most ``max_events`` of them (``dropped`` counts the rest); ``new`` holds
    the events opened since the last `drain_new`.
    """

    def __init__(self, max_events: int = 1000):
        self.events: list[FaultEvent] = []
        self.active: dict[tuple[str, str], FaultEvent] = {}
        self.new: list[FaultEvent] = []
        self.dropped = 0
        self.max_events = max_events

    def report(self, t: float, kind: str, source: str, detail: str, fallback: str) -> FaultEvent:
        """Note the fault at ``t``: opens an event if it is not active, else counts it."""
        key = (kind, source)
        event = self.active.get(key)
        if event is not None:
            event.count += 1
            return event
        event = FaultEvent(float(t), kind, source, detail, fallback)
        self.active[key] = event
        if len(self.events) < self.max_events:
            self.events.append(event)
        else:
            self.dropped += 1
        self.new.append(event)
        return event

    def is_active(self, kind: str, source: str) -> bool:
        return (kind, source) in self.active

    def clear(self, t: float, kind: str, source: str) -> None:
        """Close the fault (no-op when not active)."""
        event = self.active.pop((kind, source), None)
        if event is not None:
            event.cleared_s = float(t)

    def drain_new(self) -> list[FaultEvent]:
        new, self.new = self.new, []
        return new

    def to_list(self) -> list[dict[str, Any]]:
        return [e.to_dict() for e in self.events]


DELAY_FALLBACK = ("ZMP regulator faded out (the delay exceeds the margin its gains were "
                  "designed for: it would oscillate)")
_DROP_FOOT = "ZMP term of this foot dropped (the other foot's ZMP only)"
_DROP_BOTH = "ZMP term dropped (CoM-velocity damping from the encoders only)"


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
    both are dropped.
    """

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
        self.reset()

    def reset(self) -> None:
        """Forget the history (all feet trusted again)."""
        k = sum(self.n)
        self._prev: list[float] | None = None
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
        try:
            fl, fr = forces["left"], forces["right"]
            vals = _floats(fl) + _floats(fr)
        except (KeyError, TypeError, ValueError):
            return forces  # wrong shapes: the controller raises SensorError
        nl = self.n[0]
        if len(vals) != nl + self.n[1]:
            return forces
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
                wl = sum(vals[:nl])
                wr = sum(vals[nl:])
            else:
                wl = sum(v for v in vals[:nl] if v > 0.0)
                wr = sum(v for v in vals[nl:] if v > 0.0)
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
        for where in self._causes.values():
            if where == "both":
                drop_l = drop_r = True
            elif where == "left":
                drop_l = True
            else:
                drop_r = True
        self.dropped["left"], self.dropped["right"] = drop_l, drop_r
        if drop_l and drop_r:
            return None
        if low < 0.0 or low != low:  # noise around an unloaded sensor: a reading of 0 N
            if not drop_l and min(vals[:nl]) < 0.0:
                fl = np.maximum(fl, 0.0)
            if not drop_r and min(vals[nl:]) < 0.0:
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


class EncoderPlausibility:
    """Rejects impossible encoder readings and filters noisy ones (see the module docstring).

    velocity_limit (n,) [rad/s]; dt [s]; names: joint names for the reports; log: the
    `FaultLog`. `update(t, q)` returns the joint vector to give the controller (an internal
    buffer). filter_hz [Hz]: the low-pass of noisy readings, None for none (noise is still
    detected and reported). jit: the per-tick arithmetic in compiled calls (``wbc.kernels``;
    None: when numba is available), bit for bit the NumPy path's.
    """

    def __init__(
        self,
        velocity_limit: np.ndarray,
        dt: float = 0.001,
        names: tuple[str, ...] | None = None,
        *,
        log: FaultLog | None = None,
        speed_factor: float = 1.5,
        margin: float = 0.01,
        noise_sigmas: float = 6.0,
        noise_threshold: float = 5e-4,
        noise_clear: float = 2.5e-4,
        noise_tau: float = 0.2,
        filter_hz: float | None = 30.0,
        recover_time: float = 1.0,
        jit: bool | None = None,
    ):
        vmax = np.asarray(velocity_limit, dtype=float)
        if vmax.ndim != 1 or not np.all(np.isfinite(vmax)) or np.any(vmax <= 0):
            raise SafetyConfigError("velocity_limit must be a vector of finite speeds > 0 [rad/s]")
        self.n = vmax.size
        self.dt = real(dt, "dt [s]", SafetyConfigError, minimum=0.0, strict=True)
        self.names = tuple(names) if names is not None else tuple(f"joint {i}" for i in range(self.n))
        self.log = log if log is not None else FaultLog()
        speed_factor = real(speed_factor, "speed_factor", SafetyConfigError, minimum=0.0, strict=True)
        self._step = vmax * self.dt * speed_factor
        self.margin = real(margin, "margin [rad]", SafetyConfigError, minimum=0.0)
        self.noise_sigmas = real(noise_sigmas, "noise_sigmas", SafetyConfigError, minimum=0.0)
        self.noise_threshold = real(noise_threshold, "noise_threshold [rad]", SafetyConfigError, minimum=0.0,
                                    strict=True)
        self.noise_clear = real(noise_clear, "noise_clear [rad]", SafetyConfigError, minimum=0.0, strict=True)
        noise_tau = real(noise_tau, "noise_tau [s]", SafetyConfigError, minimum=0.0, strict=True)
        self._b = -math.expm1(-self.dt / noise_tau)
        self.filter_hz = (None if filter_hz is None
                          else real(filter_hz, "filter_hz [Hz]", SafetyConfigError, minimum=0.0, strict=True))
        self._f = 0.0 if filter_hz is None else -math.expm1(-2.0 * math.pi * self.filter_hz * self.dt)
        recover_time = real(recover_time, "recover_time [s]", SafetyConfigError, minimum=0.0, strict=True)
        self.recover_ticks = max(1, round(recover_time / self.dt))
        self.accepted = np.zeros(self.n)
        self._hist = np.zeros((3, self.n))  # the last three accepted readings (ring)
        self._h = 0
        self._since = np.ones(self.n)
        self._var = np.zeros(self.n)
        self._band = np.zeros(self.n)
        self._d = np.zeros(self.n)
        self._ok = np.zeros(self.n, dtype=bool)
        self._s2 = np.zeros(self.n)
        self.filtered = np.zeros(self.n)
        self.filtering = False
        self._rejecting = False
        self._spikes_open = 0
        self._noisy = 0
        self._quiet = 0
        self._ticks = 0
        self._started = False
        self._jit = kernels.resolve(jit)
        self._set_band()

    @property
    def noise_fallback(self) -> str:
        """What is done about detected encoder noise (the fault event's fallback)."""
        if self.filter_hz is None:
            return "readings passed on unfiltered (the ZMP regulator handles the noise)"
        return (f"encoder readings low-passed at {self.filter_hz:.0f} Hz, ZMP regulator faded "
                "out (its CoM-velocity damping would differentiate the noise)")

    #: the noise estimate runs every this many ticks (on three consecutive readings)
    NOISE_EVERY = 4

    @property
    def noise_std(self) -> np.ndarray:
        """Estimated encoder noise std per joint [rad]."""
        return np.sqrt(self._var / 6.0)

    def _set_band(self) -> None:
        np.multiply(self._step, self._since, out=self._band)
        self._band += self.margin
        self._band += self.noise_sigmas * np.sqrt(self._var / 6.0)

    def reset(self, q: np.ndarray) -> None:
        """Start from a trusted reading ``q`` (n,)."""
        q = np.asarray(q, dtype=float)
        self.accepted[:] = q
        self._hist[:] = q
        self.filtered[:] = q
        self._since[:] = 1.0
        self._var[:] = 0.0
        self.filtering = self._rejecting = False
        self._noisy = self._quiet = self._ticks = self._spikes_open = 0
        self._started = bool(np.all(np.isfinite(q)))
        self._set_band()

    def update(self, t: float, q: np.ndarray) -> np.ndarray:
        """Check one reading (n,); returns the joint vector for the controller."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,):
            return q  # the controller raises InvalidConfiguration
        if not self._started:
            if not np.all(np.isfinite(q)):
                return q
            self.reset(q)
            return self.accepted
        h = (self._h + 1) % 3
        ok = self._ok
        if self._jit:  # the same checks in one compiled call (it also fills hist[h] if all ok)
            good = kernels.encoder_accept(q, self.accepted, self._band, ok, self._hist, h)
        else:
            d = self._d
            np.subtract(q, self.accepted, out=d)
            np.abs(d, out=d)
            np.less_equal(d, self._band, out=ok)  # NaN is not ok
            good = bool(ok.all())
            if good:
                np.copyto(self.accepted, q)
                self._hist[h] = self.accepted
        if good:
            if self._rejecting:
                self._since.fill(1.0)
                self._rejecting = False
                self._set_band()
        else:
            self._reject(t, q, ok)
            self._hist[h] = self.accepted
        self._ticks += 1
        self._h = h
        if self._ticks % self.NOISE_EVERY == 0:
            self._noise(t, h)
        if self._spikes_open:
            self._clear_spikes(t, ok)
        if self.filtering and self.filter_hz is not None:
            if self._jit:
                kernels.lowpass_toward(self.filtered, self.accepted, self._f)
            else:
                self.filtered += self._f * (self.accepted - self.filtered)
            return self.filtered
        return self.accepted

    def _reject(self, t: float, q: np.ndarray, ok: np.ndarray) -> None:
        for j in np.flatnonzero(~ok):
            name = self.names[j]
            if not math.isfinite(q[j]):
                kind, detail, fallback = ("encoder_nonfinite", f"reading {q[j]!r}",
                                          "last accepted value used")
            else:
                kind = "encoder_spike"
                detail = (f"jump of {q[j] - self.accepted[j]:+.4f} rad in "
                          f"{self._since[j] * self.dt * 1000:.0f} ms (faster than "
                          f"{self._step[j] / self.dt:.1f} rad/s)")
                fallback = "reading rejected, last accepted value used"
            if not self.log.is_active(kind, name):
                self._spikes_open += 1
            self.log.report(t, kind, name, detail, fallback)
        np.copyto(self.accepted, q, where=ok)
        self._since[ok] = 1.0
        self._since[~ok] += 1.0
        self._rejecting = True
        self._set_band()

    def _noise(self, t: float, h: int) -> None:
        # EWMA of the squared second difference of the last three accepted readings
        if self._jit:  # the same arithmetic, and the band, in one compiled call
            worst_var = kernels.encoder_noise(
                self._hist, h, self._var, self._b * self.NOISE_EVERY, self._step, self._since,
                self.margin, self.noise_sigmas, self._band,
            )
            if self._ticks > 10 * self.NOISE_EVERY:
                self._check_noise(t, math.sqrt(worst_var / 6.0) if worst_var >= 0 else math.nan)
            return
        s2 = self._s2
        hist = self._hist
        np.subtract(hist[h], hist[h - 1], out=s2)
        s2 -= hist[h - 1]
        s2 += hist[h - 2]
        s2 *= s2
        s2 -= self._var
        s2 *= self._b * self.NOISE_EVERY
        self._var += s2
        self._set_band()
        if self._ticks > 10 * self.NOISE_EVERY:
            self._check_noise(t, float(np.sqrt(self._var.max() / 6.0)))

    def _check_noise(self, t: float, worst: float) -> None:
        every = self.NOISE_EVERY
        if worst > self.noise_threshold:
            self._noisy += every
            self._quiet = 0
            if self._noisy >= 50 and not self.filtering:
                j = int(np.argmax(self._var))
                self.log.report(t, "encoder_noise", "encoders",
                                f"noise std up to {worst:.2e} rad ({self.names[j]})",
                                self.noise_fallback)
                self.filtering = True
                np.copyto(self.filtered, self.accepted)
                self._set_band()
        else:
            self._noisy = 0
            if worst < self.noise_clear:
                self._quiet += every
                if self.filtering and self._quiet >= self.recover_ticks:
                    self.filtering = False
                    self._set_band()
                    self.log.clear(t, "encoder_noise", "encoders")
            else:
                self._quiet = 0

    def _clear_spikes(self, t: float, ok: np.ndarray) -> None:
        for kind, source in list(self.log.active):
            if kind in ("encoder_spike", "encoder_nonfinite"):
                event = self.log.active[(kind, source)]
                if t - event.time_s > self.recover_ticks * self.dt and ok[self.names.index(source)]:
                    self.log.clear(t, kind, source)
                    self._spikes_open -= 1


class LatencyMonitor:
    """Measures how many ticks late the servos apply the commands (see the module docstring).

    n: joints; depth: how many past commands are kept; expected: the normal lag [ticks] (0: the
    command sent last tick is the one held now: the plant's nominal command delay); excess: how
    many more ticks are a fault; confirm: for how many ticks in a row; tolerated: how many
    ticks beyond ``expected`` the ZMP regulator is designed to stand (its ``delay_margin``): a
    delay within it is reported but needs no fallback (`beyond_margin` stays False).
    """

    def __init__(
        self,
        n: int,
        *,
        log: FaultLog | None = None,
        depth: int = 32,
        expected: int = 0,
        excess: int = 2,
        confirm: int = 20,
        tol: float = 1e-7,
        tolerated: int = 0,
    ):
        self.n = int(n)
        self.tolerated = int(tolerated)
        self.log = log if log is not None else FaultLog()
        self.depth = int(depth)
        self.expected = int(expected)
        self.excess = int(excess)
        self.confirm = int(confirm)
        self.tol = float(tol)
        self._sent = np.zeros((self.depth, self.n))
        self._count = 0
        self._head = -1
        self.lag: int | None = None
        #: the largest lag since a delay was detected (None: no delay detected)
        self.worst: int | None = None
        self._tick = 0
        self._late = 0
        self._lost = 0
        self._ok = 0

    def sent(self, q_ref: np.ndarray) -> None:
        """Record the command just sent."""
        self._head = (self._head + 1) % self.depth
        self._sent[self._head] = q_ref
        self._count += 1

    #: the echo is compared every this many ticks
    EVERY = 5

    @property
    def beyond_margin(self) -> bool:
        """The delay exceeds what the regulator stands (``expected + tolerated``): the largest
        lag measured since the delay was detected (a still robot sends near-identical commands,
        and the echo then matches a newer one than the one applied), until it clears."""
        return self.worst is not None and self.worst > self.expected + self.tolerated

    def update(self, t: float, echo: np.ndarray | None) -> int | None:
        """Compare the held reference ``echo`` with the history (every `EVERY` ticks); returns
        the lag [ticks] of the last comparison, or None."""
        self._tick += 1
        if echo is None or self._count == 0 or self._tick % self.EVERY:
            return self.lag
        echo = np.asarray(echo, dtype=float)
        if echo.shape != (self.n,):
            return None
        k = min(self._count, self.depth)
        lag = None
        newest = self._sent[self._head]
        if np.array_equal(newest, echo) or float(np.max(np.abs(newest - echo))) <= self.tol:
            lag = 0
        else:
            order = (self._head - np.arange(k)) % self.depth
            diff = np.max(np.abs(self._sent[order] - echo), axis=1)
            hits = np.flatnonzero(diff <= self.tol)
            if hits.size:
                lag = int(hits[0])
        self.lag = lag
        every = self.EVERY
        if lag is None:
            self._lost += every
            self._late = 0
            if self._lost >= self.confirm and self._count > self.depth:
                self.log.report(t, "command_mismatch", "command",
                                f"the servos hold a reference not sent in the last {k} ticks",
                                "none (reported)")
        elif lag >= self.expected + self.excess:
            self._lost = 0
            self._late += every
            if self._late >= self.confirm:
                self.worst = lag if self.worst is None else max(self.worst, lag)
                fallback = DELAY_FALLBACK if self.beyond_margin else (
                    f"none: within the ZMP regulator's delay margin ({self.tolerated} ticks "
                    f"beyond the nominal {self.expected})")
                self.log.report(t, "control_delay", "command",
                                f"commands applied {lag} ticks late (expected {self.expected})",
                                fallback)
        else:
            self._late = self._lost = 0
        if lag is not None and lag < self.expected + self.excess:
            self._ok += every
            if self._ok >= 200:
                self.worst = None
                self.log.clear(t, "control_delay", "command")
                self.log.clear(t, "command_mismatch", "command")
        else:
            self._ok = 0
        return lag
