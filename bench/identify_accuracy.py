"""Time and accuracy of ``identify`` on robots and surfaces drawn as the identify tests do.

Run with ``.venv/bin/python bench/identify_accuracy.py [--seeds 11 12] [--windows 128]``. For
each seed: the drawn robot (body mass x0.6-1.4, body yaw inertia x0.5-2, a drive strong enough
to spin the wheels on dry ground) and two surfaces between ice and dry (an icy and a grippy
one) under the suite's sensor noise, a 2 x 30 s log with torque ramps past breakaway, the time
``identify`` takes, each figure's relative error with its relative standard error and whether
the log determines it, and the RMS error over the noise of the identified plant's open-loop
prediction of a further 10 s within grip on the icy surface.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from antislip.experiments.identify import identify, predict  # noqa: E402
from antislip.experiments.identify_guess import log_segments  # noqa: E402
from antislip.experiments.log_plant import synthetic_log  # noqa: E402
from antislip.experiments.suite import NOISE  # noqa: E402
from antislip.model.params import VehicleParams  # noqa: E402
from antislip.model.surfaces import optimal_slip  # noqa: E402
from test_identify import DRIVE, draw  # noqa: E402


def _row(name: str, err: float, est: dict[str, object], value: float) -> str:
    se = est["std_error"]
    rel = "  inf" if se is None else f"{100 * float(se) / abs(value):5.2f}"  # type: ignore[arg-type]
    return (
        f"  {name:<16} error {100 * err:+7.2f} %  std error {rel} %  determined {est['determined']}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, nargs="+", default=[11, 12])
    ap.add_argument("--windows", type=int, default=128)
    args = ap.parse_args()
    for seed in args.seeds:
        robot, surfaces, rng = draw(seed)
        log = synthetic_log(robot, surfaces, [30.0, 30.0], rng, noise=NOISE)
        t0 = time.perf_counter()
        res = identify(log, log_segments(log), VehicleParams(**DRIVE), max_windows=args.windows)
        took = time.perf_counter() - t0
        e = res.estimates
        print(f"seed {seed}: identify {took:.1f} s ({res.fit['windows']} windows)")
        for key in ("m_c", "I_c"):
            true = getattr(robot, key)
            print(_row(key, getattr(res.vehicle, key) / true - 1, e[f"vehicle.{key}"], true))
        for s in surfaces:
            f = res.surfaces[s.name]
            mu = e[f"surface.{s.name}.mu_peak"]
            print(
                _row(
                    f"{s.name} mu_peak", f.peak_friction / s.peak_friction - 1, mu, s.peak_friction
                )
            )
            so_true = float(optimal_slip(s.c1, s.c2, s.c3))
            so = float(optimal_slip(f.c1, f.c2, f.c3))
            print(_row(f"{s.name} slip_opt", so / so_true - 1, e[f"surface.{s.name}.slip_opt"], so))
        held = synthetic_log(robot, surfaces[:1], [10.0], rng, noise=NOISE, bursts_per_s=0.0)
        noise = np.array([NOISE[0], NOISE[1], NOISE[2], NOISE[2]])
        pred = predict(held, res.vehicle, res.surfaces[surfaces[0].name], 0, len(held), 2, noise)
        ratios = ", ".join(f"{k} {v:.2f}" for k, v in pred["rms_over_noise"].items())
        print(f"  held-out 10 s within grip, RMS error / noise: {ratios}")


if __name__ == "__main__":
    main()
