"""Fixed-step integration of the slip model over one sampling interval (zero-order hold).

The plant state is ``s = (x, y, theta, v, omega)``: posture (eqs. (5), (8)) and the reduced
velocity R of eq. (4). Over one sampling interval T the torques are held constant and the
state is advanced by ``substeps`` classical Runge-Kutta (RK4) steps.

When rho is read: at every RK stage. The anti-slip factors are part of the right-hand side,
``rho_l = rho(x_l, y_l)`` at the stage's posture (eqs. (19)/(20), with the erratum), so the
integrator is plain RK4 applied to one ODE; with smoothed zone edges it converges at fourth
order, and across a hard edge the error is first order in the sub-step, localised to the
crossing. The rate terms d/dt(1/rho) of eq. (15) come from the field's gradient and the
contact-point velocity, ``d rho_l/dt = (v - b omega) (cos(theta), sin(theta)) . grad rho``,
and vanish for hard edges (reading-decisions.md: impulses of negligible size, dropped).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from antislip.model.params import P_B, P_CAP_L, P_CAP_R, P_D, P_MC, P_R, ParamsLike
from antislip.model.roads import FieldArrays, contacts_from_heading, field_value, hard_field_value
from antislip.model.slip import friction_term, input_matrix, mass_matrix, reduced_accelerations
from antislip.model.tyre import (
    I_WL,
    I_WR,
    N_TYRE_STATE,
    tyre_loads,
    tyre_plant_step,
    tyre_slip,
)
from antislip.names import Variant

N_STATE = 5
IX, IY, ITHETA, IV, IOMEGA = range(N_STATE)
#: Integer code of the ``tyre`` variant (:mod:`antislip.model.tyre`).
TYRE = Variant.TYRE.code
#: The largest plant state of any variant (batch state arrays have this width).
MAX_STATE = N_TYRE_STATE
#: A run is called diverged when a state entry is non-finite or |v| [m/s], |omega| [rad/s]
#: exceed these (a 120 kg robot at 50 m/s has left any physical regime), or, under
#: ``tyre``, a wheel spins faster than ``WHEEL_BOUND`` [rad/s] (62.5 m/s of rim speed at
#: Table 1's r; the default drive holds a wheel near its free speed of 35.5 rad/s, so only a
#: user's drive with a far supply voltage lets a wheel on ice get there).
V_BOUND = 50.0
OMEGA_BOUND = 50.0
WHEEL_BOUND = 500.0


@njit(cache=True)
def state_size_code(variant: int) -> int:
    """Length of the plant state of the variant with integer code ``variant``."""
    return N_TYRE_STATE if variant == TYRE else N_STATE


def state_size(variant: int | str) -> int:
    """Length of the plant state of a variant (its name or integer code).

    5 for ``paper`` and ``traction``: (x, y, theta, v, omega); 8 for ``tyre``: those five,
    then the lateral velocity of P [m/s] and the wheel spin speeds phi_dot_l, phi_dot_r
    [rad/s].
    """
    code = variant if isinstance(variant, int) else Variant(variant).code
    return int(state_size_code(code))


def plant_state(state5: np.ndarray, variant: int | str, p: np.ndarray) -> np.ndarray:
    """The full plant state of a variant from (x, y, theta, v, omega).

    Under ``tyre`` the robot starts without side slip and with both wheels rolling
    (phi_dot = (v -/+ b omega) / r, eq. (9) at rho = 1). A state already of the variant's
    length is returned as a copy.
    """
    s5 = np.asarray(state5, dtype=np.float64)
    n = state_size(variant)
    if s5.shape == (n,):
        return s5.copy()
    out = np.zeros(n)
    out[:N_STATE] = s5[:N_STATE]
    if n == N_TYRE_STATE:
        out[I_WL] = (s5[3] - p[P_B] * s5[4]) / p[P_R]
        out[I_WR] = (s5[3] + p[P_B] * s5[4]) / p[P_R]
    return out


@njit(cache=True)
def state_diverged(s: np.ndarray, variant: int) -> bool:
    """Whether a plant state has left the physical regime (see ``V_BOUND``, ``WHEEL_BOUND``)."""
    if not (abs(s[3]) <= V_BOUND and abs(s[4]) <= OMEGA_BOUND):
        return True
    n = N_TYRE_STATE if variant == TYRE else N_STATE
    for i in range(n):
        if not np.isfinite(s[i]):
            return True
    if variant == TYRE:
        if not (abs(s[I_WL]) <= WHEEL_BOUND and abs(s[I_WR]) <= WHEEL_BOUND):
            return True
    return False


@njit(cache=True)
def wheel_readings(
    s: np.ndarray, g_l: float, g_r: float, p: np.ndarray, variant: int
) -> tuple[float, float, float, float]:
    """Wheel spin speeds and longitudinal slip ratios: (phi_dot_l, phi_dot_r, slip_l, slip_r).

    ``g_l``, ``g_r`` are the grips [`plant_step`][] returned for this state. For
    ``paper`` and ``traction`` they are the anti-slip factors rho, the wheel speeds
    [rad/s] follow from eq. (9), phi_dot = (v -/+ b omega) / (r rho), and the slip ratio
    (r phi_dot - v_c) / (r phi_dot) is 1 - rho (kinematic slip, whatever the speed).
    For ``tyre`` the wheel speeds are states and the slip ratio is
    (r phi_dot - v_c) / max(|r phi_dot|, |v_c|, v_blend) (docs/tyre-model.md).
    """
    if variant == TYRE:
        sl, sr = tyre_slip(s, p)
        return s[I_WL], s[I_WR], sl, sr
    v, w = s[3], s[4]
    b, r = p[P_B], p[P_R]
    return (v - b * w) / (r * g_l), (v + b * w) / (r * g_r), 1.0 - g_l, 1.0 - g_r


@njit(cache=True)
def wheel_loads(
    s: np.ndarray, p: np.ndarray, variant: int, field: FieldArrays
) -> tuple[float, float]:
    """Normal loads (N_l, N_r) [N] of the driving wheels: ``tyre`` only (load transfer
    included, [`antislip.model.tyre.tyre_loads`][]); nan for the paper variants, which
    have no loads."""
    if variant == TYRE:
        return tyre_loads(s, p, field)
    return np.nan, np.nan


@njit(cache=True)
def _factors(
    x: float,
    y: float,
    c: float,
    s: float,
    v: float,
    omega: float,
    p: ParamsLike,
    field: FieldArrays,
) -> tuple[float, float, float, float]:
    # Contact points of eqs. (19)/(20) with the erratum, from the heading's cos/sin so that
    # the hot path computes them once per stage.
    b = p[P_B]
    xl, yl, xr, yr = contacts_from_heading(x, y, c, s, b)
    rl, gxl, gyl = field_value(xl, yl, field)
    rr, gxr, gyr = field_value(xr, yr, field)
    if rl > p[P_CAP_L]:  # a capped wheel (fault injection) sees a flat, low factor
        rl, gxl, gyl = p[P_CAP_L], 0.0, 0.0
    if rr > p[P_CAP_R]:
        rr, gxr, gyr = p[P_CAP_R], 0.0, 0.0
    drl = (v - b * omega) * (c * gxl + s * gyl)
    drr = (v + b * omega) * (c * gxr + s * gyr)
    return rl, rr, -drl / (rl * rl), -drr / (rr * rr)


@njit(cache=True)
def anti_slip_factors(
    x: float, y: float, theta: float, v: float, omega: float, p: np.ndarray, field: FieldArrays
) -> tuple[float, float, float, float]:
    """(rho_l, rho_r, d/dt(1/rho_l), d/dt(1/rho_r)) at a posture and velocity."""
    return _factors(x, y, np.cos(theta), np.sin(theta), v, omega, p, field)


@njit(cache=True)
def _derivative_and_factors(
    x: float, y: float, theta: float, v: float, omega: float, tau_l: float, tau_r: float,
    h_v: float, h_omega: float, p: ParamsLike, variant: int, field: FieldArrays,
) -> tuple[float, float, float, float, float, float, float]:  # fmt: skip
    """ds/dt (as [`state_derivative`][]) and the (rho_l, rho_r) it was computed with."""
    c = np.cos(theta)
    s = np.sin(theta)
    rl, rr, dil, dir_ = _factors(x, y, c, s, v, omega, p, field)
    dv, dw = reduced_accelerations(
        v, omega, tau_l, tau_r, rl, rr, dil, dir_, h_v, h_omega, p, variant
    )
    return v * c, v * s, omega, dv, dw, rl, rr


@njit(cache=True)
def state_derivative(
    x: float,
    y: float,
    theta: float,
    v: float,
    omega: float,
    tau_l: float,
    tau_r: float,
    h_v: float,
    h_omega: float,
    p: ParamsLike,
    variant: int,
    field: FieldArrays,
) -> tuple[float, float, float, float, float]:
    """ds/dt: posture kinematics x' = v cos, y' = v sin, theta' = omega, and eq. (4).

    ``p`` is the packed parameter array or the same values as a tuple (the integrator
    passes a tuple: scalars travel without reference counting).
    """
    d = _derivative_and_factors(
        x, y, theta, v, omega, tau_l, tau_r, h_v, h_omega, p, variant, field
    )
    return d[0], d[1], d[2], d[3], d[4]


@njit(cache=True, inline="always")
def _rho_terms(
    rl: float, rr: float, p: ParamsLike, variant: int
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """What eq. (4) needs of rho alone: M_bar (14), B_bar (16) and det M_bar, as
    [`antislip.model.slip.reduced_accelerations`][] computes them."""
    m11, m12, m21, m22 = mass_matrix(rl, rr, p)
    b11, b12, b21, b22 = input_matrix(rl, rr, p, variant)
    return m11, m12, m21, m22, b11, b12, b21, b22, m11 * m22 - m12 * m21


Terms = tuple[float, float, float, float, float, float, float, float, float]


@njit(cache=True, inline="always")
def _hard_stage(
    x: float, y: float, th: float, v: float, w: float, tau_l: float, tau_r: float, h_v: float,
    h_omega: float, p: ParamsLike, variant: int, field: FieldArrays, rl0: float, rr0: float,
    terms: Terms,
) -> tuple[float, float, float, float, float, float, float, Terms]:  # fmt: skip
    """One RK stage of [`state_derivative`][] on a field with hard edges, the same numbers.

    A hard field's gradient is zero, so d/dt(1/rho) = 0 and C_bar of eq. (15) is eq. (21)'s
    ``[[0, -m_c d omega], [m_c d omega, 0]]``; the rho-only terms (``terms``, computed at
    ``rl0``, ``rr0``) are reused while the wheels read the same rho (on most stages), and
    only the two divisions by det M_bar remain. Returns ds/dt, (rho_l, rho_r) and the terms.
    """
    c = np.cos(th)
    s = np.sin(th)
    b = p[P_B]
    xl, yl, xr, yr = contacts_from_heading(x, y, c, s, b)
    rl = min(hard_field_value(xl, yl, field), p[P_CAP_L])
    rr = min(hard_field_value(xr, yr, field), p[P_CAP_R])
    if rl != rl0 or rr != rr0:
        terms = _rho_terms(rl, rr, p, variant)
    m11, m12, m21, m22, b11, b12, b21, b22, det = terms
    mcd = p[P_MC] * p[P_D] * w
    f_v, f_w = friction_term(v, w, rl, rr, p)
    rhs1 = b11 * tau_l + b12 * tau_r - (-mcd * w) - h_v - f_v
    rhs2 = b21 * tau_l + b22 * tau_r - mcd * v - h_omega - f_w
    dv = (m22 * rhs1 - m12 * rhs2) / det
    dw = (m11 * rhs2 - m21 * rhs1) / det
    return v * c, v * s, w, dv, dw, rl, rr, terms


@njit(cache=True)
def plant_step(
    s: np.ndarray,
    tau_l: float,
    tau_r: float,
    h_v: float,
    h_omega: float,
    p: np.ndarray,
    variant: int,
    field: FieldArrays,
    T: float,
    substeps: int,
) -> tuple[float, float]:
    """Advance ``s`` in place by one sampling interval ``T`` with torques held (RK4 sub-steps).

    Returns (rho_l, rho_r) at the start of the interval, as the first RK stage read them
    (the loop logs them without evaluating the field again). Under ``tyre`` (variant 2) the
    state has 8 entries and the step is [`antislip.model.tyre.tyre_plant_step`][], which
    returns the grip (mu_peak, times any cap) under each wheel instead. On a field with hard
    edges each stage is `_hard_stage` (the same numbers as [`state_derivative`][], cheaper).
    """
    if variant == TYRE:
        return tyre_plant_step(s, tau_l, tau_r, h_v, h_omega, p, field, T, substeps)
    if field[1] <= 0.0:
        return _hard_plant_step(s, tau_l, tau_r, h_v, h_omega, p, variant, field, T, substeps)
    h = T / substeps
    # The parameters as a tuple of scalars: array arguments cost a reference-count round
    # trip on every call of the (many, small) functions below.
    pt = (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9])
    x, y, th, v, w = s[0], s[1], s[2], s[3], s[4]
    rho_l = rho_r = 1.0
    for i in range(substeps):
        k1 = _derivative_and_factors(x, y, th, v, w, tau_l, tau_r, h_v, h_omega, pt, variant, field)
        if i == 0:
            rho_l, rho_r = k1[5], k1[6]
        k2 = state_derivative(
            x + 0.5 * h * k1[0], y + 0.5 * h * k1[1], th + 0.5 * h * k1[2], v + 0.5 * h * k1[3],
            w + 0.5 * h * k1[4], tau_l, tau_r, h_v, h_omega, pt, variant, field,
        )  # fmt: skip
        k3 = state_derivative(
            x + 0.5 * h * k2[0], y + 0.5 * h * k2[1], th + 0.5 * h * k2[2], v + 0.5 * h * k2[3],
            w + 0.5 * h * k2[4], tau_l, tau_r, h_v, h_omega, pt, variant, field,
        )  # fmt: skip
        k4 = state_derivative(
            x + h * k3[0], y + h * k3[1], th + h * k3[2], v + h * k3[3], w + h * k3[4],
            tau_l, tau_r, h_v, h_omega, pt, variant, field,
        )  # fmt: skip
        x += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        y += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        th += h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        v += h / 6.0 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        w += h / 6.0 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
    s[0], s[1], s[2], s[3], s[4] = x, y, th, v, w
    return rho_l, rho_r


@njit(cache=True)
def _hard_plant_step(
    s: np.ndarray, tau_l: float, tau_r: float, h_v: float, h_omega: float, p: np.ndarray,
    variant: int, field: FieldArrays, T: float, substeps: int,
) -> tuple[float, float]:  # fmt: skip
    """[`plant_step`][] of the paper variants on a field with hard edges (`_hard_stage`)."""
    h = T / substeps
    pt = (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9])
    x, y, th, v, w = s[0], s[1], s[2], s[3], s[4]
    rho_l = rho_r = 1.0
    rl = rr = np.nan
    tm = (np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan)
    hh = 0.5 * h
    for i in range(substeps):
        k1 = _hard_stage(x, y, th, v, w, tau_l, tau_r, h_v, h_omega, pt, variant, field, rl, rr, tm)
        rl, rr, tm = k1[5], k1[6], k1[7]
        if i == 0:
            rho_l, rho_r = rl, rr
        k2 = _hard_stage(
            x + hh * k1[0], y + hh * k1[1], th + hh * k1[2], v + hh * k1[3], w + hh * k1[4],
            tau_l, tau_r, h_v, h_omega, pt, variant, field, rl, rr, tm,
        )  # fmt: skip
        rl, rr, tm = k2[5], k2[6], k2[7]
        k3 = _hard_stage(
            x + hh * k2[0], y + hh * k2[1], th + hh * k2[2], v + hh * k2[3], w + hh * k2[4],
            tau_l, tau_r, h_v, h_omega, pt, variant, field, rl, rr, tm,
        )  # fmt: skip
        rl, rr, tm = k3[5], k3[6], k3[7]
        k4 = _hard_stage(
            x + h * k3[0], y + h * k3[1], th + h * k3[2], v + h * k3[3], w + h * k3[4],
            tau_l, tau_r, h_v, h_omega, pt, variant, field, rl, rr, tm,
        )  # fmt: skip
        rl, rr, tm = k4[5], k4[6], k4[7]
        h6 = h / 6.0
        x += h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        y += h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        th += h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        v += h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        w += h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
    s[0], s[1], s[2], s[3], s[4] = x, y, th, v, w
    return rho_l, rho_r


@njit(cache=True)
def simulate_open_loop(
    s0: np.ndarray,
    torques: np.ndarray,
    disturbance: np.ndarray,
    p: np.ndarray,
    variant: int,
    field: FieldArrays,
    T: float,
    substeps: int,
) -> np.ndarray:
    """States at t = 0, T, ..., N T for N held torque pairs ``torques[k] = (tau_l, tau_r)``.

    ``disturbance[k] = (h_v, h_omega)`` is held over interval k like the torques. ``s0``
    has the variant's state length ([`state_size`][]). A run that leaves the physical
    regime ([`state_diverged`][]) stops there: the rows after it are NaN.
    """
    n = torques.shape[0]
    out = np.full((n + 1, s0.shape[0]), np.nan)
    s = s0.copy()
    out[0] = s
    for k in range(n):
        plant_step(
            s,
            torques[k, 0],
            torques[k, 1],
            disturbance[k, 0],
            disturbance[k, 1],
            p,
            variant,
            field,
            T,
            substeps,
        )
        out[k + 1] = s
        if state_diverged(s, variant):
            break
    return out
