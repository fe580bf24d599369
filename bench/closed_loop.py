"""Closed-loop speed: DHP learning, the batch engine, the controller object, reproduce, memory.

Run with ``make bench`` (after ``bench/bench.py``) or ``.venv/bin/python bench/closed_loop.py``.
Every figure is the median of ``--repeats`` timed runs in this process (after a warm-up
call), except where it says otherwise; the machine is printed first. Figures:

1. closed-loop DHP learning steps/s, one run of Simulation 1 (the loop kernel
   ``antislip.loops.kernel.run_loop`` with what ``run_learning`` gives it: full log, weight
   log every 10 steps),
   and the same loop with the slow oracle of ``tests/dhp_oracle.py`` (``OracleDHP``) as
   the controller (the plant is the compiled one in both), and their ratio;
2. batch robot-steps/s (Simulation 1 runs) with 1 and 2 numba threads, and the ratio; and
   the wall time of 1000 runs of Simulation 1 (10 million steps);
3. the cost of one ``DHPController.step`` call from Python;
4. wall time of ``antislip reproduce`` in a subprocess with ``NUMBA_CACHE_DIR`` at a fresh
   temporary folder (cold: compiles everything) and again with the same folder (warm);
5. peak resident memory (``resource.getrusage(RUSAGE_SELF).ru_maxrss``, read inside a
   subprocess that runs only the study) of a 10 000-run Monte Carlo of Simulation 1.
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

import numba
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))

from bench import machine_report  # noqa: E402

from antislip.control.baselines import fuzzy_rule_base  # noqa: E402
from antislip.control.dhp import S_COV, S_THETA, S_WA, S_WC, S_WV  # noqa: E402
from antislip.control.dhp_controller import DHPController  # noqa: E402
from antislip.control.networks import N_WEIGHTS  # noqa: E402
from antislip.control.path import PathParams  # noqa: E402
from antislip.control.posture import PostureParams  # noqa: E402
from antislip.control.vehicle_model import N_THETA  # noqa: E402
from antislip.experiments.batch import simulation1_batch  # noqa: E402
from antislip.experiments.learning import simulation1_commands  # noqa: E402
from antislip.loops.faults import NO_FAULTS  # noqa: E402
from antislip.loops.kernel import (  # noqa: E402
    CommandArgs,
    ControllerArgs,
    FaultArgs,
    Outputs,
    PlantArgs,
    run_loop,
)
from antislip.loops.log import N_LOG, N_SUMMARY  # noqa: E402
from antislip.loops.step import STATUS_OK, VC_DHP  # noqa: E402
from antislip.model.integrate import plant_step  # noqa: E402
from antislip.model.plant import PlantConfig  # noqa: E402
from dhp_oracle import from_state  # noqa: E402

TARGETS = {
    "learn": 500_000,
    "thread_ratio": 1.8,
    "step_us": 20.0,
    "sim1_1000_s": 30.0,
    "mc_mb": 500.0,
}


def _median_time(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _verdict(ok: bool) -> str:
    return "target met" if ok else "TARGET MISSED"


def learning_loop(steps: int, repeats: int, oracle_steps: int) -> float:
    pc = PlantConfig()
    cmd = simulation1_commands(steps, pc.T)
    p = pc.params.packed()
    rb = fuzzy_rule_base().arrays
    none = np.zeros((0, 2))
    plant = PlantArgs(p, p, pc.road.arrays, pc.variant_code, pc.T, pc.substeps)
    commands = CommandArgs(cmd, False, PathParams().packed(), PostureParams().packed(), rb)
    faults = FaultArgs(NO_FAULTS.packed(), none, none)

    def one() -> None:
        ctrl = DHPController(seed=0)
        s = np.zeros(5)
        out = Outputs(
            np.empty((steps, N_LOG)), np.empty((steps // 10 + 1, 2 * N_WEIGHTS)), 10,
            np.zeros(N_SUMMARY), none, 0, False,
        )  # fmt: skip
        args = ControllerArgs(VC_DHP, ctrl.settings.packed(), ctrl.state, rb, True)
        code = run_loop(s, 0, steps, plant, args, commands, faults, out)
        assert code == STATUS_OK

    one()  # compile or load the cache
    t = _median_time(one, repeats)
    rate = steps / t
    print(
        f"1. DHP learning loop, one run  : {steps} steps in {t * 1e3:.1f} ms -> {rate:,.0f} steps/s"
    )

    def oracle() -> None:
        ctrl = DHPController(seed=0)
        st = ctrl.state
        orc = from_state(
            st[S_WA : S_WA + N_WEIGHTS], st[S_WV : S_WV + N_WEIGHTS], st[S_WC : S_WC + N_WEIGHTS],
            st[S_THETA : S_THETA + 2 * N_THETA].reshape(2, N_THETA),
            st[S_COV : S_COV + 2 * N_THETA * N_THETA].reshape(2, N_THETA, N_THETA), ctrl.settings,
        )  # fmt: skip
        s = np.zeros(5)
        for k in range(oracle_steps):
            u = orc.step(s[3], s[4], cmd[k, 0], cmd[k, 1])
            plant_step(s, u[0], u[1], 0.0, 0.0, p, pc.variant_code, pc.road.arrays, pc.T, 2)

    t_o = _median_time(oracle, max(1, repeats // 2))
    rate_o = oracle_steps / t_o
    print(
        f"   same loop, OracleDHP (tests) : {oracle_steps} steps in {t_o:.2f} s -> "
        f"{rate_o:,.0f} steps/s; compiled / oracle = {rate / rate_o:,.0f}x"
    )
    print(f"   target >= {TARGETS['learn']:,} steps/s: {_verdict(rate >= TARGETS['learn'])}")
    return rate


def batch_threads(runs: int, repeats: int) -> None:
    seeds = np.arange(runs)
    simulation1_batch(seeds[:2], steps=100, threads=1)  # compile or load the cache
    times: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(repeats):  # interleaved, so drift hits both alike
        for th in (1, 2):
            t0 = time.perf_counter()
            simulation1_batch(seeds, threads=th)
            times[th].append(time.perf_counter() - t0)
    r1 = runs * 10_000 / statistics.median(times[1])
    r2 = runs * 10_000 / statistics.median(times[2])
    print(
        f"2. batch, {runs} Simulation-1 runs: 1 thread {r1:,.0f} robot-steps/s, 2 threads {r2:,.0f}"
    )
    ratio = r2 / r1
    print(
        f"   2 threads / 1 thread = {ratio:.2f}x (target >= {TARGETS['thread_ratio']}x: "
        f"{_verdict(ratio >= TARGETS['thread_ratio'])})"
    )
    t0 = time.perf_counter()
    b = simulation1_batch(np.arange(1000))
    t = time.perf_counter() - t0
    print(
        f"   1000 runs of Simulation 1 (10 M steps), {numba.get_num_threads()} threads: {t:.1f} s"
        f" (success {100 * b.success.mean():.1f} %; target < {TARGETS['sim1_1000_s']:g} s: "
        f"{_verdict(t < TARGETS['sim1_1000_s'])}) [one run, not a median]"
    )


def controller_call(calls: int, repeats: int) -> None:
    ctrl = DHPController(seed=0)
    cmd = simulation1_commands(calls)

    def loop() -> None:
        step = ctrl.step
        for k in range(calls):
            step(0.1, 0.05, cmd[k, 0], cmd[k, 1])

    loop()
    t = _median_time(loop, repeats) / calls * 1e6
    print(
        f"3. DHPController.step from Python: {t:.2f} us per call (median of {repeats} x {calls}"
        f" calls; target <= {TARGETS['step_us']:g} us: {_verdict(t <= TARGETS['step_us'])})"
    )


def _antislip(args: list[str], env: dict[str, str]) -> float:
    exe = [sys.executable, "-m", "antislip.app.cli", *args]
    t0 = time.perf_counter()
    subprocess.run(exe, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def reproduce_cold_warm(repeats: int) -> None:
    with tempfile.TemporaryDirectory(prefix="antislip-bench-") as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"), MPLBACKEND="Agg")
        out = str(Path(tmp) / "report")
        cold = _antislip(["reproduce", "--out", out], env)
        warm = statistics.median(
            _antislip(["reproduce", "--out", out], env) for _ in range(repeats)
        )
    print(
        f"4. antislip reproduce (subprocess): cold numba cache {cold:.1f} s (one run),"
        f" warm cache {warm:.1f} s (median of {repeats})"
    )


def montecarlo_memory(runs: int, steps: int) -> None:
    code = (
        "import resource, sys, tempfile\n"
        "from antislip.app.cli import main\n"
        "with tempfile.TemporaryDirectory() as d:\n"
        f"    rc = main(['montecarlo', '--runs', '{runs}', '--steps', '{steps}', '--quiet',"
        " '--out', d])\n"
        "print('MAXRSS_KB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)\n"
        "sys.exit(rc)\n"
    )
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", code],
        env=dict(os.environ, MPLBACKEND="Agg"),
        check=True,
        capture_output=True,
        text=True,
    )
    t = time.perf_counter() - t0
    kb = int(next(ln for ln in proc.stderr.splitlines() if ln.startswith("MAXRSS_KB")).split()[1])
    mb = kb / 1024
    print(
        f"5. peak memory, {runs}-run Monte Carlo of Simulation 1 ({steps} steps a run, CSV, plots):"
        f" {mb:.0f} MB maxrss (getrusage in the subprocess), {t:.0f} s wall"
        f" (target < {TARGETS['mc_mb']:g} MB: {_verdict(mb < TARGETS['mc_mb'])})"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per figure (median)")
    ap.add_argument("--oracle-steps", type=int, default=300, help="steps of the oracle loop")
    ap.add_argument("--batch-runs", type=int, default=40, help="runs of the thread benchmark")
    ap.add_argument("--mc-runs", type=int, default=10_000, help="runs of the memory figure")
    ap.add_argument("--mc-steps", type=int, default=10_000, help="steps a run, memory figure")
    ap.add_argument("--reproduce-repeats", type=int, default=2, help="warm reproduce runs")
    ap.add_argument("--skip", default="", help="comma-separated figure numbers to skip")
    args = ap.parse_args(argv)
    skip = {s for s in args.skip.split(",") if s}
    print(machine_report())
    print(
        f"numba threads: {numba.get_num_threads()} (layer {numba.threading_layer()})"
        if False
        else f"numba threads: {numba.get_num_threads()}"
    )
    print(f"timing: median of {args.repeats} runs in one process unless said otherwise\n")
    if "1" not in skip:
        learning_loop(10_000, args.repeats, args.oracle_steps)
    if "2" not in skip:
        batch_threads(args.batch_runs, max(3, args.repeats // 2))
    if "3" not in skip:
        controller_call(20_000, args.repeats)
    if "4" not in skip:
        reproduce_cold_warm(args.reproduce_repeats)
    if "5" not in skip:
        montecarlo_memory(args.mc_runs, args.mc_steps)
    return 0


if __name__ == "__main__":
    sys.exit(main())
