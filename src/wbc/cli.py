"""The ``wbc`` command: model inspection, demos, experiments and benchmarks."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

import numpy as np

from wbc.exceptions import WbcError


class UserError(WbcError):
    """A mistake in what the user typed: printed as one line, exit code 2."""


def cmd_model(args: argparse.Namespace) -> int:
    """Print the joints with their limits, the mass, the CoM and the soles at the default pose."""
    from wbc.model import Kinematics, load_robot

    robot = load_robot(args.robot)
    print(f"robot {robot.name}: {robot.n} joints, model {robot.model_path.name}")
    print(f"{'#':>3} {'joint':<18} {'lower[deg]':>10} {'upper[deg]':>10} {'vmax[rad/s]':>11} "
          f"{'torque[Nm]':>10}")
    for i, name in enumerate(robot.joint_names):
        print(f"{i:>3} {name:<18} {np.degrees(robot.lower[i]):>10.1f} "
              f"{np.degrees(robot.upper[i]):>10.1f} {robot.velocity_limit[i]:>11.2f} "
              f"{robot.effort_limit[i]:>10.2f}")
    kin = Kinematics(robot)
    q = robot.posture()
    kin.update(q)
    mid = 0.5 * (kin.sole_pose("left")[1] + kin.sole_pose("right")[1])
    print(f"total mass: {robot.total_mass:.4f} kg")
    print(f"posture {robot.default_posture!r}, in the left sole frame [m] (x forward, y left, z up):")
    com = kin.com()
    print(f"  CoM          {_vec(com)}   ({_vec(com - mid)} from the sole midpoint)")
    for side in ("left", "right"):
        R, p = kin.sole_pose(side)
        tilt = np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))
        print(f"  {side:<5} sole   {_vec(p)}   tilt {tilt:.3f} deg")
    return 0


def _scenario_from_args(args: argparse.Namespace):  # -> Scenario
    from wbc.scenarios import Push, Scenario

    zmp = "off" if args.no_zmp else args.zmp
    push = Push(args.push_force, args.push_direction, args.push_at, args.push_duration)
    return Scenario(
        kind=args.scenario, duration=args.duration, zmp=zmp, push=push,
        amplitude=args.amplitude, frequency=args.frequency, robot=args.robot,
        force_noise=args.force_noise, encoder_noise=args.encoder_noise, seed=args.seed,
    ).validate()


def cmd_run(args: argparse.Namespace) -> int:
    """Run a scenario in simulation; exit 1 if the robot fell."""
    from pathlib import Path

    from wbc.scenarios import run_scenario

    scenario = _scenario_from_args(args)
    out = Path(args.out) if args.out else Path("out") / scenario.kind
    video = Path(args.video) if args.video else None
    summary = run_scenario(scenario, out, progress=not args.quiet, video=video)
    print(format_summary(summary, out))
    return 1 if summary["fell"] else 0


def cmd_view(args: argparse.Namespace) -> int:
    """Run a scenario in MuJoCo's interactive viewer (needs a display)."""
    import time

    from wbc.controller import SquatReference, paper_stack
    from wbc.model import load_robot
    from wbc.sim.mujoco_backend import MujocoRobot, launch_viewer

    scenario = _scenario_from_args(args)
    robot = load_robot(scenario.robot)
    sim = MujocoRobot(robot)
    sim.reset()
    sim.settle(scenario.settle)
    ctrl = paper_stack(robot, zmp=scenario.zmp, dt=sim.dt)
    t0 = sim.time
    ctrl.reset(sim.read().q, q_command=sim.q_ref)
    if scenario.kind == "squat":
        com = ctrl.task("com")
        com.reference = SquatReference(com.desired, scenario.amplitude, scenario.frequency)
    if scenario.push.force > 0:
        sim.push(scenario.push.vector(), start=t0 + scenario.push.at, duration=scenario.push.duration)
    with launch_viewer(sim) as viewer:
        wall0 = time.perf_counter()
        while viewer.is_running() and sim.time - t0 < scenario.duration:
            state = sim.read()
            sim.command(ctrl.step(sim.time - t0, state.q, state.forces))
            sim.step()
            viewer.sync()
            lag = (sim.time - t0) - (time.perf_counter() - wall0)
            if lag > 0:
                time.sleep(lag)
    return 0


def format_summary(summary: dict, out) -> str:
    """A one-screen summary of a run."""
    def mm(key: str) -> str:
        v = summary.get(key)
        return "n/a" if v is None else f"{1000 * v:.2f} mm"

    outcome = f"FELL at {summary['fall_time_s']:.2f} s" if summary["fell"] else "stayed up"
    lines = [
        f"scenario {summary['scenario']} ({summary['duration_s']:.2f} s simulated, ZMP regulation "
        f"{summary['zmp_mode']}): {outcome}",
        f"  CoM error RMS {mm('com_err_rms_m')}, max {mm('com_err_max_m')}; feet error max "
        f"{mm('feet_pos_err_max_m')} / {summary['feet_ori_err_max_rad']:.4f} rad",
        f"  ZMP error RMS {mm('zmp_err_rms_m')}, max {mm('zmp_err_max_m')}",
    ]
    if "push_force_n" in summary:
        rec = summary["zmp_recovery_time_s"]
        lines.append(
            f"  push {summary['push_impulse_ns']:.2f} N s at {summary['push_direction_deg']:g} deg: "
            f"ZMP recovery {'n/a' if rec is None else f'{rec:.3f} s'}"
        )
    if summary.get("periodicity_rad") is not None:
        lines.append(f"  periodicity (max |q(t) - q(t-T)| over the last cycle): "
                     f"{summary['periodicity_rad']:.2e} rad")
    lines.append(
        f"  tick {summary['tick_us_median']:.0f} us median, {summary['tick_us_p99']:.0f} us p99; "
        f"{summary['real_time_factor']:.1f}x real time; {summary['nan_commands']} NaN commands, "
        f"{summary['limit_violations']} limit violations"
    )
    lines.append(f"  wrote {out}/log.csv, summary.json, zmp.png, joints.png, com.png")
    return "\n".join(lines)


def _vec(v: np.ndarray) -> str:
    return "[" + " ".join(f"{x:+.4f}" for x in v) + "]"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``wbc`` (subcommands register themselves here)."""
    parser = argparse.ArgumentParser(prog="wbc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("model", help="joints, limits, mass, CoM and soles of a robot model")
    p.add_argument("--robot", default="hoap3", help="built-in robot name or robot config YAML")
    p.set_defaults(func=cmd_model)
    for name, func, text in (
        ("run", cmd_run, "run an experiment in simulation (writes log.csv, summary.json, figures)"),
        ("view", cmd_view, "watch an experiment in MuJoCo's interactive viewer (needs a display)"),
    ):
        p = sub.add_parser(name, help=text)
        _scenario_arguments(p)
        if name == "run":
            p.add_argument("--out", help="output folder (default out/SCENARIO)")
            p.add_argument("--video", help="also render an MP4 offscreen to this file")
            p.add_argument("--quiet", action="store_true", help="no progress line")
        p.set_defaults(func=func)
    return parser


def _scenario_arguments(p: argparse.ArgumentParser) -> None:
    from wbc.controller.zmp_regulation import REGULATORS
    from wbc.scenarios import SCENARIOS

    p.add_argument("scenario", choices=SCENARIOS, help="stand (optionally pushed) or squat")
    p.add_argument("--robot", default="hoap3", help="built-in robot name or robot config YAML")
    p.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    p.add_argument("--zmp", choices=REGULATORS, default="damping",
                   help="ZMP regulator: off, paper (the PD of eq. 13), damping (default)")
    p.add_argument("--no-zmp", action="store_true", help="same as --zmp off")
    p.add_argument("--push-force", type=float, default=0.0, help="push force [N] (0: no push)")
    p.add_argument("--push-direction", type=float, default=0.0,
                   help="push direction [deg], 0 = forward, 90 = to the left")
    p.add_argument("--push-at", type=float, default=2.0, help="push start [s]")
    p.add_argument("--push-duration", type=float, default=0.1, help="push duration [s]")
    p.add_argument("--amplitude", type=float, default=0.03, help="squat amplitude A [m]")
    p.add_argument("--frequency", type=float, default=0.25, help="squat frequency [Hz]")
    p.add_argument("--force-noise", type=float, default=0.0, help="force-sensor noise std [N]")
    p.add_argument("--encoder-noise", type=float, default=0.0, help="encoder noise std [rad]")
    p.add_argument("--seed", type=int, default=0, help="noise seed")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: run a subcommand; user errors print one line and return 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "duration", 0) is None:
        args.duration = 20.0 if args.scenario == "squat" else 8.0
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except WbcError as exc:
        print(f"wbc {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
