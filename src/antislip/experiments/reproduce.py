"""The paper reproduction: Simulations 1-3 of Section 4 with embedded defaults, and REPORT.md.

[`run_reproduction`][] runs it and returns its record ([`Reproduction`][]: the metrics,
Simulation 1's run and controller, Simulation 2's runs); every verdict in the report is
computed from the metrics by `verdicts`, nothing is written by hand. Its files (figures,
metrics.json, REPORT.md, the manifest) are written by
[`antislip.writers.reproduction`][], whose ``reproduce(out)`` is what
``antislip reproduce --out DIR`` (and ``make reproduce``) calls.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from antislip import _validate
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.path import PathParams
from antislip.errors import AntislipInputError
from antislip.experiments import plotting
from antislip.experiments.learning import simulation1
from antislip.experiments.metrics import (
    max_pairwise_distances,
    segment_metrics,
    slip_segment_metrics,
    tracking_summary,
)
from antislip.experiments.report import (
    DIE_OUT_STEPS,
    OMEGA_RESIDUAL_RATIO,
    RATIO_CLAIM,
    SETTLE_CLAIM_STEPS,
    render_report,
    verdicts,
)
from antislip.experiments.tracking import (
    TrackingConfig,
    controller_by_name,
    dhp_controller_spec,
    track,
)
from antislip.model.params import VehicleParams
from antislip.model.plant import PlantConfig
from antislip.model.roads import road
from antislip.names import CONTROLLERS, PAPER_VARIANTS, VARIANTS
from antislip.result import RunResult

ROADS = ("road1", "road2", "road3")

PAPER_MAX_DISTANCE = {"fuzzy": 1.08, "dhp": 0.23}

__all__ = [
    "CONTROLLERS",
    "DIE_OUT_STEPS",
    "OMEGA_RESIDUAL_RATIO",
    "PAPER_VARIANTS",
    "RATIO_CLAIM",
    "ROADS",
    "SETTLE_CLAIM_STEPS",
    "VARIANTS",
    "ReproduceConfig",
    "Reproduction",
    "collect_metrics",
    "render_report",
    "reproduction_figures",
    "run_reproduction",
    "run_simulation2",
    "verdicts",
]


@dataclass(frozen=True)
class ReproduceConfig:
    """What the reproduction runs (defaults: the paper's, as in reading-decisions.md)."""

    seed: int = 0
    sim1_steps: int = 10_000
    # The paper's two readings; VARIANTS (the tyre model too) may be named.
    variants: tuple[str, ...] = PAPER_VARIANTS
    controllers: tuple[str, ...] = CONTROLLERS
    settings: DHPSettings = field(default_factory=DHPSettings)
    params: VehicleParams = field(default_factory=VehicleParams)
    weights: str | None = None  # start Simulation 2 from this file instead of Simulation 1

    def __post_init__(self) -> None:
        _validate.positive_int("sim1_steps", self.sim1_steps)
        for v in self.variants:
            PlantConfig(variant=v)
        for c in self.controllers:
            if c not in CONTROLLERS:
                raise AntislipInputError(
                    f"unknown controller {c!r}; allowed: {', '.join(CONTROLLERS)}"
                )


def run_simulation2(
    ctrl: DHPController | None, cfg: ReproduceConfig, progress: Callable[[str], None]
) -> dict[str, dict[str, dict[str, RunResult]]]:
    """All controllers on all roads under every variant; DHP starts from ``ctrl``'s weights."""
    out: dict[str, dict[str, dict[str, RunResult]]] = {}
    total = len(cfg.variants) * len(cfg.controllers) * len(ROADS)
    i = 0
    for variant in cfg.variants:
        out[variant] = {}
        for name in cfg.controllers:
            out[variant][name] = {}
            for rd in ROADS:
                i += 1
                progress(f"simulation 2/3 [{i}/{total}]: {name} on {rd} ({variant} variant)")
                plant = PlantConfig(params=cfg.params, variant=variant, road=road(rd))
                if name == "dhp":
                    if ctrl is None:
                        raise AntislipInputError(
                            "the dhp controller needs Simulation 1 or a weights file"
                        )
                    spec = dhp_controller_spec(ctrl)
                else:
                    spec = controller_by_name(name)
                out[variant][name][rd] = track(spec, TrackingConfig(plant=plant))
    return out


def run_deploy(cfg: ReproduceConfig, progress: Callable[[str], None]) -> dict[str, dict[str, Any]]:
    """The deploy critic (docs/adaptive-critic.md) beside the paper's: per variant, pretrained
    on the excitation curriculum (seed ``cfg.seed``) on the no-slip road, then on each road.

    Returns variant -> {"settings": the critic's DHPSettings, "pretraining": status text,
    "runs": road -> RunResult}.
    """
    from antislip.experiments.curriculum import DEPLOY_PRETRAIN_STEPS, pretrained_deploy

    out: dict[str, dict[str, Any]] = {}
    for variant in cfg.variants:
        progress(f"deploy critic: pretraining on the {variant} variant, then the three roads")
        st = DHPSettings.from_preset("deploy", variant)
        base = PlantConfig(params=cfg.params)
        ctrl, run = pretrained_deploy(st, base, variant, DEPLOY_PRETRAIN_STEPS, cfg.seed)
        runs: dict[str, RunResult] = {}
        if run.status == "ok":
            spec = dhp_controller_spec(ctrl)
            for rd in ROADS:
                plant = PlantConfig(params=cfg.params, variant=variant, road=road(rd))
                runs[rd] = track(spec, TrackingConfig(plant=plant))
        out[variant] = {"settings": st, "pretraining": run.status_text, "runs": runs}
    return out


def deploy_metrics(deploy: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """metrics.json's ``deploy`` entry: per variant, the pretraining's status and each road's
    [`tracking_summary`][antislip.experiments.metrics.tracking_summary]."""
    return {
        variant: {
            "preset": d["settings"].to_dict(),
            "pretraining": d["pretraining"],
            "roads": {rd: tracking_summary(r) for rd, r in d["runs"].items()},
        }
        for variant, d in deploy.items()
    }


def collect_metrics(
    sim1: RunResult | None,
    sim2: dict[str, dict[str, dict[str, RunResult]]],
    cfg: ReproduceConfig,
    weights_sha256: str | None = None,
) -> dict[str, Any]:
    """The metrics.json content (``weights_sha256``: of ``cfg.weights``, where given)."""
    s2: dict[str, Any] = {}
    s3: dict[str, Any] = {}
    for variant, by_ctrl in sim2.items():
        s2[variant] = {}
        s3[variant] = {}
        for name, runs in by_ctrl.items():
            d = max_pairwise_distances(runs)
            # Road 1 has no slip: the distance of another road's path from it is what slip did.
            from1 = [p for k, p in d["pairs"].items() if k.startswith("road1-")]
            s2[variant][name] = {
                "max_distance_time_aligned": d["time_aligned"],
                "max_distance_hausdorff": d["hausdorff"],
                "max_distance_from_road1_time_aligned": max(p["time_aligned"] for p in from1),
                "max_distance_from_road1_hausdorff": max(p["hausdorff"] for p in from1),
                "pairs": d["pairs"],
                "roads": {rd: tracking_summary(r) for rd, r in runs.items()},
                "segments": {rd: segment_metrics(r) for rd, r in runs.items()},
            }
            s3[variant][name] = {
                "road2_segments": segment_metrics(runs["road2"]),
                "road2_segments_minus_road1": slip_segment_metrics(runs["road2"], runs["road1"]),
            }
    return {
        "simulation1": sim1.metrics if sim1 is not None else None,
        "simulation2": s2,
        "simulation3": s3,
        "headline_distance": "max_distance_hausdorff",
        "config": {
            "seed": cfg.seed,
            "sim1_steps": cfg.sim1_steps,
            # The file's name and content, never its folder: the same bytes from any folder.
            "weights_file": Path(cfg.weights).name if cfg.weights is not None else None,
            "weights_sha256": weights_sha256,
            "settings": cfg.settings.to_dict(),
            "vehicle": cfg.params.to_dict(),
            "variants": list(cfg.variants),
            "controllers": list(cfg.controllers),
        },
    }


# --- figures -------------------------------------------------------------------------------


def reproduction_figures(sim1: RunResult | None, sim2: dict[str, Any]) -> dict[str, Any]:
    """The reproduction's figures by file name (Figs. 6-10 and Simulation 1's), in the order
    they are written ([`antislip.writers.reproduction`][] saves them)."""
    figs: dict[str, Any] = {}
    if sim1 is not None:
        figs["sim1_tracking.png"] = plotting.plot_learning_tracking(sim1)
        figs["sim1_weights.png"] = plotting.plot_learning_weights(sim1)
    fig_no = {"fuzzy": "fig6", "dhp": "fig7", "pi": "pi"}
    fields = {rd: road(rd) for rd in ROADS}
    for variant, by_ctrl in sim2.items():
        for name, runs in by_ctrl.items():
            path = PathParams(**runs["road1"].settings["path"])
            figs[f"{fig_no[name]}_trajectories_{name}_{variant}.png"] = plotting.plot_trajectories(
                runs, title=f"{name} velocity control, {variant} variant", fields=fields
            )
            figs[f"deviation_from_road1_{name}_{variant}.png"] = plotting.plot_road_deviation(
                runs, fields, path, title=f"{name} velocity control, {variant} variant"
            )
        for quantity, names in (
            ("omega", {"fuzzy": "fig8", "dhp": "fig9", "pi": "pi"}),
            ("v", {"dhp": "fig10", "fuzzy": "fuzzy", "pi": "pi"}),
        ):
            for name, runs in by_ctrl.items():
                figs[f"{names[name]}_{quantity}_road2_{name}_{variant}.png"] = (
                    plotting.plot_velocity_segments(
                        runs["road2"],
                        quantity,
                        title=f"{quantity}(t) on road 2, {name}, {variant} variant",
                    )
                )
    return figs


# --- the run: a record, written by antislip.writers.reproduction -------------------------


class Reproduction(NamedTuple):
    """What a reproduction computed: its metrics (metrics.json), Simulation 1's run and the
    controller it learned (None when Simulation 1 did not run), Simulation 2's runs."""

    metrics: dict[str, Any]
    sim1: RunResult | None
    controller: DHPController | None
    sim2: dict[str, dict[str, dict[str, RunResult]]]


def _sha256(path: str | os.PathLike[str]) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def run_reproduction(cfg: ReproduceConfig, say: Callable[[str], None]) -> Reproduction:
    """Run Simulations 1-3 (and the deploy critic where DHP runs); the record, unwritten.

    ``say`` gets a progress line before each part.
    """
    sim1 = None
    sha = None
    if cfg.weights is not None:
        # The file gives the learned state; the learning goes on with cfg.settings, as
        # for a scenario's controller.weights (one rule everywhere).
        loaded = DHPController.load(cfg.weights, params=cfg.params)
        if loaded.T != PlantConfig().T:
            raise AntislipInputError(
                f"{cfg.weights}: learned with T = {loaded.T:g} s; the reproduction samples"
                f" at T = {PlantConfig().T:g} s"
            )
        ctrl: DHPController | None = DHPController(
            cfg.settings, cfg.params, loaded.T, loaded.seed, state=loaded.state
        )
        sha = _sha256(cfg.weights)
        say(f"simulation 1 skipped: DHP starts from {cfg.weights}")
    elif "dhp" in cfg.controllers:
        say(f"simulation 1: learning from scratch, seed {cfg.seed}, {cfg.sim1_steps} steps")
        ctrl, sim1 = simulation1(
            seed=cfg.seed,
            steps=cfg.sim1_steps,
            settings=cfg.settings,
            plant=PlantConfig(params=cfg.params),
        )
    else:
        ctrl = None
    sim2 = run_simulation2(ctrl, cfg, say)
    metrics = collect_metrics(sim1, sim2, cfg, weights_sha256=sha)
    if "dhp" in cfg.controllers:
        metrics["deploy"] = deploy_metrics(run_deploy(cfg, say))
    return Reproduction(metrics, sim1, ctrl if sim1 is not None else None, sim2)
