"""A parameter sweep: a grid over scenario keys, one batch run a point, chunk by chunk.

A grid ([`Grid`][], [`parse_grid`][]) gives scenario keys (``controller.dhp.alpha``,
``road.name``, ``seed``, any key a scenario file has) each a list of values; every point
of their Cartesian product (the last key varying fastest) is one run. The app layer
([`antislip.app.sweep_command`][]) resolves each point into its own scenario, as ``antislip run``
would, and turns it into a [`SweepPoint`][]: the batch engine's Simulation-1 task for
a ``learn`` scenario, its tracking task for a ``track`` one.

[`plan_sweep`][] cuts the points into chunks of at most ``chunk`` runs, consecutive
points sharing one tracking setup (path, posture controller, extra time) as the engine
asks. A chunk is one [`run_batch`][antislip.experiments.batch.run_batch] call
([`run_sweep_chunk`][]), run here or on Dask ([`antislip.experiments.distributed`][]),
and kept in a [`ChunkStore`][antislip.experiments.chunks.ChunkStore] the moment it is back
([`run_sweep`][]), so a sweep killed midway goes on where it stopped. Its table
([`sweep_table`][]) has one row a run: the point's index, the grid's keys, the task and
the engine's metrics (`METRICS`).
"""

from __future__ import annotations

import itertools
import math
import re
import tomllib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from antislip import _validate
from antislip.control.dhp_controller import DHPSettings
from antislip.control.spec import VelocityControllerSpec
from antislip.errors import AntislipInputError
from antislip.experiments.batch import BatchResult, BatchRun, run_batch
from antislip.experiments.chunks import study_hash
from antislip.experiments.distributed import DaskRunner, LocalRunner
from antislip.experiments.study import RunTable, StudyPlan, run_plan
from antislip.experiments.tracking import TrackingConfig
from antislip.io import json_text
from antislip.loops.log import N_SUMMARY
from antislip.model.plant import PlantConfig

#: Runs a chunk holds by default (one batch-engine call; a few seconds of 10^4-step runs).
DEFAULT_CHUNK = 64
#: Most points a sweep may have (its summaries take about 500 bytes a run).
MAX_POINTS = 10_000_000
#: Memory a planned point holds until its chunk has run (its resolved run, its row) [bytes]:
#: about 4 kB (learn) to 6 kB (track) measured with tracemalloc, with a margin.
POINT_BYTES = 8000
#: Time to resolve one point into its run (``antislip run``'s loader) [s], on one core.
RESOLVE_SECONDS = 5e-3
#: A range with more values than this is kept as a range, not listed.
LAZY_RANGE = 100_000
_RANGE = re.compile(r"^(-?\d+):(-?\d+)(?::(-?\d+))?$")


# --- the grid ------------------------------------------------------------------------------


def _split(text: str, keep_empty: bool = False) -> list[str]:
    """``text`` split at the commas outside brackets, braces and quotes (``[1, 2],[3, 4]``);
    the empty parts are dropped unless ``keep_empty``."""
    parts, depth, quote, start = [], 0, "", 0
    for i, c in enumerate(text):
        if quote:
            quote = "" if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts if p.strip() or keep_empty]


def _value(text: str) -> Any:
    """One grid value as ``--set`` reads it: a TOML value, or else a plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


@dataclass(frozen=True)
class Grid:
    """Scenario keys and the values each takes; the points are their Cartesian product."""

    keys: tuple[str, ...]
    values: tuple[Sequence[Any], ...]

    def __post_init__(self) -> None:
        if len(self.keys) != len(self.values):
            raise AntislipInputError(f"{len(self.keys)} grid keys, {len(self.values)} lists")
        if len(set(self.keys)) != len(self.keys):
            dup = next(k for k in self.keys if self.keys.count(k) > 1)
            raise AntislipInputError(f"--grid {dup}: given twice; give each key once")
        for k, v in zip(self.keys, self.values, strict=True):
            if not v:
                raise AntislipInputError(f"--grid {k}: no values")
        if self.size > MAX_POINTS:
            raise AntislipInputError(f"the grid has {self.size} points; at most {MAX_POINTS}")

    @property
    def size(self) -> int:
        """Number of points."""
        return math.prod(len(v) for v in self.values)

    def points(self) -> list[dict[str, Any]]:
        """Key -> value of every point, in order (the last key varies fastest)."""
        return list(self.iter_points())

    def iter_points(self) -> Iterator[dict[str, Any]]:
        """The points one at a time, in order (none is made before it is asked for)."""
        for p in itertools.product(*self.values):
            yield dict(zip(self.keys, p, strict=True))

    def to_dict(self) -> dict[str, list[Any]]:
        return {k: list(v) for k, v in zip(self.keys, self.values, strict=True)}


def _range(text: str, m: re.Match[str]) -> Sequence[int]:
    """The integers of ``A:B[:STEP]``: a tuple, or past [`LAZY_RANGE`][] values a range
    (its values made as they are used, after the grid's size has been checked).

    Its length is computed from the bounds, so ends of any size (``0:10**20``) are one line,
    never an overflow.
    """
    lo, hi, step = int(m.group(1)), int(m.group(2)), int(m.group(3) or 1)
    n = 0 if step == 0 else max(0, -((lo - hi) // step))  # ceil((hi - lo) / step)
    if step == 0 or n > MAX_POINTS:
        raise AntislipInputError(f"--grid {text!r}: a range A:B:STEP needs STEP != 0 "
                                 f"and at most {MAX_POINTS} values")  # fmt: skip
    r = range(lo, hi, step)
    return r if n > LAZY_RANGE else tuple(r)


def parse_grid(texts: Sequence[str]) -> Grid:
    """``["KEY=V1,V2,...", "KEY=A:B[:STEP]", ...]`` (the ``--grid`` syntax) as a [`Grid`][].

    ``A:B[:STEP]`` is the integers A, A + STEP, ... below B (``seed=0:100``); any other
    value is a comma-separated list, each item read as a TOML value (``0.01``, ``true``,
    ``[0.5, 0.5]``: commas inside brackets or quotes do not split) or else as a plain
    string (``road2``, ``constant:0.5``).
    """
    keys: list[str] = []
    values: list[Sequence[Any]] = []
    for text in texts:
        key, sep, rest = text.partition("=")
        key, rest = key.strip(), rest.strip()
        if not sep or not key or not re.fullmatch(r"[A-Za-z0-9_-]+(\.[A-Za-z0-9_-]+)*", key):
            raise AntislipInputError(
                f"--grid {text!r}: expected KEY.PATH=V1,V2,... or KEY.PATH=A:B, "
                "e.g. controller.dhp.alpha=0.005,0.01 or seed=0:10"
            )
        m = _RANGE.match(rest)
        if m is not None:
            items: Sequence[Any] = _range(text, m)
        else:
            if rest and not all(t.strip() for t in _split(rest, keep_empty=True)):
                raise AntislipInputError(f"--grid {text!r}: an empty value between commas")
            items = tuple(_value(t) for t in _split(rest))
            typed = [(type(v), v) for v in items]  # 1 and true are different values
            twice = [v for i, (c, v) in enumerate(typed) if (c, v) in typed[:i]]
            if twice:
                raise AntislipInputError(f"--grid {text!r}: the value {twice[0]!r} is given twice")
        if not items:
            raise AntislipInputError(f"--grid {text!r}: no values")
        keys.append(key)
        values.append(items)
        if math.prod(len(v) for v in values) > MAX_POINTS:  # before any list is made
            raise AntislipInputError(f"the grid has over {MAX_POINTS} points; give fewer values")
    if not keys:
        raise AntislipInputError("give at least one --grid KEY=VALUES")
    return Grid(tuple(keys), tuple(values))


def check_grid_budget(size: int, steps: int) -> None:
    """Refuse, in one line and before any point is resolved, a grid that would not fit.

    ``size`` points of about ``steps`` steps each: the memory of the planned points, the time
    to resolve them (one core) and the steps of their runs (every core) are checked.
    """
    what = f"a sweep of {size} points"
    shrink = "give fewer grid values (or split the grid over several sweeps)"
    resolving = size * RESOLVE_SECONDS / _validate.STEP_SECONDS  # in steps' worth of time
    _validate.check_budget(what, size * POINT_BYTES, resolving, shrink, cores=1)
    _validate.check_budget(what, size * POINT_BYTES, size * steps, shrink, cores=None)


# --- the plan: points and chunks -------------------------------------------------------------


@dataclass(frozen=True)
class Pretrain:
    """The pretraining a point's DHP controller learns from before it drives (``track``):
    Simulation 1, or the excitation curriculum for the deploy preset.

    Run where the chunk runs (on its worker), once for each distinct pretraining a chunk has.
    """

    seed: int
    steps: int
    settings: DHPSettings
    plant: PlantConfig
    #: The scenario's slip variant: a deploy critic pretrains on the curriculum on its design
    #: plant (experiments.curriculum.pretrained_deploy), as ``antislip track`` does.
    variant: str = "paper"


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep: its batch run, the tracking setup of a tracking run, a pretraining.

    With ``pretrain``, ``run``'s controller is replaced by the one the pretraining learns.
    """

    run: BatchRun
    tracking: TrackingConfig | None = None
    pretrain: Pretrain | None = None

    def __post_init__(self) -> None:
        if (self.run.task == "tracking") != (self.tracking is not None):
            raise AntislipInputError("a tracking point needs its tracking setup (and only it)")


def _tracking_key(point: SweepPoint) -> Any:
    t = point.tracking
    return None if t is None else (t.path, t.posture, t.extra_time)


@dataclass(frozen=True)
class SweepPlan:
    """A sweep ready to run: its points, their chunks and the study's hash.

    Parameters
    ----------
    grid : Grid
        The grid the points come from (point i is ``grid.points()[i]``).
    points : tuple of SweepPoint
        One a grid point, in order.
    chunks : tuple of (start, stop)
        Consecutive slices of ``points``, each one batch-engine call.
    digest : str
        [`study_hash`][antislip.experiments.chunks.study_hash] of the study's definition.
    description : dict
        What the sweep is, for ``summary.json`` and the store's ``study.json``.
    """

    grid: Grid
    points: tuple[SweepPoint, ...] = field(repr=False)
    chunks: tuple[tuple[int, int], ...]
    digest: str
    description: dict[str, Any] = field(default_factory=dict)

    @property
    def tasks(self) -> tuple[str, ...]:
        return tuple(p.run.task for p in self.points)


def make_chunks(points: Sequence[SweepPoint], chunk: int) -> tuple[tuple[int, int], ...]:
    """Consecutive slices of at most ``chunk`` points that share one tracking setup."""
    chunk = _validate.integer("chunk", chunk, 1, 100_000)
    out: list[tuple[int, int]] = []
    start = 0
    for i in range(1, len(points) + 1):
        if (
            i == len(points)
            or i - start >= chunk
            or _tracking_key(points[i]) != _tracking_key(points[start])
        ):
            out.append((start, i))
            start = i
    return tuple(out)


def plan_sweep(
    grid: Grid,
    points: Sequence[SweepPoint],
    points_digest: str,
    chunk: int = DEFAULT_CHUNK,
    description: dict[str, Any] | None = None,
) -> SweepPlan:
    """The plan of ``points`` (one a point of ``grid``), chunked.

    ``points_digest`` is a hash of everything that decides the points' results (the app
    layer's: of every resolved scenario and the files they read); with the chunk
    boundaries it makes the study's hash.
    """
    if len(points) != grid.size:
        raise AntislipInputError(f"{len(points)} points for a grid of {grid.size}")
    chunks = make_chunks(points, chunk)
    definition = {"study": "sweep", "points": points_digest, "chunks": [list(c) for c in chunks]}
    digest = study_hash(definition)
    info = {**(description or {}), "grid": grid.to_dict(), "runs": len(points)}
    info.update(chunks=len(chunks), study_hash=digest)
    return SweepPlan(grid, tuple(points), chunks, digest, info)


# --- one chunk: points -> batch runs -> summary rows (on whichever process runs it) ----------


def _pretrained(pre: Pretrain, cache: dict[Pretrain, VelocityControllerSpec]) -> Any:
    """The spec of the DHP controller ``pre`` learns (as ``antislip track`` pretrains)."""
    from antislip.control.spec import dhp_controller_spec
    from antislip.experiments.learning import simulation1

    if pre not in cache:
        if pre.settings.preset == "deploy":
            from antislip.experiments.curriculum import pretrained_deploy

            ctrl, run = pretrained_deploy(pre.settings, pre.plant, pre.variant, pre.steps, pre.seed)
        else:
            ctrl, run = simulation1(pre.seed, pre.steps, pre.settings, pre.plant)
        if run.status != "ok":
            raise AntislipInputError(
                f"seed {pre.seed}: the pretraining (controller.pretrain_steps) "
                f"{run.status_text}; give controller.weights"
            )
        cache[pre] = dhp_controller_spec(ctrl)
    return cache[pre]


def run_sweep_chunk(points: Sequence[SweepPoint], threads: int | None = None) -> np.ndarray:
    """Summary rows of one chunk of points: one batch-engine call (on a worker or here)."""
    cache: dict[Pretrain, VelocityControllerSpec] = {}
    runs = [
        p.run if p.pretrain is None else replace(p.run, controller=_pretrained(p.pretrain, cache))
        for p in points
    ]
    res = run_batch(runs, points[0].tracking, threads=threads, chunk=max(1, len(runs)))
    return res.summary


# --- running it ------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepResult:
    """A finished sweep: its plan, the summary rows of every run, how it ran."""

    plan: SweepPlan = field(repr=False)
    summary: np.ndarray = field(repr=False)
    skipped_chunks: int = 0
    ran_chunks: int = 0
    runner: str = "local"
    seconds: float = 0.0

    @property
    def batch(self) -> BatchResult:
        """The runs as a [`BatchResult`][antislip.experiments.batch.BatchResult] (its metrics)."""
        return BatchResult(self.summary, self.plan.tasks)

    @property
    def table(self) -> RunTable:
        """The runs as a [`RunTable`][antislip.experiments.study.RunTable]: [`sweep_table`][]'s
        columns, the point's index and the grid's keys as coordinates."""
        coords = ("run", *self.plan.grid.keys)
        return RunTable(sweep_table(self), coords, meta=dict(self.plan.description))


def run_sweep(
    plan: SweepPlan,
    store_folder: str | Path,
    runner: LocalRunner | DaskRunner | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    on_chunk: Callable[[int], None] | None = None,
) -> SweepResult:
    """Run the chunks of ``plan`` not yet in the store at ``store_folder``; every run's rows.

    ``progress(runs_done, runs)`` is called after each chunk, ``on_chunk(index)`` after a
    chunk is written (a test interrupts a sweep there).
    """
    sizes = tuple(b - a for a, b in plan.chunks)
    payloads = tuple(plan.points[a:b] for a, b in plan.chunks)
    study = StudyPlan(run_sweep_chunk, payloads, sizes, plan.digest, plan.description)
    done = run_plan(study, runner, store_folder, progress=progress, on_chunk=on_chunk)
    return SweepResult(plan, done.rows(N_SUMMARY), done.kept_chunks, done.ran_chunks,
                       done.runner, done.seconds)  # fmt: skip


# --- the table ---------------------------------------------------------------------------------


def _column(values: Sequence[Any]) -> np.ndarray:
    """A grid column with one type: bool, int, float (ints and floats mixed) or text."""
    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=np.int64)
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=float)
    return np.array([v if isinstance(v, str) else json_text(v).strip() for v in values])


def sweep_table(result: SweepResult) -> dict[str, np.ndarray]:
    """The tidy table: ``run``, the grid's keys, ``task`` and the metrics; one row a run."""
    points = result.plan.grid.points()
    cols: dict[str, np.ndarray] = {"run": np.arange(len(points), dtype=np.int64)}
    for key in result.plan.grid.keys:
        cols[key] = _column([p[key] for p in points])
    table = result.batch.table()
    for name, col in table.items():
        if name in cols:  # a grid key named like a metric keeps both
            name = f"metric.{name}"
        cols[name] = col
    return cols


__all__ = [
    "DEFAULT_CHUNK",
    "Grid",
    "Pretrain",
    "SweepPlan",
    "SweepPoint",
    "SweepResult",
    "check_grid_budget",
    "make_chunks",
    "parse_grid",
    "plan_sweep",
    "run_sweep",
    "run_sweep_chunk",
    "sweep_table",
]
