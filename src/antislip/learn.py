"""Compatibility path: ``antislip.learn`` is now :mod:`antislip.experiments.learning`.

Scripts written against the flat layout keep working; new code imports from
:mod:`antislip.experiments.learning` (or the top-level names of :mod:`antislip`).
"""

from antislip.experiments.learning import (
    learning_metrics,
    run_learning,
    run_status,
    simulation1,
    simulation1_commands,
    weights_settled_step,
    write_learning_files,
)

__all__ = [
    "learning_metrics",
    "run_learning",
    "run_status",
    "simulation1",
    "simulation1_commands",
    "weights_settled_step",
    "write_learning_files",
]
