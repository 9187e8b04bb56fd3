"""Tests of the whole-body controller (``wbc.controller``) on a kinematic loop.

"Kinematic loop": the joints follow the command exactly (``q ← q_ref`` each tick), no forces
unless stated. It checks what the tick promises independently of any simulator: priorities,
convergence, tracking with feedforward, bounded commands at a singularity, position and speed
limits, faults, stack changes, the reference foot switch and the reference generators.
"""

from __future__ import annotations

import contextlib
import math
import time

import numpy as np
import pinocchio as pin
import pytest

from wbc import kernels
from wbc.controller import (
    STAGES,
    ConstantReference,
    DelayRobustDamping,
    PaperPD,
    SquatReference,
    StackConfig,
    WholeBodyController,
    default_stack,
    paper_stack,
)
from wbc.exceptions import (
    FrameNotFound,
    InvalidConfiguration,
    InvalidGain,
    InvalidReference,
    SensorError,
    SolverError,
    TaskDefinitionError,
    WbcError,
)
from wbc.model import Kinematics
from wbc.sensing import compiled as sensing_kernels
from wbc.solver import StackLevel, solve_recursive
from wbc.tasks import ComTask, FrameTask, JointLimitTask, PostureTask, RelativeFootPoseTask, TickContext

DT = 0.001
HAND = "l_hand"


# ----- helpers ---------------------------------------------------------------------------
def stance_references(robot, reference_foot: str = "left"):
    """(R_rel, p_rel, CoM) at the stance, in the reference sole frame."""
    kin = Kinematics(robot, reference_foot)
    kin.update(robot.posture())
    R, p = kin.relative_foot_pose()
    return R.copy(), p.copy(), kin.com().copy()


def offset_posture(robot, seed: int, spread: float = 0.03) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(robot.posture() + rng.uniform(-spread, spread, robot.n), robot.lower, robot.upper)


def max_step(robot) -> np.ndarray:
    return robot.velocity_limit * DT


class NoFeedforward:
    """A CoM reference with its velocity zeroed out (position only)."""

    def __init__(self, reference):
        self.reference = reference
        self.zero = np.zeros(3)

    def __call__(self, t):
        position, _ = self.reference(t)
        return position, self.zero


def front_forces(total: float = 40.0, shift: float = 0.01):
    """Both feet loaded with ``total`` N, the ZMP ``shift`` m forward of each sole centre."""
    front = 0.5 * total * (1.0 + shift / 0.0415)
    f = np.array([front, front, total - front, total - front]) / 2.0
    return {"left": f, "right": f.copy()}


# ----- construction and bad input --------------------------------------------------------
def test_paper_stack_is_feet_com_joint_limits(robot):
    # the default stack adds the pelvis orientation and the upper-body postures (trunk, arms)
    # between the paper's tasks 2 and 3 (docs/experiments.md: without them the squat drifts);
    # posture=False is the paper's bare three-task stack
    ctrl = default_stack(robot)
    assert [t.name for t in ctrl.tasks] == ["feet", "com", "pelvis", "trunk", "arms",
                                            "joint_limits"]
    bare = default_stack(robot, StackConfig(posture=False))
    assert [t.name for t in bare.tasks] == ["feet", "com", "joint_limits"]
    assert ctrl.task("trunk").joints == ("waist_pitch", "neck_yaw", "neck_pitch", "neck_roll")
    arms = ctrl.task("arms").joints
    assert len(arms) == 12 and "l_elbow" in arms and "r_gripper" in arms
    assert not any(k in j for j in arms for k in ("hip", "knee", "ankle"))
    assert isinstance(ctrl.tasks[0], RelativeFootPoseTask)
    assert isinstance(ctrl.task("com").regulator, DelayRobustDamping)
    assert isinstance(default_stack(robot, zmp="paper").task("com").regulator, PaperPD)
    assert default_stack(robot, zmp="off").task("com").regulator is None
    assert ctrl.task("joint_limits").beta == 1e-3
    assert default_stack(robot, zmp="paper", zmp_gains={"kp": 0.1}).task("com").regulator.kp == 0.1


def test_unknown_regulator_name_raises(robot):
    with pytest.raises(InvalidGain, match="off, paper, damping"):
        default_stack(robot, zmp="lqr")


def test_empty_stack_raises_solver_error(robot):
    with pytest.raises(SolverError, match="empty"):
        WholeBodyController(robot, [])
    ctrl = WholeBodyController(robot, [ComTask()])
    with pytest.raises(SolverError):
        ctrl.remove_task("com")
    assert [t.name for t in ctrl.tasks] == ["com"]


def test_joint_limit_task_must_be_last(robot):
    with pytest.raises(TaskDefinitionError, match="last"):
        WholeBodyController(robot, [JointLimitTask(robot), ComTask()])
    ctrl = paper_stack(robot, zmp="off")
    with pytest.raises(TaskDefinitionError, match="last"):
        ctrl.move_task("joint_limits", 0)
    with pytest.raises(TaskDefinitionError, match="last"):
        ctrl.add_task(JointLimitTask(robot, name="jl2"))  # default index: before the first JL
    with pytest.raises(TaskDefinitionError, match="last"):
        ctrl.add_task(FrameTask(HAND), index=len(ctrl.tasks))  # after the JL task
    assert [t.name for t in ctrl.tasks] == ["feet", "com", "joint_limits"]


def test_duplicate_task_names_raise(robot):
    with pytest.raises(TaskDefinitionError, match="unique"):
        WholeBodyController(robot, [ComTask(), ComTask()])
    ctrl = paper_stack(robot, zmp="off")
    with pytest.raises(TaskDefinitionError, match="unique"):
        ctrl.add_task(ComTask(name="feet"))
    assert len(ctrl.tasks) == 3


def test_bad_period_and_reference_foot_raise(robot):
    for dt in (0.0, -0.001, float("nan")):
        with pytest.raises(InvalidConfiguration):
            WholeBodyController(robot, [ComTask()], dt=dt)
    with pytest.raises(WbcError, match="left' or 'right"):
        WholeBodyController(robot, [ComTask()], reference_foot="centre")


def test_measured_q_of_wrong_shape_or_nan_first_raises(robot):
    ctrl = default_stack(robot, zmp="off")
    q = robot.posture()
    with pytest.raises(InvalidConfiguration, match=r"\(28,\)"):
        ctrl.step(0.0, q[:-1])
    with pytest.raises(InvalidConfiguration):
        ctrl.step(0.0, q.reshape(4, 7))
    bad = q.copy()
    bad[3] = np.nan
    with pytest.raises(InvalidConfiguration, match="first"):
        ctrl.step(0.0, bad)
    ctrl.step(0.0, q)
    with pytest.raises(InvalidConfiguration):
        ctrl.step(DT, np.append(q, 0.0))  # also once running
    with pytest.raises(InvalidConfiguration):
        ctrl.reset(q[:5])


def test_forces_missing_a_foot_or_misshapen_raise_sensor_error(robot):
    ctrl = default_stack(robot)
    q = robot.posture()
    f = np.full(4, 10.0)
    with pytest.raises(SensorError, match="right"):
        ctrl.step(0.0, q, {"left": f})
    with pytest.raises(SensorError, match="left"):
        ctrl.step(0.0, q, {"right": f})
    with pytest.raises(SensorError):
        ctrl.step(0.0, q, {"left": f, "right": np.full(3, 10.0)})
    ctrl.step(0.0, q, {"left": f, "right": f})
    assert ctrl.info.zmp is not None and ctrl.info.zmp.valid


def test_unknown_frame_raises_at_first_tick_and_at_add_while_running(robot):
    """FrameTask has no robot, so the frame is checked when the task is first reset."""
    q = robot.posture()
    ctrl = WholeBodyController(robot, [RelativeFootPoseTask(), FrameTask("left_hand")])
    with pytest.raises(FrameNotFound, match="left_hand") as info:
        ctrl.step(0.0, q)
    assert info.value.name == "left_hand" and "l_hand" in info.value.available
    running = paper_stack(robot, zmp="off")
    running.step(0.0, q)
    with pytest.raises(FrameNotFound):
        running.add_task(FrameTask("nohand", "position"))
    assert [t.name for t in running.tasks] == ["feet", "com", "joint_limits"]
    running.step(DT, q)  # still runs
    assert not running.info.faults


def test_unknown_task_name_lists_the_stack(robot):
    ctrl = paper_stack(robot, zmp="off")
    with pytest.raises(TaskDefinitionError, match="feet, com, joint_limits"):
        ctrl.remove_task("hand")
    with pytest.raises(TaskDefinitionError, match="feet, com, joint_limits"):
        ctrl.move_task("hand", 0)
    with pytest.raises(TaskDefinitionError, match="feet, com, joint_limits"):
        ctrl.task("hand")


# ----- priority --------------------------------------------------------------------------
def _paper_levels(robot, q, seed):
    """The paper stack's levels at q with random (reachable-size) target offsets."""
    rng = np.random.default_rng(seed)
    kin = Kinematics(robot)
    kin.update(q)
    feet, com, jl = RelativeFootPoseTask(), ComTask(), JointLimitTask(robot, beta=0.01)
    R, p = kin.relative_foot_pose()
    feet.set_reference(p + rng.uniform(-0.005, 0.005, 3), R @ _small_rotation(rng, 0.02))
    com.set_target(kin.com() + rng.uniform(-0.01, 0.01, 3))
    ctx = TickContext()
    return kin, (feet, com, jl), [StackLevel(*t.compute(kin, ctx)) for t in (feet, com, jl)]


def _small_rotation(rng, size):
    return pin.exp3(rng.uniform(-size, size, 3))


@pytest.mark.parametrize("seed", range(6))
def test_lower_tasks_do_not_disturb_the_feet(robot, seed):
    q = offset_posture(robot, 100 + seed, spread=0.05)
    _, (feet, _, _), levels = _paper_levels(robot, q, seed)
    res = solve_recursive(levels, robot.n)
    J_feet = levels[0].jacobian
    assert np.linalg.norm(feet.error) > 1e-3
    np.testing.assert_allclose(J_feet @ res.dq_levels[0], levels[0].error, atol=1e-12)
    np.testing.assert_allclose(J_feet @ res.dq_levels[1], J_feet @ res.dq_levels[0], atol=1e-9)
    np.testing.assert_allclose(J_feet @ res.dq, J_feet @ res.dq_levels[0], atol=1e-9)
    assert np.linalg.norm(res.dq - res.dq_levels[0]) > 1e-3  # the lower tasks did act


@pytest.mark.parametrize("seed", range(4))
def test_controller_dq_meets_the_feet_step_exactly(robot, seed):
    q = offset_posture(robot, 200 + seed, spread=0.05)
    R0, p0, c0 = stance_references(robot)
    ctrl = paper_stack(robot, zmp="off", beta=0.01)
    ctrl.task("feet").set_reference(p0, R0)
    ctrl.task("com").set_target(c0)
    ctrl.reset(q)
    ctrl.step(0.0, q)
    feet = ctrl.task("feet")
    assert np.linalg.norm(feet.error) > 1e-3
    J_feet = ctrl.kin.relative_foot_jacobian()
    np.testing.assert_allclose(J_feet @ ctrl.info.dq, feet.error, atol=1e-9)
    # and the tick's solver agrees with the reference recursion
    ctx = TickContext()
    levels = [StackLevel(*t.compute(ctrl.kin, ctx)) for t in ctrl.tasks]
    np.testing.assert_allclose(ctrl.info.dq, _reference_in_range(robot, q, levels), atol=1e-10)


def _reference_in_range(robot, q, levels):
    """The reference recursion, with joints the step would drive out of range held at their
    limit by a top level (what the controller does), written independently with
    ``solve_recursive``."""
    dq = solve_recursive(levels, robot.n).dq
    locked = np.zeros(robot.n, dtype=bool)
    for _ in range(3):
        target = q + dq
        over = locked | (target < robot.lower) | (target > robot.upper)
        if np.array_equal(over, locked):
            break
        locked = over
        idx = np.flatnonzero(locked)
        lock = StackLevel(np.eye(robot.n)[idx], np.clip(target, robot.lower, robot.upper)[idx] - q[idx])
        dq = solve_recursive([lock, *levels], robot.n).dq
    return dq


def test_a_lower_posture_task_does_not_change_the_com_step_at_the_stance(robot):
    q = robot.posture()
    kin = Kinematics(robot)
    kin.update(q)
    feet, com = RelativeFootPoseTask(), ComTask()
    posture = PostureTask(robot, gain=0.1)
    for t in (feet, com, posture):
        t.reset(kin)
    posture.set_target(q + 0.05)
    ctx = TickContext()
    levels = [StackLevel(*t.compute(kin, ctx)) for t in (feet, com, posture)]
    res = solve_recursive(levels, robot.n)
    J_com = kin.com_jacobian()
    np.testing.assert_allclose(J_com @ res.dq, J_com @ res.dq_levels[1], atol=1e-9)


def _run_conflict(robot, order: str, ticks: int = 2000):
    hand = FrameTask(HAND, "position", name="hand")
    stacks = {
        "hand_above": [RelativeFootPoseTask(), hand, ComTask(), JointLimitTask(robot)],
        "no_hand": [RelativeFootPoseTask(), ComTask(), JointLimitTask(robot)],
    }
    ctrl = WholeBodyController(robot, stacks[order])
    q = robot.posture()
    ctrl.reset(q)
    com = ctrl.task("com")
    c0 = com.desired.copy()
    _, p_hand0 = ctrl.kin.frame_pose(HAND)
    p_hand0 = p_hand0.copy()
    for k in range(ticks):
        # 4 cm up: out of reach with the hand held, and slow enough that no joint runs at its
        # speed limit (which would scale down the hand's corrections too)
        com.set_target(c0 + np.array([0.0, 0.0, min(k / 500, 1.0) * 0.04]))
        q = ctrl.step(k * DT, q).copy()
    _, p_hand = ctrl.kin.frame_pose(HAND)
    return np.linalg.norm(com.error), np.linalg.norm(p_hand - p_hand0), np.linalg.norm(hand.error)


def test_conflict_the_higher_hand_task_wins_and_the_com_keeps_a_residual(robot):
    com_err, hand_moved, hand_err = _run_conflict(robot, "hand_above")
    com_free, hand_moved_free, _ = _run_conflict(robot, "no_hand")
    # without the hand task the CoM lifts the arms (the hand moves > 10 cm) to get higher
    assert hand_moved_free > 0.1
    # with it above the CoM, the hand stays put and the CoM pays for it
    assert hand_err < 1e-6 and hand_moved < 1e-6
    assert com_err > com_free + 0.005
    assert np.isfinite(com_err) and com_err < 0.08


# ----- convergence on the kinematic loop -------------------------------------------------
@pytest.mark.parametrize("reference_foot", ["left", "right"])
def test_converges_from_an_offset_posture(robot, reference_foot):
    R0, p0, c0 = stance_references(robot, reference_foot)
    ctrl = paper_stack(robot, zmp="off", reference_foot=reference_foot)
    feet, com = ctrl.task("feet"), ctrl.task("com")
    feet.set_reference(p0, R0)
    com.set_target(c0)
    q = offset_posture(robot, 300)
    feet_err, com_err = [], []
    for k in range(2000):
        q = ctrl.step(k * DT, q).copy()
        feet_err.append(np.linalg.norm(feet.error))
        com_err.append(np.linalg.norm(com.error))
    feet_err, com_err = np.array(feet_err), np.array(com_err)
    assert feet_err[0] > 0.01 and com_err[0] > 1e-3  # a real offset to correct
    assert feet_err[-1] < 1e-8 and com_err[-1] < 1e-6
    assert np.all(feet_err[100:] < 1e-8)
    assert np.all(com_err[100:] < 1e-6)


def _squat(robot, tasks, cycles: int, feedforward: bool = True):
    ctrl = WholeBodyController(robot, tasks)
    q = robot.posture()
    ctrl.reset(q, 0.0)
    com, feet = ctrl.task("com"), ctrl.task("feet")
    ref = SquatReference(com.desired.copy(), amplitude=0.03, frequency=0.25, t0=0.0)
    com.reference = ref if feedforward else NoFeedforward(ref)
    n = cycles * 4000
    Q = np.empty((n, robot.n))
    com_err, feet_err, com_z = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        q = ctrl.step(k * DT, q).copy()
        Q[k] = q
        com_err[k] = np.linalg.norm(com.error)
        feet_err[k] = np.linalg.norm(feet.error)
        com_z[k] = ctrl.kin.com()[2]
    return Q, com_err, feet_err, com_z, ref


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def test_paper_stack_squat_tracks_with_velocity_feedforward(robot):
    def stack():
        return [RelativeFootPoseTask(), ComTask(), JointLimitTask(robot)]

    _, com_err, feet_err, com_z, ref = _squat(robot, stack(), cycles=2)
    _, com_err_noff, feet_err_noff, _, _ = _squat(robot, stack(), cycles=2, feedforward=False)
    assert _rms(com_err) < 1e-3 and feet_err.max() < 1e-6
    assert feet_err_noff.max() < 1e-6
    # the CoM does squat 6 cm down and back
    assert com_z.min() == pytest.approx(ref.start[2] - 0.06, abs=2e-4)
    # without the feedforward it lags by about one tick of reference motion: measurably more
    assert _rms(com_err) < 0.8 * _rms(com_err_noff)


def test_squat_joint_trajectory_becomes_periodic(robot):
    """With a joint-limit task over all joints (β = 0.02) the motion is periodic from cycle 2.

    The paper stack (22 joints, β = 1e-3) is not: the stance is far from its comfort posture
    (knees 20° vs 64° mid-range) and its slowest null-space mode takes ≈ 9 s, so it drifts
    for tens of seconds (cycle-to-cycle differences of 0.1-1 rad in the first cycles).
    """
    tasks = [RelativeFootPoseTask(), ComTask(), JointLimitTask(robot, beta=0.02, joints=robot.joint_names)]
    Q, com_err, feet_err, _, _ = _squat(robot, tasks, cycles=3)
    period = 4000
    # the first ticks pull the stance toward the comfort posture faster than the speed limit
    # allows (clipped joints): the feet err ≈ 0.6 mm there, then the task is met again
    assert feet_err.max() < 2e-3 and feet_err[period:].max() < 1e-6
    assert _rms(com_err) < 1e-3
    assert np.abs(Q[2 * period:] - Q[period : 2 * period]).max() < 1e-4
    moved = np.ptp(Q[period:], axis=0)
    assert moved[robot.joint_index("l_knee")] > 0.05  # a real motion, not a standstill


# ----- singularity -----------------------------------------------------------------------
def test_com_driven_above_its_reach_stays_bounded(robot):
    ctrl = paper_stack(robot, zmp="off")
    q = robot.posture()
    ctrl.reset(q)
    com, feet = ctrl.task("com"), ctrl.task("feet")
    c0 = com.desired.copy()
    knees = [robot.joint_index("l_knee"), robot.joint_index("r_knee")]
    dq_max = step_max = 0.0
    for k in range(3000):
        # up 8 cm in 1.5 s (reach: ≈ +3-4 cm with straight knees and raised arms), then held
        com.set_target(c0 + np.array([0.0, 0.0, 0.08 * min(k / 1500, 1.0)]))
        prev = q
        q = ctrl.step(k * DT, q).copy()
        assert np.all(np.isfinite(ctrl.info.dq)) and np.all(np.isfinite(q))
        dq_max = max(dq_max, float(np.linalg.norm(ctrl.info.dq)))
        step_max = max(step_max, float(np.abs(q - prev).max()))
        assert np.all(q[knees] >= robot.lower[knees])
    assert dq_max < 0.5  # the solver's step before the limits
    assert step_max <= max_step(robot).max() + 1e-12
    assert q[knees].max() < 0.05  # knees (almost) straight: at the singularity
    err = np.linalg.norm(com.error)
    assert np.isfinite(err) and 0.02 < err < 0.08  # out of reach, but not running away
    assert np.linalg.norm(feet.error) < 1e-6
    assert not ctrl.info.faults


def test_a_large_com_step_does_not_break_the_feet(robot):
    ctrl = paper_stack(robot, zmp="off")
    q = robot.posture()
    ctrl.reset(q)
    com = ctrl.task("com")
    com.set_target(com.desired + np.array([0.0, 0.0, 0.06]))  # a step, not a ramp
    worst = 0.0
    for k in range(300):
        q = ctrl.step(k * DT, q).copy()
        worst = max(worst, float(np.linalg.norm(ctrl.task("feet").error)))
    assert worst < 1e-3


# ----- limits and faults -----------------------------------------------------------------
@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("noise", [0.0, 0.002])
def test_commands_respect_joint_range_and_speed(robot, seed, noise):
    rng = np.random.default_rng(seed)
    hand = FrameTask(HAND, "pose", name="hand")
    ctrl = WholeBodyController(
        robot, [RelativeFootPoseTask(), ComTask(), hand, JointLimitTask(robot, beta=0.01)]
    )
    q = np.clip(robot.posture() + rng.uniform(-0.3, 0.3, robot.n), robot.lower, robot.upper)
    ctrl.reset(q)
    prev = q.copy()
    saturated = 0
    for k in range(400):
        if k % 100 == 0:  # far targets, most of them out of reach
            R, p = ctrl.kin.relative_foot_pose()
            R_far = pin.exp3(rng.uniform(-2, 2, 3)) @ R
            ctrl.task("feet").set_reference(p + rng.uniform(-0.2, 0.2, 3), R_far)
            ctrl.task("com").set_target(ctrl.kin.com() + rng.uniform(-0.3, 0.3, 3))
            hand.set_target(rng.uniform(-0.5, 0.5, 3), pin.exp3(rng.uniform(-3, 3, 3)))
        q_ref = ctrl.step(k * DT, q).copy()
        assert np.all(np.isfinite(q_ref))
        assert np.all(q_ref >= robot.lower) and np.all(q_ref <= robot.upper)
        assert np.all(np.abs(q_ref - prev) <= max_step(robot) + 1e-12)
        saturated += ctrl.info.saturated + ctrl.info.range_locked + (ctrl.info.speed_scale < 1.0)
        prev = q_ref
        q = q_ref + rng.normal(0.0, noise, robot.n)  # servo error: measured ≠ commanded
    assert saturated > 0  # the limits were exercised (range locks, clamps or speed scaling)



@pytest.mark.parametrize("jit", [None, False], ids=["default_path", "numpy_path"])
@pytest.mark.parametrize("below", [0.0, 0.002], ids=["on_the_stop", "past_the_stop"])
def test_default_stack_holds_the_waist_on_its_stop_without_a_range_lock(robot, below, jit):
    """The default stack's posture task holds the waist at its captured angle, its lower
    limit (the stance), or past it as the encoder of a joint pressed on its stop reads (the
    target is then clipped into the range): the step lands on the limit to rounding, which
    is no range lock (no second solve); the command stays in the range."""
    q = robot.posture()
    w = robot.joint_index("waist_pitch")
    q[w] = robot.lower[w] - below
    with kernels.disabled() if jit is False else contextlib.nullcontext():
        ctrl = default_stack(robot, zmp="off")
    assert ctrl.jit == kernels.resolve(jit)
    ctrl.reset(q)
    com = ctrl.task("com")
    com.reference = SquatReference(com.desired, 0.03, 0.25)
    assert ctrl.task("trunk").desired[0] == robot.lower[w]
    for k in range(300):
        q_ref = ctrl.step(k * DT, q)
        assert ctrl.info.range_locked == 0
        assert q_ref[w] >= robot.lower[w]
        q = q_ref.copy()


def test_command_is_built_from_the_measured_posture(robot):
    """q_ref = q_measured + Δq (not the previous q_ref + Δq) on joints no limit clipped."""
    ctrl = paper_stack(robot, zmp="off")
    q = robot.posture()
    q_ref = ctrl.step(0.0, q).copy()
    rng = np.random.default_rng(7)
    for k in range(1, 20):
        measured = q_ref + rng.uniform(-1e-3, 1e-3, robot.n)  # servo error
        prev = q_ref
        q_ref = ctrl.step(k * DT, measured).copy()
        free = (q_ref > robot.lower) & (q_ref < robot.upper) & (np.abs(q_ref - prev) < max_step(robot))
        assert free.sum() >= robot.n - 2  # (the waist rests on its lower stop at the stance)
        np.testing.assert_allclose(q_ref[free], (measured + ctrl.info.dq)[free], atol=1e-15)


def test_nan_encoder_holds_the_command_and_reports_a_fault(robot):
    ctrl = default_stack(robot, zmp="off")
    _, _, c0 = stance_references(robot)
    ctrl.task("com").set_target(c0 + np.array([0.02, 0.0, 0.0]))
    q = robot.posture()
    for k in range(5):
        q = ctrl.step(k * DT, q).copy()
        assert ctrl.info.faults == []
    held = q.copy()
    for bad_value in (np.nan, np.inf, -np.inf):
        bad = q.copy()
        bad[7] = bad_value
        out = ctrl.step(5 * DT, bad)
        np.testing.assert_array_equal(out, held)
        assert ctrl.info.faults == ["encoder_nonfinite"]
    q = ctrl.step(6 * DT, q).copy()  # clean again: resumes, rate-limited from the held command
    assert ctrl.info.faults == []
    assert np.all(np.isfinite(q)) and np.any(q != held)
    assert np.all(np.abs(q - held) <= max_step(robot) + 1e-12)


def test_faulty_force_readings_never_give_nan(robot):
    ctrl = paper_stack(robot)  # damping regulator
    q = robot.posture()
    forces = front_forces()
    forces["left"] = forces["left"].copy()
    forces["left"][1] = np.nan
    for k in range(50):
        q = ctrl.step(k * DT, q, forces).copy()
        assert np.all(np.isfinite(q))
    assert "left:nan" in ctrl.info.zmp.faults
    assert ctrl.info.zmp.status == "left_faulted"
    zero = {"left": np.zeros(4), "right": np.zeros(4)}  # robot in the air
    for k in range(50, 100):
        q = ctrl.step(k * DT, q, zero).copy()
        assert np.all(np.isfinite(q))
    assert not ctrl.info.zmp.valid


def test_zmp_integral_moves_the_com_back_under_a_forward_zmp(robot):
    """Constant forces with the ZMP 1 cm forward of each sole: the regulator's integral saturates
    at ell_max per axis, with the sign of the weighted ZMP error (y ≠ 0: the right foot is toed
    out, its error is rotated into the left sole frame), and the CoM moves by the injection.

    kv = 0: on a kinematic loop (perfect servos) the CoM velocity damping is unstable, see
    ``test_velocity_damping_needs_a_lagging_plant``.
    """
    ctrl = paper_stack(robot, zmp="damping", zmp_gains={"kv": 0.0, "ki": 5.0, "ell_max": 0.01})
    q = robot.posture()
    ctrl.reset(q)
    com = ctrl.task("com")
    c0 = com.desired.copy()
    forces = front_forces(shift=0.01)
    for k in range(2000):
        q = ctrl.step(k * DT, q, forces).copy()
    eps = ctrl.info.zmp.error
    assert eps[0] < -0.009 and eps[1] > 0.001  # ZMP forward, and the toe-out's y part
    np.testing.assert_allclose(com.injection, [*(0.01 * np.sign(eps)), 0.0], atol=1e-9)
    np.testing.assert_allclose(ctrl.kin.com() - c0, com.injection, atol=2e-5)


def test_velocity_damping_needs_a_lagging_plant(robot):
    """The damping term −kv·LP₈(ċ) on a kinematic loop: the CoM reaches its reference within
    one tick, so the loop gain is ≈ kv·α/dt (α = 0.049 for 8 Hz at 1 kHz). Below 1 it is
    stable; the default kv = 0.4 s on x (≈ 20) is not: it needs the servo and body lag of a
    real robot or a dynamic simulation (docs/balance.md)."""
    def run(kv):
        ctrl = paper_stack(robot, zmp="damping", zmp_gains={"kv": kv})
        q = robot.posture()
        ctrl.reset(q)
        ctrl.task("com").set_target(ctrl.task("com").desired + np.array([0.002, 0.0, 0.0]))
        for k in range(300):
            q = ctrl.step(k * DT, q).copy()
        return np.abs(ctrl.task("com").injection).max(), np.linalg.norm(ctrl.task("com").error)

    inj, err = run(0.004)  # loop gain ≈ 0.5
    assert inj < 1e-6 and err < 1e-6
    inj, _ = run(0.4)
    assert inj > 0.01  # a limit cycle held only by the rate limit


# ----- stack changes while running -------------------------------------------------------
def _standing_with_change(robot, change, blend, ticks=600, t_change=100):
    ctrl = paper_stack(robot, zmp="off")
    q = robot.posture()
    ctrl.reset(q)
    hand = FrameTask(HAND, "position", name="hand")
    jumps, blending = np.empty(ticks), np.empty(ticks, dtype=bool)
    for k in range(ticks):
        if k == t_change and change == "add":
            _, p = ctrl.kin.frame_pose(HAND)
            hand.set_target(p + np.array([0.001, 0.0, 0.0]))  # 1 mm away: a step without blending
            ctrl.add_task(hand, blend_time=blend)
        prev = q
        q = ctrl.step(k * DT, q).copy()
        jumps[k] = np.abs(q - prev).max()
        blending[k] = ctrl.info.blending
    return ctrl, hand, jumps, blending


def test_add_task_blends_in_without_a_jump(robot):
    _, _, base, _ = _standing_with_change(robot, None, 0.0)
    ctrl, hand, jumps, blending = _standing_with_change(robot, "add", 0.2)
    _, _, jumps_hard, _ = _standing_with_change(robot, "add", 0.0)
    window = slice(100, 320)
    assert [t.name for t in ctrl.tasks] == ["feet", "com", "hand", "joint_limits"]
    assert jumps[window].max() <= base[window].max() + 5e-5
    assert jumps.max() <= max_step(robot).max() + 1e-12
    assert jumps_hard[window].max() > 10 * base[window].max()  # without the blend: a jump
    assert not blending[:100].any()
    assert blending[100:299].all() and 199 <= blending.sum() <= 201 and not blending[301:].any()
    assert np.linalg.norm(hand.error) < 1e-6  # and the new task is met after the blend


def _conflict_with_change(robot, change, blend, lift, ticks=1500, t_change=1000):
    hand = FrameTask(HAND, "position", name="hand")
    ctrl = WholeBodyController(robot, [RelativeFootPoseTask(), hand, ComTask(), JointLimitTask(robot)])
    q = robot.posture()
    ctrl.reset(q)
    com = ctrl.task("com")
    c0 = com.desired.copy()
    jumps, blending = np.empty(ticks), np.empty(ticks, dtype=bool)
    for k in range(ticks):
        com.set_target(c0 + np.array([0.0, 0.0, lift * min(k / 500, 1.0)]))
        if k == t_change:
            if change == "remove":
                assert ctrl.remove_task("hand", blend_time=blend) is hand
            elif change == "move":
                ctrl.move_task("hand", 2, blend_time=blend)
        prev = q
        q = ctrl.step(k * DT, q).copy()
        jumps[k] = np.abs(q - prev).max()
        blending[k] = ctrl.info.blending
    return ctrl, jumps, blending


def test_move_task_blends_without_a_jump(robot):
    ctrl, jumps, blending = _conflict_with_change(robot, "move", 0.2, lift=0.025)
    _, jumps_hard, _ = _conflict_with_change(robot, "move", 0.0, lift=0.025)
    window = slice(999, 1300)
    assert [t.name for t in ctrl.tasks] == ["feet", "com", "hand", "joint_limits"]
    # moved below the CoM, the hand gives way to it: with the blend the command's per-tick
    # change grows smoothly; without it, it jumps at once (to the rate limit)
    smooth = np.abs(np.diff(jumps))[window].max()
    assert smooth < 5e-5
    assert np.abs(np.diff(jumps_hard))[window].max() > 20 * smooth
    assert jumps_hard[1000] >= max_step(robot).max() - 1e-12
    assert blending[1000:1199].all() and not blending[1201:].any() and not blending[:1000].any()


def test_remove_task_blends_out_smoothly(robot):
    """Removing the hand that held the CoM 1 mm short of its target (2 cm up): the CoM task
    takes the arm over. With the blend the command's per-tick change grows smoothly; without
    it, it jumps at once."""
    ctrl, jumps, blending = _conflict_with_change(robot, "remove", 0.2, lift=0.02)
    _, jumps_hard, _ = _conflict_with_change(robot, "remove", 0.0, lift=0.02)
    window = slice(999, 1300)
    assert [t.name for t in ctrl.tasks] == ["feet", "com", "joint_limits"]
    smooth = np.abs(np.diff(jumps))[window].max()
    hard = np.abs(np.diff(jumps_hard))[window].max()
    assert smooth < 5e-5 and hard > 10 * smooth
    assert jumps.max() <= max_step(robot).max() + 1e-12
    assert blending[1000:1199].all() and not blending[1201:].any()
    assert np.linalg.norm(ctrl.task("com").error) < 1e-4  # reached without the hand


def test_stack_change_before_start_needs_no_blend(robot):
    ctrl = paper_stack(robot, zmp="off")
    ctrl.add_task(FrameTask(HAND, "position", name="hand"), blend_time=0.2)
    ctrl.step(0.0, robot.posture())
    assert not ctrl.info.blending
    np.testing.assert_allclose(ctrl.task("hand").error, 0.0, atol=1e-12)


# ----- diagnostics -----------------------------------------------------------------------
def test_info_and_status(robot):
    ctrl = paper_stack(robot, zmp="off")
    ctrl.step(0.24, robot.posture())
    t0 = time.perf_counter_ns()
    ctrl.step(0.25, robot.posture())
    wall = time.perf_counter_ns() - t0
    info = ctrl.info
    assert info.t == 0.25 and info.dq.shape == (robot.n,)
    assert set(info.timings_ns) == set(STAGES)
    assert all(v > 0 for v in info.timings_ns.values())  # each stage ran, timed in ns
    assert sum(info.timings_ns.values()) <= wall  # ... within this tick
    lines = ctrl.status().splitlines()
    assert len(lines) == 3 and lines[0].startswith("0: feet") and "joint_limits" in lines[2]


# ----- references ------------------------------------------------------------------------
def test_constant_reference(robot):
    ref = ConstantReference([0.0, 0.01, 0.3])
    p, v = ref(12.0)
    np.testing.assert_array_equal(p, [0.0, 0.01, 0.3])
    np.testing.assert_array_equal(v, 0.0)
    for bad in ([0.0, 0.3], [0.0, np.nan, 0.3]):
        with pytest.raises(InvalidReference):
            ConstantReference(bad)


def test_squat_reference_shape_and_velocity():
    start = np.array([0.01, -0.06, 0.30])
    ref = SquatReference(start, amplitude=0.03, frequency=0.25, t0=1.0)
    for t in (0.0, 0.5, 1.0):  # before and at t0: at the start, still
        p, v = ref(t)
        np.testing.assert_allclose(p, start)
        np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_allclose(ref(3.0)[0], start - [0, 0, 0.06], atol=1e-15)  # bottom at T/2
    np.testing.assert_allclose(ref(5.0)[0], start, atol=1e-15)  # back up after one period
    ts = np.linspace(1.0, 5.0, 41)[1:-1]
    zs = np.array([ref(t)[0][2] for t in ts])
    assert zs.max() <= start[2] and zs.min() >= start[2] - 0.06 - 1e-15
    h = 1e-6
    for t in ts:
        fd = (ref(t + h)[0][2] - ref(t - h)[0][2]) / (2 * h)
        assert ref(t)[1][2] == pytest.approx(fd, rel=1e-6, abs=1e-9)
        np.testing.assert_array_equal(ref(t)[1][:2], 0.0)
    assert max(abs(ref(t)[1][2]) for t in ts) == pytest.approx(0.03 * 2 * math.pi * 0.25, rel=1e-2)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"start": [0.0, 0.3]},
        {"start": [0.0, 0.0, np.nan]},
        {"amplitude": -0.01},
        {"frequency": float("nan")},
        {"frequency": -1.0},
        {"t0": float("inf")},
    ],
)
def test_squat_reference_bad_parameters_raise(kwargs):
    args = {"start": [0.0, 0.0, 0.3]} | kwargs
    with pytest.raises(InvalidReference):
        SquatReference(**args)


# ----- start from a held command ---------------------------------------------------------
def test_reset_with_the_held_command_starts_from_it_and_fades_the_offset(robot):
    """A robot that settled under a fixed command sags below it. reset(q, q_command=held):
    the first q_ref is the held command (no drop to the sagged posture), then the offset to the
    controller's own command fades with a smoothstep over start_blend."""
    held = robot.posture()
    q = held - 0.01 * np.sign(robot.servo_stiffness) * np.linspace(-1.0, 1.0, robot.n)  # "sag"
    q = np.clip(q, robot.lower, robot.upper)
    # (align_to_support=None: the CoM target then stays put, so with q held fixed the
    # controller's own command is constant and the fade shows alone)
    free = default_stack(robot, StackConfig(align_to_support=None), zmp="off")
    free.reset(q)
    own = np.array([free.step(k * DT, q).copy() for k in range(1300)])
    faded = default_stack(robot, StackConfig(align_to_support=None), zmp="off")
    faded.reset(q, q_command=held, start_blend=1.0)
    cmds = np.array([faded.step(k * DT, q).copy() for k in range(1300)])
    np.testing.assert_allclose(cmds[0], held, atol=1e-12)
    assert np.abs(own[0] - held).max() > 0.005  # without it, the first command drops
    # (own reaches its steady command within a few ticks: its first steps are rate-limited
    # from the sagged posture; the offset is taken against the unlimited command q + Δq)
    np.testing.assert_allclose(own[100], own[-1], atol=1e-12)
    offset = held - own[-1]
    for k, s in ((250, 0.25), (500, 0.5), (750, 0.75)):
        w = 1.0 - s * s * (3.0 - 2.0 * s)
        np.testing.assert_allclose(cmds[k] - own[k], w * offset, atol=1e-9)
    np.testing.assert_allclose(cmds[1000:], own[1000:], atol=1e-12)  # faded out
    # continuous: a smoothstep's slope is at most 1.5 / T, so ≤ 1.5 |offset| dt / T per tick
    assert np.abs(np.diff(cmds, axis=0)).max() <= 1.5 * np.abs(offset).max() * DT / 1.0 + 1e-9


def test_reset_with_the_held_command_rejects_bad_input(robot):
    ctrl = default_stack(robot, zmp="off")
    with pytest.raises(InvalidConfiguration):
        ctrl.reset(robot.posture(), q_command=robot.posture()[:3])
    with pytest.raises(InvalidConfiguration, match="start_blend"):
        ctrl.reset(robot.posture(), q_command=robot.posture(), start_blend=-1.0)


def test_jit_false_is_chosen_once_for_the_solver_and_the_zmp_estimate(robot, monkeypatch):
    """``jit=False`` at construction: the solver and the ZMP estimate never call their
    compiled kernels (made to fail here), whatever the global default says."""
    from wbc.solver import compiled

    def fail(*args, **kwargs):
        raise AssertionError("a compiled kernel ran")

    ctrl = WholeBodyController(robot, [RelativeFootPoseTask(), ComTask(), JointLimitTask(robot)],
                               jit=False)
    assert not (ctrl.solver.jit or ctrl.zmp_estimator.jit or ctrl.kin.jit)
    for name in ("solve_stack", "solve_levels"):
        monkeypatch.setattr(compiled, name, fail)
    monkeypatch.setattr(sensing_kernels, "zmp_estimate", fail)
    q = robot.posture()
    forces = {"left": np.full(4, 10.0), "right": np.full(4, 12.0)}
    for k in range(3):
        q = ctrl.step(k * 0.001, q, forces).copy()
    assert ctrl.info.zmp.valid and not ctrl.info.faults
