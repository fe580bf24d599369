"""antislip: adaptive critic (DHP) anti-slip velocity control of a wheeled robot.

Implements and reproduces W.-S. Lin, L.-H. Chang, P.-C. Yang, "Adaptive critic anti-slip
control of wheeled autonomous robot": the slip model (Section 2), the DHP velocity controller
(Section 3) and the simulations of Section 4.
"""

from antislip._version import __version__
from antislip.model.params import VehicleParams
from antislip.model.plant import PlantConfig, Trajectory, simulate
from antislip.model.roads import (
    AntiSlipField,
    Polygon,
    Rectangle,
    constant_field,
    five_band_field,
    road,
)

__all__ = [
    "AntiSlipField",
    "PlantConfig",
    "Polygon",
    "Rectangle",
    "Trajectory",
    "VehicleParams",
    "__version__",
    "constant_field",
    "five_band_field",
    "road",
    "simulate",
]
