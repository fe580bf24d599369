"""The flags of ``antislip sweep`` and the ``--dask`` flag of the study commands.

Kept apart from [`antislip.app.sweep_command`][] (which loads the batch engine) so that building
the parser, for ``--help`` or a typo, imports nothing but `argparse`.
"""

from __future__ import annotations

import argparse
from typing import Any

#: Runs per batch-engine call of a sweep unless ``--chunk`` says otherwise.
SWEEP_CHUNK = 64
SWEEP_OUTPUT = "out/sweep"


def add_dask_arg(p: argparse.ArgumentParser, threads: str) -> None:
    """``--threads N`` (its help text ``threads``), ``--dask ADDRESS|local:N`` and
    ``--dask-timeout SECONDS``."""
    p.add_argument("--threads", type=int, help=threads)
    p.add_argument(
        "--dask", metavar="ADDRESS|local:N",
        help="run the chunks on the dask.distributed scheduler at ADDRESS (tcp://HOST:PORT), "
        "or on a local cluster of N worker processes (needs antislip[dask])",
    )  # fmt: skip
    p.add_argument(
        "--dask-timeout", type=float, metavar="SECONDS",
        help="seconds to wait for the --dask scheduler and its first worker (default 60)",
    )  # fmt: skip


def add_sweep_parser(sub: Any) -> None:
    """The ``sweep`` command's parser, on the subparsers ``sub``."""
    from antislip.app.commands import COMMANDS

    sw = sub.add_parser("sweep", help=COMMANDS["sweep"])
    sw.add_argument(
        "--grid", action="append", metavar="KEY.PATH=V1,V2|A:B",
        help="a scenario key and its values, e.g. controller.dhp.alpha=0.005,0.01 or "
        "seed=0:100 (repeatable; the points are every combination, the last key fastest)",
    )  # fmt: skip
    sw.add_argument("--scenario", metavar="FILE", help="base scenario (kind learn or track)")
    sw.add_argument("--kind", help="without --scenario: learn (default) or track")
    sw.add_argument(
        "--set", action="append", metavar="KEY.PATH=VALUE",
        help="override one key of every point, e.g. --set learn.steps=5000 (repeatable)",
    )  # fmt: skip
    sw.add_argument("--chunk", type=int, help=f"runs per batch-engine call (default {SWEEP_CHUNK})")
    add_dask_arg(sw, threads="numba threads (default: all cores; per worker with --dask)")
    sw.add_argument("--no-figures", action="store_true", help="tables only")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.add_argument("--out", help=f"output folder (default {SWEEP_OUTPUT}); rerun the same "
                    "command into it to go on after a kill")  # fmt: skip


__all__ = ["SWEEP_CHUNK", "SWEEP_OUTPUT", "add_dask_arg", "add_sweep_parser"]
