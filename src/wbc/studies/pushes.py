"""The push map as a study: one trial per `wbc.scenarios.sweep.PushCase`."""

from __future__ import annotations

import json
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from wbc.scenarios.sweep import (
    GRIDS,
    SweepError,
    SweepGrid,
    SweepResult,
    largest_survived,
    worker_count,
)
from wbc.studies.engines import LocalEngine
from wbc.studies.study import Study, run_study
from wbc.studies.trials import Trial

__all__ = ["PUSH_SCHEMA", "push_study", "run_push_trial", "sweep_pushes"]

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


def sweep_pushes(
    grid: SweepGrid | str = "coarse",
    out: Path | None = None,
    *,
    jobs: int | None = None,
    progress: bool = True,
    plant: str | None = None,
    command_delay: int | None = None,
    model_error: float | None = None,
    engine: Any = None,
) -> SweepResult:
    """Run the push-recovery sweep; write ``pushes.csv``/``.parquet``, ``push_map.png``,
    ``sweep.json``.

    ``plant`` (None: the scenarios' `DEFAULT_PLANT`), ``command_delay`` and ``model_error``: the
    simulated plant of every run, as in `wbc.scenarios.scenario.Scenario`. The runs are the
    trials of a `wbc.studies` study on ``engine`` (default: a local pool of ``jobs``
    processes); with ``out``, each row is appended as it finishes and a rerun resumes."""
    from wbc.model import load_robot
    from wbc.scenarios.scenario import DEFAULT_PLANT, Scenario, ScenarioError

    if isinstance(grid, str):
        if grid not in GRIDS:
            raise SweepError(f"unknown grid {grid!r}; choose one of {', '.join(GRIDS)}")
        grid = GRIDS[grid]
    grid.validate()
    jobs = worker_count(jobs)
    plant = DEFAULT_PLANT if plant is None else plant
    try:  # a bad plant fails now, not in every worker
        probe = Scenario("stand", plant=plant, command_delay=command_delay, model_error=model_error)
        profile = probe.validate().plant_profile(load_robot(probe.robot))
    except ScenarioError as exc:
        raise SweepError(str(exc)) from None
    cases = [replace(c, plant=plant, command_delay=command_delay, model_error=model_error)
             for c in grid.cases()]
    study = push_study(cases, {"grid": asdict(grid), "plant": plant, "command_delay": command_delay,
                               "model_error": model_error})
    engine = LocalEngine(jobs) if engine is None else engine
    done = run_study(study, out, engine, progress=progress)
    rows = done.rows
    result = SweepResult(rows, grid, wall_s=done.wall_s)
    for kind in ("short", "sustained"):
        result.largest[kind] = {m: largest_survived(rows, kind, m) for m in grid.modes}
    if out is not None:
        from wbc.plots.robustness import save_push_map

        out.mkdir(parents=True, exist_ok=True)
        save_push_map(result.largest, out / "push_map.png", grid.short_duration,
                      grid.sustained_duration)
        info = {
            "grid": asdict(grid),
            "plant": {**profile.as_dict(), "name": plant},
            "runs": len(rows),
            "ran_now": done.ran,
            "resumed": done.skipped,
            "engine": done.engine,
            "jobs": done.workers,
            "wall_s": result.wall_s,
            "limit_violations": sum(r["limit_violations"] for r in rows),
            "largest_short_impulse_ns": _json_keys(result.largest["short"]),
            "largest_sustained_force_n": _json_keys(result.largest["sustained"]),
        }
        (out / "sweep.json").write_text(json.dumps(info, indent=2) + "\n")
    return result


def _json_keys(d: dict[str, dict[float, float]]) -> dict[str, dict[str, float]]:
    return {m: {f"{k:g}": v for k, v in per.items()} for m, per in d.items()}
