"""Scenario keys declared once, as dataclass field metadata: read, written, flagged, swept.

A field of a scenario record made with [`key`][] carries a [`Key`][]: its type, bounds
or choices, unit, help text, whether it names a file, and its command-line flag. From that
one declaration come the reader's check of the value ([`read_keys`][]), the writer's entry
in the resolved ``scenario.toml`` ([`write_keys`][]), the flag and its help text
([`add_key_flags`][]), ``--set`` (any key the reader knows) and the keys a sweep can vary
([`sweepable_keys`][]). Adding a numeric key to a record is one field.

A record below this layer (the faults of [`antislip.loops.faults`][]) declares its keys the
same way without importing it: [`antislip._validate.declared`][] puts the same parameters,
as a plain mapping, in the field's metadata, and [`keys_of`][] reads either.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

from antislip.config.checks import (
    Table,
    path_in,
    to_float,
    to_floats,
    to_int,
    to_names,
    to_path_text,
    to_str,
)

#: The kinds of value a key holds.
KINDS_OF_VALUE = ("int", "float", "str", "floats", "names", "path")


@dataclass(frozen=True)
class Key:
    """How one scenario key is read, written and shown.

    Parameters
    ----------
    kind : str
        One of `KINDS_OF_VALUE`: an integer, a number, a string, a list of ``n``
        numbers, a list of names from ``choices``, or a file path (relative to the file).
    help : str
        What the key is, for ``--help`` (the unit and the default are added).
    unit : str
        Its unit (``s``, ``N m``), shown in brackets.
    lo, hi : float, optional
        Bounds of a number (``lo`` open unless ``lo_open`` is false); of an integer, both
        closed.
    lo_open : bool
        Whether ``lo`` itself is refused.
    choices : tuple of str, optional
        The allowed strings (a ``str`` key) or names (a ``names`` key).
    n : int
        The length of a ``floats`` key.
    words : tuple of str
        Values of a ``path`` key that name no file (``simulation1``).
    flag : str, optional
        Its command-line flag on the command of its table's kind (``--steps``).
    metavar : str, optional
        The flag's placeholder (``TAU_L,TAU_R``).
    default_text : str, optional
        What ``--help`` says for the default (None: ``default VALUE``; "": nothing).
    conv : callable, optional
        A converter ``conv(key_path, value)`` of its own, instead of the kind's.
    allow_inf : bool
        Whether a ``float`` key takes ``inf`` (``faults.torque_saturation``: none).
    """

    kind: str
    help: str = ""
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = True
    choices: tuple[str, ...] | None = None
    n: int = 0
    words: tuple[str, ...] = ()
    flag: str | None = None
    metavar: str | None = None
    default_text: str | None = None
    conv: Callable[[str, Any], Any] | None = None
    allow_inf: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS_OF_VALUE:
            raise ValueError(f"kind = {self.kind!r} is not one of {KINDS_OF_VALUE}")

    def converter(self, base: Path) -> Callable[[str, Any], Any]:
        """The check of a value of this key; paths are taken relative to ``base``."""
        if self.conv is not None:
            return self.conv
        if self.kind == "int":
            lo = 0 if self.lo is None else int(self.lo)
            hi = None if self.hi is None else int(self.hi)
            return lambda k, v: to_int(k, v, lo, hi)
        if self.kind == "float":
            return lambda k, v: to_float(
                k, v, lo=self.lo, lo_open=self.lo_open, hi=self.hi, allow_inf=self.allow_inf
            )
        if self.kind == "str":
            return lambda k, v: to_str(k, v, self.choices)
        if self.kind == "floats":
            return lambda k, v: to_floats(k, v, self.n)
        if self.kind == "names":
            return lambda k, v: to_names(k, v, self.choices or ())
        return self._path(base)

    def _path(self, base: Path) -> Callable[[str, Any], Any]:
        def conv(k: str, v: object) -> str:
            if isinstance(v, str) and v in self.words:
                return v
            return path_in(base, k, to_path_text(k, v))

        return conv


def key(default: Any, **meta: Any) -> Any:
    """A dataclass field with default ``default`` declared as a scenario key ([`Key`][])."""
    return field(default=default, metadata={"key": Key(**meta)})


def keys_of(cls: type) -> dict[str, Key]:
    """The declared keys of the record ``cls``, by field name, in field order (a key given
    as a mapping, [`antislip._validate.declared`][], is read as a [`Key`][])."""
    out = {}
    for f in fields(cls):
        if "key" in f.metadata:
            k = f.metadata["key"]
            out[f.name] = k if isinstance(k, Key) else Key(**k)
    return out


def converters(cls: type, base: Path) -> dict[str, Callable[[str, Any], Any]]:
    """Each declared key of ``cls`` -> the check of its value (paths relative to ``base``)."""
    return {name: k.converter(base) for name, k in keys_of(cls).items()}


def read_keys(
    table: Table, cls: type, default: Any, base: Path, skip: Sequence[str] = ()
) -> dict[str, Any]:
    """The declared keys of ``cls`` that ``table`` gives, checked, else ``default``'s."""
    return {
        name: table.get(name, k.converter(base), getattr(default, name))
        for name, k in keys_of(cls).items()
        if name not in skip
    }


def write_keys(record: Any, rel: Callable[[str], str]) -> dict[str, Any]:
    """The declared keys of ``record`` as TOML values: lists for tuples, files through
    ``rel``, None left out (TOML has no null)."""
    out: dict[str, Any] = {}
    for name, k in keys_of(type(record)).items():
        value = getattr(record, name)
        if value is None:
            continue
        if k.kind == "path" and value not in k.words:
            value = rel(value)
        out[name] = list(value) if isinstance(value, tuple) else value
    return out


def show_value(value: Any) -> str:
    """A default as a user types it: ``0.01``, ``2,2``, ``paper,traction``."""
    if isinstance(value, tuple | list):
        return ",".join(show_value(v) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def float_list(n: int) -> Callable[[str], tuple[float, ...]]:
    """An argparse type: ``n`` comma-separated numbers as a tuple."""

    def parse(text: str) -> tuple[float, ...]:
        parts = text.split(",")
        try:
            values = tuple(float(t) for t in parts)
        except ValueError:
            values = ()
        if len(values) != n or len(parts) != n:
            names = "a,b" if n == 2 else "a,b,c"
            raise argparse.ArgumentTypeError(f"{text!r} is not {n} comma-separated numbers {names}")
        return values

    return parse


def key_help(k: Key, default: Any) -> str:
    """The help text of a key's flag: what it is, its unit and its default."""
    text = k.help + (f" [{k.unit}]" if k.unit else "")
    shown = f"default {show_value(default)}" if k.default_text is None else k.default_text
    return f"{text} ({shown})" if shown else text


def key_flags(cls: type, only: Mapping[str, str | None] | None = None) -> dict[str, str]:
    """The flags of the declared keys of ``cls``: field name -> flag (``--steps``).

    ``only`` (field name -> flag, None: its declared one) keeps the flags of those fields
    alone, under the names it gives (``disturbance_seed`` is ``--seed`` on ``simulate``).
    """
    declared = {n: k.flag for n, k in keys_of(cls).items()}
    if only is None:
        return {n: f for n, f in declared.items() if f is not None}
    out = {n: f if f is not None else declared[n] for n, f in only.items()}
    return {n: f for n, f in out.items() if f is not None}


def flag_dest(flag: str) -> str:
    """The argparse dest of ``flag`` (``--sim1-steps``: ``sim1_steps``)."""
    return flag.lstrip("-").replace("-", "_")


def add_key_flags(
    parser: argparse.ArgumentParser,
    table: str,
    cls: type,
    only: Mapping[str, str | None] | None = None,
) -> dict[str, str]:
    """Add the flags of the declared keys of ``cls`` (table ``table``) to ``parser``
    (``only``: as [`key_flags`][]).

    Returns
    -------
    dict
        Each flag's argparse dest -> the scenario key path it sets.
    """
    default = cls()
    dests: dict[str, str] = {}
    chosen = key_flags(cls, only)
    for name, k in keys_of(cls).items():
        if name not in chosen:
            continue
        kwargs: dict[str, Any] = {"help": key_help(k, getattr(default, name))}
        if k.kind in ("int", "float"):
            kwargs["type"] = int if k.kind == "int" else float
        elif k.kind == "floats":
            kwargs["type"] = float_list(k.n)
        if k.metavar is not None:
            kwargs["metavar"] = k.metavar
        action = parser.add_argument(chosen[name], **kwargs)
        dests[action.dest] = f"{table}.{name}"
    return dests


def _leaves(prefix: str, cls: type) -> list[str]:
    out = []
    for f in fields(cls):
        sub = f.default if is_dataclass(f.default) else None
        if sub is not None and not isinstance(sub, type):
            out += _leaves(f"{prefix}{f.name}.", type(sub))
        else:
            out.append(f"{prefix}{f.name}")
    return out


def sweepable_keys(tables: Mapping[str, type]) -> tuple[str, ...]:
    """Every key path a sweep grid (or ``--set``) may give for the records ``tables``
    (table name -> record): each field of each record, nested records by their own."""
    return tuple(p for name, cls in tables.items() for p in _leaves(f"{name}.", cls))


__all__ = [
    "KINDS_OF_VALUE",
    "Key",
    "add_key_flags",
    "converters",
    "flag_dest",
    "float_list",
    "key",
    "key_flags",
    "key_help",
    "keys_of",
    "read_keys",
    "show_value",
    "sweepable_keys",
    "write_keys",
]
