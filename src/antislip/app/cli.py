"""The ``antislip`` command line. Errors a user can cause end in one line on stderr and exit 2."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from antislip._version import __version__
from antislip.errors import AntislipInputError

EXIT_OK = 0
EXIT_DIVERGED = 3
EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors in one line with exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _float_tuple(text: str, n: int) -> tuple[float, ...]:
    parts = text.split(",")
    try:
        values = tuple(float(t) for t in parts)
    except ValueError:
        values = ()
    if len(values) != n or len(parts) != n:
        names = "a,b" if n == 2 else "a,b,c"
        raise argparse.ArgumentTypeError(f"{text!r} is not {n} comma-separated numbers {names}")
    return values


def _float_pair(text: str) -> tuple[float, float]:
    a, b = _float_tuple(text, 2)
    return a, b


def _float_triple(text: str) -> tuple[float, float, float]:
    a, b, c = _float_tuple(text, 3)
    return a, b, c


#: Options whose value is a comma-separated list that may start with a minus sign.
_LIST_OPTIONS = ("--torque", "--start", "--disturbance")


def _join_negative_lists(argv: Sequence[str]) -> list[str]:
    """Turn ``--torque -1,2`` into ``--torque=-1,2`` (argparse takes "-1,2" for an option)."""
    out: list[str] = []
    it = iter(argv)
    for a in it:
        if a in _LIST_OPTIONS:
            nxt = next(it, None)
            if nxt is None:
                out.append(a)
            elif nxt.startswith("-") and (nxt[1:2].isdigit() or nxt[1:2] == "."):
                out.append(f"{a}={nxt}")
            else:
                out.extend([a, nxt])
        else:
            out.append(a)
    return out


def _add_plant_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--road", default="road1", help="road1, road2, road3 or constant:RHO (default road1)"
    )
    p.add_argument(
        "--variant", default="paper", help="slip model: paper or traction (default paper)"
    )
    p.add_argument(
        "--smoothing", type=float, default=0.0, help="zone-edge blend width [m] (default 0: hard)"
    )
    p.add_argument("--T", type=float, default=0.01, help="sampling interval [s] (default 0.01)")
    p.add_argument("--substeps", type=int, default=2, help="RK4 sub-steps per interval (default 2)")
    p.add_argument("--friction", type=float, default=0.0, help="viscous wheel friction [N m s/rad]")
    p.add_argument(
        "--disturbance", type=_float_pair, default=(0.0, 0.0), metavar="A_V,A_OMEGA",
        help="bounds of a seeded uniform disturbance [N, N m] (default none)",
    )  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed of the disturbance (default 0)")


# --- scenario files (antislip.app.scenario) ------------------------------------------------

#: Each command's flags as scenario key paths: a flag given with --scenario overrides the file.
_SCENARIO_KEYS: dict[str, dict[str, str]] = {
    "simulate": {
        "road": "road.name", "variant": "plant.variant", "smoothing": "road.smoothing",
        "T": "plant.T", "substeps": "plant.substeps", "friction": "vehicle.wheel_friction",
        "disturbance": "plant.disturbance", "seed": "plant.disturbance_seed",
        "torque": "simulate.torque", "steps": "simulate.torque_steps",
        "torque_csv": "simulate.torque_csv", "duration": "simulate.duration",
        "start": "simulate.start", "out": "output.folder",
    },
    "learn": {
        "seed": "seed", "steps": "learn.steps", "alpha": "controller.dhp.alpha",
        "eta": "controller.dhp.eta", "gamma": "controller.dhp.gamma",
        "copy_period": "controller.dhp.copy_period", "model": "controller.dhp.model",
        "variant": "plant.variant", "T": "plant.T", "substeps": "plant.substeps",
        "decimation": "learn.decimation", "out": "output.folder",
    },
    "reproduce": {
        "out": "output.folder", "seed": "seed", "sim1_steps": "reproduce.sim1_steps",
        "variants": "reproduce.variants", "weights": "controller.weights",
    },
    "montecarlo": {
        "out": "output.folder", "seed": "seed", "study": "montecarlo.study",
        "runs": "montecarlo.runs", "steps": "montecarlo.steps", "variant": "montecarlo.variant",
        "rho_range": "montecarlo.rho_range", "width_range": "montecarlo.width_range",
        "variants": "montecarlo.variants", "controllers": "montecarlo.controllers",
        "dhp_seed": "montecarlo.dhp_seed", "weights": "montecarlo.weights",
    },
}  # fmt: skip


def _given_options(arglist: Sequence[str]) -> set[str]:
    """The option dests the user actually typed (a parse with every default suppressed)."""
    parser = build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                for a in sub._actions:
                    a.default = argparse.SUPPRESS
    return set(vars(parser.parse_args(list(arglist)))) - {"command", "func"}


def _scenario_overrides(command: str, args: argparse.Namespace, only: set[str] | None) -> dict:
    out: dict[str, object] = {}
    for dest, key in _SCENARIO_KEYS[command].items():
        value = getattr(args, dest, None)
        if value is None or (only is not None and dest not in only):
            continue
        if dest in ("variants", "controllers"):
            value = value.split(",")
        out[key] = list(value) if isinstance(value, tuple) else value
    return out


def _cmd_resolved(args: argparse.Namespace) -> int:
    """``simulate``, ``learn``, ``reproduce``, ``montecarlo``: the flags, over ``--scenario
    FILE`` if given, resolved into one scenario and run by
    :func:`antislip.app.runner.run_scenario`."""
    from antislip.app.runner import run_scenario
    from antislip.app.scenario import load_scenario, read_scenario_file

    command = args.command
    quiet: bool = getattr(args, "quiet", False)
    threads: int | None = getattr(args, "threads", None)
    if args.scenario is None:
        overrides = {"kind": command, **_scenario_overrides(command, args, None)}
        return run_scenario(load_scenario(None, overrides), quiet=quiet, threads=threads)
    try:
        kind = read_scenario_file(args.scenario).get("kind")
    except ValueError:
        kind = None  # load_scenario below names the file and the problem
    if isinstance(kind, str) and kind != command:
        raise AntislipInputError(
            f"{args.scenario}: kind = {kind!r}; 'antislip {command} --scenario' runs kind "
            f"{command!r} (run this file with 'antislip run {args.scenario}')"
        )
    given = _given_options(getattr(args, "_argv", [])) - {"scenario"}
    scn = load_scenario(args.scenario, _scenario_overrides(command, args, given))
    return run_scenario(scn, quiet=quiet, threads=threads)


def _cmd_run(args: argparse.Namespace) -> int:
    from antislip.app.runner import run_scenario
    from antislip.app.scenario import load_scenario, parse_assignment

    overrides = dict(parse_assignment(a) for a in args.set or [])
    return run_scenario(load_scenario(args.file, overrides))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``antislip`` command."""
    parser = _Parser(
        prog="antislip",
        description="adaptive critic (DHP) anti-slip velocity control of a wheeled robot.",
    )
    parser.add_argument("--version", action="version", version=f"antislip {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    sim = sub.add_parser(
        "simulate", help="drive the robot open loop and plot its path over the zone map"
    )
    _add_plant_args(sim)
    sim.add_argument(
        "--torque",
        type=_float_pair,
        metavar="TAU_L,TAU_R",
        help="constant torques [N m] (default 2,2)",
    )
    sim.add_argument("--steps", metavar="T:TL,TR;...", help="stepped torques, e.g. '0:2,2;3:4,1'")
    sim.add_argument(
        "--torque-csv",
        metavar="FILE",
        help="CSV with header t,tau_l,tau_r (held until the next row)",
    )
    sim.add_argument("--duration", type=float, default=8.0, help="simulated time [s] (default 8)")
    sim.add_argument(
        "--start", type=_float_triple, default=(0.0, 0.0, 0.0),
        metavar="X,Y,THETA", help="initial pose [m, m, rad] (default 0,0,0)",
    )  # fmt: skip
    sim.add_argument("--out", default="out/simulate", help="output folder (default out/simulate)")
    sim.add_argument("--scenario", metavar="FILE", help="scenario file; flags given override it")
    sim.set_defaults(func=_cmd_resolved)

    lrn = sub.add_parser("learn", help="Simulation 1: the adaptive critic learns from scratch")
    lrn.add_argument("--seed", type=int, default=0, help="seed of the initial weights (default 0)")
    lrn.add_argument("--steps", type=int, default=10_000, help="sampling steps (default 10000)")
    lrn.add_argument(
        "--alpha", type=float, help="action learning rate (default: the study's choice)"
    )
    lrn.add_argument("--eta", type=float, help="verification learning rate (default: the study's)")
    lrn.add_argument(
        "--gamma", type=float, default=1.0, help="discount factor in (0, 1] (default 1)"
    )
    lrn.add_argument("--copy-period", type=int, default=5, help="critic copy period (default 5)")
    lrn.add_argument("--model", default="fixed", help="vehicle model: fixed or rls (default fixed)")
    lrn.add_argument("--variant", default="paper", help="slip model: paper or traction")
    lrn.add_argument("--T", type=float, default=0.01, help="sampling interval [s] (default 0.01)")
    lrn.add_argument("--substeps", type=int, default=2, help="RK4 sub-steps per interval")
    lrn.add_argument("--decimation", type=int, default=10, help="log weights every N steps")
    lrn.add_argument("--out", default="out/learn", help="output folder (default out/learn)")
    lrn.add_argument("--scenario", metavar="FILE", help="scenario file; flags given override it")
    lrn.set_defaults(func=_cmd_resolved)

    rep = sub.add_parser("reproduce", help="Simulations 1-3 of the paper, figures and REPORT.md")
    rep.add_argument("--out", default="report", help="output folder (default report)")
    rep.add_argument("--seed", type=int, default=0, help="Simulation 1 seed (default 0)")
    rep.add_argument("--sim1-steps", type=int, default=10_000, help="Simulation 1 length")
    rep.add_argument("--variants", default="paper,traction", help="slip variants (default both)")
    rep.add_argument(
        "--weights", help="start Simulation 2 from this weights file, skip Simulation 1"
    )
    rep.add_argument("--scenario", metavar="FILE", help="scenario file; flags given override it")
    rep.set_defaults(func=_cmd_resolved)

    mc = sub.add_parser(
        "montecarlo", help="Simulation 1 over many seeds or Simulation 2 over random roads"
    )
    mc.add_argument("--study", default="sim1", help="sim1 (seeds) or sim2 (random roads)")
    mc.add_argument("--runs", type=int, default=100, help="seeds or roads (default 100)")
    mc.add_argument("--seed", type=int, default=0, help="first seed / road seed (default 0)")
    mc.add_argument("--steps", type=int, default=10_000, help="sim1: steps per run")
    mc.add_argument("--variant", default="paper", help="sim1: slip variant (default paper)")
    mc.add_argument(
        "--rho-range", type=_float_pair, default=(0.2, 1.0), metavar="LO,HI",
        help="sim2: range of the random anti-slip factors, in (0, 1] (default 0.2,1)",
    )  # fmt: skip
    mc.add_argument(
        "--width-range", type=_float_pair, default=(1.0, 4.0), metavar="LO,HI",
        help="sim2: range of the inner band widths [m] (default 1,4)",
    )  # fmt: skip
    mc.add_argument("--variants", default="paper,traction", help="sim2: slip variants")
    mc.add_argument("--controllers", default="fuzzy,pi,dhp", help="sim2: velocity controllers")
    mc.add_argument("--weights", help="sim2: DHP start weights file (default: Simulation 1)")
    mc.add_argument("--dhp-seed", type=int, default=0, help="sim2: Simulation 1 seed for DHP")
    mc.add_argument("--threads", type=int, help="numba threads (default: all cores)")
    mc.add_argument("--quiet", action="store_true", help="no progress bar")
    mc.add_argument("--out", default="out/montecarlo", help="output folder")
    mc.add_argument("--scenario", metavar="FILE", help="scenario file; flags given override it")
    mc.set_defaults(func=_cmd_resolved)

    run = sub.add_parser("run", help="run a scenario file (TOML; see README, 'Scenario files')")
    run.add_argument("file", metavar="FILE", help="the scenario file, e.g. examples/sim1.toml")
    run.add_argument(
        "--set", action="append", metavar="KEY.PATH=VALUE",
        help="override one key of the file, e.g. --set plant.T=0.02 (repeatable)",
    )  # fmt: skip
    run.set_defaults(func=_cmd_run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 2 bad input, 3 diverged)."""
    parser = build_parser()
    arglist = _join_negative_lists(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(arglist)
    args._argv = arglist  # --scenario tells the flags typed from defaults by it
    func: Callable[[argparse.Namespace], int] | None = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        return func(args)
    except ValueError as exc:
        print(f"antislip {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"antislip {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


__all__ = ["EXIT_DIVERGED", "EXIT_OK", "EXIT_USAGE", "Path", "build_parser", "main"]
