"""Encoder plausibility (`EncoderPlausibility`): non-finite readings, spikes, noise; see
`wbc.sensing.plausibility` for what each check does and its fallback."""

from __future__ import annotations

import math

import numpy as np

from wbc import kernels
from wbc.exceptions import SafetyConfigError
from wbc.sensing import compiled as sensing_kernels
from wbc.sensing.compiled import ENCODER_ROWS, ENCODER_SLOTS
from wbc.sensing.faultlog import FaultLog
from wbc.sensing.state import Slot
from wbc.validation import real

_SLOT = ENCODER_SLOTS.index


class EncoderPlausibility:
    """Rejects impossible encoder readings and filters noisy ones (see the module docstring).

    velocity_limit (n,) [rad/s]; dt [s]; names: joint names for the reports; log: the
    `FaultLog`. `update(t, q)` returns the joint vector to give the controller (an internal
    buffer). filter_hz [Hz]: the low-pass of noisy readings, None for none (noise is still
    detected and reported). jit: the per-tick arithmetic in compiled calls (``wbc.kernels``;
    None: when numba is available), bit for bit the NumPy path's. noise_threshold [rad]: 8e-5
    sits between what the default ZMP damping stands and what shakes it, measured on the default
    HOAP-3 plant (extra white encoder noise of 5e-5 rad: stands, recovers from 1 N·s in 0.3 s;
    1e-4 rad: the weight jitters ±8 N between the feet, a limit cycle by the run's criterion),
    and above what the plant's own 1/209° quantisation reads as (never reported standing or
    squatting); noise_clear: half of it. The counters, flags and settings live in the state
    array ``_st`` (`ENCODER_SLOTS`), the per-joint vectors in the rows of ``_rows``
    (`ENCODER_ROWS`), for the supervisor's compiled tick.
    """

    _h = Slot(_SLOT("h"), int)
    _ticks = Slot(_SLOT("ticks"), int)
    _noisy = Slot(_SLOT("noisy"), int)
    _quiet = Slot(_SLOT("quiet"), int)
    filtering = Slot(_SLOT("filtering"), bool)
    _rejecting = Slot(_SLOT("rejecting"), bool)
    _spikes_open = Slot(_SLOT("spikes_open"), int)
    _started = Slot(_SLOT("started"), bool)
    #: the worst noise std [rad] of the supervisor's compiled noise estimate, for its check
    noise_worst = Slot(_SLOT("worst"))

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
        noise_threshold: float = 8e-5,
        noise_clear: float = 4e-5,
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
        self._st = np.zeros(len(ENCODER_SLOTS))
        self._rows = np.zeros((len(ENCODER_ROWS), self.n))
        self._views()
        self.log = log if log is not None else FaultLog()
        speed_factor = real(speed_factor, "speed_factor", SafetyConfigError, minimum=0.0, strict=True)
        self._step[:] = vmax * self.dt * speed_factor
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
        self._since[:] = 1.0
        self._h = 0
        self._d = np.zeros(self.n)
        self._ok = np.zeros(self.n, dtype=bool)
        self._s2 = np.zeros(self.n)
        settings = {"threshold": self.noise_threshold, "clear": self.noise_clear,
                    "scale": self._b * self.NOISE_EVERY, "margin": self.margin,
                    "sigmas": self.noise_sigmas, "every": self.NOISE_EVERY}
        for name, value in settings.items():
            self._st[_SLOT(name)] = value
        self.filtering = False
        self._rejecting = False
        self._spikes_open = 0
        self._noisy = 0
        self._quiet = 0
        self._ticks = 0
        self._started = False
        self._jit = kernels.resolve(jit)
        self._set_band()

    def _views(self) -> None:
        """The per-joint vectors: views of the rows of ``_rows`` (`wbc.sensing.state`); the
        last three accepted readings (a ring of rows ``hist0..2``)."""
        rows = self._rows
        (self.accepted, self._since, self._var, self._band, self._step,
         self.filtered) = (rows[ENCODER_ROWS.index(name)] for name in (
             "accepted", "since", "var", "band", "step", "filtered"))
        self._hist = rows[1:4]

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
            good = sensing_kernels.encoder_accept(q, self.accepted, self._band, ok, self._hist, h)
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
        return self.output()

    def output(self) -> np.ndarray:
        """The end of `update`: the accepted reading, or (noise filtered) its low-pass."""
        if self.filtering and self.filter_hz is not None:
            if self._jit:
                sensing_kernels.lowpass_toward(self.filtered, self.accepted, self._f)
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
            worst_var = sensing_kernels.encoder_noise(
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
