"""Drivetrain and normal loads of the ``tyre`` variant: a geared DC motor per wheel, load transfer.

Beyond the paper (docs/tyre-model.md, "Drivetrain" and "Load transfer", has the equations,
the sources of the defaults and the reasons).

Motor and drive ([`wheel_torque`][]). Each driving wheel has a permanent-magnet DC motor
(torque constant k, equal to its back-EMF constant in SI units; winding resistance R)
behind a gearbox of ratio N and efficiency eta, fed by a current-controlled drive with
supply voltage V and current limit i_max. The drive turns the controller's torque command
into a current command with its nominal gain, ``i_cmd = tau / (N eta k)``, holds it within
+-i_max, and can hold a current only while the voltage it needs, ``R i + k N phi_dot``, is
within +-V (the back-EMF limit). The winding's inductance is left out: its time constant
L / R is about a millisecond, a tenth of the sampling interval (docs/tyre-model.md). At the
wheel, ``M = eta N k i`` while the motor drives the wheel (k i and phi_dot of one sign) and
``M = N k i / eta`` while the wheel drives the motor (braking), so the gearbox always
loses power (the usual constant-efficiency model of a gearbox), with a continuous passage
between the two below a rim speed of 1 cm/s.

Loads ([`solve_loads`][]). With the centre of gravity at height h, a (forward) distance
a = m_c d / m ahead of P, the passive wheels at L ahead of P and the driving wheels at
+-b, the moments about the centre of gravity of the ground forces (horizontal X, Y and the
three normal loads) vanish when the body does not pitch or roll:

    N_f = (m g a - h X) / L,   N_l + N_r = m g - N_f,   N_l - N_r = -h Y / b.

X and Y are the sums of the horizontal ground forces, which are themselves proportional to
the loads (tyre force ``N mu(s) (s_x, k_y s_y) / s``, rolling resistance ``c_rr N_f``): the
loads and the forces form one linear system, solved exactly (2 x 2 in X, Y) at every
evaluation of the right-hand side, so there is no algebraic loop and no lag.
"""

from __future__ import annotations

import math

from numba import njit

from antislip.model.params import (
    P_B,
    P_CGH,
    P_FRONT,
    P_GEAR,
    P_GEFF,
    P_IMAX,
    P_KT,
    P_LOAD,
    P_LOAD_FRONT,
    P_R,
    P_RES,
    P_VOLT,
    ParamsLike,
)

#: Rim speed [m/s] over which the gearbox's efficiency passes from 1/eta (driven) through 1
#: (at rest) to eta (driving): a tenth of the tyre's low-speed blend, so that a start from
#: rest gets the excess torque of eta^0 = 1 for a few milliseconds only.
GEAR_BLEND = 0.01


@njit(cache=True)
def motor_current(tau: float, phi_dot: float, p: ParamsLike) -> tuple[float, float]:
    """Motor current [A] the drive sets for the torque command ``tau``, and its phi_dot partial.

    ``i = tau / (N eta k)``, clipped to the current limit, then to what the supply voltage
    can drive against the back-EMF: ``(-V - k N phi_dot) / R <= i <= (V - k N phi_dot) / R``.

    Parameters
    ----------
    tau : float
        Commanded wheel torque [N m].
    phi_dot : float
        Wheel spin speed [rad/s].
    p : packed parameters ([`packed`][antislip.model.params.VehicleParams.packed]).

    Returns
    -------
    tuple of float
        (current [A], its partial derivative in phi_dot [A s/rad]).
    """
    n = p[P_GEAR]
    k = p[P_KT]
    res = p[P_RES]
    i_max = p[P_IMAX]
    i = tau / (n * p[P_GEFF] * k)
    i = min(max(i, -i_max), i_max)
    emf = k * n * phi_dot
    hi = (p[P_VOLT] - emf) / res
    lo = (-p[P_VOLT] - emf) / res
    if i > hi:
        return hi, -k * n / res
    if i < lo:
        return lo, -k * n / res
    return i, 0.0


@njit(cache=True)
def wheel_torque(tau: float, phi_dot: float, p: ParamsLike) -> tuple[float, float, float]:
    """Torque the drivetrain delivers at the wheel for the command ``tau``.

    The gearbox passes ``eta^q N k i`` with ``q = clip(sgn(i) r phi_dot / GEAR_BLEND, -1, 1)``:
    ``eta N k i`` while the motor drives the wheel at a rim speed beyond ``GEAR_BLEND``,
    ``N k i / eta`` while the wheel drives the motor, and a continuous passage between them
    near standstill, where the loss ``(1 - eta^q) k i N phi_dot`` stays >= 0. (A jump from
    eta to 1/eta at phi_dot = 0 lets a braked wheel stick there, a sliding mode that neither
    ROS2 nor Radau resolves; any continuous passage with a loss >= 0 has eta^0 = 1 at rest.)

    Parameters
    ----------
    tau : float
        Commanded wheel torque [N m].
    phi_dot : float
        Wheel spin speed [rad/s].
    p : packed parameters.

    Returns
    -------
    tuple of float
        (wheel torque [N m], its partial derivative in phi_dot [N m s/rad], motor current
        [A]).
    """
    i, di = motor_current(tau, phi_dot, p)
    gain = p[P_GEAR] * p[P_KT]
    sgn = 1.0 if i >= 0.0 else -1.0
    scale = p[P_R] / GEAR_BLEND
    q = sgn * phi_dot * scale
    dq = sgn * scale
    if q >= 1.0:
        q, dq = 1.0, 0.0
    elif q <= -1.0:
        q, dq = -1.0, 0.0
    eff = math.exp(q * math.log(p[P_GEFF]))
    return gain * eff * i, gain * eff * (di + i * math.log(p[P_GEFF]) * dq), i


@njit(cache=True)
def drivetrain_losses(tau: float, phi_dot: float, p: ParamsLike) -> tuple[float, float, float]:
    """(electrical power drawn, copper loss, gearbox loss) of one wheel's drive [W].

    Electrical power ``(R i + k N phi_dot) i`` = copper loss ``R i^2`` + the motor's
    mechanical power ``k i N phi_dot``; gearbox loss = that mechanical power minus the
    power at the wheel ``M phi_dot`` (never negative).
    """
    m, _, i = wheel_torque(tau, phi_dot, p)
    copper = p[P_RES] * i * i
    mech = p[P_KT] * i * p[P_GEAR] * phi_dot
    return copper + mech, copper, mech - m * phi_dot


@njit(cache=True)
def solve_loads(
    flx: float, fly: float, frx: float, fry: float, gx: float, gy: float, p: ParamsLike
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """Normal loads with load transfer, from the ground forces per newton of load.

    Parameters
    ----------
    flx, fly, frx, fry : float
        Tyre force of the left and right driving wheel (body frame, along and across the
        heading) per newton of its normal load: ``mu(s) (s_x, k_y s_y) / s``.
    gx, gy : float
        Rolling-resistance force of the passive wheels per newton of their load.
    p : packed parameters.

    Returns
    -------
    tuple of float
        ``(N_l, N_r, N_f, a00, a01, a10, a11, alpha, beta)``: the loads [N] of the left and
        right driving wheel and the passive wheels, then the matrix A of the linear system
        ``A (X, Y) = (X, Y) at the static loads`` (row-major) and the transfer gains
        alpha = h / (2 L), beta = h / (2 b), which the Jacobian reuses
        (`antislip.model.tyre_forces._rhs`). Where the passive wheels would lift (a ground
        force beyond m g a / h forward), they carry nothing and the driving wheels the
        whole weight (and the system returned is the identity with zero gains: the Jacobian
        holds those loads); a driving wheel that would lift carries nothing. The motors cannot
        push the default robot that far (docs/tyre-model.md).
    """
    h = p[P_CGH]
    alpha = 0.5 * h / p[P_FRONT]
    beta = 0.5 * h / p[P_B]
    lam = 2.0 * alpha
    n0 = p[P_LOAD]
    nf0 = p[P_LOAD_FRONT]
    # X = N_l flx + N_r frx + N_f gx with N_l,r = n0 + alpha X -/+ beta Y, N_f = nf0 - lam X.
    a00 = 1.0 - alpha * (flx + frx) + lam * gx
    a01 = -beta * (frx - flx)
    a10 = -alpha * (fly + fry) + lam * gy
    a11 = 1.0 - beta * (fry - fly)
    c0 = n0 * (flx + frx) + nf0 * gx
    c1 = n0 * (fly + fry) + nf0 * gy
    det = a00 * a11 - a01 * a10
    if not det > 0.0:
        # Past h f = min(L, b) the system changes sign (a centre of gravity so high that a
        # wheel would lift before the ground's grip is used): outside this model. Its loads
        # are nan, so the run stops as diverged at this step, never with loads of the
        # wrong sign (a robot that silently never moves).
        nan = math.nan
        return nan, nan, nan, a00, a01, a10, a11, alpha, beta
    big_x = (a11 * c0 - a01 * c1) / det
    big_y = (a00 * c1 - a10 * c0) / det
    n_f = nf0 - lam * big_x
    if n_f < 0.0:
        # The passive wheels lift (a wheelie): the driving wheels carry the weight, shared
        # by the roll balance alone, N_l - N_r = -2 beta Y (the pitch is not modelled).
        n_f = 0.0
        weight = 2.0 * n0 + nf0
        diff = -beta * weight * (fly + fry) / (1.0 + beta * (fly - fry))
        n_l, n_r = 0.5 * (weight + diff), 0.5 * (weight - diff)
        # the Jacobian then holds the loads (identity system, no transfer gains)
        return max(n_l, 0.0), max(n_r, 0.0), n_f, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0
    else:
        n_l = n0 + alpha * big_x - beta * big_y
        n_r = n0 + alpha * big_x + beta * big_y
    return max(n_l, 0.0), max(n_r, 0.0), n_f, a00, a01, a10, a11, alpha, beta
