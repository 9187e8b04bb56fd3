"""Shared helpers of the experiment scripts: runs, push searches, tables.

Every run goes through the public API (``wbc.scenarios.run_scenario``) with the scenario's
metrics; nothing here is used by the library or by CI.
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from wbc.scenarios import Push, Scenario, run_scenario
from wbc.scenarios.log import read_csv

OUT = Path(__file__).resolve().parent.parent / "out" / "experiments"

#: push directions [deg] (0 = forward, 90 = to the robot's left)
DIRECTIONS = {"forward": 0.0, "backward": 180.0, "left": 90.0, "right": -90.0}
NOISE = {"force_noise": 0.3, "encoder_noise": 0.0005}
SHORT = 0.1  # [s] duration of a short push
PUSH_AT = 2.0  # [s]


def log(msg: str) -> None:
    """Progress on stderr, flushed."""
    print(msg, file=sys.stderr, flush=True)


def run(scenario: Scenario, checks: bool = True) -> dict[str, Any]:
    """One run, no progress bar, the summary. ``checks=False``: without the safety
    supervisor's plausibility checks (the raw readings go to the controller)."""
    return run_scenario(scenario, None, progress=False, checks=checks)


def run_logged(scenario: Scenario, checks: bool = True
               ) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """One run, the summary and the 200 Hz log as ``{column: array}``."""
    with tempfile.TemporaryDirectory() as tmp:
        summary = run_scenario(scenario, Path(tmp), progress=False, figures=False, checks=checks)
        return summary, read_csv(Path(tmp) / "log.csv")


def zmp_rms(log: dict[str, np.ndarray], t0: float, t1: float = math.inf) -> float:
    """RMS [m] of the weighted ZMP error between t0 and t1 [s] (valid samples)."""
    t = log["time"]
    e = np.hypot(log["zmp_err_x"], log["zmp_err_y"])
    m = (t >= t0) & (t < t1) & (log["zmp_valid"] > 0.5)
    return float(np.sqrt(np.mean(e[m] ** 2))) if m.any() else math.nan


def overshoot(log: dict[str, np.ndarray], t_end: float, axis: str = "x") -> float:
    """Largest ZMP error [m] of the opposite sign to the push's peak after ``t_end``: how far
    the ZMP swings past the centre on the way back (oscillation)."""
    t = log["time"]
    e = log[f"zmp_err_{axis}"]
    after = t >= t_end - 0.1
    peak = e[after][np.argmax(np.abs(e[after]))]
    later = e[t >= t_end]
    return float(max(0.0, np.max(-np.sign(peak) * later)))


def stand(zmp: str, force: float = 0.0, direction: float = 0.0, duration: float = SHORT,
          total: float = 5.0, **kw: Any) -> Scenario:
    """A standing scenario with a push at ``PUSH_AT``; ``total`` [s] simulated."""
    return Scenario("stand", duration=total, zmp=zmp,
                    push=Push(force, direction, PUSH_AT, duration), **kw)


def survives(scenario: Scenario, checks: bool = True) -> bool:
    """No fall and no safe state (a run the supervisor stopped early did not survive)."""
    return run(scenario, checks)["survived"]


def bisect(ok: Callable[[float], bool], lo: float, hi: float, tol: float,
           label: str = "") -> float:
    """Largest x in [lo, hi] with ok(x) (ok assumed monotone, ok(lo) true), to ``tol``."""
    if ok(hi):
        log(f"  {label}: survives the upper bound {hi:g}")
        return hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        good = ok(mid)
        log(f"  {label}: {mid:.3f} -> {'stands' if good else 'falls'}")
        lo, hi = (mid, hi) if good else (lo, mid)
    return lo


def largest_short_push(zmp: str, direction: float, hi: float = 8.0, tol: float = 0.05,
                       checks: bool = True, **kw: Any) -> float:
    """Largest 0.1 s push [N s] survived (bisection on the impulse)."""
    def ok(impulse: float) -> bool:
        return survives(stand(zmp, impulse / SHORT, direction, SHORT, total=PUSH_AT + 3.0, **kw),
                        checks)

    return bisect(ok, 0.0, hi, tol, f"{zmp} {direction:g} deg short push [N s]")


def largest_sustained_push(zmp: str, direction: float = 0.0, seconds: float = 1.5,
                           hi: float = 14.0, tol: float = 0.1, checks: bool = True,
                           **kw: Any) -> float:
    """Largest force [N] survived when sustained ``seconds`` (bisection)."""
    def ok(force: float) -> bool:
        return survives(stand(zmp, force, direction, seconds, total=PUSH_AT + seconds + 2.5,
                              **kw), checks)

    return bisect(ok, 0.0, hi, tol, f"{zmp} sustained {seconds:g} s [N]")


def fmt(x: Any, digits: int = 2, unit: str = "") -> str:
    """A table cell: numbers rounded, None as 'fell'/'-'."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        if math.isnan(x):
            return "—"
        return f"{x:.{digits}f}{unit}"
    return f"{x}{unit}"


def table(header: list[str], rows: list[list[Any]]) -> str:
    """A Markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def save(name: str, data: Any) -> Path:
    """JSON results into out/experiments/NAME.json."""
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"{name}.json"
    path.write_text(json.dumps(data, indent=2, default=str) + "\n")
    return path


class Timer:
    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    def __str__(self) -> str:
        return f"{time.perf_counter() - self.t0:.0f} s"


__all__ = [
    "DIRECTIONS",
    "NOISE",
    "OUT",
    "PUSH_AT",
    "SHORT",
    "Push",
    "Scenario",
    "Timer",
    "bisect",
    "fmt",
    "largest_short_push",
    "largest_sustained_push",
    "log",
    "overshoot",
    "replace",
    "run",
    "run_logged",
    "save",
    "stand",
    "survives",
    "table",
    "zmp_rms",
]
