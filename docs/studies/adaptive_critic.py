"""The deploy adaptive critic: how its settings were chosen, what each part adds, and learning
from scratch on slippery ground. Writes docs/adaptive-critic-study.md.

Three parts, each with its procedure fixed before its results were read:

1. ``design``: the deploy preset. Every candidate of a grid (inputs raw or in error
   coordinates; the paper's learning rates alpha = 0.1, eta = 0.003 with plain steps, or
   normalised steps with (1, 0.1) or (0.1, 0.01); the network alone with a 30 N m output, or a
   10 N m correction on top of traction control; and the chosen cell with the RLS model and
   gain bounds) pretrains on the excitation curriculum (30 000 steps, curriculum seed 0) on
   the suite's plant (``tyre``, dry asphalt) through the suite's sensor noise (noise seed
   100), then drives held-out curriculum commands (curriculum seed 1, 6 000 steps, learning
   on) on dry, wet, snow and ice for noise seeds 0, 1, 2. Its score on a surface is its mean
   utility (eq. 22) over that of traction control (the designed PI with its slip limiter) on
   the same commands and noise; the candidate with the smallest worst score over the four
   surfaces is the preset. None of the suite's scenarios is used.
2. ``ablation``: each part alone and together on the benchmark suite (every scenario,
   ``--seeds`` seeds, the suite's noise), beside the baselines: the paper's kernel pretrained on
   the curriculum instead of Simulation 1; with error-coordinate inputs; the preset; the
   preset pretrained without sensor noise; without learning while it drives; with the RLS
   model; as a correction over traction control.
3. ``scratch``: Simulation 1's commands from fresh weights, 100 held-out seeds (0..99), on
   constant rho 0.5 and 0.3 under both readings of the paper's slip model and on snow and wet
   asphalt under ``tyre``, for the paper preset, the deploy preset and the deploy preset with
   the RLS model: the success rate (both RMS errors over steps 3000.. at most 0.02) and the
   action weights' settling step.

Run: ``.venv/bin/python docs/studies/adaptive_critic.py [--seeds 20]`` (about 6 minutes on two
cores).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import platform
import time
from pathlib import Path

import numpy as np

import antislip
from antislip.app.suite_command import SCENARIO_NAMES, load_suite, write_scenarios
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.spec import dhp_controller_spec, traction_controller
from antislip.experiments.batch import simulation1_batch
from antislip.experiments.curriculum import excitation_commands, pretrain
from antislip.experiments.learning import run_learning
from antislip.experiments.suite import NOISE, SuiteEntry, run_suite
from antislip.experiments.suite_design import stored_designs, suite_entries, suite_plant
from antislip.experiments.suite_report import targets
from antislip.io import write_text
from antislip.loops.faults import Faults
from antislip.loops.log import log_series
from antislip.loops.runner import closed_loop
from antislip.model.plant import PlantConfig
from antislip.model.roads import constant_field, surface_field

HELD_OUT = np.arange(0, 100)
SURFACES = ("dry", "wet", "snow", "ice")


def _noise(seed: int) -> Faults:
    return Faults(noise_v=NOISE[0], noise_omega=NOISE[1], noise_wheel=NOISE[2], noise_seed=seed)


def _utility(series: dict[str, np.ndarray], s: DHPSettings) -> float:
    e1 = series["v"] - series["v_d"]
    e2 = series["omega"] - series["omega_d"]
    return float(np.mean(s.sigma_v * e1**2 + s.sigma_omega * e2**2))


RATES = {
    "paper": {"alpha": 0.1, "eta": 0.003, "normalized": False},
    "normalised (1, 0.1)": {"alpha": 1.0, "eta": 0.1, "normalized": True},
    "normalised (0.1, 0.01)": {"alpha": 0.1, "eta": 0.01, "normalized": True},
}
BASES = {
    "none (30 N m)": {"base": "none", "torque_limit": 30.0},
    "traction (10 N m)": {"base": "traction", "torque_limit": 10.0},
}
RLS = {"model": "rls", "gain_floor": 0.1, "gain_ceiling": 3.0}


def _traction_utility(cmd: np.ndarray) -> dict[str, float]:
    pc = suite_plant()
    out = {}
    for surf in SURFACES:
        plant = dataclasses.replace(pc, road=surface_field(surf))
        total = 0.0
        for seed in range(3):
            run = closed_loop(
                traction_controller(), plant, cmd.shape[0], commands=cmd, faults=_noise(seed)
            )
            total += _utility(log_series(run.log), DHPSettings())
        out[surf] = total
    return out


def _score(changes: dict[str, object], cmd: np.ndarray, ref: dict[str, float]) -> list[float]:
    pc = suite_plant()
    s = DHPSettings.from_preset("deploy", "tyre", **changes)
    ctrl = DHPController(s, pc.params, pc.T, 0)
    if pretrain(ctrl, pc, 30_000, 0, faults=_noise(100)).status != "ok":
        return [np.inf] * len(SURFACES)
    scores = []
    for surf in SURFACES:
        plant = dataclasses.replace(pc, road=surface_field(surf))
        total = 0.0
        for seed in range(3):
            on = DHPController(s, pc.params, pc.T, 0, state=ctrl.state)
            run = run_learning(on, cmd, plant, faults=_noise(seed))
            total += _utility(run.series, s) if run.status == "ok" else np.inf
        scores.append(total / ref[surf])
    return scores


def design() -> list[str]:
    cmd = excitation_commands(6000, suite_plant().T, seed=1)
    ref = _traction_utility(cmd)
    head = "| inputs | rates | network | " + " | ".join(SURFACES) + " | worst |"
    rows = [head, "|---" * 8 + "|"]
    cands = [
        (f"{i}", rn, bn, {"inputs": i, **r, **b})
        for i, (rn, r), (bn, b) in itertools.product(("raw", "error"), RATES.items(), BASES.items())
    ]
    best: tuple[float, str] | None = None
    for inputs, rn, bn, changes in cands:
        scores = _score(changes, cmd, ref)
        worst = max(scores)
        if best is None or worst < best[0]:
            best = (worst, f"inputs {inputs}, rates {rn}, network {bn}")
        cells = " | ".join(f"{x:.3f}" for x in scores)
        rows.append(f"| {inputs} | {rn} | {bn} | {cells} | {worst:.3f} |")
        print(rows[-1], flush=True)
    scores = _score({**RLS}, cmd, ref)  # the preset's cell with the on-line model
    cells = " | ".join(f"{x:.3f}" for x in scores)
    rows.append(
        f"| preset + RLS model, gains within [0.1, 3] x nominal | | | {cells} | {max(scores):.3f} |"
    )
    assert best is not None
    rows += ["", f"Chosen (smallest worst score): {best[1]}."]
    return rows


def _deploy_entry(
    name: str, changes: dict[str, object], learn: bool = True, noise_seed: int | None = 100
) -> SuiteEntry:
    pc = suite_plant()
    s = DHPSettings.from_preset("deploy", "tyre", **changes)
    ctrl = DHPController(s, pc.params, pc.T, 0)
    faults = _noise(noise_seed) if noise_seed is not None else Faults()
    run = pretrain(ctrl, pc, 30_000, 0, faults=faults)
    if run.status != "ok":
        raise SystemExit(f"{name}: pretraining {run.status_text}")
    return SuiteEntry(name, dhp_controller_spec(ctrl), name, learn=learn)


def ablation(seeds: int, folder: Path) -> list[str]:
    write_scenarios(folder)
    scenarios = load_suite(folder, SCENARIO_NAMES)
    designs = stored_designs()
    base, _ = suite_entries(designs, ("pi", "fuzzy", "traction", "dhp-paper", "dhp-deploy"))
    paper_rates = {"alpha": 0.1, "eta": 0.003, "normalized": False, "weight_bound": 0.0}
    entries = [
        *base,
        _deploy_entry("curriculum", {"inputs": "raw", **paper_rates}),
        _deploy_entry("+error-inputs", paper_rates),
        _deploy_entry("preset-no-noise", {}, noise_seed=None),
        _deploy_entry("preset-no-online", {}, learn=False),
        _deploy_entry("preset+rls", RLS),
        _deploy_entry("over-traction", {"base": "traction", "torque_limit": 10.0}),
    ]
    res = run_suite(scenarios, entries, seeds=seeds)
    mean = res.mean()
    m = res.metrics.index("max_path_distance")
    ranks = res.ranks()[:, :, m]
    rows = ["| scenario | " + " | ".join(res.controllers) + " |", "|---" * (1 + len(entries)) + "|"]
    for i, sc in enumerate(res.scenarios):
        cells = []
        for j in range(len(entries)):
            d = int(res.diverged()[i, j])
            cells.append(f"{mean[i, j, m]:.3g}" + (f" ({d} div.)" if d else ""))
        rows.append(f"| {sc} | " + " | ".join(cells) + " |")
    rows.append(
        "| mean rank | "
        + " | ".join(f"{np.nanmean(ranks[:, j]):.2f}" for j in range(len(entries)))
        + " |"
    )
    # The targets of the preset, against the suite's own controllers only (the other rows
    # are this study's, not the suite's).
    suite_names = ("pi", "fuzzy", "traction", "dhp-paper", "dhp-deploy")
    keep = [j for j, c in enumerate(res.controllers) if c in suite_names]
    sub = dataclasses.replace(
        res,
        controllers=tuple(res.controllers[j] for j in keep),
        values=res.values[:, keep],
        status=res.status[:, keep],
        entries=tuple(res.entries[j] for j in keep),
    )
    rows += ["", "The targets of the preset (`dhp-deploy`) against the suite's controllers:", ""]
    rows += targets(sub)
    return rows


def scratch() -> list[str]:
    conds = {
        "paper, rho 0.5": PlantConfig(variant="paper", road=constant_field(0.5)),
        "paper, rho 0.3": PlantConfig(variant="paper", road=constant_field(0.3)),
        "traction, rho 0.5": PlantConfig(variant="traction", road=constant_field(0.5)),
        "traction, rho 0.3": PlantConfig(variant="traction", road=constant_field(0.3)),
        "tyre, snow": PlantConfig(variant="tyre", road=surface_field("snow")),
        "tyre, wet": PlantConfig(variant="tyre", road=surface_field("wet")),
    }
    rows = [
        "| plant | paper preset | deploy preset | deploy preset with the RLS model "
        "| deploy: median settling step |",
        "|---|---|---|---|---|",
    ]
    for name, pc in conds.items():
        cells = []
        settle = ""
        for preset in ("paper", "deploy"):
            st = DHPSettings.from_preset(preset, pc.variant)
            b = simulation1_batch(HELD_OUT, st, 10_000, pc)
            ok = (b.status == -1) & (b.rms_v_error <= 0.02) & (b.rms_omega_error <= 0.02)
            cells.append(f"{100 * ok.mean():.0f} %")
            if preset == "deploy":
                steps = b.weights_settled_step[b.weights_settled_step >= 0]
                settle = f"{np.median(steps):.0f}" if steps.size else "never"
        st = DHPSettings.from_preset("deploy", pc.variant, **RLS)
        b = simulation1_batch(HELD_OUT, st, 10_000, pc)
        ok = (b.status == -1) & (b.rms_v_error <= 0.02) & (b.rms_omega_error <= 0.02)
        cells.append(f"{100 * ok.mean():.0f} %")
        rows.append(f"| {name} | " + " | ".join(cells) + f" | {settle} |")
        print(rows[-1], flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0], allow_abbrev=False)
    ap.add_argument("--seeds", type=int, default=20, help="suite seeds of the ablation")
    ap.add_argument("--parts", default="design,ablation,scratch")
    args = ap.parse_args()
    parts = args.parts.split(",")
    t0 = time.time()
    out = [
        "# The deploy adaptive critic: studies",
        "",
        "Written by `python docs/studies/adaptive_critic.py` (its docstring states each",
        "procedure); what the figures mean is in [the adaptive critic](adaptive-critic.md).",
        "",
    ]
    if "design" in parts:
        out += ["## Choosing the deploy preset's learning rates", "", *design(), ""]
    if "ablation" in parts:
        out += [
            f"## Each part on the benchmark suite (max path distance [m], {args.seeds} seeds)",
            "",
            *ablation(args.seeds, Path("/tmp/antislip-ablation")),
            "",
        ]
    if "scratch" in parts:
        out += [
            "## Learning from scratch on slippery ground (100 held-out seeds)",
            "",
            *scratch(),
            "",
        ]
    out += [
        f"antislip {antislip.__version__}, Python {platform.python_version()}, "
        f"{time.time() - t0:.0f} s on this machine.",
        "",
    ]
    write_text(Path(__file__).parents[1] / "adaptive-critic-study.md", "\n".join(out))


if __name__ == "__main__":
    main()
