"""Compatibility path: ``antislip.roads`` is now :mod:`antislip.model.roads`.

Scripts written against the flat layout keep working; new code imports from
:mod:`antislip.model.roads` (or the top-level names of :mod:`antislip`).
"""

from antislip.model.roads import (
    AntiSlipField,
    Polygon,
    Rectangle,
    constant_field,
    contacts_from_heading,
    field_value,
    five_band_field,
    parse_road,
    road,
    wheel_contacts,
)

__all__ = [
    "AntiSlipField",
    "Polygon",
    "Rectangle",
    "constant_field",
    "contacts_from_heading",
    "field_value",
    "five_band_field",
    "parse_road",
    "road",
    "wheel_contacts",
]
