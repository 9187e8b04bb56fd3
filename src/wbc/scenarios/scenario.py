"""Scenario descriptions: what to simulate, as small dataclasses in a registry."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wbc.controller.zmp_regulation import REGULATORS
from wbc.exceptions import WbcError


class ScenarioError(WbcError):
    """A scenario is asked for with out-of-range or inconsistent settings."""


@dataclass
class Push:
    """A horizontal force at the torso CoM.

    force [N] ≥ 0; direction [deg]: 0 = forward, 90 = to the robot's left; at [s] after the
    scenario's start; duration [s] > 0.
    """

    force: float = 0.0
    direction: float = 0.0
    at: float = 2.0
    duration: float = 0.1

    def vector(self) -> np.ndarray:
        """World-frame force [N] (the robot faces +x)."""
        a = math.radians(self.direction)
        return np.array([self.force * math.cos(a), self.force * math.sin(a), 0.0])

    @property
    def impulse(self) -> float:
        """Impulse [N s]."""
        return self.force * self.duration


@dataclass
class Scenario:
    """One closed-loop run of the controller on the simulated robot.

    kind: ``"stand"`` (constant references, optional push) or ``"squat"`` (CoM height
    ``z0 − A + A cos(2π f t)``). zmp: regulator mode (``off``, ``paper``, ``damping``).
    settle [s]: time the robot rests on the floor before the controller starts.
    """

    kind: str = "stand"
    duration: float = 8.0
    zmp: str = "damping"
    push: Push = field(default_factory=Push)
    amplitude: float = 0.03
    frequency: float = 0.25
    robot: str = "hoap3"
    settle: float = 1.0
    force_noise: float = 0.0
    encoder_noise: float = 0.0
    seed: int = 0
    log_rate: float = 200.0
    zmp_gains: dict[str, float] = field(default_factory=dict)

    def validate(self) -> Scenario:
        """Check every field; raise ScenarioError naming the first bad one."""
        if self.kind not in SCENARIOS:
            raise ScenarioError(f"unknown scenario {self.kind!r}; choose one of {', '.join(SCENARIOS)}")
        if self.zmp not in REGULATORS:
            raise ScenarioError(f"unknown ZMP mode {self.zmp!r}; choose one of {', '.join(REGULATORS)}")
        checks = [
            ("duration", self.duration, 0.0, 3600.0, True),
            ("settle", self.settle, 0.0, 60.0, False),
            ("push force", self.push.force, 0.0, 500.0, False),
            ("push time", self.push.at, 0.0, 3600.0, False),
            ("push duration", self.push.duration, 0.0, 3600.0, True),
            ("amplitude", self.amplitude, 0.0, 0.1, False),
            ("frequency", self.frequency, 0.0, 5.0, False),
            ("force noise", self.force_noise, 0.0, 100.0, False),
            ("encoder noise", self.encoder_noise, 0.0, 0.1, False),
            ("log rate", self.log_rate, 0.0, 1000.0, True),
        ]
        for name, value, lo, hi, strict in checks:
            v = float(value)
            if not math.isfinite(v) or v < lo or v > hi or (strict and v == lo):
                bound = f"{'(' if strict else '['}{lo}, {hi}]"
                raise ScenarioError(f"{name} must be in {bound}, got {value}")
        if not math.isfinite(self.push.direction):
            raise ScenarioError(f"push direction must be finite [deg], got {self.push.direction}")
        return self


SCENARIOS = ("stand", "squat")
