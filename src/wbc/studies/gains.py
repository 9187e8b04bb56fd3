"""Gain studies: an objective of the standing robot over a grid of ZMP-regulator gains.

A parameter is ``NAME=LO:HI:COUNT`` (COUNT values from LO to HI, evenly), or for a gain given
per axis ``NAME=LOX,LOY:HIX,HIY:COUNT`` (both axes interpolated together); several parameters
make a Cartesian grid. Objectives (lower is better for the first two):

- ``recovery`` [s]: the ZMP recovery time after a 1 N·s push (10 N for 0.1 s), the worst over
  the push ``directions``; blank if a push was not survived.
- ``zmp_rms`` [m]: the RMS ZMP error over a push-free stand of ``stand_s`` seconds.
- ``sustained`` [N]: the largest sustained push (1.5 s) survived, by a bisection of
  ``bisection_steps`` runs over [0, ``max_force``], the worst over the directions.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wbc.studies.study import Study, StudyError, StudyResult, run_study
from wbc.studies.trials import Trial, push_scenario, scenario_row, stand_command

__all__ = ["OBJECTIVES", "GainParam", "GainStudy", "parse_param", "run_gain_trial", "run_gains"]

#: objective → (unit, lower is better)
OBJECTIVES: dict[str, tuple[str, bool]] = {"recovery": ("s", True), "sustained": ("N", False),
                                           "zmp_rms": ("m", True)}


@dataclass(frozen=True)
class GainParam:
    """A swept gain: its name and its values (floats, or (x, y) pairs)."""

    name: str
    values: tuple[float | tuple[float, float], ...]

    @property
    def columns(self) -> tuple[str, ...]:
        return (f"{self.name}_x", f"{self.name}_y") if isinstance(self.values[0], tuple) else (self.name,)


def _numbers(text: str, what: str) -> tuple[float, ...]:
    try:
        out = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise StudyError(f"gain parameter {what}: {text!r} is not a number or a pair x,y") from None
    if len(out) not in (1, 2) or not all(math.isfinite(x) for x in out):
        raise StudyError(f"gain parameter {what}: {text!r} must be a finite number or a pair x,y")
    return out


def parse_param(text: str) -> GainParam:
    """``"kv=0.1:0.6:6"`` → kv at 0.1, 0.2, … 0.6; ``"kv=0.2,0.1:0.6,0.3:3"`` → pairs."""
    name, sep, spec = text.partition("=")
    parts = spec.split(":")
    if not sep or not name.strip() or len(parts) != 3:
        raise StudyError(f"gain parameter {text!r} must be NAME=LO:HI:COUNT, e.g. kv=0.1:0.6:6")
    lo, hi = _numbers(parts[0], text), _numbers(parts[1], text)
    if len(lo) != len(hi):
        raise StudyError(f"gain parameter {text!r}: LO and HI must both be numbers or both pairs")
    try:
        count = int(parts[2])
    except ValueError:
        raise StudyError(f"gain parameter {text!r}: COUNT must be a whole number") from None
    if not 1 <= count <= 1000:
        raise StudyError(f"gain parameter {text!r}: COUNT must be in 1..1000")
    grid = np.linspace(np.array(lo), np.array(hi), count)
    vals = [float(f"{v[0]:.12g}") if len(lo) == 1 else tuple(float(f"{x:.12g}") for x in v) for v in grid]
    return GainParam(name.strip(), tuple(vals))


@dataclass(frozen=True)
class GainStudy:
    """The grid of ``params`` (`GainParam`) for regulator ``zmp``, judged by ``objective``."""

    params: tuple[GainParam, ...]
    objective: str = "recovery"
    zmp: str = "damping"
    directions: tuple[float, ...] = (0.0, 90.0)
    plant: str = "default"
    stand_s: float = 3.0
    max_force: float = 40.0
    bisection_steps: int = 5
    push_at: float = 1.0
    after: float = 2.0

    def points(self) -> list[dict[str, Any]]:
        """Every gain combination of the grid, as ``make_regulator`` keyword arguments."""
        import itertools

        return [{p.name: v for p, v in zip(self.params, combo, strict=True)}
                for combo in itertools.product(*(p.values for p in self.params))]

    def validate(self) -> GainStudy:
        """Check the objective, the mode and every gain combination (by building its regulator)."""
        from wbc.controller.zmp_regulation import REGULATORS, make_regulator
        from wbc.exceptions import WbcError

        if self.objective not in OBJECTIVES:
            raise StudyError(f"unknown objective {self.objective!r}; choose one of {', '.join(OBJECTIVES)}")
        if self.zmp not in REGULATORS or self.zmp == "off":
            raise StudyError(f"a gain study needs a ZMP regulator with gains: {', '.join(REGULATORS[1:])}, "
                             f"got {self.zmp!r}")
        if not self.params:
            raise StudyError("a gain study needs at least one --param NAME=LO:HI:COUNT")
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise StudyError(f"a gain is swept twice: {', '.join(names)}")
        if isinstance(self.bisection_steps, bool) or not isinstance(self.bisection_steps, int) or not (
                1 <= self.bisection_steps <= 20):
            raise StudyError(f"bisection steps must be in 1..20, got {self.bisection_steps!r}")
        if not self.directions or not all(math.isfinite(d) for d in self.directions):
            raise StudyError("a gain study needs finite push directions")
        for point in self.points():
            try:
                make_regulator(self.zmp, **point)
            except WbcError as exc:
                raise StudyError(" ".join(str(exc).split())) from None
            except TypeError as exc:
                raise StudyError(f"bad gain for the {self.zmp!r} regulator: {exc}") from None
        return self

    def trials(self) -> list[Trial]:
        """One trial per gain combination (× direction, for the push objectives)."""
        out = []
        dirs = (0.0,) if self.objective == "zmp_rms" else self.directions
        for k, point in enumerate(self.points()):
            gains = {n: (list(v) if isinstance(v, tuple) else v) for n, v in point.items()}
            for d in dirs:
                p: dict[str, Any] = {"objective": self.objective, "point": k, "zmp": self.zmp,
                                     "plant": self.plant, "seed": 0, "zmp_gains": gains}
                if self.objective == "zmp_rms":
                    p["duration"] = self.stand_s
                elif self.objective == "recovery":
                    p.update(duration=self.push_at + 0.1 + self.after, push_force=10.0,
                             push_direction=d, push_at=self.push_at, push_duration=0.1)
                else:
                    p.update(duration=self.push_at + 1.5 + 1.0, push_direction=d,
                             push_at=self.push_at, push_duration=1.5, max_force=self.max_force,
                             steps=self.bisection_steps)
                out.append(Trial(len(out), p))
        return out

    def schema(self) -> dict[str, str]:
        cols = {"trial": "int", "trial_id": "str", "point": "int"}
        for p in self.params:
            cols.update(dict.fromkeys(p.columns, "float"))
        cols.update(direction="float", objective="float", survived="bool", runs="int",
                    recovery_time_s="float", zmp_err_rms_m="float", peak_zmp_err_m="float",
                    command="str")
        return cols


def _run(p: dict[str, Any]) -> dict[str, Any]:
    from wbc.scenarios.runner import run_scenario

    return scenario_row(run_scenario(push_scenario(p), None, progress=False, figures=False))


def run_gain_trial(trial: Trial) -> dict[str, Any]:
    """One gain combination (one push direction): the objective and the run's outcome."""
    p = dict(trial.params)
    row: dict[str, Any] = {"point": p["point"], "direction": float(p.get("push_direction", 0.0))}
    for name, v in p["zmp_gains"].items():
        if isinstance(v, list):
            row[f"{name}_x"], row[f"{name}_y"] = float(v[0]), float(v[1])
        else:
            row[name] = float(v)
    if p["objective"] == "sustained":
        lo, hi = 0.0, float(p["max_force"])
        runs, best = 0, None
        for _ in range(int(p["steps"])):
            mid = 0.5 * (lo + hi)
            out = _run({**p, "push_force": mid})
            runs += 1
            if out["survived"]:
                lo, best = mid, out
            else:
                hi = mid
        final = best or out
        row.update(objective=lo, survived=best is not None, runs=runs,
                   command=stand_command({**p, "push_force": lo if best else hi}))
    else:
        final = _run(p)
        value = final["recovery_time_s"] if p["objective"] == "recovery" else final["zmp_err_rms_m"]
        row.update(objective=value if final["survived"] else None, survived=final["survived"], runs=1,
                   command=stand_command(p))
    row.update(recovery_time_s=final["recovery_time_s"], zmp_err_rms_m=final["zmp_err_rms_m"],
               peak_zmp_err_m=final["peak_zmp_err_m"])
    return row


def aggregate(rows: Sequence[dict[str, Any]], study: GainStudy) -> list[dict[str, Any]]:
    """Per gain combination: the worst objective over its directions (None if a push failed)."""
    _, lower_better = OBJECTIVES[study.objective]
    cols = [c for p in study.params for c in p.columns]
    points: dict[int, dict[str, Any]] = {}
    for r in rows:
        pt = points.setdefault(r["point"], {"point": r["point"], **{c: r[c] for c in cols},
                                            "values": []})
        pt["values"].append(r["objective"])
    out = []
    for pt in sorted(points.values(), key=lambda p: p["point"]):
        vals = pt.pop("values")
        if study.objective == "sustained":
            pt["objective"] = min(vals)
        elif any(v is None for v in vals):
            pt["objective"] = None
        else:
            pt["objective"] = max(vals) if lower_better else min(vals)
        out.append(pt)
    return out


def best_point(points: Sequence[dict[str, Any]], objective: str) -> dict[str, Any] | None:
    """The gain combination with the best objective (None if every one failed)."""
    _, lower_better = OBJECTIVES[objective]
    valid = [p for p in points if p["objective"] is not None]
    if not valid:
        return None
    return (min if lower_better else max)(valid, key=lambda p: p["objective"])


def run_gains(
    study: GainStudy, out: Path, engine: Any = None, *, progress: bool = True
) -> tuple[StudyResult, list[dict[str, Any]], dict[str, Any] | None]:
    """Run ``study`` into ``out``: ``gains.csv``/``.parquet`` (one row per run),
    ``gains.json`` (per gain combination, and the best), ``gains.png``."""
    from wbc.studies.plots import save_gain_figure

    study.validate()
    settings = asdict(study)
    s = Study("gains", "gains", study.trials(), run_gain_trial, study.schema(),
              json.loads(json.dumps(settings)))
    result = run_study(s, out, engine, progress=progress)
    points = aggregate(result.rows, study)
    best = best_point(points, study.objective)
    unit, lower_better = OBJECTIVES[study.objective]
    (out / "gains.json").write_text(json.dumps({
        "objective": study.objective, "unit": unit, "lower_is_better": lower_better,
        "zmp": study.zmp, "points": points, "best": best, "engine": result.engine,
        "workers": result.workers, "wall_s": result.wall_s, "settings": settings,
    }, indent=2) + "\n")
    names = [p.columns[0] for p in study.params]
    save_gain_figure(points, names, study.objective, unit, out / "gains.png")
    return result, points, best
