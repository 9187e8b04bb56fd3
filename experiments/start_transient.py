"""The controller's first second after the robot settled: with and without the held command.

The simulation settles the robot under a fixed command (the stance), so the encoders read a
posture sagged below it by τ/k. ``reset(q)`` alone makes the first command ``q + Δq``: a drop
by the sag. ``reset(q, q_command=held)`` starts from the held command and fades the difference
out over 1 s. For both, and for the paper's literal stack (no sag compensation) and the
default one, this script reports the largest command step of the first ticks, the jump of the
first command from the held one, the peak deviation of the total sole force from the weight,
how far the CoM (ground truth) moves and the ZMP error, over the first 1.5 s.

    python experiments/start_transient.py     # ≈ 20 s
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
from _common import fmt, log, save, table

from wbc.controller import StackConfig
from wbc.scenarios import Scenario
from wbc.scenarios.loop import build_loop


def run(controller: dict, held: bool, seconds: float = 1.5) -> dict:
    # the closed loop of wbc run on the ideal plant, without the supervisor; the controller
    # starts from the held command or not
    loop = build_loop(Scenario("stand", duration=seconds, plant="ideal", controller=controller),
                      supervised=False, hold_command=held)
    robot, sim, ctrl = loop.robot, loop.sim, loop.ctrl
    command = sim.q_ref
    weight = robot.total_mass * 9.81
    com0 = sim.com_world()
    prev = command
    steps, forces, zmp, com = [], [], [], []
    first = None
    for k in range(round(seconds / sim.dt)):
        state = sim.read()
        q_ref = ctrl.step(k * sim.dt, state.q, state.forces).copy()
        if first is None:
            first = float(np.abs(q_ref - command).max())
        steps.append(float(np.abs(q_ref - prev).max()))
        prev = q_ref
        sim.command(q_ref)
        sim.step()
        total = sum(float(f.sum()) for f in state.forces.values())
        forces.append(total - weight)
        info = ctrl.info.zmp
        zmp.append(float(np.hypot(*info.error)) if info is not None and info.valid else np.nan)
        com.append(np.linalg.norm(sim.com_world() - com0))
    return {
        "controller": controller, "held_command": held,
        "first_command_jump_mrad": 1e3 * first,
        "max_command_step_mrad": 1e3 * max(steps),
        "force_transient_N": float(np.max(np.abs(forces))),
        "com_motion_mm": 1e3 * float(np.max(com)),
        "zmp_err_max_mm": 1e3 * float(np.nanmax(zmp)),
        "zmp_err_end_mm": 1e3 * float(zmp[-1]),
    }


def main() -> None:
    rows, results = [], []
    for label, controller in (("paper's literal stack", asdict(StackConfig.paper())), ("default stack", {})):
        for held in (False, True):
            r = run(controller, held)
            results.append(r)
            log(f"{label}, held command {held}: first jump {r['first_command_jump_mrad']:.2f} mrad")
            rows.append([label, "reset(q, q_command=held)" if held else "reset(q)",
                         fmt(r["first_command_jump_mrad"], 2), fmt(r["max_command_step_mrad"], 2),
                         fmt(r["force_transient_N"], 2), fmt(r["com_motion_mm"], 2),
                         fmt(r["zmp_err_max_mm"], 2), fmt(r["zmp_err_end_mm"], 2)])
    print(table(["stack", "start", "first command − held [mrad]", "largest step [mrad/tick]",
                 "|ΣW − mg| max [N]", "CoM moves [mm]", "ZMP error max [mm]",
                 "ZMP error at 1.5 s [mm]"], rows))
    log(f"wrote {save('start_transient', results)}")


if __name__ == "__main__":
    main()
