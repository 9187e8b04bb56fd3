"""The push map as a study: one trial per `wbc.scenarios.sweep.PushCase`."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

from wbc.studies.study import Study
from wbc.studies.trials import Trial

__all__ = ["PUSH_SCHEMA", "push_study", "run_push_trial"]

PUSH_SCHEMA: dict[str, str] = {
    "trial": "int", "trial_id": "str", "direction_deg": "float", "kind": "str",
    "duration_s": "float", "force_n": "float", "impulse_ns": "float", "zmp": "str",
    "fell": "bool", "fall_time_s": "float", "recovery_time_s": "float",
    "peak_zmp_err_m": "float", "safe_state_s": "float", "faults": "str", "limit_violations": "int",
}
"""The columns of ``pushes.csv`` (`wbc.scenarios.sweep.COLUMNS`, after the trial's index and id)."""


def run_push_trial(trial: Trial) -> dict[str, Any]:
    """Simulate the push of one trial (`wbc.scenarios.sweep.run_case`)."""
    from wbc.scenarios.sweep import PushCase, run_case

    return run_case(PushCase(**trial.params))


def push_study(cases: list[Any], settings: dict[str, Any] | None = None) -> Study:
    """The study of the push ``cases`` (`PushCase`), table ``pushes``."""
    trials = [Trial(i, asdict(c)) for i, c in enumerate(cases)]
    return Study("pushes", "pushes", trials, run_push_trial, PUSH_SCHEMA, settings or {})
