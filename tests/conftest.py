"""Shared fixtures: the HOAP-3 robot (loaded once) and seeded random postures within limits."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from wbc.model.robot import RobotModel, load_robot

REPO = Path(__file__).resolve().parents[1]


def uniform_postures(robot: RobotModel, n: int, seed: int, margin: float = 0.0) -> list[np.ndarray]:
    """``n`` joint vectors drawn uniformly within ``[lower + margin, upper - margin]`` [rad]."""
    rng = np.random.default_rng(seed)
    lo = robot.lower + margin
    hi = robot.upper - margin
    return [rng.uniform(lo, hi) for _ in range(n)]


@pytest.fixture(scope="session")
def robot() -> RobotModel:
    """The built-in HOAP-3, loaded once per test session."""
    return load_robot()


@pytest.fixture(scope="session")
def random_postures() -> Callable[..., list[np.ndarray]]:
    """``random_postures(robot, n=10, seed=0, margin=0.0)``: seeded uniform postures in limits."""

    def make(robot: RobotModel, n: int = 10, seed: int = 0, margin: float = 0.0) -> list[np.ndarray]:
        return uniform_postures(robot, n, seed, margin)

    return make
