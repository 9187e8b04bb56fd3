"""ZMP regulators: what is injected into the CoM task on x and y from the foot sensors.

Three designs, chosen by name (``make_regulator``):

- ``"off"``: no regulation (``None``).
- ``"paper"``: the paper's PD, ``inj = Kp ε_ZMP + Kd dε_ZMP/dt``, the error low-passed and
  its derivative filtered (a 1 kHz force signal cannot be differentiated raw).
- ``"damping"`` (default): CoM-velocity damping plus a clamped leaky ZMP integral,
  ``inj = −Kv LP(ċ) + ℓ``, ``ℓ' = Ki ε_ZMP − ℓ/τ``, ``|ℓ| ≤ ℓ_max`` per axis, with ``ċ`` the
  CoM velocity relative to the reference foot from the encoders. Most of the gain is the
  damping; the integral removes the slow creep from servo sag, and its clamp stops it winding
  up while the ZMP sits on an edge (method page, last section).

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

    @property
    def position(self) -> np.ndarray:
        """The part of the last output that is a CoM displacement target (x, y) [m], as
        opposed to velocity feedback; the CoM task's integral action tracks it."""
        return self.output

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
        kd: float = 0.0,
        error_cutoff_hz: float = 1.0,
        derivative_cutoff_hz: float = 10.0,
        dt: float = 0.001,
    ):
        super().__init__(dt)
        self.kp = _finite(kp, "paper ZMP regulator kp")
        self.kd = _finite(kd, "paper ZMP regulator kd")
        self._error = LowPass(error_cutoff_hz, self.dt, 2)
        self._derivative = FilteredDerivative(derivative_cutoff_hz, self.dt, 2)

    @property
    def position(self) -> np.ndarray:
        """``kp LP(ε_ZMP)`` (the derivative term is left out)."""
        return self.kp * self._error.value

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


class VelocityDampingIntegral(ZmpRegulator):
    """CoM-velocity damping plus a clamped leaky integral of the ZMP error.

    kv [s] ≥ 0: damping; ki [1/s] ≥ 0 and tau [s] > 0: leaky integral; ell_max [m] ≥ 0: its
    clamp per axis; velocity_cutoff_hz: low-pass of the encoder CoM velocity (20 Hz: at 5 Hz
    the phase lag already costs a third of the benefit).
    """

    def __init__(
        self,
        kv: float = 0.8,
        ki: float = 5.0,
        tau: float = 5.0,
        ell_max: float = 0.01,
        velocity_cutoff_hz: float = 20.0,
        kd: float = 0.0,
        derivative_cutoff_hz: float = 5.0,
        dt: float = 0.001,
    ):
        super().__init__(dt)
        self.kd = _finite(kd, "damping ZMP regulator kd [s]")
        self._zmp_rate = FilteredDerivative(derivative_cutoff_hz, self.dt, 2)
        self.kv = _finite(kv, "damping ZMP regulator kv [s]", 0.0)
        self.ki = _finite(ki, "damping ZMP regulator ki [1/s]", 0.0)
        self.tau = _finite(tau, "damping ZMP regulator tau [s]", 0.0, strict=True)
        self.ell_max = _finite(ell_max, "damping ZMP regulator ell_max [m]", 0.0)
        self._velocity = FilteredDerivative(velocity_cutoff_hz, self.dt, 2)
        self.integral = np.zeros(2)

    @property
    def position(self) -> np.ndarray:
        """The leaky integral ``ℓ`` (the damping term is left out)."""
        return self.integral

    def reset(self) -> None:
        self._velocity.reset()
        self._zmp_rate.reset()
        self.integral[:] = 0.0
        self.output[:] = 0.0

    def update(self, zmp: ZmpMeasurement | None, com: np.ndarray, dt: float) -> np.ndarray:
        velocity = self._velocity.update(com[:2])
        if kernels.ENABLED:  # the same arithmetic in one compiled call (performance only)
            valid = zmp is not None and zmp.valid
            kernels.damping_integral(velocity, self.integral, zmp.error if valid else _ZERO2,
                                     valid, dt, self.tau, self.ki, self.kv, self.ell_max,
                                     self.output)
            if self.kd != 0.0:
                self._add_zmp_rate(zmp)
            return self.output
        decay = self.integral * (dt / self.tau)
        self.integral -= decay
        if zmp is not None and zmp.valid:
            self.integral += (self.ki * dt) * zmp.error
        np.clip(self.integral, -self.ell_max, self.ell_max, out=self.integral)
        np.multiply(-self.kv, velocity, out=self.output)
        self.output += self.integral
        if self.kd != 0.0:
            self._add_zmp_rate(zmp)
        return self.output

    def _add_zmp_rate(self, zmp: ZmpMeasurement | None) -> None:
        """``+ kd · d/dt LP(ε_ZMP)`` (no feedback: the error is taken as 0)."""
        error = zmp.error if zmp is not None and zmp.valid else _ZERO2
        self.output += self.kd * self._zmp_rate.update(error)


def make_regulator(mode: str, dt: float = 0.001, **gains: float) -> ZmpRegulator | None:
    """A regulator by name: ``"off"`` (None), ``"paper"`` (PaperPD), ``"damping"``."""
    if mode == "off":
        return None
    if mode == "paper":
        return PaperPD(dt=dt, **gains)
    if mode == "damping":
        return VelocityDampingIntegral(dt=dt, **gains)
    raise InvalidGain(f"unknown ZMP regulator {mode!r}; choose one of {', '.join(REGULATORS)}")
