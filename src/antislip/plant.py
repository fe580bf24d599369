"""Compatibility path: ``antislip.plant`` is now :mod:`antislip.model.plant`.

Scripts written against the flat layout keep working: every name this module had is here,
except those the layout redesign retired (:data:`RETIRED`), which raise an
``AttributeError`` saying what replaced them. New code imports from
:mod:`antislip.model.plant` (or the top-level names of :mod:`antislip`).
"""

from antislip.model.plant import (
    N_STATE,
    PlantConfig,
    Trajectory,
    constant_torques,
    initial_state,
    parse_steps,
    read_torque_csv,
    simulate,
    stepped_torques,
    trajectory_from_states,
)

#: Names of the flat layout that the redesign retired (index constants of the old logs,
#: the four loops that became one kernel); see ``docs/api/compat.md``.
RETIRED: frozenset[str] = frozenset({})


def __getattr__(name: str) -> object:
    if name in RETIRED:
        raise AttributeError(
            f"antislip.plant.{name} was retired in the layout redesign: logs are read by "
            "series name (RunResult.series), and every closed loop runs in "
            "antislip.loops.kernel.run_loop"
        )
    raise AttributeError(f"module 'antislip.plant' has no attribute {name!r}")


__all__ = [
    "N_STATE",
    "PlantConfig",
    "Trajectory",
    "constant_torques",
    "initial_state",
    "parse_steps",
    "read_torque_csv",
    "simulate",
    "stepped_torques",
    "trajectory_from_states",
]
