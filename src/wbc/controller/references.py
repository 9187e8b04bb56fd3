"""Reference generators for the CoM task: ``t [s] -> (position (3,) [m], velocity (3,) [m/s])``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wbc.exceptions import InvalidReference
from wbc.validation import real


@dataclass
class ConstantReference:
    """Standing: a fixed position, zero velocity."""

    position: np.ndarray

    def __post_init__(self) -> None:
        self.position = np.array(self.position, dtype=float)
        if self.position.shape != (3,) or not np.all(np.isfinite(self.position)):
            raise InvalidReference(f"constant reference must be 3 finite numbers, got {self.position}")
        self._velocity = np.zeros(3)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self.position, self._velocity


@dataclass
class SquatReference:
    """Squat: the CoM height follows ``z0 − A + A cos(2π f (t − t0))`` from its start ``c0``.

    It starts at ``c0`` with zero velocity and goes down to ``z0 − 2A`` and back, never above
    ``z0`` (the stance already has the legs nearly straight). x and y stay at ``c0``.
    """

    start: np.ndarray
    amplitude: float = 0.03
    frequency: float = 0.25
    t0: float = 0.0
    _position: np.ndarray = field(init=False, repr=False)
    _velocity: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.start = np.array(self.start, dtype=float)
        if self.start.shape != (3,) or not np.all(np.isfinite(self.start)):
            raise InvalidReference(f"squat start must be 3 finite numbers, got {self.start}")
        self.amplitude = real(self.amplitude, "squat amplitude [m]", InvalidReference, minimum=0.0)
        self.frequency = real(self.frequency, "squat frequency [Hz]", InvalidReference, minimum=0.0)
        self.t0 = real(self.t0, "squat start time [s]", InvalidReference)
        self._position = self.start.copy()
        self._velocity = np.zeros(3)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(position, velocity) at ``t`` [s]: the same two arrays every call, overwritten."""
        # plain floats and math: a NumPy call on a scalar costs a microsecond at 1 kHz
        w = 2.0 * math.pi * self.frequency
        phase = w * max(t - self.t0, 0.0)
        a = self.amplitude
        self._position[2] = float(self.start[2]) - a + a * math.cos(phase)
        self._velocity[2] = -a * w * math.sin(phase) if t > self.t0 else 0.0
        return self._position, self._velocity


TIME_ONLY = (ConstantReference, SquatReference)
"""CoM references that read nothing but ``t`` (no controller state): the paper stack's
fused tick (`wbc.controller.fused`) calls them before its kinematics and ZMP estimate, any
other reference after both, as the ordinary tick does."""
