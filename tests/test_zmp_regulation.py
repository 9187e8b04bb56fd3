"""Tests of the ZMP regulators (``wbc.controller.zmp_regulation``): the paper's filtered PD and
the delay-robust CoM-velocity damping (with its optional clamped leaky integral), fed with
measurements built by ``wbc.sensing.ZmpEstimator`` from chosen sole forces.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc import kernels
from wbc.controller import (
    REGULATORS,
    DelayRobustDamping,
    PaperPD,
    ZmpRegulator,
    make_regulator,
)
from wbc.controller import compiled as controller_kernels
from wbc.controller.zmp_regulation import DESIGN_DELAY_MARGIN
from wbc.exceptions import InvalidGain
from wbc.sensing import HOAP3_SENSOR_XY, ZmpEstimator, ZmpMeasurement, lowpass_alpha

DT = 0.001
X_SENSOR = 0.0415  # fore-aft sensor offset [m] (docs/conventions.md)


@pytest.fixture(scope="module")
def estimator() -> ZmpEstimator:
    return ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY)


def front_heavy(estimator: ZmpEstimator, shift: float, total: float = 40.0) -> ZmpMeasurement:
    """Both feet loaded with ``total`` N each, the ZMP ``shift`` m forward of the sole centres.

    Sensors: ch0/ch1 at the front (x = +41.5 mm), ch2/ch3 at the back. The front pair gets
    ``total·(1 + shift/x_s)/2``, so ZMP_x = shift and the error (desired − measured) = −shift.
    """
    front = 0.5 * total * (1.0 + shift / X_SENSOR)
    back = total - front
    f = np.array([front, front, back, back]) / 2.0
    return estimator.update(f, f)


def unloaded(estimator: ZmpEstimator) -> ZmpMeasurement:
    """Both feet in the air: no ZMP term (``valid`` False)."""
    return estimator.update(np.zeros(4), np.zeros(4))


def test_measurement_helper_gives_the_chosen_error(estimator):
    m = front_heavy(estimator, 0.01)
    assert m.valid and m.status == "ok"
    np.testing.assert_allclose(m.zmp_left, [0.01, 0.0], atol=1e-15)
    np.testing.assert_allclose(m.error, [-0.01, 0.0], atol=1e-15)
    assert not unloaded(estimator).valid


# ----- PaperPD ---------------------------------------------------------------------------
@pytest.mark.parametrize("kp", [-0.3, 0.5])
def test_paper_pd_low_passes_a_constant_error_to_kp_times_error(estimator, kp):
    reg = PaperPD(kp=kp, kd=0.0, error_cutoff_hz=1.0, dt=DT)
    com = np.zeros(3)
    out0 = reg.update(None, com, DT).copy()  # initialises the low-pass at 0 (no feedback)
    np.testing.assert_array_equal(out0, 0.0)
    m = front_heavy(estimator, 0.01)
    alpha = lowpass_alpha(1.0, DT)
    outputs = np.array([reg.update(m, com, DT).copy() for _ in range(3000)])
    k = np.arange(1, 3001)
    expected_x = kp * m.error[0] * (1.0 - (1.0 - alpha) ** k)
    # exactly a first-order low-pass of kp·ε (not a jump to kp·ε, not another time constant)
    np.testing.assert_allclose(outputs[:, 0], expected_x, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(outputs[:, 1], 0.0, atol=1e-15)
    tau_ticks = round(1.0 / (2 * math.pi * 1.0 * DT))  # 159 ticks for 1 Hz
    assert outputs[tau_ticks - 1, 0] == pytest.approx(kp * m.error[0] * (1 - math.exp(-1)), rel=5e-3)
    assert outputs[-1, 0] == pytest.approx(kp * m.error[0], rel=1e-6)


@pytest.mark.parametrize("no_feedback", ["none", "unloaded"])
def test_paper_pd_output_decays_to_zero_without_a_valid_measurement(estimator, no_feedback):
    reg = PaperPD(kp=-0.3, kd=0.0, dt=DT)
    com = np.zeros(3)
    m = front_heavy(estimator, 0.01)
    for _ in range(5000):
        out = reg.update(m, com, DT)
    start = out[0]
    assert start == pytest.approx(-0.3 * -0.01, rel=1e-6)
    lost = None if no_feedback == "none" else unloaded(estimator)
    seq = np.array([reg.update(lost, com, DT)[0] for _ in range(3000)])
    assert np.all(np.diff(seq) < 0) and np.all(seq > 0)  # monotone decay, no overshoot
    assert seq[158] == pytest.approx(start * math.exp(-1), rel=5e-3)
    assert abs(seq[-1]) < 1e-7


def test_paper_pd_derivative_term_is_kd_times_error_rate(estimator):
    """A ZMP error ramping at s m/s gives kd·s once the filters settle (kp = 0)."""
    kd, slope = 0.05, -0.004
    reg = PaperPD(kp=0.0, kd=kd, dt=DT)
    com = np.zeros(3)
    for k in range(3000):
        out = reg.update(front_heavy(estimator, -slope * k * DT), com, DT)
    assert out[0] == pytest.approx(kd * slope, rel=1e-6)
    assert abs(out[1]) < 1e-12


def test_paper_pd_reset_forgets_the_state(estimator):
    reg = PaperPD(kp=-0.3, dt=DT)
    m = front_heavy(estimator, 0.01)
    for _ in range(100):
        reg.update(m, np.zeros(3), DT)
    reg.reset()
    np.testing.assert_array_equal(reg.output, 0.0)
    # after a reset the first valid sample initialises the low-pass: output kp·ε at once
    np.testing.assert_allclose(reg.update(m, np.zeros(3), DT), [0.003, 0.0], rtol=1e-12)


# ----- DelayRobustDamping ----------------------------------------------------------------
def _damping(**kw) -> DelayRobustDamping:
    return DelayRobustDamping(dt=DT, **kw)


@pytest.mark.parametrize("kv", [(0.6, 0.25), (0.3, 0.3)])
def test_damping_gives_minus_kv_times_com_velocity_per_axis(kv):
    reg = _damping(kv=kv)
    v = np.array([0.05, -0.02, 0.3])  # z is ignored
    c0 = np.array([0.01, -0.06, 0.30])
    for k in range(2000):  # 6 Hz filter: settled after ~20 time constants (0.5 s)
        out = reg.update(None, c0 + v * k * DT, DT)
    np.testing.assert_allclose(out, -np.array(kv) * v[:2], rtol=1e-9)
    np.testing.assert_array_equal(reg.integral, 0.0)


def test_damping_filter_is_the_first_order_low_pass_of_its_cutoff():
    """A unit velocity step: the output approaches −kv with the exact discrete first-order
    response of the cut-off, ``1 − (1 − α)^k`` (α = 1 − exp(−2π f_c dt)), per axis."""
    reg = _damping(kv=(1.0, 2.0), velocity_cutoff_hz=(6.0, 3.0))
    reg.update(None, np.zeros(3), DT)
    out = np.array([reg.update(None, np.array([k * DT, k * DT, 0.3]), DT).copy()
                    for k in range(1, 301)])
    k = np.arange(1, 301)
    for axis, (kv, fc) in enumerate(((1.0, 6.0), (2.0, 3.0))):
        a = lowpass_alpha(fc, DT)
        np.testing.assert_allclose(out[:, axis], -kv * (1.0 - (1.0 - a) ** k), rtol=1e-9)


def test_damping_of_a_still_com_is_zero():
    reg = _damping()
    for _ in range(10):
        out = reg.update(None, np.array([0.01, 0.02, 0.3]), DT)
    np.testing.assert_array_equal(out, 0.0)


def test_integral_grows_at_ki_times_error_and_stops_at_ell_max(estimator):
    ki, tau, ell_max = 5.0, 5.0, 0.01
    reg = _damping(kv=0.0, ki=ki, tau=tau, ell_max=ell_max)
    m = front_heavy(estimator, 0.01)  # ε = (−0.01, 0): ki·ε·τ = −0.25 m ≫ ell_max
    com = np.zeros(3)
    ell = np.array([reg.update(m, com, DT)[0] for _ in range(1000)])
    k = np.arange(1, 1001)
    unclamped = ki * m.error[0] * tau * (1.0 - (1.0 - DT / tau) ** k)
    np.testing.assert_allclose(ell, np.maximum(unclamped, -ell_max), rtol=1e-9, atol=1e-15)
    assert ell.min() >= -ell_max and ell[-1] == -ell_max
    t_clamp = -tau * math.log(1.0 - ell_max / (ki * 0.01 * tau))
    assert np.argmax(ell <= -ell_max) + 1 == pytest.approx(t_clamp / DT, abs=1.5)


def test_integral_leaks_with_time_constant_tau_and_ignores_invalid_measurements(estimator):
    tau = 0.5
    reg = _damping(kv=0.0, ki=5.0, tau=tau, ell_max=0.01)
    m = front_heavy(estimator, 0.01)
    for _ in range(1000):
        reg.update(m, np.zeros(3), DT)
    start = reg.integral[0]
    assert start == -0.01
    n = int(tau / DT)
    seq = np.array([reg.update(unloaded(estimator), np.zeros(3), DT)[0] for _ in range(3 * n)])
    np.testing.assert_allclose(seq, start * (1.0 - DT / tau) ** np.arange(1, 3 * n + 1), rtol=1e-9)
    assert seq[n - 1] == pytest.approx(start * math.exp(-1), rel=2e-3)


def test_damping_is_off_by_default_for_the_integral(estimator):
    reg = _damping()
    assert reg.ki == (0.0, 0.0)
    for _ in range(500):
        reg.update(front_heavy(estimator, 0.02), np.zeros(3), DT)
    np.testing.assert_array_equal(reg.output, 0.0)


def test_damping_reset_clears_filter_and_integral(estimator):
    reg = _damping(ki=5.0)
    m = front_heavy(estimator, 0.01)
    for k in range(200):
        reg.update(m, np.array([0.001 * k, 0.0, 0.3]), DT)
    assert np.any(reg.integral != 0) and np.any(reg.output != 0)
    reg.reset()
    np.testing.assert_array_equal(reg.integral, 0.0)
    np.testing.assert_array_equal(reg.output, 0.0)
    np.testing.assert_array_equal(reg.update(None, np.array([5.0, 5.0, 0.3]), DT), 0.0)


def test_default_gains_and_delay_margins_are_declared():
    reg = DelayRobustDamping()
    assert reg.kv == (0.4, 0.2) and reg.velocity_cutoff_hz == (8.0, 8.0)
    assert reg.delay_margin == DESIGN_DELAY_MARGIN == 6
    assert PaperPD().delay_margin > 6  # docs/balance.md: the 1 Hz PD stands far more


# ----- bad gains and construction --------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs",
    [
        {"kv": -0.1},
        {"kv": float("nan")},
        {"kv": (0.1, -0.1)},
        {"kv": (0.1, 0.2, 0.3)},
        {"ki": -1.0},
        {"ki": float("inf")},
        {"tau": 0.0},
        {"tau": -5.0},
        {"tau": float("nan")},
        {"ell_max": -0.01},
        {"kv": "fast"},
        {"dt": 0.0},
        {"velocity_cutoff_hz": 0.0},
        {"velocity_cutoff_hz": (6.0, 0.0)},
    ],
)
def test_damping_regulator_bad_gains_raise(kwargs):
    with pytest.raises(InvalidGain):
        DelayRobustDamping(**kwargs)


@pytest.mark.parametrize(
    "kwargs",
    [{"kp": float("nan")}, {"kd": float("inf")}, {"kp": None}, {"dt": -0.001}, {"error_cutoff_hz": -1.0}],
)
def test_paper_pd_bad_gains_raise(kwargs):
    with pytest.raises(InvalidGain):
        PaperPD(**kwargs)


def test_paper_pd_accepts_either_sign():
    assert PaperPD(kp=0.4, kd=-0.01).kp == 0.4
    assert PaperPD(kp=-0.4).kp == -0.4


def test_make_regulator_by_name_or_object():
    assert REGULATORS == ("off", "paper", "damping")
    assert make_regulator("off") is None
    paper = make_regulator("paper", kp=-0.2, kd=0.01)
    assert isinstance(paper, PaperPD) and (paper.kp, paper.kd) == (-0.2, 0.01)
    damping = make_regulator("damping", dt=0.002, kv=0.5, tau=3.0)
    assert isinstance(damping, DelayRobustDamping) and isinstance(damping, ZmpRegulator)
    assert (damping.kv, damping.tau, damping.dt) == ((0.5, 0.5), 3.0, 0.002)
    mine = PaperPD(kp=-0.1)
    assert make_regulator(mine) is mine
    with pytest.raises(InvalidGain, match="object"):
        make_regulator(mine, kp=0.2)


def test_make_regulator_unknown_name_lists_the_choices():
    with pytest.raises(InvalidGain, match="off, paper, damping"):
        make_regulator("pid")
    with pytest.raises(InvalidGain, match=r"unknown gain\(s\) kp for the 'damping'.*kv, velocity"):
        make_regulator("damping", kp=1.0)  # a PaperPD gain is not a damping gain
    with pytest.raises(InvalidGain, match=r"unknown gain\(s\) kv for the 'paper'.*kp, kd"):
        make_regulator("paper", kv=1.0)


def _realistic_inputs(seed: int, encoder_noise: float, ticks: int = 3000):
    """A standing sway with a push, encoder noise, sole forces with noise, and every 97th tick
    an unloaded (invalid) ZMP measurement."""
    rng = np.random.default_rng(seed)
    est = ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY)
    out = []
    for k in range(ticks):
        t = k * DT
        shift = 0.012 * math.sin(2 * math.pi * 0.9 * t) + (0.02 if 1.0 < t < 1.1 else 0.0)
        com = np.array([0.004 * math.sin(2 * math.pi * 0.9 * t - 0.5), 0.002 * math.cos(t),
                        0.25]) + rng.normal(0.0, encoder_noise, 3)
        front = 20.0 * (1.0 + shift / X_SENSOR)
        f = np.array([front, front, 40.0 - front, 40.0 - front]) / 2.0 + rng.normal(0, 0.3, 4)
        zmp = est.update(np.zeros(4), np.zeros(4)) if k % 97 == 5 else est.update(f, f * 0.9)
        out.append((zmp, com))
    return out


@pytest.mark.skipif(not kernels.ENABLED, reason="compiled kernels off")
@pytest.mark.parametrize("encoder_noise", [0.0, 2e-4], ids=["clean", "noisy"])
@pytest.mark.parametrize("make", [
    lambda: DelayRobustDamping(),
    lambda: DelayRobustDamping(kv=(0.9, 0.1), velocity_cutoff_hz=(3.0, 12.0), ki=(5.0, 1.0),
                               tau=0.5, ell_max=(0.015, 0.002)),
    lambda: PaperPD(),
], ids=["default", "all_terms", "paper"])
def test_compiled_update_matches_the_numpy_path(make, encoder_noise):
    """One compiled call per tick gives the NumPy path's output and integral over 3000 ticks
    with noise, invalid ticks and a reset (the backend is chosen when a regulator is built)."""
    fast = make()
    with kernels.disabled():
        ref = make()
    calls = []
    name = "delay_robust_damping_update" if isinstance(fast, DelayRobustDamping) else "paper_pd_update"
    real = getattr(controller_kernels, name)

    def spy(*args):
        calls.append(1)
        return real(*args)

    worst = 0.0
    for k, (zmp, com) in enumerate(_realistic_inputs(11, encoder_noise)):
        if k == 1700:
            fast.reset()
            ref.reset()
        setattr(controller_kernels, name, spy)
        try:
            a = fast.update(zmp, com, DT).copy()
        finally:
            setattr(controller_kernels, name, real)
        with kernels.disabled():
            b = ref.update(zmp, com, DT).copy()
        worst = max(worst, float(np.abs(a - b).max()))
        if isinstance(fast, DelayRobustDamping):
            np.testing.assert_allclose(fast.integral, ref.integral, rtol=0, atol=1e-12)
    assert worst <= 1e-10
    assert len(calls) >= 3000 - 4
    assert np.abs(b).max() > 1e-4  # the inputs exercise the regulator
