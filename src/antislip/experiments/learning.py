"""Simulation 1 of Section 4.1: the adaptive critic learning velocity control from scratch.

The closed loop (plant step + the eight steps of learning) is one compiled kernel,
:func:`velocity_learning_loop`, driven by a sequence of velocity commands; each of its
instants is one :func:`antislip.loops.step.closed_loop_step`, faults included.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from antislip import _validate
from antislip.control.baselines import fuzzy_rule_base
from antislip.control.dhp import N_DIAG, S_WA, S_WV
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.fuzzy import RuleBaseArrays
from antislip.control.networks import N_WEIGHTS
from antislip.errors import AntislipInputError
from antislip.io import write_json, write_npz
from antislip.loops.faults import NO_FAULTS, Faults
from antislip.loops.step import STATUS_OK, VC_DHP, closed_loop_step, diverged
from antislip.model.plant import PlantConfig

# Columns of the per-step log.
L_T, L_V, L_W, L_VD, L_WD, L_TL, L_TR, L_U = range(8)
N_LOG = 8
LOG_NAMES = ("time", "v", "omega", "v_d", "omega_d", "tau_l", "tau_r", "utility")

#: Success criterion of Simulation 1 (issue 3): both RMS errors after step 3000 at most this.
SUCCESS_RMS = 0.02
#: Steps from which the "after learning" RMS errors are taken (the paper's 3000).
SETTLE_FROM = 3000
#: weights_settled_step: first step after which no action weight moves more than
#: SETTLE_TOL within any later window of SETTLE_WINDOW steps.
SETTLE_WINDOW = 500
SETTLE_TOL = 0.05


def simulation1_commands(n: int, T: float = 0.01, k0: int = 0) -> np.ndarray:
    """Velocity commands of Simulation 1 at steps k0 .. k0+n-1.

    v_d = 2 sin(pi k T / 600), omega_d = 1.5 cos(pi k T / 1200) (k T in seconds, as printed).
    """
    t = (np.arange(n) + k0) * T
    return np.stack([2.0 * np.sin(np.pi * t / 600.0), 1.5 * np.cos(np.pi * t / 1200.0)], axis=1)


@njit(cache=True)
def velocity_learning_loop(
    s: np.ndarray,
    commands: np.ndarray,
    st: np.ndarray,
    cfg: np.ndarray,
    p: np.ndarray,
    p_lost: np.ndarray,
    faults: np.ndarray,
    noise: np.ndarray,
    rb: RuleBaseArrays,
    variant: int,
    field_arrays: Any,
    T: float,
    substeps: int,
    disturbance: np.ndarray,
    learn: bool,
    k0: int,
    log: np.ndarray,
    wlog: np.ndarray,
    decimation: int,
) -> int:
    """Run the closed loop for ``len(commands)`` steps; returns STATUS_OK or the diverged step.

    ``s`` (plant) and ``st`` (controller) are advanced in place. Row k of ``log`` holds the
    true R(k), the command, the torques the plant received over step ``k0 + k`` and U(k)
    as the controller saw it; every ``decimation``-th step (counted from 0 in absolute
    steps) the action and verification weights go to ``wlog``. ``p_lost``, ``faults`` and
    ``noise`` are the fault injection of :mod:`antislip.loops.faults` (``rb`` is unused by the
    adaptive critic but part of the shared step's signature). On divergence the rows up to
    the failing step are kept.
    """
    diag = np.zeros(N_DIAG)
    n = commands.shape[0]
    for k in range(n):
        kk = k0 + k
        t = kk * T
        vd = commands[k, 0]
        wd = commands[k, 1]
        log[k, L_T] = t
        log[k, L_V] = s[3]
        log[k, L_W] = s[4]
        log[k, L_VD] = vd
        log[k, L_WD] = wd
        tl, tr = closed_loop_step(
            s, t, vd, wd, VC_DHP, st, cfg, rb, learn, diag, noise[k, 0], noise[k, 1], faults,
            p, p_lost, disturbance[k, 0], disturbance[k, 1], variant, field_arrays, T, substeps,
        )  # fmt: skip
        log[k, L_TL] = tl
        log[k, L_TR] = tr
        log[k, L_U] = diag[0]
        if kk % decimation == 0:
            row = kk // decimation - (k0 + decimation - 1) // decimation
            if 0 <= row < wlog.shape[0]:
                wlog[row, : 2 * N_WEIGHTS] = st[S_WA : S_WV + N_WEIGHTS]
        if diverged(s, VC_DHP, st):
            return kk
    return STATUS_OK


@dataclass(frozen=True)
class LearningRun:
    """Result of a Simulation-1 style run: series, weights history, metrics, settings."""

    series: dict[str, np.ndarray]
    weight_steps: np.ndarray
    action_weights: np.ndarray
    verification_weights: np.ndarray
    final_plant_state: np.ndarray
    metrics: dict[str, Any]
    config: dict[str, Any] = field(default_factory=dict)

    @property
    def status(self) -> str:
        """ "ok" or "diverged at step k"."""
        return str(self.metrics["status"])

    def save(self, folder: str | os.PathLike[str]) -> dict[str, Path]:
        """Write run.npz and metrics.json into ``folder`` (atomic files)."""
        out = Path(folder)
        arrays = dict(self.series)
        arrays.update(
            weight_steps=self.weight_steps,
            action_weights=self.action_weights,
            verification_weights=self.verification_weights,
            final_plant_state=self.final_plant_state,
        )
        return {
            "run": write_npz(out / "run.npz", arrays),
            "metrics": write_json(out / "metrics.json", {**self.metrics, "config": self.config}),
        }


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def weights_settled_step(
    steps: np.ndarray, weights: np.ndarray, window: int = SETTLE_WINDOW, tol: float = SETTLE_TOL
) -> int | None:
    """First logged step after which no weight moves more than ``tol`` in any later window.

    ``weights`` is (n_logged, n_weights) sampled at evenly spaced ``steps``. The range
    (max - min) of every weight over each full window [t, t + window] (at least two
    samples, however sparse the log) is compared with ``tol``; the answer is the first
    logged step after the last window that exceeded it, or None if no full window starts
    there (not settled within the run). A record shorter than one window is judged by its
    whole range.
    """
    n = steps.shape[0]
    if n == 0:
        return None
    spacing = int(steps[1] - steps[0]) if n > 1 else 1
    if n > 1 and not np.all(np.diff(steps) == spacing):
        raise AntislipInputError("weights_settled_step needs evenly spaced steps")
    # Rows after t inside [t, t + window]; at least one, so that a window always compares two
    # samples even when the log is sparser than the window.
    rows = max(1, window // spacing)
    if n <= rows:
        ranges = np.ptp(weights, axis=0).max(keepdims=True)
    else:
        view = np.lib.stride_tricks.sliding_window_view(weights, rows + 1, axis=0)
        ranges = (view.max(axis=-1) - view.min(axis=-1)).max(axis=-1)
    bad = np.flatnonzero(ranges > tol)
    if bad.size == 0:
        return int(steps[0])
    first_quiet = int(bad[-1]) + 1
    if first_quiet >= ranges.size:
        return None
    return int(steps[first_quiet])


def learning_metrics(
    series: dict[str, np.ndarray],
    status: str,
    seed: int,
    weight_steps: np.ndarray,
    action_weights: np.ndarray,
) -> dict[str, Any]:
    """Metrics of a Simulation-1 run (see module constants for the definitions)."""
    ev = series["v"] - series["v_d"]
    ew = series["omega"] - series["omega_d"]
    settled = weights_settled_step(weight_steps, action_weights)
    m: dict[str, Any] = {
        "status": status,
        "seed": seed,
        "steps": int(ev.size),
        "rms_v_error": _rms(ev[SETTLE_FROM:]),
        "rms_omega_error": _rms(ew[SETTLE_FROM:]),
        "rms_v_error_first_1000": _rms(ev[:1000]),
        "rms_omega_error_first_1000": _rms(ew[:1000]),
        "max_abs_v_error_after_3000": float(np.max(np.abs(ev[SETTLE_FROM:])))
        if ev.size > SETTLE_FROM
        else None,
        "max_abs_omega_error_after_3000": float(np.max(np.abs(ew[SETTLE_FROM:])))
        if ew.size > SETTLE_FROM
        else None,
        "weights_settled_step": settled,
        "weights_settled_definition": (
            f"first step after which no action-network weight moves more than {SETTLE_TOL} "
            f"within any later {SETTLE_WINDOW}-step window (null: not settled)"
        ),
        "success_criterion": (
            f"status ok and both RMS errors over steps {SETTLE_FROM}.. at most {SUCCESS_RMS}"
        ),
    }
    for key in (
        "rms_v_error",
        "rms_omega_error",
        "rms_v_error_first_1000",
        "rms_omega_error_first_1000",
    ):
        if not np.isfinite(m[key]):
            m[key] = None
    m["success"] = bool(
        status == "ok"
        and m["rms_v_error"] is not None
        and m["rms_omega_error"] is not None
        and m["rms_v_error"] <= SUCCESS_RMS
        and m["rms_omega_error"] <= SUCCESS_RMS
    )
    return m


def run_learning(
    controller: DHPController,
    commands: np.ndarray,
    plant: PlantConfig | None = None,
    state0: np.ndarray | None = None,
    *,
    learn: bool = True,
    k0: int = 0,
    decimation: int = 10,
    faults: Faults = NO_FAULTS,
) -> LearningRun:
    """Drive ``controller`` in closed loop with velocity ``commands`` (N x 2) from step ``k0``.

    The controller's state is advanced in place, so a run can be continued by another call
    with the returned ``final_plant_state`` and ``k0 + N`` (fault noise continues too).
    ``faults`` injects sensor, actuator and grip faults (:mod:`antislip.loops.faults`).
    """
    cfg_plant = plant or PlantConfig(params=controller.params, T=controller.T)
    cmd = _validate.finite_array("commands", commands, (2,))
    if cmd.ndim != 2 or cmd.shape[0] < 1:
        raise AntislipInputError(f"commands must have shape (N, 2) with N >= 1; got {cmd.shape}")
    decimation = _validate.positive_int("decimation", decimation)
    s = (
        np.zeros(5)
        if state0 is None
        else _validate.finite_array("initial state", state0, (5,)).copy()
    )
    n = cmd.shape[0]
    log = np.full((n, N_LOG), np.nan)
    first = (k0 + decimation - 1) // decimation
    last = (k0 + n - 1) // decimation
    wlog = np.full((max(0, last - first + 1), 2 * N_WEIGHTS), np.nan)
    dist = cfg_plant.disturbance_sequence(k0 + n)[k0:]
    pc = cfg_plant
    p = pc.params.packed()
    code = velocity_learning_loop(
        s, cmd, controller.state, controller._cfg, p, faults.plant_params_after_loss(p),
        faults.packed(), faults.noise(n, k0), fuzzy_rule_base().arrays, pc.variant_code,
        pc.road.arrays, pc.T, pc.substeps, dist, learn, k0, log, wlog, decimation,
    )  # fmt: skip
    if code == STATUS_OK:
        status, n_done = "ok", n
    else:
        status, n_done = f"diverged at step {code}", code - k0 + 1
    series = {name: log[:n_done, i].copy() for i, name in enumerate(LOG_NAMES)}
    wsteps = np.arange(first, last + 1) * decimation
    keep = wsteps < k0 + n_done
    wlog = wlog[keep]
    wsteps = wsteps[keep]
    metrics = learning_metrics(series, status, controller.seed, wsteps, wlog[:, :N_WEIGHTS])
    return LearningRun(
        series=series,
        weight_steps=wsteps,
        action_weights=wlog[:, :N_WEIGHTS],
        verification_weights=wlog[:, N_WEIGHTS:],
        final_plant_state=s,
        metrics=metrics,
        config={
            "settings": controller.settings.to_dict(),
            "vehicle": controller.params.to_dict(),
            "T": cfg_plant.T,
            "substeps": cfg_plant.substeps,
            "variant": cfg_plant.variant,
            "faults": faults.to_dict(),
            "road": cfg_plant.road.to_dict(),
            "seed": controller.seed,
            "k0": k0,
            "decimation": decimation,
        },
    )


def simulation1(
    seed: int = 0,
    steps: int = 10_000,
    settings: DHPSettings | None = None,
    plant: PlantConfig | None = None,
    decimation: int = 10,
) -> tuple[DHPController, LearningRun]:
    """Simulation 1 as in Section 4.1 (docs/reading-decisions.md): learning from scratch."""
    pc = plant or PlantConfig()
    ctrl = DHPController(settings or DHPSettings(), pc.params, pc.T, seed)
    steps = _validate.positive_int("steps", steps)
    run = run_learning(ctrl, simulation1_commands(steps, pc.T), pc, decimation=decimation)
    return ctrl, run
