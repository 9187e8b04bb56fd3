"""The ``wbc`` command: output, exit codes, one-line errors."""

from __future__ import annotations

import json

from wbc.cli import main


def test_model_prints_joints_mass_and_soles(capsys):
    assert main(["model"]) == 0
    out = capsys.readouterr().out
    assert "l_hip_yaw" in out and "r_gripper" in out
    assert "total mass: 8.822" in out
    assert "left  sole" in out


def test_unknown_robot_is_one_line_and_exit_2(capsys):
    assert main(["model", "--robot", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown robot 'nope'" in err[0]


def test_out_of_range_option_is_one_line_and_exit_2(capsys, tmp_path):
    assert main(["run", "stand", "--duration", "-3", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "duration" in err[0]


def test_run_stand_writes_summary(tmp_path, capsys):
    code = main(["run", "stand", "--duration", "0.5", "--out", str(tmp_path), "--quiet"])
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["scenario"] == "stand" and not summary["fell"]
    assert "stayed up" in capsys.readouterr().out


def test_run_knocked_over_exits_1(tmp_path, capsys):
    code = main(["run", "stand", "--duration", "3", "--push-force", "80", "--push-at", "0.5",
                 "--push-duration", "0.3", "--out", str(tmp_path), "--quiet"])
    assert code == 1
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert not summary["survived"]
    out = capsys.readouterr().out
    assert "FELL" in out or "STOPPED by the safety supervisor" in out


def test_zmp_gains_from_the_command_line(tmp_path, capsys):
    code = main(["run", "stand", "--duration", "0.3", "--zmp-gain", "ki=5", "--zmp-gain",
                 "kv=0.5,0.2", "--zmp-gain", "velocity_cutoff_hz=8", "--out", str(tmp_path),
                 "--quiet"])
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["settings"]["zmp_gains"] == {"ki": 5.0, "kv": [0.5, 0.2],
                                                "velocity_cutoff_hz": 8.0}
    for bad, what in ((["--zmp-gain", "foo=1"], "unknown gain(s) foo"),
                      (["--zmp-gain", "ki"], "NAME=VALUE"),
                      (["--zmp-gain", "ki=-1"], "ki [1/s] must be a finite number >= 0")):
        assert main(["run", "stand", "--duration", "0.3", *bad, "--out", str(tmp_path),
                     "--quiet"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0]
