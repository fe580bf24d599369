"""The paper's DHP kernel against the deploy kernel with every switch off, in one run.

Run with ``make bench`` (or ``.venv/bin/python bench/critic_kernels.py [--steps N]``).
Both learn on Simulation 1's commands from the same seed, and compute the same numbers bit
for bit (``tests/test_dhp_deploy.py`` checks that); this measures what the switches cost
when they are all off, which is the argument for keeping ``dhp_step`` as a kernel of its own
(``docs/adaptive-critic.md``, "Two kernels"). Runs are interleaved, and the ratio of medians
is printed: a ratio from one run on the same machine, not a timing to compare across runs.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.experiments.learning import run_learning, simulation1_commands

REPEATS = 5


def _timed(settings: DHPSettings, commands: np.ndarray) -> tuple[float, np.ndarray]:
    ctrl = DHPController(settings, seed=2)
    t0 = time.perf_counter()
    run = run_learning(ctrl, commands)
    return time.perf_counter() - t0, run.series["tau_l"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--steps", type=int, default=100_000, help="learning steps per run")
    args = ap.parse_args(argv)
    cmd = simulation1_commands(args.steps, 0.01)
    paper, deploy = DHPSettings(), DHPSettings(preset="deploy")
    _timed(paper, cmd[:10])  # compile or load numba's cache, for both
    _timed(deploy, cmd[:10])
    t_paper, t_deploy = [], []
    for _ in range(REPEATS):
        tp, a = _timed(paper, cmd)
        td, b = _timed(deploy, cmd)
        if not np.array_equal(a, b):
            print("error: the two kernels no longer agree bit for bit", file=sys.stderr)
            return 1
        t_paper.append(tp)
        t_deploy.append(td)
    mp, md = statistics.median(t_paper), statistics.median(t_deploy)
    print(f"learning loop, paper kernel        : {args.steps / mp:,.0f} steps/s")
    print(f"learning loop, deploy, switches off: {args.steps / md:,.0f} steps/s")
    print(f"deploy (switches off) / paper cost : {md / mp:.2f}x (median of {REPEATS} interleaved)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
