"""``wbc bench``: what one control tick costs, and how fast the closed loop runs.

The tick timed is the HOAP-3 controller of the paper (``paper_stack(robot, zmp="damping")``:
feet relative pose ≻ CoM with the CoM-velocity-damping ZMP regulator ≻
joint-limit avoidance), fed the foot forces, on a *kinematic loop* (the command of one tick is
the measured posture of the next) following the squat reference (3 cm at 0.25 Hz) after a
warm-up. Each tick is timed as a whole (``perf_counter_ns`` around ``step``) and by stage
(``TickInfo.timings_ns``: kinematics, tasks — ZMP estimate, task errors and Jacobians —,
solve with the range check, limits; the paper stack's fused tick, `wbc.controller.fused`,
reports Pinocchio's pass as kinematics and everything after it as tasks).

The garbage collector stays on, as in ``wbc run``: a tick allocates about one object the
collector tracks, so a (cheap) generation-0 collection falls in about one tick of 700; timed
with the collector off (``gc.disable``) the median and p99 did not change.

The machine is noisy (2 shared cores), so absolute figures move from run to run; what is
stable is the ratio to the baselines measured *in the same run*, interleaved block by block
with ours so that load changes hit them alike:

- ``numpy``: the same controller on its plain NumPy path (``jit=False``: the reference
  solver ``wbc.solver.solve_recursive``, explicit n×n projectors).

Three stacks run interleaved with it (``stacks`` in the JSON): ``paper`` (the tick above),
``default`` (``default_stack(robot)``: pelvis, trunk and arms tasks, sag compensation) and
``hands`` (the default plus both hands' position tasks, ``FrameTask("l_hand_tip", "position")``
and ``FrameTask("r_hand_tip", "position")`` added with ``add_task``, above the arms' posture:
seven task levels and the identity).

The closed-loop real-time factor (simulated seconds per wall second) is measured on a lean
loop: read the simulated sensors, ``step`` the controller, command, step MuJoCo, with no
logging, figures or safety supervisor (``wbc run`` adds those; its summary reports its own
factor). The pink and mink comparison needs optional packages: ``benchmarks/compare.py``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from wbc import kernels
from wbc.controller import (
    STAGES,
    SquatReference,
    StackConfig,
    WholeBodyController,
    default_stack,
    paper_stack,
)
from wbc.model import load_robot
from wbc.model.robot import RobotModel
from wbc.tasks import FrameTask

__all__ = ["add_arguments", "run"]

_BLOCK = 500
"""Ticks per block; the variants run block after block, interleaved."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``wbc bench``."""
    parser.add_argument("--ticks", type=int, default=10_000,
                        help="timed ticks per variant, after the warm-up")
    parser.add_argument("--warmup", type=int, default=1_000,
                        help="untimed ticks first")
    parser.add_argument("--no-baseline", action="store_true",
                        help="time only our tick (no NumPy-path baseline)")
    parser.add_argument("--no-default-stack", action="store_true",
                        help="time only the paper's stack (not the default and hands stacks)")
    parser.add_argument("--sim-seconds", type=float, default=5.0,
                        help="simulated seconds of each closed-loop run (0: skip)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")


# ----- the tick ------------------------------------------------------------------------------


def _forces(robot: RobotModel, k: int) -> dict[str, np.ndarray]:
    """Plausible foot forces for tick k: the weight shared by the 8 sensors, a slow ripple."""
    mg = robot.total_mass * 9.81
    t = k * 0.001
    out = {}
    for s, side in enumerate(("left", "right")):
        n = len(robot.feet[side].sensor_xy)
        phase = np.arange(n) + 4 * s
        out[side] = mg / (2 * n) * (1.0 + 0.05 * np.sin(2 * np.pi * 0.5 * t + phase))
    return out


STACKS = ("paper", "default", "hands")
"""The stacks ``wbc bench`` times side by side (see the module docstring)."""


def make_controller(robot: RobotModel, stack: str = "paper", variant: str = "ours"
                    ) -> WholeBodyController:
    """The controller timed: ``stack`` one of ``STACKS``; ``variant`` "ours" or "numpy"
    (built with ``jit=False``: the NumPy reference path everywhere)."""

    build = paper_stack if stack == "paper" else default_stack
    ctrl = build(robot, zmp="damping", jit=None if variant == "ours" else False)
    if stack == "hands":
        ctrl.add_task(FrameTask("l_hand_tip", "position"))
        ctrl.add_task(FrameTask("r_hand_tip", "position"))
    return ctrl


@dataclass
class _Loop:
    """One controller on its own kinematic loop, advanced block by block."""

    name: str
    ctrl: WholeBodyController
    robot: RobotModel
    numpy_path: bool
    capacity: int = 0
    k: int = 0
    recorded: int = 0
    q: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tick_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    stage_ns: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), dtype=np.int64))

    def start(self) -> None:
        # preallocated records: nothing the garbage collector tracks survives a tick
        self.tick_ns = np.zeros(self.capacity, dtype=np.int64)
        self.stage_ns = np.zeros((self.capacity, len(STAGES)), dtype=np.int64)
        self.q = self.robot.posture()
        self.ctrl.reset(self.q)
        com = self.ctrl.task("com")
        com.reference = SquatReference(com.desired, 0.03, 0.25)

    def advance(self, ticks: int, record: bool) -> None:
        ctrl, robot = self.ctrl, self.robot
        forces = [_forces(robot, self.k + i) for i in range(ticks)]
        now = time.perf_counter_ns
        timings = ctrl.info.timings_ns
        q = self.q
        tick_ns, stage_ns = self.tick_ns, self.stage_ns
        j = self.recorded
        for i in range(ticks):
            t = (self.k + i) * 0.001
            t0 = now()
            q_ref = ctrl.step(t, q, forces[i])
            t1 = now()
            q[:] = q_ref
            if record:
                tick_ns[j] = t1 - t0
                row = stage_ns[j]
                for i_stage, stage in enumerate(STAGES):
                    row[i_stage] = timings[stage]
                j += 1
        self.k += ticks
        self.recorded = j


def _stats(ns: np.ndarray) -> dict[str, float]:
    us = np.asarray(ns, dtype=float) * 1e-3
    return {
        "median": float(np.median(us)),
        "p99": float(np.percentile(us, 99)),
        "max": float(us.max()),
        "mean": float(us.mean()),
    }


def time_ticks(
    robot: RobotModel, ticks: int, warmup: int, variants: list[tuple[str, str, str]],
    progress: Callable[[str], None] | None = None,
) -> dict[str, dict[str, Any]]:
    """Time ``variants`` (name, stack, variant) interleaved; per name the tick and stage stats."""
    loops = []
    for name, stack, variant in variants:
        loop = _Loop(name, make_controller(robot, stack, variant), robot, variant != "ours",
                     capacity=ticks)
        loop.start()
        loops.append(loop)
    for loop in loops:
        loop.advance(warmup, record=False)
    done = 0
    while done < ticks:
        block = min(_BLOCK, ticks - done)
        for loop in loops:
            loop.advance(block, record=True)
        done += block
        if progress is not None and (done == ticks or done % max(ticks // 4, 1) < block):
            progress(f"{done}/{ticks} ticks")
    out: dict[str, dict[str, Any]] = {}
    for loop in loops:
        stages = loop.stage_ns[: loop.recorded] * 1e-3
        out[loop.name] = {
            "tick_us": _stats(loop.tick_ns[: loop.recorded]),
            "stages_us_median": {s: float(np.median(stages[:, i])) for i, s in enumerate(STAGES)},
            "ticks": loop.recorded,
            "tasks": len(loop.ctrl.tasks),
        }
    return out


# ----- the closed loop -----------------------------------------------------------------------


def closed_loop(robot: RobotModel, kind: str, seconds: float, stack: str = "three"
                ) -> dict[str, float | bool]:
    """Real-time factor of a lean closed loop (controller + MuJoCo, no logging): the
    scenario ``kind``'s loop (`wbc.scenarios.loop.build_loop`) on the ideal plant, without
    the supervisor."""
    from wbc.scenarios import Scenario
    from wbc.scenarios.loop import build_loop

    options = asdict(StackConfig.paper()) if stack == "three" else {}
    scenario = Scenario(kind, duration=max(seconds, 1e-3), zmp="damping", robot=robot.name,
                        plant="ideal", controller=options)
    loop = build_loop(scenario, supervised=False, hold_command=False, robot=robot)
    sim, ctrl, t0 = loop.sim, loop.ctrl, loop.t_start
    ticks = round(seconds / sim.dt)
    now = time.perf_counter_ns
    ctrl_ns = 0
    fell = False
    wall0 = now()
    for k in range(ticks):
        state = sim.read()
        c0 = now()
        q_ref = ctrl.step(sim.time - t0, state.q, state.forces)
        ctrl_ns += now() - c0
        sim.command(q_ref)
        sim.step()
        if k % 100 == 0 and sim.fell():
            fell = True
            break
    wall = (now() - wall0) * 1e-9
    simulated = (k + 1) * sim.dt
    return {
        "real_time_factor": simulated / wall,
        "simulated_s": simulated,
        "wall_s": wall,
        "controller_share": ctrl_ns * 1e-9 / wall,
        "controller_us_mean": ctrl_ns * 1e-3 / (k + 1),
        "fell": fell,
    }


# ----- the command ---------------------------------------------------------------------------


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    import mujoco
    import pinocchio

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    info = {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": pinocchio.__version__,
        "mujoco": mujoco.__version__,
        "numba": None,
        "compiled_kernels": kernels.ENABLED,
    }
    if kernels.HAVE_NUMBA:
        import numba

        info["numba"] = numba.__version__
    try:
        info["load_average_1min"] = os.getloadavg()[0]
    except OSError:
        pass
    return info


def run(args: argparse.Namespace) -> int:
    """``wbc bench``: print the tick table (or ``--json``); 0 on success, 2 on bad options."""
    if args.ticks < 1 or args.warmup < 0 or not math.isfinite(args.sim_seconds) or \
            args.sim_seconds < 0:
        print("wbc bench: error: --ticks must be >= 1, --warmup and --sim-seconds >= 0",
              file=sys.stderr)
        return 2
    quiet = args.json

    def say(text: str) -> None:
        if not quiet:
            print(f"  ... {text}", file=sys.stderr, flush=True)

    robot = load_robot("hoap3")
    variants = [("ours", "paper", "ours")]
    if not args.no_baseline:
        variants.append(("numpy", "paper", "numpy"))
    if not args.no_default_stack:
        variants += [("default", "default", "ours"), ("hands", "hands", "ours")]
    say("compiling / loading the kernels and warming up")
    ticks = time_ticks(robot, args.ticks, args.warmup, variants, progress=say)
    ours = ticks["ours"]
    result: dict[str, Any] = {
        "robot": "hoap3",
        "stack": "feet > CoM + ZMP (damping) > joint limits (paper_stack)",
        "reference_motion": "squat 3 cm at 0.25 Hz, kinematic loop, foot forces passed in",
        "ticks": ours["ticks"],
        "warmup_ticks": args.warmup,
        "tick_us_median": ours["tick_us"]["median"],
        "tick_us_p99": ours["tick_us"]["p99"],
        "tick_us_max": ours["tick_us"]["max"],
        "tick_us_mean": ours["tick_us"]["mean"],
        "stages_us_median": ours["stages_us_median"],
    }
    for s, v in ours["stages_us_median"].items():
        result[f"{s}_us_median"] = v
    baselines = {}
    for name in ("numpy",):
        if name in ticks:
            b = ticks[name]
            baselines[name] = {
                "tick_us": b["tick_us"],
                "stages_us_median": b["stages_us_median"],
                "speedup_median": b["tick_us"]["median"] / ours["tick_us"]["median"],
                "speedup_p99": b["tick_us"]["p99"] / ours["tick_us"]["p99"],
            }
    result["baselines"] = baselines
    stacks = {}
    for name in STACKS:
        d = ticks.get("ours" if name == "paper" else name)
        if d is not None:
            stacks[name] = {
                "tasks": d["tasks"], "tick_us_median": d["tick_us"]["median"],
                "tick_us_p99": d["tick_us"]["p99"], "tick_us": d["tick_us"],
                "stages_us_median": d["stages_us_median"],
            }
    for name in ("default", "hands"):
        if name in stacks:
            base = stacks["paper" if name == "default" else "default"]
            stacks[name]["ratio_median"] = stacks[name]["tick_us_median"] / base["tick_us_median"]
    result["stacks"] = stacks
    result["stacks_note"] = ("ratio_median: default / paper, hands / default (targets 1.6, "
                             "1.3); interleaved in one run")
    loops: dict[str, Any] = {}
    if args.sim_seconds > 0:
        for stack in ("three", "default"):
            for kind in ("stand", "squat"):
                say(f"closed loop: {kind}, {stack} stack")
                loops[f"{kind}_{stack}"] = closed_loop(robot, kind, args.sim_seconds, stack)
    result["closed_loop"] = loops
    result["closed_loop_note"] = ("lean loop: simulated sensors -> step -> command -> MuJoCo "
                                  "step; no logging, figures or safety supervisor")
    result["machine"] = machine()
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(format_report(result))
    return 0


def format_report(r: dict[str, Any]) -> str:
    """The human-readable table of a ``run`` result."""
    m = r["machine"]
    lines = [
        f"wbc bench: HOAP-3, {r['stack']}",
        f"  {r['reference_motion']}; {r['ticks']} ticks per variant after {r['warmup_ticks']} "
        f"warm-up, variants interleaved in blocks of {_BLOCK}",
        f"  machine: {m['cpu']}, {m['cores']} cores, load {m.get('load_average_1min', 0):.2f}; "
        f"Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}, pinocchio "
        f"{m['pinocchio']}, mujoco {m['mujoco']}",
        "",
        f"  {'tick [us]':<44}{'median':>8}{'p99':>8}{'max':>9}{'mean':>8}{'ratio':>8}",
        f"  {'ours (compiled kernels)':<44}{r['tick_us_median']:>8.1f}{r['tick_us_p99']:>8.1f}"
        f"{r['tick_us_max']:>9.0f}{r['tick_us_mean']:>8.1f}{1.0:>8.2f}",
    ]
    names = {"numpy": "NumPy path (jit=False, solve_recursive)"}
    for key, b in r["baselines"].items():
        s = b["tick_us"]
        lines.append(f"  {names[key]:<44}{s['median']:>8.1f}{s['p99']:>8.1f}{s['max']:>9.0f}"
                     f"{s['mean']:>8.1f}{b['speedup_median']:>7.2f}x")
    st = r["stages_us_median"]
    lines += ["", "  stages of ours [us, median]: " + ", ".join(f"{k} {v:.1f}" for k, v in st.items())]
    for key, b in r["baselines"].items():
        lines.append(f"  stages of {key:<9} [us, median]: "
                     + ", ".join(f"{k} {v:.1f}" for k, v in b["stages_us_median"].items()))
    if len(r["stacks"]) > 1:
        lines += ["", "  stacks (interleaved; ratio: default / paper, hands / default):"]
        for key, d in r["stacks"].items():
            ratio = f", ratio {d['ratio_median']:.2f}" if "ratio_median" in d else ""
            lines.append(f"    {key:<8}{d['tasks']} tasks: median {d['tick_us_median']:.1f} us, "
                         f"p99 {d['tick_us_p99']:.1f} us{ratio}; stages "
                         + ", ".join(f"{k} {v:.1f}" for k, v in d["stages_us_median"].items()))
    if r["closed_loop"]:
        lines += ["", f"  closed loop ({r['closed_loop_note']}):"]
        for key, c in r["closed_loop"].items():
            kind, stack = key.split("_", 1)
            label = "three-task" if stack == "three" else "default stack"
            fell = ", FELL" if c["fell"] else ""
            lines.append(
                f"    {kind:<6}{label:<14}{c['real_time_factor']:>6.1f}x real time "
                f"({c['simulated_s']:.1f} s simulated in {c['wall_s']:.2f} s; controller "
                f"{c['controller_us_mean']:.0f} us/tick, {100 * c['controller_share']:.0f} % of "
                f"the wall time{fell})")
    lines += ["", "  pink / mink side by side: python benchmarks/compare.py (pip install -e '.[bench]')"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m wbc.bench``."""
    parser = argparse.ArgumentParser(prog="wbc bench", description=__doc__,
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
