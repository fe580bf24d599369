"""The fault table of docs/faults.md: every fault, every velocity controller, both variants.

Setup (fixed before the run): the left-turn path of Section 4 on road 2, the fuzzy posture
controller, each velocity controller as the reproduction uses it (fuzzy and PI with their
road-1 designs, DHP starting from the weights of Simulation 1 with seed 0 and learning on).
Faults, one at a time:

* sensor noise: Gaussian, standard deviation 0.02 m/s on v and 0.02 rad/s on omega;
* torque saturation: each motor delivers at most 5 N m (the design limit is 30);
* weak actuator: the left motor delivers half the commanded torque;
* lost grip: from t = 5 s (on the first straight) the right wheel's anti-slip factor is 0.2.

"Stable" means the run did not diverge (antislip.loops.step.diverged) and the axle centre
stayed within 1 m of the reference path throughout. (A first version also asked for the robot
to end within 0.5 m of the path's end; that mixed accuracy into stability, since the adaptive
critic ends about 0.9 m off even without a fault, so the end error is now its own column.)

Run: ``.venv/bin/python docs/studies/faults.py`` (writes docs/faults.md).
"""

from __future__ import annotations

import math
import platform
import time
from pathlib import Path

import numpy as np

import antislip
from antislip.experiments.learning import simulation1
from antislip.experiments.metrics import rms
from antislip.experiments.tracking import (
    TrackingConfig,
    controller_by_name,
    dhp_controller_spec,
    path_deviation,
    track,
)
from antislip.io import write_text
from antislip.loops.faults import Faults
from antislip.model.plant import PlantConfig
from antislip.model.roads import road

FAULTS = {
    "none": Faults(),
    "sensor noise 0.02": Faults(noise_v=0.02, noise_omega=0.02, noise_seed=1),
    "saturation 5 N m": Faults(torque_saturation=5.0),
    "left motor at 50 %": Faults(weak_wheel="left", weak_factor=0.5),
    "right wheel rho 0.2 from 5 s": Faults(grip_loss_wheel="right", grip_loss_time=5.0),
}
CONTROLLERS = ("fuzzy", "pi", "dhp")
VARIANTS = ("paper", "traction")
END = (9.0, 11.0)


def main() -> None:
    t0 = time.perf_counter()
    ctrl, _ = simulation1(seed=0)
    rows = []
    for variant in VARIANTS:
        for fname, faults in FAULTS.items():
            for name in CONTROLLERS:
                spec = dhp_controller_spec(ctrl) if name == "dhp" else controller_by_name(name)
                cfg = TrackingConfig(
                    plant=PlantConfig(variant=variant, road=road("road2")), faults=faults
                )
                res = track(spec, cfg)
                end_err = math.hypot(res.x[-1] - END[0], res.y[-1] - END[1])
                max_dev = float(np.max(path_deviation(res)))
                stable = res.status == "ok" and max_dev < 1.0
                rows.append(
                    (
                        variant,
                        fname,
                        name,
                        rms(res.v - res.v_d),
                        rms(res.omega - res.omega_d),
                        max_dev,
                        end_err,
                        res.status,
                        stable,
                    )
                )
                print(rows[-1], flush=True)
    elapsed = time.perf_counter() - t0
    lines = [
        "# Faults: how each velocity controller copes",
        "",
        "Every fault of `antislip.loops.faults`, one at a time, for each velocity controller,",
        "on the left-turn path over road 2 (`docs/studies/faults.py` states the setup and the",
        "faults;",
        "it was fixed before the run). Errors are RMS over the whole run against the posture",
        "controller's commands; the path deviation is the largest distance of the axle centre",
        "from the reference path, the end error the distance from the path's end point when the",
        'run stops; "stable" means not diverged and within 1 m of the path throughout (the',
        "script's docstring says why the end error is not part of it). The program kept running",
        "in every case (no exception, no lost file).",
        "",
        f"Measured with antislip {antislip.__version__} on {platform.machine()} / Python "
        f"{platform.python_version()} in {elapsed:.0f} s:",
        "`.venv/bin/python docs/studies/faults.py`.",
        "",
        "| variant | fault | controller | rms v [m/s] | rms omega [rad/s] | max path deviation"
        " [m] | end error [m] | status | stable |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for variant, fname, name, ev, ew, dev, end, status, stable in rows:
        lines.append(
            f"| {variant} | {fname} | {name} | {ev:.4f} | {ew:.4f} | {dev:.3f} | {end:.3f} |"
            f" {status} | {'yes' if stable else 'no'} |"
        )
    lines += [
        "",
        "Faults are also available in scenario files (`[faults]` table, kinds `learn` and",
        "`track`) and from the Python API (`TrackingConfig(faults=...)`,",
        "`run_learning(..., faults=...)`); batches take all but the sensor noise.",
        "",
    ]
    write_text(Path(__file__).resolve().parents[1] / "faults.md", "\n".join(lines))


if __name__ == "__main__":
    main()
