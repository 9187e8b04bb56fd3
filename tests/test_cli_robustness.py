"""Bad input everywhere a user types: one clear line on stderr, exit code 2, no traceback; and
the new commands (faults, run --fault, soak, sweep) end to end."""

from __future__ import annotations

import json

import pytest
import yaml

from wbc.cli import main
from wbc.model.robot import ASSETS


def _one_line_error(capsys, argv, *needles):
    code = main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, (code, captured.err)
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err and "usage:" not in captured.err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        ([], ("the following arguments are required",)),
        (["dance"], ("invalid choice: 'dance'",)),
        (["run"], ("required: scenario",)),
        (["run", "jump"], ("invalid choice: 'jump'",)),
        (["run", "stand", "--duration", "abc"], ("--duration", "invalid float value: 'abc'")),
        (["run", "stand", "--duration", "nan"], ("duration",)),
        (["run", "stand", "--duration", "-3"], ("duration must be in",)),
        (["run", "stand", "--push-force", "1e9"], ("push force",)),
        (["run", "stand", "--seed", "1.5"], ("--seed", "invalid int value")),
        (["run", "stand", "--zmp", "pid"], ("--zmp", "invalid choice: 'pid'")),
        (["run", "stand", "--speed", "3"], ("unrecognized arguments: --speed 3",)),
        (["run", "stand", "--robot", "asimo"], ("unknown robot 'asimo'",)),
        (["run", "stand", "--fault", "gremlin@1"], ("unknown fault 'gremlin'", "wbc faults")),
        (["run", "stand", "--fault", "force_nan"], ("must be NAME@TIME",)),
        (["run", "stand", "--fault", "encoder_spike@1:joint=knee"], ("unknown joint 'knee'",)),
        (["run", "stand", "--weight-shift", "0.5"], ("weight shift",)),
        (["sweep"], ("required: what",)),
        (["sweep", "walks"], ("invalid choice: 'walks'",)),
        (["sweep", "pushes", "--jobs", "0"], ("--jobs", "must be >= 1")),
        (["sweep", "pushes", "--jobs", "two"], ("--jobs", "whole number")),
        (["sweep", "pushes", "--grid", "huge"], ("--grid", "invalid choice")),
        (["soak", "--duration", "0"], ("soak duration",)),
        (["soak", "--window", "x"], ("--window", "invalid float value")),
        (["model", "--robot", "nope.yaml"], ("robot configuration file not found",)),
    ],
)
def test_user_errors_are_one_line_and_exit_2(capsys, argv, needles):
    _one_line_error(capsys, argv, *needles)


def test_sweep_with_an_unknown_mode_is_one_line(capsys, tmp_path):
    _one_line_error(capsys, ["sweep", "pushes", "--modes", "off,pid", "--out", str(tmp_path)],
                    "unknown ZMP mode 'pid'")


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda c: c.pop("feet"), "missing field 'feet'"),
        (lambda c: c["feet"]["left"].pop("sensors"), "missing field 'sensors' in feet.left"),
        (lambda c: c.update(sole_size="big"), "field 'sole_size' must be"),
        (lambda c: c.update(velocity_limit=[1, 2]), "field 'velocity_limit' must be"),
        (lambda c: c.update(imu=True), "field 'imu' must be a frame name"),
        (lambda c: c["feet"].update(right=None), "feet.right must be a mapping"),
        (lambda c: c.update(joint_limit_task_joints=["l_toe"]), "unknown joint 'l_toe'"),
        (lambda c: c.update(servo_stiffness={"default": -1}), "servo_stiffness must be finite"),
    ],
)
def test_a_config_file_with_a_missing_or_wrong_field_is_one_line(capsys, tmp_path, edit, needle):
    config = yaml.safe_load((ASSETS / "hoap3" / "hoap3.yaml").read_text())
    config["model"] = str(ASSETS / "hoap3" / config["model"])
    edit(config)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(config))
    _one_line_error(capsys, ["model", "--robot", str(path)], needle)


def test_an_output_folder_that_cannot_be_made_fails_before_the_run(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    _one_line_error(capsys, ["run", "stand", "--out", str(blocker / "sub")],
                    "cannot create the output folder")


def test_faults_lists_one_kind_per_line(capsys):
    assert main(["faults"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 11
    assert lines[0].startswith("force_nan") and any(x.startswith("control_delay") for x in lines)


def test_run_with_faults_reports_them(capsys, tmp_path):
    code = main(["run", "stand", "--duration", "0.8", "--quiet", "--out", str(tmp_path),
                 "--fault", "force_stuck@0.2:side=right,channel=3", "--fault", "tick_late@0.4"])
    out = capsys.readouterr().out
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [f["kind"] for f in summary["injected_faults"]] == ["force_stuck", "tick_late"]
    assert {f["kind"] for f in summary["faults"]} == {"force_stuck", "tick_late"}
    assert summary["limit_violations"] == 0 and "watchdog_overruns" in summary
    assert "force_stuck (right ch3)" in out and "tick_late" in out and "watchdog" in out


def test_soak_command_writes_its_summary(capsys, tmp_path):
    code = main(["soak", "--duration", "1", "--window", "0.5", "--quiet", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "soak.json").read_text())
    assert code == (0 if summary["passed"] else 1)
    assert len(summary["windows"]) == 2 and "drift" in out and "p99" in out
