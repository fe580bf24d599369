"""Compatibility path: ``antislip.batch`` is now :mod:`antislip.experiments.batch`.

Scripts written against the flat layout keep working; new code imports from
:mod:`antislip.experiments.batch` (or the top-level names of :mod:`antislip`).
"""

from antislip.experiments.batch import (
    N_SUMMARY,
    TASKS,
    BatchResult,
    BatchRun,
    BatchSummary,
    batch_kernel,
    dhp_controller,
    run_batch,
    simulation1_batch,
    simulation1_runs,
)

__all__ = [
    "N_SUMMARY",
    "TASKS",
    "BatchResult",
    "BatchRun",
    "BatchSummary",
    "batch_kernel",
    "dhp_controller",
    "run_batch",
    "simulation1_batch",
    "simulation1_runs",
]
