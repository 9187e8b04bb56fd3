"""Tests of the discrete low-pass and filtered-derivative filters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.exceptions import InvalidGain, SensorError
from wbc.sensing import FilteredDerivative, LowPass, lowpass_alpha

DT = 1e-3


def run(filt: LowPass | FilteredDerivative, xs: np.ndarray) -> np.ndarray:
    """Feed the samples `xs` (first axis = time) and stack copies of the outputs."""
    return np.array([np.copy(filt.update(x)) for x in xs])


def amplitude(y: np.ndarray, t: np.ndarray, f: float) -> float:
    """Amplitude of the component of `y` at frequency `f` [Hz], by least squares."""
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(np.hypot(*coef))


@pytest.mark.parametrize("cls", [LowPass, FilteredDerivative])
@pytest.mark.parametrize(
    ("cutoff", "dt"),
    [(0.0, DT), (-1.0, DT), (math.nan, DT), (math.inf, DT), (10.0, 0.0), (10.0, -DT),
     (10.0, math.nan), ("fast", DT)],
)
def test_bad_cutoff_or_dt_raise_invalid_gain(cls, cutoff, dt):
    with pytest.raises(InvalidGain):
        cls(cutoff, dt)


def test_alpha_is_exact_discretisation():
    assert lowpass_alpha(10.0, DT) == pytest.approx(1.0 - math.exp(-2 * math.pi * 10.0 * DT))
    assert LowPass(10.0, DT).alpha == pytest.approx(0.06089863257, rel=1e-9)


def test_first_update_initialises_to_input():
    lp = LowPass(5.0, DT, (2,))
    x = np.array([3.0, -2.0])
    np.testing.assert_array_equal(lp.update(x), x)
    np.testing.assert_array_equal(lp.update(x), x)


def test_step_response_matches_closed_form():
    lp = LowPass(10.0, DT)
    a = lp.alpha
    lp.reset(0.0)
    y = run(lp, np.ones(300))
    k = np.arange(1, 301)
    np.testing.assert_allclose(y, 1.0 - (1.0 - a) ** k, rtol=0, atol=1e-13)


def test_step_response_vector_shape():
    lp = LowPass(3.0, DT, (3,))
    lp.reset(np.zeros(3))
    target = np.array([1.0, -2.0, 0.5])
    y = run(lp, np.tile(target, (50, 1)))
    expected = np.outer(1.0 - (1.0 - lp.alpha) ** np.arange(1, 51), target)
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-13)


def test_update_returns_internal_buffer_in_place():
    lp = LowPass(5.0, DT, (2,))
    out1 = lp.update(np.ones(2))
    out2 = lp.update(np.zeros(2))
    assert out1 is out2 is lp.value
    assert out1[0] == pytest.approx(1.0 - lp.alpha)


def test_reset_without_value_reinitialises_on_next_update():
    lp = LowPass(5.0, DT)
    lp.update(1.0)
    lp.update(2.0)
    lp.reset()
    assert float(lp.value) == 0.0
    assert float(lp.update(7.0)) == 7.0


def test_wrong_shape_raises_sensor_error():
    lp = LowPass(5.0, DT, (2,))
    with pytest.raises(SensorError, match=r"\(2,\).*\(3,\)"):
        lp.update(np.zeros(3))
    with pytest.raises(SensorError):
        lp.reset(np.zeros((2, 1)))
    with pytest.raises(SensorError):
        FilteredDerivative(5.0, DT, 2).update(1.0)


def test_sinusoid_below_cutoff_passes():
    fc, f = 10.0, 0.2
    t = np.arange(0.0, 20.0, DT)
    y = run(LowPass(fc, DT), np.sin(2 * np.pi * f * t))
    settled = t >= 5.0
    assert amplitude(y[settled], t[settled], f) == pytest.approx(1.0, abs=1e-3)


def test_sinusoid_above_cutoff_attenuated_first_order():
    fc, f = 2.0, 50.0
    t = np.arange(0.0, 4.0, DT)
    lp = LowPass(fc, DT)
    y = run(lp, np.sin(2 * np.pi * f * t))
    settled = t >= 2.0
    amp = amplitude(y[settled], t[settled], f)
    continuous = 1.0 / math.sqrt(1.0 + (f / fc) ** 2)
    w = 2 * np.pi * f * DT
    discrete = lp.alpha / abs(1.0 - (1.0 - lp.alpha) * np.exp(-1j * w))
    assert amp == pytest.approx(discrete, rel=1e-3)
    assert amp == pytest.approx(continuous, rel=0.02)
    assert amp < 0.05


def test_derivative_first_call_returns_zeros():
    d = FilteredDerivative(20.0, DT, (2,))
    np.testing.assert_array_equal(d.update(np.array([5.0, -3.0])), np.zeros(2))
    assert np.all(d.update(np.array([6.0, -3.0]))[:1] > 0.0)
    d.reset()
    np.testing.assert_array_equal(d.update(np.array([100.0, 100.0])), np.zeros(2))


def test_derivative_of_constant_is_zero():
    d = FilteredDerivative(20.0, DT)
    y = run(d, np.full(100, 3.7))
    np.testing.assert_array_equal(y, 0.0)


def test_derivative_of_ramp_converges_to_slope():
    slope = np.array([0.25, -1.5])
    t = np.arange(0.0, 0.5, DT)
    d = FilteredDerivative(20.0, DT, (2,))
    y = run(d, 0.1 + np.outer(t, slope))
    np.testing.assert_allclose(y[-50:], np.tile(slope, (50, 1)), rtol=1e-9)
    assert np.all(np.abs(y[1:5] - slope) > 1e-3)


def test_derivative_of_slow_sinusoid_matches_analytic():
    f, amp = 1.0, 0.01
    t = np.arange(0.0, 3.0, DT)
    y = run(FilteredDerivative(50.0, DT), amp * np.sin(2 * np.pi * f * t))
    exact = amp * 2 * np.pi * f * np.cos(2 * np.pi * f * t)
    settled = t >= 0.5
    err = np.max(np.abs(y[settled] - exact[settled]))
    assert err < 0.05 * amp * 2 * np.pi * f


def test_derivative_equals_difference_then_lowpass_in_steady_state():
    t = np.arange(0.0, 1.0, DT)
    rng = np.random.default_rng(0)
    x = np.sin(2 * np.pi * 3.0 * t) + 0.01 * rng.standard_normal(t.size)
    y = run(FilteredDerivative(20.0, DT), x)
    other = run(LowPass(20.0, DT), np.diff(x) / DT)
    np.testing.assert_allclose(y[-200:], other[-200:], rtol=0, atol=1e-9)


def test_derivative_reset_with_value_takes_it_as_last_sample():
    d = FilteredDerivative(20.0, DT)
    d.reset(1.0)
    out = float(d.update(2.0))
    assert out == pytest.approx(d.alpha * (2.0 - 1.0) / DT)
    assert float(d.filtered) == pytest.approx(1.0 + d.alpha)


def test_filters_can_keep_their_state_in_a_callers_buffer():
    """With ``buffer`` the state lives in the caller's array (what a compiled kernel reads) and
    the outputs are those of the filters with private state."""
    rng = np.random.default_rng(5)
    buf_lp, buf_fd = np.full(4, 7.0), np.full(8, 7.0)
    lp, lp_ref = LowPass(3.0, 0.001, 2, buffer=buf_lp), LowPass(3.0, 0.001, 2)
    fd, fd_ref = FilteredDerivative(20.0, 0.001, 2, buffer=buf_fd), FilteredDerivative(20.0, 0.001, 2)
    np.testing.assert_array_equal(buf_fd, 0.0)  # zeroed on construction
    for _ in range(50):
        x = rng.normal(size=2)
        np.testing.assert_array_equal(lp.update(x), lp_ref.update(x))
        np.testing.assert_array_equal(fd.update(x), fd_ref.update(x))
    np.testing.assert_array_equal(buf_lp[:2], lp.value)
    np.testing.assert_array_equal(buf_fd[:2], fd.filtered)
    np.testing.assert_array_equal(buf_fd[6:8], fd.value)
    assert np.shares_memory(lp.value, buf_lp) and np.shares_memory(fd.value, buf_fd)


@pytest.mark.parametrize("buffer", [np.zeros(3), np.zeros(4, dtype=np.float32), np.zeros((2, 2)),
                                    np.zeros(8)[::2], [0.0] * 4])
def test_a_bad_filter_buffer_raises_sensor_error(buffer):
    with pytest.raises(SensorError, match="buffer"):
        LowPass(3.0, 0.001, 2, buffer=buffer)
