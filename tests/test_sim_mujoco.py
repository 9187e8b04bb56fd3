"""Tests of the MuJoCo simulation of HOAP-3 with the servos holding the stance (no controller).

Figures measured on this model (1 ms physics, friction 0.8, no noise), which the tolerances
below leave room around: after settle(1.0) the 8 sensors sum to m·g within 0.01 %, the feet
carry 43.5 / 43.0 N, each foot's ZMP sits ≈ 1 mm behind and ≈ 7.5 mm inside its sole centre,
the largest encoder sag is 11 mrad (ankle pitch; shoulders 9 mrad), the pads sink 0.2-0.4 mm.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from wbc import kernels
from wbc.exceptions import InvalidConfiguration, ModelError, WbcError
from wbc.model.robot import SIDES, RobotModel
from wbc.sim import RobotInterface, RobotState
from wbc.sim.mujoco_backend import FALL_HEIGHT_RATIO, FALL_TILT, MujocoRobot, SimulationError

G = 9.81
SAG_MAX = 0.02
"""[rad] largest allowed |q_measured − q_command| at rest (measured: 11 mrad, ankle pitch)."""


@pytest.fixture
def sim(robot: RobotModel) -> MujocoRobot:
    """A fresh simulation, settled for 1 s at the stance."""
    s = MujocoRobot(robot)
    s.settle(1.0)
    return s


def foot_zmp(robot: RobotModel, forces: dict[str, np.ndarray], side: str) -> np.ndarray:
    """Σ f_i s_i / Σ f_i in the sole frame [m]."""
    f = forces[side]
    return f @ robot.feet[side].sensor_xy / f.sum()


def front_load(forces: dict[str, np.ndarray]) -> float:
    """Load on the four front sensors (ch0, ch1 of each foot) [N]."""
    return float(sum(forces[side][:2].sum() for side in SIDES))


def test_implements_the_interface(sim: MujocoRobot, robot: RobotModel) -> None:
    assert isinstance(sim, RobotInterface)
    assert sim.dt == pytest.approx(0.001)
    assert sim.joint_names == robot.joint_names
    state = sim.read()
    assert isinstance(state, RobotState)
    assert state.q.shape == state.dq.shape == (robot.n,)
    assert all(state.forces[s].shape == (4,) for s in SIDES)
    assert state.gyro.shape == state.accel.shape == (3,)


def test_interface_does_not_import_mujoco() -> None:
    code = "import sys, wbc.sim, wbc.sim.interface; sys.exit('mujoco' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_stands_at_stance_without_a_controller(sim: MujocoRobot) -> None:
    h0 = sim.initial_torso_height
    sim.run(3.0)
    assert abs(sim.torso_height() - h0) < 0.01
    assert sim.torso_tilt() < 0.05
    assert not sim.fell()
    assert sim.clipped_commands == 0


def test_forces_carry_the_weight_evenly(sim: MujocoRobot, robot: RobotModel) -> None:
    state = sim.read()
    weight = robot.total_mass * G
    loads = {side: float(state.forces[side].sum()) for side in SIDES}
    assert sum(loads.values()) == pytest.approx(weight, rel=0.02)
    assert loads["left"] == pytest.approx(loads["right"], rel=0.05)
    for side in SIDES:
        assert np.all(state.forces[side] > 0)
        xy = robot.feet[side].sensor_xy
        zmp = foot_zmp(robot, state.forces, side)
        assert np.all(zmp > xy.min(axis=0)) and np.all(zmp < xy.max(axis=0))
    depth = sim.pad_penetration()
    assert all(0 < d.max() < 0.001 for d in depth.values())


def test_imu_at_rest(sim: MujocoRobot) -> None:
    state = sim.read()
    assert np.linalg.norm(state.accel) == pytest.approx(G, rel=0.01)
    assert state.accel[2] > 0.99 * G
    assert np.abs(state.gyro).max() < 0.02


def test_encoders_follow_the_command_within_the_sag(sim: MujocoRobot) -> None:
    state = sim.read()
    sag = state.q - sim.q_ref
    assert np.abs(sag).max() < SAG_MAX
    assert np.abs(state.dq).max() < 0.05


def test_forward_push_moves_the_zmp_forward_and_is_survived(
    sim: MujocoRobot, robot: RobotModel
) -> None:
    before = sim.read().forces
    start = sim.time + 0.01
    push = sim.push([15.0, 0.0, 0.0], start, 0.1)
    assert push.impulse[0] == pytest.approx(1.5)
    front, zmp_x = [], []
    while sim.time < start + 0.1:
        sim.step()
        if start <= sim.time - 0.5 * sim.dt < start + 0.1:  # the last step was inside the push
            assert sim.pushing()[0] == pytest.approx(15.0)
            f = sim.read().forces
            front.append(front_load(f))
            zmp_x.append(foot_zmp(robot, f, "left")[0])
    assert max(front) > front_load(before) + 20.0  # measured: 44 → 78 N
    assert max(zmp_x) > foot_zmp(robot, before, "left")[0] + 0.02
    sim.run(0.01)
    assert np.all(sim.pushing() == 0.0)
    for _ in range(20):
        sim.run(0.1)
        assert not sim.fell()
    assert sim.torso_tilt() < 0.05


def test_strong_push_is_a_fall(sim: MujocoRobot) -> None:
    sim.push([60.0, 0.0, 0.0], duration=0.3)
    fallen = False
    for _ in range(15):
        sim.run(0.1)
        fallen = fallen or sim.fell()
    assert fallen
    assert sim.torso_tilt() > FALL_TILT or sim.torso_height() < FALL_HEIGHT_RATIO * sim.initial_torso_height
    assert sim.torso_tilt() > 1.0  # it lies on the floor, not in it
    assert sim.torso_height() > 0.0


def test_force_noise_is_seeded(robot: RobotModel) -> None:
    def readings(seed: int) -> np.ndarray:
        s = MujocoRobot(robot, force_noise_std=0.5, encoder_noise_std=1e-3, seed=seed)
        out = []
        for _ in range(50):
            s.step()
            r = s.read()
            assert np.array_equal(r.forces["left"], s.read().forces["left"])  # stable per tick
            out.append(np.concatenate([r.forces["left"], r.forces["right"], r.q]))
        return np.array(out)

    a, b, c = readings(3), readings(3), readings(4)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    noiseless = MujocoRobot(robot)
    true = []
    for _ in range(50):
        noiseless.step()
        t = noiseless.true_forces()
        true.append(np.concatenate([t["left"], t["right"]]))
    assert np.std(a[:, :8] - np.array(true)) == pytest.approx(0.5, rel=0.2)


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed")
@pytest.mark.parametrize("noise", [False, True])
def test_compiled_io_matches_the_reference_path(robot: RobotModel, noise: bool) -> None:
    """The compiled pad-force readout and command (``jit=True``) give the reference path's
    (``mj_contactForce`` per contact, NumPy clip) readings and clip counts bit for bit, through
    a push, out-of-range commands and noise; readings are fresh copies on every call."""
    kw = {"force_noise_std": 0.3, "encoder_noise_std": 5e-4} if noise else {}
    fast, ref = MujocoRobot(robot, jit=True, **kw), MujocoRobot(robot, jit=False, **kw)
    knee = robot.joint_index("l_knee")
    for s in (fast, ref):
        s.settle(0.2)
        s.push([12.0, 4.0, 0.0], s.time + 0.05, 0.1)
    for k in range(300):
        a, b = fast.read(), ref.read()
        assert a.t == b.t
        for x, y in ((a.q, b.q), (a.dq, b.dq), (a.gyro, b.gyro), (a.accel, b.accel)):
            assert np.array_equal(x, y)
        assert all(np.array_equal(a.forces[side], b.forces[side]) for side in SIDES)
        a.q[:] = np.nan  # the caller's copy: the next read is unaffected
        a.forces["left"][:] = -1.0
        assert np.array_equal(fast.read().q, b.q)
        assert np.array_equal(fast.read().forces["left"], b.forces["left"])
        cmd = b.q + 0.002 * np.sin(k + np.arange(robot.n))
        if k % 50 == 7:
            cmd[knee] = robot.upper[knee] + 0.1
        fast.command(cmd)
        ref.command(cmd)
        assert np.array_equal(fast.q_ref, ref.q_ref)
        fast.step()
        ref.step()
    assert fast.clipped_commands == ref.clipped_commands > 0
    assert fast.clipped_per_joint[knee] == 6
    assert np.array_equal(fast.clipped_per_joint, ref.clipped_per_joint)
    assert all(np.array_equal(fast.true_forces()[side], ref.true_forces()[side]) for side in SIDES)
    with pytest.raises(InvalidConfiguration):
        fast.command(np.full(robot.n, np.inf))
    assert np.array_equal(fast.q_ref, ref.q_ref)  # a rejected command changes nothing


def test_readings_through_index_arrays_match_the_views(robot: RobotModel) -> None:
    """A model whose joints are not one contiguous block of ``qpos`` is read through index
    arrays instead of views: the same readings and commands."""
    from wbc.sim.mujoco_backend import _view_or_index

    x = np.arange(10.0)
    assert np.shares_memory(_view_or_index(x, np.arange(3, 7)), x)
    assert _view_or_index(x, np.array([3, 5, 4])) is None
    views, fancy = MujocoRobot(robot), MujocoRobot(robot)
    fancy._qpos_view = fancy._qvel_view = fancy._ctrl_view = None
    for s in (views, fancy):
        s.settle(0.1)
    for k in range(20):
        a, b = views.read(), fancy.read()
        assert np.array_equal(a.q, b.q) and np.array_equal(a.dq, b.dq)
        cmd = a.q + 0.001 * k
        views.command(cmd)
        fancy.command(cmd)
        assert np.array_equal(views.q_ref, fancy.q_ref)
        views.step()
        fancy.step()


def test_time_advances_by_dt(robot: RobotModel) -> None:
    s = MujocoRobot(robot, physics_dt=0.0005, control_dt=0.002)
    assert s.n_substeps == 4 and s.dt == pytest.approx(0.002)
    t0 = s.time
    for k in range(1, 11):
        s.step()
        assert s.time == pytest.approx(t0 + k * 0.002, abs=1e-12)
        assert s.read().t == pytest.approx(s.time)
    s.reset()
    assert s.time == 0.0


def test_out_of_range_commands_are_clipped_and_counted(sim: MujocoRobot, robot: RobotModel) -> None:
    q = sim.posture()
    knee = robot.joint_index("l_knee")
    q[knee] = robot.upper[knee] + 0.5
    sim.command(q)
    sim.command(sim.posture())  # back in range, not counted
    sim.command(q)
    assert sim.clipped_commands == 2
    assert sim.clipped_per_joint[knee] == 2 and sim.clipped_per_joint.sum() == 2
    assert sim.q_ref[knee] == pytest.approx(robot.upper[knee])


def test_wrong_input_raises_wbc_errors(sim: MujocoRobot, robot: RobotModel) -> None:
    with pytest.raises(SimulationError):
        sim.push([np.nan, 0.0, 0.0], sim.time, 0.1)
    with pytest.raises(SimulationError):
        sim.push([1.0, 0.0, 0.0], sim.time, 0.0)
    with pytest.raises(SimulationError):
        sim.push([1.0, 0.0, 0.0, 0.0])
    with pytest.raises(InvalidConfiguration):
        sim.command(np.full(robot.n, np.nan))
    with pytest.raises(InvalidConfiguration):
        sim.command(np.zeros(3))
    with pytest.raises(ModelError):
        sim.reset("no_such_keyframe")
    with pytest.raises(SimulationError):
        MujocoRobot(robot, physics_dt=0.002)
    with pytest.raises(SimulationError):
        MujocoRobot(robot, physics_dt=0.001, control_dt=0.0015)
    assert issubclass(SimulationError, WbcError)


def test_ground_truth_is_consistent(sim: MujocoRobot) -> None:
    pos, quat = sim.base_pose()
    assert np.linalg.norm(quat) == pytest.approx(1.0)
    com = sim.com_world()
    assert 0.25 < com[2] < pos[2] + 0.05
    assert np.hypot(*com[:2]) < 0.01  # over the middle of the feet (keyframe centred at origin)


def test_launch_viewer_needs_a_display(sim: MujocoRobot, monkeypatch: pytest.MonkeyPatch) -> None:
    from wbc.sim.mujoco_backend import launch_viewer

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if sys.platform.startswith("linux"):
        with pytest.raises(SimulationError, match=r"display.*wbc run \.\.\. --video FILE\.mp4"):
            launch_viewer(sim)


def test_video_recorder_writes_an_mp4(sim: MujocoRobot, tmp_path) -> None:
    import imageio.v2 as imageio

    from wbc.sim.mujoco_backend import VideoRecorder

    if os.environ.get("MUJOCO_GL") not in (None, "egl", "glfw", "osmesa"):
        pytest.skip("unknown MUJOCO_GL")
    with VideoRecorder(sim, tmp_path / "stand.mp4", fps=30, width=160, height=120) as rec:
        for _ in range(100):  # 0.1 s → 3 or 4 frames
            sim.step()
            rec.capture()
    assert rec.frames in (3, 4)
    assert rec.output == tmp_path / "stand.mp4"
    with imageio.get_reader(rec.output) as reader:  # a real H.264 MP4 that reads back
        frames = [frame for frame in reader]
    assert len(frames) == rec.frames and frames[0].shape == (120, 160, 3)
    assert not list(tmp_path.glob("*_frames"))


def test_video_without_imageio_ffmpeg_says_what_to_install(
    sim: MujocoRobot, tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from wbc.sim.mujoco_backend import VideoRecorder

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails as if not installed
    with pytest.raises(SimulationError, match="pip install imageio imageio-ffmpeg"):
        VideoRecorder(sim, tmp_path / "stand.mp4", width=160, height=120)
    assert not list(tmp_path.iterdir())  # no PNG frames instead
    with pytest.raises(SimulationError, match=r"must end in \.mp4"):
        VideoRecorder(sim, tmp_path / "stand.avi", width=160, height=120)


def test_floor_friction_is_the_parameter(robot: RobotModel) -> None:
    s = MujocoRobot(robot, friction=0.3)
    s.run(0.01)
    assert s.data.ncon == 8  # the eight pads, nothing else touches the floor
    assert np.allclose(s.data.contact.friction[:, 0], 0.3)
