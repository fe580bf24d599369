"""A sweep's files: the tidy table (CSV, and Parquet when pyarrow is there), its summary, plots.

The table ([`sweep_table`][antislip.experiments.sweep.sweep_table]) is one row a run: ``run`` (the
point's index), one column a grid key, ``task`` and the batch engine's metrics.
``runs.csv`` writes floats with ``repr`` (read back exactly), an empty cell for a metric
that does not exist for the run (NaN) and ``True``/``False`` for ``success``;
``runs.parquet`` holds the same columns typed, written only when `pyarrow` imports
(``pip install 'antislip[parquet]'``). ``summary.json`` gives the success rate, the
diverged count and [`stats`][antislip.experiments.study_summary.stats] of every metric,
overall and for each value of each grid key other than ``seed``; the figures show the
main metrics' distribution per value of each such key (a histogram when only seeds vary).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from antislip.experiments.study import RunTable
from antislip.experiments.study_summary import stats
from antislip.experiments.sweep import SweepResult

#: The metrics summarized and plotted, per task, with their units.
MAIN_METRICS = {
    "simulation1": {"rms_v_error": "m/s", "rms_omega_error": "rad/s", "weights_settled_step": ""},
    "tracking": {
        "max_path_deviation": "m", "rms_v_error": "m/s", "rms_omega_error": "rad/s",
        "max_abs_torque": "N m",
    },
}  # fmt: skip
#: A grid key with more values than this gets no per-value summary or figure.
MAX_GROUPS = 30


def _cell(v: Any) -> str:
    if isinstance(v, float | np.floating):
        return "" if not math.isfinite(float(v)) else repr(float(v))
    if isinstance(v, np.bool_ | bool):
        return str(bool(v))
    if isinstance(v, np.integer):
        return str(int(v))
    return str(v)


def table_csv(cols: dict[str, np.ndarray]) -> str:
    """The table as CSV text (header: the column names; empty cell for NaN), as
    [`to_csv`][antislip.experiments.study.RunTable.to_csv] writes it."""
    if not cols:
        return "\n"
    return RunTable(cols).to_csv()


def parquet_bytes(cols: dict[str, np.ndarray]) -> bytes | None:
    """The table as Parquet bytes if pyarrow imports; None when it does not."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    table = pa.table({k: pa.array(v.tolist()) for k, v in cols.items()})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return bytes(sink.getvalue().to_pybytes())


def _groups(result: SweepResult) -> dict[str, dict[str, np.ndarray]]:
    """Grid key -> value label -> row mask, for the keys (not ``seed``) worth a group."""
    out: dict[str, dict[str, np.ndarray]] = {}
    points = result.plan.grid.points()
    for key, values in zip(result.plan.grid.keys, result.plan.grid.values, strict=True):
        if key == "seed" or not 1 < len(values) <= MAX_GROUPS:
            continue
        col = [p[key] for p in points]
        out[key] = {_cell(v): np.array([c == v for c in col]) for v in values}
    return out


def _part(cols: dict[str, np.ndarray], mask: np.ndarray, metrics: dict[str, str]) -> dict:
    n = int(mask.sum())
    # Success is Simulation 1's criterion (RMS errors after step 3000): its runs only.
    sim1 = mask & (cols["task"] == "simulation1")
    return {
        "runs": n,
        "success_rate": float(np.mean(cols["success"][sim1])) if sim1.any() else None,
        "diverged": int(np.sum(cols["status"][mask] != -1)),
        "metrics": {m: stats(np.asarray(cols[m][mask], dtype=float)) for m in metrics},
    }


def summarize_sweep(result: SweepResult) -> dict[str, Any]:
    """Success, divergence and metric statistics, overall and per value of each grid key."""
    cols = result.batch.table()
    metrics = _metrics(result)
    everything = np.ones(len(result.plan.points), dtype=bool)
    out = _part(cols, everything, metrics)
    out["by_key"] = {
        key: {label: _part(cols, mask, metrics) for label, mask in groups.items()}
        for key, groups in _groups(result).items()
    }
    return out


def _metrics(result: SweepResult) -> dict[str, str]:
    merged: dict[str, str] = {}
    for task in dict.fromkeys(result.plan.tasks):
        merged.update(MAIN_METRICS[task])
    return merged


def sweep_figures(result: SweepResult) -> dict[str, Any]:
    """One figure a main metric and grid key (box plots per value), or a histogram each,
    by file name ([`antislip.writers.study_files`][] saves them)."""
    from antislip.experiments import plotting

    cols = result.batch.table()
    groups = _groups(result) or {"": {"all runs": np.ones(len(result.plan.points), dtype=bool)}}
    figs: dict[str, Any] = {}
    n = len(result.plan.points)
    for m, unit in _metrics(result).items():
        label = f"{m} [{unit}]" if unit else m
        for key, masks in groups.items():
            data = {g: np.asarray(cols[m][mask], dtype=float) for g, mask in masks.items()}
            fig = plotting.plot_distribution(
                data, label, kind="box" if key else "hist",
                title=f"sweep of {n} runs: {m}" + (f" by {key}" if key else ""),
            )  # fmt: skip
            figs[f"sweep_{m}" + (f"_by_{key.replace('.', '_')}" if key else "") + ".png"] = fig
    return figs


def sweep_summary_file(result: SweepResult) -> dict[str, Any]:
    """The content of a sweep's ``summary.json``: no wall time, no runner, so the same
    sweep gives the same file wherever it ran."""
    return {"sweep": result.plan.description, "summary": summarize_sweep(result)}


def summary_line(result: SweepResult, summary: dict[str, Any] | None = None) -> str:
    """One line: runs, success rate, diverged, chunks run and skipped, runner, wall time."""
    s = summary or summarize_sweep(result)
    rate = "n/a" if s["success_rate"] is None else f"{100 * s['success_rate']:.1f} %"
    task = "/".join(dict.fromkeys(result.plan.tasks))
    return (
        f"sweep: {s['runs']} {task} runs, success {rate}, diverged {s['diverged']}; "
        f"{result.ran_chunks} chunks run, {result.skipped_chunks} kept from before; "
        f"{result.runner}; {result.seconds:.1f} s"
    )


__all__ = [
    "MAIN_METRICS",
    "summarize_sweep",
    "summary_line",
    "parquet_bytes",
    "sweep_figures",
    "sweep_summary_file",
    "table_csv",
]
