"""A slow, obvious reference of the deploy adaptive critic, used by the tests as an oracle.

Written from the documented design (``antislip.control.dhp_deploy``'s docstring and
``docs/adaptive-critic.md``), not from the kernel: the DHP parts (eqs. 34-37 with the
residual, the error coordinates, the torque penalty, the normalised step) are formed term by
term, every partial derivative of the networks and the model by the complex step of
``dhp_oracle``. The baseline is a given function: the package's PI or traction control,
called on a copy of its state, and its derivative with respect to (v, omega) taken by central
differences (it is piecewise linear in them, so they are exact to rounding where it does not
saturate). The torques are held within the baseline's limits, and a wheel held at its limit
passes no derivative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from antislip.control.baselines import pi_velocity_control
from antislip.control.dhp_controller import DHPSettings
from antislip.control.traction import (
    TC_STATE_LIM_L,
    TC_STATE_LIM_R,
    TC_STATE_TAU_L,
    TC_STATE_TAU_R,
    traction_velocity_control,
)
from antislip.model.params import VehicleParams
from dhp_oracle import cs_jacobian, mlp, model, nominal_theta, rls

FD_STEP = 1e-6


@dataclass
class OracleDeploy:
    """The deploy critic, slowly, from given weights, model and baseline (state, params)."""

    wa: np.ndarray
    wv: np.ndarray
    wc: np.ndarray
    theta: np.ndarray
    settings: DHPSettings
    base_state: np.ndarray
    base_params: np.ndarray
    cov: np.ndarray | None = None
    k: int = 0
    prev: tuple[np.ndarray, np.ndarray] | None = None

    def inputs(self, R: np.ndarray, Rd: np.ndarray) -> np.ndarray:
        st = self.settings
        if st.inputs == "raw":
            return np.concatenate([R, Rd])
        ke = np.array([st.error_scale_v, st.error_scale_omega])
        kc = np.array([st.command_scale_v, st.command_scale_omega])
        return np.concatenate([ke * (Rd - R), kc * Rd])

    def base(self, R: np.ndarray, Rd: np.ndarray, wl: float, wr: float, state: np.ndarray):
        """(baseline torques, limits) at R on ``state`` (changed in place)."""
        kind = self.settings.base
        if kind == "none":
            return np.zeros(2), np.array([np.inf, np.inf])
        if kind == "pi":
            out = pi_velocity_control(R[0], R[1], Rd[0], Rd[1], state, self.base_params)
            lim = self.base_params[6]
            return np.array(out), np.array([lim, lim])
        out = traction_velocity_control(R[0], R[1], Rd[0], Rd[1], wl, wr, state, self.base_params)
        return np.array(out), np.array([state[TC_STATE_LIM_L], state[TC_STATE_LIM_R]])

    def step(self, v: float, omega: float, v_d: float, omega_d: float, wl: float, wr: float):
        st = self.settings
        R = np.array([v, omega])
        Rd = np.array([v_d, omega_d])
        gain = st.torque_limit
        if st.model == "rls" and self.prev is not None:
            assert self.cov is not None
            rls(self.theta, self.cov, self.prev[0], self.prev[1], R, st.forgetting, st.cov_max)
            if st.gain_floor > 0.0:  # each input gain within [floor, ceiling] x nominal
                g0 = nominal_theta(VehicleParams(), 0.01)[:, :2]
                lo = np.minimum(st.gain_floor * g0, st.gain_ceiling * g0)
                hi = np.maximum(st.gain_floor * g0, st.gain_ceiling * g0)
                self.theta[:, :2] = np.clip(self.theta[:, :2], lo, hi)
        trial = self.base_state.copy()
        b, lim = self.base(R, Rd, wl, wr, self.base_state)
        u = mlp(self.wa, self.inputs(R, Rd), gain)
        tau = np.clip(b + u, -lim, lim)
        free = (np.abs(b + u) <= lim).astype(float)
        if st.base == "traction":
            self.base_state[TC_STATE_TAU_L] = tau[0]
            self.base_state[TC_STATE_TAU_R] = tau[1]

        # derivatives: the model, the residual (through the inputs) and the baseline
        dR1_dR = cs_jacobian(lambda x: model(self.theta, x, tau), R)
        dR1_dtau = cs_jacobian(lambda x: model(self.theta, R, x), tau)
        du_dR = cs_jacobian(lambda x: mlp(self.wa, self.inputs(x, Rd), gain), R)  # [j, s]
        db_dR = np.zeros((2, 2))
        if st.base != "none":
            for s in range(2):
                h = np.zeros(2)
                h[s] = FD_STEP
                hi, _ = self.base(R + h, Rd, wl, wr, trial.copy())
                lo, _ = self.base(R - h, Rd, wl, wr, trial.copy())
                db_dR[:, s] = (hi - lo) / (2 * FD_STEP)
        dtau_dR = free[:, None] * (du_dR + db_dR)

        R1 = model(self.theta, R, tau)
        lam_next = mlp(self.wc, self.inputs(R1, Rd), 0.0)
        lam = mlp(self.wv, self.inputs(R, Rd), 0.0)
        sigma = np.array([st.sigma_v, st.sigma_omega])
        rho = st.torque_penalty
        dU_dR = 2.0 * sigma * (R - Rd) + 2.0 * rho * (u @ du_dR)
        target = dU_dR + st.gamma * (lam_next @ dR1_dR + lam_next @ dR1_dtau @ dtau_dR)
        dJ_du = 2.0 * rho * u + st.gamma * (lam_next @ dR1_dtau) * free

        du_dwa = cs_jacobian(lambda w: mlp(w, self.inputs(R, Rd), gain), self.wa)
        grad_a = dJ_du @ du_dwa
        dlam_dwv = cs_jacobian(lambda w: mlp(w, self.inputs(R, Rd), 0.0), self.wv)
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
        self.prev = (R, tau)
        return tau
