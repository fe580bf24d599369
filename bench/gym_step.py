"""One Gymnasium step of ``antislip/Velocity-v0`` against Gymnasium's own ``Pendulum-v1``.

Run with ``make bench`` or ``.venv/bin/python bench/gym_step.py``. Both environments are made
by ``gymnasium.make`` (with the wrappers it adds: the passive checker, order enforcing, the
time limit) and stepped with the same pre-drawn actions, interleaved round by round in this
one process; a figure is the median over ``--repeats`` rounds of the CPU time per step
(``time.process_time``, so waiting for a core on a shared machine is not counted). Then the
vector environment (``VelocityVectorEnv``, N = 1,024 robots, one compiled call a step) in
robot-steps/s. Targets of issue 23: Velocity-v0 at least as fast as Pendulum-v1 (ratio
>= 1), the vector environment >= 10^6 robot-steps/s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench import machine_report  # noqa: E402

import antislip.envs  # noqa: E402,F401  (registers the ids)
from antislip.envs import VELOCITY_ID, VelocityVectorEnv  # noqa: E402


def _episode(env_id: str, steps: int) -> Callable[[], float]:
    env = gym.make(env_id)
    space = env.action_space
    rng = np.random.default_rng(0)
    actions = [
        rng.uniform(space.low, space.high).astype(space.dtype) for _ in range(steps)
    ]  # fmt: skip
    env.reset(seed=0)

    def run() -> float:
        env.reset(seed=0)
        t0 = time.process_time()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return time.process_time() - t0

    return run


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5_000, help="steps per round")
    ap.add_argument("--repeats", type=int, default=7, help="rounds (median)")
    ap.add_argument("--vector-steps", type=int, default=200, help="steps of the N = 1024 run")
    args = ap.parse_args(argv)
    print(machine_report())
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    ours = _episode(VELOCITY_ID, args.steps)
    pend = _episode("Pendulum-v1", args.steps)
    ours(), pend()  # warm-up
    t_ours, t_pend = [], []
    for _ in range(args.repeats):
        t_ours.append(ours())
        t_pend.append(pend())
    a = statistics.median(t_ours) / args.steps * 1e6
    b = statistics.median(t_pend) / args.steps * 1e6
    print(f"1. gymnasium.make('{VELOCITY_ID}').step : {a:7.2f} us")
    print(f"   gymnasium.make('Pendulum-v1').step        : {b:7.2f} us")
    verdict = "target met" if b / a >= 1.0 else "TARGET MISSED"
    print(f"   Velocity-v0 speed / Pendulum-v1 speed      : {b / a:7.2f}x ({verdict}: >= 1)")
    n = 1024
    vec = VelocityVectorEnv(n, episode_steps=args.vector_steps)
    acts = np.random.default_rng(0).uniform(-0.3, 0.3, size=(args.vector_steps, n, 2))

    def vector() -> tuple[float, float]:
        vec.reset(seed=0)
        t0, w0 = time.process_time(), time.perf_counter()
        for act in acts:
            vec.step(act)
        return time.process_time() - t0, time.perf_counter() - w0

    vector()
    runs = [vector() for _ in range(args.repeats)]
    work = n * args.vector_steps
    cpu = work / statistics.median(r[0] for r in runs)
    wall = work / statistics.median(r[1] for r in runs)
    verdict = "target met" if wall >= 1e6 else "TARGET MISSED"
    print(f"2. VelocityVectorEnv, N = 1024, wall clock   : {wall:12,.0f} robot-steps/s ({verdict})")
    print(f"   the same per CPU-second (all threads)     : {cpu:12,.0f} robot-steps/s")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
