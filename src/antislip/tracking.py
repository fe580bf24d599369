"""Compatibility path: ``antislip.tracking`` is now :mod:`antislip.experiments.tracking`.

Scripts written against the flat layout keep working; new code imports from
:mod:`antislip.experiments.tracking` (or the top-level names of :mod:`antislip`).
"""

from antislip.experiments.tracking import (
    CONTROLLER_CODES,
    LOG_COLUMNS,
    N_LOG,
    VC_DHP,
    VC_FUZZY,
    VC_PI,
    TrackingConfig,
    TrackingResult,
    VelocityControllerSpec,
    controller_by_name,
    dhp_controller_spec,
    fuzzy_controller,
    path_deviation,
    path_point,
    pi_controller,
    track,
    velocity_response,
)

__all__ = [
    "CONTROLLER_CODES",
    "LOG_COLUMNS",
    "N_LOG",
    "TrackingConfig",
    "TrackingResult",
    "VC_DHP",
    "VC_FUZZY",
    "VC_PI",
    "VelocityControllerSpec",
    "controller_by_name",
    "dhp_controller_spec",
    "fuzzy_controller",
    "path_deviation",
    "path_point",
    "pi_controller",
    "track",
    "velocity_response",
]
