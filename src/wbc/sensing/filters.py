"""Allocation-free discrete filters for 1 kHz sensor signals.

`LowPass` is a first-order low-pass discretised exactly (zero-order hold on the input):
``y_k = y_{k-1} + α (x_k − y_{k-1})`` with ``α = 1 − exp(−2π f_c dt)``. `FilteredDerivative`
differentiates a signal after low-passing it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from wbc import kernels
from wbc.exceptions import InvalidGain, SensorError
from wbc.sensing import compiled as sensing_kernels
from wbc.validation import real

__all__ = ["FilteredDerivative", "LowPass", "lowpass_alpha"]


def _shape(shape: int | tuple[int, ...]) -> tuple[int, ...]:
    """Normalise a shape argument (an int or a tuple of non-negative ints)."""
    dims = (shape,) if isinstance(shape, int | np.integer) else tuple(shape)
    if not all(isinstance(d, int | np.integer) and d >= 0 for d in dims):
        raise SensorError(f"shape must be a tuple of non-negative ints, got {shape!r}")
    return tuple(int(d) for d in dims)


def _views(buffer: np.ndarray | None, shape: tuple[int, ...], count: int) -> list[np.ndarray]:
    """``count`` zeroed arrays of ``shape``: new ones, or consecutive views into ``buffer``."""
    n = math.prod(shape)
    if buffer is None:
        return [np.zeros(shape) for _ in range(count)]
    if (not isinstance(buffer, np.ndarray) or buffer.dtype != np.float64 or buffer.ndim != 1
            or buffer.size < count * n or not buffer.flags.c_contiguous):
        raise SensorError(f"filter buffer must be a contiguous float64 1-D array of at least "
                          f"{count * n} elements")
    views = [buffer[i * n:(i + 1) * n].reshape(shape) for i in range(count)]
    for v in views:
        v.fill(0.0)
    return views


def lowpass_alpha(cutoff_hz: float, dt: float) -> float:
    """Smoothing factor α = 1 − exp(−2π f_c dt) of the exact first-order discretisation.

    cutoff_hz: cut-off frequency [Hz] (> 0); dt: sample period [s] (> 0). Raises `InvalidGain`.
    """
    f = real(cutoff_hz, "cutoff_hz", InvalidGain, minimum=0.0, strict=True, unit="Hz")
    h = real(dt, "dt", InvalidGain, minimum=0.0, strict=True, unit="s")
    return -math.expm1(-2.0 * math.pi * f * h)


class LowPass:
    """First-order low-pass filter of a fixed-shape signal.

    cutoff_hz: cut-off (−3 dB) frequency [Hz]; dt: sample period [s]; shape: signal shape
    (``()`` for a scalar). The first `update` after construction or `reset()` sets the state to
    its input (no start transient). `update` returns the internal buffer, updated in place:
    copy it to keep a value. Inputs must be finite (a NaN would stay in the state).
    buffer: optional float64 1-D array of ``2·size`` elements that holds the state (output,
    scratch) instead of private arrays, for callers that pass it to a compiled kernel.
    """

    __slots__ = ("_alpha", "_initialised", "_shape", "_tmp", "_y", "cutoff_hz", "dt")

    def __init__(self, cutoff_hz: float, dt: float, shape: int | tuple[int, ...] = (),
                 buffer: np.ndarray | None = None) -> None:
        self._alpha = lowpass_alpha(cutoff_hz, dt)
        self.cutoff_hz = float(cutoff_hz)
        self.dt = float(dt)
        self._shape = _shape(shape)
        self._y, self._tmp = _views(buffer, self._shape, 2)
        self._initialised = False

    @property
    def alpha(self) -> float:
        """Smoothing factor α ∈ (0, 1) per sample."""
        return self._alpha

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the filtered signal."""
        return self._shape

    @property
    def value(self) -> np.ndarray:
        """Current filter output (the internal buffer; zeros before the first update)."""
        return self._y

    @property
    def initialised(self) -> bool:
        """True once the state holds a sample (after an update or `reset(value)`)."""
        return self._initialised

    def _check(self, x: ArrayLike) -> None:
        if np.shape(x) != self._shape:
            raise SensorError(f"LowPass input: expected shape {self._shape}, got {np.shape(x)}")

    def reset(self, value: ArrayLike | None = None) -> None:
        """Forget the history; with `value`, start from it instead of from the next input."""
        if value is None:
            self._y.fill(0.0)
            self._initialised = False
        else:
            self._check(value)
            np.copyto(self._y, value)
            self._initialised = True

    def update(self, x: ArrayLike) -> np.ndarray:
        """Filter one sample `x` (shape `shape`) and return the output buffer."""
        self._check(x)
        if self._initialised:
            np.subtract(x, self._y, out=self._tmp)
            self._tmp *= self._alpha
            self._y += self._tmp
        else:
            np.copyto(self._y, x)
            self._initialised = True
        return self._y


class FilteredDerivative:
    """Derivative [unit/s] of a sampled signal: first-order low-pass, then backward difference.

    cutoff_hz: cut-off of the low-pass [Hz]; dt: sample period [s]; shape: signal shape.
    Both operations are linear and time-invariant, so in steady state the order does not
    matter (same transfer function ``α (1 − z⁻¹) / (dt (1 − (1 − α) z⁻¹))``). Low-pass first
    is chosen for the start-up and for resets: the state stays in signal units, the first
    sample only initialises the low-pass, and the second output is ``α Δx / dt`` rather than the
    raw ``Δx / dt``, so one noisy sample after a reset cannot produce a large derivative spike.
    The first `update` after a reset returns zeros. `update` returns the internal buffer.
    buffer: optional float64 1-D array of ``4·size`` elements for the state (low-pass output
    and scratch, previous low-passed sample, derivative), as for `LowPass`. jit: the update
    of a 1-D signal in one compiled call (``sensing_kernels.lowpass_derivative``, the same arithmetic),
    chosen here once (None: when numba is available, ``kernels.resolve``); False: NumPy.
    """

    __slots__ = ("_d", "_inv_dt", "_lp", "_prev", "jit")

    def __init__(self, cutoff_hz: float, dt: float, shape: int | tuple[int, ...] = (),
                 buffer: np.ndarray | None = None, *, jit: bool | None = None) -> None:
        self.jit = kernels.resolve(jit)
        n = math.prod(_shape(shape))
        self._lp = LowPass(cutoff_hz, dt, shape, None if buffer is None else buffer[:2 * n])
        self._inv_dt = 1.0 / self._lp.dt
        self._prev, self._d = _views(None if buffer is None else buffer[2 * n:], self._lp.shape, 2)

    @property
    def alpha(self) -> float:
        """Smoothing factor α of the low-pass per sample."""
        return self._lp.alpha

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the signal and of its derivative."""
        return self._lp.shape

    @property
    def value(self) -> np.ndarray:
        """Current derivative estimate [unit/s] (the internal buffer)."""
        return self._d

    @property
    def filtered(self) -> np.ndarray:
        """Current low-passed signal [unit] (the low-pass's internal buffer)."""
        return self._lp.value

    def reset(self, value: ArrayLike | None = None) -> None:
        """Forget the history and zero the derivative; with `value`, take it as the last sample."""
        self._lp.reset(value)
        self._d.fill(0.0)

    def update(self, x: ArrayLike) -> np.ndarray:
        """Take one sample `x` (shape `shape`) and return the derivative buffer [unit/s]."""
        if not self._lp.initialised:
            self._lp.update(x)
            self._d.fill(0.0)
            return self._d
        lp = self._lp
        if self.jit and type(x) is np.ndarray and x.ndim == 1 and x.shape == lp._shape:
            # the same arithmetic in one compiled call (performance only)
            sensing_kernels.lowpass_derivative(x.astype(float, copy=False), lp._y, lp._tmp, self._prev,
                                       self._d, lp._alpha, self._inv_dt)
            return self._d
        np.copyto(self._prev, self._lp.value)
        y = self._lp.update(x)
        np.subtract(y, self._prev, out=self._d)
        self._d *= self._inv_dt
        return self._d
