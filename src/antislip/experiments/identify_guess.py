"""What simple physics reads off a robot log: noise, radius, mass, inertia, friction points.

The first stage of identification ([`antislip.experiments.identify`][]): each figure here
comes from one linear relation of the ``tyre`` model (docs/robot-logs.md, "How identify
works"), so the least-squares fit on the compiled plant starts near its answer:

* sensor noise from the second differences of each reading (white noise of standard
  deviation sigma gives second differences of standard deviation sqrt(6) sigma);
* the effective wheel radius from rolling: v = r (phi_dot_l + phi_dot_r) / 2 where the
  wheels grip (a robust fit that drops the samples that slip);
* the wheel's ground force from the wheel's own equation, J phi_dot' = M(tau) - r F - c
  phi_dot ([`antislip.model.drivetrain.wheel_torque`][] gives M);
* mass and yaw inertia from the body's, m v' = F_l + F_r and I omega' = b (F_r - F_l);
* points (slip, friction) per surface from those forces over the static wheel load, and
  Burckhardt's curve fitted to them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

from antislip.errors import AntislipInputError
from antislip.experiments.robot_log import RobotLog
from antislip.model.drivetrain import wheel_torque
from antislip.model.params import VehicleParams
from antislip.model.surfaces import Surface

#: Samples of the smoothing filter (Savitzky-Golay, quadratic) the derivatives use.
SMOOTH_SAMPLES = 9
#: Smallest noise level taken [units of the reading], so a noise-free log weighs finitely.
NOISE_FLOOR = 1e-4


@dataclass(frozen=True)
class Segment:
    """One surface's stretch of a log: rows with ``start <= t < stop`` [s]."""

    label: str
    start: float
    stop: float


def filled(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``x`` with its missing readings (NaN) interpolated linearly in ``t``."""
    ok = np.isfinite(x)
    if ok.all():
        return x.copy()
    return np.interp(t, t[ok], x[ok])


def smoothed(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """A quadratic Savitzky-Golay smoothing of ``x`` (gaps interpolated first)."""
    y = filled(x, t)
    if y.shape[0] < SMOOTH_SAMPLES:
        return y
    return np.asarray(savgol_filter(y, SMOOTH_SAMPLES, 2))


def noise_level(x: np.ndarray) -> float:
    """Standard deviation of a reading's white noise, from its second differences (MAD)."""
    y = x[np.isfinite(x)]
    if y.shape[0] < 5:
        return NOISE_FLOOR
    d2 = y[2:] - 2.0 * y[1:-1] + y[:-2]
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return max(1.4826 * mad / np.sqrt(6.0), NOISE_FLOOR)


def noise_levels(log: RobotLog) -> np.ndarray:
    """Noise of (v, omega, wheel_l, wheel_r) [m/s, rad/s, rad/s, rad/s]."""
    return np.array([noise_level(getattr(log, k)) for k in ("v", "omega", "wheel_l", "wheel_r")])


def parse_segments(text: str, log: RobotLog) -> list[Segment]:
    """Segments from ``"t0:t1,t1:t2,..."`` [s] (each a surface of its own)."""
    out: list[Segment] = []
    for i, part in enumerate(p.strip() for p in text.split(",")):
        if not part:
            continue
        try:
            a, b = (float(x) for x in part.split(":"))
        except ValueError:
            raise AntislipInputError(
                f"--segments: {part!r} is not a time range START:STOP [s]"
            ) from None
        if not (np.isfinite(a) and np.isfinite(b) and a < b):
            raise AntislipInputError(f"--segments: {part!r} needs finite START < STOP")
        if out and a < out[-1].stop:
            raise AntislipInputError(f"--segments: {part!r} overlaps the range before it")
        out.append(Segment(f"segment{i + 1}", a, b))
    if not out:
        raise AntislipInputError("--segments: no time range given")
    for s in out:
        log.window(s.start, s.stop)  # refuses a range with too few rows
    return out


def log_segments(log: RobotLog) -> list[Segment]:
    """The log's own segments: runs of one ``surface`` label, or the whole log as one.

    Rows of a label that comes back later belong to the same surface (the segments share
    its curve).
    """
    end = float(log.t[-1]) + log.median_dt
    if log.surface is None:
        return [Segment("surface", float(log.t[0]), end)]
    out: list[Segment] = []
    start = 0
    labels = log.surface
    for k in range(1, len(log) + 1):
        if k == len(log) or labels[k] != labels[start]:
            stop = float(log.t[k]) if k < len(log) else end
            out.append(Segment(labels[start] or "unlabelled", float(log.t[start]), stop))
            start = k
    return out


def wheel_radius(log: RobotLog, default: float) -> tuple[float, float, bool]:
    """Effective wheel radius [m] from rolling, its standard error, and whether it is found.

    v = r (phi_dot_l + phi_dot_r) / 2 over the samples where the wheels roll; three passes
    drop the samples whose residual exceeds three times the median one (slip).
    """
    w = 0.5 * (log.wheel_l + log.wheel_r)
    ok = np.isfinite(w) & np.isfinite(log.v) & (np.abs(w) > 1.0)
    if ok.sum() < 20:
        return default, np.inf, False
    r = default
    for _ in range(3):
        res = log.v - r * w
        scale = np.median(np.abs(res[ok])) + 1e-12
        use = ok & (np.abs(res) < 3.0 * scale)
        if use.sum() < 20:
            return default, np.inf, False
        r = float(np.dot(log.v[use], w[use]) / np.dot(w[use], w[use]))
    res = log.v[use] - r * w[use]
    se = float(np.sqrt(np.mean(res**2) / np.dot(w[use], w[use])))
    return r, se, True


def wheel_forces(
    log: RobotLog, params: VehicleParams, *, raw_wheels: bool = False
) -> tuple[np.ndarray, ...]:
    """Ground force at each wheel [N] from the wheel's equation, and the smoothed series.

    Returns (F_l, F_r, v, omega, dv/dt, domega/dt, phi_dot_l, phi_dot_r), each smoothed,
    or with the wheel speeds as read (gaps filled) where ``raw_wheels``: a spin-up is
    faster than the smoothing window, so forces at high slip need the raw differences.
    """
    t = log.t
    p = params.packed()
    pick = filled if raw_wheels else smoothed
    wl, wr = pick(log.wheel_l, t), pick(log.wheel_r, t)
    v, om = smoothed(log.v, t), smoothed(log.omega, t)
    j, c, r = params.wheel_inertia, params.wheel_friction, params.r
    out = []
    for phi, tau in ((wl, log.tau_l), (wr, log.tau_r)):
        m = np.array(
            [wheel_torque(float(a), float(b), p)[0] for a, b in zip(tau, phi, strict=True)]
        )
        if raw_wheels:  # over each held interval: the torque and the change it made
            rate = np.append(np.diff(phi) / np.diff(t), 0.0)
        else:
            rate = np.gradient(phi, t)
        out.append((m - j * rate - c * phi) / r)
    return out[0], out[1], v, om, np.gradient(v, t), np.gradient(om, t), wl, wr


def _window_sums(log: RobotLog, params: VehicleParams, length: float) -> np.ndarray:
    """Per window of ``length`` [s]: the momentum the wheels give and the velocity changes.

    Rows (P_v, P_omega, dv, domega): P_v = int (F_l + F_r - drag) dt with the wheels' forces
    from their own equation integrated (so no reading is differentiated: J delta phi_dot),
    P_omega = int b (F_r - F_l) dt, and dv, domega the smoothed changes over the window.
    """
    t = log.t
    p = params.packed()
    sm = {k: smoothed(getattr(log, k), t) for k in ("v", "omega", "wheel_l", "wheel_r")}
    dt = np.append(log.dt, log.median_dt)
    j, c, r, b = params.wheel_inertia, params.wheel_friction, params.r, params.b
    push = {}
    for side, tau in (("wheel_l", log.tau_l), ("wheel_r", log.tau_r)):
        phi = sm[side]
        m = np.array(
            [wheel_torque(float(a), float(x), p)[0] for a, x in zip(tau, phi, strict=True)]
        )
        push[side] = (m - c * phi) * dt / r  # impulse of the wheel's drive, less friction
    drag = params.rolling_resistance * params.static_loads()[0] * np.tanh(sm["v"] / 0.05) * dt
    gaps = set(log.gaps().tolist())
    rows = []
    k, n = 0, len(log)
    while k < n - 1:
        stop = int(np.searchsorted(t, t[k] + length))
        stop = min(stop, n - 1)
        if stop - k >= 3 and not any(g in gaps for g in range(k, stop)):
            sl = slice(k, stop)
            dphi = {s: sm[s][stop] - sm[s][k] for s in ("wheel_l", "wheel_r")}
            fl = push["wheel_l"][sl].sum() - j * dphi["wheel_l"] / r
            fr = push["wheel_r"][sl].sum() - j * dphi["wheel_r"] / r
            rows.append([fl + fr - drag[sl].sum(), b * (fr - fl),
                         sm["v"][stop] - sm["v"][k],
                         sm["omega"][stop] - sm["omega"][k]])  # fmt: skip
        k = max(stop, k + 1)
    return np.array(rows).reshape(-1, 4)


def _robust_slope(x: np.ndarray, y: np.ndarray, default: float) -> float:
    """Slope of y = k x through the origin, three passes dropping residuals over 3 MADs.

    Windows where the body turns hard and slides sideways (omega v_lat, unlogged) are
    the outliers this drops.
    """
    use = np.isfinite(x) & np.isfinite(y)
    k = default
    for _ in range(4):
        if use.sum() < 5 or np.dot(x[use], x[use]) <= 0.0:
            return default
        k = float(np.dot(x[use], y[use]) / np.dot(x[use], x[use]))
        res = np.abs(y - k * x)
        use = use & (res <= 3.0 * 1.4826 * np.median(res[use]) + 1e-12)
    return k


def body_guess(log: RobotLog, params: VehicleParams) -> tuple[float, float]:
    """(m_c [kg], I_c [kg m^2]) from the body's momentum balance over 0.5 s windows.

    m dv = int (F_l + F_r) dt and I domega = int b (F_r - F_l) dt, fitted through the
    origin; the base robot's figures where the log has no such changes.
    """
    w = _window_sums(log, params, 0.5)
    m = _robust_slope(w[:, 2], w[:, 0], params.m)
    inertia = _robust_slope(w[:, 3], w[:, 1], params.I)
    m_c = float(np.clip(m - 2.0 * params.m_w, 0.2, 1e4))
    rest = m_c * params.d**2 + 2.0 * params.m_w * params.b**2 + 2.0 * params.I_m
    i_c = float(np.clip(inertia - rest, 0.05 * max(inertia, 1e-3), 1e5))
    return m_c, i_c


def friction_points(log: RobotLog, params: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """(|slip|, friction) at both wheels: slip ratios and force over the static load."""
    fl, fr, v, om, _, _, wl, wr = wheel_forces(log, params, raw_wheels=True)
    n = params.static_loads()[1]
    slips, mus = [], []
    for f, phi, vc in ((fl, wl, v - params.b * om), (fr, wr, v + params.b * om)):
        rim = params.r * phi
        d = np.maximum(np.maximum(np.abs(rim), np.abs(vc)), params.slip_blend_speed)
        s = (rim - vc) / d
        # the force is the interval's mean: keep the intervals the slip crosses slowly
        steady = np.abs(np.append(np.diff(s), np.inf)) < 0.02
        slips.append(np.abs(s[steady]))
        mus.append(np.sign(s[steady]) * f[steady] / n)
    return np.concatenate(slips), np.concatenate(mus)


#: Edges of the slip bins whose median friction the first curve is fitted to.
SLIP_BINS = np.geomspace(0.004, 1.0, 25)


def curve_guess(slip: np.ndarray, mu: np.ndarray) -> tuple[float, float, float]:
    """Burckhardt's (c1, c2, c3) fitted to the median friction in bins of |slip| <= 1.

    Medians per bin (weighted by the bin's samples) make the fit robust to the noise of
    single points; several starts of c2 guard against a local minimum.
    """
    keep = (slip <= 1.0) & np.isfinite(mu) & np.isfinite(slip)
    s_pts, m_pts = slip[keep], mu[keep]
    idx = np.digitize(s_pts, SLIP_BINS)
    s_list, m_list, n_list = [], [], []
    for i in range(1, SLIP_BINS.size):
        sel = idx == i
        if sel.sum() >= 5:
            s_list.append(float(np.median(s_pts[sel])))
            m_list.append(float(np.median(m_pts[sel])))
            n_list.append(float(np.sqrt(sel.sum())))
    if len(s_list) < 3:
        return 0.5, 30.0, 0.1
    s, m, wt = np.array(s_list), np.array(m_list), np.array(n_list)
    top = min(max(float(m.max()), 0.02), 2.5)
    best, best_cost = (top, 30.0, 0.0), np.inf
    for c2 in (10.0, 30.0, 100.0, 300.0):

        def res(x: np.ndarray) -> np.ndarray:
            return wt * (x[0] * (1.0 - np.exp(-x[1] * s)) - x[2] * s - m)

        fit = least_squares(
            res, [top, c2, 0.1 * top], bounds=([1e-3, 1.0, 0.0], [3.0, 2000.0, 5.0])
        )  # fmt: skip
        if fit.cost < best_cost:
            best, best_cost = (float(fit.x[0]), float(fit.x[1]), float(fit.x[2])), fit.cost
    c1, c2, c3 = best
    if c1 * c2 <= c3:
        c3 = 0.5 * c1 * c2
    return c1, c2, c3


def surface_guess(log: RobotLog, params: VehicleParams, label: str) -> Surface:
    """A first Burckhardt curve for one segment of a log."""
    return Surface(label, *curve_guess(*friction_points(log, params)))


__all__ = [
    "Segment",
    "body_guess",
    "curve_guess",
    "filled",
    "friction_points",
    "log_segments",
    "noise_levels",
    "parse_segments",
    "smoothed",
    "surface_guess",
    "wheel_forces",
    "wheel_radius",
]
