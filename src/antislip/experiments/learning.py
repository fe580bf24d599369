"""Simulation 1 of Section 4.1: the adaptive critic learning velocity control from scratch.

A learning run is the velocity loop alone (no posture controller) on a sequence of
velocity commands, through the one loop kernel of [`antislip.loops.kernel`][] with the
adaptive critic learning at every instant (the eight steps of Section 3.2), faults
included. [`run_learning`][] returns a [`RunResult`][antislip.result.RunResult].
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from antislip import _validate
from antislip.control.dhp_controller import DHPController, DHPSettings, guard_metrics
from antislip.control.networks import N_WEIGHTS
from antislip.control.spec import dhp_controller_spec
from antislip.errors import AntislipInputError
from antislip.loops.faults import NO_FAULTS, Faults
from antislip.loops.kernel import EARLY_STEPS, SETTLE_TOL, SETTLE_WINDOW
from antislip.loops.log import WHEEL_SERIES, log_series
from antislip.loops.runner import closed_loop
from antislip.loops.step import STATUS_OK
from antislip.loops.stream import ErrorSums, SettleTracker
from antislip.model.plant import PlantConfig
from antislip.result import RunResult, status_of, status_text_of

#: The series a learning run's ``run.npz`` holds (the file format of ``antislip learn``).
LEARNING_SERIES = (
    "time", "v", "omega", "v_d", "omega_d", "tau_l", "tau_r", "utility", *WHEEL_SERIES,
)  # fmt: skip
#: The arrays beside them.
LEARNING_EXTRAS = ("weight_steps", "action_weights", "verification_weights", "final_plant_state")
#: A learning run is a :class:`~antislip.result.RunResult` of kind "learning".
LearningRun = RunResult

#: Success criterion of Simulation 1 (issue 3): both RMS errors after step 3000 at most this.
SUCCESS_RMS = 0.02
#: Steps from which the "after learning" RMS errors are taken (the paper's 3000).
SETTLE_FROM = 3000


#: Memory of one learning step [bytes]: about 380 in the run (tracemalloc, 1e5-4e5 steps)
#: and what the result files copy; 10^7 steps were measured at 6 GB of resident memory.
LEARN_BYTES_PER_STEP = 600


def check_learning_budget(steps: int) -> None:
    """Refuse a learning run of ``steps`` steps that will not fit (memory or time)."""
    _validate.check_budget(
        f"learning: {steps} steps",
        steps * LEARN_BYTES_PER_STEP,
        steps,
        "give fewer steps (a learned controller can go on from its saved weights)",
    )


def simulation1_commands(n: int, T: float = 0.01, k0: int = 0) -> np.ndarray:
    """Velocity commands of Simulation 1 at steps k0 .. k0+n-1.

    v_d = 2 sin(pi k T / 600), omega_d = 1.5 cos(pi k T / 1200) (k T in seconds, as printed).
    """
    t = (np.arange(n) + k0) * T
    return np.stack([2.0 * np.sin(np.pi * t / 600.0), 1.5 * np.cos(np.pi * t / 1200.0)], axis=1)


def _spacing(steps: np.ndarray) -> int:
    """The steps between the samples of a weight log (1 for one sample); one line if uneven."""
    spacing = int(steps[1] - steps[0]) if steps.shape[0] > 1 else 1
    if steps.shape[0] > 1 and not np.all(np.diff(steps) == spacing):
        raise AntislipInputError("weights_settled_step needs evenly spaced steps")
    return spacing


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
    spacing = _spacing(steps)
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
    sums = ErrorSums(SETTLE_FROM, EARLY_STEPS)
    ev = series["v"] - series["v_d"]
    sums.add(0, ev, series["omega"] - series["omega_d"])
    return metrics_from_sums(sums, _settled(weight_steps, action_weights), status, seed, ev.size)


def _settled(steps: np.ndarray, weights: np.ndarray) -> int | None:
    """The settling step of a whole weight log, by the streamed runs' own accumulator
    ([`SettleTracker`][antislip.loops.stream.SettleTracker] fed in one piece):
    [`weights_settled_step`][] is the same definition written on the whole log, which the
    tests hold it to."""
    if steps.shape[0] == 0:
        return None
    tracker = SettleTracker(_spacing(steps), weights.shape[1])
    tracker.feed(steps, np.asarray(weights, dtype=np.float64))
    return tracker.settled_step()


def succeeded(status: np.ndarray, rms_v: np.ndarray, rms_omega: np.ndarray) -> np.ndarray:
    """The Simulation-1 success criterion, elementwise: the run ended ok (`STATUS_OK`) and
    both RMS errors are at most `SUCCESS_RMS` (a nan RMS, no such step: failed).

    The one definition of ``success``: a learning run's metrics and a batch's rows."""
    with np.errstate(invalid="ignore"):
        return (status == STATUS_OK) & (rms_v <= SUCCESS_RMS) & (rms_omega <= SUCCESS_RMS)


def metrics_from_sums(
    sums: ErrorSums, settled: int | None, status: str, seed: int, steps: int
) -> dict[str, Any]:
    """The metrics of [`learning_metrics`][] from a run's error sums and settling step.

    The one definition of the metrics, for a run held in memory and for one streamed to
    disk chunk by chunk ([`antislip.experiments.longrun`][]).
    """
    max_v, max_w = sums.max_after()
    m: dict[str, Any] = {
        "status": status,
        "seed": seed,
        "steps": steps,
        **sums.rms(),
        "max_abs_v_error_after_3000": max_v,
        "max_abs_omega_error_after_3000": max_w,
        "weights_settled_step": settled,
        "weights_settled_definition": (
            f"first step after which no action-network weight moves more than {SETTLE_TOL} "
            f"within any later {SETTLE_WINDOW}-step window (null: not settled)"
        ),
        "success_criterion": (
            f"status ok and both RMS errors over steps {SETTLE_FROM}.. at most {SUCCESS_RMS}"
        ),
    }
    rms_v, rms_w = (math.nan if m[k] is None else m[k] for k in ("rms_v_error", "rms_omega_error"))
    code = STATUS_OK if status == "ok" else 0  # any step: not ok
    m["success"] = bool(succeeded(np.asarray(code), np.asarray(rms_v), np.asarray(rms_w)))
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
) -> RunResult:
    """Drive ``controller`` in closed loop with velocity ``commands`` (N x 2) from step ``k0``.

    The controller's state is advanced in place, so a run can be continued by another call
    with the returned ``final_plant_state`` and ``k0 + N`` (fault noise continues too).
    ``faults`` injects sensor, actuator and grip faults ([`antislip.loops.faults`][]).
    """
    cfg_plant = plant or PlantConfig(params=controller.params, T=controller.T)
    cmd = _validate.finite_array("commands", commands, (2,))
    if cmd.ndim != 2 or cmd.shape[0] < 1:
        raise AntislipInputError(f"commands must have shape (N, 2) with N >= 1; got {cmd.shape}")
    decimation = _validate.integer("decimation", decimation, 1, _validate.MAX_RUN_STEPS)
    check_learning_budget(cmd.shape[0])
    out = closed_loop(
        dhp_controller_spec(controller),
        cfg_plant,
        cmd.shape[0],
        commands=cmd,
        faults=faults,
        k0=k0,
        state0=state0,  # 5 entries, or the variant's whole state (closed_loop checks it)
        controller_state=controller.state,
        weight_decimation=decimation,
        learn=learn,
    )
    status, diverged_at = status_of(out.status)
    series = log_series(out.log)
    action = out.weights[:, :N_WEIGHTS]
    metrics = learning_metrics(
        series, status_text_of(out.status), controller.seed, out.weight_steps, action
    )
    metrics.update(guard_metrics(controller))
    return RunResult(
        kind="learning",
        series=series,
        status=status,
        diverged_at=diverged_at,
        settings={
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
        seed=controller.seed,
        metrics=metrics,
        extras={
            "weight_steps": out.weight_steps,
            "action_weights": action,
            "verification_weights": out.weights[:, N_WEIGHTS:],
            "final_plant_state": out.final_state,
        },
    )


def simulation1(
    seed: int = 0,
    steps: int = 10_000,
    settings: DHPSettings | None = None,
    plant: PlantConfig | None = None,
    decimation: int = 10,
) -> tuple[DHPController, RunResult]:
    """Simulation 1 as in Section 4.1 (docs/reading-decisions.md): learning from scratch."""
    pc = plant or PlantConfig()
    ctrl = DHPController(settings or DHPSettings(), pc.params, pc.T, seed)
    steps = _validate.integer("steps", steps, 1, _validate.MAX_RUN_STEPS)
    check_learning_budget(steps)
    run = run_learning(ctrl, simulation1_commands(steps, pc.T), pc, decimation=decimation)
    return ctrl, run
