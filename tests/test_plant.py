"""The plant profile: each departure from the ideal plant is exactly what it says, seeded and
reproducible, validated; the ideal profile is plain MuJoCo, bit for bit."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from wbc.cli import main
from wbc.exceptions import ModelError
from wbc.model.robot import ASSETS, load_robot
from wbc.scenarios import Scenario, ScenarioError, run_scenario
from wbc.scenarios.scenario import DEFAULT_PLANT
from wbc.scenarios.soak import run_soak
from wbc.scenarios.summary import format_summary
from wbc.scenarios.sweep import SweepError, SweepGrid
from wbc.sim.faults import FaultyRobot, parse_fault
from wbc.sim.mujoco_backend import MujocoRobot, build_scene
from wbc.sim.plant import (
    HOAP3_ENCODER_STEP,
    MODEL_ERROR_MIN_LENGTH,
    PlantError,
    PlantProfile,
    lag_gain,
)
from wbc.studies.pushes import sweep_pushes

KNEE = "l_knee"


def _first_change(sim, bot, k_step: int, ticks: int) -> int:
    """Command the posture, from tick ``k_step`` on the posture + 0.01 rad on the knee; the
    first tick whose servo reference (after `command`, what the next step integrates) moved."""
    j = sim.robot.joint_index(KNEE)
    q0 = sim.posture()
    q1 = q0.copy()
    q1[j] += 0.01
    for k in range(ticks):
        bot.command(q1 if k >= k_step else q0)
        if abs(sim.q_ref[j] - q0[j]) > 1e-12:
            return k
        bot.step()
    return -1


@pytest.mark.parametrize("delay", [0, 1, 2, 4])
def test_command_delay_is_exactly_d_ticks(robot, delay):
    sim = MujocoRobot(robot, plant=PlantProfile(command_delay=delay))
    assert _first_change(sim, sim, 5, 20) == 5 + delay


def test_command_delay_numpy_path_matches(robot):
    sim = MujocoRobot(robot, plant=PlantProfile(command_delay=2), jit=False)
    assert _first_change(sim, sim, 3, 20) == 5


def test_fault_delay_adds_to_the_profile_delay(robot):
    sim = MujocoRobot(robot, plant=PlantProfile(command_delay=2))
    bot = FaultyRobot(sim, [parse_fault("control_delay@0:value=1")])
    assert _first_change(sim, bot, 5, 20) == 5 + 2 + 1


def test_delayed_command_is_checked_and_clipped_at_once(robot):
    sim = MujocoRobot(robot, plant=PlantProfile(command_delay=3))
    q = sim.posture()
    bad = q.copy()
    bad[0] = np.nan
    with pytest.raises(Exception, match="NaN"):
        sim.command(bad)
    far = q.copy()
    far[robot.joint_index(KNEE)] = 100.0
    sim.command(far)
    assert sim.clipped_commands == 1
    for _ in range(3):
        sim.command(q)
    assert sim.q_ref[robot.joint_index(KNEE)] == pytest.approx(robot.upper[robot.joint_index(KNEE)])


def _true_q(sim) -> np.ndarray:
    return np.array([sim.data.joint(name).qpos[0] for name in sim.robot.joint_names])


def test_encoder_readings_are_whole_steps_within_half_a_step(robot):
    step = HOAP3_ENCODER_STEP
    assert step == pytest.approx(math.radians(1.0) / 209.0, rel=1e-15)
    sim = MujocoRobot(robot, plant=PlantProfile(encoder_resolution=step))
    sim.settle(0.05)
    errors = []
    for _ in range(60):
        sim.step()
        q = sim.read().q
        counts = q / step
        np.testing.assert_allclose(counts, np.rint(counts), atol=1e-6, rtol=0)
        err = q - _true_q(sim)
        assert np.max(np.abs(err)) <= step / 2 + 1e-12
        errors.append(err)
    rms = float(np.sqrt(np.mean(np.square(errors))))
    assert rms == pytest.approx(step / math.sqrt(12.0), rel=0.15)  # ≈ 2.4e-5 rad


def test_quantisation_comes_after_the_encoder_noise(robot):
    step = HOAP3_ENCODER_STEP
    sim = MujocoRobot(robot, plant=PlantProfile(encoder_resolution=step), encoder_noise_std=1e-3)
    sim.step()
    q = sim.read().q
    np.testing.assert_allclose(q / step, np.rint(q / step), atol=1e-6, rtol=0)
    assert np.max(np.abs(q - _true_q(sim))) > 2 * step  # the noise is there, then quantised


def test_force_lag_step_response_is_the_first_order_closed_form(robot):
    tau = 0.002
    sim = MujocoRobot(robot, plant=PlantProfile(force_lag=tau))
    load = np.full(8, 10.0)
    sim._pad_forces = lambda flat: np.copyto(flat, load)  # a synthetic true force: 10 N, then 30 N
    sim.step()
    np.testing.assert_allclose(sim.read().forces["left"], 10.0, rtol=0, atol=1e-12)  # settled start
    load[:] = 30.0
    for k in range(1, 12):
        sim.step()
        expected = 10.0 + 20.0 * (1.0 - math.exp(-k * sim.dt / tau))
        np.testing.assert_allclose(sim.read().forces["right"], expected, rtol=0, atol=1e-9)
    assert lag_gain(tau, 0.001) == pytest.approx(1.0 - math.exp(-0.5), rel=1e-15)
    assert lag_gain(0.0, 0.001) == 1.0


def _flat(forces: dict[str, np.ndarray]) -> np.ndarray:
    return np.concatenate([forces["left"], forces["right"]])


def test_force_lag_filters_the_simulated_forces_every_tick(robot):
    """The recursion on the true forces of every tick, whether or not a tick is read."""
    tau = 0.005

    def pushed() -> MujocoRobot:
        s = MujocoRobot(robot, plant=PlantProfile(force_lag=tau))
        s.push([0.0, 15.0, 0.0], duration=0.05)
        return s

    sim, sparse = pushed(), pushed()
    a = lag_gain(tau, sim.dt)
    y = np.zeros(8)
    worst = 0.0
    for k in range(80):
        sim.step()
        sparse.step()
        f = _flat(sim.true_forces())
        y = f.copy() if k == 0 else y + a * (f - y)  # the sensor starts settled
        got = _flat(sim.read().forces)
        np.testing.assert_allclose(got, y, rtol=0, atol=1e-9)
        worst = max(worst, float(np.max(np.abs(got - f))))
        if k % 10 == 9:
            np.testing.assert_allclose(_flat(sparse.read().forces), y, rtol=0, atol=1e-9)
    assert worst > 0.1  # the push changed the forces faster than the lag follows


def _bias(sim) -> np.ndarray:
    r, t = sim.read().forces, sim.true_forces()
    return np.concatenate([r[s] - t[s] for s in ("left", "right")])


def test_force_bias_is_constant_per_run_and_seeded(robot):
    profile = PlantProfile(force_bias_std=0.2)
    sim = MujocoRobot(robot, plant=profile, seed=3)
    sim.step()
    b0 = _bias(sim)
    for _ in range(20):
        sim.step()
        np.testing.assert_allclose(_bias(sim), b0, rtol=0, atol=1e-12)
    sim.reset()
    sim.step()
    np.testing.assert_allclose(_bias(sim), b0, rtol=0, atol=1e-12)
    assert 0.0 < np.max(np.abs(b0)) < 5 * 0.2
    same = MujocoRobot(robot, plant=profile, seed=3)
    same.step()
    np.testing.assert_array_equal(_bias(same), b0)
    other = MujocoRobot(robot, plant=profile, seed=4)
    other.step()
    assert np.max(np.abs(_bias(other) - b0)) > 1e-3


def test_force_noise_of_profile_and_argument_add_in_quadrature(robot):
    sim = MujocoRobot(robot, plant=PlantProfile(force_noise_std=0.3), force_noise_std=0.4)
    d = []
    for _ in range(400):
        sim.step()
        d.append(_bias(sim))
    assert float(np.std(d)) == pytest.approx(0.5, rel=0.05)


def _nominal_bodies() -> mujoco.MjModel:
    return build_scene(load_robot()).compile()


def test_model_error_is_seeded_bounded_and_leaves_the_controller_model(robot):
    e = 0.05
    nominal = _nominal_bodies()
    mass0 = nominal.body_mass.copy()
    controller_mass = robot.total_mass
    a = MujocoRobot(robot, plant=PlantProfile(model_error=e), model_error_seed=7)
    b = MujocoRobot(robot, plant=PlantProfile(model_error=e), model_error_seed=7)
    c = MujocoRobot(robot, plant=PlantProfile(model_error=e), model_error_seed=8)
    np.testing.assert_array_equal(a.model.body_mass, b.model.body_mass)
    np.testing.assert_array_equal(a.model.body_ipos, b.model.body_ipos)
    assert np.max(np.abs(a.model.body_mass - c.model.body_mass)) > 1e-4
    heavy = mass0 > 0
    ratio = a.model.body_mass[heavy] / mass0[heavy]
    assert np.all(ratio >= 1 - e - 1e-12) and np.all(ratio <= 1 + e + 1e-12)
    assert np.std(ratio) > e / 10  # really spread, not all the same factor
    # principal inertias scale with the mass
    np.testing.assert_allclose(np.sort(a.model.body_inertia[heavy], axis=1),
                               np.sort(nominal.body_inertia[heavy], axis=1) * ratio[:, None],
                               rtol=1e-6, atol=1e-14)
    # CoM shift within e · max(|CoM offset|, 1 cm)
    shift = np.linalg.norm(a.model.body_ipos - nominal.body_ipos, axis=1)[heavy]
    bound = e * np.maximum(np.linalg.norm(nominal.body_ipos, axis=1)[heavy], MODEL_ERROR_MIN_LENGTH)
    assert np.all(shift <= bound + 1e-12) and np.max(shift) > 0
    # the total is the sum of the changed bodies, within ±e of the nominal total
    total = float(a.model.body_mass.sum())
    factors = np.array([ch["mass_factor"] for ch in a.model_changes])
    assert total == pytest.approx(float(np.sum(mass0[heavy] * factors)), rel=1e-12)
    assert abs(total - mass0.sum()) <= e * mass0.sum()
    assert total != mass0.sum()
    np.testing.assert_allclose(factors, ratio, rtol=1e-12)
    assert robot.total_mass == controller_mass  # the controller's Pinocchio model is untouched
    assert robot.total_mass == pytest.approx(float(mass0.sum()), abs=1e-9)


def test_ideal_profile_is_plain_mujoco_bit_for_bit(robot):
    """The ideal plant against a hand-written MuJoCo loop: same readings, exactly."""
    sim = MujocoRobot(robot, plant=PlantProfile.ideal())
    model = build_scene(robot).compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY,
                                                               robot.default_posture))
    act = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.actuator(i).name)
           for i in range(model.nu)]
    jnt = [int(model.actuator_trnid[a, 0]) for a in act]
    data.ctrl[:] = np.clip([data.qpos[model.jnt_qposadr[j]] for j in jnt],
                           model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1])
    mujoco.mj_forward(model, data)
    qadr = [model.jnt_qposadr[model.joint(name).id] for name in robot.joint_names]
    act_of = {j: a for a, j in zip(act, jnt, strict=True)}
    aadr = [act_of[model.joint(name).id] for name in robot.joint_names]
    q0 = sim.posture()
    for k in range(60):
        cmd = q0 + 0.02 * math.sin(0.1 * k)
        sim.command(cmd)
        data.ctrl[aadr] = np.clip(cmd, model.actuator_ctrlrange[aadr, 0],
                                  model.actuator_ctrlrange[aadr, 1])
        sim.step()
        mujoco.mj_step(model, data)
        state = sim.read()
        np.testing.assert_array_equal(state.q, data.qpos[qadr])
        truth = sim.true_forces()
        for side in ("left", "right"):
            np.testing.assert_array_equal(state.forces[side], truth[side])
    assert sim.model_changes == []


def test_default_profile_reads_the_hoap3_yaml(robot):
    p = PlantProfile.from_robot(robot)
    assert (p.command_delay, p.force_noise_std, p.force_lag, p.force_bias_std, p.model_error) == (
        2, 0.3, 0.002, 0.2, 0.05)
    assert p.encoder_resolution == pytest.approx(HOAP3_ENCODER_STEP, rel=1e-12)
    assert p.encoder_resolution / math.sqrt(12) == pytest.approx(2.4e-5, rel=0.01)
    assert p.name == "default" and not p.is_ideal and PlantProfile.ideal().is_ideal
    assert PlantProfile.named("ideal", robot) == PlantProfile.ideal()


def _config_copy(tmp_path: Path, plant) -> Path:
    cfg = yaml.safe_load((ASSETS / "hoap3" / "hoap3.yaml").read_text())
    cfg["model"] = str(ASSETS / "hoap3" / "hoap3.xml")
    if plant is None:
        cfg.pop("plant")
    else:
        cfg["plant"] = plant
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_config_without_plant_section_is_ideal(tmp_path):
    robot = load_robot(_config_copy(tmp_path, None))
    assert robot.plant is None
    assert PlantProfile.from_robot(robot).is_ideal


def test_config_plant_section_partial_and_bad(tmp_path):
    robot = load_robot(_config_copy(tmp_path, {"command_delay": 3}))
    p = PlantProfile.from_robot(robot)
    assert p.command_delay == 3 and p.model_error == 0.0
    with pytest.raises(ModelError, match="plant"):
        load_robot(_config_copy(tmp_path, 5))
    robot = load_robot(_config_copy(tmp_path, {"delay": 3}))
    with pytest.raises(PlantError, match=r"unknown plant field.*delay"):
        PlantProfile.from_robot(robot)


@pytest.mark.parametrize(("field", "value"), [
    ("command_delay", -1), ("command_delay", 1.5), ("command_delay", True), ("command_delay", 1001),
    ("encoder_resolution", -1e-5), ("encoder_resolution", math.nan), ("force_noise_std", -0.1),
    ("force_lag", 2.0), ("force_lag", math.inf), ("force_bias_std", "x"), ("model_error", 0.6),
    ("model_error", -0.01),
])
def test_profile_validation_names_the_field(field, value):
    with pytest.raises(PlantError, match=f"plant {field} must be"):
        PlantProfile(**{field: value})


def test_scenario_plant_fields():
    assert DEFAULT_PLANT == "default" and Scenario().plant == DEFAULT_PLANT
    robot = load_robot()
    p = Scenario(plant="default", command_delay=1, model_error=0.0).validate().plant_profile(robot)
    assert (p.command_delay, p.model_error, p.force_lag) == (1, 0.0, 0.002)
    p = Scenario(plant="ideal", command_delay=3).validate().plant_profile(robot)
    assert p.command_delay == 3 and p.force_noise_std == 0.0
    for bad in ({"plant": "real"}, {"command_delay": -2}, {"command_delay": 0.5},
                {"model_error": 0.9}):
        with pytest.raises(ScenarioError):
            Scenario(**bad).validate()


@pytest.mark.parametrize("argv", [
    ["run", "stand", "--plant", "real"], ["run", "stand", "--command-delay", "-1"],
    ["run", "stand", "--model-error", "0.9"], ["sweep", "pushes", "--command-delay", "x"],
    ["soak", "--model-error", "-1"],
])
def test_cli_rejects_a_bad_plant_at_once(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


def test_run_summary_names_the_applied_plant():
    s = run_scenario(Scenario(duration=0.2, settle=0.1, plant="default", model_error=0.02, seed=5),
                     progress=False, figures=False)
    p = s["plant"]
    assert (p["name"], p["command_delay"], p["model_error"], p["model_error_seed"]) == (
        "default", 2, 0.02, 5)
    assert p["overrides"] == ["model_error"] and "command delay 2 ticks" in p["description"]
    text = format_summary(s, "out")
    assert "  plant: default (command delay 2 ticks" in text
    assert "targets missed" not in text and "lift-off" not in text and "OSCILLATING" not in text
    s["targets"]["feet_pos_err_max_m"].update(value=0.0149, met=False)
    s["lift_off"]["left"] = {"total_s": 0.184, "longest_s": 0.184}
    text = format_summary(s, "out")
    assert "targets missed: feet_pos_err_max_m 0.0149 > 0.001" in text
    assert "foot lift-off in double support: left 0.184 s (longest 0.184 s)" in text
    s = run_scenario(Scenario(duration=0.05, settle=0.0, plant="ideal"), progress=False,
                     figures=False)
    assert s["plant"]["name"] == "ideal" and s["plant"]["model_error_seed"] is None


def test_soak_and_sweep_take_the_plant(tmp_path):
    soak = run_soak(0.1, plant="default", command_delay=1, progress=False)
    assert soak["plant"]["command_delay"] == 1 and soak["plant"]["name"] == "default"
    grid = SweepGrid(directions=(0.0,), impulses=(0.5,), forces=(), modes=("damping",),
                     push_at=0.1, after=0.2)
    sweep_pushes(grid, tmp_path, jobs=1, progress=False, plant="default", model_error=0.01)
    info = yaml.safe_load((tmp_path / "sweep.json").read_text())
    assert (info["plant"]["name"], info["plant"]["model_error"], info["plant"]["command_delay"]) == (
        "default", 0.01, 2)
    with pytest.raises(SweepError, match="command_delay"):
        sweep_pushes(grid, None, jobs=1, progress=False, command_delay=-1)


def test_compiled_sensor_errors_match_the_numpy_path_bit_for_bit(robot):
    profile = PlantProfile.from_robot(robot)
    kw = {"plant": profile, "seed": 2, "encoder_noise_std": 1e-4, "force_noise_std": 0.1}
    fast, ref = MujocoRobot(robot, jit=True, **kw), MujocoRobot(robot, jit=False, **kw)
    assert fast._plant_kernel and not ref._plant_kernel
    q = fast.posture()
    for k in range(40):
        cmd = q + 0.01 * math.sin(0.2 * k)
        for sim in (fast, ref):
            sim.command(cmd)
            sim.step()
        a, b = fast.read(), ref.read()
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(_flat(a.forces), _flat(b.forces))


@pytest.mark.parametrize("delay", [1, 3])
def test_compiled_delayed_command_matches_the_numpy_path_bit_for_bit(robot, delay):
    kw = {"plant": PlantProfile(command_delay=delay)}
    fast, ref = MujocoRobot(robot, jit=True, **kw), MujocoRobot(robot, jit=False, **kw)
    q = fast.posture()
    knee = robot.joint_index(KNEE)
    for k in range(30):
        cmd = q + 0.01 * math.sin(0.3 * k)
        if k % 7 == 3:
            cmd[knee] = 100.0  # clipped
        for sim in (fast, ref):
            sim.command(cmd)
            np.testing.assert_array_equal(sim._pending, fast._pending)
            sim.step()
        np.testing.assert_array_equal(fast.q_ref, ref.q_ref)
        np.testing.assert_array_equal(fast._fifo, ref._fifo)
        assert fast.clipped_commands == ref.clipped_commands
        np.testing.assert_array_equal(fast.clipped_per_joint, ref.clipped_per_joint)
        np.testing.assert_array_equal(fast.read().q, ref.read().q)
    assert fast.clipped_commands >= 4  # the knee at 100 rad, at least


@pytest.mark.parametrize("jit", [True, False])
def test_noise_drawn_in_blocks_is_the_stream_of_one_draw_per_reading(robot, jit):
    """Each reading's encoder noise is the next draw of the seed's stream, across the
    blocks drawn at once and a reset (which starts the stream again)."""
    sim = MujocoRobot(robot, plant=PlantProfile(force_lag=0.002), encoder_noise_std=1e-3,
                      force_noise_std=0.5, seed=4, jit=jit)
    assert sim._plant_kernel is jit
    for ticks in (150, 70):
        sim.reset()
        rng = np.random.default_rng(4)
        for _ in range(ticks):
            sim.step()
            z = rng.standard_normal(robot.n + 8)
            np.testing.assert_array_equal(sim.read().q, _true_q(sim) + 1e-3 * z[: robot.n])
