"""Cost of one closed-loop step, part by part, beside a flop-count lower bound.

Run with ``make bench`` or ``.venv/bin/python bench/step_profile.py [--doc docs/performance.md]``.
The workload is Simulation 1 (dry road, T = 0.01 s, 2 sub-steps) under the adaptive critic
learning on line (``run_loop`` with the full log and the weights every 10 steps, as
``run_learning`` runs it), for the ``paper`` and the ``tyre`` variant. Three parts:

1. **The parts of one step.** One learning run is logged; then each part is replayed alone
   over the run's own logged inputs, in a compiled loop: the plant step over the logged
   torques (the plant follows the same trajectory), ``dhp_step`` over the logged velocities
   and commands (the critic learns exactly as in the run), one RK stage, the field reads,
   the heading's cos/sin, the tyre law and Jacobian, the linear solve of ROS2. Logging is
   the run with the log less the run without it; "loop, the rest" is the run without the
   log less plant step and controller.
2. **A lower bound.** The operations each part cannot do without (counted by hand from the
   source, listed in ``OP_COUNTS``) times this core's measured throughput for each kind of
   operation (independent chains, so the latencies overlap): no scalar code can do the step
   faster on this core.
3. **Against a baseline kernel, in the same run.** ``--baseline REV`` (default: the kernel
   before the cheaper plant step) is unpacked from git into a temporary folder; worker
   processes alternate between it and this tree (``--rounds`` each), each timing the two
   learning loops and the two plant steps; the medians and their ratios are reported.

Every figure is the best of ``--repeats`` timed runs after a warm-up, in CPU time of the
process (``time.process_time``: time spent waiting for a core on a shared machine is not
counted), and the comparison's the median over its rounds; the load average of the machine
is printed before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from antislip.model.integrate import plant_step

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
#: The kernel before the cheaper plant step (issue 23), the default baseline.
BASELINE = "2e548e2"
#: Targets of issue 23 for the learning loop on one core [steps/s].
TARGETS = {"paper": 1_000_000, "tyre": 500_000}


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    """Best CPU time [s] of ``fn`` over ``repeats`` runs (the process's CPU time, so waiting
    for a core is not counted; the best run, as ``timeit`` advises, is the least disturbed
    by the other processes on a shared machine)."""
    fn()  # warm-up: compilation or the cache
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return min(times)


# --- the learning loop (what a worker times; only API that the baseline has too) -----------


def _loop_setup(variant: str, steps: int, keep: bool):  # type: ignore[no-untyped-def]
    from antislip.control.baselines import fuzzy_rule_base
    from antislip.control.dhp_controller import DHPController
    from antislip.control.networks import N_WEIGHTS
    from antislip.control.path import PathParams
    from antislip.control.posture import PostureParams
    from antislip.experiments.learning import simulation1_commands
    from antislip.loops.faults import NO_FAULTS
    from antislip.loops.kernel import (
        CommandArgs,
        ControllerArgs,
        FaultArgs,
        Outputs,
        PlantArgs,
        run_loop,
    )
    from antislip.loops.log import N_LOG, N_SUMMARY
    from antislip.loops.step import VC_DHP
    from antislip.model.integrate import plant_state
    from antislip.model.plant import PlantConfig

    pc = PlantConfig(variant=variant)
    p = pc.params.packed()
    cmd = simulation1_commands(steps, pc.T)
    rb = fuzzy_rule_base().arrays
    none = np.zeros((0, 2))
    plant = PlantArgs(p, p, pc.road.arrays, pc.variant_code, pc.T, pc.substeps)
    commands = CommandArgs(cmd, False, PathParams().packed(), PostureParams().packed(), rb)
    faults = FaultArgs(NO_FAULTS.packed(), none, none)
    holder: dict[str, object] = {}
    ctrl = DHPController(seed=0)
    cfg, st0 = ctrl.settings.packed(), ctrl.state.copy()
    rows = steps if keep else 0
    log = np.empty((rows, N_LOG))
    weights = np.empty((rows // 10 + 1 if keep else 0, 2 * N_WEIGHTS))

    def one() -> None:
        # Only the loop is timed: the controller and the outputs are made once, outside.
        s = plant_state(np.zeros(5), variant, p)
        out = Outputs(log, weights, 10, np.zeros(N_SUMMARY), none, 0, False)
        args = ControllerArgs(VC_DHP, cfg, st0.copy(), rb, True)
        run_loop(s, 0, steps, plant, args, commands, faults, out)
        holder["log"] = out.log

    return one, holder, pc


def loop_rate(variant: str, steps: int, repeats: int, keep: bool = True) -> float:
    """Steps/s of the DHP learning loop on Simulation 1 (with or without the log)."""
    one, _, _ = _loop_setup(variant, steps, keep)
    return steps / _median_time(one, repeats)


def loop_pair(variant: str, steps: int, repeats: int) -> tuple[float, float]:
    """ns per step of the learning loop with the full log and without a log, interleaved."""
    with_log, _, _ = _loop_setup(variant, steps, True)
    bare, _, _ = _loop_setup(variant, steps, False)
    with_log(), bare()
    t_log, t_bare = [], []
    for _ in range(repeats):
        for fn, times in ((with_log, t_log), (bare, t_bare)):
            t0 = time.process_time()
            fn()
            times.append(time.process_time() - t0)
    return min(t_log) / steps * 1e9, min(t_bare) / steps * 1e9


@njit
def _replay_plant(log, s0, p, variant, field, T, substeps, c_tl, c_tr):  # type: ignore[no-untyped-def]
    s = s0.copy()
    acc = 0.0
    for k in range(log.shape[0]):
        rl, _ = plant_step(s, log[k, c_tl], log[k, c_tr], 0.0, 0.0, p, variant, field, T, substeps)
        acc += rl
    return acc + s[0]


def plant_ns(variant: str, steps: int, repeats: int) -> float:
    """ns per plant step, replaying the torques of a logged learning run."""
    from antislip.loops.log import C_TL, C_TR
    from antislip.model.integrate import plant_state

    one, holder, pc = _loop_setup(variant, steps, True)
    one()
    log = holder["log"]
    p = pc.params.packed()
    s0 = plant_state(np.zeros(5), variant, p)
    a = (log, s0, p, pc.variant_code, pc.road.arrays, pc.T, pc.substeps, C_TL, C_TR)
    return _median_time(lambda: _replay_plant(*a), repeats) / steps * 1e9


def worker(steps: int, repeats: int) -> dict[str, float]:
    """The figures compared against the baseline, for the antislip this process imports."""
    return {
        "paper_loop": loop_rate("paper", steps, repeats),
        "tyre_loop": loop_rate("tyre", steps, repeats),
        "paper_plant_ns": plant_ns("paper", steps, repeats),
        "tyre_plant_ns": plant_ns("tyre", steps, repeats),
    }


#: Operations each part cannot do without, per closed-loop step (counted by hand from the
#: source; +, -, *, comparisons as flops). Paper step: 2 sub-steps x 4 RK stages, each the
#: heading's cos and sin, x' and y' (2), m_c d omega (2), the two right-hand sides of eq. (4)
#: (10), the 2 x 2 solve with det M_bar known (6 flops, 2 divisions) and the stage's
#: inputs (10); per sub-step the RK4 sum (5 x 8). The controller: three 4-3-2 network
#: passes (5 tanh and 30 flops each), two input Jacobians (2 x 20), two weight gradients
#: and updates over 23 weights (2 x 23 x 6), the RLS model update over 2 x 4 parameters with
#: its 4 x 4 covariances (2 x 100 and a division each), the prediction and the target of
#: eq. (35) (60). Tyre step: 2 ROS2 sub-steps, each 2 surface reads, 2 right-hand sides
#: (the tyre law of both wheels: a sqrt, an exp, an expm1 and 40 flops each; loads and
#: body dynamics 80 flops, 6 divisions), one Jacobian (150 flops, 25 divisions), one
#: 5 x 5 factorisation (120 flops, 2 divisions), two solves (2 x 30) and the update (40).
OP_COUNTS: dict[str, dict[str, float]] = {
    "paper plant step": {"flop": 8 * 30 + 2 * 40, "div": 16, "cos": 8, "sin": 8},
    "dhp_step (learning)": {"flop": 3 * 30 + 40 + 276 + 200 + 60, "div": 2, "tanh": 15},
    "tyre plant step": {
        "flop": 2 * (4 * 40 + 2 * 80 + 150 + 120 + 60 + 40),
        "div": 2 * (2 * 6 + 25 + 2),
        "exp": 2 * 2 * 2 * 2,
        "cos": 4,
        "sin": 4,
    },
}


def bound_ns(part: str, costs: dict[str, float]) -> float:
    """The lower bound [ns] of a part: its operation counts times their measured costs."""
    return sum(n * costs[k] for k, n in OP_COUNTS[part].items())


Row = tuple[str, str, float, str]


def _paper_rows(log: np.ndarray, pc: Any, per: Callable[..., float]) -> list[Row]:
    from step_parts import (
        _replay_contacts_only,
        _replay_field,
        _replay_general_stage,
        _replay_stage,
        _replay_trig,
    )

    from antislip.model.params import P_B
    from antislip.model.roads import road

    p = pc.params.packed()
    f = pc.road.arrays
    code = pc.variant_code
    stages = 4 * pc.substeps
    b = p[P_B]
    r2 = road("road2").arrays
    cont = per(lambda: _replay_contacts_only(log, b))
    field_dry = per(lambda: _replay_field(log, f, b, True)) - cont
    field_r2 = per(lambda: _replay_field(log, r2, b, True)) - cont
    field_r2_general = per(lambda: _replay_field(log, r2, b, False)) - cont
    reused = per(lambda: _replay_stage(log, p, code, f, True))
    computed = per(lambda: _replay_stage(log, p, code, f, False))
    general = per(lambda: _replay_general_stage(log, p, code, f))
    return [
        ("paper", "  RK stage, rho-only terms reused", reused, f"{stages}"),
        ("paper", "  RK stage, rho-only terms computed", computed, "on a change"),
        ("paper", "  RK stage, general path (smoothed roads)", general, "0"),
        ("paper", "  cos + sin of the heading", per(lambda: _replay_trig(log)), f"{stages}"),
        ("paper", "  field read, dry road", field_dry, f"{2 * stages}"),
        ("paper", "  field read, road 2 (4 bands)", field_r2, "-"),
        ("paper", "  field read, road 2, general overlay", field_r2_general, "-"),
    ]


def _tyre_rows(log: np.ndarray, pc: Any, per: Callable[..., float]) -> list[Row]:
    from step_parts import _replay_tyre

    p = pc.params.packed()
    f = pc.road.arrays
    sf, rhs_jac, rhs, solve = (per(lambda i=i: _replay_tyre(log, p, f, i)) for i in range(4))
    return [
        ("tyre", "  surfaces under both wheels", sf, "4"),
        ("tyre", "  right-hand side, Jacobian, loads", rhs_jac, "2 (+1 log)"),
        ("tyre", "  right-hand side alone", rhs, "2"),
        ("tyre", "  W = I - g h J factored, 2 solves", solve, "2"),
    ]


def _variant_rows(variant: str, steps: int, repeats: int) -> list[Row]:
    from antislip.control.dhp import N_DIAG
    from antislip.control.dhp_controller import DHPController
    from antislip.loops.log import (
        C_OMEGA,
        C_THETA,
        C_TL,
        C_TR,
        C_V,
        C_VD,
        C_WD,
        C_WL,
        C_WR,
        C_X,
        C_Y,
    )  # fmt: skip

    one, holder, pc = _loop_setup(variant, steps, True)
    one()
    full_log = holder["log"]
    # The replays' inputs: x, y, theta, v, omega, tau_l, tau_r, phi_dot_l, phi_dot_r.
    cols = [C_X, C_Y, C_THETA, C_V, C_OMEGA, C_TL, C_TR, C_WL, C_WR]
    log = np.ascontiguousarray(full_log[:, cols])  # type: ignore[index]

    def per(fn: Callable[[], object]) -> float:
        return _median_time(fn, repeats) / steps * 1e9

    full, bare = loop_pair(variant, steps, repeats)
    plant = plant_ns(variant, steps, repeats)
    from step_parts import _replay_dhp

    ctrl = DHPController(seed=0)
    cfg, st0 = ctrl.settings.packed(), ctrl.state.copy()

    def dhp() -> None:
        _replay_dhp(full_log, st0.copy(), cfg, np.zeros(N_DIAG), C_V, C_OMEGA, C_VD, C_WD)

    ctrl_ns = per(dhp)
    inner = _paper_rows(log, pc, per) if variant == "paper" else _tyre_rows(log, pc, per)
    return [
        (variant, "whole step (learning loop, full log)", full, "1"),
        (variant, "plant step", plant, "1"),
        *inner,
        (variant, "controller: dhp_step (learning)", ctrl_ns, "1"),
        (variant, "logging (full log, weights every 10)", full - bare, "1"),
        (variant, "loop, the rest (commands, faults, checks)", bare - plant - ctrl_ns, "1"),
    ]


def parts(steps: int, repeats: int) -> list[Row]:
    """(variant, part, ns per call, calls per step) for this tree."""
    return _variant_rows("paper", steps, repeats) + _variant_rows("tyre", steps, repeats)


# --- baseline against this tree, in one run ----------------------------------------------


def _baseline_tree(rev: str, where: Path) -> Path | None:
    try:
        arch = subprocess.run(
            ["git", "-C", str(REPO), "archive", rev, "src"], check=True, capture_output=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    subprocess.run(["tar", "-x", "-C", str(where)], input=arch, check=True)
    return where / "src"


def _run_worker(src: Path, cache: Path, steps: int, repeats: int) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache), NUMBA_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, str(Path(__file__)), "--worker", "--steps", str(steps),
         "--repeats", str(repeats)],
        check=True, capture_output=True, text=True, env=env,
    ).stdout  # fmt: skip
    return json.loads(out.strip().splitlines()[-1])


def compare(rev: str, rounds: int, steps: int, repeats: int) -> dict[str, dict[str, float]] | None:
    """Medians of the worker's figures for the baseline and for this tree, alternated."""
    with tempfile.TemporaryDirectory() as tmp:
        base = _baseline_tree(rev, Path(tmp))
        if base is None:
            return None
        res: dict[str, list[dict[str, float]]] = {"baseline": [], "this tree": []}
        trees = {
            "baseline": (base, Path(tmp) / "cache-base"),
            "this tree": (REPO / "src", Path(tmp) / "cache-new"),
        }
        for src, cache in trees.values():  # compile both caches first
            _run_worker(src, cache, 1000, 1)
        for _ in range(rounds):
            for name, (src, cache) in trees.items():
                res[name].append(_run_worker(src, cache, steps, repeats))
        return {
            name: {k: statistics.median(r[k] for r in runs) for k in runs[0]}
            for name, runs in res.items()
        }


# --- report --------------------------------------------------------------------------------


def _load() -> str:
    one, five, _ = os.getloadavg()
    return f"{one:.2f} (1 min), {five:.2f} (5 min)"


def report(args: argparse.Namespace) -> str:
    from bench import machine_report

    lines = ["```text", machine_report(), f"load average before: {_load()}", "```", ""]
    from step_parts import op_costs

    costs = op_costs(args.repeats, _median_time)
    lines += ["### This core's cost of one operation (throughput, ns)", ""]
    lines += ["| " + " | ".join(costs) + " |", "|" + "---|" * len(costs)]
    lines += ["| " + " | ".join(f"{v:.2f}" for v in costs.values()) + " |", ""]
    rows = parts(args.steps, args.repeats)
    lines += ["### The parts of one closed-loop step (Simulation 1, learning on)", ""]
    lines += ["| variant | part | ns per call | calls per step |", "|---|---|---:|---:|"]
    lines += [
        f"| {v} | {name} | {ns:,.0f} | {n} |"
        if ns >= 0.0
        else f"| {v} | {name} | within the noise ({ns:,.0f}) | {n} |"
        for v, name, ns, n in rows
    ]
    lines += ["", "### Lower bound from the operation counts", ""]
    lines += ["| part | operations per step | bound [ns] | measured [ns] | measured / bound |"]
    lines += ["|---|---|---:|---:|---:|"]
    by = {(v, n): ns for v, n, ns, _ in rows}
    measured = {
        "paper plant step": by["paper", "plant step"],
        "dhp_step (learning)": by["paper", "controller: dhp_step (learning)"],
        "tyre plant step": by["tyre", "plant step"],
    }
    for part, ops in OP_COUNTS.items():
        bnd = bound_ns(part, costs)
        desc = ", ".join(f"{int(n)} {k}" for k, n in ops.items())
        got = measured[part]
        lines.append(f"| {part} | {desc} | {bnd:,.0f} | {got:,.0f} | {got / bnd:.1f}x |")
    if args.baseline:
        cmp = compare(args.baseline, args.rounds, args.steps, args.repeats)
        lines += ["", f"### Against the kernel of {args.baseline}, alternated in one run", ""]
        if cmp is None:
            lines.append("(no git checkout here: the baseline comparison is left out)")
        else:
            b, n = cmp["baseline"], cmp["this tree"]
            lines += [
                "| figure | baseline | this tree | ratio | target |",
                "|---|---:|---:|---:|---|",
            ]
            for var in ("paper", "tyre"):
                k = f"{var}_loop"
                verdict = "met" if n[k] >= TARGETS[var] else "MISSED"
                lines.append(
                    f"| {var} DHP learning loop [steps/s] | {b[k]:,.0f} | {n[k]:,.0f} | "
                    f"{n[k] / b[k]:.2f}x | >= {TARGETS[var]:,}: {verdict} |"
                )
                k = f"{var}_plant_ns"
                lines.append(
                    f"| {var} plant step [ns] | {b[k]:,.0f} | {n[k]:,.0f} | {b[k] / n[k]:.2f}x "
                    "faster | |"
                )
    lines += ["", "```text", f"load average after: {_load()}", "```"]
    return "\n".join(lines)


DOC_HEAD = """# Performance: the cost of one closed-loop step

What one sampling instant of a closed loop costs, part by part, on the machine that ran
`make bench`, beside a lower bound from the operations it cannot do without. The page is
written by `bench/step_profile.py --doc docs/performance.md` (which `make bench` runs);
the script's docstring says how each figure is measured. The machine is shared, so read
the ratios, and the load average printed with them, more than the absolute figures. The
Gymnasium step against Gymnasium's `Pendulum-v1` is measured by `bench/gym_step.py`
([Gymnasium environments](gymnasium.md)).

## How the plant step got cheaper, with the same numbers

The paper variants' step on a road with hard zone edges (every built-in road) takes the
route of `antislip.model.integrate._hard_stage`: the field's gradient is zero there, so the
rate terms d/dt(1/rho) of eq. (15) vanish and C_bar is eq. (21); M_bar (14), B_bar (16) and
det M_bar depend on rho alone and are computed only when a wheel reads a new rho, which
leaves two divisions per RK stage instead of about fourteen. The field is read as the value
of the last zone that holds the point (`antislip.model.roads.hard_field_value`; the
rectangles are scanned from the last one back), which is what the weighted overlay gives
when the weights are 0 or 1. The stage, the field read and the rho-only terms are inlined
at numba's level, so the field array is not passed, and reference-counted, per call. The
`tyre` variant's second ROS2 stage computes no Jacobian, and the surface reads are inlined.
Every result is bit for bit what the kernel before gave: the golden files
(`tests/golden/`) are unchanged, and `tests/test_plant_fast_path.py` checks the fast stage
against the general one.

What is left: the paper step spends about half its time on the 16 cos/sin calls of its 8
RK stages, and the learning loop about as much again on `dhp_step` (not changed here). The
`tyre` step is further from its bound: its divisions (the Jacobian's and the load
transfer's), the sub-steps its error control halves, and the log's normal loads, which are
evaluated once more at the state the step starts from (they could come from the step's
first stage).

## Figures
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000, help="steps of each timed run")
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per figure (best)")
    ap.add_argument("--rounds", type=int, default=5, help="worker runs per tree (median)")
    ap.add_argument("--baseline", default=BASELINE, help="git revision to compare ('' : none)")
    ap.add_argument("--doc", type=Path, help="also write the page (docs/performance.md)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(args.steps, args.repeats)))
        return 0
    sys.path.insert(0, str(HERE))
    text = report(args)
    cmd = "nice -n 10 env NUMBA_NUM_THREADS=1 .venv/bin/python bench/step_profile.py"
    text += f"\n\nCommand: `{cmd} {' '.join(argv if argv is not None else sys.argv[1:])}`\n"
    print(text)
    if args.doc:
        tmp = args.doc.with_suffix(".tmp")
        tmp.write_text(DOC_HEAD + "\n" + text)
        tmp.replace(args.doc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
