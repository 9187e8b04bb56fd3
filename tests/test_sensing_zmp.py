"""Tests of the per-foot ZMP and of the weighted ZMP error."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wbc.exceptions import InvalidGain, SensorError
from wbc.sensing import HOAP3_SENSOR_XY, ZmpEstimator, ZmpMeasurement, zmp_from_forces

SX, SY = 0.0415, 0.0235
# channel order: right-front, left-front, right-back, left-back
FRONT = np.array([1.0, 1.0, 0.0, 0.0])
LEFT_SIDE = np.array([0.0, 1.0, 0.0, 1.0])


def yaw(deg: float) -> np.ndarray:
    """Rotation about z by `deg` degrees."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.fixture
def est() -> ZmpEstimator:
    return ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY)


def strict_fp() -> np.errstate:
    """Raise on division by zero, invalid operations and overflow (not on harmless underflow)."""
    return np.errstate(divide="raise", invalid="raise", over="raise")


def assert_finite(m: ZmpMeasurement) -> None:
    for v in (m.zmp_left, m.zmp_right, m.error):
        assert v.shape == (2,)
        assert np.all(np.isfinite(v))
    for v in (m.w_left, m.w_right, m.alpha):
        assert math.isfinite(v)
    assert 0.0 <= m.alpha <= 1.0


def test_hoap3_layout():
    assert HOAP3_SENSOR_XY.shape == (4, 2)
    np.testing.assert_allclose(np.abs(HOAP3_SENSOR_XY), [[SX, SY]] * 4)
    np.testing.assert_allclose(HOAP3_SENSOR_XY[np.array([0, 1])][:, 0], [SX, SX])
    np.testing.assert_allclose(HOAP3_SENSOR_XY[np.array([1, 3])][:, 1], [SY, SY])


# --- closed form --------------------------------------------------------------------------


def test_equal_forces_give_sole_centre():
    xy, total = zmp_from_forces(np.full(4, 7.5), HOAP3_SENSOR_XY)
    np.testing.assert_allclose(xy, [0.0, 0.0], atol=1e-15)
    assert total == pytest.approx(30.0)


def test_front_pair_gives_front_line():
    xy, total = zmp_from_forces(10.0 * FRONT, HOAP3_SENSOR_XY)
    np.testing.assert_allclose(xy, [SX, 0.0], atol=1e-15)
    assert total == pytest.approx(20.0)


def test_asymmetric_hand_computed():
    # x = 0.0415 (1 + 2 - 3 - 4) / 10, y = 0.0235 (-1 + 2 - 3 + 4) / 10
    xy, total = zmp_from_forces([1.0, 2.0, 3.0, 4.0], HOAP3_SENSOR_XY)
    np.testing.assert_allclose(xy, [-0.0166, 0.0047], rtol=1e-12)
    assert total == pytest.approx(10.0)


def test_closed_form_other_layout():
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    xy, total = zmp_from_forces([1.0, 1.0, 2.0], pos)
    np.testing.assert_allclose(xy, [0.25, 1.0])
    assert total == 4.0


def test_closed_form_zero_total_is_zero_not_nan():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        xy, total = zmp_from_forces(np.zeros(4), HOAP3_SENSOR_XY)
    np.testing.assert_array_equal(xy, [0.0, 0.0])
    assert total == 0.0


# --- shapes and arguments -------------------------------------------------------------------


@pytest.mark.parametrize(
    "positions", [np.zeros((4, 3)), np.zeros((2, 2)), np.zeros(8), np.zeros((4, 2, 1))]
)
def test_bad_positions_raise(positions):
    with pytest.raises(SensorError, match=r"\(k, 2\)"):
        zmp_from_forces(np.ones(positions.shape[0]), positions)
    with pytest.raises(SensorError):
        ZmpEstimator(positions, HOAP3_SENSOR_XY)
    with pytest.raises(SensorError):
        ZmpEstimator(HOAP3_SENSOR_XY, positions)


def test_non_finite_positions_raise():
    pos = HOAP3_SENSOR_XY.copy()
    pos[1, 0] = np.nan
    with pytest.raises(SensorError):
        ZmpEstimator(pos, HOAP3_SENSOR_XY)


def test_bad_force_shapes_raise(est):
    with pytest.raises(SensorError, match=r"f_left.*\(4,\).*\(3,\)"):
        est.update(np.ones(3), np.ones(4))
    with pytest.raises(SensorError, match=r"f_right.*\(4,\).*\(4, 1\)"):
        est.update(np.ones(4), np.ones((4, 1)))
    with pytest.raises(SensorError, match=r"forces.*\(4,\).*\(5,\)"):
        zmp_from_forces(np.ones(5), HOAP3_SENSOR_XY)


def test_bad_rotation_shape_raises(est):
    with pytest.raises(SensorError, match=r"R_right.*\(3, 3\).*\(2, 2\)"):
        est.update(np.ones(4), np.ones(4), R_right=np.eye(2))
    bad = np.eye(3)
    bad[0, 1] = np.nan
    with pytest.raises(SensorError):
        est.update(np.ones(4), np.ones(4), R_left=bad)


@pytest.mark.parametrize(
    "kwargs",
    [{"min_load": 0.0}, {"min_load": -1.0}, {"min_load": math.nan},
     {"negative_tolerance": -0.1}, {"negative_tolerance": math.inf}, {"max_force": 0.0}],
)
def test_bad_thresholds_raise_invalid_gain(kwargs):
    with pytest.raises(InvalidGain):
        ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY, **kwargs)


def test_feet_may_have_different_sensor_counts():
    tri = np.array([[0.05, 0.0], [-0.05, 0.03], [-0.05, -0.03]])
    est = ZmpEstimator(HOAP3_SENSOR_XY, tri)
    m = est.update(np.full(4, 5.0), [10.0, 0.0, 0.0])
    np.testing.assert_allclose(m.zmp_right, [0.05, 0.0])
    with pytest.raises(SensorError):
        est.update(np.full(4, 5.0), np.ones(4))


# --- double support, weights ----------------------------------------------------------------


def test_double_support_known_alpha_weights_and_error(est):
    fl = np.array([15.0, 15.0, 5.0, 5.0])  # 40 N, x = 0.0415 * 20 / 40
    fr = np.array([2.0, 8.0, 2.0, 8.0])  # 20 N, y = 0.0235 * 12 / 20
    m = est.update(fl, fr)
    assert m.valid and m.left_valid and m.right_valid
    assert m.status == "ok"
    assert m.faults == ()
    assert m.w_left == pytest.approx(40.0)
    assert m.w_right == pytest.approx(20.0)
    assert m.alpha == pytest.approx(2.0 / 3.0)
    np.testing.assert_allclose(m.zmp_left, [0.02075, 0.0], atol=1e-15)
    np.testing.assert_allclose(m.zmp_right, [0.0, 0.0141], atol=1e-15)
    np.testing.assert_allclose(m.error, [-2.0 / 3.0 * 0.02075, -1.0 / 3.0 * 0.0141], rtol=1e-12)


def test_estimator_agrees_with_closed_form(est):
    fl, fr = np.array([1.0, 2.0, 3.0, 4.0]), np.array([9.0, 0.5, 3.0, 7.0])
    m = est.update(fl, fr)
    np.testing.assert_allclose(m.zmp_left, zmp_from_forces(fl, HOAP3_SENSOR_XY)[0], rtol=1e-12)
    np.testing.assert_allclose(m.zmp_right, zmp_from_forces(fr, HOAP3_SENSOR_XY)[0], rtol=1e-12)


def test_accepts_lists(est):
    m = est.update([5, 5, 5, 5], [1.0, 1.0, 1.0, 1.0])
    assert m.alpha == pytest.approx(20.0 / 24.0)


# --- lifted feet ----------------------------------------------------------------------------


@pytest.mark.parametrize("lifted", [np.zeros(4), np.full(4, 0.4), np.array([1.9, 0.0, 0.0, 0.0])])
def test_lifted_right_foot_drops_out(est, lifted):
    fl = np.array([12.0, 4.0, 8.0, 6.0])
    m = est.update(fl, lifted)
    assert m.valid and m.left_valid and not m.right_valid
    assert m.status == "single_support_left"
    assert m.alpha == 1.0
    assert m.w_right == pytest.approx(lifted.sum())
    np.testing.assert_array_equal(m.zmp_right, [0.0, 0.0])
    np.testing.assert_allclose(m.error, -zmp_from_forces(fl, HOAP3_SENSOR_XY)[0], rtol=1e-12)


def test_lifted_left_foot_drops_out(est):
    fr = 10.0 * FRONT
    m = est.update(np.full(4, 0.3), fr)
    assert m.valid and not m.left_valid and m.right_valid
    assert m.status == "single_support_right"
    assert m.alpha == 0.0
    np.testing.assert_allclose(m.error, [-SX, 0.0], atol=1e-15)


def test_min_load_threshold_is_inclusive():
    est = ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY, min_load=5.0)
    assert est.update(np.full(4, 1.25), np.zeros(4)).left_valid
    assert not est.update(np.full(4, 1.2), np.zeros(4)).left_valid


def test_both_unloaded_gives_no_term_without_warnings(est):
    with warnings.catch_warnings(), strict_fp():
        warnings.simplefilter("error")
        m = est.update(np.zeros(4), np.full(4, 0.2))
    assert not m.valid and not m.left_valid and not m.right_valid
    assert m.status == "no_contact"
    assert m.faults == ()
    np.testing.assert_array_equal(m.error, [0.0, 0.0])
    np.testing.assert_array_equal(m.zmp_left, [0.0, 0.0])
    np.testing.assert_array_equal(m.zmp_right, [0.0, 0.0])
    assert_finite(m)


# --- faults ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("bad", "code"),
    [(np.nan, "left:nan"), (np.inf, "left:inf"), (-np.inf, "left:inf"), (-5.0, "left:negative")],
)
def test_faulty_left_reading_drops_left_foot(est, bad, code):
    fl = np.array([10.0, 10.0, bad, 10.0])
    fr = np.array([6.0, 2.0, 6.0, 2.0])
    with warnings.catch_warnings(), strict_fp():
        warnings.simplefilter("error")
        m = est.update(fl, fr)
    assert m.faults == (code,)
    assert not m.left_valid and m.right_valid and m.valid
    assert m.status == "left_faulted"
    assert m.w_left == 0.0
    assert m.alpha == 0.0
    np.testing.assert_allclose(
        m.error, -zmp_from_forces(fr, HOAP3_SENSOR_XY)[0], rtol=1e-12, atol=1e-15
    )
    assert_finite(m)


def test_over_range_reading_is_a_fault():
    est = ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY, max_force=50.0)
    m = est.update(np.full(4, 10.0), [10.0, 10.0, 10.0, 50.5])
    assert m.faults == ("right:over_range",)
    assert m.status == "right_faulted"
    assert m.alpha == 1.0
    assert est.update(np.full(4, 10.0), [10.0, 10.0, 10.0, 50.0]).faults == ()


def test_absurd_reading_is_over_range_without_max_force(est):
    m = est.update(np.full(4, 10.0), [1e305, 1e305, 1e305, 1e305])
    assert m.faults == ("right:over_range",)
    assert_finite(m)


def test_several_fault_kinds_on_one_foot_are_all_reported(est):
    m = est.update([np.nan, np.inf, -3.0, 1.0], np.full(4, 5.0))
    assert set(m.faults) == {"left:nan", "left:inf", "left:negative"}


def test_both_feet_faulty(est):
    with warnings.catch_warnings(), strict_fp():
        warnings.simplefilter("error")
        m = est.update([np.nan, 1.0, 1.0, 1.0], [np.inf, -np.inf, 1.0, 1.0])
    assert not m.valid
    assert m.status == "sensor_fault"
    assert m.faults == ("left:nan", "right:inf")
    np.testing.assert_array_equal(m.error, [0.0, 0.0])
    assert_finite(m)


def test_fault_on_one_foot_and_other_unloaded_is_sensor_fault(est):
    m = est.update(np.zeros(4), [10.0, 10.0, -20.0, 10.0])
    assert not m.valid
    assert m.status == "sensor_fault"
    assert m.faults == ("right:negative",)


def test_small_negative_noise_is_clipped(est):
    m = est.update([10.0, 10.0, 10.0, -0.3], np.full(4, 5.0))
    assert m.faults == ()
    assert m.left_valid
    assert m.w_left == pytest.approx(30.0)
    np.testing.assert_allclose(
        m.zmp_left, zmp_from_forces([10.0, 10.0, 10.0, 0.0], HOAP3_SENSOR_XY)[0], rtol=1e-12
    )


def test_negative_beyond_tolerance_is_a_fault():
    est = ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY, negative_tolerance=0.5)
    assert est.update([10.0, 10.0, 10.0, -0.5], np.full(4, 5.0)).faults == ()
    assert est.update([10.0, 10.0, 10.0, -0.51], np.full(4, 5.0)).faults == ("left:negative",)


# --- rotation -------------------------------------------------------------------------------


def test_toed_out_right_foot_error_is_rotated(est):
    # right foot toed out by 10° (yaw -10° in the left sole frame), ZMP on its own front line;
    # left foot lifted so the error is the right foot's alone
    R = yaw(-10.0)
    m = est.update(np.zeros(4), 10.0 * FRONT, R_right=R)
    np.testing.assert_allclose(m.zmp_right, [SX, 0.0], atol=1e-15)
    c, s = math.cos(math.radians(10.0)), math.sin(math.radians(10.0))
    np.testing.assert_allclose(m.error, [-SX * c, SX * s], rtol=1e-12)
    assert math.degrees(math.atan2(m.error[1], -m.error[0])) == pytest.approx(10.0)


def test_rotation_applied_before_weighting(est):
    fl = 10.0 * LEFT_SIDE  # ZMP (0, +SY) in the left sole
    fr = 10.0 * FRONT  # ZMP (+SX, 0) in the right sole
    R = yaw(-10.0)
    m = est.update(fl, fr, R_right=R)
    dr = -(R[:2, :2] @ np.array([SX, 0.0]))
    np.testing.assert_allclose(m.error, 0.5 * np.array([0.0, -SY]) + 0.5 * dr, rtol=1e-12)


def test_left_rotation_used_when_right_is_reference(est):
    R = yaw(10.0)
    m = est.update(10.0 * FRONT, np.zeros(4), R_left=R, R_right=np.eye(3))
    np.testing.assert_allclose(m.error, -(R[:2, :2] @ [SX, 0.0]), rtol=1e-12)


def test_tilted_sole_keeps_xy_of_rotated_vector(est):
    # pitch 20°: [dx, 0, 0] rotated keeps x * cos(20°) in the reference plane
    c, s = math.cos(math.radians(20.0)), math.sin(math.radians(20.0))
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    m = est.update(np.zeros(4), 10.0 * FRONT, R_right=R)
    np.testing.assert_allclose(m.error, [-SX * c, 0.0], atol=1e-15)


# --- measurement object ---------------------------------------------------------------------


def test_measurement_is_immutable_and_not_reused(est):
    m1 = est.update(10.0 * FRONT, np.full(4, 5.0))
    snapshot = (m1.zmp_left.copy(), m1.error.copy())
    with pytest.raises(dataclasses.FrozenInstanceError):
        m1.alpha = 0.0
    with pytest.raises(ValueError):
        m1.error[0] = 1.0
    est.update(np.full(4, 5.0), 10.0 * FRONT)
    np.testing.assert_array_equal(m1.zmp_left, snapshot[0])
    np.testing.assert_array_equal(m1.error, snapshot[1])


# --- properties -----------------------------------------------------------------------------

PROP_EST = ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY)
forces = st.lists(
    st.floats(0.0, 500.0, allow_nan=False, allow_infinity=False), min_size=4, max_size=4
)
any_forces = st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=4, max_size=4)
quaternions = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
    lambda q: sum(v * v for v in q) > 1e-3
)


def rotation(q: list[float]) -> np.ndarray:
    """Rotation matrix of a (not necessarily unit) quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(q) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def in_rectangle(xy: np.ndarray) -> bool:
    tol = 1e-12
    return bool(abs(xy[0]) <= SX + tol and abs(xy[1]) <= SY + tol)


@settings(max_examples=300, deadline=None)
@given(forces, forces, quaternions, quaternions)
def test_property_non_negative_forces(fl, fr, ql, qr):
    Rl, Rr = rotation(ql), rotation(qr)
    with warnings.catch_warnings(), strict_fp():
        warnings.simplefilter("error")
        m = PROP_EST.update(np.array(fl), np.array(fr), Rl, Rr)
    assert_finite(m)
    assert m.faults == ()
    assert m.valid == (m.left_valid or m.right_valid)
    assert m.left_valid == (sum(fl) >= PROP_EST.min_load)
    assert m.right_valid == (sum(fr) >= PROP_EST.min_load)
    assert in_rectangle(m.zmp_left) and in_rectangle(m.zmp_right)
    # the error is a convex combination of rotated vectors inside the rectangle
    assert np.hypot(*m.error) <= math.hypot(SX, SY) + 1e-12
    if m.left_valid and m.right_valid:
        assert m.alpha == pytest.approx(m.w_left / (m.w_left + m.w_right), rel=1e-12)
        expected = m.alpha * -(Rl[:2, :2] @ m.zmp_left) - (1 - m.alpha) * (Rr[:2, :2] @ m.zmp_right)
        np.testing.assert_allclose(m.error, expected, rtol=1e-9, atol=1e-15)


@settings(max_examples=300, deadline=None)
@given(any_forces, any_forces, quaternions)
def test_property_arbitrary_readings_never_break(fl, fr, qr):
    Rr = rotation(qr)
    with warnings.catch_warnings(), strict_fp():
        warnings.simplefilter("error")
        m = PROP_EST.update(np.array(fl), np.array(fr), None, Rr)
    assert_finite(m)
    assert in_rectangle(m.zmp_left) and in_rectangle(m.zmp_right)
    assert m.valid == (m.left_valid or m.right_valid)
    if not m.valid:
        assert m.status in ("no_contact", "sensor_fault")
        np.testing.assert_array_equal(m.error, [0.0, 0.0])
    for side, v in (("left", fl), ("right", fr)):
        if not all(math.isfinite(x) for x in v):
            assert any(code.startswith(side + ":") for code in m.faults)
