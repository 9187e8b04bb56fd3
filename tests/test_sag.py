"""Tests of the servo-sag compensation (``wbc.controller.sag``): the model force distribution
balances gravity, agrees with the sensor-force variant when the sensors read that
distribution, and in simulation holds the robot at the commanded posture."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc import kernels
from wbc.controller.sag import SagCompensation
from wbc.exceptions import InvalidGain
from wbc.model import Kinematics
from wbc.model.robot import SIDES

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def near_stance(robot, seed: int, spread: float = 0.05) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(robot.posture() + rng.uniform(-spread, spread, robot.n), robot.lower, robot.upper)


def kinematics(robot, q) -> Kinematics:
    kin = Kinematics(robot)
    kin.update(q)
    return kin


@pytest.fixture(scope="module")
def sag(robot) -> SagCompensation:
    return SagCompensation(robot, robot.servo_stiffness)


@pytest.mark.parametrize("seed", range(4))
def test_model_distribution_balances_gravity_on_the_floating_base(robot, sag, seed):
    """The weight shared between the feet with the CoP under the CoM: the floating base's six
    equations (gravity minus the contact wrenches) vanish, so the joint torques are a static
    equilibrium whatever body is taken as base."""
    kin = kinematics(robot, near_stance(robot, seed))
    wrenches = sag._model_wrenches(kin)
    sag.gravity_torque(kin)  # sets the model's gravity along −z of the reference sole
    g_full = pin.computeGeneralizedGravity(sag.model, sag.data, kin.q_full)
    base = g_full[:6].copy()
    for side in SIDES:
        J = pin.getFrameJacobian(kin.model, kin.data, robot.frame_id(robot.feet[side].sole_frame), _LWA)
        base -= J[:, :6].T @ wrenches[side]
    assert np.abs(base).max() < 1e-9
    total = sum(w[:3] for w in wrenches.values())
    assert np.linalg.norm(total) == pytest.approx(robot.total_mass * 9.81, rel=1e-12)
    for w in wrenches.values():  # vertical forces only, no yaw moment: no internal force
        up = total / np.linalg.norm(total)
        assert np.linalg.norm(w[:3] - (w[:3] @ up) * up) < 1e-9
        assert abs(w[3:] @ up) < 1e-12


def _sensor_forces_for(robot, kin, sag) -> dict[str, np.ndarray]:
    """Normal forces at the sensor points that reproduce the model distribution."""
    wrenches = sag._model_wrenches(kin)
    forces = {}
    for side in SIDES:
        R, _ = kin.world_pose(robot.feet[side].sole_frame)
        w = wrenches[side]
        load = float(w[:3] @ R[:, 2])
        cop_world = np.cross(R[:, 2], w[3:]) / load  # m = (cop − p) × f, f ∥ normal
        cop = (R.T @ cop_world)[:2]
        s = robot.feet[side].sensor_xy
        A = np.vstack([np.ones(len(s)), s.T])  # Σf = W, Σ f s = W cop
        forces[side] = np.linalg.lstsq(A, load * np.array([1.0, *cop]), rcond=None)[0]
    return forces


def test_measured_variant_agrees_when_the_sensors_read_the_model_distribution(robot, sag):
    # the stance: both soles flat on one plane (the model's forces are along the reference
    # sole's normal, the measured ones along each sole's own)
    kin = kinematics(robot, robot.posture())
    forces = _sensor_forces_for(robot, kin, sag)
    assert all(np.all(f > 0) for f in forces.values())
    model = sag.update(kin, None).copy()
    measured = SagCompensation(robot, robot.servo_stiffness, forces="measured").update(kin, forces)
    np.testing.assert_allclose(measured, model, atol=1e-9)
    # and the offsets are the torques over the stiffness, a few mrad on the loaded legs
    assert 0.002 < np.abs(model[:12]).max() < 0.05


def test_joint_subset_and_clamp(robot):
    kin = kinematics(robot, robot.posture())
    legs = [j for j in robot.joint_names if any(k in j for k in ("hip", "knee", "ankle"))]
    only_legs = SagCompensation(robot, robot.servo_stiffness, joints=legs).update(kin, None)
    full = SagCompensation(robot, robot.servo_stiffness).update(kin, None)
    idx = [robot.joint_index(j) for j in legs]
    np.testing.assert_allclose(only_legs[idx], full[idx])
    assert np.all(np.delete(only_legs, idx) == 0.0)
    clamped = SagCompensation(robot, robot.servo_stiffness, max_offset=0.001).update(kin, None)
    assert np.abs(clamped).max() == pytest.approx(0.001)


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed")
@pytest.mark.parametrize("reference", SIDES)
@pytest.mark.parametrize("seed", range(6))
def test_compiled_model_compensation_matches_numpy(robot, random_postures, reference, seed):
    """The compiled path (gravity from the CoM Jacobian, the soles' Jacobians from the joint
    Jacobians) gives the NumPy path's offsets, torques and distribution to 1e-10, near the
    stance and anywhere in the joint range (α clamped at 0 or 1 when the CoM leaves the segment
    between the soles), with a joint subset and a clamp that binds."""
    q = near_stance(robot, seed, 0.2) if seed % 2 else random_postures(robot, 1, seed)[0]
    legs = [j for j in robot.joint_names if "hip" in j or "knee" in j] if seed == 5 else None
    kw = {"max_offset": 0.004} if seed >= 4 else {}
    fast, ref = (SagCompensation(robot, robot.servo_stiffness, joints=legs, **kw) for _ in range(2))
    kin_jit = Kinematics(robot, reference, jit=True)
    kin_np = Kinematics(robot, reference, jit=False)
    for step in range(2):  # twice: the second update reuses the compiled path's cached views
        q_k = q + 0.01 * step
        kin_jit.update(q_k)
        kin_np.update(q_k)
        out = fast.update(kin_jit, None)
        np.testing.assert_allclose(out, ref.update(kin_np, None), rtol=0, atol=1e-10)
        np.testing.assert_allclose(fast.torque, ref.torque, rtol=1e-12, atol=1e-10)
        assert fast.alpha == pytest.approx(ref.alpha, abs=1e-12)
        np.testing.assert_allclose(fast.cop_shift, ref.cop_shift, rtol=0, atol=1e-12)
    # switching the reference foot of the same kinematics refreshes the views
    other = "right" if reference == "left" else "left"
    kin_jit.set_reference_foot(other)
    kin_np.set_reference_foot(other)
    np.testing.assert_allclose(fast.update(kin_jit, None), ref.update(kin_np, None), rtol=0,
                               atol=1e-10)


def test_compiled_model_compensation_on_random_postures(robot, random_postures):
    """Across the joint range, where the CoM often leaves the segment between the soles (α
    clamped to 0 or 1), both paths give the same offsets and shares."""
    if not kernels.HAVE_NUMBA:
        pytest.skip("numba is not installed")
    fast, ref = (SagCompensation(robot, robot.servo_stiffness) for _ in range(2))
    kin_jit, kin_np = Kinematics(robot, jit=True), Kinematics(robot, jit=False)
    alphas = []
    for q in random_postures(robot, 40, seed=7):
        kin_jit.update(q)
        kin_np.update(q)
        np.testing.assert_allclose(fast.update(kin_jit, None), ref.update(kin_np, None), rtol=0,
                                   atol=1e-10)
        assert fast.alpha == pytest.approx(ref.alpha, abs=1e-12)
        alphas.append(ref.alpha)
    assert 0.0 in alphas and 1.0 in alphas and any(0.0 < a < 1.0 for a in alphas)


@pytest.mark.parametrize(
    "kwargs", [{"forces": "sensors"}, {"max_offset": -1.0}, {"max_offset": float("nan")}]
)
def test_bad_settings_raise(robot, kwargs):
    with pytest.raises(InvalidGain):
        SagCompensation(robot, robot.servo_stiffness, **kwargs)


# ----- in simulation ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def settled(robot):
    from wbc.sim.mujoco_backend import MujocoRobot

    def settle(offset: str | None) -> tuple[np.ndarray, MujocoRobot]:
        sim = MujocoRobot(robot)
        sim.reset()
        q0 = robot.posture()
        cmd = q0
        if offset is not None:
            kin = kinematics(robot, q0)
            cmd = q0 + SagCompensation(robot, robot.servo_stiffness, forces=offset).update(kin, None)
        sim.command(cmd)
        sim.run(1.5)
        return sim.read().q - q0, sim

    return settle


def test_model_compensation_holds_the_commanded_stance_in_simulation(robot, settled):
    """Commanding stance + τ/k (model distribution) the simulated robot settles at the stance
    itself: the static accuracy of the compensation against the sim's measured sag."""
    sag_plain, _ = settled(None)
    sag_comp, _ = settled("model")
    legs = slice(0, 12)
    assert np.abs(sag_plain[legs]).max() > 0.008  # ≈ 12 mrad at the ankles uncompensated
    assert np.abs(sag_comp[legs]).max() < 5e-4  # ≈ 0.1 mrad with the compensation
    arms = slice(16, 28)
    assert np.abs(sag_comp[arms]).max() < 5e-4 < np.abs(sag_plain[arms]).max()


def test_foot_wrenches_from_the_servo_torques_match_the_sole_sensors(robot, settled):
    """The torques k (q_ref − q) of each leg give its foot's wrench: the normal forces agree
    with the sensors; the tangential squeeze they also give is what the sensors cannot see."""
    _, sim = settled(None)
    state = sim.read()
    kin = kinematics(robot, state.q)
    sag = SagCompensation(robot, robot.servo_stiffness)
    wrenches = sag.foot_wrenches(kin, robot.servo_stiffness * (sim.q_ref - state.q))
    for side in SIDES:
        R, _ = kin.world_pose(robot.feet[side].sole_frame)
        normal = float(wrenches[side][:3] @ R[:, 2])
        assert normal == pytest.approx(float(state.forces[side].sum()), abs=0.3)
    lateral = [wrenches[s][1] for s in SIDES]
    assert lateral[0] * lateral[1] < 0 and min(map(abs, lateral)) > 0.5  # the feet squeeze
