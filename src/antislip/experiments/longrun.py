"""Learning runs of any length in bounded memory: chunks, streamed logs, checkpoints, Ctrl-C.

:func:`run_learning` keeps every step of a run in memory (about 600 bytes a step: 6 GB for a
robot's day at 100 Hz). :func:`learn_streaming` runs the same closed loop (the one kernel,
:func:`antislip.loops.runner.closed_loop`) on consecutive chunks of :data:`CHUNK` steps with
the controller state, the plant state and the random streams carried from one chunk to the
next (bit for bit the run in one piece: the kernel's state is all in those arrays), and keeps
per step only what the figures and the result files need:

* the metrics of :func:`~antislip.experiments.learning.learning_metrics`, computed on line
  (:mod:`antislip.loops.stream`): the settling step and the largest errors exactly, the RMS
  errors as the sum of the chunks' sums (one chunk: bit for bit the whole-log figure; more:
  equal to rounding, ~1e-16 relative);
* the series of ``run.npz`` thinned to at most :data:`MAX_POINTS` rows (every stride-th step;
  stride 1, every step, for runs up to that length), and the logged weights likewise;
* with ``full_log``, every step of every series, streamed to disk chunk by chunk
  (``full_log.NNNNNN.npz``, :func:`read_full_log`).

Chunk boundaries lie on a fixed grid of absolute steps (multiples of the chunk), so a run's
files do not depend on when it was checkpointed, interrupted or resumed. Every
``checkpoint_every`` steps (rounded up to whole chunks) the run's state is written to
``.antislip-run/checkpoint.npz`` in the output folder (atomic, checksummed,
:mod:`antislip.experiments.longrun_checkpoint`); a run killed with SIGKILL goes on from there
with ``resume`` and ends with the files of an uninterrupted run. The first Ctrl-C (SIGINT)
ends a run after the chunk in progress: what was done is written, its status is
"interrupted at step k", a checkpoint is kept for a resume (a second Ctrl-C stops at once).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from antislip import _validate
from antislip.control.dhp_controller import DHPController, guard_metrics
from antislip.control.networks import N_WEIGHTS
from antislip.control.spec import dhp_controller_spec
from antislip.errors import AntislipInputError
from antislip.experiments.learning import (
    LEARNING_EXTRAS,
    LEARNING_SERIES,
    SETTLE_FROM,
    metrics_from_sums,
    simulation1_commands,
)
from antislip.experiments.longrun_checkpoint import read_checkpoint, write_checkpoint
from antislip.io import read_npz, write_bytes, write_json, write_npz
from antislip.loops.faults import NO_FAULTS, Faults
from antislip.loops.kernel import EARLY_STEPS
from antislip.loops.log import LOG_COLUMNS
from antislip.loops.runner import closed_loop
from antislip.loops.step import STATUS_OK
from antislip.loops.stream import ErrorSums, SettleTracker, Thinned
from antislip.model.plant import PlantConfig, stepped_torques
from antislip.result import RunResult, Status

#: Steps a kernel call runs (a chunk): its log and what is computed from it, about 20 MB.
CHUNK = 2**16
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
    """Simulation 1's commands, chunk by chunk (:func:`simulation1_commands`)."""
    return lambda k0, n: simulation1_commands(n, T, k0)


def stepped_source(breakpoints: list[tuple[float, float, float]], T: float) -> CommandSource:
    """Commands held from each ``(t, v_d, omega_d)`` on, chunk by chunk, as
    :func:`antislip.model.plant.stepped_torques` gives them for a whole run."""
    stepped_torques(breakpoints, 1, T)  # checks the breakpoints (one line for bad ones)
    ts = np.asarray([b[0] for b in breakpoints], dtype=float)
    vals = np.asarray([[b[1], b[2]] for b in breakpoints], dtype=float)

    def source(k0: int, n: int) -> np.ndarray:
        t = (np.arange(n) + k0) * T
        return vals[np.searchsorted(ts, t + 1e-12 * T, side="right") - 1]

    return source


class _Streams:
    """The run's random streams (measurement noise, encoder noise, plant disturbance), drawn
    chunk by chunk from the generators a single run draws them from at once."""

    def __init__(self, faults: Faults, plant: PlantConfig) -> None:
        self.scale_noise = np.array([faults.noise_v, faults.noise_omega])
        self.scale_wheel = faults.noise_wheel
        self.scale_dist = np.asarray(plant.disturbance, dtype=float)
        seq = np.random.SeedSequence(faults.noise_seed)
        self.gens: dict[str, np.random.Generator | None] = {
            "noise": np.random.default_rng(seq) if np.any(self.scale_noise > 0) else None,
            "encoder": (np.random.default_rng(seq.spawn(1)[0]) if self.scale_wheel > 0.0 else None),
            "disturbance": (
                np.random.default_rng(np.random.SeedSequence(plant.seed))
                if np.any(self.scale_dist != 0.0)
                else None
            ),
        }

    def draw(self, n: int) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """(noise, encoder noise, disturbance) of the next ``n`` steps (None: that is off)."""
        g = self.gens
        noise = g["noise"].standard_normal((n, 2)) * self.scale_noise if g["noise"] else None
        enc = g["encoder"].standard_normal((n, 2)) * self.scale_wheel if g["encoder"] else None
        dist = g["disturbance"]
        return noise, enc, dist.uniform(-1.0, 1.0, (n, 2)) * self.scale_dist if dist else None

    def state(self) -> dict[str, Any]:
        return {k: g.bit_generator.state if g else None for k, g in self.gens.items()}

    def restore(self, state: dict[str, Any]) -> None:
        for k, g in self.gens.items():
            if g is not None:
                g.bit_generator.state = state[k]


@dataclass(frozen=True)
class StreamedRun:
    """How a streamed learning run ended and what it left in memory (thinned).

    ``ending`` is "ok", "diverged" or "interrupted"; ``run`` a
    :class:`~antislip.result.RunResult` of the thinned series (for the figures).
    """

    ending: str
    steps_done: int
    run: RunResult


@contextlib.contextmanager
def _first_sigint() -> Iterator[list[bool]]:
    """A flag the first Ctrl-C sets (the run stops after its chunk); the second raises."""
    flag = [False]
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum: int, frame: object) -> None:
        flag[0] = True
        signal.signal(signal.SIGINT, signal.default_int_handler)

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)


def check_stream_budget(steps: int) -> None:
    """Refuse a streamed run that cannot finish in time (its memory does not grow)."""
    _validate.check_budget(f"learning: {steps} steps", STREAM_BYTES, steps, "give fewer steps")


def learn_streaming(
    ctrl: DHPController,
    plant: PlantConfig,
    steps: int,
    commands: CommandSource,
    folder: str | os.PathLike[str],
    stage: str | os.PathLike[str],
    *,
    faults: Faults = NO_FAULTS,
    decimation: int = 10,
    options: LongRunOptions | None = None,
    settings: dict[str, Any] | None = None,
    identity: str = "",
    inputs: dict[str, bytes] | None = None,
) -> StreamedRun:
    """Run ``steps`` learning steps of ``ctrl`` in chunks; write run.npz, metrics.json.

    Parameters
    ----------
    ctrl : DHPController
        The controller; its state advances in place (restored from the checkpoint on resume).
    plant, faults, decimation
        As for :func:`~antislip.experiments.learning.run_learning`.
    commands : CommandSource
        The velocity commands, asked for chunk by chunk.
    folder : path
        The output folder: its ``.antislip-run`` keeps the checkpoint and the streamed log.
    stage : path
        Where run.npz, metrics.json and the full log parts are written (the result stage).
    options : LongRunOptions
        Checkpoints, full log, resume.
    settings : dict
        The run's settings, written under "config" in metrics.json.
    identity : str
        What the run is (the resolved scenario's text): a resume refuses a checkpoint of
        another run.
    inputs : dict of str to bytes
        Files a resume needs (the scenario and the files it refers to), kept in the run's
        private folder until the run ends.
    """
    opts = options or LongRunOptions()
    steps = _validate.integer("steps", steps, 1, _validate.MAX_RUN_STEPS)
    dec = _validate.integer("decimation", decimation, 1, _validate.MAX_RUN_STEPS)
    check_stream_budget(steps)
    work = Path(folder) / RUN_DIR
    stage = Path(stage)
    chunk = opts.chunk
    stride = -(-steps // opts.max_points)
    n_samples = -(-steps // dec)
    wstride = -(-n_samples // opts.max_weight_points)
    # What a checkpoint's kept rows and sums mean; a resume with another layout is refused.
    layout = {"steps": steps, "decimation": dec, "stride": stride, "weight_stride": wstride}
    sums = ErrorSums(SETTLE_FROM, EARLY_STEPS)
    settle = SettleTracker(dec, N_WEIGHTS)
    series = Thinned(LEARNING_SERIES, steps, stride)
    wnames = ("weight_steps", "action_weights", "verification_weights")
    widths = {n: N_WEIGHTS for n in wnames[1:]}
    weights = Thinned(wnames, n_samples, wstride, widths, {"weight_steps": np.int64})
    streams = _Streams(faults, plant)
    s = np.zeros(0)
    k = 0
    full_log = opts.full_log
    if opts.resume:
        ckpt = work / CHECKPOINT
        if not ckpt.exists():
            raise AntislipInputError(f"{folder}: no checkpoint to resume from ({ckpt})")
        arrays, meta = read_checkpoint(ckpt)
        if meta.get("layout", layout) != layout:  # what the kept rows and the sums mean
            raise AntislipInputError(
                f"{ckpt}: the checkpoint was written for {meta['layout']}; this run has {layout}"
            )
        if meta.get("identity") != identity:
            raise AntislipInputError(
                f"{ckpt}: the checkpoint belongs to another run (its scenario differs)"
            )
        try:  # a checksum proves no accident, not a well-formed file: shapes checked too
            chunk = int(meta["chunk"])
            full_log = bool(meta["full_log"])  # as the run was started
            k = int(arrays["k"])
            state = arrays["controller_state"]
            if state.shape != ctrl.state.shape or not np.all(np.isfinite(state)):
                raise ValueError("controller state of another shape, or not finite")
            if not (0 < k < steps and k % chunk == 0):
                raise ValueError(f"step {k} is not a chunk boundary of this run")
            ctrl.state[:] = state
            s = arrays["plant_state"].copy()
            streams.restore(meta["streams"])
            sums = ErrorSums.from_state(SETTLE_FROM, EARLY_STEPS, arrays["error_sums"])
            settle.restore(arrays["settle_counters"], arrays["settle_carry"])
            series.restore({n: arrays[f"series.{n}"] for n in LEARNING_SERIES})
            weights.restore({n: arrays[f"weights.{n}"] for n in wnames})
        except (KeyError, TypeError, ValueError) as exc:
            raise AntislipInputError(f"{ckpt}: not a checkpoint of this run ({exc})") from None
    else:
        shutil.rmtree(work, ignore_errors=True)
    every = -(-opts.checkpoint_every // chunk) * chunk if opts.checkpoint_every else 0
    spec = dhp_controller_spec(ctrl)
    status = STATUS_OK
    ending = "ok"

    def checkpoint() -> None:
        arrays = {
            "k": np.array(k),
            "controller_state": ctrl.state,
            "plant_state": s,
            "error_sums": sums.state(),
        }
        arrays["settle_counters"], arrays["settle_carry"] = settle.state()
        arrays.update({f"series.{n}": a for n, a in series.state().items()})
        arrays.update({f"weights.{n}": a for n, a in weights.state().items()})
        meta = {"identity": identity, "chunk": chunk, "full_log": full_log}
        meta["layout"] = layout
        meta["streams"] = streams.state()
        if not (work / SCENARIO_COPY).exists():  # what a resume reads back, first
            for name, data in (inputs or {}).items():
                write_bytes(work / name, data)
        write_checkpoint(work / CHECKPOINT, arrays, meta)

    def run_chunk(k: int) -> tuple[int, int]:
        """Run the chunk from step k and fold it in; its arrays go when it returns."""
        nonlocal s
        n = min((k // chunk + 1) * chunk, steps) - k
        noise, enc, dist = streams.draw(n)
        out = closed_loop(
            spec, plant, n, commands=commands(k, n), faults=faults, k0=k,
            state0=s if s.size else None, controller_state=ctrl.state,
            weight_decimation=dec, disturbance=dist, noise=noise, encoder_noise=enc,
        )  # fmt: skip
        s = out.final_state
        log = {name: out.log[:, LOG_COLUMNS.index(name)] for name in LEARNING_SERIES}  # views
        sums.add(k, log["v"] - log["v_d"], log["omega"] - log["omega_d"])
        action = out.weights[:, :N_WEIGHTS]
        settle.feed(out.weight_steps, action)
        series.add(k, log)
        w = {"weight_steps": out.weight_steps, "action_weights": action}
        w["verification_weights"] = out.weights[:, N_WEIGHTS:]
        weights.add(-(-k // dec), w)
        if full_log:
            write_npz(work / f"{FULL_LOG}.{k // chunk:06d}.npz", {**log, **w})
        return out.steps_done, out.status

    try:
        with _first_sigint() as stop:
            while k < steps:
                if stop[0]:
                    ending = "interrupted"
                    checkpoint()
                    break
                done, status = run_chunk(k)
                k += done
                if status != STATUS_OK:
                    ending = "diverged"
                    break
                if every and k % every == 0 and k < steps:
                    checkpoint()
    except BaseException:
        if not (work / CHECKPOINT).exists():  # nothing to resume from: leave no trace
            shutil.rmtree(work, ignore_errors=True)
        raise
    text = {
        "ok": "ok",
        "diverged": f"diverged at step {status}",
        "interrupted": f"interrupted at step {k}",
    }[ending]
    metrics = metrics_from_sums(sums, settle.settled_step(), text, ctrl.seed, k)
    metrics.update(guard_metrics(ctrl))
    kept, kept_w = series.kept(), weights.kept()
    final = s if s.size else np.zeros(0)
    arrays = {**kept, **{n: kept_w[n] for n in LEARNING_EXTRAS if n in kept_w}}
    arrays["final_plant_state"] = final
    write_npz(stage / "run.npz", {n: arrays[n] for n in (*LEARNING_SERIES, *LEARNING_EXTRAS)})
    config = dict(settings or {})  # the strides show in time and weight_steps
    write_json(stage / "metrics.json", {**metrics, "config": config})
    for part in sorted(work.glob(f"{FULL_LOG}.*.npz")):
        _link_or_copy(part, stage / part.name)
    run = RunResult(
        kind="learning",
        series=kept,
        status=Status.DIVERGED if ending == "diverged" else Status.OK,
        diverged_at=int(status) if ending == "diverged" else None,
        settings=config,
        seed=ctrl.seed,
        metrics=metrics,
        extras={**{n: kept_w[n] for n in wnames}, "final_plant_state": final},
    )
    return StreamedRun(ending, k, run)


def discard_run_dir(folder: str | os.PathLike[str]) -> None:
    """Remove the private folder of a run that ended (call once its results are in place)."""
    shutil.rmtree(Path(folder) / RUN_DIR, ignore_errors=True)


def _link_or_copy(src: Path, dst: Path) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copyfile(src, dst)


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
    "LongRunOptions",
    "StreamedRun",
    "check_stream_budget",
    "discard_run_dir",
    "learn_streaming",
    "read_full_log",
    "simulation1_source",
    "stepped_source",
]
