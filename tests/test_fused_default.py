"""The default stack's fused tick (``wbc.controller.fused_default``) against the ordinary
compiled tick and the NumPy path: the same commands, task errors, fade and sag state, on
kinematic loops with seeded random disturbances, foot forces and pushes toward the joint
limits (the fade and the range lock at work); the hands stack; the fallbacks."""

from __future__ import annotations

import numpy as np
import pytest

from wbc import kernels
from wbc.controller import SquatReference, default_stack
from wbc.controller.fused_default import FusedDefaultTick
from wbc.exceptions import WbcError
from wbc.tasks import FrameTask

pytestmark = pytest.mark.skipif(
    not kernels.ENABLED, reason="compiled kernels off (numba missing or WBC_NO_JIT set)"
)

TOL = 1e-10


def _build(robot, jit, hands=False):
    if jit:
        ctrl = default_stack(robot, zmp="damping")
    else:
        with kernels.disabled():
            ctrl = default_stack(robot, zmp="damping")
    if hands:
        ctrl.add_task(FrameTask("l_hand_tip", "position"), blend_time=0.0)
        ctrl.add_task(FrameTask("r_hand_tip", "position"), blend_time=0.0)
    return ctrl


def _forces(robot, rng, k, kind):
    if kind == "none":
        return None
    mg = robot.total_mass * 9.81
    out = {}
    for side in ("left", "right"):
        n = len(robot.feet[side].sensor_xy)
        if kind == "lifted" and side == "right" and k % 50 < 25:
            out[side] = np.zeros(n)
        else:
            out[side] = mg / (2 * n) * (1.0 + 0.2 * rng.standard_normal(n))
    return out


def _run(robot, ctrl, seed, ticks, forces, noise, push, held=True):
    """A kinematic loop: the command, pulled back toward the start posture, plus seeded
    noise, and with ``push`` a joint set that far inside its range limit every 40 ticks;
    ``held``: from a held command, faded out over 0.3 s (the start fade)."""
    rng = np.random.default_rng(seed)
    q0 = robot.posture()
    q = q0.copy()
    if held:
        ctrl.reset(q, q_command=q + 0.01 * rng.standard_normal(robot.n), start_blend=0.3)
    else:
        ctrl.reset(q)
    com = ctrl.task("com")
    com.reference = SquatReference(com.desired.copy(), 0.04, 2.0)
    out = []
    fused = 0
    for k in range(ticks):
        q = q0 + 0.3 * (q - q0) + noise * rng.standard_normal(robot.n)
        if push and k % 40 == 7:
            i = rng.integers(robot.n)
            q[i] = robot.upper[i] - push if rng.random() < 0.5 else robot.lower[i] + push
        q = ctrl.step(k * 1e-3, q, _forces(robot, rng, k, forces)).copy()
        info = ctrl.info
        fused += info.timings_ns["limits"] == 0
        out.append(np.concatenate(
            [q, info.dq, ctrl.solver.activation, ctrl.solver.direction,
             ctrl.sag_compensation.offset, [ctrl.sag_compensation.alpha, info.saturated,
                                            info.range_locked, info.speed_scale]]
            + [np.concatenate([t.error, t._e]) for t in ctrl.tasks]))
    return np.array(out), fused


@pytest.mark.parametrize("hands", [False, True], ids=["default", "hands"])
@pytest.mark.parametrize(("seed", "forces", "push"),
                         [(0, "both", 1e-3), (1, "lifted", 0.05), (2, "none", 0.02)])
def test_fused_tick_matches_the_ordinary_tick(robot, hands, seed, forces, push):
    fused = _build(robot, True, hands)
    assert isinstance(fused._fused, FusedDefaultTick)
    ordinary = _build(robot, True, hands)
    ordinary._fused = None
    a, count = _run(robot, fused, seed, 900, forces, 2e-3, push)
    b, none = _run(robot, ordinary, seed, 900, forces, 2e-3, push)
    assert none == 0 and count == 900  # the start fade and the support alignment too
    assert np.abs(a - b).max() <= TOL
    n = robot.n
    assert a[:, 2 * n : 3 * n].min() < 1.0  # the fade at work
    assert a[:, 5 * n + 2].max() > 0  # the range lock held joints


@pytest.mark.parametrize("hands", [False, True], ids=["default", "hands"])
def test_fused_tick_matches_the_numpy_path(robot, hands):
    fused = _build(robot, True, hands)
    numpy = _build(robot, False, hands)
    assert numpy._fused is None
    a, count = _run(robot, fused, 3, 900, "both", 1e-3, 0.0)
    with kernels.disabled():
        c, _ = _run(robot, numpy, 3, 900, "both", 1e-3, 0.0)
    assert count == 900
    assert np.abs(a - c).max() <= TOL


def test_one_compiled_signature(robot):
    from wbc.controller.fused_default import default_tick

    for hands, forces in ((False, "both"), (True, "none"), (False, "lifted")):
        _run(robot, _build(robot, True, hands), 4, 560, forces, 2e-3, 1e-3)
    assert len(default_tick.signatures) == 1


def _states(ctrl):
    """Each kind of state the fused tick hands back to the ordinary tick."""
    yield "weight", lambda: setattr(ctrl.task("pelvis"), "weight", 0.5)
    yield "max_step", lambda: setattr(ctrl.task("arms"), "max_step", 0.01)
    yield "measured", lambda: setattr(ctrl.sag_compensation, "forces", "measured")
    yield "frame_reference", lambda: setattr(ctrl.task("pelvis"), "reference",
                                             lambda t: (None, None, np.zeros(3)))


@pytest.mark.parametrize("state", ["weight", "max_step", "measured", "frame_reference"])
def test_states_the_fused_tick_leaves_to_the_ordinary_one(robot, state):
    runs = []
    for use in (True, False):
        ctrl = _build(robot, True)
        if not use:
            ctrl._fused = None
        dict(_states(ctrl))[state]()
        run, count = _run(robot, ctrl, 5, 600, "both", 1e-3, 0.05)
        assert count == 0
        runs.append(run)
    assert np.abs(runs[0] - runs[1]).max() <= TOL


def test_a_solve_the_kernels_give_up_goes_to_the_reference(robot):
    """A non-finite joint-limit error: both ticks run the NumPy reference and agree."""
    outcomes = []
    for use in (True, False):
        ctrl = _build(robot, True)
        if not use:
            ctrl._fused = None
        _run(robot, ctrl, 6, 600, "both", 1e-3, 0.0)
        ctrl.task("joint_limits").q_med[3] = np.nan
        try:
            out = ctrl.step(0.6, robot.posture() + 1e-3).copy()
            outcomes.append((None, out, list(ctrl.info.faults)))
        except WbcError as exc:
            outcomes.append((type(exc), str(exc), None))
    (e1, o1, f1), (e2, o2, f2) = outcomes
    assert e1 is e2 and f1 == f2
    if e1 is None:
        assert np.abs(o1 - o2).max() <= TOL
    else:
        assert o1 == o2


def test_a_planned_com_acceleration_and_single_support(robot):
    """The sag compensation's planned CoM acceleration (its force is then Python's) and its
    single-support blend, switched mid-run: the same as the ordinary tick."""
    runs = []
    for use in (True, False):
        ctrl = _build(robot, True)
        if not use:
            ctrl._fused = None
        rng = np.random.default_rng(9)
        q = robot.posture()
        ctrl.reset(q)
        out = []
        for k in range(800):
            if k == 550:
                ctrl.set_com_acceleration(np.array([0.3, -0.1, 0.2]))
                ctrl.set_support("left")
            if k == 700:
                ctrl.set_com_acceleration(np.zeros(3))
                ctrl.set_support(None)
            q = ctrl.step(k * 1e-3, q + 1e-3 * rng.standard_normal(robot.n),
                          _forces(robot, rng, k, "both")).copy()
            sag = ctrl.sag_compensation
            out.append(np.concatenate([q, ctrl.info.dq, sag.offset, sag._accel_force,
                                       [sag.alpha]]))
        if use:
            assert ctrl.info.timings_ns["limits"] == 0
        runs.append(np.array(out))
    assert np.abs(runs[0] - runs[1]).max() <= TOL


def test_a_target_set_every_tick_is_refilled_not_repacked(robot, monkeypatch):
    """A walk turns the pelvis target every tick (`FrameTask.set_target` copies): the fused
    tick copies the new values into the arrays it packed instead of packing again, with the
    ordinary tick's commands; a target of another shape still repacks."""
    packs = []
    original = FusedDefaultTick._pack_default
    monkeypatch.setattr(FusedDefaultTick, "_pack_default",
                        lambda self, *a: packs.append(1) or original(self, *a))
    runs = []
    for use in (True, False):
        ctrl = _build(robot, True)
        if not use:
            ctrl._fused = None
        rng = np.random.default_rng(4)
        q = robot.posture()
        ctrl.reset(q)
        pelvis = next(t for t in ctrl.tasks if type(t) is FrameTask and t.frame == "pelvis")
        R0 = None
        out = []
        for k in range(400):
            q = ctrl.step(k * 1e-3, q + 1e-3 * rng.standard_normal(robot.n),
                          _forces(robot, rng, k, "both")).copy()
            R0 = pelvis.R_desired.copy() if R0 is None else R0
            yaw = 0.3 * k / 400
            Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0],
                           [0.0, 0.0, 1.0]])
            velocity = np.zeros(pelvis.dim)
            velocity[-1] = 0.75
            pelvis.set_target(rotation=Rz @ R0, velocity=velocity)
            out.append(np.concatenate([q, ctrl.info.dq, pelvis.error]))
        runs.append(np.array(out))
        if use:
            assert ctrl.info.timings_ns["limits"] == 0  # fused to the end
            assert len(packs) <= 2  # the first tick's, not one per tick
    assert np.abs(runs[0] - runs[1]).max() <= TOL
