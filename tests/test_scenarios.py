"""The paper's experiments in short closed-loop simulations (a few simulated seconds)."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from wbc import kernels
from wbc.controller import compiled as controller_kernels
from wbc.scenarios import Push, Scenario, ScenarioError, run_scenario
from wbc.scenarios.log import read_csv
from wbc.sim.faults import Fault


@pytest.fixture(scope="module")
def pushed(tmp_path_factory):
    out = tmp_path_factory.mktemp("stand")
    wall0 = time.perf_counter()
    summary = run_scenario(
        Scenario("stand", duration=3.0, push=Push(10.0, 0.0, 1.0, 0.1)), out, progress=False
    )
    summary["test_wall_s"] = time.perf_counter() - wall0
    return summary, out


def test_stand_survives_a_forward_push_and_the_zmp_returns(pushed):
    summary, _ = pushed
    assert not summary["fell"] and summary["survived"] and summary["safe_state"] is None
    assert summary["ticks"] == 3000 and summary["duration_s"] == pytest.approx(3.0)
    # the factor is taken after the 10 warm-up ticks: over at most the wall time left after them
    assert 0.0 < summary["warmup_s"] < summary["test_wall_s"]
    assert summary["real_time_factor"] >= 2.99 / (summary["test_wall_s"] - summary["warmup_s"])
    assert summary["nan_commands"] == 0
    assert summary["limit_violations"] == 0
    # the push moves the ZMP well away from the sole centre, then it comes back within 1 s
    assert summary["zmp_err_peak_after_push_m"] > 0.02
    assert summary["zmp_recovery_time_s"] is not None
    assert summary["zmp_recovery_time_s"] < 1.0


def test_run_writes_a_loadable_log_summary_and_figures(pushed):
    summary, out = pushed
    log = read_csv(out / "log.csv")
    for column in ("time", "q_l_knee", "qref_l_knee", "com_z", "zmp_left_x", "zmp_right_y",
                   "w_left", "w_right", "alpha", "feet_pos_err", "com_err"):
        assert column in log
    assert np.all(np.diff(log["time"]) > 0)
    # both feet carry about half of the weight while standing (8.82 kg * 9.81 = 86.5 N)
    quiet = (log["time"] > 0.3) & (log["time"] < 0.9)
    total = log["w_left"][quiet] + log["w_right"][quiet]
    assert np.allclose(total, 86.5, rtol=0.05)
    assert json.loads((out / "summary.json").read_text())["ticks"] == summary["ticks"]
    for name in ("zmp.png", "joints.png", "com.png"):
        assert (out / name).stat().st_size > 10_000


def test_short_squat_tracks_the_com_height():
    summary = run_scenario(
        Scenario("squat", duration=2.0, amplitude=0.01, frequency=0.5), None, progress=False
    )
    assert not summary["fell"]
    # sag compensation, CoM feedforward lead and posture tasks: well under a millimetre
    assert summary["com_err_rms_m"] < 0.002
    assert summary["feet_pos_err_max_m"] < 0.001 and summary["feet_ori_err_max_rad"] < 0.01
    assert summary["limit_violations"] == 0


def test_a_strong_push_is_reported_as_a_fall():
    summary = run_scenario(
        Scenario("stand", duration=3.0, push=Push(80.0, 0.0, 0.5, 0.3)), None, progress=False
    )
    assert summary["fell"] and not summary["survived"]
    assert summary["fall_time_s"] is not None and summary["fall_time_s"] > 0.5


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [("kind", "dance", "unknown scenario"), ("zmp", "pid", "unknown ZMP mode"),
     ("duration", -1.0, "duration"), ("amplitude", float("nan"), "amplitude")],
)
def test_bad_scenarios_are_refused(field, value, message):
    scenario = Scenario()
    setattr(scenario, field, value)
    with pytest.raises(ScenarioError, match=message):
        scenario.validate()


def test_heavy_encoder_noise_fades_the_regulator_and_the_robot_recovers():
    """Encoder noise 0.5 mrad (20 × HOAP-3's quantisation) and 0.3 N more force noise with the
    supervisor on: it detects the noise, low-passes the readings and fades the damping out (it
    would differentiate the noise into the command); a 1 N s push is still recovered from, as
    slowly as without regulation (≈ 1.4 s)."""
    summary = run_scenario(
        Scenario("stand", duration=5.0, push=Push(10.0, 0.0, 1.0, 0.1), force_noise=0.3,
                 encoder_noise=0.0005), None, progress=False,
    )
    assert summary["survived"]
    assert "encoder_noise" in summary["fault_kinds"]
    assert summary["zmp_recovery_time_s"] is not None and summary["zmp_recovery_time_s"] < 2.0


def test_encoder_noise_beyond_what_the_damping_stands_is_caught():
    """1e-4 rad of extra encoder noise would make the default damping shake the weight between
    the feet (docs/balance.md); the supervisor's detection (8e-5 rad) fades it out first, so
    the run survives without a limit cycle, recovering like the unregulated robot."""
    s = run_scenario(Scenario("stand", duration=4.0, encoder_noise=1e-4,
                              push=Push(10.0, 0.0, 1.5, 0.1)), None, progress=False)
    assert "encoder_noise" in s["fault_kinds"]
    assert s["survived"] and not s["oscillating"]
    raw = run_scenario(Scenario("stand", duration=4.0, encoder_noise=1e-4), None,
                       progress=False, checks=False)
    assert raw["oscillating"]  # without the checks: the weight jitters between the feet


def test_encoder_quantisation_does_not_shake_the_standing_robot():
    """The default plant: HOAP-3's encoder quantisation (1/209°), force noise, lag and bias, a
    2-tick command delay, 5 % model error; supervisor on. The quantisation stays below the
    noise detection, the default damping stays on, the standing ZMP stays quiet and a 1 N·s
    push is recovered from. The previous gains (kv 0.8 s behind a 20 Hz derivative), even
    without the delay, turn the same quantisation into several times the ZMP error."""
    def run(force=0.0, command_delay=None, **gains):
        return run_scenario(
            Scenario("stand", duration=2.5, zmp_gains=gains, command_delay=command_delay,
                     push=Push(force, 0.0, 1.0, 0.1)), None, progress=False,
        )

    quiet = run()
    assert quiet["survived"] and "encoder_noise" not in quiet["fault_kinds"]
    assert quiet["zmp_err_rms_m"] < 0.0025
    pushed = run(10.0)
    assert pushed["survived"]
    assert pushed["zmp_recovery_time_s"] is not None and pushed["zmp_recovery_time_s"] < 0.4
    raw = run(command_delay=0, kv=0.8, velocity_cutoff_hz=20.0)
    assert raw["zmp_err_rms_m"] > 3 * quiet["zmp_err_rms_m"]


@pytest.mark.skipif(not kernels.HAVE_NUMBA, reason="numba is not installed")
def test_the_runners_compiled_command_check_matches_numpy(robot):
    """``controller_kernels.command_check`` (the runner's per-tick check) flags exactly what the NumPy
    expressions flag: NaN/inf, a joint past its range, a step faster than the joint speed."""
    rng = np.random.default_rng(4)
    lower, upper = robot.lower, robot.upper
    max_step = robot.velocity_limit * 0.001
    for k in range(400):
        prev = np.clip(robot.posture() + rng.normal(0.0, 0.05, robot.n), lower, upper)
        q = prev + rng.uniform(-1.2, 1.2, robot.n) * max_step
        if k % 7 == 1:
            q[rng.integers(robot.n)] = upper[3] + 0.01 if k % 2 else lower[0] - 0.01
        if k % 11 == 2:
            q[rng.integers(robot.n)] = np.nan if k % 2 else np.inf
        finite = bool(np.all(np.isfinite(q)))
        bad = bool(np.any(q < lower - 1e-12) or np.any(q > upper + 1e-12)
                   or np.any(np.abs(q - prev) > max_step + 1e-12))
        out = prev.copy()
        assert controller_kernels.command_check(q, out, lower, upper, max_step, 1e-12) == (finite, bad)
        assert np.array_equal(out, q, equal_nan=True)


@pytest.mark.parametrize(
    "scenario",
    [Scenario(duration=2.0, push=Push(5.0, 0.0, 2.0, 0.1)),
     Scenario(duration=2.0, weight_shift=0.02, weight_shift_at=2.5),
     Scenario(duration=2.0, faults=[Fault("force_nan", at=3.0)])],
)
def test_events_at_or_after_the_end_are_refused(scenario):
    with pytest.raises(ScenarioError, match="at or after the end of the run"):
        scenario.validate()


def test_events_before_the_end_and_unused_defaults_are_accepted():
    Scenario(duration=2.0, push=Push(5.0, 0.0, 1.99, 0.1), weight_shift=0.02,
             weight_shift_at=1.5, faults=[Fault("force_nan", at=1.0)]).validate()
    Scenario(duration=1.0).validate()  # push and weight shift off: their default times are unused


def test_a_squat_deeper_than_the_legs_go_is_followed_as_far_as_it_goes():
    """The CoM asked 18 cm down (amplitude 0.09): the knees and ankles reach their limits near
    10 cm and the rest is out of reach. The robot squats as low as it goes, comes back up as
    the reference does, stays up with the feet held (≤ 1 mm), never commands past a limit or
    a speed, and the summary says how deep it got and which joints were at their limits (the
    main branch fell at 3.9 s, feet error 9.8 mm). 4.5 s: down, the bottom, and back up."""
    s = run_scenario(Scenario("squat", duration=4.5, amplitude=0.09), None, progress=False,
                     figures=False)
    assert not s["fell"] and s["safe_state"] is None
    assert s["feet_pos_err_max_m"] <= 0.001
    assert s["nan_commands"] == 0 and s["limit_violations"] == 0
    assert s["com_depth_asked_m"] == pytest.approx(0.18, abs=1e-6)
    assert 0.08 < s["com_depth_reached_m"] < 0.15  # as deep as it goes, short of the 18 cm
    assert {"l_knee", "r_knee"} <= set(s["joints_at_limit"])
    assert s["joints_at_limit"]["l_knee"] == "upper"
