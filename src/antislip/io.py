"""Atomic, pickle-free result files: ``.npz`` (``allow_pickle=False``), JSON and figures.

Every writer goes to a temporary file in the target folder and renames it into place, so a
reader never sees a half-written file and an interrupted run never leaves one behind.
:func:`read_numeric_csv` reads the numeric CSV inputs (torque and command breakpoints).
"""

from __future__ import annotations

import csv
import json
import math
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from antislip.errors import AntislipInputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic(path: str | os.PathLike[str], write: Callable[[IO[bytes]], object]) -> Path:
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp makes the file private (0600); give it the mode a plain open() would.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def write_npz(path: str | os.PathLike[str], arrays: Mapping[str, Any]) -> Path:
    """Write arrays to ``path`` as an uncompressed ``.npz``, atomically."""
    clean = {k: np.asarray(v) for k, v in arrays.items()}
    for k, v in clean.items():
        if v.dtype == object:
            raise TypeError(f"array {k!r} has dtype object; results are saved without pickle")
    return _atomic(path, lambda fh: np.savez(fh, **clean))  # type: ignore[arg-type]


def read_npz(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read every array of an ``.npz`` written by :func:`write_npz` (never unpickles).

    Raises ``ValueError`` naming the file when it is missing, truncated or not an npz.
    """
    try:
        # Open the file ourselves: np.load(path) leaks its handle when the zip is unreadable.
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise AntislipInputError(f"{path}: no such file") from None
    except (OSError, ValueError, EOFError) as exc:
        raise AntislipInputError(
            f"{path}: not a readable .npz file ({exc.__class__.__name__}: {exc})"
        ) from None
    except Exception as exc:  # zipfile.BadZipFile and friends from a truncated file
        raise AntislipInputError(
            f"{path}: not a readable .npz file ({exc.__class__.__name__}: {exc})"
        ) from None


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON, atomically; non-finite floats are refused."""
    text = json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n"
    return _atomic(path, lambda fh: fh.write(text.encode()))


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8), atomically."""
    return _atomic(path, lambda fh: fh.write(text.encode()))


def save_figure(fig: Any, path: str | os.PathLike[str], dpi: int = 120) -> Path:
    """Save a matplotlib figure as PNG, atomically."""
    return _atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=dpi))


def check_writable_dir(path: str | os.PathLike[str]) -> Path:
    """Create ``path`` if needed and make sure files can be written there.

    Raises ``ValueError`` with the reason when the folder cannot be made or written.
    """
    target = Path(path)
    try:
        target.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".write-test.", dir=target)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise AntislipInputError(
            f"output folder {str(target)!r} cannot be written: {exc.strerror or exc}"
        ) from None
    return target


def _short(value: object, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def read_numeric_csv(
    path: str | os.PathLike[str], header: tuple[str, ...], *, what: str = "data"
) -> list[tuple[float, ...]]:
    """Read a CSV of finite numbers under a fixed header; the first column strictly increasing.

    Parameters
    ----------
    path : str or path-like
        The file: UTF-8 text (a byte-order mark is allowed), comma-separated.
    header : tuple of str
        The exact column names of the first line, e.g. ``("t", "tau_l", "tau_r")``.
    what : str
        What the rows are, for the messages (``"torque"`` gives "no torque rows").

    Returns
    -------
    list of tuple of float
        One tuple of ``len(header)`` finite numbers per row; blank lines are skipped.

    Raises
    ------
    AntislipInputError
        With one line naming the file (and the line, where one is at fault) when the file
        cannot be read, is not text, has another header, a row of another length, a value
        that is not a finite number, a first column that does not increase, or no rows.
    """
    n = len(header)
    names = ",".join(header)
    rows: list[tuple[float, ...]] = []
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            first = next(reader, None)
            if first is None or [h.strip() for h in first] != list(header):
                raise AntislipInputError(
                    f"{path}: the first line must be the header {names}; got {_short(first)}"
                )
            for row in reader:
                if not row or all(not c.strip() for c in row):
                    continue
                where = f"{path}, line {reader.line_num}"
                if len(row) != n:
                    raise AntislipInputError(
                        f"{where}: expected {n} values {names}; got {len(row)}"
                    )
                try:
                    vals = tuple(float(c) for c in row)
                except ValueError:
                    raise AntislipInputError(
                        f"{where}: {_short(row)} are not all numbers"
                    ) from None
                if not all(math.isfinite(v) for v in vals):
                    raise AntislipInputError(f"{where}: {_short(row)} has a non-finite value")
                if rows and vals[0] <= rows[-1][0]:
                    raise AntislipInputError(
                        f"{where}: {header[0]} = {vals[0]:g} after {header[0]} = {rows[-1][0]:g};"
                        f" {header[0]} must increase strictly"
                    )
                rows.append(vals)
    except OSError as exc:
        raise AntislipInputError(
            f"{path}: cannot read {what} file ({exc.strerror or exc})"
        ) from None
    except UnicodeDecodeError:
        raise AntislipInputError(f"{path}: not a text CSV file") from None
    except csv.Error as exc:
        raise AntislipInputError(f"{path}: not a readable CSV file ({exc})") from None
    if not rows:
        raise AntislipInputError(f"{path}: no {what} rows after the header")
    return rows
