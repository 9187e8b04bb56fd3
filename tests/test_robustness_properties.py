"""Property-based tests: random shapes, NaN/inf and extreme values fed to the public API.

Each property states what the library promises on *any* input: either our own exception type
(a subclass of WbcError) for input it refuses, or a finite, in-limit answer for input it
accepts. Never a bare TypeError/KeyError/ValueError, never NaN.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from wbc.cli import build_parser
from wbc.controller import default_stack
from wbc.controller.safety import SafetySupervisor
from wbc.exceptions import WbcError
from wbc.interface import RobotState
from wbc.model.robot import ASSETS, robot_from_config
from wbc.scenarios import Push, Scenario
from wbc.sensing.plausibility import EncoderPlausibility, ForcePlausibility
from wbc.sensing.zmp import HOAP3_SENSOR_XY, ZmpEstimator
from wbc.sim.faults import Fault, parse_fault
from wbc.tasks import ComTask, FrameTask, PostureTask, RelativeFootPoseTask

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])

#: floats of every kind: ordinary, huge, tiny, NaN, ±inf
WILD = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1e308, -1e308, 1e-308, math.nan, math.inf, -math.inf]),
)


def wild_arrays(shape):
    return hnp.arrays(np.float64, shape, elements=WILD)


#: anything a user might pass instead of an array
JUNK = st.one_of(
    st.none(), st.booleans(), st.integers(), st.text(max_size=5), WILD,
    st.lists(WILD, max_size=8), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, max_side=5), elements=WILD),
)


@pytest.fixture(scope="module")
def started(robot):
    """A controller started at the stance, and the stance."""
    ctrl = default_stack(robot)
    q0 = robot.posture()
    ctrl.reset(q0)
    return ctrl, q0


def _in_limits(robot, q_ref):
    return bool(np.all(np.isfinite(q_ref)) and np.all(q_ref >= robot.lower - 1e-12)
                and np.all(q_ref <= robot.upper + 1e-12))


# --- the controller's tick ------------------------------------------------------------------------


@SETTINGS
@given(q=wild_arrays(28), fl=wild_arrays(4), fr=wild_arrays(4))
def test_step_with_any_values_gives_finite_in_limit_commands(robot, started, q, fl, fr):
    ctrl, q0 = started
    prev = ctrl.q_ref.copy()
    q_ref = ctrl.step(ctrl.t + 0.001, q, {"left": fl, "right": fr})
    assert _in_limits(robot, q_ref)
    assert np.all(np.abs(q_ref - prev) <= robot.velocity_limit * ctrl.dt + 1e-12)
    ctrl.reset(q0, t=ctrl.t)


@SETTINGS
@given(q=JUNK, forces=st.one_of(st.none(), JUNK,
                                 st.fixed_dictionaries({"left": JUNK, "right": JUNK})))
def test_step_with_junk_raises_our_errors_or_answers(robot, started, q, forces):
    ctrl, q0 = started
    try:
        q_ref = ctrl.step(ctrl.t + 0.001, q, forces)
    except WbcError:
        pass
    else:
        assert _in_limits(robot, q_ref)
    ctrl.reset(q0, t=ctrl.t)


@SETTINGS
@given(q=wild_arrays(28), fl=wild_arrays(4), fr=wild_arrays(4), gyro=wild_arrays(3),
       accel=wild_arrays(3))
def test_supervisor_with_any_readings_gives_finite_in_limit_commands(robot, q, fl, fr, gyro, accel):
    sup = SafetySupervisor(default_stack(robot))
    q0 = robot.posture()
    sup.reset(RobotState(0.0, q0, np.zeros(28), {"left": np.full(4, 10.8), "right": np.full(4, 10.8)},
                         np.zeros(3), np.array([0.0, 0.0, 9.81])), t=0.0)
    for k in range(3):
        q_ref = sup.step(RobotState(0.0, q, np.zeros(28), {"left": fl, "right": fr}, gyro, accel),
                         t=0.001 * (k + 1))
        assert _in_limits(robot, q_ref)


# --- tasks' targets -----------------------------------------------------------------------------


@SETTINGS
@given(value=st.one_of(JUNK, wild_arrays(3), wild_arrays((3, 3))))
def test_task_targets_accept_finite_vectors_or_raise_our_errors(robot, value):
    for setter in (ComTask().set_target, FrameTask("l_hand_tip", "position").set_target,
                   lambda v: RelativeFootPoseTask().set_reference(v, np.eye(3)),
                   lambda v: RelativeFootPoseTask().set_reference(np.zeros(3), v),
                   PostureTask(robot).set_target):
        try:
            with np.errstate(all="ignore"):  # 1e308-sized "rotations" overflow RᵀR on the way
                setter(value)
        except WbcError:
            continue
        if value is None:  # None: "leave that part of the target as it is"
            continue
        arr = np.asarray(value, dtype=float)
        assert np.all(np.isfinite(arr))


# --- the ZMP estimator and the plausibility checks ----------------------------------------------


@SETTINGS
@given(fl=st.one_of(JUNK, wild_arrays(4)), fr=st.one_of(JUNK, wild_arrays(4)),
       R=st.one_of(st.none(), JUNK, wild_arrays((3, 3))))
def test_zmp_estimator_answers_finite_or_raises_our_errors(fl, fr, R):
    est = ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY)
    try:
        m = est.update(fl, fr, R, None)
    except WbcError:
        return
    assert 0.0 <= m.alpha <= 1.0
    assert np.all(np.isfinite(m.error)) and np.all(np.isfinite(m.zmp_left))
    assert math.isfinite(m.w_left) and math.isfinite(m.w_right)


@SETTINGS
@given(samples=st.lists(st.tuples(wild_arrays(4), wild_arrays(4)), min_size=1, max_size=30),
       alpha=st.one_of(st.none(), WILD))
def test_force_plausibility_never_passes_on_a_bad_reading(samples, alpha):
    check = ForcePlausibility(86.5)
    for k, (fl, fr) in enumerate(samples):
        out = check.update(0.001 * k, {"left": fl, "right": fr}, alpha)
        if out is None:
            continue
        for side in ("left", "right"):
            f = np.asarray(out[side])
            assert np.all(np.isfinite(f)) and np.all(f >= 0.0)


@SETTINGS
@given(readings=st.lists(wild_arrays(28), min_size=1, max_size=20))
def test_encoder_plausibility_never_passes_on_a_non_finite_reading(robot, readings):
    check = EncoderPlausibility(robot.velocity_limit, 0.001, robot.joint_names)
    check.reset(robot.posture())
    for k, q in enumerate(readings):
        out = check.update(0.001 * k, q)
        assert np.all(np.isfinite(out))


# --- configuration and user input ----------------------------------------------------------------

_CONFIG = yaml.safe_load((ASSETS / "hoap3" / "hoap3.yaml").read_text())
_CONFIG["model"] = str(ASSETS / "hoap3" / _CONFIG["model"])


def _paths(d, prefix=()):
    if isinstance(d, dict):
        for k, v in d.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield (*prefix, i)
            yield from _paths(v, (*prefix, i))


_PATHS = [p for p in _paths(_CONFIG) if p[0] != "model"]


@settings(max_examples=80, deadline=None)
@given(path=st.sampled_from(_PATHS), value=st.one_of(st.just("<delete>"), JUNK))
def test_robot_config_with_a_missing_or_wrong_field_raises_our_errors(path, value):
    config = copy.deepcopy(_CONFIG)
    node = config
    for key in path[:-1]:
        node = node[key]
    if isinstance(value, str) and value == "<delete>":
        del node[path[-1]]
    else:
        node[path[-1]] = value.tolist() if isinstance(value, np.ndarray) else value
    try:
        robot = robot_from_config(config)
    except WbcError:
        return
    assert robot.n > 0 and np.all(np.isfinite(robot.lower)) and np.all(robot.velocity_limit > 0)


@SETTINGS
@given(text=st.one_of(st.text(max_size=30),
                      st.builds(lambda n, t, o: f"{n}@{t}{o}",
                                st.sampled_from(["force_nan", "encoder_spike", "tick_late", "x"]),
                                st.one_of(WILD.map(str), st.text(max_size=4)),
                                st.text(max_size=12))))
def test_fault_specs_parse_or_raise_our_errors(text):
    try:
        fault = parse_fault(text)
    except WbcError:
        return
    assert isinstance(fault, Fault) and fault.at >= 0


@SETTINGS
@given(field=st.sampled_from(["duration", "settle", "amplitude", "frequency", "force_noise",
                              "encoder_noise", "log_rate", "weight_shift", "weight_shift_at",
                              "seed"]),
       value=st.one_of(WILD, st.integers(-10**6, 10**6)),
       push=st.tuples(WILD, WILD, WILD, WILD))
def test_scenario_validation_raises_our_errors(field, value, push):
    scenario = Scenario(push=Push(*push))
    setattr(scenario, field, value)
    try:
        scenario.validate()
    except WbcError:
        return
    assert math.isfinite(scenario.duration) and scenario.duration > 0


_RUN_OPTIONS = ["--duration", "--push-force", "--push-direction", "--push-at", "--push-duration",
                "--amplitude", "--frequency", "--force-noise", "--encoder-noise", "--seed",
                "--fault", "--zmp", "--robot", "--weight-shift"]


@SETTINGS
@given(options=st.lists(st.tuples(st.sampled_from(_RUN_OPTIONS),
                                  st.one_of(WILD.map(str), st.text(max_size=8))), max_size=4),
       scenario=st.sampled_from(["stand", "squat", "dance", ""]))
def test_cli_options_of_any_kind_parse_or_give_a_user_error(options, scenario):
    """What ``wbc run`` does with its options before simulating: never a traceback."""
    from wbc.cli import _scenario_from_args

    argv = ["run", scenario] + [x for pair in options for x in pair]
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        assert exc.code == 2
        return
    if args.duration is None:
        args.duration = 8.0
    try:
        _scenario_from_args(args)
    except WbcError:
        pass
