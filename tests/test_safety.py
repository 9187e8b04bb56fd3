"""Safety: fall detection, the safe state, the watchdog, limits never exceeded, out-of-reach
references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc import kernels
from wbc.controller import SquatReference, default_stack
from wbc.controller.safety import (
    FallDetector,
    RegulatorGate,
    SafetySupervisor,
    Watchdog,
    _outside,
    support_polygon,
)
from wbc.exceptions import SafetyConfigError
from wbc.interface import RobotState
from wbc.model.kinematics import Kinematics
from wbc.scenarios import Push, Scenario, run_scenario

G = 9.81


def test_watchdog_counts_every_overrun():
    dog = Watchdog(0.001, keep=2)
    for k, d in enumerate([0.0002, 0.0015, 0.0009, 0.003, 0.002]):
        dog.note(0.001 * k, d)
    s = dog.summary()
    assert s["overruns"] == 3 and s["first_overruns_s"] == [0.001, 0.003] and s["ticks"] == 5
    assert s["worst_us"] == pytest.approx(3000.0)
    with pytest.raises(SafetyConfigError):
        Watchdog(0.0)


def test_support_polygon_and_distance_outside():
    hull = support_polygon(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]))
    assert len(hull) == 4
    assert _outside(hull, 0.5, 0.5) == pytest.approx(-0.5)
    assert _outside(hull, 1.3, 0.5) == pytest.approx(0.3)


@pytest.fixture(scope="module")
def stance_kin(robot):
    kin = Kinematics(robot)
    kin.update(robot.posture())
    return kin


def _tilted(theta: float) -> np.ndarray:
    """Accelerometer reading at rest with the torso pitched forward by theta."""
    return G * np.array([-math.sin(theta), 0.0, math.cos(theta)])


def test_upright_robot_is_not_falling(robot, stance_kin):
    det = FallDetector(robot, 0.001)
    det.reset(_tilted(0.0))
    for _ in range(200):
        assert det.update(stance_kin, np.zeros(3), _tilted(0.0)) is None
    assert det.com_outside < -0.02  # the CoM is well inside the two soles


def test_leaning_over_the_toes_is_a_fall_before_the_tilt_limit(robot, stance_kin):
    det = FallDetector(robot, 0.001, tau=0.005)
    det.reset(_tilted(0.0))
    reason = None
    for _ in range(200):
        reason = reason or det.update(stance_kin, np.zeros(3), _tilted(0.35))
    assert reason is not None and "CoM" in reason and "support polygon" in reason
    assert det.tilt < det.max_tilt


def test_a_large_torso_tilt_is_a_fall(robot, stance_kin):
    det = FallDetector(robot, 0.001, tau=0.005)
    det.reset(_tilted(0.0))
    reasons = [det.update(stance_kin, np.zeros(3), _tilted(-0.7)) for _ in range(300)]
    assert any(r and "tilt" in r for r in reasons)


def test_the_gyro_alone_tracks_a_fast_fall(robot, stance_kin):
    """No accelerometer correction (free fall): integrating 3 rad/s for 0.2 s is 0.6 rad."""
    det = FallDetector(robot, 0.001)
    det.reset(_tilted(0.0))
    for _ in range(200):
        det.update(stance_kin, np.array([0.0, 3.0, 0.0]), np.zeros(3))
    assert det.tilt == pytest.approx(0.6, abs=0.01)


def test_regulator_gate_fades_out_and_back():
    class Const:
        output = np.zeros(2)

        def reset(self):
            pass

        def update(self, zmp, com, dt):
            return np.array([1.0, -1.0])

    gate = RegulatorGate(Const(), ramp=0.1)
    gate.target = 0.0
    outs = [gate.update(None, np.zeros(3), 0.001)[0] for _ in range(200)]
    assert outs[0] < 1.0 and outs[-1] == 0.0 and np.all(np.diff(outs) <= 0)
    gate.target = 1.0
    assert [gate.update(None, np.zeros(3), 0.001)[0] for _ in range(150)][-1] == 1.0


def test_supervisor_without_checks_gives_the_raw_readings(robot):
    ctrl = default_stack(robot)
    sup = SafetySupervisor(ctrl, checks=False)
    q0 = robot.posture()
    forces = {"left": np.full(4, 10.8), "right": np.full(4, 10.8)}
    sup.reset(RobotState(0.0, q0, np.zeros(28), forces, np.zeros(3), _tilted(0.0)), t=0.0)
    spiked = q0.copy()
    spiked[3] += 0.3
    sup.step(RobotState(0.001, spiked, np.zeros(28), forces, np.zeros(3), _tilted(0.0)))
    assert np.allclose(ctrl.kin.q, spiked) and not sup.faults.events


@pytest.fixture(scope="module")
def knocked_over():
    series: dict = {}
    summary = run_scenario(Scenario("stand", duration=3.0, push=Push(80.0, 0.0, 0.5, 0.3)), None,
                           progress=False, series=series)
    return summary, series["log"]


def test_a_fall_puts_the_controller_in_its_safe_state(knocked_over):
    summary, log = knocked_over
    state = summary["safe_state"]
    assert state is not None and state["time_s"] > 0.5
    assert "held at the last command" in state["action"]
    assert any(f["kind"] == "fall_detected" for f in summary["faults"])
    # detected before the simulator's own criterion (torso tilt > 0.8 rad or height < 60 %)
    assert summary["fall_time_s"] is None or state["time_s"] < summary["fall_time_s"]
    assert not summary["survived"]  # stopped by the supervisor: a failure, fallen or not
    after = log.col("time") > state["time_s"] + 0.01
    qref = np.column_stack([log.col(c) for c in log.columns if c.startswith("qref_")])[after]
    assert after.any() and np.ptp(qref, axis=0).max() == 0.0  # frozen
    assert np.all(log.col("safe_state")[after] == 1)


def test_limits_are_never_exceeded_even_in_a_fall(knocked_over):
    summary, _ = knocked_over
    assert summary["limit_violations"] == 0 and summary["nan_commands"] == 0
    assert summary["watchdog"]["budget_us"] == pytest.approx(1000.0)
    assert summary["watchdog_overruns"] == summary["watchdog"]["overruns"] >= 0


def test_a_squat_beyond_reach_saturates_reports_its_residual_and_does_not_diverge():
    """10 cm down at 1 Hz: the legs cannot follow. The controller keeps every command in its
    limits, reports the CoM residual and never produces NaN."""
    series: dict = {}
    summary = run_scenario(Scenario("squat", duration=1.2, amplitude=0.1, frequency=1.0), None,
                           progress=False, series=series)
    assert summary["nan_commands"] == 0 and summary["limit_violations"] == 0
    assert summary["com_err_max_m"] > 0.02  # the residual: what it could not reach
    log = series["log"]
    assert np.max(log.col("saturated")) > 0
    q = np.column_stack([log.col(c) for c in log.columns if c.startswith("q_")])
    assert np.all(np.isfinite(q))


def test_a_late_tick_is_integrated_over_the_real_elapsed_time(robot):
    ctrl = default_stack(robot)
    q0 = robot.posture()
    ctrl.reset(q0, t=0.0)
    ctrl.step(0.001, q0)
    assert ctrl._ctx.dt == pytest.approx(0.001)
    ctrl.step(0.007, q0)  # five periods missed
    assert ctrl._ctx.dt == pytest.approx(0.006)
    ctrl.step(0.008, q0)
    assert ctrl._ctx.dt == pytest.approx(0.001)


# ----- the compiled paths of the checks ----------------------------------------------------------
@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed")
@pytest.mark.parametrize("theta", [0.0, 0.35, -0.7])
def test_compiled_fall_geometry_matches_numpy(robot, stance_kin, theta):
    """The compiled support check gives the NumPy path's tilt, distance outside and decision."""
    dets = [FallDetector(robot, 0.001, tau=0.005, jit=jit) for jit in (True, False)]
    for det in dets:
        det.reset(_tilted(0.0))
    for k in range(200):
        gyro = np.array([0.0, 0.2 * math.sin(0.05 * k), 0.0])
        fast, ref = (det.update(stance_kin, gyro, _tilted(theta)) for det in dets)
        assert fast == ref
        assert dets[0].tilt == dets[1].tilt
        assert dets[0].com_outside == pytest.approx(dets[1].com_outside, abs=1e-12)
    for loaded in ((True, False), (False, True), (False, False)):
        for det in dets:
            det._tick = det.EVERY - 1
            det.update(stance_kin, np.zeros(3), _tilted(0.0), loaded=loaded)
        assert dets[0].com_outside == pytest.approx(dets[1].com_outside, abs=1e-12)


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed")
def test_compiled_support_check_is_the_same_with_the_imu_pose_already_computed(robot):
    """The IMU's rotation computed inside the support check, or taken from the kinematics'
    cache (another query computed it first): the same decisions, tilt and distance, bit for
    bit, whichever soles are down and across the polygon's rebuilds."""
    kin = Kinematics(robot)
    q0 = robot.posture()
    dets = [FallDetector(robot, 0.001, tau=0.005, jit=True) for _ in range(2)]
    for det in dets:
        det.reset(_tilted(0.0))
    for k in range(600):
        q = q0 + 0.05 * math.sin(0.01 * k)
        gyro = np.array([0.0, 0.3 * math.sin(0.05 * k), 0.0])
        out = []
        for cached, det in enumerate(dets):
            kin.update(q)
            if cached:
                kin.frame_pose(robot.imu_frame)
            out.append((det.update(kin, gyro, _tilted(0.3 * math.sin(0.003 * k))), det.tilt,
                        det.com_outside))
        assert out[0] == out[1]


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed")
def test_compiled_encoder_checks_match_numpy_bit_for_bit(robot):
    """Noise (filtering switched on), a spike, a NaN and a genuine jump through both paths:
    the same joint vectors out and the same fault events."""
    rng = np.random.default_rng(5)
    checks = [SafetySupervisor(default_stack(robot), encoder={"jit": jit}).encoders
              for jit in (True, False)]
    q0 = robot.posture()
    for enc in checks:
        enc.reset(q0)
    knee = robot.joint_index("l_knee")
    for k in range(1500):
        q = q0 + 0.05 * math.sin(0.002 * k) + (rng.normal(0.0, 1e-3, robot.n) if k > 300 else 0.0)
        if k == 200:
            q[knee] += 0.3  # a spike
        if k == 250:
            q[3] = np.nan
        if k >= 1200:
            q[knee] += 0.2  # a genuine jump, accepted again after a while
        outs = [enc.update(0.001 * k, q).copy() for enc in checks]
        assert np.array_equal(outs[0], outs[1])
    assert checks[0].filtering and checks[1].filtering
    kinds = [[(e.kind, e.source, e.time_s) for e in enc.log.events] for enc in checks]
    assert kinds[0] == kinds[1] and {"encoder_spike", "encoder_nonfinite", "encoder_noise"} <= {
        k for k, _, _ in kinds[0]}
    np.testing.assert_array_equal(checks[0].noise_std, checks[1].noise_std)


@pytest.mark.parametrize("zmp", ["damping", "paper"])
def test_encoder_noise_fades_the_regulator_out_and_low_passes_the_readings(robot, zmp):
    """Under encoder noise (2 mrad) every ZMP regulator is faded out (its damping or derivative
    would differentiate the noise) and the readings are low-passed (docs/robustness.md)."""
    sup = SafetySupervisor(default_stack(robot, zmp=zmp))
    rng = np.random.default_rng(2)
    q0 = robot.posture()
    forces = {"left": np.full(4, 10.8), "right": np.full(4, 10.8)}
    state = RobotState(0.0, q0, np.zeros(robot.n), forces, np.zeros(3), _tilted(0.0))
    sup.reset(state, t=0.0)
    for k in range(1, 400):
        q = q0 + rng.normal(0.0, 2e-3, robot.n)
        sup.step(RobotState(0.001 * k, q, np.zeros(robot.n), forces, np.zeros(3), _tilted(0.0)))
    event = next(e for e in sup.faults.events if e.kind == "encoder_noise")
    assert sup.encoders.filtering
    assert sup.gate.target == 0.0 and sup.gate.scale < 1.0
    assert not np.allclose(sup.controller.kin.q, q)  # low-passed
    assert "low-passed" in event.fallback and "faded out" in event.fallback


def _delayed_run(robot, lag: int, nominal: int, ticks: int = 600) -> SafetySupervisor:
    """A supervised kinematic loop whose servos hold the command sent ``lag`` ticks ago (its
    encoders read that command exactly: the noise check, which reads the loop's steps as
    noise, is set out of the way)."""
    ctrl = default_stack(robot)
    sup = SafetySupervisor(ctrl, nominal_delay=nominal, encoder={"noise_threshold": 1.0})
    q = robot.posture()
    forces = {"left": np.full(4, 10.8), "right": np.full(4, 10.8)}
    sup.reset(RobotState(0.0, q, np.zeros(robot.n), forces, np.zeros(3), _tilted(0.0)), t=0.0)
    com = ctrl.task("com")  # a moving CoM target: every command differs from the last
    com.reference = SquatReference(com.desired, 0.005, 1.0, t0=0.0)
    sent = [sup.q_ref.copy()] * (lag + 1)
    for k in range(1, ticks):
        echo = sent[-1 - lag]
        q_ref = sup.step(RobotState(0.001 * k, q, np.zeros(robot.n), forces, np.zeros(3),
                                    _tilted(0.0)), echo=echo)
        sent.append(q_ref.copy())
        q = echo
    return sup


def test_the_nominal_delay_is_expected_and_a_delay_within_the_margin_keeps_the_regulator(robot):
    """The plant's nominal delay (2 ticks) is no fault; 3 more ticks are reported but lie within
    the default regulator's delay margin (6), so it stays on; 8 beyond the nominal fade it out."""
    nominal = _delayed_run(robot, lag=2, nominal=2)
    assert not [e for e in nominal.faults.events if e.kind == "control_delay"]
    assert nominal.gate.target == 1.0
    within = _delayed_run(robot, lag=5, nominal=2)
    event = next(e for e in within.faults.events if e.kind == "control_delay")
    assert "within the ZMP regulator's delay margin" in event.fallback
    assert within.gate.target == 1.0 and within.gate.scale == 1.0
    beyond = _delayed_run(robot, lag=10, nominal=2)
    event = next(e for e in beyond.faults.events if e.kind == "control_delay")
    assert "faded out" in event.fallback and beyond.gate.target == 0.0


def test_nominal_delay_must_be_a_tick_count(robot):
    for bad in (-1, 1.5, "2"):
        with pytest.raises(SafetyConfigError, match="nominal_delay"):
            SafetySupervisor(default_stack(robot), nominal_delay=bad)
