"""The paper stack's fused tick (``wbc.controller.fused``) against the ordinary compiled tick
and the NumPy path: the same commands, task errors, regulator state and tick record, on
kinematic loops with seeded random gains, disturbances, foot forces and targets; the
fallbacks (a state the fused tick does not handle) and the reference solve."""

from __future__ import annotations

import numpy as np
import pytest

from wbc import kernels
from wbc.controller import SquatReference, default_stack, paper_stack
from wbc.controller.fused import FusedPaperTick
from wbc.exceptions import WbcError

pytestmark = pytest.mark.skipif(
    not kernels.ENABLED, reason="compiled kernels off (numba missing or WBC_NO_JIT set)"
)

TOL = 1e-10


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


def _build(robot, seed, jit, max_error=None):
    rng = np.random.default_rng(seed)
    gains = dict(feet_gain=rng.uniform(0.3, 1.0), com_gain=rng.uniform(0.3, 1.0),
                 beta=rng.uniform(1e-4, 1e-2))
    if jit:
        ctrl = paper_stack(robot, zmp="damping", **gains)
    else:
        with kernels.disabled():
            ctrl = paper_stack(robot, zmp="damping", **gains)
    com = ctrl.task("com")
    com.max_error = max_error
    com.lead = ctrl.task("feet").lead = rng.uniform(0.0, 0.05)
    return ctrl


def _run(robot, ctrl, seed, ticks, forces, reference, record):
    """Steps a kinematic loop (the command is the next posture, plus seeded noise and a push
    toward the joint limits now and then); returns what ``record`` reads per tick."""
    rng = np.random.default_rng(seed + 1)
    q = robot.posture()
    ctrl.reset(q)
    com = ctrl.task("com")
    if reference == "squat":
        com.reference = SquatReference(com.desired.copy(), 0.04, 2.0)
    elif reference == "list":  # not an array: converted by set_target
        com.reference = lambda t: ([0.0, 0.0, com.desired[2]], [0.0, 0.0, 0.0])
    elif reference == "reads":  # reads this tick's ZMP measurement and kinematics

        def reads(t):
            zmp = ctrl.info.zmp
            shift = np.zeros(3) if zmp is None else np.append(0.1 * zmp.error, 0.0)
            return ctrl.kin.com() + 0.01 * shift + 1e-3, np.zeros(3)

        com.reference = reads
    out = []
    for k in range(ticks):
        q = q + 2e-3 * rng.standard_normal(robot.n)
        if k % 40 == 7:  # toward a joint's range limit: the range lock's work
            i = rng.integers(robot.n)
            q[i] = robot.upper[i] - 1e-3 if rng.random() < 0.5 else robot.lower[i] + 1e-3
        q = ctrl.step(k * 1e-3, q, _forces(robot, rng, k, forces)).copy()
        out.append(record(ctrl, q))
    return out


def _record(ctrl, q):
    feet, com, limits = ctrl.task("feet"), ctrl.task("com"), ctrl.task("joint_limits")
    info = ctrl.info
    return np.concatenate([q, info.dq, feet.error, feet._e, com.error, com._e, com.injection,
                           com.desired, com.velocity, com.regulator._state, limits.error,
                           [info.saturated, info.range_locked, info.speed_scale]])


CASES = [("squat", "both", None), ("squat", "none", None), ("fixed", "lifted", None),
         ("squat", "both", 0.004), ("list", "both", 0.002), ("reads", "both", None),
         ("reads", "lifted", 0.003)]


@pytest.mark.parametrize(("reference", "forces", "max_error"), CASES)
@pytest.mark.parametrize("seed", [0, 1])
def test_fused_tick_matches_the_ordinary_tick_and_numpy(robot, seed, reference, forces,
                                                        max_error):
    fused = _build(robot, seed, True, max_error)
    assert isinstance(fused._fused, FusedPaperTick)
    ordinary = _build(robot, seed, True, max_error)
    ordinary._fused = None
    numpy = _build(robot, seed, False, max_error)
    assert numpy._fused is None
    a = np.array(_run(robot, fused, seed, 400, forces, reference, _record))
    b = np.array(_run(robot, ordinary, seed, 400, forces, reference, _record))
    with kernels.disabled():
        c = np.array(_run(robot, numpy, seed, 400, forces, reference, _record))
    assert fused.info.timings_ns["limits"] == 0  # the fused tick ran
    assert np.abs(a - b).max() <= TOL
    assert np.abs(a - c).max() <= TOL
    assert b[:, -2].max() > 0  # the range lock held joints on some ticks


def _states(robot, ctrl):
    """One tick on each kind of state the fused tick hands back to the ordinary tick."""
    com = ctrl.task("com")
    yield "weight", lambda: setattr(com, "weight", 0.5)
    yield "align", lambda: setattr(com, "align_to_support", 0.2)
    yield "fade", lambda: setattr(ctrl.solver, "limit_margin", 0.05)


@pytest.mark.parametrize("state", ["weight", "align", "fade"])
def test_states_the_fused_tick_leaves_to_the_ordinary_one(robot, state):
    runs = []
    for use in (True, False):
        ctrl = _build(robot, 3, True)
        if not use:
            ctrl._fused = None
        dict(_states(robot, ctrl))[state]()

        def record(c, q):
            return np.concatenate([q, c.task("com").error, c.info.dq])

        runs.append(np.array(_run(robot, ctrl, 3, 150, "both", "squat", record)))
        if use:
            assert ctrl.info.timings_ns["limits"] != 0  # the ordinary tick ran
            assert ctrl._fused.step(ctrl, 0.2, robot.posture(), None) == 0
    assert np.abs(runs[0] - runs[1]).max() <= TOL


def test_which_stacks_are_fused(robot):
    from wbc.controller.fused_default import FusedDefaultTick

    assert type(paper_stack(robot)._fused) is FusedPaperTick
    assert type(default_stack(robot)._fused) is FusedDefaultTick  # tests/test_fused_default.py
    with kernels.disabled():
        assert paper_stack(robot)._fused is None
    ctrl = paper_stack(robot)
    ctrl.remove_task("joint_limits", blend_time=0.0)
    assert ctrl._fused is None


def test_a_solve_the_kernels_give_up_goes_to_the_reference(robot):
    """A non-finite joint-limit error (a NaN mid-range): the compiled solve returns its
    status; both ticks then run the NumPy reference and agree, whatever it does."""
    outcomes = []
    for use in (True, False):
        ctrl = _build(robot, 4, True)
        if not use:
            ctrl._fused = None
        q = robot.posture()
        ctrl.reset(q)
        ctrl.step(0.0, q)
        ctrl.task("joint_limits").q_med[3] = np.nan
        try:
            out = ctrl.step(0.001, q + 1e-3).copy()
            outcomes.append((None, out, list(ctrl.info.faults)))
        except WbcError as exc:
            outcomes.append((type(exc), str(exc), None))
    (e1, o1, f1), (e2, o2, f2) = outcomes
    assert e1 is e2 and f1 == f2
    if e1 is None:
        assert np.abs(o1 - o2).max() <= TOL
    else:
        assert o1 == o2


def test_one_compiled_signature(robot):
    """Every state above runs the one compiled kernel (no literal or read-only variants)."""
    from wbc.controller.fused import paper_tick

    ctrl = _build(robot, 5, True)
    for forces in ("both", "none", "lifted"):
        _run(robot, ctrl, 5, 30, forces, "squat", lambda c, q: None)
    faulty = {"left": np.full(4, np.nan), "right": np.ones(4)}
    ctrl.step(1.0, robot.posture(), faulty)
    assert "left:nan" in ctrl.info.zmp.faults
    assert len(paper_tick.signatures) == 1


def test_reference_foot_switch_and_a_new_regulator(robot):
    """Mid-run changes the fused tick follows (the reference foot, a regulator swapped for
    another, which re-packs its arrays): the same as the ordinary tick, tick by tick."""
    from wbc.controller.zmp_regulation import DelayRobustDamping

    runs = []
    for use in (True, False):
        ctrl = _build(robot, 6, True)
        if not use:
            ctrl._fused = None
        rng = np.random.default_rng(7)
        q = robot.posture()
        ctrl.reset(q)
        out = []
        for k in range(300):
            if k == 100:
                ctrl.set_reference_foot("right")
            if k == 200:
                ctrl.task("com").regulator = DelayRobustDamping(kv=(0.3, 0.3))
            q = ctrl.step(k * 1e-3, q + 1e-3 * rng.standard_normal(robot.n),
                          _forces(robot, rng, k, "both")).copy()
            out.append(_record(ctrl, q))
        if use:
            assert ctrl.info.timings_ns["limits"] == 0
        runs.append(np.array(out))
    assert np.abs(runs[0] - runs[1]).max() <= TOL


def test_kinematics_without_the_reference_update_then_with_it(robot):
    from wbc.model import Kinematics

    q = robot.posture() + 0.05
    a, b = Kinematics(robot), Kinematics(robot)
    a.update_checked(q)
    b.update_checked(q, reference=False)
    b.update_reference()
    np.testing.assert_array_equal(a.com_jacobian(), b.com_jacobian())
    np.testing.assert_array_equal(a.relative_foot_jacobian(), b.relative_foot_jacobian())
    assert a.reference_arrays()[-1] is a._buf


def test_a_gated_regulator_fades_the_same(robot):
    """The safety supervisor's `RegulatorGate` (faded out, then back in, mid-run): fused, as
    the ordinary tick and the NumPy path."""
    runs = []
    for variant in ("fused", "ordinary", "numpy"):
        ctrl = _build(robot, 8, variant != "numpy")
        if variant == "ordinary":
            ctrl._fused = None
        gate = ctrl.regulator_gate()
        gate.ramp = 0.05

        def record(c, q, gate=gate):
            if c.t > 0.1:
                gate.target = 0.0 if c.t < 0.25 else 1.0
            return np.concatenate([_record(c, q), gate.output, [gate.scale]])

        if variant == "numpy":
            with kernels.disabled():
                runs.append(np.array(_run(robot, ctrl, 8, 400, "both", "squat", record)))
        else:
            runs.append(np.array(_run(robot, ctrl, 8, 400, "both", "squat", record)))
        if variant == "fused":
            assert ctrl.info.timings_ns["limits"] == 0
    assert np.abs(runs[0] - runs[1]).max() <= TOL
    assert np.abs(runs[0] - runs[2]).max() <= TOL
    assert runs[0][:, -1].min() == 0.0  # faded out entirely at some tick
