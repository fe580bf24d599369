"""A slow, obvious reference of the ``tyre`` variant, used by the tests as an oracle.

Written from the equations of docs/tyre-model.md with numpy, without the package's kernels:
the body's Newton-Euler equations about P are solved as a 3 x 3 linear system (the kernel
uses the closed-form 2 x 2 inverse), the tyre force is formed from the sliding velocity
vector, and Burckhardt's curve is evaluated directly. Also here: the no-slip model with the
torque applied once (Fierro & Lewis, the stiff-tyre limit), the kinetic energy and the
power terms of the energy balance, and scipy's Radau on both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from antislip.model.params import GRAVITY, VehicleParams

RTOL = 1e-10
ATOL = 1e-10


@dataclass(frozen=True)
class Curve:
    """Burckhardt coefficients and the lateral factor."""

    c1: float
    c2: float
    c3: float
    k_y: float = 1.0

    def mu(self, s: float) -> float:
        a = min(s, 1.0)
        return self.c1 * (1.0 - np.exp(-self.c2 * a)) - self.c3 * a


def loads(p: VehicleParams) -> tuple[float, float]:
    """(front, per driving wheel) static normal loads [N] from moments about the front wheels."""
    weight = p.m * GRAVITY
    x_cm = p.m_c * p.d / p.m
    n_rear = weight * (p.front_distance - x_cm) / p.front_distance
    return weight - n_rear, 0.5 * n_rear


def _clip(x: float, low: float, high: float) -> float:
    """``np.clip`` of one number (min(max(x, low), high), as numpy computes it)."""
    return min(max(x, low), high)


def current(tau: float, phi_dot: float, p: VehicleParams) -> float:
    """Motor current [A] a current-controlled drive sets for the wheel torque command ``tau``.

    Nominal command tau / (N eta k), within the current limit, and then within what the
    supply voltage can push through the winding against the back-EMF.
    """
    want = tau / (p.gear_ratio * p.gear_efficiency * p.motor_torque_constant)
    want = _clip(want, -p.current_limit, p.current_limit)
    emf = p.motor_torque_constant * p.gear_ratio * phi_dot
    top = (p.supply_voltage - emf) / p.motor_resistance
    bottom = (-p.supply_voltage - emf) / p.motor_resistance
    return _clip(want, bottom, top)


def motor(tau: float, phi_dot: float, p: VehicleParams) -> float:
    """Torque at the wheel [N m]: eta N k i while the motor drives, N k i / eta while driven.

    Between the two, below a rim speed of 1 cm/s, the efficiency passes as eta^q,
    q = sgn(i) r phi_dot / (0.01 m/s).
    """
    i = current(tau, phi_dot, p)
    shaft = p.motor_torque_constant * i * p.gear_ratio
    q = _clip(float(np.sign(i)) * p.r * phi_dot / 0.01, -1.0, 1.0)
    return shaft * p.gear_efficiency**q


def electrical(tau: float, phi_dot: float, p: VehicleParams) -> tuple[float, float, float]:
    """(power drawn from the supply, copper loss, gearbox loss) [W] of one wheel's drive."""
    i = current(tau, phi_dot, p)
    volts = p.motor_resistance * i + p.motor_torque_constant * p.gear_ratio * phi_dot
    gear = p.motor_torque_constant * i * p.gear_ratio * phi_dot - motor(tau, phi_dot, p) * phi_dot
    return volts * i, p.motor_resistance * i * i, gear


def tyre_force(
    phi_dot: float, vc: np.ndarray, n: float, curve: Curve, p: VehicleParams
) -> np.ndarray:
    """Force (body frame) on the robot at one wheel whose centre moves at ``vc``."""
    slide = np.array([vc[0] - p.r * phi_dot, vc[1]])  # tread velocity over the ground
    denom = max(abs(p.r * phi_dot), abs(vc[0]), p.slip_blend_speed)
    sigma = np.array([-slide[0], -curve.k_y * slide[1]]) / denom
    s = float(np.hypot(*sigma))
    if s == 0.0:
        return np.zeros(2)
    return n * curve.mu(s) * sigma / s


def transferred_loads(
    ul: np.ndarray, ur: np.ndarray, uf: np.ndarray, p: VehicleParams
) -> np.ndarray:
    """(N_l, N_r, N_f) [N] from the ground forces per newton of load ``ul``, ``ur``, ``uf``.

    Statics of a body that neither pitches nor rolls: the normal loads carry the weight, and
    the moments about the centre of gravity (height h, a = m_c d / m ahead of P) of all
    ground forces vanish about the lateral and the longitudinal axis. Each ground force is
    its load times its unit force, so this is a 3 x 3 linear system in the loads.
    """
    h, a, b, L = p.cg_height, p.m_c * p.d / p.m, p.b, p.front_distance
    # Ground points relative to the centre of gravity: (x - a, y, -h).
    pts = (np.array([-a, b, -h]), np.array([-a, -b, -h]), np.array([L - a, 0.0, -h]))
    lhs = np.zeros((3, 3))
    lhs[0] = 1.0
    for j, (pt, u) in enumerate(zip(pts, (ul, ur, uf), strict=True)):
        # the x and y components of the moment pt x (u_x, u_y, 1), written out (np.cross
        # does the same products and differences, with far more overhead per call)
        lhs[1, j] = pt[1] - pt[2] * u[1]
        lhs[2, j] = pt[2] * u[0] - pt[0]
    loads3 = np.linalg.solve(lhs, np.array([p.m * GRAVITY, 0.0, 0.0]))
    if loads3[2] < 0.0:  # the passive wheels lift: weight and roll balance on two wheels
        two = np.array([[1.0, 1.0], lhs[1, :2]])
        loads3 = np.array([*np.linalg.solve(two, np.array([p.m * GRAVITY, 0.0])), 0.0])
    return np.maximum(loads3, 0.0)


def forces(state: np.ndarray, p: VehicleParams, left: Curve, right: Curve) -> dict[str, object]:
    """Every force on the robot at ``state`` (8 entries) by name, and the normal loads."""
    _, _, _, v, om, w, wl, wr = state
    vl = np.array([v - p.b * om, w])
    vr = np.array([v + p.b * om, w])
    vf = np.array([v, w + p.front_distance * om])
    ul = tyre_force(wl, vl, 1.0, left, p)
    ur = tyre_force(wr, vr, 1.0, right, p)
    uf = -p.rolling_resistance * vf / max(float(np.hypot(*vf)), p.slip_blend_speed)
    n = transferred_loads(ul, ur, uf, p)
    return {"fl": n[0] * ul, "fr": n[1] * ur, "ff": n[2] * uf, "vl": vl, "vr": vr, "vf": vf,
            "loads": n}  # fmt: skip


def derivative(
    state: np.ndarray, tau: tuple[float, float], p: VehicleParams, left: Curve, right: Curve
) -> np.ndarray:
    """ds/dt of the tyre state."""
    _, _, th, v, om, w, wl, wr = state
    f = forces(state, p, left, right)
    fl, fr, ff = f["fl"], f["fr"], f["ff"]
    assert isinstance(fl, np.ndarray) and isinstance(fr, np.ndarray) and isinstance(ff, np.ndarray)
    total = fl + fr + ff
    # Moments about P of forces at (0, +b), (0, -b) and (L, 0): x F_y - y F_x.
    moment = -p.b * fl[0] + p.b * fr[0] + p.front_distance * ff[1]
    a = p.m_c * p.d / p.m
    # Unknowns (v', v_lat', omega'); rows: m a_cm,x = X, m a_cm,y = Y, moment balance about P.
    lhs = np.array([[p.m, 0.0, 0.0], [0.0, p.m, p.m * a], [0.0, p.m * a, p.I]])
    rhs = np.array(
        [
            total[0] + p.m * om * w + p.m * a * om**2,
            total[1] - p.m * om * v,
            moment - p.m * a * om * v,
        ]
    )
    dv, dw, dom = np.linalg.solve(lhs, rhs)
    dwl = (motor(tau[0], wl, p) - p.r * fl[0] - p.wheel_friction * wl) / p.wheel_inertia
    dwr = (motor(tau[1], wr, p) - p.r * fr[0] - p.wheel_friction * wr) / p.wheel_inertia
    c, s = np.cos(th), np.sin(th)
    return np.array([v * c - w * s, v * s + w * c, om, dv, dom, dw, dwl, dwr])


def kinetic_energy(state: np.ndarray, p: VehicleParams) -> float:
    """Body (about P, with the centre of mass offset) plus the two wheels' spin [J]."""
    _, _, _, v, om, w, wl, wr = state
    return float(
        0.5 * p.m * (v**2 + w**2)
        + p.m_c * p.d * w * om
        + 0.5 * p.I * om**2
        + 0.5 * p.wheel_inertia * (wl**2 + wr**2)
    )


def powers(
    state: np.ndarray, tau: tuple[float, float], p: VehicleParams, left: Curve, right: Curve
) -> tuple[float, float, float, float]:
    """(motor power, tyre slip loss, joint friction loss, rolling loss) [W].

    The motor power is what the drivetrain delivers at the wheels (:func:`motor`), not what
    was commanded; :func:`electrical` has what the supply gives and the drive's losses.
    """
    wl, wr = state[6], state[7]
    f = forces(state, p, left, right)
    slip = 0.0
    for fk, vk, phi in ((f["fl"], f["vl"], wl), (f["fr"], f["vr"], wr)):
        assert isinstance(fk, np.ndarray) and isinstance(vk, np.ndarray)
        slide = np.array([vk[0] - p.r * phi, vk[1]])
        slip -= float(fk @ slide)
    ff, vf = f["ff"], f["vf"]
    assert isinstance(ff, np.ndarray) and isinstance(vf, np.ndarray)
    return (
        motor(tau[0], wl, p) * wl + motor(tau[1], wr, p) * wr,
        slip,
        p.wheel_friction * (wl**2 + wr**2),
        -float(ff @ vf),
    )


def radau(
    rhs: Callable[[float, np.ndarray], np.ndarray], y0: np.ndarray, t_end: float, n: int
) -> np.ndarray:
    """States at n + 1 equally spaced times by scipy's Radau at tight tolerances."""
    t = np.linspace(0.0, t_end, n + 1)
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="Radau", t_eval=t, rtol=RTOL, atol=ATOL)
    assert sol.success, sol.message
    return np.asarray(sol.y.T)


def no_slip_derivative(state: np.ndarray, tau: tuple[float, float], p: VehicleParams) -> np.ndarray:
    """Fierro & Lewis with rho = 1 and the torque applied once: B = (1/r) [[1, 1], [-b, b]].

    The wheels spin with the tyre variant's inertia, ``wheel_inertia`` (I_w + N^2 J_rotor).

    Reduced mass matrix of eq. (14) at rho = 1 and C_bar of eq. (21); state (x, y, theta,
    v, omega).
    """
    _, _, th, v, om = state
    k = p.wheel_inertia / p.r**2
    mass = np.array([[p.m + 2.0 * k, 0.0], [0.0, p.I + 2.0 * p.b**2 * k]])
    mcd = p.m_c * p.d
    force = np.array([(tau[0] + tau[1]) / p.r, p.b * (tau[1] - tau[0]) / p.r])
    coriolis = np.array([-mcd * om * om, mcd * om * v])
    dv, dom = np.linalg.solve(mass, force - coriolis)
    return np.array([v * np.cos(th), v * np.sin(th), om, dv, dom])
