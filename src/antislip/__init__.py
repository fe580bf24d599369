"""antislip: adaptive critic (DHP) anti-slip velocity control of a wheeled robot.

Implements and reproduces W.-S. Lin, L.-H. Chang, P.-C. Yang, "Adaptive critic anti-slip
control of wheeled autonomous robot": the slip model (Section 2), the DHP velocity controller
(Section 3) and the simulations of Section 4.

The main names are here; the layers below are ``antislip.model`` (robot, roads, slip model,
integrator), ``antislip.control`` (DHP, fuzzy and PI controllers, posture, path),
``antislip.loops`` (the one closed-loop kernel, logs, faults), ``antislip.experiments``
(learning, tracking, batches, Monte Carlo, reproduction, metrics, plots) and ``antislip.app``
(scenario files and the command line).
"""

from antislip._version import __version__
from antislip.app.scenario import load_scenario
from antislip.control.baselines import FuzzyVelocityController, PIController
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.spec import VelocityController, VelocityControllerSpec
from antislip.errors import AntislipInputError
from antislip.experiments.batch import BatchResult, BatchRun, run_batch
from antislip.experiments.learning import run_learning, simulation1, simulation1_commands
from antislip.experiments.tracking import TrackingConfig, track
from antislip.loops.faults import Faults
from antislip.loops.runner import SlowControllerWarning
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
from antislip.names import Controller, Status, Variant
from antislip.result import RunResult

__all__ = [
    "AntiSlipField",
    "AntislipInputError",
    "BatchResult",
    "BatchRun",
    "Controller",
    "DHPController",
    "DHPSettings",
    "Faults",
    "FuzzyVelocityController",
    "PIController",
    "PlantConfig",
    "Polygon",
    "Rectangle",
    "RunResult",
    "SlowControllerWarning",
    "Status",
    "TrackingConfig",
    "Trajectory",
    "Variant",
    "VehicleParams",
    "VelocityController",
    "VelocityControllerSpec",
    "__version__",
    "constant_field",
    "five_band_field",
    "load_scenario",
    "road",
    "run_batch",
    "run_learning",
    "simulate",
    "simulation1",
    "simulation1_commands",
    "track",
]
