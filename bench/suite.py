"""The benchmark suite's wall time: the whole suite, then the slip scenarios under stress.

Run with ``make bench`` or ``.venv/bin/python bench/suite.py [--seeds N] [--stress-seeds N]
[--redesign] [--one-thread]``. Each figure is measured once in this process (the suite is long
enough that one run says what it costs); a warm-up call of one short scenario compiles the
kernels first, so the figures are the warm cost. Printed, with the load average before and
after each (the machine may be shared):

1. the wall time of the design procedures on the suite's plant (with ``--redesign``);
2. the wall time of the whole suite (every built-in scenario x every controller x 20 seeds,
   stored designs, no figures, all numba threads), its robot-steps and robot-steps/s;
3. the wall time of a 3-axis stress run of the ``slip`` scenarios over 10 seeds
   (:data:`STRESS`, one axis at a time: 8 cells), and the two together against the
   10-minute budget of issue 20;
4. with ``--one-thread``: the whole suite again on 1 thread, and the ratio of the two.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numba

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench import machine_report  # noqa: E402

from antislip.app.suite_command import SCENARIO_NAMES, load_suite, write_scenarios  # noqa: E402
from antislip.experiments.suite import run_suite  # noqa: E402
from antislip.experiments.suite_design import (  # noqa: E402
    design_baselines,
    stored_designs,
    suite_entries,
)
from antislip.experiments.suite_stress import stress_cells  # noqa: E402

#: The stress run timed here: three axes, one at a time.
STRESS = {"noise": (0.5, 1.0, 1.5, 2.0), "payload": (0.5, 1.0, 1.5), "speed": (1.0, 1.3, 1.6)}
BUDGET_S = 600.0


def _load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min)"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--stress-seeds", type=int, default=10)
    ap.add_argument("--redesign", action="store_true", help="also time the design procedures")
    ap.add_argument("--one-thread", action="store_true", help="also time the suite on 1 thread")
    args = ap.parse_args()
    print(machine_report())
    if args.redesign:
        t = time.perf_counter()
        design_baselines()
        print(f"design procedures on the tyre plant: {time.perf_counter() - t:.1f} s")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        write_scenarios(folder)
        scenarios = load_suite(folder, SCENARIO_NAMES)
        entries, notes = suite_entries(stored_designs())
        for n in notes:
            print(f"note: {n}")
        run_suite(scenarios[:1], entries, seeds=1, examples=False)  # compile
        steps = sum(sc.tracking.n_steps for sc in scenarios) * len(entries) * args.seeds
        full = numba.config.NUMBA_NUM_THREADS
        times = {}
        for threads in (full, 1) if args.one_thread else (full,):
            print(_load())
            t = time.perf_counter()
            res = run_suite(scenarios, entries, seeds=args.seeds, threads=threads, examples=False)
            times[threads] = time.perf_counter() - t
            runs = res.values.shape[0] * res.values.shape[1] * res.values.shape[2]
            print(
                f"suite, {threads} thread(s): {len(scenarios)} scenarios x {len(entries)} "
                f"controllers x {args.seeds} seeds = {runs} runs, at most {steps:,} robot-steps: "
                f"{times[threads]:.1f} s ({steps / times[threads]:,.0f} robot-steps/s), "
                f"{int(res.diverged().sum())} runs diverged; {_load()}"
            )
        slip = [sc for sc in scenarios if sc.tag == "slip"]
        cells = len(stress_cells(STRESS))
        t = time.perf_counter()
        st = run_suite(slip, entries, seeds=args.stress_seeds, threads=full, examples=False,
                       stress=STRESS)  # fmt: skip
        stressed = time.perf_counter() - t
        runs = cells * len(slip) * len(entries) * args.stress_seeds
        assert st.stress is not None
        print(
            f"stress, {full} thread(s): {cells} cells ("
            + ", ".join(f"{k}={','.join(f'{v:g}' for v in vs)}" for k, vs in STRESS.items())
            + f", one axis at a time) x {len(slip)} slip scenarios x {len(entries)} controllers "
            f"x {args.stress_seeds} seeds = {runs} runs: {stressed:.1f} s, "
            f"{int((st.stress.status != -1).sum())} runs diverged; {_load()}"
        )
        total = times[full] + stressed
        verdict = "within" if total <= BUDGET_S else "over"
        print(f"suite + stress: {total:.1f} s ({verdict} the {BUDGET_S:.0f} s budget)")
        if args.one_thread and full > 1:
            print(f"ratio 1 thread / {full} threads: {times[1] / times[full]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
