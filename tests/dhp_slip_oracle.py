"""A slow, obvious reference of the slip-aware deploy critic, used by the tests as an oracle.

Written from the documented design (``antislip.control.dhp_slip``'s docstring and
``docs/adaptive-critic.md``), not from the kernel: the slip, the model of the body and the
wheels and the utility are plain forward functions, and every partial derivative eqs.
(34)-(35) need (of the model, of the utility's slip term, of the action network through its
slip inputs) is taken by the complex step of ``dhp_oracle``; the chain-rule sums are formed
term by term. The wheel observer (force estimate, transmission, optimal-slip estimate) is
re-derived here from its documentation, with two given functions of the package: the motor's
delivered torque and the interpolation between reference curves (both estimators that the
kernel shares with the baselines, not part of the DHP algebra).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from antislip.control.dhp_controller import DHPSettings
from antislip.control.dhp_settings import BETA_MIN, SLIP_V_GUARD, TAU_MIN
from antislip.control.gains import DESIGNED_TYRE_PI
from antislip.control.mtte import delivered_torque
from antislip.control.slip_regulator import (
    SlipRegulatorParams,
    interpolated_optimal_slip,
    slip_regulator_packed,
)
from antislip.model.params import VehicleParams
from dhp_oracle import cs_jacobian


def mlp6(w: np.ndarray, r: np.ndarray, gain: float) -> np.ndarray:
    """The 6-3-2 network of eqs. (24)-(33) with two more inputs: ``w`` is the 4-input
    network's 23 weights (W1 3x4, B1, W2 2x3, B2) followed by the 3 x 2 hidden weights of
    inputs 5 and 6. Works on complex arguments."""
    w1 = np.concatenate([w[0:12].reshape(3, 4), w[23:29].reshape(3, 2)], axis=1)
    hidden = np.tanh(w1 @ r + w[12:15])
    net2 = w[15:21].reshape(2, 3) @ hidden + w[21:23]
    return gain * np.tanh(net2) if gain != 0.0 else net2


def cabs(x):  # type: ignore[no-untyped-def]
    """|x| that the complex step goes through (the branch by the real part)."""
    return x if np.real(x) >= 0.0 else -x


@dataclass
class OracleSlip:
    """The slip-aware critic, slowly, from given weights (each network's 23 + 6) and model
    parameters."""

    wa: np.ndarray
    wv: np.ndarray
    wc: np.ndarray
    theta: np.ndarray
    settings: DHPSettings
    T: float = 0.01
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    k: int = 0
    started: bool = False
    f: np.ndarray = field(default_factory=lambda: np.zeros(2))
    beta: np.ndarray = field(default_factory=lambda: np.ones(2))
    sopt: np.ndarray = field(default_factory=lambda: np.zeros(2))
    phi_prev: np.ndarray = field(default_factory=lambda: np.zeros(2))
    tau_prev: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        self.reg = SlipRegulatorParams.for_vehicle(self.vehicle)
        self.reg_packed = slip_regulator_packed(DESIGNED_TYRE_PI, self.reg)

    # -- forward functions ------------------------------------------------------------------
    def slip(self, phi, vc):  # type: ignore[no-untyped-def]
        ws = self.vehicle.r * phi
        a, c = cabs(ws), cabs(vc)
        if np.real(a) >= np.real(c) and np.real(a) >= SLIP_V_GUARD:
            den = a
        elif np.real(c) >= SLIP_V_GUARD:
            den = c
        else:
            den = SLIP_V_GUARD
        return (ws - vc) / den

    def speed_ratio(self, phi, vc):  # type: ignore[no-untyped-def]
        """Slip speed over the body's speed at the wheel (its low-speed guard as the slip's)."""
        c = cabs(vc)
        den = c if np.real(c) >= SLIP_V_GUARD else SLIP_V_GUARD
        return (self.vehicle.r * phi - vc) / den

    @staticmethod
    def excess(s, thr):  # type: ignore[no-untyped-def]
        if np.real(s) > thr:
            return s - thr
        if np.real(s) < -thr:
            return s + thr
        return 0.0 * s

    def thresholds(self) -> np.ndarray:
        return np.maximum(self.sopt, self.settings.slip_floor)

    def wheel_speeds_at(self, R):  # type: ignore[no-untyped-def]
        b = self.vehicle.b
        return [R[0] - b * R[1], R[0] + b * R[1]]

    def inputs(self, R, Rd, phi):  # type: ignore[no-untyped-def]
        st = self.settings
        vc = self.wheel_speeds_at(R)
        thr = self.thresholds()
        x = [self.excess(self.slip(phi[i], vc[i]), thr[i]) for i in range(2)]
        return np.array(
            [
                st.error_scale_v * (Rd[0] - R[0]),
                st.error_scale_omega * (Rd[1] - R[1]),
                st.command_scale_v * Rd[0],
                st.command_scale_omega * Rd[1],
                st.slip_input_scale * x[0],
                st.slip_input_scale * x[1],
            ]
        )

    def betas(self) -> np.ndarray:
        return self.beta if self.settings.wheel_model else np.ones(2)

    def body(self, R, tau):  # type: ignore[no-untyped-def]
        """(v, omega)(t+1): Section 3.1's model with each torque gain times its transmission."""
        th, be = self.theta, self.betas()
        v, w = R[0], R[1]
        v1 = v + th[0, 0] * be[0] * tau[0] + th[0, 1] * be[1] * tau[1] + th[0, 2] * w * w
        w1 = w + th[1, 0] * be[0] * tau[0] + th[1, 1] * be[1] * tau[1] + th[1, 2] * w * v
        return np.array([v1 + th[0, 3], w1 + th[1, 3]])

    def next_slips(self, R, tau, phi, ratio=None):  # type: ignore[no-untyped-def]
        """Slips at t+1: each wheel rolls with the body and spins with the untransmitted torque
        (``ratio``: the function of (phi, v_c) taken; the slip by default)."""
        ratio = ratio or self.slip
        R1 = self.body(R, tau)
        vc0, vc1 = self.wheel_speeds_at(R), self.wheel_speeds_at(R1)
        spin = self.T / self.vehicle.wheel_inertia
        be = self.betas()
        out = []
        for i in range(2):
            roll = be[i] * (vc1[i] - vc0[i]) / self.vehicle.r  # rolls with the body by beta
            phi1 = phi[i] + roll + spin * (1.0 - be[i]) * tau[i]
            out.append(ratio(phi1, vc1[i]))
        return out

    def utility(self, R, Rd, tau, phi):  # type: ignore[no-untyped-def]
        st = self.settings
        thr = self.thresholds()
        s1 = self.next_slips(R, tau, phi, self.speed_ratio)
        u = st.sigma_v * (R[0] - Rd[0]) ** 2 + st.sigma_omega * (R[1] - Rd[1]) ** 2
        return u + st.slip_weight * sum(self.excess(s1[i], thr[i]) ** 2 for i in range(2))

    # -- the wheel observer -----------------------------------------------------------------
    def observe(self, v: float, omega: float, phi: np.ndarray) -> None:
        vc = self.wheel_speeds_at(np.array([v, omega]))
        r, j = self.vehicle.r, self.vehicle.wheel_inertia
        for i in range(2):
            s = self.slip(phi[i], vc[i])
            if self.started:
                td = delivered_torque(
                    self.tau_prev[i], self.phi_prev[i], self.reg.stall_torque, self.reg.free_speed
                )
                raw = (td - j * (phi[i] - self.phi_prev[i]) / self.T) / r
                self.f[i] += self.T / (self.reg.tau_force + self.T) * (raw - self.f[i])
                if s * (1.0 if td >= 0.0 else -1.0) > self.reg.slip_min:
                    mu = abs(self.f[i]) / self.reg.normal_load
                    self.sopt[i] = interpolated_optimal_slip(abs(s), mu, self.reg_packed)
                self.beta[i] = 1.0
                if abs(td) > TAU_MIN and abs(s) > self.thresholds()[i]:
                    self.beta[i] = min(max(r * self.f[i] / td, BETA_MIN), 1.0)
            self.phi_prev[i] = phi[i]
        self.started = True

    # -- one instant ------------------------------------------------------------------------
    def step(self, v: float, omega: float, v_d: float, omega_d: float, wl: float, wr: float):
        st = self.settings
        R, Rd, phi = np.array([v, omega]), np.array([v_d, omega_d]), np.array([wl, wr])
        self.observe(v, omega, phi)
        gain = st.torque_limit
        tau = mlp6(self.wa, self.inputs(R, Rd, phi), gain)

        dR1_dR = cs_jacobian(lambda x: self.body(x, tau), R)
        dR1_dtau = cs_jacobian(lambda x: self.body(R, x), tau)
        dtau_dR = cs_jacobian(lambda x: mlp6(self.wa, self.inputs(x, Rd, phi), gain), R)
        dU_dR = cs_jacobian(lambda x: np.atleast_1d(self.utility(x, Rd, tau, phi)), R)[0]
        dU_dtau = cs_jacobian(lambda x: np.atleast_1d(self.utility(R, Rd, x, phi)), tau)[0]

        R1 = self.body(R, tau)
        s1 = self.next_slips(R, tau, phi)
        thr = self.thresholds()
        x1 = [self.excess(s1[i], thr[i]) for i in range(2)]
        c_in = np.array(
            [
                st.error_scale_v * (Rd[0] - R1[0]),
                st.error_scale_omega * (Rd[1] - R1[1]),
                st.command_scale_v * Rd[0],
                st.command_scale_omega * Rd[1],
                st.slip_input_scale * x1[0],
                st.slip_input_scale * x1[1],
            ]
        )
        lam_next = mlp6(self.wc, c_in, 0.0)
        r_in = self.inputs(R, Rd, phi)
        lam = mlp6(self.wv, r_in, 0.0)
        target = dU_dR + dU_dtau @ dtau_dR
        target = target + st.gamma * (lam_next @ dR1_dR + lam_next @ dR1_dtau @ dtau_dR)
        dJ_du = dU_dtau + st.gamma * (lam_next @ dR1_dtau)

        du_dwa = cs_jacobian(lambda w: mlp6(w, r_in, gain), self.wa)
        grad_a = dJ_du @ du_dwa
        dlam_dwv = cs_jacobian(lambda w: mlp6(w, r_in, 0.0), self.wv)
        grad_v = (lam - target) @ dlam_dwv
        alpha, eta = st.alpha, st.eta
        if st.normalized:
            alpha /= 1.0 + grad_a @ grad_a
            eta /= 1.0 + grad_v @ grad_v
        self.wa = self.wa - alpha * grad_a
        self.wv = self.wv - eta * grad_v
        self.k += 1
        if self.k % st.copy_period == 0:
            self.wc = self.wv.copy()
        self.tau_prev = tau.copy()
        return tau
