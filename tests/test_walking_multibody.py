"""The second stage of the preview control: the multibody ZMP of a planned walk and the CoM
correction it gives (`wbc.walking.multibody`, `WalkPattern(robot=..., q=...)`)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.exceptions import WalkingError
from wbc.walking import StepBounds, StepCommand, WalkPattern, plan_footsteps
from wbc.walking.multibody import multibody_zmp


@pytest.fixture(scope="module")
def start(robot):
    """The walking stance: its joints, the feet and the CoM in the stance frame."""
    q = robot.posture("walk")
    model, data = robot.model, robot.model.createData()
    x = robot.full_configuration(q)
    pin.framesForwardKinematics(model, data, x)
    soles = [data.oMf[model.getFrameId(robot.feet[s].sole_frame)].translation for s in ("left", "right")]
    mid = 0.5 * (soles[0] + soles[1])
    com = pin.centerOfMass(model, data, x) - mid
    left, right = ((*(p - mid)[:2], 0.0) for p in soles)
    bounds = StepBounds.from_robot(robot, nominal_width=float(np.hypot(*(soles[0] - soles[1])[:2])))
    return q, left, right, bounds, com


def _plan(start, steps, **kwargs):
    _, left, right, bounds, _ = start
    return plan_footsteps(StepCommand(steps, step_time=0.8, **kwargs), left, right, bounds)


def _feet(pattern):
    return {s: (pattern.foot_pos[s], pattern.foot_yaw[s]) for s in ("left", "right")}


def test_standing_still_the_multibody_zmp_is_under_the_com(robot, start):
    q, *_, com = start
    pattern = WalkPattern(_plan(start, 0), com[2], 0.001)  # the CoM midway between the feet
    zmp = multibody_zmp(robot, q, pattern.t, pattern.com, _feet(pattern))
    assert np.max(np.abs(zmp - pattern.com)) < 1e-6
    second = WalkPattern(_plan(start, 0), com[2], 0.001, robot=robot, q=q)
    assert np.max(np.abs(second.com - pattern.com)) < 1e-6


def test_the_second_stage_brings_the_multibody_zmp_onto_the_reference(robot, start):
    q, *_, com = start
    plan = _plan(start, 4, step_length=0.05)
    first = WalkPattern(plan, com[2], 0.001, com[:2])
    second = WalkPattern(plan, com[2], 0.001, com[:2], robot=robot, q=q)
    assert second.zmp_multibody is not None and first.zmp_multibody is None
    np.testing.assert_array_equal(second.zmp, first.zmp)  # the reference is the same

    def rms(pattern):
        err = multibody_zmp(robot, q, pattern.t, pattern.com, _feet(pattern)) - pattern.zmp
        return float(np.sqrt(np.mean(np.sum(err**2, axis=1))))

    before, after = rms(first), rms(second)
    assert before > 2e-3  # the swing legs move the ZMP by millimetres
    assert after < 0.3 * before
    assert np.max(np.abs(second.com - first.com)) < 5e-3  # a correction, not another plan


def test_the_second_stage_needs_the_joints_and_a_reachable_plan(robot, start):
    q, *_, com = start
    plan = _plan(start, 2, step_length=0.05)
    with pytest.raises(WalkingError, match="joints"):
        WalkPattern(plan, com[2], 0.001, com[:2], robot=robot)
    pattern = WalkPattern(plan, com[2], 0.001, com[:2])
    far = pattern.com + np.array([0.3, 0.0])
    with pytest.raises(WalkingError, match="reach"):
        multibody_zmp(robot, q, pattern.t, far, _feet(pattern))
