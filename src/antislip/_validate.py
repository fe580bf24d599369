"""Validation helpers: each raises ``ValueError`` naming the value and what is allowed."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import field
from typing import Any

import numpy as np

from antislip.errors import AntislipInputError


def declared(default: Any, **meta: Any) -> Any:
    """A dataclass field with default ``default`` declared as a scenario key, for a record
    below the configuration layer (``meta``: the parameters of
    [`antislip.config.keys.Key`][], read by [`antislip.config.keys.keys_of`][])."""
    return field(default=default, metadata={"key": dict(meta)})


def finite(name: str, value: float) -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise AntislipInputError(f"{name} = {value!r} is not a number") from None
    if not math.isfinite(x):
        raise AntislipInputError(f"{name} = {x} is not finite; a finite number is required")
    return x


def positive(name: str, value: float) -> float:
    """Return ``value`` as a float, or raise unless it is finite and > 0."""
    x = finite(name, value)
    if x <= 0.0:
        raise AntislipInputError(f"{name} = {x} must be > 0")
    return x


def non_negative(name: str, value: float) -> float:
    """Return ``value`` as a float, or raise unless it is finite and >= 0."""
    x = finite(name, value)
    if x < 0.0:
        raise AntislipInputError(f"{name} = {x} must be >= 0")
    return x


#: Smallest anti-slip factor accepted. rho = v / (r phi') (eq. 9) is the wheel's ground speed
#: over its rim speed; at 0.01 the wheel spins 100 times faster than it moves the robot (a
#: slip ratio of 99 %, a wheel spinning in place on ice), the edge of what a tyre that still
#: drives the robot does. Below it the 1/rho and 1/rho^2 terms of eqs. (14)-(16) grow past
#: 10^4 times their dry-road values and, near 1e-300, overflow to inf and divide by zero in
#: the kernels; nothing physical is lost by refusing them.
RHO_MIN = 0.01


def anti_slip_factor(name: str, value: float) -> float:
    """Return ``value`` as a float, or raise unless it lies in [RHO_MIN, 1] (Section 2.2).

    The paper has rho in (0, 1]; the lower bound ``RHO_MIN`` = 0.01 is this package's
    physical limit (see ``RHO_MIN``).
    """
    x = finite(name, value)
    if not RHO_MIN <= x <= 1.0:
        raise AntislipInputError(
            f"{name} = {x} is outside [{RHO_MIN:g}, 1]; an anti-slip factor must lie in "
            f"[{RHO_MIN:g}, 1] (1: no slip; {RHO_MIN:g}: the wheel turns 100 times faster than "
            "it moves)"
        )
    return x


def positive_int(name: str, value: int) -> int:
    """Return ``value`` as an int, or raise unless it is an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise AntislipInputError(f"{name} = {value!r} must be an integer >= 1")
    if value < 1:
        raise AntislipInputError(f"{name} = {value} must be an integer >= 1")
    return int(value)


def finite_array(name: str, value: object, shape_tail: tuple[int, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a C-contiguous float64 array, or raise if non-finite or misshapen."""
    try:
        arr = np.ascontiguousarray(np.asarray(value, dtype=np.float64))
    except (TypeError, ValueError):
        raise AntislipInputError(f"{name} is not an array of numbers") from None
    if shape_tail is not None and arr.shape[arr.ndim - len(shape_tail) :] != shape_tail:
        raise AntislipInputError(
            f"{name} has shape {arr.shape}; expected (..., {', '.join(map(str, shape_tail))})"
        )
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise AntislipInputError(f"{name}{bad.tolist()} = {arr[tuple(bad)]} is not finite")
    return arr


def only_known_keys(what: str, keys: Iterable[str], known: Iterable[str]) -> None:
    """Raise naming the first key of ``keys`` not in ``known`` (a typo is an error)."""
    allowed = sorted(known)
    unknown = sorted(set(keys) - set(allowed))
    if unknown:
        raise AntislipInputError(f"unknown {what} {unknown[0]!r}; allowed: {', '.join(allowed)}")


def ordered_pair(
    name: str, lo_hi: Sequence[float], lo: float, hi: float, open_lo: bool
) -> tuple[float, float]:
    """Return ``(a, b)`` with ``lo < a`` (or ``<=``) ``<= b <= hi``, or raise naming it."""
    if len(lo_hi) != 2:
        raise AntislipInputError(f"{name} needs two numbers LO,HI; got {len(lo_hi)}")
    a, b = (finite(name, float(x)) for x in lo_hi)
    low_ok = a > lo if open_lo else a >= lo
    if not (low_ok and a <= b <= hi):
        bracket = "(" if open_lo else "["
        raise AntislipInputError(
            f"{name} = {a:g},{b:g} must satisfy LO <= HI within {bracket}{lo:g}, {hi:g}]"
        )
    return a, b


#: Sampling interval T [s] of a controller: from 10 us (a fast motor drive's current loop;
#: shorter gives a discrete model of the plant that no float64 resolves) to 1 s (a
#: velocity loop sampled slower than the robot accelerates does not control it).
T_RANGE = (1e-5, 1.0)

#: Most RK4 sub-steps per sampling interval (the plant is stiff enough for 1-4 at T = 0.01 s).
MAX_SUBSTEPS = 1000

#: Seeds are integers in [0, SEED_LIMIT): what ``np.random.SeedSequence`` takes, and what a
#: TOML file (64-bit signed integers) and every reader of a result file can hold.
SEED_LIMIT = 2**63


def in_range(
    name: str, value: float, lo: float, hi: float, *, lo_open: bool = False, unit: str = ""
) -> float:
    """Return ``value`` as a float, or raise unless ``lo < value <= hi`` (``lo <=`` unless
    ``lo_open``); nan is refused, infinity only where ``hi`` is infinite.

    The message names the field, the value and the allowed interval (with its unit).
    """
    x = _number(name, value)
    if not ((x > lo if lo_open else x >= lo) and x <= hi):  # false for nan
        allowed = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]{f' {unit}' if unit else ''}"
        if not math.isfinite(x):
            raise AntislipInputError(f"{name} = {x} is not finite; allowed: {allowed}")
        if x <= 0.0 < lo or (x <= 0.0 and lo == 0.0 and lo_open):
            raise AntislipInputError(f"{name} = {x} must be > 0 (allowed: {allowed})")
        if x < 0.0 and lo == 0.0:
            raise AntislipInputError(f"{name} = {x} must be >= 0 (allowed: {allowed})")
        raise AntislipInputError(f"{name} = {x} is outside {allowed}")
    return x


def _number(name: str, value: object) -> float:
    if isinstance(value, bool | str | bytes):
        raise AntislipInputError(f"{name} = {value!r} is not a number")
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise AntislipInputError(f"{name} = {value!r} is not a number") from None


def integer(name: str, value: object, lo: int, hi: int) -> int:
    """Return ``value`` as an int, or raise unless it is an integer in ``[lo, hi]``.

    Floats (even integral ones), booleans and strings are refused: a count or a seed is
    written as an integer.
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise AntislipInputError(f"{name} = {value!r} must be an integer in [{lo}, {hi}]")
    if not lo <= int(value) <= hi:
        raise AntislipInputError(f"{name} = {int(value)} is outside [{lo}, {hi}]")
    return int(value)


def thread_count(name: str, value: object) -> int:
    """Return ``value`` as a numba thread count: an integer from 1 to the cores numba has."""
    import numba

    most = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    n = integer(name, value, 1, 1 << 20)
    if n > most:
        raise AntislipInputError(f"{name} = {n}: at most {most} on this machine")
    return n


def seed(name: str, value: object) -> int:
    """Return ``value`` as an int seed, or raise unless ``0 <= value < 2**63`` (SEED_LIMIT)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise AntislipInputError(f"{name} = {value!r} must be an integer seed in [0, 2**63 - 1]")
    if not 0 <= int(value) < SEED_LIMIT:
        raise AntislipInputError(f"{name} = {int(value)} is outside the seeds [0, 2**63 - 1]")
    return int(value)


# --- what a run costs: checked before it starts ---------------------------------------------

#: A run may plan to use at most this fraction of the machine's physical memory ...
MEMORY_FRACTION = 0.5
#: ... and never more than this, whatever the machine [bytes] (also the figure used where
#: the machine's memory cannot be read).
MEMORY_CAP = 64 * 2**30
#: Runs estimated to take longer than this on every core of the machine are refused [s].
TIME_CAP = 24 * 3600.0
#: Lower bound of the compute time of one sampling step on one core [s]: the fastest step
#: measured (a Simulation-1 step of the batch kernel, about 0.9 us on a 2020s x86 core), so
#: a time estimate is never above the real time and only runs that cannot finish are refused.
STEP_SECONDS = 1e-6


#: Most sampling steps of one run: beyond it a step count no longer fits the kernels' int64
#: arithmetic with room to spare, and no log of it fits a machine (130 bytes a step).
MAX_RUN_STEPS = 10**9


def machine_memory() -> int | None:
    """Physical memory of this machine [bytes] (``os.sysconf``), or None where unknown."""
    import os

    try:
        pages = os.sysconf("SC_PHYS_PAGES")
        size = os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None
    if pages <= 0 or size <= 0:
        return None
    return int(pages) * int(size)


def memory_limit() -> int:
    """The most memory a run may plan to use [bytes]: ``MEMORY_FRACTION`` of the machine's
    physical memory, at most ``MEMORY_CAP`` (``MEMORY_CAP`` where it cannot be read)."""
    total = machine_memory()
    if total is None:
        return MEMORY_CAP
    return min(int(MEMORY_FRACTION * total), MEMORY_CAP)


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB" if n >= 2**27 else f"{n / 2**20:.3g} MiB"


def check_budget(
    what: str, n_bytes: float, steps: float, shrink: str, *, cores: int | None = 1
) -> None:
    """Refuse, in one line with the figures, a run that will not fit before it starts.

    Parameters
    ----------
    what : str
        The run, for the message (``"learn: 10000000 steps"``).
    n_bytes : float
        Estimated memory the run holds at its peak [bytes].
    steps : float
        Sampling steps the run computes in all (every run of a batch together).
    shrink : str
        How to make the run smaller (``"fewer --steps"``).
    cores : int or None
        Cores the steps are spread over; None: every core of the machine.

    Raises
    ------
    AntislipInputError
        If ``n_bytes`` exceeds [`memory_limit`][], or ``steps * STEP_SECONDS / cores``
        exceeds ``TIME_CAP``.
    """
    limit = memory_limit()
    if not n_bytes <= limit:
        raise AntislipInputError(
            f"{what} would need about {_gib(n_bytes)} of memory; at most {_gib(limit)} "
            f"({MEMORY_FRACTION:g} of this machine's memory, capped at {_gib(MEMORY_CAP)}) "
            f"is allowed: {shrink}"
        )
    import os

    n_cores = max(1, (os.cpu_count() or 1) if cores is None else cores)
    seconds = steps * STEP_SECONDS / n_cores
    if not seconds <= TIME_CAP:
        raise AntislipInputError(
            f"{what} is {steps:.3g} steps, at least {seconds / 3600:.3g} h at "
            f"{STEP_SECONDS * 1e6:g} us a step on {n_cores} core(s); at most "
            f"{TIME_CAP / 3600:g} h is allowed: {shrink}"
        )
