"""The C99 text of the exported ``deploy`` step: the baselines and the deploy kernel.

The part of the template of [`antislip.control.export_c_source`][] that ports
[`antislip.control.dhp_deploy.deploy_step`][] and the PI and traction-control baselines it
adds its residual to ([`antislip.control.baselines.pi_limited`][],
[`antislip.control.traction.traction_velocity_control`][]), operation for operation.
"""

from __future__ import annotations

DEPLOY_KERNEL = """\
/* -- the baselines: antislip.control.baselines and antislip.control.traction -- */
static double integrate_within_limit(double i_now, double incr, double prop, double tmax)
{
    double i_new = i_now + incr, hi = tmax - prop, lo = -tmax - prop;
    if (incr > 0.0 && i_new > hi)
        return MAXF(i_now, hi);
    if (incr < 0.0 && i_new < lo)
        return MINF(i_now, lo);
    return i_new;
}

static void pi_limited(double v, double omega, double v_d, double omega_d, double *state,
                       const double *prm, double lim_l, double lim_r, double *out)
{
    double tmax = prm[PI_TAU_MAX], ev = v_d - v, ew = omega_d - omega;
    double pv = prm[PI_KP_V] * (prm[PI_BETA_V] * v_d - v);
    double pw = prm[PI_KP_W] * (prm[PI_BETA_W] * omega_d - omega);
    double us = pv + state[PI_STATE_IV], ud = pw + state[PI_STATE_IW];
    double tl = us - ud, tr = us + ud, peak = MAXF(fabs(tl), fabs(tr)), scale = 1.0;
    int hold_v, hold_w, cut_l, cut_r;
    if (peak > tmax) {
        scale = tmax / peak;
        tl = tl * scale;
        tr = tr * scale;
    }
    hold_v = scale < 1.0 && ev * us > 0.0;
    hold_w = scale < 1.0 && ew * ud > 0.0;
    cut_l = fabs(tl) > lim_l;
    cut_r = fabs(tr) > lim_r;
    hold_v = hold_v || (cut_l && ev * tl > 0.0 && cut_r && ev * tr > 0.0);
    hold_w = hold_w || (cut_l && -ew * tl > 0.0 && cut_r && ew * tr > 0.0);
    if (cut_l)
        tl = tl > 0.0 ? lim_l : -lim_l;
    if (cut_r)
        tr = tr > 0.0 ? lim_r : -lim_r;
    if (!hold_v)
        state[PI_STATE_IV] = integrate_within_limit(state[PI_STATE_IV],
                                                    prm[PI_KI_V] * prm[PI_T] * ev, pv, tmax);
    if (!hold_w)
        state[PI_STATE_IW] = integrate_within_limit(state[PI_STATE_IW],
                                                    prm[PI_KI_W] * prm[PI_T] * ew, pw, tmax);
    state[PI_STATE_SCALE] = scale;
    out[0] = tl;
    out[1] = tr;
}

static double estimated_slip(double phi_dot, double v_c, double r, double v_guard)
{
    double ws = r * phi_dot, inner = MAXF(fabs(v_c), v_guard), den = MAXF(fabs(ws), inner);
    return (ws - v_c) / den;
}

static double limit_update(double lim, double tau_prev, double slip, double thr, double fall,
                           double rise, double tmax)
{
    if (fabs(slip) > thr) {
        double cut = MINF(lim, fabs(tau_prev)) - fall;
        return MAXF(0.0, cut);
    }
    return MINF(tmax, lim + rise);
}

static void traction_control(double v, double omega, double v_d, double omega_d, double wl,
                             double wr, double *state, const double *prm, double *out)
{
    double tmax = prm[PI_TAU_MAX], T = prm[PI_T];
    double r = prm[TC_R], b = prm[TC_B], vg = prm[TC_V_GUARD], thr = prm[TC_THRESHOLD];
    double fall = prm[TC_CUT_RATE] * T, rise = prm[TC_RESTORE_RATE] * T;
    double sl = estimated_slip(wl, v - b * omega, r, vg);
    double sr = estimated_slip(wr, v + b * omega, r, vg);
    double lim_l = limit_update(state[TC_STATE_LIM_L], state[TC_STATE_TAU_L], sl, thr, fall,
                                rise, tmax);
    double lim_r = limit_update(state[TC_STATE_LIM_R], state[TC_STATE_TAU_R], sr, thr, fall,
                                rise, tmax);
    pi_limited(v, omega, v_d, omega_d, state, prm, lim_l, lim_r, out);
    state[TC_STATE_LIM_L] = lim_l;
    state[TC_STATE_LIM_R] = lim_r;
    state[TC_STATE_TAU_L] = out[0];
    state[TC_STATE_TAU_R] = out[1];
    state[TC_STATE_SLIP_L] = sl;
    state[TC_STATE_SLIP_R] = sr;
}

/* -- preset deploy: antislip.control.dhp_deploy.deploy_step -- */
static void network_inputs(const double *cfg, double v, double w, double vd, double wd,
                           double *r)
{
    if (cfg[P_INPUTS] == INPUTS_ERROR) {
        r[0] = cfg[P_KE_V] * (vd - v);
        r[1] = cfg[P_KE_W] * (wd - w);
        r[2] = cfg[P_KC_V] * vd;
        r[3] = cfg[P_KC_W] * wd;
    } else {
        r[0] = v;
        r[1] = w;
        r[2] = vd;
        r[3] = wd;
    }
}

static double clip(double x, double lim, double *free)
{
    *free = 0.0;
    if (x > lim)
        return lim;
    if (x < -lim)
        return -lim;
    *free = 1.0;
    return x;
}

static void step_weights(double *w, const double *grad, double rate, int normalized)
{
    int i;
    if (normalized) {
        double g2 = 0.0;
        for (i = 0; i < N_WEIGHTS; i++)
            g2 += grad[i] * grad[i];
        rate = rate / (1.0 + g2);
    }
    for (i = 0; i < N_WEIGHTS; i++)
        w[i] -= rate * grad[i];
}

static void project_gains(double *theta, const double *cfg)
{
    double lo = cfg[P_GAIN_LO], hi = cfg[P_GAIN_HI];
    int row, col;
    for (row = 0; row < 2; row++)
        for (col = 0; col < 2; col++) {
            double g0 = cfg[P_THETA0 + row * N_THETA + col];
            double a = MINF(lo * g0, hi * g0), b = MAXF(lo * g0, hi * g0);
            double x = MAXF(theta[row * N_THETA + col], a);
            theta[row * N_THETA + col] = MINF(x, b);
        }
}

static void kernel(double *st, const double *cfg, double v, double omega, double v_d,
                   double omega_d, double wl, double wr, int learn, double *tau)
{
    double *wa = st + S_WA, *wv = st + S_WV, *wc = st + S_WC, *theta = st + S_THETA;
    double *ha = st + S_HA, *hv = st + S_HV, *grad = st + S_GRAD;
    int frozen = st[S_FROZEN] != 0.0, learning = learn && !frozen;
    double bl = 0.0, br = 0.0, lim_l = INFINITY, lim_r = INFINITY, b[2], r[4], y[4];
    double ul, ur, ga1, ga2, tau_l, tau_r, free_l, free_r;
    if (learning && cfg[C_MODEL] == MODEL_RLS && st[S_PREV + 4] != 0.0) {
        rls_update(theta, st + S_COV, st[S_PREV], st[S_PREV + 1], st[S_PREV + 2],
                   st[S_PREV + 3], v, omega, cfg[C_FORGET], cfg[C_COV_MAX]);
        if (cfg[P_GAIN_LO] > 0.0)
            project_gains(theta, cfg);
    }
    if (cfg[P_BASE] == BASE_PI) {
        const double *bp = cfg + P_BASE_PARAMS;
        pi_limited(v, omega, v_d, omega_d, st + S_BASE, bp, bp[PI_TAU_MAX], bp[PI_TAU_MAX], b);
        bl = b[0];
        br = b[1];
        lim_l = bp[PI_TAU_MAX];
        lim_r = bp[PI_TAU_MAX];
    } else if (cfg[P_BASE] == BASE_TRACTION) {
        traction_control(v, omega, v_d, omega_d, wl, wr, st + S_BASE, cfg + P_BASE_PARAMS, b);
        bl = b[0];
        br = b[1];
        lim_l = st[S_BASE + TC_STATE_LIM_L];
        lim_r = st[S_BASE + TC_STATE_LIM_R];
    }
    network_inputs(cfg, v, omega, v_d, omega_d, r);
    forward(wa, r[0], r[1], r[2], r[3], cfg[C_TAU_MAX], ha, y);
    ul = y[0];
    ur = y[1];
    ga1 = y[2];
    ga2 = y[3];
    if (frozen && cfg[P_BASE] != BASE_NONE) { /* the baseline drives alone */
        ul = 0.0;
        ur = 0.0;
    }
    tau_l = clip(bl + ul, lim_l, &free_l);
    tau_r = clip(br + ur, lim_r, &free_r);
    if (cfg[P_BASE] == BASE_TRACTION) { /* the limiter cuts from the torque really applied */
        st[S_BASE + TC_STATE_TAU_L] = tau_l;
        st[S_BASE + TC_STATE_TAU_R] = tau_r;
    }
    if (learning) {
        double rho = cfg[P_RHO_U], sv = cfg[C_SIGMA_V], sw = cfg[C_SIGMA_W];
        double gamma = cfg[C_GAMMA], p[10], c[4], lc[4], lv[4], dv[2], dw[2];
        double dul_dv, dur_dv, dul_dw, dur_dw, dbl_dv = 0.0, dbr_dv = 0.0, dbl_dw = 0.0;
        double dbr_dw = 0.0, tl_dv, tr_dv, tl_dw, tr_dw, dj_dtl, dj_dtr, tgt1, tgt2, el, er;
        double e1, e2, k, bound;
        int normalized = cfg[P_NORMALIZED] != 0.0, i;
        predict(theta, v, omega, tau_l, tau_r, p);
        network_inputs(cfg, p[0], p[1], v_d, omega_d, c);
        forward(wc, c[0], c[1], c[2], c[3], 0.0, st + S_HC, lc);
        forward(wv, r[0], r[1], r[2], r[3], 0.0, hv, lv);
        input_jacobian(wa, ha, ga1, ga2, 0, dv);
        input_jacobian(wa, ha, ga1, ga2, 1, dw);
        dul_dv = dv[0];
        dur_dv = dv[1];
        dul_dw = dw[0];
        dur_dw = dw[1];
        if (cfg[P_INPUTS] == INPUTS_ERROR) {
            dul_dv = -cfg[P_KE_V] * dv[0];
            dur_dv = -cfg[P_KE_V] * dv[1];
            dul_dw = -cfg[P_KE_W] * dw[0];
            dur_dw = -cfg[P_KE_W] * dw[1];
        }
        if (cfg[P_BASE] != BASE_NONE) {
            double kv = cfg[P_BASE_PARAMS + PI_KP_V] * st[S_BASE + PI_STATE_SCALE];
            double kw = cfg[P_BASE_PARAMS + PI_KP_W] * st[S_BASE + PI_STATE_SCALE];
            dbl_dv = -kv;
            dbr_dv = -kv;
            dbl_dw = kw;
            dbr_dw = -kw;
        }
        tl_dv = free_l * (dul_dv + dbl_dv);
        tr_dv = free_r * (dur_dv + dbr_dv);
        tl_dw = free_l * (dul_dw + dbl_dw);
        tr_dw = free_r * (dur_dw + dbr_dw);
        dj_dtl = lc[0] * p[6] + lc[1] * p[8];
        dj_dtr = lc[0] * p[7] + lc[1] * p[9];
        tgt1 = 2.0 * sv * (v - v_d) + 2.0 * rho * (ul * dul_dv + ur * dur_dv);
        tgt1 += gamma * (lc[0] * p[2] + lc[1] * p[4] + dj_dtl * tl_dv + dj_dtr * tr_dv);
        tgt2 = 2.0 * sw * (omega - omega_d) + 2.0 * rho * (ul * dul_dw + ur * dur_dw);
        tgt2 += gamma * (lc[0] * p[3] + lc[1] * p[5] + dj_dtl * tl_dw + dj_dtr * tr_dw);
        el = (2.0 * rho * ul + gamma * dj_dtl * free_l) * ga1;
        er = (2.0 * rho * ur + gamma * dj_dtr * free_r) * ga2;
        weight_gradient(wa, r[0], r[1], r[2], r[3], ha, el, er, grad);
        step_weights(wa, grad, cfg[C_ALPHA], normalized);
        e1 = lv[0] - tgt1;
        e2 = lv[1] - tgt2;
        weight_gradient(wv, r[0], r[1], r[2], r[3], hv, e1, e2, grad);
        step_weights(wv, grad, cfg[C_ETA], normalized);
        k = st[S_K] + 1.0;
        st[S_K] = k;
        if (fmod(k, cfg[C_PERIOD]) == 0.0)
            for (i = 0; i < N_WEIGHTS; i++)
                wc[i] = wv[i];
        bound = cfg[P_W_BOUND];
        if (bound > 0.0)
            for (i = S_WA; i < S_WV + N_WEIGHTS; i++)
                if (!(fabs(st[i]) <= bound)) { /* also true for NaN */
                    st[S_FROZEN] = 1.0;
                    st[S_FROZEN_AT] = k;
                    break;
                }
    }
    st[S_PREV] = v;
    st[S_PREV + 1] = omega;
    st[S_PREV + 2] = tau_l;
    st[S_PREV + 3] = tau_r;
    st[S_PREV + 4] = 1.0;
    st[S_RES] = ul;
    st[S_RES + 1] = ur;
    tau[0] = tau_l;
    tau[1] = tau_r;
}
"""
