"""ZMP regulators: what is injected into the CoM task on x and y from the foot sensors.

Three designs, chosen by name (``make_regulator``):

- ``"off"``: no regulation (``None``).
- ``"paper"``: the paper's PD, ``inj = Kp ε_ZMP + Kd dε_ZMP/dt``, the error low-passed and
  its derivative filtered (a 1 kHz force signal cannot be differentiated raw).
- ``"damping"`` (default): CoM-velocity damping plus a clamped leaky ZMP integral,
  ``inj = −Kv LP(ċ) + ℓ``, ``ℓ' = Ki ε_ZMP − ℓ/τ``, ``|ℓ| ≤ ℓ_max`` per axis, with ``ċ`` the
  CoM velocity relative to the reference foot from the encoders (method page, last section).
  The gain is the damping; the integral, which removed the slow creep from servo sag before
  the sag was compensated, is off by default (Ki = 0). Under encoder noise the velocity comes
  from a tracking observer instead (``VelocityDampingIntegral``).

``ε_ZMP = desired − measured`` (the sole centre is desired). All injections are in metres, in
the reference sole frame.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from wbc import kernels
from wbc.exceptions import InvalidGain
from wbc.sensing.filters import FilteredDerivative, LowPass
from wbc.sensing.zmp import ZmpMeasurement

REGULATORS = ("off", "paper", "damping")
_ZERO2 = np.zeros(2)
_ZERO2.flags.writeable = False  # read-only, like ZmpMeasurement.error


def _finite(value: float, what: str, minimum: float | None = None, strict: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidGain(f"{what} must be a number, got {value!r}") from None
    if not np.isfinite(x):
        raise InvalidGain(f"{what} must be finite, got {x}")
    if minimum is not None and (x < minimum or (strict and x == minimum)):
        raise InvalidGain(f"{what} must be {'>' if strict else '>='} {minimum}, got {x}")
    return x


class ZmpRegulator(ABC):
    """Turns a ZMP measurement (and the CoM) into a CoM-reference offset on x, y [m]."""

    def __init__(self, dt: float):
        self.dt = _finite(dt, "regulator dt [s]", 0.0, strict=True)
        self.output = np.zeros(2)

    @abstractmethod
    def reset(self) -> None:
        """Forget the filters' and integrators' state."""

    @abstractmethod
    def update(self, zmp: ZmpMeasurement | None, com: np.ndarray, dt: float) -> np.ndarray:
        """The injection (2,) [m] for this tick; ``zmp=None`` or invalid: no ZMP feedback."""


class PaperPD(ZmpRegulator):
    """The paper's PD on the weighted ZMP error (its eq. 13), with filtering.

    kp [1], kd [s]: any sign (the sign that pulls the ZMP back is a finding of the simulation,
    see the README); ``error_cutoff_hz`` low-passes ε_ZMP, ``derivative_cutoff_hz`` its
    derivative.
    """

    def __init__(
        self,
        kp: float = -0.3,
        kd: float = 0.05,
        error_cutoff_hz: float = 1.0,
        derivative_cutoff_hz: float = 5.0,
        dt: float = 0.001,
    ):
        super().__init__(dt)
        self.kp = _finite(kp, "paper ZMP regulator kp")
        self.kd = _finite(kd, "paper ZMP regulator kd")
        self._error = LowPass(error_cutoff_hz, self.dt, 2)
        self._derivative = FilteredDerivative(derivative_cutoff_hz, self.dt, 2)

    def reset(self) -> None:
        self._error.reset()
        self._derivative.reset()
        self.output[:] = 0.0

    def update(self, zmp: ZmpMeasurement | None, com: np.ndarray, dt: float) -> np.ndarray:
        error = zmp.error if zmp is not None and zmp.valid else np.zeros(2)
        filtered = self._error.update(error)
        derivative = self._derivative.update(filtered)
        np.multiply(self.kp, filtered, out=self.output)
        self.output += self.kd * derivative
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
    """

    def __init__(self, cutoff_hz: float = 2.0, dt: float = 0.001, zmp_model: bool = False):
        self.zmp_model = bool(zmp_model)
        self.cutoff_hz = _finite(cutoff_hz, "observer cutoff [Hz]", 0.0, strict=True)
        self.dt = _finite(dt, "observer dt [s]", 0.0, strict=True)
        lam = 2.0 * np.pi * self.cutoff_hz
        self._l1, self._l2, self._l3 = 3.0 * lam, 3.0 * lam**2, lam**3
        self.position = np.zeros(2)
        self.velocity = np.zeros(2)
        self.bias = np.zeros(2)
        self._started = False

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


class VelocityDampingIntegral(ZmpRegulator):
    """CoM-velocity damping plus a clamped leaky integral of the ZMP error.

    kv [s] ≥ 0: damping; ki [1/s] ≥ 0 and tau [s] > 0: leaky integral (off by default: with
    the sag compensation and the CoM target on the support centre there is no creep left to
    remove, and a lean that winds up during a short push makes the ZMP swing back past the
    centre; docs/experiments.md); ell_max [m] ≥ 0: its clamp per axis; velocity_cutoff_hz:
    low-pass of the encoder CoM velocity before differencing (20 Hz: at 5 Hz the phase lag
    already costs a third of the benefit).

    Encoder noise: differentiating the encoder CoM at 20 Hz turns 0.5 mrad of encoder noise into
    ≈ 15 mm of injection noise. The regulator estimates that noise online (``_NoiseMeter``)
    and, as it rises through ``noise_band`` [m] (std of the encoder CoM), blends the velocity
    over to ``ComVelocityObserver(observer_hz)`` and the gain down to ``kv_noisy``; without
    noise it is exactly the filtered-derivative damping. ``observer_hz=None`` disables that.
    """

    def __init__(
        self,
        kv: float = 0.8,
        ki: float = 0.0,
        tau: float = 5.0,
        ell_max: float = 0.01,
        velocity_cutoff_hz: float = 20.0,
        observer_hz: float | None = 2.0,
        kv_noisy: float = 0.4,
        noise_band: tuple[float, float] = (2e-5, 6e-5),
        dt: float = 0.001,
    ):
        super().__init__(dt)
        self.observer = None if observer_hz is None else ComVelocityObserver(observer_hz, self.dt)
        self.kv_noisy = _finite(kv_noisy, "damping ZMP regulator kv_noisy [s]", 0.0)
        lo, hi = (_finite(v, "damping ZMP regulator noise_band [m]", 0.0) for v in noise_band)
        if not hi > lo:
            raise InvalidGain(f"noise_band must be (low, high) with high > low [m], got {noise_band}")
        self.noise_band = (lo, hi)
        self._noise = _NoiseMeter(self.dt)
        #: encoder-noise weight of the last tick ∈ [0, 1] (0: derivative, 1: observer)
        self.noise_weight = 0.0
        self._blend = np.zeros(2)
        self.kv = _finite(kv, "damping ZMP regulator kv [s]", 0.0)
        self.ki = _finite(ki, "damping ZMP regulator ki [1/s]", 0.0)
        self.tau = _finite(tau, "damping ZMP regulator tau [s]", 0.0, strict=True)
        self.ell_max = _finite(ell_max, "damping ZMP regulator ell_max [m]", 0.0)
        self._velocity = FilteredDerivative(velocity_cutoff_hz, self.dt, 2)
        self.integral = np.zeros(2)

    def reset(self) -> None:
        self._velocity.reset()
        self._noise.reset()
        self.noise_weight = 0.0
        if self.observer is not None:
            self.observer.reset()
        self.integral[:] = 0.0
        self.output[:] = 0.0

    def update(self, zmp: ZmpMeasurement | None, com: np.ndarray, dt: float) -> np.ndarray:
        velocity = self._velocity.update(com[:2])
        kv = self.kv
        if self.observer is not None:
            w = self._noise_weight(com)
            observed = self.observer.update(
                com, zmp.error if zmp is not None and zmp.valid else None, dt)
            if w > 0.0:
                np.multiply(1.0 - w, velocity, out=self._blend)
                self._blend += w * observed
                velocity = self._blend
                kv = (1.0 - w) * self.kv + w * self.kv_noisy
        if kernels.ENABLED:  # the same arithmetic in one compiled call (performance only)
            valid = zmp is not None and zmp.valid
            kernels.damping_integral(velocity, self.integral, zmp.error if valid else _ZERO2,
                                     valid, dt, self.tau, self.ki, kv, self.ell_max,
                                     self.output)
            return self.output
        decay = self.integral * (dt / self.tau)
        self.integral -= decay
        if zmp is not None and zmp.valid:
            self.integral += (self.ki * dt) * zmp.error
        np.clip(self.integral, -self.ell_max, self.ell_max, out=self.integral)
        np.multiply(-kv, velocity, out=self.output)
        self.output += self.integral
        return self.output


    def _noise_weight(self, com: np.ndarray) -> float:
        lo, hi = self.noise_band
        sigma = self._noise.update(com[:2])
        self.noise_weight = min(max((sigma - lo) / (hi - lo), 0.0), 1.0)
        return self.noise_weight


class _NoiseMeter:
    """Running estimate of the white-noise std [m] of a 2-D signal sampled at 1/dt.

    For white noise of std σ the second difference ``x_k − 2 x_{k−1} + x_{k−2}`` has variance
    ``6σ²``; a real CoM motion adds ``ẍ dt²`` (≈ 1e-6 m for 1 m/s² at 1 kHz), far below the
    encoder noise this is meant to detect. Averaged over ``tau`` [s], both axes pooled; each
    squared sample is clipped at ``clip²`` so that a single jump (a step of the target on a
    kinematic loop, an impact) does not read as noise.
    """

    def __init__(self, dt: float, tau: float = 0.2, clip: float = 3e-4):
        self._b = -np.expm1(-dt / tau)
        self._clip2 = clip * clip
        self._prev = np.zeros((2, 2))
        self._count = 0
        self._var = 0.0

    def reset(self) -> None:
        self._count = 0
        self._var = 0.0

    def update(self, x: np.ndarray) -> float:
        if self._count >= 2:
            d2 = x - 2.0 * self._prev[0] + self._prev[1]
            sq = min(0.5 * float(d2 @ d2), self._clip2)  # one jump is not noise
            self._var += self._b * (sq / 6.0 - self._var)
        else:
            self._count += 1
        self._prev[1] = self._prev[0]
        self._prev[0] = x
        return float(np.sqrt(self._var))


def make_regulator(mode: str, dt: float = 0.001, **gains: float) -> ZmpRegulator | None:
    """A regulator by name: ``"off"`` (None), ``"paper"`` (PaperPD), ``"damping"``."""
    if mode == "off":
        return None
    if mode == "paper":
        return PaperPD(dt=dt, **gains)
    if mode == "damping":
        return VelocityDampingIntegral(dt=dt, **gains)
    raise InvalidGain(f"unknown ZMP regulator {mode!r}; choose one of {', '.join(REGULATORS)}")
