"""Open-loop torques on road 2 under both slip variants ("paper" and "traction").

Shows :func:`antislip.simulate`: the same constant wheel torques, applied without feedback,
drive the robot over the five bands of road 2; it prints where each robot ends and which
anti-slip factors rho each wheel saw, saves a path figure per variant, and saves one run to an
npz file and reads it back with :meth:`antislip.RunResult.load` to show the round trip.

Run it with::

    .venv/bin/python examples/open_loop_slip.py --out out/examples --steps 500
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib
import numpy as np

import antislip
from antislip.experiments.plotting import close, plot_path

matplotlib.use("Agg")

VARIANTS = ("paper", "traction")


def rho_summary(rho: np.ndarray) -> str:
    """The rho values a wheel saw and the share of samples spent on each."""
    values, counts = np.unique(np.round(rho, 3), return_counts=True)
    return ", ".join(f"{v:g} ({c / rho.size:.0%})" for v, c in zip(values, counts, strict=True))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--out", type=Path, default=Path("out/examples"), help="output folder")
    parser.add_argument("--steps", type=int, default=500, help="sampling intervals (T = 0.01 s)")
    parser.add_argument("--tau-l", type=float, default=2.0, help="left wheel torque [N m]")
    parser.add_argument("--tau-r", type=float, default=2.5, help="right wheel torque [N m]")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    road = antislip.road("road2")
    torques = np.tile([args.tau_l, args.tau_r], (args.steps, 1))
    for variant in VARIANTS:
        run = antislip.simulate(torques, antislip.PlantConfig(road=road, variant=variant))
        print(f"[{variant}] status: {run.status_text}")
        print(f"[{variant}] final position: x = {run.x[-1]:.3f} m, y = {run.y[-1]:.3f} m")
        print(f"[{variant}] rho left wheel: {rho_summary(run.rho_l)}")
        print(f"[{variant}] rho right wheel: {rho_summary(run.rho_r)}")

        title = f"open loop on road 2, {variant} slip model"
        fig = plot_path(run, road, title=title, b=antislip.VehicleParams().b)
        figure = args.out / f"open_loop_{variant}.png"
        fig.savefig(figure, dpi=80)
        close(fig)
        print(f"[{variant}] figure: {figure}")

        saved = run.save(args.out / f"open_loop_{variant}.npz")
        back = antislip.RunResult.load(saved)
        same = all(np.array_equal(run.series[k], back.series[k]) for k in run.names)
        print(f"[{variant}] run file: {saved} (reloaded, series identical: {same})")
        if not same:
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
