"""Long learning runs and the learning kernel: memory, overhead, steps/s, start-up.

Run with ``make bench`` or ``.venv/bin/python bench/longrun.py [--steps 1e6,1e7]``. The
machine is printed first; every figure is from this one run (medians of ``--repeats`` where
it says so), and the targets of issue 13 are printed beside them as ratios, never asserted:

1. start-up: wall time of ``antislip --version`` and ``antislip --help`` (subprocesses);
2. the kernel: closed-loop learning steps/s on one core (Simulation 1 through
   :func:`antislip.loops.runner.closed_loop` with the log ``run_learning`` keeps), and
   where a step goes: one ``dhp_step`` (learning) and one ``plant_step`` (the plant,
   ``substeps`` RK4 steps) timed alone in a compiled loop (target: 1,000,000 steps/s);
3. long runs, for each step count: ``antislip learn --steps N`` in a subprocess, its wall
   time and peak resident memory (``ru_maxrss`` of that child alone), against the compiled
   loop alone over the same N steps in chunks (state carried, its log written and dropped)
   in this process (targets: peak under 300 MB at 10^7 steps and not growing with N; wall
   at most 1.3 x the compiled loop's). The command's time includes its start-up and its two
   figures; the streamed engine alone (:func:`~antislip.experiments.longrun.learn_streaming`
   in this process) is given too. CPU time (user + system) is given beside wall time: on a
   shared machine it is the steadier of the two.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench import machine_report  # noqa: E402

from antislip.control.dhp import dhp_step  # noqa: E402
from antislip.control.dhp_controller import DHPController  # noqa: E402
from antislip.control.spec import dhp_controller_spec  # noqa: E402
from antislip.experiments.learning import simulation1_commands  # noqa: E402
from antislip.experiments.longrun import (  # noqa: E402
    CHUNK,
    LongRunOptions,
    learn_streaming,
    simulation1_source,
)
from antislip.loops.runner import closed_loop  # noqa: E402
from antislip.model.integrate import plant_step  # noqa: E402
from antislip.model.plant import PlantConfig  # noqa: E402
from antislip.model.roads import FieldArrays  # noqa: E402
from antislip.writers.run_folder import folder_setup  # noqa: E402

ANTISLIP = Path(sys.executable).with_name("antislip")
KERNEL_TARGET = 1_000_000
MEMORY_TARGET_MB = 300.0
OVERHEAD_TARGET = 1.3


def _median_wall(argv: list[str], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


@njit(cache=True)
def _dhp_only(st: np.ndarray, cfg: np.ndarray, n: int, diag: np.ndarray) -> float:
    acc = 0.0
    for k in range(n):
        tl, _ = dhp_step(st, cfg, 0.5 * np.sin(k * 1e-3), 0.1, 1.0, 0.2, True, diag)
        acc += tl
    return acc


@njit(cache=True)
def _plant_only(
    s: np.ndarray, p: np.ndarray, variant: int, field: FieldArrays, T: float, sub: int, n: int
) -> float:
    acc = 0.0
    for k in range(n):
        rl, _ = plant_step(s, 1.0 + 1e-6 * k, 1.1, 0.0, 0.0, p, variant, field, T, sub)
        s[3] *= 0.5  # stay in the physical regime
        acc += rl
    return acc


def kernel_report(n: int, repeats: int) -> None:
    pc = PlantConfig()
    cmds = simulation1_commands(n, pc.T)

    def loop() -> None:
        ctrl = DHPController(seed=0)
        closed_loop(
            dhp_controller_spec(ctrl), pc, n, commands=cmds, controller_state=ctrl.state,
            weight_decimation=10,
        )  # fmt: skip

    loop()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        loop()
        times.append(time.perf_counter() - t)
    rate = n / statistics.median(times)
    ctrl = DHPController(seed=0)
    cfg, diag = dhp_controller_spec(ctrl).params, np.zeros(4)
    _dhp_only(ctrl.state.copy(), cfg, 10, diag)
    t = time.perf_counter()
    _dhp_only(ctrl.state.copy(), cfg, n, diag)
    dhp_ns = (time.perf_counter() - t) / n * 1e9
    p, s = pc.params.packed(), np.zeros(5)
    args = (p, pc.variant_code, pc.road.arrays, pc.T, pc.substeps)
    _plant_only(s, *args, 10)
    t = time.perf_counter()
    _plant_only(s, *args, n)
    plant_ns = (time.perf_counter() - t) / n * 1e9
    print(f"kernel: {rate:,.0f} closed-loop learning steps/s on one core ({1e9 / rate:.0f} ns)")
    print(
        f"  of a step: dhp_step (learning) {dhp_ns:.0f} ns, plant_step ({pc.substeps} RK4 "
        f"sub-steps) {plant_ns:.0f} ns, the rest (log, faults, checks) "
        f"{1e9 / rate - dhp_ns - plant_ns:.0f} ns"
    )
    print(f"  target {KERNEL_TARGET:,} steps/s: {rate / KERNEL_TARGET:.2f} of it")


def _cpu_self() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _compiled_loop_seconds(n: int) -> tuple[float, float]:
    """The compiled loop alone over n steps in chunks, state carried: the log and weight log
    it writes for the streamed run, and nothing done with them: (wall s, CPU s)."""
    pc = PlantConfig()
    ctrl = DHPController(seed=0)
    spec = dhp_controller_spec(ctrl)
    s = None
    t, c = time.perf_counter(), _cpu_self()
    for k in range(0, n, CHUNK):
        m = min(CHUNK, n - k)
        out = closed_loop(
            spec, pc, m, commands=simulation1_commands(m, pc.T, k), k0=k, state0=s,
            controller_state=ctrl.state, weight_decimation=10,
        )  # fmt: skip
        s = out.final_state
    return time.perf_counter() - t, _cpu_self() - c


def _child_peak(argv: list[str]) -> tuple[float, float, float]:
    """(wall s, CPU s, peak RSS MB) of a command run alone in a fresh Python process."""
    probe = (
        "import resource, subprocess, sys, time\n"
        "t = time.perf_counter()\n"
        "subprocess.run(sys.argv[1:], check=True, capture_output=True)\n"
        "w = time.perf_counter() - t\n"
        "r = resource.getrusage(resource.RUSAGE_CHILDREN)\n"
        "print(w, r.ru_utime + r.ru_stime, r.ru_maxrss / 1024)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe, *argv], check=True, capture_output=True, text=True
    )
    wall, cpu, peak = done.stdout.split()
    return float(wall), float(cpu), float(peak)


def long_run_report(steps: list[int]) -> None:
    peaks = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "learn"
        subprocess.run([str(ANTISLIP), "learn", "--steps", "1000", "--out", str(out)], check=True,
                       capture_output=True)  # fmt: skip
        for n in steps:
            argv = [str(ANTISLIP), "learn", "--steps", str(n), "--out", str(out)]
            wall, cpu, peak = _child_peak(argv)
            kernel, kernel_cpu = _compiled_loop_seconds(n)
            t, c = time.perf_counter(), _cpu_self()
            pc = PlantConfig()
            learn_streaming(
                DHPController(seed=0), pc, n, simulation1_source(pc.T),
                options=LongRunOptions(), setup=folder_setup(out),
            )  # fmt: skip
            engine, engine_cpu = time.perf_counter() - t, _cpu_self() - c
            size = (out / "run.npz").stat().st_size / 2**20
            peaks.append(peak)
            print(
                f"learn --steps {n:.0e}: wall {wall:.1f} s (CPU {cpu:.1f} s), peak {peak:.0f} MB, "
                f"run.npz {size:.1f} MB; compiled loop alone {kernel:.1f} s (CPU "
                f"{kernel_cpu:.1f} s)\n  command / loop: wall {wall / kernel:.2f}, CPU "
                f"{cpu / kernel_cpu:.2f}; streamed engine alone / loop: wall "
                f"{engine / kernel:.2f}, CPU {engine_cpu / kernel_cpu:.2f}"
            )
    print(
        f"  targets: peak < {MEMORY_TARGET_MB:.0f} MB (largest {max(peaks):.0f} MB); peak "
        f"largest / smallest N {max(peaks) / min(peaks):.2f} (1: independent of N); "
        f"wall / loop <= {OVERHEAD_TARGET}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--steps", default="1e6,1e7", help="step counts of the long runs")
    ap.add_argument("--kernel-steps", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    os.environ.setdefault("MPLBACKEND", "Agg")
    print(machine_report())
    v = _median_wall([str(ANTISLIP), "--version"], args.repeats)
    h = _median_wall([str(ANTISLIP), "--help"], args.repeats)
    print(f"start-up: antislip --version {v:.2f} s, antislip --help {h:.2f} s (median)")
    kernel_report(args.kernel_steps, args.repeats)
    long_run_report([int(float(x)) for x in args.steps.split(",")])


if __name__ == "__main__":
    main()
