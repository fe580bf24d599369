"""Compatibility path: ``antislip.roads`` is now :mod:`antislip.model.roads`.

Scripts written against the flat layout keep working: every name this module had is here,
except those the layout redesign retired (:data:`RETIRED`), which raise an
``AttributeError`` saying what replaced them. New code imports from
:mod:`antislip.model.roads` (or the top-level names of :mod:`antislip`).
"""

from antislip.model.roads import (
    F_HEADER,
    FIVE_BAND_EDGES,
    ROAD_ZONE_VALUES,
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

#: Names of the flat layout that the redesign retired (index constants of the old logs,
#: the four loops that became one kernel); see ``docs/api/compat.md``.
RETIRED: frozenset[str] = frozenset({})


def __getattr__(name: str) -> object:
    if name in RETIRED:
        raise AttributeError(
            f"antislip.roads.{name} was retired in the layout redesign: logs are read by "
            "series name (RunResult.series), and every closed loop runs in "
            "antislip.loops.kernel.run_loop"
        )
    raise AttributeError(f"module 'antislip.roads' has no attribute {name!r}")


__all__ = [
    "AntiSlipField",
    "FIVE_BAND_EDGES",
    "F_HEADER",
    "Polygon",
    "ROAD_ZONE_VALUES",
    "Rectangle",
    "constant_field",
    "contacts_from_heading",
    "field_value",
    "five_band_field",
    "parse_road",
    "road",
    "wheel_contacts",
]
