"""Many independent closed-loop runs in one compiled call, spread over the cores.

A batch is a list of :class:`BatchRun` records, any mix of seeds, roads, slip variants,
vehicles, controllers (DHP, fuzzy, PI) and controller settings, each either

* ``task="simulation1"``: the velocity loop alone on the commands of Simulation 1
  (:func:`~antislip.experiments.learning.simulation1_commands`), as
  :func:`~antislip.experiments.learning.run_learning` runs it, or
* ``task="tracking"``: the path -> posture -> velocity -> plant cascade of Section 4, as
  :func:`antislip.experiments.tracking.track` runs it.

:func:`run_batch` packs a chunk of runs into arrays (one row per run, rows padded to the
longest), and :func:`batch_kernel` runs the rows with ``prange``. Runs share nothing mutable,
so every run is bit-identical to the same run done alone, whatever the thread count. A run
keeps per-run summaries (columns ``S_*``), accumulated step by step in the kernel; its full
log (the columns of :data:`antislip.experiments.tracking.LOG_COLUMNS`) only if asked (``keep_log``).
Memory is O(runs x summary columns) plus one chunk's inputs, not O(runs x steps).

A run stops at the first step after which a state or DHP weight is non-finite or |v|,
|omega| exceed the bounds of :mod:`antislip.loops.step`; its status is that step, and the
other runs go on.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np
from numba import njit, prange

from antislip import _validate
from antislip.control.baselines import fuzzy_rule_base
from antislip.control.dhp import N_DIAG, S_WA
from antislip.control.dhp_controller import DHPSettings, initial_state
from antislip.control.fuzzy import RuleBaseArrays
from antislip.control.networks import N_WEIGHTS
from antislip.control.path import PathParams, reference_at_time
from antislip.control.posture import PostureParams, posture_command, posture_rule_base
from antislip.errors import AntislipInputError
from antislip.experiments.learning import (
    SETTLE_FROM,
    SETTLE_TOL,
    SETTLE_WINDOW,
    STATUS_OK,
    SUCCESS_RMS,
    simulation1_commands,
)
from antislip.experiments.tracking import (
    L_TL,
    L_TR,
    N_LOG,
    VC_DHP,
    TrackingConfig,
    VelocityControllerSpec,
    _log_row,
)
from antislip.loops.faults import NO_FAULTS, Faults
from antislip.loops.step import closed_loop_step, diverged, plant_params_at
from antislip.model.integrate import anti_slip_factors
from antislip.model.params import VehicleParams
from antislip.model.plant import PlantConfig

TASKS = ("simulation1", "tracking")
TASK_SIM1, TASK_TRACKING = 0, 1

# Integer spec columns of a run.
I_TASK, I_CODE, I_VARIANT, I_SUBSTEPS, I_STEPS, I_CMD, I_LOG, I_REF, I_REFLEN, I_DEC = range(10)
N_ISPEC = 10

#: Weights are sampled for the settling step every DECIMATION steps (run_learning's default).
DECIMATION = 10

# Summary columns. Simulation 1: errors over steps SETTLE_FROM.. and the first 1000 steps,
# the weights' settling step (-1: not settled; nan: not a DHP run). Tracking: errors over
# the whole run, path deviation, distance to the reference trajectory (nan: none given).
(
    S_STATUS, S_STEPS, S_SSE_V, S_SSE_W, S_N_ERR, S_SSE_V1000, S_SSE_W1000, S_MAX_V, S_MAX_W,
    S_SETTLED, S_MAX_DEV, S_MAX_DIST, S_X_END, S_Y_END, S_MAX_TAU,
) = range(15)  # fmt: skip
N_SUMMARY = 15


# --- kernels -------------------------------------------------------------------------------


@njit(cache=True)
def distance_to_path(x: float, y: float, pa: np.ndarray) -> float:
    """Distance [m] from (x, y) to the (infinitely extended) reference path of ``pa``."""
    l1, rad = pa[0], pa[1]
    d1 = abs(y) if x <= l1 else math.hypot(x - l1, y)
    d2 = abs(math.hypot(x - l1, y - rad) - rad) if (x >= l1 and y <= rad) else math.inf
    d3 = abs(x - l1 - rad) if y >= rad else math.hypot(x - l1 - rad, y - rad)
    return min(d1, min(d2, d3))


@njit(cache=True)
def _window_range(ring: np.ndarray, count: int) -> float:
    """Largest (max - min) over the weights of the first ``count`` rows of ``ring``."""
    worst = 0.0
    for j in range(ring.shape[1]):
        lo = ring[0, j]
        hi = lo
        for r in range(1, count):
            w = ring[r, j]
            lo = min(lo, w)
            hi = max(hi, w)
        worst = max(worst, hi - lo)
    return worst


@njit(cache=True)
def run_one(
    ispec: np.ndarray,
    T: float,
    s: np.ndarray,
    cstate: np.ndarray,
    cparams: np.ndarray,
    vrb: RuleBaseArrays,
    p: np.ndarray,
    field_arrays: np.ndarray,
    commands: np.ndarray,
    pa: np.ndarray,
    pp: np.ndarray,
    prb: RuleBaseArrays,
    ref: np.ndarray,
    p_lost: np.ndarray,
    faults: np.ndarray,
    log: np.ndarray,
    out: np.ndarray,
) -> None:
    """One run of a batch (``s``, ``cstate`` in place; summaries into ``out``, see ``S_*``).

    ``ref`` is the (x, y) trajectory the tracking distance is measured against (0 rows:
    none); ``log`` gets the full log if it has rows.
    """
    task = ispec[I_TASK]
    code = ispec[I_CODE]
    variant = ispec[I_VARIANT]
    substeps = ispec[I_SUBSTEPS]
    n = ispec[I_STEPS]
    dec = ispec[I_DEC]
    keep = log.shape[0] > 0
    n_ref = ref.shape[0]
    diag = np.zeros(N_DIAG)
    out[:] = 0.0
    out[S_STATUS] = STATUS_OK
    out[S_SETTLED] = np.nan
    out[S_MAX_DIST] = np.nan if n_ref == 0 else 0.0
    out[S_MAX_DEV] = np.nan if task == TASK_SIM1 else 0.0
    # Settling of the action weights (learn.weights_settled_step, computed on line): a ring
    # of the last `rows + 1` samples; a window is judged when its last sample arrives.
    settle = task == TASK_SIM1 and code == VC_DHP
    rows = max(1, SETTLE_WINDOW // dec)  # as learn.weights_settled_step
    ring = np.empty((rows + 1 if settle else 1, N_WEIGHTS))
    n_logged = 0
    last_bad = -1
    for k in range(n):
        x, y, v, w = s[0], s[1], s[3], s[4]
        if task == TASK_SIM1:
            vd = commands[k, 0]
            wd = commands[k, 1]
            ex = 0.0
            ey = 0.0
        else:
            vd, wd, ex, ey = posture_command(x, y, s[2], k * T, pa, pp, prb)
        if keep:
            pk = plant_params_at(k * T, faults, p, p_lost)
            rl, rr, _, _ = anti_slip_factors(x, y, s[2], v, w, pk, field_arrays)
            if task == TASK_SIM1:
                xr, yr = 0.0, 0.0
            else:
                xr, yr, _, _, _ = reference_at_time(k * T, pa)
            _log_row(log, k, k * T, s, vd, wd, 0.0, 0.0, rl, rr, xr, yr, ex, ey)
        tl, tr = closed_loop_step(
            s, k * T, vd, wd, code, cstate, cparams, vrb, True, diag, 0.0, 0.0, faults, p,
            p_lost, 0.0, 0.0, variant, field_arrays, T, substeps,
        )  # fmt: skip
        ev = v - vd
        ew = w - wd
        if task == TASK_SIM1:
            if k >= SETTLE_FROM:
                out[S_SSE_V] += ev * ev
                out[S_SSE_W] += ew * ew
                out[S_N_ERR] += 1.0
                out[S_MAX_V] = max(out[S_MAX_V], abs(ev))
                out[S_MAX_W] = max(out[S_MAX_W], abs(ew))
            if k < 1000:
                out[S_SSE_V1000] += ev * ev
                out[S_SSE_W1000] += ew * ew
            if settle and k % dec == 0:
                ring[n_logged % (rows + 1)] = cstate[S_WA : S_WA + N_WEIGHTS]
                if n_logged >= rows and _window_range(ring, rows + 1) > SETTLE_TOL:
                    last_bad = n_logged - rows
                n_logged += 1
        else:
            out[S_SSE_V] += ev * ev
            out[S_SSE_W] += ew * ew
            out[S_N_ERR] += 1.0
            out[S_MAX_V] = max(out[S_MAX_V], abs(ev))
            out[S_MAX_W] = max(out[S_MAX_W], abs(ew))
            out[S_MAX_DEV] = max(out[S_MAX_DEV], distance_to_path(x, y, pa))
            if k < n_ref:
                out[S_MAX_DIST] = max(out[S_MAX_DIST], math.hypot(x - ref[k, 0], y - ref[k, 1]))
        out[S_MAX_TAU] = max(out[S_MAX_TAU], max(abs(tl), abs(tr)))
        out[S_X_END] = x
        out[S_Y_END] = y
        out[S_STEPS] = k + 1
        if keep:
            log[k, L_TL] = tl
            log[k, L_TR] = tr
        if diverged(s, code, cstate):
            out[S_STATUS] = k
            break
    if settle:
        if n_logged == 0:
            out[S_SETTLED] = -1.0
        elif n_logged <= rows:  # shorter than one window: judged by its whole range
            out[S_SETTLED] = -1.0 if _window_range(ring, n_logged) > SETTLE_TOL else 0.0
        else:
            first_quiet = last_bad + 1
            out[S_SETTLED] = -1.0 if first_quiet >= n_logged - rows else first_quiet * dec


@njit(cache=True, parallel=True)
def batch_kernel(
    ispec: np.ndarray,
    T: np.ndarray,
    states: np.ndarray,
    cstates: np.ndarray,
    cparams: np.ndarray,
    vrb: RuleBaseArrays,
    vparams: np.ndarray,
    fields: np.ndarray,
    commands: np.ndarray,
    pa: np.ndarray,
    pp: np.ndarray,
    prb: RuleBaseArrays,
    refs: np.ndarray,
    vparams_lost: np.ndarray,
    faults: np.ndarray,
    logs: np.ndarray,
    out: np.ndarray,
) -> None:
    """Run the rows of a packed batch in parallel (see :func:`run_one` for one row).

    ``commands[ispec[i, I_CMD]]``, ``refs[ispec[i, I_REF]]`` and ``logs[ispec[i, I_LOG]]``
    belong to run i (index -1: none).
    """
    no_ref = np.zeros((0, 2))
    no_log = np.zeros((0, N_LOG))
    for i in prange(ispec.shape[0]):
        r = ispec[i, I_REF]
        g = ispec[i, I_LOG]
        m = ispec[i, I_REFLEN]
        run_one(
            ispec[i], T[i], states[i], cstates[i], cparams[i], vrb, vparams[i], fields[i],
            commands[ispec[i, I_CMD]], pa, pp, prb, refs[r, :m] if r >= 0 else no_ref,
            vparams_lost[i], faults[i], logs[g, : ispec[i, I_STEPS]] if g >= 0 else no_log,
            out[i],
        )  # fmt: skip


# --- Python layer ----------------------------------------------------------------------------


def dhp_controller(
    settings: DHPSettings | None = None,
    seed: int = 0,
    params: VehicleParams | None = None,
    T: float = 0.01,
) -> VelocityControllerSpec:
    """Spec of a fresh DHP controller: weights from ``seed`` (as :class:`DHPController`)."""
    st = settings or DHPSettings()
    return VelocityControllerSpec(
        "dhp", VC_DHP, st.packed(), initial_state(st, params or VehicleParams(), T, int(seed))
    )


@dataclass(frozen=True)
class BatchRun:
    """One closed-loop run of a batch.

    Parameters
    ----------
    controller : VelocityControllerSpec
        The velocity controller and its initial state (copied; e.g. :func:`dhp_controller`).
    plant : PlantConfig
        Robot, slip variant, road, T, substeps. No disturbance (batches run without one).
    task : {"simulation1", "tracking"}
        The velocity loop on Simulation 1's commands, or the tracking cascade.
    steps : int, optional
        Sampling intervals; default 10 000 for Simulation 1, the tracking config's
        ``n_steps`` for tracking.
    keep_log : bool
        Keep the full log of this run.
    faults : Faults
        Actuator faults and grip loss (:mod:`antislip.loops.faults`); measurement noise is not
        available in batches (its draws would make memory grow with the steps).
    reference : int
        Index into ``run_batch``'s ``references``: the (x, y) trajectory the tracking
        distance is measured against; -1 for none.
    """

    controller: VelocityControllerSpec
    plant: PlantConfig = field(default_factory=PlantConfig)
    task: str = "simulation1"
    steps: int | None = None
    keep_log: bool = False
    reference: int = -1
    faults: Faults = NO_FAULTS

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise AntislipInputError(
                f"task = {self.task!r} is not allowed; allowed: {', '.join(TASKS)}"
            )
        if self.steps is not None:
            _validate.positive_int("steps", self.steps)
        if self.plant.disturbance != (0.0, 0.0):
            raise AntislipInputError("batch runs take no disturbance; run them one by one instead")
        if self.faults.noise_v > 0.0 or self.faults.noise_omega > 0.0:
            raise AntislipInputError(
                "batch runs take no measurement noise; run them one by one instead"
            )
        if int(self.reference) < -1:
            raise AntislipInputError(f"reference = {self.reference} must be -1 (none) or an index")


def _succeeded(status: np.ndarray, rms_v: np.ndarray, rms_omega: np.ndarray) -> np.ndarray:
    # The Simulation-1 success criterion of experiments.learning, on arrays (NaN RMS: failed).
    with np.errstate(invalid="ignore"):
        return (status == STATUS_OK) & (rms_v <= SUCCESS_RMS) & (rms_omega <= SUCCESS_RMS)


@dataclass(frozen=True)
class BatchResult:
    """Per-run summaries of a batch (row i: run i), and the logs of the runs that kept one."""

    summary: np.ndarray = field(repr=False)
    tasks: tuple[str, ...]
    logs: dict[int, np.ndarray] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return int(self.summary.shape[0])

    @property
    def status(self) -> np.ndarray:
        """-1 (STATUS_OK) or the step after which the run diverged."""
        return self.summary[:, S_STATUS].astype(np.int64)

    @property
    def steps_done(self) -> np.ndarray:
        """Steps logged (all steps, or up to and including the diverged one)."""
        return self.summary[:, S_STEPS].astype(np.int64)

    def _rms(self, sse: int, count: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, np.sqrt(self.summary[:, sse] / np.maximum(count, 1)), np.nan)

    @property
    def rms_v_error(self) -> np.ndarray:
        """RMS of v - v_d [m/s]: steps 3000.. (Simulation 1) or the whole run (tracking)."""
        return self._rms(S_SSE_V, self.summary[:, S_N_ERR])

    @property
    def rms_omega_error(self) -> np.ndarray:
        """RMS of omega - omega_d [rad/s], over the steps of :attr:`rms_v_error`."""
        return self._rms(S_SSE_W, self.summary[:, S_N_ERR])

    @property
    def rms_v_error_first_1000(self) -> np.ndarray:
        """RMS of v - v_d over the first 1000 steps (Simulation 1; nan for tracking)."""
        sim1 = np.array([t == "simulation1" for t in self.tasks], dtype=bool)
        n = np.where(sim1, np.minimum(self.summary[:, S_STEPS], 1000), 0)
        return self._rms(S_SSE_V1000, n)

    @property
    def rms_omega_error_first_1000(self) -> np.ndarray:
        """RMS of omega - omega_d over the first 1000 steps (Simulation 1; nan for tracking)."""
        sim1 = np.array([t == "simulation1" for t in self.tasks], dtype=bool)
        n = np.where(sim1, np.minimum(self.summary[:, S_STEPS], 1000), 0)
        return self._rms(S_SSE_W1000, n)

    @property
    def max_abs_v_error(self) -> np.ndarray:
        """Largest |v - v_d| over the steps of :attr:`rms_v_error` (nan if none)."""
        return np.where(self.summary[:, S_N_ERR] > 0, self.summary[:, S_MAX_V], np.nan)

    @property
    def max_abs_omega_error(self) -> np.ndarray:
        """Largest |omega - omega_d| over the steps of :attr:`rms_v_error` (nan if none)."""
        return np.where(self.summary[:, S_N_ERR] > 0, self.summary[:, S_MAX_W], np.nan)

    @property
    def weights_settled_step(self) -> np.ndarray:
        """The weights' settling step as ``weights_settled_step`` (-1: not settled; nan: n/a)."""
        return self.summary[:, S_SETTLED].copy()

    @property
    def max_path_deviation(self) -> np.ndarray:
        """Largest distance [m] to the reference path (tracking; nan for Simulation 1)."""
        return self.summary[:, S_MAX_DEV].copy()

    @property
    def max_distance(self) -> np.ndarray:
        """Largest time-aligned distance [m] to the run's reference trajectory (nan: none)."""
        return self.summary[:, S_MAX_DIST].copy()

    @property
    def final_position(self) -> np.ndarray:
        """(x, y) [m] of the last logged row."""
        return self.summary[:, [S_X_END, S_Y_END]].copy()

    @property
    def max_abs_torque(self) -> np.ndarray:
        """Largest |tau_l|, |tau_r| [N m] applied."""
        return self.summary[:, S_MAX_TAU].copy()

    @property
    def success(self) -> np.ndarray:
        """Status ok and both RMS errors at most SUCCESS_RMS (the Simulation-1 criterion)."""
        return _succeeded(self.status, self.rms_v_error, self.rms_omega_error)


def _pad_rows(rows: Sequence[np.ndarray]) -> np.ndarray:
    width = max(r.size for r in rows)
    out = np.zeros((len(rows), width))
    for i, r in enumerate(rows):
        out[i, : r.size] = r
    return out


def _steps_of(run: BatchRun, tracking: TrackingConfig) -> int:
    if run.steps is not None:
        return int(run.steps)
    return 10_000 if run.task == "simulation1" else tracking.n_steps


def _run_chunk(
    runs: Sequence[BatchRun],
    tracking: TrackingConfig,
    refs: np.ndarray,
    ref_len: list[int],
    statics: tuple[Any, ...],
) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    n = len(runs)
    steps = [_steps_of(r, tracking) for r in runs]
    ispec = np.zeros((n, N_ISPEC), dtype=np.int64)
    cmd_sets: dict[tuple[int, float], int] = {}
    cmd_list: list[np.ndarray] = []
    logged: list[int] = []
    for i, r in enumerate(runs):
        ispec[i, I_TASK] = TASKS.index(r.task)
        ispec[i, I_CODE] = r.controller.code
        ispec[i, I_VARIANT] = r.plant.variant_code
        ispec[i, I_SUBSTEPS] = r.plant.substeps
        ispec[i, I_STEPS] = steps[i]
        ispec[i, I_DEC] = DECIMATION
        if r.reference >= len(ref_len):
            raise AntislipInputError(f"run {i}: reference {r.reference} but {len(ref_len)} given")
        ispec[i, I_REF] = r.reference
        ispec[i, I_REFLEN] = ref_len[r.reference] if r.reference >= 0 else 0
        ispec[i, I_CMD] = 0
        if r.task == "simulation1":
            key = (steps[i], r.plant.T)
            if key not in cmd_sets:
                cmd_sets[key] = len(cmd_list)
                cmd_list.append(simulation1_commands(steps[i], r.plant.T))
            ispec[i, I_CMD] = cmd_sets[key]
        ispec[i, I_LOG] = len(logged) if r.keep_log else -1
        if r.keep_log:
            logged.append(i)
    width = max([c.shape[0] for c in cmd_list], default=1)
    commands = np.zeros((max(len(cmd_list), 1), width, 2))
    for j, c in enumerate(cmd_list):
        commands[j, : c.shape[0]] = c
    logs = np.zeros((len(logged), max([steps[i] for i in logged], default=0), N_LOG))
    out = np.zeros((n, N_SUMMARY))
    vrb, pa, pp, prb = statics
    batch_kernel(
        ispec,
        np.array([r.plant.T for r in runs]),
        np.zeros((n, 5)),
        _pad_rows([r.controller.state0 for r in runs]),
        _pad_rows([r.controller.params for r in runs]),
        vrb,
        np.stack([r.plant.params.packed() for r in runs]),
        _pad_rows([r.plant.road.arrays for r in runs]),
        commands,
        pa,
        pp,
        prb,
        refs,
        np.stack([r.faults.plant_params_after_loss(r.plant.params.packed()) for r in runs]),
        np.stack([r.faults.packed() for r in runs]),
        logs,
        out,
    )
    kept = {
        i: logs[j, : int(out[i, S_STEPS])].copy() for j, i in enumerate(logged)
    }  # trimmed to the steps done
    return out, kept


def run_batch(
    runs: Sequence[BatchRun],
    tracking: TrackingConfig | None = None,
    references: Sequence[np.ndarray] = (),
    *,
    threads: int | None = None,
    chunk: int = 512,
    progress: Callable[[int, int], None] | None = None,
) -> BatchResult:
    """Run ``runs`` in parallel and return their summaries (and the logs asked for).

    ``tracking`` gives the path, posture controller and length of tracking runs (its plant
    is not used: each run has its own). ``references[j]`` is an (n, 2) array of (x, y)
    that runs with ``reference = j`` are compared with, step by step. Runs go to the kernel
    ``chunk`` at a time; ``progress(done, total)`` is called after each chunk. ``threads``
    sets numba's thread count for the call (default: as it is).
    """
    tcfg = tracking or TrackingConfig()
    chunk = _validate.positive_int("chunk", chunk)
    ref_list = [_validate.finite_array("reference trajectory", r, (2,)) for r in references]
    refs = np.zeros((len(ref_list), max([r.shape[0] for r in ref_list], default=0), 2))
    for j, r in enumerate(ref_list):
        refs[j, : r.shape[0]] = r
    ref_len = [r.shape[0] for r in ref_list]
    statics = (
        fuzzy_rule_base().arrays,
        tcfg.path.packed(),
        tcfg.posture.packed(),
        posture_rule_base().arrays,
    )
    total = len(runs)
    summary = np.zeros((total, N_SUMMARY))
    logs: dict[int, np.ndarray] = {}
    old = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(_validate.positive_int("threads", threads))
    try:
        for start in range(0, total, chunk):
            part = runs[start : start + chunk]
            out, kept = _run_chunk(part, tcfg, refs, ref_len, statics)
            summary[start : start + len(part)] = out
            logs.update({start + i: log for i, log in kept.items()})
            if progress is not None:
                progress(start + len(part), total)
    finally:
        numba.set_num_threads(old)
    return BatchResult(summary, tuple(r.task for r in runs), logs)


# --- Simulation 1 over many seeds --------------------------------------------------------------


@dataclass(frozen=True)
class BatchSummary:
    """Per-run summaries of a batch of Simulation-1 runs (see :class:`BatchResult`)."""

    seeds: np.ndarray
    status: np.ndarray  # -1 ok, else the diverged step
    rms_v_error: np.ndarray
    rms_omega_error: np.ndarray
    rms_v_error_first_1000: np.ndarray
    rms_omega_error_first_1000: np.ndarray
    max_abs_v_error: np.ndarray | None = None
    max_abs_omega_error: np.ndarray | None = None
    weights_settled_step: np.ndarray | None = None  # -1: not settled

    @property
    def success(self) -> np.ndarray:
        """Success of each run (status ok and both RMS errors after step 3000 <= 0.02)."""
        return _succeeded(self.status, self.rms_v_error, self.rms_omega_error)


def simulation1_runs(
    seeds: Sequence[int] | np.ndarray,
    settings: DHPSettings | list[DHPSettings] | None = None,
    steps: int = 10_000,
    plant: PlantConfig | None = None,
) -> list[BatchRun]:
    """The batch runs of Simulation 1 for ``seeds`` (one settings record for all, or one each)."""
    pc = plant or PlantConfig()
    seeds_arr = np.asarray(seeds, dtype=np.int64)
    n = seeds_arr.size
    if isinstance(settings, list):
        if len(settings) != n:
            raise AntislipInputError(f"{len(settings)} settings for {n} seeds; give one per seed")
        sets = settings
    else:
        sets = [settings or DHPSettings()] * n
    steps = _validate.positive_int("steps", steps)
    return [
        BatchRun(dhp_controller(sets[i], int(seeds_arr[i]), pc.params, pc.T), pc, steps=steps)
        for i in range(n)
    ]


def simulation1_batch(
    seeds: list[int] | np.ndarray,
    settings: DHPSettings | list[DHPSettings] | None = None,
    steps: int = 10_000,
    plant: PlantConfig | None = None,
    *,
    threads: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> BatchSummary:
    """Simulation 1 for many seeds (and optionally one settings record per seed) at once."""
    seeds_arr = np.asarray(seeds, dtype=np.int64)
    res = run_batch(
        simulation1_runs(seeds_arr, settings, steps, plant), threads=threads, progress=progress
    )
    return BatchSummary(
        seeds=seeds_arr,
        status=res.status,
        rms_v_error=res.rms_v_error,
        rms_omega_error=res.rms_omega_error,
        rms_v_error_first_1000=res.rms_v_error_first_1000,
        rms_omega_error_first_1000=res.rms_omega_error_first_1000,
        max_abs_v_error=res.max_abs_v_error,
        max_abs_omega_error=res.max_abs_omega_error,
        weights_settled_step=res.weights_settled_step,
    )


__all__ = [
    "N_SUMMARY",
    "TASKS",
    "BatchResult",
    "BatchRun",
    "BatchSummary",
    "PathParams",
    "PostureParams",
    "batch_kernel",
    "dhp_controller",
    "distance_to_path",
    "run_batch",
    "run_one",
    "simulation1_batch",
    "simulation1_runs",
]
