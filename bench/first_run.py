"""Start-up: ``antislip --help``, ``antislip CMD --help`` and a first run on a cold numba cache.

Run with ``make bench`` or ``.venv/bin/python bench/first_run.py``. Every command runs in a
fresh interpreter (``python -m antislip``), as a user starts it; the machine and its load
average are printed first. Figures:

1. wall time of ``antislip --help`` and of ``antislip CMD --help`` for a few commands, the
   median (and the fastest) of ``--repeats`` runs, and whether numba was imported
   (``-X importtime``: the top-level help must not load it);
2. ``antislip learn --steps N`` with ``NUMBA_CACHE_DIR`` at a fresh temporary folder (cold:
   numba compiles the kernels, the first run after an install), then again with the same
   folder (warm, the median of ``--repeats``), and their ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench import machine_report  # noqa: E402

HELPS = (["--help"], ["learn", "--help"], ["track", "--help"], ["run", "--help"])


def _antislip(args: list[str], env: dict[str, str] | None = None) -> float:
    """Wall time [s] of ``python -m antislip ARGS`` in a fresh interpreter."""
    exe = [sys.executable, "-m", "antislip", *args]
    t0 = time.perf_counter()
    subprocess.run(exe, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _imports_numba(args: list[str]) -> bool:
    exe = [sys.executable, "-X", "importtime", "-m", "antislip", *args]
    proc = subprocess.run(exe, check=True, capture_output=True, text=True)
    # each line: "import time: SELF | CUMULATIVE | <indent>MODULE"
    return any(line.split("|")[-1].strip() == "numba" for line in proc.stderr.splitlines())


def help_times(repeats: int) -> None:
    print(f"\n1. --help in a fresh interpreter (median and fastest of {repeats} runs)")
    for args in HELPS:
        times = [_antislip(args) for _ in range(repeats)]
        numba = "imports numba" if _imports_numba(args) else "no numba"
        print(
            f"   antislip {' '.join(args):<14} {statistics.median(times):6.3f} s "
            f"(fastest {min(times):.3f} s; {numba})"
        )


def cold_warm(steps: int, repeats: int) -> None:
    with tempfile.TemporaryDirectory(prefix="antislip-bench-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"), MPLBACKEND="Agg")
        args = ["learn", "--steps", str(steps), "--out", str(Path(tmp) / "out")]
        cold = _antislip(args, env)
        warm = statistics.median(_antislip(args, env) for _ in range(repeats))
    print(
        f"\n2. antislip learn --steps {steps}: cold numba cache {cold:.1f} s (one run), warm "
        f"{warm:.1f} s (median of {repeats}); cold / warm {cold / warm:.1f}"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=1000)
    args = ap.parse_args(argv)
    print(machine_report())
    print(f"load average (1, 5, 15 min) at the start: {os.getloadavg()}")
    help_times(args.repeats)
    cold_warm(args.steps, max(1, args.repeats // 2))
    print(f"\nload average (1, 5, 15 min) at the end: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
