"""Sweeps on Dask: scaling from 1 to 2 workers, and what a chunk costs beyond its runs.

Run with ``make bench`` or ``.venv/bin/python bench/dask_sweep.py`` (needs
``antislip[dask]``; not named ``distributed.py``, which would shadow the package of that
name for a script run from this folder). Every figure comes from one run of this script,
on the machine printed first (with its load average), with the kernels compiled (or
loaded from numba's cache) before any timing:

1. scaling: one sweep of ``--chunks`` chunks of ``--runs-per-chunk`` Simulation-1 runs of
   ``--steps`` steps, on a ``LocalCluster`` of 1 worker and of 2 workers, one numba thread
   a worker, each time from an empty chunk store; the wall time of ``run_sweep`` (cluster
   start and warm-up not counted, printed apart; the median of ``--repeats`` runs) and the
   ratio 1 worker / 2 workers. The same sweep on the local runner with one thread is the
   reference;
2. per-chunk overhead: a sweep of ``--tiny`` chunks of one 10-step run, on the local
   runner (one thread) and on a 1-worker cluster; (cluster - local) / chunks is what a
   chunk costs on Dask beyond its own runs (submission, scheduling, the rows coming back;
   the chunk file is written on both).

The machine's load says how far the ratio can be trusted: on a machine whose other programs
keep both cores busy, two workers cannot run twice as fast as one. So the 1-minute load
average is printed at the start (before any work) and, sampled once a second, while each
scaling sweep runs (its mean and highest value; this script's own workers add up to 1 or 2).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench import machine_report  # noqa: E402
from loadavg import load_during  # noqa: E402

from antislip.app.sweep_command import plan_points  # noqa: E402
from antislip.experiments.chunks import STORE_NAME  # noqa: E402
from antislip.experiments.distributed import DaskRunner, LocalRunner, warm_up  # noqa: E402
from antislip.experiments.sweep import SweepPlan, parse_grid, run_sweep  # noqa: E402


def _plan(chunks: int, per_chunk: int, steps: int) -> SweepPlan:
    grid = parse_grid([f"seed=0:{chunks * per_chunk}"])
    return plan_points(grid, sets={"learn.steps": steps}, chunk=per_chunk)


def _timed(plan: SweepPlan, runner: LocalRunner | DaskRunner, repeats: int) -> float:
    """Median wall time [s] of ``repeats`` runs of the whole sweep, each from an empty store."""
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = run_sweep(plan, Path(tmp) / STORE_NAME, runner)
            times.append(time.perf_counter() - t0)
        assert res.ran_chunks == len(plan.chunks)
    return statistics.median(times)


def _cluster(workers: int) -> tuple[DaskRunner, float, float]:
    t0 = time.perf_counter()
    runner = DaskRunner(f"local:{workers}", threads=1, timeout=300)
    started = time.perf_counter() - t0
    t0 = time.perf_counter()
    runner.warm()
    return runner, started, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--chunks", type=int, default=16)
    ap.add_argument("--runs-per-chunk", type=int, default=4)
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--tiny", type=int, default=200, help="chunks of the overhead sweep")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs; the median is shown")
    args = ap.parse_args(argv)
    print(machine_report())
    print(f"load average (1, 5, 15 min) at the start: {os.getloadavg()}")
    warm_up(1)
    plan = _plan(args.chunks, args.runs_per_chunk, args.steps)
    steps = args.chunks * args.runs_per_chunk * args.steps
    print(
        f"\n1. scaling: {args.chunks} chunks x {args.runs_per_chunk} Simulation-1 runs x "
        f"{args.steps} steps = {steps:.3g} steps, one numba thread a worker"
    )
    with load_during("the local runner"):
        local = _timed(plan, LocalRunner(1), args.repeats)
    print(f"   local runner, 1 thread: {local:7.2f} s ({steps / local:,.0f} steps/s)")
    walls = {}
    for n in (1, 2):
        runner, started, warmed = _cluster(n)
        with runner, load_during(f"local:{n}"):
            walls[n] = _timed(plan, runner, args.repeats)
        print(
            f"   local:{n}: {walls[n]:7.2f} s ({steps / walls[n]:,.0f} steps/s); cluster start "
            f"{started:.1f} s, warm-up {warmed:.1f} s (not counted)"
        )
    print(f"   ratio 1 worker / 2 workers: {walls[1] / walls[2]:.2f} (2.00 at most on 2 cores)")
    tiny = _plan(args.tiny, 1, 10)
    print(f"\n2. per-chunk overhead: {args.tiny} chunks of one 10-step run")
    here = _timed(tiny, LocalRunner(1), args.repeats)
    runner, _, _ = _cluster(1)
    with runner:
        there = _timed(tiny, runner, args.repeats)
    print(f"   local runner: {1e3 * here / args.tiny:6.2f} ms a chunk")
    print(f"   local:1:      {1e3 * there / args.tiny:6.2f} ms a chunk")
    print(f"   overhead of a chunk on Dask: {1e3 * (there - here) / args.tiny:6.2f} ms")
    print(f"\nload average (1, 5, 15 min) at the end: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
