"""The controller-side plausibility checks on synthetic readings: each check fires on its fault
and stays quiet on the look-alike that is not one (a lifted corner, single support, a sideways
push, real motion)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.exceptions import SafetyConfigError
from wbc.sensing.plausibility import (
    EncoderPlausibility,
    FaultLog,
    ForcePlausibility,
    LatencyMonitor,
)

WEIGHT = 86.5
RNG = np.random.default_rng(0)


def standing(w_left: float = 0.5 * WEIGHT, w_right: float = 0.5 * WEIGHT, noise: float = 0.2):
    """Four readings per foot summing to the given loads, with noise."""
    base_l = np.array([0.34, 0.16, 0.34, 0.16]) * w_left
    base_r = np.array([0.16, 0.34, 0.16, 0.34]) * w_right
    return {"left": base_l + RNG.normal(0, noise, 4), "right": base_r + RNG.normal(0, noise, 4)}


def feed(check, make, ticks, alpha=0.5, t0=0.0):
    out = None
    for k in range(ticks):
        out = check.update(t0 + 0.001 * k, make(), alpha)
    return out


def kinds(log: FaultLog) -> set[str]:
    return {e.kind for e in log.events}


def test_healthy_noisy_readings_raise_nothing():
    check = ForcePlausibility(WEIGHT)
    out = feed(check, standing, 2000)
    assert not check.log.events and out is not None and not any(check.dropped.values())


def test_a_stuck_channel_is_found_and_its_foot_dropped():
    check = ForcePlausibility(WEIGHT)
    feed(check, standing, 100)

    def stuck():
        f = standing()
        f["left"][1] = 7.0
        return f

    out = feed(check, stuck, 200, t0=0.1)
    (event,) = check.log.events
    assert event.kind == "force_stuck" and event.source == "left ch1"
    assert 0.19 <= event.time_s <= 0.21
    assert np.all(out["left"] == 0.0) and np.all(out["right"] > 0.0)


def test_a_zeroed_loaded_channel_is_found_from_the_weight():
    check = ForcePlausibility(WEIGHT)

    def zeroed():
        f = standing()
        f["left"][0] = 0.0  # it carried 0.34 * 43 N = 14.7 N
        return f

    out = feed(check, zeroed, 600)
    assert kinds(check.log) == {"force_zero"}
    assert check.log.events[0].source == "left ch0"
    assert np.all(out["left"] == 0.0)


def test_a_lifted_corner_is_not_a_fault():
    """A foot rocking onto three sensors: one reads 0 but the total is still the weight."""
    check = ForcePlausibility(WEIGHT)

    def rocking():
        f = standing()
        f["left"] = np.array([0.0, 20.0, 13.25, 10.0])
        return f

    feed(check, rocking, 1000)
    assert not check.log.events


def test_a_dead_foot_is_found_but_single_support_is_not():
    dead = ForcePlausibility(WEIGHT)
    feed(dead, lambda: {"left": np.zeros(4), "right": standing()["right"]}, 500)
    assert kinds(dead.log) == {"foot_dead"} and dead.dropped["left"]
    single = ForcePlausibility(WEIGHT)  # all the weight on the right foot: consistent
    feed(single, lambda: {"left": np.zeros(4), "right": standing(0.0, WEIGHT)["right"]}, 500,
         alpha=0.0)
    assert not single.log.events


def test_swapped_feet_are_found_only_when_the_weight_is_off_the_middle():
    check = ForcePlausibility(WEIGHT)
    # the CoM predicts 70 % on the left foot; the readings say 30 %: exactly the swap
    feed(check, lambda: standing(0.3 * WEIGHT, 0.7 * WEIGHT), 1000, alpha=0.7)
    assert kinds(check.log) == {"feet_swapped"}
    assert check.dropped["left"] and check.dropped["right"]
    centred = ForcePlausibility(WEIGHT)  # a sideways push: load shifted, the CoM still central
    feed(centred, lambda: standing(0.1 * WEIGHT, 0.9 * WEIGHT), 1000, alpha=0.5)
    assert not centred.log.events


def test_non_finite_readings_drop_the_foot_at_once_and_recover():
    check = ForcePlausibility(WEIGHT)

    def nan():
        f = standing()
        f["right"][2] = math.nan
        return f

    out = check.update(0.0, nan(), 0.5)
    assert np.all(out["right"] == 0.0) and kinds(check.log) == {"force_invalid"}
    out = feed(check, standing, 600, t0=0.001)
    assert not check.dropped["right"] and check.log.events[0].cleared_s is not None


def test_slightly_negative_noise_is_passed_on_as_zero():
    check = ForcePlausibility(WEIGHT)
    f = standing()
    f["left"][1] = -1.2
    out = check.update(0.0, f, 0.5)
    assert out["left"][1] == 0.0 and not check.log.events
    f["left"][1] = -5.0
    out = check.update(0.001, f, 0.5)
    assert np.all(out["left"] == 0.0) and kinds(check.log) == {"force_invalid"}


def test_bad_thresholds_are_refused():
    with pytest.raises(SafetyConfigError):
        ForcePlausibility(-1.0)
    with pytest.raises(SafetyConfigError):
        ForcePlausibility(WEIGHT, total_low=1.5)
    with pytest.raises(SafetyConfigError):
        EncoderPlausibility(np.array([1.0, -1.0]))


# --- encoders -----------------------------------------------------------------------------------


@pytest.fixture
def encoders():
    check = EncoderPlausibility(np.full(3, 4.76), 0.001, ("a", "b", "c"))
    check.reset(np.zeros(3))
    return check


def test_a_spike_is_rejected_and_the_last_value_used(encoders):
    for k in range(10):
        encoders.update(0.001 * k, np.full(3, 0.001 * k))  # 1 rad/s: plausible
    out = encoders.update(0.010, np.array([0.010, 0.3, 0.010]))
    assert out[1] == pytest.approx(0.009) and out[0] == 0.010
    assert [(e.kind, e.source) for e in encoders.log.events] == [("encoder_spike", "b")]


def test_a_real_jump_is_accepted_once_the_joint_could_have_moved_that_far(encoders):
    out = None
    for k in range(60):
        out = encoders.update(0.001 * k, np.array([0.0, 0.2, 0.0]))
    assert out[1] == 0.2  # 0.2 rad at 1.5 x 4.76 rad/s is reached in ~28 ms


def test_nan_encoder_keeps_the_last_value(encoders):
    out = encoders.update(0.0, np.array([0.0, math.nan, 0.0]))
    assert out[1] == 0.0 and encoders.log.events[0].kind == "encoder_nonfinite"


def test_encoder_noise_is_estimated_and_filtered(encoders):
    rng = np.random.default_rng(1)
    for k in range(300):
        encoders.update(0.001 * k, rng.normal(0, 1e-5, 3))
    assert not encoders.log.events and not encoders.filtering
    for k in range(300, 600):
        out = encoders.update(0.001 * k, rng.normal(0, 3e-3, 3))
    assert encoders.filtering and kinds(encoders.log) == {"encoder_noise"}
    assert encoders.noise_std.max() == pytest.approx(3e-3, rel=0.35)
    assert np.abs(out).max() < 3e-3  # low-passed


def test_smooth_fast_motion_is_not_noise(encoders):
    for k in range(2000):
        t = 0.001 * k
        encoders.update(t, np.full(3, 0.3 * math.sin(2 * math.pi * 2.0 * t)))  # 3.8 rad/s peak
    assert not encoders.log.events


# --- command latency ------------------------------------------------------------------------------


def test_latency_monitor_finds_a_delay_of_three_ticks():
    mon = LatencyMonitor(2)
    history = [np.array([k, -k], dtype=float) for k in range(200)]
    for k in range(100):  # the servos hold what was sent last tick: no fault
        mon.sent(history[k])
        mon.update(0.001 * k, history[k])
    assert not mon.log.events
    for k in range(100, 200):
        mon.sent(history[k])
        mon.update(0.001 * k, history[k - 3])
    assert mon.lag == 3 and mon.log.events[0].kind == "control_delay"


def test_fault_log_opens_one_event_per_appearance():
    log = FaultLog()
    for k in range(5):
        log.report(0.1 * k, "x", "s", "d", "f")
    log.clear(1.0, "x", "s")
    log.report(2.0, "x", "s", "d", "f")
    assert [(e.time_s, e.count, e.cleared_s) for e in log.events] == [(0.0, 5, 1.0), (2.0, 1, None)]
    assert log.to_list()[0]["kind"] == "x"
