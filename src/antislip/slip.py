"""Compatibility path: ``antislip.slip`` is now :mod:`antislip.model.slip`.

Scripts written against the flat layout keep working; new code imports from
:mod:`antislip.model.slip` (or the top-level names of :mod:`antislip`).
"""

from antislip.model.slip import (
    accelerations,
    coriolis_matrix,
    friction_term,
    input_matrix,
    mass_matrix,
    reduced_accelerations,
    wheel_speeds,
)

__all__ = [
    "accelerations",
    "coriolis_matrix",
    "friction_term",
    "input_matrix",
    "mass_matrix",
    "reduced_accelerations",
    "wheel_speeds",
]
