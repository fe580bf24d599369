"""Flags are taken as written: no abbreviation of any command's long option, no empty or
repeated item of a list flag (issue 26).

argparse's default ``allow_abbrev=True`` takes ``--scenario X`` for ``--scenarios X`` where
no ``--scenario`` exists, so a flag added later would change what an old command line
means. The walk below introspects the parser: every subcommand, every long option, every
prefix of it that is not itself an option must be refused with exit code 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from antislip.app import cli


def _commands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The top-level parser (as "") and each subcommand's parser (only a test looks inside)."""
    out = {"": parser}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            out.update(action.choices)
    return out


def _long_options(parser: argparse.ArgumentParser) -> list[str]:
    return [o for a in parser._actions for o in a.option_strings if o.startswith("--")]


def _positionals(command: str) -> list[str]:
    return ["scenario.toml"] if command == "run" else []  # run's FILE


def _accepted_abbreviations(parser: argparse.ArgumentParser) -> list[str]:
    """Each ``command --prefix`` the parser takes for a longer option (should be none)."""
    accepted = []
    for command, sub in _commands(parser).items():
        options = _long_options(sub)
        for action in sub._actions:
            value = [] if action.nargs == 0 else ["1"]  # a switch takes none
            for option in (o for o in action.option_strings if o.startswith("--")):
                for n in range(3, len(option)):
                    prefix = option[:n]
                    if prefix in options:
                        continue  # an option of its own (--scenario of --scenarios)
                    argv = [command] if command else []
                    argv += [*_positionals(command), prefix, *value]
                    try:
                        parser.parse_args(argv)
                    except SystemExit as exc:
                        if exc.code == 2:
                            continue  # refused (--hel for --help would exit 0)
                    accepted.append(f"{command} {prefix} (for {option})")
    return accepted


def test_no_command_takes_an_abbreviated_long_option(capsys: pytest.CaptureFixture[str]) -> None:
    parser = cli.build_parser()
    commands = _commands(parser)
    assert {"simulate", "learn", "track", "suite", "sweep", "run"} <= set(commands)
    n_options = sum(len(_long_options(p)) for p in commands.values())
    assert n_options > 60  # the walk walks
    assert _accepted_abbreviations(parser) == []
    err = capsys.readouterr().err
    assert "unrecognized arguments: --scenari 1" in err
    for command, sub in commands.items():
        assert sub.allow_abbrev is False, command or "antislip"


def test_the_walk_sees_an_abbreviation() -> None:
    # The check must be able to fail: a subcommand built with argparse's default is caught.
    parser = cli.build_parser()
    suite = _commands(parser)["suite"]
    suite.allow_abbrev = True
    accepted = _accepted_abbreviations(parser)
    assert "suite --quie (for --quiet)" in accepted
    assert "suite --contr (for --controllers)" in accepted
    assert not any("(for --scenario" in a for a in accepted)  # ambiguous: refused anyway
    assert all(a.startswith("suite ") for a in accepted)


def _main(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["suite", "--controllers", ""], "--controllers ''"),
        (["suite", "--scenarios", ""], "--scenarios ''"),
        (["suite", "--scenarios", "mu-jump,,split-mu"], "--scenarios"),
        (["suite", "--scenarios", "mu-jump,mu-jump"], "'mu-jump' is given twice"),
        (["suite", "--controllers", "pi,dhp,pi"], "'pi' is given twice"),
        (["suite", "--stress", "noise=1,1"], "distinct"),
        (["suite", "--stress", "noise="], "multiplier ''"),
        (["montecarlo", "--study", "sim2", "--variants", ""], "variants"),
        (["montecarlo", "--study", "sim2", "--variants", "paper,paper"], "distinct"),
        (["montecarlo", "--study", "sim2", "--controllers", "pi,,dhp"], "controllers"),
        (["sweep", "--grid", "seed=1,1"], "the value 1 is given twice"),
        (["sweep", "--grid", "road.name=road2,road2"], "'road2' is given twice"),
        (["sweep", "--grid", "seed=1,,2"], "an empty value"),
        (["sweep", "--grid", "seed=1,2,"], "an empty value"),
        (["sweep", "--grid", "seed=1", "--grid", "seed=2"], "given twice"),
        (["sweep", "--grid", "seed=1", "--set", "learn.steps=5", "--set", "learn.steps=6"],
         "--set learn.steps: given twice"),
        (["simulate", "--steps", "0:1,1;;1:0,0"], "an empty step"),
        (["simulate", "--steps", "0:1,1;"], "an empty step"),
        (["simulate", "--torque", ""], "--torque"),
        (["suite", "--noise", ""], "--noise"),
    ],
)  # fmt: skip
def test_an_empty_or_repeated_list_item_is_one_line(
    argv: list[str], needle: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, err = _main([*argv, "--out", str(tmp_path / "out")], capsys)
    assert code == 2, err
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # refused before anything ran


def test_run_refuses_a_key_set_twice(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    scn = tmp_path / "s.toml"
    scn.write_text('kind = "simulate"\n')
    code, err = _main([
        "run", str(scn), "--set", "plant.T=0.02", "--set", "plant.T=0.01",
    ], capsys)  # fmt: skip
    assert code == 2 and err.count("\n") == 1 and "--set plant.T: given twice" in err
