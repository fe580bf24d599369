"""Plant steps per second of the compiled integrator against the same code run as plain Python.

Run with ``make bench`` (or ``.venv/bin/python bench/bench.py [--steps N] [--py-steps N]``).
The workload is Simulation 3's plant: road 2 with hard zone edges, the ``paper`` slip
variant, T = 0.01 s, 2 RK4 sub-steps per interval, a held zero-mean sinusoidal torque pair. One
"plant step" is one sampling interval (``plant_step``), as a controller sees it.

The plain-Python run uses ``bench/purepy.py``: the very same kernels, rebuilt from their
``py_func`` with every numba callee swapped for its pure-Python rebuild. It runs fewer
steps (it is slow), and its first states are checked against the compiled ones, so the two
runs are known to compute the same thing.

It also times the ``tyre`` variant's plant step (the same road, whose zones are dry and wet
asphalt under ``tyre``, the same torques, its default sub-steps under its error control,
which halves a sub-step where its error estimate is too large) against the ``paper`` step,
interleaved in the same run, and prints the ratio of the two costs.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from purepy import pure_python  # noqa: E402

import antislip  # noqa: E402
from antislip.model.integrate import TYRE, plant_state, simulate_open_loop  # noqa: E402
from antislip.model.params import VehicleParams, variant_code  # noqa: E402

REPEATS = 5


def cpu_model() -> str:
    """The CPU's marketing name where the OS tells it, else ``platform.processor()``."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_report() -> str:
    affinity = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    return "\n".join(
        [
            f"platform : {platform.platform()}",
            f"cpu      : {cpu_model()} ({os.cpu_count()} logical CPUs"
            + (f", {affinity} usable" if affinity is not None else "")
            + ")",
            f"python   : {platform.python_implementation()} {platform.python_version()}",
            f"numba    : {numba.__version__}   numpy: {np.__version__}"
            f"   antislip: {antislip.__version__}",
        ]
    )


def workload(n: int) -> tuple[Any, ...]:
    """Arguments of ``simulate_open_loop`` for ``n`` sampling intervals."""
    k = np.arange(n)
    # Zero-mean torques: the robot stays in the physical regime for the whole run (a run
    # that leaves it stops there, see simulate_open_loop, and would time fewer steps).
    torques = np.column_stack([3.0 * np.sin(k * 0.01), 3.0 * np.cos(k * 0.013)])
    disturbance = np.zeros((n, 2))
    s0 = np.array([0.0, -0.5, 0.4, 0.0, 0.0])
    p = VehicleParams().packed()
    field = antislip.road("road2").arrays
    return s0, torques, disturbance, p, variant_code("paper"), field, 0.01, 2


def tyre_workload(n: int) -> tuple[Any, ...]:
    """The same run as :func:`workload` under ``tyre`` at its default sub-steps."""
    s0, torques, disturbance, p, _, field, T, _ = workload(n)
    sub = antislip.PlantConfig(variant="tyre").substeps
    return plant_state(s0, TYRE, p), torques, disturbance, p, TYRE, field, T, sub


def tyre_ratio(n: int) -> tuple[float, float]:
    """(tyre step / paper step cost, paper ns per step): medians of interleaved runs."""
    paper, tyre = workload(n), tyre_workload(n)
    simulate_open_loop(*workload(10))
    simulate_open_loop(*tyre_workload(10))
    ratios, paper_ns = [], []
    for _ in range(REPEATS):
        t_p, out_p = timed(simulate_open_loop, paper)
        t_t, out_t = timed(simulate_open_loop, tyre)
        if np.isnan(out_p[-1]).any() or np.isnan(out_t[-1]).any():
            raise RuntimeError("a benchmark run left the physical regime; it timed fewer steps")
        ratios.append(t_t / t_p)
        paper_ns.append(t_p / n * 1e9)
    return statistics.median(ratios), statistics.median(paper_ns)


def timed(func: Callable[..., np.ndarray], args: tuple[Any, ...]) -> tuple[float, np.ndarray]:
    t0 = time.perf_counter()
    out = func(*args)
    return time.perf_counter() - t0, out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--steps", type=int, default=200_000, help="compiled run length")
    ap.add_argument("--py-steps", type=int, default=2_000, help="plain-Python run length")
    args = ap.parse_args(argv)

    print(machine_report())
    print("workload : road2 (hard edges), paper variant, T = 0.01 s, 2 RK4 sub-steps/step")
    print(f"timing   : median of {REPEATS} runs, one process, wall clock (perf_counter)\n")

    first, _ = timed(simulate_open_loop, workload(10))  # compile, or load numba's cache
    print(f"first call (compile or cache load): {first:.2f} s")

    big = workload(args.steps)
    times = [timed(simulate_open_loop, big)[0] for _ in range(REPEATS)]
    t_nb = statistics.median(times)
    rate_nb = args.steps / t_nb
    print(f"compiled    : {args.steps:>7d} steps in {t_nb:.3f} s -> {rate_nb:,.0f} steps/s")

    slow = pure_python(simulate_open_loop)
    small = workload(args.py_steps)
    runs = [timed(slow, small) for _ in range(REPEATS)]
    t_py = statistics.median(t for t, _ in runs)
    rate_py = args.py_steps / t_py
    print(f"plain Python: {args.py_steps:>7d} steps in {t_py:.3f} s -> {rate_py:,.0f} steps/s")

    # Same kernels, same arithmetic: the states agree to rounding (numba may fuse or reorder
    # floating-point operations, so bit equality is not expected).
    ref = simulate_open_loop(*small)
    diff = float(np.abs(runs[0][1] - ref).max())
    print(f"max |state difference| plain Python vs compiled over {args.py_steps} steps: {diff:.1e}")
    if not diff < 1e-6:
        print(
            "error: the plain-Python rebuild does not reproduce the compiled kernel",
            file=sys.stderr,
        )
        return 1
    print(f"\nspeed-up compiled / plain Python: {rate_nb / rate_py:,.0f}x")

    ratio, paper_ns = tyre_ratio(args.steps)
    sub = antislip.PlantConfig(variant="tyre").substeps
    print(
        f"tyre plant step ({sub} error-controlled ROS2 sub-steps) / paper plant step"
        f" (2 RK4 sub-steps): "
        f"{ratio:.2f}x (paper {paper_ns:.0f} ns/step; median of {REPEATS} interleaved runs)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
