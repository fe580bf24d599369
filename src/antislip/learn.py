"""Compatibility path: ``antislip.learn`` is now :mod:`antislip.experiments.learning`.

Scripts written against the flat layout keep working; new code imports from
:mod:`antislip.experiments.learning` (or the top-level names of :mod:`antislip`).
"""

from antislip.experiments.learning import (
    LearningRun,
    learning_metrics,
    run_learning,
    simulation1,
    simulation1_commands,
    velocity_learning_loop,
    weights_settled_step,
)

__all__ = [
    "LearningRun",
    "learning_metrics",
    "run_learning",
    "simulation1",
    "simulation1_commands",
    "velocity_learning_loop",
    "weights_settled_step",
]
