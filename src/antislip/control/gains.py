"""The designed gains of the fuzzy and PI velocity controllers: data, beside the baselines.

They are the outcome of the design procedure of
:mod:`antislip.experiments.baseline_design` (a step and a load on road 1 only, at most 5 %
overshoot, no saturation; ``docs/baselines.md``), run once and written down here so that
the controllers do not depend on the experiment that designed them;
``docs/make_baselines.py`` re-runs the procedure and says whether it still gives them.
"""

from __future__ import annotations

from antislip.control.baselines import FuzzyVelocityParams, PIParams

#: Outcome of :func:`antislip.experiments.baseline_design.design_pi` (see docs/baselines.md).
DESIGNED_PI = PIParams(
    kp_v=54.19820188053225, ki_v=539.5402427433298, beta_v=0.5,
    kp_omega=54.19820188053225, ki_omega=2253.9192501065127, beta_omega=0.5,
)  # fmt: skip
#: Outcome of :func:`antislip.experiments.baseline_design.design_fuzzy` (see docs/baselines.md).
DESIGNED_FUZZY = FuzzyVelocityParams(
    ge_v=1.0, gd_v=10.015062835308086, gu_v=11.2524452044995, beta_v=1.0,
    ge_omega=1.0, gd_omega=1.8066067293510748, gu_omega=19.93483799688853, beta_omega=0.5,
)  # fmt: skip
