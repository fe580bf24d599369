"""The tyre forces of the ``tyre`` variant: the tyre law, the surfaces under the wheels, ds/dt.

The right-hand side that [`antislip.model.tyre`][] integrates (that module's docstring and
docs/tyre-model.md have the equations): [`wheel_force`][] is one wheel's tyre law with its
partial derivatives, `_surfaces` reads the road under both wheels and `_rhs` assembles
ds/dt, the velocity Jacobian and the normal loads (load transfer included).
"""

from __future__ import annotations

import math

from numba import njit

from antislip.model.drivetrain import solve_loads, wheel_torque
from antislip.model.params import (
    P_B,
    P_CAP_L,
    P_CAP_R,
    P_D,
    P_FRICTION,
    P_FRONT,
    P_I,
    P_JW,
    P_M,
    P_MC,
    P_R,
    P_ROLL,
    P_VLOW,
    ParamsLike,
)
from antislip.model.roads import FieldArrays, contacts_from_heading, surface_value
from antislip.model.surfaces import friction_gain

_TINY = 1e-12


@njit(cache=True)
def wheel_force(
    phi_dot: float, vcx: float, vcy: float, n: float, c1: float, c2: float, c3: float,
    ky: float, r: float, v_blend: float,
) -> tuple[float, float, float, float, float, float, float, float, float]:  # fmt: skip
    """Tyre force on the robot at one driving wheel and its partial derivatives.

    Parameters
    ----------
    phi_dot : float
        Wheel spin speed [rad/s].
    vcx, vcy : float
        Velocity of the wheel centre along and across the heading [m/s].
    n : float
        Normal load [N].
    c1, c2, c3, ky : float
        The surface ([`Surface`][antislip.model.surfaces.Surface]).
    r : float
        Wheel radius [m].
    v_blend : float
        Low-speed blend of the slip denominator [m/s].

    Returns
    -------
    tuple of float
        ``(F_x, F_y, s_x, dFx/dphi_dot, dFx/dvcx, dFx/dvcy, dFy/dphi_dot, dFy/dvcx,
        dFy/dvcy)``: forces [N] along and across the heading, the longitudinal slip ratio
        (dimensionless) and the partials [N s/rad, N s/m].
    """
    rim = r * phi_dot
    d = v_blend
    d_phi = 0.0
    d_vx = 0.0
    if abs(rim) > d:
        d = abs(rim)
        d_phi = r if rim > 0.0 else -r
    if abs(vcx) > d:
        d = abs(vcx)
        d_phi = 0.0
        d_vx = 1.0 if vcx > 0.0 else -1.0
    sx = (rim - vcx) / d
    sy = -vcy / d
    qy = ky * sy
    s = math.sqrt(sx * sx + qy * qy)
    g, gp = friction_gain(s, c1, c2, c3)
    fx = n * g * sx
    fy = n * g * qy
    # Partials of (s_x, k_y s_y) with D's own dependence (whichever term is the max).
    ax_p = (r - sx * d_phi) / d
    ax_x = (-1.0 - sx * d_vx) / d
    ay_p = -ky * sy * d_phi / d
    ay_x = -ky * sy * d_vx / d
    ay_y = -ky / d
    if s > _TINY:
        gs = gp / s
        pr_p = (sx * ax_p + qy * ay_p) * gs
        pr_x = (sx * ax_x + qy * ay_x) * gs
        pr_y = qy * ay_y * gs
    else:
        pr_p = pr_x = pr_y = 0.0
    return (
        fx, fy, sx,
        n * (g * ax_p + sx * pr_p), n * (g * ax_x + sx * pr_x), n * (sx * pr_y),
        n * (g * ay_p + qy * pr_p), n * (g * ay_x + qy * pr_x), n * (g * ay_y + qy * pr_y),
    )  # fmt: skip


@njit(cache=True, inline="always")
def _surfaces(
    x: float, y: float, c: float, s: float, p: ParamsLike, field: FieldArrays
) -> tuple[float, float, float, float, float, float, float, float, float, float]:
    """(c1, c3, c2, k_y, mu_peak) at the left wheel, then at the right, grip caps applied.

    A cap (fault injection) scales the wheel's friction: c1, c3 and mu_peak times the cap.
    """
    xl, yl, xr, yr = contacts_from_heading(x, y, c, s, p[P_B])
    l1, l2, l3, lk, lm = surface_value(xl, yl, field)
    r1, r2, r3, rk, rm = surface_value(xr, yr, field)
    kl = p[P_CAP_L]
    kr = p[P_CAP_R]
    return l1 * kl, l3 * kl, l2, lk, lm * kl, r1 * kr, r3 * kr, r2, rk, rm * kr


Jac = tuple[float, ...]
#: What `_rhs` gives for the Jacobian when none is wanted.
_NO_JAC = (0.0,) * 25
Vec5 = tuple[float, float, float, float, float]
State = tuple[float, float, float, float, float, float, float, float]


@njit(cache=True)
def _add5(x: Vec5, kx: float, y: Vec5, ky: float) -> Vec5:
    """kx x + ky y for 5-vectors held as tuples (no allocation on the hot path)."""
    return (
        kx * x[0] + ky * y[0], kx * x[1] + ky * y[1], kx * x[2] + ky * y[2],
        kx * x[3] + ky * y[3], kx * x[4] + ky * y[4],
    )  # fmt: skip


@njit(cache=True)
def _rhs(
    th: float,
    v: float,
    om: float,
    w: float,
    wl: float,
    wr: float,
    tau_l: float,
    tau_r: float,
    h_v: float,
    h_om: float,
    p: ParamsLike,
    sf: tuple[float, float, float, float, float, float, float, float, float, float],
    want_jac: bool = True,
) -> tuple[State, Jac, float, float]:
    """ds/dt of the ``tyre`` state at the surfaces ``sf``, the velocity Jacobian, the loads.

    The Jacobian (25 entries, row-major; rows and columns ordered v, omega, v_lat,
    phi_dot_l, phi_dot_r) leaves out the passive wheels' rolling resistance: a Rosenbrock
    W-method stays second order with an approximate Jacobian, and that term is not stiff.
    It holds the load transfer's share exactly (the loads' partials follow from the same
    linear system, [`antislip.model.drivetrain.solve_loads`][]). The torques reach the
    wheels through the drivetrain ([`antislip.model.drivetrain.wheel_torque`][]). Last
    come the normal loads of the left and right driving wheel [N]. With ``want_jac`` false
    the Jacobian is left out (25 zeros; ROS2's second stage needs none).
    """
    b = p[P_B]
    r = p[P_R]
    m = p[P_M]
    mcd = p[P_MC] * p[P_D]
    inertia = p[P_I]
    iw = p[P_JW]
    cf = p[P_FRICTION]
    vb = p[P_VLOW]
    # Forces per newton of load (wheel_force is linear in the load).
    fl = wheel_force(wl, v - b * om, w, 1.0, sf[0], sf[2], sf[1], sf[3], r, vb)
    fr = wheel_force(wr, v + b * om, w, 1.0, sf[5], sf[7], sf[6], sf[8], r, vb)
    # Passive wheels: rolling resistance against their velocity, viscous below v_blend.
    vfy = w + p[P_FRONT] * om
    sp = math.sqrt(v * v + vfy * vfy)
    k_roll = p[P_ROLL] / max(sp, vb)
    nl, nr, nf, a00, a01, a10, a11, alpha, beta = solve_loads(
        fl[0], fl[1], fr[0], fr[1], -k_roll * v, -k_roll * vfy, p
    )
    flx, fly, frx, fry = nl * fl[0], nl * fl[1], nr * fr[0], nr * fr[1]
    ffy = -k_roll * nf * vfy
    big_x = flx + frx - k_roll * nf * v
    big_y = fly + fry + ffy
    big_m = b * (frx - flx) + p[P_FRONT] * ffy
    a = mcd / m
    det = m * inertia - mcd * mcd
    rhs2 = big_y - m * om * v
    rhs3 = big_m - mcd * om * v - h_om
    dv = (big_x - h_v) / m + om * w + a * om * om
    dw = (inertia * rhs2 - mcd * rhs3) / det
    dom = (m * rhs3 - mcd * rhs2) / det
    ml, gl, _ = wheel_torque(tau_l, wl, p)
    mr, gr, _ = wheel_torque(tau_r, wr, p)
    dwl = (ml - r * flx - cf * wl) / iw
    dwr = (mr - r * frx - cf * wr) / iw
    if not want_jac:
        c = math.cos(th)
        s = math.sin(th)
        return (v * c - w * s, v * s + w * c, om, dv, dom, dw, dwl, dwr), _NO_JAC, nl, nr
    # Partials over (v, omega, v_lat, phi_dot_l, phi_dot_r) of the unit forces (contact
    # velocities v -/+ b omega along, v_lat across), then with the loads held, then the
    # load transfer's share: A (dX, dY) = (dX, dY) with the loads held.
    ulx = (fl[4], -b * fl[4], fl[5], fl[3], 0.0)
    uly = (fl[7], -b * fl[7], fl[8], fl[6], 0.0)
    urx = (fr[4], b * fr[4], fr[5], 0.0, fr[3])
    ury = (fr[7], b * fr[7], fr[8], 0.0, fr[6])
    hx = _add5(ulx, nl, urx, nr)
    hy = _add5(uly, nl, ury, nr)
    da = a00 * a11 - a01 * a10
    xs = _add5(hx, a11 / da, hy, -a01 / da)
    ys = _add5(hy, a00 / da, hx, -a10 / da)
    lx = _add5(ulx, nl, _add5(xs, alpha, ys, -beta), fl[0] if nl > 0.0 else 0.0)
    rx = _add5(urx, nr, _add5(xs, alpha, ys, beta), fr[0] if nr > 0.0 else 0.0)
    x0, x1, x2, x3, x4 = xs
    y0, y1, y2, y3, y4 = ys
    m0, m1, m2, m3, m4 = _add5(rx, b, lx, -b)
    y0 -= m * om
    m0 -= mcd * om
    y1 -= m * v
    m1 -= mcd * v
    jac = (
        x0 / m, x1 / m + w + 2.0 * a * om, x2 / m + om, x3 / m, x4 / m,
        (m * m0 - mcd * y0) / det, (m * m1 - mcd * y1) / det, (m * m2 - mcd * y2) / det,
        (m * m3 - mcd * y3) / det, (m * m4 - mcd * y4) / det,
        (inertia * y0 - mcd * m0) / det, (inertia * y1 - mcd * m1) / det,
        (inertia * y2 - mcd * m2) / det, (inertia * y3 - mcd * m3) / det,
        (inertia * y4 - mcd * m4) / det,
        -r * lx[0] / iw, -r * lx[1] / iw, -r * lx[2] / iw, (gl - r * lx[3] - cf) / iw,
        -r * lx[4] / iw,
        -r * rx[0] / iw, -r * rx[1] / iw, -r * rx[2] / iw, -r * rx[3] / iw,
        (gr - r * rx[4] - cf) / iw,
    )  # fmt: skip
    c = math.cos(th)
    s = math.sin(th)
    return (v * c - w * s, v * s + w * c, om, dv, dom, dw, dwl, dwr), jac, nl, nr
