"""Validation helpers: each raises ``ValueError`` naming the value and what is allowed."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from antislip.errors import AntislipInputError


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


def anti_slip_factor(name: str, value: float) -> float:
    """Return ``value`` as a float, or raise unless it lies in (0, 1] (Section 2.2)."""
    x = finite(name, value)
    if not 0.0 < x <= 1.0:
        raise AntislipInputError(
            f"{name} = {x} is outside (0, 1]; an anti-slip factor must lie in (0, 1]"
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
