"""Fault injection: the wrapper alters what it should, and in closed loop the controller detects
every fault kind, reports it, falls back and keeps the robot standing (one short simulation per
kind)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.exceptions import FaultSpecError
from wbc.interface import RobotInterface, RobotState
from wbc.scenarios import Scenario, ScenarioError, run_scenario
from wbc.sim.faults import FAULT_KINDS, Fault, FaultyRobot, describe_faults, parse_fault

# --- the wrapper, on a fake robot (no simulator) --------------------------------------------------


class FakeRobot:
    """A RobotInterface with a counter as clock and fixed readings."""

    def __init__(self, n: int = 3):
        self.n = n
        self.time = 0.0
        self.commands: list[np.ndarray] = []
        self.steps = 0

    @property
    def dt(self) -> float:
        return 0.001

    @property
    def joint_names(self) -> tuple[str, ...]:
        return ("l_knee", "r_knee", "waist_pitch")[: self.n]

    def read(self) -> RobotState:
        return RobotState(self.time, np.arange(self.n, dtype=float), np.zeros(self.n),
                          {"left": np.array([1.0, 2.0, 3.0, 4.0]),
                           "right": np.array([5.0, 6.0, 7.0, 8.0])})

    def command(self, q_ref: np.ndarray) -> None:
        self.commands.append(np.array(q_ref))

    def step(self) -> None:
        self.steps += 1
        self.time = round(self.time + 0.001, 9)


def _advance(bot: FaultyRobot, seconds: float) -> None:
    for _ in range(round(seconds / 0.001)):
        bot.step()


def test_fake_robot_is_a_robot_interface():
    assert isinstance(FakeRobot(), RobotInterface)
    assert isinstance(FaultyRobot(FakeRobot()), RobotInterface)


@pytest.mark.parametrize(
    ("spec", "side", "expected"),
    [
        ("force_nan@0.01", "left", [math.nan, 2.0, 3.0, 4.0]),
        ("force_zero@0.01:channel=2", "left", [1.0, 2.0, 0.0, 4.0]),
        ("foot_dead@0.01:side=right", "right", [0.0, 0.0, 0.0, 0.0]),
        ("feet_swapped@0.01", "left", [5.0, 6.0, 7.0, 8.0]),
    ],
)
def test_force_faults_alter_the_readings_from_their_time_on(spec, side, expected):
    bot = FaultyRobot(FakeRobot(), [parse_fault(spec)])
    clean = bot.read().forces[side].copy()
    assert not np.array_equal(clean, np.array(expected), equal_nan=True)
    _advance(bot, 0.01)
    np.testing.assert_array_equal(bot.read().forces[side], expected)
    assert bot.injected[0]["kind"] == spec.split("@")[0]
    assert bot.injected[0]["time_s"] == pytest.approx(0.01)


def test_stuck_sensor_keeps_its_first_faulty_value():
    inner = FakeRobot()
    bot = FaultyRobot(inner, [Fault("force_stuck", 0.0, side="right", channel=1)])
    assert bot.read().forces["right"][1] == 6.0
    inner.read = lambda: RobotState(0.0, np.zeros(3), np.zeros(3),  # the load changes
                                    {"left": np.ones(4), "right": np.full(4, 9.0)})
    assert list(bot.read().forces["right"]) == [9.0, 6.0, 9.0, 9.0]


def test_encoder_spike_lasts_one_tick_and_noise_is_seeded():
    bot = FaultyRobot(FakeRobot(), [parse_fault("encoder_spike@0.002:joint=r_knee,value=-0.5")])
    _advance(bot, 0.002)
    assert list(bot.read().q) == [0.0, 0.5, 2.0]
    bot.step()
    assert list(bot.read().q) == [0.0, 1.0, 2.0]
    a = FaultyRobot(FakeRobot(), [Fault("encoder_noise", value=0.01)], seed=3).read().q
    b = FaultyRobot(FakeRobot(), [Fault("encoder_noise", value=0.01)], seed=3).read().q
    np.testing.assert_array_equal(a, b)
    assert 0 < np.abs(a - np.arange(3)).max() < 0.1


def test_late_and_missed_ticks_advance_the_robot_several_periods():
    inner = FakeRobot()
    bot = FaultyRobot(inner, [parse_fault("tick_missed@0.003"), parse_fault("tick_late@0.010:value=4")])
    _advance(bot, 0.020)
    assert inner.steps == 20 + 1 + 4  # 20 controller ticks, one missed period, four late ones
    assert bot.extra_periods == 5
    assert [f["kind"] for f in bot.injected] == ["tick_missed", "tick_late"]


def test_control_delay_holds_commands_in_a_fifo():
    inner = FakeRobot()
    bot = FaultyRobot(inner, [parse_fault("control_delay@0:value=2")])
    for k in range(5):
        bot.command(np.full(3, float(k)))
        bot.step()
    assert [c[0] for c in inner.commands] == [0.0, 1.0, 2.0]  # two ticks late


def test_other_attributes_are_the_inner_robots():
    inner = FakeRobot()
    inner.special = "yes"
    assert FaultyRobot(inner).special == "yes"


def test_every_kind_is_listed_on_one_line():
    lines = describe_faults()
    assert len(lines) == len(FAULT_KINDS)
    for kind, line in zip(FAULT_KINDS, lines, strict=True):
        assert line.startswith(kind) and "\n" not in line


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("force_stuk@1", "unknown fault 'force_stuk'; did you mean force_stuck"),
        ("force_stuck", "must be NAME@TIME"),
        ("force_stuck@soon", "time must be a finite number, got 'soon'"),
        ("force_stuck@-1", r"time must be a finite number in \[0, 1000000\] \[s\]"),
        ("force_stuck@nan", "time must be a finite number, got 'nan'"),
        ("force_stuck@1:channel=9", "channel must be an integer in 0..3"),
        ("force_stuck@1:side=middle", "side must be left or right"),
        ("force_stuck@1:joint=l_knee", "unknown option 'joint'"),
        ("force_stuck@1:value", "must be key=value"),
        ("encoder_noise@1:value=-1", "std"),
        ("tick_late@1:value=2.5", "whole number"),
        ("feet_swapped@1:value=2", "unknown option 'value'"),
    ],
)
def test_bad_fault_specs_are_one_clear_line(text, message):
    with pytest.raises(FaultSpecError, match=message) as info:
        parse_fault(text)
    assert "\n" not in str(info.value)


def test_unknown_joint_is_refused_by_the_wrapper():
    with pytest.raises(FaultSpecError, match=r"unknown joint 'l_kne'.*l_knee"):
        FaultyRobot(FakeRobot(), [Fault("encoder_spike", joint="l_kne")])


def test_scenario_refuses_what_is_not_a_fault():
    with pytest.raises(ScenarioError):
        Scenario(faults=["force_nan@1"]).validate()


# --- every kind in closed loop -----------------------------------------------------------------------

#: fault, what the controller must report, what the log must show as fallback
CASES = [
    ("force_nan@0.5", "force_invalid", "left_dropped"),
    ("force_stuck@0.5", "force_stuck", "left_dropped"),
    ("force_zero@0.5", "force_zero", "left_dropped"),
    ("foot_dead@0.5:side=right", "foot_dead", "right_dropped"),
    ("feet_swapped@0.2", "feet_swapped", "both_dropped"),
    ("encoder_noise@0.5", "encoder_noise", "gate_off"),
    ("encoder_spike@0.5:joint=r_hip_pitch", "encoder_spike", None),
    ("tick_missed@0.5", "tick_late", None),
    ("tick_late@0.5", "tick_late", None),
    ("tick_jitter@0.5:duration=0.5", "tick_late", None),
    ("control_delay@0.5", "control_delay", "gate_on"),  # 3 ticks: within the regulator's margin
    ("control_delay@0.5:value=9", "control_delay", "gate_off"),  # beyond it
]


_IDS = [c[0].split("@")[0] + ("_beyond" if "value=9" in c[0] else "") for c in CASES]


@pytest.mark.parametrize(("spec", "kind", "fallback"), CASES, ids=_IDS)
def test_each_fault_is_detected_reported_and_survived(spec, kind, fallback):
    fault = parse_fault(spec)
    swap = fault.kind == "feet_swapped"  # only visible while the weight is off the middle
    delay = fault.kind == "control_delay"  # detected after the FIFO fills, faded over 0.5 s
    scenario = Scenario("stand", duration=2.4 if swap or delay else 1.5, faults=[fault],
                        weight_shift=0.025 if swap else 0.0, weight_shift_at=0.3)
    series: dict = {}
    summary = run_scenario(scenario, None, progress=False, series=series)
    assert not summary["fell"] and summary["safe_state"] is None
    assert summary["nan_commands"] == 0 and summary["limit_violations"] == 0
    assert summary["injected_faults"][0]["kind"] == fault.kind
    found = [f for f in summary["faults"] if f["kind"] == kind]
    assert found, summary["faults"]
    assert fault.at <= found[0]["time_s"] <= fault.at + 2.0
    assert found[0]["fallback"]
    unexpected = {f["kind"] for f in summary["faults"]} - {kind}
    assert not unexpected, summary["faults"]
    log = series["log"]
    after = log.col("time") > found[0]["time_s"] + 0.05
    if fallback == "left_dropped":
        assert np.all(log.col("left_dropped")[after] == 1) and np.all(log.col("w_left")[after] == 0)
    elif fallback == "right_dropped":
        assert np.all(log.col("right_dropped")[after] == 1)
    elif fallback == "both_dropped":
        assert np.all(log.col("left_dropped")[after] == 1) and np.all(log.col("right_dropped")[after] == 1)
        assert not np.any(log.col("zmp_valid")[after] == 1)  # no ZMP term at all
    elif fallback == "gate_off":
        assert log.col("zmp_gate")[-1] == 0.0
    elif fallback == "gate_on":
        assert np.all(log.col("zmp_gate") == 1.0)
    if kind == "tick_late":
        assert summary["late_ticks"] >= 1
