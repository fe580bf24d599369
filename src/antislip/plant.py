"""Compatibility path: ``antislip.plant`` is now :mod:`antislip.model.plant`.

Scripts written against the flat layout keep working; new code imports from
:mod:`antislip.model.plant` (or the top-level names of :mod:`antislip`).
"""

from antislip.model.plant import (
    PlantConfig,
    constant_torques,
    initial_state,
    parse_steps,
    read_torque_csv,
    simulate,
    stepped_torques,
    trajectory_from_states,
)

__all__ = [
    "PlantConfig",
    "constant_torques",
    "initial_state",
    "parse_steps",
    "read_torque_csv",
    "simulate",
    "stepped_torques",
    "trajectory_from_states",
]
