"""Many independent closed-loop runs in one compiled call, spread over the cores.

A batch is a list of :class:`BatchRun` records, any mix of seeds, roads, slip variants,
vehicles, controllers (DHP, fuzzy, PI) and controller settings, each either

* ``task="simulation1"``: the velocity loop alone on the commands of Simulation 1
  (:func:`~antislip.experiments.learning.simulation1_commands`), as
  :func:`~antislip.experiments.learning.run_learning` runs it, or
* ``task="tracking"``: the path -> posture -> velocity -> plant cascade of Section 4, as
  :func:`antislip.experiments.tracking.track` runs it.

:func:`run_batch` packs a chunk of runs into arrays (one row per run, rows padded to the
longest), and :func:`antislip.loops.kernel.batch_kernel` runs the rows with ``prange``, each
through the same loop kernel a single run uses. Runs share nothing mutable, so every run is
bit-identical to the same run done alone, whatever the thread count. A run keeps per-run
summaries (:data:`antislip.loops.log.SUMMARY_FIELDS`), accumulated step by step in the
kernel; its full log only if asked (``keep_log``). Memory is O(runs x summary fields) plus
one chunk's inputs, not O(runs x steps). :meth:`BatchResult.to_pandas` gives the table of
runs x metrics, :meth:`BatchResult.run` one member as a :class:`~antislip.result.RunResult`.

A run stops at the first step after which a state or DHP weight is non-finite or |v|,
|omega| exceed the bounds of :mod:`antislip.loops.step`; its status is that step, and the
other runs go on.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np

from antislip import _validate
from antislip.control.baselines import fuzzy_rule_base
from antislip.control.dhp_controller import DHPSettings, check_packed
from antislip.control.posture import posture_rule_base
from antislip.control.spec import VelocityControllerSpec, dhp_controller
from antislip.errors import AntislipInputError
from antislip.experiments.learning import SETTLE_FROM, SUCCESS_RMS, simulation1_commands
from antislip.experiments.tracking import TrackingConfig
from antislip.loops.faults import NO_FAULTS, Faults
from antislip.loops.kernel import batch_kernel
from antislip.loops.log import N_LOG, N_SUMMARY, SUMMARY_FIELDS, log_series, summary_record
from antislip.loops.runner import batch_noise, initial_plant_state, pad_rows
from antislip.loops.step import STATUS_OK
from antislip.model.integrate import MAX_STATE
from antislip.model.plant import PlantConfig
from antislip.names import DHP_DEPLOY_CODE, Controller
from antislip.result import RunResult, status_of

TASKS = ("simulation1", "tracking")
#: Summary field -> its entry in a run's summary vector.
_S = {name: i for i, name in enumerate(SUMMARY_FIELDS)}

#: Weights are sampled for the settling step every DECIMATION steps (run_learning's default).
DECIMATION = 10


# --- Python layer ----------------------------------------------------------------------------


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
        Sensor, actuator and grip faults (:mod:`antislip.loops.faults`); the noise is drawn
        before the run, as a single run draws it (16 bytes a step for each noisy run of
        a chunk).
    reference : int
        Index into ``run_batch``'s ``references``: the (x, y) trajectory the tracking
        distance is measured against; -1 for none.
    state0 : numpy.ndarray, optional
        Initial plant state, as ``closed_loop`` takes it (five entries or the variant's
        whole state); rest at the origin by default.
    learn : bool
        Whether an adaptive critic learns while it drives.
    """

    controller: VelocityControllerSpec
    plant: PlantConfig = field(default_factory=PlantConfig)
    task: str = "simulation1"
    steps: int | None = None
    keep_log: bool = False
    reference: int = -1
    faults: Faults = NO_FAULTS
    state0: np.ndarray | None = field(default=None, compare=False, repr=False)
    learn: bool = True

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise AntislipInputError(
                f"task = {self.task!r} is not allowed; allowed: {', '.join(TASKS)}"
            )
        kinds = {"controller": VelocityControllerSpec, "plant": PlantConfig, "faults": Faults}
        for name, cls in kinds.items():
            if not isinstance(getattr(self, name), cls):
                raise AntislipInputError(f"{name} must be a {cls.__name__}")
        if self.controller.code in (Controller.DHP.code, DHP_DEPLOY_CODE):  # hand-made too
            check_packed(self.controller.params, self.controller.state0, self.controller.code)
        if self.steps is not None:
            _validate.integer("steps", self.steps, 1, _validate.MAX_RUN_STEPS)
        _validate.in_range("T", self.plant.T, *_validate.T_RANGE, unit="s")
        _validate.integer("substeps", self.plant.substeps, 1, _validate.MAX_SUBSTEPS)
        if self.plant.disturbance != (0.0, 0.0):
            raise AntislipInputError("batch runs take no disturbance; run them one by one instead")
        if self.state0 is not None:
            object.__setattr__(self, "state0", initial_plant_state(self.state0, self.plant))
        _validate.integer("reference", self.reference, -1, 2**31)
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
        return self.summary[:, _S["status"]].astype(np.int64)

    @property
    def steps_done(self) -> np.ndarray:
        """Steps logged (all steps, or up to and including the diverged one)."""
        return self.summary[:, _S["steps"]].astype(np.int64)

    def _rms(self, sse: int, count: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, np.sqrt(self.summary[:, sse] / np.maximum(count, 1)), np.nan)

    @property
    def rms_v_error(self) -> np.ndarray:
        """RMS of v - v_d [m/s]: steps 3000.. (Simulation 1) or the whole run (tracking)."""
        return self._rms(_S["sse_v"], self.summary[:, _S["n_err"]])

    @property
    def rms_omega_error(self) -> np.ndarray:
        """RMS of omega - omega_d [rad/s], over the steps of :attr:`rms_v_error`."""
        return self._rms(_S["sse_omega"], self.summary[:, _S["n_err"]])

    @property
    def rms_v_error_first_1000(self) -> np.ndarray:
        """RMS of v - v_d over the first 1000 steps (Simulation 1; nan for tracking)."""
        sim1 = np.array([t == "simulation1" for t in self.tasks], dtype=bool)
        n = np.where(sim1, np.minimum(self.summary[:, _S["steps"]], 1000), 0)
        return self._rms(_S["sse_v_1000"], n)

    @property
    def rms_omega_error_first_1000(self) -> np.ndarray:
        """RMS of omega - omega_d over the first 1000 steps (Simulation 1; nan for tracking)."""
        sim1 = np.array([t == "simulation1" for t in self.tasks], dtype=bool)
        n = np.where(sim1, np.minimum(self.summary[:, _S["steps"]], 1000), 0)
        return self._rms(_S["sse_omega_1000"], n)

    @property
    def max_abs_v_error(self) -> np.ndarray:
        """Largest |v - v_d| over the steps of :attr:`rms_v_error` (nan if none)."""
        return np.where(
            self.summary[:, _S["n_err"]] > 0, self.summary[:, _S["max_abs_v_error"]], np.nan
        )

    @property
    def max_abs_omega_error(self) -> np.ndarray:
        """Largest |omega - omega_d| over the steps of :attr:`rms_v_error` (nan if none)."""
        return np.where(
            self.summary[:, _S["n_err"]] > 0, self.summary[:, _S["max_abs_omega_error"]], np.nan
        )

    @property
    def weights_settled_step(self) -> np.ndarray:
        """The weights' settling step as ``weights_settled_step`` (-1: not settled; nan: n/a)."""
        return self.summary[:, _S["weights_settled_step"]].copy()

    @property
    def max_path_deviation(self) -> np.ndarray:
        """Largest distance [m] to the reference path (tracking; nan for Simulation 1)."""
        return self.summary[:, _S["max_path_deviation"]].copy()

    @property
    def max_distance(self) -> np.ndarray:
        """Largest time-aligned distance [m] to the run's reference trajectory (nan: none)."""
        return self.summary[:, _S["max_distance"]].copy()

    @property
    def final_position(self) -> np.ndarray:
        """(x, y) [m] of the last logged row."""
        return self.summary[:, [_S["x_end"], _S["y_end"]]].copy()

    @property
    def max_abs_torque(self) -> np.ndarray:
        """Largest |tau_l|, |tau_r| [N m] applied."""
        return self.summary[:, _S["max_abs_torque"]].copy()

    @property
    def success(self) -> np.ndarray:
        """Status ok and both RMS errors at most SUCCESS_RMS (the Simulation-1 criterion)."""
        return _succeeded(self.status, self.rms_v_error, self.rms_omega_error)

    #: The per-run metrics of :meth:`table`, in column order.
    METRICS = (
        "status", "steps_done", "success", "rms_v_error", "rms_omega_error",
        "rms_v_error_first_1000", "rms_omega_error_first_1000", "max_abs_v_error",
        "max_abs_omega_error", "weights_settled_step", "max_path_deviation", "max_distance",
        "max_abs_torque",
    )  # fmt: skip

    def table(self) -> dict[str, np.ndarray]:
        """Runs x metrics as columns: ``task`` and :attr:`METRICS`, one row per run."""
        cols: dict[str, np.ndarray] = {"task": np.array(self.tasks)}
        cols.update({m: np.asarray(getattr(self, m)) for m in self.METRICS})
        return cols

    def to_pandas(self) -> Any:
        """The table of runs x metrics as a ``pandas.DataFrame`` (needs ``antislip[pandas]``)."""
        from antislip.result import _optional

        pd = _optional("pandas", "pandas")
        return pd.DataFrame(self.table(), index=pd.RangeIndex(len(self), name="run"))

    def run(self, i: int) -> RunResult:
        """Run ``i`` as a :class:`~antislip.result.RunResult` (it must have kept its log)."""
        if i not in self.logs:
            raise AntislipInputError(f"run {i} kept no log; give it keep_log=True")
        status, diverged_at = status_of(int(self.status[i]))
        return RunResult(
            kind="batch",
            series=log_series(self.logs[i]),
            status=status,
            diverged_at=diverged_at,
            settings={"task": self.tasks[i]},
            metrics=summary_record(self.summary[i]),
        )


def _steps_of(run: BatchRun, tracking: TrackingConfig) -> int:
    if run.steps is not None:
        return int(run.steps)
    return 10_000 if run.task == "simulation1" else tracking.n_steps


def _run_chunk(
    runs: Sequence[BatchRun],
    tracking: TrackingConfig,
    refs: np.ndarray,
    ref_len: list[int],
) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    n = len(runs)
    steps = np.array([_steps_of(r, tracking) for r in runs], dtype=np.int64)
    cmd_sets: dict[tuple[int, float], int] = {}
    cmd_list: list[np.ndarray] = []
    cmd_index = np.full(n, -1, dtype=np.int64)
    log_index = np.full(n, -1, dtype=np.int64)
    ref_index = np.full(n, -1, dtype=np.int64)
    ref_rows = np.zeros(n, dtype=np.int64)
    logged: list[int] = []
    for i, r in enumerate(runs):
        if r.reference >= len(ref_len):
            raise AntislipInputError(f"run {i}: reference {r.reference} but {len(ref_len)} given")
        if r.reference >= 0:
            ref_index[i] = r.reference
            ref_rows[i] = ref_len[r.reference]
        if r.task == "simulation1":
            key = (int(steps[i]), r.plant.T)
            if key not in cmd_sets:
                cmd_sets[key] = len(cmd_list)
                cmd_list.append(simulation1_commands(int(steps[i]), r.plant.T))
            cmd_index[i] = cmd_sets[key]
        if r.keep_log:
            log_index[i] = len(logged)
            logged.append(i)
    width = max([c.shape[0] for c in cmd_list], default=1)
    commands = np.zeros((max(len(cmd_list), 1), width, 2))
    for j, c in enumerate(cmd_list):
        commands[j, : c.shape[0]] = c
    logs = np.zeros((len(logged), max([int(steps[i]) for i in logged], default=0), N_LOG))
    out = np.zeros((n, N_SUMMARY))
    sim1 = np.array([r.task == "simulation1" for r in runs], dtype=np.bool_)
    roads = [r.plant.road.arrays for r in runs]
    states = np.zeros((n, MAX_STATE))
    for i, r in enumerate(runs):
        if r.state0 is not None:
            states[i, : r.state0.size] = r.state0
    noise = batch_noise([r.faults for r in runs], [int(s) for s in steps])
    batch_kernel(
        steps,
        np.array([r.controller.code for r in runs], dtype=np.int64),
        np.array([r.plant.variant_code for r in runs], dtype=np.int64),
        np.array([r.plant.substeps for r in runs], dtype=np.int64),
        np.array([r.plant.T for r in runs]),
        cmd_index, log_index, ref_index, ref_rows,
        sim1,
        np.where(sim1, SETTLE_FROM, 0).astype(np.int64),
        ~sim1,
        states,
        pad_rows([r.controller.state0 for r in runs]),
        pad_rows([r.controller.params for r in runs]),
        fuzzy_rule_base().arrays,
        pad_rows([r.plant.params.packed() for r in runs]),
        pad_rows([r.faults.plant_params_after_loss(r.plant.params.packed()) for r in runs]),
        pad_rows(roads),
        np.array([f.size for f in roads], dtype=np.int64),
        np.stack([r.faults.packed() for r in runs]),
        np.array([r.learn for r in runs], dtype=np.bool_),
        *noise,
        commands,
        tracking.path.packed(),
        tracking.posture.packed(),
        posture_rule_base().arrays,
        refs,
        logs,
        DECIMATION,
        out,
    )  # fmt: skip
    kept = {
        i: logs[j, : int(out[i, _S["steps"]])].copy() for j, i in enumerate(logged)
    }  # trimmed to the steps done
    return out, kept


#: Memory of a batch [bytes]: a run's summary row and inputs, a step of a kept log, a step
#: of a distinct Simulation-1 command set (with padding to the longest in a chunk).
BATCH_BYTES_PER_RUN = 8 * (N_SUMMARY + 64) + 2048
BATCH_BYTES_PER_LOG_STEP = 8 * N_LOG
BATCH_BYTES_PER_COMMAND_STEP = 16
#: A step of a noisy run's pre-drawn noise (v/omega and encoders, 16 bytes each).
BATCH_BYTES_PER_NOISE_STEP = 32


def check_batch_budget(runs: Sequence[BatchRun], tracking: TrackingConfig, chunk: int) -> None:
    """Refuse a batch that will not fit (memory or time), from its runs' lengths."""
    steps = [_steps_of(r, tracking) for r in runs]
    logged = sum(n for r, n in zip(runs, steps, strict=True) if r.keep_log)
    noisy = sum(n for r, n in zip(runs, steps, strict=True) if r.faults.noisy)
    sets = {(n, r.plant.T) for r, n in zip(runs, steps, strict=True) if r.task == "simulation1"}
    longest = max((n for n, _ in sets), default=0)
    n_bytes = (
        len(runs) * BATCH_BYTES_PER_RUN
        + logged * BATCH_BYTES_PER_LOG_STEP
        + noisy * BATCH_BYTES_PER_NOISE_STEP
        + min(len(sets), chunk) * longest * BATCH_BYTES_PER_COMMAND_STEP
    )
    _validate.check_budget(
        f"a batch of {len(runs)} runs", n_bytes, float(sum(steps)),
        "give fewer runs or steps, or keep fewer logs", cores=None,
    )  # fmt: skip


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
    check_batch_budget(runs, tcfg, min(chunk, max(1, len(runs))))
    ref_list = [_validate.finite_array("reference trajectory", r, (2,)) for r in references]
    refs = np.zeros((len(ref_list), max([r.shape[0] for r in ref_list], default=0), 2))
    for j, r in enumerate(ref_list):
        refs[j, : r.shape[0]] = r
    ref_len = [r.shape[0] for r in ref_list]
    total = len(runs)
    summary = np.zeros((total, N_SUMMARY))
    logs: dict[int, np.ndarray] = {}
    old = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(_validate.thread_count("threads", threads))
    try:
        for start in range(0, total, chunk):
            part = runs[start : start + chunk]
            out, kept = _run_chunk(part, tcfg, refs, ref_len)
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


def _seed_array(seeds: Sequence[int] | np.ndarray) -> np.ndarray:
    """``seeds`` as int64, each checked to be an integer in [0, 2**63) first (no wrap-around)."""
    values = np.asarray(seeds).ravel().tolist()
    return np.array([_validate.seed("seed", s) for s in values], dtype=np.int64)


def simulation1_runs(
    seeds: Sequence[int] | np.ndarray,
    settings: DHPSettings | list[DHPSettings] | None = None,
    steps: int = 10_000,
    plant: PlantConfig | None = None,
) -> list[BatchRun]:
    """The batch runs of Simulation 1 for ``seeds`` (one settings record for all, or one each)."""
    pc = plant or PlantConfig()
    seeds_arr = _seed_array(seeds)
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
    seeds_arr = _seed_array(seeds)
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
    "batch_kernel",
    "dhp_controller",
    "run_batch",
    "simulation1_batch",
    "simulation1_runs",
]
