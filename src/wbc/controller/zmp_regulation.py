"""ZMP regulators: what is injected into the CoM task on x and y from the foot sensors.

Three designs, chosen by name (``make_regulator``):

- ``"off"``: no regulation (``None``).
- ``"paper"``: the paper's PD, ``inj = Kp ε_ZMP + Kd dε_ZMP/dt``, the error low-passed and
  its derivative filtered (a 1 kHz force signal cannot be differentiated raw).
- ``"damping"`` (default): CoM-velocity damping plus a clamped leaky ZMP integral plus a
  ZMP-rate term, ``inj = −Kv LP(ċ) + ℓ + Kd d/dt LP(ε_ZMP)``, ``ℓ' = Ki ε_ZMP − ℓ/τ``,
  ``|ℓ| ≤ ℓ_max`` per axis, with ``ċ`` the CoM velocity relative to the reference foot from
  the encoders (method page, last section; the ZMP-rate term is the paper PD's derivative).
  By default only the damping is on (Ki = Kd = 0): the other two raise the largest sustained
  push (7.2 → 8.3 N) but cost recovery and sideways pushes (docs/experiments.md).
  Under encoder noise the velocity comes from a tracking observer instead and the gains blend
  to their noisy values (``VelocityDampingIntegral``).

``ε_ZMP = desired − measured`` (the sole centre is desired). All injections are in metres, in
the reference sole frame.
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod

import numpy as np

from wbc import kernels
from wbc.exceptions import InvalidGain
from wbc.sensing.filters import FilteredDerivative, LowPass
from wbc.sensing.zmp import ZmpMeasurement
from wbc.validation import real

REGULATORS = ("off", "paper", "damping")
_ZERO2 = np.zeros(2)
_ZERO2.flags.writeable = False  # read-only, like ZmpMeasurement.error


class ZmpRegulator(ABC):
    """Turns a ZMP measurement (and the CoM) into a CoM-reference offset on x, y [m]."""

    def __init__(self, dt: float):
        self.dt = real(dt, "regulator dt [s]", InvalidGain, minimum=0.0, strict=True)
        self.output = np.zeros(2)

    @abstractmethod
    def reset(self) -> None:
        """Forget the filters' and integrators' state."""

    @abstractmethod
    def update(self, zmp: ZmpMeasurement | None, com: np.ndarray, dt: float) -> np.ndarray:
        """The injection (2,) [m] for this tick; ``zmp=None`` or invalid: no ZMP feedback."""


class _Gain:
    """A gain stored in its regulator's parameter array (what the compiled update reads),
    validated on every assignment."""

    def __init__(self, index: int, what: str, minimum: float | None = None, strict: bool = False):
        self.index, self.what, self.minimum, self.strict = index, what, minimum, strict

    def __get__(self, obj, objtype=None):
        return self if obj is None else float(obj._params[self.index])

    def __set__(self, obj, value) -> None:
        obj._params[self.index] = real(value, f"{obj._what} {self.what}", InvalidGain,
                                       minimum=self.minimum, strict=self.strict)


class _GateGain(_Gain):
    """gate_level or gate_hold of ``VelocityDampingIntegral``: also switches the sustained-push
    gate on (``_params[26]``) when either is non-zero."""

    def __set__(self, obj, value) -> None:
        super().__set__(obj, value)
        obj._params[26] = float(obj._params[23] > 0.0 or obj._params[24] > 0.0)


class _RateGain(_Gain):
    """kd or kd_noisy of ``VelocityDampingIntegral``: also switches the ZMP-rate filters on
    (``_params[20]``) when either is non-zero, so that they cost nothing otherwise."""

    def __set__(self, obj, value) -> None:
        super().__set__(obj, value)
        on = bool(obj._params[7] or obj._params[19])
        error = getattr(obj, "_error", None)
        if on and not obj._params[20] and error is not None and not error.initialised:
            obj._ticks = 0  # the NumPy path initialises the filters on their first sample
        obj._params[20] = float(on)


class PaperPD(ZmpRegulator):
    """The paper's PD on the weighted ZMP error (its eq. 13), with filtering.

    kp [1], kd [s]: any sign (the sign that pulls the ZMP back is a finding of the simulation,
    see the README); ``error_cutoff_hz`` low-passes ε_ZMP, ``derivative_cutoff_hz`` its
    derivative. The filters' state lives in one array so that, once they are initialised,
    ``update`` is one compiled call (``kernels.paper_pd_update``); the NumPy path is the
    reference.
    """

    _what = "paper ZMP regulator"
    kp = _Gain(0, "kp")
    kd = _Gain(1, "kd")

    def __init__(
        self,
        kp: float = -0.3,
        kd: float = 0.05,
        error_cutoff_hz: float = 1.0,
        derivative_cutoff_hz: float = 5.0,
        dt: float = 0.001,
    ):
        super().__init__(dt)
        self._params = np.zeros(5)
        self._state = np.zeros(14)  # output | error low-pass (2 × 2) | derivative (4 × 2)
        self.output = self._state[0:2]
        self.kp = kp
        self.kd = kd
        self._error = LowPass(error_cutoff_hz, self.dt, 2, buffer=self._state[2:6])
        self._derivative = FilteredDerivative(derivative_cutoff_hz, self.dt, 2,
                                              buffer=self._state[6:14])
        self._params[2:] = self._error.alpha, self._derivative.alpha, 1.0 / self.dt
        self._ready = False

    def reset(self) -> None:
        self._error.reset()
        self._derivative.reset()
        self.output[:] = 0.0
        self._ready = False

    def update(self, zmp: ZmpMeasurement | None, com: np.ndarray, dt: float) -> np.ndarray:
        valid = zmp is not None and zmp.valid
        if self._ready and kernels.ENABLED:  # the same arithmetic in one compiled call
            kernels.paper_pd_update(zmp.error if valid else _ZERO2, self._params, self._state)
            return self.output
        filtered = self._error.update(zmp.error if valid else _ZERO2)
        derivative = self._derivative.update(filtered)
        np.multiply(self.kp, filtered, out=self.output)
        self.output += self.kd * derivative
        self._ready = True  # both filters are initialised after one sample
        return self.output


class ComVelocityObserver:
    """CoM velocity (x, y) [m/s] from the encoder CoM, robust to encoder noise.

    A third-order tracking observer of the encoder CoM, state ``(ĉ, v̂, β̂)`` per axis (position,
    velocity, acceleration), corrected with gains ``3λ, 3λ², λ³`` (all error poles at ``−λ``,
    ``λ = 2π cutoff_hz``). Its velocity rolls off above ``cutoff_hz`` at −40 dB/decade where
    a differentiated first-order low-pass stays flat, so encoder noise reaches it ≈ 10 times
    weaker at 2 Hz than through the 20 Hz derivative, for more phase lag.

    ``zmp_model=True`` adds the linear inverted pendulum ``c̈ = ω² (c − p) + β`` (``ω² = g/c_z``,
    ``c − p = c + ε_ZMP − p_des`` with ``β̂`` absorbing the unknown support centre): above
    ``cutoff_hz`` the velocity then comes from the force sensors. That is quieter still and has
    no lag while the robot sways, but a push at the torso moves the ZMP by its moment, which the
    model reads as the CoM braking: the damping then works against the push (in simulation the
    largest sustained push fell from ≈ 6.6 N to ≈ 4.9 N, the level without regulator).
    buffer: optional float64 array of 6 elements holding ``position, velocity, bias`` (for a
    regulator that passes its state to a compiled kernel).
    """

    def __init__(self, cutoff_hz: float = 2.0, dt: float = 0.001, zmp_model: bool = False,
                 buffer: np.ndarray | None = None):
        self.zmp_model = bool(zmp_model)
        self.cutoff_hz = real(cutoff_hz, "observer cutoff [Hz]", InvalidGain, minimum=0.0, strict=True)
        self.dt = real(dt, "observer dt [s]", InvalidGain, minimum=0.0, strict=True)
        lam = 2.0 * np.pi * self.cutoff_hz
        self._l1, self._l2, self._l3 = 3.0 * lam, 3.0 * lam**2, lam**3
        if buffer is None:
            buffer = np.zeros(6)
        self.position, self.velocity, self.bias = buffer[0:2], buffer[2:4], buffer[4:6]
        self.reset()

    def reset(self) -> None:
        self.position[:] = 0.0
        self.velocity[:] = 0.0
        self.bias[:] = 0.0
        self._started = False

    def update(self, com: np.ndarray, zmp_error: np.ndarray | None, dt: float) -> np.ndarray:
        """Take the encoder CoM (3,) [m] and the weighted ZMP error (2,) [m] or None (used
        only with ``zmp_model``)."""
        if not self.zmp_model:
            zmp_error = None
        c = com[:2]
        w2 = 9.81 / max(float(com[2]), 0.05)
        if not self._started:
            self.position[:] = c
            self.velocity[:] = 0.0
            self.bias[:] = 0.0 if zmp_error is None else -w2 * (c + zmp_error)
            self._started = True
            return self.velocity
        e = c - self.position
        accel = self.bias.copy()
        if zmp_error is not None:
            accel += w2 * (self.position + zmp_error)
        self.position += dt * (self.velocity + self._l1 * e)
        self.velocity += dt * (accel + self._l2 * e)
        self.bias += (dt * self._l3) * e
        return self.velocity


#: layout of ``VelocityDampingIntegral._state`` (see ``kernels.damping_update``)
_S_OUT, _S_INT, _S_VEL, _S_METER, _S_OBS, _S_BLEND, _S_W, _S_ERR, _S_DER, _S_GATE, _S_SIZE = (
    0, 2, 4, 12, 17, 23, 25, 26, 30, 38, 44)


class VelocityDampingIntegral(ZmpRegulator):
    """CoM-velocity damping, a clamped leaky integral of the ZMP error and a ZMP-rate term.

    ``inj = −kv v̂ + ℓ + kd d/dt LP(ε)``, ``ℓ' = ki ε − ℓ/τ`` clamped to ±ell_max per axis.
    kv [s] ≥ 0: damping of the encoder CoM velocity ``v̂`` (low-passed at
    velocity_cutoff_hz before differencing: at 5 Hz the phase lag already costs a third of the
    benefit); ki [1/s] ≥ 0, tau [s] > 0, ell_max [m] ≥ 0: the leaky integral and its clamp;
    kd [s]: the ZMP error's rate (ε low-passed at error_cutoff_hz, then differentiated through
    a derivative_cutoff_hz low-pass, as in ``PaperPD``; its filters run only while kd or
    kd_noisy is non-zero). Against a sustained push (docs/experiments.md) the CoM creeps
    forward at the rate the damping allows (time constant ≈ kv: ``q_ref = q + Δq`` holds it
    with the servo stiffness only), and ki and kd lean it back while the ZMP rises at the
    onset: ``ki=5, kd=0.1, ell_max=0.015`` holds 8.3 N instead of 7.2 N, but the lean built
    during a short push makes the ZMP swing back 30 mm and costs sideways pushes, hence the
    defaults (damping only).

    Sustained-push gate (off by default): ``axes`` (x, y) ≥ 0 scales ki and kd per axis (the
    y integral costs sideways pushes, so ``(1, 0)`` keeps them on x only). With
    ``gate_level`` [m] > 0 the integral integrates only while ``|ε|`` on that axis is beyond
    it (a push, not the stance's sway); when ``|ε|`` falls back below it the integral is
    held closed for ``gate_hold`` [s] (the swing back after a short push must not build the
    opposite lean), and while closed it bleeds off with ``tau_off`` [s] instead of tau.
    ``ki=15, kd=0.1, ell_max=0.0175, tau=0.5, axes=(1, 0), gate_level=0.025, gate_hold=0.5,
    tau_off=0.1`` held 8.36 N with a 0.30 s recovery and the default's short pushes
    (docs/experiments.md, "Sustained-push gate"), but its neighbours (gate level ± 6 %, ki
    ± 13 %) lose up to 0.3 N·s of backward push, so it is opt-in; the gate costs nothing
    while it is off (``gate_level = gate_hold = 0``, ``axes = (1, 1)``: bit-identical).

    Encoder noise: differentiating the encoder CoM at 20 Hz turns 0.5 mrad of encoder noise into
    ≈ 15 mm of injection noise, and even HOAP-3's encoder quantisation (1/209°, ≈ 2.4e-5 rad
    white: ≈ 7.5e-6 m of encoder-CoM noise) shook the standing robot to 18 mm of ZMP RMS, so
    the band sits below that (3e-6 to 7e-6 m) and above what motion reads as (≈ 3e-7 m at
    1 m/s²). The regulator estimates that noise online (``_NoiseMeter``)
    and, as it rises through ``noise_band`` [m] (std of the encoder CoM), blends the velocity
    over to ``ComVelocityObserver(observer_hz)`` and the gains kv, ki, kd to ``kv_noisy``,
    ``ki_noisy``, ``kd_noisy`` (the integral and the ZMP-rate term destabilise the loop with the
    observer's lag); without noise it is exactly the filtered-derivative regulator.
    ``observer_hz=None`` disables that.

    The whole state lives in one array (``_state``; ``output``, ``integral`` and the filters'
    and observer's arrays are views of it), so that once the filters are initialised (two
    ticks after a reset) ``update`` is one compiled call (``kernels.damping_update``); the
    NumPy path is the reference and the fallback.
    """

    _what = "damping ZMP regulator"
    kv = _Gain(0, "kv [s]", 0.0)
    ki = _Gain(1, "ki [1/s]", 0.0)
    tau = _Gain(2, "tau [s]", 0.0, strict=True)
    ell_max = _Gain(3, "ell_max [m]", 0.0)
    kv_noisy = _Gain(4, "kv_noisy [s]", 0.0)
    kd = _RateGain(7, "kd [s]")
    ki_noisy = _Gain(18, "ki_noisy [1/s]", 0.0)
    kd_noisy = _RateGain(19, "kd_noisy [s]")
    gate_level = _GateGain(23, "gate_level [m]", 0.0)  # |ε_ZMP| beyond which the gate opens
    gate_hold = _GateGain(24, "gate_hold [s]", 0.0)  # closed that long after it fell below
    tau_off = _Gain(25, "tau_off [s]", 0.0, strict=True)  # the integral's leak while closed

    def __init__(
        self,
        kv: float = 0.8,
        ki: float = 0.0,
        tau: float = 5.0,
        ell_max: float = 0.01,
        kd: float = 0.0,
        error_cutoff_hz: float = 1.0,
        derivative_cutoff_hz: float = 5.0,
        velocity_cutoff_hz: float = 20.0,
        observer_hz: float | None = 2.0,
        kv_noisy: float = 0.4,
        ki_noisy: float = 0.0,
        kd_noisy: float = 0.0,
        noise_band: tuple[float, float] = (3e-6, 7e-6),
        axes: tuple[float, float] = (1.0, 1.0),
        gate_level: float = 0.0,
        gate_hold: float = 0.0,
        tau_off: float = 0.1,
        dt: float = 0.001,
    ):
        super().__init__(dt)
        self._params = np.zeros(27)
        self._state = np.zeros(_S_SIZE)
        self._ticks = 0
        s = self._state
        self.output = s[_S_OUT:_S_OUT + 2]
        self.integral = s[_S_INT:_S_INT + 2]
        self._blend = s[_S_BLEND:_S_BLEND + 2]
        self.kv, self.ki, self.tau, self.ell_max, self.kd = kv, ki, tau, ell_max, kd
        self.kv_noisy, self.ki_noisy, self.kd_noisy = kv_noisy, ki_noisy, kd_noisy
        self.noise_band = noise_band
        self.axes = axes
        self.gate_level, self.gate_hold, self.tau_off = gate_level, gate_hold, tau_off
        self._velocity = FilteredDerivative(velocity_cutoff_hz, self.dt, 2,
                                            buffer=s[_S_VEL:_S_METER])
        self._error = LowPass(error_cutoff_hz, self.dt, 2, buffer=s[_S_ERR:_S_DER])
        self._derivative = FilteredDerivative(derivative_cutoff_hz, self.dt, 2,
                                              buffer=s[_S_DER:_S_SIZE])
        self.observer = None if observer_hz is None else ComVelocityObserver(
            observer_hz, self.dt, buffer=s[_S_OBS:_S_BLEND])
        self._noise = _NoiseMeter(self.dt, buffer=s[_S_METER:_S_OBS])
        obs = self.observer
        self._params[8:18] = (
            self._velocity.alpha, 1.0 / self.dt, self._noise._b, self._noise._clip2,
            *((obs._l1, obs._l2, obs._l3) if obs is not None else (0.0, 0.0, 0.0)),
            self._error.alpha, self._derivative.alpha, 1.0 / self.dt)
        self._ticks = 0

    @property
    def axes(self) -> tuple[float, float]:
        """Per-axis factors (x, y) of ki and kd (≥ 0)."""
        return float(self._params[21]), float(self._params[22])

    @axes.setter
    def axes(self, axes: tuple[float, float]) -> None:
        x, y = (real(v, "damping ZMP regulator axes", InvalidGain, minimum=0.0) for v in axes)
        self._params[21:23] = x, y

    @property
    def noise_band(self) -> tuple[float, float]:
        """Encoder-CoM noise std [m] over which the blend to the observer happens."""
        return float(self._params[5]), float(self._params[6])

    @noise_band.setter
    def noise_band(self, band: tuple[float, float]) -> None:
        lo, hi = (real(v, "damping ZMP regulator noise_band [m]", InvalidGain, minimum=0.0) for v in band)
        if not hi > lo:
            raise InvalidGain(f"noise_band must be (low, high) with high > low [m], got {band}")
        self._params[5:7] = lo, hi

    @property
    def noise_weight(self) -> float:
        """Encoder-noise weight of the last tick ∈ [0, 1] (0: derivative, 1: observer)."""
        return float(self._state[_S_W])

    def reset(self) -> None:
        self._velocity.reset()
        self._noise.reset()
        self._error.reset()
        self._derivative.reset()
        self._state[_S_W] = 0.0
        self._state[_S_GATE:_S_SIZE] = 0.0
        if self.observer is not None:
            self.observer.reset()
        self.integral[:] = 0.0
        self.output[:] = 0.0
        self._ticks = 0

    def update(self, zmp: ZmpMeasurement | None, com: np.ndarray, dt: float) -> np.ndarray:
        valid = zmp is not None and zmp.valid
        if self._ticks >= 2 and kernels.ENABLED and type(com) is np.ndarray:
            # the same arithmetic in one compiled call (performance only)
            obs = self.observer
            kernels.damping_update(com, zmp.error if valid else _ZERO2,
                                   valid, dt, obs is not None, obs is not None and obs.zmp_model,
                                   self._params, self._state)
            return self.output
        self._ticks += 1  # every filter is initialised after two samples
        error = zmp.error if valid else _ZERO2
        velocity = self._velocity.update(com[:2])
        kv, ki, kd = self.kv, self.ki, self.kd
        if self.observer is not None:
            w = self._noise_weight(com)
            observed = self.observer.update(com, error if valid else None, dt)
            if w > 0.0:
                np.multiply(1.0 - w, velocity, out=self._blend)
                self._blend += w * observed
                velocity = self._blend
                kv = (1.0 - w) * kv + w * self.kv_noisy
                ki = (1.0 - w) * ki + w * self.ki_noisy
                kd = (1.0 - w) * kd + w * self.kd_noisy
        axes = self._params[21:23]
        if self._params[26]:
            self._gated_integral(error, valid, dt, ki)
        else:
            decay = self.integral * (dt / self.tau)
            self.integral -= decay
            if valid:
                self.integral += (ki * dt) * (axes * error)
            np.clip(self.integral, -self.ell_max, self.ell_max, out=self.integral)
        np.multiply(-kv, velocity, out=self.output)
        self.output += self.integral
        if self._params[20]:  # the ZMP-rate filters run only while kd or kd_noisy is set
            rate = self._derivative.update(self._error.update(error))
            self.output += (kd * axes) * rate
        return self.output

    def _gated_integral(self, error: np.ndarray, valid: bool, dt: float, ki: float) -> None:
        """The integral behind the sustained-push gate (state: beyond the level last tick,
        hold time left; per axis), in the compiled kernel's scalar order."""
        p, g, ell = self._params, self._state[_S_GATE:_S_SIZE], self.integral
        for i in range(2):
            beyond = valid and abs(float(error[i])) > p[23]
            if g[i] != 0.0 and not beyond:
                g[2 + i] = p[24]
            else:
                g[2 + i] = max(g[2 + i] - dt, 0.0)
            g[i] = 1.0 if beyond else 0.0
            v = float(ell[i])
            if beyond and g[2 + i] <= 0.0:
                v -= v * (dt / p[2])
                v += (ki * dt) * (p[21 + i] * float(error[i]))
            else:
                v -= v * (dt / p[25])
            ell[i] = min(max(v, -p[3]), p[3])

    def _noise_weight(self, com: np.ndarray) -> float:
        lo, hi = self.noise_band
        sigma = self._noise.update(com[:2])
        w = min(max((sigma - lo) / (hi - lo), 0.0), 1.0)
        self._state[_S_W] = w
        return w


class _NoiseMeter:
    """Running estimate of the white-noise std [m] of a 2-D signal sampled at 1/dt.

    For white noise of std σ the second difference ``x_k − 2 x_{k−1} + x_{k−2}`` has variance
    ``6σ²``; a real CoM motion adds ``ẍ dt²`` (≈ 1e-6 m for 1 m/s² at 1 kHz), far below the
    encoder noise this is meant to detect. Averaged over ``tau`` [s], both axes pooled; each
    squared sample is clipped at ``clip²`` so that a single jump (a step of the target on a
    kinematic loop, an impact) does not read as noise. buffer: optional float64 array of 5
    elements for the state (the last two samples, the variance).
    """

    def __init__(self, dt: float, tau: float = 0.2, clip: float = 6e-5,
                 buffer: np.ndarray | None = None):
        self._b = -np.expm1(-dt / tau)
        self._clip2 = clip * clip
        if buffer is None:
            buffer = np.zeros(5)
        self._prev = buffer[0:4].reshape(2, 2)
        self._var = buffer[4:5]
        self._count = 0

    def reset(self) -> None:
        self._count = 0
        self._var[0] = 0.0

    def update(self, x: np.ndarray) -> float:
        if self._count >= 2:
            d2 = x - 2.0 * self._prev[0] + self._prev[1]
            sq = min(0.5 * float(d2[0] * d2[0] + d2[1] * d2[1]), self._clip2)  # a jump: not noise
            self._var[0] += self._b * (sq / 6.0 - self._var[0])
        else:
            self._count += 1
        self._prev[1] = self._prev[0]
        self._prev[0] = x
        return float(np.sqrt(self._var[0]))


def make_regulator(mode: str, dt: float = 0.001, **gains: float) -> ZmpRegulator | None:
    """A regulator by name: ``"off"`` (None), ``"paper"`` (PaperPD), ``"damping"``."""
    if mode == "off":
        return None
    kinds = {"paper": PaperPD, "damping": VelocityDampingIntegral}
    if mode in kinds:
        kind = kinds[mode]
        names = [p for p in inspect.signature(kind).parameters if p != "dt"]
        unknown = sorted(set(gains) - set(names))
        if unknown:
            raise InvalidGain(f"unknown gain(s) {', '.join(unknown)} for the {mode!r} ZMP "
                              f"regulator; its gains: {', '.join(names)}")
        return kind(dt=dt, **gains)
    raise InvalidGain(f"unknown ZMP regulator {mode!r}; choose one of {', '.join(REGULATORS)}")
