"""One sampling instant of any closed loop: controller dispatch, faults, plant step.

The one loop kernel ([`antislip.loops.kernel`][]) calls [`velocity_command`][] and
[`apply_torques`][] at every instant and [`diverged`][] after it, so a controller, a
fault or a divergence test is written once.

Velocity controllers are picked by an integer code in [`velocity_command`][]:

* ``VC_DHP = 0``: [`antislip.control.dhp.dhp_step`][], the adaptive critic (Section 3);
* ``VC_FUZZY = 1``: [`antislip.control.baselines.fuzzy_velocity_control`][];
* ``VC_PI = 2``: [`antislip.control.baselines.pi_velocity_control`][];
* ``VC_PYTHON = 3``: a controller written in Python, called back ([`python_controller`][]);
* ``VC_TRACTION = 4``: traction control (the PI loop with a slip limiter), and
  ``VC_ORACLE = 5``: the oracle told the true grip (not a controller a robot could field), both
  in [`antislip.control.traction`][];
* ``VC_DHP_DEPLOY = 6``: the adaptive critic's ``deploy`` preset,
  [`antislip.control.dhp_deploy.deploy_step`][] (the controller is ``dhp``);
* ``VC_MTTE = 7``: maximum transmissible torque estimation over the PI,
  [`antislip.control.mtte.mtte_velocity_control`][];
* ``VC_SLIP_REGULATOR = 8``: the slip-ratio regulator over the PI,
  [`antislip.control.slip_regulator.slip_regulator_control`][].

Each has the signature ``(v, omega, v_d, omega_d, state, params, ...) -> (tau_l, tau_r)``
with ``state`` a float64 array it may change in place (integrators, network weights).

What a controller measures: v and omega (as the paper) and, for the controllers that ask
([`measures_wheels`][]), both wheel spin speeds phi_dot_l, phi_dot_r [rad/s] (encoders);
the oracle is also told the true grip at each wheel. The wheel speeds come from
[`antislip.model.integrate.wheel_readings`][] at the state the controller reads, with the
grip the plant would read there ([`grips_at`][]); controllers that do not measure them
get NaN and cost nothing extra.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from numba import njit, objmode

from antislip import _validate
from antislip.control.baselines import fuzzy_velocity_control, pi_velocity_control
from antislip.control.dhp import S_WA, S_WV, dhp_step
from antislip.control.dhp_deploy import deploy_measures_wheels, deploy_step
from antislip.control.dhp_slip import is_slip_config, slip_step
from antislip.control.fuzzy import RuleBaseArrays
from antislip.control.mtte import MTTE_CODE, mtte_velocity_control
from antislip.control.networks import N_WEIGHTS
from antislip.control.path import distance_to_path as path_distance
from antislip.control.slip_regulator import SLIP_REGULATOR_CODE, slip_regulator_control
from antislip.control.traction import oracle_velocity_control, traction_velocity_control
from antislip.errors import AntislipInputError
from antislip.loops.faults import F_LOSS_TIME, actuate
from antislip.model.integrate import OMEGA_BOUND as OMEGA_BOUND  # re-exported
from antislip.model.integrate import V_BOUND as V_BOUND  # re-exported
from antislip.model.integrate import plant_step, state_diverged
from antislip.model.roads import FieldArrays
from antislip.names import DHP_DEPLOY_CODE, Controller

VC_DHP, VC_FUZZY, VC_PI = Controller.DHP.code, Controller.FUZZY.code, Controller.PI.code
#: Controller name -> dispatch code (the names are :class:`antislip.names.Controller`'s).
CONTROLLER_CODES: dict[str, int] = {c.value: c.code for c in Controller}

#: A velocity controller written in Python, called back from the compiled loop (objmode).
VC_PYTHON = 3
#: Traction control and the oracle (:mod:`antislip.control.traction`); both measure wheels.
VC_TRACTION, VC_ORACLE = Controller.TRACTION.code, Controller.ORACLE.code
#: The adaptive critic's deploy preset (:mod:`antislip.control.dhp_deploy`).
VC_DHP_DEPLOY = DHP_DEPLOY_CODE
#: The published traction controls (:mod:`antislip.control.mtte`,
#: :mod:`antislip.control.slip_regulator`); both measure wheels.
VC_MTTE, VC_SLIP_REGULATOR = MTTE_CODE, SLIP_REGULATOR_CODE

#: The Python controllers of the runs in progress, by handle (see python_controller).
_PYTHON_CONTROLLERS: dict[int, Any] = {}
_HANDLES = itertools.count(1)

#: A run is called diverged when a DHP weight is non-finite or the plant state has left
#: the physical regime (:func:`antislip.model.integrate.state_diverged`: a non-finite
#: entry, |v| > V_BOUND [m/s], |omega| > OMEGA_BOUND [rad/s], a tyre wheel spinning
#: faster than WHEEL_BOUND); the bounds are the model's, re-exported here.
STATUS_OK = -1


@njit(cache=True)
def velocity_command(
    code: int,
    v: float,
    omega: float,
    v_d: float,
    omega_d: float,
    wl: float,
    wr: float,
    g_l: float,
    g_r: float,
    state: np.ndarray,
    params: np.ndarray,
    rb: RuleBaseArrays,
    learn: bool,
    diag: np.ndarray,
) -> tuple[float, float]:
    """Dispatch to the velocity controller ``code``: commanded (tau_l, tau_r) [N m].

    ``v``, ``omega`` are the measured velocities [m/s, rad/s], ``wl``, ``wr`` the measured
    wheel spin speeds [rad/s] (NaN for a controller that does not measure them), ``g_l``,
    ``g_r`` the true grip at each wheel (read by the oracle only). ``learn`` and ``diag``
    matter only for the adaptive critic (learning on or off, and the buffer it writes U(t),
    e(t), lambda(t) into when it has at least 4 entries).
    """
    if code == VC_DHP:
        return dhp_step(state, params, v, omega, v_d, omega_d, learn, diag)
    if code == VC_FUZZY:
        return fuzzy_velocity_control(v, omega, v_d, omega_d, state, params, rb)
    if code == VC_PI:
        return pi_velocity_control(v, omega, v_d, omega_d, state, params)
    if code == VC_PYTHON:
        with objmode(tl="float64", tr="float64"):
            tl, tr = python_controller_step(params, v, omega, v_d, omega_d, wl, wr)
        return tl, tr
    if code == VC_TRACTION:
        return traction_velocity_control(v, omega, v_d, omega_d, wl, wr, state, params)
    if code == VC_ORACLE:
        return oracle_velocity_control(v, omega, v_d, omega_d, wl, wr, g_l, g_r, state, params)
    if code == VC_DHP_DEPLOY:
        if is_slip_config(params):  # the slip-aware preset
            return slip_step(state, params, v, omega, v_d, omega_d, wl, wr, learn, diag)
        return deploy_step(state, params, v, omega, v_d, omega_d, wl, wr, learn, diag)
    if code == VC_MTTE:
        return mtte_velocity_control(v, omega, v_d, omega_d, wl, wr, state, params)
    if code == VC_SLIP_REGULATOR:
        return slip_regulator_control(v, omega, v_d, omega_d, wl, wr, state, params)
    raise ValueError("unknown velocity controller code")


@njit(cache=True)
def measures_wheels(code: int, params: np.ndarray) -> bool:
    """Whether the controller ``code`` (with ``params``) reads the wheel encoders.

    Traction control, the oracle, MTTE and the slip regulator do; a Python controller does
    when it says so (its handle array carries the flag, see [`python_controller`][]).
    """
    if code == VC_TRACTION or code == VC_ORACLE:
        return True
    if code == VC_MTTE or code == VC_SLIP_REGULATOR:
        return True
    if code == VC_DHP_DEPLOY:
        return deploy_measures_wheels(params) or is_slip_config(params)
    return code == VC_PYTHON and params.shape[0] > 1 and params[1] != 0.0


@njit(cache=True)
def grips_at(
    s: np.ndarray, p: np.ndarray, variant: int, field: FieldArrays, scratch: np.ndarray
) -> tuple[float, float]:
    """The grip (g_l, g_r) the plant reads at state ``s``, ``s`` left as it is.

    A plant step of zero length on ``scratch`` (a copy of ``s``): the same first-stage
    read that [`plant_step`][antislip.model.integrate.plant_step] returns, so the encoders and
    the log see the same grip, bit for bit.
    """
    scratch[:] = s
    return plant_step(scratch, 0.0, 0.0, 0.0, 0.0, p, variant, field, 0.0, 1)


@contextmanager
def python_controller(controller: Any) -> Iterator[np.ndarray]:
    """Make ``controller`` callable from the compiled loop for the duration of a run.

    Yields the controller parameters to give the loop with code `VC_PYTHON`: its
    handle and whether it measures the wheel speeds (a true class attribute
    ``measures_wheels``: then ``step(v, omega, v_d, omega_d, wl, wr)`` with the encoder
    readings [rad/s]). The loop stays the one compiled loop; at each instant it calls back
    into Python for the controller's ``step`` (a fraction of a microsecond per call, plus
    what the step itself costs), and the handle is dropped when the run ends.
    """
    handle = next(_HANDLES)
    _PYTHON_CONTROLLERS[handle] = controller
    wheels = 1.0 if bool(getattr(controller, "measures_wheels", False)) else 0.0
    try:
        yield np.array([float(handle), wheels])
    finally:
        del _PYTHON_CONTROLLERS[handle]


def python_controller_step(
    params: np.ndarray, v: float, omega: float, v_d: float, omega_d: float, wl: float, wr: float
) -> tuple[float, float]:
    """One step of the Python controller whose handle is ``params[0]``; torques checked finite.

    It gets the wheel speeds ``wl``, ``wr`` [rad/s] too when ``params[1]`` says it measures
    them.
    """
    controller = _PYTHON_CONTROLLERS[int(params[0])]
    if params[1] != 0.0:
        out = controller.step(v, omega, v_d, omega_d, wl, wr)
    else:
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

    The torques pass the actuator faults ([`antislip.loops.faults.actuate`][]); the plant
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
    """Distance [m] from (x, y) to the reference path of ``pa`` extended past both ends.

    What the posture controller's look-ahead chases
    ([`antislip.control.path.distance_to_path`][] with ``extended=True``); the summary's
    ``max_path_deviation``.
    """
    return path_distance(x, y, pa, True)


@njit(cache=True)
def plant_params_at(t: float, faults: np.ndarray, p: np.ndarray, p_lost: np.ndarray) -> np.ndarray:
    """The plant parameters in force at time ``t``: ``p_lost`` from the grip-loss time on."""
    return p_lost if t >= faults[F_LOSS_TIME] else p


@njit(cache=True)
def is_dhp(code: int) -> bool:
    """Whether ``code`` runs an adaptive critic kernel (either preset): its weights are logged,
    checked for divergence and judged for settling."""
    return code == VC_DHP or code == VC_DHP_DEPLOY


@njit(cache=True)
def diverged(s: np.ndarray, variant: int, code: int, cstate: np.ndarray) -> bool:
    """Whether the plant state (or, for the adaptive critic, its weights) has blown up."""
    if state_diverged(s, variant):
        return True
    if is_dhp(code):
        for i in range(S_WA, S_WV + N_WEIGHTS):
            if not np.isfinite(cstate[i]):
                return True
    return False
