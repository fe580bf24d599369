"""A slow, obvious reference of the slip model, used by the tests as an oracle.

Nothing here calls the compiled kernels for the dynamics: the reduced matrices are formed
numerically from the full-order matrices of eqs. (10)-(12) by the reduction of Section 2.1,

    M_bar = Z' M Z,    C_bar = Z' (M Z_dot + C Z),    B_bar = Z' B,

so the closed forms (14)-(16), (21) coded in ``antislip.model.slip`` are checked, not copied. The
only package code used is the anti-slip field itself (``AntiSlipField``), which has its own
tests against exact zone values and finite differences.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from antislip.model.params import VehicleParams
from antislip.model.roads import AntiSlipField

RTOL = 1e-11
ATOL = 1e-11


def z_matrix(theta: float, rho_l: float, rho_r: float, p: VehicleParams) -> np.ndarray:
    """Z(q) of eq. (11), 5 x 2."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array(
        [
            [c, 0.0],
            [s, 0.0],
            [0.0, 1.0],
            [1.0 / (p.r * rho_l), -p.b / (p.r * rho_l)],
            [1.0 / (p.r * rho_r), p.b / (p.r * rho_r)],
        ]
    )


def z_dot(theta: float, omega: float, dinv_l: float, dinv_r: float, p: VehicleParams) -> np.ndarray:
    """dZ/dt, with d/dt(1/rho) given."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array(
        [
            [-s * omega, 0.0],
            [c * omega, 0.0],
            [0.0, 0.0],
            [dinv_l / p.r, -p.b * dinv_l / p.r],
            [dinv_r / p.r, p.b * dinv_r / p.r],
        ]
    )


def full_mass(theta: float, p: VehicleParams) -> np.ndarray:
    """M(q) of eq. (12), with m = m_c + 2 m_w and I = I_c + m_c d^2 + 2 m_w b^2 + 2 I_m."""
    m = p.m_c + 2.0 * p.m_w
    inertia = p.I_c + p.m_c * p.d**2 + 2.0 * p.m_w * p.b**2 + 2.0 * p.I_m
    mcd = p.m_c * p.d
    c, s = np.cos(theta), np.sin(theta)
    return np.array(
        [
            [m, 0.0, -mcd * s, 0.0, 0.0],
            [0.0, m, mcd * c, 0.0, 0.0],
            [-mcd * s, mcd * c, inertia, 0.0, 0.0],
            [0.0, 0.0, 0.0, p.I_w, 0.0],
            [0.0, 0.0, 0.0, 0.0, p.I_w],
        ]
    )


def full_coriolis(theta: float, omega: float, p: VehicleParams) -> np.ndarray:
    """C(q, q_dot) of eq. (12)."""
    out = np.zeros((5, 5))
    out[0, 2] = -p.m_c * p.d * omega * np.cos(theta)
    out[1, 2] = -p.m_c * p.d * omega * np.sin(theta)
    return out


def full_input(theta: float, rho_l: float, rho_r: float, p: VehicleParams) -> np.ndarray:
    """B(q) of eq. (12), 5 x 2."""
    c, s = np.cos(theta), np.sin(theta)
    return (
        np.array(
            [
                [rho_l * c, rho_r * c],
                [rho_l * s, rho_r * s],
                [-rho_l * p.b, rho_r * p.b],
                [p.r, 0.0],
                [0.0, p.r],
            ]
        )
        / p.r
    )


def reduced_matrices(
    theta: float,
    omega: float,
    rho_l: float,
    rho_r: float,
    dinv_l: float,
    dinv_r: float,
    p: VehicleParams,
    variant: str,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M_bar, C_bar, B_bar) by the reduction of Section 2.1."""
    z = z_matrix(theta, rho_l, rho_r, p)
    mm = full_mass(theta, p)
    m_bar = z.T @ mm @ z
    c_bar = z.T @ (mm @ z_dot(theta, omega, dinv_l, dinv_r, p) + full_coriolis(theta, omega, p) @ z)
    if variant == "paper":
        b_bar = z.T @ full_input(theta, rho_l, rho_r, p)
    elif variant == "traction":
        # reading-decisions.md: only rho of each wheel's push reaches the ground.
        b_bar = (2.0 / p.r) * np.array([[rho_l, rho_r], [-p.b * rho_l, p.b * rho_r]])
    else:
        raise AssertionError(variant)
    return m_bar, c_bar, b_bar


def friction_reduced(
    v: float, omega: float, rho_l: float, rho_r: float, p: VehicleParams
) -> np.ndarray:
    """Z' F for viscous friction c * phi' at the two wheel joints (eq. (17))."""
    z = z_matrix(0.0, rho_l, rho_r, p)
    q_dot = z @ np.array([v, omega])
    f = np.zeros(5)
    f[3:] = p.wheel_friction * q_dot[3:]
    return z.T @ f


def contacts(x: float, y: float, theta: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Physical left and right contact points (erratum of eqs. (19)/(20))."""
    n = np.array([-np.sin(theta), np.cos(theta)])  # unit normal to the left of the heading
    return np.array([x, y]) + b * n, np.array([x, y]) - b * n


def make_rhs(
    field: AntiSlipField,
    p: VehicleParams,
    variant: str,
    tau: tuple[float, float],
    h: tuple[float, float] = (0.0, 0.0),
    frozen_rho: tuple[float, float] | None = None,
    rate_terms: bool = True,
) -> Callable[[float, np.ndarray], np.ndarray]:
    """Right-hand side of the plant ODE for held torques ``tau`` and held disturbance ``h``.

    With ``frozen_rho`` the anti-slip factors are fixed (used between hard-edge crossings);
    ``rate_terms=False`` drops the d/dt(1/rho) terms of eq. (15) (to show that they matter).
    """
    u = np.asarray(tau, dtype=float)

    def rhs(_t: float, s: np.ndarray) -> np.ndarray:
        x, y, th, v, w = s
        x_dot = np.array([v * np.cos(th), v * np.sin(th), w])
        cl, cr = contacts(x, y, th, p.b)
        if frozen_rho is None:
            rl, rr = field(*cl), field(*cr)
            # Velocities of the contact points, differentiated by hand from ``contacts``.
            vel_l = x_dot[:2] + p.b * w * np.array([-np.cos(th), -np.sin(th)])
            vel_r = x_dot[:2] - p.b * w * np.array([-np.cos(th), -np.sin(th)])
            dil = -float(np.dot(field.gradient(*cl), vel_l)) / rl**2
            dir_ = -float(np.dot(field.gradient(*cr), vel_r)) / rr**2
            if not rate_terms:
                dil = dir_ = 0.0
        else:
            rl, rr = frozen_rho
            dil = dir_ = 0.0
        m_bar, c_bar, b_bar = reduced_matrices(th, w, rl, rr, dil, dir_, p, variant)
        big_r = np.array([v, w])
        rhs_r = b_bar @ u - c_bar @ big_r - friction_reduced(v, w, rl, rr, p) - np.asarray(h)
        return np.concatenate([x_dot, np.linalg.solve(m_bar, rhs_r)])

    return rhs


def reference_trajectory(
    s0: np.ndarray,
    torques: np.ndarray,
    T: float,
    field: AntiSlipField,
    p: VehicleParams | None = None,
    variant: str = "paper",
    disturbance: np.ndarray | None = None,
    rate_terms: bool = True,
) -> np.ndarray:
    """States at t = k T with torques held per interval, integrated by DOP853 interval by interval.

    Smooth fields only (the RHS is evaluated as is). ``disturbance[k] = (h_v, h_omega)`` is
    held over interval k like the torques.
    """
    p = p or VehicleParams()
    dist = np.zeros_like(torques) if disturbance is None else disturbance
    out = [np.asarray(s0, dtype=float)]
    for k in range(torques.shape[0]):
        rhs = make_rhs(field, p, variant, tuple(torques[k]), tuple(dist[k]), rate_terms=rate_terms)
        sol = solve_ivp(rhs, (0.0, T), out[-1], method="DOP853", rtol=RTOL, atol=ATOL)
        assert sol.success, sol.message
        out.append(sol.y[:, -1])
    return np.array(out)


def reference_trajectory_bands(
    s0: np.ndarray,
    torques: np.ndarray,
    T: float,
    field: AntiSlipField,
    edges: tuple[float, ...],
    p: VehicleParams | None = None,
    variant: str = "paper",
) -> np.ndarray:
    """Like :func:`reference_trajectory` for a hard-edged band field (bands in y).

    Each wheel's factor is frozen between crossings; a crossing of any band edge by either
    contact point stops DOP853 exactly there (event location), the zones are re-read just
    past the edge, and integration restarts. The RHS is then smooth on every piece, so
    DOP853 keeps its accuracy.
    """
    p = p or VehicleParams()
    out = [np.asarray(s0, dtype=float)]

    def zone_rho(
        s: np.ndarray, rhs_guess: Callable[[float, np.ndarray], np.ndarray]
    ) -> tuple[float, float]:
        # Read the zone a tiny step ahead along the motion, so a point sitting on an edge
        # gets the zone it is entering.
        ahead = s + 1e-9 * rhs_guess(0.0, s)
        cl, cr = contacts(ahead[0], ahead[1], ahead[2], p.b)
        return field(*cl), field(*cr)

    for k in range(torques.shape[0]):
        tau = tuple(torques[k])
        t, s = 0.0, out[-1].copy()
        skip: set[tuple[int, int]] = set()
        while t < T:
            guess = make_rhs(field, p, variant, tau, frozen_rho=(1.0, 1.0))
            rho = zone_rho(s, guess)
            rhs = make_rhs(field, p, variant, tau, frozen_rho=rho)
            events = []
            keys = []
            for wheel in (0, 1):
                for j, e in enumerate(edges):
                    if (wheel, j) in skip:
                        continue

                    def ev(_t: float, st: np.ndarray, wheel: int = wheel, e: float = e) -> float:
                        return float(contacts(st[0], st[1], st[2], p.b)[wheel][1] - e)

                    ev.terminal = True  # type: ignore[attr-defined]
                    events.append(ev)
                    keys.append((wheel, j))
            sol = solve_ivp(
                rhs, (t, T), s, method="DOP853", rtol=RTOL, atol=ATOL, events=events or None
            )
            assert sol.success, sol.message
            t, s = float(sol.t[-1]), sol.y[:, -1].copy()
            skip = set()
            if sol.status == 1:  # an edge was reached: do not re-detect it at the restart
                for key, te in zip(keys, sol.t_events, strict=True):
                    if len(te):
                        skip.add(key)
        out.append(s)
    return np.array(out)
