"""What the compiled loop needs to run a velocity controller, and the controller protocol.

Every velocity controller has ``reset()`` and ``step(v, omega, v_d, omega_d) -> (tau_l,
tau_r)`` ([`VelocityController`][]): the adaptive critic
([`DHPController`][antislip.control.dhp_controller.DHPController]), the baselines
([`PIController`][antislip.control.baselines.PIController],
`FuzzyVelocityController`) and any class a user writes.
The registered ones ([`antislip.control.registry`][]) also run inside the compiled loop:
[`as_spec`][] turns them into a [`VelocityControllerSpec`][] (dispatch code, packed
parameters, initial state). A user's class has no spec: the compiled loop calls back into
Python for its step at every instant (slower).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from antislip.control.builtin_controllers import (
    dhp_controller,
    dhp_controller_spec,
    fuzzy_controller,
    oracle_controller,
    pi_controller,
    traction_controller,
)
from antislip.control.registry import REGISTRY, VelocityControllerSpec
from antislip.errors import AntislipInputError


@runtime_checkable
class VelocityController(Protocol):
    """A velocity controller: torques for measured and commanded velocities.

    A controller that also reads the wheel encoders says so with a class attribute
    ``measures_wheels = True``; its step is then called as ``step(v, omega, v_d, omega_d,
    wl, wr)`` with the measured wheel spin speeds ``wl``, ``wr`` [rad/s] (encoder noise
    included, [`Faults`][antislip.loops.faults.Faults] ``noise_wheel``). Without the
    attribute (or with it false) the step gets (v, omega, v_d, omega_d) only.
    """

    def reset(self) -> None:
        """Return to the state the controller started in."""

    def step(self, v: float, omega: float, v_d: float, omega_d: float) -> tuple[float, float]:
        """(tau_l, tau_r) [N m] for measured (v, omega) and commanded (v_d, omega_d)."""
        ...


def controller_by_name(name: str) -> VelocityControllerSpec:
    """A registered controller that does not learn (``"fuzzy"``, ``"pi"``, ``"traction"``,
    ``"oracle"``) with its designed gains.

    The oracle (told the true grip, not a controller) takes the static wheel loads of the
    Table 1 robot; for another robot use [`oracle_controller`][].
    """
    fixed = REGISTRY.fixed_names()
    if name not in fixed:
        raise AntislipInputError(
            f"unknown velocity controller {name!r}; allowed: {', '.join(fixed)}"
        )
    return REGISTRY.get(name).default_spec()


def as_spec(controller: object) -> VelocityControllerSpec | None:
    """The compiled-loop spec of a controller, or None for a user's Python controller.

    Takes a [`VelocityControllerSpec`][], a name (``"fuzzy"``, ``"pi"``), a
    [`DHPController`][] (from its current weights: a run goes on from what it learned),
    a [`PIController`][] or a [`FuzzyVelocityController`][] (from its parameters and
    its reset state, as every run starts a controller from ``reset()``), or an instance of
    any registered controller's Python class. Raises
    `AntislipInputError` for anything that is neither one of those
    nor a [`VelocityController`][].
    """
    if isinstance(controller, VelocityControllerSpec):
        return controller
    if isinstance(controller, str):
        return controller_by_name(controller)
    for entry in REGISTRY:
        if entry.from_python is not None and isinstance(controller, entry.python):  # type: ignore[arg-type]
            return entry.from_python(controller)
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
