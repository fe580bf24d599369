"""Names defined once: slip variants, velocity controllers and run status.

Each is an enum whose values are the strings users write (``variant = "traction"``,
``--controller pi``); the compiled kernels use the integer :attr:`code` of each member.
"""

from __future__ import annotations

from enum import StrEnum


class Variant(StrEnum):
    """Reading of the slip model (``docs/reading-decisions.md``).

    ``paper`` is eq. (16) as printed; ``traction`` makes rho the share of a wheel's push
    that reaches the ground.
    """

    PAPER = "paper"
    TRACTION = "traction"

    @property
    def code(self) -> int:
        """Integer code of the variant in the compiled kernels."""
        return _VARIANT_CODES[self]


class Controller(StrEnum):
    """The built-in velocity controllers."""

    DHP = "dhp"
    FUZZY = "fuzzy"
    PI = "pi"

    @property
    def code(self) -> int:
        """Integer code of the controller in the compiled loop's dispatch."""
        return _CONTROLLER_CODES[self]


class Status(StrEnum):
    """How a run ended: all steps done, or stopped at the step where it diverged."""

    OK = "ok"
    DIVERGED = "diverged"


_VARIANT_CODES = {Variant.PAPER: 0, Variant.TRACTION: 1}
_CONTROLLER_CODES = {Controller.DHP: 0, Controller.FUZZY: 1, Controller.PI: 2}

#: The variant names, in their documented order.
VARIANTS: tuple[str, ...] = tuple(v.value for v in Variant)
#: The built-in controller names, in the order reports list them.
CONTROLLERS: tuple[str, ...] = ("fuzzy", "pi", "dhp")
