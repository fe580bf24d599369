"""The DHP vehicle model (Section 3.1): its Jacobians, its nominal values and its RLS update.

The module docstring of ``antislip.control.vehicle_model`` claims the nominal model *is* one Euler
step of the no-slip model (eq. (4) at rho = 1): so it must equal ``R + T dR/dt`` from
``antislip.model.slip.accelerations`` to rounding, and differ from the exact sampled flow by
O(T^2) (local error of Euler), which is checked by halving T.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import dhp_oracle
from antislip.control.vehicle_model import nominal_theta, predict, rls_update
from antislip.model.integrate import plant_step
from antislip.model.params import VehicleParams
from antislip.model.roads import constant_field
from antislip.model.slip import accelerations

H = 1e-5
POINTS = [  # (v, omega, tau_l, tau_r)
    (0.0, 0.0, 0.0, 0.0),
    (0.8, 0.3, 3.0, 2.0),
    (-0.4, 1.2, -5.0, 7.5),
    (1.5, -0.9, 20.0, -12.0),
]
VEHICLES = {
    "table1": VehicleParams(),
    "other": VehicleParams(m_c=80.0, d=0.25, b=0.3, r=0.1, I_w=0.01),
}


def _random_theta(seed: int) -> np.ndarray:
    # all eight entries nonzero, so that every term of the Jacobians is exercised
    return np.random.default_rng(seed).uniform(-0.5, 0.5, (2, 4))


def _r1(theta: np.ndarray, x: np.ndarray) -> np.ndarray:
    out = predict(theta, float(x[0]), float(x[1]), float(x[2]), float(x[3]))
    return np.array(out[:2])


@pytest.mark.parametrize("point", POINTS)
@pytest.mark.parametrize("which", ["nominal", "random0", "random1"])
def test_jacobians_match_central_differences(point: tuple[float, ...], which: str) -> None:
    theta = (
        nominal_theta(VehicleParams(), 0.01)
        if which == "nominal"
        else _random_theta(int(which[-1]))
    )
    x = np.array(point)
    out = predict(theta, *point)
    jr = np.array([[out[2], out[3]], [out[4], out[5]]])  # dR(t+1)/dR(t)
    ju = np.array([[out[6], out[7]], [out[8], out[9]]])  # dR(t+1)/du(t)
    fd = np.empty((2, 4))
    for k in range(4):
        e = np.zeros(4)
        e[k] = H
        fd[:, k] = (_r1(theta, x + e) - _r1(theta, x - e)) / (2 * H)
    # the model is quadratic in R and linear in u: central differences are exact to rounding
    assert_allclose(jr, fd[:, :2], rtol=1e-8, atol=1e-10)
    assert_allclose(ju, fd[:, 2:], rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("name", VEHICLES)
@pytest.mark.parametrize("T", [0.001, 0.01, 0.05])
def test_nominal_model_is_one_euler_step_of_eq4(name: str, T: float) -> None:
    params = VEHICLES[name]
    theta = nominal_theta(params, T)
    for v, omega, tl, tr in POINTS:
        dv, dw = accelerations(v, omega, tl, tr, 1.0, 1.0, params=params)
        got = predict(theta, v, omega, tl, tr)[:2]
        assert_allclose(got, (v + T * dv, omega + T * dw), rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("name", VEHICLES)
def test_nominal_theta_matches_oracle_from_eqs_14_16_21(name: str) -> None:
    params = VEHICLES[name]
    for T in (0.005, 0.01):
        ref = dhp_oracle.nominal_theta(params, T)
        assert_allclose(nominal_theta(params, T), ref, rtol=1e-12, atol=1e-16)


def _exact_step(
    params: VehicleParams, T: float, v: float, omega: float, tl: float, tr: float
) -> np.ndarray:
    s = np.array([0.0, 0.0, 0.0, v, omega])
    # RK4 with 64 sub-steps: its error (~(T/64)^4) is far below Euler's O(T^2)
    plant_step(s, tl, tr, 0.0, 0.0, params.packed(), 0, constant_field(1.0).arrays, T, 64)
    return s[3:]


def test_nominal_model_local_error_is_second_order_in_T() -> None:
    params = VehicleParams()
    v, omega, tl, tr = 1.0, 1.2, 6.0, -4.0  # large omega: the Coriolis terms bend the flow
    Ts = np.array([0.04, 0.02, 0.01, 0.005])
    errors = np.array(
        [
            np.linalg.norm(
                np.array(predict(nominal_theta(params, T), v, omega, tl, tr)[:2])
                - _exact_step(params, T, v, omega, tl, tr)
            )
            for T in Ts
        ]
    )
    assert_allclose(errors[:-1] / errors[1:], 4.0, rtol=0.05)  # halving T quarters it
    # leading term of Euler's local error: T^2 / 2 |d^2R/dt^2|, d^2R/dt^2 = (df/dR) f
    f0 = np.array(accelerations(v, omega, tl, tr, 1.0, 1.0))
    eps = 1e-6
    fp = np.array(accelerations(v + eps * f0[0], omega + eps * f0[1], tl, tr, 1.0, 1.0))
    fm = np.array(accelerations(v - eps * f0[0], omega - eps * f0[1], tl, tr, 1.0, 1.0))
    second = np.linalg.norm((fp - fm) / (2 * eps))
    assert_allclose(errors[-1] / Ts[-1] ** 2, 0.5 * second, rtol=0.02)


def test_rls_without_forgetting_is_regularised_least_squares() -> None:
    # From theta = 0, P = p0 I and forgetting 1, RLS ends exactly at the batch solution
    # theta = (I / p0 + X'X)^-1 X'y of each row; with p0 large that is the true parameters.
    rng = np.random.default_rng(11)
    true = np.array([[0.02, 0.015, 0.05, -0.001], [-0.03, 0.035, -0.02, 0.002]])
    p0 = 100.0
    theta = np.zeros((2, 4))
    cov = np.zeros((2, 4, 4))
    cov[:] = np.eye(4) * p0
    rows: list[list[np.ndarray]] = [[], []]
    ys: list[list[float]] = [[], []]
    for _ in range(400):
        R0 = rng.uniform(-1, 1, 2)
        u0 = rng.uniform(-10, 10, 2)
        R1 = dhp_oracle.model(true, R0, u0)
        rls_update(theta, cov, R0[0], R0[1], u0[0], u0[1], R1[0], R1[1], 1.0, 1e6)
        for row, phi in enumerate(dhp_oracle.features(R0, u0)):
            rows[row].append(phi)
            ys[row].append(R1[row] - R0[row])
    for row in range(2):
        X = np.array(rows[row])
        batch = np.linalg.solve(np.eye(4) / p0 + X.T @ X, X.T @ np.array(ys[row]))
        assert_allclose(theta[row], batch, rtol=1e-8, atol=1e-12)
        assert_allclose(cov[row], np.linalg.inv(np.eye(4) / p0 + X.T @ X), rtol=1e-6, atol=1e-12)
    assert_allclose(theta, true, rtol=2e-3, atol=2e-5)


def test_rls_update_matches_textbook_rls_with_trace_cap() -> None:
    rng = np.random.default_rng(12)
    theta = nominal_theta(VehicleParams(), 0.01)
    cov = np.zeros((2, 4, 4))
    cov[:] = np.eye(4) * 1e-3
    theta_o, cov_o = theta.copy(), cov.copy()
    capped = False
    for _ in range(300):
        R0 = rng.uniform(-1, 1, 2)
        u0 = rng.uniform(-0.01, 0.01, 2)  # poor excitation: forgetting inflates the covariance
        R1 = R0 + rng.normal(0, 1e-3, 2)
        rls_update(theta, cov, R0[0], R0[1], u0[0], u0[1], R1[0], R1[1], 0.9, 5e-3)
        dhp_oracle.rls(theta_o, cov_o, R0, u0, R1, 0.9, 5e-3)
        assert_allclose(theta, theta_o, rtol=1e-10, atol=1e-14)
        assert_allclose(cov, cov_o, rtol=1e-10, atol=1e-16)
        traces = np.trace(cov, axis1=1, axis2=2)
        assert np.all(traces <= 5e-3 * (1 + 1e-12))
        capped |= bool(np.any(traces > 5e-3 * (1 - 1e-9)))
    assert capped, "the test never reached the trace cap"
