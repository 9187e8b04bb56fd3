"""Our control tick beside pink's and mink's on the same HOAP-3 problem, in the same run.

    pip install -e '.[bench]'          # pin-pink, mink, qpsolvers[daqp]
    python benchmarks/compare.py [--ticks 2000] [--runs 3] [--json]

The problem, as close as the three libraries allow, on the one model file
(``src/wbc/model/assets/hoap3/hoap3.xml``: pink gets the Pinocchio model wbc builds from it,
mink loads the MJCF itself), from the ``stance`` posture, on a kinematic loop (each tick's
output is the next tick's configuration), dt = 1 ms:

- the right sole relative to the left sole held where it starts (6-D);
- the CoM following a moving target: 2 cm lateral sway and a 3 cm squat
  (``z0 − A + A cos ωt``, A = 3 cm), both at 0.5 Hz, so 2000 ticks are one full cycle;
- a posture task (pink, mink: the stance, light cost; ours: the paper's joint-limit task,
  which pulls toward mid-range in the null space left);
- joint limits on (pink, mink: ``ConfigurationLimit`` constraints of the QP, daqp; ours: the
  command clamped to range and speed).

pink and mink solve one weighted QP per tick (their floating base is free, so the left sole is
held by a stiff frame task); ours is the paper's strict priority (feet ≻ CoM ≻ joint limits)
solved by Siciliano's recursion, and *also* estimates the ZMP from the eight sole sensors and
runs the damping regulator each tick (foot forces are passed in): ours does more per tick.
What is timed per tick: pink ``Configuration.update`` + ``solve_ik`` + integration; mink
``solve_ik`` + ``integrate_inplace`` (which runs MuJoCo's kinematics); ours
``WholeBodyController.step``. Runs are interleaved (ours, pink, mink, ours, ...) so that the
load of this shared machine hits all three alike; the ratio ours/theirs is of the same run.
Tracking errors are printed too, to show each solved the problem.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

try:
    import mink
    import mujoco
    import pink
    import pinocchio as pin
    import qpsolvers
    from pink.limits import ConfigurationLimit
    from pink.tasks import ComTask, FrameTask, PostureTask, RelativeFrameTask
except ImportError as exc:  # pragma: no cover - needs the optional extra
    sys.exit(f"benchmarks/compare.py needs the bench extra: pip install -e '.[bench]' ({exc})")

from wbc.bench import machine
from wbc.controller import paper_stack
from wbc.model import load_robot

DT = 0.001
SWAY = 0.02  # [m] lateral amplitude
SQUAT = 0.03  # [m] A of z0 − A + A cos ωt
FREQ = 0.5  # [Hz] of both
WARMUP = 200
SOLVER = "daqp"


def com_target(c0: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The moving CoM target (position [m], velocity [m/s]) from its start c0."""
    w = 2.0 * math.pi * FREQ
    pos = c0 + np.array([0.0, SWAY * math.sin(w * t), -SQUAT + SQUAT * math.cos(w * t)])
    vel = np.array([0.0, SWAY * w * math.cos(w * t), -SQUAT * w * math.sin(w * t)])
    return pos, vel


class Ours:
    """The paper's three-task stack, without ZMP regulation: the same problem as theirs."""

    name = "ours"
    zmp = "off"

    def __init__(self, robot) -> None:
        self.robot = robot
        self.ctrl = paper_stack(robot, zmp=self.zmp)
        self.q = robot.posture()
        self.ctrl.reset(self.q)
        com = self.ctrl.task("com")
        c0 = com.desired.copy()
        com.reference = lambda t: com_target(c0, t)
        self.c0 = c0
        mg = robot.total_mass * 9.81
        self.forces = None
        if self.zmp != "off":
            self.forces = {s: np.full(len(robot.feet[s].sensor_xy), mg / 8) for s in ("left", "right")}
        self.k = 0

    def tick(self) -> None:
        q_ref = self.ctrl.step(self.k * DT, self.q, self.forces)
        self.q[:] = q_ref
        self.k += 1

    def errors(self) -> tuple[float, float]:
        com = self.ctrl.kin.com()
        return (float(np.linalg.norm(com - com_target(self.c0, (self.k - 1) * DT)[0])),
                float(np.linalg.norm(self.ctrl.task("feet").error[:3])))


class OursZmp(Ours):
    """The tick ``wbc bench`` times: also the ZMP from the 8 sole sensors and the damping
    regulator (which damps the commanded CoM velocity too: larger CoM error here)."""

    name = "ours+ZMP"
    zmp = "damping"


class Pink:
    """pink (Pinocchio), one weighted QP per tick solved by daqp."""

    name = "pink"

    def __init__(self, robot) -> None:
        model = robot.model
        self.model = model
        q = pin.neutral(model)
        q[7:] = robot.posture()
        self.config = pink.Configuration(model, model.createData(), q)
        self.left = FrameTask("l_sole", position_cost=10.0, orientation_cost=10.0)
        self.feet = RelativeFrameTask("r_sole", "l_sole", position_cost=1.0, orientation_cost=1.0)
        self.com = ComTask(cost=1.0)
        self.posture = PostureTask(cost=1e-2)
        for task in (self.left, self.feet, self.com, self.posture):
            task.set_target_from_configuration(self.config)
        self.c0 = pin.centerOfMass(model, self.config.data, q).copy()
        self.tasks = [self.left, self.feet, self.com, self.posture]
        self.limits = [ConfigurationLimit(model)]
        self.q = q
        self.k = 0
        self.p_rel0 = self.config.get_transform("r_sole", "l_sole").translation.copy()

    def tick(self) -> None:
        self.config.update(self.q)
        self.com.set_target(com_target(self.c0, self.k * DT)[0])
        v = pink.solve_ik(self.config, self.tasks, DT, solver=SOLVER, limits=self.limits)
        self.q = pin.integrate(self.model, self.q, v * DT)
        self.k += 1

    def errors(self) -> tuple[float, float]:
        self.config.update(self.q)
        com = pin.centerOfMass(self.model, self.config.data, self.q)
        feet = self.config.get_transform("r_sole", "l_sole").translation - self.p_rel0
        return (float(np.linalg.norm(com - com_target(self.c0, (self.k - 1) * DT)[0])),
                float(np.linalg.norm(feet)))


class Mink:
    """mink (MuJoCo), one weighted QP per tick solved by daqp."""

    name = "mink"

    def __init__(self, robot) -> None:
        model = mujoco.MjModel.from_xml_path(str(robot.model_path))
        self.model = model
        self.config = mink.Configuration(model)
        self.config.update_from_keyframe("stance")
        self.left = mink.FrameTask("l_sole", "site", position_cost=10.0, orientation_cost=10.0)
        self.feet = mink.RelativeFrameTask("r_sole", "site", "l_sole", "site",
                                           position_cost=1.0, orientation_cost=1.0)
        self.com = mink.ComTask(cost=1.0)
        self.posture = mink.PostureTask(model, cost=1e-2)
        for task in (self.left, self.feet, self.com, self.posture):
            task.set_target_from_configuration(self.config)
        self.c0 = self.config.data.subtree_com[1].copy()
        self.tasks = [self.left, self.feet, self.com, self.posture]
        self.limits = [mink.ConfigurationLimit(model)]
        self.k = 0
        self.p_rel0 = self._rel()

    def _rel(self) -> np.ndarray:
        return self.config.get_transform("r_sole", "site", "l_sole", "site").translation().copy()

    def tick(self) -> None:
        self.com.set_target(com_target(self.c0, self.k * DT)[0])
        v = mink.solve_ik(self.config, self.tasks, DT, solver=SOLVER, limits=self.limits)
        self.config.integrate_inplace(v, DT)
        self.k += 1

    def errors(self) -> tuple[float, float]:
        com = self.config.data.subtree_com[1]
        return (float(np.linalg.norm(com - com_target(self.c0, (self.k - 1) * DT)[0])),
                float(np.linalg.norm(self._rel() - self.p_rel0)))


def run_once(solver, ticks: int) -> dict[str, Any]:
    """Warm up, then time ``ticks`` ticks; per-tick [us] and the tracking errors."""
    for _ in range(WARMUP):
        solver.tick()
    now = time.perf_counter_ns
    us = np.empty(ticks)
    com_err = np.empty(ticks)
    feet_err = 0.0
    for i in range(ticks):
        t0 = now()
        solver.tick()
        us[i] = (now() - t0) * 1e-3
        if i % 50 == 0:  # outside the timed part
            c, f = solver.errors()
            com_err[i // 50] = c
            feet_err = max(feet_err, f)
    n = (ticks + 49) // 50
    return {"us": us, "com_err_rms": float(np.sqrt(np.mean(com_err[:n] ** 2))),
            "feet_err_max": feet_err}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ticks", type=int, default=2000, help="timed ticks per run")
    parser.add_argument("--runs", type=int, default=3, help="runs of each library")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    robot = load_robot("hoap3")
    classes = [Ours, OursZmp, Pink, Mink]
    per: dict[str, list[dict[str, Any]]] = {c.name: [] for c in classes}
    for run in range(args.runs):
        for cls in classes:
            if not args.json:
                print(f"  ... run {run + 1}/{args.runs}: {cls.name}", file=sys.stderr, flush=True)
            per[cls.name].append(run_once(cls(robot), args.ticks))
    summary: dict[str, Any] = {}
    for name, runs in per.items():
        us = np.concatenate([r["us"] for r in runs])
        summary[name] = {
            "tick_us_median": float(np.median(us)),
            "tick_us_p99": float(np.percentile(us, 99)),
            "tick_us_max": float(us.max()),
            "run_medians_us": [float(np.median(r["us"])) for r in runs],
            "com_err_rms_m": float(np.mean([r["com_err_rms"] for r in runs])),
            "feet_pos_err_max_m": float(max(r["feet_err_max"] for r in runs)),
        }
    ours, ours_zmp = summary[Ours.name], summary[OursZmp.name]
    for name in (Pink.name, Mink.name):
        s = summary[name]
        s["ratio_ours_over_theirs_median"] = ours["tick_us_median"] / s["tick_us_median"]
        s["ratio_ours_over_theirs_p99"] = ours["tick_us_p99"] / s["tick_us_p99"]
        s["ratio_ours_zmp_over_theirs_median"] = ours_zmp["tick_us_median"] / s["tick_us_median"]
        s["ratio_ours_zmp_over_theirs_p99"] = ours_zmp["tick_us_p99"] / s["tick_us_p99"]
    result = {
        "problem": "HOAP-3 (hoap3.xml), stance, kinematic loop, dt 1 ms: right sole rel. left, "
                   "CoM target 2 cm sway + 3 cm squat at 0.5 Hz, posture, joint limits, daqp",
        "ticks_per_run": args.ticks, "runs": args.runs, "warmup": WARMUP,
        "versions": {"pin-pink": _version("pin-pink"), "mink": _version("mink"),
                     "qpsolvers": qpsolvers.__version__, "daqp": _version("daqp")},
        "machine": machine(),
        "results": summary,
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    m = result["machine"]
    print(f"{result['problem']}\n{args.runs} runs x {args.ticks} ticks after {WARMUP} warm-up, "
          f"interleaved; {m['cpu']}, {m['cores']} cores, load {m.get('load_average_1min', 0):.2f}")
    print("versions: " + ", ".join(f"{k} {v}" for k, v in result["versions"].items())
          + f", pinocchio {m['pinocchio']}, mujoco {m['mujoco']}, numba {m['numba']}")
    print(f"\n{'tick [us]':<10}{'median':>8}{'p99':>8}{'max':>8}  {'run medians':<20}"
          f"{'ours/theirs (median, p99)':>27}{'ours+ZMP/theirs':>17}{'CoM rms':>10}{'feet max':>10}")
    for name, s in summary.items():
        ratio = s.get("ratio_ours_over_theirs_median")
        rtxt = zt = ""
        if ratio is not None:
            rtxt = f"{ratio:.3f}, {s['ratio_ours_over_theirs_p99']:.3f}"
            zt = f"{s['ratio_ours_zmp_over_theirs_median']:.3f}"
        runs = " ".join(f"{v:.1f}" for v in s["run_medians_us"])
        print(f"{name:<10}{s['tick_us_median']:>8.1f}{s['tick_us_p99']:>8.1f}{s['tick_us_max']:>8.0f}"
              f"  {runs:<20}{rtxt:>27}{zt:>17}{1000 * s['com_err_rms_m']:>8.2f}mm"
              f"{1000 * s['feet_pos_err_max_m']:>8.3f}mm")
    print("\nours/theirs < 1: ours is faster (by 1/ratio). CoM rms: error to the moving target; "
          "feet max: drift of the right sole relative to the left.\nours+ZMP also estimates the "
          "ZMP and runs the damping regulator, which damps the commanded CoM velocity as well.")
    return 0


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "?"


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    sys.exit(main())
