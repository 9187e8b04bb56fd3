"""The reach map as a study: a grid of hand targets in front of the robot (stance frame),
each run with the whole-body stack and with the arm-only one (`wbc run reach`); a target is
reached when the run survived and met the issue's criteria of a reach (`reached`): final hand
error ≤ `REACHED_ERROR`, feet error ≤ `REACHED_FEET`, the CoM's ground projection within
`REACHED_COM` all along, the ZMP at least `REACHED_MARGIN` inside the support."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wbc.studies.engines import LocalEngine
from wbc.studies.study import Study, StudyError, run_study
from wbc.studies.trials import Trial

__all__ = ["REACHED_COM", "REACHED_ERROR", "REACHED_FEET", "REACHED_MARGIN", "REACH_GRIDS",
           "REACH_SCHEMA", "ReachGrid", "reached", "run_reach_trial", "sweep_reach"]

REACHED_ERROR = 0.005
"""[m] largest final hand error of a reached target."""
REACHED_FEET = 0.001
"""[m] largest feet (relative pose) position error of a reach, over the run."""
REACHED_COM = 0.003
"""[m] largest error of the CoM's ground projection of a reach, over the run."""
REACHED_MARGIN = 0.015
"""[m] smallest distance of the ZMP to the support polygon's edge of a reach, over the run."""


def reached(summary: dict[str, Any]) -> bool:
    """Whether a reach run's ``summary`` meets every criterion above (and the robot stood)."""
    values = [summary.get(k) for k in ("hand_err_final_m", "feet_pos_err_max_m",
                                       "com_xy_err_max_m", "zmp_margin_min_m")]
    if not summary["survived"] or any(v is None for v in values):
        return False
    hand, feet, com, margin = values
    return (hand <= REACHED_ERROR and feet <= REACHED_FEET and com <= REACHED_COM
            and margin >= REACHED_MARGIN)

REACH_SCHEMA: dict[str, str] = {
    "trial": "int", "trial_id": "str", "x_m": "float", "y_m": "float", "z_m": "float",
    "stack": "str", "hand": "str", "reached": "bool", "survived": "bool", "fell": "bool",
    "oscillating": "bool",
    "hand_err_final_m": "float", "com_xy_err_max_m": "float", "feet_pos_err_max_m": "float",
    "zmp_margin_min_m": "float",
}


@dataclass(frozen=True)
class ReachGrid:
    """Targets ``x × y × z`` [m] (stance frame) for ``hand``, each with both stacks; runs of
    ``duration`` [s] with an ``approach`` [s]."""

    x: tuple[float, ...]
    y: tuple[float, ...]
    z: tuple[float, ...]
    hand: str = "left"
    duration: float = 3.5
    approach: float = 1.5

    def cases(self) -> list[dict[str, Any]]:
        return [{"x": x, "y": y, "z": z, "stack": s, "hand": self.hand,
                 "duration": self.duration, "approach": self.approach}
                for x in self.x for y in self.y for z in self.z
                for s in ("whole-body", "arm-only")]


REACH_GRIDS = {
    "coarse": ReachGrid((0.05, 0.15, 0.25, 0.35), (-0.2, -0.1, 0.0, 0.1, 0.2),
                        (0.05, 0.2, 0.35, 0.5)),
    "tiny": ReachGrid((0.2, 0.3), (0.1,), (0.25, 0.4), duration=2.5, approach=1.0),
}


def run_reach_trial(trial: Trial) -> dict[str, Any]:
    """Simulate one target with one stack."""
    from wbc.scenarios.runner import run_scenario
    from wbc.scenarios.scenario import Scenario

    p = trial.params
    sc = Scenario("reach", duration=float(p["duration"]), log_rate=50.0, params={
        "hand": p["hand"], "target": (p["x"], p["y"], p["z"]), "approach": p["approach"],
        "stack": p["stack"]})
    s = run_scenario(sc, None, progress=False, figures=False)
    err = s.get("hand_err_final_m")
    return {"x_m": p["x"], "y_m": p["y"], "z_m": p["z"], "stack": p["stack"], "hand": p["hand"],
            "reached": reached(s),
            "survived": bool(s["survived"]), "fell": bool(s["fell"]),
            "oscillating": bool(s.get("oscillating", False)), "hand_err_final_m": err,
            "com_xy_err_max_m": s.get("com_xy_err_max_m"),
            "feet_pos_err_max_m": s.get("feet_pos_err_max_m"),
            "zmp_margin_min_m": s.get("zmp_margin_min_m")}


def sweep_reach(grid: ReachGrid | str = "coarse", out: Path | None = None, *, engine: Any = None,
                jobs: int | None = None, progress: bool = True) -> dict[str, Any]:
    """Run the reach map; with ``out``: ``reach.csv``/``.parquet``, ``reach_map.png``,
    ``reach.json``. Returns the rows and the reached counts per stack."""
    if isinstance(grid, str):
        if grid not in REACH_GRIDS:
            raise StudyError(f"unknown reach grid {grid!r}; choose one of {', '.join(REACH_GRIDS)}")
        grid = REACH_GRIDS[grid]
    cases = [{k: float(v) if isinstance(v, (int, float, np.floating)) else v
              for k, v in c.items()} for c in grid.cases()]
    trials = [Trial(i, c) for i, c in enumerate(cases)]
    study = Study("reach", "reach", trials, run_reach_trial, REACH_SCHEMA, {"grid": asdict(grid)})
    engine = LocalEngine(jobs) if engine is None else engine
    done = run_study(study, out, engine, progress=progress)
    counts = {s: sum(1 for r in done.rows if r["stack"] == s and r["reached"])
              for s in ("whole-body", "arm-only")}
    info = {"grid": asdict(grid), "targets": len(trials) // 2, "reached": counts,
            "ratio": counts["whole-body"] / counts["arm-only"] if counts["arm-only"] else None,
            "wall_s": done.wall_s, "engine": done.engine, "jobs": done.workers}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        _figure(done.rows, out / "reach_map.png")
        (out / "reach.json").write_text(json.dumps(info, indent=2) + "\n")
    return {"rows": done.rows, **info}


def _figure(rows: list[dict[str, Any]], path: Path) -> None:
    """Per stack, at each target (x, z): how many of the y values were reached (k/n)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xs = sorted({float(r["x_m"]) for r in rows})
    zs = sorted({float(r["z_m"]) for r in rows})
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), sharey=True)
    for ax, stack in zip(axes, ("arm-only", "whole-body"), strict=True):
        sel = [r for r in rows if r["stack"] == stack]
        count = np.zeros((len(zs), len(xs)))
        total = np.zeros((len(zs), len(xs)))
        for r in sel:
            i, j = zs.index(float(r["z_m"])), xs.index(float(r["x_m"]))
            total[i, j] += 1
            count[i, j] += bool(r["reached"])
        ax.imshow(count / np.maximum(total, 1), origin="lower", cmap="Greens", vmin=0, vmax=1,
                  aspect="auto")
        for i in range(len(zs)):
            for j in range(len(xs)):
                ax.text(j, i, f"{count[i, j]:.0f}/{total[i, j]:.0f}", ha="center", va="center")
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(zs)), [f"{z:g}" for z in zs])
        ax.set_title(f"{stack}: {int(count.sum())}/{len(sel)} targets reached")
        ax.set_xlabel("target x [m] (stance frame)")
    axes[0].set_ylabel("target z [m]  (cells: reached of the y values)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
