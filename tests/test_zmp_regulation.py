"""Tests of the ZMP regulators (``wbc.controller.zmp_regulation``): the paper's filtered PD and
the CoM-velocity damping plus clamped leaky integral, fed with measurements built by
``wbc.sensing.ZmpEstimator`` from chosen sole forces.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest

from wbc import kernels
from wbc.controller import (
    REGULATORS,
    PaperPD,
    VelocityDampingIntegral,
    ZmpRegulator,
    make_regulator,
)
from wbc.controller.zmp_regulation import ComVelocityObserver, _NoiseMeter
from wbc.exceptions import InvalidGain
from wbc.sensing import HOAP3_SENSOR_XY, FilteredDerivative, ZmpEstimator, ZmpMeasurement, lowpass_alpha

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


# ----- VelocityDampingIntegral -----------------------------------------------------------
@pytest.mark.parametrize("kv", [0.8, 0.3])
def test_damping_gives_minus_kv_times_com_velocity(kv):
    reg = VelocityDampingIntegral(kv=kv, ki=5.0, dt=DT)
    v = np.array([0.05, -0.02, 0.3])  # z is ignored
    c0 = np.array([0.01, -0.06, 0.30])
    for k in range(1000):  # 20 Hz filter: settled after ~10 time constants (80 ms)
        out = reg.update(None, c0 + v * k * DT, DT)
    np.testing.assert_allclose(out, -kv * v[:2], rtol=1e-9)
    np.testing.assert_array_equal(reg.integral, 0.0)


def test_damping_of_a_still_com_is_zero():
    reg = VelocityDampingIntegral(dt=DT)
    for _ in range(10):
        out = reg.update(None, np.array([0.01, 0.02, 0.3]), DT)
    np.testing.assert_array_equal(out, 0.0)


def test_integral_grows_at_ki_times_error_and_stops_at_ell_max(estimator):
    ki, tau, ell_max = 5.0, 5.0, 0.01
    reg = VelocityDampingIntegral(kv=0.0, ki=ki, tau=tau, ell_max=ell_max, dt=DT)
    m = front_heavy(estimator, 0.01)  # ε = (−0.01, 0): ki·ε·τ = −0.25 m ≫ ell_max
    com = np.zeros(3)
    ell = np.array([reg.update(m, com, DT)[0] for _ in range(1000)])
    k = np.arange(1, 1001)
    unclamped = ki * m.error[0] * tau * (1.0 - (1.0 - DT / tau) ** k)
    # rate ki·ε (the leaky-integral recursion exactly) until the clamp, then held at −ell_max
    np.testing.assert_allclose(ell, np.maximum(unclamped, -ell_max), rtol=1e-9, atol=1e-15)
    assert (ell[9] - ell[0]) / (9 * DT) == pytest.approx(ki * m.error[0], rel=2e-3)
    assert ell.min() >= -ell_max
    assert ell[-1] == -ell_max
    # reached at t = −τ ln(1 − ell_max/(ki |ε| τ)) = 0.204 s (0.2 s without the leak)
    t_clamp = -tau * math.log(1.0 - ell_max / (ki * 0.01 * tau))
    assert np.argmax(ell <= -ell_max) + 1 == pytest.approx(t_clamp / DT, abs=1.5)


def test_integral_below_the_clamp_settles_at_ki_eps_tau(estimator):
    ki, tau = 2.0, 0.2
    reg = VelocityDampingIntegral(kv=0.0, ki=ki, tau=tau, ell_max=0.01, dt=DT)
    m = front_heavy(estimator, -0.005)  # ε = +5 mm: ki ε τ = 2 mm < ell_max
    for _ in range(4000):
        out = reg.update(m, np.zeros(3), DT)
    assert out[0] == pytest.approx(ki * 0.005 * tau, rel=1e-6)


def test_integral_leaks_with_time_constant_tau(estimator):
    tau = 0.5
    reg = VelocityDampingIntegral(kv=0.0, ki=5.0, tau=tau, ell_max=0.01, dt=DT)
    m = front_heavy(estimator, 0.01)
    for _ in range(1000):
        reg.update(m, np.zeros(3), DT)
    start = reg.integral[0]
    assert start == -0.01
    n = int(tau / DT)
    seq = np.array([reg.update(None, np.zeros(3), DT)[0] for _ in range(3 * n)])
    np.testing.assert_allclose(seq, start * (1.0 - DT / tau) ** np.arange(1, 3 * n + 1), rtol=1e-9)
    assert seq[n - 1] == pytest.approx(start * math.exp(-1), rel=2e-3)
    # an unloaded (invalid) measurement leaks the same way as no measurement
    reg2 = VelocityDampingIntegral(kv=0.0, ki=5.0, tau=tau, ell_max=0.01, dt=DT)
    for _ in range(1000):
        reg2.update(m, np.zeros(3), DT)
    seq2 = np.array([reg2.update(unloaded(estimator), np.zeros(3), DT)[0] for _ in range(3 * n)])
    np.testing.assert_allclose(seq2, seq, rtol=1e-12)


def test_damping_and_integral_add_up(estimator):
    reg = VelocityDampingIntegral(kv=0.8, ki=5.0, tau=5.0, ell_max=0.01, dt=DT)
    v = np.array([0.02, 0.01, 0.0])
    m = front_heavy(estimator, 0.002)
    for k in range(2000):
        out = reg.update(m, v * k * DT, DT)
    np.testing.assert_allclose(out, -0.8 * v[:2] + reg.integral, rtol=1e-9)
    assert reg.integral[0] < 0 and reg.integral[1] == 0.0


def test_damping_reset_clears_filter_and_integral(estimator):
    reg = VelocityDampingIntegral(ki=5.0, dt=DT)
    m = front_heavy(estimator, 0.01)
    for k in range(200):
        reg.update(m, np.array([0.001 * k, 0.0, 0.3]), DT)
    assert np.any(reg.integral != 0) and np.any(reg.output != 0)
    reg.reset()
    np.testing.assert_array_equal(reg.integral, 0.0)
    np.testing.assert_array_equal(reg.output, 0.0)
    np.testing.assert_array_equal(reg.update(None, np.array([5.0, 5.0, 0.3]), DT), 0.0)


# ----- bad gains and construction --------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs",
    [
        {"kv": -0.1},
        {"kv": float("nan")},
        {"ki": -1.0},
        {"ki": float("inf")},
        {"tau": 0.0},
        {"tau": -5.0},
        {"tau": float("nan")},
        {"ell_max": -0.01},
        {"kv": "fast"},
        {"dt": 0.0},
        {"velocity_cutoff_hz": 0.0},
    ],
)
def test_damping_regulator_bad_gains_raise(kwargs):
    with pytest.raises(InvalidGain):
        VelocityDampingIntegral(**kwargs)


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


def test_make_regulator_by_name():
    assert REGULATORS == ("off", "paper", "damping")
    assert make_regulator("off") is None
    paper = make_regulator("paper", kp=-0.2, kd=0.01)
    assert isinstance(paper, PaperPD) and (paper.kp, paper.kd) == (-0.2, 0.01)
    damping = make_regulator("damping", dt=0.002, kv=0.5, tau=3.0)
    assert isinstance(damping, VelocityDampingIntegral) and isinstance(damping, ZmpRegulator)
    assert (damping.kv, damping.tau, damping.dt) == (0.5, 3.0, 0.002)


def test_make_regulator_unknown_name_lists_the_choices():
    with pytest.raises(InvalidGain, match="off, paper, damping"):
        make_regulator("pid")
    with pytest.raises(InvalidGain, match=r"unknown gain\(s\) kp for the 'damping'.*kv, ki"):
        make_regulator("damping", kp=1.0)  # a PaperPD gain is not a damping gain
    with pytest.raises(InvalidGain, match=r"unknown gain\(s\) kv for the 'paper'.*kp, kd"):
        make_regulator("paper", kv=1.0)


# ----- encoder noise: the CoM velocity observer and the noise switch ---------------------
def _pendulum(seconds: float = 3.0, height: float = 0.3, seed: int = 0):
    """A linear-inverted-pendulum sway c(t) with the ZMP p(t) that drives it (c̈ = ω²(c − p)),
    and the weighted ZMP error ε = −p (sole centre at 0)."""
    w2 = 9.81 / height
    n = int(seconds / DT)
    t = np.arange(n) * DT
    c = np.zeros((n, 2))
    c[:, 0] = 0.004 * np.sin(2 * np.pi * 1.2 * t)
    c[:, 1] = 0.002 * np.sin(2 * np.pi * 0.7 * t + 0.3)
    acc = np.zeros_like(c)
    acc[:, 0] = -(2 * np.pi * 1.2) ** 2 * c[:, 0]
    acc[:, 1] = -(2 * np.pi * 0.7) ** 2 * c[:, 1]
    p = c - acc / w2
    vel = np.zeros_like(c)
    vel[:, 0] = 0.004 * 2 * np.pi * 1.2 * np.cos(2 * np.pi * 1.2 * t)
    vel[:, 1] = 0.002 * 2 * np.pi * 0.7 * np.cos(2 * np.pi * 0.7 * t + 0.3)
    return t, c, -p, vel, height


def test_observer_velocity_beats_the_filtered_derivative_under_encoder_noise():
    t, c, eps, vel, h = _pendulum()
    rng = np.random.default_rng(1)
    noisy = c + rng.normal(0.0, 1.5e-4, c.shape)  # ≈ 0.5 mrad encoders on a 0.3 m lever
    late = t > 1.0

    def noise_in(make, signal):  # the part of the velocity estimate due to the noise alone
        noisy_filter, clean_filter = make(), make()
        a = np.array([noisy_filter(x, e) for x, e in zip(signal, eps, strict=True)])
        b = np.array([clean_filter(x, e) for x, e in zip(c, eps, strict=True)])
        return np.sqrt(np.mean((a[late] - b[late]) ** 2))

    def derivative():
        d = FilteredDerivative(20.0, DT, 2)
        return lambda x, e: d.update(x).copy()

    def observer(model):
        def make():
            o = ComVelocityObserver(2.0, DT, zmp_model=model)
            return lambda x, e: o.update(np.array([*x, h]), e, DT).copy()
        return make

    raw = noise_in(derivative, noisy)
    assert raw > 0.01  # ≈ 20 mm/s: the 20 Hz derivative of 0.15 mm of noise
    assert noise_in(observer(False), noisy) < raw / 10
    assert noise_in(observer(True), noisy) < raw / 10
    # noise-free: with the model term it stays close (no lag from the low cut-off) ...
    obs = ComVelocityObserver(2.0, DT, zmp_model=True)
    clean = np.array([obs.update(np.array([*x, h]), e, DT).copy() for x, e in zip(c, eps, strict=True)])
    assert np.abs(clean[late] - vel[late]).max() < 1e-3
    # ... without it the 1.2 Hz sway is followed with the lag of a 2 Hz filter
    obs = ComVelocityObserver(2.0, DT)
    lagging = np.array([obs.update(np.array([*x, h]), e, DT).copy() for x, e in zip(c, eps, strict=True)])
    assert 1e-3 < np.abs(lagging[late] - vel[late]).max() < 0.03


def _feet_for_zmp(zmp_xy, total: float = 40.0):
    """Both feet's sensor forces with each foot's ZMP at ``zmp_xy`` [m] (its own frame)."""
    s = HOAP3_SENSOR_XY
    A = np.vstack([np.ones(len(s)), s.T])
    f = np.linalg.lstsq(A, total * np.array([1.0, *zmp_xy]), rcond=None)[0]
    return f, f.copy()


def test_noise_switch_hands_the_damping_to_the_observer_only_with_encoder_noise():
    t, c, eps, _, h = _pendulum()
    rng = np.random.default_rng(2)
    noisy = c + rng.normal(0.0, 1.5e-4, c.shape)
    estimator = ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY)
    m = front_heavy(estimator, 0.0)

    _, _, eps, _, _ = _pendulum()
    late = t > 1.0

    def run(signal, **kw):
        reg = VelocityDampingIntegral(dt=DT, **kw)  # ki = 0: the output is −kv v̂
        out = np.array([reg.update(m_k, np.array([*x, h]), DT).copy()
                        for x, m_k in zip(signal, measurements, strict=True)])
        return reg, out[late]

    measurements = [m] * len(t)
    reg, out_clean = run(c)
    assert reg.noise_weight == 0.0
    # clean: exactly the filtered-derivative damping (the observer is not used)
    _, out_plain = run(c, observer_hz=None)
    np.testing.assert_array_equal(out_clean, out_plain)
    # noisy: the switch goes to the observer (with the sway's own ZMP) and kv_noisy
    measurements = [estimator.update(*_feet_for_zmp(-e)) for e in eps]
    reg, out_noisy = run(noisy)
    assert reg.noise_weight == 1.0
    _, out_raw = run(noisy, observer_hz=None)
    # the injection's noise (what jitters the CoM reference) drops by more than 30 times
    assert np.std(np.diff(out_noisy, axis=0)) < np.std(np.diff(out_raw, axis=0)) / 30
    assert np.abs(out_noisy).max() < 0.4 * 0.05  # kv_noisy · (sway velocity + margin)


def test_noise_meter_reads_white_noise_and_ignores_motion_and_single_jumps():
    rng = np.random.default_rng(3)
    meter = _NoiseMeter(DT)
    for x in rng.normal(0.0, 5e-6, (3000, 2)):  # in the switch's band (3e-6 to 7e-6 m)
        sigma = meter.update(x)
    assert sigma == pytest.approx(5e-6, rel=0.15)
    meter = _NoiseMeter(DT)
    t = np.arange(3000) * DT
    for k in range(3000):  # a fast but smooth sway, then one 5 mm jump
        x = np.array([0.01 * np.sin(2 * np.pi * 2 * t[k]), 0.0]) + (0.005 if k >= 2500 else 0.0)
        sigma = meter.update(x)
        assert sigma < VelocityDampingIntegral().noise_band[0]


def test_observer_and_switch_bad_settings_raise():
    with pytest.raises(InvalidGain):
        ComVelocityObserver(0.0)
    with pytest.raises(InvalidGain):
        VelocityDampingIntegral(noise_band=(6e-5, 2e-5))
    with pytest.raises(InvalidGain):
        VelocityDampingIntegral(kv_noisy=-1.0)


# ----- the ZMP-rate term, gains as attributes, the compiled update -----------------------
def test_zmp_rate_term_is_the_paper_pds_derivative(estimator):
    """kd injects kd · d/dt LP(ε) through the same filters as ``PaperPD``'s derivative term."""
    reg = VelocityDampingIntegral(kv=0.0, ki=0.0, kd=0.1, dt=DT)
    pd = PaperPD(kp=0.0, kd=0.1, dt=DT)
    com = np.array([0.0, 0.0, 0.3])
    out, ref = [], []
    for k in range(1500):
        m = front_heavy(estimator, 0.02 * min(k * DT / 0.5, 1.0))  # a ramp, then held
        out.append(reg.update(m, com, DT)[0])
        ref.append(pd.update(m, com, DT)[0])
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-15)
    # the ramp's error rate is −0.04 m/s: the term leans back (negative) while the ZMP moves
    assert min(out) < -0.6 * 0.1 * 0.04 and abs(out[-1]) < 0.1 * abs(min(out))


def test_gains_are_checked_when_assigned():
    reg = VelocityDampingIntegral()
    reg.kv, reg.kd, reg.tau = 1.5, -0.02, 2.0
    assert (reg.kv, reg.kd, reg.tau) == (1.5, -0.02, 2.0)
    for name, value in (("kv", -1.0), ("ki", float("nan")), ("tau", 0.0), ("kd", "x")):
        with pytest.raises(InvalidGain):
            setattr(reg, name, value)
    with pytest.raises(InvalidGain):
        PaperPD().kp = float("inf")


def test_integral_and_rate_terms_fade_out_under_encoder_noise(estimator):
    """Above the noise band the integral and the ZMP-rate term use ki_noisy, kd_noisy (0):
    with the observer's lag they would drive a limit cycle. The integral then only leaks."""
    rng = np.random.default_rng(7)
    reg = VelocityDampingIntegral(ki=5.0, kd=0.1, dt=DT)
    m = front_heavy(estimator, 0.01)

    def tick():
        return reg.update(m, np.array([0.0, 0.0, 0.3]) + rng.normal(0.0, 2e-4, 3), DT)

    for _ in range(1000):
        tick()
    assert reg.noise_weight == 1.0
    start = reg.integral[0]
    assert start < 0.0  # it integrated while the noise meter was rising
    weights = []
    for _ in range(500):
        tick()
        weights.append(reg.noise_weight)
    assert min(weights) == 1.0
    assert reg.integral[0] == pytest.approx(start * (1.0 - DT / reg.tau) ** 500, rel=1e-9)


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
@pytest.mark.parametrize("encoder_noise", [0.0, 5e-6, 2e-4], ids=["clean", "in_band", "noisy"])
@pytest.mark.parametrize("make", [
    lambda: VelocityDampingIntegral(ki=5.0, kd=0.1, ell_max=0.015),
    lambda: VelocityDampingIntegral(),
    lambda: VelocityDampingIntegral(kd=-0.05, observer_hz=None),
    lambda: VelocityDampingIntegral(ki=15.0, kd=0.1, ell_max=0.0175, tau=0.5, axes=(1.0, 0.0),
                                    gate_level=0.0015, gate_hold=0.05, tau_off=0.1),
    lambda: PaperPD(),
], ids=["all_terms", "default", "no_observer", "gated", "paper"])
def test_compiled_update_matches_the_numpy_path(make, encoder_noise):
    """One compiled call per tick (after the filters are initialised) gives the NumPy path's
    output, integral and noise weight over 3000 ticks with noise, invalid ticks and a reset."""
    fast, ref = make(), make()
    if isinstance(fast, VelocityDampingIntegral) and fast.observer is not None:
        fast.observer.zmp_model = ref.observer.zmp_model = encoder_noise == 5e-6
    calls = []
    real = kernels.damping_update if isinstance(fast, VelocityDampingIntegral) else kernels.paper_pd_update

    def spy(*args):
        calls.append(1)
        return real(*args)

    worst = 0.0
    for k, (zmp, com) in enumerate(_realistic_inputs(11, encoder_noise)):
        if k == 1700:
            fast.reset()
            ref.reset()
        name = "damping_update" if real is kernels.damping_update else "paper_pd_update"
        setattr(kernels, name, spy)
        try:
            a = fast.update(zmp, com, DT).copy()
        finally:
            setattr(kernels, name, real)
        with kernels.disabled():
            b = ref.update(zmp, com, DT).copy()
        worst = max(worst, float(np.abs(a - b).max()))
        if isinstance(fast, VelocityDampingIntegral):
            assert fast.noise_weight == pytest.approx(ref.noise_weight, abs=1e-12)
            np.testing.assert_allclose(fast.integral, ref.integral, rtol=0, atol=1e-12)
    assert worst <= 1e-10
    assert len(calls) >= 3000 - 4  # all but the first tick(s) after construction and reset
    assert np.abs(b).max() > 1e-4  # the inputs exercise the regulator


@pytest.mark.skipif(not kernels.ENABLED, reason="compiled kernels off")
def test_rate_term_switched_on_while_running_matches_the_numpy_path():
    """The ZMP-rate filters run only while kd or kd_noisy is set; switched on mid-run they
    start from their first sample on both paths."""
    fast, ref, plain = (VelocityDampingIntegral() for _ in range(3))
    worst, rate = 0.0, 0.0
    for k, (zmp, com) in enumerate(_realistic_inputs(12, 0.0, ticks=2000)):
        if k == 800:
            fast.kd = ref.kd = 0.1
            assert not fast._error.initialised
        a = fast.update(zmp, com, DT).copy()
        with kernels.disabled():
            b = ref.update(zmp, com, DT).copy()
        worst = max(worst, float(np.abs(a - b).max()))
        rate = max(rate, float(np.abs(a - plain.update(zmp, com, DT)).max()))
    assert fast._error.initialised and worst <= 1e-10
    assert rate > 1e-4  # the term is on after the switch (0.1 s × the sway's ZMP rate)


# ----- the sustained-push gate -------------------------------------------------------------
class _Zmp:
    """A ZMP measurement with a given weighted error (what the regulator reads)."""

    def __init__(self, ex: float, ey: float = 0.0):
        self.error, self.valid = np.array([ex, ey]), True


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "numpy"])
def test_gated_integral_opens_beyond_the_level_holds_closed_and_bleeds(compiled):
    """The integral integrates only while |ε| > gate_level; after ε falls back below it the
    gate stays closed gate_hold (an opposite error does not integrate) and the integral
    bleeds off with tau_off; then it opens again."""
    ki, tau, tau_off, hold = 15.0, 0.5, 0.1, 0.05
    reg = VelocityDampingIntegral(kv=0.0, ki=ki, tau=tau, ell_max=0.02, gate_level=0.025,
                                  gate_hold=hold, tau_off=tau_off, dt=DT)
    com = np.zeros(3)

    def run(zmp, ticks):
        with kernels.disabled() if not compiled else contextlib.nullcontext():
            return np.array([reg.update(zmp, com, DT)[0] for _ in range(ticks)])

    np.testing.assert_array_equal(run(_Zmp(-0.02), 200), 0.0)  # sway below the level
    ell = run(_Zmp(-0.03), 20)  # beyond: ℓ_k = (1 − dt/τ) ℓ_{k−1} + ki dt ε
    expect = [0.0]
    for _ in range(20):
        expect.append(expect[-1] - expect[-1] * (DT / tau) + (ki * DT) * -0.03)
    np.testing.assert_allclose(ell, expect[1:], rtol=1e-12)
    start = ell[-1]
    n = int(hold / DT) - 1
    # back below the level for a tick, then the swing back within the hold: bleeds only
    back = np.concatenate([run(_Zmp(0.0), 1), run(_Zmp(0.03), n)])
    np.testing.assert_allclose(back, start * (1.0 - DT / tau_off) ** np.arange(1, n + 2),
                               rtol=1e-9)
    assert back[-1] < 0.0
    later = run(_Zmp(0.03), 3)  # open again after the hold
    assert later[2] == pytest.approx(later[1] - later[1] * DT / tau + ki * DT * 0.03, rel=1e-12)


def test_axes_scale_the_integral_and_rate_terms_per_axis():
    """axes=(1, 0): ki and kd act on x only; the default (1, 1) and no gate is the
    regulator as before, to the bit."""
    both = VelocityDampingIntegral(kv=0.0, ki=5.0, kd=0.1)
    plain = VelocityDampingIntegral(kv=0.0, ki=5.0, kd=0.1, axes=(1.0, 1.0), gate_level=0.0)
    x_only = VelocityDampingIntegral(kv=0.0, ki=5.0, kd=0.1, axes=(1.0, 0.0))
    com = np.zeros(3)
    for k in range(300):
        z = _Zmp(-0.01 * math.sin(0.01 * k), 0.008 * math.cos(0.02 * k))
        a, b, c = (r.update(z, com, DT).copy() for r in (both, plain, x_only))
        np.testing.assert_array_equal(a, b)
        assert c[0] == a[0] and c[1] == 0.0
    assert abs(a[1]) > 1e-4 and x_only.integral[1] == 0.0


@pytest.mark.parametrize("kwargs", [{"axes": (1.0, -1.0)}, {"axes": (float("nan"), 1.0)},
                                    {"gate_level": -0.01}, {"gate_hold": float("inf")},
                                    {"tau_off": 0.0}])
def test_gate_bad_settings_raise(kwargs):
    with pytest.raises(InvalidGain):
        VelocityDampingIntegral(**kwargs)
