"""The first run after an install says that numba compiles the kernels (once)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from antislip.app import cli, first_run
from guards import HANG_GUARD


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_cold_cache_is_announced_on_a_terminal_only(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(first_run, "kernels_compiled", lambda: False)
    term, pipe = _Terminal(), io.StringIO()
    assert first_run.announce_compiling(term) and term.getvalue() == first_run.COMPILING + "\n"
    assert not first_run.announce_compiling(pipe) and pipe.getvalue() == ""
    quiet = _Terminal()
    assert not first_run.announce_compiling(quiet, quiet=True) and quiet.getvalue() == ""
    monkeypatch.setattr(first_run, "kernels_compiled", lambda: True)
    warm = _Terminal()
    assert not first_run.announce_compiling(warm) and warm.getvalue() == ""


def test_an_empty_cache_folder_reads_as_not_compiled(tmp_path: Path) -> None:
    # A fresh NUMBA_CACHE_DIR is the cache of a first run: nothing compiled (nothing is
    # compiled here either: the check reads the cache's index only).
    code = "from antislip.app.first_run import kernels_compiled; print(kernels_compiled())"
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=HANG_GUARD,
        check=False,
        env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)},
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False"]


def test_the_cache_reads_as_compiled_after_a_run(tmp_path: Path) -> None:
    assert cli.main(["learn", "--steps", "10", "--out", str(tmp_path / "o")]) == 0
    assert first_run.kernels_compiled()
