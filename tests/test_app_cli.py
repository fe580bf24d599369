"""The command line's contract: defaults from the records, errors, the backend, its exports."""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from antislip.app import cli, flags
from antislip.app import run_kinds as runner
from antislip.app.commands import COMMANDS as COMMAND_HELP
from antislip.app.resolve import load_scenario
from antislip.app.schema import KINDS, LearnSpec, SimulateSpec
from antislip.app.toml_writer import dumps_toml
from antislip.config import records
from antislip.config.plant_keys import PlantSpec
from antislip.control.dhp_controller import DHPSettings
from antislip.errors import AntislipInputError
from antislip.io import read_npz
from antislip.model.plant import PlantConfig
from guards import HANG_GUARD

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = ("simulate", "learn", "track", "reproduce", "montecarlo")


def _main(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = cli.build_parser()
    for action in parser._actions:  # only the test looks inside argparse
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    raise AssertionError("no subcommands")


def _help(command: str) -> str:
    return " ".join(_subparsers()[command].format_help().split())


# --- one source of defaults ---------------------------------------------------------------
@pytest.mark.parametrize("command", COMMANDS)
def test_scenario_flags_default_to_none(command: str) -> None:
    """A flag left out is not given: it never overrides a file or the records' defaults."""
    args = cli.build_parser().parse_args([command])
    assert cli.scenario_overrides(command, args) == {}
    assert not hasattr(cli, "_given_options")


@pytest.mark.parametrize("command", COMMANDS)
def test_a_plain_command_runs_the_default_scenario_of_its_kind(command: str) -> None:
    assert command in KINDS
    args = cli.build_parser().parse_args([command])
    assert cli.resolve_args(args) == load_scenario(None, {"kind": command})


def test_help_shows_the_records_defaults() -> None:
    sim, lrn, trk = _help("simulate"), _help("learn"), _help("track")
    assert f"sampling interval [s] (default {PlantConfig().T:g})" in sim
    assert f"RK4 sub-steps per interval (default {PlantConfig().substeps})" in lrn
    assert f"simulated time [s] (default {SimulateSpec().duration:g})" in sim
    tl, tr = SimulateSpec().torque or (0.0, 0.0)
    assert f"constant torques [N m] (default {tl:g},{tr:g})" in sim
    assert f"action learning rate (default {DHPSettings().alpha:g})" in lrn
    assert f"verification learning rate (default {DHPSettings().eta:g})" in lrn
    assert f"sampling steps (default {LearnSpec().steps})" in lrn
    assert "output folder (default out/track)" in trk


def test_help_follows_a_changed_record_default(monkeypatch: pytest.MonkeyPatch) -> None:
    """The help text reads the records, so a new default shows without editing the CLI."""

    declared_T = {f.name: f for f in dataclasses.fields(PlantSpec)}["T"].metadata

    @dataclasses.dataclass(frozen=True)
    class Slower(PlantSpec):
        T: float = dataclasses.field(default=0.02, metadata=declared_T)

    monkeypatch.setitem(records.KEYED_TABLES, "plant", Slower)
    monkeypatch.setattr(flags, "DHPSettings", lambda: DHPSettings(alpha=0.25))
    assert "sampling interval [s] (default 0.02)" in _help("simulate")
    assert "action learning rate (default 0.25)" in _help("learn")


def test_scenario_flags_override_only_when_given(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A flag given at the value of its default still overrides the file."""
    src = tmp_path / "s.toml"
    src.write_text(
        dumps_toml(
            {
                "kind": "simulate",
                "plant": {"T": 0.005},
                "road": {"name": "road2"},
                "simulate": {"duration": 0.05},
            }
        )
    )
    default_T = str(PlantConfig().T)
    argv = ["simulate", "--scenario", str(src), "--T", default_T, "--out", str(tmp_path / "o")]
    code, _, err = _main(argv, capsys)
    assert code == 0, err
    run = read_npz(tmp_path / "o" / "run.npz")
    assert run["time"][1] == PlantConfig().T and run["rho_l"][0] == 0.6  # road2: the file's
    resolved = tomllib.loads((tmp_path / "o" / "scenario.toml").read_text())
    assert resolved["plant"]["T"] == PlantConfig().T and resolved["road"]["name"] == "road2"


# --- errors: input errors are one line, bugs keep their traceback -------------------------
def test_a_non_input_value_error_propagates(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def bug(job: object, scn: object, cx: object) -> int:
        raise ValueError("a bug, not bad input")

    kind = runner.RUN_KINDS["simulate"]
    monkeypatch.setitem(runner.RUN_KINDS, "simulate", kind._replace(run=bug))
    with pytest.raises(ValueError, match="a bug, not bad input"):
        cli.main(["simulate", "--duration", "0.05", "--out", str(tmp_path / "o")])

    def bad_input(job: object, scn: object, cx: object) -> int:
        raise AntislipInputError("bad input")

    monkeypatch.setitem(runner.RUN_KINDS, "simulate", kind._replace(run=bad_input))
    code, _, err = _main(["simulate", "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and err == "antislip simulate: error: bad input\n"


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["simulate", "--T", "x"], "invalid float value: 'x'"),
        (["simulate", "--T", "-1"], "plant.T = -1.0"),
        (["learn", "--model", "nn"], "controller.dhp.model = 'nn'"),
        (["learn", "--steps", "0"], "learn.steps = 0"),
        (["reproduce", "--variants", "paper,icy"], "reproduce.variants[1] = 'icy'"),
        (["montecarlo", "--study", "sim9"], "montecarlo.study = 'sim9'"),
        (["montecarlo", "--runs", "1", "--threads", "0"], "threads = 0"),
        (["montecarlo", "--runs", "1", "--steps", "10", "--threads", "100000"], "threads = 100000"),
        (["simulate", "--scenario", "{tmp}/none.toml"], "cannot read scenario file"),
        (["simulate", "--torque-csv", "{tmp}/none.csv"], "cannot read torque file"),
        (["run", "{tmp}"], "cannot read scenario file"),
        (["run", "{tmp}/none.toml"], "cannot read scenario file"),
        (["run", str(ROOT / "examples" / "sim1_learning.toml"), "--set", "nokey"], "KEY.PATH"),
        (["simulate", "--duration", "0.05", "--out", "{tmp}/file/sub"], "cannot be written"),
    ],
)
def test_user_errors_exit_2_with_one_line(
    argv: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "file").write_text("a file, not a folder")
    argv = [a.format(tmp=tmp_path) for a in argv]
    if "--out" not in argv and argv[0] != "run":
        argv += ["--out", str(tmp_path / "o")]
    code, out, err = _main(argv, capsys)
    assert code == 2, err
    assert out == "" and err.count("\n") == 1 and needle in err, err
    assert not (tmp_path / "o" / "scenario.toml").exists()  # refused before writing


# --- small defects ----------------------------------------------------------------------------
def test_all_exports_only_the_cli_names() -> None:
    assert "Path" not in cli.__all__
    for name in cli.__all__:
        obj = getattr(cli, name)
        assert isinstance(obj, int | str) or obj.__module__.startswith("antislip.app."), name


def test_the_example_named_in_run_help_exists(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _main(["run", "--help"], capsys)
    assert code == 0
    named = re.findall(r"examples/[\w.-]+\.toml", out)
    assert named == [cli.RUN_EXAMPLE]
    assert all((ROOT / n).is_file() for n in named), named


def _python(code: str, **env: str) -> str:
    base = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=HANG_GUARD,
        check=False,
        env={**base, **env},
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip().splitlines()[-1]


def test_importing_plotting_leaves_the_users_backend_alone() -> None:
    chosen = "import matplotlib; matplotlib.use('svg'); "
    check = "import antislip.experiments.plotting; print(matplotlib.get_backend())"
    assert _python(chosen + check).lower() == "svg"
    assert _python("import matplotlib; " + check, MPLBACKEND="pdf").lower() == "pdf"


def test_the_command_line_draws_with_agg(tmp_path: Path) -> None:
    code = (
        "import matplotlib; matplotlib.use('svg'); from antislip.app import cli; "
        f"assert cli.main(['simulate', '--duration', '0.05', '--out', {str(tmp_path)!r}]) == 0; "
        "print(matplotlib.get_backend())"
    )
    assert _python(code).lower() == "agg"
    assert (tmp_path / "path.png").read_bytes()[:4] == b"\x89PNG"


# --- start-up: `antislip --help` loads no kernel ------------------------------------------
def test_the_top_level_help_imports_no_numba() -> None:
    """``antislip --help`` answers from the commands' names and help lines alone: numba (and
    numpy, matplotlib, scipy) load only once a command is named."""
    code = (
        "import sys; from antislip.app import cli\n"
        "try:\n    cli.main(['--help'])\nexcept SystemExit as exc:\n    assert not exc.code\n"
        "print(sorted(m for m in ('numba', 'numpy', 'matplotlib', 'scipy') if m in sys.modules))"
    )
    assert _python(code) == "[]"


def test_the_top_level_help_is_that_of_the_full_parser(capsys: pytest.CaptureFixture[str]) -> None:
    """The light parser of ``antislip --help`` lists the commands the full parser builds, with
    the same help lines (antislip.app.commands is their one source)."""
    code, out, _ = _main(["--help"], capsys)
    assert code == 0 and out == cli.build_parser().format_help()
    assert list(_subparsers()) == list(COMMAND_HELP)
    code, out, err = _main([], capsys)
    assert code == 2 and out == "" and err.endswith("antislip: error: a command is required\n")
