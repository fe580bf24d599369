"""A slow, obvious reference of the DHP adaptive critic (Section 3), used by the tests as an oracle.

Written from the paper's equations, not from ``antislip.control.dhp``: nothing here calls the
compiled kernels or mirrors their hand-coded backpropagation. Every partial derivative that eqs.
(34)-(37) need is taken by *complex-step differentiation* of a plain forward function,

    df/dx_k = Im f(x + i h e_k) / h,    h = 1e-30,

which is exact to rounding for analytic functions (no subtractive cancellation), so the
chain-rule sums of (34) and (35) are formed term by term exactly as printed, from
independently computed "critic output", "model output" and action-network partials.

What is taken from the package is only its documented *interfaces*: the flat weight layout of
``antislip.control.networks`` (W1 row-major, B1, W2 row-major, B2), the documented
parameterisation of the vehicle model (theta rows (a_l, a_r, a_c, a_0) and (c_l, c_r, c_c,
c_0)), and the settings record ``DHPSettings``. The nominal model parameters are derived
here from eqs. (4), (14), (16) and (21) at rho = 1 with one Euler step; the RLS update is
the textbook one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from antislip.control.dhp_controller import DHPSettings
from antislip.model.params import VehicleParams

N_IN, N_HIDDEN, N_OUT = 4, 3, 2
N_WEIGHTS = N_HIDDEN * N_IN + N_HIDDEN + N_OUT * N_HIDDEN + N_OUT
CS_STEP = 1e-30


# -- the 4-3-2 perceptron, eqs. (24)-(33) ------------------------------------------------------
def unpack(w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(W1 (3x4), B1 (3), W2 (2x3), B2 (2)) from the documented flat layout."""
    w1 = w[0:12].reshape(N_HIDDEN, N_IN)
    b1 = w[12:15]
    w2 = w[15:21].reshape(N_OUT, N_HIDDEN)
    b2 = w[21:23]
    return w1, b1, w2, b2


def mlp(w: np.ndarray, r: np.ndarray, gain: float) -> np.ndarray:
    """Eqs. (26)-(27) (gain 30: f2 = 30 tanh) or (31)-(32) (gain 0: f2 = identity).

    Works on complex arguments, which is what the complex-step derivatives need.
    """
    w1, b1, w2, b2 = unpack(w)
    hidden = np.tanh(w1 @ r + b1)  # T_j = f1(net_j1)
    net2 = w2 @ hidden + b2
    return gain * np.tanh(net2) if gain != 0.0 else net2


def cs_jacobian(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    """Jacobian df_i/dx_k of a real-analytic f by the complex step; shape (len f, len x)."""
    x = np.asarray(x, dtype=np.float64)
    cols = []
    for k in range(x.size):
        xc = x.astype(np.complex128)
        xc[k] += 1j * CS_STEP
        cols.append(np.imag(f(xc)) / CS_STEP)
    return np.stack(cols, axis=1)


# -- the vehicle model (Section 3.1) ------------------------------------------------------------
def reduced_matrices(p: VehicleParams) -> tuple[np.ndarray, np.ndarray, float]:
    """(M_bar (14), B_bar (16), m_c d) at rho_l = rho_r = 1; C_bar (21) is m_c d omega J."""
    m = p.m_c + 2.0 * p.m_w
    inertia = p.I_c + p.m_c * p.d**2 + 2.0 * p.m_w * p.b**2 + 2.0 * p.I_m
    rho_l = rho_r = 1.0
    a = p.I_w / p.r**2
    mass = np.array(
        [
            [m + a * (1 / rho_l**2 + 1 / rho_r**2), p.b * a * (-1 / rho_l**2 + 1 / rho_r**2)],
            [
                p.b * a * (-1 / rho_l**2 + 1 / rho_r**2),
                inertia + p.b**2 * a * (1 / rho_l**2 + 1 / rho_r**2),
            ],
        ]
    )
    gl = (rho_l + 1 / rho_l) / p.r
    gr = (rho_r + 1 / rho_r) / p.r
    inp = np.array([[gl, gr], [-p.b * gl, p.b * gr]])
    return mass, inp, p.m_c * p.d


def euler_model(p: VehicleParams, T: float, R: np.ndarray, u: np.ndarray) -> np.ndarray:
    """One Euler step of eq. (4) at rho = 1: R + T M^-1 (B u - C(omega) R)."""
    mass, inp, mcd = reduced_matrices(p)
    omega = R[1]
    coriolis = np.array([[0.0, -mcd * omega], [mcd * omega, 0.0]], dtype=R.dtype)
    return R + T * np.linalg.solve(mass, inp @ u - coriolis @ R)


def nominal_theta(p: VehicleParams, T: float) -> np.ndarray:
    """theta (2 x 4) of the documented model form, read off the Euler step of eq. (4).

    The Euler step is affine in (tau_l, tau_r, omega^2) for v and in (tau_l, tau_r, omega v)
    for omega (M_bar is diagonal at rho = 1), so its coefficients are found by probing.
    """
    zero = euler_model(p, T, np.zeros(2), np.zeros(2))
    dl = euler_model(p, T, np.zeros(2), np.array([1.0, 0.0])) - zero
    dr = euler_model(p, T, np.zeros(2), np.array([0.0, 1.0])) - zero
    # v = 0, omega = 1: v gains a_c, omega gains nothing beyond itself (omega v = 0)
    dv_c = euler_model(p, T, np.array([0.0, 1.0]), np.zeros(2))[0]
    # v = 1, omega = 1: omega gains c_c (omega v = 1) beyond itself
    dw_c = euler_model(p, T, np.array([1.0, 1.0]), np.zeros(2))[1] - 1.0
    return np.array([[dl[0], dr[0], dv_c, zero[0]], [dl[1], dr[1], dw_c, zero[1]]])


def features(R: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Regressors of the v and omega rows of the documented model form."""
    one = np.ones((), dtype=R.dtype)
    phi_v = np.array([u[0], u[1], R[1] * R[1], one])
    phi_w = np.array([u[0], u[1], R[1] * R[0], one])
    return phi_v, phi_w


def model(theta: np.ndarray, R: np.ndarray, u: np.ndarray) -> np.ndarray:
    """R(t+1) = R(t) + theta_row . phi_row (the vehicle model of step 3)."""
    phi_v, phi_w = features(R, u)
    return R + np.array([theta[0] @ phi_v, theta[1] @ phi_w])


def rls(
    theta: np.ndarray,
    cov: np.ndarray,
    R0: np.ndarray,
    u0: np.ndarray,
    R1: np.ndarray,
    forgetting: float,
    cov_max: float,
) -> None:
    """Textbook recursive least squares with forgetting, row by row, and a trace cap."""
    for row, phi in enumerate(features(R0, u0)):
        P = cov[row]
        gain = P @ phi / (forgetting + phi @ P @ phi)
        err = (R1[row] - R0[row]) - theta[row] @ phi
        theta[row] = theta[row] + gain * err
        P = (P - np.outer(gain, phi @ P)) / forgetting
        tr = np.trace(P)
        cov[row] = P * (cov_max / tr) if tr > cov_max else P


# -- one sampling instant, Section 3.2 steps 1-8 ----------------------------------------------
@dataclass
class OracleDHP:
    """The DHP controller, slowly. ``critic_at`` = "predicted" (the paper) or "current" (a bug).

    The "current" variant evaluates the critic at R(t) instead of the predicted R(t+1): the
    known bug the tests must be able to tell apart from the paper.
    """

    wa: np.ndarray
    wv: np.ndarray
    wc: np.ndarray
    theta: np.ndarray
    cov: np.ndarray
    settings: DHPSettings
    critic_at: str = "predicted"
    k: int = 0
    prev: tuple[np.ndarray, np.ndarray] | None = field(default=None)

    def step(self, v: float, omega: float, v_d: float, omega_d: float) -> np.ndarray:
        """Torques u(t); updates the networks (and the on-line model) as in steps 1-8."""
        st = self.settings
        R = np.array([v, omega])
        Rd = np.array([v_d, omega_d])
        r = np.concatenate([R, Rd])  # eq. (24)/(29)
        gain = st.torque_limit

        if st.model == "rls" and self.prev is not None:
            rls(self.theta, self.cov, self.prev[0], self.prev[1], R, st.forgetting, st.cov_max)

        u = mlp(self.wa, r, gain)  # step 1

        # step 3: model outputs R(t+1), dR(t+1)/dR(t) [k, s], dR(t+1)/du(t) [k, j]
        R1 = model(self.theta, R, u)
        dR1_dR = cs_jacobian(lambda x: model(self.theta, x, u), R)
        dR1_du = cs_jacobian(lambda x: model(self.theta, R, x), u)
        du_dR = cs_jacobian(lambda x: mlp(self.wa, np.concatenate([x, Rd]), gain), R)  # [j, s]

        # step 4: critic at (v(t+1), omega(t+1), v_d(t), omega_d(t)), verification at r(t)
        at = R1 if self.critic_at == "predicted" else R
        lam_next = mlp(self.wc, np.concatenate([at, Rd]), 0.0)
        lam = mlp(self.wv, r, 0.0)

        # step 5: eq. (35), dU/dR_s from eq. (22)
        sigma = np.array([st.sigma_v, st.sigma_omega])
        dU_dR = 2.0 * sigma * (R - Rd)
        target = np.zeros(2)
        for s in range(2):
            dJ1_dRs = 0.0
            for k in range(2):
                dJ1_dRs += lam_next[k] * dR1_dR[k, s]
            for k in range(2):
                for j in range(2):
                    dJ1_dRs += lam_next[k] * dR1_du[k, j] * du_dR[j, s]
            target[s] = dU_dR[s] + st.gamma * dJ1_dRs

        # step 6: eq. (34); U(t) does not depend on u(t) (reading-decisions.md), so dU/du_j = 0
        dJ_du = np.zeros(2)
        for j in range(2):
            dJ1_duj = sum(lam_next[s] * dR1_du[s, j] for s in range(2))
            dJ_du[j] = 0.0 + st.gamma * dJ1_duj
        du_dwa = cs_jacobian(lambda w: mlp(w, r, gain), self.wa)
        wa_new = self.wa - st.alpha * sum(dJ_du[j] * du_dwa[j] for j in range(2))

        # step 7: eq. (37)
        dlam_dwv = cs_jacobian(lambda w: mlp(w, r, 0.0), self.wv)
        wv_new = self.wv - st.eta * sum((lam[s] - target[s]) * dlam_dwv[s] for s in range(2))

        self.wa = wa_new
        self.wv = wv_new
        # step 8: the critic copies the verification weights every copy_period-th step
        self.k += 1
        if self.k % st.copy_period == 0:
            self.wc = self.wv.copy()
        self.prev = (R, u)
        return u


def from_state(
    wa: np.ndarray,
    wv: np.ndarray,
    wc: np.ndarray,
    theta: np.ndarray,
    cov: np.ndarray,
    settings: DHPSettings,
    critic_at: str = "predicted",
) -> OracleDHP:
    """An oracle starting from given weights (copied), model parameters and covariance."""
    return OracleDHP(
        wa=np.array(wa, dtype=np.float64),
        wv=np.array(wv, dtype=np.float64),
        wc=np.array(wc, dtype=np.float64),
        theta=np.array(theta, dtype=np.float64),
        cov=np.array(cov, dtype=np.float64),
        settings=settings,
        critic_at=critic_at,
    )
