"""The push-recovery map: the standing scenario over a grid of push directions and strengths.

Short pushes last 0.1 s and are graded by their impulse [N·s]; sustained ones last 1.5 s and are
graded by their force [N]. Every push is run with and without ZMP regulation (``off`` and the
default ``damping``). This module holds the grid, the cases and their tables;
`wbc.studies.pushes.sweep_pushes` runs them as a study and writes ``pushes.csv`` (one row per
run: direction, duration, force, impulse, zmp mode, fell — a fall or the supervisor's safe
state —, recovery time, peak ZMP error; also as ``pushes.parquet``; the runs are a
`wbc.studies` study, so a rerun resumes),
``push_map.png`` (polar plots of the largest push survived per direction, one curve per ZMP
mode) and ``sweep.json`` (the grid and the largest
pushes survived).

"Largest survived" in a direction is conservative: the largest strength of the grid such that
it *and every smaller one* were survived (a fall at a smaller strength caps it).
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wbc.exceptions import WbcError
from wbc.scenarios.progress import CountBar

__all__ = [
    "GRIDS",
    "PushCase",
    "SweepError",
    "SweepGrid",
    "largest_survived",
    "run_case",
]


class SweepError(WbcError):
    """A sweep is asked for with a bad grid or a bad number of jobs."""


@dataclass(frozen=True)
class SweepGrid:
    """The grid of a push sweep.

    directions [deg] (0 forward, 90 to the left); impulses [N·s] of the short pushes, which
    last ``short_duration`` [s]; forces [N] of the sustained pushes, which last
    ``sustained_duration`` [s]; modes: ZMP regulator modes; push_at [s]: push start after the
    controller starts; after [s]: simulated time after the push ends.
    """

    directions: tuple[float, ...]
    impulses: tuple[float, ...]
    forces: tuple[float, ...]
    short_duration: float = 0.1
    sustained_duration: float = 1.5
    modes: tuple[str, ...] = ("off", "damping")
    push_at: float = 1.0
    after: float = 2.5

    def validate(self) -> SweepGrid:
        from wbc.controller.zmp_regulation import REGULATORS

        if len(self.directions) < 1 or not (self.impulses or self.forces):
            raise SweepError("a sweep needs at least one direction and one push strength")
        for name, values in (("directions", self.directions), ("impulses", self.impulses),
                             ("forces", self.forces)):
            for v in values:
                if not (isinstance(v, int | float) and math.isfinite(v)):
                    raise SweepError(f"sweep {name} must be finite numbers, got {v!r}")
                if name != "directions" and v <= 0:
                    raise SweepError(f"sweep {name} must be > 0, got {v!r}")
        for name, v in (("short_duration", self.short_duration),
                        ("sustained_duration", self.sustained_duration),
                        ("after", self.after), ("push_at", self.push_at)):
            if not (math.isfinite(v) and v > 0):
                raise SweepError(f"sweep {name} must be > 0 s, got {v!r}")
        for mode in self.modes:
            if mode not in REGULATORS:
                raise SweepError(f"unknown ZMP mode {mode!r}; choose from {', '.join(REGULATORS)}")
        return self

    def cases(self) -> list[PushCase]:
        """Every run of the grid (short pushes first), strongest last within a direction."""
        out = []
        for mode in self.modes:
            for d in self.directions:
                for imp in self.impulses:
                    out.append(PushCase(d, self.short_duration, imp / self.short_duration, mode,
                                        "short", self.push_at, self.after))
                for f in self.forces:
                    out.append(PushCase(d, self.sustained_duration, f, mode, "sustained",
                                        self.push_at, self.after))
        return out


def _directions(n: int) -> tuple[float, ...]:
    return tuple(float(x) for x in np.arange(n) * 360.0 / n)


GRIDS: dict[str, SweepGrid] = {
    # 8 directions × (9 impulses + 8 forces) × 2 modes = 272 runs (≈ 6 min on 2 cores)
    "coarse": SweepGrid(
        directions=_directions(8),
        impulses=(0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0),
        forces=(2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 16.0, 20.0),
    ),
    # 16 directions × (19 + 14) × 2 = 1056 runs (≈ 19 min on 2 cores)
    "fine": SweepGrid(
        directions=_directions(16),
        impulses=(*(float(x) for x in np.round(np.arange(0.5, 7.01, 0.5), 2)),
                  0.75, 1.25, 1.75, 2.25, 2.75),
        forces=tuple(float(x) for x in np.arange(2.0, 28.01, 2.0)),
    ),
    # for tests: 8 directions, one strength each
    "tiny": SweepGrid(directions=_directions(8), impulses=(1.0,), forces=(), after=1.0,
                      push_at=0.5),
}


@dataclass(frozen=True)
class PushCase:
    """One run of the sweep."""

    direction: float
    duration: float
    force: float
    zmp: str
    kind: str = "short"
    push_at: float = 1.0
    after: float = 2.5
    plant: str | None = None
    command_delay: int | None = None
    model_error: float | None = None

    @property
    def impulse(self) -> float:
        return self.force * self.duration


def run_case(case: PushCase) -> dict[str, Any]:
    """Simulate one push; the table row."""
    from wbc.scenarios.runner import run_scenario
    from wbc.scenarios.scenario import DEFAULT_PLANT, Push, Scenario

    scenario = Scenario(
        "stand",
        duration=case.push_at + case.duration + case.after,
        zmp=case.zmp,
        push=Push(case.force, case.direction, case.push_at, case.duration),
        log_rate=50.0,
        plant=DEFAULT_PLANT if case.plant is None else case.plant,
        command_delay=case.command_delay,
        model_error=case.model_error,
    )
    s = run_scenario(scenario, None, progress=False)
    safe = s.get("safe_state")
    return {
        "direction_deg": case.direction,
        "kind": case.kind,
        "duration_s": case.duration,
        "force_n": round(case.force, 6),
        "impulse_ns": round(case.impulse, 6),
        "zmp": case.zmp,
        "fell": not s["survived"],  # a fall, the supervisor's safe state, or a limit cycle
        "fall_time_s": s["fall_time_s"],
        "recovery_time_s": s.get("zmp_recovery_time_s"),
        "peak_zmp_err_m": s.get("zmp_err_peak_after_push_m"),
        "safe_state_s": None if safe is None else safe["time_s"],
        "faults": ";".join(s.get("fault_kinds", [])),
        "limit_violations": s["limit_violations"],
    }


COLUMNS = ("direction_deg", "kind", "duration_s", "force_n", "impulse_ns", "zmp", "fell",
           "fall_time_s", "recovery_time_s", "peak_zmp_err_m", "safe_state_s", "faults",
           "limit_violations")


def worker_count(jobs: int | None) -> int:
    """The number of worker processes for ``jobs`` (None: the CPUs); raises `SweepError`."""
    if jobs is None:
        return os.cpu_count() or 1
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1 or jobs > 1024:
        raise SweepError(f"jobs must be an integer in 1..1024, got {jobs!r}")
    return jobs


def run_cases(
    cases: Sequence[PushCase],
    jobs: int | None = None,
    progress: bool = True,
    run: Callable[[PushCase], dict[str, Any]] = run_case,
) -> list[dict[str, Any]]:
    """Run ``cases`` over ``jobs`` processes (1: in this process); rows in the order of cases."""
    jobs = worker_count(jobs)
    bar = CountBar("sweep", len(cases), "runs", enabled=progress)
    rows: list[dict[str, Any] | None] = [None] * len(cases)
    bar.update(0)
    if jobs == 1:
        for i, case in enumerate(cases):
            rows[i] = run(case)
            bar.update(i + 1)
    else:
        import multiprocessing

        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")  # one process per core, no nested threads
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = {pool.submit(run, case): i for i, case in enumerate(cases)}
            done = 0
            for future in as_completed(futures):
                rows[futures[future]] = future.result()
                done += 1
                bar.update(done)
    bar.close()
    return [r for r in rows if r is not None]


def largest_survived(
    rows: Iterable[dict[str, Any]], kind: str, zmp: str
) -> dict[float, float]:
    """Per direction, the largest strength survived with every smaller one survived too
    (impulse [N·s] for short pushes, force [N] for sustained ones); 0 if the smallest fell."""
    key = "impulse_ns" if kind == "short" else "force_n"
    by_dir: dict[float, list[tuple[float, bool]]] = {}
    for r in rows:
        if r["kind"] == kind and r["zmp"] == zmp:
            by_dir.setdefault(float(r["direction_deg"]), []).append((float(r[key]), bool(r["fell"])))
    out = {}
    for d, runs in sorted(by_dir.items()):
        best = 0.0
        for strength, fell in sorted(runs):
            if fell:
                break
            best = strength
        out[d] = best
    return out


def write_table(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """The sweep table as CSV (``COLUMNS``; empty cells for None)."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(COLUMNS), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in COLUMNS})
    return path


def read_table(path: Path) -> list[dict[str, Any]]:
    """Load a table written by `write_table` (numbers and booleans parsed)."""
    rows = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            row: dict[str, Any] = dict(r)
            for k in ("direction_deg", "duration_s", "force_n", "impulse_ns", "fall_time_s",
                      "recovery_time_s", "peak_zmp_err_m", "safe_state_s"):
                row[k] = float(r[k]) if r.get(k) not in (None, "") else None
            row["fell"] = r["fell"] == "True"
            row["limit_violations"] = int(r["limit_violations"] or 0)
            rows.append(row)
    return rows


@dataclass
class SweepResult:
    rows: list[dict[str, Any]]
    grid: SweepGrid
    largest: dict[str, dict[str, dict[float, float]]] = field(default_factory=dict)
    wall_s: float = 0.0


def format_largest(result: SweepResult) -> str:
    """A table of the largest pushes survived per direction, one column per kind and mode."""
    modes = result.grid.modes
    heads = [f"{'direction':>9}"]
    for kind, unit in (("short", "N s"), ("sustained", "N")):
        if any(result.largest[kind][m] for m in modes):
            heads += [f"{kind} {m} [{unit}]" for m in modes]
    lines = ["  ".join(f"{h:>18}" for h in heads)]
    for d in result.grid.directions:
        cells = [f"{d:>8g}°"]
        for kind in ("short", "sustained"):
            if any(result.largest[kind][m] for m in modes):
                cells += [f"{result.largest[kind][m].get(d, float('nan')):g}" for m in modes]
        lines.append("  ".join(f"{c:>18}" for c in cells))
    return "\n".join(lines)
