"""Online detection of a sustained limit cycle from the foot sensors (a ``limit_cycle`` fault).

A regulator that is unstable on the plant it runs on (a command delay beyond its design, a
servo softer than modelled) makes the robot rock: each foot's ZMP swings to the sensor lines
and the weight goes from foot to foot, tens of times a second. The offline check of a run
(`wbc.scenarios.metrics.oscillation`) judges the last second; this monitor sees it while it
happens, so that the safety supervisor can fade the regulator out.

Each tick it takes each foot's ZMP (x, y) and the load difference ``W_left − W_right``,
removes what moves slower than ``cutoff_hz`` (a first-order high-pass: the sway after a push,
a weight shift, a squat are below 2 Hz; the delay limit cycles seen are at 20–30 Hz) and keeps
an exponential mean square over ``tau``. A limit cycle is reported when the RMS of a foot's
ZMP exceeds ``zmp_rms`` [m], or that of the load difference ``load_rms`` × the weight, for
``confirm`` [s] in a row (a push's onset is shorter); it clears after ``clear`` [s] below half
the thresholds. A foot carrying less than ``min_share`` of the weight does not count (its ZMP
is the noise of a few newtons: a foot being unloaded, lifted or set down in single support);
its mean square decays while it is out. `expect_steps` sets it up for a walk: the weight goes
from foot to foot by design (the load difference is left out), and each landing shakes the new
stance foot's ZMP for about a single support (on the simulated HOAP-3 at 0.5 s per step: a
fast-part RMS of 4–13 mm for up to 0.47 s in a row, with 10–20 Hz in it, so no cut-off
frequency separates it from rocking), so a limit cycle must then last two steps in a row.
"""

from __future__ import annotations

import math

import numpy as np

from wbc import kernels
from wbc.sensing.compiled import LC_SLOTS, limit_cycle_tick
from wbc.sensing.faultlog import FaultLog
from wbc.sensing.state import Slot
from wbc.sensing.zmp import ZmpMeasurement

__all__ = ["LIMIT_CYCLE_FALLBACK", "LimitCycleMonitor"]

LIMIT_CYCLE_FALLBACK = "ZMP regulator faded out (a rocking robot is an unstable balance loop)"


class LimitCycleMonitor:
    """See the module docstring. weight [N]: the robot's weight; dt [s]: the tick. jit: the
    filters and the judge's timers in one compiled call (`wbc.sensing.compiled.limit_cycle_tick`;
    None: when numba is available), bit for bit the Python path's. The timers, the flag and the
    settings the kernel reads live in the state array ``_st`` (`LC_SLOTS`; the filters' state
    too on the compiled path)."""

    _above = Slot(LC_SLOTS.index("above"))
    _below = Slot(LC_SLOTS.index("below"))
    active = Slot(LC_SLOTS.index("active"), bool)
    watch_loads = Slot(LC_SLOTS.index("watch_loads"), bool)

    def __init__(self, weight: float, dt: float, *, log: FaultLog | None = None,
                 cutoff_hz: float = 10.0, tau: float = 0.05, zmp_rms: float = 0.003,
                 load_rms: float = 0.07, confirm: float = 0.5, clear: float = 1.0,
                 min_share: float = 0.15, jit: bool | None = None):
        self.log = log if log is not None else FaultLog()
        self._st = np.zeros(len(LC_SLOTS))
        self.dt = float(dt)
        self._a = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)  # low-pass of the high-pass
        self._b = 1.0 - math.exp(-dt / tau)
        self.zmp_rms, self.load_rms = float(zmp_rms), float(load_rms) * float(weight)
        self._zmp2, self._load2 = self.zmp_rms**2, self.load_rms**2
        self.confirm, self.clear = float(confirm), float(clear)
        self.min_load = float(min_share) * float(weight)
        self.watch_loads = True
        self._jit = kernels.resolve(jit)
        settings = {"a": self._a, "b": self._b, "zmp2": self._zmp2, "load2": self._load2,
                    "min_load": self.min_load, "dt": self.dt, "confirm": self.confirm,
                    "clear": self.clear}
        for name, value in settings.items():
            self._st[LC_SLOTS.index(name)] = value
        self.reset()

    def expect_steps(self, step_time: float) -> None:
        """A walk of ``step_time`` [s] per step: the load difference is not watched and a
        limit cycle must last ``max(confirm, 2 step_time)`` in a row (module docstring)."""
        self.watch_loads = False
        self.confirm = max(self.confirm, 2.0 * float(step_time))
        self._st[LC_SLOTS.index("confirm")] = self.confirm

    def _views(self) -> None:
        """The filters' state: views of ``_st`` on the compiled path (`wbc.sensing.state`)."""
        if self._jit:
            self._slow, self._ms = self._st[0:5], self._st[5:10]

    def reset(self) -> None:
        # low-passed: left x, y, right x, y, load difference (views of _st on the compiled path)
        self._slow: list[float] | np.ndarray = [math.nan] * 5
        self._ms: list[float] | np.ndarray = [0.0] * 5
        if self._jit:
            self._st[0:5] = math.nan
            self._st[5:10] = 0.0
            self._views()
        self._above = 0.0
        self._below = 0.0
        self.active = False

    def _track(self, i: int, x: float) -> None:
        """Signal ``i``'s new sample: its fast part's mean square (allocation-free)."""
        if not math.isfinite(x):
            return
        slow = self._slow[i]
        if slow != slow:  # first sample: no transient
            self._slow[i] = x
            return
        slow += self._a * (x - slow)
        self._slow[i] = slow
        fast = x - slow
        self._ms[i] += self._b * (fast * fast - self._ms[i])

    def _drop(self, i: int) -> None:
        """Signal ``i`` is out this tick: its filter restarts, its mean square decays."""
        self._slow[i] = math.nan
        self._ms[i] -= self._b * self._ms[i]

    @property
    def rms(self) -> tuple[float, ...]:
        """RMS of the fast part: left ZMP x, y [m], right ZMP x, y [m], load difference [N]."""
        return tuple(math.sqrt(m) for m in self._ms)

    def update(self, t: float, zmp: ZmpMeasurement | None) -> bool:
        """Take this tick's ZMP measurement; returns whether a limit cycle is active."""
        if zmp is None:
            return self.active
        left, right = zmp.zmp_left, zmp.zmp_right
        if self._jit and type(left) is np.ndarray and type(right) is np.ndarray:
            code = limit_cycle_tick(self._st, left, right, bool(zmp.left_valid),
                                    bool(zmp.right_valid), float(zmp.w_left), float(zmp.w_right))
            if code:
                self.note(t, code)
            return self.active
        for i, (valid, w, p) in enumerate(((zmp.left_valid, zmp.w_left, left),
                                           (zmp.right_valid, zmp.w_right, right))):
            if valid and w >= self.min_load:
                self._track(2 * i, float(p[0]))
                self._track(2 * i + 1, float(p[1]))
            else:
                self._drop(2 * i)
                self._drop(2 * i + 1)
        if self.watch_loads:
            self._track(4, float(zmp.w_left - zmp.w_right))
        else:
            self._drop(4)
        ms = self._ms
        level = max(max(ms[0], ms[1], ms[2], ms[3]) / self._zmp2, ms[4] / self._load2)  # 1: threshold
        return self._judge(t, level)

    def _judge(self, t: float, level: float) -> bool:
        """Confirm or clear the fault from this tick's ``level`` (1: the threshold)."""
        if level > 1.0:
            self._above += self.dt
            self._below = 0.0
        else:
            self._above = 0.0
            if level < 0.25:
                self._below += self.dt
        if not self.active and self._above >= self.confirm:
            self.active = True
            self.note(t, 1)
        elif self.active and self._below >= self.clear:
            self.active = False
            self.note(t, 2)
        return self.active

    def note(self, t: float, code: int) -> None:
        """Log what the judge decided at ``t``: 1 the fault opened, 2 it cleared."""
        if code == 1:
            r = self.rms
            self.log.report(t, "limit_cycle", "forces",
                            f"sustained rocking: fast ZMP RMS up to {1e3 * max(r[:4]):.1f} mm, "
                            f"load difference RMS {r[4]:.0f} N", LIMIT_CYCLE_FALLBACK)
        else:
            self.log.clear(t, "limit_cycle", "forces")
