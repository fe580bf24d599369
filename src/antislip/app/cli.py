"""The ``antislip`` command line.

Every command (``simulate``, ``learn``, ``track``, ``reproduce``, ``montecarlo``) resolves its
flags ([`antislip.app.flags`][]), over ``--scenario FILE`` when one is given, into one
[`Scenario`][antislip.app.schema.Scenario] ([`resolve_args`][]) and runs it with
[`antislip.app.run_kinds.run_scenario`][]; ``run FILE`` runs a scenario file as it is, with
``--set`` overrides. Flags default to ``None``: a flag left out takes the scenario's default
(the records' own defaults, shown in ``--help``), or the file's value under ``--scenario``.

Errors a user can cause (`AntislipInputError`, argparse's own, and
an ``OSError`` of a read or a write: a full disk, a folder in the way) end in one line on
stderr (control characters escaped) and exit code 2; a run that diverged ends in exit code
3; Ctrl-C and SIGTERM clean up and end in 130 and 143. Any other exception is a bug and
shows its traceback.
"""

from __future__ import annotations

import os
import sys

from antislip.app.exits import (
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    EXIT_USAGE,
    one_line,
)
from antislip.errors import AntislipInputError

# Only what main() needs before it handles Ctrl-C is imported here (argparse, typing and
# the rest load inside it): the shorter the start, the shorter a Ctrl-C gets a traceback.
TYPE_CHECKING = False
if TYPE_CHECKING:
    import argparse
    from collections.abc import Sequence
    from typing import Any

    from antislip.app.schema import Scenario

# The rest of the package is imported inside main(): a Ctrl-C while it loads (numpy, numba,
# matplotlib take a moment) ends in one line, not a traceback.


def scenario_overrides(command: str, args: argparse.Namespace) -> dict[str, object]:
    """The flags given on the command line (those not ``None``) as scenario overrides.

    Parameters
    ----------
    command : str
        The command (a key of the flag table), e.g. ``"learn"``.
    args : argparse.Namespace
        The parsed flags.

    Returns
    -------
    dict
        Dotted key path (``"plant.T"``) -> value, for
        [`load_scenario`][antislip.app.resolve.load_scenario].
    """
    from antislip.app.flags import NAME_LISTS, SCENARIO_KEYS

    out: dict[str, object] = {}
    for dest, key in SCENARIO_KEYS[command].items():
        value = getattr(args, dest, None)
        if value is None:
            continue
        if dest in NAME_LISTS:
            value = value.split(",")
        out[key] = list(value) if isinstance(value, tuple) else value
    return out


def resolve_args(args: argparse.Namespace) -> Scenario:
    """The scenario a command's flags describe: ``--scenario FILE`` (if given) with the flags
    given laid over it, every default filled in.

    Raises
    ------
    AntislipInputError
        For a bad flag value, a bad or unreadable file, or a file of another kind.
    """
    from antislip.app.inputs import read_scenario_file
    from antislip.app.resolve import load_scenario

    command: str = args.command
    overrides = scenario_overrides(command, args)
    if args.scenario is None:
        return load_scenario(None, {"kind": command, **overrides})
    try:
        kind = read_scenario_file(args.scenario).get("kind")
    except AntislipInputError:
        kind = None  # load_scenario below names the file and the problem
    if isinstance(kind, str) and kind != command:
        raise AntislipInputError(
            f"{args.scenario}: kind = {kind!r}; 'antislip {command} --scenario' runs kind "
            f"{command!r} (run this file with 'antislip run {args.scenario}')"
        )
    return load_scenario(args.scenario, overrides)


def _cmd_resolved(args: argparse.Namespace) -> int:
    """``simulate``, ``learn``, ``track``, ``reproduce``, ``montecarlo``: resolve and run
    (``learn`` and ``track`` as long runs: checkpoints, ``--resume``)."""
    from antislip.app.run_kinds import run_scenario

    quiet: bool = getattr(args, "quiet", False)
    threads: int | None = getattr(args, "threads", None)
    if args.command not in ("learn", "track"):
        dask = _dask_address(args)  # montecarlo's chunks on Dask
        scn = resolve_args(args)
        return run_scenario(scn, quiet=quiet, threads=threads, command=args.command, dask=dask)
    from antislip.app.long_runs import resume_scenario
    from antislip.experiments.longrun import CHECKPOINT_EVERY, LongRunOptions

    every = CHECKPOINT_EVERY if args.checkpoint_every is None else args.checkpoint_every
    opts = LongRunOptions(every, getattr(args, "full_log", False), args.resume is not None)
    if args.resume is None:
        scn = resolve_args(args)
    else:  # the run's own scenario; flags beside --resume may only repeat it
        if args.scenario is not None:
            raise AntislipInputError("--resume takes the run's own scenario; drop --scenario")
        scn = resume_scenario(args.resume, scenario_overrides(args.command, args))
        if scn.kind != args.command:
            raise AntislipInputError(
                f"{args.resume}: the run to resume is a {scn.kind} run; resume it with "
                f"'antislip {scn.kind} --resume'"
            )
    return run_scenario(scn, quiet=quiet, command=args.command, learn_options=opts)


def _cmd_run(args: argparse.Namespace) -> int:
    """``run FILE [--set KEY.PATH=VALUE ...]``: a scenario file as it is, with overrides."""
    from antislip.app.inputs import parse_assignments
    from antislip.app.resolve import load_scenario
    from antislip.app.run_kinds import run_scenario

    overrides = parse_assignments(args.set)
    return run_scenario(load_scenario(args.file, overrides), command="run")


def _cmd_suite(args: argparse.Namespace) -> int:
    """``suite``: the benchmark suite ([`antislip.app.suite_command`][])."""
    from pathlib import Path

    from antislip.app.suite_command import name_list, suite_command, write_scenarios
    from antislip.experiments.suite import NOISE

    if args.write_scenarios is not None:
        for path in write_scenarios(Path(args.write_scenarios)):
            print(path)
        return EXIT_OK
    from antislip.experiments.progress import ProgressBar

    bar = ProgressBar("suite", enabled=False if args.quiet else None)

    def say(msg: str) -> None:
        if not args.quiet:  # on stdout: stderr is for the one line of an error
            print(msg, flush=True)

    out = Path(args.out or "suite")
    argv = ["antislip suite"] + [f"--out {out}"]
    for flag in ("controllers", "scenarios"):
        if getattr(args, flag):
            argv.append(f"--{flag} {getattr(args, flag)}")
    argv.append(f"--seeds {args.seeds}")
    if args.noise is not None:
        argv.append("--noise " + ",".join(f"{x:g}" for x in args.noise))
    argv += [f"--scenario {f}" for f in args.scenario]
    from antislip.experiments.suite_stress import parse_stress

    stress = parse_stress(args.stress) if args.stress else None
    if args.stress:
        argv.append("--stress " + " ".join(args.stress))
    result = suite_command(
        out,
        controllers=name_list(args.controllers, "--controllers"),
        scenarios=name_list(args.scenarios, "--scenarios"),
        seeds=args.seeds,
        seed=args.seed,
        noise=args.noise if args.noise is not None else NOISE,
        figures=not args.no_figures,
        redesign=args.redesign,
        threads=args.threads,
        dask=args.dask,
        command=" ".join(argv),
        say=say,
        progress=bar,
        scenario_files=args.scenario,
        stress=stress,
    )
    bar.close()
    diverged = int(result.diverged().sum())
    print(
        f"suite: {len(result.scenarios)} scenarios x {len(result.controllers)} controllers x "
        f"{result.seeds} seeds ({diverged} runs diverged) -> {out / 'SUITE.md'}"
    )
    return EXIT_OK


def _dask_address(args: argparse.Namespace) -> str | None:
    """``--dask`` with its ``--dask-timeout``, as one [`DaskAddress`][] (or None)."""
    address: str | None = getattr(args, "dask", None)  # experiments.distributed.DaskAddress
    timeout: float | None = getattr(args, "dask_timeout", None)
    if address is None:
        if timeout is not None:
            raise AntislipInputError("--dask-timeout goes with --dask ADDRESS|local:N")
        return None
    from antislip.experiments.distributed import DaskAddress

    return DaskAddress(address, timeout)


def _cmd_sweep(args: argparse.Namespace) -> int:
    """``sweep``: a grid over scenario keys ([`antislip.app.sweep_command`][])."""
    from antislip.app.sweep_command import parse_sets, sweep_command
    from antislip.app.sweep_flags import SWEEP_CHUNK, SWEEP_OUTPUT
    from antislip.experiments.sweep import parse_grid

    sweep_command(
        parse_grid(args.grid or []),
        args.out or SWEEP_OUTPUT,
        scenario=args.scenario,
        sets=parse_sets(args.set),
        kind=args.kind or "learn",
        chunk=SWEEP_CHUNK if args.chunk is None else args.chunk,
        dask=_dask_address(args),
        threads=args.threads,
        figures=not args.no_figures,
        quiet=args.quiet,
    )
    return EXIT_OK


def _add_track_long_run_args(parser: argparse.ArgumentParser) -> None:
    """``--resume`` and ``--checkpoint-every`` on ``antislip track`` (a long run, as learn)."""
    import argparse

    from antislip.app.long_runs import add_long_run_args

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and "track" in action.choices:
            trk = action.choices["track"]
            if not any(a.dest == "resume" for a in trk._actions):
                add_long_run_args(trk, full_log=False)


def _use_agg_backend() -> None:
    """Draw with Agg: the command writes figures to files and never shows a window.

    A session that already has pyplot figures open (``main`` called from a notebook) keeps
    its backend: switching would close them, and the figures made here need no backend.
    """
    import matplotlib

    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None and pyplot.get_fignums():
        return
    matplotlib.use("Agg")


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is so that it cleans up as after Ctrl-C."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated


def _os_error_text(exc: OSError) -> str:
    """An OS error as one line: what failed (its reason) and on which files."""
    reason = exc.strerror or exc.__class__.__name__
    files = [os.fspath(f) for f in (exc.filename, exc.filename2) if f is not None]
    names = " -> ".join(str(f) for f in files)
    return f"{names}: {reason}" if names else reason


def _fail(command: str, text: str) -> None:
    print(f"antislip {command}: error: {one_line(text)}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (``sys.argv[1:]`` by default).

    Returns
    -------
    int
        The exit code: 0 done, 2 bad input or a failed read or write (one line on stderr),
        3 the run diverged, 130 interrupted (Ctrl-C), 143 terminated (SIGTERM).
    """
    previous = None
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _main(argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _main(argv: Sequence[str] | None) -> int:
    if list(sys.argv[1:] if argv is None else argv) == ["--version"]:
        # at once: a command's flags load most of the package (numba, numpy) for their defaults
        from antislip._version import __version__

        print(f"antislip {__version__}")
        return EXIT_OK
    words = list(sys.argv[1:] if argv is None else argv)
    try:
        from antislip.app.commands import commands_parser, named_command

        if named_command(words) is None:  # `antislip --help`: no command's flags, no numba
            parser: argparse.ArgumentParser = commands_parser()
        else:
            from antislip.app.flags import build_parser, join_negative_lists

            parser = build_parser()
            _add_track_long_run_args(parser)
            words = join_negative_lists(words)
    except Terminated:
        print("antislip: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("antislip: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    args = parser.parse_args(words)
    if args.command is None:
        parser.print_usage(sys.stderr)
        print(f"{parser.prog}: error: a command is required", file=sys.stderr)
        return EXIT_USAGE
    try:
        import warnings

        _use_agg_backend()
        if not getattr(args, "write_scenarios", None):  # every other command runs the kernels
            from antislip.app.first_run import announce_compiling

            announce_compiling(quiet=getattr(args, "quiet", False))
        # Warnings are held until the command ends: shown after a run that finished, dropped
        # when it ends in an error, whose one line would otherwise come after them.
        with warnings.catch_warnings(record=True) as held:
            if args.command == "run":
                code = _cmd_run(args)
            elif args.command == "export":
                from antislip.app.export_command import export_command

                code = export_command(args)
            elif args.command == "suite":
                code = _cmd_suite(args)
            elif args.command == "sweep":
                code = _cmd_sweep(args)
            elif args.command in ("identify", "replay"):
                from antislip.app import robot_commands

                code = getattr(robot_commands, f"cmd_{args.command}")(args)
            elif args.command == "log":
                from antislip.app.log_command import cmd_log

                code = cmd_log(args)
            else:
                code = _cmd_resolved(args)
        if code == EXIT_OK:
            for w in held:
                warnings.showwarning(w.message, w.category, w.filename, w.lineno)
        return code
    except AntislipInputError as exc:
        _fail(args.command, str(exc))
        return EXIT_USAGE
    except OSError as exc:  # a full disk, a folder in the way, a file that vanished
        _fail(args.command, _os_error_text(exc))
        return EXIT_USAGE
    except Terminated:
        print(f"antislip {args.command}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print(f"antislip {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def __getattr__(name: str) -> Any:
    # The parser and its example live in antislip.app.flags, loaded on use.
    if name in ("RUN_EXAMPLE", "build_parser"):
        from antislip.app import flags

        return getattr(flags, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


__all__ = [
    "EXIT_DIVERGED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_TERMINATED",
    "EXIT_USAGE",
    "main",
    "resolve_args",
    "scenario_overrides",
]
