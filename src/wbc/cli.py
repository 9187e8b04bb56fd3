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


def _vec(v: np.ndarray) -> str:
    return "[" + " ".join(f"{x:+.4f}" for x in v) + "]"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``wbc`` (subcommands register themselves here)."""
    parser = argparse.ArgumentParser(prog="wbc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("model", help="joints, limits, mass, CoM and soles of a robot model")
    p.add_argument("--robot", default="hoap3", help="built-in robot name or robot config YAML")
    p.set_defaults(func=cmd_model)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: run a subcommand; user errors print one line and return 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except WbcError as exc:
        print(f"wbc {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
