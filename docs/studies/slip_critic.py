"""The slip-aware deploy critic: how its configuration was chosen, what each part adds, how
much it depends on the pretraining seed, and learning from scratch. Writes
docs/slip-critic-study.md.

Each part's procedure was fixed before its results were read:

1. ``design``: every candidate of a grid (the wheel model in the critic's model on or off;
   the slip term of the utility at weight 0 or 25; pretraining on dry asphalt only or over the
   grip curriculum ``GRIP_STAGES``), with the encoder-blind preset beside them, pretrains
   (30 000 steps, curriculum seed 0, noise seed 100), then drives held-out curriculum commands
   (curriculum seed 1, 6 000 steps, learning on) on dry, wet, snow and ice, each at the
   suite's sensor noise and at twice it, for noise seeds 0, 1, 2. Its score on a surface is
   its mean utility (eq. 22, the velocity errors only) over that of traction control on the
   same commands and noise (the procedure of docs/studies/adaptive_critic.py, with the noise
   doubled as well); the slip-aware candidate with the smallest worst score is
   ``deploy-slip``, and the deploy preset is whichever of it and the blind critic scores
   better (the blind critic did: the preset stayed encoder-blind). Beside each
   score, the share of the time a wheel spins (|slip| > 0.3), which the score does not see.
   None of the suite's scenarios is used.
2. ``ablation``: the suite's slip scenarios (``--seeds`` seeds, the suite's noise) for the
   baselines, the encoder-blind critic and one row per change added in turn: encoders in the
   state (slip inputs, nothing else), the wheel model, the curriculum (``deploy-slip``), and the
   slip utility at its a priori weight on top.
3. ``spread``: ``deploy-slip`` from six pretraining seeds (0..5) on the same slip scenarios
   (``spread-dry``: the same for the ``+wheel model`` row, pretrained on dry asphalt only).
4. ``scratch``: Simulation 1's commands from fresh weights on held-out seeds (``--scratch``
   of them, from 0), tyre plant on wet asphalt and snow, blind against slip-aware, through
   the batch engine as docs/studies/adaptive_critic.py does: success is status ok and both
   RMS errors over steps 3000.. at most 0.02.

Run: ``.venv/bin/python docs/studies/slip_critic.py [--seeds 5] [--scratch 20] [--parts ...]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time
from pathlib import Path

import numpy as np

import antislip
from antislip.app.suite_command import load_suite, write_scenarios
from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.dhp_settings import SLIP_WEIGHT_A_PRIORI
from antislip.control.spec import dhp_controller_spec, traction_controller
from antislip.experiments.batch import simulation1_batch
from antislip.experiments.curriculum import GRIP_STAGES, excitation_commands, pretrain_grip
from antislip.experiments.learning import run_learning
from antislip.experiments.suite import NOISE, SuiteEntry, run_suite
from antislip.experiments.suite_design import stored_designs, suite_entries, suite_plant
from antislip.io import write_text
from antislip.loops.faults import Faults
from antislip.loops.log import log_series
from antislip.loops.runner import closed_loop
from antislip.model.roads import surface_field

SURFACES = ("dry", "wet", "snow", "ice")
NOISE_LEVELS = (1.0, 2.0)
SLIP_SCENARIOS = ("mu-jump", "split-mu", "ice-turn", "heavy-snow")
DRY_ONLY = (("dry", 1.0, 1.0),)
FIGURES = ("max_cross_track_low_grip", "time_over_slip_opt")


def _noise(seed: int, times: float = 1.0) -> Faults:
    return Faults(
        noise_v=NOISE[0] * times,
        noise_omega=NOISE[1] * times,
        noise_wheel=NOISE[2] * times,
        noise_seed=seed,
    )


def _utility(series: dict[str, np.ndarray]) -> float:
    s = DHPSettings()
    e1 = series["v"] - series["v_d"]
    e2 = series["omega"] - series["omega_d"]
    return float(np.mean(s.sigma_v * e1**2 + s.sigma_omega * e2**2))


def _pretrained(
    preset: str, changes: dict[str, object], stages: tuple, seed: int = 0
) -> DHPController:
    pc = suite_plant()
    s = DHPSettings.from_preset(preset, "tyre", **changes)
    ctrl = DHPController(s, pc.params, pc.T, seed)
    run = pretrain_grip(ctrl, pc, 30_000, seed, _noise(100), stages)
    if run.status != "ok":
        raise SystemExit(f"{preset} {changes}: pretraining {run.status_text}")
    return ctrl


#: The design grid: name -> (preset, changes, pretraining stages).
CANDIDATES: dict[str, tuple[str, dict[str, object], tuple]] = {
    "blind, dry": ("deploy", {}, DRY_ONLY),
    "blind, curriculum": ("deploy", {}, GRIP_STAGES),
}
for _wm in (False, True):
    for _ws in (0.0, SLIP_WEIGHT_A_PRIORI):
        for _sn, _st in (("dry", DRY_ONLY), ("curriculum", GRIP_STAGES)):
            CANDIDATES[f"wheel model {'on' if _wm else 'off'}, slip weight {_ws:g}, {_sn}"] = (
                "deploy-slip",
                {"wheel_model": _wm, "slip_weight": _ws},
                _st,
            )


def design() -> list[str]:
    pc = suite_plant()
    cmd = excitation_commands(6000, pc.T, seed=1)
    cells = [(surf, times) for surf in SURFACES for times in NOISE_LEVELS]
    ref = {}
    for surf, times in cells:
        plant = dataclasses.replace(pc, road=surface_field(surf))
        ref[surf, times] = sum(
            _utility(
                log_series(
                    closed_loop(
                        traction_controller(), plant, cmd.shape[0], commands=cmd,
                        faults=_noise(seed, times),
                    ).log
                )
            )
            for seed in range(3)
        )  # fmt: skip
    head = "| candidate | " + " | ".join(f"{s} x{t:g}" for s, t in cells) + " | worst |"
    rows = [head, "|---" * (len(cells) + 2) + "|"]
    best: tuple[float, str] | None = None
    for name, (preset, changes, stages) in CANDIDATES.items():
        ctrl = _pretrained(preset, changes, stages)
        scores, spins = [], []
        for surf, times in cells:
            plant = dataclasses.replace(pc, road=surface_field(surf))
            total = spin = 0.0
            for seed in range(3):
                on = DHPController(ctrl.settings, pc.params, pc.T, 0, state=ctrl.state)
                run = run_learning(on, cmd, plant, faults=_noise(seed, times))
                total += _utility(run.series) if run.status == "ok" else np.inf
                slip = np.maximum(np.abs(run.series["slip_l"]), np.abs(run.series["slip_r"]))
                spin += float(np.mean(slip > 0.3)) / 3.0
            scores.append(total / ref[surf, times])
            spins.append(spin)
        worst = max(scores)
        if best is None or worst < best[0]:
            best = (worst, name)
        cells_text = " | ".join(
            f"{x:.3f} ({100 * p:.0f} %)" for x, p in zip(scores, spins, strict=True)
        )
        rows.append(f"| {name} | {cells_text} | {worst:.3f} |")
        print(rows[-1], flush=True)
    assert best is not None
    rows += ["", f"Chosen (smallest worst score): {best[1]}."]
    return rows


ABLATION: dict[str, tuple[str, dict[str, object], tuple]] = {
    "+encoders": ("deploy-slip", {"wheel_model": False}, DRY_ONLY),
    "+wheel model": ("deploy-slip", {}, DRY_ONLY),
    "+curriculum (dhp-deploy-slip)": ("deploy-slip", {}, GRIP_STAGES),
    "+slip utility": ("deploy-slip", {"slip_weight": SLIP_WEIGHT_A_PRIORI}, GRIP_STAGES),
}


def _table(res: object, names: list[str]) -> list[str]:
    mean = res.mean()  # type: ignore[attr-defined]
    std = res.std() if hasattr(res, "std") else None  # type: ignore[attr-defined]
    rows = []
    for fig in FIGURES:
        m = res.metrics.index(fig)  # type: ignore[attr-defined]
        rows += ["", f"`{fig}` (mean over seeds" + (", ± std" if std is not None else "") + ")", ""]
        rows.append("| controller | " + " | ".join(res.scenarios) + " |")  # type: ignore[attr-defined]
        rows.append("|---" * (1 + len(res.scenarios)) + "|")  # type: ignore[attr-defined]
        for j, c in enumerate(res.controllers):  # type: ignore[attr-defined]
            cells = []
            for i in range(len(res.scenarios)):  # type: ignore[attr-defined]
                x = f"{mean[i, j, m]:.3f}"
                if std is not None:
                    x += f" ± {std[i, j, m]:.3f}"
                cells.append(x)
            rows.append(f"| {c} | " + " | ".join(cells) + " |")
    return rows


def ablation(seeds: int, folder: Path) -> list[str]:
    write_scenarios(folder)
    scenarios = load_suite(folder, SLIP_SCENARIOS)
    base, _ = suite_entries(
        stored_designs(), ("pi", "fuzzy", "traction", "mtte", "slip-regulator", "dhp-deploy")
    )
    entries = list(base)
    for name, (preset, changes, stages) in ABLATION.items():
        ctrl = _pretrained(preset, changes, stages)
        entries.append(SuiteEntry(name, dhp_controller_spec(ctrl), name))
    res = run_suite(scenarios, entries, seeds=seeds, examples=False)
    return _table(res, [e.name for e in entries])


def spread(seeds: int, folder: Path, stages: tuple = GRIP_STAGES) -> list[str]:
    write_scenarios(folder)
    scenarios = load_suite(folder, SLIP_SCENARIOS)
    entries = []
    for p in range(6):
        ctrl = _pretrained("deploy-slip", {}, stages, seed=p)
        entries.append(SuiteEntry(f"pretraining {p}", dhp_controller_spec(ctrl), "spread"))
    res = run_suite(scenarios, entries, seeds=seeds, examples=False)
    rows = _table(res, [e.name for e in entries])
    mean = res.mean()
    for fig in FIGURES:
        m = res.metrics.index(fig)
        rows += ["", f"`{fig}`: spread over the six pretrainings (std / mean of their means)", ""]
        rows.append("| scenario | mean | std | std / mean |")
        rows.append("|---|---|---|---|")
        for i, sc in enumerate(res.scenarios):
            x = mean[i, :, m]
            mu, sd = float(np.mean(x)), float(np.std(x))
            rows.append(f"| {sc} | {mu:.4f} | {sd:.4f} | {sd / mu if mu > 0 else 0.0:.2f} |")
    return rows


def scratch(n: int) -> list[str]:
    pc = suite_plant()
    rows = ["| plant | deploy (blind) | deploy-slip (slip-aware) |", "|---|---|---|"]
    for surf in ("wet", "snow"):
        plant = dataclasses.replace(pc, road=surface_field(surf))
        cells = []
        for preset in ("deploy", "deploy-slip"):
            s = DHPSettings.from_preset(preset, "tyre")
            b = simulation1_batch(np.arange(n), s, 10_000, plant)
            ok = (b.status == -1) & (b.rms_v_error <= 0.02) & (b.rms_omega_error <= 0.02)
            cells.append(f"{100.0 * ok.mean():.0f} % ({int(ok.sum())}/{n})")
        rows.append(f"| tyre, {surf} | " + " | ".join(cells) + " |")
        print(rows[-1], flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--scratch", type=int, default=20)
    ap.add_argument("--parts", default="design,ablation,spread,scratch")
    ap.add_argument("--out", default="docs/slip-critic-study.md")
    ap.add_argument("--folder", default="slip-critic-scenarios")
    args = ap.parse_args()
    parts = args.parts.split(",")
    t0 = time.time()
    text = [
        "# The slip-aware critic: design, ablation, spread, learning from scratch",
        "",
        f"Made by `python docs/studies/slip_critic.py --seeds {args.seeds} --scratch "
        f"{args.scratch} --parts {args.parts}` (antislip {antislip.__version__}, "
        f"{platform.machine()}). The procedure of each part is in the script's docstring.",
    ]
    folder = Path(args.folder)
    if "design" in parts:
        text += ["", "## Design (no suite scenario)", "", *design()]
    if "ablation" in parts:
        text += ["", "## Ablation on the slip scenarios", *ablation(args.seeds, folder)]
    if "spread" in parts:
        text += ["", "## Spread over six pretrainings", *spread(args.seeds, folder)]
    if "spread-dry" in parts:
        text += ["", "## Spread over six pretrainings on dry asphalt only (the `+wheel model` row)"]
        text += spread(args.seeds, folder, DRY_ONLY)
    if "scratch" in parts:
        text += ["", f"## From scratch ({args.scratch} held-out seeds)", "", *scratch(args.scratch)]
    text += ["", f"Ran in {time.time() - t0:.0f} s."]
    write_text(args.out, "\n".join(text) + "\n")


if __name__ == "__main__":
    main()
