"""``antislip learn`` and ``antislip track`` as long runs: in chunks, checkpointed,
resumable, Ctrl-C and SIGTERM safe.

Both run through the one chunk driver ([`antislip.experiments.driver`][]): learning in
[`antislip.experiments.longrun.learn_streaming`][], tracking in
[`antislip.experiments.tracking.track`][]. This module ties them to a resolved scenario and
its result folder: what a resume reads back (the scenario and the files it refers to, kept
in the run's private folder ``.antislip-run``), how a resume checks that it continues the
same run, a progress bar on a terminal, and the line the command reports. The files are
written by [`antislip.writers`][] (the run's checkpoints by its
[`run_folder`][antislip.writers.run_folder] observers, the record by its
[`run_files`][antislip.writers.run_files] writer).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

from antislip.app.schema import COPIED_NAMES, SCENARIO_FILE, SIMULATION1_COMMANDS, LearnSpec
from antislip.app.schema import Scenario as Scenario
from antislip.errors import AntislipInputError

TYPE_CHECKING = False
if TYPE_CHECKING:
    from antislip.experiments.longrun import LongRunOptions, StreamedRun


def add_long_run_args(lrn: argparse.ArgumentParser, full_log: bool = True) -> None:
    """The flags of ``antislip learn`` (and ``track``, without ``--full-log``: it keeps
    every step) that say how a run is carried out, not what it is."""
    lrn.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the run whose output folder is DIR from its last checkpoint "
        "(after a kill or Ctrl-C), with the scenario it was started with",
    )
    lrn.add_argument(
        "--checkpoint-every",
        type=int,
        metavar="N",
        help="write a checkpoint every N steps, rounded up to whole chunks (of 65536 steps "
        "for learn, 8192 for track; default 4194304; 0: only at Ctrl-C)",
    )
    lrn.add_argument(
        "--quiet", action="store_true", help="no progress bar (it shows on a terminal only)"
    )
    if not full_log:
        return
    lrn.add_argument(
        "--full-log",
        action="store_true",
        help="also stream every step of every series to full_log.NNNNNN.npz (run.npz keeps "
        "at most 20000 rows a series)",
    )


class LearnOutcome(NamedTuple):
    """Exit code and report of a learn run (the runner prints it once files are in place)."""

    code: int
    report: str


def resume_scenario(folder: str, overrides: dict[str, object]) -> Scenario:
    """The scenario of the run whose checkpoint is in ``folder`` (``--resume DIR``).

    Flags given beside ``--resume`` must not change it (an error naming the folder if they
    do): a resume continues a run, it does not start another.
    """
    from antislip.app.resolve import load_scenario
    from antislip.experiments.longrun import RUN_DIR

    base = Path(folder)
    saved = base / RUN_DIR / SCENARIO_FILE
    if not saved.is_file():
        raise AntislipInputError(f"{folder}: no run to resume (no {RUN_DIR}/{SCENARIO_FILE})")
    out = overrides.pop("output.folder", None)
    if out is not None and Path(str(out)).resolve() != base.resolve():
        raise AntislipInputError(f"--out {out} is not the folder being resumed ({folder})")
    where = {"output.folder": str(base)}
    scn = load_scenario(saved, where)
    if overrides and load_scenario(saved, {**overrides, **where}).to_toml() != scn.to_toml():
        raise AntislipInputError(
            f"{folder}: the flags given change the scenario of the run being resumed "
            f"({', '.join(sorted(overrides))}); give --resume alone"
        )
    return scn


def _identity(scn: Scenario, stage: Path) -> tuple[str, dict[str, bytes]]:
    """What the run is (its resolved scenario but its output folder, and the files it refers
    to) and the files a resume reads back."""
    files = {
        n: (stage / n).read_bytes()
        for n in (SCENARIO_FILE, *COPIED_NAMES.values())
        if (stage / n).is_file()
    }
    h = hashlib.sha256(dataclasses.replace(scn, output="").to_toml(relative_to=stage).encode())
    for name, data in sorted(files.items()):
        if name == SCENARIO_FILE:
            continue
        h.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    return h.hexdigest(), files


def progress_observer(label: str, quiet: bool) -> Any:
    """The chunk driver's progress bar of a long run: on a terminal (stderr), unless
    ``quiet``; a log or a pipe gets nothing."""
    from antislip.experiments.driver import Progress
    from antislip.experiments.progress import ProgressBar

    return Progress(ProgressBar(label, enabled=False if quiet else None, unit="steps"))


def run_learn(
    scn: Scenario,
    stage: Path,
    out: Path,
    controller: Any,
    options: LongRunOptions | None = None,
    quiet: bool = False,
) -> StreamedRun:
    """Run a learn scenario streamed into ``stage`` (result folder ``out``).

    ``controller`` is the DHP controller the scenario starts from (its state advances);
    a progress bar shows on a terminal unless ``quiet``.
    """
    from antislip.app.inputs import read_command_csv
    from antislip.experiments.longrun import (
        LongRunOptions,
        learn_streaming,
        simulation1_source,
        stepped_source,
    )
    from antislip.writers.run_folder import folder_setup

    lrn = scn.learn or LearnSpec()
    cfg = scn.plant_config()
    if lrn.commands == SIMULATION1_COMMANDS:
        source = simulation1_source(cfg.T)
    else:
        source = stepped_source(read_command_csv(lrn.commands), cfg.T)
    identity, files = _identity(scn, stage.resolve())
    opts = options or LongRunOptions()
    settings = {
        "settings": controller.settings.to_dict(),
        "vehicle": controller.params.to_dict(),
        "T": cfg.T,
        "substeps": cfg.substeps,
        "variant": cfg.variant,
        "faults": scn.faults.to_dict(),
        "road": cfg.road.to_dict(),
        "seed": controller.seed,
        "k0": 0,
        "decimation": lrn.decimation,
    }
    setup = folder_setup(out, identity, files, [progress_observer("learn", quiet)])
    return learn_streaming(
        controller, cfg, lrn.steps, source, faults=scn.faults, decimation=lrn.decimation,
        options=opts, settings=settings, setup=setup,
    )  # fmt: skip


def write_learn(res: StreamedRun, controller: Any, stage: Path, out: Path) -> LearnOutcome:
    """The learning record's files: run.npz and metrics.json (its one writer), the full log
    streamed so far, weights.npz and, of a finished run, the figures. Exit codes: 0 done,
    3 diverged, 130 interrupted (Ctrl-C; a checkpoint is kept for ``--resume``)."""
    from antislip.app.exits import EXIT_DIVERGED, EXIT_INTERRUPTED
    from antislip.experiments.longrun import full_log_parts
    from antislip.writers.run_files import write_figures, write_learning_files

    write_learning_files(res.run, stage)
    for part in full_log_parts(out):  # linked: a long run's full log is large
        _link_or_copy(part, stage / part.name)
    controller.save(stage / "weights.npz")
    m = res.run.metrics
    if res.ending == "interrupted":
        return LearnOutcome(
            EXIT_INTERRUPTED,
            f"{m['status']}; wrote what was done to {out} (continue with --resume {out})",
        )
    if res.ending != "ok":  # figures only of a run that finished
        return LearnOutcome(EXIT_DIVERGED, f"{m['status']}; wrote what was logged to {out}")
    from antislip.experiments.plotting import learning_figures

    write_figures(learning_figures(res.run), stage)

    def num(x: float | None, unit: str) -> str:
        return "n/a (run shorter than 3000 steps)" if x is None else f"{x:.4g} {unit}"

    return LearnOutcome(
        0,
        f"seed {m['seed']}: {m['status']}, RMS after step 3000: v {num(m['rms_v_error'], 'm/s')}, "
        f"omega {num(m['rms_omega_error'], 'rad/s')}; weights settled at step "
        f"{m['weights_settled_step']}; success={m['success']}; wrote {out}",
    )


def _link_or_copy(src: Path, dst: Path) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copyfile(src, dst)


def track_long(
    scn: Scenario, stage: Path, out: Path, options: LongRunOptions | None, quiet: bool = False
) -> dict[str, Any]:
    """The keyword arguments of [`track`][antislip.experiments.tracking.track] that make a
    tracking run of ``scn`` a long run into ``out``: chunks, checkpoints in
    ``out/.antislip-run``, the first Ctrl-C, ``resume`` from the checkpoint there, a
    progress bar on a terminal unless ``quiet``."""
    from antislip.experiments.driver import checkpoint_grid, read_resume
    from antislip.experiments.longrun import CHECKPOINT, RUN_DIR, LongRunOptions
    from antislip.experiments.tracking import TRACK_CHUNK, TrackChunks
    from antislip.writers.run_folder import CheckpointFiles, fresh_run_dir

    opts = options or LongRunOptions()
    identity, files = _identity(scn, stage.resolve())
    work = out / RUN_DIR
    every = checkpoint_grid(opts.checkpoint_every, TRACK_CHUNK)
    resume: Callable[[TrackChunks], int] | None = None
    if opts.resume:

        def resume(run: TrackChunks) -> int:
            def restore(arrays: Any, meta: Any) -> int:
                return run.restore(arrays, meta, work)

            return read_resume(work / CHECKPOINT, restore, run.layout, identity)[0]
    else:
        fresh_run_dir(out)
    observers = [
        CheckpointFiles(work / CHECKPOINT, every, identity, files),
        progress_observer("track", quiet),
    ]
    return {"chunk": TRACK_CHUNK, "observers": observers, "resume": resume, "graceful": True}


__all__ = [
    "LearnOutcome",
    "add_long_run_args",
    "progress_observer",
    "resume_scenario",
    "run_learn",
    "track_long",
    "write_learn",
]
