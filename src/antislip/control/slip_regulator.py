"""A slip-ratio regulator tracking an on-line estimate of the optimal slip, over the PI loop.

After I. I. Sunusi, J. Zhou, C. Sun, Z. Wang, J. Zhao and Y. Wu, "Development of Online
Adaptive Traction Control for Electric Robotic Tractors", Energies 14(12), 3394, 2021
(our own implementation; docs/baselines.md, "Slip-ratio regulator", says which parts are
theirs and which choices are ours). Per driven wheel, at every sampling instant:

1. **Slip** from the encoder and the measured body velocities (the robot measures v):
   [`estimated_slip`][antislip.control.traction.estimated_slip] with ``v_c = v -/+ b omega``.
2. **Longitudinal force** from the wheel equation ``J phi_dot' = T - r F_x``, low-pass
   filtered ([`force_estimate`][antislip.control.mtte.force_estimate]; in its boundary layer the
   paper's sliding-mode observer is such a first-order filter of the same quantity), and
   the friction used ``mu_hat = F_x_hat / N`` with N the static normal load.
3. **Optimal slip by interpolation between Burckhardt curves**: at the present slip s,
   the reference surfaces' friction values ``mu_i(s)`` bracket ``mu_hat``; the estimate
   is the same interpolation between their optimal slips
   ([`interpolated_optimal_slip`][]). A curve's optimal slip is
   ``s_opt = ln(c1 c2 / c3) / c2`` (c3 > 0); a curve with c3 = 0 (ice) has no interior
   maximum and takes its saturation point ``s_sat = -ln(1 - q) / c2``, where it reaches
   the fraction q of c1 ([`optimal_slip`][]). The estimate is updated only while the
   wheel drives with a slip above ``slip_min`` (below it the curves cannot be told apart
   through the sensor noise). The target is ``s_d = max(s_opt_hat, slip_floor)``.
4. **Integral sliding-mode limit** (ISMC): with the error ``e = s - s_d`` and the
   surface ``sigma = e + k_i int(e)``, the torque that makes ``e' = -k_i e - eta
   sat(sigma / phi)`` is (from ``s = 1 - v_c / (r phi_dot)``, its derivative and the
   wheel equation, with D the slip's denominator)

       T_lim = r F_x_hat + J (D (-k_i e - eta sat(sigma / phi)) + v_c') / (r (1 - s)).

   The limit engages when the slip first exceeds ``s_d`` (the integral starts at zero)
   and disengages once it no longer binds (the PI's demand is below it) with the slip
   below ``s_d``; disengaged, the wheel's limit is ``tau_max`` and the controller is the
   PI bit for bit. The wheel's torque is capped at ``min(tau_max, max(0, T_lim))``.

Braking is handled as the mirror image (slip, force and torque taken in the direction of
the demanded torque), an approximation: in braking the slip's denominator is |v|, not the
rim speed, and the exact limit has no 1 / (1 - s) factor on its rate term and (1 + s) in
place of 1 / (1 - s) on its acceleration term, which this mirror leaves as in driving.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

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
from antislip.control.mtte import delivered_torque, force_estimate
from antislip.control.traction import DesignedSettings, EncoderController, estimated_slip
from antislip.errors import AntislipInputError
from antislip.model.params import VehicleParams
from antislip.model.surfaces import DRY, ICE, SNOW, WET, Surface, burckhardt, optimal_slip

#: Reference curves of the interpolation: Burckhardt's published sets (model.surfaces).
REFERENCE_SURFACES: tuple[Surface, ...] = (DRY, WET, SNOW, ICE)

#: Its dispatch code in the compiled loop (:mod:`antislip.loops.step`).
SLIP_REGULATOR_CODE = 8
# Packed parameters: the PI's N_PI entries, then these, then per reference surface
# (c1, c2, c3, s_opt), SR_N_REF of them.
(
    SR_J, SR_R, SR_B, SR_LOAD, SR_V_GUARD, SR_TAU_F, SR_K_I, SR_ETA, SR_PHI, SR_FLOOR,
    SR_SLIP_MIN, SR_STALL, SR_FREE, SR_N_REF,
) = range(N_PI, N_PI + 14)  # fmt: skip
SR_REF0 = N_PI + 14
# State: the PI's, then per wheel (left, right) the entries below; then a started flag.
(
    SR_W, SR_F, SR_TAU, SR_VC, SR_SOPT, SR_ACTIVE, SR_INT, SR_LIM, SR_SLIP,
) = range(9)  # fmt: skip
SR_PER_WHEEL = 9
SR_LEFT, SR_RIGHT = N_PI_STATE, N_PI_STATE + SR_PER_WHEEL
SR_STATE_STARTED = N_PI_STATE + 2 * SR_PER_WHEEL
N_SLIP_REGULATOR_STATE = SR_STATE_STARTED + 1


def sr_index(wheel: int, entry: int) -> int:
    """Index in the state of ``entry`` (``SR_W`` ... ``SR_SLIP``) of wheel 0 (left) or 1."""
    return (SR_LEFT, SR_RIGHT)[wheel] + entry


@dataclass(frozen=True)
class SlipRegulatorParams:
    """The slip-ratio regulator (ISMC on an on-line optimal-slip estimate) and its robot.

    Parameters
    ----------
    k_i : float
        Integral gain of the sliding surface, and the rate of the error's linear decay
        ``e' = -k_i e`` on the surface [1/s].
    eta : float
        Reaching (switching) gain [1/s]: slip rate the switching term commands.
    phi : float
        Boundary layer of the switching term (``sat(sigma / phi)``) [-].
    slip_floor : float
        Lowest slip target [-]: slip under the sensor noise cannot be regulated.
    slip_min : float
        Least driving slip at which the optimal-slip estimate is updated [-].
    v_guard : float
        Low-speed guard of the slip estimate's denominator [m/s]
        ([`estimated_slip`][antislip.control.traction.estimated_slip]).
    tau_force : float
        Time constant of the force estimate's low-pass filter [s].
    saturation : float
        Fraction of c1 that defines the optimal slip of a curve without a maximum, in (0, 1).
    inertia : float
        Drivetrain inertia at the wheel J [kg m^2]; default VehicleParams' ``wheel_inertia``
        (wheel and reflected rotor).
    normal_load : float
        Static normal load on one driven wheel N [N]; default VehicleParams'.
    r, b : float
        Wheel radius and half axle [m].
    stall_torque, free_speed : float
        Motor envelope [N m], [rad/s], to read back the delivered torque.
    surfaces : tuple of Surface
        Reference curves of the interpolation (at least two).
    """

    k_i: float = 50.0
    eta: float = 5.0
    phi: float = 0.05
    slip_floor: float = 0.1
    slip_min: float = 0.1
    v_guard: float = 1.0
    tau_force: float = 0.02
    saturation: float = 0.95
    inertia: float = VehicleParams().wheel_inertia
    normal_load: float = VehicleParams().static_loads()[1]
    r: float = VehicleParams().r
    b: float = VehicleParams().b
    stall_torque: float = VehicleParams().motor_stall_torque
    free_speed: float = VehicleParams().motor_free_speed
    surfaces: tuple[Surface, ...] = field(default=REFERENCE_SURFACES)

    def __post_init__(self) -> None:
        for name in ("k_i", "eta", "tau_force"):
            object.__setattr__(self, name, _validate.non_negative(name, getattr(self, name)))
        for name in ("phi", "v_guard", "inertia", "normal_load", "r", "b", "stall_torque",
                     "free_speed"):  # fmt: skip
            object.__setattr__(self, name, _validate.positive(name, getattr(self, name)))
        for name in ("slip_floor", "slip_min", "saturation"):
            x = _validate.finite(name, getattr(self, name))
            if not 0.0 < x < 1.0:
                raise AntislipInputError(f"{name} = {x} is outside (0, 1)")
            object.__setattr__(self, name, x)
        if len(self.surfaces) < 2 or not all(isinstance(s, Surface) for s in self.surfaces):
            raise AntislipInputError(
                f"surfaces has {len(self.surfaces)} entries; the interpolation needs at "
                "least two Surface curves"
            )

    @classmethod
    def for_vehicle(cls, vehicle: VehicleParams, **regulator: float) -> SlipRegulatorParams:
        """The robot figures of ``vehicle`` (wheel_inertia, static load, r, b, motor), the rest."""
        return cls(
            inertia=vehicle.wheel_inertia,
            normal_load=vehicle.static_loads()[1],
            r=vehicle.r,
            b=vehicle.b,
            stall_torque=vehicle.motor_stall_torque,
            free_speed=vehicle.motor_free_speed,
            **regulator,  # type: ignore[arg-type]
        )

    def to_dict(self) -> dict[str, object]:
        """All fields as a plain dict (surfaces by their own dicts)."""
        d = asdict(self)
        d["surfaces"] = [s.to_dict() for s in self.surfaces]
        return d


@dataclass(frozen=True)
class SlipRegulatorSettings(DesignedSettings):
    """The designed part of [`SlipRegulatorParams`][]: a scenario's
    ``[controller.slip-regulator]`` table.

    The defaults are the design's (docs/baselines.md); the robot's figures come from the
    robot the scenario drives and the reference curves are the published four
    (``params(vehicle)``). Fields as [`SlipRegulatorParams`][]'.
    """

    PARAMS = SlipRegulatorParams

    k_i: float = SlipRegulatorParams.k_i
    eta: float = SlipRegulatorParams.eta
    phi: float = SlipRegulatorParams.phi
    slip_floor: float = SlipRegulatorParams.slip_floor
    slip_min: float = SlipRegulatorParams.slip_min
    v_guard: float = SlipRegulatorParams.v_guard
    tau_force: float = SlipRegulatorParams.tau_force
    saturation: float = SlipRegulatorParams.saturation


def slip_regulator_packed(pi: PIParams, reg: SlipRegulatorParams) -> np.ndarray:
    """The float64 array [`slip_regulator_control`][] takes (``PI_*``, ``SR_*``, curves)."""
    extra = [
        reg.inertia, reg.r, reg.b, reg.normal_load, reg.v_guard, reg.tau_force, reg.k_i,
        reg.eta, reg.phi, reg.slip_floor, reg.slip_min, reg.stall_torque, reg.free_speed,
        float(len(reg.surfaces)),
    ]  # fmt: skip
    for s in reg.surfaces:
        extra += [s.c1, s.c2, s.c3, optimal_slip(s.c1, s.c2, s.c3, reg.saturation)]
    return np.concatenate([pi.packed(), np.array(extra)])


def slip_regulator_initial_state(
    reg: SlipRegulatorParams | None = None, tau_max: float = PIParams().tau_max
) -> np.ndarray:
    """Zero integrators, limits at ``tau_max``; the optimal-slip estimate starts at the
    largest of the reference curves' (so nothing is limited before the road is known)."""
    r = reg or SlipRegulatorParams()
    s = np.zeros(N_SLIP_REGULATOR_STATE)
    s[:N_PI_STATE] = pi_initial_state()
    prior = max(optimal_slip(c.c1, c.c2, c.c3, r.saturation) for c in r.surfaces)
    for w in (0, 1):
        s[sr_index(w, SR_LIM)] = tau_max
        s[sr_index(w, SR_SOPT)] = prior
    return s


@njit(cache=True)
def interpolated_optimal_slip(slip: float, mu_hat: float, prm: np.ndarray) -> float:
    """Optimal slip [-] interpolated between the reference curves that bracket ``mu_hat``.

    At the slip ``slip`` each reference curve gives ``mu_i(slip)``; with the two curves
    whose values are the nearest below and above ``mu_hat`` (weights by linear
    interpolation in mu), the result is the same combination of their optimal slips;
    beyond the lowest or highest curve, that curve's optimal slip.
    """
    n = int(prm[SR_N_REF])
    lo_mu, hi_mu = -1e300, 1e300
    lo_s = hi_s = -1.0
    for i in range(n):
        j = SR_REF0 + 4 * i
        mu = burckhardt(slip, prm[j], prm[j + 1], prm[j + 2])
        if mu <= mu_hat and mu > lo_mu:
            lo_mu, lo_s = mu, prm[j + 3]
        if mu >= mu_hat and mu < hi_mu:
            hi_mu, hi_s = mu, prm[j + 3]
    if lo_s < 0.0:
        return hi_s
    if hi_s < 0.0:
        return lo_s
    if hi_mu - lo_mu <= 0.0:
        return 0.5 * (lo_s + hi_s)
    w = (mu_hat - lo_mu) / (hi_mu - lo_mu)
    return lo_s + w * (hi_s - lo_s)


@njit(cache=True)
def ismc_limit(
    e: float, integral: float, slip: float, f_hat: float, vc_dot: float, den: float,
    prm: np.ndarray,
) -> float:  # fmt: skip
    """The integral sliding-mode torque limit [N m] (module docstring, step 4).

    ``e`` the slip error, ``integral`` its time integral [s], ``slip`` the slip, ``f_hat``
    the force estimate [N], ``vc_dot`` the chassis acceleration at the wheel [m/s^2] and
    ``den`` the slip's denominator D [m/s], all in the direction of the demanded torque.
    """
    sigma = e + prm[SR_K_I] * integral
    sat = min(1.0, max(-1.0, sigma / prm[SR_PHI]))
    rate = -prm[SR_K_I] * e - prm[SR_ETA] * sat
    r = prm[SR_R]
    grip = max(0.05, 1.0 - slip)
    return r * f_hat + prm[SR_J] * (den * rate + vc_dot) / (r * grip)


@njit(cache=True)
def _wheel_update(
    state: np.ndarray, base: int, w_now: float, vc: float, demand: float, prm: np.ndarray
) -> float:
    """Update one wheel's estimates and regulator; its torque limit [N m]."""
    T = prm[PI_T]
    tmax = prm[PI_TAU_MAX]
    w_prev = state[base + SR_W]
    tau_m = delivered_torque(state[base + SR_TAU], w_prev, prm[SR_STALL], prm[SR_FREE])
    f_hat = force_estimate(
        state[base + SR_F], tau_m, w_prev, w_now, prm[SR_J], prm[SR_R], prm[SR_TAU_F], T
    )
    vc_dot = (vc - state[base + SR_VC]) / T
    slip = estimated_slip(w_now, vc, prm[SR_R], prm[SR_V_GUARD])
    den = max(abs(prm[SR_R] * w_now), max(abs(vc), prm[SR_V_GUARD]))
    sgn = 1.0 if demand >= 0.0 else -1.0
    s_dir, f_dir = sgn * slip, sgn * f_hat
    if s_dir > prm[SR_SLIP_MIN] and f_dir > 0.0:
        mu_hat = f_dir / prm[SR_LOAD]
        state[base + SR_SOPT] = interpolated_optimal_slip(s_dir, mu_hat, prm)
    target = max(state[base + SR_SOPT], prm[SR_FLOOR])
    e = s_dir - target
    active = state[base + SR_ACTIVE] != 0.0
    if not active and e > 0.0:
        active = True
        state[base + SR_INT] = 0.0
    lim = tmax
    if active:
        state[base + SR_INT] += e * T
        lim = ismc_limit(e, state[base + SR_INT], s_dir, f_dir, sgn * vc_dot, den, prm)
        lim = min(tmax, max(0.0, lim))
        if e < 0.0 and abs(demand) <= lim:
            active = False
            lim = tmax
    state[base + SR_ACTIVE] = 1.0 if active else 0.0
    state[base + SR_F] = f_hat
    state[base + SR_VC] = vc
    state[base + SR_W] = w_now
    state[base + SR_SLIP] = slip
    state[base + SR_LIM] = lim
    return lim


@njit(cache=True)
def slip_regulator_control(
    v: float,
    omega: float,
    v_d: float,
    omega_d: float,
    wl: float,
    wr: float,
    state: np.ndarray,
    params: np.ndarray,
) -> tuple[float, float]:
    """PI velocity control with each driven wheel's slip held at most at its optimum.

    ``wl``, ``wr`` are the measured wheel spin speeds [rad/s], ``v``, ``omega`` the
    measured body velocities. The PI's unlimited demand says in which direction each
    wheel drives; each wheel's regulator (module docstring) then sets its limit and the
    PI law runs with both ([`pi_limited`][antislip.control.baselines.pi_limited]).
    """
    tmax = params[PI_TAU_MAX]
    b = params[SR_B]
    bl, br = SR_LEFT, SR_RIGHT
    if state[SR_STATE_STARTED] != 0.0:
        # The demand the PI would make unlimited (its state is not touched here).
        probe = state[:N_PI_STATE].copy()
        dl, dr = pi_limited(v, omega, v_d, omega_d, probe, params, tmax, tmax)
        lim_l = _wheel_update(state, bl, wl, v - b * omega, dl, params)
        lim_r = _wheel_update(state, br, wr, v + b * omega, dr, params)
    else:
        lim_l = lim_r = tmax
        state[bl + SR_W], state[br + SR_W] = wl, wr
        state[bl + SR_VC], state[br + SR_VC] = v - b * omega, v + b * omega
        state[SR_STATE_STARTED] = 1.0
    tl, tr = pi_limited(v, omega, v_d, omega_d, state, params, lim_l, lim_r)
    state[bl + SR_TAU] = tl
    state[br + SR_TAU] = tr
    return tl, tr


class SlipRegulatorController(EncoderController):
    """The slip-ratio regulator over the PI loop, holding its state between calls."""

    KERNEL = staticmethod(slip_regulator_control)

    def __init__(
        self, pi: PIParams | None = None, regulator: SlipRegulatorParams | None = None
    ) -> None:
        self.pi = pi or PIParams()
        self.regulator = regulator or SlipRegulatorParams()
        self._p = slip_regulator_packed(self.pi, self.regulator)
        self.reset()

    def initial(self) -> np.ndarray:
        """Zero integrators, limits at the PI's tau_max, the prior optimal-slip estimate."""
        return slip_regulator_initial_state(self.regulator, self.pi.tau_max)
