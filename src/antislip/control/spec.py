"""What the compiled loop needs to run a velocity controller, and the controller protocol.

Every velocity controller has ``reset()`` and ``step(v, omega, v_d, omega_d) -> (tau_l,
tau_r)`` (:class:`VelocityController`): the adaptive critic
(:class:`~antislip.control.dhp_controller.DHPController`), the baselines
(:class:`~antislip.control.baselines.PIController`,
:class:`~antislip.control.baselines.FuzzyVelocityController`) and any class a user writes.
The built-in ones also run inside the compiled loop: :func:`as_spec` turns them into a
:class:`VelocityControllerSpec` (dispatch code, packed parameters, initial state). A user's
class has no spec: the compiled loop calls back into Python for its step at every instant
(slower).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from antislip import _validate
from antislip.control.baselines import (
    FuzzyVelocityController,
    FuzzyVelocityParams,
    PIController,
    PIParams,
    fuzzy_initial_state,
    pi_initial_state,
)
from antislip.control.dhp_controller import DHPController, DHPSettings, check_packed, initial_state
from antislip.control.gains import (
    DESIGNED_FUZZY,
    DESIGNED_PI,
    DESIGNED_SLIP_LIMITER,
    DESIGNED_TYRE_PI,
)
from antislip.control.traction import (
    OracleController,
    OracleParams,
    SlipLimiterParams,
    TractionController,
    oracle_initial_state,
    oracle_packed,
    traction_initial_state,
    traction_packed,
)
from antislip.errors import AntislipInputError
from antislip.model.params import VehicleParams
from antislip.names import DHP_DEPLOY_CODE, Controller


@runtime_checkable
class VelocityController(Protocol):
    """A velocity controller: torques for measured and commanded velocities.

    A controller that also reads the wheel encoders says so with a class attribute
    ``measures_wheels = True``; its step is then called as ``step(v, omega, v_d, omega_d,
    wl, wr)`` with the measured wheel spin speeds ``wl``, ``wr`` [rad/s] (encoder noise
    included, :class:`~antislip.loops.faults.Faults` ``noise_wheel``). Without the
    attribute (or with it false) the step gets (v, omega, v_d, omega_d) only.
    """

    def reset(self) -> None:
        """Return to the state the controller started in."""

    def step(self, v: float, omega: float, v_d: float, omega_d: float) -> tuple[float, float]:
        """(tau_l, tau_r) [N m] for measured (v, omega) and commanded (v_d, omega_d)."""
        ...


@dataclass(frozen=True)
class VelocityControllerSpec:
    """What the compiled loop needs to run one velocity controller.

    Parameters
    ----------
    name : str
        Label for reports.
    code : int
        Dispatch code (:attr:`antislip.names.Controller.code`).
    params : numpy.ndarray
        Packed parameters (float64).
    state0 : numpy.ndarray
        Initial internal state (float64); copied for every run.
    """

    name: str
    code: int
    params: np.ndarray
    state0: np.ndarray

    def __post_init__(self) -> None:
        codes = sorted([*(c.code for c in Controller), DHP_DEPLOY_CODE])
        if self.code not in codes:
            raise AntislipInputError(f"controller code = {self.code!r} is not one of {codes}")
        object.__setattr__(self, "params", _validate.finite_array("controller params", self.params))
        object.__setattr__(self, "state0", _validate.finite_array("controller state", self.state0))
        if self.code in (Controller.DHP.code, DHP_DEPLOY_CODE):  # a kernel must fit its arrays
            check_packed(self.params, self.state0, self.code)


def fuzzy_controller(params: FuzzyVelocityParams | None = None) -> VelocityControllerSpec:
    """Spec of the fuzzy velocity controller (designed gains by default)."""
    prm = params or DESIGNED_FUZZY
    return VelocityControllerSpec(
        "fuzzy", Controller.FUZZY.code, prm.packed(), fuzzy_initial_state()
    )


def pi_controller(params: PIParams | None = None) -> VelocityControllerSpec:
    """Spec of the PI velocity controller (designed gains by default)."""
    prm = params or DESIGNED_PI
    return VelocityControllerSpec("pi", Controller.PI.code, prm.packed(), pi_initial_state())


def traction_controller(
    pi: PIParams | None = None,
    limiter: SlipLimiterParams | None = None,
    vehicle: VehicleParams | None = None,
) -> VelocityControllerSpec:
    """Spec of the traction-control baseline (by default the PI and limiter designed on the
    ``tyre`` plant, dry asphalt: traction control exists for the tyre plant)."""
    prm = pi or DESIGNED_TYRE_PI
    packed = traction_packed(prm, limiter or DESIGNED_SLIP_LIMITER, vehicle)
    return VelocityControllerSpec(
        "traction", Controller.TRACTION.code, packed, traction_initial_state(prm.tau_max)
    )


def oracle_controller(
    oracle: OracleParams | None = None,
    pi: PIParams | None = None,
    vehicle: VehicleParams | None = None,
) -> VelocityControllerSpec:
    """Spec of the told-the-grip oracle: not a controller a robot could field (tyre PI).

    The wheel loads default to the static loads of ``vehicle`` (Table 1 by default).
    """
    prm = pi or DESIGNED_TYRE_PI
    orc = oracle or OracleParams.from_vehicle(vehicle)
    return VelocityControllerSpec(
        "oracle", Controller.ORACLE.code, oracle_packed(prm, orc), oracle_initial_state(prm.tau_max)
    )


def dhp_controller_spec(controller: DHPController) -> VelocityControllerSpec:
    """Spec of the adaptive critic starting from ``controller``'s weights (copied)."""
    return VelocityControllerSpec(
        "dhp", dhp_code(controller.settings), controller.packed, controller.state.copy()
    )


def dhp_code(settings: DHPSettings) -> int:
    """The dispatch code of the preset's kernel (``paper``: the controller's, ``deploy``:
    :data:`antislip.names.DHP_DEPLOY_CODE`)."""
    return DHP_DEPLOY_CODE if settings.preset == "deploy" else Controller.DHP.code


def dhp_controller(
    settings: DHPSettings | None = None,
    seed: int = 0,
    params: VehicleParams | None = None,
    T: float = 0.01,
) -> VelocityControllerSpec:
    """Spec of a fresh DHP controller: weights from ``seed`` (as :class:`DHPController`)."""
    st = settings or DHPSettings()
    vehicle = params or VehicleParams()
    return VelocityControllerSpec(
        "dhp", dhp_code(st), st.packed(vehicle, T), initial_state(st, vehicle, T, seed)
    )


def controller_by_name(name: str) -> VelocityControllerSpec:
    """``"fuzzy"``, ``"pi"``, ``"traction"`` or ``"oracle"`` with the designed gains.

    The oracle (told the true grip, not a controller) takes the static wheel loads of the
    Table 1 robot; for another robot use :func:`oracle_controller`.
    """
    if name == Controller.FUZZY:
        return fuzzy_controller()
    if name == Controller.PI:
        return pi_controller()
    if name == Controller.TRACTION:
        return traction_controller()
    if name == Controller.ORACLE:
        return oracle_controller()
    raise AntislipInputError(
        f"unknown velocity controller {name!r}; allowed: fuzzy, pi, traction, oracle"
    )


def as_spec(controller: object) -> VelocityControllerSpec | None:
    """The compiled-loop spec of a controller, or None for a user's Python controller.

    Takes a :class:`VelocityControllerSpec`, a name (``"fuzzy"``, ``"pi"``), a
    :class:`DHPController` (from its current weights: a run goes on from what it learned),
    a :class:`PIController` or a :class:`FuzzyVelocityController` (from its parameters and
    its reset state, as every run starts a controller from ``reset()``). Raises
    :class:`~antislip.errors.AntislipInputError` for anything that is neither one of those
    nor a :class:`VelocityController`.
    """
    if isinstance(controller, VelocityControllerSpec):
        return controller
    if isinstance(controller, str):
        return controller_by_name(controller)
    if isinstance(controller, DHPController):
        return dhp_controller_spec(controller)
    if isinstance(controller, PIController):
        return VelocityControllerSpec(
            "pi", Controller.PI.code, controller.params.packed(), pi_initial_state()
        )
    if isinstance(controller, FuzzyVelocityController):
        return VelocityControllerSpec(
            "fuzzy", Controller.FUZZY.code, controller.params.packed(), fuzzy_initial_state()
        )
    if isinstance(controller, TractionController):
        return traction_controller(controller.pi, controller.limiter, controller.vehicle)
    if isinstance(controller, OracleController):
        return oracle_controller(controller.oracle, controller.pi)
    if isinstance(controller, VelocityController):
        return None
    raise AntislipInputError(
        f"{type(controller).__name__} is not a velocity controller: it needs reset() and "
        "step(v, omega, v_d, omega_d) -> (tau_l, tau_r)"
    )


__all__ = [
    "VelocityController",
    "VelocityControllerSpec",
    "as_spec",
    "controller_by_name",
    "dhp_controller",
    "dhp_controller_spec",
    "fuzzy_controller",
    "oracle_controller",
    "pi_controller",
    "traction_controller",
]
