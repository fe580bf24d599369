"""One sampling instant of any closed loop: controller dispatch, faults, plant step.

The one loop kernel (:mod:`antislip.loops.kernel`) calls :func:`velocity_command` and
:func:`apply_torques` at every instant and :func:`diverged` after it, so a controller, a
fault or a divergence test is written once.

Velocity controllers are picked by an integer code in :func:`velocity_command`:

* ``VC_DHP = 0``: :func:`antislip.control.dhp.dhp_step`, the adaptive critic (Section 3);
* ``VC_FUZZY = 1``: :func:`antislip.control.baselines.fuzzy_velocity_control`;
* ``VC_PI = 2``: :func:`antislip.control.baselines.pi_velocity_control`.

Each has the signature ``(v, omega, v_d, omega_d, state, params, ...) -> (tau_l, tau_r)``
with ``state`` a float64 array it may change in place (integrators, network weights).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from numba import njit, objmode

from antislip import _validate
from antislip.control.baselines import fuzzy_velocity_control, pi_velocity_control
from antislip.control.dhp import S_WA, S_WV, dhp_step
from antislip.control.fuzzy import RuleBaseArrays
from antislip.control.networks import N_WEIGHTS
from antislip.errors import AntislipInputError
from antislip.loops.faults import F_LOSS_TIME, actuate
from antislip.model.integrate import plant_step
from antislip.model.roads import FieldArrays
from antislip.names import Controller

VC_DHP, VC_FUZZY, VC_PI = Controller.DHP.code, Controller.FUZZY.code, Controller.PI.code
#: Controller name -> dispatch code (the names are :class:`antislip.names.Controller`'s).
CONTROLLER_CODES: dict[str, int] = {c.value: c.code for c in Controller}

#: A velocity controller written in Python, called back from the compiled loop (objmode).
VC_PYTHON = 3

#: The Python controllers of the runs in progress, by handle (see python_controller).
_PYTHON_CONTROLLERS: dict[int, Any] = {}
_HANDLES = itertools.count(1)

#: A run is called diverged when a state or DHP weight is non-finite or |v|, |omega|
#: exceed these (a 120 kg robot at 50 m/s has left any physical regime).
V_BOUND = 50.0
OMEGA_BOUND = 50.0
STATUS_OK = -1


@njit(cache=True)
def velocity_command(
    code: int,
    v: float,
    omega: float,
    v_d: float,
    omega_d: float,
    state: np.ndarray,
    params: np.ndarray,
    rb: RuleBaseArrays,
    learn: bool,
    diag: np.ndarray,
) -> tuple[float, float]:
    """Dispatch to the velocity controller ``code``: commanded (tau_l, tau_r) [N m].

    ``learn`` and ``diag`` matter only for the adaptive critic (learning on or off, and the
    buffer it writes U(t), e(t), lambda(t) into when it has at least 4 entries).
    """
    if code == VC_DHP:
        return dhp_step(state, params, v, omega, v_d, omega_d, learn, diag)
    if code == VC_FUZZY:
        return fuzzy_velocity_control(v, omega, v_d, omega_d, state, params, rb)
    if code == VC_PI:
        return pi_velocity_control(v, omega, v_d, omega_d, state, params)
    if code == VC_PYTHON:
        with objmode(tl="float64", tr="float64"):
            tl, tr = python_controller_step(params, v, omega, v_d, omega_d)
        return tl, tr
    raise ValueError("unknown velocity controller code")


@contextmanager
def python_controller(controller: Any) -> Iterator[np.ndarray]:
    """Make ``controller`` callable from the compiled loop for the duration of a run.

    Yields the controller parameters to give the loop with code :data:`VC_PYTHON` (its
    handle). The loop stays the one compiled loop; at each instant it calls back into
    Python for the controller's ``step`` (a fraction of a microsecond per call, plus what
    the step itself costs), and the handle is dropped when the run ends.
    """
    handle = next(_HANDLES)
    _PYTHON_CONTROLLERS[handle] = controller
    try:
        yield np.array([float(handle)])
    finally:
        del _PYTHON_CONTROLLERS[handle]


def python_controller_step(
    params: np.ndarray, v: float, omega: float, v_d: float, omega_d: float
) -> tuple[float, float]:
    """One step of the Python controller whose handle is ``params[0]``; torques checked finite."""
    controller = _PYTHON_CONTROLLERS[int(params[0])]
    out = controller.step(v, omega, v_d, omega_d)
    try:
        tl, tr = out
    except (TypeError, ValueError):
        raise AntislipInputError(
            f"{type(controller).__name__}.step must return (tau_l, tau_r); got {out!r}"
        ) from None
    return (
        _validate.finite("controller torque tau_l", tl),
        _validate.finite("controller torque tau_r", tr),
    )


@njit(cache=True)
def apply_torques(
    s: np.ndarray, t: float, tl_cmd: float, tr_cmd: float, faults: np.ndarray, p: np.ndarray,
    p_lost: np.ndarray, h_v: float, h_omega: float, variant: int, field: FieldArrays, T: float,
    substeps: int,
) -> tuple[float, float, float, float]:  # fmt: skip
    """Actuate commanded torques and advance the plant ``s`` by T with them held.

    The torques pass the actuator faults (:func:`antislip.loops.faults.actuate`); the plant
    runs with ``p_lost`` (one grip cap lowered) from the fault's grip-loss time on, with
    ``p`` before. Returns the torques the plant received (held over [t, t + T)) and the
    anti-slip factors (rho_l, rho_r) at the wheels at t.
    """
    tl, tr = actuate(tl_cmd, tr_cmd, faults)
    rl, rr = plant_step(
        s, tl, tr, h_v, h_omega, plant_params_at(t, faults, p, p_lost), variant, field, T, substeps
    )
    return tl, tr, rl, rr


@njit(cache=True)
def distance_to_path(x: float, y: float, pa: np.ndarray) -> float:
    """Distance [m] from (x, y) to the (infinitely extended) reference path of ``pa``.

    The path of :mod:`antislip.control.path`: the straight y = 0 up to x = l1, the quarter
    circle of radius ``pa[1]`` about (l1, radius), then the straight x = l1 + radius.
    """
    l1, rad = pa[0], pa[1]
    d1 = abs(y) if x <= l1 else math.hypot(x - l1, y)
    d2 = abs(math.hypot(x - l1, y - rad) - rad) if (x >= l1 and y <= rad) else math.inf
    d3 = abs(x - l1 - rad) if y >= rad else math.hypot(x - l1 - rad, y - rad)
    return min(d1, min(d2, d3))


@njit(cache=True)
def plant_params_at(t: float, faults: np.ndarray, p: np.ndarray, p_lost: np.ndarray) -> np.ndarray:
    """The plant parameters in force at time ``t``: ``p_lost`` from the grip-loss time on."""
    return p_lost if t >= faults[F_LOSS_TIME] else p


@njit(cache=True)
def diverged(s: np.ndarray, code: int, cstate: np.ndarray) -> bool:
    """Whether the plant state (or, for the adaptive critic, its weights) has blown up."""
    if not (abs(s[3]) <= V_BOUND and abs(s[4]) <= OMEGA_BOUND):
        return True
    for i in range(s.shape[0]):
        if not np.isfinite(s[i]):
            return True
    if code == VC_DHP:
        for i in range(S_WA, S_WV + N_WEIGHTS):
            if not np.isfinite(cstate[i]):
                return True
    return False
