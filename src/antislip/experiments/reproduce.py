"""The paper reproduction: Simulations 1-3 of Section 4 with embedded defaults, and REPORT.md.

``antislip reproduce --out DIR`` (and ``make reproduce``) calls :func:`reproduce`. Every
verdict in the report is computed from the metrics by :func:`verdicts`; nothing is written
by hand. Files are built in a staging folder and moved into DIR only when all of them exist,
metrics.json and REPORT.md last, so an interrupted run never looks complete.
"""

from __future__ import annotations

import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from antislip import _validate
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.errors import AntislipInputError
from antislip.experiments import plotting
from antislip.experiments.learning import simulation1, write_learning_files
from antislip.experiments.metrics import (
    ADAPT_TOL_V,
    max_pairwise_distances,
    segment_metrics,
    tracking_summary,
)
from antislip.experiments.tracking import (
    TrackingConfig,
    controller_by_name,
    dhp_controller_spec,
    track,
)
from antislip.io import check_writable_dir, save_figure, write_json, write_text
from antislip.model.params import VehicleParams
from antislip.model.plant import PlantConfig
from antislip.model.roads import road
from antislip.names import CONTROLLERS, VARIANTS
from antislip.result import RunResult

ROADS = ("road1", "road2", "road3")

PAPER_MAX_DISTANCE = {"fuzzy": 1.08, "dhp": 0.23}
#: Verdict thresholds, fixed here and quoted in the report.
SETTLE_CLAIM_STEPS = 4000  # "weights converge after 3000 sampling times": allow up to 4000
RATIO_CLAIM = 2.0  # "much smaller": DHP's max distance at most half the fuzzy one
OMEGA_RESIDUAL_RATIO = 2.0  # fuzzy's late segment-1 |omega error| at least twice DHP's
#: What a reproduction writes into its folder (an earlier run's copies are removed first).
STALE_PATTERNS: tuple[str, ...] = ("metrics.json", "REPORT.md", "sim1", "sim1_*.png")
STALE_PATTERNS += ("fig*_*.png", "pi_*.png", "fuzzy_*.png")
DIE_OUT_STEPS = 200  # "dies out very soon": back within tolerance 2 s after the peak


@dataclass(frozen=True)
class ReproduceConfig:
    """What the reproduction runs (defaults: the paper's, as in reading-decisions.md)."""

    seed: int = 0
    sim1_steps: int = 10_000
    variants: tuple[str, ...] = VARIANTS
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


def collect_metrics(
    sim1: RunResult | None,
    sim2: dict[str, dict[str, dict[str, RunResult]]],
    cfg: ReproduceConfig,
) -> dict[str, Any]:
    """The metrics.json content."""
    s2: dict[str, Any] = {}
    s3: dict[str, Any] = {}
    for variant, by_ctrl in sim2.items():
        s2[variant] = {}
        s3[variant] = {}
        for name, runs in by_ctrl.items():
            d = max_pairwise_distances(runs)
            s2[variant][name] = {
                "max_distance_time_aligned": d["time_aligned"],
                "max_distance_hausdorff": d["hausdorff"],
                "pairs": d["pairs"],
                "roads": {rd: tracking_summary(r) for rd, r in runs.items()},
                "segments": {rd: segment_metrics(r) for rd, r in runs.items()},
            }
            s3[variant][name] = {"road2_segments": segment_metrics(runs["road2"])}
    return {
        "simulation1": sim1.metrics if sim1 is not None else None,
        "simulation2": s2,
        "simulation3": s3,
        "headline_distance": "max_distance_hausdorff",
        "config": {
            "seed": cfg.seed,
            "sim1_steps": cfg.sim1_steps,
            "weights_file": cfg.weights,
            "settings": cfg.settings.to_dict(),
            "vehicle": cfg.params.to_dict(),
            "variants": list(cfg.variants),
            "controllers": list(cfg.controllers),
        },
    }


# --- verdicts ------------------------------------------------------------------------------


def _fmt(x: float | None, unit: str = "", digits: int = 3) -> str:
    return "n/a" if x is None else f"{x:.{digits}g}{unit}"


def verdicts(metrics: dict[str, Any]) -> list[dict[str, str]]:
    """One row per (claim, variant): claim, paper, measured, verdict, reason. Pure function."""
    rows: list[dict[str, str]] = []
    s1 = metrics.get("simulation1")
    if s1 is not None:
        falls = (
            s1["rms_v_error"] is not None
            and s1["rms_v_error_first_1000"] is not None
            and s1["rms_v_error"] < s1["rms_v_error_first_1000"]
            and s1["rms_omega_error"] < s1["rms_omega_error_first_1000"]
        )
        settled = s1["weights_settled_step"]
        ok = bool(s1["success"] and falls and settled is not None and settled <= SETTLE_CLAIM_STEPS)
        why = []
        if not s1["success"]:
            why.append(f"run not successful ({s1['status']})")
        if not falls:
            why.append("errors after step 3000 not below those of the first 1000 steps")
        if settled is None or settled > SETTLE_CLAIM_STEPS:
            why.append(f"weights not settled by step {SETTLE_CLAIM_STEPS}")
        rows.append(
            {
                "claim": "Sim 1: errors fall quickly, weights settle after about 3000 steps, then good tracking",
                "variant": "both (rho = 1)",
                "paper": "settle ~3000 steps",
                "measured": (
                    f"RMS first 1000: v {_fmt(s1['rms_v_error_first_1000'])}, omega "
                    f"{_fmt(s1['rms_omega_error_first_1000'])}; after 3000: v {_fmt(s1['rms_v_error'])},"
                    f" omega {_fmt(s1['rms_omega_error'])}; settled at step {settled}"
                ),
                "verdict": "reproduced" if ok else "not reproduced",
                "why": (
                    f"success, errors fall, settled by step {SETTLE_CLAIM_STEPS}"
                    + (
                        " (earlier than the paper's 3000)"
                        if settled is not None and settled < 3000
                        else ""
                    )
                    if ok
                    else "; ".join(why)
                ),
            }
        )
    for variant, by_ctrl in metrics["simulation2"].items():
        if "fuzzy" in by_ctrl and "dhp" in by_ctrl:
            df = by_ctrl["fuzzy"]["max_distance_hausdorff"]
            dd = by_ctrl["dhp"]["max_distance_hausdorff"]
            dft = by_ctrl["fuzzy"]["max_distance_time_aligned"]
            ddt = by_ctrl["dhp"]["max_distance_time_aligned"]
            dpi = by_ctrl.get("pi", {}).get("max_distance_hausdorff")
            ok = dd * RATIO_CLAIM <= df
            rows.append(
                {
                    "claim": "Sim 2: max distance between two of the three trajectories, fuzzy vs DHP",
                    "variant": variant,
                    "paper": "fuzzy 1.08 m, DHP 0.23 m",
                    "measured": (
                        f"Hausdorff: fuzzy {_fmt(df, ' m')}, DHP {_fmt(dd, ' m')}, PI {_fmt(dpi, ' m')};"
                        f" time-aligned: fuzzy {_fmt(dft, ' m')}, DHP {_fmt(ddt, ' m')}"
                    ),
                    "verdict": "reproduced" if ok else "not reproduced",
                    "why": (
                        f"DHP's distance is {df / dd:.2g}x smaller than fuzzy's (needed {RATIO_CLAIM:g}x)"
                        if dd > 0 and ok
                        else f"DHP's distance is not {RATIO_CLAIM:g}x smaller than fuzzy's"
                    ),
                }
            )
        seg = {name: metrics["simulation3"][variant][name]["road2_segments"] for name in by_ctrl}
        if "fuzzy" in seg and "dhp" in seg and seg["fuzzy"] and seg["dhp"]:
            rf = seg["fuzzy"][0]["mean_abs_omega_error_second_half"]
            rd_ = seg["dhp"][0]["mean_abs_omega_error_second_half"]
            af = seg["fuzzy"][0]["adaptation_steps"]
            ad = seg["dhp"][0]["adaptation_steps"]
            ok = (
                rf is not None
                and rd_ is not None
                and rf >= OMEGA_RESIDUAL_RATIO * rd_
                and ad is not None
            )
            rows.append(
                {
                    "claim": "Sim 3: in segment 1 fuzzy leaves the omega error uncorrected, DHP corrects it quickly",
                    "variant": variant,
                    "paper": "qualitative (Figs. 8, 9)",
                    "measured": (
                        f"mean |omega error| over 2nd half of segment 1: fuzzy {_fmt(rf, ' rad/s')},"
                        f" DHP {_fmt(rd_, ' rad/s')}; adaptation steps: fuzzy {af}, DHP {ad}"
                    ),
                    "verdict": "reproduced" if ok else "not reproduced",
                    "why": (
                        f"fuzzy's residual is at least {OMEGA_RESIDUAL_RATIO:g}x DHP's and DHP adapts"
                        if ok
                        else f"needs fuzzy's residual >= {OMEGA_RESIDUAL_RATIO:g}x DHP's and a DHP adaptation time"
                    ),
                }
            )
        if "dhp" in seg and len(seg["dhp"]) > 1:
            later = [s["recovery_steps_after_start_peak"] for s in seg["dhp"][1:]]
            peaks = [s["peak_abs_v_error_start"] or 0.0 for s in seg["dhp"][1:]]
            appeared = any(p >= ADAPT_TOL_V for p in peaks)
            died = all(a is not None and a <= DIE_OUT_STEPS for a in later)
            ok = appeared and died
            if ok:
                reason = (
                    f"start errors up to {max(peaks):.3g} m/s died out within {DIE_OUT_STEPS} steps"
                )
            elif not appeared:
                reason = (
                    f"no start-of-segment v error reached {ADAPT_TOL_V:g} m/s (largest"
                    f" {max(peaks):.3g} m/s): there was no large error to die out"
                )
            else:
                reason = f"some segment took longer than {DIE_OUT_STEPS} steps or never adapted"
            rows.append(
                {
                    "claim": "Sim 3: large v errors at the start of segments 2-5 die out soon (DHP)",
                    "variant": variant,
                    "paper": "qualitative (Fig. 10)",
                    "measured": (
                        "DHP peak v error in the first 2 s of each later segment: "
                        + ", ".join(f"{p:.3g}" for p in peaks)
                        + f" m/s; steps from each peak until the errors stay small: {later}"
                    ),
                    "verdict": "reproduced" if ok else "not reproduced",
                    "why": reason,
                }
            )
    return rows


def _cell(text: str) -> str:
    """Text for a Markdown table cell (a bare | would end the cell)."""
    return text.replace("|", "\\|")


def render_report(metrics: dict[str, Any]) -> str:
    """REPORT.md from the metrics alone."""
    rows = verdicts(metrics)
    cfg = metrics["config"]
    lines = [
        "# Reproduction report: Lin, Chang and Yang, adaptive critic anti-slip control",
        "",
        (
            f"Simulation 1 skipped: Simulation 2 starts from weights file {cfg['weights_file']}"
            if cfg["weights_file"]
            else f"Simulation 1 seed {cfg['seed']}, {cfg['sim1_steps']} steps"
        )
        + f"; DHP settings alpha = {cfg['settings']['alpha']:g}, eta = {cfg['settings']['eta']:g},"
        f" model {cfg['settings']['model']}. Distances: Hausdorff (path shape) in the headline,"
        " time-aligned beside it. Every verdict below is computed from `metrics.json` by"
        " `antislip.experiments.reproduce.verdicts`, with the thresholds quoted in its `why` column.",
        "",
        "| claim | variant | paper | measured | verdict | why |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [_cell(r[k]) for k in ("claim", "variant", "paper", "measured")]
        lines.append(f"| {' | '.join(cells)} | **{r['verdict']}** | {_cell(r['why'])} |")
    lines += ["", "## RMS velocity errors per road (whole run)", ""]
    lines += [
        "| variant | controller | road | rms v [m/s] | rms omega [rad/s] | max path deviation [m] |"
    ]
    lines += ["|---|---|---|---|---|---|"]
    for variant, by_ctrl in metrics["simulation2"].items():
        for name, m in by_ctrl.items():
            for rd, s in m["roads"].items():
                lines.append(
                    f"| {variant} | {name} | {rd} | {_fmt(s['rms_v_error'])} | {_fmt(s['rms_omega_error'])} |"
                    f" {_fmt(s['max_path_deviation'])} |"
                )
    lines += ["", "## Road 2 segments (Simulation 3)", ""]
    lines += [
        "| variant | controller | (rho_l, rho_r) | t [s] | rms v | rms omega | adaptation steps |"
    ]
    lines += ["|---|---|---|---|---|---|---|"]
    for variant, by_ctrl in metrics["simulation3"].items():
        for name, m in by_ctrl.items():
            for s in m["road2_segments"]:
                lines.append(
                    f"| {variant} | {name} | ({s['rho_l']:g}, {s['rho_r']:g}) | {s['t_start']:.2f}-{s['t_end']:.2f} |"
                    f" {_fmt(s['rms_v_error'])} | {_fmt(s['rms_omega_error'])} | {s['adaptation_steps']} |"
                )
    lines += [
        "",
        "Adaptation steps: steps from the segment's start until |v - v_d| < 0.05 m/s and"
        " |omega - omega_d| < 0.05 rad/s hold for 50 steps (None: not within the segment).",
        "",
    ]
    return "\n".join(lines)


# --- figures -------------------------------------------------------------------------------


def _figures(sim1: RunResult | None, sim2: dict[str, Any], folder: Path) -> list[str]:
    names = []
    if sim1 is not None:
        save_figure(plotting.plot_learning_tracking(sim1), folder / "sim1_tracking.png")
        save_figure(plotting.plot_learning_weights(sim1), folder / "sim1_weights.png")
        names += ["sim1_tracking.png", "sim1_weights.png"]
    fig_no = {"fuzzy": "fig6", "dhp": "fig7", "pi": "pi"}
    for variant, by_ctrl in sim2.items():
        for name, runs in by_ctrl.items():
            fn = f"{fig_no[name]}_trajectories_{name}_{variant}.png"
            save_figure(
                plotting.plot_trajectories(
                    runs, title=f"{name} velocity control, {variant} variant"
                ),
                folder / fn,
            )
            names.append(fn)
        for quantity, figs in (
            ("omega", {"fuzzy": "fig8", "dhp": "fig9", "pi": "pi"}),
            ("v", {"dhp": "fig10", "fuzzy": "fuzzy", "pi": "pi"}),
        ):
            for name, runs in by_ctrl.items():
                fn = f"{figs[name]}_{quantity}_road2_{name}_{variant}.png"
                save_figure(
                    plotting.plot_velocity_segments(
                        runs["road2"],
                        quantity,
                        title=f"{quantity}(t) on road 2, {name}, {variant} variant",
                    ),
                    folder / fn,
                )
                names.append(fn)
    return names


def reproduce(
    out: str | Path,
    cfg: ReproduceConfig | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run Simulations 1-3 and write figures, metrics.json and REPORT.md into ``out``."""
    cfg = cfg or ReproduceConfig()
    say = progress or (lambda msg: print(msg, file=sys.stderr, flush=True))
    target = check_writable_dir(out)
    stage = target / ".incomplete"
    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir()
    t0 = time.perf_counter()
    try:
        sim1 = None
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
            say(f"simulation 1 skipped: DHP starts from {cfg.weights}")
        elif "dhp" in cfg.controllers:
            say(f"simulation 1: learning from scratch, seed {cfg.seed}, {cfg.sim1_steps} steps")
            ctrl, sim1 = simulation1(
                seed=cfg.seed,
                steps=cfg.sim1_steps,
                settings=cfg.settings,
                plant=PlantConfig(params=cfg.params),
            )
            write_learning_files(sim1, stage / "sim1")
            ctrl.save(stage / "sim1" / "weights.npz")
        else:
            ctrl = None
        sim2 = run_simulation2(ctrl, cfg, say)
        metrics = collect_metrics(sim1, sim2, cfg)
        say("writing figures")
        _figures(sim1, sim2, stage)
        write_json(stage / "metrics.json", metrics)
        write_text(stage / "REPORT.md", render_report(metrics))
        # Move into place: metrics.json and REPORT.md last, so their presence means complete;
        # first remove what an earlier reproduction left there, so nothing stale is mixed in.
        for pattern in STALE_PATTERNS:
            for stale in target.glob(pattern):
                if stale.is_dir():
                    shutil.rmtree(stale)
                else:
                    stale.unlink()
        last = ["metrics.json", "REPORT.md"]
        for item in sorted(stage.iterdir(), key=lambda p: p.name in last):
            dest = target / item.name
            if dest.is_dir():
                shutil.rmtree(dest)
            item.replace(dest)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    say(f"done in {time.perf_counter() - t0:.1f} s: {target / 'REPORT.md'}")
    return metrics
