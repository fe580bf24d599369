"""Compiled replays of the parts of one closed-loop step, for ``bench/step_profile.py``.

Each kernel calls one part of this tree's step over inputs logged from a learning run (see
that script's docstring); the op kernels time one kind of floating-point operation.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from antislip.control.dhp import dhp_step
from antislip.model.integrate import _hard_stage, _rho_terms, state_derivative
from antislip.model.roads import field_value, hard_field_value
from antislip.model.tyre import GAMMA, _factor, _solve
from antislip.model.tyre_forces import _rhs, _surfaces


@njit
def _replay_dhp(log, st, cfg, diag, cv, cw, cvd, cwd):  # type: ignore[no-untyped-def]
    acc = 0.0
    for k in range(log.shape[0]):
        tl, _ = dhp_step(st, cfg, log[k, cv], log[k, cw], log[k, cvd], log[k, cwd], True, diag)
        acc += tl
    return acc


@njit
def _replay_stage(log, p, variant, field, cached):  # type: ignore[no-untyped-def]
    pt = (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9])
    nan = np.nan
    tm = (nan, nan, nan, nan, nan, nan, nan, nan, nan)
    rl = rr = nan
    if cached:
        rl = rr = field[0]
        tm = _rho_terms(rl, rr, pt, variant)
    acc = 0.0
    for k in range(log.shape[0]):
        d = _hard_stage(
            log[k, 0], log[k, 1], log[k, 2], log[k, 3], log[k, 4], log[k, 5], log[k, 6],
            0.0, 0.0, pt, variant, field, rl, rr, tm,
        )  # fmt: skip
        acc += d[3]
    return acc


@njit
def _replay_general_stage(log, p, variant, field):  # type: ignore[no-untyped-def]
    pt = (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9])
    acc = 0.0
    for k in range(log.shape[0]):
        d = state_derivative(
            log[k, 0], log[k, 1], log[k, 2], log[k, 3], log[k, 4], log[k, 5], log[k, 6],
            0.0, 0.0, pt, variant, field,
        )  # fmt: skip
        acc += d[3]
    return acc


@njit
def _replay_field(log, field, b, hard):  # type: ignore[no-untyped-def]
    acc = 0.0
    for k in range(log.shape[0]):
        x, y, th = log[k, 0], log[k, 1] + 2.0 * (k % 4), log[k, 2]
        xl, yl = x - b * np.sin(th), y + b * np.cos(th)
        acc += hard_field_value(xl, yl, field) if hard else field_value(xl, yl, field)[0]
    return acc


@njit
def _replay_contacts_only(log, b):  # type: ignore[no-untyped-def]
    acc = 0.0
    for k in range(log.shape[0]):
        x, y, th = log[k, 0], log[k, 1] + 2.0 * (k % 4), log[k, 2]
        acc += x - b * np.sin(th) + y + b * np.cos(th)
    return acc


@njit
def _replay_trig(log):  # type: ignore[no-untyped-def]
    acc = 0.0
    for k in range(log.shape[0]):
        acc += np.cos(log[k, 2]) + np.sin(log[k, 2])
    return acc


@njit
def _replay_tyre(log, p, field, part):  # type: ignore[no-untyped-def]
    pt = (
        p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12],
        p[13], p[14], p[15], p[16], p[17], p[18], p[19], p[20], p[21], p[22],
    )  # fmt: skip
    acc = 0.0
    sf = _surfaces(0.0, 0.0, 1.0, 0.0, pt, field)
    d, jac, _, _ = _rhs(0.0, 0.5, 0.0, 0.0, 5.0, 5.0, 0.0, 0.0, 0.0, 0.0, pt, sf)
    for k in range(log.shape[0]):
        x, y, th, v, om = log[k, 0], log[k, 1], log[k, 2], log[k, 3], log[k, 4]
        wl, wr, tl, tr = log[k, 7], log[k, 8], log[k, 5], log[k, 6]
        if part == 0:
            sf = _surfaces(x, y, np.cos(th), np.sin(th), pt, field)
            acc += sf[0]
        elif part == 1:
            d, jac, _, _ = _rhs(th, v, om, 0.0, wl, wr, tl, tr, 0.0, 0.0, pt, sf)
            acc += jac[3]
        elif part == 2:
            d, _, _, _ = _rhs(th, v, om, 0.0, wl, wr, tl, tr, 0.0, 0.0, pt, sf, False)
            acc += d[3]
        else:
            q = _factor(jac, GAMMA * (0.005 + 1e-12 * k))
            k1 = _solve(q, v, om, 0.0, wl, wr)
            k2 = _solve(q, k1[0], k1[1], k1[2], k1[3], k1[4])
            acc += k2[0]
    return acc


# Throughput of each kind of operation: 8 independent chains, no fast-math.


@njit
def _ops_addmul(n):  # type: ignore[no-untyped-def]
    a = np.arange(8.0) * 1e-3 + 1.0
    for _ in range(n):
        a0, a1, a2, a3 = (
            a[0] * 0.999 + 1e-3,
            a[1] * 0.999 + 1e-3,
            a[2] * 0.999 + 1e-3,
            a[3] * 0.999 + 1e-3,
        )
        a4, a5, a6, a7 = (
            a[4] * 0.999 + 1e-3,
            a[5] * 0.999 + 1e-3,
            a[6] * 0.999 + 1e-3,
            a[7] * 0.999 + 1e-3,
        )
        a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7] = a0, a1, a2, a3, a4, a5, a6, a7
    return a.sum()  # 16 operations a round


@njit
def _ops_div(n):  # type: ignore[no-untyped-def]
    a = np.arange(8.0) + 1.0
    for _ in range(n):
        for j in range(8):
            a[j] = 1.0001 / a[j]
    return a.sum()


@njit
def _ops_fn(n, which):  # type: ignore[no-untyped-def]
    a = np.arange(8.0) * 0.1 + 0.3
    for _ in range(n):
        for j in range(8):
            x = a[j]
            if which == 0:
                a[j] = np.cos(x) * 0.5 + 0.2
            elif which == 1:
                a[j] = np.sin(x) * 0.5 + 0.2
            elif which == 2:
                a[j] = np.tanh(x) * 0.5 + 0.2
            else:
                a[j] = np.exp(-x) * 0.5 + 0.2
    return a.sum()


def op_costs(repeats: int, median_time) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """ns per operation of each kind, at throughput (the loop's own adds subtracted)."""
    n = 200_000
    base = median_time(lambda: _ops_addmul(n), repeats) / (16 * n) * 1e9
    out = {"flop": base, "div": median_time(lambda: _ops_div(n), repeats) / (8 * n) * 1e9}
    for i, name in enumerate(("cos", "sin", "tanh", "exp")):
        t = median_time(lambda i=i: _ops_fn(n, i), repeats) / (8 * n) * 1e9
        out[name] = max(t - 2 * base, 0.0)
    return out
