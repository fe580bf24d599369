"""Learning runs of any length in bounded memory: chunks, streamed logs, checkpoints, Ctrl-C.

[`run_learning`][] keeps every step of a run in memory (about 600 bytes a step: 6 GB for a
robot's day at 100 Hz). [`learn_streaming`][] runs the same closed loop (the one kernel,
[`antislip.loops.runner.closed_loop`][]) on consecutive chunks of `CHUNK` steps with
the controller state, the plant state and the random streams carried from one chunk to the
next (bit for bit the run in one piece: the kernel's state is all in those arrays), and keeps
per step only what the figures and the result files need:

* the metrics of `learning_metrics`, computed on line
  ([`antislip.loops.stream`][]): the settling step and the largest errors exactly, the RMS
  errors as the sum of the chunks' sums (one chunk: bit for bit the whole-log figure; more:
  equal to rounding, ~1e-16 relative);
* the series of ``run.npz`` thinned to at most `MAX_POINTS` rows (every stride-th step;
  stride 1, every step, for runs up to that length), and the logged weights likewise;
* with ``full_log``, every step of every series, streamed to disk chunk by chunk
  (``full_log.NNNNNN.npz``, [`read_full_log`][]).

Chunk boundaries lie on a fixed grid of absolute steps (multiples of the chunk), so a run's
files do not depend on when it was checkpointed, interrupted or resumed. Every
``checkpoint_every`` steps (rounded up to whole chunks) the run's state is written to
``.antislip-run/checkpoint.npz`` in the output folder (atomic, checksummed,
[`antislip.experiments.longrun_checkpoint`][]; written by the observers of
[`antislip.writers.run_folder`][], as the full log is: nothing here writes a file); a run
killed with SIGKILL goes on from there with ``resume`` and ends with the files of an
uninterrupted run. The first Ctrl-C (SIGINT)
ends a run after the chunk in progress: what was done is written, its status is
"interrupted at step k", a checkpoint is kept for a resume (a second Ctrl-C stops at once).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from antislip import _validate
from antislip.control.dhp_controller import DHPController, guard_metrics
from antislip.control.networks import N_WEIGHTS
from antislip.control.spec import dhp_controller_spec
from antislip.control.weights_file import STATE_BOUND, check_state
from antislip.errors import AntislipInputError
from antislip.experiments.driver import CHUNK, Observer, Streams, drive
from antislip.experiments.learning import (
    LEARNING_SERIES,
    SETTLE_FROM,
    metrics_from_sums,
    simulation1_commands,
)
from antislip.experiments.longrun_checkpoint import (
    CheckpointFields,
    check_error_sums,
    check_plant_state,
    meta_int,
)
from antislip.io import read_npz
from antislip.loops.faults import NO_FAULTS, Faults
from antislip.loops.kernel import EARLY_STEPS
from antislip.loops.log import LOG_COLUMNS
from antislip.loops.runner import closed_loop
from antislip.loops.stream import ErrorSums, SettleTracker, Thinned
from antislip.model.integrate import OMEGA_BOUND, V_BOUND
from antislip.model.plant import PlantConfig, stepped_torques
from antislip.result import RunResult, Status

#: Most rows a series of ``run.npz`` (and a figure) gets; runs up to this length keep all.
MAX_POINTS = 20_000
#: Most rows of the logged weights in ``run.npz`` (46 lines of a figure).
MAX_WEIGHT_POINTS = 5_000
#: Default steps between checkpoints (rounded up to whole chunks): about 8 s of compute.
CHECKPOINT_EVERY = 2**22
#: The run's private folder inside the output folder (checkpoint, streamed log, scenario).
RUN_DIR = ".antislip-run"
CHECKPOINT = "checkpoint.npz"
#: The name a run's resolved scenario is kept under in ``RUN_DIR`` (what a resume reads).
SCENARIO_COPY = "scenario.toml"
FULL_LOG = "full_log"
#: Memory of a streamed run beyond the interpreter and its libraries [bytes]: a chunk's log
#: and its copies, the thinned series and weights (an estimate for the budget check).
STREAM_BYTES = CHUNK * 400 + 8 * (MAX_POINTS * len(LEARNING_SERIES) + MAX_WEIGHT_POINTS * 47) * 2

#: (k0, n) -> the (n, 2) velocity commands of absolute steps k0 .. k0 + n - 1.
CommandSource = Callable[[int, int], np.ndarray]


@dataclass(frozen=True)
class LongRunOptions:
    """How a long run is carried out (never what it computes).

    Parameters
    ----------
    checkpoint_every : int
        Steps between checkpoints, rounded up to whole chunks (0: only at a Ctrl-C).
    full_log : bool
        Stream every step of every series to ``full_log.NNNNNN.npz`` files.
    resume : bool
        Go on from the checkpoint in the output folder (an error if there is none).
    chunk : int
        Steps per kernel call (the grid of chunk boundaries; a resume uses the checkpoint's).
    max_points, max_weight_points : int
        Most rows of a thinned series, and of the thinned weights, in ``run.npz``.
    """

    checkpoint_every: int = CHECKPOINT_EVERY
    full_log: bool = False
    resume: bool = False
    chunk: int = CHUNK
    max_points: int = MAX_POINTS
    max_weight_points: int = MAX_WEIGHT_POINTS

    def __post_init__(self) -> None:
        _validate.integer("checkpoint_every", self.checkpoint_every, 0, _validate.MAX_RUN_STEPS)
        _validate.integer("chunk", self.chunk, 1, _validate.MAX_RUN_STEPS)
        _validate.integer("max_points", self.max_points, 2, _validate.MAX_RUN_STEPS)
        _validate.integer("max_weight_points", self.max_weight_points, 2, _validate.MAX_RUN_STEPS)


def simulation1_source(T: float) -> CommandSource:
    """Simulation 1's commands, chunk by chunk ([`simulation1_commands`][])."""
    return lambda k0, n: simulation1_commands(n, T, k0)


def stepped_source(breakpoints: list[tuple[float, float, float]], T: float) -> CommandSource:
    """Commands held from each ``(t, v_d, omega_d)`` on, chunk by chunk, as
    [`antislip.model.plant.stepped_torques`][] gives them for a whole run."""
    stepped_torques(breakpoints, 1, T)  # checks the breakpoints (one line for bad ones)
    ts = np.asarray([b[0] for b in breakpoints], dtype=float)
    vals = np.asarray([[b[1], b[2]] for b in breakpoints], dtype=float)

    def source(k0: int, n: int) -> np.ndarray:
        t = (np.arange(n) + k0) * T
        return vals[np.searchsorted(ts, t + 1e-12 * T, side="right") - 1]

    return source


class StreamedRun(NamedTuple):
    """How a streamed learning run ended and what it left in memory (thinned).

    ``ending`` is "ok", "diverged" or "interrupted"; ``run`` a
    [`RunResult`][antislip.result.RunResult] of the thinned series (for the figures).
    """

    ending: str
    steps_done: int
    run: RunResult


def check_stream_budget(steps: int) -> None:
    """Refuse a streamed run that cannot finish in time (its memory does not grow)."""
    _validate.check_budget(f"learning: {steps} steps", STREAM_BYTES, steps, "give fewer steps")


_WNAMES = ("weight_steps", "action_weights", "verification_weights")
#: Largest entry of a series or a weight read back from a checkpoint (the weights loader's).
_BOUND = STATE_BOUND


class LearnChunks:
    """A learning run as the chunk driver runs it: the kernel on each chunk, folded into the
    on-line metrics ([`antislip.loops.stream`][]) and the thinned series; its state is what
    a checkpoint keeps (`snapshot`) and checks on the way back ([`restore`][])."""

    def __init__(
        self, ctrl: DHPController, plant: PlantConfig, steps: int, commands: CommandSource,
        faults: Faults, dec: int, opts: LongRunOptions,
    ) -> None:  # fmt: skip
        self.ctrl, self.plant, self.steps, self.commands = ctrl, plant, steps, commands
        self.faults, self.dec, self.chunk = faults, dec, opts.chunk
        self.options = opts  # how it is carried out: what a `setup` reads (resume, ...)
        self.stride = -(-steps // opts.max_points)
        n_samples = -(-steps // dec)
        self.wstride = -(-n_samples // opts.max_weight_points)
        # What a checkpoint's kept rows and sums mean; a resume with another layout is refused.
        self.layout = {
            "steps": steps, "decimation": dec, "stride": self.stride,
            "weight_stride": self.wstride,
        }  # fmt: skip
        self.sums = ErrorSums(SETTLE_FROM, EARLY_STEPS)
        self.settle = SettleTracker(dec, N_WEIGHTS)
        self.series = Thinned(LEARNING_SERIES, steps, self.stride)
        widths = {n: N_WEIGHTS for n in _WNAMES[1:]}
        self.weights = Thinned(_WNAMES, n_samples, self.wstride, widths, {"weight_steps": np.int64})
        self.streams = Streams(faults, plant)
        self.spec = dhp_controller_spec(ctrl)
        self.s = np.zeros(0)
        #: Each chunk's full-rate log, for an observer that streams it (then dropped).
        self.last: dict[str, np.ndarray] = {}

    def run_chunk(self, k: int, n: int) -> tuple[int, int]:
        """Run the chunk from step k and fold it in; its arrays go when the next one runs."""
        noise, enc, dist = self.streams.draw(n)
        out = closed_loop(
            self.spec, self.plant, n, commands=self.commands(k, n), faults=self.faults, k0=k,
            state0=self.s if self.s.size else None, controller_state=self.ctrl.state,
            weight_decimation=self.dec, disturbance=dist, noise=noise, encoder_noise=enc,
        )  # fmt: skip
        self.s = out.final_state
        log = {name: out.log[:, LOG_COLUMNS.index(name)] for name in LEARNING_SERIES}  # views
        self.sums.add(k, log["v"] - log["v_d"], log["omega"] - log["omega_d"])
        action = out.weights[:, :N_WEIGHTS]
        self.settle.feed(out.weight_steps, action)
        self.series.add(k, log)
        w = {"weight_steps": out.weight_steps, "action_weights": action}
        w["verification_weights"] = out.weights[:, N_WEIGHTS:]
        self.weights.add(-(-k // self.dec), w)
        self.last = {**log, **w}
        return out.steps_done, out.status

    def snapshot(self, k: int) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        arrays = {
            "k": np.array(k),
            "controller_state": self.ctrl.state,
            "plant_state": self.s,
            "error_sums": self.sums.state(),
        }
        arrays["settle_counters"], arrays["settle_carry"] = self.settle.state()
        arrays.update({f"series.{n}": a for n, a in self.series.state().items()})
        arrays.update({f"weights.{n}": a for n, a in self.weights.state().items()})
        meta = {"chunk": self.chunk, "layout": self.layout, "streams": self.streams.state()}
        return arrays, meta

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> int:
        """Go on from a checkpoint's content, every field checked; the step it is at.

        Raises ``ValueError`` naming the field that is not what this run could have written.
        """
        names = {"k", "controller_state", "plant_state", "error_sums", "settle_counters"}
        names |= {"settle_carry", *(f"series.{n}" for n in LEARNING_SERIES)}
        names |= {f"weights.{n}" for n in _WNAMES}
        f = CheckpointFields(arrays, names)
        meta_int(meta, "chunk", self.chunk)
        k = f.integer("k", 1, self.steps - 1)
        if k % self.chunk:
            raise ValueError(f"k = {k} is not a chunk boundary of this run")
        try:
            state = check_state(
                arrays["controller_state"], "controller_state", self.ctrl.state.size
            )
        except AntislipInputError as exc:
            raise ValueError(str(exc)) from None
        T = self.plant.T
        s = check_plant_state(f, self.plant, k * T)
        count = -(-k // self.stride)
        kept = {n: f.floats(f"series.{n}", (count,), _BOUND) for n in LEARNING_SERIES}
        grid = np.arange(count, dtype=np.int64) * self.stride
        f.equal("series.time", grid * T, "the times of the kept steps")
        for n, lim in (("v", V_BOUND), ("omega", OMEGA_BOUND)):
            f.floats(f"series.{n}", (count,), lim)
        n_w = -(-k // self.dec)
        count_w = -(-n_w // self.wstride)
        wgrid = np.arange(count_w, dtype=np.int64) * self.wstride * self.dec
        f.ints("weights.weight_steps", (count_w,))
        f.equal("weights.weight_steps", wgrid, "the steps of the kept weights")
        kept_w = {"weight_steps": arrays["weights.weight_steps"]}
        for n in _WNAMES[1:]:
            kept_w[n] = f.floats(f"weights.{n}", (count_w, N_WEIGHTS), _BOUND)
        sums = check_error_sums(f, k, self.chunk, kept, grid, (SETTLE_FROM, EARLY_STEPS))
        counters = f.ints("settle_counters", (3,))
        carry = f.floats("settle_carry", (min(n_w, self.settle.rows), N_WEIGHTS), _BOUND)
        if self.wstride == 1:  # every sample kept: the tracker's state follows from them
            again = SettleTracker(self.dec, N_WEIGHTS)
            again.feed(wgrid, kept_w["action_weights"])
            want_c, want_carry = again.state()
            f.equal("settle_counters", want_c, "the settling state of the kept weights")
            f.equal("settle_carry", want_carry, "the last kept weights")
        elif not (
            counters[0] == n_w and counters[1] == 0
            and -1 <= counters[2] <= max(-1, n_w - self.settle.rows - 1)
        ):  # fmt: skip
            raise ValueError(f"settle_counters {counters.tolist()} do not fit step {k}")
        self.streams.restore(meta.get("streams"))
        self.ctrl.state[:] = state
        self.s = s.copy()
        self.sums = sums
        self.settle.restore(counters, carry)
        self.series.restore(kept)
        self.weights.restore(kept_w)
        return k


#: What a streamed run starts from: given the run, restore it (for a resume) and name the
#: step it starts at and the observers of its chunks (checkpoints, the full log, progress).
Setup = Callable[[LearnChunks], tuple[int, Sequence[Observer]]]


def learn_streaming(
    ctrl: DHPController,
    plant: PlantConfig,
    steps: int,
    commands: CommandSource,
    *,
    faults: Faults = NO_FAULTS,
    decimation: int = 10,
    options: LongRunOptions | None = None,
    settings: dict[str, Any] | None = None,
    setup: Setup | None = None,
) -> StreamedRun:
    """Run ``steps`` learning steps of ``ctrl`` in chunks; the learning record, thinned.

    Nothing is written here: the record's files are written by its one writer
    ([`antislip.writers.run_files.write_learning_files`][], from ``antislip learn``), and
    a run into an output folder (checkpoints, the full log, resume) is this run with
    [`antislip.writers.run_folder.folder_setup`][] as its ``setup``.

    Parameters
    ----------
    ctrl : DHPController
        The controller; its state advances in place (restored from the checkpoint on resume).
    plant, faults, decimation
        As for [`run_learning`][antislip.experiments.learning.run_learning].
    commands : CommandSource
        The velocity commands, asked for chunk by chunk.
    options : LongRunOptions
        The chunk and the thinning (``checkpoint_every``, ``full_log`` and ``resume`` are
        for ``setup``).
    settings : dict
        The run's settings, written under "config" in metrics.json.
    setup : callable
        Given the run before its first chunk: restore it where a checkpoint left it (or not)
        and return ``(step to start at, observers)``; by default step 0, no observer.
    """
    opts = options or LongRunOptions()
    steps = _validate.integer("steps", steps, 1, _validate.MAX_RUN_STEPS)
    dec = _validate.integer("decimation", decimation, 1, _validate.MAX_RUN_STEPS)
    check_stream_budget(steps)
    run = LearnChunks(ctrl, plant, steps, commands, faults, dec, opts)
    k, observers = setup(run) if setup is not None else (0, ())
    end = drive(run, k, observers)
    metrics = metrics_from_sums(
        run.sums, run.settle.settled_step(), end.text, ctrl.seed, end.steps_done
    )
    metrics.update(guard_metrics(ctrl))
    kept, kept_w = run.series.kept(), run.weights.kept()
    final = run.s if run.s.size else np.zeros(0)
    config = dict(settings or {})  # the strides show in time and weight_steps
    result = RunResult(
        kind="learning",
        series=kept,
        status=Status.DIVERGED if end.ending == "diverged" else Status.OK,
        diverged_at=int(end.status) if end.ending == "diverged" else None,
        settings=config,
        seed=ctrl.seed,
        metrics=metrics,
        extras={**{n: kept_w[n] for n in _WNAMES}, "final_plant_state": final},
    )
    return StreamedRun(end.ending, end.steps_done, result)


def full_log_parts(folder: str | os.PathLike[str]) -> list[Path]:
    """The full-log files a run of the output folder ``folder`` streamed so far, in order."""
    return sorted((Path(folder) / RUN_DIR).glob(f"{FULL_LOG}.*.npz"))


def read_full_log(folder: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """The full-rate series of a run written with ``full_log``, joined (every step).

    Holds the whole log in memory: for a long run, read the parts one at a time instead
    (``sorted(folder.glob("full_log.*.npz"))``).
    """
    parts = sorted(Path(folder).glob(f"{FULL_LOG}.*.npz"))
    if not parts:
        raise AntislipInputError(f"{folder}: no full log (run with --full-log)")
    read = [read_npz(p) for p in parts]
    return {n: np.concatenate([r[n] for r in read]) for n in read[0]}


__all__ = [
    "CHUNK",
    "MAX_POINTS",
    "LearnChunks",
    "LongRunOptions",
    "Setup",
    "StreamedRun",
    "check_stream_budget",
    "full_log_parts",
    "learn_streaming",
    "read_full_log",
    "simulation1_source",
    "stepped_source",
]
