"""The ``wbc`` command: output, exit codes, one-line errors."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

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


def _no_simulation(monkeypatch):
    import wbc.scenarios

    def refuse(*args, **kwargs):
        raise AssertionError("the simulation started before the user error was found")

    monkeypatch.setattr(wbc.scenarios, "run_scenario", refuse)


def test_unwritable_out_fails_before_simulating(tmp_path, monkeypatch, capsys):
    _no_simulation(monkeypatch)
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    # root writes into a 0o555 folder anyway: then take a folder nobody can write into
    out = Path("/sys/kernel") if os.geteuid() == 0 else locked
    assert out.is_dir()
    assert main(["run", "stand", "--duration", "0.3", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"cannot write into the output folder {out}" in err[0]


@pytest.mark.parametrize(
    ("options", "what"),
    [(["--push-force", "5", "--push-at", "20"], "the push starts at 20 s"),
     (["--push-force", "5", "--push-at", "2"], "the push starts at 2 s"),
     (["--weight-shift", "0.02", "--weight-shift-at", "3"], "the weight shift starts at 3 s"),
     (["--fault", "force_nan@2.5"], "the fault force_nan starts at 2.5 s")],
)
def test_an_event_after_the_end_of_the_run_is_a_user_error(tmp_path, monkeypatch, capsys,
                                                           options, what):
    _no_simulation(monkeypatch)
    assert main(["run", "stand", "--duration", "2", *options, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and what in err[0] and "end of the run (2 s)" in err[0], err


@pytest.mark.parametrize("command", ["model", "run", "view", "sweep", "soak", "bench"])
def test_help_shows_the_defaults(command, capsys):
    assert main([command, "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    expected = {"model": "(default: hoap3)", "run": "push start [s] (default: 2.0)",
                "view": "(default: damping)", "sweep": "(default: coarse)",
                "soak": "simulated time [s] (default: 600.0)", "bench": "(default: 10000)"}
    assert expected[command] in out
    assert "(default: None)" not in out and "(default: False)" not in out


def test_run_with_video_writes_the_mp4_and_a_rounded_duration(tmp_path, capsys):
    video = tmp_path / "v.mp4"
    assert main(["run", "stand", "--duration", "0.7", "--out", str(tmp_path), "--video",
                 str(video), "--quiet"]) == 0
    assert video.stat().st_size > 1000
    assert not (tmp_path / "v_frames").exists()
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert repr(summary["duration_s"]) == "0.7"  # not 0.7000000000000004


def test_video_without_imageio_ffmpeg_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    import sys

    _no_simulation(monkeypatch)  # found before the run
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    assert main(["run", "stand", "--duration", "0.3", "--out", str(tmp_path), "--video",
                 str(tmp_path / "v.mp4"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install imageio imageio-ffmpeg" in err[0], err
    assert not (tmp_path / "v_frames").exists()
    assert main(["run", "stand", "--out", str(tmp_path), "--video", str(tmp_path / "v.avi")]) == 2
    assert "must end in .mp4" in capsys.readouterr().err


def test_view_without_a_display_names_the_video_option_at_once(monkeypatch, capsys):
    import sys

    import wbc.model

    monkeypatch.setattr(sys, "platform", "linux")  # elsewhere a display is assumed
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)

    def refuse(*args, **kwargs):
        raise AssertionError("the robot was loaded before the missing display was found")

    monkeypatch.setattr(wbc.model, "load_robot", refuse)
    assert main(["view", "stand"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "wbc run ... --video FILE.mp4" in err[0], err
