"""What a batch gives back: per-run summaries as arrays of metrics, and the logs kept.

[`BatchResult`][] holds one summary row per run of
[`antislip.experiments.batch.run_batch`][] (the fields of
`antislip.loops.log.SUMMARY_FIELDS`, accumulated in the kernel) and turns them into
metrics (RMS errors, largest errors, settling step, success); [`BatchResult.table`][]
and [`BatchResult.to_pandas`][] give the runs x metrics table and [`BatchResult.run`][]
one member that kept its log as a [`RunResult`][antislip.result.RunResult].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from antislip.errors import AntislipInputError
from antislip.experiments.learning import succeeded
from antislip.loops.log import SUMMARY_FIELDS, log_series, summary_record
from antislip.loops.stream import rms_from_sums
from antislip.result import RunResult, status_of

#: Summary field -> its entry in a run's summary vector.
_S = {name: i for i, name in enumerate(SUMMARY_FIELDS)}


@dataclass(frozen=True)
class BatchResult:
    """Per-run summaries of a batch (row i: run i), and the logs of the runs that kept one."""

    summary: np.ndarray = field(repr=False)
    tasks: tuple[str, ...]
    logs: dict[int, np.ndarray] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return int(self.summary.shape[0])

    @property
    def status(self) -> np.ndarray:
        """-1 (STATUS_OK) or the step after which the run diverged."""
        return self.summary[:, _S["status"]].astype(np.int64)

    @property
    def steps_done(self) -> np.ndarray:
        """Steps logged (all steps, or up to and including the diverged one)."""
        return self.summary[:, _S["steps"]].astype(np.int64)

    def _rms(self, sse: int, count: np.ndarray) -> np.ndarray:
        return rms_from_sums(self.summary[:, sse], count)

    @property
    def rms_v_error(self) -> np.ndarray:
        """RMS of v - v_d [m/s]: steps 3000.. (Simulation 1) or the whole run (tracking)."""
        return self._rms(_S["sse_v"], self.summary[:, _S["n_err"]])

    @property
    def rms_omega_error(self) -> np.ndarray:
        """RMS of omega - omega_d [rad/s], over the steps of [`rms_v_error`][]."""
        return self._rms(_S["sse_omega"], self.summary[:, _S["n_err"]])

    @property
    def rms_v_error_first_1000(self) -> np.ndarray:
        """RMS of v - v_d over the first 1000 steps (Simulation 1; nan for tracking)."""
        sim1 = np.array([t == "simulation1" for t in self.tasks], dtype=bool)
        n = np.where(sim1, np.minimum(self.summary[:, _S["steps"]], 1000), 0)
        return self._rms(_S["sse_v_1000"], n)

    @property
    def rms_omega_error_first_1000(self) -> np.ndarray:
        """RMS of omega - omega_d over the first 1000 steps (Simulation 1; nan for tracking)."""
        sim1 = np.array([t == "simulation1" for t in self.tasks], dtype=bool)
        n = np.where(sim1, np.minimum(self.summary[:, _S["steps"]], 1000), 0)
        return self._rms(_S["sse_omega_1000"], n)

    @property
    def max_abs_v_error(self) -> np.ndarray:
        """Largest |v - v_d| over the steps of [`rms_v_error`][] (nan if none)."""
        return np.where(
            self.summary[:, _S["n_err"]] > 0, self.summary[:, _S["max_abs_v_error"]], np.nan
        )

    @property
    def max_abs_omega_error(self) -> np.ndarray:
        """Largest |omega - omega_d| over the steps of [`rms_v_error`][] (nan if none)."""
        return np.where(
            self.summary[:, _S["n_err"]] > 0, self.summary[:, _S["max_abs_omega_error"]], np.nan
        )

    @property
    def weights_settled_step(self) -> np.ndarray:
        """The weights' settling step as ``weights_settled_step`` (-1: not settled; nan: n/a)."""
        return self.summary[:, _S["weights_settled_step"]].copy()

    @property
    def max_path_deviation(self) -> np.ndarray:
        """Largest distance [m] to the reference path (tracking; nan for Simulation 1)."""
        return self.summary[:, _S["max_path_deviation"]].copy()

    @property
    def max_distance(self) -> np.ndarray:
        """Largest time-aligned distance [m] to the run's reference trajectory (nan: none)."""
        return self.summary[:, _S["max_distance"]].copy()

    @property
    def final_position(self) -> np.ndarray:
        """(x, y) [m] of the last logged row."""
        return self.summary[:, [_S["x_end"], _S["y_end"]]].copy()

    @property
    def max_abs_torque(self) -> np.ndarray:
        """Largest |tau_l|, |tau_r| [N m] applied."""
        return self.summary[:, _S["max_abs_torque"]].copy()

    @property
    def success(self) -> np.ndarray:
        """Status ok and both RMS errors at most SUCCESS_RMS (the Simulation-1 criterion)."""
        return succeeded(self.status, self.rms_v_error, self.rms_omega_error)

    #: The per-run metrics of :meth:`table`, in column order.
    METRICS = (
        "status", "steps_done", "success", "rms_v_error", "rms_omega_error",
        "rms_v_error_first_1000", "rms_omega_error_first_1000", "max_abs_v_error",
        "max_abs_omega_error", "weights_settled_step", "max_path_deviation", "max_distance",
        "max_abs_torque",
    )  # fmt: skip

    def table(self) -> dict[str, np.ndarray]:
        """Runs x metrics as columns: ``task`` and `METRICS`, one row per run."""
        cols: dict[str, np.ndarray] = {"task": np.array(self.tasks)}
        cols.update({m: np.asarray(getattr(self, m)) for m in self.METRICS})
        return cols

    def to_pandas(self) -> Any:
        """The table of runs x metrics as a ``pandas.DataFrame`` (needs ``antislip[pandas]``)."""
        from antislip.result import _optional

        pd = _optional("pandas", "pandas")
        return pd.DataFrame(self.table(), index=pd.RangeIndex(len(self), name="run"))

    def run(self, i: int) -> RunResult:
        """Run ``i`` as a [`RunResult`][antislip.result.RunResult] (it must have kept its log)."""
        if i not in self.logs:
            raise AntislipInputError(f"run {i} kept no log; give it keep_log=True")
        status, diverged_at = status_of(int(self.status[i]))
        return RunResult(
            kind="batch",
            series=log_series(self.logs[i]),
            status=status,
            diverged_at=diverged_at,
            settings={"task": self.tasks[i]},
            metrics=summary_record(self.summary[i]),
        )


__all__ = ["BatchResult", "succeeded"]
