"""One chunk driver for every closed-loop run, with observers at the chunk boundaries.

A run of any length (a learning run, a tracking run) is a [`ChunkRun`][]: it knows how
to run the steps ``k .. k + n - 1`` through the one loop kernel and fold them into what it
keeps ([`ChunkRun.run_chunk`][]), and how to say and restore where it is
([`ChunkRun.snapshot`][], for a checkpoint). [`drive`][] runs it chunk by chunk on a
fixed grid of absolute steps (multiples of the chunk: a run's result does not depend on
when it was checkpointed, interrupted or resumed) and calls its observers at each boundary,
in the manner of Stable-Baselines3's callbacks: checkpoints, streamed logs, progress. The
observers that write files (checkpoints, the full log) are
[`antislip.writers.run_folder`][]'s: nothing here writes.

Between two chunks the interpreter runs, so SIGTERM ([`antislip.app.cli`][] raises there)
is honoured within one chunk (a fraction of a second: `CHUNK` steps); the first
Ctrl-C ends the run after the chunk in progress (ending "interrupted"; a second stops at
once).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from antislip.errors import AntislipInputError
from antislip.experiments.longrun_checkpoint import read_checkpoint
from antislip.loops.faults import Faults
from antislip.loops.step import STATUS_OK
from antislip.model.plant import PlantConfig

#: Steps a kernel call runs (a chunk): its log and what is computed from it, about 20 MB;
#: about 0.1-0.2 s of compute, the longest a run makes a signal wait.
CHUNK = 2**16


class ChunkRun(Protocol):
    """A run the driver can carry out in chunks."""

    steps: int
    chunk: int

    def run_chunk(self, k: int, n: int) -> tuple[int, int]:
        """Run steps k .. k + n - 1 and fold them in; (steps done, kernel status)."""
        ...

    def snapshot(self, k: int) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """(arrays, JSON-able meta) from which the run goes on at step ``k``."""
        ...


class Observer:
    """Something that happens at chunk boundaries (override what you need)."""

    def on_chunk(self, run: ChunkRun, k0: int, k: int) -> None:
        """Steps ``k0 .. k - 1`` were run and folded in (``run_chunk`` returned)."""

    def on_interrupt(self, run: ChunkRun, k: int) -> None:
        """The first Ctrl-C ended the run at step ``k`` (> 0: a chunk was done)."""

    def on_end(self, run: ChunkRun, ending: str, k: int) -> None:
        """The run ended ("ok", "diverged", "interrupted") after ``k`` steps."""

    def on_abort(self, run: ChunkRun, k: int) -> None:
        """An exception (an error, SIGTERM, a second Ctrl-C) leaves the run at ``k``."""


@dataclass(frozen=True)
class Ending:
    """How a driven run ended: "ok", "diverged" or "interrupted"; steps done; status."""

    ending: str
    steps_done: int
    status: int

    @property
    def text(self) -> str:
        """The status line of metrics.json."""
        return {
            "ok": "ok",
            "diverged": f"diverged at step {self.status}",
            "interrupted": f"interrupted at step {self.steps_done}",
        }[self.ending]


@contextlib.contextmanager
def first_sigint() -> Iterator[list[bool]]:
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


def drive(
    run: ChunkRun, k: int = 0, observers: Sequence[Observer] = (), *, graceful: bool = True
) -> Ending:
    """Run ``run`` from step ``k`` to its end in chunks; tell ``observers`` at each boundary.

    ``graceful``: the first Ctrl-C ends the run after its chunk (ending "interrupted");
    a Ctrl-C before the first chunk of this call ended stops it at once (a
    ``KeyboardInterrupt``: nothing was done that a checkpoint could keep). Otherwise a
    Ctrl-C is a ``KeyboardInterrupt`` between two chunks, as anywhere in Python.
    """
    status = STATUS_OK
    ending = "ok"
    start = k
    try:
        with first_sigint() if graceful else contextlib.nullcontext([False]) as stop:
            while k < run.steps:
                if stop[0]:
                    if k == start:  # nothing done since the run (re)started
                        raise KeyboardInterrupt
                    ending = "interrupted"
                    for o in observers:
                        o.on_interrupt(run, k)
                    break
                n = min((k // run.chunk + 1) * run.chunk, run.steps) - k
                done, status = run.run_chunk(k, n)
                k += done
                for o in observers:
                    o.on_chunk(run, k - done, k)
                if status != STATUS_OK:
                    ending = "diverged"
                    break
    except BaseException:
        for o in observers:
            o.on_abort(run, k)
        raise
    out = Ending(ending, k, status)
    for o in observers:
        o.on_end(run, ending, k)
    return out


def read_resume(
    ckpt: Path, restore: Callable[[dict[str, np.ndarray], dict[str, Any]], int],
    layout: dict[str, Any], identity: str,
) -> tuple[int, dict[str, Any]]:  # fmt: skip
    """Read the checkpoint ``ckpt`` and hand it to ``restore``; (its step, its meta).

    ``layout`` and ``identity`` must be the checkpoint's (what its kept rows mean, which run
    it is). Every problem is one line naming the file.
    """
    if not ckpt.exists():
        raise AntislipInputError(f"{ckpt.parent.parent}: no checkpoint to resume from ({ckpt})")
    arrays, meta = read_checkpoint(ckpt)
    if meta.get("layout", layout) != layout:  # what the kept rows and the sums mean
        raise AntislipInputError(
            f"{ckpt}: the checkpoint was written for {meta['layout']}; this run has {layout}"
        )
    if meta.get("identity") != identity:
        raise AntislipInputError(
            f"{ckpt}: the checkpoint belongs to another run (its scenario differs)"
        )
    try:
        return restore(arrays, meta), meta
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise AntislipInputError(f"{ckpt}: not a checkpoint of this run ({exc})") from None


class Progress(Observer):
    """Calls ``report(k, steps)`` after each chunk (a progress bar, a log line), and the
    report's ``close()`` (if it has one) when the run ends or stops.

    A [`ProgressBar`][antislip.experiments.progress.ProgressBar] is such a report: it
    draws on a terminal only, so a log or a pipe gets nothing.
    """

    def __init__(self, report: Any) -> None:
        self.report = report

    def on_chunk(self, run: ChunkRun, k0: int, k: int) -> None:
        self.report(k, run.steps)

    def _close(self) -> None:
        close = getattr(self.report, "close", None)
        if close is not None:
            close()

    def on_end(self, run: ChunkRun, ending: str, k: int) -> None:
        self._close()

    def on_abort(self, run: ChunkRun, k: int) -> None:
        self._close()


def checkpoint_grid(every: int, chunk: int) -> int:
    """Steps between checkpoints: ``every`` rounded up to whole chunks (0: none)."""
    return -(-every // chunk) * chunk if every else 0


class Streams:
    """A run's random streams (measurement noise, encoder noise, plant disturbance), drawn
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

    def restore(self, state: object) -> None:
        """Go on from `state` (checked: the same streams, each a PCG64 state)."""
        if not isinstance(state, dict) or set(state) != set(self.gens):
            raise ValueError("streams: not the random streams of this run")
        for k, g in self.gens.items():
            saved = state[k]
            if g is None:
                if saved is not None:
                    raise ValueError(f"streams: {k} is off in this run")
                continue
            if not isinstance(saved, dict) or saved.get("bit_generator") != "PCG64":
                raise ValueError(f"streams: {k} is not a PCG64 state")
            inner = saved.get("state")
            if not (
                isinstance(inner, dict)
                and all(isinstance(inner.get(f), int) for f in ("state", "inc"))
                and 0 <= inner["state"] < 2**128
                and 0 < inner["inc"] < 2**128
                and inner["inc"] % 2 == 1
                and saved.get("has_uint32") in (0, 1)
                and isinstance(saved.get("uinteger"), int)
                and 0 <= saved["uinteger"] < 2**32
            ):
                raise ValueError(f"streams: {k} is not a PCG64 state")
            try:
                g.bit_generator.state = saved
            except (TypeError, ValueError, KeyError, OverflowError) as exc:
                raise ValueError(f"streams: {k}: {exc}") from None


__all__ = [
    "CHUNK",
    "ChunkRun",
    "Ending",
    "Observer",
    "Progress",
    "Streams",
    "checkpoint_grid",
    "drive",
    "first_sigint",
    "read_resume",
]
