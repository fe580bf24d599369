"""The exported C step: time per call, and its code and data size.

Run with ``make bench`` (or ``.venv/bin/python bench/export_c.py [--steps N]``). Exports a
paper-preset and two deploy-preset controllers (``antislip.control.export_c``), compiles
each with a small C harness (``cc`` with the export's flags), and times ``N`` calls of the
step in a C loop on Simulation 1's commands with a measured velocity that follows them,
learning on line and with learning off. It prints the median of 5 repeats in nanoseconds
of the process's CPU time per call (``CLOCK_PROCESS_CPUTIME_ID``: on a shared machine, wall
time would count the other processes), and the harness's own cost per iteration (the
commands' sin and cos), which the step times include. Sizes are those of the compiled
object (``.text``, ``.rodata``) and of one controller's state in RAM. Needs a C compiler
``cc``; the issue's target is under 1 microsecond per call on the development machine.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from antislip.control.dhp_controller import DHPController, DHPSettings
from antislip.control.export_c import C_FLAGS, c_sources, compiled_sizes
from antislip.control.weights_file import parse_weights, read_bounded

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "antislip_ctrl.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv)
{
    static antislip_ctrl_t c;
    long n = atol(argv[1]), k;
    int learn = atoi(argv[2]);
    double tau[2] = {0.0, 0.0}, v = 0.0, w = 0.0, sink = 0.0, t0, t1;
    (void)argc;
    antislip_ctrl_init(&c);
    t0 = now();
    for (k = 0; k < n; k++) {
        double t = 0.01 * k, vd = 2.0 * sin(3.141592653589793 * t / 600.0);
        double wd = 1.5 * cos(3.141592653589793 * t / 1200.0);
        if (learn >= 0) /* learn = -1: the harness alone */
            antislip_ctrl_step(&c, v, w, vd, wd, v / 0.1, v / 0.1, learn, tau);
        else
            tau[0] = vd - wd;
        v += 0.05 * (vd - v); /* a measured velocity that follows the command */
        w += 0.05 * (wd - w);
        sink += tau[0] + tau[1];
    }
    t1 = now();
    printf("%.3f %g\n", 1e9 * (t1 - t0) / n, sink);
    return 0;
}
"""

CASES = {
    "paper": DHPSettings(),
    "paper, RLS model": DHPSettings(model="rls"),
    "deploy": DHPSettings.from_preset("deploy", "tyre"),
    "deploy over traction control": DHPSettings.from_preset("deploy", "tyre", base="traction"),
}
REPEATS = 5


def _loop_timing_ns(binary: Path, n: int, learn: int) -> float:
    runs = []
    for _ in range(REPEATS):
        out = subprocess.run([str(binary), str(n), str(learn)], capture_output=True, text=True)
        runs.append(float(out.stdout.split()[0]))
    return sorted(runs)[REPEATS // 2]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000, help="calls per timed loop")
    args = ap.parse_args(argv)
    cc = shutil.which("cc")
    if cc is None:
        print("bench/export_c.py: no C compiler `cc` on PATH; nothing measured", file=sys.stderr)
        return 0
    print(f"exported C step (cc {' '.join(C_FLAGS)}), median of {REPEATS} x {args.steps} calls")
    print(f"{'controller':30s} {'learning':>12s} {'frozen':>10s} {'code':>7s} {'const':>7s} "
          f"{'RAM':>6s} {'stack':>6s}")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        for label, settings in CASES.items():
            folder = Path(tmp, label.replace(" ", "_"))
            folder.mkdir()
            path = DHPController(settings, seed=1).save(folder / "w.npz")
            content = parse_weights(read_bounded(path), path)
            files = c_sources(content)
            for name, text in files.items():
                (folder / name).write_text(text)
            (folder / "bench.c").write_text(HARNESS)
            binary = folder / "bench"
            cmd = [cc, *C_FLAGS, "-I", str(folder), "-o", str(binary), str(folder / "bench.c")]
            subprocess.run([*cmd, str(folder / "antislip_ctrl.c"), "-lm"], check=True)
            harness = _loop_timing_ns(binary, args.steps, -1)
            on = _loop_timing_ns(binary, args.steps, 1)
            off = _loop_timing_ns(binary, args.steps, 0)
            sizes = compiled_sizes(files) or {}
            print(
                f"{label:30s} {on:9.1f} ns {off:7.1f} ns {sizes.get('text', 0):6d}B "
                f"{sizes.get('rodata', 0):6d}B {8 * content.state.shape[0]:5d}B "
                f"{sizes.get('stack', 0):5d}B"
            )
    print(f"harness alone (commands, sin and cos): {harness:.1f} ns per iteration, included above")
    print("code: .text; const: .rodata (settings and initial state); RAM: one controller's state")
    return 0


if __name__ == "__main__":
    sys.exit(main())
