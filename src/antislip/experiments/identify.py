"""Identify a robot and its surfaces from a log, by least squares on the compiled plant.

The robot's unknown figures (body mass ``m_c``, yaw inertia ``I_c``, effective wheel
radius ``r``, the drivetrain's spin inertia and viscous friction) and one Burckhardt curve
per surface are fitted so that the simulator's own ``tyre`` plant, started from the log's
state at the head of each short window and driven by the log's torques, reproduces the
logged v, omega and wheel speeds over the window, each weighted by its noise
(``scipy.optimize.least_squares``, trust-region reflective, a finite-difference Jacobian
that knows a surface's curve acts only on its own windows). Windows never span a gap or a
change of surface; the last `HOLDOUT` of each segment is held out for validation.

Every other figure (geometry, wheel masses, the motors and gearbox) is the base robot's
(``--scenario``): a torque log does not determine it, and the result says so.
docs/robot-logs.md, "How identify works", gives the reasons for each choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

from antislip.errors import AntislipInputError
from antislip.experiments.identify_guess import (
    Segment,
    body_guess,
    noise_levels,
    smoothed,
    surface_guess,
    wheel_radius,
)
from antislip.experiments.log_plant import drive, drive_windows, start_state, surface_fields
from antislip.experiments.robot_log import RobotLog
from antislip.model.params import VehicleParams
from antislip.model.surfaces import SURFACES, Surface, optimal_slip, peak_of

#: Friction scalings of the published curves tried as a surface's start.
START_SCALES = (0.5, 0.7, 1.0, 1.4, 2.0)
#: Samples per fit window (0.5 s at 100 Hz).
WINDOW = 50
#: Share of each segment (its end) held out of the fit, for validation.
HOLDOUT = 0.2
#: Most windows a fit uses (evenly spread): bounds the cost of a long log.
MAX_WINDOWS = 128
#: A figure is reported as determined when its standard error is below this share of it
#: (its 95 % interval within about +-10 %).
DETERMINED_REL = 0.05
#: Vehicle figures fitted, by scenario key (the drivetrain's inertia as one figure).
FITTED = ("m_c", "I_c", "r", "tyre_wheel_inertia", "wheel_friction")
#: Vehicle figures a torque log does not determine (held at the base robot's).
NOT_DETERMINED = (
    "b", "d", "m_w", "I_w", "I_m", "front_distance", "rolling_resistance", "cg_height",
    "gear_ratio", "gear_efficiency", "motor_torque_constant", "motor_resistance",
    "supply_voltage", "current_limit", "slip_blend_speed",
)  # fmt: skip
_BOUNDS = {
    "m_c": (0.1, 1e4), "I_c": (1e-4, 1e5), "r": (0.005, 2.0),
    "tyre_wheel_inertia": (1e-6, 1e3), "wheel_friction": (0.0, 1e3),
}  # fmt: skip
_WHEEL_FRICTION_SCALE = 0.05  # [N m s/rad]: the fit's unit of wheel_friction


@dataclass(frozen=True)
class Identified:
    """The result of [`identify`][].

    Parameters
    ----------
    vehicle : VehicleParams
        The identified robot (unfitted figures: the base robot's).
    surfaces : dict of str to Surface
        The identified curve of each surface label.
    segments : tuple of Segment
        The log's stretches and their surface labels.
    estimates : dict
        Per figure (``vehicle.m_c``, ``surface.LABEL.mu_peak``, ...): value, standard error,
        whether the log determines it, and a note.
    noise : tuple of float
        Noise estimated from the log for (v, omega, wheel_l, wheel_r).
    validation : dict
        Per held-out stretch: its times, the logged and predicted outputs, RMS errors.
    fit : dict
        Residual figures of the fit (cost, windows, iterations, the residuals per output).
    """

    vehicle: VehicleParams
    surfaces: dict[str, Surface]
    segments: tuple[Segment, ...]
    estimates: dict[str, dict[str, Any]]
    noise: tuple[float, float, float, float]
    validation: list[dict[str, Any]]
    fit: dict[str, Any]


def _rows(log: RobotLog, seg: Segment) -> tuple[int, int]:
    idx = np.flatnonzero((log.t >= seg.start) & (log.t < seg.stop))
    return int(idx[0]), int(idx[-1]) + 1


def _windows(
    log: RobotLog, segments: list[Segment], labels: list[str], max_windows: int = 0
) -> tuple[np.ndarray, ...]:
    """Start rows and surface index of the fit windows, and the held-out row ranges."""
    gap_rows = set((log.gaps() + 1).tolist())
    starts, surf, held = [], [], []
    for seg in segments:
        a, b = _rows(log, seg)
        cut = a + int(round((1.0 - HOLDOUT) * (b - a)))
        if b - cut >= 2:
            held.append((cut, b, labels.index(seg.label)))
        k = a
        while k + WINDOW < cut:
            if not any(g in gap_rows for g in range(k + 1, k + WINDOW + 1)):
                starts.append(k)
                surf.append(labels.index(seg.label))
                k += WINDOW
            else:
                k += 1
    if not starts:
        raise AntislipInputError(
            f"{log.source}: no stretch of {WINDOW} samples without a gap to fit"
        )
    st, sf = np.array(starts), np.array(surf)
    most = max_windows or MAX_WINDOWS
    if st.size > most:  # runs of consecutive windows, evenly spread
        blocks = np.arange(st.size) // 8
        keep = np.linspace(0, blocks[-1], max(most // 8, 1)).round().astype(int)
        pick = np.isin(blocks, keep)
        st, sf = st[pick], sf[pick]
    return st, sf, np.array(held, dtype=np.int64).reshape(-1, 3)


class _Problem:
    """The residuals of one fit: parameters in fit units -> weighted output errors."""

    def __init__(
        self, log: RobotLog, base: VehicleParams, starts: np.ndarray, surf: np.ndarray,
        n_surf: int, noise: np.ndarray, scale: np.ndarray, substeps: int,
    ) -> None:  # fmt: skip
        self.base, self.scale, self.n_surf, self.substeps = base, scale, n_surf, substeps
        t = log.t
        sm = [smoothed(getattr(log, k), t) for k in ("v", "omega", "wheel_l", "wheel_r")]
        self.s0 = np.array([start_state(*(x[k] for x in sm)) for k in starts])
        rows = starts[:, None] + np.arange(WINDOW)[None, :]
        tau = np.column_stack([log.tau_l, log.tau_r])
        self.tau = np.ascontiguousarray(tau[rows])
        self.dt = np.ascontiguousarray(log.dt[rows])
        obs = np.stack([getattr(log, k) for k in ("v", "omega", "wheel_l", "wheel_r")], axis=-1)
        self.obs = obs[rows + 1]
        self.weight = np.where(np.isfinite(self.obs), 1.0 / noise, 0.0)
        self.obs = np.nan_to_num(self.obs)
        self.surf = surf.astype(np.int64)
        self.follows = np.append(False, np.diff(starts) == WINDOW)

    def unpack(self, x: np.ndarray) -> tuple[VehicleParams, list[Surface]]:
        v = x * self.scale
        fitted = dict(zip(FITTED, v[: len(FITTED)], strict=True))
        fitted["wheel_friction"] = max(fitted["wheel_friction"], 0.0)
        vehicle = replace(self.base, rotor_inertia=0.0, **fitted)
        surfaces = []
        for i in range(self.n_surf):
            c1, c2, c3 = v[len(FITTED) + 3 * i : len(FITTED) + 3 * i + 3]
            c3 = min(max(c3, 0.0), 0.999 * c1 * c2)
            c3 = 0.0 if c3 < 1e-9 else c3  # at its bound: a curve without a fall
            surfaces.append(Surface(f"s{i}", c1, c2, c3))
        return vehicle, surfaces

    def __call__(self, x: np.ndarray) -> np.ndarray:
        try:
            vehicle, surfaces = self.unpack(x)
        except AntislipInputError:
            return np.full(self.obs.size, 1e3)
        out = drive_windows(
            self.s0, self.tau, self.dt, self.surf, surface_fields(surfaces), vehicle.packed(),
            self.substeps, self.follows,
        )  # fmt: skip
        r = (out - self.obs) * self.weight
        return np.where(np.isfinite(r), r, 1e3).ravel()

    def sparsity(self, n_par: int) -> lil_matrix:
        w = self.obs.shape[0]
        per = WINDOW * 4
        sp = lil_matrix((w * per, n_par), dtype=int)
        for i in range(w):
            rows = slice(i * per, (i + 1) * per)
            sp[rows, : len(FITTED)] = 1
            c = len(FITTED) + 3 * int(self.surf[i])
            sp[rows, c : c + 3] = 1
        return sp


def _solve(
    prob: _Problem, x: np.ndarray, free: np.ndarray, lo: np.ndarray, hi: np.ndarray,
    max_nfev: int, loss: str = "linear",
) -> tuple[np.ndarray, Any]:  # fmt: skip
    """Least squares over the ``free`` entries of ``x`` (the others held)."""
    idx = np.flatnonzero(free)

    def fun(z: np.ndarray) -> np.ndarray:
        y = x.copy()
        y[idx] = z
        return prob(y)

    fit = least_squares(
        fun, x[idx], bounds=(lo[idx], hi[idx]), method="trf", x_scale="jac", diff_step=1e-4,
        jac_sparsity=prob.sparsity(x.size)[:, idx], max_nfev=max(max_nfev, 1), loss=loss,
        f_scale=3.0,
    )  # fmt: skip
    out = x.copy()
    out[idx] = fit.x
    return out, fit


def _best_start_curves(
    prob: _Problem, x: np.ndarray, guesses: list[Surface], scale: np.ndarray
) -> np.ndarray:
    """Each surface's start: the best of its own guess and the published curves (scaled).

    One evaluation per candidate puts it under every surface at once; a candidate's cost
    on a surface is the residual of that surface's windows only.
    """
    cands = [[g.c1, g.c2, g.c3] for g in guesses]
    published = [
        (s.c1 * f, s.c2, s.c3 * f) for s in SURFACES.values() for f in START_SCALES
        if s.peak_friction * f <= 2.5
    ]  # fmt: skip
    rows = np.repeat(prob.surf, WINDOW * 4)
    k0 = len(FITTED)
    n = len(guesses)
    best = [(np.inf, cands[i]) for i in range(n)]
    for trial in [None, *published]:
        y = x.copy()
        for i in range(n):
            c = cands[i] if trial is None else list(trial)
            y[k0 + 3 * i : k0 + 3 * i + 3] = np.array(c) / scale[k0 + 3 * i : k0 + 3 * i + 3]
        r2 = prob(y) ** 2
        for i in range(n):
            cost = float(r2[rows == i].sum())
            if cost < best[i][0]:
                best[i] = (cost, cands[i] if trial is None else list(trial))
    out = x.copy()
    for i in range(n):
        out[k0 + 3 * i : k0 + 3 * i + 3] = np.array(best[i][1]) / scale[k0 + 3 * i : k0 + 3 * i + 3]
    return out


def _covariance(
    jac: np.ndarray, res: np.ndarray, scale: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Covariance of the fit (fit units) and standard errors (physical units).

    The residuals of one window are correlated (the noise of its start state runs through
    it), so the plain s^2 (J^T J)^-1 would understate the errors: this is the sandwich
    estimate with the windows as clusters, (J^T J)^-1 (sum_w J_w^T r_w r_w^T J_w) (J^T J)^-1.
    A direction of (near) zero singular value of J is one the log does not determine: every
    figure with weight on it has an infinite error.
    """
    _, sv, vt = np.linalg.svd(jac, full_matrices=False)
    ok = sv > sv[0] * 1e-10
    inv = np.zeros_like(sv)
    inv[ok] = 1.0 / sv[ok] ** 2
    bread = (vt.T * inv) @ vt
    per = WINDOW * 4
    scores = np.einsum("wij,wi->wj", jac.reshape(-1, per, jac.shape[1]), res.reshape(-1, per))
    cov = bread @ (scores.T @ scores) @ bread
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None)) * scale
    se[np.any((vt.T[:, ~ok] ** 2) > 1e-6, axis=1)] = np.inf
    return cov, se


def _estimate(value: float, se: float, note: str = "") -> dict[str, Any]:
    det = bool(np.isfinite(se) and se <= DETERMINED_REL * max(abs(value), 1e-12))
    out: dict[str, Any] = {"value": value, "std_error": se if np.isfinite(se) else None}
    out["determined"] = det
    if note:
        out["note"] = note
    return out


def _peak_gradients(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gradients of mu_peak and of the optimal slip in (c1, c2, c3) (central differences)."""
    g_mu, g_s = np.zeros(3), np.zeros(3)
    for j in range(3):
        h = 1e-6 * max(abs(c[j]), 1e-3)
        up, dn = c.copy(), c.copy()
        up[j] += h
        dn[j] = max(dn[j] - h, 0.0)
        d = up[j] - dn[j]
        g_mu[j] = (peak_of(*up)[1] - peak_of(*dn)[1]) / d
        g_s[j] = (optimal_slip(*up) - optimal_slip(*dn)) / d
    return g_mu, g_s


def identify(
    log: RobotLog,
    segments: list[Segment],
    base: VehicleParams | None = None,
    *,
    substeps: int = 2,
    max_nfev: int = 40,
    max_windows: int = MAX_WINDOWS,
) -> Identified:
    """Fit the robot and a friction curve per surface label to a log.

    Parameters
    ----------
    log : RobotLog
        The drive.
    segments : list of Segment
        Its surface stretches (one label may recur: one curve).
    base : VehicleParams, optional
        The robot's known figures (geometry, wheel masses, motors); the fitted ones are
        only the start of the fit. The package's default robot if None.
    substeps : int
        Plant sub-steps per log interval.
    max_nfev : int
        Most iterations of the least-squares solver.
    max_windows : int
        Most fit windows (the cost of a fit grows with them; the errors shrink as their root).

    Returns
    -------
    Identified
    """
    base = base or VehicleParams()
    labels = list(dict.fromkeys(s.label for s in segments))
    noise = noise_levels(log)
    r0, r_se, r_ok = wheel_radius(log, base.r)
    start = replace(base, r=r0)
    m_c, i_c = body_guess(log, start)
    start = replace(start, m_c=m_c, I_c=i_c)
    guesses = []
    for label in labels:
        parts = [log.window(s.start, s.stop) for s in segments if s.label == label]
        piece = parts[int(np.argmax([len(p) for p in parts]))]
        guesses.append(surface_guess(piece, start, label))
    j0 = start.wheel_inertia
    x0_phys = [start.m_c, start.I_c, start.r, j0, start.wheel_friction]
    for g in guesses:
        x0_phys += [g.c1, g.c2, g.c3]
    # Fit units: each figure over its first guess, with a floor for a guess near 0 (c3 = 0
    # on ice, no wheel friction), so that no column of the Jacobian vanishes by its unit.
    floors = [1e-3 * base.m_c, 1e-3 * base.I_c, 1e-3, 1e-6, _WHEEL_FRICTION_SCALE]
    floors += [0.01, 1.0, 0.01] * len(labels)
    scale = np.maximum(np.abs(np.array(x0_phys)), floors)
    starts, surf, held = _windows(log, segments, labels, max_windows)
    prob = _Problem(log, base, starts, surf, len(labels), noise, scale, substeps)
    lo = np.array([_BOUNDS[k][0] for k in FITTED] + [1e-3, 1.0, 0.0] * len(labels)) / scale
    hi = np.array([_BOUNDS[k][1] for k in FITTED] + [3.0, 5000.0, 10.0] * len(labels)) / scale
    x = np.clip(np.array(x0_phys) / scale, lo, hi)
    x = _best_start_curves(prob, x, guesses, scale)
    # Robust least squares: a window where a wheel breaks loose in the log and not in the
    # plant (or the other way round) is an outlier of a chaotic moment, and counts little.
    x, fit = _solve(prob, x, np.ones(x.size, dtype=bool), lo, hi, max_nfev, loss="soft_l1")
    jac = fit.jac.toarray() if hasattr(fit.jac, "toarray") else np.asarray(fit.jac)
    cov, se = _covariance(jac, fit.fun, scale)
    vehicle, fitted_surfaces = prob.unpack(x)
    cov_phys = cov * np.outer(scale, scale)
    estimates: dict[str, dict[str, Any]] = {}
    for i, key in enumerate(FITTED):
        note = ""
        if key == "tyre_wheel_inertia":
            note = "the whole spin inertia of a wheel, I_w + N^2 J_rotor (rotor_inertia set 0)"
        estimates[f"vehicle.{key}"] = _estimate(float(getattr(vehicle, key)), float(se[i]), note)
    estimates["vehicle.r"]["note"] = (
        f"rolling estimate {r0:.6g} m (standard error {r_se:.2g})" if r_ok else "no rolling samples"
    )
    estimates["vehicle.rotor_inertia"] = {
        "value": 0.0, "std_error": None, "determined": False,
        "note": "a log sees only the total spin inertia (in tyre_wheel_inertia)",
    }  # fmt: skip
    for key in NOT_DETERMINED:
        estimates[f"vehicle.{key}"] = {
            "value": float(getattr(base, key)), "std_error": None, "determined": False,
            "note": "not determined by the log: the base robot's figure",
        }  # fmt: skip
    surfaces: dict[str, Surface] = {}
    slip_seen = _slip_seen(log, vehicle, segments)
    for i, label in enumerate(labels):
        s = fitted_surfaces[i]
        surfaces[label] = Surface(label, s.c1, s.c2, s.c3)
        k = len(FITTED) + 3 * i
        c = np.array([s.c1, s.c2, s.c3])
        csub = cov_phys[k : k + 3, k : k + 3]
        g_mu, g_s = _peak_gradients(c)
        finite = bool(np.all(np.isfinite(se[k : k + 3])))
        mu_se = math.sqrt(max(g_mu @ csub @ g_mu, 0.0)) if finite else np.inf
        s_se = math.sqrt(max(g_s @ csub @ g_s, 0.0)) if finite else np.inf
        s_opt = float(optimal_slip(s.c1, s.c2, s.c3))
        past = slip_seen[label] > s_opt
        note = (
            ""
            if past
            else (
                f"the log's slip stays below {slip_seen[label]:.3g}, short of the optimum: the peak"
                " is an extrapolation"
            )
        )
        for j, name in enumerate(("c1", "c2", "c3")):
            estimates[f"surface.{label}.{name}"] = _estimate(float(c[j]), float(se[k + j]))
        mu = _estimate(surfaces[label].peak_friction, mu_se, note)
        so = _estimate(s_opt, s_se, note)
        mu["determined"] = bool(mu["determined"] and past)
        so["determined"] = bool(so["determined"] and past)
        estimates[f"surface.{label}.mu_peak"] = mu
        estimates[f"surface.{label}.slip_opt"] = so
        estimates[f"surface.{label}.k_y"] = {
            "value": 1.0, "std_error": None, "determined": False,
            "note": "lateral stiffness: not in a log without lateral velocity (isotropic taken)",
        }  # fmt: skip
    res = fit.fun.reshape(-1, WINDOW, 4) / np.where(prob.weight > 0, prob.weight, np.inf)
    fit_info = {
        "cost": float(fit.cost), "windows": int(starts.size), "window_samples": WINDOW,
        "evaluations": int(fit.nfev), "status": int(fit.status), "message": str(fit.message),
        "noise_scale": math.sqrt(2.0 * fit.cost / max(fit.fun.size - x.size, 1)),
        "rms_residual": dict(zip(("v", "omega", "wheel_l", "wheel_r"),
                                 np.sqrt(np.mean(res**2, axis=(0, 1))).tolist(), strict=True)),
        "residuals": res, "residual_times": log.t[starts[:, None] + np.arange(1, WINDOW + 1)],
    }  # fmt: skip
    validation = [
        predict(log, vehicle, surfaces[labels[int(s)]], int(a), int(b), substeps, noise)
        for a, b, s in held
    ]
    return Identified(
        vehicle, surfaces, tuple(segments), estimates, tuple(float(x) for x in noise),  # type: ignore[arg-type]
        validation, fit_info,
    )  # fmt: skip


def _slip_seen(log: RobotLog, vehicle: VehicleParams, segments: list[Segment]) -> dict[str, float]:
    """The 99th percentile of |slip| the log shows on each surface (identified radius)."""
    t = log.t
    v, om = smoothed(log.v, t), smoothed(log.omega, t)
    out: dict[str, list[np.ndarray]] = {}
    for seg in segments:
        a, b = _rows(log, seg)
        for phi, vc in ((log.wheel_l, v - vehicle.b * om), (log.wheel_r, v + vehicle.b * om)):
            rim = vehicle.r * smoothed(phi, t)[a:b]
            d = np.maximum(np.maximum(np.abs(rim), np.abs(vc[a:b])), vehicle.slip_blend_speed)
            out.setdefault(seg.label, []).append(np.abs((rim - vc[a:b]) / d))
    return {k: float(np.quantile(np.concatenate(v), 0.99)) for k, v in out.items()}


def predict(
    log: RobotLog, vehicle: VehicleParams, surface: Surface, a: int, b: int, substeps: int,
    noise: np.ndarray,
) -> dict[str, Any]:  # fmt: skip
    """The plant's open-loop prediction of rows [a, b) of a log from its (smoothed) row a."""
    t = log.t
    s0 = start_state(
        *(smoothed(getattr(log, k), t)[a] for k in ("v", "omega", "wheel_l", "wheel_r"))
    )
    tau = np.ascontiguousarray(np.column_stack([log.tau_l, log.tau_r])[a : b - 1])
    seg = np.zeros(b - 1 - a, dtype=np.int64)
    out = drive(s0, tau, np.ascontiguousarray(log.dt[a : b - 1]), seg,
                surface_fields([surface]), vehicle.packed(), substeps)  # fmt: skip
    logged = np.stack(
        [getattr(log, k)[a + 1 : b] for k in ("v", "omega", "wheel_l", "wheel_r")], -1
    )
    err = out - logged
    rms = [float(np.sqrt(np.nanmean(err[:, i] ** 2))) for i in range(4)]
    return {
        "start": float(t[a]), "stop": float(t[b - 1]), "surface": surface.name,
        "time": t[a + 1 : b], "logged": logged, "predicted": out,
        "rms_error": dict(zip(("v", "omega", "wheel_l", "wheel_r"), rms, strict=True)),
        "rms_over_noise": dict(zip(("v", "omega", "wheel_l", "wheel_r"),
                                   (np.array(rms) / noise).tolist(), strict=True)),
    }  # fmt: skip


__all__ = ["FITTED", "HOLDOUT", "NOT_DETERMINED", "WINDOW", "Identified", "identify", "predict"]
