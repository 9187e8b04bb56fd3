"""Hand tasks in the default stack (issue 14, part 1): where ``add_task`` puts them, that they
act (kinematic loop: ``q ← q_ref``, and a short MuJoCo run), the shadowed-task warning and
the units of ``status()``.

The kinematic loops switch the servo-sag compensation off: it adds a static offset to the
command that a loop feeding ``q_ref`` back as the measured ``q`` would integrate.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from wbc.controller import StackConfig, default_stack
from wbc.controller.shadow import shadowing
from wbc.tasks import FrameTask, PostureTask

DT = 0.001
UP = np.array([0.0, 0.0, 0.03])
HELD = ("feet", "com", "pelvis", "trunk")


def kinematic_stack(robot):
    ctrl = default_stack(robot, StackConfig(sag_compensation=False), zmp="off")
    q = robot.posture()
    ctrl.reset(q)
    return ctrl, q


def add_quietly(ctrl, task, **kw):
    """``add_task``, failing on any warning (the task is expected to act)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ctrl.add_task(task, **kw)


def names(ctrl):
    return [t.name for t in ctrl.tasks]


def run(ctrl, q, ticks, start=0):
    """``ticks`` ticks of the kinematic loop; the max error per held task and the commands."""
    worst = dict.fromkeys(HELD, 0.0)
    commands = []
    for k in range(start, start + ticks):
        q = ctrl.step(k * DT, q).copy()
        commands.append(q)
        for name in HELD:
            worst[name] = max(worst[name], float(np.linalg.norm(ctrl.task(name).error)))
    return q, worst, np.array(commands)


# ----- placement -------------------------------------------------------------------------
@pytest.mark.parametrize("frame", ["l_hand_tip", "r_hand_tip", "l_wrist"])
@pytest.mark.parametrize("mode", ["position", "orientation", "pose"])
def test_a_hand_task_goes_above_the_arms_posture(robot, frame, mode):
    ctrl, _ = kinematic_stack(robot)
    hand = FrameTask(frame, mode)
    add_quietly(ctrl, hand)
    assert names(ctrl) == ["feet", "com", "pelvis", "trunk", hand.name, "arms", "joint_limits"]
    assert ctrl.shadowed_by(hand.name) is None


def test_a_head_task_goes_above_the_trunk_posture_and_a_leg_task_last(robot):
    ctrl, _ = kinematic_stack(robot)
    add_quietly(ctrl, FrameTask("head", "orientation", name="gaze"))
    assert names(ctrl)[3:5] == ["gaze", "trunk"]
    with pytest.warns(UserWarning, match="'chest'.*pelvis"):  # legs only: nothing left
        ctrl.add_task(FrameTask("pelvis", "orientation", name="chest"))
    assert names(ctrl)[-2:] == ["chest", "joint_limits"]


def test_an_explicit_index_is_kept(robot):
    ctrl, _ = kinematic_stack(robot)
    add_quietly(ctrl, FrameTask("l_hand_tip", "position", name="hand"), index=2)
    assert names(ctrl)[2] == "hand"


# ----- the hand acts -----------------------------------------------------------------------
def test_left_hand_reaches_3_cm_up_and_the_feet_com_and_pelvis_hold(robot):
    ctrl, q = kinematic_stack(robot)
    hand = FrameTask("l_hand_tip", "position")
    add_quietly(ctrl, hand, blend_time=0.5)
    hand.set_target(hand.p_desired + UP)
    _, p0 = ctrl.kin.frame_pose("l_hand_tip")
    p0 = p0.copy()
    q, worst, commands = run(ctrl, q, 1000)
    assert np.linalg.norm(hand.error) < 1e-3  # within 1 s of ticks
    _, p = ctrl.kin.frame_pose("l_hand_tip")
    np.testing.assert_allclose(p - p0, UP, atol=1e-3)
    for name in HELD:  # at their level (rounding, and the damped solve during the blend)
        assert worst[name] < 1e-5, (name, worst[name])
    # blended in: no tick moves any joint by more than a fifth of its speed limit
    steps = np.abs(np.diff(commands, axis=0)).max()
    assert steps < 0.2 * robot.velocity_limit.max() * DT
    # the right arm stays nearly where it was (it only shares the CoM with the left hand)
    r_arm = [robot.joint_index(j) for j in ctrl.task("arms").joints if j.startswith("r_")]
    assert np.abs(q[r_arm] - robot.posture()[r_arm]).max() < 0.02


def test_without_the_blend_the_first_step_hits_the_speed_limit(robot):
    """The blend test above can fail: the same target change with no ramp scales the first
    command change to the joint speed limit."""
    ctrl, q = kinematic_stack(robot)
    hand = FrameTask("l_hand_tip", "position")
    add_quietly(ctrl, hand, blend_time=0.0)
    hand.set_target(hand.p_desired + UP)
    _, _, commands = run(ctrl, q, 2)
    assert ctrl.info.speed_scale < 1.0 or np.abs(commands[1] - commands[0]).max() > 2e-3


def test_both_hands_reach_together(robot):
    ctrl, q = kinematic_stack(robot)
    left, right = FrameTask("l_hand_tip", "position"), FrameTask("r_hand_tip", "position")
    add_quietly(ctrl, left)
    add_quietly(ctrl, right)
    assert names(ctrl)[4:7] == [left.name, right.name, "arms"]
    left.set_target(left.p_desired + UP)
    right.set_target(right.p_desired + np.array([0.02, 0.0, 0.0]))
    q, worst, _ = run(ctrl, q, 1000)
    assert np.linalg.norm(left.error) < 1e-3 and np.linalg.norm(right.error) < 1e-3
    assert max(worst.values()) < 1e-5


def test_removing_the_hand_task_blends_it_out_and_the_arm_returns(robot):
    ctrl, q = kinematic_stack(robot)
    hand = FrameTask("l_hand_tip", "position")
    add_quietly(ctrl, hand)
    hand.set_target(hand.p_desired + UP)
    q, _, _ = run(ctrl, q, 1000)
    l_arm = [robot.joint_index(j) for j in ctrl.task("arms").joints if j.startswith("l_")]
    assert np.abs(q[l_arm] - robot.posture()[l_arm]).max() > 0.05  # the arm had moved
    ctrl.remove_task(hand.name, blend_time=0.5)
    q, worst, commands = run(ctrl, q, 1000, start=1000)
    assert np.abs(np.diff(commands, axis=0)).max() < 0.2 * robot.velocity_limit.max() * DT
    assert max(worst.values()) < 1e-5
    assert np.abs(q[l_arm] - robot.posture()[l_arm]).max() < 1e-3  # the arms' posture again


# ----- shadowed tasks ------------------------------------------------------------------------
def test_a_task_below_the_posture_of_its_joints_warns_and_status_says_so(robot):
    ctrl, q = kinematic_stack(robot)
    elbow = PostureTask(robot, ["l_elbow"], name="elbow")
    with pytest.warns(UserWarning, match=r"task 'elbow' is shadowed.*\barms\b"):
        ctrl.add_task(elbow, index=len(ctrl.tasks) - 1)
    assert ctrl.shadowed_by("elbow") == ("arms",)
    q, _, _ = run(ctrl, q, 3)
    line = next(ln for ln in ctrl.status().splitlines() if " elbow " in ln)
    assert line.endswith("shadowed by arms")
    assert "shadowed" not in next(ln for ln in ctrl.status().splitlines() if " arms " in ln)


def test_a_hand_task_below_the_old_single_posture_is_shadowed(robot):
    """What issue 14 reports: a hand task below a posture of every arm joint cannot act."""
    ctrl, _ = kinematic_stack(robot)
    hand = FrameTask("l_hand_tip", "position")
    with pytest.warns(UserWarning, match="l_hand_tip_position"):
        ctrl.add_task(hand, index=len(ctrl.tasks) - 1)
    takers = ctrl.shadowed_by(hand.name)
    assert takers is not None and "arms" in takers


def test_shadowing_of_small_matrices():
    e = np.eye(4)
    assert shadowing(e[:1], [("a", e[:2])], 4) == (True, ("a",))
    assert shadowing(e[:2], [("a", e[:1])], 4) == (False, ("a",))
    assert shadowing(e[2:3], [("a", e[:1]), ("b", e[1:2])], 4) == (False, ())
    # shadowed by a and b together: named is the level at which the rank drops (b)
    J = np.array([[1.0, 1.0, 0.0, 0.0]])
    assert shadowing(J, [("a", e[:1]), ("b", e[1:2]), ("c", e[3:])], 4) == (True, ("b",))
    assert shadowing(J, [("a", e[:1]), ("c", e[3:])], 4) == (False, ())
    assert shadowing(None, [("a", e[:3])], 4) == (False, ("a",))
    assert shadowing(np.zeros((2, 4)), [], 4) == (True, ())


# ----- units in status -----------------------------------------------------------------------
def test_status_units_of_position_orientation_and_pose_tasks(robot):
    ctrl, q = kinematic_stack(robot)
    tasks = {"position": FrameTask("l_hand_tip", "position"),
             "orientation": FrameTask("r_hand_tip", "orientation"),
             "pose": FrameTask("head", "pose")}
    for task in tasks.values():
        add_quietly(ctrl, task)
    tasks["position"].set_target(tasks["position"].p_desired + UP)
    run(ctrl, q, 2)
    lines = {ln.split()[1]: ln for ln in ctrl.status().splitlines()}
    num = r"\d\.\d{3}e[+-]\d\d"
    assert re.search(rf"\|ε\| = {num} m$", lines["l_hand_tip_position"])
    assert float(lines["l_hand_tip_position"].split()[-2]) > 0.02
    assert re.search(rf"\|ε\| = {num} rad$", lines["r_hand_tip_orientation"])
    assert re.search(rf"\|ε\| = {num} m \| {num} rad$", lines["head_pose"])
    assert re.search(rf"\|ε\| = {num} m \| {num} rad$", lines["feet"])
    assert re.search(rf"\|ε\| = {num} m$", lines["com"])
    # the columns line up whatever the length of the names
    assert len({ln.index(" dim ") for ln in lines.values()}) == 1


# ----- closed loop on the default plant ------------------------------------------------------
def test_hand_moves_3_cm_up_in_mujoco_and_the_robot_stays_up(robot):
    from wbc.sim.mujoco_backend import MujocoRobot

    sim = MujocoRobot(robot)
    sim.reset()
    sim.settle(0.5)
    state = sim.read()
    ctrl = default_stack(robot)
    ctrl.reset(state.q, q_command=sim.q_ref)
    hand = FrameTask("l_hand_tip", "position")
    add_quietly(ctrl, hand, blend_time=0.5)
    _, p0 = ctrl.kin.frame_pose("l_hand_tip")
    p0 = p0.copy()
    hand.set_target(p0 + UP)
    t0 = sim.time
    for _ in range(1500):
        state = sim.read()
        sim.command(ctrl.step(sim.time - t0, state.q, state.forces))
        sim.step()
        assert not sim.fell()
    _, p = ctrl.kin.frame_pose("l_hand_tip")  # from the measured encoders
    np.testing.assert_allclose(p - p0, UP, atol=2e-3)
    assert np.linalg.norm(ctrl.task("com").error) < 2e-3
    assert np.linalg.norm(ctrl.task("feet").error[:3]) < 1e-3
