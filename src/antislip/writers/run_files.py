"""The files of one run: learning, tracking, open loop, and a record's figures.

Each function is the one writer of its record: ``antislip learn``, ``antislip track``,
``antislip simulate`` and the reproduction all write through it, so a run's files are the
same whoever asked for them. Atomic, no pickle ([`antislip.io`][]).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from antislip.io import save_figure, write_json, write_npz
from antislip.result import RunResult


def write_learning_files(run: RunResult, folder: str | os.PathLike[str]) -> dict[str, Path]:
    """Write a learning run as ``antislip learn`` does: run.npz and metrics.json (atomic).

    ``run.npz`` holds the series of ``antislip.experiments.learning.LEARNING_SERIES`` and
    the weights beside them; ``metrics.json`` the run's metrics with its settings under
    ``"config"``.
    """
    from antislip.experiments.learning import LEARNING_EXTRAS, LEARNING_SERIES

    out = Path(folder)
    arrays = {k: run.series[k] for k in LEARNING_SERIES}
    arrays.update({k: run.extras[k] for k in LEARNING_EXTRAS})
    return {
        "run": write_npz(out / "run.npz", arrays),
        "metrics": write_json(out / "metrics.json", {**run.metrics, "config": run.settings}),
    }


def write_tracking_files(
    run: RunResult,
    folder: str | os.PathLike[str],
    status: str,
    summary: dict[str, Any] | None = None,
) -> dict[str, Path]:
    """Write a tracking run as ``antislip track`` does: run.npz and metrics.json (atomic).

    ``run.npz`` holds the run's series and ``final_state``; ``metrics.json`` its ``status``
    line, the whole-run ``summary`` (its
    [`tracking_summary`][antislip.experiments.metrics.tracking_summary], computed when not
    given), the per-segment figures and the run's settings.
    """
    from antislip.experiments.metrics import segment_metrics, tracking_summary

    out = Path(folder)
    arrays = run.arrays()
    arrays["final_state"] = run.final_state
    record = {
        "status": status,
        "summary": tracking_summary(run) if summary is None else summary,
        "segments": segment_metrics(run),
        "config": run.config,
    }
    return {
        "run": write_npz(out / "run.npz", arrays),
        "metrics": write_json(out / "metrics.json", record),
    }


def write_open_loop_files(run: Any, folder: str | os.PathLike[str]) -> dict[str, Path]:
    """Write an open-loop simulation as ``antislip simulate`` does: run.npz (atomic)."""
    return {"run": write_npz(Path(folder) / "run.npz", run.arrays())}


def write_figures(figures: Mapping[str, Any], folder: str | os.PathLike[str]) -> list[Path]:
    """Save each ``{file name: figure}`` of a record into ``folder`` (PNG, atomic), in order."""
    out = Path(folder)
    return [save_figure(fig, out / name) for name, fig in figures.items()]


__all__ = [
    "write_figures",
    "write_learning_files",
    "write_open_loop_files",
    "write_tracking_files",
]
