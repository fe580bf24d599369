"""The first run after an install: numba compiles the kernels once, and says so.

numba keeps what it compiles in its disk cache (``__pycache__`` beside the sources, or
``NUMBA_CACHE_DIR``); the first command after an install, a ``make clean-cache`` or an edit of
a kernel finds it empty and spends about 20 s compiling before anything shows. The command
line prints one line on stderr then, so a user knows it is not hanging (``make bench`` times
that cold first run: ``bench/first_run.py``).
"""

from __future__ import annotations

import sys
from typing import IO

#: The line shown before the kernels compile.
COMPILING = "antislip: compiling the kernels once (about 20 s; numba caches them on disk)..."


def kernels_compiled() -> bool:
    """Whether numba's disk cache holds the closed loop's kernel for its present source.

    An unreadable or unknown cache layout counts as compiled: the line is a courtesy, and a
    numba that keeps its cache otherwise must not make every run say it compiles.
    """
    from antislip.loops.kernel import run_loop

    try:
        return bool(run_loop._cache._cache_file._load_index())  # type: ignore[attr-defined]
    except Exception:  # any change in numba's private layout
        return True


def announce_compiling(stream: IO[str] | None = None, *, quiet: bool = False) -> bool:
    """Print `COMPILING` on ``stream`` (stderr) if the kernels are not in the cache yet.

    Shown, as the progress bars are, only where ``stream`` is a terminal and not ``quiet``:
    a command whose stderr is read by a program keeps it for its one line of an error.

    Returns
    -------
    bool
        Whether the line was printed.
    """
    out = sys.stderr if stream is None else stream
    if quiet or not out.isatty() or kernels_compiled():
        return False
    print(COMPILING, file=out, flush=True)
    return True


__all__ = ["COMPILING", "announce_compiling", "kernels_compiled"]
