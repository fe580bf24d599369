"""The DHP vehicle model: the no-slip model, linearised, in sampled-data form (Section 3.1).

Substituting rho_l = rho_r = 1 into eq. (4) and taking one first-order (Euler) sampling step
of length T gives a model that is linear in eight parameters (six from the physics and
two offsets, zero nominally):

    v(t+1)     = v(t)     + a_l tau_l + a_r tau_r + a_c omega^2     + a_0
    omega(t+1) = omega(t) + c_l tau_l + c_r tau_r + c_c omega v     + c_0

with nominal values a_l = a_r = 2 T / (r M11), a_c = T m_c d / M11, c_r = -c_l = 2 b T / (r M22),
c_c = -T m_c d / M22 and zero offsets (M11, M22 the diagonal of eq. (14) at rho = 1). The model
returns R(t+1), dR(t+1)/dR(t) and dR(t+1)/du(t) (step 3 of Section 3.2).

"With on-line parameter update" (reading-decisions.md) is read as recursive least squares with
exponential forgetting on each row, fed with the measured (R(t-1), u(t-1), R(t)); the fixed
nominal model is the other choice. Parameters are stored as theta (2 x 4): row 0 is
(a_l, a_r, a_c, a_0), row 1 is (c_l, c_r, c_c, c_0).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from antislip.model.params import VehicleParams
from antislip.model.slip import mass_matrix

N_THETA = 4


def nominal_theta(params: VehicleParams, T: float) -> np.ndarray:
    """The 2 x 4 parameter matrix of the no-slip model at sampling interval T."""
    p = params.packed()
    m11, _, _, m22 = mass_matrix(1.0, 1.0, p)
    r, b, mcd = params.r, params.b, params.m_c * params.d
    return np.array(
        [
            [2.0 * T / (r * m11), 2.0 * T / (r * m11), T * mcd / m11, 0.0],
            [-2.0 * b * T / (r * m22), 2.0 * b * T / (r * m22), -T * mcd / m22, 0.0],
        ]
    )


@njit(cache=True)
def predict(
    theta: np.ndarray, v: float, omega: float, tau_l: float, tau_r: float
) -> tuple[float, float, float, float, float, float, float, float, float, float]:
    """R(t+1) and the two Jacobians of the model.

    Returns (v1, omega1, dv1/dv, dv1/domega, domega1/dv, domega1/domega,
    dv1/dtau_l, dv1/dtau_r, domega1/dtau_l, domega1/dtau_r).
    """
    v1 = v + theta[0, 0] * tau_l + theta[0, 1] * tau_r + theta[0, 2] * omega * omega + theta[0, 3]
    w1 = omega + theta[1, 0] * tau_l + theta[1, 1] * tau_r + theta[1, 2] * omega * v + theta[1, 3]
    return (
        v1,
        w1,
        1.0,
        2.0 * theta[0, 2] * omega,
        theta[1, 2] * omega,
        1.0 + theta[1, 2] * v,
        theta[0, 0],
        theta[0, 1],
        theta[1, 0],
        theta[1, 1],
    )


@njit(cache=True)
def rls_update(
    theta: np.ndarray,
    cov: np.ndarray,
    v0: float,
    omega0: float,
    tau_l: float,
    tau_r: float,
    v1: float,
    omega1: float,
    forgetting: float,
    cov_max: float,
) -> None:
    """One recursive-least-squares step on both rows from a measured transition.

    ``cov`` is (2, 4, 4). Its trace is capped at ``cov_max`` (rescaled) so that forgetting
    under poor excitation cannot blow the covariance up.
    """
    phi = np.empty(N_THETA)
    pphi = np.empty(N_THETA)
    for row in range(2):
        phi[0] = tau_l
        phi[1] = tau_r
        phi[2] = omega0 * omega0 if row == 0 else omega0 * v0
        phi[3] = 1.0
        y = (v1 - v0) if row == 0 else (omega1 - omega0)
        err = y
        for i in range(N_THETA):
            err -= theta[row, i] * phi[i]
        denom = forgetting
        for i in range(N_THETA):
            acc = 0.0
            for j in range(N_THETA):
                acc += cov[row, i, j] * phi[j]
            pphi[i] = acc
            denom += phi[i] * acc
        for i in range(N_THETA):
            theta[row, i] += pphi[i] / denom * err
        trace = 0.0
        for i in range(N_THETA):
            for j in range(N_THETA):
                cov[row, i, j] = (cov[row, i, j] - pphi[i] * pphi[j] / denom) / forgetting
            trace += cov[row, i, i]
        if trace > cov_max:
            scale = cov_max / trace
            for i in range(N_THETA):
                for j in range(N_THETA):
                    cov[row, i, j] *= scale
