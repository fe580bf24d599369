"""``antislip log convert BAG --out LOG.csv``, and the bag flags of ``identify`` and ``replay``.

A ROS bag is read by [`antislip.experiments.robot_bag`][]; ``log convert`` writes the log it
makes in the CSV format of docs/robot-logs.md (atomically), and ``identify`` and ``replay``
take a bag where they take a CSV log ([`read_log`][]). The reader's notes (the instants, the
joints, gaps and dropouts) are printed, one a line.
"""

from __future__ import annotations

import argparse
from typing import Any

from antislip.app.commands import COMMANDS


def add_bag_args(p: argparse.ArgumentParser) -> None:
    """The flags that map a bag's topics and joints onto a log's columns."""
    g = p.add_argument_group("ROS bags (docs/robot-logs.md, 'Bags')")
    g.add_argument("--mapping", metavar="MAP.toml", help="topics and joints of the bag (TOML)")
    g.add_argument("--odom-topic", metavar="TOPIC", help="nav_msgs/Odometry (default /odom)")
    g.add_argument("--joint-topic", metavar="TOPIC",
                   help="sensor_msgs/JointState (default /joint_states)")  # fmt: skip
    g.add_argument("--left-joint", metavar="NAME", help="left wheel (default: guessed)")
    g.add_argument("--right-joint", metavar="NAME", help="right wheel (default: guessed)")
    g.add_argument(
        "--cmd-topic",
        metavar="TOPIC",
        help="geometry_msgs/Twist commands (default /cmd_vel where the bag has it)",
    )
    g.add_argument("--dt", type=float, metavar="SECONDS",
                   help="sample the log every dt (default: at the odometry stamps)")  # fmt: skip


def add_log_parser(sub: Any) -> None:
    """The ``log`` command's parser (``log convert``), on the subparsers ``sub``."""
    log = sub.add_parser("log", allow_abbrev=False, help=COMMANDS["log"])
    verbs = log.add_subparsers(dest="log_command", metavar="VERB", required=True,
                               parser_class=type(log))  # fmt: skip
    conv = verbs.add_parser("convert", allow_abbrev=False, help="a ROS 1 or ROS 2 bag as a CSV log")
    conv.add_argument("bag", metavar="BAG", help="a .bag file, or a ROS 2 bag folder")
    conv.add_argument("--out", metavar="LOG.csv", required=True, help="the CSV log to write")
    conv.add_argument(
        "--torque-constant", type=float, metavar="K",
        help="the joints' efforts are motor currents: torque at the wheel per ampere [N m/A]",
    )  # fmt: skip
    add_bag_args(conv)


def read_log(args: argparse.Namespace, path: str) -> Any:
    """The log at ``path`` (CSV or bag) under the command line's mapping; prints its notes."""
    from antislip.experiments.robot_bag import (
        BagMapping,
        load_mapping,
        read_robot_log,
        with_overrides,
    )

    base = load_mapping(args.mapping) if args.mapping else BagMapping()
    mapping = with_overrides(
        base, odom_topic=args.odom_topic, joint_topic=args.joint_topic,
        left_joint=args.left_joint, right_joint=args.right_joint, cmd_topic=args.cmd_topic,
        dt=args.dt,
    )  # fmt: skip
    log, notes = read_robot_log(path, mapping, torque_constant=args.torque_constant)
    for note in notes:
        print(f"{path}: {note}")
    return log


def cmd_log(args: argparse.Namespace) -> int:
    """Run ``antislip log convert``; return the exit code."""
    from antislip import io

    log = read_log(args, args.bag)
    io.write_text(args.out, log.to_csv())
    print(f"wrote {args.out}: {len(log)} rows, {log.t[-1] - log.t[0]:.3f} s")
    return 0


__all__ = ["add_bag_args", "add_log_parser", "cmd_log", "read_log"]
