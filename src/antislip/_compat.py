"""What the flat modules of the first layout share: the message for a retired name."""

from __future__ import annotations

from collections.abc import Callable


def retired_attribute(module: str, retired: frozenset[str]) -> Callable[[str], object]:
    """A module ``__getattr__`` that explains the names the layout redesign retired."""

    def __getattr__(name: str) -> object:
        if name in retired:
            raise AttributeError(
                f"{module}.{name} was retired in the layout redesign: logs are read by "
                "series name (RunResult.series), and every closed loop runs in "
                "antislip.loops.kernel.run_loop"
            )
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    return __getattr__
