"""Choose the DHP learning rates alpha (eq. 34) and eta (eq. 37), which the paper does not give.

Procedure (fixed before looking at any result):
1. Grid: alpha and eta each over half-decade steps from 1e-3 to 1e-1 (alpha up to 3e-1).
2. For every cell run Simulation 1 (Section 4.1, default settings otherwise, fixed nominal
   vehicle model) from 100 *selection* seeds, 1000..1099.
3. Pick the cell with the highest success rate (status ok and both RMS errors over steps
   3000.. at most 0.02); break ties by the lower 90th percentile of max(rms_v, rms_omega), then
   by the smaller alpha.
4. Report the chosen cell on 100 *held-out* seeds, 0..99 (the seeds the tests and the
   reproduction use), for both vehicle models (fixed and RLS) and both slip variants.

Run: ``.venv/bin/python docs/studies/learning_rates.py`` (writes docs/learning-rates.md).
"""

from __future__ import annotations

import platform
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import antislip
from antislip.control.dhp_controller import DHPSettings
from antislip.experiments.batch import simulation1_batch
from antislip.io import write_text
from antislip.model.plant import PlantConfig

ALPHAS = (0.001, 0.003, 0.01, 0.03, 0.1, 0.3)
ETAS = (0.001, 0.003, 0.01, 0.03, 0.1)
SELECTION = np.arange(1000, 1100)
HELD_OUT = np.arange(0, 100)


def _cell(
    settings: DHPSettings, seeds: np.ndarray, plant: PlantConfig | None = None
) -> dict[str, float]:
    b = simulation1_batch(seeds, settings, plant=plant)
    worst = np.fmax(b.rms_v_error, b.rms_omega_error)
    worst = np.where(np.isfinite(worst), worst, np.inf)
    return {
        "success": float(b.success.mean()),
        "diverged": float((b.status >= 0).mean()),
        "p90": float(np.percentile(worst, 90)),
        "median_v": float(np.nanmedian(b.rms_v_error)),
        "median_w": float(np.nanmedian(b.rms_omega_error)),
    }


def main() -> None:
    t0 = time.perf_counter()
    base = DHPSettings()
    grid: dict[tuple[float, float], dict[str, float]] = {}
    for a in ALPHAS:
        for e in ETAS:
            grid[(a, e)] = _cell(replace(base, alpha=a, eta=e), SELECTION)
            print(f"alpha={a:g} eta={e:g}: {grid[(a, e)]}", flush=True)
    best = min(grid, key=lambda k: (-grid[k]["success"], grid[k]["p90"], k[0]))
    chosen = replace(base, alpha=best[0], eta=best[1])
    held = {}
    for model in ("fixed", "rls"):
        for variant in ("paper", "traction"):
            held[(model, variant)] = _cell(
                replace(chosen, model=model), HELD_OUT, PlantConfig(variant=variant)
            )
    elapsed = time.perf_counter() - t0

    lines = [
        "# Choosing the learning rates alpha and eta",
        "",
        "The paper gives neither the action-network rate alpha (eq. 34) nor the",
        "verification-network rate eta (eq. 37). They were chosen by the study in",
        "`docs/studies/learning_rates.py`, whose",
        "procedure was fixed before any result was seen:",
        "",
        "1. grid alpha in {"
        + ", ".join(f"{a:g}" for a in ALPHAS)
        + "}, eta in {"
        + ", ".join(f"{e:g}" for e in ETAS)
        + "};",
        "2. Simulation 1 (Section 4.1, everything else at the paper's values, fixed nominal model)"
        f" from {SELECTION.size} selection seeds {SELECTION[0]}..{SELECTION[-1]} per cell;",
        "3. the cell with the highest success rate wins (success: not diverged and both RMS errors",
        "   over steps 3000..10000 at most 0.02); ties go to the lower 90th percentile of",
        "   max(rms_v, rms_omega), then to the smaller alpha;",
        f"4. the winner is then measured on {HELD_OUT.size} held-out seeds"
        f" {HELD_OUT[0]}..{HELD_OUT[-1]}",
        "   (the seeds tests and the reproduction use).",
        "",
        f"Measured with antislip {antislip.__version__} on {platform.machine()} / Python"
        f" {platform.python_version()} in {elapsed:.0f} s:"
        " `.venv/bin/python docs/studies/learning_rates.py`.",
        "",
    ]
    for title, key, fmt in (
        ("Success rate on the selection seeds (fraction of 100)", "success", ".2f"),
        ("Diverged runs on the selection seeds (fraction of 100)", "diverged", ".2f"),
        (
            "90th percentile of max(rms_v, rms_omega) after step 3000 on the selection seeds",
            "p90",
            ".3g",
        ),
    ):
        lines += [
            f"## {title}",
            "",
            "| alpha \\ eta | " + " | ".join(f"{e:g}" for e in ETAS) + " |",
        ]
        lines.append("|---|" + "---|" * len(ETAS))
        for a in ALPHAS:
            cells = " | ".join(format(grid[(a, e)][key], fmt) for e in ETAS)
            lines.append(f"| {a:g} | {cells} |")
        lines.append("")
    lines += [
        f"## Chosen: alpha = {best[0]:g}, eta = {best[1]:g}",
        "",
        "Held-out seeds 0..99, Simulation 1 with the chosen rates:",
        "",
        "| vehicle model | slip variant | success | diverged | median rms_v [m/s] |"
        " median rms_omega [rad/s] |",
        "|---|---|---|---|---|---|",
    ]
    for (model, variant), c in held.items():
        lines.append(
            f"| {model} | {variant} | {c['success']:.2f} | {c['diverged']:.2f} |"
            f" {c['median_v']:.4f} |"
            f" {c['median_w']:.5f} |"
        )
    lines += [
        "",
        "At rho = 1 the two slip variants are the same model, so their rows must agree; they are",
        "there as a check. These rates are the defaults of `DHPSettings`.",
        "",
    ]
    write_text(Path(__file__).resolve().parents[1] / "learning-rates.md", "\n".join(lines))
    print(f"chosen alpha={best[0]} eta={best[1]}; held-out: {held}")


if __name__ == "__main__":
    main()
