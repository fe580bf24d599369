"""Controllers (Section 3 and the baselines of Section 4); they see the model, never a loop.

* :mod:`~antislip.control.networks`, :mod:`~antislip.control.vehicle_model`,
  :mod:`~antislip.control.dhp`: the adaptive critic's networks, its no-slip vehicle model
  and one DHP learning step (eqs. (22)-(37));
* :mod:`~antislip.control.dhp_controller`: :class:`DHPController`, :class:`DHPSettings`,
  weights files;
* :mod:`~antislip.control.fuzzy`, :mod:`~antislip.control.baselines`,
  :mod:`~antislip.control.gains`: the Mamdani engine, the fuzzy and PI velocity controllers
  and their designed gains;
* :mod:`~antislip.control.posture`, :mod:`~antislip.control.path`: the posture controller
  and the reference path of the left turn.
"""
