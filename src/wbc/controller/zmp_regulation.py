"""ZMP regulators: what is injected into the CoM task on x and y from the foot sensors.

Three modes, chosen by name (``make_regulator``) or passed as objects:

- ``"off"``: no regulation (``None``).
- ``"paper"``: the paper's PD, ``inj = Kp ε_ZMP + Kd dε_ZMP/dt``, the error low-passed and
  its derivative filtered (a 1 kHz force signal cannot be differentiated raw).
- ``"damping"`` (default): `DelayRobustDamping`, CoM-velocity damping per axis with gains
  designed on the identified servo-sway loop for a delay margin (docs/balance.md).

``ε_ZMP = desired − measured`` (the sole centre is desired). All injections are in metres, in
the reference sole frame. Each regulator states ``delay_margin`` [ticks]: how much command
delay beyond the plant's nominal one it is designed to stand (the safety supervisor fades it
out only beyond that).
"""

from __future__ import annotations

import inspect

import numpy as np

from wbc import kernels
from wbc.controller import compiled as controller_kernels
from wbc.exceptions import InvalidGain
from wbc.sensing.filters import FilteredDerivative, LowPass, lowpass_alpha
from wbc.sensing.zmp import ZmpMeasurement
from wbc.tasks.regulator import ZmpRegulator
from wbc.validation import real

REGULATORS = ("off", "paper", "damping")
_ZERO2 = np.zeros(2)
_ZERO2.flags.writeable = False  # read-only, like ZmpMeasurement.error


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


class PaperPD(ZmpRegulator):
    """The paper's PD on the weighted ZMP error (its eq. 13), with filtering.

    kp [1], kd [s]: any sign (the sign that pulls the ZMP back is a finding of the simulation,
    see the README); ``error_cutoff_hz`` low-passes ε_ZMP, ``derivative_cutoff_hz`` its
    derivative. The filters' state lives in one array so that, once they are initialised,
    ``update`` is one compiled call (``controller_kernels.paper_pd_update``); the NumPy path is the
    reference. ``jit``: that compiled update (None: when numba is available), chosen here once
    (setting ``jit`` later sets its filter's too).
    """

    _what = "paper ZMP regulator"
    #: [ticks] the default gains' loop, identified on HOAP-3 (docs/balance.md): ≈ 104 ticks of
    #: extra delay on x before it rocks, no gain crossover on y
    delay_margin = 100
    kp = _Gain(0, "kp")
    kd = _Gain(1, "kd")

    def __init__(
        self,
        kp: float = -0.3,
        kd: float = 0.05,
        error_cutoff_hz: float = 1.0,
        derivative_cutoff_hz: float = 5.0,
        dt: float = 0.001,
        *,
        jit: bool | None = None,
    ):
        super().__init__(dt)
        self._params = np.zeros(5)
        self._state = np.zeros(14)  # output | error low-pass (2 × 2) | derivative (4 × 2)
        self.output = self._state[0:2]
        self.kp = kp
        self.kd = kd
        self._error = LowPass(error_cutoff_hz, self.dt, 2, buffer=self._state[2:6])
        self._derivative = FilteredDerivative(derivative_cutoff_hz, self.dt, 2,
                                              buffer=self._state[6:14], jit=jit)
        self._params[2:] = self._error.alpha, self._derivative.alpha, 1.0 / self.dt
        self.jit = jit
        self._ready = False

    @property
    def jit(self) -> bool:
        """True: the compiled update (and filter); False: the NumPy path."""
        return self._jit

    @jit.setter
    def jit(self, value: bool | None) -> None:
        self._jit = kernels.resolve(value)
        self._derivative.jit = self._jit

    def reset(self) -> None:
        self._error.reset()
        self._derivative.reset()
        self.output[:] = 0.0
        self._ready = False

    def reframe(self, R2: np.ndarray, offset: np.ndarray) -> None:
        """The output and every filter state are (x, y) pairs of the ZMP error: each rotated."""
        pairs = self._state.reshape(-1, 2)
        pairs[:] = pairs @ R2.T

    def update(self, zmp: ZmpMeasurement | None, com: np.ndarray, dt: float) -> np.ndarray:
        valid = zmp is not None and zmp.valid
        if self._ready and self._jit:  # the same arithmetic in one compiled call
            controller_kernels.paper_pd_update(zmp.error if valid else _ZERO2, self._params, self._state)
            return self.output
        filtered = self._error.update(zmp.error if valid else _ZERO2)
        derivative = self._derivative.update(filtered)
        np.multiply(self.kp, filtered, out=self.output)
        self.output += self.kd * derivative
        self._ready = True  # both filters are initialised after one sample
        return self.output


DESIGN_DELAY_MARGIN = 6
"""Ticks of command delay beyond the plant's nominal one that `DelayRobustDamping`'s default
gains are designed to stand (docs/balance.md)."""

#: ``DelayRobustDamping._state``: named slices of one array (what the compiled update takes)
_OUT, _ELL, _LP, _VEL, _SIZE = slice(0, 2), slice(2, 4), slice(4, 6), slice(6, 8), 8
#: ``DelayRobustDamping._params``: kv (2), α (2), ki (2), ℓ_max (2), dt/τ, 1/dt
_KV, _ALPHA, _KI, _ELL_MAX, _DECAY, _INV_DT, _NPARAMS = (
    slice(0, 2), slice(2, 4), slice(4, 6), slice(6, 8), 8, 9, 10)


def _pair(value: float | tuple[float, float], what: str, strict: bool = False) -> np.ndarray:
    """A per-axis (x, y) gain from a number or a pair, each finite and ≥ 0 (> 0 if strict)."""
    values = (value, value) if np.ndim(value) == 0 else value
    try:
        ok = len(values) == 2
    except TypeError:
        ok = False
    if not ok:
        raise InvalidGain(f"{what} must be a number or an (x, y) pair, got {value!r}")
    return np.array([real(v, what, InvalidGain, minimum=0.0, strict=strict) for v in values])


class DelayRobustDamping(ZmpRegulator):
    """CoM-velocity damping per axis, ``inj = −kv LP(ċ) + ℓ``, designed for a command delay.

    ``ċ``: the velocity of the encoder CoM relative to the planned motion (``com`` =
    CoM − ∫ v_d dt: a planned motion is not damped), low-passed at ``velocity_cutoff_hz`` before
    differencing; ``ℓ``: an optional leaky integral of the ZMP
    error, ``ℓ' = ki ε_ZMP − ℓ/τ``, clamped to ±ell_max (off by default: the ZMP responds to a
    CoM move non-minimum-phase, and every ki that keeps the delay margin lowers the largest
    sustained push, docs/balance.md). kv [s], velocity_cutoff_hz [Hz], ki [1/s], ell_max [m]
    take a number or an (x, y) pair.

    The default gains are the design of docs/balance.md (``experiments/regulator_design.py``):
    the loop from the CoM-reference offset through the servos to the encoder CoM, identified
    on the simulated HOAP-3's dynamics at its nominal 2-tick command delay, is a lightly
    damped 1.3 Hz sway on x and a stiff ≈ 5 Hz response on y that keeps gain up to its 28 Hz
    leg-contact mode. Admissible gains keep ``DESIGN_DELAY_MARGIN`` ticks of delay margin
    beyond the nominal delay, a sensitivity peak ≤ 2 and an injection of at most 0.2 mm from
    the encoder quantisation; on x, kv and the cut-off settle the ZMP fastest after a 1 N·s
    push with a swing back past the centre of at most 8 mm (so that each foot's ZMP, offset
    ≈ 3.4 mm inward at the stance, comes back into the 1 cm band too); on y the same cut-off
    takes the largest admissible kv. Result: kv (0.4, 0.2) s at 8 Hz, extra delay margins 11
    and 6.5 ticks. The previous gains (kv = 0.8 s on both
    axes, 20 Hz) crossed over at 80 Hz on y, unstable at 2 ticks: with 1 tick of delay they
    rocked at 28 Hz, as the identified loop predicts.
    ``delay_margin`` [ticks]: what the safety supervisor reads (it fades the regulator out
    only beyond the nominal delay plus this). ``jit``: the update in one compiled call
    (``controller_kernels.delay_robust_damping_update``; None: when numba is available), chosen here once.
    """

    delay_margin = DESIGN_DELAY_MARGIN

    def __init__(
        self,
        kv: float | tuple[float, float] = (0.4, 0.2),
        velocity_cutoff_hz: float | tuple[float, float] = 8.0,
        ki: float | tuple[float, float] = (0.0, 0.0),
        tau: float = 5.0,
        ell_max: float | tuple[float, float] = 0.015,
        dt: float = 0.001,
        *,
        jit: bool | None = None,
    ):
        super().__init__(dt)
        self._params = np.zeros(_NPARAMS)
        self._state = np.zeros(_SIZE)
        self.output = self._state[_OUT]
        self.integral = self._state[_ELL]
        self._params[_KV] = _pair(kv, "damping regulator kv [s]")
        cutoff = _pair(velocity_cutoff_hz, "damping regulator velocity_cutoff_hz", strict=True)
        self._params[_ALPHA] = [lowpass_alpha(f, self.dt) for f in cutoff]
        self._params[_KI] = _pair(ki, "damping regulator ki [1/s]")
        tau = real(tau, "damping regulator tau [s]", InvalidGain, minimum=0.0, strict=True)
        self._params[_DECAY] = self.dt / tau
        self._params[_ELL_MAX] = _pair(ell_max, "damping regulator ell_max [m]")
        self._params[_INV_DT] = 1.0 / self.dt
        self.kv, self.velocity_cutoff_hz = tuple(self._params[_KV]), tuple(cutoff)
        self.ki, self.tau, self.ell_max = tuple(self._params[_KI]), tau, tuple(self._params[_ELL_MAX])
        self.jit = kernels.resolve(jit)
        self._started = False

    def reset(self) -> None:
        self._state[:] = 0.0
        self._started = False

    def reframe(self, R2: np.ndarray, offset: np.ndarray) -> None:
        """The output, the integral, the filtered CoM error and its rate are (x, y) vectors:
        each rotated; the filtered CoM error moves by ``offset`` as its input does."""
        pairs = self._state.reshape(-1, 2)
        pairs[:] = pairs @ R2.T
        self._state[_LP] += offset

    def update(self, zmp: ZmpMeasurement | None, com: np.ndarray, dt: float) -> np.ndarray:
        valid = zmp is not None and zmp.valid
        error = zmp.error if valid else _ZERO2
        s, p = self._state, self._params
        if not self._started:  # the first sample only initialises the velocity filter
            s[_LP] = com[:2]
            self._started = True
        if self.jit:
            controller_kernels.delay_robust_damping_update(com, error, valid, dt, p, s)
            return self.output
        lp, vel, ell = s[_LP], s[_VEL], s[_ELL]
        previous = lp.copy()
        lp[:] = previous + p[_ALPHA] * (com[:2] - previous)
        vel[:] = (lp - previous) * p[_INV_DT]
        ell -= ell * p[_DECAY]
        if valid:
            ell += p[_KI] * error * dt
        np.clip(ell, -p[_ELL_MAX], p[_ELL_MAX], out=ell)
        np.multiply(-p[_KV], vel, out=self.output)
        self.output += ell
        return self.output


def make_regulator(mode: str | ZmpRegulator, dt: float = 0.001, *, jit: bool | None = None,
                   **gains: float) -> ZmpRegulator | None:
    """A regulator by name: ``"off"`` (None), ``"paper"`` (PaperPD), ``"damping"``
    (DelayRobustDamping), with ``gains`` for its constructor and ``jit`` for its backend; or
    a regulator object as it is."""
    if isinstance(mode, ZmpRegulator):
        if gains:
            raise InvalidGain("gains are for a regulator chosen by name; this one is an object "
                              f"({type(mode).__name__}): set them when building it")
        return mode
    if mode == "off":
        return None
    kinds = {"paper": PaperPD, "damping": DelayRobustDamping}
    if mode in kinds:
        kind = kinds[mode]
        names = [p for p in inspect.signature(kind).parameters if p not in ("dt", "jit")]
        unknown = sorted(set(gains) - set(names))
        if unknown:
            raise InvalidGain(f"unknown gain(s) {', '.join(unknown)} for the {mode!r} ZMP "
                              f"regulator; its gains: {', '.join(names)}")
        return kind(dt=dt, jit=jit, **gains)
    raise InvalidGain(f"unknown ZMP regulator {mode!r}; choose one of {', '.join(REGULATORS)}")
