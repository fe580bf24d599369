"""``antislip identify`` and ``antislip replay``: from a robot's log to its scenario and back.

``identify LOG.csv --out DIR`` fits the robot and its surfaces
([`antislip.experiments.identify`][]) and writes ``DIR/identified.json``,
``DIR/robot.toml`` and the fit report's figures; ``replay LOG.csv --scenario ROBOT.toml``
drives the scenario's plant with the log ([`antislip.experiments.replay`][]) and writes
``DIR/replay.json`` and ``DIR/replay.png``. docs/robot-logs.md has the log format.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from antislip.app.commands import COMMANDS
from antislip.app.log_command import add_bag_args
from antislip.errors import AntislipInputError

IDENTIFY_OUTPUT = "out/identify"
REPLAY_OUTPUT = "out/replay"


def _add_log_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "log", metavar="LOG", help="the robot's log: CSV or a ROS bag (docs/robot-logs.md)"
    )
    p.add_argument(
        "--torque-constant", type=float, metavar="K",
        help="torque at the wheel per ampere [N m/A], for a log of motor currents i_l, i_r",
    )  # fmt: skip
    add_bag_args(p)


def add_robot_parsers(sub: Any) -> None:
    """The ``identify`` and ``replay`` commands' parsers, on the subparsers ``sub``."""
    ide = sub.add_parser("identify", help=COMMANDS["identify"])
    _add_log_args(ide)
    ide.add_argument("--variant", default="tyre", help="plant to fit (only tyre has surfaces)")
    ide.add_argument(
        "--segments", metavar="T0:T1,T1:T2",
        help="surface segments as time ranges [s] (default: the log's surface column, or one)",
    )  # fmt: skip
    ide.add_argument(
        "--scenario", metavar="BASE.toml",
        help="the robot's known figures (geometry, wheel masses, motors); default: the "
        "package's robot",
    )  # fmt: skip
    ide.add_argument(
        "--no-figures", action="store_true", help="identified.json and robot.toml only"
    )
    ide.add_argument("--out", metavar="DIR", help=f"output folder (default {IDENTIFY_OUTPUT})")
    rep = sub.add_parser("replay", help=COMMANDS["replay"])
    _add_log_args(rep)
    rep.add_argument("--scenario", metavar="ROBOT.toml", required=True,
                     help="the robot (e.g. identify's robot.toml)")  # fmt: skip
    rep.add_argument(
        "--controller", metavar="NAME",
        help="also run this built-in controller (pi, fuzzy, traction, mtte, slip-regulator,"
        " oracle) on the log's commands v_d, omega_d",
    )  # fmt: skip
    rep.add_argument(
        "--horizon", type=float, default=10.0, metavar="SECONDS",
        help="length of each open-loop prediction from the log's state (default 10 s)",
    )  # fmt: skip
    rep.add_argument("--out", metavar="DIR", help=f"output folder (default {REPLAY_OUTPUT})")


def _read(args: argparse.Namespace) -> Any:
    from antislip.app.log_command import read_log

    return read_log(args, args.log)


def cmd_identify(args: argparse.Namespace) -> int:
    """Run ``antislip identify``; return the exit code."""
    from antislip import io
    from antislip.config.loading import load_scenario
    from antislip.experiments.identify import identify
    from antislip.experiments.identify_guess import log_segments, parse_segments
    from antislip.experiments.identify_report import (
        identified_json,
        residual_figure,
        robot_toml,
        surface_figure,
        validation_figure,
    )

    if args.variant != "tyre":
        raise AntislipInputError(
            f"--variant {args.variant!r}: identify fits the tyre plant (the paper's variants"
            " have no friction curve to fit); use --variant tyre"
        )
    out = io.check_writable_dir(args.out or IDENTIFY_OUTPUT)
    log = _read(args)
    base = load_scenario(args.scenario).vehicle if args.scenario else None
    segments = parse_segments(args.segments, log) if args.segments else log_segments(log)
    result = identify(log, segments, base)
    io.write_json(out / "identified.json", identified_json(result, args.log))
    io.write_text(out / "robot.toml", robot_toml(result, log.median_dt, args.log))
    if not args.no_figures:
        for name, fig in (
            ("fit_residuals.png", residual_figure(result)),
            ("validation.png", validation_figure(result)),
            ("surfaces.png", surface_figure(result)),
        ):
            io.save_figure(fig, out / name)
    _print_identified(result, out)
    return 0


def _print_identified(result: Any, out: Path) -> None:
    print(f"{'figure':<28} {'value':>12} {'std error':>11}  determined")
    for key, est in result.estimates.items():
        if key.startswith("vehicle.") and not est["determined"] and est["std_error"] is None:
            continue
        se = est["std_error"]
        print(f"{key:<28} {est['value']:>12.6g} {se if se is not None else float('nan'):>11.3g}"
              f"  {'yes' if est['determined'] else 'no'}")  # fmt: skip
    for val in result.validation:
        r = val["rms_over_noise"]
        print(f"held out {val['start']:.1f}-{val['stop']:.1f} s ({val['surface']}): RMS error / "
              f"noise v {r['v']:.2f}, omega {r['omega']:.2f}, wheels {r['wheel_l']:.2f}, "
              f"{r['wheel_r']:.2f}")  # fmt: skip
    print(f"wrote {out / 'identified.json'} and {out / 'robot.toml'}")


def cmd_replay(args: argparse.Namespace) -> int:
    """Run ``antislip replay``; return the exit code."""
    from antislip import io
    from antislip.config.loading import load_scenario
    from antislip.experiments.replay import replay, replay_figure

    out = io.check_writable_dir(args.out or REPLAY_OUTPUT)
    log = _read(args)
    scenario = load_scenario(args.scenario)
    result = replay(log, scenario, args.controller, args.horizon)
    record: dict[str, Any] = {
        "log": args.log, "scenario": args.scenario, "metrics": result["metrics"],
        "pieces": result["pieces"], "horizon": result["horizon"],
        "diverged": result["diverged"],
    }  # fmt: skip
    ctl = result.get("controller")
    if ctl is not None:
        record["controller"] = {k: v for k, v in ctl.items() if not hasattr(v, "shape")}
    io.write_json(out / "replay.json", record)
    io.save_figure(replay_figure(result, log), out / "replay.png")
    for name, m in result["metrics"].items():
        print(f"{name:<8} RMS error {m['rms_error']:.4g} ({m['rms_over_noise']:.2f} x noise),"
              f" largest {m['max_abs_error']:.4g}")  # fmt: skip
    if ctl is not None:
        print(f"{ctl['name']}: RMS v error {ctl['rms_v_error']:.4g} m/s (logged robot "
              f"{ctl['logged_rms_v_error']:.4g}), largest torque "
              f"{ctl['max_abs_torque']:.4g} N m")  # fmt: skip
    print(f"wrote {out / 'replay.json'} and {out / 'replay.png'}")
    return 0


__all__ = ["add_robot_parsers", "cmd_identify", "cmd_replay"]
