"""The files of a study: a Monte Carlo study, a sweep, the benchmark suite.

Each function is the one writer of its record type; the experiments build what goes in
(tables, summaries, figures by file name) and return it, and never write. Atomic, no
pickle ([`antislip.io`][]).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from antislip.io import check_writable_dir, write_bytes, write_json, write_text
from antislip.writers.run_files import write_figures

if TYPE_CHECKING:
    from antislip.experiments.montecarlo import StudyResult
    from antislip.experiments.suite import SuiteResult
    from antislip.experiments.sweep import SweepResult


def write_montecarlo_files(
    result: StudyResult, folder: str | os.PathLike[str], summary: dict[str, Any] | None = None
) -> list[Path]:
    """A Monte Carlo study's files: ``runs.csv``, ``summary.json`` and one figure a metric.

    ``summary`` is [`summarize`][antislip.experiments.study_summary.summarize] of the
    result (computed when not given). ``summary.json`` holds no wall time: the same study
    gives the same file (the time is printed).
    """
    from antislip.experiments.study_summary import figures, summarize

    out = check_writable_dir(folder)
    s = summarize(result) if summary is None else summary
    paths = [
        write_text(out / "runs.csv", result.to_csv()),
        write_json(out / "summary.json", {"config": result.config, "summary": s}),
    ]
    return paths + write_figures(figures(result), out)


def write_parquet(cols: dict[str, Any], path: str | os.PathLike[str]) -> Path | None:
    """Write a table as Parquet (atomically) if pyarrow imports; None when it does not."""
    from antislip.experiments.sweep_report import parquet_bytes

    data = parquet_bytes(cols)
    return None if data is None else write_bytes(path, data)


def write_sweep_files(
    result: SweepResult, folder: str | os.PathLike[str], figures: bool = True
) -> list[Path]:
    """A sweep's files: ``runs.csv``, ``runs.parquet`` (with pyarrow), ``summary.json`` and
    the figures ([`antislip.experiments.sweep_report`][])."""
    from antislip.experiments.sweep_report import sweep_figures, sweep_summary_file

    out = Path(folder)
    table = result.table
    paths = [table.save(out / "runs.csv")]
    parquet = write_parquet(dict(table.columns), out / "runs.parquet")
    if parquet is not None:
        paths.append(parquet)
    paths.append(write_json(out / "summary.json", sweep_summary_file(result)))
    if figures:
        paths += write_figures(sweep_figures(result), out)
    return paths


def write_suite_files(
    result: SuiteResult,
    folder: str | os.PathLike[str],
    *,
    command: str = "antislip suite",
    figures: bool = True,
    grip_map: Callable[[str], Any] | None = None,
    path_xy: Callable[[str], Any] | None = None,
    notes: Sequence[str] = (),
) -> list[Path]:
    """The suite's files: ``leaderboard.csv``, ``SUITE.md`` and (optionally) the figures.

    ``grip_map(name)`` and ``path_xy(name)`` give a scenario's map shading and reference path
    for its figure; ``notes`` are lines SUITE.md adds (controllers left out and why).
    """
    from antislip.experiments.suite_report import leaderboard_csv, suite_figures, suite_markdown

    out = Path(folder)
    written = [
        write_text(out / "leaderboard.csv", leaderboard_csv(result)),
        write_text(out / "SUITE.md", suite_markdown(result, command, notes)),
    ]
    if figures:
        written += write_figures(suite_figures(result, grip_map, path_xy), out)
    return written


__all__ = [
    "write_montecarlo_files",
    "write_parquet",
    "write_suite_files",
    "write_sweep_files",
]
