"""Replay a robot's log through a scenario's plant, and optionally through a controller.

Open loop: the log's torques drive the scenario's ``tyre`` plant (the identified robot of
``antislip identify``, or any scenario) from the log's state at the head of each piece
between gaps; the simulated and logged v, omega and wheel speeds are compared (RMS and
largest error, and the RMS over the log's noise). Closed loop (``controller``): the named
controller follows the log's velocity commands ``v_d, omega_d`` on the same plant from
the same start, through the compiled loop ([`antislip.loops.runner.closed_loop`][]), so
its torques and tracking can be set beside what the robot did.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from antislip.config.records import Scenario
from antislip.errors import AntislipInputError
from antislip.experiments.identify_guess import noise_levels, smoothed
from antislip.experiments.log_plant import OUTPUTS, drive, start_state
from antislip.experiments.robot_log import RobotLog
from antislip.loops.log import log_series
from antislip.loops.runner import closed_loop
from antislip.model.integrate import TYRE

_UNITS = {"v": "m/s", "omega": "rad/s", "wheel_l": "rad/s", "wheel_r": "rad/s"}


def _start(log: RobotLog, k: int) -> np.ndarray:
    t = log.t
    s0 = start_state(*(smoothed(getattr(log, n), t)[k] for n in OUTPUTS))
    for i, name in enumerate(("x", "y", "theta")):
        series = getattr(log, name)
        if series is not None and np.isfinite(series[k]):
            s0[i] = series[k]
    return s0


#: Default length [s] of each open-loop prediction of a replay (then it starts again from
#: the log's state): a plant driven open loop drifts from any robot, as every open-loop
#: integration does, and a wheel that breaks loose in one and not the other parts them for good.
HORIZON = 10.0


def _chunks(log: RobotLog, horizon: float) -> list[tuple[int, int]]:
    out = []
    for a, b in log.pieces():
        edges = np.arange(log.t[a], log.t[b - 1], horizon)
        cuts = [*np.searchsorted(log.t[a:b], edges).tolist(), b - a]
        for lo, hi in zip(cuts, cuts[1:], strict=False):
            if hi - lo >= 2:
                out.append((a + lo, a + hi))
    return out


def replay(
    log: RobotLog, scenario: Scenario, controller: str | None = None, horizon: float = HORIZON
) -> dict[str, Any]:
    """The log's torques through the scenario's plant; with ``controller``, its closed loop.

    Parameters
    ----------
    log : RobotLog
        The drive.
    scenario : Scenario
        The robot and its road (``plant.variant`` must be ``tyre``).
    controller : str, optional
        A controller name (``antislip run``'s names); needs the log's ``v_d, omega_d``.
    horizon : float
        Length [s] of each open-loop prediction; each starts from the log's state.

    Returns
    -------
    dict
        ``time``, ``logged`` and ``simulated`` (n, 4) arrays of (v, omega, wheel_l, wheel_r),
        ``metrics`` (per output: RMS, largest error, RMS over the log's noise) and, with a
        controller, ``controller`` (its time, v, omega, torques and tracking errors).
    """
    plant = scenario.plant_config()
    if plant.variant_code != TYRE:
        raise AntislipInputError(
            f"replay drives the tyre plant; the scenario's plant.variant is {plant.variant!r}"
        )
    if not (np.isfinite(horizon) and horizon > 0.0):
        raise AntislipInputError(f"--horizon {horizon!r}: must be a positive number of seconds")
    p = plant.params.packed()
    fields = np.ascontiguousarray(plant.road.arrays[None, :])
    logged = np.stack([getattr(log, n) for n in OUTPUTS], axis=-1)
    sim = np.full_like(logged, np.nan)
    tau = np.column_stack([log.tau_l, log.tau_r])
    chunks = _chunks(log, horizon)
    for a, b in chunks:
        sim[a] = logged[a]
        seg = np.zeros(b - 1 - a, dtype=np.int64)
        sim[a + 1 : b] = drive(
            _start(log, a), np.ascontiguousarray(tau[a : b - 1]),
            np.ascontiguousarray(log.dt[a : b - 1]), seg, fields, p, plant.substeps,
        )  # fmt: skip
    noise = noise_levels(log)
    err = sim - logged
    metrics: dict[str, Any] = {}
    for i, name in enumerate(OUTPUTS):
        e = err[:, i][np.isfinite(err[:, i])]
        rms = float(np.sqrt(np.mean(e**2))) if e.size else float("nan")
        metrics[name] = {
            "rms_error": rms, "max_abs_error": float(np.max(np.abs(e))) if e.size else None,
            "noise": float(noise[i]), "rms_over_noise": rms / float(noise[i]),
        }  # fmt: skip
    diverged = bool(np.any(np.isnan(sim) & np.isfinite(logged)))
    out: dict[str, Any] = {
        "time": log.t, "logged": logged, "simulated": sim, "metrics": metrics,
        "pieces": len(chunks), "horizon": horizon, "diverged": diverged,
    }  # fmt: skip
    if controller is not None:
        out["controller"] = _closed_loop(log, plant, controller)
    return out


def _closed_loop(log: RobotLog, plant: Any, name: str) -> dict[str, Any]:
    if log.v_d is None or log.omega_d is None:
        raise AntislipInputError(
            f"{log.source}: --controller follows the log's commands; the log has no columns"
            " v_d, omega_d"
        )
    n = max(int(round((log.t[-1] - log.t[0]) / plant.T)), 1)
    grid = log.t[0] + np.arange(n) * plant.T
    k = np.clip(np.searchsorted(log.t, grid + 1e-9 * plant.T, side="right") - 1, 0, len(log) - 1)
    commands = np.column_stack([log.v_d[k], log.omega_d[k]])
    s0 = _start(log, 0)[:5]
    run = closed_loop(name, plant, n, commands=commands, state0=s0, learn=True)
    series = log_series(run.log, ("time", "v", "omega", "v_d", "omega_d", "tau_l", "tau_r"))
    t = series["time"] + log.t[0]
    ev = series["v"] - series["v_d"]
    ew = series["omega"] - series["omega_d"]
    logged_ev = log.v - log.v_d
    logged_ew = log.omega - log.omega_d
    return {
        "name": name, "time": t, "v": series["v"], "omega": series["omega"],
        "tau_l": series["tau_l"], "tau_r": series["tau_r"], "diverged": run.status >= 0,
        "rms_v_error": float(np.sqrt(np.mean(ev**2))),
        "rms_omega_error": float(np.sqrt(np.mean(ew**2))),
        "logged_rms_v_error": float(np.sqrt(np.nanmean(logged_ev**2))),
        "logged_rms_omega_error": float(np.sqrt(np.nanmean(logged_ew**2))),
        "max_abs_torque": float(np.max(np.abs(np.r_[series["tau_l"], series["tau_r"]]))),
        "logged_max_abs_torque": float(np.max(np.abs(np.r_[log.tau_l, log.tau_r]))),
    }  # fmt: skip


def replay_figure(result: dict[str, Any], log: RobotLog) -> Figure:
    """Logged against simulated v, omega and wheel speeds (and the controller's run)."""
    fig = Figure(figsize=(9.0, 9.0), layout="constrained")
    axes = fig.subplots(5, 1, sharex=True)
    t = result["time"]
    ctl = result.get("controller")
    for i, (ax, name) in enumerate(zip(axes[:4], OUTPUTS, strict=True)):
        ax.plot(t, result["logged"][:, i], lw=0.6, label="logged")
        ax.plot(t, result["simulated"][:, i], lw=0.9, label="plant, logged torques")
        if ctl is not None and name in ("v", "omega"):
            ax.plot(ctl["time"], ctl[name], lw=0.9, label=f"{ctl['name']}, logged commands")
        m = result["metrics"][name]
        ax.set_ylabel(f"{name} [{_UNITS[name]}]")
        ax.set_title(f"{name}: RMS error {m['rms_error']:.3g} ({m['rms_over_noise']:.2f} x noise)",
                     fontsize=9)  # fmt: skip
    axes[0].legend(fontsize=8)
    axes[4].plot(t, log.tau_l, lw=0.6, label="tau_l logged")
    axes[4].plot(t, log.tau_r, lw=0.6, label="tau_r logged")
    if ctl is not None:
        axes[4].plot(ctl["time"], ctl["tau_l"], lw=0.8, label=f"tau_l {ctl['name']}")
        axes[4].plot(ctl["time"], ctl["tau_r"], lw=0.8, label=f"tau_r {ctl['name']}")
    axes[4].set_ylabel("torque [N m]")
    axes[4].set_xlabel("t [s]")
    axes[4].legend(fontsize=8)
    return fig


__all__ = ["HORIZON", "replay", "replay_figure"]
