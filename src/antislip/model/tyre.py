"""The ``tyre`` plant variant: a friction-limited tyre model with the wheel spin speeds as states.

Beyond the paper (docs/tyre-model.md has the equations, the sources of every number and the
reasons). State ``s = (x, y, theta, v, omega, v_lat, phi_dot_l, phi_dot_r)``: posture, the
velocity of the axle centre P along the heading and across it, the yaw rate, and the two
wheel spin speeds. The torque enters once, on the wheel,

    J phi_dot' = M(tau, phi_dot) - r F_x - c phi_dot,   J = I_w + N^2 J_rotor,

with M the torque the geared DC motor and its current-controlled drive deliver
([`antislip.model.drivetrain`][]: current limit, back-EMF against the supply voltage,
gearbox efficiency), and the body (mass m,
centre of mass ``a = m_c d / m`` ahead of P, yaw inertia I about P) moves under the tyre
forces of the two driving wheels and the rolling resistance of the passive wheels at
``front_distance`` ahead of P, whose normal loads shift with the ground forces (load
transfer from the centre of gravity's height, solved exactly with the forces):

    m (v' - omega v_lat - a omega^2)        = X - h_v
    m (v_lat' + omega v) + m_c d omega'     = Y
    I omega' + m_c d (v_lat' + omega v)     = M - h_omega.

Tyre law (one wheel): slip ratios ``s_x = (r phi_dot - v_cx) / D``, ``s_y = -v_cy / D`` with
``D = max(|r phi_dot|, |v_cx|, v_blend)`` (the low-speed blend), resultant slip
``s = |(s_x, k_y s_y)|`` and force ``F = N mu(s) (s_x, k_y s_y) / s`` with Burckhardt's mu
([`antislip.model.surfaces`][]): |F| <= mu_peak N always, and F opposes the contact's
sliding, so the slip loss F . (sliding velocity) is never negative.

Integration: the wheel spin mode is stiff (time constant J D / (r^2 N mu'(0)), below a
millisecond), so each sub-step is one step of the L-stable, linearly implicit Rosenbrock
method ROS2 (Verwer et al., 1999) with the analytic Jacobian of the five velocity states;
the posture is integrated by the same formula with a zero Jacobian (Heun's method). ROS2 is
second order for any Jacobian approximation (a W-method), which the cheap linear solve and
the clipped wheel pivots of `_factor` rely on. Each sub-step is under error control
(the embedded first-order solution's estimate, recursive step halving where it is too large),
so spin-downs and spin onsets, faster than a sub-step, are resolved where they happen.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from antislip.model.params import P_B, P_R, P_VLOW, ParamsLike
from antislip.model.roads import FieldArrays
from antislip.model.tyre_forces import Jac, State, _rhs, _surfaces
from antislip.model.tyre_forces import wheel_force as wheel_force  # re-exported

#: Length of the ``tyre`` state; indices of the entries beyond the paper's five.
N_TYRE_STATE = 8
I_VLAT, I_WL, I_WR = 5, 6, 7
#: ROS2's gamma, 1 + 1/sqrt(2): L-stable.
GAMMA = 1.0 + 1.0 / math.sqrt(2.0)
#: Sub-steps per sampling interval the ``tyre`` variant uses by default (docs/tyre-model.md).
DEFAULT_SUBSTEPS = 2
#: Error control of each sub-step (docs/tyre-model.md): ROS2's embedded first-order
#: solution gives the local error estimate h (k1 + k2) / 2 of the velocities (omega as
#: b omega, wheel speeds as rim speeds r phi_dot, all in m/s); a step whose largest
#: error exceeds ERR_ATOL + ERR_RTOL |velocity| is replaced by two steps of half its
#: length, recursively, at most MAX_HALVINGS times (h / 2^MAX_HALVINGS is then accepted).
ERR_ATOL = 2e-5
ERR_RTOL = 1e-4
MAX_HALVINGS = 12


@njit(cache=True)
def _factor(jac: Jac, g: float) -> Jac:
    """Factors of W = I - g J for [`_solve`][], by eliminating the two wheel rows.

    The wheel rows' 2 x 2 block (each wheel's own entry and, through the load transfer, the
    other wheel's) is inverted in closed form, and a 3 x 3 system in (v, omega, v_lat) is
    left, inverted by its adjugate. A wheel's own diagonal entry is taken as min(J_ii, 0):
    past the peak of the mu-slip curve it turns positive (the spin-up is unstable,
    physically), and a W-method may use any approximation of J; a coupling entry whose
    column's wheel is past the peak is dropped with it, so the block's pivots stay >= 1 and
    its determinant >= 1/2.
    """
    a33 = 1.0 - g * min(jac[18], 0.0)
    a44 = 1.0 - g * min(jac[24], 0.0)
    a34 = -g * jac[19] if jac[24] <= 0.0 else 0.0
    a43 = -g * jac[23] if jac[18] <= 0.0 else 0.0
    if abs(a34 * a43) > 0.5 * a33 * a44:
        a34 = a43 = 0.0
    dg = 1.0 / (a33 * a44 - a34 * a43)
    g33, g34, g43, g44 = a44 * dg, -a34 * dg, -a43 * dg, a33 * dg
    # W entries of the wheel rows (columns 0..2) and of the body rows' wheel columns.
    w30, w31, w32 = -g * jac[15], -g * jac[16], -g * jac[17]
    w40, w41, w42 = -g * jac[20], -g * jac[21], -g * jac[22]
    # E G^-1: the body rows' wheel columns times the wheel block's inverse.
    b03, b04, b13, b14, b23, b24 = (
        -g * jac[3],
        -g * jac[4],
        -g * jac[8],
        -g * jac[9],
        -g * jac[13],
        -g * jac[14],
    )
    e03, e04 = b03 * g33 + b04 * g43, b03 * g34 + b04 * g44
    e13, e14 = b13 * g33 + b14 * g43, b13 * g34 + b14 * g44
    e23, e24 = b23 * g33 + b24 * g43, b23 * g34 + b24 * g44
    r00 = 1.0 - g * jac[0] - e03 * w30 - e04 * w40
    r01 = -g * jac[1] - e03 * w31 - e04 * w41
    r02 = -g * jac[2] - e03 * w32 - e04 * w42
    r10 = -g * jac[5] - e13 * w30 - e14 * w40
    r11 = 1.0 - g * jac[6] - e13 * w31 - e14 * w41
    r12 = -g * jac[7] - e13 * w32 - e14 * w42
    r20 = -g * jac[10] - e23 * w30 - e24 * w40
    r21 = -g * jac[11] - e23 * w31 - e24 * w41
    r22 = 1.0 - g * jac[12] - e23 * w32 - e24 * w42
    c00 = r11 * r22 - r12 * r21
    c01 = r02 * r21 - r01 * r22
    c02 = r01 * r12 - r02 * r11
    c10 = r12 * r20 - r10 * r22
    c11 = r00 * r22 - r02 * r20
    c12 = r02 * r10 - r00 * r12
    c20 = r10 * r21 - r11 * r20
    c21 = r01 * r20 - r00 * r21
    c22 = r00 * r11 - r01 * r10
    inv = 1.0 / (r00 * c00 + r01 * c10 + r02 * c20)
    return (
        c00 * inv, c01 * inv, c02 * inv, c10 * inv, c11 * inv, c12 * inv,
        c20 * inv, c21 * inv, c22 * inv,
        e03, e04, e13, e14, e23, e24, w30, w31, w32, w40, w41, w42, g33, g34, g43, g44,
    )  # fmt: skip


@njit(cache=True)
def _solve(
    q: Jac, f0: float, f1: float, f2: float, f3: float, f4: float
) -> tuple[float, float, float, float, float]:
    """Solve W k = f with the factors of `_factor`."""
    b0 = f0 - q[9] * f3 - q[10] * f4
    b1 = f1 - q[11] * f3 - q[12] * f4
    b2 = f2 - q[13] * f3 - q[14] * f4
    k0 = q[0] * b0 + q[1] * b1 + q[2] * b2
    k1 = q[3] * b0 + q[4] * b1 + q[5] * b2
    k2 = q[6] * b0 + q[7] * b1 + q[8] * b2
    t3 = f3 - q[15] * k0 - q[16] * k1 - q[17] * k2
    t4 = f4 - q[18] * k0 - q[19] * k1 - q[20] * k2
    k3 = q[21] * t3 + q[22] * t4
    k4 = q[23] * t3 + q[24] * t4
    return k0, k1, k2, k3, k4


@njit(cache=True)
def _attempt(
    z: State, d0: State, jac: Jac, h: float, tau_l: float, tau_r: float, h_v: float,
    h_omega: float, p: ParamsLike, field: FieldArrays,
) -> tuple[State, float]:  # fmt: skip
    """One ROS2 step of length ``h`` from ``z`` (ds/dt ``d0``, Jacobian ``jac`` there).

    Returns the new state and its error norm: the largest of the velocities' local error
    estimates h (k1 + k2) / 2 (the ROS2 solution minus the embedded linearly implicit Euler
    solution z + h k1, first order for any Jacobian) over ERR_ATOL + ERR_RTOL |velocity|,
    omega taken as b omega and the wheel speeds as rim speeds [m/s]. A norm above 1
    rejects the step.
    """
    x, y, th, v, om, w, wl, wr = z
    q = _factor(jac, GAMMA * h)
    k1 = _solve(q, d0[3], d0[4], d0[5], d0[6], d0[7])
    x1 = x + h * d0[0]
    y1 = y + h * d0[1]
    th1 = th + h * d0[2]
    sf1 = _surfaces(x1, y1, math.cos(th1), math.sin(th1), p, field)
    d1, _, _, _ = _rhs(
        th1, v + h * k1[0], om + h * k1[1], w + h * k1[2], wl + h * k1[3], wr + h * k1[4],
        tau_l, tau_r, h_v, h_omega, p, sf1, False,
    )  # fmt: skip
    k2 = _solve(
        q, d1[3] - 2.0 * k1[0], d1[4] - 2.0 * k1[1], d1[5] - 2.0 * k1[2],
        d1[6] - 2.0 * k1[3], d1[7] - 2.0 * k1[4],
    )  # fmt: skip
    # y_{n+1} = y_n + h (3/2 k1 + 1/2 k2); for the posture (J = 0) that is Heun's rule.
    new = (
        x + 0.5 * h * (d0[0] + d1[0]), y + 0.5 * h * (d0[1] + d1[1]),
        th + 0.5 * h * (d0[2] + d1[2]), v + h * (1.5 * k1[0] + 0.5 * k2[0]),
        om + h * (1.5 * k1[1] + 0.5 * k2[1]), w + h * (1.5 * k1[2] + 0.5 * k2[2]),
        wl + h * (1.5 * k1[3] + 0.5 * k2[3]), wr + h * (1.5 * k1[4] + 0.5 * k2[4]),
    )  # fmt: skip
    b = p[P_B]
    r = p[P_R]
    err = 0.0
    for i in range(5):
        scale = 1.0 if i == 0 or i == 2 else (b if i == 1 else r)
        e = abs(0.5 * h * (k1[i] + k2[i])) * scale
        size = max(abs(z[3 + i]), abs(new[3 + i])) * scale
        err = max(err, e / (ERR_ATOL + ERR_RTOL * size))
    return new, err


@njit(cache=True)
def tyre_plant_step(
    s: np.ndarray, tau_l: float, tau_r: float, h_v: float, h_omega: float, p: np.ndarray,
    field: FieldArrays, T: float, substeps: int,
) -> tuple[float, float]:  # fmt: skip
    """Advance the ``tyre`` state ``s`` in place by ``T`` with the torques held (ROS2 sub-steps).

    Each of the ``substeps`` sub-steps is one ROS2 step under error control: a step whose
    estimated local error is too large (`_attempt`) is replaced by two half steps,
    recursively (at most ``MAX_HALVINGS`` levels), so smooth driving takes the sub-steps as
    they are and a spin-up, spin-down or lock-up is resolved where it happens.

    Returns the grip (mu_peak of the surface times any cap) under the left and right wheel
    at the start of the interval. The surfaces are read at every stage, at the stage's
    posture, as the paper variants read rho.
    """
    z = (s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7])
    # The parameters as a tuple of scalars (see plant_step: no reference counting).
    pt = (
        p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12],
        p[13], p[14], p[15], p[16], p[17], p[18], p[19], p[20], p[21], p[22],
    )  # fmt: skip
    sf = _surfaces(z[0], z[1], math.cos(z[2]), math.sin(z[2]), pt, field)
    g_l, g_r = sf[4], sf[9]
    if T == 0.0:
        return g_l, g_r
    h = T / substeps
    # Position within the interval in units of the finest step h / 2^MAX_HALVINGS; a
    # step at level k (length h / 2^k) covers 2^(MAX_HALVINGS - k) units. Going back up a
    # level whenever a pair of half steps is complete is the recursion "try h, else two
    # steps of h/2", unrolled.
    total = substeps << MAX_HALVINGS
    pos = 0
    level = 0
    first = True
    while pos < total:
        if not first:
            sf = _surfaces(z[0], z[1], math.cos(z[2]), math.sin(z[2]), pt, field)
        first = False
        d0, jac, _, _ = _rhs(z[2], z[3], z[4], z[5], z[6], z[7], tau_l, tau_r, h_v, h_omega, pt, sf)
        while True:
            new, err = _attempt(z, d0, jac, h / (1 << level), tau_l, tau_r, h_v, h_omega, pt,
                                field)  # fmt: skip
            if err <= 1.0 or level == MAX_HALVINGS:
                break
            level += 1
        z = new
        pos += 1 << (MAX_HALVINGS - level)
        while level > 0 and pos % (1 << (MAX_HALVINGS - level + 1)) == 0:
            level -= 1
    s[0], s[1], s[2], s[3], s[4] = z[0], z[1], z[2], z[3], z[4]
    s[5], s[6], s[7] = z[5], z[6], z[7]
    return g_l, g_r


@njit(cache=True)
def tyre_derivative(
    s: np.ndarray, tau_l: float, tau_r: float, h_v: float, h_omega: float, p: np.ndarray,
    field: FieldArrays,
) -> np.ndarray:  # fmt: skip
    """ds/dt of the ``tyre`` state (8 entries): what [`tyre_plant_step`][] integrates."""
    sf = _surfaces(s[0], s[1], math.cos(s[2]), math.sin(s[2]), p, field)
    d, _, _, _ = _rhs(s[2], s[3], s[4], s[5], s[6], s[7], tau_l, tau_r, h_v, h_omega, p, sf, False)
    out = np.empty(N_TYRE_STATE)
    for i in range(N_TYRE_STATE):
        out[i] = d[i]
    return out


@njit(cache=True)
def tyre_jacobian(
    s: np.ndarray, p: np.ndarray, field: FieldArrays, tau_l: float = 0.0, tau_r: float = 0.0
) -> np.ndarray:
    """The 5 x 5 Jacobian of (v, omega, v_lat, phi_dot_l, phi_dot_r)' the integrator uses.

    Exact but for the passive wheels' rolling resistance (left out); the torques
    [N m] matter only where the drivetrain's current or voltage limit acts on them.
    """
    sf = _surfaces(s[0], s[1], math.cos(s[2]), math.sin(s[2]), p, field)
    _, jac, _, _ = _rhs(s[2], s[3], s[4], s[5], s[6], s[7], tau_l, tau_r, 0.0, 0.0, p, sf)
    out = np.empty((5, 5))
    for i in range(25):
        out[i // 5, i % 5] = jac[i]
    return out


@njit(cache=True)
def tyre_slip(s: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """Longitudinal slip ratios (s_l, s_r) of a ``tyre`` state, with the low-speed blend."""
    b = p[P_B]
    r = p[P_R]
    vb = p[P_VLOW]
    out_l = out_r = 0.0
    for side in range(2):
        phi = s[I_WL] if side == 0 else s[I_WR]
        vcx = s[3] - b * s[4] if side == 0 else s[3] + b * s[4]
        rim = r * phi
        d = max(abs(rim), max(abs(vcx), vb))
        if side == 0:
            out_l = (rim - vcx) / d
        else:
            out_r = (rim - vcx) / d
    return out_l, out_r


@njit(cache=True)
def tyre_loads(s: np.ndarray, p: np.ndarray, field: FieldArrays) -> tuple[float, float]:
    """Normal loads (N_l, N_r) [N] on the driving wheels at a ``tyre`` state, with load transfer.

    The loads follow from the state alone (the ground forces are set by the slip).
    """
    sf = _surfaces(s[0], s[1], math.cos(s[2]), math.sin(s[2]), p, field)
    _, _, nl, nr = _rhs(s[2], s[3], s[4], s[5], s[6], s[7], 0.0, 0.0, 0.0, 0.0, p, sf, False)
    return nl, nr
