"""Gymnasium environment speed: env steps/s of one robot and of 1,024, against the raw kernel.

Run with ``make bench`` or ``.venv/bin/python bench/envs.py``. Every figure is the median of
``--repeats`` timed runs in this one process, after a warm-up call; the machine is printed
first. Figures (Velocity-v0, variant ``paper``, dry road, Simulation 1's commands):

1. raw kernel: steps/s of the compiled closed loop (``antislip.loops.kernel.run_loop``
   through ``closed_loop``, PI controller, no log), the loop the CLI runs;
2. single environment: ``VelocityEnv.step`` calls/s with pre-drawn actions (the Gymnasium
   API from Python: argument checks, one compiled step, the observation copy);
3. vector environment, ``VelocityVectorEnv.step``: env steps/s for N = 1 and N = 1,024
   robots (N robots a call, one compiled call: ``prange`` from ``PARALLEL_FROM`` = 32 robots on);

and the ratios: raw kernel / single environment (the single environment's overhead), and
vector (1,024) / single environment.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench import machine_report  # noqa: E402

from antislip.envs import VelocityEnv, VelocityVectorEnv  # noqa: E402
from antislip.experiments.learning import simulation1_commands  # noqa: E402
from antislip.loops.runner import closed_loop  # noqa: E402
from antislip.model.plant import PlantConfig  # noqa: E402


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up (compilation, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def raw_kernel(n: int, repeats: int) -> float:
    cmd = simulation1_commands(n)
    plant = PlantConfig()
    t = _median_time(lambda: closed_loop("pi", plant, n, commands=cmd, keep_log=False), repeats)
    return n / t


def single_env(n: int, repeats: int) -> float:
    env = VelocityEnv(episode_steps=n)
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, size=(n, 2))

    def episode() -> None:
        env.reset(seed=0)
        for a in actions:
            env.step(a)

    return n / _median_time(episode, repeats)


def vector_env(n_envs: int, steps: int, repeats: int) -> float:
    vec = VelocityVectorEnv(n_envs, episode_steps=steps)
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, size=(steps, n_envs, 2))

    def episode() -> None:
        vec.reset(seed=0)
        for a in actions:
            vec.step(a)

    return n_envs * steps / _median_time(episode, repeats)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per figure (median)")
    ap.add_argument("--steps", type=int, default=20_000, help="steps of the single-robot runs")
    ap.add_argument("--vector-steps", type=int, default=200, help="steps of the N = 1024 run")
    args = ap.parse_args(argv)
    print(machine_report())
    print(f"numba threads: {numba.get_num_threads()}")
    print(f"timing: median of {args.repeats} runs in one process\n")
    raw = raw_kernel(args.steps, args.repeats)
    one = single_env(args.steps, args.repeats)
    v1 = vector_env(1, args.steps, args.repeats)
    v1024 = vector_env(1024, args.vector_steps, args.repeats)
    print(f"1. raw kernel (run_loop, PI, no log)      : {raw:12,.0f} steps/s")
    print(f"2. single environment (VelocityEnv.step) : {one:12,.0f} env steps/s")
    print(f"3. vector environment, N = 1             : {v1:12,.0f} env steps/s")
    print(f"   vector environment, N = 1024          : {v1024:12,.0f} env steps/s")
    print(f"ratio raw kernel / single environment    : {raw / one:8.1f}x (the API's overhead)")
    print(f"ratio vector (1024) / single environment : {v1024 / one:8.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
