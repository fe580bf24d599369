"""Maximum Transmissible Torque Estimation (MTTE) on top of the PI velocity loop.

After D. Yin, S. Oh and Y. Hori, "A novel traction control for EV based on maximum
transmissible torque estimation", IEEE Trans. Industrial Electronics 56(6), 2009,
pp. 2086-2094 (our own implementation of the method; docs/baselines.md, "MTTE", says
which equations are theirs and which choices are ours: we worked the limit out from the
wheel equation and the paper's stated idea, its abstract and introduction, without its
full text, and check each step by hand in tests/test_mtte.py).

Each driven wheel obeys ``J phi_dot' = T - r F_d``: drivetrain inertia J [kg m^2] at the
wheel, motor torque T [N m], wheel radius r [m] and the road's driving force F_d [N]. The
method needs only the wheel speed and the motor torque:

1. **Driving-force estimate** (the wheel equation inverted, low-pass filtered):
   ``F_d_hat = LPF_tau[(T - J phi_dot') / r]``, with ``phi_dot'`` the backward difference
   of the encoder over the last sampling interval and T the torque the motor delivered
   over it ([`delivered_torque`][]: a real robot reads it from the motor current).
2. **Relaxation factor** alpha in (0, 1]: while the tyre grips, the chassis acceleration
   at the wheel equals the rim acceleration, ``v_c' = r phi_dot'``; the method allows the
   rim to run ahead of the chassis by at most ``v_c' = alpha r phi_dot'`` (alpha = 1: no
   slip growth at all; smaller alpha relaxes the constraint). With ``F_d = M v_c'`` (M the
   mass one driven wheel moves) the wheel equation then gives the largest torque the
   road transmits without the slip growing faster than that:

       T_max = (J / (alpha M r) + r) F_d_hat.

3. **Torque limit**: the wheel's torque magnitude is capped at
   ``min(tau_max, max(torque_floor, T_max))`` (``torque_floor`` is ours: with no torque
   applied the estimate is zero and the limit would hold a robot at rest forever). It
   bounds the magnitude whatever the sign: a switch from driving to braking starts from
   the force the road took while driving.

No vehicle-speed measurement enters the limit (v and omega feed only the PI). The PI
law, its allocation and its anti-windup are
[`pi_limited`][antislip.control.baselines.pi_limited]'s, with the two limits of step 3.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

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
from antislip.control.traction import DesignedSettings, EncoderController
from antislip.errors import AntislipInputError
from antislip.model.params import VehicleParams

#: Its dispatch code in the compiled loop (:mod:`antislip.loops.step`).
MTTE_CODE = 7
# Packed MTTE parameters: the PI's N_PI entries, then these.
MT_ALPHA, MT_TAU, MT_J, MT_MASS, MT_R, MT_FLOOR, MT_STALL, MT_FREE = range(N_PI, N_PI + 8)
N_MTTE = N_PI + 8
# Its state: the PI's, then per wheel (left, right): the last encoder reading [rad/s], the
# filtered driving-force estimate [N], the torque commanded at the last instant [N m],
# the torque limit of this instant [N m]; then a flag set once the first reading is in.
(
    MT_STATE_W_L, MT_STATE_W_R, MT_STATE_F_L, MT_STATE_F_R, MT_STATE_TAU_L, MT_STATE_TAU_R,
    MT_STATE_LIM_L, MT_STATE_LIM_R, MT_STATE_STARTED,
) = range(N_PI_STATE, N_PI_STATE + 9)  # fmt: skip
N_MTTE_STATE = N_PI_STATE + 9


@dataclass(frozen=True)
class MTTEParams:
    """The MTTE torque limit (Yin, Oh and Hori, 2009) and the drivetrain it assumes.

    Parameters
    ----------
    alpha : float
        Relaxation factor, in (0, 1]: the least ratio of chassis to rim acceleration the
        limit allows (1: the rim may not run ahead of the chassis at all).
    tau : float
        Time constant of the first-order low-pass filter of the driving-force estimate [s].
    torque_floor : float
        Torque the limit never falls below [N m] (ours: it lets the robot start from rest).
    inertia : float
        Drivetrain inertia at the wheel J [kg m^2] (wheel plus reflected rotor inertia);
        the default is [`VehicleParams`][antislip.model.params.VehicleParams]' ``wheel_inertia``.
    mass_per_wheel : float
        Mass one driven wheel accelerates M [kg]; the default is half the robot's mass
        (two driven wheels move it).
    r : float
        Wheel radius [m].
    stall_torque, free_speed : float
        The motor's stall torque [N m] and free-running wheel speed [rad/s], from which
        the delivered torque is read back ([`delivered_torque`][]).
    """

    alpha: float = 0.3
    tau: float = 0.02
    torque_floor: float = 5.0
    inertia: float = VehicleParams().wheel_inertia
    mass_per_wheel: float = 0.5 * VehicleParams().m
    r: float = VehicleParams().r
    stall_torque: float = VehicleParams().motor_stall_torque
    free_speed: float = VehicleParams().motor_free_speed

    def __post_init__(self) -> None:
        a = _validate.finite("alpha", self.alpha)
        if not 0.0 < a <= 1.0:
            raise AntislipInputError(
                f"alpha = {a} is outside (0, 1]; the relaxation factor is a ratio of "
                "chassis to rim acceleration"
            )
        object.__setattr__(self, "alpha", a)
        object.__setattr__(self, "tau", _validate.non_negative("tau", self.tau))
        floor = _validate.non_negative("torque_floor", self.torque_floor)
        object.__setattr__(self, "torque_floor", floor)
        for name in ("inertia", "mass_per_wheel", "r", "stall_torque", "free_speed"):
            object.__setattr__(self, name, _validate.positive(name, getattr(self, name)))

    @classmethod
    def for_vehicle(cls, vehicle: VehicleParams, **limit: float) -> MTTEParams:
        """The drivetrain figures of ``vehicle`` (wheel_inertia, m / 2, r, motor), ``limit``."""
        return cls(
            inertia=vehicle.wheel_inertia,
            mass_per_wheel=0.5 * vehicle.m,
            r=vehicle.r,
            stall_torque=vehicle.motor_stall_torque,
            free_speed=vehicle.motor_free_speed,
            **limit,
        )

    @property
    def gain(self) -> float:
        """``J / (alpha M r) + r`` [m]: the maximum transmissible torque per newton."""
        return self.inertia / (self.alpha * self.mass_per_wheel * self.r) + self.r

    def to_dict(self) -> dict[str, float]:
        """All fields as a plain dict."""
        return asdict(self)


@dataclass(frozen=True)
class MTTESettings(DesignedSettings):
    """The designed part of [`MTTEParams`][]: a scenario's ``[controller.mtte]`` table.

    The defaults are the design's (docs/baselines.md); the drivetrain figures come from the
    robot the scenario drives (``params(vehicle)``). Fields as [`MTTEParams`][]'.
    """

    PARAMS = MTTEParams

    alpha: float = MTTEParams.alpha
    tau: float = MTTEParams.tau
    torque_floor: float = MTTEParams.torque_floor


def mtte_packed(pi: PIParams, mtte: MTTEParams) -> np.ndarray:
    """The float64 array [`mtte_velocity_control`][] takes (``PI_*`` then ``MT_*``)."""
    extra = [
        mtte.alpha,
        mtte.tau,
        mtte.inertia,
        mtte.mass_per_wheel,
        mtte.r,
        mtte.torque_floor,
        mtte.stall_torque,
        mtte.free_speed,
    ]
    return np.concatenate([pi.packed(), np.array(extra)])


def mtte_initial_state(tau_max: float = PIParams().tau_max) -> np.ndarray:
    """Zero integrators and estimates, limits at ``tau_max`` [N m], no reading yet."""
    s = np.zeros(N_MTTE_STATE)
    s[:N_PI_STATE] = pi_initial_state()
    s[MT_STATE_LIM_L] = s[MT_STATE_LIM_R] = tau_max
    return s


@njit(cache=True)
def delivered_torque(tau_cmd: float, phi_dot: float, stall: float, free: float) -> float:
    """The torque [N m] a wheel's motor delivers for ``tau_cmd`` at spin speed ``phi_dot``.

    What the motor current says (the robot's torque measurement), from the controller's own
    model of its drive: the current limit (``stall``, the most the wheel gets) and, when
    driving, the full-voltage line ``stall (1 - |phi_dot| / free)`` past which the back-EMF
    leaves no headroom, at the wheel speed read at the start of the interval. It leaves out
    the gearbox's loss, which the plant's drivetrain has ([`antislip.model.drivetrain`][]):
    an estimate, as a robot's would be.
    """
    t = min(max(tau_cmd, -stall), stall)
    if t > 0.0 and phi_dot > 0.0:
        return max(min(t, stall * (1.0 - phi_dot / free)), -stall)
    if t < 0.0 and phi_dot < 0.0:
        return min(max(t, -stall * (1.0 + phi_dot / free)), stall)
    return t


@njit(cache=True)
def force_estimate(
    f_prev: float, tau_m: float, w_prev: float, w_now: float, j: float, r: float, tau: float,
    T: float,
) -> float:  # fmt: skip
    """Next filtered driving-force estimate [N] of one wheel.

    The raw estimate ``(tau_m - j (w_now - w_prev) / T) / r`` is the mean force over the
    last interval of length T [s] (wheel equation: inertia j [kg m^2], radius r [m],
    delivered torque tau_m [N m], encoder readings w [rad/s]); the filter is the
    backward-Euler discretisation of ``1 / (tau s + 1)``: ``f += T / (tau + T) (raw - f)``.
    """
    raw = (tau_m - j * (w_now - w_prev) / T) / r
    return f_prev + T / (tau + T) * (raw - f_prev)


@njit(cache=True)
def transmissible_torque(f_hat: float, prm: np.ndarray) -> float:
    """``T_max = (J / (alpha M r) + r) |F_d_hat|`` [N m] (Yin, Oh and Hori's limit)."""
    gain = prm[MT_J] / (prm[MT_ALPHA] * prm[MT_MASS] * prm[MT_R]) + prm[MT_R]
    return gain * abs(f_hat)


@njit(cache=True)
def mtte_velocity_control(
    v: float,
    omega: float,
    v_d: float,
    omega_d: float,
    wl: float,
    wr: float,
    state: np.ndarray,
    params: np.ndarray,
) -> tuple[float, float]:
    """PI velocity control with each wheel capped at its maximum transmissible torque.

    ``wl``, ``wr`` are the measured wheel spin speeds [rad/s]; ``v`` and ``omega`` feed
    only the PI. The force estimates are updated from the interval that just ended (the
    torque delivered over it and the change of the encoder readings), then the limits
    ``min(tau_max, max(torque_floor, T_max))`` are set and the PI law runs with them.
    """
    tmax = params[PI_TAU_MAX]
    floor = params[MT_FLOOR]
    stall, free = params[MT_STALL], params[MT_FREE]
    if state[MT_STATE_STARTED] != 0.0:
        for w_now, iw, i_f, i_tau, i_lim in (
            (wl, MT_STATE_W_L, MT_STATE_F_L, MT_STATE_TAU_L, MT_STATE_LIM_L),
            (wr, MT_STATE_W_R, MT_STATE_F_R, MT_STATE_TAU_R, MT_STATE_LIM_R),
        ):
            w_prev = state[iw]
            tau_m = delivered_torque(state[i_tau], w_prev, stall, free)
            f_hat = force_estimate(
                state[i_f],
                tau_m,
                w_prev,
                w_now,
                params[MT_J],
                params[MT_R],
                params[MT_TAU],
                params[PI_T],
            )
            state[i_f] = f_hat
            state[i_lim] = min(tmax, max(floor, transmissible_torque(f_hat, params)))
    else:
        # No interval behind us yet: nothing is known about the road, the floor holds.
        state[MT_STATE_LIM_L] = state[MT_STATE_LIM_R] = min(tmax, floor)
        state[MT_STATE_STARTED] = 1.0
    tl, tr = pi_limited(
        v, omega, v_d, omega_d, state, params, state[MT_STATE_LIM_L], state[MT_STATE_LIM_R]
    )
    state[MT_STATE_W_L] = wl
    state[MT_STATE_W_R] = wr
    state[MT_STATE_TAU_L] = tl
    state[MT_STATE_TAU_R] = tr
    return tl, tr


class MTTEController(EncoderController):
    """The MTTE traction controller (PI + maximum transmissible torque), with its state."""

    KERNEL = staticmethod(mtte_velocity_control)

    def __init__(self, pi: PIParams | None = None, mtte: MTTEParams | None = None) -> None:
        self.pi = pi or PIParams()
        self.mtte = mtte or MTTEParams()
        self._p = mtte_packed(self.pi, self.mtte)
        self.reset()

    def initial(self) -> np.ndarray:
        """Zero integrators and estimates, both wheel limits at the PI's tau_max."""
        return mtte_initial_state(self.pi.tau_max)
