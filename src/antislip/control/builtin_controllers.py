"""The built-in compiled velocity controllers: their builders and their registry entries.

Each controller is one [`ControllerEntry`][antislip.control.registry.ControllerEntry] here
(name, dispatch code, scenario table, builders); `BUILT_IN` is the frozen registry of them,
which ``REGISTRY`` ([`antislip.control.registry`][]) reads once this module is imported
(``antislip.control`` imports it). A new compiled controller is one more entry in the tuple
of `BUILT_IN`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from antislip.control import mtte as mt
from antislip.control import slip_regulator as sr
from antislip.control.baselines import (
    FuzzyVelocityController,
    FuzzyVelocityParams,
    PIController,
    PIParams,
    fuzzy_initial_state,
    pi_initial_state,
)
from antislip.control.dhp_controller import DHPController, DHPSettings, initial_state
from antislip.control.gains import (
    DESIGNED_FUZZY,
    DESIGNED_PI,
    DESIGNED_SLIP_LIMITER,
    DESIGNED_TYRE_FUZZY,
    DESIGNED_TYRE_PI,
)
from antislip.control.registry import (
    BuildContext,
    ControllerEntry,
    ControllerRegistry,
    ParamTable,
    VelocityControllerSpec,
    install_builtins,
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
from antislip.model.params import VehicleParams
from antislip.names import DHP_DEPLOY_CODE, Controller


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
    `antislip.names.DHP_DEPLOY_CODE`)."""
    return DHP_DEPLOY_CODE if settings.preset == "deploy" else Controller.DHP.code


def dhp_controller(
    settings: DHPSettings | None = None,
    seed: int = 0,
    params: VehicleParams | None = None,
    T: float = 0.01,
) -> VelocityControllerSpec:
    """Spec of a fresh DHP controller: weights from ``seed`` (as [`DHPController`][])."""
    st = settings or DHPSettings()
    vehicle = params or VehicleParams()
    return VelocityControllerSpec(
        "dhp", dhp_code(st), st.packed(vehicle, T), initial_state(st, vehicle, T, seed)
    )


def _dhp_build(c: BuildContext) -> VelocityControllerSpec:
    if c.start is not None:
        return dhp_controller_spec(c.start)
    return dhp_controller(c.params, c.seed, c.vehicle, c.T)


def _mtte(pi: PIParams, m: Any) -> VelocityControllerSpec:  # entries: the tyre PI (its design's)
    p, s0 = mt.mtte_packed(pi, m), mt.mtte_initial_state(pi.tau_max)
    return VelocityControllerSpec("mtte", mt.MTTE_CODE, p, s0)


def _regulator(pi: PIParams, r: Any) -> VelocityControllerSpec:  # as MTTE
    p, s0 = sr.slip_regulator_packed(pi, r), sr.slip_regulator_initial_state(r, pi.tau_max)
    return VelocityControllerSpec("slip-regulator", sr.SLIP_REGULATOR_CODE, p, s0)


# --- the entries ---------------------------------------------------------------------------

#: ``[controller.pi]``: the PI's gains (also what traction control and the oracle run on).
PI_TABLE = ParamTable("pi", PIParams, {"tyre": DESIGNED_TYRE_PI, "*": DESIGNED_PI}, ("T",))
#: ``[controller.fuzzy]``: the fuzzy PI's scales.
FUZZY_TABLE = ParamTable(
    "fuzzy", FuzzyVelocityParams, {"tyre": DESIGNED_TYRE_FUZZY, "*": DESIGNED_FUZZY}
)

#: ``[controller.dhp]``: the adaptive critic's settings, read by the presets' rules.
DHP_TABLE = ParamTable("dhp", DHPSettings, {"*": DHPSettings()}, own_rules=True)

_PI = ControllerEntry(
    "pi",
    Controller.PI.code,
    lambda c: pi_controller(c.params),
    PI_TABLE,
    python=PIController,
    from_python=lambda o: pi_controller(o.params),
    suite_rank=0,
)
_FUZZY = ControllerEntry(
    "fuzzy",
    Controller.FUZZY.code,
    lambda c: fuzzy_controller(c.params),
    FUZZY_TABLE,
    python=FuzzyVelocityController,
    from_python=lambda o: fuzzy_controller(o.params),
    suite_rank=1,
)
_DHP = ControllerEntry(
    "dhp",
    Controller.DHP.code,
    _dhp_build,
    DHP_TABLE,
    python=DHPController,
    from_python=dhp_controller_spec,
    learns=True,
    extra_codes=(DHP_DEPLOY_CODE,),
    suite_rank=None,  # the suite runs its own pretrained critics (suite_design.CRITICS)
)
_TRACTION = ControllerEntry(
    "traction",
    Controller.TRACTION.code,
    lambda c: traction_controller(c.params, c.designs.get("slip_limiter"), c.vehicle),
    PI_TABLE,
    python=TractionController,
    from_python=lambda o: traction_controller(o.pi, o.limiter, o.vehicle),
    measures_wheels=True,
    plant="tyre",
    suite_rank=2,
)
_ORACLE = ControllerEntry(
    "oracle",
    Controller.ORACLE.code,
    lambda c: oracle_controller(None, c.params, c.vehicle),
    PI_TABLE,
    python=OracleController,
    from_python=lambda o: oracle_controller(o.oracle, o.pi),
    measures_wheels=True,
    upper_bound=True,
    plant="tyre",
    suite_rank=100,
)


def _design_pi(c: BuildContext) -> PIParams:
    # The PI the traction designs were made over, at the scenario's sampling interval (its
    # integrators and the force estimate's backward difference run on the loop's T).
    return dataclasses.replace(DESIGNED_TYRE_PI, T=c.T)


_MTTE = ControllerEntry(
    "mtte", mt.MTTE_CODE, lambda c: _mtte(_design_pi(c), c.params.params(c.vehicle)),
    ParamTable("mtte", mt.MTTESettings, {"*": mt.MTTESettings()}), python=mt.MTTEController,
    from_python=lambda o: _mtte(o.pi, o.mtte), measures_wheels=True, plant="tyre",
    help="maximum transmissible torque estimation over the PI (Yin, Oh and Hori 2009)",
    suite_rank=10,
)  # fmt: skip
_REGULATOR = ControllerEntry(
    "slip-regulator", sr.SLIP_REGULATOR_CODE,
    lambda c: _regulator(_design_pi(c), c.params.params(c.vehicle)),
    ParamTable("slip-regulator", sr.SlipRegulatorSettings, {"*": sr.SlipRegulatorSettings()}),
    python=sr.SlipRegulatorController, from_python=lambda o: _regulator(o.pi, o.regulator),
    measures_wheels=True, plant="tyre",
    help="slip-ratio regulator on an optimal-slip estimate over the PI (Sunusi et al. 2021)",
    suite_rank=11,
)  # fmt: skip

#: The built-in controllers, in the order the command line lists them.
BUILT_IN = ControllerRegistry(
    (_FUZZY, _PI, _DHP, _TRACTION, _ORACLE, _MTTE, _REGULATOR),
    tables=(DHP_TABLE, PI_TABLE, FUZZY_TABLE),
)
install_builtins(BUILT_IN)


__all__ = [
    "BUILT_IN",
    "DHP_TABLE",
    "FUZZY_TABLE",
    "PI_TABLE",
    "dhp_code",
    "dhp_controller",
    "dhp_controller_spec",
    "fuzzy_controller",
    "oracle_controller",
    "pi_controller",
    "traction_controller",
]
