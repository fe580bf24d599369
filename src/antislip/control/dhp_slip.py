"""The slip-aware deploy critic: it reads the wheel encoders, models the wheels, penalises slip.

Beyond the paper, and beyond the encoder-blind deploy kernel
([`antislip.control.dhp_deploy.deploy_step`][], unchanged: the deploy preset, the suite's
``dhp-deploy``); this one is ``deploy-slip``, the suite's ``dhp-deploy-slip``. The same
three 4-3-2 networks (eqs. 24-33) and DHP updates (eqs. 34-37), with three additions
(docs/adaptive-critic.md, "The slip-aware critic"):

* **It reads the wheels.** The measured state is R = (v, omega) with the two wheel spin
  speeds phi_dot_l, phi_dot_r (encoders). Each driven wheel's slip ``s_i`` comes from its
  encoder and the body's speed there, ``v_c = v -/+ b omega`` (eq. (9)), by
  [`estimated_slip`][antislip.control.traction.estimated_slip]. The networks read
  ``(k_e (v_d - v), k_e' (omega_d - omega), k_s x_l, k_s x_r)``, with ``x_i = sign(s_i)
  max(0, |s_i| - s*_i)`` the slip beyond the wheel's threshold ``s*_i`` (the commands of the
  blind kernel's inputs give way to the wheels).
* **Its model has the wheels.** Per wheel, the force the ground transmits is identified on
  line from the wheel equation ``J phi_dot' = tau - r F`` (encoders and the torque the
  motor delivered, low-pass filtered:
  [`force_estimate`][antislip.control.mtte.force_estimate]), and with it the transmission
  ``beta_i = r F_i / tau_i`` in [beta_min, 1] while the wheel slips past its threshold
  ``s*_i`` (below it, or below a torque of ``tau_min``, the tyre carries the torque:
  ``beta_i = 1``). The
  sampled-data model of Section 3.1 then reads

      v(t+1)     = v + beta_l a_l tau_l + beta_r a_r tau_r + a_c omega^2 + a_0
      omega(t+1) = omega + beta_l c_l tau_l + beta_r c_r tau_r + c_c omega v + c_0
      phi_i(t+1) = phi_i + beta_i (v_c,i(t+1) - v_c,i) / r + (T / J) (1 - beta_i) tau_i

  (theta the nominal no-slip parameters of [`antislip.control.vehicle_model`][]): the part
  of a torque the ground does not take spins the wheel, the rest moves the body and the
  wheel rolls with the body by that share. ``beta`` is a measured parameter of the
  instant, like theta: the derivatives below hold it fixed.
* **Its utility knows slip.** ``U(t) = sigma_v (v - v_d)^2 + sigma_w (omega - omega_d)^2
  + w_s sum_i max(0, |q_i(t+1)| - s*_i)^2`` on the slip the model predicts for the torques
  of this instant, so that dU/du is not zero; ``q = (r phi_dot - v_c) / max(|v_c|, v_g)``
  is the slip speed over the body's speed ([`slip_speed_ratio`][]: the slip ratio while
  braking, ``s / (1 - s)`` while driving), which unlike the slip ratio keeps its slope as a
  wheel spins up. The threshold ``s*_i = max(s_opt_i,
  s_floor)``: ``s_opt_i`` is the optimal slip estimated on line by interpolating between
  published Burckhardt curves at the identified friction ``F_i / N``
  ([`interpolated_optimal_slip`][antislip.control.slip_regulator.interpolated_optimal_slip],
  the slip regulator's own estimator, updated while the wheel drives with a slip above
  ``slip_min``); it is never told the surface.

The critic's costate stays lambda = dJ/d(v, omega): the wheel speeds are fast states whose
effect on J within a sample is the utility's slip term (a reduced-order DHP). Every
derivative eqs. (34)-(35) take is exact for the model above, with the action network's
inputs differentiated through the slip (``tests/dhp_slip_oracle.py`` checks them by the
complex step). No baseline, no RLS, no torque penalty (``DHPSettings`` refuses them here).

Packed config: the deploy kernel's ``N_DEPLOY_CONFIG`` entries, then the ``Q_*`` entries,
then the slip regulator's packed parameters (the reference curves). State: the deploy
kernel's ``N_DEPLOY_STATE`` entries, then per wheel (left, right) the ``W_*`` entries, then
a started flag.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from antislip.control.dhp import (
    C_ALPHA,
    C_ETA,
    C_GAMMA,
    C_PERIOD,
    C_SIGMA_V,
    C_SIGMA_W,
    C_TAU_MAX,
    D_E,
    D_LAM1,
    D_LAM2,
    D_U,
    N_DIAG,
    S_GRAD,
    S_HA,
    S_HC,
    S_HV,
    S_K,
    S_PREV,
    S_THETA,
    S_WA,
    S_WC,
    S_WV,
)
from antislip.control.dhp_deploy import (
    N_DEPLOY_CONFIG,
    N_DEPLOY_STATE,
    P_KC_V,
    P_KC_W,
    P_KE_V,
    P_KE_W,
    P_NORMALIZED,
    P_W_BOUND,
    S_FROZEN,
    S_FROZEN_AT,
    S_RES,
)
from antislip.control.mtte import delivered_torque, force_estimate
from antislip.control.networks import (
    N_HIDDEN,
    N_IN,
    N_WEIGHTS,
    OFF_B1,
    OFF_W1,
    OFF_W2,
    output_layer,
    weight_gradient,
)
from antislip.control.slip_regulator import SR_REF0, interpolated_optimal_slip
from antislip.control.vehicle_model import N_THETA

# Packed config beyond the deploy kernel's.
(
    Q_ON, Q_KS, Q_WS, Q_FLOOR, Q_WHEEL_MODEL, Q_J, Q_R, Q_B, Q_LOAD, Q_V_GUARD, Q_TAU_F,
    Q_SLIP_MIN, Q_STALL, Q_FREE, Q_BETA_MIN, Q_TAU_MIN, Q_T,
) = range(N_DEPLOY_CONFIG, N_DEPLOY_CONFIG + 17)  # fmt: skip
Q_REG = N_DEPLOY_CONFIG + 17
#: Reference curves packed (the slip regulator's layout): four.
N_REFERENCE = 4
N_SLIP_CONFIG = Q_REG + SR_REF0 + 4 * N_REFERENCE
# State beyond the deploy kernel's: per wheel these entries, then a started flag.
W_F, W_PHI, W_SOPT, W_BETA, W_SLIP = range(5)
N_PER_WHEEL = 5
T_LEFT = N_DEPLOY_STATE
T_RIGHT = T_LEFT + N_PER_WHEEL
T_STARTED = T_RIGHT + N_PER_WHEEL
#: The two slip inputs' hidden-layer weights of each network (3 x 2, row-major), beyond
#: the 4-input networks' ``N_WEIGHTS``: action, verification, critic.
N_EXTRA = N_HIDDEN * 2
T_XA = T_STARTED + 1
T_XV = T_XA + N_EXTRA
T_XC = T_XV + N_EXTRA
N_SLIP_STATE = T_XC + N_EXTRA


@njit(cache=True)
def wheel_slip(phi: float, vc: float, r: float, vg: float) -> tuple[float, float, float]:
    """(s, ds/dphi, ds/dv_c) of ``(r phi - v_c) / max(|r phi|, |v_c|, vg)`` [-, s/rad, s/m].

    The slip of [`antislip.control.traction.estimated_slip`][] with its partial derivatives
    on the branch of the max that holds (one-sided at a tie).
    """
    ws = r * phi
    a = abs(ws)
    c = abs(vc)
    num = ws - vc
    if a >= c and a >= vg:
        den = a
        dd_dphi = r if ws >= 0.0 else -r
        dd_dvc = 0.0
    elif c >= vg:
        den = c
        dd_dphi = 0.0
        dd_dvc = 1.0 if vc >= 0.0 else -1.0
    else:
        den = vg
        dd_dphi = 0.0
        dd_dvc = 0.0
    s = num / den
    return s, (r * den - num * dd_dphi) / (den * den), (-den - num * dd_dvc) / (den * den)


@njit(cache=True)
def slip_speed_ratio(phi: float, vc: float, r: float, vg: float) -> tuple[float, float, float]:
    """(q, dq/dphi, dq/dv_c) of ``q = (r phi - v_c) / max(|v_c|, vg)`` [-, s/rad, s/m].

    The slip speed over the body's speed at the wheel: the slip ratio while braking, and
    ``s / (1 - s)`` while driving, so unlike the slip ratio it does not saturate at 1 as a
    wheel spins up (a penalty on it keeps its gradient on a spinning wheel).
    """
    c = abs(vc)
    num = r * phi - vc
    if c >= vg:
        den = c
        dd_dvc = 1.0 if vc >= 0.0 else -1.0
    else:
        den = vg
        dd_dvc = 0.0
    return num / den, r / den, (-den - num * dd_dvc) / (den * den)


@njit(cache=True)
def excess(s: float, thr: float) -> tuple[float, float]:
    """``sign(s) max(0, |s| - thr)`` and its derivative in s (1 beyond the threshold, else 0)."""
    if s > thr:
        return s - thr, 1.0
    if s < -thr:
        return s + thr, 1.0
    return 0.0, 0.0


@njit(cache=True)
def forward6(
    w: np.ndarray, x: np.ndarray, r: np.ndarray, gain: float, hidden: np.ndarray
) -> tuple[float, float, float, float]:
    """The 6-3-2 network at inputs ``r`` (6): ``w`` the 4-input network's weights
    ([`antislip.control.networks`][] layout) and ``x`` (3 x 2, row-major) the hidden weights
    of inputs 5 and 6. As [`antislip.control.networks.forward`][]."""
    for j in range(N_HIDDEN):
        o = OFF_W1 + j * N_IN
        net = w[o] * r[0] + w[o + 1] * r[1] + w[o + 2] * r[2] + w[o + 3] * r[3] + w[OFF_B1 + j]
        net += x[2 * j] * r[4] + x[2 * j + 1] * r[5]
        hidden[j] = np.tanh(net)
    return output_layer(w, gain, hidden)


@njit(cache=True)
def jacobian6(
    w: np.ndarray, x: np.ndarray, hidden: np.ndarray, g1: float, g2: float, k: int
) -> tuple[float, float]:
    """(dy1/dr_k, dy2/dr_k) of [`forward6`][] at its last point, k in 0..5."""
    d1 = 0.0
    d2 = 0.0
    for j in range(N_HIDDEN):
        wk = w[OFF_W1 + j * N_IN + k] if k < N_IN else x[2 * j + k - N_IN]
        sj = (1.0 - hidden[j] * hidden[j]) * wk
        d1 += w[OFF_W2 + j] * sj
        d2 += w[OFF_W2 + N_HIDDEN + j] * sj
    return g1 * d1, g2 * d2


@njit(cache=True)
def gradient6(
    w: np.ndarray, r: np.ndarray, hidden: np.ndarray, e1: float, e2: float, out: np.ndarray,
    out_x: np.ndarray,
) -> None:  # fmt: skip
    """Backpropagation of [`forward6`][]: ``out`` (the 4-input network's weights) and
    ``out_x`` (the slip inputs' weights) get ``sum_i e_i dy_i/dw`` (e_i with the output
    slopes, as [`antislip.control.networks.weight_gradient`][])."""
    weight_gradient(w, r[0], r[1], r[2], r[3], hidden, e1, e2, out)
    for j in range(N_HIDDEN):
        back = (e1 * w[OFF_W2 + j] + e2 * w[OFF_W2 + N_HIDDEN + j]) * (1.0 - hidden[j] * hidden[j])
        out_x[2 * j] = back * r[4]
        out_x[2 * j + 1] = back * r[5]


@njit(cache=True)
def _step_all(
    w: np.ndarray, x: np.ndarray, grad: np.ndarray, grad_x: np.ndarray, rate: float,
    normalized: bool,
) -> None:  # fmt: skip
    """A weight step on both parts of a network (normalised by the whole gradient)."""
    if normalized:
        g2 = 0.0
        for i in range(N_WEIGHTS):
            g2 += grad[i] * grad[i]
        for i in range(N_EXTRA):
            g2 += grad_x[i] * grad_x[i]
        rate = rate / (1.0 + g2)
    for i in range(N_WEIGHTS):
        w[i] -= rate * grad[i]
    for i in range(N_EXTRA):
        x[i] -= rate * grad_x[i]


@njit(cache=True)
def _within(st: np.ndarray, lo: int, hi: int, bound: float) -> bool:
    """Whether every entry of ``st[lo:hi]`` is within ``bound`` in magnitude (NaN is not)."""
    for i in range(lo, hi):
        if not abs(st[i]) <= bound:
            return False
    return True


@njit(cache=True)
def observe_wheels(st: np.ndarray, cfg: np.ndarray, v: float, omega: float, wl: float,
                   wr: float) -> None:  # fmt: skip
    """Update each wheel's force estimate, transmission, optimal-slip estimate and slip.

    From the encoder readings ``wl``, ``wr`` [rad/s], the measured v, omega and the torques
    commanded at the last instant (as the motor delivered them,
    [`antislip.control.mtte.delivered_torque`][]).
    """
    r = cfg[Q_R]
    started = st[T_STARTED] != 0.0
    reg = cfg[Q_REG:]
    for i in range(2):
        o = T_LEFT + i * N_PER_WHEEL
        phi = wl if i == 0 else wr
        sg = -1.0 if i == 0 else 1.0
        s, _, _ = wheel_slip(phi, v + sg * cfg[Q_B] * omega, r, cfg[Q_V_GUARD])
        if started:
            phi0 = st[o + W_PHI]
            td = delivered_torque(st[S_PREV + 2 + i], phi0, cfg[Q_STALL], cfg[Q_FREE])
            f = force_estimate(st[o + W_F], td, phi0, phi, cfg[Q_J], r, cfg[Q_TAU_F], cfg[Q_T])
            st[o + W_F] = f
            drive = 1.0 if td >= 0.0 else -1.0
            if s * drive > cfg[Q_SLIP_MIN]:
                st[o + W_SOPT] = interpolated_optimal_slip(abs(s), abs(f) / cfg[Q_LOAD], reg)
            beta = 1.0  # a wheel within its slip threshold transmits its torque
            if abs(td) > cfg[Q_TAU_MIN] and abs(s) > max(st[o + W_SOPT], cfg[Q_FLOOR]):
                beta = min(max(r * f / td, cfg[Q_BETA_MIN]), 1.0)
            st[o + W_BETA] = beta
        st[o + W_PHI] = phi
        st[o + W_SLIP] = s
    st[T_STARTED] = 1.0


@njit(cache=True)
def slip_step(
    st: np.ndarray,
    cfg: np.ndarray,
    v: float,
    omega: float,
    v_d: float,
    omega_d: float,
    wl: float,
    wr: float,
    learn: bool,
    diag: np.ndarray,
) -> tuple[float, float]:
    """One sampling instant of the slip-aware critic; returns (tau_l, tau_r) [N m].

    The order of [`antislip.control.dhp_deploy.deploy_step`][]: the wheels observed (force,
    transmission, optimal slip), the action network's u(t) from the error and slip inputs,
    then with ``learn`` the model's prediction of R(t+1) and of the slips there, the critic
    there, the target of eq. (35) (with the slip term of the utility and the action
    network's dependence on R through the slips), the action update of eq. (34) and the
    verification update of eq. (37). ``wl``, ``wr``: the encoder readings [rad/s].
    """
    wa = st[S_WA : S_WA + N_WEIGHTS]
    wv = st[S_WV : S_WV + N_WEIGHTS]
    wc = st[S_WC : S_WC + N_WEIGHTS]
    theta = st[S_THETA : S_THETA + 2 * N_THETA].reshape((2, N_THETA))
    ha = st[S_HA : S_HA + N_HIDDEN]
    hc = st[S_HC : S_HC + N_HIDDEN]
    hv = st[S_HV : S_HV + N_HIDDEN]
    grad = st[S_GRAD : S_GRAD + N_WEIGHTS]
    xa = st[T_XA : T_XA + N_EXTRA]
    xv = st[T_XV : T_XV + N_EXTRA]
    xc = st[T_XC : T_XC + N_EXTRA]
    frozen = st[S_FROZEN] != 0.0
    learning = learn and not frozen

    observe_wheels(st, cfg, v, omega, wl, wr)
    r, b, vg, ks, ws = cfg[Q_R], cfg[Q_B], cfg[Q_V_GUARD], cfg[Q_KS], cfg[Q_WS]
    kev, kew = cfg[P_KE_V], cfg[P_KE_W]
    thr_l = max(st[T_LEFT + W_SOPT], cfg[Q_FLOOR])
    thr_r = max(st[T_RIGHT + W_SOPT], cfg[Q_FLOOR])
    sl, _, dsl_dvc = wheel_slip(wl, v - b * omega, r, vg)
    sr, _, dsr_dvc = wheel_slip(wr, v + b * omega, r, vg)
    xl, gxl = excess(sl, thr_l)
    xr, gxr = excess(sr, thr_r)
    kcv, kcw = cfg[P_KC_V], cfg[P_KC_W]
    rin = np.array(
        [kev * (v_d - v), kew * (omega_d - omega), kcv * v_d, kcw * omega_d, ks * xl, ks * xr]
    )
    tau_l, tau_r, ga1, ga2 = forward6(wa, xa, rin, cfg[C_TAU_MAX], ha)

    sv = cfg[C_SIGMA_V]
    sw = cfg[C_SIGMA_W]
    if learning:
        gamma = cfg[C_GAMMA]
        bl = st[T_LEFT + W_BETA] if cfg[Q_WHEEL_MODEL] != 0.0 else 1.0
        br = st[T_RIGHT + W_BETA] if cfg[Q_WHEEL_MODEL] != 0.0 else 1.0
        # the body: the nominal model with each torque's gain scaled by its transmission
        ju00, ju01 = bl * theta[0, 0], br * theta[0, 1]
        ju10, ju11 = bl * theta[1, 0], br * theta[1, 1]
        v1 = v + ju00 * tau_l + ju01 * tau_r + theta[0, 2] * omega * omega + theta[0, 3]
        w1 = omega + ju10 * tau_l + ju11 * tau_r + theta[1, 2] * omega * v + theta[1, 3]
        jx00, jx01 = 1.0, 2.0 * theta[0, 2] * omega
        jx10, jx11 = theta[1, 2] * omega, 1.0 + theta[1, 2] * v
        # the wheels at t+1, their slips and the utility's slip term with its gradients
        du_v = du_w = du_tl = du_tr = 0.0
        us = 0.0
        cx2 = cx3 = 0.0
        spin = cfg[Q_T] / cfg[Q_J]
        for i in range(2):
            sg = -1.0 if i == 0 else 1.0
            phi = wl if i == 0 else wr
            beta = bl if i == 0 else br
            tau = tau_l if i == 0 else tau_r
            thr = thr_l if i == 0 else thr_r
            vc1 = v1 + sg * b * w1
            phi1 = phi + beta * (vc1 - (v + sg * b * omega)) / r + spin * (1.0 - beta) * tau
            s1, _, _ = wheel_slip(phi1, vc1, r, vg)
            x1, _ = excess(s1, thr)
            if i == 0:
                cx2 = ks * x1
            else:
                cx3 = ks * x1
            q1, ds_dphi, ds_dvc = slip_speed_ratio(phi1, vc1, r, vg)
            y1, gy1 = excess(q1, thr)
            us += ws * y1 * y1
            if gy1 != 0.0:
                dvc_v, dvc_w = jx00 + sg * b * jx10, jx01 + sg * b * jx11
                dvc_tl, dvc_tr = ju00 + sg * b * ju10, ju01 + sg * b * ju11
                dphi_tl = beta * dvc_tl / r + (spin * (1.0 - beta) if i == 0 else 0.0)
                dphi_tr = beta * dvc_tr / r + (spin * (1.0 - beta) if i == 1 else 0.0)
                g = 2.0 * ws * y1
                du_v += g * (ds_dphi * beta * (dvc_v - 1.0) / r + ds_dvc * dvc_v)
                du_w += g * (ds_dphi * beta * (dvc_w - sg * b) / r + ds_dvc * dvc_w)
                du_tl += g * (ds_dphi * dphi_tl + ds_dvc * dvc_tl)
                du_tr += g * (ds_dphi * dphi_tr + ds_dvc * dvc_tr)
        cin = np.array([kev * (v_d - v1), kew * (omega_d - w1), kcv * v_d, kcw * omega_d, cx2, cx3])
        lc1, lc2, _, _ = forward6(wc, xc, cin, 0.0, hc)
        lv1, lv2, _, _ = forward6(wv, xv, rin, 0.0, hv)
        # du/dR of the action network, through the error and the slip inputs
        a0l, a0r = jacobian6(wa, xa, ha, ga1, ga2, 0)
        a1l, a1r = jacobian6(wa, xa, ha, ga1, ga2, 1)
        a2l, a2r = jacobian6(wa, xa, ha, ga1, ga2, 4)
        a3l, a3r = jacobian6(wa, xa, ha, ga1, ga2, 5)
        dr2_v, dr3_v = ks * gxl * dsl_dvc, ks * gxr * dsr_dvc
        dr2_w, dr3_w = -b * dr2_v, b * dr3_v
        tl_dv = -kev * a0l + dr2_v * a2l + dr3_v * a3l
        tr_dv = -kev * a0r + dr2_v * a2r + dr3_v * a3r
        tl_dw = -kew * a1l + dr2_w * a2l + dr3_w * a3l
        tr_dw = -kew * a1r + dr2_w * a2r + dr3_w * a3r
        dj_dtl = lc1 * ju00 + lc2 * ju10
        dj_dtr = lc1 * ju01 + lc2 * ju11
        # eq. (35) with the slip term of U(t): its own R-dependence and through u(R)
        tgt1 = 2.0 * sv * (v - v_d) + du_v + du_tl * tl_dv + du_tr * tr_dv
        tgt1 += gamma * (lc1 * jx00 + lc2 * jx10 + dj_dtl * tl_dv + dj_dtr * tr_dv)
        tgt2 = 2.0 * sw * (omega - omega_d) + du_w + du_tl * tl_dw + du_tr * tr_dw
        tgt2 += gamma * (lc1 * jx01 + lc2 * jx11 + dj_dtl * tl_dw + dj_dtr * tr_dw)
        # eq. (34): dJ/du = dU/du + gamma lambda(t+1) dR(t+1)/du
        el = (du_tl + gamma * dj_dtl) * ga1
        er = (du_tr + gamma * dj_dtr) * ga2
        normalized = cfg[P_NORMALIZED] != 0.0
        grad_x = np.empty(N_EXTRA)
        gradient6(wa, rin, ha, el, er, grad, grad_x)
        _step_all(wa, xa, grad, grad_x, cfg[C_ALPHA], normalized)
        e1 = lv1 - tgt1
        e2 = lv2 - tgt2
        gradient6(wv, rin, hv, e1, e2, grad, grad_x)
        _step_all(wv, xv, grad, grad_x, cfg[C_ETA], normalized)
        k = st[S_K] + 1.0
        st[S_K] = k
        if k % cfg[C_PERIOD] == 0.0:
            wc[:] = wv
            xc[:] = xv
        bound = cfg[P_W_BOUND]
        if bound > 0.0:
            if not _within(st, S_WA, S_WV + N_WEIGHTS, bound) or not _within(
                st, T_XA, T_XV + N_EXTRA, bound
            ):
                st[S_FROZEN] = 1.0
                st[S_FROZEN_AT] = k
        if diag.shape[0] >= N_DIAG:
            diag[D_E] = e1 * e1 + e2 * e2
            diag[D_LAM1] = lv1
            diag[D_LAM2] = lv2
    elif diag.shape[0] >= N_DIAG:
        diag[D_E] = 0.0
        diag[D_LAM1] = 0.0
        diag[D_LAM2] = 0.0
    if diag.shape[0] >= N_DIAG:  # U(t) with the slip term on the measured wheels
        ev = v - v_d
        ew = omega - omega_d
        yl, _ = excess(slip_speed_ratio(wl, v - b * omega, r, vg)[0], thr_l)
        yr, _ = excess(slip_speed_ratio(wr, v + b * omega, r, vg)[0], thr_r)
        diag[D_U] = sv * ev * ev + sw * ew * ew + ws * (yl * yl + yr * yr)

    st[S_PREV] = v
    st[S_PREV + 1] = omega
    st[S_PREV + 2] = tau_l
    st[S_PREV + 3] = tau_r
    st[S_PREV + 4] = 1.0
    st[S_RES] = tau_l
    st[S_RES + 1] = tau_r
    return tau_l, tau_r


@njit(cache=True)
def is_slip_config(cfg: np.ndarray) -> bool:
    """Whether ``cfg`` is the slip-aware kernel's (longer than the deploy kernel's, flagged)."""
    return cfg.shape[0] > Q_ON and cfg[Q_ON] != 0.0
