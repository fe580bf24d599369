"""Compatibility path: ``antislip.slip`` is now :mod:`antislip.model.slip`.

Scripts written against the flat layout keep working: every name this module had is here,
except those the layout redesign retired (:data:`RETIRED`), which raise an
``AttributeError`` saying what replaced them. New code imports from
:mod:`antislip.model.slip` (or the top-level names of :mod:`antislip`).
"""

from antislip.model.slip import (
    P_B,
    P_D,
    P_FRICTION,
    P_I,
    P_IW,
    P_M,
    P_MC,
    P_R,
    PAPER,
    TRACTION,
    accelerations,
    coriolis_matrix,
    friction_term,
    input_matrix,
    mass_matrix,
    reduced_accelerations,
    wheel_speeds,
)

#: Names of the flat layout that the redesign retired (index constants of the old logs,
#: the four loops that became one kernel); see ``docs/api/compat.md``.
RETIRED: frozenset[str] = frozenset({})


def __getattr__(name: str) -> object:
    if name in RETIRED:
        raise AttributeError(
            f"antislip.slip.{name} was retired in the layout redesign: logs are read by "
            "series name (RunResult.series), and every closed loop runs in "
            "antislip.loops.kernel.run_loop"
        )
    raise AttributeError(f"module 'antislip.slip' has no attribute {name!r}")


__all__ = [
    "PAPER",
    "P_B",
    "P_D",
    "P_FRICTION",
    "P_I",
    "P_IW",
    "P_M",
    "P_MC",
    "P_R",
    "TRACTION",
    "accelerations",
    "coriolis_matrix",
    "friction_term",
    "input_matrix",
    "mass_matrix",
    "reduced_accelerations",
    "wheel_speeds",
]
