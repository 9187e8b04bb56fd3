"""The compiled kernels (``wbc.kernels``) against the plain NumPy path they replace.

The regression test of the tick: inputs (encoders, foot forces) recorded from a MuJoCo run
(stand, a push, then a squat) are replayed into two controllers, one on the compiled path and
one on the NumPy reference path (``jit=False``, built and stepped under
``kernels.disabled()``), and their commands must agree to 1e-10 rad every tick — for the
paper's three-task stack, for the default stack (posture tasks, sag compensation) and across
a stack change. Then the pieces one by one: SO(3) log against Pinocchio's, the reference-sole
kinematics, the tasks, the ZMP estimator, filter and regulator, the limits. No timing here:
speed is shown by ``wbc bench``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc import kernels
from wbc.controller import SquatReference, paper_stack
from wbc.controller.zmp_regulation import VelocityDampingIntegral
from wbc.model import Kinematics
from wbc.sensing.filters import FilteredDerivative
from wbc.sensing.zmp import HOAP3_SENSOR_XY, ZmpEstimator
from wbc.solver import RecursiveSolver, StackLevel, solve_recursive
from wbc.tasks import (
    ComTask,
    FrameTask,
    JointLimitTask,
    PostureTask,
    RelativeFootPoseTask,
    TickContext,
)

pytestmark = pytest.mark.skipif(
    not kernels.ENABLED, reason="compiled kernels off (numba missing or WBC_NO_JIT set)"
)

TOL = 1e-10


@pytest.fixture(scope="module")
def recording(robot):
    """(t, q, forces) of 1.5 s of the three-task controller on the simulated robot: 0.4 s
    standing, a 6 N push for 0.1 s, then a squat (3 cm, 1 Hz)."""
    from wbc.sim.mujoco_backend import MujocoRobot

    sim = MujocoRobot(robot)
    sim.reset()
    sim.settle(0.5)
    ctrl = paper_stack(robot, zmp="damping", dt=sim.dt, literal=True)
    state = sim.read()
    t0 = sim.time
    ctrl.reset(state.q)
    sim.push(np.array([6.0, 0.0, 0.0]), start=t0 + 0.4, duration=0.1)
    com = ctrl.task("com")
    frames = []
    for k in range(1500):
        if k == 600:
            com.reference = SquatReference(com.desired.copy(), 0.03, 1.0, t0=0.6)
        state = sim.read()
        t = sim.time - t0
        frames.append((t, state.q.copy(), {s: f.copy() for s, f in state.forces.items()}))
        sim.command(ctrl.step(t, state.q, state.forces))
        sim.step()
    assert not sim.fell()
    return frames


def _replay(robot, frames, literal: bool, jit: bool, change_at: int | None = None):
    """Commands (ticks, n) of a fresh controller fed the recorded inputs."""

    def build():
        return paper_stack(robot, zmp="damping", literal=literal)

    def go(ctrl):
        out = np.empty((len(frames), robot.n))
        ctrl.reset(frames[0][1], t=frames[0][0])
        com = ctrl.task("com")
        for k, (t, q, forces) in enumerate(frames):
            if k == 600:
                com.reference = SquatReference(com.desired.copy(), 0.03, 1.0, t0=0.6)
            if change_at is not None and k == change_at:
                hand = FrameTask("l_hand_tip", "pose", gain=0.5, name="hand")
                ctrl.add_task(hand, blend_time=0.2)
            out[k] = ctrl.step(t, q, forces)
        return out, ctrl

    if jit:
        ctrl = build()
        assert ctrl.jit and ctrl.kin.jit and ctrl.solver.jit
        return go(ctrl)
    with kernels.disabled():
        ctrl = build()
        assert not (ctrl.jit or ctrl.kin.jit or getattr(ctrl.solver, "jit", False))
        return go(ctrl)


@pytest.mark.parametrize("literal", [True, False], ids=["three_tasks", "default_stack"])
def test_commands_match_the_numpy_path_on_a_recorded_run(robot, recording, literal):
    fast, ctrl_fast = _replay(robot, recording, literal, jit=True)
    ref, ctrl_ref = _replay(robot, recording, literal, jit=False)
    assert np.isfinite(fast).all()
    assert np.abs(fast - ref).max() < TOL
    np.testing.assert_allclose(ctrl_fast.info.dq, ctrl_ref.info.dq, atol=TOL, rtol=0)
    for a, b in zip(ctrl_fast.tasks, ctrl_ref.tasks, strict=True):
        np.testing.assert_allclose(a.error, b.error, atol=TOL, rtol=0)
    assert ctrl_fast.info.saturated == ctrl_ref.info.saturated
    assert ctrl_fast.info.speed_scale == pytest.approx(ctrl_ref.info.speed_scale, abs=TOL)


def test_commands_match_across_a_stack_change(robot, recording):
    frames = recording[:1000]
    fast, ctrl = _replay(robot, frames, True, jit=True, change_at=300)
    ref, _ = _replay(robot, frames, True, jit=False, change_at=300)
    assert [t.name for t in ctrl.tasks] == ["feet", "com", "hand", "joint_limits"]
    assert np.abs(fast - ref).max() < TOL


# ----- the pieces ------------------------------------------------------------------------------


def test_solver_kernel_with_a_damped_com_keeps_exact_projectors(robot):
    """The stance stack feet ≻ CoM ≻ posture ≻ hand ≻ joint limits with the generic damping
    (the CoM's projected σ_min ≈ 0.021 < ε = 0.04: damped): the compiled solver gives the
    reference Δq to 1e-10, the pseudo-inverses it stacks are the exact ones (P = I − J̃^†ᵀ J̃
    idempotent, J_CoM P = 0), and the lower levels leave the CoM step unchanged."""
    q = robot.posture()
    kin = Kinematics(robot)
    kin.update(q)
    posture = PostureTask(robot, gain=0.1)
    hand = FrameTask("l_hand_tip", "position", name="hand")
    tasks = [RelativeFootPoseTask(), ComTask(), posture, hand, JointLimitTask(robot)]
    for t in tasks:
        t.reset(kin)
    posture.set_target(q + 0.05)
    hand.set_target(kin.frame_pose("l_hand_tip")[1] + np.array([0.02, -0.01, 0.03]))
    ctx = TickContext()
    levels = [StackLevel(*t.compute(kin, ctx)) for t in tasks]
    ref = solve_recursive(levels, robot.n)
    J_com = kin.com_jacobian()
    fast = RecursiveSolver(robot.n, jit=True)
    dq = fast.solve(levels)
    np.testing.assert_allclose(dq, ref.dq, atol=TOL, rtol=0)
    np.testing.assert_allclose(J_com @ dq, J_com @ ref.dq_levels[1], atol=1e-9)
    rows = sum(lv.jacobian.shape[0] for lv in levels[:-1])
    P = np.eye(robot.n) - fast._Jpt[:rows].T @ fast._Jt[:rows]
    np.testing.assert_allclose(P @ P, P, atol=1e-9)
    np.testing.assert_allclose(J_com @ P, 0.0, atol=1e-9)
    with kernels.disabled():
        np.testing.assert_allclose(RecursiveSolver(robot.n).solve(levels), ref.dq, atol=TOL,
                                   rtol=0)


def test_log3_matches_pinocchio_everywhere():
    rng = np.random.default_rng(0)
    out = np.empty(3)
    worst = 0.0
    for k in range(4000):
        w = rng.normal(size=3)
        w /= np.linalg.norm(w)
        kind = k % 4
        if kind == 0:
            angle = rng.uniform(0.0, np.pi)
        elif kind == 1:  # the Taylor branch near 0
            angle = 10 ** rng.uniform(-12, -3)
        elif kind == 2:  # the symmetric-part branch near π
            angle = np.pi - 10 ** rng.uniform(-12, -2)
        else:
            angle = np.pi
        R = pin.exp3(angle * w)
        kernels.log3(R, out)
        worst = max(worst, float(np.abs(out - pin.log3(R)).max()))
    kernels.log3(np.eye(3), out)
    assert np.array_equal(out, np.zeros(3))
    assert worst < TOL


@pytest.mark.parametrize("side", ["left", "right"])
def test_kinematics_match_the_numpy_path(robot, random_postures, side):
    fast, ref = Kinematics(robot, side, jit=True), Kinematics(robot, side, jit=False)
    frames = ["l_sole", "r_sole", "l_hand_tip", "head_top", "imu"]
    for q in [robot.posture(), *random_postures(robot, 8, seed=5)]:
        fast.update(q)
        ref.update(q)
        np.testing.assert_allclose(fast.com(), ref.com(), atol=1e-14, rtol=0)
        np.testing.assert_allclose(fast.com_jacobian(), ref.com_jacobian(), atol=1e-14, rtol=0)
        for name in frames:
            np.testing.assert_allclose(fast.frame_jacobian(name), ref.frame_jacobian(name),
                                       atol=1e-14, rtol=0)
            for a, b in zip(fast.frame_pose(name), ref.frame_pose(name), strict=True):
                np.testing.assert_allclose(a, b, atol=1e-14, rtol=0)
    fast.set_reference_foot("left" if side == "right" else "right")
    ref.set_reference_foot(fast.reference_foot)
    np.testing.assert_allclose(fast.relative_foot_jacobian(), ref.relative_foot_jacobian(),
                               atol=1e-14, rtol=0)


def test_zmp_estimator_compiled_matches_python(robot):
    rng = np.random.default_rng(3)
    est = ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY, max_force=200.0)
    kin = Kinematics(robot)
    kin.update(robot.posture())
    R_l, R_r = kin.sole_rotations()
    cases = [rng.uniform(0, 20, (2, 4)) for _ in range(50)]
    cases += [np.array([[0.1, 0.2, 0.0, 0.3], [5, 6, 7, 8.0]]),  # left unloaded
              np.array([[5, 6, 7, 8.0], [0.0, 0.0, 0.0, 0.0]]),  # right lifted
              np.zeros((2, 4)),  # no contact
              np.array([[-0.3, 6, 7, 8.0], [5, 6, 7, 8.0]]),  # slightly negative: clipped
              np.array([[-3.0, 6, 7, 8.0], [5, 6, 7, 8.0]]),  # negative: a fault
              np.array([[np.nan, 6, 7, 8.0], [5, 6, 7, 8.0]]),
              np.array([[5, 6, 7, 8.0], [5, np.inf, 7, 8.0]]),
              np.array([[5, 6, 700, 8.0], [5, 6, 7, 8.0]])]  # over range
    for f in cases:
        fast = est.update(f[0], f[1], R_l, R_r)
        with kernels.disabled():
            ref = est.update(f[0], f[1], R_l, R_r)
        for name in ref.__slots__:
            a, b = getattr(fast, name), getattr(ref, name)
            assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, name


def test_filter_and_regulator_compiled_match_numpy():
    rng = np.random.default_rng(4)
    fd_fast, fd_ref = FilteredDerivative(20.0, 0.001, 2), FilteredDerivative(20.0, 0.001, 2)
    reg_fast, reg_ref = VelocityDampingIntegral(), VelocityDampingIntegral()
    est = ZmpEstimator(HOAP3_SENSOR_XY, HOAP3_SENSOR_XY)
    for k in range(300):
        x = rng.normal(size=2)
        f = rng.uniform(0, 8, (2, 4)) if k % 7 else np.zeros((2, 4))
        zmp = est.update(f[0], f[1])
        a, r1 = fd_fast.update(x).copy(), reg_fast.update(zmp, np.r_[x, 0.3], 0.001).copy()
        with kernels.disabled():
            b, r2 = fd_ref.update(x).copy(), reg_ref.update(zmp, np.r_[x, 0.3], 0.001).copy()
        assert np.array_equal(a, b) and np.array_equal(r1, r2)
    assert np.array_equal(reg_fast.integral, reg_ref.integral)


def test_limits_kernel_matches_numpy(robot):
    rng = np.random.default_rng(6)
    fast = paper_stack(robot, zmp="off", literal=True)
    with kernels.disabled():
        ref = paper_stack(robot, zmp="off", literal=True)
    q0 = robot.posture()
    for c in (fast, ref):
        c.reset(q0)
    for _ in range(200):
        q = np.clip(q0 + rng.normal(0, 0.02, robot.n), robot.lower, robot.upper)
        dq = rng.normal(0, 0.01, robot.n) * rng.choice([0.01, 1.0, 30.0])
        assert fast._apply_limits_jit(q, dq)
        ref._apply_limits(q, dq)
        assert np.array_equal(fast.q_ref, ref.q_ref)
        assert fast.info.saturated == ref.info.saturated
        assert fast.info.speed_scale == ref.info.speed_scale
    assert not fast._apply_limits_jit(q0, np.full(robot.n, np.nan))  # left to the NumPy path


def test_switch_off():
    with kernels.disabled():
        assert not kernels.ENABLED and not kernels.resolve(None)
        assert kernels.resolve(True)  # an explicit request still gets the kernels
    assert kernels.resolve(None) == kernels.ENABLED
    assert not kernels.resolve(False)
