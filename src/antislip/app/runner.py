"""Running a resolved :class:`antislip.app.schema.Scenario`: ``antislip run`` and every command.

Each command line (``simulate``, ``learn``, ``track``, ``reproduce``, ``montecarlo``, ``run``)
resolves its flags or its file into a scenario and calls :func:`run_scenario`: one
implementation per kind of run.
The output folder always gets the resolved ``scenario.toml``, so any result can be re-run.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from antislip.app.inputs import read_command_csv
from antislip.app.schema import (
    COPIED_NAMES,
    SCENARIO_FILE,
    SIMULATION1_COMMANDS,
    ControllerSpec,
    LearnSpec,
    MonteCarloSpec,
    Scenario,
    SimulateSpec,
)
from antislip.control.dhp_controller import DHPController
from antislip.errors import AntislipInputError
from antislip.model.plant import PlantConfig


def write_resolved(scenario: Scenario, folder: str | os.PathLike[str]) -> Path:
    """Write ``scenario.toml`` (the resolved scenario) into ``folder``, atomically.

    Files it refers to are copied beside it (``initial_weights.npz``, ``commands.csv``,
    ``torques.csv``) and referred to by those names, so the folder is self-contained.
    """
    from antislip.io import write_text

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    scn = scenario

    def copy(src: str, name: str) -> str:
        dest = out / name
        if not (dest.exists() and os.path.samefile(src, dest)):
            tmp = out / f".{name}.tmp"
            shutil.copyfile(src, tmp)
            os.replace(tmp, dest)
        return str(dest.resolve())

    try:
        if scn.controller is not None and scn.controller.weights is not None:
            w = copy(scn.controller.weights, COPIED_NAMES["weights"])
            scn = dataclasses.replace(
                scn, controller=dataclasses.replace(scn.controller, weights=w)
            )
        if scn.learn is not None and scn.learn.commands != SIMULATION1_COMMANDS:
            c = copy(scn.learn.commands, COPIED_NAMES["commands"])
            scn = dataclasses.replace(scn, learn=dataclasses.replace(scn.learn, commands=c))
        if scn.montecarlo is not None and scn.montecarlo.weights is not None:
            w = copy(scn.montecarlo.weights, COPIED_NAMES["weights"])
            scn = dataclasses.replace(
                scn, montecarlo=dataclasses.replace(scn.montecarlo, weights=w)
            )
        if scn.simulate is not None and scn.simulate.torque_csv is not None:
            c = copy(scn.simulate.torque_csv, COPIED_NAMES["torque_csv"])
            scn = dataclasses.replace(scn, simulate=dataclasses.replace(scn.simulate, torque_csv=c))
    except OSError as exc:
        raise AntislipInputError(f"cannot copy into {str(out)!r}: {exc.strerror or exc}") from None
    return write_text(out / SCENARIO_FILE, scn.to_toml(relative_to=out.resolve()))


def _dhp_controller(scn: Scenario, quiet: bool = False) -> DHPController:
    """The DHP controller a scenario starts from: its weights file, pretrained, or fresh."""
    from antislip.experiments.learning import simulation1

    ctl = scn.controller or ControllerSpec()
    if ctl.weights is not None:
        loaded = DHPController.load(ctl.weights, params=scn.vehicle)
        return DHPController(ctl.dhp, scn.vehicle, scn.T, scn.seed, state=loaded.state)
    if scn.kind == "track" and ctl.pretrain_steps > 0:
        if not quiet:
            print(
                f"pretraining the adaptive critic: Simulation 1, seed {scn.seed}, "
                f"{ctl.pretrain_steps} steps",
                file=sys.stderr,
            )
        plant = PlantConfig(params=scn.vehicle, T=scn.T, substeps=scn.substeps)
        ctrl, run = simulation1(scn.seed, ctl.pretrain_steps, ctl.dhp, plant)
        if run.status != "ok":
            raise AntislipInputError(f"pretraining (controller.pretrain_steps) {run.status_text}")
        return ctrl
    return DHPController(ctl.dhp, scn.vehicle, scn.T, scn.seed)


def _run_simulate(scn: Scenario, out: Path) -> int:
    from antislip.experiments import plotting
    from antislip.io import save_figure, write_npz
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
    run = plant.simulate(u, cfg, plant.initial_state(*s.start))
    write_npz(out / "run.npz", run.arrays())
    if not all(np.all(np.isfinite(a)) for a in run.arrays().values()):
        print(f"antislip run: the simulation diverged; wrote {out / 'run.npz'}", file=sys.stderr)
        return 3
    fig = plotting.plot_path(
        run,
        cfg.road,
        title=f"open loop on {cfg.road.name}, {cfg.variant} variant, {s.duration:g} s",
        b=cfg.params.b,
    )
    save_figure(fig, out / "path.png")
    print(
        f"simulated {n} steps ({s.duration:g} s) on {cfg.road.name} [{cfg.variant}]: "
        f"final x={run.x[-1]:.3f} m, y={run.y[-1]:.3f} m, theta={run.theta[-1]:.3f} rad, "
        f"v={run.v[-1]:.3f} m/s; wrote {out / 'run.npz'} and {out / 'path.png'}"
    )
    return 0


def _run_learn(scn: Scenario, out: Path) -> int:
    from antislip.experiments import plotting
    from antislip.experiments.learning import (
        run_learning,
        simulation1_commands,
        write_learning_files,
    )
    from antislip.io import save_figure
    from antislip.model import plant as plant_mod

    lrn = scn.learn or LearnSpec()
    cfg = scn.plant_config()
    ctrl = _dhp_controller(scn)
    if lrn.commands == SIMULATION1_COMMANDS:
        commands = simulation1_commands(lrn.steps, cfg.T)
    else:
        commands = plant_mod.stepped_torques(read_command_csv(lrn.commands), lrn.steps, cfg.T)
    run = run_learning(ctrl, commands, cfg, decimation=lrn.decimation, faults=scn.faults)
    write_learning_files(run, out)
    ctrl.save(out / "weights.npz")
    save_figure(plotting.plot_learning_tracking(run), out / "tracking.png")
    save_figure(plotting.plot_learning_weights(run), out / "weights.png")
    m = run.metrics
    if run.status != "ok":
        print(f"antislip run: {run.status_text}; wrote what was logged to {out}", file=sys.stderr)
        return 3

    def num(x: float | None, unit: str) -> str:
        return "n/a (run shorter than 3000 steps)" if x is None else f"{x:.4g} {unit}"

    print(
        f"seed {m['seed']}: {m['status']}, RMS after step 3000: v {num(m['rms_v_error'], 'm/s')}, "
        f"omega {num(m['rms_omega_error'], 'rad/s')}; weights settled at step "
        f"{m['weights_settled_step']}; success={m['success']}; wrote {out}"
    )
    return 0


def _run_track(scn: Scenario, out: Path) -> int:
    from antislip.experiments import plotting
    from antislip.experiments.metrics import segment_metrics, tracking_summary
    from antislip.experiments.tracking import (
        TrackingConfig,
        dhp_controller_spec,
        fuzzy_controller,
        pi_controller,
        track,
    )
    from antislip.io import save_figure, write_json, write_npz

    ctl = scn.controller or ControllerSpec()
    if ctl.name == "dhp":
        ctrl = _dhp_controller(scn)
        spec = dhp_controller_spec(ctrl)
    elif ctl.name == "pi":
        spec = pi_controller(ctl.pi)
    else:
        spec = fuzzy_controller(ctl.fuzzy)
    assert scn.path is not None and scn.posture is not None  # resolved for kind "track"
    cfg = TrackingConfig(scn.plant_config(), scn.path, scn.posture, scn.extra_time, scn.faults)
    res = track(spec, cfg)
    arrays = res.arrays()
    arrays["final_state"] = res.final_state
    write_npz(out / "run.npz", arrays)
    summary = tracking_summary(res)
    write_json(
        out / "metrics.json",
        _jsonable(
            {
                "status": res.status_text,
                "summary": summary,
                "segments": segment_metrics(res),
                "config": res.config,
            }
        ),
    )
    if res.status != "ok":
        print(
            f"antislip run: the tracking run {res.status_text}; wrote what was logged to {out}",
            file=sys.stderr,
        )
        return 3
    title = f"{ctl.name} velocity control on {cfg.plant.road.name}, {cfg.plant.variant} variant"
    save_figure(
        plotting.plot_path(res, cfg.plant.road, title=title, b=cfg.plant.params.b), out / "path.png"
    )
    for q in ("v", "omega"):
        save_figure(
            plotting.plot_velocity_segments(res, q, title=f"{q}(t), {title}"), out / f"{q}.png"
        )
    print(
        f"tracked the left turn with {ctl.name} on {cfg.plant.road.name} [{cfg.plant.variant}]: "
        f"RMS v error {summary['rms_v_error']:.4g} m/s, omega {summary['rms_omega_error']:.4g} "
        f"rad/s, max path deviation {summary['max_path_deviation']:.3g} m; wrote {out}"
    )
    return 0


def _jsonable(obj: Any) -> Any:
    """``obj`` with non-finite floats (infinite zone bounds) spelled as strings, for JSON."""
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return repr(obj)
    return obj


def _run_reproduce(scn: Scenario, out: Path) -> int:
    from antislip.experiments.reproduce import reproduce, verdicts

    metrics = reproduce(out, scn.reproduce_config())
    for row in verdicts(metrics):
        print(f"{row['verdict']:>15}  [{row['variant']}] {row['claim']}")
    return 0


def _run_montecarlo(
    scn: Scenario, out: Path, quiet: bool = False, threads: int | None = None
) -> int:
    from antislip.experiments.montecarlo import run_study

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
    run_study(mc.study, mc.runs, out, quiet=quiet, threads=threads, **options)
    return 0


#: Figures each kind writes into its folder (removed first, so none is left from a run before).
_FIGURES = {
    "simulate": ("path.png",),
    "learn": ("tracking.png", "weights.png"),
    "track": ("path.png", "v.png", "omega.png"),
}

_RUNNERS: dict[str, Callable[[Scenario, Path], int]] = {
    "simulate": _run_simulate,
    "learn": _run_learn,
    "track": _run_track,
    "reproduce": _run_reproduce,
}


def _check_threads(threads: int) -> None:
    """Refuse a thread count numba cannot run (it would raise a plain ``ValueError``)."""
    import numba

    from antislip import _validate

    n = _validate.positive_int("threads", threads)
    most = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    if n > most:
        raise AntislipInputError(f"threads = {n}: at most {most} on this machine")


def run_scenario(scenario: Scenario, *, quiet: bool = False, threads: int | None = None) -> int:
    """Run a scenario, write its results and ``scenario.toml`` into its output folder.

    ``quiet`` (no progress bar) and ``threads`` (numba threads) change how a Monte Carlo
    study runs, never what it computes, so they are not part of the scenario. Returns the
    exit code: 0 done, 3 the run diverged (what was logged is written). Bad input raises
    :class:`~antislip.errors.AntislipInputError`.
    """
    from antislip.io import check_writable_dir

    if threads is not None:
        _check_threads(threads)
    out = check_writable_dir(scenario.output)
    # Figures are written only by a run that finishes: drop those of an earlier run here.
    for name in _FIGURES.get(scenario.kind, ()):
        (out / name).unlink(missing_ok=True)
    write_resolved(scenario, out)
    if scenario.kind == "montecarlo":
        return _run_montecarlo(scenario, out, quiet=quiet, threads=threads)
    return _RUNNERS[scenario.kind](scenario, out)


__all__ = ["run_scenario", "write_resolved"]
