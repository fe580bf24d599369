"""Long runs show a progress bar on a terminal: the chunk driver's ``Progress`` observer with
the bar of ``antislip.experiments.progress``, wired into ``antislip learn`` and ``track``."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import pytest

from antislip.app import cli
from antislip.app.long_runs import progress_observer
from antislip.experiments.driver import Progress, drive
from antislip.experiments.progress import ProgressBar
from antislip.loops.step import STATUS_OK


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


class _Steps:
    """A run of ``steps`` steps that does nothing (or diverges at ``diverge_at``)."""

    def __init__(self, steps: int, chunk: int, diverge_at: int = -1) -> None:
        self.steps, self.chunk, self.diverge_at = steps, chunk, diverge_at

    def run_chunk(self, k: int, n: int) -> tuple[int, int]:
        if k <= self.diverge_at < k + n:
            return self.diverge_at - k + 1, self.diverge_at
        return n, STATUS_OK

    def snapshot(self, k: int) -> tuple[dict, dict]:
        return {}, {}


def test_the_bar_moves_after_each_chunk_and_ends_its_line() -> None:
    screen = _Terminal()
    bar = ProgressBar("learn", stream=screen, unit="steps")
    drive(_Steps(10, 4), 0, [Progress(bar)], graceful=False)
    text = screen.getvalue()
    assert [s for s in ("4/10 steps", "8/10 steps", "10/10 steps") if s not in text] == []
    assert text.count("\r") == 3 and text.endswith("\n")


def test_a_run_that_stops_early_ends_the_bar_where_it_stopped() -> None:
    screen = _Terminal()
    drive(_Steps(10, 4, diverge_at=5), 0, [Progress(ProgressBar("x", stream=screen))])
    assert "6/10 runs" in screen.getvalue() and screen.getvalue().endswith("\n")


def test_no_terminal_or_quiet_no_bar(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "stderr", _Terminal())
    assert progress_observer("learn", quiet=False).report.enabled
    assert not progress_observer("learn", quiet=True).report.enabled
    monkeypatch.setattr(sys, "stderr", io.StringIO())  # a log, a pipe
    assert not progress_observer("track", quiet=False).report.enabled


@pytest.mark.parametrize(
    ("argv", "last"),
    [
        (["learn", "--steps", "300"], "300/300 steps"),
        (["track", "--controller", "pi", "--extra-time", "0"], "steps"),
    ],
)
def test_learn_and_track_show_the_bar_on_a_terminal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, argv: list[str], last: str
) -> None:
    screen = _Terminal()
    monkeypatch.setattr(sys, "stderr", screen)
    assert cli.main([*argv, "--out", str(tmp_path / "a")]) == 0
    text = screen.getvalue()
    assert f"\r{argv[0]} [" in text and last in text and text.endswith("\n"), text
    done = text.rstrip("\n").rsplit("\r", 1)[-1]
    assert "100.0%" in done, done  # the last update is the whole run
    quiet = _Terminal()
    monkeypatch.setattr(sys, "stderr", quiet)
    assert cli.main([*argv, "--quiet", "--out", str(tmp_path / "b")]) == 0
    assert quiet.getvalue() == ""
    assert (tmp_path / "a" / "run.npz").read_bytes() == (tmp_path / "b" / "run.npz").read_bytes()
