"""The ``antislip`` command line.

Every command (``simulate``, ``learn``, ``track``, ``reproduce``, ``montecarlo``) resolves its
flags (:mod:`antislip.app.flags`), over ``--scenario FILE`` when one is given, into one
:class:`~antislip.app.schema.Scenario` (:func:`resolve_args`) and runs it with
:func:`antislip.app.runner.run_scenario`; ``run FILE`` runs a scenario file as it is, with
``--set`` overrides. Flags default to ``None``: a flag left out takes the scenario's default
(the records' own defaults, shown in ``--help``), or the file's value under ``--scenario``.

Errors a user can cause (:class:`~antislip.errors.AntislipInputError`, and argparse's own)
end in one line on stderr and exit code 2; any other exception is a bug and shows its
traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from antislip.app.flags import (
    EXIT_USAGE,
    NAME_LISTS,
    RUN_EXAMPLE,
    SCENARIO_KEYS,
    build_parser,
    join_negative_lists,
)
from antislip.app.inputs import parse_assignment, read_scenario_file
from antislip.app.resolve import load_scenario
from antislip.app.schema import Scenario
from antislip.errors import AntislipInputError

EXIT_OK = 0
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 130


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
        :func:`~antislip.app.resolve.load_scenario`.
    """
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
    """``simulate``, ``learn``, ``track``, ``reproduce``, ``montecarlo``: resolve and run."""
    from antislip.app.runner import run_scenario

    quiet: bool = getattr(args, "quiet", False)
    threads: int | None = getattr(args, "threads", None)
    return run_scenario(resolve_args(args), quiet=quiet, threads=threads)


def _cmd_run(args: argparse.Namespace) -> int:
    """``run FILE [--set KEY.PATH=VALUE ...]``: a scenario file as it is, with overrides."""
    from antislip.app.runner import run_scenario

    overrides = dict(parse_assignment(a) for a in args.set or [])
    return run_scenario(load_scenario(args.file, overrides))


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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (``sys.argv[1:]`` by default).

    Returns
    -------
    int
        The exit code: 0 done, 2 bad input (one line on stderr), 3 the run diverged,
        130 interrupted.
    """
    parser = build_parser()
    args = parser.parse_args(join_negative_lists(sys.argv[1:] if argv is None else argv))
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    _use_agg_backend()
    try:
        return _cmd_run(args) if args.command == "run" else _cmd_resolved(args)
    except AntislipInputError as exc:
        print(f"antislip {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"antislip {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


__all__ = [
    "EXIT_DIVERGED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "RUN_EXAMPLE",
    "build_parser",
    "main",
    "resolve_args",
    "scenario_overrides",
]
