"""The ``regrasp`` command line."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def _demo(args: argparse.Namespace) -> int:
    """Load the world and print each arm's TCP pose, from pybullet and from the planners."""
    from planners.kinematics import HOME, RobotModel
    from .world import World

    robot = RobotModel()
    with World(gui=args.gui) as world:
        world.set_joint_positions(HOME)
        out = {}
        for arm in ("right", "left"):
            q = HOME[3:9] if arm == "right" else HOME[9:15]
            sim = world.tcp_pose(arm)
            fk = robot.arm(arm).fk(q)
            out[arm] = {"position_m": sim[:3, 3].round(6).tolist(),
                        "rotation": sim[:3, :3].round(6).tolist(),
                        "fk_vs_pybullet_m": float(np.abs(fk[:3, 3] - sim[:3, 3]).max())}
        contacts = world.contacts("robot")
    if args.json:
        print(json.dumps({"tcp": out, "contacts": len(contacts)}, indent=2))
    else:
        print("HiroNX at its home pose (world frame, metres):")
        for arm, d in out.items():
            x, y, z = d["position_m"]
            print(f"  {arm:5s} TCP at ({x:+.4f}, {y:+.4f}, {z:+.4f})  "
                  f"approach {np.round(np.array(d['rotation'])[:, 0], 3).tolist()}  "
                  f"|FK - pybullet| = {d['fk_vs_pybullet_m']:.1e} m")
        print(f"  unintended contacts: {len(contacts)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``regrasp`` and its subcommands."""
    parser = argparse.ArgumentParser(
        prog="regrasp",
        description="Single-arm and dual-arm regrasp planning for a HiroNX robot in pybullet.")
    parser.add_argument("--version", action="version", version="regrasp-gym 0.1.0")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser("demo", help="load the world and print the robot's TCP poses")
    demo.add_argument("--json", action="store_true", help="print JSON")
    demo.add_argument("--gui", action="store_true", help="open the pybullet GUI")
    demo.set_defaults(func=_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``regrasp`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
