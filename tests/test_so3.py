"""so3: skew, the robust SO(3) log against the method's closed form, and the orientation error.

Tolerances: 1e-12 against the closed form away from 0 and π (θ in (0.1, 3.0)), 1e-9 rad for
exp(log R) = R near π where the closed form fails, exact zero at the identity.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.model.so3 import log3, orientation_error, skew


def closed_form_log(R: np.ndarray) -> np.ndarray:
    """The method's log: θ/(2 sin θ) (r32−r23, r13−r31, r21−r12), θ = acos((tr R − 1)/2)."""
    theta = np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
    if theta == 0.0:
        return np.zeros(3)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return theta / (2.0 * np.sin(theta)) * v


def rodrigues(axis: np.ndarray, theta: float) -> np.ndarray:
    """exp([θ a]×) written out (independent of Pinocchio)."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(theta) * K + (1.0 - np.cos(theta)) * K @ K


def random_axes(n: int, seed: int) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.mark.parametrize("seed", range(5))
def test_skew_is_cross_product(seed: int) -> None:
    rng = np.random.default_rng(seed)
    v, w = rng.normal(size=3), rng.normal(size=3)
    S = skew(v)
    np.testing.assert_allclose(S @ w, np.cross(v, w), atol=1e-15)
    np.testing.assert_allclose(S, -S.T, atol=0.0)


def test_log_matches_closed_form() -> None:
    rng = np.random.default_rng(11)
    for axis in random_axes(50, seed=12):
        theta = rng.uniform(0.1, 3.0)
        R = rodrigues(axis, theta)
        w = log3(R)
        np.testing.assert_allclose(w, closed_form_log(R), atol=1e-12)
        np.testing.assert_allclose(w, theta * axis, atol=1e-12)


def test_log_at_identity_is_exactly_zero() -> None:
    w = log3(np.eye(3))
    assert w.shape == (3,)
    assert np.all(w == 0.0)


@pytest.mark.parametrize("axis", list(random_axes(5, seed=4)))
def test_log_near_zero(axis: np.ndarray) -> None:
    theta = 1e-9
    R = rodrigues(axis, theta)
    np.testing.assert_allclose(log3(R), theta * axis, atol=1e-15)


@pytest.mark.parametrize("offset", [1e-9, 0.0])
@pytest.mark.parametrize("axis", [*random_axes(5, seed=5), np.array([0.0, 0.0, 1.0])])
def test_log_near_pi(axis: np.ndarray, offset: float) -> None:
    """At θ = π − 1e-9 and θ = π the closed form divides by sin θ ≈ 0; the robust log does not."""
    R = rodrigues(axis, np.pi - offset)
    w = log3(R)
    assert np.linalg.norm(w) == pytest.approx(np.pi - offset, abs=1e-9)
    # The axis is ±a (at exactly π both are the same rotation).
    assert abs(abs(w @ axis) - np.linalg.norm(w)) < 1e-9
    np.testing.assert_allclose(pin.exp3(w), R, atol=1e-9)
    np.testing.assert_allclose(rodrigues(w, np.linalg.norm(w)), R, atol=1e-9)


def test_closed_form_fails_near_pi() -> None:
    """Why the robust log is needed: at θ = π the closed form loses the rotation."""
    axis = random_axes(1, seed=6)[0]
    R = rodrigues(axis, np.pi)
    w_closed = closed_form_log(R)
    assert np.linalg.norm(pin.exp3(w_closed) - R) > 1e-3 or not np.all(np.isfinite(w_closed))


@pytest.mark.parametrize("seed", range(20))
def test_exp_log_round_trip(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    R = rodrigues(rng.normal(size=3), rng.uniform(0.0, np.pi))
    np.testing.assert_allclose(pin.exp3(log3(R)), R, atol=1e-12)
    w = rng.normal(size=3)
    w *= rng.uniform(0.0, np.pi - 1e-6) / np.linalg.norm(w)
    np.testing.assert_allclose(log3(pin.exp3(w)), w, atol=1e-9)


def test_orientation_error_is_in_outer_frame() -> None:
    """e = R_c log(R_cᵀ R_d): turning R_c by exp([e]×) on the left reaches R_d."""
    rng = np.random.default_rng(21)
    for _ in range(10):
        R_c = rodrigues(rng.normal(size=3), rng.uniform(0.0, 3.0))
        delta = rng.normal(size=3)
        delta *= rng.uniform(0.0, 2.0) / np.linalg.norm(delta)
        R_d = pin.exp3(delta) @ R_c  # rotate by delta in the outer frame
        e = orientation_error(R_c, R_d)
        np.testing.assert_allclose(e, delta, atol=1e-12)
        np.testing.assert_allclose(pin.exp3(e) @ R_c, R_d, atol=1e-12)
    np.testing.assert_allclose(orientation_error(R_c, R_c), 0.0, atol=1e-15)
