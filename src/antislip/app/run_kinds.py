"""Running a resolved [`antislip.app.schema.Scenario`][]: ``antislip run`` and every command.

Each command line (``simulate``, ``learn``, ``track``, ``reproduce``, ``montecarlo``, ``run``)
resolves its flags or its file into a scenario and calls [`run_scenario`][]: one
implementation per kind of run.
The output folder always gets the resolved ``scenario.toml``, so any result can be re-run.
"""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from antislip.app.exits import EXIT_DIVERGED, EXIT_INTERRUPTED, one_line
from antislip.app.schema import (
    COPIED_NAMES,
    SCENARIO_FILE,
    SIMULATION1_COMMANDS,
    ControllerSpec,
    MonteCarloSpec,
    Scenario,
    SimulateSpec,
    reproduce_config,
)
from antislip.control.dhp_controller import DHPController
from antislip.errors import AntislipInputError
from antislip.model.plant import PlantConfig

TYPE_CHECKING = False
if TYPE_CHECKING:
    from antislip.experiments.longrun import LongRunOptions


def write_resolved(
    scenario: Scenario, folder: str | os.PathLike[str], final: str | os.PathLike[str] | None = None
) -> Scenario:
    """Write ``scenario.toml`` (the resolved scenario) into ``folder``, atomically.

    Files it refers to are copied beside it (``initial_weights.npz``, ``commands.csv``,
    ``torques.csv``), each read once (a regular file, size-limited) and written through a
    fresh temporary file, and referred to by those names, so the folder is self-contained.
    ``folder`` is the stage of a [`ResultFolder`][antislip.io.ResultFolder] whose files move to
    ``final`` (default ``folder``) at the end.

    Returns
    -------
    Scenario
        The scenario with its file paths pointing at the copies in ``folder``: the run reads
        exactly the bytes the folder keeps.
    """
    from antislip.io import MAX_CSV_BYTES, MAX_NPZ_BYTES, read_regular_file, write_bytes, write_text

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    scn = scenario

    def copy(src: str, name: str, limit: int) -> str:
        try:
            data = read_regular_file(src, limit=limit, what=name)
        except AntislipInputError as exc:
            raise AntislipInputError(f"{src}: {exc}") from None
        return str(write_bytes(out / name, data).resolve())

    if scn.controller is not None and scn.controller.weights is not None:
        w = copy(scn.controller.weights, COPIED_NAMES["weights"], MAX_NPZ_BYTES)
        scn = dataclasses.replace(scn, controller=dataclasses.replace(scn.controller, weights=w))
    if scn.learn is not None and scn.learn.commands != SIMULATION1_COMMANDS:
        c = copy(scn.learn.commands, COPIED_NAMES["commands"], MAX_CSV_BYTES)
        scn = dataclasses.replace(scn, learn=dataclasses.replace(scn.learn, commands=c))
    if scn.montecarlo is not None and scn.montecarlo.weights is not None:
        w = copy(scn.montecarlo.weights, COPIED_NAMES["weights"], MAX_NPZ_BYTES)
        scn = dataclasses.replace(scn, montecarlo=dataclasses.replace(scn.montecarlo, weights=w))
    if scn.simulate is not None and scn.simulate.torque_csv is not None:
        c = copy(scn.simulate.torque_csv, COPIED_NAMES["torque_csv"], MAX_CSV_BYTES)
        scn = dataclasses.replace(scn, simulate=dataclasses.replace(scn.simulate, torque_csv=c))
    write_text(out / SCENARIO_FILE, scn.to_toml(relative_to=out.resolve()))
    return scn


class PretrainingDiverged(Exception):
    """The pretraining of a track scenario's controller diverged (exit code 3, one line)."""


def _dhp_controller(scn: Scenario, quiet: bool = False) -> DHPController:
    """The DHP controller a scenario starts from: its weights file, pretrained, or fresh."""
    from antislip.experiments.curriculum import pretrained_deploy
    from antislip.experiments.learning import simulation1

    ctl = scn.controller or ControllerSpec()
    if ctl.weights is not None:
        loaded = DHPController.load(ctl.weights, params=scn.vehicle)  # checked on resolve
        return DHPController(ctl.dhp, scn.vehicle, scn.T, scn.seed, state=loaded.state)
    if scn.kind == "track" and ctl.pretrain_steps > 0:
        deploy = ctl.dhp.preset == "deploy"
        if not quiet:
            # stdout: the command's own report (stderr carries only the one-line error)
            what = "the excitation curriculum" if deploy else "Simulation 1"
            print(
                f"pretraining the adaptive critic: {what}, seed {scn.seed}, "
                f"{ctl.pretrain_steps} steps"
            )
        plant = PlantConfig(params=scn.vehicle, T=scn.T, substeps=scn.substeps)
        if deploy:  # on the plant it drives, on the ground its baseline was designed for
            ctrl, run = pretrained_deploy(ctl.dhp, plant, scn.variant, ctl.pretrain_steps, scn.seed)
        else:
            ctrl, run = simulation1(scn.seed, ctl.pretrain_steps, ctl.dhp, plant)
        if run.status != "ok":
            raise PretrainingDiverged(f"pretraining (controller.pretrain_steps) {run.status_text}")
        return ctrl
    return DHPController(ctl.dhp, scn.vehicle, scn.T, scn.seed)


class _Outcome(NamedTuple):
    """How a run ended: the exit code and its report (stdout if 0, else one stderr line).

    Printed once the result folder is in place, so a report never names files that a
    failure at the end (a folder in the way) kept from being written.
    """

    code: int
    report: str
    #: A report of several lines (a table, a list of verdicts) whose line breaks are its own;
    #: what it quotes from outside (a folder's name) must be escaped where it is put in.
    multiline: bool = False


class _Context(NamedTuple):
    """Where a run writes (its stage, moved to ``out`` at the end) and how it is carried out
    (never what it computes): long-run options, progress, threads, Dask."""

    stage: Path
    out: Path
    options: LongRunOptions | None = None
    quiet: bool = False
    threads: int | None = None
    dask: str | None = None


def _build_simulate(scn: Scenario, cx: _Context) -> tuple[Any, Any, np.ndarray]:
    from antislip.model import plant

    s = scn.simulate or SimulateSpec()
    cfg = scn.plant_config()
    n = max(1, round(s.duration / cfg.T))
    if s.torque_steps is not None:
        u = plant.stepped_torques(plant.parse_steps(s.torque_steps), n, cfg.T)
    elif s.torque_csv is not None:
        u = plant.stepped_torques(plant.read_torque_csv(s.torque_csv), n, cfg.T)
    else:
        tl, tr = s.torque or (2.0, 2.0)
        u = plant.constant_torques(tl, tr, n)
    return s, cfg, u


def _run_simulate(job: tuple[Any, Any, np.ndarray], scn: Scenario, cx: _Context) -> Any:
    from antislip.model import plant

    s, cfg, u = job
    return plant.simulate(u, cfg, plant.initial_state(*s.start))


def _write_simulate(run: Any, job: tuple[Any, Any, np.ndarray], cx: _Context) -> _Outcome:
    """The open-loop record's files: run.npz and, of a run that did not blow up, path.png."""
    from antislip.experiments import plotting
    from antislip.writers.run_files import write_figures, write_open_loop_files

    s, cfg, u = job
    stage, out = cx.stage, cx.out
    n = u.shape[0]
    write_open_loop_files(run, stage)
    finite = all(np.all(np.isfinite(a)) for a in run.arrays().values())
    if run.status != "ok" or not finite:
        what = run.status_text if run.status != "ok" else "diverged"
        return _Outcome(EXIT_DIVERGED, f"the simulation {what}; wrote {out / 'run.npz'}")
    fig = plotting.plot_path(
        run,
        cfg.road,
        title=f"open loop on {cfg.road.name}, {cfg.variant} variant, {s.duration:g} s",
        b=cfg.params.b,
    )
    write_figures({"path.png": fig}, stage)
    return _Outcome(
        0,
        f"simulated {n} steps ({s.duration:g} s) on {cfg.road.name} [{cfg.variant}]: "
        f"final x={run.x[-1]:.3f} m, y={run.y[-1]:.3f} m, theta={run.theta[-1]:.3f} rad, "
        f"v={run.v[-1]:.3f} m/s; wrote {out / 'run.npz'} and {out / 'path.png'}",
    )


def _build_learn(scn: Scenario, cx: _Context) -> DHPController:
    return _dhp_controller(scn)


def _run_learn(ctrl: DHPController, scn: Scenario, cx: _Context) -> Any:
    from antislip.app.long_runs import run_learn

    return run_learn(scn, cx.stage, cx.out, ctrl, cx.options, cx.quiet)


def _write_learn(res: Any, ctrl: DHPController, cx: _Context) -> _Outcome:
    from antislip.app.long_runs import write_learn

    return _Outcome(*write_learn(res, ctrl, cx.stage, cx.out))


def _build_track(scn: Scenario, cx: _Context) -> tuple[Any, Any, str]:
    """(velocity controller spec, tracking config, controller name) of a track scenario."""
    from antislip.control.registry import REGISTRY
    from antislip.experiments.tracking import TrackingConfig

    ctl = scn.controller or ControllerSpec()
    spec = scn.velocity_spec(_dhp_controller(scn) if REGISTRY.get(ctl.name).learns else None)
    assert scn.path is not None and scn.posture is not None  # resolved for kind "track"
    cfg = TrackingConfig(scn.plant_config(), scn.path, scn.posture, scn.extra_time, scn.faults)
    return spec, cfg, ctl.name


def _run_track(job: tuple[Any, Any, str], scn: Scenario, cx: _Context) -> Any:
    from antislip.app.long_runs import track_long
    from antislip.experiments.tracking import track

    spec, cfg, _ = job
    return track(spec, cfg, **track_long(scn, cx.stage, cx.out, cx.options, cx.quiet))


def _write_track(res: Any, job: tuple[Any, Any, str], cx: _Context) -> _Outcome:
    """The tracking record's files: run.npz, metrics.json and, of a finished run, figures."""
    from antislip.experiments.metrics import tracking_summary
    from antislip.experiments.plotting import tracking_figures
    from antislip.writers.run_files import write_figures, write_tracking_files

    _, cfg, name = job
    stage, out = cx.stage, cx.out
    stopped = res.metrics.get("interrupted_at")
    status = res.status_text if stopped is None else f"interrupted at step {stopped}"
    summary = tracking_summary(res)  # a path distance a step: once, for the file and the line
    write_tracking_files(res, stage, status, summary)
    if stopped is not None:
        return _Outcome(
            EXIT_INTERRUPTED,
            f"{status}; wrote what was logged to {out} (continue with --resume {out})",
        )
    if res.status != "ok":
        return _Outcome(
            EXIT_DIVERGED, f"the tracking run {res.status_text}; wrote what was logged to {out}"
        )
    title = f"{name} velocity control on {cfg.plant.road.name}, {cfg.plant.variant} variant"
    write_figures(tracking_figures(res, cfg.plant.road, title, cfg.plant.params.b), stage)
    return _Outcome(
        0,
        f"tracked the path with {name} on {cfg.plant.road.name} [{cfg.plant.variant}]: "
        f"RMS v error {summary['rms_v_error']:.4g} m/s, omega {summary['rms_omega_error']:.4g} "
        f"rad/s, max path deviation {summary['max_path_deviation']:.3g} m; wrote {out}",
    )


def _run_reproduce(job: None, scn: Scenario, cx: _Context) -> Any:
    from antislip.writers.reproduction import reproduce

    return reproduce(cx.out, reproduce_config(scn))


def _write_reproduce(metrics: Any, job: None, cx: _Context) -> _Outcome:
    from antislip.experiments.reproduce import verdicts

    rows = [f"{r['verdict']:>15}  [{r['variant']}] {r['claim']}" for r in verdicts(metrics)]
    return _Outcome(0, "\n".join(rows), multiline=True)


def _run_montecarlo(job: None, scn: Scenario, cx: _Context) -> Any:
    from antislip.experiments.chunks import STORE_NAME
    from antislip.experiments.montecarlo import run_montecarlo

    mc = scn.montecarlo or MonteCarloSpec()
    options: dict[str, Any] = {"seed": scn.seed}
    if mc.study == "sim1":
        options.update(steps=mc.steps, variant=mc.variant)
    else:
        options.update(
            rho_range=mc.rho_range,
            width_range=mc.width_range,
            variants=mc.variants,
            controllers=mc.controllers,
            dhp_seed=mc.dhp_seed,
        )
        if mc.weights is not None:
            options["dhp_start"] = DHPController.load(mc.weights)
    # Finished chunks go straight to OUT/chunks (not the stage): a killed study goes on.
    return run_montecarlo(
        mc.study, mc.runs, quiet=cx.quiet, threads=cx.threads, dask=cx.dask,
        store=cx.out / STORE_NAME, **options,
    )  # fmt: skip


def _write_montecarlo(result: Any, job: None, cx: _Context) -> _Outcome:
    """The study's files (runs.csv, summary.json, figures) and its table."""
    from antislip.experiments.montecarlo import study_report
    from antislip.experiments.study_summary import summarize
    from antislip.writers.study_files import write_montecarlo_files

    summary = summarize(result)
    write_montecarlo_files(result, cx.stage, summary)
    return _Outcome(0, study_report(result, summary, one_line(str(cx.out))), multiline=True)


def _nothing(scn: Scenario, cx: _Context) -> None:
    return None


#: Figures each kind wrote before result folders kept a manifest (removed when not rewritten).
_FIGURES = {
    "simulate": ("path.png",),
    "learn": ("tracking.png", "weights.png"),
    "track": ("path.png", "v.png", "omega.png"),
}


class RunKind(NamedTuple):
    """How one kind of run is carried out: ``build`` its inputs from the scenario, ``run``
    them (the experiment returns its record), ``write`` the record's files into the stage
    and say how it ended. ``long``: it runs in chunks with checkpoints and ``--resume``."""

    build: Callable[[Scenario, _Context], Any]
    run: Callable[[Any, Scenario, _Context], Any]
    write: Callable[[Any, Any, _Context], _Outcome]
    long: bool = False


#: Every kind of run: the one table ``run_scenario`` reads.
RUN_KINDS: dict[str, RunKind] = {
    "simulate": RunKind(_build_simulate, _run_simulate, _write_simulate),
    "learn": RunKind(_build_learn, _run_learn, _write_learn, long=True),
    "track": RunKind(_build_track, _run_track, _write_track, long=True),
    "montecarlo": RunKind(_nothing, _run_montecarlo, _write_montecarlo),
    "reproduce": RunKind(_nothing, _run_reproduce, _write_reproduce),
}


def _check_threads(threads: int) -> None:
    """Refuse a thread count numba cannot run (it would raise a plain ``ValueError``)."""
    from antislip import _validate

    _validate.thread_count("threads", threads)


def run_scenario(
    scenario: Scenario,
    *,
    quiet: bool = False,
    threads: int | None = None,
    command: str = "",
    learn_options: LongRunOptions | None = None,
    dask: str | None = None,
) -> int:
    """Run a scenario, write its results and ``scenario.toml`` into its output folder.

    The folder is locked against a second writer and every file is written into a private
    stage that moves into place when the run ends ([`ResultFolder`][antislip.io.ResultFolder]), so
    an error, Ctrl-C or SIGTERM leaves the folder as it was and a folder never mixes two
    runs. ``quiet`` (no progress bar) and ``threads`` (numba threads) change how a Monte
    Carlo study runs, never what it computes, so they are not part of the scenario; nor is
    ``dask`` (a Monte Carlo study's chunks on a Dask scheduler or ``local:N``). Returns
    the exit code: 0 done, 3 the run diverged (what was logged is written), 130 a learn or
    track run was interrupted (what was done is written; ``learn_options``: the long run's
    checkpoints, full log, resume, [`LongRunOptions`][antislip.experiments.longrun.LongRunOptions]).
    Bad input raises [`AntislipInputError`][antislip.errors.AntislipInputError].
    """
    from antislip.io import ResultFolder

    if threads is not None and dask is None:  # a Dask worker checks its own thread count
        _check_threads(threads)
    elif threads is not None:  # ... within what this machine cannot know: at least 1
        from antislip import _validate

        _validate.integer("threads", threads, 1, 1 << 20)
    kind = scenario.kind
    how = RUN_KINDS[kind]
    try:
        # The reproduction stages and lists its own files; the lock and scenario.toml are ours.
        with ResultFolder(
            scenario.output, manifest=kind != "reproduce", stale=_FIGURES.get(kind, ())
        ) as rf:
            cx = _Context(rf.stage, rf.folder, learn_options, quiet, threads, dask)
            if kind == "reproduce":  # its scenario.toml last: it writes the folder itself
                record = how.run(None, scenario, cx)
                write_resolved(scenario, rf.stage, rf.folder)
                outcome = how.write(record, None, cx)
            else:
                staged = write_resolved(scenario, rf.stage, rf.folder)
                job = how.build(staged, cx)
                outcome = how.write(how.run(job, staged, cx), job, cx)
    except PretrainingDiverged as exc:
        outcome = _Outcome(EXIT_DIVERGED, f"{exc}; nothing written")
    else:
        if how.long and outcome.code != EXIT_INTERRUPTED:
            from antislip.writers.run_folder import discard_run_dir

            discard_run_dir(scenario.output)  # its results are in place: no resume needed
    if outcome.code == 0 and outcome.multiline:  # its own lines kept, each one escaped
        print("\n".join(one_line(line) for line in outcome.report.split("\n")))
    elif outcome.code == 0:
        print(one_line(outcome.report))
    else:
        print(f"antislip {command or kind}: {one_line(outcome.report)}", file=sys.stderr)
    return outcome.code


__all__ = [
    "EXIT_DIVERGED",
    "RUN_KINDS",
    "PretrainingDiverged",
    "RunKind",
    "run_scenario",
    "write_resolved",
]
