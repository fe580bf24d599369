"""Traction control (a PI velocity loop with a slip limiter) and the told-the-surface oracle.

Two velocity controllers built on the fixed PI law of [`antislip.control.baselines`][]
([`pi_limited`][antislip.control.baselines.pi_limited]): the same channel torques, the same
direction-keeping allocation and anti-windup, and a torque limit per wheel on top.

* Traction control (controller code 4, [`traction_velocity_control`][]): what a
  traction engineer fields first. From the encoders and the measured body velocities it
  estimates each wheel's longitudinal slip ratio; when ``|slip|`` passes a threshold the
  wheel's torque limit drops to the torque that was applied and keeps falling at a fixed
  rate while the wheel slips; once the slip is back under the threshold the limit is
  restored at a fixed rate up to ``tau_max``. While a wheel is held below its demand the
  integrators that would push it further are held (anti-windup). With no slip it is the PI.
* Oracle (code 5, [`oracle_velocity_control`][]): **told the true grip, not a controller**.
  It is told the true grip under each wheel (the peak friction coefficient ``mu_peak`` of
  the surface) and caps each wheel's torque just below the largest the surface can carry,
  ``margin mu_peak N r`` (N the wheel's normal load, margin 0.95). No real robot can
  measure the grip directly; the oracle shows how much better a PI loop could do if it
  could.

Both take the measured wheel spin speeds ``wl``, ``wr`` [rad/s] beside ``(v, omega, v_d,
omega_d)``; the packed parameters start with the PI's (indices ``PI_*``) and the state with
the PI's integrators (indices ``PI_STATE_*``). Design procedures: docs/baselines.md.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit

from antislip import _validate
from antislip.control.baselines import (
    N_PI,
    N_PI_STATE,
    PI_T,
    PI_TAU_MAX,
    PIParams,
    pi_initial_state,
    pi_limited,
)
from antislip.errors import AntislipInputError
from antislip.model.params import VehicleParams

# Packed traction-control parameters: the PI's N_PI entries, then these.
TC_THRESHOLD, TC_CUT_RATE, TC_RESTORE_RATE, TC_V_GUARD, TC_R, TC_B = range(N_PI, N_PI + 6)
N_TRACTION = N_PI + 6
# Its state: the PI's, then the torque limits, the torques applied at the previous
# instant and the last slip estimates (diagnostics) of the left and right wheels.
TC_STATE_LIM_L, TC_STATE_LIM_R, TC_STATE_TAU_L, TC_STATE_TAU_R, TC_STATE_SLIP_L, TC_STATE_SLIP_R = (
    range(N_PI_STATE, N_PI_STATE + 6)
)
N_TRACTION_STATE = N_PI_STATE + 6

# Packed oracle parameters: the PI's, then the static normal loads [N], the wheel radius
# [m] and the margin below the peak [-].
OR_LOAD_L, OR_LOAD_R, OR_R, OR_MARGIN = range(N_PI, N_PI + 4)
N_ORACLE = N_PI + 4
# Its state: the PI's, then the torque caps of the last instant (diagnostics).
OR_STATE_CAP_L, OR_STATE_CAP_R = range(N_PI_STATE, N_PI_STATE + 2)
N_ORACLE_STATE = N_PI_STATE + 2


# --- traction control ----------------------------------------------------------------


@dataclass(frozen=True)
class SlipLimiterParams:
    """The slip limiter of the traction-control baseline.

    Parameters
    ----------
    slip_threshold : float
        ``|slip|`` above which a wheel counts as slipping [-], in (0, 1).
    cut_rate : float
        Rate at which a slipping wheel's torque limit falls [N m/s], starting from the
        torque applied when the slip was seen.
    restore_rate : float
        Rate at which the limit is restored once the slip is back under the threshold
        [N m/s], up to ``tau_max``.
    v_guard : float
        Low-speed guard of the slip estimate [m/s]: the slip ratio's denominator is at
        least this, so near standstill the test acts on the slip speed
        ``|r phi_dot - v_c| > slip_threshold v_guard`` instead of on 0/0.
    """

    slip_threshold: float = 0.2
    cut_rate: float = 300.0
    restore_rate: float = 30.0
    v_guard: float = 0.3

    def __post_init__(self) -> None:
        x = _validate.finite("slip_threshold", self.slip_threshold)
        if not 0.0 < x < 1.0:
            raise AntislipInputError(
                f"slip_threshold = {x} is outside (0, 1); a slip-ratio threshold lies in (0, 1)"
            )
        object.__setattr__(self, "slip_threshold", x)
        for name in ("cut_rate", "restore_rate", "v_guard"):
            object.__setattr__(self, name, _validate.positive(name, getattr(self, name)))

    def to_dict(self) -> dict[str, float]:
        """All fields as a plain dict."""
        return asdict(self)


def traction_packed(
    pi: PIParams, limiter: SlipLimiterParams, vehicle: VehicleParams | None = None
) -> np.ndarray:
    """The float64 array [`traction_velocity_control`][] takes (``PI_*`` then ``TC_*``).

    The wheel radius r and half-axle b of ``vehicle`` (Table 1 by default) turn the
    encoder readings and the body velocities into the slip estimate.
    """
    vp = vehicle or VehicleParams()
    extra = [
        limiter.slip_threshold,
        limiter.cut_rate,
        limiter.restore_rate,
        limiter.v_guard,
        vp.r,
        vp.b,
    ]
    return np.concatenate([pi.packed(), np.array(extra)])


def _limited_pi_state(size: int, tau_max: float) -> np.ndarray:
    # Both states: the PI's, then the left and right wheel torque limits (at tau_max [N m]),
    # then zeros.
    s = np.zeros(size)
    s[:N_PI_STATE] = pi_initial_state()
    s[N_PI_STATE : N_PI_STATE + 2] = tau_max
    return s


def traction_initial_state(tau_max: float = PIParams().tau_max) -> np.ndarray:
    """Zero integrators, both wheel limits at ``tau_max`` [N m], nothing applied yet."""
    return _limited_pi_state(N_TRACTION_STATE, tau_max)


@njit(cache=True)
def estimated_slip(phi_dot: float, v_c: float, r: float, v_guard: float) -> float:
    """Longitudinal slip ratio of a wheel from its encoder and the body speed there [-].

    ``(r phi_dot - v_c) / max(|r phi_dot|, |v_c|, v_guard)``: ``(r phi_dot - v_c) / (r
    phi_dot)`` when driving (in [0, 1] for a spinning wheel), ``/ v_c`` when braking (in
    [-1, 0] for a locking wheel), and the slip speed over ``v_guard`` near standstill.
    ``v_c = v -/+ b omega`` is the body's speed at the left/right wheel (eq. (9)).
    """
    ws = r * phi_dot
    den = max(abs(ws), max(abs(v_c), v_guard))
    return (ws - v_c) / den


@njit(cache=True)
def limit_update(
    lim: float, tau_prev: float, slip: float, thr: float, fall: float, rise: float, tmax: float
) -> float:
    """Next torque limit of a wheel [N m]: cut while ``|slip| > thr``, else restored.

    Slipping: ``max(0, min(lim, |tau_prev|) - fall)`` (the cut starts from the torque that
    made it slip); not slipping: ``min(tmax, lim + rise)``. ``fall`` and ``rise`` are the
    per-sample steps, rate times T.
    """
    if abs(slip) > thr:
        return max(0.0, min(lim, abs(tau_prev)) - fall)
    return min(tmax, lim + rise)


@njit(cache=True)
def traction_velocity_control(
    v: float,
    omega: float,
    v_d: float,
    omega_d: float,
    wl: float,
    wr: float,
    state: np.ndarray,
    params: np.ndarray,
) -> tuple[float, float]:
    """PI velocity control with a per-wheel slip limiter; see [`SlipLimiterParams`][].

    ``wl``, ``wr`` are the measured wheel spin speeds [rad/s]. The limits are updated from
    the slip at this instant (the response to the torques held over the last interval),
    then the PI law runs with them ([`pi_limited`][antislip.control.baselines.pi_limited]).
    """
    tmax = params[PI_TAU_MAX]
    T = params[PI_T]
    r, b, vg = params[TC_R], params[TC_B], params[TC_V_GUARD]
    thr = params[TC_THRESHOLD]
    fall = params[TC_CUT_RATE] * T
    rise = params[TC_RESTORE_RATE] * T
    sl = estimated_slip(wl, v - b * omega, r, vg)
    sr = estimated_slip(wr, v + b * omega, r, vg)
    lim_l = limit_update(state[TC_STATE_LIM_L], state[TC_STATE_TAU_L], sl, thr, fall, rise, tmax)
    lim_r = limit_update(state[TC_STATE_LIM_R], state[TC_STATE_TAU_R], sr, thr, fall, rise, tmax)
    tl, tr = pi_limited(v, omega, v_d, omega_d, state, params, lim_l, lim_r)
    state[TC_STATE_LIM_L] = lim_l
    state[TC_STATE_LIM_R] = lim_r
    state[TC_STATE_TAU_L] = tl
    state[TC_STATE_TAU_R] = tr
    state[TC_STATE_SLIP_L] = sl
    state[TC_STATE_SLIP_R] = sr
    return tl, tr


# --- oracle (told the true grip) -----------------------------------------------------


@dataclass(frozen=True)
class OracleParams:
    """What the oracle needs besides the PI gains: the static wheel loads and the radius.

    Parameters
    ----------
    normal_load_l, normal_load_r : float
        Static normal load on the left and right driven wheel [N].
    r : float
        Driving-wheel radius [m].
    margin : float
        Fraction of the peak torque ``mu_peak N r`` the cap allows, in (0, 1]. At the peak
        of the mu-slip curve the wheel's spin mode changes from stable to unstable: with
        the torque there the wheel can never slow relative to the ground, and any
        perturbation past the peak spins it up (a step to 1.5 m/s on snow does at 0.65 s
        with margin 1). 0.95 keeps the wheel on the rising branch (set a priori, the same
        for every surface; 0.98 already holds on snow and ice).
    """

    normal_load_l: float
    normal_load_r: float
    r: float = VehicleParams().r
    margin: float = 0.95

    def __post_init__(self) -> None:
        for name in ("normal_load_l", "normal_load_r", "r"):
            object.__setattr__(self, name, _validate.positive(name, getattr(self, name)))
        k = _validate.finite("margin", self.margin)
        if not 0.0 < k <= 1.0:
            raise AntislipInputError(
                f"margin = {k} is outside (0, 1]; the cap is a fraction of the peak torque"
            )
        object.__setattr__(self, "margin", k)

    @classmethod
    def from_vehicle(cls, vehicle: VehicleParams | None = None) -> OracleParams:
        """The static loads of ``vehicle`` ([`VehicleParams.static_loads`][]) and its r."""
        vp = vehicle or VehicleParams()
        n_wheel = vp.static_loads()[1]
        return cls(normal_load_l=n_wheel, normal_load_r=n_wheel, r=vp.r)

    def to_dict(self) -> dict[str, float]:
        """All fields as a plain dict."""
        return asdict(self)


def oracle_packed(pi: PIParams, oracle: OracleParams) -> np.ndarray:
    """The float64 array [`oracle_velocity_control`][] takes (``PI_*`` then ``OR_*``)."""
    extra = [oracle.normal_load_l, oracle.normal_load_r, oracle.r, oracle.margin]
    return np.concatenate([pi.packed(), np.array(extra)])


def oracle_initial_state(tau_max: float = PIParams().tau_max) -> np.ndarray:
    """Zero integrators, caps at ``tau_max`` [N m]."""
    return _limited_pi_state(N_ORACLE_STATE, tau_max)


@njit(cache=True)
def oracle_velocity_control(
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
) -> tuple[float, float]:
    """TOLD THE TRUE GRIP, not a controller: the PI with each wheel capped at ``k g N r`` [N m].

    ``g_l``, ``g_r`` are the true grips the plant reports (the peak friction coefficient
    mu_peak under each wheel for the ``tyre`` variant; a real robot cannot know them).
    ``g N r`` is the largest steady torque the surface can carry under the static load N;
    the cap is ``min(tau_max, k g N r)`` with k the margin ([`OracleParams`][]). The
    wheel speeds are not used.
    """
    tmax = params[PI_TAU_MAX]
    kr = params[OR_R] * params[OR_MARGIN]
    cap_l = min(tmax, max(0.0, g_l) * params[OR_LOAD_L] * kr)
    cap_r = min(tmax, max(0.0, g_r) * params[OR_LOAD_R] * kr)
    state[OR_STATE_CAP_L] = cap_l
    state[OR_STATE_CAP_R] = cap_r
    return pi_limited(v, omega, v_d, omega_d, state, params, cap_l, cap_r)


# --- Python wrappers -----------------------------------------------------------------


def _checked(values: list[float]) -> np.ndarray:
    return _validate.finite_array("controller inputs", values)


class DesignedSettings:
    """Base of the designed part of a parameter record (a scenario's ``[controller.NAME]``
    table): the fields a design procedure chooses, checked by the rules of the full record
    ``PARAMS``; the drivetrain figures come from the robot driven ([`params`][])."""

    #: The full parameter record, with ``for_vehicle(vehicle, **settings)``.
    PARAMS: ClassVar[Any]

    def __post_init__(self) -> None:
        values = self.to_dict()
        checked = self.PARAMS(**values)
        for name in values:
            object.__setattr__(self, name, getattr(checked, name))

    def params(self, vehicle: VehicleParams) -> Any:
        """These settings on ``vehicle``'s drivetrain (``PARAMS.for_vehicle``)."""
        return self.PARAMS.for_vehicle(vehicle, **self.to_dict())

    def to_dict(self) -> dict[str, float]:
        """All fields as a plain dict."""
        return asdict(self)  # type: ignore[call-overload]


class EncoderController:
    """Base of the Python classes of the compiled controllers that read the wheel encoders:
    a packed parameter array, a state, and the compiled step ``KERNEL(v, omega, v_d, omega_d,
    wl, wr, state, params)``; a subclass sets ``self._p`` and says its start (`initial`)."""

    #: It reads the wheel encoders: ``step(v, omega, v_d, omega_d, wl, wr)``.
    measures_wheels = True
    #: The compiled step (a numba dispatcher, kept unbound: ``staticmethod``).
    KERNEL: ClassVar[Any]
    _p: np.ndarray
    state: np.ndarray

    def initial(self) -> np.ndarray:
        """The state it starts from (and returns to on `reset`)."""
        raise NotImplementedError

    def reset(self) -> None:
        """Zero the integrators and the estimates; restore both wheel limits."""
        self.state = self.initial()

    def step(
        self, v: float, omega: float, v_d: float, omega_d: float, wl: float, wr: float
    ) -> tuple[float, float]:
        """(tau_l, tau_r) [N m] for measured (v, omega), commands and wheel speeds [rad/s]."""
        x = _checked([v, omega, v_d, omega_d, wl, wr])
        tl, tr = self.KERNEL(x[0], x[1], x[2], x[3], x[4], x[5], self.state, self._p)
        return float(tl), float(tr)

    __call__ = step


class TractionController(EncoderController):
    """The traction-control baseline holding its state between calls."""

    KERNEL = staticmethod(traction_velocity_control)

    def __init__(
        self,
        pi: PIParams | None = None,
        limiter: SlipLimiterParams | None = None,
        vehicle: VehicleParams | None = None,
    ) -> None:
        self.pi = pi or PIParams()
        self.limiter = limiter or SlipLimiterParams()
        self.vehicle = vehicle or VehicleParams()
        self._p = traction_packed(self.pi, self.limiter, self.vehicle)
        self.reset()

    def initial(self) -> np.ndarray:
        """Zero integrators, both wheel limits at the PI's tau_max."""
        return traction_initial_state(self.pi.tau_max)


class OracleController:
    """The told-the-surface oracle (not a controller a robot could field), with its state."""

    def __init__(self, oracle: OracleParams | None = None, pi: PIParams | None = None) -> None:
        self.pi = pi or PIParams()
        self.oracle = oracle or OracleParams.from_vehicle()
        self._p = oracle_packed(self.pi, self.oracle)
        self.state = oracle_initial_state(self.pi.tau_max)

    def reset(self) -> None:
        """Zero the integrators."""
        self.state = oracle_initial_state(self.pi.tau_max)

    def step(
        self,
        v: float,
        omega: float,
        v_d: float,
        omega_d: float,
        wl: float,
        wr: float,
        g_l: float,
        g_r: float,
    ) -> tuple[float, float]:
        """(tau_l, tau_r) [N m]; ``g_l``, ``g_r`` are the true grips (mu_peak) [-]."""
        x = _checked([v, omega, v_d, omega_d, wl, wr, g_l, g_r])
        tl, tr = oracle_velocity_control(
            x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], self.state, self._p
        )
        return float(tl), float(tr)

    __call__ = step
