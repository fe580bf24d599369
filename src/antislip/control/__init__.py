"""Controllers (Section 3 and the baselines of Section 4); they see the model, never a loop.

* [`networks`][antislip.control.networks], [`vehicle_model`][antislip.control.vehicle_model],
  [`dhp`][antislip.control.dhp]: the adaptive critic's networks, its no-slip vehicle model
  and one DHP learning step (eqs. (22)-(37));
* [`dhp_controller`][antislip.control.dhp_controller]: [`DHPController`][], [`DHPSettings`][],
  weights files;
* [`fuzzy`][antislip.control.fuzzy], [`baselines`][antislip.control.baselines],
  [`gains`][antislip.control.gains]: the Mamdani engine, the fuzzy and PI velocity controllers
  and their designed gains;
* [`posture`][antislip.control.posture], [`path`][antislip.control.path]: the posture controller
  and the reference path of the left turn.
"""

# The built-in controllers fill the registry every layer reads (antislip.control.registry).
from antislip.control import builtin_controllers as _builtin_controllers  # noqa: F401
