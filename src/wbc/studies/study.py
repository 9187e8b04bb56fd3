"""The study runner: a list of seeded trials, one engine, one results table, resume, progress."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wbc.exceptions import WbcError
from wbc.scenarios.progress import CountBar
from wbc.studies.engines import LocalEngine, RayEngine
from wbc.studies.table import StudyTable
from wbc.studies.trials import Trial

__all__ = ["Study", "StudyError", "StudyResult", "run_study"]


class StudyError(WbcError):
    """A study asked for with bad settings, or an output folder holding another study."""


@dataclass
class Study:
    """What to run: ``name`` (the table is ``TABLE.csv/.parquet``), the ``trials``, the
    module-level ``run(trial) -> row`` and the table's column types (``schema``, beginning
    with ``trial`` and ``trial_id``). ``settings``: what makes two studies the same one (saved
    in ``study.json``; a folder holding other settings is refused)."""

    name: str
    table: str
    trials: list[Trial]
    run: Callable[[Trial], dict[str, Any]]
    schema: dict[str, str]
    settings: dict[str, Any] = field(default_factory=dict)


@dataclass
class StudyResult:
    """The rows of the whole study in trial order; how many ran now, how many were already done;
    the wall and CPU time [s] of each trial run now (in the order they finished)."""

    rows: list[dict[str, Any]]
    ran: int
    skipped: int
    wall_s: float
    engine: str
    workers: int
    trial_s: list[float] = field(default_factory=list)
    trial_cpu_s: list[float] = field(default_factory=list)


def _check_folder(out: Path, study: Study) -> None:
    info = out / "study.json"
    settings = json.loads(json.dumps({"study": study.name, **study.settings}))
    if info.exists():
        try:
            old = json.loads(info.read_text()).get("settings")
        except (json.JSONDecodeError, AttributeError):
            old = None
        if old != settings:
            raise StudyError(f"{out} holds another study ({info} has other settings): choose "
                             "another --out folder or remove it")
    else:
        out.mkdir(parents=True, exist_ok=True)
        info.write_text(json.dumps({"settings": settings}, indent=2) + "\n")


def run_study(
    study: Study,
    out: Path | None,
    engine: LocalEngine | RayEngine | None = None,
    *,
    progress: bool = True,
) -> StudyResult:
    """Run the trials of ``study`` not yet in ``out``'s table on ``engine`` (default: a local
    pool over every CPU), appending each row as it finishes; the table in trial order.

    ``out`` None: no table, no resume (the rows are only returned)."""
    engine = engine or LocalEngine()
    ids = [t.id for t in study.trials]
    if len(set(ids)) != len(ids):
        raise StudyError(f"study {study.name}: two trials have the same parameters")
    table: StudyTable | None = None
    done: set[str] = set()
    if out is not None:
        _check_folder(Path(out), study)
        table = StudyTable(Path(out), study.table, study.schema)
        done = table.done()
    todo = [t for t in study.trials if t.id not in done]
    rows: list[dict[str, Any]] = [] if table is None else list(table.rows)
    skipped = len(study.trials) - len(todo)
    if todo:
        engine.start()
    bar = CountBar(study.name, len(todo), "trials", skipped, progress and bool(todo))
    seconds: list[float] = []
    cpu: list[float] = []
    t0 = time.perf_counter()
    bar.update(0)
    try:
        for trial, row, s, c in engine.run(study.run, todo):
            full = {"trial": trial.index, "trial_id": trial.id, **row}
            if table is not None:
                table.append(full)
            else:
                rows.append(full)
            seconds.append(s)
            cpu.append(c)
            bar.update(len(seconds))
    finally:
        bar.close()
        if table is not None:
            table.close()
    wall = time.perf_counter() - t0
    if table is not None:
        wanted = set(ids)
        rows = [r for r in table.finish() if r["trial_id"] in wanted]
    else:
        rows.sort(key=lambda r: r["trial"])
    return StudyResult(rows, len(seconds), skipped, wall, engine.name, engine.workers, seconds, cpu)
