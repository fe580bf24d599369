"""Compatibility path: ``antislip.params`` is now :mod:`antislip.model.params`.

Scripts written against the flat layout keep working: every name this module had is here,
except those the layout redesign retired (:data:`RETIRED`), which raise an
``AttributeError`` saying what replaced them. New code imports from
:mod:`antislip.model.params` (or the top-level names of :mod:`antislip`).
"""

from antislip.model.params import (
    N_PACKED,
    P_B,
    P_CAP_L,
    P_CAP_R,
    P_D,
    P_FRICTION,
    P_I,
    P_IW,
    P_M,
    P_MC,
    P_R,
    VARIANTS,
    VehicleParams,
    variant_code,
)

#: Names of the flat layout that the redesign retired (index constants of the old logs,
#: the four loops that became one kernel); see ``docs/api/compat.md``.
RETIRED: frozenset[str] = frozenset({})


def __getattr__(name: str) -> object:
    if name in RETIRED:
        raise AttributeError(
            f"antislip.params.{name} was retired in the layout redesign: logs are read by "
            "series name (RunResult.series), and every closed loop runs in "
            "antislip.loops.kernel.run_loop"
        )
    raise AttributeError(f"module 'antislip.params' has no attribute {name!r}")


__all__ = [
    "N_PACKED",
    "P_B",
    "P_CAP_L",
    "P_CAP_R",
    "P_D",
    "P_FRICTION",
    "P_I",
    "P_IW",
    "P_M",
    "P_MC",
    "P_R",
    "VARIANTS",
    "VehicleParams",
    "variant_code",
]
