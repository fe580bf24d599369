"""The ``antislip`` commands by name and help line, and the top-level parser.

This is all that ``antislip --help`` (or a command line naming no command) needs: it imports
nothing but `argparse`, so the command line answers at once. A command's own flags, whose help
texts show the records' defaults, are built by [`antislip.app.flags`][], which loads the
records (and numba with them) only when a command is named. ``tests/test_app_cli.py`` checks,
in a fresh interpreter, that ``antislip --help`` imports no numba.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from antislip._version import __version__
from antislip.app.exits import EXIT_USAGE

#: Each command's help line in ``antislip --help``, in the order shown there.
COMMANDS: dict[str, str] = {
    "simulate": "drive the robot open loop and plot its path over the zone map",
    "learn": "Simulation 1: the adaptive critic learns from scratch",
    "track": "Simulation 2: track the left-turn path with a velocity controller",
    "reproduce": "Simulations 1-3 of the paper, figures and REPORT.md",
    "montecarlo": "Simulation 1 over many seeds or Simulation 2 over random roads",
    "suite": "the benchmark suite: scenarios where slip matters x controllers x seeds",
    "sweep": "a grid over scenario keys (learn or track), here or on a Dask cluster",
    "identify": "fit a robot and its surfaces to a log: identified.json, robot.toml",
    "replay": "a log's torques through a scenario's plant, and a controller",
    "log": "robot logs: convert a ROS bag to a CSV log",
    "run": "run a scenario file (TOML; see README, 'Scenario files')",
    "export": "a learned controller for a robot: C99 (its step, learning on line) or ONNX "
    "(the frozen action network)",
}


class Parser(argparse.ArgumentParser):
    """argparse that takes a long option only as written and reports errors in one line with
    exit code 2.

    ``allow_abbrev=False`` by default (argparse's default takes ``--scenario`` for
    ``--scenarios``, so a flag added later would change what an old command line means). The
    subparsers are made with this class (``parser_class``), so every command gets it.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def top_parser() -> tuple[Parser, argparse._SubParsersAction[Parser]]:
    """The ``antislip`` parser with ``--version``, and its (still empty) commands."""
    parser = Parser(
        prog="antislip",
        description="adaptive critic (DHP) anti-slip velocity control of a wheeled robot.",
    )
    parser.add_argument("--version", action="version", version=f"antislip {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    return parser, sub


def commands_parser() -> Parser:
    """The top-level parser with every command by name and help line, none of their flags:
    for a command line that names no command (``antislip --help``, ``antislip``)."""
    parser, sub = top_parser()
    for name, text in COMMANDS.items():
        sub.add_parser(name, help=text)
    return parser


def named_command(argv: Sequence[str]) -> str | None:
    """The command ``argv`` names: its first word that is not an option (the top-level parser
    has no option that takes a value), or None."""
    return next((a for a in argv if not a.startswith("-")), None)


__all__ = ["COMMANDS", "Parser", "commands_parser", "named_command", "top_parser"]
