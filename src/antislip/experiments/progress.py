"""A one-line progress bar for long work on a terminal (silent when output is not a tty)."""

from __future__ import annotations

import sys
import time
from typing import IO


class ProgressBar:
    """A one-line progress bar on stderr, updated in place; silent unless a terminal."""

    def __init__(
        self, label: str, *, stream: IO[str] | None = None, enabled: bool | None = None,
        unit: str = "runs",
    ) -> None:  # fmt: skip
        self.stream = stream or sys.stderr
        self.label = label
        self.unit = unit
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.t0 = time.perf_counter()
        self._shown = False

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        frac = done / total if total else 1.0
        width = 30
        bar = "#" * int(round(frac * width))
        dt = time.perf_counter() - self.t0
        eta = dt / frac - dt if frac > 0 else 0.0
        self.stream.write(
            f"\r{self.label} [{bar:<{width}}] {100 * frac:5.1f}% {done}/{total} {self.unit}"
            f" {dt:6.1f} s, ~{eta:.0f} s left "
        )
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        """End the line (if anything was shown)."""
        if self.enabled and self._shown:
            self.stream.write("\n")
            self.stream.flush()


__all__ = ["ProgressBar"]
