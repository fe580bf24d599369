"""The pace of the test suite: the wall time of ``make test``'s pytest (informational).

Run with ``make bench`` or ``.venv/bin/python bench/pytest_pace.py`` (needs the ``dev``
extra, which ``make test`` installs). It runs the suite as ``make pytest`` does (``-n auto
--dist loadfile``: one worker a core, each test file on one worker) in a subprocess and prints
its wall time and the processor time it took (user + system, the workers and every program
they ran added up: the figure that a busy machine does not inflate much), the machine's load
average before and during the run, pytest's closing line and its slowest tests. No test
asserts a time: the figures are for this note only (the target is under 6 minutes of pytest
on an idle 2-core machine; beside other busy programs a run takes longer). ``--workers 0``
runs it in one process, for the ratio.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from loadavg import load_during  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", default="auto", help="pytest-xdist workers (0: no xdist)")
    ap.add_argument("--slowest", type=int, default=15, help="slowest tests to print")
    ap.add_argument("pytest_args", nargs="*", help="more pytest arguments (e.g. a test file)")
    args = ap.parse_args(argv)
    cmd = [sys.executable, "-m", "pytest", "-q", f"--durations={args.slowest}"]
    if args.workers != "0":
        cmd += ["-n", args.workers, "--dist", "loadfile", "--no-loadscope-reorder"]
    cmd += args.pytest_args
    print(f"cpus: {os.cpu_count()}; load average (1, 5, 15 min) before: {os.getloadavg()}")
    print("running: " + " ".join(cmd[1:]))
    env = dict(os.environ, MPLBACKEND="Agg")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    with load_during("the run", indent=""):
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    lines = proc.stdout.splitlines()
    start = next((i for i, line in enumerate(lines) if "slowest" in line), len(lines))
    print("\n".join(lines[start:]))
    print(f"pytest wall time: {wall:.0f} s ({wall / 60:.1f} min), exit code {proc.returncode}")
    print(f"processor time (user + system, all processes): {cpu:.0f} s ({cpu / wall:.2f} cores)")
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
