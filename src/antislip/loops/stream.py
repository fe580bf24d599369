"""Figures of a run computed chunk by chunk: error sums, the weights' settling, thinned series.

A long run ([`antislip.experiments.longrun`][]) calls the loop kernel on consecutive chunks
of steps with all state carried, and keeps nothing per step: each chunk's log is folded into
the accumulators here and dropped. Each accumulator gives what the same figure over the whole
log gives:

* [`ErrorSums`][]: the sums of squared velocity errors from step ``err_from`` on and over
  the first ``early`` steps, and the largest errors. Maxima are exact; a sum over several
  chunks is the sum of the chunks' sums, equal to the sum over the whole log up to rounding
  (one chunk: bit for bit the ``sqrt(mean(e * e))`` of the whole log).
* [`SettleTracker`][]: the action weights' settling step, exactly as
  ``experiments.learning.weights_settled_step`` finds it on the whole weight log (the windows
  that straddle two chunks are judged with the samples carried over).
* [`Thinned`][]: every ``stride``-th row of a series, into arrays allocated once, so a plot
  gets a fixed number of points however long the run.

All state is plain arrays and numbers (`state` / ``from_state``), for checkpoints.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from antislip.loops.kernel import SETTLE_TOL, SETTLE_WINDOW

#: Names of :class:`ErrorSums`' fields, in the order of its state vector.
ERROR_FIELDS = (
    "sse_v", "sse_omega", "n_after", "max_v", "max_omega", "sse_v_early", "sse_omega_early",
    "n_early",
)  # fmt: skip


def rms_from_sums(sse: np.ndarray | float, n: np.ndarray | float) -> np.ndarray:
    """Root mean square of ``n`` values whose squares sum to ``sse``: ``sqrt(sse / n)``,
    nan where ``n`` is 0 (arrays elementwise, or two numbers).

    The one definition of every RMS figure: [`ErrorSums.rms`][] (a learning run, held in
    memory or streamed), a batch's rows (``BatchResult.rms_v_error``, from the kernel's sums)
    and a tracking run's summary (``experiments.metrics.rms``, over its whole log).
    """
    count = np.asarray(n, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, np.sqrt(sse / np.maximum(count, 1)), np.nan)


class ErrorSums:
    """Velocity-error sums of a run fed in order, chunk by chunk.

    Parameters
    ----------
    err_from : int
        First absolute step of the "after learning" window (Simulation 1: 3000).
    early : int
        Length of the "first steps" window (Simulation 1: 1000).
    """

    def __init__(self, err_from: int, early: int) -> None:
        self.err_from = err_from
        self.early = early
        self.values = np.zeros(len(ERROR_FIELDS))
        self.values[ERROR_FIELDS.index("max_v")] = -math.inf
        self.values[ERROR_FIELDS.index("max_omega")] = -math.inf

    def add(self, k0: int, ev: np.ndarray, ew: np.ndarray) -> None:
        """Fold in the errors (v - v_d, omega - omega_d) of absolute steps k0, k0 + 1, ..."""
        s = self.values
        a = max(0, self.err_from - k0)
        if a < ev.size:
            xv, xw = ev[a:], ew[a:]
            s[0] += float(np.sum(xv * xv))
            s[1] += float(np.sum(xw * xw))
            s[2] += xv.size
            s[3] = max(s[3], float(np.max(np.abs(xv))))
            s[4] = max(s[4], float(np.max(np.abs(xw))))
        b = min(ev.size, max(0, self.early - k0))
        if b > 0:
            s[5] += float(np.sum(ev[:b] * ev[:b]))
            s[6] += float(np.sum(ew[:b] * ew[:b]))
            s[7] += b

    def rms(self) -> dict[str, float | None]:
        """RMS errors after ``err_from`` and over the first ``early`` steps (None: no rows)."""
        s = self.values

        def root(sse: float, n: float) -> float | None:
            x = float(rms_from_sums(sse, n))
            return x if math.isfinite(x) else None

        return {
            "rms_v_error": root(s[0], s[2]),
            "rms_omega_error": root(s[1], s[2]),
            "rms_v_error_first_1000": root(s[5], s[7]),
            "rms_omega_error_first_1000": root(s[6], s[7]),
        }

    def max_after(self) -> tuple[float | None, float | None]:
        """Largest |v error| and |omega error| from ``err_from`` on (None: no such step)."""
        s = self.values
        return (float(s[3]), float(s[4])) if s[2] > 0 else (None, None)

    def state(self) -> np.ndarray:
        """The accumulators as one vector (`ERROR_FIELDS`)."""
        return self.values.copy()

    @classmethod
    def from_state(cls, err_from: int, early: int, values: np.ndarray) -> ErrorSums:
        """Accumulators saved by `state`."""
        out = cls(err_from, early)
        out.values[:] = values
        return out


@njit(cache=True)
def last_bad_window(buf: np.ndarray, w: int, tol: float) -> int:
    """Index of the last window of ``w`` consecutive rows of ``buf`` in which some column
    ranges (max - min) over ``tol``; -1 if none.

    As numpy's max/min on the window: a NaN anywhere in it makes its range NaN, not over
    ``tol``. The running maxima and minima are van Herk / Gil-Werman's (block prefix and
    suffix extremes: three passes a column, whatever ``w``); a max or min is exact, so the
    ranges are the window's own.
    """
    n, m = buf.shape
    n_win = n - w + 1
    if n_win <= 0:
        return -1
    nan_rows = np.zeros(n + 1, dtype=np.int64)  # rows with a NaN before row i
    for i in range(n):
        has = False
        for j in range(m):
            if buf[i, j] != buf[i, j]:
                has = True
        nan_rows[i + 1] = nan_rows[i] + (1 if has else 0)
    worst = np.zeros(n_win)
    pmax, pmin = np.empty(n), np.empty(n)
    smax, smin = np.empty(n), np.empty(n)
    for j in range(m):
        for i in range(n):  # extremes from the start of i's block of w rows
            x = buf[i, j]
            if i % w == 0:
                pmax[i] = x
                pmin[i] = x
            else:
                pmax[i] = max(pmax[i - 1], x)
                pmin[i] = min(pmin[i - 1], x)
        for i in range(n - 1, -1, -1):  # extremes to the end of i's block
            x = buf[i, j]
            if i % w == w - 1 or i == n - 1:
                smax[i] = x
                smin[i] = x
            else:
                smax[i] = max(smax[i + 1], x)
                smin[i] = min(smin[i + 1], x)
        for i in range(n_win):
            e = i + w - 1
            r = max(smax[i], pmax[e]) - min(smin[i], pmin[e])
            if r > worst[i]:
                worst[i] = r
    for i in range(n_win - 1, -1, -1):
        if nan_rows[i + w] == nan_rows[i] and worst[i] > tol:
            return i
    return -1


class SettleTracker:
    """The settling step of weights sampled every ``spacing`` steps, fed chunk by chunk.

    ``feed`` takes the samples of consecutive absolute steps ``first, first + spacing, ...``;
    [`settled_step`][] answers as ``weights_settled_step`` on all of them together.
    """

    def __init__(
        self, spacing: int, n_weights: int, window: int = SETTLE_WINDOW, tol: float = SETTLE_TOL
    ) -> None:
        self.spacing = spacing
        self.rows = max(1, window // spacing)
        self.tol = tol
        self.n_seen = 0
        self.first_step = 0
        self.last_bad = -1  # index of the last window (by its first sample) over tol
        self.carry = np.zeros((0, n_weights))

    def feed(self, steps: np.ndarray, weights: np.ndarray) -> None:
        """Fold in the samples ``weights`` (m x n_weights) taken at ``steps``."""
        if steps.size == 0:
            return
        if self.n_seen == 0:
            self.first_step = int(steps[0])
        buf = np.concatenate([self.carry, weights]) if self.carry.size else weights
        start = self.n_seen - self.carry.shape[0]  # global index of buf[0]
        # every window of buf is new: the carried rows alone are shorter than one window
        bad = last_bad_window(np.ascontiguousarray(buf, dtype=np.float64), self.rows + 1, self.tol)
        if bad >= 0:
            self.last_bad = start + bad
        self.n_seen += steps.size
        self.carry = buf[-self.rows :].copy() if buf.shape[0] > self.rows else buf.copy()

    def settled_step(self) -> int | None:
        """The first sampled step after the last window whose range exceeded ``tol``.

        None if the run never settled (or nothing was fed); a record shorter than one
        window is judged by its whole range.
        """
        n = self.n_seen
        if n == 0:
            return None
        if n <= self.rows:  # NaN is not "over tol", as in weights_settled_step
            bad = float(np.ptp(self.carry, axis=0).max()) > self.tol
            return None if bad else self.first_step
        first_quiet = self.last_bad + 1
        if first_quiet >= n - self.rows:
            return None
        return self.first_step + first_quiet * self.spacing

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(counters [n_seen, first_step, last_bad], carried samples), for a checkpoint."""
        return np.array([self.n_seen, self.first_step, self.last_bad], dtype=np.int64), (
            self.carry.copy()
        )

    def restore(self, counters: np.ndarray, carry: np.ndarray) -> None:
        """Go on from what `state` returned."""
        self.n_seen, self.first_step, self.last_bad = (int(x) for x in counters)
        self.carry = np.array(carry, dtype=np.float64).reshape(-1, self.carry.shape[1])


class Thinned:
    """Every ``stride``-th row (absolute steps 0, stride, 2 stride, ...) of named series.

    Parameters
    ----------
    names : tuple of str
        The series; each is filled from the mapping given to [`add`][].
    total : int
        Steps the run will have at most (the arrays are allocated once, for all of them).
    stride : int
        Keep the rows of the absolute steps that are multiples of ``stride``.
    widths : mapping of str to int, optional
        Columns of a 2-d series (a weight vector per row); 1-d otherwise.
    dtypes : mapping of str to numpy dtype, optional
        The dtype of a series that is not float64 (the steps of the weight samples: int64,
        as the in-memory engine writes them).
    """

    def __init__(
        self,
        names: tuple[str, ...],
        total: int,
        stride: int,
        widths: dict[str, int] | None = None,
        dtypes: dict[str, type] | None = None,
    ) -> None:
        self.stride = stride
        self.count = 0
        rows = -(-total // stride)
        widths = widths or {}
        types = dtypes or {}
        self.arrays: dict[str, np.ndarray] = {
            n: np.zeros((rows, widths[n]) if n in widths else rows, dtype=types.get(n, np.float64))
            for n in names
        }

    def add(self, k0: int, series: dict[str, np.ndarray]) -> None:
        """Keep the rows of ``series`` (rows are absolute steps k0, k0 + 1, ...) on the grid."""
        first = -(-k0 // self.stride) * self.stride - k0
        for name, arr in self.arrays.items():
            rows = series[name][first :: self.stride]
            arr[self.count : self.count + rows.shape[0]] = rows
        n = next(iter(series.values())).shape[0]
        self.count += len(range(first, n, self.stride)) if first < n else 0

    def kept(self) -> dict[str, np.ndarray]:
        """The rows kept so far (copies)."""
        return {n: a[: self.count].copy() for n, a in self.arrays.items()}

    def state(self) -> dict[str, np.ndarray]:
        """The rows kept so far, for a checkpoint (as [`kept`][])."""
        return self.kept()

    def restore(self, kept: dict[str, np.ndarray]) -> None:
        """Go on from the rows `state` returned."""
        counts = {a.shape[0] for a in kept.values()}
        (self.count,) = counts
        for n, a in self.arrays.items():
            a[: self.count] = kept[n]


__all__ = ["ERROR_FIELDS", "ErrorSums", "SettleTracker", "Thinned", "last_bad_window"]
