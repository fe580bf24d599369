"""``antislip sweep``: a grid over scenario keys, each point resolved, run here or on Dask.

Every point of the grid ([`parse_grid`][antislip.experiments.sweep.parse_grid]) is the base
scenario (``--scenario FILE``, or the defaults of ``--kind``) with ``--set`` and the
point's values laid over it, resolved and checked by
[`load_scenario`][antislip.app.resolve.load_scenario] as ``antislip run`` would: a bad key or value
fails in one line naming the point before any run starts. [`plan_points`][] turns the
resolved scenarios into the batch runs of [`antislip.experiments.sweep`][] and hashes
what decides their results (each resolved scenario, with the weights files it reads by
content), so the chunk store of the output folder is bound to this study.

[`sweep_command`][] runs the plan with the runner ``--dask`` asks for
([`antislip.experiments.distributed`][]), keeps each chunk in ``OUT/chunks`` as it
finishes, and writes ``runs.csv`` (and ``runs.parquet``), ``summary.json`` and the figures
into ``OUT`` when every chunk is in: the same command run again after a kill goes on from
the chunks kept and ends with the same files.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from antislip.app.inputs import read_command_csv
from antislip.app.resolve import load_scenario
from antislip.app.schema import SIMULATION1_COMMANDS, Scenario
from antislip.control.dhp_controller import DHPController
from antislip.control.registry import REGISTRY
from antislip.errors import AntislipInputError
from antislip.experiments.batch import BatchRun
from antislip.experiments.chunks import STORE_NAME, file_digest
from antislip.experiments.longrun import stepped_source
from antislip.experiments.sweep import (
    DEFAULT_CHUNK,
    Grid,
    Pretrain,
    SweepPlan,
    SweepPoint,
    SweepResult,
    check_grid_budget,
    plan_sweep,
    run_sweep,
)
from antislip.experiments.tracking import TrackingConfig
from antislip.io import json_text
from antislip.model.plant import PlantConfig

#: The scenario kinds a sweep runs.
SWEEP_KINDS = ("learn", "track")
DEFAULT_SWEEP_OUTPUT = "out/sweep"


def _label(i: int, point: Mapping[str, Any]) -> str:
    shown = ", ".join(f"{k}={v!r}" for k, v in point.items())
    return f"sweep point {i} ({shown})"


def _controller_spec(scn: Scenario, loaded: dict[str, DHPController]) -> Any:
    """The velocity controller spec of a resolved scenario (as ``antislip track`` builds it;
    a learning one from its weights file, each file read once, or fresh from the seed)."""
    ctl = scn.controller
    assert ctl is not None  # resolved for kinds learn and track
    start = None
    if REGISTRY.get(ctl.name).learns and ctl.weights is not None:
        if ctl.weights not in loaded:
            loaded[ctl.weights] = DHPController.load(ctl.weights, params=scn.vehicle)
        state = loaded[ctl.weights].state
        start = DHPController(ctl.dhp, scn.vehicle, scn.T, scn.seed, state=state)
    return scn.velocity_spec(start)


def point_of(scn: Scenario, loaded: dict[str, DHPController] | None = None) -> SweepPoint:
    """The sweep point (batch run) of one resolved ``learn`` or ``track`` scenario: the run
    ``antislip run`` does for it, with its disturbance, command CSV and weight decimation.

    Raises
    ------
    AntislipInputError
        For another kind.
    """
    if scn.kind not in SWEEP_KINDS:
        raise AntislipInputError(f"kind = {scn.kind!r}; a sweep runs kind 'learn' or 'track'")
    spec = _controller_spec(scn, {} if loaded is None else loaded)
    plant = scn.plant_config()  # its disturbance too: the batch engine draws it as a run does
    if scn.kind == "learn":
        assert scn.learn is not None
        lrn = scn.learn
        commands = None
        if lrn.commands != SIMULATION1_COMMANDS:  # as `antislip learn` holds a command CSV
            commands = stepped_source(read_command_csv(lrn.commands), plant.T)(0, lrn.steps)
        run = BatchRun(
            spec, plant, "simulation1", steps=lrn.steps, faults=scn.faults, commands=commands,
            decimation=lrn.decimation,
        )  # fmt: skip
        return SweepPoint(run)
    assert scn.path is not None and scn.posture is not None and scn.controller is not None
    tracking = TrackingConfig(plant, scn.path, scn.posture, scn.extra_time, scn.faults)
    ctl = scn.controller
    pretrain = None
    if REGISTRY.get(ctl.name).learns and ctl.weights is None and ctl.pretrain_steps > 0:
        pc = PlantConfig(params=scn.vehicle, T=scn.T, substeps=scn.substeps)
        pretrain = Pretrain(scn.seed, ctl.pretrain_steps, ctl.dhp, pc, scn.variant)
    return SweepPoint(BatchRun(spec, plant, "tracking", faults=scn.faults), tracking, pretrain)


def _definition(scn: Scenario, digests: dict[str, str]) -> dict[str, Any]:
    """A point's resolved scenario as the study hash sees it: files by content, not path."""
    d = scn.to_dict()
    d.pop("output", None)
    ctl = d.get("controller", {})
    if scn.controller is not None and scn.controller.weights is not None:
        path = scn.controller.weights
        if path not in digests:
            digests[path] = file_digest(path)
        ctl["weights"] = f"sha256:{digests[path]}"
    if scn.learn is not None and scn.learn.commands != SIMULATION1_COMMANDS:
        path = scn.learn.commands
        if path not in digests:
            digests[path] = file_digest(path)
        d["learn"]["commands"] = f"sha256:{digests[path]}"
    return d


def plan_points(
    grid: Grid,
    scenario: str | None = None,
    sets: Mapping[str, Any] | None = None,
    kind: str = "learn",
    chunk: int = DEFAULT_CHUNK,
) -> SweepPlan:
    """Resolve every point of ``grid`` over the base ``scenario`` (or ``kind``'s defaults).

    Raises
    ------
    AntislipInputError
        One line naming the point, for a bad key or value, a kind other than learn or
        track.
    """
    if kind not in SWEEP_KINDS:
        raise AntislipInputError(f"--kind {kind!r}: allowed: {', '.join(SWEEP_KINDS)}")
    for key in grid.keys:
        if key == "kind" or key.split(".")[0] == "output":
            raise AntislipInputError(f"--grid {key}: the points of a sweep share kind and output")
    base = dict(sets or {})
    if scenario is None:
        base.setdefault("kind", kind)
    hasher = hashlib.sha256()
    digests: dict[str, str] = {}
    loaded: dict[str, DHPController] = {}
    points: list[SweepPoint] = []
    for i, values in enumerate(grid.iter_points()):
        try:
            scn = load_scenario(scenario, {**base, **values})
            points.append(point_of(scn, loaded))
            hasher.update(json_text(_definition(scn, digests)).encode())
        except AntislipInputError as exc:
            raise AntislipInputError(f"{_label(i, values)}: {exc}") from None
        if i == 0:  # the size is checked before any other point is resolved
            first = points[0]
            steps = first.tracking.n_steps if first.tracking else first.run.steps or 10_000
            check_grid_budget(grid.size, steps)
    description = {
        "kind": scn.kind,
        "base_scenario": None if scenario is None else str(Path(scenario).resolve()),
        "set": dict(sets or {}),
        "chunk": chunk,
    }
    return plan_sweep(grid, points, hasher.hexdigest(), chunk, description)


def sweep_command(
    grid: Grid,
    out: str | Path,
    *,
    scenario: str | None = None,
    sets: Mapping[str, Any] | None = None,
    kind: str = "learn",
    chunk: int = DEFAULT_CHUNK,
    dask: str | None = None,
    threads: int | None = None,
    figures: bool = True,
    quiet: bool = False,
    on_chunk: Callable[[int], None] | None = None,
) -> SweepResult:
    """Plan, run (resuming from ``OUT/chunks``) and write a sweep; print its summary line."""
    from antislip import _validate
    from antislip.experiments.distributed import make_runner
    from antislip.experiments.progress import ProgressBar
    from antislip.experiments.sweep_report import summarize_sweep, summary_line
    from antislip.io import ResultFolder
    from antislip.writers.study_files import write_sweep_files

    if threads is not None and dask is None:
        _validate.thread_count("threads", threads)
    elif threads is not None:  # a worker's own cores are not this machine's: at least 1
        _validate.integer("threads", threads, 1, 1 << 20)
    plan = plan_points(grid, scenario, sets, kind, chunk)
    with ResultFolder(out) as rf:
        bar = ProgressBar("sweep", enabled=False if quiet else None)
        try:
            with make_runner(dask, threads) as runner:
                result = run_sweep(
                    plan, rf.folder / STORE_NAME, runner, progress=bar, on_chunk=on_chunk
                )
        finally:
            bar.close()
        write_sweep_files(result, rf.stage, figures=figures)
    print(f"{summary_line(result, summarize_sweep(result))}; wrote {rf.folder}")
    return result


def parse_sets(texts: Sequence[str] | None) -> dict[str, Any]:
    """``--set KEY.PATH=VALUE`` flags as overrides (as ``antislip run`` reads them: each key
    once)."""
    from antislip.app.inputs import parse_assignments

    return parse_assignments(texts)


__all__ = ["DEFAULT_SWEEP_OUTPUT", "SWEEP_KINDS", "parse_sets", "plan_points", "point_of",
           "sweep_command"]  # fmt: skip
