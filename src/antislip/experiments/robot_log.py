"""A robot's log: the typed record [`RobotLog`][] and its CSV reader (docs/robot-logs.md).

A log is what a robot records while it drives: time, the torques applied at the two
driving wheels (or the motor currents and a torque constant), the encoders' wheel speeds
and the body's velocity and yaw rate, optionally its pose and a forward acceleration.
[`read_log_csv`][] reads the CSV form; any other source (a ROS bag reader, a user's own
script) builds the same [`RobotLog`][], so identification and replay take one record.

Missing readings (empty cells, sensor dropouts) are NaN in the record; a torque cell left
empty holds the previous row's torque (a drive holds its last command). Sampling may be
uneven; intervals longer than `GAP_FACTOR` times the median interval are gaps, which no
fit or replay integrates across ([`RobotLog.pieces`][]).
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, field, fields, replace

import numpy as np

from antislip.errors import AntislipInputError
from antislip.io import MAX_CSV_LINE
from antislip.safe_files import read_regular_file

#: Columns every log has (units in docs/robot-logs.md); ``tau_l, tau_r`` may be replaced by
#: the motor currents ``i_l, i_r`` [A] with a torque constant.
REQUIRED = ("t", "tau_l", "tau_r", "wheel_l", "wheel_r", "v", "omega")
#: Columns a log may add: pose (x, y [m], theta [rad]), forward acceleration [m/s^2], motor
#: the commanded velocities v_d [m/s], omega_d [rad/s] (what replay --controller follows),
#: motor currents [A] and a surface label (any text without commas; rows with one label are one
#: surface segment).
OPTIONAL = ("x", "y", "theta", "a_x", "v_d", "omega_d", "i_l", "i_r", "surface")
#: Readings a row may leave empty (a dropout); the others must be given.
MEASURED = ("wheel_l", "wheel_r", "v", "omega", "x", "y", "theta", "a_x")
#: Columns whose empty cell holds the previous row's value (a held command).
HELD = ("tau_l", "tau_r", "i_l", "i_r", "v_d", "omega_d")
#: An interval longer than this many median intervals is a gap in the log.
GAP_FACTOR = 5.0
#: Largest log file [bytes]: about a million rows of ten columns.
MAX_LOG_BYTES = 128 * 1024 * 1024
#: Largest torque [N m] and current [A] magnitude a log may hold (beyond: a unit error).
MAX_TORQUE = 1e5
#: Fewest rows a log must have to be fitted or replayed.
MIN_ROWS = 10


def _array(name: str, value: object, n: int | None) -> np.ndarray:
    a = np.array(value, dtype=np.float64)
    if a.ndim != 1 or (n is not None and a.shape[0] != n):
        want = "a 1-D array" if n is None else f"{n} entries, as t"
        raise AntislipInputError(f"log column {name}: shape {a.shape}; expected {want}")
    return a


@dataclass(frozen=True)
class RobotLog:
    """The series of one drive of a robot, sampled at the instants ``t``.

    Parameters
    ----------
    t : array
        Sample times [s], finite and strictly increasing.
    tau_l, tau_r : array
        Torque applied at the left and right driving wheel [N m], held from each sample to
        the next (finite).
    wheel_l, wheel_r : array
        Wheel spin speeds from the encoders [rad/s]; NaN where a reading dropped out.
    v : array
        Forward velocity of the axle centre [m/s]; NaN where missing.
    omega : array
        Yaw rate [rad/s]; NaN where missing.
    x, y, theta, a_x : array, optional
        Pose [m, m, rad] and forward acceleration [m/s^2]; NaN where missing.
    v_d, omega_d : array, optional
        The velocity commands the robot was given [m/s, rad/s] (finite).
    surface : tuple of str, optional
        A surface label per sample (segments of one label are one surface).
    source : str
        Where the log came from (a file name), for messages and reports.
    """

    t: np.ndarray
    tau_l: np.ndarray
    tau_r: np.ndarray
    wheel_l: np.ndarray
    wheel_r: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    x: np.ndarray | None = None
    y: np.ndarray | None = None
    theta: np.ndarray | None = None
    a_x: np.ndarray | None = None
    v_d: np.ndarray | None = None
    omega_d: np.ndarray | None = None
    surface: tuple[str, ...] | None = None
    source: str = field(default="log", compare=False)

    def __post_init__(self) -> None:
        t = _array("t", self.t, None)
        n = t.shape[0]
        if n < MIN_ROWS:
            raise AntislipInputError(f"{self.source}: {n} rows; a log needs at least {MIN_ROWS}")
        if not np.all(np.isfinite(t)):
            raise AntislipInputError(f"{self.source}: column t has a missing or non-finite time")
        bad = np.flatnonzero(np.diff(t) <= 0.0)
        if bad.size:
            k = int(bad[0]) + 1
            raise AntislipInputError(
                f"{self.source}: row {k + 1}: t = {t[k]:g} after t = {t[k - 1]:g}; t must"
                " increase strictly"
            )
        object.__setattr__(self, "t", t)
        for f in fields(self):
            if f.name in ("t", "surface", "source"):
                continue
            value = getattr(self, f.name)
            if value is None:
                continue
            a = _array(f.name, value, n)
            if f.name in ("tau_l", "tau_r", "v_d", "omega_d") and not np.all(np.isfinite(a)):
                k = int(np.flatnonzero(~np.isfinite(a))[0])
                raise AntislipInputError(f"{self.source}: row {k + 1}: {f.name} is not finite")
            if f.name in ("tau_l", "tau_r") and np.abs(a).max() > MAX_TORQUE:
                k = int(np.argmax(np.abs(a)))
                raise AntislipInputError(
                    f"{self.source}: row {k + 1}: {f.name} = {a[k]:g} N m is outside "
                    f"[-{MAX_TORQUE:g}, {MAX_TORQUE:g}]"
                )
            if np.any(np.isinf(a)):
                k = int(np.flatnonzero(np.isinf(a))[0])
                raise AntislipInputError(f"{self.source}: row {k + 1}: {f.name} is infinite")
            object.__setattr__(self, f.name, a)
        if self.surface is not None:
            labels = tuple(str(s) for s in self.surface)
            if len(labels) != n:
                raise AntislipInputError(
                    f"{self.source}: {len(labels)} surface labels for {n} rows"
                )
            object.__setattr__(self, "surface", labels)
        for name in ("v", "omega", "wheel_l", "wheel_r"):
            if not np.any(np.isfinite(getattr(self, name))):
                raise AntislipInputError(f"{self.source}: column {name} has no readings")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def dt(self) -> np.ndarray:
        """The sampling intervals ``t[k+1] - t[k]``, in s (length ``len(self) - 1``)."""
        return np.diff(self.t)

    @property
    def median_dt(self) -> float:
        """The median sampling interval [s]."""
        return float(np.median(self.dt))

    def gaps(self) -> np.ndarray:
        """Indices k of the intervals [t[k], t[k+1]] that are gaps (see `GAP_FACTOR`)."""
        return np.flatnonzero(self.dt > GAP_FACTOR * self.median_dt)

    def pieces(self) -> list[tuple[int, int]]:
        """Half-open row ranges [start, stop) of the log between its gaps."""
        cuts = [0, *(int(k) + 1 for k in self.gaps()), len(self)]
        return [(a, b) for a, b in zip(cuts, cuts[1:], strict=False) if b - a >= 2]

    def window(self, start: float, stop: float) -> RobotLog:
        """The rows with ``start <= t < stop`` [s] as a log of their own."""
        rows = np.flatnonzero((self.t >= start) & (self.t < stop))
        if rows.size < MIN_ROWS:
            raise AntislipInputError(
                f"{self.source}: the time range [{start:g}, {stop:g}) s holds {rows.size} rows;"
                f" at least {MIN_ROWS} are needed"
            )
        a, b = int(rows[0]), int(rows[-1]) + 1
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "source" or value is None:
                continue
            out[f.name] = value[a:b]
        return replace(self, **out)

    def to_csv(self) -> str:
        """The log as CSV text in the format [`read_log_csv`][] reads (``%.17g``)."""
        cols = [f.name for f in fields(self) if f.name not in ("source",)]
        cols = [c for c in cols if getattr(self, c) is not None]
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for k in range(len(self)):
            row = []
            for c in cols:
                value = getattr(self, c)[k]
                if c == "surface":
                    row.append(value)
                else:
                    row.append("" if math.isnan(value) else f"{value:.17g}")
            w.writerow(row)
        return buf.getvalue()


def _number(text: str, where: str, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise AntislipInputError(
            f"{where}, column {column}: {text[:40]!r} is not a number"
        ) from None
    if not math.isfinite(value):
        raise AntislipInputError(
            f"{where}, column {column}: {text[:40]!r} is not a finite number (leave a missing"
            " reading empty)"
        )
    return value


def _header(first: list[str] | None, path: str, torque_constant: float | None) -> list[str]:
    if first is None:
        raise AntislipInputError(f"{path}: empty file; the first line must be the header")
    names = [h.strip() for h in first]
    known = set(REQUIRED) | set(OPTIONAL)
    for name in names:
        if name not in known:
            raise AntislipInputError(
                f"{path}, line 1: unknown column {name[:40]!r}; columns: {', '.join(REQUIRED)}"
                f" and optionally {', '.join(OPTIONAL)}"
            )
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise AntislipInputError(f"{path}, line 1: column {dup[0]!r} appears twice")
    currents = "i_l" in names and "i_r" in names
    for name in REQUIRED:
        if name in names:
            continue
        if name in ("tau_l", "tau_r") and currents:
            continue
        raise AntislipInputError(f"{path}, line 1: the log has no column {name!r}")
    if currents and "tau_l" not in names and torque_constant is None:
        raise AntislipInputError(
            f"{path}: the log gives motor currents i_l, i_r; give the torque constant at the"
            " wheel [N m/A] (--torque-constant) to turn them into torques"
        )
    if ("i_l" in names) != ("i_r" in names):
        raise AntislipInputError(f"{path}, line 1: give both motor currents i_l and i_r or none")
    return names


def read_log_csv(path: str | os.PathLike[str], *, torque_constant: float | None = None) -> RobotLog:
    """Read a robot log in the CSV format of docs/robot-logs.md.

    Parameters
    ----------
    path : str or path-like
        The CSV file: a header naming the columns (any order), then one row per sample.
    torque_constant : float, optional
        Torque at the wheel per ampere of motor current [N m/A]: needed, and used, when the
        log has the currents ``i_l, i_r`` instead of ``tau_l, tau_r``.

    Returns
    -------
    RobotLog

    Raises
    ------
    AntislipInputError
        One line naming the file, the line and the column at fault.
    """
    name = os.fspath(path)
    if torque_constant is not None and not (0.0 < torque_constant <= 1e4):
        raise AntislipInputError(f"torque constant {torque_constant!r} N m/A is outside (0, 1e4]")
    try:
        text = read_regular_file(path, limit=MAX_LOG_BYTES, what="log").decode("utf-8-sig")
    except AntislipInputError as exc:
        raise AntislipInputError(f"{name}: {exc}") from None
    except UnicodeDecodeError:
        raise AntislipInputError(f"{name}: not a text CSV file") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        names = _header(next(reader, None), name, torque_constant)
        cols: dict[str, list[float]] = {n: [] for n in names if n != "surface"}
        labels: list[str] = []
        for row in reader:
            where = f"{name}, line {reader.line_num}"
            if sum(len(c) for c in row) > MAX_CSV_LINE:
                raise AntislipInputError(f"{where}: longer than {MAX_CSV_LINE} characters")
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != len(names):
                raise AntislipInputError(
                    f"{where}: {len(row)} values for the {len(names)} columns of the header"
                )
            for col, cell in zip(names, row, strict=True):
                cell = cell.strip()
                if col == "surface":
                    labels.append(cell)
                elif not cell:
                    if col in MEASURED:
                        cols[col].append(math.nan)
                    elif col in HELD and cols[col]:
                        cols[col].append(cols[col][-1])  # the drive holds its last command
                    else:
                        raise AntislipInputError(f"{where}, column {col}: empty")
                else:
                    cols[col].append(_number(cell, where, col))
            t = cols["t"]
            if len(t) >= 2 and t[-1] <= t[-2]:
                raise AntislipInputError(
                    f"{where}, column t: t = {t[-1]:g} after t = {t[-2]:g}; t must increase"
                    " strictly"
                )
    except csv.Error as exc:
        raise AntislipInputError(f"{name}: not a readable CSV file ({exc})") from None
    if not cols["t"]:
        raise AntislipInputError(f"{name}: no rows after the header")
    data: dict[str, object] = {k: np.array(v) for k, v in cols.items()}
    if "tau_l" not in data and torque_constant is not None:  # the header check needs k then
        data["tau_l"] = torque_constant * np.asarray(data.pop("i_l"))
        data["tau_r"] = torque_constant * np.asarray(data.pop("i_r"))
    else:
        data.pop("i_l", None)
        data.pop("i_r", None)
    if labels:
        data["surface"] = tuple(labels)
    return RobotLog(source=name, **data)  # type: ignore[arg-type]


__all__ = ["GAP_FACTOR", "MEASURED", "OPTIONAL", "REQUIRED", "RobotLog", "read_log_csv"]
