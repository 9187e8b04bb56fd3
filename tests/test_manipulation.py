"""Manipulation while balancing (issue 14, parts 2-4): the reach stack and its pieces, the
``reach``, ``carry`` and ``hand-push`` scenarios on the default (realistic) plant, their
parameter checks and a tiny reach map. The closed-loop runs are 3-3.5 s simulated each."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from wbc.cli import main
from wbc.controller import StackConfig, default_stack
from wbc.controller.payload import PayloadSag
from wbc.controller.reach import POSTURE_WEIGHT, MinimumJerk, enable_reach, stance_frame
from wbc.controller.stack import SOLVER_DAMPING, SOLVER_THRESHOLD
from wbc.scenarios.kind import ScenarioError
from wbc.scenarios.manipulation import polygon_margin
from wbc.scenarios.runner import run_scenario
from wbc.scenarios.scenario import Scenario
from wbc.solver.recursive import StackLevel, solve_recursive
from wbc.tasks import ComTask, FrameTask


def run(kind: str, duration: float, **params):
    return run_scenario(Scenario(kind, duration=duration, log_rate=100.0, params=params),
                        None, progress=False, figures=False)


# ----- the pieces ---------------------------------------------------------------------------
def test_minimum_jerk_starts_and_ends_at_rest():
    p0, p1 = np.zeros(3), np.array([0.1, -0.2, 0.3])
    ref = MinimumJerk(p0, p1, t0=1.0, duration=2.0)
    for t, where in ((0.5, p0), (1.0, p0), (3.0, p1), (9.0, p1)):
        p, R, v = ref(t)
        np.testing.assert_allclose(p, where, atol=1e-12)
        np.testing.assert_allclose(v, 0.0, atol=1e-12)
        assert R is None
    p, _, v = ref(2.0)  # halfway: half the way, the peak speed 1.875 · distance / duration
    np.testing.assert_allclose(p, 0.5 * p1, atol=1e-12)
    np.testing.assert_allclose(v, 1.875 * p1 / 2.0, atol=1e-12)


def test_com_task_on_xy_drops_the_height_row(robot):
    ctrl = default_stack(robot, StackConfig(sag_compensation=False), zmp="off")
    ctrl.reset(robot.posture())
    com = ctrl.task("com")
    J3 = com.jacobian(ctrl.kin).copy()
    com.axes = "xy"
    np.testing.assert_array_equal(com.jacobian(ctrl.kin), J3[:2])
    with pytest.raises(Exception, match="axes"):
        ComTask(axes="z")


def test_whole_body_reach_stack_order_and_arm_only_order(robot):
    for whole, expected in (
        (True, ["feet", "com", "l_hand_tip_position", "height", "pelvis", "trunk", "arms",
                "joint_limits"]),
        (False, ["feet", "com", "pelvis", "trunk", "l_hand_tip_position", "arms",
                 "joint_limits"]),
    ):
        ctrl = default_stack(robot, StackConfig(sag_compensation=False), zmp="off")
        ctrl.reset(robot.posture())
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            enable_reach(ctrl, [FrameTask("l_hand_tip", "position")], whole_body=whole)
        assert [t.name for t in ctrl.tasks] == expected
        assert ctrl.task("com").axes == ("xy" if whole else "xyz")


@pytest.mark.parametrize("delta", [1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0])
def test_a_posture_level_at_the_reach_weight_never_amplifies_its_residual(delta):
    """A posture on joint 0 below a task on joints 0 and 1 that leaves it a weak direction
    (σ of J₂P₁ ≈ δ): at weight 1 the default stack's damping turns the residual into a
    step of up to 1/(2λ) = 100 times its size; at `POSTURE_WEIGHT` the step stays within
    1.15 × the residual (c / (2λ√(1 − r²))) and the higher task is kept exactly."""
    J1 = np.array([[1.0, delta]])
    e1, e2 = np.array([0.0]), np.array([0.01])
    steps = {}
    for c in (1.0, POSTURE_WEIGHT):
        levels = [StackLevel(J1, e1), StackLevel(c * np.array([[1.0, 0.0]]), c * e2)]
        r = solve_recursive(levels, 2, SOLVER_DAMPING, SOLVER_THRESHOLD)
        np.testing.assert_allclose(J1 @ r.dq, e1, atol=1e-12)  # the priority holds
        steps[c] = float(np.linalg.norm(r.dq))
    r_ = SOLVER_DAMPING / SOLVER_THRESHOLD
    bound = POSTURE_WEIGHT / (2 * SOLVER_DAMPING * np.sqrt(1 - r_**2))
    assert steps[POSTURE_WEIGHT] <= bound * 0.01 + 1e-12
    if delta <= 0.01:  # the weak direction at weight 1: amplified tens of times
        assert steps[1.0] > 10 * 0.01


def test_stance_frame_is_midway_between_the_soles_on_the_floor(robot):
    ctrl = default_stack(robot)
    ctrl.reset(robot.posture())
    R, p = stance_frame(ctrl.kin)
    mid = 0.5 * (ctrl.kin.sole_pose("left")[1] + ctrl.kin.sole_pose("right")[1])
    np.testing.assert_allclose(p, mid)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert R[2, 2] == 1.0


def test_polygon_margin_inside_outside():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], dtype=float)
    assert polygon_margin(np.array([0.5, 0.5]), square) == pytest.approx(0.5)
    assert polygon_margin(np.array([0.9, 0.5]), square) == pytest.approx(0.1)
    assert polygon_margin(np.array([1.2, 0.5]), square) == pytest.approx(-0.2)


def test_payload_sag_is_zero_without_a_payload_and_loads_the_arms_with_one(robot):
    ctrl = default_stack(robot)
    ctrl.reset(robot.posture())
    sag = PayloadSag(ctrl.sag_compensation, ["l_hand_tip", "r_hand_tip"])
    np.testing.assert_array_equal(sag.extra_torque(ctrl.kin), 0.0)
    sag.mass = 0.5
    tau = sag.extra_torque(ctrl.kin)
    shoulder = robot.joint_index("l_shoulder_pitch")
    # 0.25 kg at the hand tip, ≈ 0.2 m ahead of the shoulder: ≈ 0.5 N m
    assert 0.3 < abs(tau[shoulder]) < 0.8
    assert np.all(np.isfinite(tau))


# ----- the scenarios (closed loop, default plant) ---------------------------------------------
def test_a_short_reach_gets_there_with_feet_and_com_held():
    s = run("reach", 3.0, target=(0.25, 0.1, 0.25))  # the targets for a reach
    assert s["survived"]
    assert s["hand_err_final_m"] < 0.005
    assert s["feet_pos_err_max_m"] < 0.001
    assert s["com_xy_err_max_m"] < 0.003
    assert s["zmp_margin_min_m"] > 0.015


def test_a_low_target_the_arm_alone_misses_the_whole_body_reaches():
    low = (0.25, 0.1, 0.2)  # 14 cm below the hand's start: the trunk and legs must help
    whole = run("reach", 3.5, target=low)
    arm = run("reach", 3.5, target=low, stack="arm-only")
    assert whole["survived"] and arm["survived"]
    assert whole["hand_err_final_m"] < 0.005 < 0.02 < arm["hand_err_final_m"]
    assert whole["feet_pos_err_max_m"] < 0.001 and whole["com_xy_err_max_m"] < 0.003


def test_a_target_out_of_reach_is_approached_without_a_fall():
    s = run("reach", 3.0, target=(0.6, 0.1, 0.3))  # 0.6 m ahead: beyond any reach
    assert s["survived"]
    assert s["hand_err_final_m"] > 0.1  # not reached (the test can fail) ...
    assert s["feet_pos_err_max_m"] < 0.001  # ... and the higher tasks hold
    assert s["zmp_margin_min_m"] > 0.015


def test_carry_half_a_kilo_the_feet_zmp_comes_back_and_without_compensation_it_does_not():
    s = run("carry", 3.0, mass=0.5, attach_at=1.0)
    assert s["survived"]
    assert s["zmp_back_s"] is not None and s["zmp_back_s"] < 1.0
    assert s["hand_err_final_m"] < 0.005
    plain = run("carry", 3.0, mass=0.5, attach_at=1.0, compensation="none")
    assert plain["zmp_back_s"] is None  # the damping regulator alone leaves the shift


def test_hand_push_5_newton_held_with_the_zmp_centred():
    s = run("hand-push", 3.5, force=5.0, force_at=2.0)
    assert s["survived"]
    assert s["zmp_offset_held_m"] < 0.01
    assert s["feet_pos_err_max_m"] < 0.001


# ----- parameters -------------------------------------------------------------------------
@pytest.mark.parametrize("params, match", [
    ({"hand": "middle"}, "hand must be one of left, right, both"),
    ({"target": (0.2, 0.1)}, "target must be 3 numbers"),
    ({"target": (0.2, 0.1, 7.0)}, r"target \[2\] must be in"),
    ({"target": "0.2,x,0.3"}, "3 finite numbers"),
    ({"approach": 0.0}, "approach must be in"),
])
def test_bad_reach_parameters_are_refused(params, match):
    with pytest.raises(ScenarioError, match=match):
        Scenario("reach", params=params).validate()


@pytest.mark.parametrize("argv", [
    ["run", "reach", "--hand", "middle"],
    ["run", "reach", "--target", "0.2,0.1"],
    ["run", "reach", "--target", "a,b,c"],
    ["run", "carry", "--target", "0.2,0.1,0.3"],  # not a carry parameter
    ["run", "hand-push", "--force", "-1"],
])
def test_bad_cli_options_exit_2_before_simulating(argv, capsys):
    assert main([*argv, "--duration", "0.01", "--out", "/nonexistent/x"]) == 2
    assert "error" in capsys.readouterr().err


# ----- the reach map ------------------------------------------------------------------------
@pytest.mark.parametrize("change, expected", [
    ({}, True),
    ({"survived": False}, False),
    ({"hand_err_final_m": 0.006}, False),
    ({"feet_pos_err_max_m": 0.0015}, False),
    ({"com_xy_err_max_m": 0.004}, False),
    ({"zmp_margin_min_m": 0.01}, False),
    ({"zmp_margin_min_m": None}, False),
])
def test_a_reached_target_meets_every_criterion_of_a_reach(change, expected):
    from wbc.studies.reach import reached

    summary = {"survived": True, "hand_err_final_m": 0.001, "feet_pos_err_max_m": 0.0007,
               "com_xy_err_max_m": 0.0016, "zmp_margin_min_m": 0.05}
    assert reached({**summary, **change}) is expected


def test_tiny_reach_sweep(tmp_path):
    from wbc.studies.engines import LocalEngine
    from wbc.studies.reach import ReachGrid, sweep_reach

    grid = ReachGrid((0.22, 0.6), (0.14,), (0.33, 0.45), duration=1.5, approach=0.4)
    info = sweep_reach(grid, tmp_path, engine=LocalEngine(2), progress=False)
    rows = info["rows"]
    assert len(rows) == 8 and info["targets"] == 4
    assert (tmp_path / "reach.csv").exists() and (tmp_path / "reach_map.png").exists()
    near = [r for r in rows if r["x_m"] == 0.22 and r["z_m"] == 0.33]  # the hand's start
    assert all(r["reached"] for r in near)
    far = [r for r in rows if r["x_m"] == 0.6]  # 0.6 m ahead: out of reach
    assert not any(r["reached"] for r in far)


def test_the_printed_summary_has_the_manipulation_line():
    from wbc.scenarios.summary import _hands_line

    line = _hands_line({"hand_err_final_m": 0.0009, "hand_err_max_m": 0.0119,
                        "com_xy_err_max_m": 0.0111, "zmp_margin_min_m": 0.0338,
                        "zmp_back_s": None, "zmp_shift_max_m": 0.026})
    assert "hand error final 0.9 mm" in line and "back within 5 mm never" in line


def test_sweep_reach_refuses_a_pushes_grid(capsys):
    assert main(["sweep", "reach", "--grid", "fine", "--out", "/nonexistent/x"]) == 2
    assert "--grid must be one of coarse, tiny" in capsys.readouterr().err
