"""``wbc bench`` runs and reports what it promises (no timing is asserted: the machine is noisy)."""

from __future__ import annotations

import json

from wbc.cli import main


def test_bench_json_has_the_promised_fields(capsys):
    code = main(["bench", "--ticks", "60", "--warmup", "5", "--sim-seconds", "0.05", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ticks"] == 60
    for key in ("tick_us_median", "tick_us_p99", "tick_us_max", "kinematics_us_median",
                "tasks_us_median", "solve_us_median", "limits_us_median"):
        assert out[key] > 0.0, key
    assert set(out["stages_us_median"]) == {"kinematics", "tasks", "solve", "limits"}
    assert set(out["baselines"]) == {"numpy", "reference"}
    assert out["baselines"]["numpy"]["speedup_median"] > 0.0
    assert set(out["closed_loop"]) == {"stand_three", "squat_three", "stand_default",
                                       "squat_default"}
    assert all(c["real_time_factor"] > 0.0 for c in out["closed_loop"].values())


def test_bench_table_and_bad_options(capsys):
    assert main(["bench", "--ticks", "20", "--warmup", "0", "--no-baseline",
                 "--no-default-stack", "--sim-seconds", "0"]) == 0
    text = capsys.readouterr().out
    assert "ours (compiled kernels)" in text and "stages of ours" in text
    assert main(["bench", "--ticks", "0"]) == 2
