"""The reproduction's folder: figures, metrics.json, REPORT.md and its manifest.

``antislip reproduce --out DIR`` (and ``make reproduce``) calls [`reproduce`][]: the run
([`antislip.experiments.reproduce.run_reproduction`][], which returns its record) and this
module's writer. Files are built in a fresh staging folder and moved into DIR only when all
of them exist, metrics.json and REPORT.md last, so an interrupted run never looks complete.

A rerun into the same folder removes what the previous run wrote and this one does not
write again, and nothing else: every run records the files it wrote in ``manifest.json``
(`MANIFEST`), and only files named there are ever removed. A folder or file the user
made in DIR is never touched, and a manifest that names a path outside DIR (``..``, an
absolute path, a path through a symbolic link) has that entry ignored.
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from antislip.errors import AntislipInputError
from antislip.experiments.report import render_report
from antislip.experiments.reproduce import (
    ReproduceConfig,
    Reproduction,
    reproduction_figures,
    run_reproduction,
)
from antislip.io import check_writable_dir, write_json, write_text
from antislip.writers.run_files import write_figures, write_learning_files

#: The list of files a reproduction wrote into its folder (paths relative to it).
MANIFEST = "manifest.json"
MANIFEST_FORMAT = "antislip-reproduce-manifest"
#: A manifest larger than this [bytes] is not one of ours and is ignored.
MANIFEST_MAX_BYTES = 1 << 20
#: Written last: their presence means the folder holds one complete run.
COMPLETION_FILES = ("metrics.json", "REPORT.md")


def _inside(target: Path, rel: object) -> Path | None:
    """``target / rel`` when ``rel`` is a plain relative path with no link on the way.

    None for anything else: not a string, empty, absolute, with ``..``, ``.`` or empty
    parts, a backslash or NUL, or a folder on the way that is a symbolic link or not a
    folder. The last part itself may be anything (the caller looks at it with lstat).
    """
    if not isinstance(rel, str) or not rel or "\\" in rel or "\x00" in rel:
        return None
    parts = rel.split("/")
    if rel.startswith("/") or any(p in ("", ".", "..") for p in parts):
        return None
    cur = target
    for part in parts[:-1]:
        cur = cur / part
        try:
            mode = os.lstat(cur).st_mode
        except FileNotFoundError:
            continue  # not there yet: nothing below it exists either
        except OSError:
            return None
        if not stat.S_ISDIR(mode):
            return None
    return cur / parts[-1]


def _read_manifest(target: Path) -> tuple[list[str], list[str]] | None:
    """(files, folders) a previous run recorded, ([], []) for none, None if unreadable."""
    path = target / MANIFEST
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return [], []
    except OSError:
        return None
    if not stat.S_ISREG(st.st_mode) or st.st_size > MANIFEST_MAX_BYTES:
        return None
    try:
        flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
        with os.fdopen(os.open(path, flags), "rb") as fh:
            data = json.loads(fh.read(MANIFEST_MAX_BYTES + 1))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT:
        return None
    files, folders = data.get("files"), data.get("folders")
    return (
        [f for f in files if isinstance(f, str)] if isinstance(files, list) else [],
        [f for f in folders if isinstance(f, str)] if isinstance(folders, list) else [],
    )


def _write_manifest(target: Path, files: set[str], folders: set[str]) -> None:
    write_json(
        target / MANIFEST,
        {
            "format": MANIFEST_FORMAT,
            "version": 1,
            "files": sorted(files),
            "folders": sorted(folders),
        },
    )


def _lmode(path: Path) -> int | None:
    try:
        return os.lstat(path).st_mode
    except OSError:
        return None


def _install(stage: Path, target: Path, say: Callable[[str], None]) -> None:
    """Move the staged files into ``target``; remove only the previous run's stale files."""
    files = {p.relative_to(stage).as_posix() for p in stage.rglob("*") if p.is_file()}
    folders = {p.relative_to(stage).as_posix() for p in stage.rglob("*") if p.is_dir()}
    # Check every destination before anything is removed or moved.
    for rel in sorted(files | folders | {MANIFEST}):
        dest = _inside(target, rel)
        mode = None if dest is None else _lmode(dest)
        if dest is None or (
            mode is not None and (stat.S_ISDIR(mode) != (rel in folders) or stat.S_ISLNK(mode))
        ):
            raise AntislipInputError(
                f"output folder {str(target)!r}: {rel!r} is in the way (a link, or a file where"
                " a folder belongs or the reverse); move it away and rerun"
            )
    old = _read_manifest(target)
    if old is None:
        say(f"{target / MANIFEST} is not a manifest this program wrote: no old file removed")
        old = ([], [])
    old_files, old_folders = set(old[0]), set(old[1])
    created = {d for d in folders if _lmode(target / d) is None}
    own_folders = created | (old_folders & folders)
    # Record first what may be left here, so an interrupted install is cleaned up next time.
    _write_manifest(target, old_files | files, old_folders | own_folders)
    for rel in sorted((old_files - files) | (set(COMPLETION_FILES) & files)):
        dest = _inside(target, rel)
        mode = None if dest is None else _lmode(dest)
        if dest is not None and mode is not None and stat.S_ISREG(mode):
            try:
                dest.unlink()
            except OSError as exc:
                say(f"could not remove the stale file {dest}: {exc.strerror or exc}")
    for rel in sorted(folders, key=lambda r: r.count("/")):
        (target / rel).mkdir(exist_ok=True)
    for rel in sorted(files, key=lambda r: (r in COMPLETION_FILES, r)):
        os.replace(stage / rel, target / rel)
    for rel in sorted(old_folders - folders, key=lambda r: -r.count("/")):
        dest = _inside(target, rel)
        mode = None if dest is None else _lmode(dest)
        if dest is not None and mode is not None and stat.S_ISDIR(mode):
            try:
                dest.rmdir()  # only when empty: a user's file keeps its folder
            except OSError:
                own_folders.add(rel)
    _write_manifest(target, files, own_folders)


def _to_terminal(msg: str) -> None:
    """A progress line on stderr, when stderr is a terminal: a log or a pipe gets the
    result, or on a failure its one line, and nothing else."""
    err = sys.stderr
    if err is not None and getattr(err, "isatty", lambda: False)():
        print(msg, file=err, flush=True)


def write_reproduction(
    record: Reproduction, folder: str | os.PathLike[str], say: Callable[[str], None]
) -> None:
    """The reproduction record's files in ``folder`` (a stage): Simulation 1's run files and
    weights, the figures, metrics.json and REPORT.md."""
    stage = Path(folder)
    if record.sim1 is not None and record.controller is not None:
        write_learning_files(record.sim1, stage / "sim1")
        record.controller.save(stage / "sim1" / "weights.npz")
    say("writing figures")
    write_figures(reproduction_figures(record.sim1, record.sim2), stage)
    write_json(stage / "metrics.json", record.metrics)
    write_text(stage / "REPORT.md", render_report(record.metrics))


def reproduce(
    out: str | Path,
    cfg: ReproduceConfig | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run Simulations 1-3 and write figures, metrics.json and REPORT.md into ``out``.

    Also writes ``manifest.json``, the list of the files written; a rerun into ``out``
    removes the files of the previous run's manifest that it does not write again, and
    nothing else. Returns the metrics.
    """
    cfg = cfg or ReproduceConfig()
    say = progress or _to_terminal
    target = check_writable_dir(out)
    stage = Path(tempfile.mkdtemp(prefix=".incomplete-", dir=target))
    t0 = time.perf_counter()
    try:
        record = run_reproduction(cfg, say)
        write_reproduction(record, stage, say)
        _install(stage, target, say)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    say(f"done in {time.perf_counter() - t0:.1f} s: {target / 'REPORT.md'}")
    return record.metrics


__all__ = [
    "COMPLETION_FILES",
    "MANIFEST",
    "MANIFEST_FORMAT",
    "reproduce",
    "write_reproduction",
]
