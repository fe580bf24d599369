"""Learn a DHP velocity controller, save and reload its weights, then track on road 2.

Shows the learn -> save -> load -> use cycle: :func:`antislip.simulation1` learns from
scratch on Simulation 1's commands, :meth:`antislip.DHPController.save` writes the weights,
:meth:`antislip.DHPController.load` reads them back, and :func:`antislip.track` runs the
left-turn path of Section 4 on road 2 with the loaded controller and with the fuzzy baseline.
It prints the RMS velocity errors of each tracking run and where each robot ends.

Run it with::

    .venv/bin/python examples/learn_then_track.py --out out/examples --steps 5000

(Simulation 1's RMS errors are measured from step 3000 on, so ``--steps`` above 3000 gives
them; fewer steps still learn, but the learning RMS is then not defined.)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import antislip


def rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a))))


def fmt(value: float | None, unit: str) -> str:
    return "n/a" if value is None else f"{value:.3g} {unit}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--out", type=Path, default=Path("out/examples"), help="output folder")
    parser.add_argument("--steps", type=int, default=5000, help="Simulation 1 learning steps")
    parser.add_argument("--seed", type=int, default=0, help="seed of the initial DHP weights")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    controller, learning = antislip.simulation1(seed=args.seed, steps=args.steps)
    m = learning.metrics
    print(f"learning: {args.steps} steps, status {learning.status_text}")
    print(
        f"learning: rms v error {fmt(m.get('rms_v_error'), 'm/s')}, "
        f"rms omega error {fmt(m.get('rms_omega_error'), 'rad/s')}, success {m.get('success')}"
    )

    weights = controller.save(args.out / "dhp_weights.npz")
    loaded = antislip.DHPController.load(weights)
    print(f"weights: {weights} (reloaded)")

    config = antislip.TrackingConfig(plant=antislip.PlantConfig(road=antislip.road("road2")))
    for name, ctrl in (("dhp", loaded), ("fuzzy", "fuzzy")):
        run = antislip.track(ctrl, config)
        print(f"[{name}] status: {run.status_text}")
        print(
            f"[{name}] rms v error {rms(run.v - run.v_d):.4f} m/s, "
            f"rms omega error {rms(run.omega - run.omega_d):.4f} rad/s, "
            f"max position error {np.max(np.hypot(run.e_x, run.e_y)):.3f} m"
        )
        print(f"[{name}] final position: x = {run.x[-1]:.3f} m, y = {run.y[-1]:.3f} m")
        if not run.ok:
            return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
