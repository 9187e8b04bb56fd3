"""Single support and walking: the reference-foot switch, the single-support sag model, the
limit-cycle checks with an unloaded foot, a one-leg stand and a short walk in closed loop."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from wbc.cli import main
from wbc.controller.sag import SUPPORT_RAMP, SagCompensation
from wbc.controller.stack import default_stack
from wbc.model.kinematics import Kinematics
from wbc.scenarios import Scenario, ScenarioError, run_scenario
from wbc.scenarios.log import read_csv
from wbc.scenarios.registry import scenario_kind
from wbc.sensing.limit_cycle import LimitCycleMonitor
from wbc.sensing.zmp import ZmpEstimator


def _walk_posture(robot, seed=3):
    rng = np.random.default_rng(seed)
    return np.clip(robot.posture("walk") + rng.normal(0.0, 0.01, robot.n), robot.lower, robot.upper)


# ----- the reference-foot switch ------------------------------------------------------
def test_switching_the_reference_foot_re_expresses_every_reference(robot):
    """At the same measured posture, the errors after the switch are the errors before it seen
    from the other sole: CoM and frame errors rotated (equal norms), the feet error of the
    inverted relative pose, to first order the same."""
    ctrl = default_stack(robot, zmp="off")
    q = _walk_posture(robot)
    ctrl.reset(q)
    com, feet, pelvis = ctrl.task("com"), ctrl.task("feet"), ctrl.task("pelvis")
    com.set_target(com.desired + np.array([0.003, -0.002, 0.001]))
    feet.set_reference(feet.p_desired + np.array([1e-4, -2e-4, 1e-4]), feet.R_desired)
    kin = ctrl.kin
    kin.update(q)
    before = {t.name: np.array(t.compute(kin, ctrl._ctx)[1]) for t in (com, feet, pelvis)}
    e_com, e_pelvis = np.array(com.error), np.array(pelvis.error)
    R, _ = kin.relative_foot_pose()
    R = R.copy()
    ctrl.set_reference_foot("right")
    assert ctrl.reference_foot == "right" and kin.reference_foot == "right"
    kin.update(q)
    after = {t.name: np.array(t.compute(kin, ctrl._ctx)[1]) for t in (com, feet, pelvis)}
    np.testing.assert_allclose(com.error, R.T @ e_com, atol=1e-12)
    np.testing.assert_allclose(pelvis.error, R.T @ e_pelvis, atol=1e-12)
    assert np.linalg.norm(after["feet"]) == pytest.approx(np.linalg.norm(before["feet"]), rel=1e-3)
    # and back: the references are those of the start again
    ctrl.set_reference_foot("left")
    kin.update(q)
    np.testing.assert_allclose(com.compute(kin, ctrl._ctx)[1], before["com"], atol=1e-12)
    np.testing.assert_allclose(feet.compute(kin, ctrl._ctx)[1], before["feet"], atol=1e-12)
    with pytest.raises(Exception, match="reference foot"):
        ctrl.set_reference_foot("middle")


def test_a_switch_in_closed_loop_keeps_the_command_continuous():
    """Standing in the walking stance, switching the reference foot twice changes the
    per-tick command no more than the standing robot's own jitter does."""
    from wbc.scenarios.loop import build_loop

    loop = build_loop(Scenario("stand", duration=1.2, stance="walk"))
    steps, prev = [], loop.sim.q_ref.copy()
    for k in range(1000):
        if k in (500, 800):
            loop.ctrl.set_reference_foot("right" if k == 500 else "left")
        q = loop.tick()
        steps.append(float(np.max(np.abs(q - prev))))
        prev = q.copy()
    steps = np.array(steps)
    at = max(steps[499:505].max(), steps[799:805].max())
    assert at <= 1.5 * steps[300:499].max()
    assert not loop.supervisor.in_safe_state


# ----- the sag model in single support and with an acceleration ------------------------
@pytest.mark.parametrize("jit", [False, True])
def test_single_support_puts_the_weight_on_the_stance_foot_over_the_ramp(robot, jit):
    kin = Kinematics(robot, jit=jit)
    q = robot.posture("walk")
    kin.update(q)
    sag = SagCompensation(robot, robot.servo_stiffness, dt=0.001)
    sag.update(kin, None)
    alpha0 = sag.alpha
    assert 0.3 < alpha0 < 0.7
    sag.support = "right"
    sag.update(kin, None)
    assert sag.alpha == pytest.approx(alpha0 * (1 - 0.001 / SUPPORT_RAMP), abs=1e-12)
    for _ in range(round(SUPPORT_RAMP / 0.001)):
        sag.update(kin, None)
    assert sag.alpha == pytest.approx(0.0, abs=1e-12)
    # the lifted (left) leg carries only its own links: its torques are those of gravity alone
    left = [robot.joint_index(f"l_{j}") for j in ("hip_roll", "hip_pitch", "knee", "ankle_pitch")]
    g = sag.gravity_torque(kin)
    np.testing.assert_allclose(sag.torque[left], g[left], atol=1e-9)


def test_a_planned_acceleration_puts_the_contact_force_at_the_lipm_zmp(robot):
    """With the CoM acceleration a, the model's CoP is the cart-table ZMP c − (h/g) a
    (independent truth: the linear inverted pendulum), on both paths."""
    a = np.array([0.6, -0.9, 0.0])
    out = {}
    for jit in (False, True):
        kin = Kinematics(robot, jit=jit)
        kin.update(robot.posture("walk"))
        sag = SagCompensation(robot, robot.servo_stiffness)
        sag.com_acceleration[:] = a
        sag.update(kin, None)
        p_l, p_r = kin.sole_pose("left")[1], kin.sole_pose("right")[1]
        out[jit] = (sag.alpha, sag.offset.copy())
        c = kin.com()
        h = c[2] - 0.5 * (p_l[2] + p_r[2])
        zmp = c[:2] - h / 9.81 * a[:2]
        d = p_l[:2] - p_r[:2]
        assert sag.alpha == pytest.approx(float(np.clip((zmp - p_r[:2]) @ d / (d @ d), 0, 1)),
                                          abs=1e-6)
    assert out[True][0] == pytest.approx(out[False][0], abs=1e-12)
    np.testing.assert_allclose(out[True][1], out[False][1], atol=1e-10)


# ----- the limit-cycle checks and an unloaded foot -----------------------------------
def test_an_unloaded_foots_noisy_zmp_is_no_limit_cycle():
    weight, dt = 86.0, 0.001
    est = ZmpEstimator(np.array([[0.04, 0.02], [0.04, -0.02], [-0.04, 0.02], [-0.04, -0.02]]),
                       np.array([[0.04, 0.02], [0.04, -0.02], [-0.04, 0.02], [-0.04, -0.02]]))
    rng = np.random.default_rng(0)
    for share, expected in ((0.02, False), (0.5, True)):
        mon = LimitCycleMonitor(weight, dt)
        for k in range(1500):
            rock = np.array([1, 1, -1, -1]) * math.sin(2 * math.pi * 25 * k * dt)
            right = np.full(4, share * weight / 4) * (1 + 0.9 * rock) + rng.normal(0, 0.3, 4)
            left = np.full(4, (1 - share) * weight / 4)
            mon.update(k * dt, est.update(left, np.clip(right, 0, None)))
        assert mon.active is expected


# ----- closed loop: one leg, and a short walk -----------------------------------------
def test_standing_on_one_leg_with_the_other_lifted(tmp_path):
    sc = Scenario("stand", duration=6.0, stance="walk", weight_shift=0.044, lift_foot=0.02)
    summary = run_scenario(sc, tmp_path, progress=False, figures=False)
    assert summary["survived"], summary["faults"]
    log = read_csv(tmp_path / "log.csv")
    t = log["time"]
    lifted = (t > 3.6) & (t < 3.95)  # up at 3.5 s, set down from 4.0 s
    assert np.max(log["feet_pos_err"][lifted]) < 0.001
    assert np.max(np.abs(log["w_right_raw"][lifted])) < 2.0  # sensor noise and bias only
    assert np.std(log["zmp_left_x"][lifted]) < 0.002 and np.std(log["zmp_left_y"][lifted]) < 0.002
    assert summary["lift_off"]["left"]["total_s"] == 0.0  # the stance foot never left


def test_lift_foot_is_checked_before_running():
    with pytest.raises(ScenarioError, match="weight shift onto the other foot"):
        Scenario("stand", duration=8.0, lift_foot=0.02).validate()
    with pytest.raises(ScenarioError, match="needs a run of at least"):
        Scenario("stand", duration=4.0, weight_shift=0.044, lift_foot=0.02).validate()
    with pytest.raises(ScenarioError, match="unknown stance"):
        from wbc.scenarios.loop import build_loop

        build_loop(Scenario("stand", duration=1.0, stance="crouch"))


@pytest.fixture(scope="module")
def walked(tmp_path_factory):
    out = tmp_path_factory.mktemp("walk")
    kind = scenario_kind("walk")
    params = {"steps": 2, "step_length": 0.05}
    sc = Scenario("walk", duration=kind.duration_for(kind.Params(**params)), params=params)
    return run_scenario(sc, out, progress=False), out


def test_a_short_walk_goes_where_it_was_planned(walked):
    summary, out = walked
    assert summary["survived"] and not summary["fell"]
    assert summary["steps_done"] == 3  # two steps and the closing one
    assert summary["reference_switches"] == 3
    assert summary["planned_distance_m"] == pytest.approx(0.1, abs=1e-9)
    assert summary["distance_m"] == pytest.approx(0.1, abs=0.01)
    assert summary["foot_placement_err_max_m"] < 0.008
    assert summary["standing_still_at_end"]
    assert summary["nan_commands"] == 0 and summary["limit_violations"] == 0
    assert summary["dq_ref_max_rad_at_switch"] <= 1.5 * summary["dq_ref_max_rad_elsewhere"]
    log = read_csv(out / "log.csv")
    for column in ("base_x", "base_y", "base_yaw", "zmp_ref_x", "zmp_x", "lfoot_x", "support"):
        assert column in log
    assert set(np.unique(log["support"])) == {0.0, 1.0, 2.0}
    assert (out / "walk_top.png").stat().st_size > 10_000
    assert (out / "walk_zmp.png").stat().st_size > 10_000
    assert json.loads((out / "summary.json").read_text())["steps_done"] == 3


def test_walk_parameters_and_footstep_files_are_checked(tmp_path, capsys):
    kind = scenario_kind("walk")
    with pytest.raises(ScenarioError, match="steps must be in"):
        Scenario("walk", duration=10.0, params={"steps": -1}).validate()
    with pytest.raises(ScenarioError, match="does not exist"):
        Scenario("walk", duration=10.0, params={"footsteps": str(tmp_path / "no.csv")}).validate()
    steps = tmp_path / "steps.csv"
    steps.write_text("foot,x,y,yaw,time\nleft,0.03,0.044,0,1.6\nright,0.03,-0.044,0,2.4\n")
    duration = kind.duration_for(kind.Params(footsteps=str(steps)))
    assert duration == pytest.approx(1.0 + 2.4 + 1.0 + 1.0)
    assert main(["run", "walk", "--steps", "-1", "--quiet"]) == 2
    assert "steps must be an integer >= 0" in capsys.readouterr().err


@pytest.mark.parametrize("params, check", [
    ({"steps": 2, "step_length": 0.0, "turn": 0.2}, "yaw"),
    ({"steps": 2, "step_length": 0.0, "lateral": 0.03, "double_support": 0.35}, "distance"),
    ({"steps": 2, "step_length": -0.03}, "distance"),
    ({"steps": 2, "step_length": 0.0}, "distance"),
], ids=["turning", "sideways", "backward", "in-place"])
def test_every_kind_of_walk(params, check):
    kind = scenario_kind("walk")
    sc = Scenario("walk", duration=kind.duration_for(kind.Params(**params)), params=params)
    summary = run_scenario(sc, None, progress=False, figures=False)
    assert summary["survived"] and summary["steps_done"] == 3
    if check == "yaw":
        assert summary["planned_yaw_change_rad"] == pytest.approx(0.4, abs=1e-4)
        assert summary["yaw_change_rad"] == pytest.approx(0.4, abs=0.05)
    else:
        assert summary["distance_m"] == pytest.approx(summary["planned_distance_m"], abs=0.01)
    assert summary["foot_placement_err_max_m"] < 0.02


def test_a_fast_walk_is_no_limit_cycle():
    """0.1 m/s (0.05 m every 0.5 s): each landing shakes the stance foot's ZMP for most of a
    single support, which once added up to a limit cycle: the regulator faded out, the robot
    fell. It walks, and the supervisor reports nothing."""
    kind = scenario_kind("walk")
    params = {"steps": 6, "step_length": 0.05, "step_time": 0.5}
    sc = Scenario("walk", duration=kind.duration_for(kind.Params(**params)), params=params)
    summary = run_scenario(sc, None, progress=False, figures=False)
    assert summary["survived"] and summary["steps_done"] == 7 and not summary["faults"]
    assert summary["distance_m"] == pytest.approx(0.3, abs=0.015)
    assert summary["foot_placement_err_max_m"] < 0.01


def test_a_walk_from_a_footstep_file(tmp_path):
    steps = tmp_path / "steps.yaml"
    steps.write_text("- {foot: left, x: 0.03, y: 0.044, yaw: 0.0, time: 1.6}\n"
                     "- {foot: right, x: 0.03, y: -0.044, yaw: 0.0, time: 2.4}\n")
    kind = scenario_kind("walk")
    params = {"footsteps": str(steps)}
    sc = Scenario("walk", duration=kind.duration_for(kind.Params(**params)), params=params)
    summary = run_scenario(sc, None, progress=False, figures=False)
    assert summary["survived"] and summary["steps_done"] == 2
    assert summary["planned_distance_m"] == pytest.approx(0.03, abs=1e-6)
    assert summary["distance_m"] == pytest.approx(0.03, abs=0.006)


def test_the_hand_holds_a_world_point_while_stepping_in_place():
    """Manipulation and walking with one stack: the left hand on a point fixed in the world
    while the feet step (ground truth: the simulated hand tip)."""
    kind = scenario_kind("walk")
    params = {"steps": 2, "step_length": 0.0, "reach": (0.2, 0.12, 0.3)}
    sc = Scenario("walk", duration=kind.duration_for(kind.Params(**params)), params=params)
    summary = run_scenario(sc, None, progress=False, figures=False)
    assert summary["survived"] and summary["steps_done"] == 3
    assert summary["reach_err_max_m"] < 0.02
    assert summary["reach_err_rms_m"] < 0.01


def test_carrying_an_unknown_payload_while_walking():
    """0.5 kg welded to both hands at 0.5 s, unknown to the controller (estimated from the
    soles' weight), carried over two steps."""
    kind = scenario_kind("walk")
    params = {"steps": 2, "step_length": 0.05, "step_time": 1.0, "payload": 0.5}
    sc = Scenario("walk", duration=kind.duration_for(kind.Params(**params)), params=params)
    series: dict = {}
    summary = run_scenario(sc, None, progress=False, figures=False, series=series)
    assert summary["survived"] and summary["steps_done"] == 3
    log = series["log"]
    mid = [0.5 * (log.col(f"lfoot_{a}") + log.col(f"rfoot_{a}")) for a in "xy"]
    assert mid[0][-1] - mid[0][0] == pytest.approx(0.1, abs=0.01)  # the feet went where planned
    # the pelvis less far: robot and payload are kept over the feet, the robot's CoM moved back
    assert summary["distance_m"] < mid[0][-1] - mid[0][0]
    assert summary["payload_estimate_kg"] == pytest.approx(0.5, abs=0.1)


def test_a_weight_shift_beyond_the_support_is_clipped_not_fallen_into():
    """0.07 m in the walking stance (the sole centre is at 0.044, its outer sensor line at
    0.0675): clipped 15 mm inside the sensor line, with a warning, and the robot stays up."""
    sc = Scenario("stand", duration=3.5, stance="walk", weight_shift=0.07)
    with pytest.warns(UserWarning, match=r"clipped to \+0\.05"):
        summary = run_scenario(sc, None, progress=False, figures=False)
    assert summary["survived"], summary["faults"]


def test_a_walk_is_judged_by_its_own_targets(walked):
    """Not the standing feet-error target (a swinging foot is meant to move): the ZMP against
    the plan, the placements, the distance and the command at the switches."""
    targets = walked[0]["targets"]
    assert set(targets) == {"zmp_track_rms_m", "foot_placement_err_max_m", "distance_ratio",
                            "dq_ref_switch_ratio"}
    assert targets["zmp_track_rms_m"]["target"] == 0.010
    assert targets["distance_ratio"]["met"] == (walked[0]["distance_ratio"] >= 0.9)
    kind = scenario_kind("walk")
    summary = {"zmp_track_rms_m": 0.02, "foot_placement_err_max_m": 0.004, "distance_ratio": 0.8,
               "planned_yaw_change_rad": 1.6, "yaw_change_rad": 1.58,
               "dq_ref_max_rad_at_switch": 0.004, "dq_ref_max_rad_elsewhere": 0.002}
    judged = kind.targets(None, summary)
    assert [k for k, v in judged.items() if not v["met"]] == [
        "zmp_track_rms_m", "distance_ratio", "dq_ref_switch_ratio"]
    assert judged["yaw_ratio"]["met"]
