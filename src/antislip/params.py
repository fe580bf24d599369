"""Compatibility path: ``antislip.params`` is now :mod:`antislip.model.params`.

Scripts written against the flat layout keep working; new code imports from
:mod:`antislip.model.params` (or the top-level names of :mod:`antislip`).
"""

from antislip.model.params import (
    VehicleParams,
    variant_code,
)

__all__ = [
    "VehicleParams",
    "variant_code",
]
