"""What a long run keeps in its output folder while it runs: checkpoints, the streamed log.

A long ``learn`` or ``track`` run ([`antislip.experiments.driver`][]) keeps a private folder
``.antislip-run`` inside its output folder: the checkpoint (every ``checkpoint_every`` steps
and at the first Ctrl-C), the files a resume reads back (the resolved scenario and the files
it refers to), a tracking run's log parts and, with ``full_log``, a learning run's every step
(``full_log.NNNNNN.npz``). The observers here write them at the chunk boundaries; the
experiments only compute. [`folder_setup`][] makes a learning run one into an output
folder, with resume; [`discard_run_dir`][] removes the private folder once the results are
in place.
Every file is written atomically ([`antislip.io`][]).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from antislip.errors import AntislipInputError
from antislip.experiments.driver import ChunkRun, Observer, checkpoint_grid, read_resume
from antislip.experiments.longrun import CHECKPOINT, FULL_LOG, RUN_DIR, LearnChunks, Setup
from antislip.experiments.longrun_checkpoint import checkpoint_members
from antislip.io import write_bytes, write_npz


def write_checkpoint(
    path: str | os.PathLike[str], arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]
) -> Path:
    """Write ``arrays`` and the JSON-able ``meta`` as a checkpoint at ``path`` (atomic).

    ``arrays`` must be numeric (float, int, bool); ``meta`` gets the format tag and version
    ([`checkpoint_members`][antislip.experiments.longrun_checkpoint.checkpoint_members]).
    """
    return write_npz(path, checkpoint_members(arrays, meta))


class CheckpointFiles(Observer):
    """Writes the run's checkpoint ``path`` every ``every`` steps and at a Ctrl-C (atomic),
    with the files a resume reads back (``inputs``, once; the run's ``pending_files``, if it
    has any, before the checkpoint that lists them); removes the run's private folder (the
    checkpoint's) if the run ends in an error before any checkpoint was written."""

    def __init__(
        self, path: Path, every: int, identity: str, inputs: dict[str, bytes] | None,
        extra: dict[str, Any] | None = None,
    ) -> None:  # fmt: skip
        self.path, self.work, self.every, self.identity = path, path.parent, every, identity
        self.inputs, self.extra = inputs or {}, extra or {}

    def write(self, run: ChunkRun, k: int) -> None:
        if self.inputs and not self.path.exists():  # what a resume reads back, first
            for name, data in self.inputs.items():
                write_bytes(self.work / name, data)
        pending = getattr(run, "pending_files", None)
        for name, arrays in (pending(k) if pending else {}).items():
            write_npz(self.work / name, arrays)
        snap, meta = run.snapshot(k)
        write_checkpoint(self.path, snap, {**meta, **self.extra, "identity": self.identity})

    def on_chunk(self, run: ChunkRun, k0: int, k: int) -> None:
        if self.every and k % self.every == 0 and k < run.steps:
            self.write(run, k)

    def on_interrupt(self, run: ChunkRun, k: int) -> None:
        self.write(run, k)

    def on_abort(self, run: ChunkRun, k: int) -> None:
        if not self.path.exists():  # nothing to resume from: leave no trace
            shutil.rmtree(self.work, ignore_errors=True)


class FullLogFiles(Observer):
    """Streams each chunk's full-rate log of a learning run to ``full_log.NNNNNN.npz``."""

    def __init__(self, work: Path) -> None:
        self.work = work

    def on_chunk(self, run: ChunkRun, k0: int, k: int) -> None:
        assert isinstance(run, LearnChunks)
        write_npz(self.work / f"{FULL_LOG}.{k0 // run.chunk:06d}.npz", run.last)


def fresh_run_dir(folder: str | os.PathLike[str]) -> Path:
    """The private folder of a run starting afresh in ``folder``, emptied of an older run's."""
    work = Path(folder) / RUN_DIR
    shutil.rmtree(work, ignore_errors=True)
    return work


def discard_run_dir(folder: str | os.PathLike[str]) -> None:
    """Remove the private folder of a run that ended (call once its results are in place)."""
    shutil.rmtree(Path(folder) / RUN_DIR, ignore_errors=True)


def folder_setup(
    folder: str | os.PathLike[str],
    identity: str = "",
    inputs: dict[str, bytes] | None = None,
    observers: Sequence[Observer] = (),
) -> Setup:
    """The ``setup`` of [`learn_streaming`][antislip.experiments.longrun.learn_streaming]
    that runs it into the output folder ``folder``, whose ``.antislip-run`` keeps the
    checkpoints and the streamed log.

    The run's [`LongRunOptions`][antislip.experiments.longrun.LongRunOptions] say how: a
    resume goes on from the checkpoint there (else the folder starts afresh), a checkpoint
    every ``checkpoint_every`` steps, the full log. The record's files are written by its
    one writer ([`antislip.writers.run_files.write_learning_files`][]).

    Parameters
    ----------
    folder : path
        The output folder: its ``.antislip-run`` keeps the checkpoint and the streamed log.
    identity : str
        What the run is (the resolved scenario's text): a resume refuses a checkpoint of
        another run.
    inputs : dict of str to bytes
        Files a resume needs (the scenario and the files it refers to), kept in the run's
        private folder until the run ends.
    observers : sequence of Observer
        More observers of the chunks (a progress bar), told after the files are written.
    """
    work = Path(folder) / RUN_DIR

    def setup(run: LearnChunks) -> tuple[int, list[Observer]]:
        opts = run.options
        k = 0
        full_log = opts.full_log
        if opts.resume:

            def restore(arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> int:
                saved = meta.get("full_log")
                if not isinstance(saved, bool):
                    raise ValueError(f"full_log = {saved!r} is not a bool")
                if opts.full_log and not saved:
                    raise AntislipInputError(
                        f"{folder}: the run was started without --full-log; a resume cannot "
                        "add it (its first chunks were not logged)"
                    )
                return run.restore(arrays, meta)

            k, meta = read_resume(work / CHECKPOINT, restore, run.layout, identity)
            full_log = meta["full_log"]  # as the run was started
        else:
            fresh_run_dir(folder)
        every = checkpoint_grid(opts.checkpoint_every, run.chunk)
        watch: list[Observer] = [
            CheckpointFiles(work / CHECKPOINT, every, identity, inputs, {"full_log": full_log})
        ]
        if full_log:
            watch.insert(0, FullLogFiles(work))
        return k, [*watch, *observers]

    return setup


__all__ = [
    "CheckpointFiles",
    "FullLogFiles",
    "discard_run_dir",
    "folder_setup",
    "fresh_run_dir",
    "write_checkpoint",
]
