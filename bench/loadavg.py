"""The machine's 1-minute load average while a timed block runs (for the benchmarks' notes).

A figure measured while other programs keep the cores busy says little; the scripts print the
load before their work and, sampled once a second by `load_during`, while it runs.
"""

from __future__ import annotations

import os
import statistics
import threading
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def load_during(label: str, indent: str = "   ") -> Iterator[None]:
    """Sample the 1-minute load average once a second while the block runs; print it after."""
    samples: list[float] = []
    stop = threading.Event()

    def sample() -> None:
        while not stop.wait(1.0):
            samples.append(os.getloadavg()[0])

    thread = threading.Thread(target=sample, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
        if samples:
            print(
                f"{indent}load average during {label}: mean {statistics.mean(samples):.2f}, "
                f"highest {max(samples):.2f} ({len(samples)} samples)"
            )
