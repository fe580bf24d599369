"""The C99 text of an exported adaptive critic: the templates [`antislip.control.export_c`][] fills.

The kernel below is a line-by-line port of [`antislip.control.dhp.dhp_step`][] (preset
``paper``) and [`antislip.control.dhp_deploy.deploy_step`][] (preset ``deploy``), with the
networks of [`antislip.control.networks`][], the vehicle model of
[`antislip.control.vehicle_model`][] and the PI and traction-control baselines of
[`antislip.control.baselines`][] and [`antislip.control.traction`][]. Every floating-point
expression keeps the Python one's operands and order (``a * b + c`` stays
``(a * b) + c``), so that compiled without contraction into fused multiply-adds
(``-ffp-contract=off``) and with the same ``tanh`` it gives the same bits: a test holds
it to the compiled kernel over 10^5 closed-loop steps. ``MINF``/``MAXF`` are numba's (and
Python's) ``min``/``max`` of two floats: ``b`` only if strictly below (above) ``a``, so
neither C's ``fmin`` nor a NaN-propagating form.

Placeholders (``string.Template``): ``${guard}``, ``${prefix}``, ``${layout}`` (the state
and config offsets, from the Python modules), ``${n_state}``, ``${n_config}``,
``${preset}``, ``${deploy}``, ``${wheels}``, ``${config}``, ``${state0}``, ``${origin}``,
and ``${deploy_kernel}``, the deploy preset's part
([`antislip.control.export_c_deploy`][]).
"""

from __future__ import annotations

#: Compiler flags that keep the C step's bits those of the compiled kernel (no contraction
#: into fused multiply-adds, no fast-math reassociation).
C_FLAGS = ("-std=c99", "-O2", "-fno-fast-math", "-ffp-contract=off")

HEADER = """\
/* ${prefix}.h: the adaptive critic anti-slip velocity controller, exported by antislip.
 * ${origin}
 * C99, no heap, libm only. Calling convention: README.md next to this file. */
#ifndef ${guard}_H
#define ${guard}_H

#ifdef __cplusplus
extern "C" {
#endif

/* Entries of the controller's state (float64): weights, model, counters, scratch. */
#define ${guard}_N_STATE ${n_state}
/* 1 if the step reads the wheel encoders (deploy preset over traction control). */
#define ${guard}_MEASURES_WHEELS ${wheels}
#define ${guard}_PRESET "${preset}"

/* The whole controller: everything it learns and remembers between steps. */
typedef struct {
    double st[${guard}_N_STATE];
} ${prefix}_t;

/* Set c to the weights and model the file was exported with. */
void ${prefix}_init(${prefix}_t *c);

/* One sampling instant. v [m/s], omega [rad/s] measured; v_d, omega_d commanded;
 * wheel_l, wheel_r encoder spin speeds [rad/s] (read only if MEASURES_WHEELS).
 * learn != 0: the networks and the on-line model learn at this instant.
 * Writes the wheel torques tau[0] (left), tau[1] (right) [N m] and returns 0; returns -1
 * and touches neither c nor tau if an input it reads is not finite. */
int ${prefix}_step(${prefix}_t *c, double v, double omega, double v_d, double omega_d,
                   double wheel_l, double wheel_r, int learn, double tau[2]);

/* Learning steps taken so far (the state's step counter). */
double ${prefix}_steps(const ${prefix}_t *c);

/* Whether the divergence guard has stopped the learning (deploy preset; 0 otherwise). */
int ${prefix}_guard_tripped(const ${prefix}_t *c);

#ifdef __cplusplus
}
#endif
#endif
"""

SOURCE = """\
/* ${prefix}.c: the adaptive critic anti-slip velocity controller, exported by antislip.
 * ${origin}
 * Build: cc -std=c99 -O2 -fno-fast-math -ffp-contract=off -c ${prefix}.c (link with -lm).
 * The kernel mirrors antislip's compiled one operation for operation; fused multiply-adds
 * (contraction) or -ffast-math change its last bits. */
#include <math.h>
#include "${prefix}.h"

#define DEPLOY ${deploy}
#define N_STATE ${guard}_N_STATE
${layout}

/* Python's (and numba's) min/max of two floats: the second only if strictly beyond the
 * first, so the first of two equal values, and a NaN second argument is passed over. */
#define MINF(a, b) ((b) < (a) ? (b) : (a))
#define MAXF(a, b) ((b) > (a) ? (b) : (a))

/* Packed settings of the exported controller (exact: hexadecimal floating constants). */
static const double CFG[${n_config}] = {
${config}
};

/* The state the file was exported with. */
static const double STATE0[N_STATE] = {
${state0}
};

/* -- networks (eqs. 24-33) -- */
static void forward(const double *w, double r0, double r1, double r2, double r3, double gain,
                    double *hidden, double *y)
{
    int j;
    double net1, net2, t1, t2;
    for (j = 0; j < N_HIDDEN; j++) {
        int o = OFF_W1 + j * N_IN;
        double net = w[o] * r0 + w[o + 1] * r1 + w[o + 2] * r2 + w[o + 3] * r3 + w[OFF_B1 + j];
        hidden[j] = tanh(net);
    }
    net1 = w[OFF_W2] * hidden[0] + w[OFF_W2 + 1] * hidden[1] + w[OFF_W2 + 2] * hidden[2];
    net1 += w[OFF_B2];
    net2 = w[OFF_W2 + 3] * hidden[0] + w[OFF_W2 + 4] * hidden[1] + w[OFF_W2 + 5] * hidden[2];
    net2 += w[OFF_B2 + 1];
    if (gain == 0.0) {
        y[0] = net1;
        y[1] = net2;
        y[2] = 1.0;
        y[3] = 1.0;
        return;
    }
    t1 = tanh(net1);
    t2 = tanh(net2);
    y[0] = gain * t1;
    y[1] = gain * t2;
    y[2] = gain * (1.0 - t1 * t1);
    y[3] = gain * (1.0 - t2 * t2);
}

static void input_jacobian(const double *w, const double *hidden, double g1, double g2, int k,
                           double *d)
{
    int j;
    double d1 = 0.0, d2 = 0.0;
    for (j = 0; j < N_HIDDEN; j++) {
        double s = (1.0 - hidden[j] * hidden[j]) * w[OFF_W1 + j * N_IN + k];
        d1 += w[OFF_W2 + j] * s;
        d2 += w[OFF_W2 + N_HIDDEN + j] * s;
    }
    d[0] = g1 * d1;
    d[1] = g2 * d2;
}

static void weight_gradient(const double *w, double r0, double r1, double r2, double r3,
                            const double *hidden, double e1, double e2, double *out)
{
    int i, j;
    for (i = 0; i < N_OUT; i++) {
        double ei = i == 0 ? e1 : e2;
        int o = OFF_W2 + i * N_HIDDEN;
        for (j = 0; j < N_HIDDEN; j++)
            out[o + j] = ei * hidden[j];
        out[OFF_B2 + i] = ei;
    }
    for (j = 0; j < N_HIDDEN; j++) {
        double back = (e1 * w[OFF_W2 + j] + e2 * w[OFF_W2 + N_HIDDEN + j])
                      * (1.0 - hidden[j] * hidden[j]);
        int o = OFF_W1 + j * N_IN;
        out[o] = back * r0;
        out[o + 1] = back * r1;
        out[o + 2] = back * r2;
        out[o + 3] = back * r3;
        out[OFF_B1 + j] = back;
    }
}

/* -- vehicle model (Section 3.1): R(t+1) and its Jacobians, RLS update -- */
static void predict(const double *th, double v, double omega, double tau_l, double tau_r,
                    double *p)
{
    p[0] = v + th[0] * tau_l + th[1] * tau_r + th[2] * omega * omega + th[3];
    p[1] = omega + th[N_THETA] * tau_l + th[N_THETA + 1] * tau_r + th[N_THETA + 2] * omega * v
           + th[N_THETA + 3];
    p[2] = 1.0;
    p[3] = 2.0 * th[2] * omega;
    p[4] = th[N_THETA + 2] * omega;
    p[5] = 1.0 + th[N_THETA + 2] * v;
    p[6] = th[0];
    p[7] = th[1];
    p[8] = th[N_THETA];
    p[9] = th[N_THETA + 1];
}

static void rls_update(double *theta, double *cov, double v0, double omega0, double tau_l,
                       double tau_r, double v1, double omega1, double forgetting,
                       double cov_max)
{
    double phi[N_THETA], pphi[N_THETA];
    int row, i, j;
    for (row = 0; row < 2; row++) {
        double *th = theta + row * N_THETA;
        double *P = cov + row * N_THETA * N_THETA;
        double y, err, denom, trace;
        phi[0] = tau_l;
        phi[1] = tau_r;
        phi[2] = row == 0 ? omega0 * omega0 : omega0 * v0;
        phi[3] = 1.0;
        y = row == 0 ? (v1 - v0) : (omega1 - omega0);
        err = y;
        for (i = 0; i < N_THETA; i++)
            err -= th[i] * phi[i];
        denom = forgetting;
        for (i = 0; i < N_THETA; i++) {
            double acc = 0.0;
            for (j = 0; j < N_THETA; j++)
                acc += P[i * N_THETA + j] * phi[j];
            pphi[i] = acc;
            denom += phi[i] * acc;
        }
        for (i = 0; i < N_THETA; i++)
            th[i] += pphi[i] / denom * err;
        trace = 0.0;
        for (i = 0; i < N_THETA; i++) {
            for (j = 0; j < N_THETA; j++)
                P[i * N_THETA + j] = (P[i * N_THETA + j] - pphi[i] * pphi[j] / denom) / forgetting;
            trace += P[i * N_THETA + i];
        }
        if (trace > cov_max) {
            double scale = cov_max / trace;
            for (i = 0; i < N_THETA * N_THETA; i++)
                P[i] *= scale;
        }
    }
}

#if !DEPLOY
/* -- preset paper: antislip.control.dhp.dhp_step (Section 3.2, steps 1-8) -- */
static void kernel(double *st, const double *cfg, double v, double omega, double v_d,
                   double omega_d, double wl, double wr, int learn, double *tau)
{
    double *wa = st + S_WA, *ha = st + S_HA;
    double y[4];
    double tau_l, tau_r, ga1, ga2;
    (void)wl;
    (void)wr;
    if (learn && cfg[C_MODEL] == MODEL_RLS && st[S_PREV + 4] != 0.0)
        rls_update(st + S_THETA, st + S_COV, st[S_PREV], st[S_PREV + 1], st[S_PREV + 2],
                   st[S_PREV + 3], v, omega, cfg[C_FORGET], cfg[C_COV_MAX]);
    forward(wa, v, omega, v_d, omega_d, cfg[C_TAU_MAX], ha, y);
    tau_l = y[0];
    tau_r = y[1];
    ga1 = y[2];
    ga2 = y[3];
    if (learn) {
        double *wv = st + S_WV, *wc = st + S_WC, *grad = st + S_GRAD;
        double p[10], lc[4], lv[4], dv[2], dw[2];
        double gamma = cfg[C_GAMMA], alpha, eta, dj_dul, dj_dur, tgt1, tgt2, e1, e2, k;
        int i;
        predict(st + S_THETA, v, omega, tau_l, tau_r, p);
        forward(wc, p[0], p[1], v_d, omega_d, 0.0, st + S_HC, lc);
        forward(wv, v, omega, v_d, omega_d, 0.0, st + S_HV, lv);
        input_jacobian(wa, ha, ga1, ga2, 0, dv);
        input_jacobian(wa, ha, ga1, ga2, 1, dw);
        dj_dul = lc[0] * p[6] + lc[1] * p[8];
        dj_dur = lc[0] * p[7] + lc[1] * p[9];
        tgt1 = 2.0 * cfg[C_SIGMA_V] * (v - v_d)
               + gamma * (lc[0] * p[2] + lc[1] * p[4] + dj_dul * dv[0] + dj_dur * dv[1]);
        tgt2 = 2.0 * cfg[C_SIGMA_W] * (omega - omega_d)
               + gamma * (lc[0] * p[3] + lc[1] * p[5] + dj_dul * dw[0] + dj_dur * dw[1]);
        weight_gradient(wa, v, omega, v_d, omega_d, ha, gamma * dj_dul * ga1,
                        gamma * dj_dur * ga2, grad);
        alpha = cfg[C_ALPHA];
        for (i = 0; i < N_WEIGHTS; i++)
            wa[i] -= alpha * grad[i];
        e1 = lv[0] - tgt1;
        e2 = lv[1] - tgt2;
        weight_gradient(wv, v, omega, v_d, omega_d, st + S_HV, e1, e2, grad);
        eta = cfg[C_ETA];
        for (i = 0; i < N_WEIGHTS; i++)
            wv[i] -= eta * grad[i];
        k = st[S_K] + 1.0;
        st[S_K] = k;
        if (fmod(k, cfg[C_PERIOD]) == 0.0)
            for (i = 0; i < N_WEIGHTS; i++)
                wc[i] = wv[i];
    }
    st[S_PREV] = v;
    st[S_PREV + 1] = omega;
    st[S_PREV + 2] = tau_l;
    st[S_PREV + 3] = tau_r;
    st[S_PREV + 4] = 1.0;
    tau[0] = tau_l;
    tau[1] = tau_r;
}
#else
${deploy_kernel}
#endif

void ${prefix}_init(${prefix}_t *c)
{
    int i;
    for (i = 0; i < N_STATE; i++)
        c->st[i] = STATE0[i];
}

int ${prefix}_step(${prefix}_t *c, double v, double omega, double v_d, double omega_d,
                   double wheel_l, double wheel_r, int learn, double tau[2])
{
    if (!isfinite(v) || !isfinite(omega) || !isfinite(v_d) || !isfinite(omega_d))
        return -1;
    if (${guard}_MEASURES_WHEELS && !(isfinite(wheel_l) && isfinite(wheel_r)))
        return -1;
    kernel(c->st, CFG, v, omega, v_d, omega_d, wheel_l, wheel_r, learn, tau);
    return 0;
}

double ${prefix}_steps(const ${prefix}_t *c)
{
    return c->st[S_K];
}

int ${prefix}_guard_tripped(const ${prefix}_t *c)
{
#if DEPLOY
    return c->st[S_FROZEN] != 0.0;
#else
    (void)c;
    return 0;
#endif
}
"""
