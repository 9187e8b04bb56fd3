"""A seeded trial (what to simulate, as plain parameters) and the table row it gives.

A `Trial` is everything one run needs: its position in the study, a stable id (a hash of its
parameters, the resume key) and ``params``, JSON-able values only. The run function turns the
parameters into a seeded `wbc.scenarios.scenario.Scenario` and the summary into a row, so a row
depends on the parameters alone, never on the process or the machine that ran it.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

__all__ = ["Trial", "push_scenario", "scenario_row", "stand_command", "trial_id"]


def trial_id(params: dict[str, Any]) -> str:
    """A 16-hex-digit id of ``params`` (sorted JSON, SHA-1): equal parameters, equal ids."""
    text = json.dumps(params, sort_keys=True, separators=(",", ":"))
    return hashlib.sha1(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Trial:
    """One run of a study: ``index`` (its row's place in the final table), ``params``."""

    index: int
    params: dict[str, Any]

    @property
    def id(self) -> str:
        return trial_id(self.params)


def push_scenario(p: dict[str, Any]) -> Any:
    """The standing scenario of a trial's parameters (keys as in `Scenario`, the push as
    ``push_force`` [N], ``push_direction`` [deg], ``push_at`` [s], ``push_duration`` [s])."""
    from wbc.scenarios.scenario import DEFAULT_PLANT, Push, Scenario

    force = float(p.get("push_force", 0.0))
    return Scenario(
        "stand",
        duration=float(p["duration"]),
        zmp=p.get("zmp", "damping"),
        push=Push(force, float(p.get("push_direction", 0.0)), float(p.get("push_at", 1.0)),
                  float(p.get("push_duration", 0.1))),
        log_rate=50.0,
        seed=int(p.get("seed", 0)),
        plant=p.get("plant") or DEFAULT_PLANT,
        command_delay=p.get("command_delay"),
        model_error=p.get("model_error"),
        force_noise=float(p.get("force_noise", 0.0)),
        encoder_noise=float(p.get("encoder_noise", 0.0)),
        zmp_gains={k: (tuple(v) if isinstance(v, list) else v)
                   for k, v in (p.get("zmp_gains") or {}).items()},
    )


def scenario_row(summary: dict[str, Any]) -> dict[str, Any]:
    """The outcome columns of a run's summary (`wbc.scenarios.runner.run_scenario`)."""
    safe = summary.get("safe_state")
    return {
        "survived": bool(summary["survived"]),
        "fell": bool(summary["fell"]),
        "safe_state_s": None if safe is None else float(safe["time_s"]),
        "oscillating": bool(summary.get("oscillating", False)),
        "fall_time_s": summary["fall_time_s"],
        "recovery_time_s": summary.get("zmp_recovery_time_s"),
        "peak_zmp_err_m": _finite(summary.get("zmp_err_peak_after_push_m")),
        "zmp_err_rms_m": _finite(summary.get("zmp_err_rms_m")),
        "limit_violations": int(summary["limit_violations"]),
        "faults": ";".join(summary.get("fault_kinds", [])),
    }


def _finite(x: Any) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


def stand_command(p: dict[str, Any]) -> str:
    """The ``wbc run stand ...`` command line that replays the trial of parameters ``p``."""
    parts = ["wbc", "run", "stand", "--duration", f"{float(p['duration'])!r}",
             "--zmp", p.get("zmp", "damping"), "--seed", str(int(p.get("seed", 0)))]
    if float(p.get("push_force", 0.0)) > 0:
        parts += ["--push-force", repr(float(p["push_force"])),
                  "--push-direction", repr(float(p.get("push_direction", 0.0))),
                  "--push-at", repr(float(p.get("push_at", 1.0))),
                  "--push-duration", repr(float(p.get("push_duration", 0.1)))]
    if p.get("plant"):
        parts += ["--plant", p["plant"]]
    if p.get("command_delay") is not None:
        parts += ["--command-delay", str(int(p["command_delay"]))]
    if p.get("model_error") is not None:
        parts += ["--model-error", repr(float(p["model_error"]))]
    if float(p.get("force_noise", 0.0)):
        parts += ["--force-noise", repr(float(p["force_noise"]))]
    if float(p.get("encoder_noise", 0.0)):
        parts += ["--encoder-noise", repr(float(p["encoder_noise"]))]
    for name, value in (p.get("zmp_gains") or {}).items():
        text = ",".join(repr(float(v)) for v in value) if isinstance(value, list | tuple) else repr(
            float(value))
        parts += ["--zmp-gain", f"{name}={text}"]
    return " ".join(parts)
