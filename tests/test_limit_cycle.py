"""Tests of the online limit-cycle detection (``wbc.sensing.limit_cycle``) and of the safety
supervisor's answer to it."""

from __future__ import annotations

import math

import numpy as np

from wbc.scenarios import Scenario, run_scenario
from wbc.sensing.faultlog import FaultLog
from wbc.sensing.limit_cycle import LimitCycleMonitor
from wbc.sim.faults import parse_fault

DT = 0.001
WEIGHT = 86.5


class _Zmp:
    """What the monitor reads of a `ZmpMeasurement`."""

    def __init__(self, left, right, w_left, w_right):
        self.zmp_left, self.zmp_right = np.array(left), np.array(right)
        self.w_left, self.w_right = w_left, w_right
        self.left_valid = self.right_valid = True


def _feed(signal, seconds: float = 3.0) -> tuple[LimitCycleMonitor, float | None]:
    """Run a monitor on ``signal(t) -> (zmp_x, load_difference)`` (both feet alike); returns
    it and the time the limit cycle was first reported."""
    mon = LimitCycleMonitor(WEIGHT, DT, log=FaultLog())
    first = None
    for k in range(int(seconds / DT)):
        t = k * DT
        x, dw = signal(t)
        w = 0.5 * WEIGHT
        if mon.update(t, _Zmp([x, 0.001], [x, -0.001], w + dw / 2, w - dw / 2)) and first is None:
            first = t
    return mon, first


def test_a_28_hz_rocking_is_reported_after_the_confirmation_time():
    mon, first = _feed(lambda t: (0.01 * math.sin(2 * math.pi * 28 * t) if t > 1.0 else 0.0, 0.0))
    assert first is not None and 1.5 <= first <= 1.6  # 0.5 s of confirmation after its start
    event = mon.log.events[0]
    assert event.kind == "limit_cycle" and "faded out" in event.fallback


def test_a_load_swing_between_the_feet_is_reported():
    _, first = _feed(lambda t: (0.0, 40.0 * math.sin(2 * math.pi * 25 * t) if t > 0.5 else 0.0))
    assert first is not None and first < 1.2


def test_a_push_a_sway_and_sensor_noise_are_not_a_limit_cycle():
    rng = np.random.default_rng(1)

    def push(t):  # the ZMP jumps 35 mm for 0.1 s, then swings back and settles (1.3 Hz)
        if 1.0 <= t < 1.1:
            return 0.035, 30.0
        decay = math.exp(-(t - 1.1) / 0.3) if t >= 1.1 else 0.0
        return -0.01 * decay * math.sin(2 * math.pi * 1.3 * (t - 1.1)) + rng.normal(0, 6e-4), 0.0

    for signal in (push,
                   lambda t: (0.01 * math.sin(2 * math.pi * 1.0 * t), 20.0 * math.sin(t)),
                   lambda t: (rng.normal(0.0, 6e-4), rng.normal(0.0, 1.0))):
        mon, first = _feed(signal)
        assert first is None and not mon.log.events


def test_the_fault_clears_when_the_rocking_stops():
    mon, _ = _feed(lambda t: (0.01 * math.sin(2 * math.pi * 28 * t) if 0.5 < t < 1.5 else 0.0, 0.0))
    assert not mon.active
    assert mon.log.events[0].cleared_s is not None and mon.log.events[0].cleared_s > 1.5


def test_the_supervisor_stops_a_limit_cycle_by_fading_the_regulator_out():
    """The previous damping gains rock with one tick of command delay (docs/balance.md); with
    the checks on, the supervisor reports a limit cycle and fades the regulator out."""
    s = run_scenario(Scenario(duration=4.0, plant="ideal",
                              faults=[parse_fault("control_delay@0.2:value=1")],
                              zmp_gains={"kv": 0.8, "velocity_cutoff_hz": 20.0}),
                     progress=False, figures=False)
    found = [f for f in s["faults"] if f["kind"] == "limit_cycle"]
    assert found and "faded out" in found[0]["fallback"]
    assert s["survived"] and not s["oscillating"]


def _bursts(t: float) -> tuple[float, float]:
    """A walk's landings, as the monitor sees them: every 0.5 s the ZMP shakes at 12 Hz for
    0.35 s (fast RMS ≈ 7 mm), then 0.15 s of a 3 mm shake (between half the threshold and it)."""
    phase = t % 0.5
    amp = 0.01 if phase < 0.35 else 0.003
    return (amp * math.sin(2 * math.pi * 12 * t) if t > 0.5 else 0.0), 0.0


def test_the_confirmation_needs_the_rocking_in_a_row():
    """Bursts shorter than the confirmation time, with no quiet spell between them below half
    the threshold, are not a limit cycle (they once added up)."""
    mon, first = _feed(_bursts, seconds=4.0)
    assert first is None and not mon.log.events


def test_a_walk_asks_for_two_steps_of_rocking_and_ignores_the_load_swing():
    mon = LimitCycleMonitor(WEIGHT, DT, log=FaultLog())
    mon.expect_steps(0.5)
    assert mon.confirm == 1.0 and not mon.watch_loads
    mon.expect_steps(0.1)  # never shorter than the standing confirmation
    assert mon.confirm == 1.0
    first = None
    for k in range(3000):  # a 28 Hz rocking from 1 s on: reported 1.0 s later
        t = k * DT
        x = 0.01 * math.sin(2 * math.pi * 28 * t) if t > 1.0 else 0.0
        w = 0.5 * WEIGHT + 40.0 * math.sin(2 * math.pi * 25 * t)  # a load swing: not watched
        if mon.update(t, _Zmp([x, 0.001], [x, -0.001], w, WEIGHT - w)) and first is None:
            first = t
    assert first is not None and 2.0 <= first <= 2.1
