"""Compatibility path: ``antislip.controller`` is now :mod:`antislip.control.dhp_controller`.

Scripts written against the flat layout keep working; new code imports from
:mod:`antislip.control.dhp_controller` (or the top-level names of :mod:`antislip`).
"""

from antislip.control.dhp_controller import (
    DHPController,
    DHPSettings,
    initial_state,
)

__all__ = [
    "DHPController",
    "DHPSettings",
    "initial_state",
]
