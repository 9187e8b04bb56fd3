"""``wbc bench`` runs and reports what it promises (no timing is asserted: the machine is noisy)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from wbc import kernels
from wbc.bench import make_controller
from wbc.cli import main
from wbc.solver import recursive


def test_bench_json_has_the_promised_fields(capsys):
    code = main(["bench", "--ticks", "60", "--warmup", "5", "--sim-seconds", "0.05", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ticks"] == 60
    stages = out["stages_us_median"]
    assert set(stages) == {"kinematics", "tasks", "solve", "limits"}
    for s, v in stages.items():
        assert out[f"{s}_us_median"] == v
    assert sum(stages.values()) <= out["tick_us_max"]  # the stages are parts of a tick
    assert set(out["baselines"]) == {"numpy"}
    assert set(out["stacks"]) == {"paper", "default", "hands"}
    assert [out["stacks"][k]["tasks"] for k in ("paper", "default", "hands")] == [3, 6, 8]
    assert out["stacks"]["paper"]["tick_us_median"] == out["tick_us_median"]
    hands = out["stacks"]["hands"]
    assert hands["ratio_median"] == pytest.approx(
        hands["tick_us_median"] / out["stacks"]["default"]["tick_us_median"])
    assert set(out["closed_loop"]) == {"stand_three", "squat_three", "stand_default",
                                       "squat_default"}
    for c in out["closed_loop"].values():  # 0.05 s simulated at 1 kHz, standing
        assert not c["fell"] and c["simulated_s"] == pytest.approx(0.05)
        assert c["real_time_factor"] == pytest.approx(c["simulated_s"] / c["wall_s"])


def test_bench_table_and_bad_options(capsys):
    assert main(["bench", "--ticks", "20", "--warmup", "0", "--no-baseline",
                 "--no-default-stack", "--sim-seconds", "0"]) == 0
    text = capsys.readouterr().out
    assert "ours (compiled kernels)" in text and "stages of ours" in text
    assert "stacks" not in text and "NumPy path" not in text
    assert main(["bench", "--ticks", "0"]) == 2


@pytest.mark.skipif(not kernels.ENABLED, reason="compiled kernels off")
def test_hands_stack_runs_on_the_compiled_solver(robot, monkeypatch):
    """Seven task levels (the default stack and both hands, above the arms' posture) solve on
    the compiled path: with the NumPy reference solver made to fail, the ticks still run, and
    give the reference's commands."""
    fast = make_controller(robot, "hands")
    ref = make_controller(robot, "hands", "numpy")
    assert [t.name for t in fast.tasks][-4:] == ["l_hand_tip_position", "r_hand_tip_position",
                                                "arms", "joint_limits"]
    q_fast, q_ref = robot.posture(), robot.posture()
    for c in (fast, ref):
        c.reset(robot.posture())
        c.task("l_hand_tip_position").p_desired += np.array([0.02, 0.0, 0.03])
    commands = []
    for k in range(30):
        with monkeypatch.context() as m:
            for name in ("solve_recursive", "solve_in_range"):
                m.setattr(recursive, name, _fail)
            q_fast = fast.step(k * 0.001, q_fast).copy()
        with kernels.disabled():
            q_ref = ref.step(k * 0.001, q_ref).copy()
        commands.append((q_fast, q_ref))
    for a, b in commands:
        np.testing.assert_allclose(a, b, atol=1e-10, rtol=0)
    assert np.abs(commands[-1][0] - robot.posture()).max() > 1e-3  # the hand task moved it


def _fail(*args, **kwargs):
    raise AssertionError("the NumPy reference solver ran")
