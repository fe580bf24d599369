"""What a user hands in besides the tables: the scenario file, ``--set`` overrides, command CSVs.

[`read_scenario_file`][] reads the raw TOML tables; [`parse_assignment`][] reads one
``--set KEY.PATH=VALUE`` ([`parse_assignments`][] the repeated flag, each key once);
[`apply_overrides`][] lays overrides over the raw tables before they are validated
([`antislip.config.loading.load_scenario`][]); [`read_command_csv`][] reads velocity
commands. Every problem is one `AntislipInputError` line.
"""

from __future__ import annotations

import os
import re
import sys
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from antislip.config.checks import absolute, show, to_path_text
from antislip.config.records import SIMULATION1_COMMANDS
from antislip.errors import AntislipInputError
from antislip.io import MAX_SCENARIO_BYTES, read_numeric_csv, read_regular_file

_KEY_PART = re.compile(r"^[A-Za-z0-9_-]+$")


def parse_assignment(text: str) -> tuple[str, Any]:
    """``"key.path=value"`` (the ``--set`` syntax) as (key path, value).

    The value is read as a TOML value (``0.02``, ``true``, ``[1, 2]``, ``"road2"``); anything
    that is not one is taken as a plain string, so ``road.name=road2`` works unquoted.
    """
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key or not all(_KEY_PART.match(p) for p in key.split(".")):
        raise AntislipInputError(f"--set {text!r}: expected KEY.PATH=VALUE, e.g. plant.T=0.02")
    value = value.strip()
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value
    except ValueError:  # an integer of more digits than Python converts (4300)
        raise AntislipInputError(
            f"--set {key}: the value is an integer of {len(value)} characters; "
            f"at most {_MAX_INT_DIGITS} digits"
        ) from None
    return key, parsed


def parse_assignments(texts: Sequence[str] | None) -> dict[str, Any]:
    """Repeated ``--set KEY.PATH=VALUE`` flags as overrides; a key given twice is refused in
    one line (the later one would silently win)."""
    out: dict[str, Any] = {}
    for text in texts or []:
        key, value = parse_assignment(text)
        if key in out:
            raise AntislipInputError(f"--set {key}: given twice; give each key once")
        out[key] = value
    return out


#: Keys of which a file may give only one; an override of one drops the file's others.
_EXCLUSIVE = (
    ("simulate", ("torque", "torque_steps", "torque_csv")),
    ("learn", ("steps", "duration")),
    ("controller", ("weights", "pretrain_steps")),
)
_PATH_KEYS = ("controller.weights", "learn.commands", "simulate.torque_csv", "montecarlo.weights")


def apply_overrides(raw: dict[str, Any], overrides: Mapping[str, Any]) -> None:
    """Lay ``overrides`` (dotted key path -> value) over the raw tables ``raw``, in place.

    Relative paths of file keys (``controller.weights``, ...) are taken from the working
    folder. Giving one of a group of exclusive keys (``simulate.torque`` and
    ``simulate.torque_steps``, ...) drops the file's others.
    """
    for key, value in overrides.items():
        parts = key.split(".")
        if not all(_KEY_PART.match(p) for p in parts):
            raise AntislipInputError(
                f"override {key!r}: not a KEY.PATH of letters, digits, _ and -"
            )
        if key in _PATH_KEYS and isinstance(value, str) and value != SIMULATION1_COMMANDS:
            value = to_path_text(key, value)
            value = absolute(Path(value).expanduser())  # relative to where you are
        for table, group in _EXCLUSIVE:
            if len(parts) == 2 and parts[0] == table and parts[1] in group:
                sec = raw.get(table)
                if isinstance(sec, dict):
                    for other in group:
                        if other != parts[1] and f"{table}.{other}" not in overrides:
                            sec.pop(other, None)
        node = raw
        for i, p in enumerate(parts[:-1]):
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                where = ".".join(parts[: i + 1])
                raise AntislipInputError(f"override {key!r}: {where} = {show(nxt)} is not a table")
            node = nxt
        node[parts[-1]] = value


def read_scenario_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The raw TOML tables of a scenario file.

    Raises
    ------
    AntislipInputError
        One line (without the file name; `load_scenario` puts
        it in front) if the file cannot be read, is not a regular file
        ([`antislip.io.read_regular_file`][]), is larger than
        `antislip.io.MAX_SCENARIO_BYTES` or is not TOML.
    """
    data = read_regular_file(path, limit=MAX_SCENARIO_BYTES, what="scenario")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise AntislipInputError("not a scenario file: not UTF-8 text") from None
    _check_key_depth(text)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise AntislipInputError(f"invalid TOML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise AntislipInputError("invalid TOML: nested too deeply") from None
    except ValueError:  # tomllib converts integers with int(), which stops at 4300 digits
        raise AntislipInputError(
            f"invalid TOML: an integer of more than {_MAX_INT_DIGITS} digits"
        ) from None


#: The most digits an integer of a scenario may have (Python's int() conversion limit).
_MAX_INT_DIGITS = sys.get_int_max_str_digits() or 4300
#: The most parts a dotted key may have. A scenario's deepest key has four
#: (``road.rectangles[0].x_min`` is three); tomllib's work and memory grow with the square
#: of a dotted key's depth, so a deeper one is refused before it is parsed.
MAX_KEY_DEPTH = 32
#: A run of dot-separated words (bare or quoted key parts, numbers): a dotted key, or a
#: number or string that looks like one (counted too: the bound is far above any real one).
_DOTTED = re.compile(r"""[\w"'-]+(?:[ \t]*\.[ \t]*[\w"'-]+)*""")


def _check_key_depth(text: str) -> None:
    """Refuse a dotted key of more than [`MAX_KEY_DEPTH`][] parts, before tomllib sees it."""
    for m in _DOTTED.finditer(text):
        depth = m.group().count(".") + 1
        if depth > MAX_KEY_DEPTH:
            line = text.count("\n", 0, m.start()) + 1
            raise AntislipInputError(
                f"invalid TOML: a dotted key of {depth} parts at line {line}; "
                f"at most {MAX_KEY_DEPTH}"
            )


COMMAND_HEADER = ("t", "v_d", "omega_d")


def read_command_csv(path: str | os.PathLike[str]) -> list[tuple[float, float, float]]:
    """Velocity commands from a CSV with the header ``t,v_d,omega_d`` (held until the next row).

    Parameters
    ----------
    path : str or path-like
        The CSV file ([`antislip.io.read_numeric_csv`][]).

    Returns
    -------
    list of (t, v_d, omega_d)
        Times [s] strictly increasing from a first one at t <= 0.

    Raises
    ------
    AntislipInputError
        One line naming the file and, where one is at fault, the line.
    """
    rows = read_numeric_csv(path, COMMAND_HEADER, what="command")
    if rows[0][0] > 0.0:
        raise AntislipInputError(
            f"{path}: the first command starts at t = {rows[0][0]:g}; it must be <= 0"
        )
    return [(t, v, w) for t, v, w in rows]


__all__ = [
    "COMMAND_HEADER",
    "MAX_KEY_DEPTH",
    "apply_overrides",
    "parse_assignment",
    "parse_assignments",
    "read_command_csv",
    "read_scenario_file",
]
